//! Brute force: every ray is tested against every primitive (the course's
//! `RayCast`). Slow, obviously correct, and the reference the other
//! accelerators are compared with. It does no bounding-box culling, so the
//! intersection count is exactly primitives x rays, as the course expects.

use super::Accelerator;
use crate::geometry::Ray;
use crate::stats::RayStats;
use crate::world::{Hit, World};

#[derive(Clone, Copy, Debug, Default)]
pub struct Linear;

impl Accelerator for Linear {
    fn intersect(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_best = tmax;
        for p in world.bounded_prims().chain(world.plane_prims()) {
            if let Some(t) = world.intersect_prim(p, ray, tmin, t_best, stats) {
                t_best = t;
                best = Some(Hit { t, prim: p });
            }
        }
        best
    }

    fn occluded(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool {
        world
            .bounded_prims()
            .chain(world.plane_prims())
            .any(|p| world.intersect_prim(p, ray, tmin, tmax, stats).is_some())
    }
}
