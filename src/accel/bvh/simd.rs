//! The 4-wide ray/box slab test at the heart of BVH traversal, in SSE on
//! x86_64 and in plain scalar code everywhere else. Both use the same
//! operations in the same order (`min(a, b) = if a < b { a } else { b }`,
//! as `minps` computes it), so they return identical results; a test holds
//! them to it.

/// Four child boxes of a node, structure-of-arrays.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(16))]
pub struct Boxes4 {
    pub min: [[f32; 4]; 3],
    pub max: [[f32; 4]; 3],
}

/// A ray prepared for slab tests: origin, reciprocal direction, and which
/// axes it runs parallel to. A parallel axis is tested as "is the origin
/// inside the slab (faces included)", never through `0 * inf`, so a ray
/// lying in a box face meets that box, exactly as the primitive tests see it.
#[derive(Clone, Copy, Debug)]
pub struct SlabRay {
    pub origin: [f32; 3],
    pub inv_dir: [f32; 3],
    pub parallel: [bool; 3],
}

impl SlabRay {
    pub fn new(origin: glam::Vec3, dir: glam::Vec3) -> Self {
        let d = dir.to_array();
        SlabRay {
            origin: origin.to_array(),
            inv_dir: d.map(|c| if c == 0.0 { 0.0 } else { 1.0 / c }),
            parallel: d.map(|c| c == 0.0),
        }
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

/// Entry distance per lane, and a bit mask of the lanes whose box the ray
/// meets within `[tmin, tmax]`.
#[inline]
pub fn intersect4_scalar(b: &Boxes4, r: &SlabRay, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
    let mut near = [tmin; 4];
    let mut far = [tmax; 4];
    let mut inside = 0b1111u32;
    for axis in 0..3 {
        let o = r.origin[axis];
        if r.parallel[axis] {
            for lane in 0..4 {
                if !(b.min[axis][lane] <= o && o <= b.max[axis][lane]) {
                    inside &= !(1 << lane);
                }
            }
            continue;
        }
        for lane in 0..4 {
            let t0 = (b.min[axis][lane] - o) * r.inv_dir[axis];
            let t1 = (b.max[axis][lane] - o) * r.inv_dir[axis];
            near[lane] = max_ps(near[lane], min_ps(t0, t1));
            far[lane] = min_ps(far[lane], max_ps(t0, t1));
        }
    }
    let mut mask = 0;
    for lane in 0..4 {
        if near[lane] <= far[lane] + far[lane].abs() * FAR_SLACK {
            mask |= 1 << lane;
        }
    }
    (near, mask & inside)
}

#[cfg(target_arch = "x86_64")]
#[inline]
pub fn intersect4_sse(b: &Boxes4, r: &SlabRay, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
    use std::arch::x86_64::*;
    // SAFETY: SSE is part of the x86_64 baseline; the loads read the
    // 16-byte-aligned arrays of `Boxes4`.
    unsafe {
        let mut near = _mm_set1_ps(tmin);
        let mut far = _mm_set1_ps(tmax);
        let mut inside = _mm_castsi128_ps(_mm_set1_epi32(-1));
        for axis in 0..3 {
            let o = _mm_set1_ps(r.origin[axis]);
            let lo = _mm_load_ps(b.min[axis].as_ptr());
            let hi = _mm_load_ps(b.max[axis].as_ptr());
            if r.parallel[axis] {
                inside = _mm_and_ps(inside, _mm_and_ps(_mm_cmple_ps(lo, o), _mm_cmple_ps(o, hi)));
                continue;
            }
            let inv = _mm_set1_ps(r.inv_dir[axis]);
            let t0 = _mm_mul_ps(_mm_sub_ps(lo, o), inv);
            let t1 = _mm_mul_ps(_mm_sub_ps(hi, o), inv);
            // minps/maxps return the second operand when the first is not
            // smaller/larger: the same as min_ps/max_ps above.
            near = _mm_max_ps(near, _mm_min_ps(t0, t1));
            far = _mm_min_ps(far, _mm_max_ps(t0, t1));
        }
        let abs_far = _mm_andnot_ps(_mm_set1_ps(-0.0), far);
        let far = _mm_add_ps(far, _mm_mul_ps(abs_far, _mm_set1_ps(FAR_SLACK)));
        let hit = _mm_and_ps(_mm_cmple_ps(near, far), inside);
        let mask = _mm_movemask_ps(hit) as u32;
        let mut out = [0f32; 4];
        _mm_storeu_ps(out.as_mut_ptr(), near);
        (out, mask)
    }
}

/// The test the traversal uses: SSE where available, scalar otherwise.
#[inline]
pub fn intersect4(b: &Boxes4, r: &SlabRay, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
    #[cfg(target_arch = "x86_64")]
    {
        intersect4_sse(b, r, tmin, tmax)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        intersect4_scalar(b, r, tmin, tmax)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn boxes() -> impl Strategy<Value = Boxes4> {
        prop::array::uniform4((-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0, 0.0f32..2.0)).prop_map(
            |lanes| {
                let mut b = Boxes4::default();
                for (l, (x, y, z, s)) in lanes.into_iter().enumerate() {
                    for (a, c) in [x, y, z].into_iter().enumerate() {
                        b.min[a][l] = c;
                        b.max[a][l] = c + s;
                    }
                }
                b
            },
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 5000, ..ProptestConfig::default() })]

        #[test]
        fn simd_and_scalar_agree(
            b in boxes(),
            o in (-4.0f32..4.0, -4.0f32..4.0, -4.0f32..4.0),
            d in (-1i32..=1, -1i32..=1, -1i32..=1, -1.0f32..1.0),
            tmax in prop_oneof![Just(f32::INFINITY), 0.0f32..10.0],
        ) {
            // Exact zeros and lattice values exercise the face cases.
            let dir = glam::Vec3::new(d.0 as f32, d.1 as f32 * d.3, d.2 as f32 + d.3);
            let r = SlabRay::new(glam::Vec3::new(o.0, o.1, o.2), dir);
            let (ns, ms) = intersect4_scalar(&b, &r, 0.0, tmax);
            let (nv, mv) = intersect4(&b, &r, 0.0, tmax);
            prop_assert_eq!(ms, mv);
            for l in 0..4 {
                prop_assert!(ns[l].to_bits() == nv[l].to_bits(), "lane {} near {} vs {}", l, ns[l], nv[l]);
            }
        }
    }

    #[test]
    fn ray_in_a_face_plane_hits() {
        let mut b = Boxes4::default();
        for l in 0..4 {
            for a in 0..3 {
                b.min[a][l] = 0.0;
                b.max[a][l] = 1.0;
            }
        }
        let r = SlabRay::new(glam::Vec3::new(-1.0, 0.0, 0.5), glam::Vec3::X);
        assert_eq!(intersect4_scalar(&b, &r, 0.0, f32::INFINITY).1, 0b1111);
        assert_eq!(intersect4(&b, &r, 0.0, f32::INFINITY).1, 0b1111);
    }
}
