//! Acceleration structures behind one small interface.
//!
//! An accelerator answers two questions about a ray segment `(tmin, tmax)`:
//! the closest hit ([`Accelerator::intersect`]) and whether anything is hit
//! at all ([`Accelerator::occluded`], for shadow rays). Every implementation
//! must return exactly what brute force returns; the tests hold them to it.

pub mod bvh;
pub mod grid;
mod linear;

pub use bvh::Bvh;
pub use grid::Grid;
pub use linear::Linear;

use crate::geometry::Ray;
use crate::stats::RayStats;
use crate::world::{Hit, World};

pub trait Accelerator: Sync {
    /// Closest hit with `tmin < t < tmax`.
    fn intersect(
        &self,
        world: &World,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> Option<Hit>;

    /// Whether any primitive is hit with `tmin < t < tmax`; may stop early.
    fn occluded(
        &self,
        world: &World,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> bool;

    /// Grid resolution for the statistics block; zeros when not a grid.
    fn grid_cells(&self) -> [u32; 3] {
        [0; 3]
    }
}
