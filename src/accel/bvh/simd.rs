//! The 4-wide ray/box slab test at the heart of BVH traversal, in SSE on
//! x86_64 and in plain scalar code everywhere else.
//!
//! Two forms, both in SIMD and scalar:
//! - the *octant* test for rays with no zero direction component (nearly
//!   all): per axis the ray enters through the near face picked once per ray
//!   by the sign of the direction, so a box costs one subtract and multiply
//!   per face and no min/max pairs;
//! - the *general* test, which also handles axis-parallel rays: such an axis
//!   is tested as "is the origin inside the slab, faces included", never
//!   through `0 * inf`.
//!
//! Both forms compute the same `(face - origin) * inv_dir` values, and the
//! SIMD and scalar paths use the same operations in the same order
//! (`min(a, b) = if a < b { a } else { b }`, as `minps` computes it), so
//! every path returns bit-identical results; a test holds them to it.

/// Four child boxes of a node, structure-of-arrays: `planes[axis]` holds the
/// four minima along that axis, `planes[3 + axis]` the four maxima.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(16))]
pub struct Boxes4 {
    pub planes: [[f32; 4]; 6],
}

/// A ray prepared for slab tests.
#[derive(Clone, Copy, Debug)]
pub struct SlabRay {
    pub origin: [f32; 3],
    pub inv_dir: [f32; 3],
    pub parallel: [bool; 3],
    /// Index into `Boxes4::planes` of the face entered first, per axis.
    pub near_plane: [usize; 3],
    pub far_plane: [usize; 3],
}

impl SlabRay {
    pub fn new(origin: glam::Vec3, dir: glam::Vec3) -> Self {
        let d = dir.to_array();
        let near = |a: usize| if d[a] < 0.0 { 3 + a } else { a };
        let far = |a: usize| if d[a] < 0.0 { a } else { 3 + a };
        SlabRay {
            origin: origin.to_array(),
            inv_dir: d.map(|c| if c == 0.0 { 0.0 } else { 1.0 / c }),
            parallel: d.map(|c| c == 0.0),
            near_plane: [near(0), near(1), near(2)],
            far_plane: [far(0), far(1), far(2)],
        }
    }

    /// True when the octant test applies.
    #[inline(always)]
    pub fn is_oblique(&self) -> bool {
        !(self.parallel[0] || self.parallel[1] || self.parallel[2])
    }
}

/// The far distance is widened by this fraction of its size so that
/// rounding in the slab test never culls a box the ray touches (pbrt's
/// 2 gamma(3)); by its magnitude, since orthographic rays meet boxes at
/// negative distances.
pub const FAR_SLACK: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

#[inline(always)]
fn min_ps(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

#[inline(always)]
fn max_ps(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

#[inline(always)]
fn finish_scalar(near: [f32; 4], far: [f32; 4], inside: u32) -> ([f32; 4], u32) {
    let mut mask = 0;
    for lane in 0..4 {
        if near[lane] <= far[lane] + far[lane].abs() * FAR_SLACK {
            mask |= 1 << lane;
        }
    }
    (near, mask & inside)
}

/// Entry distance per lane, and a bit mask of the lanes whose box the ray
/// meets within `[tmin, tmax]`. Any ray.
#[inline]
pub fn intersect4_scalar(b: &Boxes4, r: &SlabRay, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
    let mut near = [tmin; 4];
    let mut far = [tmax; 4];
    let mut inside = 0b1111u32;
    for axis in 0..3 {
        let o = r.origin[axis];
        let (lo, hi) = (&b.planes[axis], &b.planes[3 + axis]);
        if r.parallel[axis] {
            for lane in 0..4 {
                if !(lo[lane] <= o && o <= hi[lane]) {
                    inside &= !(1 << lane);
                }
            }
            continue;
        }
        for lane in 0..4 {
            let t0 = (lo[lane] - o) * r.inv_dir[axis];
            let t1 = (hi[lane] - o) * r.inv_dir[axis];
            near[lane] = max_ps(near[lane], min_ps(t0, t1));
            far[lane] = min_ps(far[lane], max_ps(t0, t1));
        }
    }
    finish_scalar(near, far, inside)
}

/// The octant form of [`intersect4_scalar`]; only for oblique rays.
#[inline]
pub fn intersect4_octant_scalar(b: &Boxes4, r: &SlabRay, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
    let mut near = [tmin; 4];
    let mut far = [tmax; 4];
    for axis in 0..3 {
        let o = r.origin[axis];
        let (np, fp) = (&b.planes[r.near_plane[axis]], &b.planes[r.far_plane[axis]]);
        for lane in 0..4 {
            near[lane] = max_ps(near[lane], (np[lane] - o) * r.inv_dir[axis]);
            far[lane] = min_ps(far[lane], (fp[lane] - o) * r.inv_dir[axis]);
        }
    }
    finish_scalar(near, far, 0b1111)
}

#[cfg(target_arch = "x86_64")]
mod sse {
    use super::{Boxes4, FAR_SLACK, SlabRay};
    use std::arch::x86_64::*;

    /// A ray with its components splatted across SSE lanes once, so the
    /// per-node test is loads, subtracts, multiplies and min/max only.
    #[derive(Clone, Copy)]
    pub struct SseRay {
        o: [__m128; 3],
        inv: [__m128; 3],
        near_plane: [usize; 3],
        far_plane: [usize; 3],
        parallel: [bool; 3],
    }

    impl SseRay {
        #[inline(always)]
        pub fn new(r: &SlabRay) -> Self {
            // SAFETY: SSE is part of the x86_64 baseline.
            unsafe {
                SseRay {
                    o: r.origin.map(|v| _mm_set1_ps(v)),
                    inv: r.inv_dir.map(|v| _mm_set1_ps(v)),
                    near_plane: r.near_plane,
                    far_plane: r.far_plane,
                    parallel: r.parallel,
                }
            }
        }

        #[inline(always)]
        unsafe fn finish(near: __m128, far: __m128, inside: __m128) -> ([f32; 4], u32) {
            // SAFETY (caller): SSE baseline.
            unsafe {
                let abs_far = _mm_andnot_ps(_mm_set1_ps(-0.0), far);
                let far = _mm_add_ps(far, _mm_mul_ps(abs_far, _mm_set1_ps(FAR_SLACK)));
                let hit = _mm_and_ps(_mm_cmple_ps(near, far), inside);
                let mask = _mm_movemask_ps(hit) as u32;
                let mut out = [0f32; 4];
                _mm_storeu_ps(out.as_mut_ptr(), near);
                (out, mask)
            }
        }

        /// The octant test; only for oblique rays. Written out per axis so
        /// the ray stays in registers across the whole traversal.
        #[inline(always)]
        pub fn intersect4_octant(&self, b: &Boxes4, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
            // SAFETY: SSE baseline; `planes` rows are 16-byte aligned and the
            // plane indices are below 6.
            unsafe {
                let p = b.planes.as_ptr() as *const f32;
                let [n0, n1, n2] = self.near_plane;
                let [f0, f1, f2] = self.far_plane;
                let [ox, oy, oz] = self.o;
                let [ix, iy, iz] = self.inv;
                let nx = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p.add(4 * n0)), ox), ix);
                let ny = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p.add(4 * n1)), oy), iy);
                let nz = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p.add(4 * n2)), oz), iz);
                let fx = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p.add(4 * f0)), ox), ix);
                let fy = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p.add(4 * f1)), oy), iy);
                let fz = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p.add(4 * f2)), oz), iz);
                // Same order as the scalar loop: start, then x, y, z.
                let near = _mm_max_ps(_mm_max_ps(_mm_max_ps(_mm_set1_ps(tmin), nx), ny), nz);
                let far = _mm_min_ps(_mm_min_ps(_mm_min_ps(_mm_set1_ps(tmax), fx), fy), fz);
                Self::finish(near, far, _mm_castsi128_ps(_mm_set1_epi32(-1)))
            }
        }

        /// The general test, for any ray.
        #[inline(always)]
        pub fn intersect4(&self, b: &Boxes4, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
            // SAFETY: SSE baseline; `planes` rows are 16-byte aligned.
            unsafe {
                let mut near = _mm_set1_ps(tmin);
                let mut far = _mm_set1_ps(tmax);
                let mut inside = _mm_castsi128_ps(_mm_set1_epi32(-1));
                for a in 0..3 {
                    let lo = _mm_load_ps(b.planes[a].as_ptr());
                    let hi = _mm_load_ps(b.planes[3 + a].as_ptr());
                    if self.parallel[a] {
                        let o = self.o[a];
                        inside = _mm_and_ps(inside, _mm_and_ps(_mm_cmple_ps(lo, o), _mm_cmple_ps(o, hi)));
                        continue;
                    }
                    let t0 = _mm_mul_ps(_mm_sub_ps(lo, self.o[a]), self.inv[a]);
                    let t1 = _mm_mul_ps(_mm_sub_ps(hi, self.o[a]), self.inv[a]);
                    // minps/maxps return the second operand when the first
                    // is not smaller/larger: the same as min_ps/max_ps.
                    near = _mm_max_ps(near, _mm_min_ps(t0, t1));
                    far = _mm_min_ps(far, _mm_max_ps(t0, t1));
                }
                Self::finish(near, far, inside)
            }
        }
    }
}

/// The prepared ray the traversal uses: SSE where available, scalar
/// otherwise. Picks the octant form for oblique rays.
#[derive(Clone, Copy)]
pub struct BoxTester {
    #[cfg(target_arch = "x86_64")]
    sse: sse::SseRay,
    #[cfg(not(target_arch = "x86_64"))]
    ray: SlabRay,
    oblique: bool,
}

impl BoxTester {
    #[inline(always)]
    pub fn new(r: &SlabRay) -> Self {
        BoxTester {
            #[cfg(target_arch = "x86_64")]
            sse: sse::SseRay::new(r),
            #[cfg(not(target_arch = "x86_64"))]
            ray: *r,
            oblique: r.is_oblique(),
        }
    }

    #[inline(always)]
    pub fn test(&self, b: &Boxes4, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
        #[cfg(target_arch = "x86_64")]
        {
            if self.oblique {
                self.sse.intersect4_octant(b, tmin, tmax)
            } else {
                self.sse.intersect4(b, tmin, tmax)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            if self.oblique {
                intersect4_octant_scalar(b, &self.ray, tmin, tmax)
            } else {
                intersect4_scalar(b, &self.ray, tmin, tmax)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn boxes() -> impl Strategy<Value = Boxes4> {
        prop::array::uniform4((-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0, 0.0f32..2.0)).prop_map(|lanes| {
            let mut b = Boxes4::default();
            for (l, (x, y, z, s)) in lanes.into_iter().enumerate() {
                for (a, c) in [x, y, z].into_iter().enumerate() {
                    b.planes[a][l] = c;
                    b.planes[3 + a][l] = c + s;
                }
            }
            b
        })
    }

    fn same(a: ([f32; 4], u32), b: ([f32; 4], u32)) -> Result<(), TestCaseError> {
        prop_assert_eq!(a.1, b.1, "masks differ");
        for l in 0..4 {
            if a.1 & (1 << l) != 0 {
                prop_assert!(
                    a.0[l].to_bits() == b.0[l].to_bits(),
                    "lane {} near {} vs {}",
                    l,
                    a.0[l],
                    b.0[l]
                );
            }
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 5000, ..ProptestConfig::default() })]

        /// Every path (general and octant, SIMD and scalar) gives the same
        /// hits and entry distances.
        #[test]
        fn simd_and_scalar_agree(
            b in boxes(),
            o in (-4.0f32..4.0, -4.0f32..4.0, -4.0f32..4.0),
            d in (-1i32..=1, -1i32..=1, -1i32..=1, -1.0f32..1.0),
            tmin in prop_oneof![Just(0.0f32), Just(f32::NEG_INFINITY)],
            tmax in prop_oneof![Just(f32::INFINITY), 0.0f32..10.0],
        ) {
            // Exact zeros and lattice values exercise the face cases.
            let dir = glam::Vec3::new(d.0 as f32, d.1 as f32 * d.3, d.2 as f32 + d.3);
            prop_assume!(dir != glam::Vec3::ZERO);
            let r = SlabRay::new(glam::Vec3::new(o.0, o.1, o.2), dir);
            let reference = intersect4_scalar(&b, &r, tmin, tmax);
            same(reference, BoxTester::new(&r).test(&b, tmin, tmax))?;
            #[cfg(target_arch = "x86_64")]
            same(reference, sse::SseRay::new(&r).intersect4(&b, tmin, tmax))?;
            if r.is_oblique() {
                same(reference, intersect4_octant_scalar(&b, &r, tmin, tmax))?;
                #[cfg(target_arch = "x86_64")]
                same(reference, sse::SseRay::new(&r).intersect4_octant(&b, tmin, tmax))?;
            }
        }
    }

    #[test]
    fn ray_in_a_face_plane_hits() {
        let mut b = Boxes4::default();
        for l in 0..4 {
            for a in 0..3 {
                b.planes[a][l] = 0.0;
                b.planes[3 + a][l] = 1.0;
            }
        }
        let r = SlabRay::new(glam::Vec3::new(-1.0, 0.0, 0.5), glam::Vec3::X);
        assert_eq!(intersect4_scalar(&b, &r, 0.0, f32::INFINITY).1, 0b1111);
        assert_eq!(BoxTester::new(&r).test(&b, 0.0, f32::INFINITY).1, 0b1111);
    }
}
