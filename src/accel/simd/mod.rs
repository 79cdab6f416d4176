//! The SIMD building blocks both the BVH and the grids are made of: the
//! ray/box slab test over four or eight boxes ([`boxes`]), triangles tested
//! four or eight at a time ([`tri`]), the lane operations both are written
//! over ([`lanes`]), and the rules that keep a structure's nearest hit the
//! one brute force finds (the lane choice, the distance margin).

pub mod boxes;
#[cfg(target_arch = "x86_64")]
pub mod lanes;
pub mod tri;

#[cfg(target_arch = "x86_64")]
pub use boxes::Avx2;
pub(crate) use boxes::with_box_test;
pub use boxes::{
    Aligned, BoxTest, Boxes, Boxes4, Boxes8, GeneralTest, OctantTest, SlabRay, intersect_octant_scalar,
    intersect_scalar,
};
pub use tri::{Ray4, Tri4, Tri8};

use crate::geometry::Ray;

/// The lane of `mask` with the smallest `t`, the lowest lane on a tie.
#[inline(always)]
pub fn nearest_lane(t: &[f32], mut mask: u32) -> Option<(usize, f32)> {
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

/// Boxes are culled against a distance widened by the rounding of hit
/// distances, which grows with the origin's coordinates: two coplanar
/// primitives whose computed t differ by an ulp are both tested, so the
/// nearest is the one brute force finds. This is the origin's share, per
/// ray; dividing by the largest direction component instead of the length
/// (no square root) only makes it larger.
#[inline(always)]
pub fn origin_slack(ray: &Ray) -> f32 {
    let ray = ray.read_whole();
    ray.origin.abs().max_element() * (32.0 * f32::EPSILON) / ray.direction.abs().max_element()
}

/// `t` widened by its own rounding and the ray's [`origin_slack`].
#[inline(always)]
pub fn widen(t: f32, origin_slack: f32) -> f32 {
    t + t.abs() * (32.0 * f32::EPSILON) + origin_slack
}
