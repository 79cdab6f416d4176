//! The SIMD building blocks both the BVH and the grids are made of: the
//! ray/box slab test over four or eight boxes ([`boxes`]), triangles tested
//! four or eight at a time ([`tri`]), the lane operations both are written
//! over ([`lanes`]), and the rules that keep a structure's nearest hit the
//! one brute force finds (the lane choice, the distance margin).

pub mod boxes;
#[cfg(target_arch = "x86_64")]
pub mod lanes;
pub mod tri;

pub(crate) use boxes::with_box_test;
pub use boxes::{
    Aligned, BoxTest, Boxes, Boxes4, Boxes8, GeneralTest, OctantTest, SlabRay, intersect_octant_scalar,
    intersect_scalar,
};
#[cfg(target_arch = "x86_64")]
pub use boxes::{Avx2, FrustumTest, PacketRays};
pub use tri::{Ray4, Tri4, Tri8};

use crate::geometry::Ray;
#[cfg(doc)]
use crate::world::Hit;
use crate::world::PrimRef;

/// The lane of `mask` with the smallest `t`, and among lanes of exactly
/// that `t` the one whose primitive (`prim_of(lane)`) comes first: the
/// closest-hit rule ([`Hit::beats`]) within one test.
#[inline(always)]
pub fn nearest_lane(t: &[f32], mut mask: u32, prim_of: impl Fn(usize) -> PrimRef) -> Option<(usize, f32)> {
    let mut best: Option<(usize, f32)> = None;
    while mask != 0 {
        let lane = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        let better = match best {
            None => true,
            Some((b, tb)) => t[lane] < tb || (t[lane] == tb && prim_of(lane) < prim_of(b)),
        };
        if better {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Hit, Shape};

    #[test]
    fn nearest_lane_breaks_ties_by_the_scenes_order() {
        let tri = |i| PrimRef::new(Shape::Triangle, i);
        let t = [2.0, 1.0, 1.0, 3.0];
        // Lanes 1 and 2 tie; lane 2 holds the earlier primitive.
        let prims = [tri(0), tri(9), tri(4), tri(1)];
        assert_eq!(nearest_lane(&t, 0b1111, |l| prims[l]), Some((2, 1.0)));
        let prims = [tri(0), tri(3), tri(4), tri(1)];
        assert_eq!(nearest_lane(&t, 0b1111, |l| prims[l]), Some((1, 1.0)));
        assert_eq!(nearest_lane(&t, 0b1001, |l| prims[l]), Some((0, 2.0)));
        assert_eq!(nearest_lane(&t, 0, |l| prims[l]), None);
    }

    #[test]
    fn the_closest_hit_rule() {
        let (tri, sphere) = (PrimRef::new(Shape::Triangle, 7), PrimRef::new(Shape::Sphere, 0));
        let held = Some(Hit { t: 2.0, prim: sphere });
        assert!(Hit::beats(1.5, sphere, 2.0, held), "nearer wins");
        assert!(Hit::beats(2.0, tri, 2.0, held), "a tie goes to the earlier primitive");
        assert!(!Hit::beats(2.0, PrimRef::new(Shape::Plane, 0), 2.0, held));
        assert!(!Hit::beats(2.0, tri, 2.0, None), "the interval's end is open");
        assert_eq!(Hit::test_limit(2.0, held), 2.0f32.next_up());
        assert_eq!(Hit::test_limit(5.0, None), 5.0);
    }
}
