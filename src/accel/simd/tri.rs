//! Four triangles tested against one ray at once.
//!
//! A [`Tri4`] holds the hit test's data (first vertex, two edges and their
//! cross product) of four triangles structure-of-arrays, so a BVH leaf of
//! up to four triangles is one 192-byte block and one SIMD test. A [`Tri8`]
//! holds two blocks side by side, eight lanes a row: the 8-wide BVH's leaf,
//! one AVX test. The grid's AVX-512 copy tests two of its blocks as one
//! ([`Tri4::intersect_two_avx`]). The arithmetic is written once
//! (`hit::hit_test`) for both widths.
//!
//! Every lane computes exactly what [`Triangle::intersect`] computes, with
//! the same operations in the same order, and accepts or rejects by the same
//! comparisons (NaN included): the SIMD and scalar paths return bit-identical
//! distances, so the BVH finds the very hits that brute force finds. A
//! property test holds them to it.

use super::nearest_lane;
use crate::geometry::{Ray, Triangle};
use crate::world::{PrimRef, Shape, World};

/// Lanes without a triangle hold zero edges: their determinant is zero and
/// they never hit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(16))]
pub struct Tri4 {
    /// `v0[axis][lane]`, and the same for the edges.
    pub v0: [[f32; 4]; 3],
    pub e1: [[f32; 4]; 3],
    pub e2: [[f32; 4]; 3],
    /// `e1 x e2`, copied from [`Triangle::ng`].
    pub ng: [[f32; 4]; 3],
}

impl Tri4 {
    /// Up to four triangles; missing lanes never hit.
    pub fn new(tris: &[Triangle]) -> Self {
        debug_assert!(tris.len() <= 4);
        let mut b = Tri4::default();
        for (lane, t) in tris.iter().enumerate() {
            b.set(lane, t);
        }
        b
    }

    /// The triangles among up to four primitives, lane by lane; lanes of
    /// other shapes stay empty.
    pub fn from_prims(world: &World, prims: impl IntoIterator<Item = PrimRef>) -> Self {
        let mut b = Tri4::default();
        for (lane, p) in prims.into_iter().enumerate() {
            if p.shape() == Shape::Triangle {
                b.set(lane, &world.triangles[p.index()]);
            }
        }
        b
    }

    pub fn set(&mut self, lane: usize, t: &Triangle) {
        for a in 0..3 {
            self.v0[a][lane] = t.v0[a];
            self.e1[a][lane] = t.e1[a];
            self.e2[a][lane] = t.e2[a];
            self.ng[a][lane] = t.ng[a];
        }
    }

    /// Per lane: the hit distance, and a bit in the mask when the lane's
    /// triangle is hit with `tmin < t < tmax`.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray4, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: SSE is part of the x86_64 baseline.
            unsafe { self.intersect_sse(ray, tmin, tmax) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.intersect_scalar(&ray.ray, tmin, tmax)
        }
    }

    /// The lane with the nearest hit in `(tmin, tmax)` and its distance;
    /// on a tie the lane whose primitive (`prim_of(lane)`) comes first. All
    /// lanes are tested against the same bound, so this is what testing
    /// them one after another in the scene's order would keep.
    #[inline(always)]
    pub fn nearest(
        &self,
        ray: &Ray4,
        tmin: f32,
        tmax: f32,
        prim_of: impl Fn(usize) -> PrimRef,
    ) -> Option<(usize, f32)> {
        let (t, mask) = self.intersect(ray, tmin, tmax);
        nearest_lane(&t, mask, prim_of)
    }

    /// Whether any block is hit in `(tmin, tmax)`: `Some(n)` with the lanes
    /// a one-triangle-at-a-time loop would have tested up to the first hit
    /// (for the statistics), `None` when nothing is hit.
    #[inline(always)]
    pub fn first_hit(blocks: &[Tri4], ray: &Ray4, tmin: f32, tmax: f32) -> Option<usize> {
        blocks.iter().enumerate().find_map(|(i, b)| {
            let (_, mask) = b.intersect(ray, tmin, tmax);
            (mask != 0).then(|| 4 * i + mask.trailing_zeros() as usize + 1)
        })
    }

    /// The reference: [`Triangle::intersect`] lane by lane.
    pub fn intersect_scalar(&self, ray: &Ray, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
        let mut t_out = [0f32; 4];
        let mut mask = 0;
        for lane in 0..4 {
            let get = |m: &[[f32; 4]; 3]| glam::Vec3::new(m[0][lane], m[1][lane], m[2][lane]);
            let tri = Triangle {
                v0: get(&self.v0),
                e1: get(&self.e1),
                e2: get(&self.e2),
                ng: get(&self.ng),
                normal: glam::Vec3::ZERO,
            };
            if let Some(t) = tri.intersect(ray, tmin, tmax) {
                t_out[lane] = t;
                mask |= 1 << lane;
            }
        }
        (t_out, mask)
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn intersect_sse(&self, r: &Ray4, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
        use std::arch::x86_64::{__m128, _mm_load_ps};
        // SAFETY (caller): SSE baseline; the rows are 16-byte aligned.
        unsafe {
            let rows = |m: &[[f32; 4]; 3]| m.each_ref().map(|row| _mm_load_ps(row.as_ptr()));
            let (t, mask) = hit::hit_test::<__m128>(
                [rows(&self.v0), rows(&self.e1), rows(&self.e2), rows(&self.ng)],
                r.o,
                r.d,
                tmin,
                tmax,
            );
            let mut out = [0f32; 4];
            super::lanes::Lanes::store(t, &mut out);
            (out, mask)
        }
    }

    /// Two blocks tested as one: lanes 0-3 are `a`'s, 4-7 `b`'s, each
    /// computed exactly as [`Tri4::intersect`] computes it. One 8-wide test
    /// costs about what one 4-wide test does, so the grid's AVX-512 copy
    /// tests a cell's blocks two at a time. The blocks need not be
    /// neighbours: each half is loaded on its own (a load and an insert per
    /// row; the 8-wide BVH stores its leaves as [`Tri8`] records instead).
    ///
    /// # Safety
    /// The CPU must have AVX.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub unsafe fn intersect_two_avx(a: &Tri4, b: &Tri4, ray: &Ray, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        use std::arch::x86_64::_mm256_loadu2_m128;
        // SAFETY (caller): AVX.
        unsafe {
            let rows = |a: &[[f32; 4]; 3], b: &[[f32; 4]; 3]| {
                [0, 1, 2].map(|k| _mm256_loadu2_m128(b[k].as_ptr(), a[k].as_ptr()))
            };
            hit::hit_test_avx(
                [
                    rows(&a.v0, &b.v0),
                    rows(&a.e1, &b.e1),
                    rows(&a.e2, &b.e2),
                    rows(&a.ng, &b.ng),
                ],
                ray,
                tmin,
                tmax,
            )
        }
    }
}

/// Two blocks' lanes side by side, eight to a row: the 8-wide BVH's leaf
/// storage. Block `2k + h` of the leaf order is half `h` (lanes `4h..4h + 4`)
/// of record `k`, so a leaf of up to eight triangles starting on an even
/// block is one record, and a leaf of up to four one half of one. Each row
/// is one aligned 32-byte load, which the arithmetic takes as its operand;
/// two separate blocks would take a load and an insert per row.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct Tri8 {
    pub v0: [[f32; 8]; 3],
    pub e1: [[f32; 8]; 3],
    pub e2: [[f32; 8]; 3],
    pub ng: [[f32; 8]; 3],
}

impl Tri8 {
    /// Blocks in pairs; an odd last block gets an empty partner, whose
    /// lanes never hit.
    pub fn pack(blocks: &[Tri4]) -> Vec<Tri8> {
        let empty = Tri4::default();
        blocks
            .chunks(2)
            .map(|pair| {
                let (a, b) = (&pair[0], pair.get(1).unwrap_or(&empty));
                let mut r = Tri8::default();
                let join = |to: &mut [[f32; 8]; 3], x: &[[f32; 4]; 3], y: &[[f32; 4]; 3]| {
                    for k in 0..3 {
                        to[k][..4].copy_from_slice(&x[k]);
                        to[k][4..].copy_from_slice(&y[k]);
                    }
                };
                join(&mut r.v0, &a.v0, &b.v0);
                join(&mut r.e1, &a.e1, &b.e1);
                join(&mut r.e2, &a.e2, &b.e2);
                join(&mut r.ng, &a.ng, &b.ng);
                r
            })
            .collect()
    }

    /// The eight lanes as [`Tri4::intersect_two_avx`] tests two blocks:
    /// each exactly as [`Triangle::intersect`].
    ///
    /// # Safety
    /// The CPU must have AVX.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub unsafe fn intersect_avx(&self, ray: &Ray, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        use std::arch::x86_64::_mm256_load_ps;
        // SAFETY (caller): AVX; the rows are 32-byte aligned.
        unsafe {
            let rows = |m: &[[f32; 8]; 3]| m.each_ref().map(|row| _mm256_load_ps(row.as_ptr()));
            hit::hit_test_avx(
                [rows(&self.v0), rows(&self.e1), rows(&self.e2), rows(&self.ng)],
                ray,
                tmin,
                tmax,
            )
        }
    }
}

/// The triangle test written once over SIMD lanes: SSE for one block, AVX
/// for eight lanes (a record, or two blocks side by side). The same
/// operations in the same order as [`Triangle::intersect`], lane by lane,
/// so both widths return its bits.
#[cfg(target_arch = "x86_64")]
mod hit {
    use crate::accel::simd::lanes::Lanes;
    use crate::geometry::Ray;
    use std::arch::x86_64::*;

    /// Per lane the hit distance, and the mask of lanes hit with `tmin < t
    /// < tmax`; rows are per axis (x, y, z).
    #[inline(always)]
    pub unsafe fn hit_test<L: Lanes>(rows: [[L; 3]; 4], o: [L; 3], d: [L; 3], tmin: f32, tmax: f32) -> (L, u32) {
        // SAFETY (caller): the width's CPU feature.
        unsafe {
            let [v0, e1, e2, ng] = rows;
            let [dx, dy, dz] = d;
            let cx = v0[0].sub(o[0]);
            let cy = v0[1].sub(o[1]);
            let cz = v0[2].sub(o[2]);
            // r = c x d, as glam's cross: (y*z' - y'*z, z*x' - z'*x, x*y' - x'*y).
            let rx = cy.mul(dz).sub(dy.mul(cz));
            let ry = cz.mul(dx).sub(dz.mul(cx));
            let rz = cx.mul(dy).sub(dx.mul(cy));
            // dot: (x*x' + y*y') + z*z'.
            let dot = |a: [L; 3], x: L, y: L, z: L| a[0].mul(x).add(a[1].mul(y)).add(a[2].mul(z));
            let den = dot(ng, dx, dy, dz);
            let minus = L::splat(-0.0);
            let sign = den.and(minus);
            let abs_den = den.xor(sign);
            let u = dot(e2, rx, ry, rz).xor(sign);
            let v = dot(e1, rx, ry, rz).xor(sign.xor(minus));
            let t = dot(ng, cx, cy, cz).xor(sign).div(abs_den);
            let zero = L::splat(0.0);
            // Scalar: den == 0 rejects; so do !(u >= 0), !(v >= 0) and
            // !(u + v <= |den|), NaN included; then tmin < t < tmax.
            let ok = den
                .ne(zero)
                .and(zero.le(u).and(zero.le(v)))
                .and(u.add(v).le(abs_den))
                .and(L::splat(tmin).lt(t).and(t.lt(L::splat(tmax))));
            (t, ok.mask())
        }
    }

    /// [`hit_test`] over eight lanes whose rows (`v0`, `e1`, `e2`, `ng`)
    /// are loaded, with the ray broadcast from memory; the distances and
    /// the mask of lanes hit.
    ///
    /// # Safety
    /// The CPU must have AVX.
    #[inline(always)]
    pub unsafe fn hit_test_avx(rows: [[__m256; 3]; 4], ray: &Ray, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        // SAFETY (caller): AVX.
        unsafe {
            let splat = |v: &glam::Vec3A| [&v.x, &v.y, &v.z].map(|c| _mm256_broadcast_ss(c));
            let (t, mask) = hit_test::<__m256>(rows, splat(&ray.origin), splat(&ray.direction), tmin, tmax);
            let mut out = [0f32; 8];
            Lanes::store(t, &mut out);
            (out, mask)
        }
    }
}

/// A ray with its components splatted across SIMD lanes once per ray.
#[derive(Clone, Copy)]
pub struct Ray4 {
    #[cfg(target_arch = "x86_64")]
    o: [std::arch::x86_64::__m128; 3],
    #[cfg(target_arch = "x86_64")]
    d: [std::arch::x86_64::__m128; 3],
    #[cfg(not(target_arch = "x86_64"))]
    ray: Ray,
}

impl Ray4 {
    #[inline(always)]
    pub fn new(ray: &Ray) -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::_mm_set1_ps;
            // Lanes of the ray's two whole words, in registers: see `Ray`.
            let ray = ray.read_whole();
            // SAFETY: SSE is part of the x86_64 baseline.
            unsafe {
                Ray4 {
                    o: ray.origin.to_array().map(|v| _mm_set1_ps(v)),
                    d: ray.direction.to_array().map(|v| _mm_set1_ps(v)),
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            Ray4 { ray: *ray }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use proptest::prelude::*;

    fn vec() -> impl Strategy<Value = Vec3> {
        // Small integers hit edges, vertices and parallel cases exactly.
        prop_oneof![
            (-3i32..=3, -3i32..=3, -3i32..=3).prop_map(|(x, y, z)| Vec3::new(x as f32, y as f32, z as f32)),
            (-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0).prop_map(|(x, y, z)| Vec3::new(x, y, z)),
        ]
    }

    /// Up to `most` triangles of [`vec`] corners.
    fn triangles(most: usize) -> impl Strategy<Value = Vec<Triangle>> {
        prop::collection::vec((vec(), vec(), vec()), 0..=most)
            .prop_map(|v| v.into_iter().map(|(a, b, c)| Triangle::new(a, b, c, false)).collect())
    }

    /// Interval starts: zero, unbounded, and past the origin.
    fn tmins() -> impl Strategy<Value = f32> {
        prop_oneof![Just(0.0f32), Just(f32::NEG_INFINITY), Just(1e-3f32)]
    }

    /// Interval ends: unbounded, or cutting some hits off.
    fn tmaxs() -> impl Strategy<Value = f32> {
        prop_oneof![Just(f32::INFINITY), 0.5f32..8.0]
    }

    /// Every lane of a test's result (`t`, `mask`) against the scalar test
    /// of `tris[first + lane]` (a lane past the end must miss): the same
    /// hits and the same bits of `t`.
    fn lanes_match_scalar(
        t: &[f32],
        mask: u32,
        tris: &[Triangle],
        first: usize,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
    ) -> Result<(), TestCaseError> {
        for (lane, &t_lane) in t.iter().enumerate() {
            let expected = tris.get(first + lane).and_then(|tri| tri.intersect(ray, tmin, tmax));
            let got = (mask & (1 << lane) != 0).then_some(t_lane);
            prop_assert_eq!(
                expected.map(f32::to_bits),
                got.map(f32::to_bits),
                "lane {}",
                first + lane
            );
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

        /// The SIMD block returns, lane by lane, exactly what the scalar
        /// triangle test returns: the same hits and the same bits of t.
        #[test]
        fn simd_block_matches_scalar_triangles(
            tris in triangles(4),
            o in vec(),
            d in vec(),
            tmin in tmins(),
            tmax in tmaxs(),
        ) {
            let block = Tri4::new(&tris);
            let ray = Ray::new(o, d);
            let (t, mask) = block.intersect(&Ray4::new(&ray), tmin, tmax);
            lanes_match_scalar(&t, mask, &tris, 0, &ray, tmin, tmax)?;
            prop_assert_eq!(mask, block.intersect_scalar(&ray, tmin, tmax).1);
        }

        /// A packed record (the 8-wide BVH's leaves) returns, lane by
        /// lane, what the scalar test returns, the odd block's partner
        /// included.
        #[cfg(target_arch = "x86_64")]
        #[test]
        fn packed_records_match_scalar_triangles(
            tris in triangles(12),
            o in vec(),
            d in vec(),
            tmin in tmins(),
            tmax in tmaxs(),
        ) {
            if !std::arch::is_x86_feature_detected!("avx") {
                // Its user (the 8-wide BVH) never runs here.
                return Ok(());
            }
            let blocks: Vec<Tri4> = tris.chunks(4).map(Tri4::new).collect();
            let records = Tri8::pack(&blocks);
            prop_assert_eq!(records.len(), blocks.len().div_ceil(2));
            let ray = Ray::new(o, d);
            for (k, record) in records.iter().enumerate() {
                // SAFETY: AVX detected.
                let (t, mask) = unsafe { record.intersect_avx(&ray, tmin, tmax) };
                lanes_match_scalar(&t, mask, &tris, 8 * k, &ray, tmin, tmax)?;
            }
        }

        /// Two blocks tested as one 8-lane AVX test (the grid's AVX-512
        /// copy) return, lane by lane, what the scalar test returns.
        #[cfg(target_arch = "x86_64")]
        #[test]
        fn two_blocks_match_scalar_triangles(
            tris in triangles(8),
            o in vec(),
            d in vec(),
            tmin in tmins(),
            tmax in tmaxs(),
        ) {
            if !std::arch::is_x86_feature_detected!("avx") {
                // Its users (the 8-wide BVH, the grid's AVX-512 copy) never run here.
                return Ok(());
            }
            let (low, high) = tris.split_at(tris.len().min(4));
            let pair = [Tri4::new(low), Tri4::new(high)];
            let ray = Ray::new(o, d);
            // SAFETY: AVX detected.
            let (t, mask) = unsafe { Tri4::intersect_two_avx(&pair[0], &pair[1], &ray, tmin, tmax) };
            lanes_match_scalar(&t, mask, &tris, 0, &ray, tmin, tmax)?;
        }
    }
}
