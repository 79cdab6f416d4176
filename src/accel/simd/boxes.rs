//! The ray/box slab test at the heart of BVH traversal, for nodes of 4
//! children (SSE, the x86-64 baseline) and 8 children (AVX2, chosen at run
//! time), with plain scalar references for both and for other targets.
//!
//! Two forms:
//! - the *octant* test for rays with no zero direction component (and a
//!   finite reciprocal) whose interval does not start behind the origin
//!   (nearly all): per axis the ray enters through the near face, fixed per
//!   ray by the sign of the direction. The octant is a const parameter, so
//!   each of the eight gets its own traversal loop with the face rows as
//!   constants: a box costs one subtract and one multiply per face and no
//!   min/max pairs. The far faces are scaled by a reciprocal made larger by
//!   the rounding margin ([`SlabRay::inv_far`]), so the widening costs
//!   nothing per box; that widens only exits in front of the origin, which
//!   is all a ray with `tmin >= 0` can meet. The entry and exit are combined
//!   as two-level trees (`max(max(x, y), max(z, tmin))`): the node test is
//!   the critical path of a traversal, each level of the chain a few cycles
//!   per node. The trees and the final compare treat the floats' bits as
//!   signed integers (as Embree's AVX2 kernels do: an integer max is one
//!   cycle, a float max four). That orders
//!   floats as floats when no operand is `-0` or NaN and the result is not
//!   negative, which the form arranges: `tmin` below zero counts as `+0`
//!   (see [`SlabRay::takes_octant_test`]), a reciprocal must be finite,
//!   box planes and the origin hold no `-0` ([`Boxes::set`]), and each
//!   face distance is computed with a positive factor (`(origin - face) *
//!   |inv|` where the direction is negative, the same value as `(face -
//!   origin) * inv`), so a face through the origin gives `+0`. The one
//!   case left is an exit distance so small that it rounds to `-0` (a box
//!   ending behind the origin by less than half the smallest subnormal),
//!   which the integer compare rejects (the box is behind the ray), and
//!   the SSE2 path may accept (see `kernels::combine`);
//! - the *general* test, for every other ray (a zero direction component,
//!   or `tmin < 0` as orthographic eye rays have): a parallel axis is tested
//!   as "is the origin inside the slab, faces included", never through
//!   `0 * inf`, and the exit is widened by its own magnitude, which is right
//!   for either sign.
//!
//! Both forms compute the same entry distances (`(face - origin) * inv_dir`),
//! up to the sign of a zero, except that the octant form's entry is never
//! below `+0`. Within a form, every path (SSE, AVX, scalar) combines them
//! with the same operations in the same order (the general form's `min(a,
//! b) = if a < b { a } else { b }`, as `minps` computes it; the octant
//! form's integer `max` and `min`, for which the SSE2 path's float ones
//! give the same results but in the one case above, see `kernels::combine`), so
//! all return bit-identical results;
//! the octant form accepts every box the general form accepts. A property
//! test holds them to both.
//!
//! One exception: the 8-wide octant test of the single-ray walks is
//! *fused* ([`Avx2`] with `FUSED`, where the CPU has FMA): one fused
//! multiply-add per face against `origin * |inv|` made once per ray and
//! rounded past the exact product (see `OctantRay::near_offset`), which
//! shortens the dependent chain of every node test. Its
//! entries differ from the two-step form's by roundings; it is held bit
//! for bit to its own scalar reference (`octant_fused_scalar`, with
//! `f32::mul_add`) and, like the octant form, must accept every box the
//! general form accepts. The paired walk keeps the two-step form.
//!
//! Unused lanes hold the inverted box (+inf minima, -inf maxima), which
//! every form rejects: the octant form gets an entry of +inf and an exit of
//! -inf; the general form checks that the box is not inverted.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::{__m128, __m256};

use glam::{Vec3, Vec3A};

/// `W` child boxes of a node, structure-of-arrays: `planes[axis]` holds the
/// minima along that axis, `planes[3 + axis]` the maxima.
///
/// 16-byte aligned, as the SSE test's loads need. The AVX test's aligned
/// loads need 32 for 8-wide rows, which a node gives them (its boxes sit at
/// byte 32 of a 64-byte aligned node) and [`Aligned`] gives a box set of its
/// own; [`Avx2::new`] asks for it. (With unaligned loads LLVM cannot fold
/// a row into the arithmetic as one operand. A type aligned to 32 would
/// leave no room for a 4-wide node's leaf hints in its two lines.)
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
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

    /// Stores `-0` as `+0` (adding `+0` does that and changes no other
    /// value): the octant test needs planes without `-0`.
    pub fn set(&mut self, lane: usize, min: Vec3, max: Vec3) {
        for a in 0..3 {
            self.planes[a][lane] = min[a] + 0.0;
            self.planes[3 + a][lane] = max[a] + 0.0;
        }
    }
}

impl<const W: usize> Default for Boxes<W> {
    fn default() -> Self {
        Self::EMPTY
    }
}

/// A value at a 32-byte boundary: an 8-wide [`Boxes`] of its own, for the
/// AVX test (see [`Avx2::new`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct Aligned<T>(pub T);

/// A ray prepared for slab tests.
#[derive(Clone, Copy, Debug)]
pub struct SlabRay {
    pub origin: [f32; 3],
    pub inv_dir: [f32; 3],
    /// `inv_dir` made larger in magnitude by [`FAR_SCALE`]: an exit distance
    /// in front of the origin computed with it is at least the exit the
    /// general test widens by [`FAR_SLACK`].
    pub inv_far: [f32; 3],
    pub parallel: [bool; 3],
    /// [`SlabRay::is_oblique`], decided once (per ray, with the rest).
    oblique: bool,
    /// [`SlabRay::octant`].
    signs: u8,
}

impl SlabRay {
    #[inline(always)]
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        // Three lanes at once: for a ray that misses the scene this setup
        // is much of its work.
        let zero = Vec3A::from(dir).cmpeq(Vec3A::ZERO);
        let inv = Vec3A::from_array(crate::geometry::reciprocal(dir));
        let inv_far = inv * FAR_SCALE;
        let parallel = zero.bitmask();
        SlabRay {
            origin: origin.to_array(),
            inv_dir: inv.to_array(),
            inv_far: inv_far.to_array(),
            parallel: [0, 1, 2].map(|a| parallel & (1 << a) != 0),
            oblique: parallel == 0 && inv_far.abs().cmplt(Vec3A::INFINITY).all(),
            signs: inv.cmplt(Vec3A::ZERO).bitmask() as u8,
        }
    }

    /// [`SlabRay::new`] for `ray`, read as two whole words
    /// ([`Ray::read_whole`]).
    #[inline(always)]
    pub fn of(ray: &crate::geometry::Ray) -> Self {
        let ray = ray.read_whole();
        SlabRay::new(ray.origin(), ray.direction())
    }

    /// True when the octant test applies to this ray over an interval
    /// starting at `tmin`: no zero direction component, and no part of the
    /// interval behind the origin (where the octant test's widening of the
    /// exit would narrow it instead). `tmin` within the smallest normal
    /// float of zero counts as zero: the bench starts its intervals one
    /// subnormal below Embree's `tnear = 0`.
    #[inline(always)]
    pub fn takes_octant_test(&self, tmin: f32) -> bool {
        self.is_oblique() && tmin > -f32::MIN_POSITIVE
    }

    /// True when the octant test applies: no zero direction component, and
    /// no component so small that its reciprocal (or the far face's
    /// widened one) is infinite, where a face through the origin would
    /// give `0 * inf = NaN`, which the integer compares do not order as a
    /// float compare does. Those rays take the general test.
    #[inline(always)]
    pub fn is_oblique(&self) -> bool {
        self.oblique
    }

    /// Direction sign bits, bit `a` set when negative along axis `a`: the
    /// `SIGNS` parameter of [`OctantTest`].
    #[inline(always)]
    pub fn octant(&self) -> u8 {
        self.signs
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

/// The octant test's far-face scale: twice [`FAR_SLACK`] past one, which
/// covers the slack and the three extra roundings (of the scaled
/// reciprocal, and of the product against the general test's sum), so the
/// octant form accepts every box the general form does.
pub const FAR_SCALE: f32 = 1.0 + 2.0 * FAR_SLACK;

/// The fused octant test's far-face scale (see [`OctantRay::near_offset`]):
/// twice [`FAR_SCALE`]'s margin, because a fused entry may come out an
/// ulp past the two-step one the general test computes.
pub const FUSED_FAR_SCALE: f32 = 1.0 + 4.0 * FAR_SLACK;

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
    // Filler lanes (inverted boxes) out, whatever the ray.
    let mut inside = (0..W)
        .filter(|&l| b.planes[0][l] <= b.planes[3][l])
        .fold(0, |m, l| m | 1 << l);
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

/// `max` of two floats compared as signed integers (`vpmaxsd`).
#[inline(always)]
fn max_bits(a: f32, b: f32) -> f32 {
    if (a.to_bits() as i32) > (b.to_bits() as i32) {
        a
    } else {
        b
    }
}

/// `min` of two floats compared as signed integers (`vpminsd`).
#[inline(always)]
fn min_bits(a: f32, b: f32) -> f32 {
    if (a.to_bits() as i32) < (b.to_bits() as i32) {
        a
    } else {
        b
    }
}

/// The octant test's start of interval: `tmin`, or `+0` for any `tmin`
/// not above zero (the form only takes intervals starting within a
/// subnormal of zero or later).
#[inline(always)]
fn octant_tmin(tmin: f32) -> f32 {
    if tmin > 0.0 { tmin } else { 0.0 }
}

/// The octant form of [`intersect_scalar`]; only for oblique rays.
#[inline]
pub fn intersect_octant_scalar<const W: usize>(b: &Boxes<W>, r: &SlabRay, tmin: f32, tmax: f32) -> ([f32; W], u32) {
    octant_scalar(b, &OctantRay::new(r), r.octant(), tmin, tmax)
}

/// [`intersect_octant_scalar`] for a prepared ray of octant `signs`.
#[inline]
fn octant_scalar<const W: usize>(b: &Boxes<W>, test: &OctantRay, signs: u8, tmin: f32, tmax: f32) -> ([f32; W], u32) {
    let tmin = octant_tmin(tmin);
    let tmax = widen_far(tmax);
    let mut near = [tmin; W];
    let mut mask = 0;
    for (lane, entry) in near.iter_mut().enumerate() {
        let t = |axis: usize, far: bool| {
            let plane = b.planes[face_row(signs, axis, far)][lane];
            let scale = if far { test.far_scale[axis] } else { test.scale[axis] };
            if signs & (1 << axis) != 0 {
                (test.origin[axis] - plane) * scale
            } else {
                (plane - test.origin[axis]) * scale
            }
        };
        *entry = max_bits(max_bits(t(0, false), t(1, false)), max_bits(t(2, false), tmin));
        let far = min_bits(min_bits(t(0, true), t(1, true)), min_bits(t(2, true), tmax));
        if entry.to_bits() as i32 <= far.to_bits() as i32 {
            mask |= 1 << lane;
        }
    }
    (near, mask)
}

/// A ray as the octant form uses it: the origin without `-0`, and the
/// reciprocals' magnitudes (the sign is the octant's, a constant of the
/// loop).
#[derive(Clone, Copy, Debug)]
struct OctantRay {
    origin: [f32; 3],
    scale: [f32; 3],
    far_scale: [f32; 3],
    /// The fused form (the 8-wide test, where the CPU has FMA) computes a
    /// face's distance as one fused multiply-add, `face * scale - origin *
    /// scale` (or its negation where the direction is negative), with the
    /// product `origin * scale` made once per ray. Rounded to nearest, that
    /// product could move a face by an ulp of itself, not of the distance;
    /// so it is rounded towards a later face where the distance is an
    /// entry (here) and an earlier one where it is an exit
    /// ([`OctantRay::far_offset`]), and each distance is then no later
    /// (entry) or earlier (exit) than the two-step one's exact value
    /// rounded once: inside the bounds the far scale already covers.
    near_offset: [f32; 3],
    /// `origin * fused_far_scale`, rounded towards an earlier exit.
    far_offset: [f32; 3],
    /// `|inv_dir|` times [`FUSED_FAR_SCALE`].
    fused_far_scale: [f32; 3],
}

/// `a * b` rounded to nearest and moved by a margin (four of its ulps and
/// the smallest normal float) past the exact product: above it when `up`
/// is `+1`, below it when `-1`. Branch-free, as a ray's octant is a coin
/// toss to the branch predictor; the smallest normal keeps a zero product
/// off the subnormals, which would cost x86 a microcode assist in every
/// node test.
#[inline(always)]
fn product_past(a: Vec3A, b: Vec3A, up: Vec3A) -> Vec3A {
    let p = a * b;
    p + up * (p.abs() * (4.0 * f32::EPSILON) + f32::MIN_POSITIVE)
}

impl OctantRay {
    #[inline(always)]
    fn new(r: &SlabRay) -> Self {
        // Three axes at once, as in `SlabRay::new`.
        let origin = Vec3A::from_array(r.origin) + 0.0;
        let inv = Vec3A::from_array(r.inv_dir);
        let scale = inv.abs();
        let fused_far_scale = scale * FUSED_FAR_SCALE;
        // Where the direction is positive the distance is `face * s -
        // offset`, so a larger offset is an earlier face; where it is
        // negative, `offset - face * s`, the other way round.
        let up = Vec3A::ONE.copysign(inv);
        OctantRay {
            origin: origin.to_array(),
            scale: scale.to_array(),
            far_scale: Vec3A::from_array(r.inv_far).abs().to_array(),
            near_offset: product_past(origin, scale, up).to_array(),
            far_offset: product_past(origin, fused_far_scale, -up).to_array(),
            fused_far_scale: fused_far_scale.to_array(),
        }
    }
}

/// The fused octant form computed lane by lane with [`f32::mul_add`] (one
/// rounding, as the FMA instructions): the reference the 8-wide test is
/// held to bit for bit.
#[cfg(test)]
fn octant_fused_scalar<const W: usize>(b: &Boxes<W>, r: &SlabRay, tmin: f32, tmax: f32) -> ([f32; W], u32) {
    let (test, signs) = (OctantRay::new(r), r.octant());
    let tmin = octant_tmin(tmin);
    let tmax = widen_far(tmax);
    let mut near = [tmin; W];
    let mut mask = 0;
    for (lane, entry) in near.iter_mut().enumerate() {
        let t = |axis: usize, far: bool| {
            let plane = b.planes[face_row(signs, axis, far)][lane];
            let (scale, offset) = if far {
                (test.fused_far_scale[axis], test.far_offset[axis])
            } else {
                (test.scale[axis], test.near_offset[axis])
            };
            if signs & (1 << axis) != 0 {
                (-plane).mul_add(scale, offset)
            } else {
                plane.mul_add(scale, -offset)
            }
        };
        *entry = max_bits(max_bits(t(0, false), t(1, false)), max_bits(t(2, false), tmin));
        let far = min_bits(min_bits(t(0, true), t(1, true)), min_bits(t(2, true), tmax));
        if entry.to_bits() as i32 <= far.to_bits() as i32 {
            mask |= 1 << lane;
        }
    }
    (near, mask)
}

/// `t` widened by [`FAR_SLACK`] of its magnitude: the general test's exit.
#[inline(always)]
fn widen_far(t: f32) -> f32 {
    t + t.abs() * FAR_SLACK
}

/// The box tests written once over [`Lanes`], for four boxes (SSE) and
/// eight (AVX2).
#[cfg(target_arch = "x86_64")]
mod kernels {
    use super::{Boxes, FAR_SLACK, OctantRay, SlabRay, face_row};
    use crate::accel::simd::lanes::Lanes;
    use std::arch::x86_64::*;

    /// The rows of an 8-wide set on the 32-byte boundary the aligned loads
    /// need (`Avx2::new`'s promise), checked in debug builds.
    #[inline(always)]
    fn debug_assert_aligned<const W: usize, L: Lanes>(b: &Boxes<W>) {
        debug_assert_eq!(W, L::WIDTH);
        debug_assert!(
            (b as *const Boxes<W>).addr().is_multiple_of(4 * W),
            "{W}-wide boxes off a {}-byte boundary",
            4 * W
        );
    }

    /// The entries, and the mask of lanes whose (widened) exit is not
    /// before their entry and which `inside` keeps.
    #[inline(always)]
    unsafe fn finish<const W: usize, L: Lanes>(near: L, far: L, inside: L) -> ([f32; W], u32) {
        // SAFETY (caller): the width's features.
        unsafe {
            let abs_far = L::splat(-0.0).and_not(far);
            let far = far.add(abs_far.mul(L::splat(FAR_SLACK)));
            let hit = near.le(far).and(inside);
            let mut out = [0f32; W];
            near.store(&mut out);
            (out, hit.mask())
        }
    }

    /// The general form: any ray, any interval.
    ///
    /// # Safety
    /// The width's CPU features; `b` aligned to the width (a node's boxes
    /// are, and [`super::Aligned`] ones).
    #[inline(always)]
    pub unsafe fn general<const W: usize, L: Lanes>(
        b: &Boxes<W>,
        r: &SlabRay,
        tmin: f32,
        tmax: f32,
    ) -> ([f32; W], u32) {
        debug_assert_aligned::<W, L>(b);
        // SAFETY (caller): as above.
        unsafe {
            let row = |k: usize| L::load(b.planes[k].as_ptr());
            let mut near = L::splat(tmin);
            let mut far = L::splat(tmax);
            let mut inside = row(0).le(row(3));
            for a in 0..3 {
                let (lo, hi) = (row(a), row(3 + a));
                let oa = L::splat(r.origin[a]);
                if r.parallel[a] {
                    inside = inside.and(lo.le(oa).and(oa.le(hi)));
                    continue;
                }
                let ia = L::splat(r.inv_dir[a]);
                let t0 = lo.sub(oa).mul(ia);
                let t1 = hi.sub(oa).mul(ia);
                // `min` and `max` return the second operand when the first
                // is not smaller or larger: the scalar reference's min_ps
                // and max_ps.
                near = near.max(t0.min(t1));
                far = far.min(t0.max(t1));
            }
            finish::<W, L>(near, far, inside)
        }
    }

    /// The octant forms' combination of face distances `t(axis, far)`:
    /// entry and exit as two-level trees of [`Lanes::max_bits`] and
    /// [`Lanes::min_bits`], and the compare as integers.
    ///
    /// With four lanes (SSE2, no integer max or min) the trees take the
    /// float max and min, which give the same verdict and entry. The entry
    /// tree ends in `tmin >= +0`, so its result is that or a larger
    /// operand, as the integer tree's is (`-0` loses in both). The exit
    /// trees differ only where an operand is negative or `-0`, and then
    /// both results are, and the integer compare rejects them; except that
    /// `minps` may return `+0` for a pair `-0`, `+0`: an exit that
    /// underflowed to `-0` (the module's one case left) beside an exit of
    /// exactly `+0`, where the 4-wide path accepts the box.
    #[inline(always)]
    unsafe fn combine<const W: usize, L: Lanes>(t: impl Fn(usize, bool) -> L, tmin: f32, tmax: f32) -> ([f32; W], u32) {
        // SAFETY (caller): the width's features.
        unsafe {
            let near = t(0, false)
                .max_bits(t(1, false))
                .max_bits(t(2, false).max_bits(L::splat(tmin)));
            let far = t(0, true)
                .min_bits(t(1, true))
                .min_bits(t(2, true).min_bits(L::splat(tmax)));
            let beyond = near.gt_bits(far);
            let mut out = [0f32; W];
            near.store(&mut out);
            (out, !beyond.mask() & ((1 << W) - 1))
        }
    }

    /// The two-step octant form: a subtract and a multiply per face, bit
    /// for bit the scalar reference (`octant_scalar`).
    ///
    /// # Safety
    /// As [`general`]. Meaningful only for an oblique ray of octant `S`
    /// (see [`SlabRay::takes_octant_test`]); `tmin` already clamped, `tmax`
    /// already widened.
    #[inline(always)]
    pub unsafe fn octant<const W: usize, L: Lanes, const S: u8>(
        b: &Boxes<W>,
        r: &OctantRay,
        tmin: f32,
        tmax: f32,
    ) -> ([f32; W], u32) {
        debug_assert_aligned::<W, L>(b);
        // SAFETY (caller): as above.
        unsafe {
            let t = |a: usize, far: bool| {
                let scale = L::splat(if far { r.far_scale[a] } else { r.scale[a] });
                let (plane, o) = (L::load(b.planes[face_row(S, a, far)].as_ptr()), L::splat(r.origin[a]));
                if S & (1 << a) != 0 {
                    o.sub(plane).mul(scale)
                } else {
                    plane.sub(o).mul(scale)
                }
            };
            combine::<W, L>(t, tmin, tmax)
        }
    }

    /// The fused octant form (see [`OctantRay::near_offset`]): one FMA per
    /// face instead of a subtract and a multiply, which shortens each node
    /// test's dependent chain.
    ///
    /// # Safety
    /// AVX2 and FMA; otherwise as [`octant`].
    #[inline(always)]
    pub unsafe fn octant_fused<const S: u8>(b: &Boxes<8>, r: &OctantRay, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        debug_assert_aligned::<8, __m256>(b);
        // SAFETY (caller): AVX2 and FMA; the rows 32-byte aligned.
        unsafe {
            let t = |a: usize, far: bool| {
                let (scale, offset) = if far {
                    (r.fused_far_scale[a], r.far_offset[a])
                } else {
                    (r.scale[a], r.near_offset[a])
                };
                let plane = _mm256_load_ps(b.planes[face_row(S, a, far)].as_ptr());
                let (scale, offset) = (_mm256_set1_ps(scale), _mm256_set1_ps(offset));
                if S & (1 << a) != 0 {
                    _mm256_fnmadd_ps(plane, scale, offset)
                } else {
                    _mm256_fmsub_ps(plane, scale, offset)
                }
            };
            combine::<8, __m256>(t, tmin, tmax)
        }
    }
}

/// A ray prepared for one form of the `W`-box test; traversal is generic
/// over it so each form gets its own loop with the ray in registers.
pub trait BoxTest<const W: usize>: Copy {
    /// Entry distance per lane and the mask of lanes whose box the ray
    /// meets within `[tmin, tmax]`; bit-identical to [`intersect_scalar`].
    fn test(&self, b: &Boxes<W>, tmin: f32, tmax: f32) -> ([f32; W], u32);

    /// The same form of test for another ray, which must fit it (for the
    /// octant form: be oblique, of the same octant, over the same kind of
    /// interval).
    fn same_form(&self, r: &SlabRay) -> Self;
}

/// The octant test for oblique rays whose direction signs are `SIGNS`
/// (see [`SlabRay::octant`]).
#[derive(Clone, Copy, Debug)]
pub struct OctantTest<const SIGNS: u8> {
    ray: OctantRay,
}

impl<const SIGNS: u8> OctantTest<SIGNS> {
    /// `r` must be oblique with octant `SIGNS`, and the test is only used
    /// with a `tmin` for which [`SlabRay::takes_octant_test`] holds.
    #[inline(always)]
    pub fn new(r: &SlabRay) -> Self {
        // A wrong octant gives wrong answers, never unsafety.
        debug_assert!(r.is_oblique() && r.octant() == SIGNS, "octant test for the wrong ray");
        OctantTest { ray: OctantRay::new(r) }
    }
}

impl<const SIGNS: u8> BoxTest<4> for OctantTest<SIGNS> {
    #[inline(always)]
    fn test(&self, b: &Boxes<4>, tmin: f32, tmax: f32) -> ([f32; 4], u32) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: SSE2 baseline; `Boxes` rows are 16-byte aligned.
            unsafe { kernels::octant::<4, __m128, SIGNS>(b, &self.ray, octant_tmin(tmin), widen_far(tmax)) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            octant_scalar(b, &self.ray, SIGNS, tmin, tmax)
        }
    }

    #[inline(always)]
    fn same_form(&self, r: &SlabRay) -> Self {
        OctantTest::new(r)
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
            // SAFETY: SSE baseline; `Boxes` rows are 16-byte aligned.
            unsafe { kernels::general::<4, __m128>(b, &self.ray, tmin, tmax) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            intersect_scalar(b, &self.ray, tmin, tmax)
        }
    }

    #[inline(always)]
    fn same_form(&self, r: &SlabRay) -> Self {
        GeneralTest::new(r)
    }
}

/// A box test known to run on a CPU with AVX2 and FMA, which makes it an
/// 8-wide test: only an `unsafe` promise can build one. `FUSED`: the
/// octant form's fused multiply-adds (the single-ray walks), or its two
/// steps per face (the paired walk, see `kernels::octant`).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx2<T, const FUSED: bool = true>(T);

#[cfg(target_arch = "x86_64")]
impl<T, const FUSED: bool> Avx2<T, FUSED> {
    /// # Safety
    /// The CPU must support AVX2 and FMA, and every box set the test is
    /// given must be 32-byte aligned (a node's is; one of its own, in
    /// [`Aligned`]).
    #[inline(always)]
    pub unsafe fn new(test: T) -> Self {
        Avx2(test)
    }
}

#[cfg(target_arch = "x86_64")]
impl<const SIGNS: u8, const FUSED: bool> BoxTest<8> for Avx2<OctantTest<SIGNS>, FUSED> {
    #[inline(always)]
    fn test(&self, b: &Boxes<8>, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        let (tmin, tmax) = (octant_tmin(tmin), widen_far(tmax));
        // SAFETY: `Avx2::new`'s promise.
        unsafe {
            if FUSED {
                kernels::octant_fused::<SIGNS>(b, &self.0.ray, tmin, tmax)
            } else {
                kernels::octant::<8, __m256, SIGNS>(b, &self.0.ray, tmin, tmax)
            }
        }
    }

    #[inline(always)]
    fn same_form(&self, r: &SlabRay) -> Self {
        Avx2(OctantTest::new(r))
    }
}

#[cfg(target_arch = "x86_64")]
impl<const FUSED: bool> BoxTest<8> for Avx2<GeneralTest, FUSED> {
    #[inline(always)]
    fn test(&self, b: &Boxes<8>, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        // SAFETY: `Avx2::new`'s promise.
        unsafe { kernels::general::<8, __m256>(b, &self.0.ray, tmin, tmax) }
    }

    #[inline(always)]
    fn same_form(&self, r: &SlabRay) -> Self {
        Avx2(GeneralTest::new(r))
    }
}

/// Up to 16 rays prepared for slab tests together: their origins and
/// reciprocal directions structure-of-arrays (the bits [`SlabRay::new`]
/// computes for each), and which of them take the octant test in which
/// octant.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct PacketRays {
    /// `inv_dir[axis][k]` and `inv_far[axis][k]` of ray `k`.
    inv: [[f32; 16]; 3],
    inv_far: [[f32; 16]; 3],
    /// `origin[axis][k]` of ray `k`, `-0` stored as `+0` (as `OctantRay`).
    origin: [[f32; 16]; 3],
    /// Bit `k` set where ray `k` is oblique ([`SlabRay::is_oblique`]).
    oblique: u32,
    /// Per axis, bit `k` set where ray `k`'s direction is negative.
    negative: [u32; 3],
}

#[cfg(target_arch = "x86_64")]
impl PacketRays {
    /// The rays `rays[k]` (origin, direction), `k < rays.len() <= 16`.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[inline(always)]
    pub unsafe fn new(rays: &[(Vec3A, Vec3A)]) -> Self {
        use std::arch::x86_64::*;
        let n = rays.len();
        debug_assert!((1..=16).contains(&n));
        let mut d = [[1f32; 16]; 3];
        let mut origin = [[0f32; 16]; 3];
        for (k, (o, dir)) in rays.iter().enumerate() {
            for ((d, origin), (dir, o)) in d
                .iter_mut()
                .zip(&mut origin)
                .zip(dir.to_array().into_iter().zip(o.to_array()))
            {
                d[k] = dir;
                origin[k] = o + 0.0;
            }
        }
        let mut rays = PacketRays {
            inv: [[0.0; 16]; 3],
            inv_far: [[0.0; 16]; 3],
            origin,
            oblique: (1 << n) - 1,
            negative: [0; 3],
        };
        // SAFETY (caller): AVX2.
        unsafe {
            for (a, d) in d.iter().enumerate() {
                for half in 0..2 {
                    let v = _mm256_loadu_ps(d[8 * half..].as_ptr());
                    let zero = _mm256_cmp_ps::<_CMP_EQ_OQ>(v, _mm256_setzero_ps());
                    // As `reciprocal`: 0 for a zero component.
                    let inv = _mm256_andnot_ps(zero, _mm256_div_ps(_mm256_set1_ps(1.0), v));
                    let far = _mm256_mul_ps(inv, _mm256_set1_ps(FAR_SCALE));
                    _mm256_storeu_ps(rays.inv[a][8 * half..].as_mut_ptr(), inv);
                    _mm256_storeu_ps(rays.inv_far[a][8 * half..].as_mut_ptr(), far);
                    let abs_far = _mm256_andnot_ps(_mm256_set1_ps(-0.0), far);
                    let finite = _mm256_cmp_ps::<_CMP_LT_OQ>(abs_far, _mm256_set1_ps(f32::INFINITY));
                    let fits = _mm256_andnot_ps(zero, finite);
                    let at = 8 * half;
                    rays.oblique &= !((!(_mm256_movemask_ps(fits) as u32) & 0xff) << at);
                    let neg = _mm256_cmp_ps::<_CMP_LT_OQ>(inv, _mm256_setzero_ps());
                    rays.negative[a] |= (_mm256_movemask_ps(neg) as u32) << at;
                }
            }
        }
        rays.oblique &= (1 << n) - 1;
        rays
    }

    /// The rays of octant `signs` ([`SlabRay::octant`]) among `lanes`
    /// that are oblique.
    #[inline(always)]
    pub fn in_octant(&self, signs: u8, lanes: u32) -> u32 {
        let mut m = lanes & self.oblique;
        for a in 0..3 {
            m &= if signs & (1 << a) != 0 {
                self.negative[a]
            } else {
                !self.negative[a]
            };
        }
        m
    }
}

/// The box test of a packet of rays in one octant: one 8-wide test for the
/// whole packet, which accepts every box that any of its rays' two-step
/// octant tests accepts (`kernels::octant`), so a walk with it visits
/// every node each ray's own walk would.
///
/// Per axis, a ray's distance to a face is the difference `face - origin`
/// times the ray's reciprocal direction (signed: the octant form's `|inv|`
/// with the sign folded into the difference gives the same bits). Rounding
/// is monotonic, and a product over an interval of differences and one of
/// reciprocals is smallest and largest at the intervals' ends; so the
/// smallest and the largest of the four products of the packet's extreme
/// differences and reciprocals bound the rays' computed entries below and
/// their exits above. (Rays from one point, eye rays of a pinhole camera,
/// have one difference per face.) Plain float maxima
/// and minima then combine them: a ray's test accepts a box only where all
/// its exit operands are `+0` or more, and there the integer form it uses
/// and the float form agree (elsewhere the float form accepts more).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct FrustumTest<'a> {
    rays: &'a PacketRays,
    /// The rays of the packet, as a mask.
    lanes: u32,
    /// Smallest and largest origin coordinate over the packet, per axis.
    origin: [[f32; 2]; 3],
    /// Whether the rays leave one point (eye rays of a pinhole camera):
    /// then one difference per face, two products instead of four.
    one_origin: bool,
    /// Rows of [`Boxes::planes`] holding the faces the rays enter and
    /// leave through, per axis.
    near_row: [usize; 3],
    far_row: [usize; 3],
    /// Smallest and largest `inv_dir` and `inv_far` over the packet.
    inv: [[f32; 2]; 3],
    inv_far: [[f32; 2]; 3],
}

#[cfg(target_arch = "x86_64")]
impl<'a> FrustumTest<'a> {
    /// The test of the rays of `lanes` (at least one), which must all be
    /// oblique and in octant `signs` ([`PacketRays::in_octant`]).
    ///
    /// # Safety
    /// As [`Avx2::new`]: the CPU must support AVX2 and FMA, and the boxes
    /// tested must be 32-byte aligned.
    #[inline(always)]
    pub unsafe fn new(rays: &'a PacketRays, signs: u8, lanes: u32) -> Self {
        use std::arch::x86_64::*;
        debug_assert!(lanes != 0 && rays.in_octant(signs, lanes) == lanes);
        let mut inv = [[0f32; 2]; 3];
        let mut inv_far = inv;
        let mut origin = inv;
        // SAFETY (caller): AVX2.
        unsafe {
            // The lanes outside the packet set to a value that changes no
            // minimum (maximum), then both halves folded into one. Written
            // out, not in closures: a closure does not take on this
            // function's CPU features, and its intrinsics become calls.
            let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
            let keep_lo = _mm256_and_si256(_mm256_set1_epi32((lanes & 0xff) as i32), bits);
            let keep_lo = _mm256_castsi256_ps(_mm256_cmpeq_epi32(keep_lo, bits));
            let keep_hi = _mm256_and_si256(_mm256_set1_epi32((lanes >> 8) as i32), bits);
            let keep_hi = _mm256_castsi256_ps(_mm256_cmpeq_epi32(keep_hi, bits));
            let pinf = _mm256_set1_ps(f32::INFINITY);
            let ninf = _mm256_set1_ps(f32::NEG_INFINITY);
            for (row, out) in [
                (&rays.inv, &mut inv),
                (&rays.inv_far, &mut inv_far),
                (&rays.origin, &mut origin),
            ] {
                for a in 0..3 {
                    let lo = _mm256_loadu_ps(row[a].as_ptr());
                    let hi = _mm256_loadu_ps(row[a][8..].as_ptr());
                    let min = _mm256_min_ps(_mm256_blendv_ps(pinf, lo, keep_lo), _mm256_blendv_ps(pinf, hi, keep_hi));
                    let max = _mm256_max_ps(_mm256_blendv_ps(ninf, lo, keep_lo), _mm256_blendv_ps(ninf, hi, keep_hi));
                    // Halves of eight, four, two, one.
                    let min = _mm_min_ps(_mm256_castps256_ps128(min), _mm256_extractf128_ps::<1>(min));
                    let max = _mm_max_ps(_mm256_castps256_ps128(max), _mm256_extractf128_ps::<1>(max));
                    let min = _mm_min_ps(min, _mm_movehl_ps(min, min));
                    let max = _mm_max_ps(max, _mm_movehl_ps(max, max));
                    let min = _mm_min_ss(min, _mm_shuffle_ps::<1>(min, min));
                    let max = _mm_max_ss(max, _mm_shuffle_ps::<1>(max, max));
                    out[a] = [_mm_cvtss_f32(min), _mm_cvtss_f32(max)];
                }
            }
        }
        FrustumTest {
            rays,
            lanes,
            one_origin: origin.iter().all(|[lo, hi]| lo == hi),
            origin,
            near_row: [0, 1, 2].map(|a| face_row(signs, a, false)),
            far_row: [0, 1, 2].map(|a| face_row(signs, a, true)),
            inv,
            inv_far,
        }
    }

    /// The packet's rays, as a mask.
    #[inline(always)]
    pub fn lanes(&self) -> u32 {
        self.lanes
    }

    /// The packet's smallest entry per lane, and the mask of lanes whose box
    /// some ray of the packet may meet within `[tmin, tmax]` (`tmin` the
    /// packet's smallest start, `tmax` its largest cull distance).
    #[inline(always)]
    pub fn test(&self, b: &Boxes<8>, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        use std::arch::x86_64::*;
        // SAFETY: `FrustumTest::new`'s promise: AVX2, and aligned rows.
        unsafe {
            let mut near = _mm256_set1_ps(octant_tmin(tmin));
            let mut far = _mm256_set1_ps(widen_far(tmax));
            if self.one_origin {
                for a in 0..3 {
                    let o = _mm256_set1_ps(self.origin[a][0]);
                    let dn = _mm256_sub_ps(_mm256_load_ps(b.planes[self.near_row[a]].as_ptr()), o);
                    let df = _mm256_sub_ps(_mm256_load_ps(b.planes[self.far_row[a]].as_ptr()), o);
                    let (lo, hi) = (_mm256_set1_ps(self.inv[a][0]), _mm256_set1_ps(self.inv[a][1]));
                    let (flo, fhi) = (_mm256_set1_ps(self.inv_far[a][0]), _mm256_set1_ps(self.inv_far[a][1]));
                    near = _mm256_max_ps(near, _mm256_min_ps(_mm256_mul_ps(dn, lo), _mm256_mul_ps(dn, hi)));
                    far = _mm256_min_ps(far, _mm256_max_ps(_mm256_mul_ps(df, flo), _mm256_mul_ps(df, fhi)));
                }
                let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(near, far);
                let mut out = [0f32; 8];
                _mm256_storeu_ps(out.as_mut_ptr(), near);
                return (out, _mm256_movemask_ps(hit) as u32);
            }
            for a in 0..3 {
                // The differences to the packet's largest origin are the
                // smallest, to its smallest the largest.
                let (o_lo, o_hi) = (_mm256_set1_ps(self.origin[a][0]), _mm256_set1_ps(self.origin[a][1]));
                let near_face = _mm256_load_ps(b.planes[self.near_row[a]].as_ptr());
                let far_face = _mm256_load_ps(b.planes[self.far_row[a]].as_ptr());
                let (dn_lo, dn_hi) = (_mm256_sub_ps(near_face, o_hi), _mm256_sub_ps(near_face, o_lo));
                let (df_lo, df_hi) = (_mm256_sub_ps(far_face, o_hi), _mm256_sub_ps(far_face, o_lo));
                let (lo, hi) = (_mm256_set1_ps(self.inv[a][0]), _mm256_set1_ps(self.inv[a][1]));
                let (flo, fhi) = (_mm256_set1_ps(self.inv_far[a][0]), _mm256_set1_ps(self.inv_far[a][1]));
                let entry = _mm256_min_ps(
                    _mm256_min_ps(_mm256_mul_ps(dn_lo, lo), _mm256_mul_ps(dn_lo, hi)),
                    _mm256_min_ps(_mm256_mul_ps(dn_hi, lo), _mm256_mul_ps(dn_hi, hi)),
                );
                let exit = _mm256_max_ps(
                    _mm256_max_ps(_mm256_mul_ps(df_lo, flo), _mm256_mul_ps(df_lo, fhi)),
                    _mm256_max_ps(_mm256_mul_ps(df_hi, flo), _mm256_mul_ps(df_hi, fhi)),
                );
                near = _mm256_max_ps(near, entry);
                far = _mm256_min_ps(far, exit);
            }
            let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(near, far);
            let mut out = [0f32; 8];
            _mm256_storeu_ps(out.as_mut_ptr(), near);
            (out, _mm256_movemask_ps(hit) as u32)
        }
    }

    /// Which rays of `lanes` (up to 16) meet box `lane` of `b`, each with
    /// its own interval (`tmin[k]`, and `cull[k]` widened as the one-ray
    /// test widens its end): the rays in SIMD lanes, one ray's distances
    /// per lane computed as its own two-step octant test computes them, so
    /// every ray whose own test accepts the box is in the mask.
    #[inline(always)]
    pub fn rays_meeting(&self, b: &Boxes<8>, lane: usize, lanes: u32, tmin: &[f32; 16], cull: &[f32; 16]) -> u32 {
        use std::arch::x86_64::*;
        let mut mask = 0;
        // SAFETY: `FrustumTest::new`'s promise: AVX2.
        unsafe {
            for half in 0..2 {
                if (lanes >> (8 * half)) & 0xff == 0 {
                    continue;
                }
                let at = 8 * half;
                let mut near = _mm256_loadu_ps(tmin[at..].as_ptr());
                near = _mm256_max_ps(near, _mm256_setzero_ps());
                let end = _mm256_loadu_ps(cull[at..].as_ptr());
                let abs_end = _mm256_andnot_ps(_mm256_set1_ps(-0.0), end);
                let mut far = _mm256_add_ps(end, _mm256_mul_ps(abs_end, _mm256_set1_ps(FAR_SLACK)));
                for a in 0..3 {
                    let (near_face, far_face) = (b.planes[self.near_row[a]][lane], b.planes[self.far_row[a]][lane]);
                    let (dn, df) = if self.one_origin {
                        let o = self.origin[a][0];
                        (_mm256_set1_ps(near_face - o), _mm256_set1_ps(far_face - o))
                    } else {
                        let o = _mm256_loadu_ps(self.rays.origin[a][at..].as_ptr());
                        (
                            _mm256_sub_ps(_mm256_set1_ps(near_face), o),
                            _mm256_sub_ps(_mm256_set1_ps(far_face), o),
                        )
                    };
                    let inv = _mm256_loadu_ps(self.rays.inv[a][at..].as_ptr());
                    let inv_far = _mm256_loadu_ps(self.rays.inv_far[a][at..].as_ptr());
                    near = _mm256_max_ps(near, _mm256_mul_ps(dn, inv));
                    far = _mm256_min_ps(far, _mm256_mul_ps(df, inv_far));
                }
                let hit = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(near, far)) as u32;
                mask |= hit << at;
            }
        }
        mask & lanes
    }
}

/// Runs `$body` with `$t` bound to the box test that fits the slab ray and
/// an interval starting at `$tmin`: one of the eight fixed-octant tests
/// where [`SlabRay::takes_octant_test`], the general test otherwise. Each
/// binding compiles its own copy of `$body`.
macro_rules! with_box_test {
    ($slab:expr, $tmin:expr, |$t:ident| $body:expr) => {{
        use $crate::accel::simd::{GeneralTest, OctantTest};
        let slab = $slab;
        if slab.takes_octant_test($tmin) {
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

    /// The forms the traversal uses for this ray and interval, SIMD and
    /// scalar, agree bit for bit on every lane. The general form rejects
    /// filler lanes for every ray. Where the octant form applies, it
    /// rejects filler lanes too and accepts every box the general form
    /// accepts, with the same entry distance (where that is above zero;
    /// `+0` otherwise).
    fn forms_agree<const W: usize>(
        b: &Boxes<W>,
        r: &SlabRay,
        simd: &[([f32; W], u32)],
        tmin: f32,
        tmax: f32,
    ) -> Result<(), TestCaseError> {
        let general = intersect_scalar(b, r, tmin, tmax);
        prop_assert_eq!(general.1 & !used(b), 0, "filler lane hit by the general form");
        if r.takes_octant_test(tmin) {
            let octant = intersect_octant_scalar(b, r, tmin, tmax);
            prop_assert_eq!(octant.1 & !used(b), 0, "filler lane hit by the octant form");
            prop_assert_eq!(
                general.1 & !octant.1,
                0,
                "the octant form misses a box the general form meets"
            );
            // The octant form starts at `+0` where the general form starts
            // below it, and has no `-0`.
            let from_zero = general.0.map(|t| if t > 0.0 { t } else { 0.0 });
            same((from_zero, general.1), (octant.0, general.1))?;
            for &f in simd {
                same(octant, f)?;
            }
        } else {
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
        with_box_test!(*r, tmin, |t| forms4.push(t.test(b4, tmin, tmax)));
        forms_agree(b4, r, &forms4, tmin, tmax)?;
        same(
            intersect_scalar(b4, r, tmin, tmax),
            GeneralTest::new(r).test(b4, tmin, tmax),
        )?;
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: AVX2 and FMA detected.
            with_box_test!(*r, tmin, |t| forms8
                .push(unsafe { Avx2::<_, true>::new(t) }.test(b8, tmin, tmax)));
            let mut two_step = Vec::new();
            with_box_test!(*r, tmin, |t| two_step
                .push(unsafe { Avx2::<_, false>::new(t) }.test(b8, tmin, tmax)));
            forms_agree(b8, r, &two_step, tmin, tmax)?;
            let general8 = unsafe { Avx2::<_, true>::new(GeneralTest::new(r)) }.test(b8, tmin, tmax);
            same(intersect_scalar(b8, r, tmin, tmax), general8)?;
        }
        fused_forms_agree(b8, r, &forms8, tmin, tmax)?;
        Ok(())
    }

    /// [`forms_agree`] for the 8-wide tests, whose octant form is fused:
    /// the SIMD form is the fused scalar reference bit for bit, rejects
    /// filler lanes and accepts every box the general form accepts, with
    /// an entry within the rounding of `origin * scale` and of the
    /// distance of the general form's (from `+0`).
    fn fused_forms_agree(
        b: &Boxes<8>,
        r: &SlabRay,
        simd: &[([f32; 8], u32)],
        tmin: f32,
        tmax: f32,
    ) -> Result<(), TestCaseError> {
        let general = intersect_scalar(b, r, tmin, tmax);
        if !r.takes_octant_test(tmin) {
            for &f in simd {
                same(general, f)?;
            }
            return Ok(());
        }
        let fused = octant_fused_scalar(b, r, tmin, tmax);
        prop_assert_eq!(fused.1 & !used(b), 0, "filler lane hit by the fused octant form");
        prop_assert_eq!(
            general.1 & !fused.1,
            0,
            "the fused octant form misses a box the general form meets"
        );
        for lane in 0..8 {
            if general.1 & (1 << lane) == 0 {
                continue;
            }
            let g = general.0[lane].max(0.0);
            let f = fused.0[lane];
            // An axis' fused entry moves by the offset's margin (up to five
            // ulps of `origin * scale`) and the roundings (one of the fused
            // distance, two of the general one): within eight of each.
            let bound = (0..3)
                .map(|a| (r.origin[a] * r.inv_dir[a]).abs() + g.abs())
                .fold(0.0f32, f32::max)
                * 8.0
                * f32::EPSILON;
            prop_assert!((f - g).abs() <= bound, "lane {}: fused entry {} against {}", lane, f, g);
        }
        for &f in simd {
            same(fused, f)?;
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 5000, ..ProptestConfig::default() })]

        /// Within each form (general, octant) every path (SIMD and scalar,
        /// 4 and 8 wide) gives the same hits and entry distances, unused
        /// lanes included, and the octant form accepts all the general
        /// form does.
        #[test]
        fn simd_and_scalar_agree(
            b4 in boxes::<4>(),
            b8 in boxes::<8>(),
            o in (-4.0f32..4.0, -4.0f32..4.0, -4.0f32..4.0),
            d in (-1i32..=1, -1i32..=1, -1i32..=1, -1.0f32..1.0),
            tmin in prop_oneof![Just(0.0f32), Just(f32::NEG_INFINITY), Just(-f32::from_bits(1)), 0.0f32..3.0],
            tmax in prop_oneof![Just(f32::INFINITY), 0.0f32..10.0],
        ) {
            // Exact zeros and lattice values exercise the face cases.
            let dir = Vec3::new(d.0 as f32, d.1 as f32 * d.3, d.2 as f32 + d.3);
            prop_assume!(dir != Vec3::ZERO);
            let r = SlabRay::new(Vec3::new(o.0, o.1, o.2), dir);
            all_forms_agree(&b4, &Aligned(b8).0, &r, tmin, tmax)?;
        }
    }

    /// Dyadic coordinates, so `target - origin` is exact and the ray
    /// really passes through `target` at `t = 1`.
    fn dyadic(range: i32, denominator: f32) -> impl Strategy<Value = f32> {
        (-range..=range).prop_map(move |k| k as f32 / denominator)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 5000, ..ProptestConfig::default() })]

        /// A ray through a point of a box's edge meets the box, however the
        /// rounding of the slab distances falls: every form accepts it, over
        /// `[0, inf]` and over `[0, 1]` (the point is at `t = 1`). This is
        /// what the far widening is for.
        #[test]
        fn ray_through_a_box_edge_is_never_culled(
            lo in (dyadic(64, 16.0), dyadic(64, 16.0), dyadic(64, 16.0)),
            size in (1i32..64, 1i32..64, 1i32..64),
            edge in (0usize..3, any::<bool>(), any::<bool>(), 0i32..=64),
            o in (dyadic(4096, 64.0), dyadic(4096, 64.0), dyadic(4096, 64.0)),
        ) {
            let lo = Vec3::new(lo.0, lo.1, lo.2);
            let hi = lo + Vec3::new(size.0 as f32, size.1 as f32, size.2 as f32) / 16.0;
            // The free axis runs along the edge; the other two sit on a face.
            let (free, side_a, side_b, along) = edge;
            let mut target = Vec3::ZERO;
            let (a, b) = ((free + 1) % 3, (free + 2) % 3);
            target[free] = lo[free] + (hi[free] - lo[free]) * along as f32 / 64.0;
            target[a] = if side_a { hi[a] } else { lo[a] };
            target[b] = if side_b { hi[b] } else { lo[b] };
            let origin = Vec3::new(o.0, o.1, o.2);
            let dir = target - origin;
            prop_assume!(dir.abs().min_element() > 0.0);
            let r = SlabRay::new(origin, dir);
            let mut b4 = Boxes4::EMPTY;
            b4.set(0, lo, hi);
            let mut b8 = Aligned(Boxes8::EMPTY);
            b8.0.set(0, lo, hi);
            for tmax in [f32::INFINITY, 1.0] {
                let mut masks = vec![
                    intersect_scalar(&b4, &r, 0.0, tmax).1,
                    intersect_octant_scalar(&b4, &r, 0.0, tmax).1,
                    octant_fused_scalar(&b8.0, &r, 0.0, tmax).1,
                    GeneralTest::new(&r).test(&b4, 0.0, tmax).1,
                ];
                with_box_test!(r, 0.0, |t| masks.push(t.test(&b4, 0.0, tmax).1));
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: AVX2 and FMA detected.
                    with_box_test!(r, 0.0, |t| masks.push(unsafe { Avx2::<_, true>::new(t) }.test(&b8.0, 0.0, tmax).1));
                    with_box_test!(r, 0.0, |t| masks.push(unsafe { Avx2::<_, false>::new(t) }.test(&b8.0, 0.0, tmax).1));
                    masks.push(unsafe { Avx2::<_, true>::new(GeneralTest::new(&r)) }.test(&b8.0, 0.0, tmax).1);
                }
                for (form, m) in masks.iter().enumerate() {
                    prop_assert_eq!(m & 1, 1, "form {} culls the box (tmax {})", form, tmax);
                }
            }
        }
    }

    /// A direction component: ordinary, zero of either sign, subnormal (an
    /// infinite reciprocal), tiny enough that the widened reciprocal
    /// overflows, infinite, or NaN.
    fn component() -> impl Strategy<Value = f32> {
        prop_oneof![
            6 => -4.0f32..4.0,
            1 => Just(0.0f32),
            1 => Just(-0.0f32),
            1 => prop::sample::select(vec![1e-39f32, -1e-39, 2.9e-39, -2.9e-39, 1e-45, 2.94e-39, -2.94e-39]),
            1 => prop::sample::select(vec![f32::INFINITY, f32::NEG_INFINITY, f32::NAN]),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]

        /// The per-ray setup, made three lanes at once, holds every bit
        /// the scalar definitions give: the reciprocals and their widened
        /// copies, which axes are parallel, whether the octant test
        /// applies, the octant, and the fused test's scales and offsets.
        #[test]
        fn ray_setup_is_the_scalar_setup(
            o in (-1e4f32..1e4, -1e4f32..1e4, -1e4f32..1e4),
            d in (component(), component(), component()),
        ) {
            let (origin, dir) = (Vec3::new(o.0, o.1, o.2), Vec3::new(d.0, d.1, d.2));
            let r = SlabRay::new(origin, dir);
            let inv = dir.to_array().map(|c| if c == 0.0 { 0.0 } else { 1.0 / c });
            let bits = |v: [f32; 3]| v.map(f32::to_bits);
            prop_assert_eq!(bits(r.inv_dir), bits(inv));
            prop_assert_eq!(bits(r.inv_far), bits(inv.map(|c| c * FAR_SCALE)));
            prop_assert_eq!(r.parallel, dir.to_array().map(|c| c == 0.0));
            let oblique = !r.parallel.iter().any(|&p| p) && r.inv_far.iter().all(|v| v.is_finite());
            prop_assert_eq!(r.is_oblique(), oblique);
            let signs = (0..3).fold(0u8, |s, a| s | ((inv[a] < 0.0) as u8) << a);
            prop_assert_eq!(r.octant(), signs);

            let t = OctantRay::new(&r);
            let past = |a: f32, b: f32, up: f32| {
                let p = a * b;
                p + up * (p.abs() * (4.0 * f32::EPSILON) + f32::MIN_POSITIVE)
            };
            for (a, &c) in inv.iter().enumerate() {
                let (origin, scale) = (r.origin[a] + 0.0, c.abs());
                let fused = scale * FUSED_FAR_SCALE;
                let up = 1f32.copysign(c);
                prop_assert_eq!(t.origin[a].to_bits(), origin.to_bits());
                prop_assert_eq!(t.scale[a].to_bits(), scale.to_bits());
                prop_assert_eq!(t.far_scale[a].to_bits(), r.inv_far[a].abs().to_bits());
                prop_assert_eq!(t.fused_far_scale[a].to_bits(), fused.to_bits());
                prop_assert_eq!(t.near_offset[a].to_bits(), past(origin, scale, up).to_bits());
                prop_assert_eq!(t.far_offset[a].to_bits(), past(origin, fused, -up).to_bits());
            }
        }
    }

    /// A ray that leaves a box at its origin (`t = 0`, the face through the
    /// origin, either zero sign on the face and on the origin, either
    /// direction) touches it, and every form says so over `[0, inf]` and
    /// over the bench's `[-subnormal, inf]`: the integer compares of the
    /// octant form would reject a `-0` exit.
    #[test]
    fn a_box_left_at_the_origin_is_met_by_every_form() {
        for (face, origin, negative) in [
            (0.0, 0.0, true),
            (-0.0, 0.0, true),
            (0.0, -0.0, false),
            (-0.0, -0.0, false),
        ] {
            // Leaving through the far face: the minimum going -x, the maximum going +x.
            let (lo, hi) = if negative { (face, 1.0) } else { (-1.0, face) };
            let mut b4 = Boxes4::EMPTY;
            b4.set(2, Vec3::new(lo, -1.0, -1.0), Vec3::new(hi, 1.0, 1.0));
            let mut b8 = Aligned(Boxes8::EMPTY);
            b8.0.set(5, Vec3::new(lo, -1.0, -1.0), Vec3::new(hi, 1.0, 1.0));
            let dx = if negative { -1.0 } else { 1.0 };
            let r = SlabRay::new(Vec3::new(origin, 0.25, 0.5), Vec3::new(dx, 0.3, -0.2));
            for tmin in [0.0, -f32::from_bits(1)] {
                assert!(r.takes_octant_test(tmin));
                let mut masks = vec![
                    intersect_scalar(&b4, &r, tmin, f32::INFINITY).1,
                    intersect_octant_scalar(&b4, &r, tmin, f32::INFINITY).1,
                    intersect_octant_scalar(&b8.0, &r, tmin, f32::INFINITY).1 >> 3,
                    octant_fused_scalar(&b8.0, &r, tmin, f32::INFINITY).1 >> 3,
                ];
                with_box_test!(r, tmin, |t| masks.push(t.test(&b4, tmin, f32::INFINITY).1));
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: AVX2 and FMA detected.
                    with_box_test!(r, tmin, |t| masks
                        .push(unsafe { Avx2::<_, true>::new(t) }.test(&b8.0, tmin, f32::INFINITY).1 >> 3));
                    with_box_test!(r, tmin, |t| masks
                        .push(unsafe { Avx2::<_, false>::new(t) }.test(&b8.0, tmin, f32::INFINITY).1 >> 3));
                }
                for (form, m) in masks.iter().enumerate() {
                    assert_eq!(
                        *m, 0b100,
                        "form {form}: face {face:?}, origin {origin:?}, tmin {tmin:?}"
                    );
                }
            }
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
        with_box_test!(oblique, 0.0, |t| assert_eq!(t.test(&b, 0.0, f32::INFINITY).1, 0b0111));
        // An orthographic eye ray (tmin = -inf) takes the general form, which
        // rejects the filler lane of an oblique ray too.
        assert!(!oblique.takes_octant_test(f32::NEG_INFINITY));
        assert_eq!(
            GeneralTest::new(&oblique).test(&b, f32::NEG_INFINITY, f32::INFINITY).1,
            0b0111
        );
    }
}
