//! Primitives too large for a nested grid's cells, tested once per ray.
//!
//! A triangle spanning the scene (the floor or a wall of a room) lies in a
//! whole layer of cells. Inside the cells it is tested again in every cell
//! of that layer a ray visits (a stadium's floor: in all of the 38 cells a
//! primary ray crossed), and its box stretches the grid over the room, so
//! the small objects the room holds get a few crowded cells. Kept in a short
//! list instead, it costs every ray one test, its hit bounds the walk that
//! follows, and the grid spans only the rest of the scene.
//!
//! The nearest hit is still brute force's: the list and the grid hold
//! disjoint primitives, and the walk looks only for hits nearer than the
//! list's.

use super::packed::pack_block;
use super::query::{CellQuery, CellRay};
use crate::accel::simd::Tri4;
use crate::geometry::Aabb;
use crate::stats::RayStats;
use crate::world::{PrimRef, Shape, World};

/// The primitives kept out of the cells: triangles four to a block,
/// others as references.
#[derive(Clone, Debug, Default)]
pub struct LargePrims {
    blocks: Vec<Tri4>,
    /// Triangle index per block lane; [`NO_TRIANGLE`](super::packed::NO_TRIANGLE)
    /// in unused lanes.
    block_tris: Vec<[u32; 4]>,
    /// Lanes holding a triangle, over all blocks (for the statistics).
    lanes: u64,
    others: Vec<PrimRef>,
}

impl LargePrims {
    /// Splits `prims` into at most `max` large ones and the rest (in the
    /// order given), and returns the box of the rest too (the grid's
    /// extent; a pass over a million boxes is a tenth of a grid build).
    /// Large: the primitive's box covers at least half of the box of all of
    /// `prims` along two axes. If more than `max` are large, the ones with
    /// the largest boxes (by surface area, then by order) are kept out and
    /// the others stay with the rest: every ray pays for the list, so it
    /// stays short.
    pub fn split(world: &World, prims: impl Iterator<Item = PrimRef>, max: usize) -> (LargePrims, Vec<PrimRef>, Aabb) {
        let all: Vec<PrimRef> = prims.collect();
        let box_of = |list: &[PrimRef]| list.iter().fold(Aabb::EMPTY, |b, &p| b.union(world.bounds_of(p)));
        let scene = box_of(&all);
        if max == 0 {
            return (LargePrims::default(), all, scene);
        }
        let mut large: Vec<(usize, f32)> = all
            .iter()
            .enumerate()
            .filter_map(|(i, &p)| {
                let b = world.bounds_of(p);
                b.spans(&scene).then(|| {
                    let e = b.extent();
                    (i, e.x * e.y + e.y * e.z + e.z * e.x)
                })
            })
            .collect();
        if large.is_empty() {
            return (LargePrims::default(), all, scene);
        }
        large.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        large.truncate(max);
        let mut chosen = vec![false; all.len()];
        for &(i, _) in &large {
            chosen[i] = true;
        }
        let pick = |keep: bool| -> Vec<PrimRef> {
            all.iter()
                .zip(&chosen)
                .filter(|&(_, &c)| c == keep)
                .map(|(&p, _)| p)
                .collect()
        };
        let rest = pick(false);
        let rest_box = box_of(&rest);
        (LargePrims::new(world, &pick(true)), rest, rest_box)
    }

    fn new(world: &World, prims: &[PrimRef]) -> LargePrims {
        let tris: Vec<PrimRef> = prims.iter().copied().filter(|p| p.shape() == Shape::Triangle).collect();
        let mut list = LargePrims {
            others: prims.iter().copied().filter(|p| p.shape() != Shape::Triangle).collect(),
            lanes: tris.len() as u64,
            ..LargePrims::default()
        };
        for chunk in tris.chunks(4) {
            let (block, ids) = pack_block(world, chunk);
            list.blocks.push(block);
            list.block_tris.push(ids);
        }
        list
    }

    pub fn len(&self) -> usize {
        self.lanes as usize + self.others.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(self.blocks.as_slice())
            + std::mem::size_of_val(self.block_tris.as_slice())
            + std::mem::size_of_val(self.others.as_slice())
    }

    /// The nearest hit nearer than `q.t`, updating `q`.
    pub fn closest(&self, world: &World, q: &mut CellQuery, stats: &mut RayStats) {
        stats.intersections += self.lanes;
        for (block, ids) in self.blocks.iter().zip(&self.block_tris) {
            let prim_of = |lane: usize| PrimRef::new(Shape::Triangle, ids[lane] as usize);
            if let Some((lane, t)) = block.nearest(&q.ray.ray4, q.tmin, q.t_limit, prim_of) {
                q.keep(t, prim_of(lane));
            }
        }
        for &p in &self.others {
            if let Some(t) = world.intersect_prim(p, q.ray.ray, q.tmin, q.t_limit, stats) {
                q.keep(t, p);
            }
        }
    }

    /// Whether any of them is hit in `(tmin, tmax)`. Tests are counted as
    /// they are made, so a ray that stops at the first hit counts only the
    /// blocks it tested.
    pub fn any(&self, world: &World, r: &CellRay, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool {
        for (i, block) in self.blocks.iter().enumerate() {
            // Every block is full but the last.
            stats.intersections += (self.lanes - 4 * i as u64).min(4);
            if block.intersect(&r.ray4, tmin, tmax).1 != 0 {
                return true;
            }
        }
        self.others
            .iter()
            .any(|&p| world.intersect_prim(p, r.ray, tmin, tmax, stats).is_some())
    }
}

#[cfg(test)]
mod tests {
    use super::super::packed::NO_TRIANGLE;
    use super::*;
    use crate::geometry::Triangle;
    use crate::world::Hit;
    use glam::Vec3;

    /// A floor (two triangles), a wall a quarter of its area (two more),
    /// and a cluster of small triangles standing on the floor.
    fn room() -> World {
        let mut world = World::default();
        let mut tri = |a: Vec3, b: Vec3, c: Vec3| {
            world.triangles.push(Triangle::new(a, b, c, false));
            world.triangle_materials.push(0);
        };
        let v = Vec3::new;
        tri(v(-10.0, 0.0, -10.0), v(10.0, 0.0, -10.0), v(10.0, 0.0, 10.0));
        for i in 0..6 {
            let p = v(i as f32 * 0.3, 0.1, 0.0);
            tri(p, p + Vec3::X * 0.2, p + Vec3::Y * 0.2);
        }
        tri(v(-10.0, 0.0, -10.0), v(10.0, 0.0, 10.0), v(-10.0, 0.0, 10.0));
        tri(v(-10.0, 0.0, -10.0), v(-10.0, 5.0, -10.0), v(-10.0, 5.0, 10.0));
        tri(v(-10.0, 0.0, -10.0), v(-10.0, 5.0, 10.0), v(-10.0, 0.0, 10.0));
        world
    }

    fn indices(list: &LargePrims) -> Vec<u32> {
        list.block_tris
            .iter()
            .flatten()
            .copied()
            .filter(|&t| t != NO_TRIANGLE)
            .collect()
    }

    #[test]
    fn floors_and_walls_leave_the_cells_and_the_cluster_stays() {
        let world = room();
        let (large, rest, _) = LargePrims::split(&world, world.bounded_prims(), 16);
        assert_eq!(indices(&large), [0, 7, 8, 9]);
        assert_eq!(rest.iter().map(|p| p.index()).collect::<Vec<_>>(), [1, 2, 3, 4, 5, 6]);
        assert_eq!((large.len(), large.blocks.len()), (4, 1));
    }

    #[test]
    fn a_short_list_keeps_the_largest() {
        let world = room();
        let (large, rest, _) = LargePrims::split(&world, world.bounded_prims(), 2);
        // The floor's two triangles have the largest boxes; the wall stays
        // in the cells, in its place in the order.
        assert_eq!(indices(&large), [0, 7]);
        assert_eq!(
            rest.iter().map(|p| p.index()).collect::<Vec<_>>(),
            [1, 2, 3, 4, 5, 6, 8, 9]
        );
        let (none, all, _) = LargePrims::split(&world, world.bounded_prims(), 0);
        assert!(none.is_empty() && all.len() == 10);
    }

    #[test]
    fn counts_every_lane_it_tests() {
        let world = room();
        let (large, _, _) = LargePrims::split(&world, world.bounded_prims(), 16);
        let ray = crate::geometry::Ray::new(Vec3::new(0.0, 3.0, 0.0), Vec3::new(0.0, -1.0, 0.0));
        let mut stats = RayStats::default();
        let mut q = CellQuery::new(CellRay::new(&ray, 0.0), 0.0, f32::INFINITY, None);
        large.closest(&world, &mut q, &mut stats);
        assert_eq!(q.t, 3.0);
        assert!(matches!(q.best, Some(Hit { prim, .. }) if prim.index() == 0 || prim.index() == 7));
        assert_eq!(stats.intersections, 4);
        assert!(!large.any(&world, &q.ray, 0.0, 2.5, &mut stats));
        assert!(large.any(&world, &q.ray, 0.0, 3.5, &mut stats));
    }
}
