//! Four triangles tested against one ray at once.
//!
//! A [`Tri4`] holds the Möller–Trumbore data (first vertex and two edges)
//! of four triangles structure-of-arrays, so a BVH leaf of up to four
//! triangles is one 144-byte block and one SIMD test.
//!
//! Every lane computes exactly what [`Triangle::intersect`] computes, with
//! the same operations in the same order, and accepts or rejects by the same
//! comparisons (NaN included): the SIMD and scalar paths return bit-identical
//! distances, so the BVH finds the very hits that brute force finds. A
//! property test holds them to it.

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

    /// The lane with the nearest hit in `(tmin, tmax)` and its distance; the
    /// lowest lane on a tie. All lanes are tested against the same bound, so
    /// this is what testing them one after another with a shrinking bound
    /// would keep: the nearest hit that brute force finds.
    #[inline(always)]
    pub fn nearest(&self, ray: &Ray4, tmin: f32, tmax: f32) -> Option<(usize, f32)> {
        let (t, mut mask) = self.intersect(ray, tmin, tmax);
        let mut best: Option<(usize, f32)> = None;
        while mask != 0 {
            let lane = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if best.is_none_or(|(_, b)| t[lane] < b) {
                best = Some((lane, t[lane]));
            }
        }
        best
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
        use std::arch::x86_64::*;
        // SAFETY (caller): SSE baseline; the rows are 16-byte aligned.
        unsafe {
            let ld = |row: &[f32; 4]| _mm_load_ps(row.as_ptr());
            let (e1x, e1y, e1z) = (ld(&self.e1[0]), ld(&self.e1[1]), ld(&self.e1[2]));
            let (e2x, e2y, e2z) = (ld(&self.e2[0]), ld(&self.e2[1]), ld(&self.e2[2]));
            let [dx, dy, dz] = r.d;
            let [ox, oy, oz] = r.o;
            let mul = |a, b| _mm_mul_ps(a, b);
            let sub = |a, b| _mm_sub_ps(a, b);
            let add = |a, b| _mm_add_ps(a, b);
            // p = d x e2, as glam's cross: (y*z' - y'*z, z*x' - z'*x, x*y' - x'*y).
            let px = sub(mul(dy, e2z), mul(e2y, dz));
            let py = sub(mul(dz, e2x), mul(e2z, dx));
            let pz = sub(mul(dx, e2y), mul(e2x, dy));
            // dot: (x*x' + y*y') + z*z'.
            let det = add(add(mul(e1x, px), mul(e1y, py)), mul(e1z, pz));
            let inv_det = _mm_div_ps(_mm_set1_ps(1.0), det);
            let sx = sub(ox, ld(&self.v0[0]));
            let sy = sub(oy, ld(&self.v0[1]));
            let sz = sub(oz, ld(&self.v0[2]));
            let u = mul(add(add(mul(sx, px), mul(sy, py)), mul(sz, pz)), inv_det);
            // q = s x e1.
            let qx = sub(mul(sy, e1z), mul(e1y, sz));
            let qy = sub(mul(sz, e1x), mul(e1z, sx));
            let qz = sub(mul(sx, e1y), mul(e1x, sy));
            let v = mul(add(add(mul(dx, qx), mul(dy, qy)), mul(dz, qz)), inv_det);
            let t = mul(add(add(mul(e2x, qx), mul(e2y, qy)), mul(e2z, qz)), inv_det);
            let zero = _mm_setzero_ps();
            let one = _mm_set1_ps(1.0);
            // Scalar: det == 0 rejects; !(0 <= u <= 1) rejects; v < 0 or
            // u + v > 1 rejects (a NaN v does not); then tmin < t < tmax.
            let ok = _mm_and_ps(
                _mm_and_ps(
                    _mm_cmpneq_ps(det, zero),
                    _mm_and_ps(_mm_cmple_ps(zero, u), _mm_cmple_ps(u, one)),
                ),
                _mm_and_ps(_mm_cmpnlt_ps(v, zero), _mm_cmpngt_ps(add(u, v), one)),
            );
            let ok = _mm_and_ps(
                ok,
                _mm_and_ps(_mm_cmpgt_ps(t, _mm_set1_ps(tmin)), _mm_cmplt_ps(t, _mm_set1_ps(tmax))),
            );
            let mut out = [0f32; 4];
            _mm_storeu_ps(out.as_mut_ptr(), t);
            (out, _mm_movemask_ps(ok) as u32)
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

    proptest! {
        #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

        /// The SIMD block returns, lane by lane, exactly what the scalar
        /// triangle test returns: the same hits and the same bits of t.
        #[test]
        fn simd_block_matches_scalar_triangles(
            verts in prop::collection::vec((vec(), vec(), vec()), 0..=4),
            o in vec(),
            d in vec(),
            tmin in prop_oneof![Just(0.0f32), Just(f32::NEG_INFINITY), Just(1e-3f32)],
            tmax in prop_oneof![Just(f32::INFINITY), 0.5f32..8.0],
        ) {
            let tris: Vec<Triangle> = verts.iter().map(|&(a, b, c)| Triangle::new(a, b, c, false)).collect();
            let block = Tri4::new(&tris);
            let ray = Ray::new(o, d);
            let (t, mask) = block.intersect(&Ray4::new(&ray), tmin, tmax);
            for (lane, &t_lane) in t.iter().enumerate() {
                let expected = tris.get(lane).and_then(|tri| tri.intersect(&ray, tmin, tmax));
                let got = (mask & (1 << lane) != 0).then_some(t_lane);
                prop_assert_eq!(expected.map(f32::to_bits), got.map(f32::to_bits), "lane {}", lane);
            }
            prop_assert_eq!((t, mask).1, block.intersect_scalar(&ray, tmin, tmax).1);
        }
    }
}
