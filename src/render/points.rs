//! The random numbers of a pixel's samples, as sets of 2-D points.
//!
//! Each use of random numbers in a sample's ray tree (the lens, an area
//! light, a glossy bounce) takes the next *dimension pair* of the sample.
//! Within one dimension pair the points of all of a pixel's samples form
//! one set of `samples x per_sample` points, spread over the unit square by
//! the sampler's [`Pattern`]: independent (random), stratified (one point
//! per cell of a square grid, or per row and column where the count is not
//! a square), or an Owen-scrambled Sobol' net. Each dimension pair is
//! shuffled with its own key, so the pixel offset, the lens point and the
//! light point of one sample are not correlated.
//!
//! Every number is a pure function of (seed, pixel, sample, dimension), so
//! the picture is the same for any thread count and any tiling.

/// How a pixel's points are spread within a dimension pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pattern {
    /// Independent uniform points.
    Random,
    /// Jittered in a √N x √N grid of cells where `N` is a perfect square,
    /// else one point in each of `N` rows and `N` columns (Latin hypercube);
    /// cells are handed to the samples in a shuffled order.
    Stratified,
    /// Owen-scrambled, index-shuffled Sobol' points: every power-of-two
    /// block of them is a (0, m, 2)-net.
    Sobol,
}

/// A 64-bit hash of four words (SplitMix64's finaliser over their mix):
/// the source of every random number and every shuffle key.
pub fn hash4(a: u64, b: u64, c: u64, d: u64) -> u64 {
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let key = mix(a.wrapping_add(0x9e37_79b9_7f4a_7c15));
    let key = mix(key ^ b.wrapping_mul(0xd1b5_4a32_d192_ed03));
    let key = mix(key ^ (c << 32 | (d & 0xffff_ffff)));
    // A fourth word only for shuffle keys; zero leaves the first three's
    // hash as it was.
    if d >> 32 == 0 { key } else { mix(key ^ d) }
}

/// The top 24 bits of a hash as a number in `[0, 1)`: every value exact
/// in f32, and below 1.
#[inline]
pub fn unit_of(bits: u64) -> f32 {
    (bits >> 40) as f32 / (1u64 << 24) as f32
}

/// The points of one dimension pair of one sample of one pixel.
#[derive(Clone, Copy, Debug)]
pub struct PointSet {
    pub(super) seed: u64,
    pub(super) pixel: u64,
    /// This sample's index and the pixel's sample count.
    pub(super) sample: u32,
    pub(super) samples: u32,
    /// Points this sample takes from the set.
    pub(super) per_sample: u32,
    /// The dimension pair: 0 is the pixel offset.
    pub(super) pair: u32,
    pub(super) pattern: Pattern,
}

impl PointSet {
    /// Point `m` (below `per_sample`) of this sample, in `[0, 1)²`.
    pub fn point(&self, m: u32) -> (f32, f32) {
        let total = self.samples.saturating_mul(self.per_sample).max(1);
        let index = self.sample.wrapping_mul(self.per_sample).wrapping_add(m);
        let dim = 2 * self.pair;
        let random = |d: u32| unit_of(hash4(self.seed, self.pixel, index as u64, d as u64));
        // A key for each shuffle of this pixel and dimension pair.
        let key = |salt: u64| hash4(self.seed, self.pixel, self.pair as u64, 1 << 32 | salt) as u32;
        match self.pattern {
            Pattern::Random => (random(dim), random(dim + 1)),
            Pattern::Stratified => {
                let side = total.isqrt();
                if side * side == total {
                    let cell = permute(index, total, key(0));
                    let (a, b) = (cell % side, cell / side);
                    (
                        (a as f32 + random(dim)) / side as f32,
                        (b as f32 + random(dim + 1)) / side as f32,
                    )
                } else {
                    let (a, b) = (permute(index, total, key(1)), permute(index, total, key(2)));
                    (
                        ((a as f32 + random(dim)) / total as f32).min(ONE_BELOW),
                        ((b as f32 + random(dim + 1)) / total as f32).min(ONE_BELOW),
                    )
                }
            }
            Pattern::Sobol => {
                let i = owen_scramble(index, key(3));
                let x = owen_scramble(i.reverse_bits(), key(4));
                let y = owen_scramble(sobol_second(i), key(5));
                (unit_of((x as u64) << 32), unit_of((y as u64) << 32))
            }
        }
    }
}

/// The largest f32 below 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

/// The second dimension of the Sobol' sequence: the XOR of the direction
/// numbers of `i`'s set bits, where direction `k + 1` is direction `k`
/// XOR itself shifted right by one (Pascal's triangle mod 2).
fn sobol_second(mut i: u32) -> u32 {
    let mut v = 1u32 << 31;
    let mut x = 0;
    while i != 0 {
        if i & 1 == 1 {
            x ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    x
}

/// A hashed nested uniform (Owen) scramble of a 32-bit fixed-point number:
/// each bit is flipped by a pseudo-random function of the bits above it,
/// which keeps every power-of-two block of a net a net. The multiplier
/// constants are Laine and Karras's, refined by Burley (2020).
fn owen_scramble(x: u32, key: u32) -> u32 {
    let mut v = x.reverse_bits();
    v = v.wrapping_add(key);
    v ^= v.wrapping_mul(0x6c50_b47c);
    v ^= v.wrapping_mul(0xb82f_1e52);
    v ^= v.wrapping_mul(0xc7af_e638);
    v ^= v.wrapping_mul(0x8d22_f6e6);
    v.reverse_bits()
}

/// A pseudo-random permutation of `0..n` chosen by `key`, evaluated at `i`
/// without a table: a hashed bijection on the next power of two, walked
/// until it lands below `n` (Kensler's "Correlated multi-jittered
/// sampling", 2013).
fn permute(i: u32, n: u32, key: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mask = u32::MAX >> (n - 1).leading_zeros();
    let mut i = i % n;
    loop {
        i ^= key;
        i = i.wrapping_mul(0xe170_893d);
        i ^= key >> 16;
        i ^= (i & mask) >> 4;
        i ^= key >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= key >> 23;
        i ^= (i & mask) >> 1;
        i = i.wrapping_mul(1 | key >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & mask) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & mask) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & mask) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= mask;
        i ^= i >> 5;
        if i < n {
            return (i.wrapping_add(key)) % n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(pattern: Pattern, samples: u32, per_sample: u32, pixel: u64) -> Vec<(f32, f32)> {
        (0..samples)
            .flat_map(|sample| {
                let s = PointSet {
                    seed: 7,
                    pixel,
                    sample,
                    samples,
                    per_sample,
                    pair: 1,
                    pattern,
                };
                (0..per_sample).map(move |m| s.point(m))
            })
            .collect()
    }

    /// Whether exactly one point falls in each of the `cols x rows` cells.
    fn one_per_cell(points: &[(f32, f32)], cols: u32, rows: u32) -> bool {
        let mut seen = vec![false; (cols * rows) as usize];
        for &(x, y) in points {
            let cell = ((y * rows as f32) as u32 * cols + (x * cols as f32) as u32) as usize;
            if std::mem::replace(&mut seen[cell], true) {
                return false;
            }
        }
        seen.iter().all(|&s| s)
    }

    #[test]
    fn permutations_are_bijections() {
        for n in [1, 2, 3, 7, 16, 100, 1000] {
            for key in [0, 1, 0xdead_beef] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let p = permute(i, n, key) as usize;
                    assert!(!seen[p], "n {n} key {key}");
                    seen[p] = true;
                }
            }
        }
    }

    #[test]
    fn stratified_sets_have_one_point_per_cell() {
        for pixel in 0..20 {
            // 16 samples of 4 light points: an 8x8 grid over the pixel's 64.
            assert!(one_per_cell(&set(Pattern::Stratified, 16, 4, pixel), 8, 8));
            // 6 points: one in each row and each column of a 6x6 grid.
            let p = set(Pattern::Stratified, 3, 2, pixel);
            assert!(one_per_cell(
                &p.iter().map(|&(x, _)| (x, 0.0)).collect::<Vec<_>>(),
                6,
                1
            ));
            assert!(one_per_cell(
                &p.iter().map(|&(_, y)| (0.0, y)).collect::<Vec<_>>(),
                1,
                6
            ));
        }
    }

    #[test]
    fn sobol_sets_are_nets_and_so_is_each_samples_share() {
        for pixel in 0..20 {
            let p = set(Pattern::Sobol, 16, 4, pixel);
            // A (0, 6, 2)-net: one point in every elementary box of area 1/64.
            for k in 0..=6 {
                assert!(one_per_cell(&p, 1 << k, 1 << (6 - k)), "pixel {pixel} {k}");
            }
            // Each sample's four points are a net of their own.
            for share in p.chunks(4) {
                assert!(one_per_cell(share, 2, 2) && one_per_cell(share, 4, 1));
            }
        }
    }

    #[test]
    fn patterns_differ_between_pixels_and_dimension_pairs() {
        for pattern in [Pattern::Random, Pattern::Stratified, Pattern::Sobol] {
            assert_ne!(set(pattern, 4, 1, 1), set(pattern, 4, 1, 2));
            let mut other = PointSet {
                seed: 7,
                pixel: 1,
                sample: 0,
                samples: 4,
                per_sample: 1,
                pair: 1,
                pattern,
            };
            let first = other.point(0);
            other.pair = 2;
            assert_ne!(first, other.point(0));
        }
    }

    #[test]
    fn points_lie_in_the_unit_square() {
        for pattern in [Pattern::Random, Pattern::Stratified, Pattern::Sobol] {
            for (x, y) in set(pattern, 25, 3, 9) {
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
            }
        }
    }
}
