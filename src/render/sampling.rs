//! Supersampling and reconstruction filters (the course's assignment 7).
//!
//! A [`Sampler`] places a pixel's samples inside it: one at the centre (no
//! sampler flag), uniformly at random, at the centres of a √n × √n grid, or
//! one at random inside each cell of that grid (jittered). A [`Filter`]
//! turns the traced samples back into pixels: pixel (i, j) is the weighted
//! mean of every sample of the pixels within the filter's support, weighted
//! by the filter at the sample's offset from the pixel's centre.
//!
//! Random numbers are a pure function of the seed, the pixel, the sample
//! and the dimension ([`unit_random`]), so an image is the same bytes for
//! any thread count and any tiling, and for the same seed on every run.

use super::SubSample;
use super::points::{Pattern, PointSet, hash4, unit_of};
use glam::Vec3;
use rayon::prelude::*;

/// Where a pixel's samples go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampler {
    /// One sample at the pixel's centre.
    Center,
    /// `n` samples uniformly at random over the pixel.
    Random(u32),
    /// The centres of a √n × √n grid over the pixel (`n` a perfect square).
    Uniform(u32),
    /// One sample at random inside each cell of a √n × √n grid.
    Jittered(u32),
    /// `n` Owen-scrambled Sobol' points (best where `n` is a power of two).
    Sobol(u32),
}

/// How samples become pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// Weight 1 inside the square `|x| <= r, |y| <= r`.
    Box(f32),
    /// Weight `max(0, 1 - d / r)` at distance `d`.
    Tent(f32),
    /// Weight `exp(-d² / 2σ²)`, cut at `d = 2σ`.
    Gaussian(f32),
}

impl Sampler {
    /// Samples per pixel.
    pub fn count(self) -> u32 {
        match self {
            Sampler::Center => 1,
            Sampler::Random(n) | Sampler::Uniform(n) | Sampler::Jittered(n) | Sampler::Sobol(n) => n,
        }
    }

    /// How the random numbers after the pixel offset are spread over the
    /// pixel's samples: independent for the random sampler, Sobol' for the
    /// Sobol' sampler, stratified for the others.
    pub fn pattern(self) -> Pattern {
        match self {
            Sampler::Random(_) => Pattern::Random,
            Sampler::Sobol(_) => Pattern::Sobol,
            Sampler::Center | Sampler::Uniform(_) | Sampler::Jittered(_) => Pattern::Stratified,
        }
    }

    /// Sample `k`'s offset inside pixel `pixel` (its index in the image),
    /// each coordinate in `[0, 1)`, `y` upwards.
    pub fn offset(self, pixel: u64, k: u32, seed: u64) -> (f32, f32) {
        let random = |dim| unit_random(seed, pixel, k, dim);
        match self {
            Sampler::Center => (0.5, 0.5),
            Sampler::Random(_) => (random(0), random(1)),
            Sampler::Sobol(n) => PointSet {
                seed,
                pixel,
                sample: k,
                samples: n,
                per_sample: 1,
                pair: 0,
                pattern: Pattern::Sobol,
            }
            .point(0),
            Sampler::Uniform(n) | Sampler::Jittered(n) => {
                let side = n.isqrt();
                let (a, b) = (k % side, k / side);
                let (da, db) = if matches!(self, Sampler::Uniform(_)) {
                    (0.5, 0.5)
                } else {
                    (random(0), random(1))
                };
                ((a as f32 + da) / side as f32, (b as f32 + db) / side as f32)
            }
        }
    }
}

impl Filter {
    /// The weight of a sample at `(x, y)` from the pixel's centre, in
    /// pixels.
    pub fn weight(self, x: f32, y: f32) -> f32 {
        match self {
            Filter::Box(r) => {
                if x.abs() <= r && y.abs() <= r {
                    1.0
                } else {
                    0.0
                }
            }
            Filter::Tent(r) => (1.0 - (x * x + y * y).sqrt() / r).max(0.0),
            Filter::Gaussian(sigma) => {
                let d2 = x * x + y * y;
                if d2 > 4.0 * sigma * sigma {
                    0.0
                } else {
                    (-d2 / (2.0 * sigma * sigma)).exp()
                }
            }
        }
    }

    /// How many whole pixels around a pixel hold samples it weighs: a
    /// sample lies within half a pixel of its own pixel's centre, so a
    /// filter of radius `r` reaches `⌈r − ½⌉` neighbours each way.
    pub fn support(self) -> u32 {
        let reach = match self {
            Filter::Box(r) | Filter::Tent(r) => r,
            Filter::Gaussian(sigma) => 2.0 * sigma,
        };
        (reach - 0.5).ceil().max(0.0) as u32
    }
}

/// The random numbers of one sample's ray tree: the pixel offset takes
/// dimension pair 0, and every later use (the lens, an area light's
/// samples, a glossy bounce, in the order the tree is shaded) takes the
/// next pair, spread across the pixel's samples by the sampler's
/// [`Pattern`] ([`super::points`]).
#[derive(Clone, Copy, Debug)]
pub struct SampleRng {
    seed: u64,
    pixel: u64,
    sample: u32,
    samples: u32,
    pattern: Pattern,
    next_pair: u32,
}

impl SampleRng {
    /// Sample `sample` of the `samples` of pixel `pixel`.
    pub fn new(seed: u64, pixel: u64, sample: u32, samples: u32, pattern: Pattern) -> Self {
        SampleRng {
            seed,
            pixel,
            sample,
            samples,
            pattern,
            next_pair: 1,
        }
    }

    /// The next dimension pair, from which this sample takes `per_sample`
    /// points: the pixel's `samples x per_sample` points of that pair are
    /// spread together.
    pub fn next_set(&mut self, per_sample: u32) -> PointSet {
        let pair = self.next_pair;
        self.next_pair += 1;
        PointSet {
            seed: self.seed,
            pixel: self.pixel,
            sample: self.sample,
            samples: self.samples,
            per_sample: per_sample.max(1),
            pair,
            pattern: self.pattern,
        }
    }

    /// The next two numbers in `[0, 1)`: one point of the next pair.
    pub fn next2(&mut self) -> (f32, f32) {
        self.next_set(1).point(0)
    }
}

/// A number in `[0, 1)` that depends only on its four arguments: the
/// seed, the pixel, the sample and the dimension (0 for x, 1 for y).
pub fn unit_random(seed: u64, pixel: u64, sample: u32, dim: u32) -> f32 {
    unit_of(hash4(seed, pixel, sample as u64, dim as u64))
}

/// The mean colour of one pixel's samples.
pub fn own_mean(own: &[SubSample]) -> Vec3 {
    own.iter().map(|s| s.sample.color).sum::<Vec3>() / own.len() as f32
}

/// Each pixel's colour from the samples (`per_pixel` to a pixel, rows
/// from the top) through `filter`; without one, the mean of the pixel's
/// own samples. Where the filter gives a pixel no weight at all, the mean
/// of its own samples too.
pub fn reconstruct(width: u32, height: u32, per_pixel: usize, subs: &[SubSample], filter: Option<Filter>) -> Vec<Vec3> {
    let (w, h) = (width as i64, height as i64);
    let own_mean = |p: usize| own_mean(&subs[p * per_pixel..(p + 1) * per_pixel]);
    (0..width as usize * height as usize)
        .into_par_iter()
        .map(|p| {
            let Some(filter) = filter else {
                return own_mean(p);
            };
            let (i, row) = ((p % width as usize) as i64, (p / width as usize) as i64);
            let j = h - 1 - row;
            let reach = filter.support() as i64;
            let (mut sum, mut total) = (Vec3::ZERO, 0.0f32);
            for nj in (j - reach).max(0)..=(j + reach).min(h - 1) {
                for ni in (i - reach).max(0)..=(i + reach).min(w - 1) {
                    let q = ((h - 1 - nj) * w + ni) as usize;
                    for s in &subs[q * per_pixel..(q + 1) * per_pixel] {
                        let x = (ni - i) as f32 + s.offset.0 - 0.5;
                        let y = (nj - j) as f32 + s.offset.1 - 0.5;
                        let weight = filter.weight(x, y);
                        sum += weight * s.sample.color;
                        total += weight;
                    }
                }
            }
            if total > 0.0 { sum / total } else { own_mean(p) }
        })
        .collect()
}

/// The course's picture of where the samples fell (`-render_samples`):
/// each pixel a `zoom` x `zoom` block, dark grey and black in a
/// checkerboard, and every sample one image pixel in its traced colour.
/// Returns the image's size and its pixels, rows from the top.
pub fn samples_image(
    width: u32,
    height: u32,
    per_pixel: usize,
    subs: &[SubSample],
    zoom: u32,
) -> (u32, u32, Vec<Vec3>) {
    let (iw, ih) = (width * zoom, height * zoom);
    let mut image = vec![Vec3::ZERO; iw as usize * ih as usize];
    // Image pixel (x, y), y from the bottom.
    let at = |x: u32, y: u32| ((ih - 1 - y) * iw + x) as usize;
    for j in 0..height {
        for i in 0..width {
            if (i + j) % 2 == 0 {
                for y in j * zoom..(j + 1) * zoom {
                    for x in i * zoom..(i + 1) * zoom {
                        image[at(x, y)] = Vec3::splat(0.2);
                    }
                }
            }
            let p = ((height - 1 - j) * width + i) as usize;
            for s in &subs[p * per_pixel..(p + 1) * per_pixel] {
                let x = (((i as f32 + s.offset.0) * zoom as f32) as u32).min(iw - 1);
                let y = (((j as f32 + s.offset.1) * zoom as f32) as u32).min(ih - 1);
                image[at(x, y)] = s.sample.color;
            }
        }
    }
    (iw, ih, image)
}

/// The course's picture of the filter (`-render_filter`): on medium blue,
/// each `zoom` x `zoom` sub-cell of the pixels around the centre pixel in
/// grey as bright as the filter's weight at the sub-cell's lower-left
/// corner, measured from the centre pixel's centre, and blue lines
/// between the pixels. Returns the size and the pixels, rows from the top.
pub fn filter_image(width: u32, height: u32, filter: Filter, zoom: u32) -> (u32, u32, Vec<Vec3>) {
    let (iw, ih) = (width * zoom + 1, height * zoom + 1);
    let mut image = vec![Vec3::new(0.0, 0.0, 0.5); iw as usize * ih as usize];
    let at = |x: u32, y: u32| ((ih - 1 - y) * iw + x) as usize;
    let (ci, cj) = ((width / 2) as i64, (height / 2) as i64);
    let reach = filter.support() as i64;
    for j in (cj - reach).max(0)..=(cj + reach).min(height as i64 - 1) {
        for i in (ci - reach).max(0)..=(ci + reach).min(width as i64 - 1) {
            for b in 0..zoom {
                for a in 0..zoom {
                    let x = (i - ci) as f32 + a as f32 / zoom as f32 - 0.5;
                    let y = (j - cj) as f32 + b as f32 / zoom as f32 - 0.5;
                    let grey = filter.weight(x, y).clamp(0.0, 1.0);
                    image[at(i as u32 * zoom + a, j as u32 * zoom + b)] = Vec3::splat(grey);
                }
            }
        }
    }
    let blue = Vec3::new(0.0, 0.0, 1.0);
    for y in 0..ih {
        for x in 0..iw {
            if x % zoom == 0 || y % zoom == 0 {
                image[at(x, y)] = blue;
            }
        }
    }
    (iw, ih, image)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_samples_are_the_grid_centres() {
        let s = Sampler::Uniform(4);
        let got: Vec<_> = (0..4).map(|k| s.offset(7, k, 1)).collect();
        assert_eq!(got, [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)]);
        assert_eq!(Sampler::Center.offset(3, 0, 9), (0.5, 0.5));
    }

    #[test]
    fn jittered_samples_stay_in_their_cells() {
        let s = Sampler::Jittered(9);
        for pixel in 0..50 {
            for k in 0..9 {
                let (x, y) = s.offset(pixel, k, 42);
                let (a, b) = ((k % 3) as f32, (k / 3) as f32);
                assert!((a / 3.0..(a + 1.0) / 3.0).contains(&x), "{pixel} {k} {x}");
                assert!((b / 3.0..(b + 1.0) / 3.0).contains(&y), "{pixel} {k} {y}");
            }
        }
    }

    #[test]
    fn random_numbers_depend_on_every_argument_only() {
        let r = unit_random(1, 2, 3, 0);
        assert_eq!(r, unit_random(1, 2, 3, 0));
        assert_ne!(r, unit_random(2, 2, 3, 0));
        assert_ne!(r, unit_random(1, 3, 3, 0));
        assert_ne!(r, unit_random(1, 2, 4, 0));
        assert_ne!(r, unit_random(1, 2, 3, 1));
        // Spread over [0, 1): the mean of many is near a half.
        let mean: f32 = (0..10_000).map(|p| unit_random(5, p, 0, 0)).sum::<f32>() / 10_000.0;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
        assert!((0..10_000).all(|p| (0.0..1.0).contains(&unit_random(5, p, 1, 1))));
    }

    #[test]
    fn filter_weights_and_supports() {
        assert_eq!(Filter::Box(0.5).weight(0.5, -0.5), 1.0);
        assert_eq!(Filter::Box(0.5).weight(0.51, 0.0), 0.0);
        assert_eq!(Filter::Tent(2.0).weight(1.0, 0.0), 0.5);
        assert_eq!(Filter::Tent(2.0).weight(3.0, 0.0), 0.0);
        assert_eq!(Filter::Gaussian(1.0).weight(0.0, 0.0), 1.0);
        assert!((Filter::Gaussian(1.0).weight(1.0, 0.0) - (-0.5f32).exp()).abs() < 1e-7);
        assert_eq!(Filter::Gaussian(1.0).weight(2.1, 0.0), 0.0);
        assert_eq!(Filter::Box(0.5).support(), 0);
        assert_eq!(Filter::Tent(1.5).support(), 1);
        assert_eq!(Filter::Box(1.7).support(), 2);
        assert_eq!(Filter::Gaussian(0.4).support(), 1);
        assert_eq!(Filter::Gaussian(1.0).support(), 2);
    }
}
