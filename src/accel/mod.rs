//! Acceleration structures behind one small interface.
//!
//! An accelerator answers two questions about a ray segment `(tmin, tmax)`:
//! the closest hit ([`Accelerator::intersect`]) and whether anything is hit
//! at all ([`Accelerator::occluded`], for shadow rays). Every implementation
//! must return exactly what brute force returns, by one rule for the
//! closest hit ([`Hit::beats`]): the nearest `t`, and at exactly the same
//! `t` the primitive first in the flattened scene's order. The tests hold
//! every structure and every query form to it.

pub mod bvh;
pub mod grid;
pub mod kernel;
mod linear;
pub mod octree;
pub mod simd;
mod structure;

pub use bvh::Bvh;
pub use grid::Grid;
pub use kernel::Kernel;
pub use linear::Linear;
pub use octree::Octree;
pub use structure::{AUTO_LINEAR_BELOW, AccelKind, BuildOptions, Structure, auto_kind, build, parse_kernel};

use crate::geometry::Ray;
use crate::stats::RayStats;
use crate::world::{Hit, World};

/// Numbers in [0, 1] for the unit tests' random scenes and rays
/// (xorshift32): the same sequence from a seed on every run and machine.
#[cfg(test)]
pub(crate) fn test_numbers(mut seed: u32) -> impl FnMut() -> f32 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed as f32 / u32::MAX as f32
    }
}

/// Each ray's closest hit from `tmin = 0`, as the bits of its `t`: what
/// the unit tests compare between copies of one structure's walks.
#[cfg(test)]
pub(crate) fn test_hit_bits(accel: &dyn Accelerator, world: &World, rays: &[Ray]) -> Vec<Option<u32>> {
    let mut stats = RayStats::default();
    rays.iter()
        .map(|r| {
            accel
                .intersect(world, r, 0.0, f32::INFINITY, &mut stats)
                .map(|h| h.t.to_bits())
        })
        .collect()
}

/// Most rays [`Accelerator::intersect_packet`] takes at once.
pub const PACKET: usize = 16;

/// A ray segment to trace: the ray and its interval `(tmin, tmax)`.
#[derive(Clone, Copy, Debug)]
pub struct Segment<'r> {
    pub ray: &'r Ray,
    pub tmin: f32,
    pub tmax: f32,
}

pub trait Accelerator: Sync {
    /// Closest hit with `tmin < t < tmax`, by the closest-hit rule
    /// ([`Hit::beats`]).
    fn intersect(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit>;

    /// The closest hit of an eye ray, found as [`Accelerator::intersect_pair`]
    /// finds each of its two: the renderer traces every eye ray of a camera
    /// whose rays it pairs with one of the two, so a ray's hit and
    /// statistics never depend on whether, or beside which ray, it was
    /// walked. The same hit as `intersect`; a structure may test its
    /// boxes in another (equally conservative) form for eye rays, so the
    /// count of tests may differ from `intersect`'s where a box's face lies
    /// within rounding of the interval's end.
    fn intersect_eye(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        self.intersect(world, ray, tmin, tmax, stats)
    }

    /// The closest hits of two rays, each (hit and statistics) what
    /// [`Accelerator::intersect_eye`] returns for it, whatever its partner;
    /// a structure may walk them side by side.
    fn intersect_pair(
        &self,
        world: &World,
        rays: [&Ray; 2],
        tmin: [f32; 2],
        tmax: [f32; 2],
        stats: &mut RayStats,
    ) -> [Option<Hit>; 2] {
        [
            self.intersect_eye(world, rays[0], tmin[0], tmax[0], stats),
            self.intersect_eye(world, rays[1], tmin[1], tmax[1], stats),
        ]
    }

    /// The closest hits of up to [`PACKET`] rays: `hits[k]` is what
    /// [`Accelerator::intersect_eye`] returns for `segs[k]`, and the tests
    /// made for ray `k` are counted in `stats[k]`. A structure may walk the
    /// rays as one packet; then a ray's count of tests depends on the rays
    /// beside it (never its hit), so a renderer that wants the same
    /// statistics from any tiling forms its packets the same way in each.
    fn intersect_packet(&self, world: &World, segs: &[Segment], hits: &mut [Option<Hit>], stats: &mut [RayStats]) {
        for (k, s) in segs.iter().enumerate() {
            hits[k] = self.intersect_eye(world, s.ray, s.tmin, s.tmax, &mut stats[k]);
        }
    }

    /// Whether each of up to [`PACKET`] segments is blocked: `blocked[k]`
    /// is what [`Accelerator::occluded`] returns for `segs[k]`, and the
    /// tests made for it are counted in `stats[k]` (which, as for
    /// [`Accelerator::intersect_packet`], depend on the rays beside it).
    fn occluded_packet(&self, world: &World, segs: &[Segment], blocked: &mut [bool], stats: &mut [RayStats]) {
        for (k, s) in segs.iter().enumerate() {
            blocked[k] = self.occluded(world, s.ray, s.tmin, s.tmax, &mut stats[k]);
        }
    }

    /// Whether any primitive is hit with `tmin < t < tmax`; may stop early.
    fn occluded(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool;

    /// Grid resolution for the statistics block; zeros when not a grid.
    fn grid_cells(&self) -> [u32; 3] {
        [0; 3]
    }
}
