//! The ray/box slab test at the heart of BVH traversal, for nodes of 4
//! children (SSE, the x86-64 baseline) and 8 children (AVX2, chosen at run
//! time), with plain scalar references for both and for other targets.
//!
//! Two forms:
//! - the *octant* test for rays with no zero direction component (nearly
//!   all): per axis the ray enters through the near face, fixed per ray by
//!   the sign of the direction. The octant is a const parameter, so each of
//!   the eight gets its own traversal loop with the face rows as constants:
//!   a box costs one subtract and one multiply per face and no min/max pairs;
//! - the *general* test, which also handles axis-parallel rays: such an axis
//!   is tested as "is the origin inside the slab, faces included", never
//!   through `0 * inf`.
//!
//! Every path computes the same `(face - origin) * inv_dir` values and
//! combines them with the same operations in the same order
//! (`min(a, b) = if a < b { a } else { b }`, as `minps` computes it), so all
//! return bit-identical results; a property test holds them to it.
//!
//! Unused lanes hold the inverted box (+inf minima, -inf maxima), which
//! every form rejects: the octant form gets an entry of +inf and an exit of
//! -inf; the general form is only used with a parallel axis, whose inside
//! test fails.

use glam::Vec3;

/// `W` child boxes of a node, structure-of-arrays: `planes[axis]` holds the
/// minima along that axis, `planes[3 + axis]` the maxima.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct Boxes<const W: usize> {
    pub planes: [[f32; W]; 6],
}

pub type Boxes4 = Boxes<4>;
pub type Boxes8 = Boxes<8>;

impl<const W: usize> Boxes<W> {
    /// Every lane unused.
    pub const EMPTY: Self = Boxes {
        planes: [
            [f32::INFINITY; W],
            [f32::INFINITY; W],
            [f32::INFINITY; W],
            [f32::NEG_INFINITY; W],
            [f32::NEG_INFINITY; W],
            [f32::NEG_INFINITY; W],
        ],
    };

    pub fn set(&mut self, lane: usize, min: Vec3, max: Vec3) {
        for a in 0..3 {
            self.planes[a][lane] = min[a];
            self.planes[3 + a][lane] = max[a];
        }
    }
}

impl<const W: usize> Default for Boxes<W> {
    fn default() -> Self {
        Self::EMPTY
    }
}

/// A ray prepared for slab tests.
#[derive(Clone, Copy, Debug)]
pub struct SlabRay {
    pub origin: [f32; 3],
    pub inv_dir: [f32; 3],
    pub parallel: [bool; 3],
}

impl SlabRay {
    #[inline(always)]
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        let d = dir.to_array();
        SlabRay {
            origin: origin.to_array(),
            inv_dir: crate::geometry::reciprocal(dir),
            parallel: d.map(|c| c == 0.0),
        }
    }

    /// True when the octant test applies.
    #[inline(always)]
    pub fn is_oblique(&self) -> bool {
        !(self.parallel[0] || self.parallel[1] || self.parallel[2])
    }

    /// Direction sign bits, bit `a` set when negative along axis `a`: the
    /// `SIGNS` parameter of [`OctantTest`].
    #[inline(always)]
    pub fn octant(&self) -> u8 {
        (self.inv_dir[0] < 0.0) as u8 | ((self.inv_dir[1] < 0.0) as u8) << 1 | ((self.inv_dir[2] < 0.0) as u8) << 2
    }
}

/// Row of `planes` holding the face a ray of octant `signs` enters through
/// along `axis` (and, `far`, leaves through).
#[inline(always)]
const fn face_row(signs: u8, axis: usize, far: bool) -> usize {
    let negative = signs & (1 << axis) != 0;
    if negative != far { 3 + axis } else { axis }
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
fn finish_scalar<const W: usize>(near: [f32; W], far: [f32; W], inside: u32) -> ([f32; W], u32) {
    let mut mask = 0;
    for lane in 0..W {
        if near[lane] <= far[lane] + far[lane].abs() * FAR_SLACK {
            mask |= 1 << lane;
        }
    }
    (near, mask & inside)
}

/// Entry distance per lane, and a bit mask of the lanes whose box the ray
/// meets within `[tmin, tmax]`. Any ray. The reference for every other path.
#[inline]
pub fn intersect_scalar<const W: usize>(b: &Boxes<W>, r: &SlabRay, tmin: f32, tmax: f32) -> ([f32; W], u32) {
    let mut near = [tmin; W];
    let mut far = [tmax; W];
    let mut inside = (1u32 << W) - 1;
    for axis in 0..3 {
        let o = r.origin[axis];
        let (lo, hi) = (&b.planes[axis], &b.planes[3 + axis]);
        if r.parallel[axis] {
            for lane in 0..W {
                if !(lo[lane] <= o && o <= hi[lane]) {
                    inside &= !(1 << lane);
                }
            }
            continue;
        }
        for lane in 0..W {
            let t0 = (lo[lane] - o) * r.inv_dir[axis];
            let t1 = (hi[lane] - o) * r.inv_dir[axis];
            near[lane] = max_ps(near[lane], min_ps(t0, t1));
            far[lane] = min_ps(far[lane], max_ps(t0, t1));
        }
    }
    finish_scalar(near, far, inside)
}

/// The octant form of [`intersect_scalar`]; only for oblique rays.
#[inline]
pub fn intersect_octant_scalar<const W: usize>(b: &Boxes<W>, r: &SlabRay, tmin: f32, tmax: f32) -> ([f32; W], u32) {
    let signs = r.octant();
    let mut near = [tmin; W];
    let mut far = [tmax; W];
    for axis in 0..3 {
        let o = r.origin[axis];
        let (np, fp) = (
            &b.planes[face_row(signs, axis, false)],
            &b.planes[face_row(signs, axis, true)],
        );
        for lane in 0..W {
            near[lane] = max_ps(near[lane], (np[lane] - o) * r.inv_dir[axis]);
            far[lane] = min_ps(far[lane], (fp[lane] - o) * r.inv_dir[axis]);
        }
    }
    finish_scalar(near, far, (1u32 << W) - 1)
}

#[cfg(target_arch = "x86_64")]
mod sse {
    use super::{Boxes, FAR_SLACK, face_row};
    use std::arch::x86_64::*;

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

    /// # Safety
    /// SSE (the x86-64 baseline). Meaningful only for an oblique ray of
    /// octant `S`.
    #[inline(always)]
    pub unsafe fn octant<const S: u8>(
        b: &Boxes<4>,
        o: &[f32; 3],
        inv: &[f32; 3],
        tmin: f32,
        tmax: f32,
    ) -> ([f32; 4], u32) {
        // SAFETY (caller): SSE; `Boxes` rows are 16-byte aligned.
        unsafe {
            let ld = |row: usize| _mm_load_ps(b.planes[row].as_ptr());
            let t = |a: usize, far: bool| {
                _mm_mul_ps(
                    _mm_sub_ps(ld(face_row(S, a, far)), _mm_set1_ps(o[a])),
                    _mm_set1_ps(inv[a]),
                )
            };
            // Same order as the scalar loop: start, then x, y, z.
            let near = _mm_max_ps(
                _mm_max_ps(_mm_max_ps(_mm_set1_ps(tmin), t(0, false)), t(1, false)),
                t(2, false),
            );
            let far = _mm_min_ps(
                _mm_min_ps(_mm_min_ps(_mm_set1_ps(tmax), t(0, true)), t(1, true)),
                t(2, true),
            );
            finish(near, far, _mm_castsi128_ps(_mm_set1_epi32(-1)))
        }
    }

    /// # Safety
    /// SSE (the x86-64 baseline).
    #[inline(always)]
    pub unsafe fn general(
        b: &Boxes<4>,
        o: &[f32; 3],
        inv: &[f32; 3],
        parallel: &[bool; 3],
        tmin: f32,
        tmax: f32,
    ) -> ([f32; 4], u32) {
        // SAFETY (caller): SSE; `Boxes` rows are 16-byte aligned.
        unsafe {
            let mut near = _mm_set1_ps(tmin);
            let mut far = _mm_set1_ps(tmax);
            let mut inside = _mm_castsi128_ps(_mm_set1_epi32(-1));
            for a in 0..3 {
                let lo = _mm_load_ps(b.planes[a].as_ptr());
                let hi = _mm_load_ps(b.planes[3 + a].as_ptr());
                let oa = _mm_set1_ps(o[a]);
                if parallel[a] {
                    inside = _mm_and_ps(inside, _mm_and_ps(_mm_cmple_ps(lo, oa), _mm_cmple_ps(oa, hi)));
                    continue;
                }
                let ia = _mm_set1_ps(inv[a]);
                let t0 = _mm_mul_ps(_mm_sub_ps(lo, oa), ia);
                let t1 = _mm_mul_ps(_mm_sub_ps(hi, oa), ia);
                // minps/maxps return the second operand when the first is
                // not smaller/larger: the same as min_ps/max_ps.
                near = _mm_max_ps(near, _mm_min_ps(t0, t1));
                far = _mm_min_ps(far, _mm_max_ps(t0, t1));
            }
            finish(near, far, inside)
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{Boxes, FAR_SLACK, face_row};
    use std::arch::x86_64::*;

    #[inline(always)]
    unsafe fn finish(near: __m256, far: __m256, inside: __m256) -> ([f32; 8], u32) {
        // SAFETY (caller): AVX.
        unsafe {
            let abs_far = _mm256_andnot_ps(_mm256_set1_ps(-0.0), far);
            let far = _mm256_add_ps(far, _mm256_mul_ps(abs_far, _mm256_set1_ps(FAR_SLACK)));
            let hit = _mm256_and_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(near, far), inside);
            let mask = _mm256_movemask_ps(hit) as u32;
            let mut out = [0f32; 8];
            _mm256_storeu_ps(out.as_mut_ptr(), near);
            (out, mask)
        }
    }

    /// # Safety
    /// The CPU must have AVX. Meaningful only for an oblique ray of octant
    /// `S`.
    #[inline(always)]
    pub unsafe fn octant<const S: u8>(
        b: &Boxes<8>,
        o: &[f32; 3],
        inv: &[f32; 3],
        tmin: f32,
        tmax: f32,
    ) -> ([f32; 8], u32) {
        // SAFETY (caller): AVX; `Boxes` rows are 32-byte aligned.
        unsafe {
            let ld = |row: usize| _mm256_load_ps(b.planes[row].as_ptr());
            let t = |a: usize, far: bool| {
                _mm256_mul_ps(
                    _mm256_sub_ps(ld(face_row(S, a, far)), _mm256_set1_ps(o[a])),
                    _mm256_set1_ps(inv[a]),
                )
            };
            let near = _mm256_max_ps(
                _mm256_max_ps(_mm256_max_ps(_mm256_set1_ps(tmin), t(0, false)), t(1, false)),
                t(2, false),
            );
            let far = _mm256_min_ps(
                _mm256_min_ps(_mm256_min_ps(_mm256_set1_ps(tmax), t(0, true)), t(1, true)),
                t(2, true),
            );
            finish(near, far, _mm256_castsi256_ps(_mm256_set1_epi32(-1)))
        }
    }

    /// # Safety
    /// The CPU must have AVX.
    #[inline(always)]
    pub unsafe fn general(
        b: &Boxes<8>,
        o: &[f32; 3],
        inv: &[f32; 3],
        parallel: &[bool; 3],
        tmin: f32,
        tmax: f32,
    ) -> ([f32; 8], u32) {
        // SAFETY (caller): AVX; `Boxes` rows are 32-byte aligned.
        unsafe {
            let mut near = _mm256_set1_ps(tmin);
            let mut far = _mm256_set1_ps(tmax);
            let mut inside = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
            for a in 0..3 {
                let lo = _mm256_load_ps(b.planes[a].as_ptr());
                let hi = _mm256_load_ps(b.planes[3 + a].as_ptr());
                let oa = _mm256_set1_ps(o[a]);
                if parallel[a] {
                    let le_lo = _mm256_cmp_ps::<_CMP_LE_OQ>(lo, oa);
                    let le_hi = _mm256_cmp_ps::<_CMP_LE_OQ>(oa, hi);
                    inside = _mm256_and_ps(inside, _mm256_and_ps(le_lo, le_hi));
                    continue;
                }
                let ia = _mm256_set1_ps(inv[a]);
                let t0 = _mm256_mul_ps(_mm256_sub_ps(lo, oa), ia);
                let t1 = _mm256_mul_ps(_mm256_sub_ps(hi, oa), ia);
                near = _mm256_max_ps(near, _mm256_min_ps(t0, t1));
                far = _mm256_min_ps(far, _mm256_max_ps(t0, t1));
            }
            finish(near, far, inside)
        }
    }
}

/// A ray prepared for one form of the `W`-box test; traversal is generic
/// over it so each form gets its own loop with the ray in registers.
pub trait BoxTest<const W: usize>: Copy {
    /// Entry distance per lane and the mask of lanes whose box the ray
    /// meets within `[tmin, tmax]`; bit-identical to [`intersect_scalar`].
    fn test(&self, b: &Boxes<W>, tmin: f32, tmax: f32) -> ([f32; W], u32);
}

/// The octant test for oblique rays whose direction signs are `SIGNS`
/// (see [`SlabRay::octant`]).
#[derive(Clone, Copy, Debug)]
pub struct OctantTest<const SIGNS: u8> {
    origin: [f32; 3],
    inv_dir: [f32; 3],
}

impl<const SIGNS: u8> OctantTest<SIGNS> {
    /// `r` must be oblique with octant `SIGNS`.
    #[inline(always)]
    pub fn new(r: &SlabRay) -> Self {
        // A wrong octant gives wrong answers, never unsafety.
        debug_assert!(r.is_oblique() && r.octant() == SIGNS, "octant test for the wrong ray");
        OctantTest {
            origin: r.origin,
            inv_dir: r.inv_dir,
        }
    }
}

impl<const SIGNS: u8> BoxTest<4> for OctantTest<SIGNS> {
    #[inline(always)]
    fn test(&self, b: &Boxes<4>, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: SSE baseline.
            unsafe { sse::octant::<SIGNS>(b, &self.origin, &self.inv_dir, tmin, tmax) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let r = SlabRay {
                origin: self.origin,
                inv_dir: self.inv_dir,
                parallel: [false; 3],
            };
            intersect_octant_scalar(b, &r, tmin, tmax)
        }
    }
}

/// The general test, for rays with a zero direction component.
#[derive(Clone, Copy, Debug)]
pub struct GeneralTest {
    ray: SlabRay,
}

impl GeneralTest {
    #[inline(always)]
    pub fn new(r: &SlabRay) -> Self {
        GeneralTest { ray: *r }
    }
}

impl BoxTest<4> for GeneralTest {
    #[inline(always)]
    fn test(&self, b: &Boxes<4>, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
        #[cfg(target_arch = "x86_64")]
        {
            let r = &self.ray;
            // SAFETY: SSE baseline.
            unsafe { sse::general(b, &r.origin, &r.inv_dir, &r.parallel, tmin, tmax) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            intersect_scalar(b, &self.ray, tmin, tmax)
        }
    }
}

/// A box test known to run on a CPU with AVX2, which makes it an 8-wide
/// test: only an `unsafe` promise can build one.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx2<T>(T);

#[cfg(target_arch = "x86_64")]
impl<T> Avx2<T> {
    /// # Safety
    /// The CPU must support AVX2.
    #[inline(always)]
    pub unsafe fn new(test: T) -> Self {
        Avx2(test)
    }
}

#[cfg(target_arch = "x86_64")]
impl<const SIGNS: u8> BoxTest<8> for Avx2<OctantTest<SIGNS>> {
    #[inline(always)]
    fn test(&self, b: &Boxes<8>, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        // SAFETY: `Avx2::new`'s promise.
        unsafe { avx::octant::<SIGNS>(b, &self.0.origin, &self.0.inv_dir, tmin, tmax) }
    }
}

#[cfg(target_arch = "x86_64")]
impl BoxTest<8> for Avx2<GeneralTest> {
    #[inline(always)]
    fn test(&self, b: &Boxes<8>, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        let r = &self.0.ray;
        // SAFETY: `Avx2::new`'s promise.
        unsafe { avx::general(b, &r.origin, &r.inv_dir, &r.parallel, tmin, tmax) }
    }
}

/// Runs `$body` with `$t` bound to the box test that fits the slab ray:
/// one of the eight fixed-octant tests for oblique rays, the general test
/// otherwise. Each binding compiles its own copy of `$body`.
macro_rules! with_box_test {
    ($slab:expr, |$t:ident| $body:expr) => {{
        use $crate::accel::bvh::{GeneralTest, OctantTest};
        let slab = $slab;
        if slab.is_oblique() {
            match slab.octant() {
                0 => {
                    let $t = OctantTest::<0>::new(&slab);
                    $body
                }
                1 => {
                    let $t = OctantTest::<1>::new(&slab);
                    $body
                }
                2 => {
                    let $t = OctantTest::<2>::new(&slab);
                    $body
                }
                3 => {
                    let $t = OctantTest::<3>::new(&slab);
                    $body
                }
                4 => {
                    let $t = OctantTest::<4>::new(&slab);
                    $body
                }
                5 => {
                    let $t = OctantTest::<5>::new(&slab);
                    $body
                }
                6 => {
                    let $t = OctantTest::<6>::new(&slab);
                    $body
                }
                _ => {
                    let $t = OctantTest::<7>::new(&slab);
                    $body
                }
            }
        } else {
            let $t = GeneralTest::new(&slab);
            $body
        }
    }};
}
pub(crate) use with_box_test;

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn boxes<const W: usize>() -> impl Strategy<Value = Boxes<W>> {
        prop::collection::vec(
            prop_oneof![
                4 => (-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0, 0.0f32..2.0).prop_map(Some),
                1 => Just(None),
            ],
            W,
        )
        .prop_map(|lanes| {
            let mut b = Boxes::<W>::EMPTY;
            for (l, lane) in lanes.into_iter().enumerate() {
                if let Some((x, y, z, s)) = lane {
                    let min = Vec3::new(x, y, z);
                    b.set(l, min, min + s);
                }
            }
            b
        })
    }

    fn same<const W: usize>(a: ([f32; W], u32), b: ([f32; W], u32)) -> Result<(), TestCaseError> {
        prop_assert_eq!(a.1, b.1, "masks differ");
        for l in 0..W {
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

    /// Lanes holding a box (not the inverted filler).
    fn used<const W: usize>(b: &Boxes<W>) -> u32 {
        (0..W)
            .filter(|&l| b.planes[0][l] <= b.planes[3][l])
            .fold(0, |m, l| m | 1 << l)
    }

    /// The forms the traversal uses for this ray (general for rays with a
    /// parallel axis, octant otherwise), SIMD and scalar, agree on every
    /// lane; the general form also agrees with the octant form on every
    /// used lane of an oblique ray (on filler lanes only the form the
    /// traversal runs need reject).
    fn forms_agree<const W: usize>(
        b: &Boxes<W>,
        r: &SlabRay,
        simd: &[([f32; W], u32)],
        tmin: f32,
        tmax: f32,
    ) -> Result<(), TestCaseError> {
        let general = intersect_scalar(b, r, tmin, tmax);
        if r.is_oblique() {
            let octant = intersect_octant_scalar(b, r, tmin, tmax);
            prop_assert_eq!(octant.1 & !used(b), 0, "filler lane hit");
            let u = used(b);
            same((general.0, general.1 & u), (octant.0, octant.1 & u))?;
            for &f in simd {
                same(octant, f)?;
            }
        } else {
            prop_assert_eq!(general.1 & !used(b), 0, "filler lane hit");
            for &f in simd {
                same(general, f)?;
            }
        }
        Ok(())
    }

    /// Every SIMD form for `W = 4`, and for `W = 8` where the CPU has AVX2.
    fn all_forms_agree(b4: &Boxes<4>, b8: &Boxes<8>, r: &SlabRay, tmin: f32, tmax: f32) -> Result<(), TestCaseError> {
        let mut forms4 = Vec::new();
        #[allow(unused_mut)]
        let mut forms8: Vec<([f32; 8], u32)> = Vec::new();
        with_box_test!(*r, |t| forms4.push(t.test(b4, tmin, tmax)));
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 detected.
            with_box_test!(*r, |t| forms8.push(unsafe { Avx2::new(t) }.test(b8, tmin, tmax)));
            forms8.push(unsafe { Avx2::new(GeneralTest::new(r)) }.test(b8, tmin, tmax));
        }
        let u4 = used(b4);
        let general4 = GeneralTest::new(r).test(b4, tmin, tmax);
        forms_agree(b4, r, &forms4, tmin, tmax)?;
        let reference = intersect_scalar(b4, r, tmin, tmax);
        same((reference.0, reference.1 & u4), (general4.0, general4.1 & u4))?;
        let (general8, rest8) = match forms8.split_last() {
            Some((g, rest)) => (Some(*g), rest),
            None => (None, &forms8[..]),
        };
        forms_agree(b8, r, rest8, tmin, tmax)?;
        if let Some(g) = general8 {
            let u8_ = used(b8);
            let reference = intersect_scalar(b8, r, tmin, tmax);
            same((reference.0, reference.1 & u8_), (g.0, g.1 & u8_))?;
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 5000, ..ProptestConfig::default() })]

        /// Every path (general and octant, SIMD and scalar, 4 and 8 wide)
        /// gives the same hits and entry distances, unused lanes included.
        #[test]
        fn simd_and_scalar_agree(
            b4 in boxes::<4>(),
            b8 in boxes::<8>(),
            o in (-4.0f32..4.0, -4.0f32..4.0, -4.0f32..4.0),
            d in (-1i32..=1, -1i32..=1, -1i32..=1, -1.0f32..1.0),
            tmin in prop_oneof![Just(0.0f32), Just(f32::NEG_INFINITY)],
            tmax in prop_oneof![Just(f32::INFINITY), 0.0f32..10.0],
        ) {
            // Exact zeros and lattice values exercise the face cases.
            let dir = Vec3::new(d.0 as f32, d.1 as f32 * d.3, d.2 as f32 + d.3);
            prop_assume!(dir != Vec3::ZERO);
            let r = SlabRay::new(Vec3::new(o.0, o.1, o.2), dir);
            all_forms_agree(&b4, &b8, &r, tmin, tmax)?;
        }
    }

    #[test]
    fn ray_in_a_face_plane_hits_and_unused_lanes_never_do() {
        let mut b = Boxes4::EMPTY;
        for l in 0..3 {
            b.set(l, Vec3::ZERO, Vec3::ONE);
        }
        let r = SlabRay::new(Vec3::new(-1.0, 0.0, 0.5), Vec3::X);
        assert_eq!(intersect_scalar(&b, &r, 0.0, f32::INFINITY).1, 0b0111);
        assert_eq!(GeneralTest::new(&r).test(&b, 0.0, f32::INFINITY).1, 0b0111);
        let oblique = SlabRay::new(Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.1, 1.2));
        with_box_test!(oblique, |t| assert_eq!(
            t.test(&b, f32::NEG_INFINITY, f32::INFINITY).1,
            0b0111
        ));
    }
}
