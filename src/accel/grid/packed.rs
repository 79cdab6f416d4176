//! The grid's packed cells, and the nested grid built from them.
//!
//! A [`Level`] is one uniform grid whose cells hold their triangles as
//! [`Tri4`] blocks (one SIMD test per four triangles, adjacent in memory)
//! and their other primitives as references. A cell may instead hold a
//! child level: a finer grid over the part of the cell its primitives
//! occupy. That is the nested grid (the course's extra credit): a uniform
//! grid sized for the scene's average leaves a small dense object in a few
//! crowded cells, and each of those gets a grid sized for its own contents.
//!
//! Why the nearest hit is still brute force's: a child covers the
//! conservative overlap of its cell's primitives with the cell, padded by
//! more than the insertion slack, so every hit inside the cell lies inside
//! the child and in a child cell holding its primitive. The child walk
//! stops at the first of its cells whose exit lies beyond the best hit, the
//! parent at the first of its cells whose exit does: at each level, every
//! primitive that could be hit nearer has been tested.

use super::{GridGeometry, insert};
use crate::accel::bvh::{Ray4, Tri4};
use crate::geometry::{Aabb, Ray};
use crate::stats::RayStats;
use crate::world::{Hit, PrimRef, Shape, World};
use glam::Vec3;

/// Filler in [`Level::block_tris`] lanes without a triangle.
const NO_TRIANGLE: u32 = u32::MAX;
/// [`PackedCell::child`] of a cell without a child level.
const NO_CHILD: u32 = u32::MAX;

/// When cells get child grids.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NestPolicy {
    /// Levels below the top; 0 is the plain uniform grid.
    pub max_depth: u32,
    /// A cell with more primitive references than this gets a child.
    pub threshold: usize,
    /// Child resolution: about this many cells per primitive of the cell.
    pub cells_per_prim: f32,
}

impl NestPolicy {
    pub const FLAT: NestPolicy = NestPolicy {
        max_depth: 0,
        threshold: usize::MAX,
        cells_per_prim: 0.0,
    };

    /// What `-accel nested` builds (see the README for the measurements
    /// behind the numbers).
    pub const DEFAULT: NestPolicy = NestPolicy {
        max_depth: 2,
        threshold: 256,
        cells_per_prim: super::AUTO_CELLS_PER_PRIM,
    };
}

/// Where a cell's packed data starts (it ends where the next cell's does).
#[derive(Clone, Copy, Debug)]
struct PackedCell {
    block: u32,
    other: u32,
    child: u32,
}

#[derive(Clone, Debug)]
pub struct Level {
    geometry: GridGeometry,
    /// One entry per cell and a final one: cell `c`'s triangles are
    /// `blocks[cells[c].block..cells[c + 1].block]`, its other primitives
    /// `others[cells[c].other..cells[c + 1].other]`.
    cells: Vec<PackedCell>,
    blocks: Vec<Tri4>,
    /// Triangle index per block lane; [`NO_TRIANGLE`] in unused lanes.
    block_tris: Vec<[u32; 4]>,
    others: Vec<PrimRef>,
    children: Vec<Level>,
    /// Bit per cell, set when the cell holds anything. Most cells of a mesh
    /// grid are empty, and this table (a bit per cell) stays in cache where
    /// `cells` (12 bytes per cell) does not.
    occupied: Vec<u64>,
}

/// The box a child level covers: where the cell's primitives overlap the
/// cell, padded by more than the parent's insertion slack.
fn child_bounds(world: &World, list: &[PrimRef], cell: &Aabb, parent_slack: Vec3) -> Aabb {
    let content = list.iter().fold(Aabb::EMPTY, |b, &p| b.union(world.bounds_of(p)));
    let clipped = Aabb::new(content.min.max(cell.min), content.max.min(cell.max));
    let ext = clipped.extent().max(Vec3::ZERO);
    let magnitude = clipped.min.abs().max(clipped.max.abs());
    // Four times the parent's slack, a thousandth of the box, and never a
    // flat box.
    let pad = (parent_slack * 4.0)
        .max(ext * 1e-3)
        .max(Vec3::splat(1e-3 * ext.max_element()))
        .max(magnitude * (64.0 * f32::EPSILON));
    clipped.padded(pad)
}

/// Whether a primitive's box covers at least half the cell along two axes.
fn spans_cell(b: &Aabb, cell: &Aabb) -> bool {
    let covered = b.max.min(cell.max) - b.min.max(cell.min);
    let half = cell.extent() * 0.5;
    (0..3).filter(|&a| covered[a] >= half[a]).count() >= 2
}

/// About `cells_per_prim` cells per primitive, shaped by the box.
fn child_resolution(n: usize, bounds: &Aabb, cells_per_prim: f32) -> [u32; 3] {
    let ext = bounds.extent();
    let side = (ext.x * ext.y * ext.z / (cells_per_prim * n as f32)).cbrt();
    let pick = |e: f32| ((e / side).round() as u32).clamp(1, 256);
    [pick(ext.x), pick(ext.y), pick(ext.z)]
}

impl Level {
    /// Packs the cell lists `refs[cell_start[c]..cell_start[c + 1]]` of a
    /// grid (triangles first in each list, as insertion leaves them), giving
    /// crowded cells child levels as `policy` says.
    pub fn build(
        world: &World,
        geometry: GridGeometry,
        slack: Vec3,
        cell_start: &[u32],
        refs: &[PrimRef],
        policy: &NestPolicy,
        depth: u32,
    ) -> Level {
        let count = cell_start.len() - 1;
        let mut level = Level {
            geometry,
            cells: Vec::with_capacity(count + 1),
            blocks: Vec::new(),
            block_tris: Vec::new(),
            others: Vec::new(),
            children: Vec::new(),
            occupied: vec![0; count.div_ceil(64)],
        };
        for c in 0..count {
            let list = &refs[cell_start[c] as usize..cell_start[c + 1] as usize];
            let mut entry = PackedCell {
                block: level.blocks.len() as u32,
                other: level.others.len() as u32,
                child: NO_CHILD,
            };
            // A crowded cell's small primitives go to a child grid; the ones
            // spanning most of the cell (a floor, a wall) stay here, or they
            // would stretch the child over the whole cell and crowd it.
            let cell = geometry.cell_bounds(geometry.cell_at(c));
            let mut here: Vec<PrimRef> = list.to_vec();
            if depth < policy.max_depth && list.len() > policy.threshold {
                let (big, small): (Vec<PrimRef>, Vec<PrimRef>) =
                    list.iter().partition(|&&p| spans_cell(&world.bounds_of(p), &cell));
                if small.len() > policy.threshold {
                    let bounds = child_bounds(world, &small, &cell, slack);
                    let res = child_resolution(small.len(), &bounds, policy.cells_per_prim);
                    let g = GridGeometry::new(bounds, res);
                    let (child_slack, starts, child_refs) = insert(world, &g, small.iter().copied());
                    entry.child = level.children.len() as u32;
                    level.children.push(Level::build(
                        world,
                        g,
                        child_slack,
                        &starts,
                        &child_refs,
                        policy,
                        depth + 1,
                    ));
                    here = big;
                }
            }
            let tris = here.iter().take_while(|p| p.shape() == Shape::Triangle).count();
            for chunk in here[..tris].chunks(4) {
                let mut ids = [NO_TRIANGLE; 4];
                for (id, p) in ids.iter_mut().zip(chunk) {
                    *id = p.index() as u32;
                }
                level.blocks.push(Tri4::from_prims(world, chunk.iter().copied()));
                level.block_tris.push(ids);
            }
            level.others.extend_from_slice(&here[tris..]);
            if !here.is_empty() || entry.child != NO_CHILD {
                level.occupied[c / 64] |= 1 << (c % 64);
            }
            level.cells.push(entry);
        }
        level.cells.push(PackedCell {
            block: level.blocks.len() as u32,
            other: level.others.len() as u32,
            child: NO_CHILD,
        });
        level
    }

    /// Bytes of this level and its children.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(self.cells.as_slice())
            + std::mem::size_of_val(self.blocks.as_slice())
            + std::mem::size_of_val(self.block_tris.as_slice())
            + std::mem::size_of_val(self.others.as_slice())
            + std::mem::size_of_val(self.occupied.as_slice())
            + self.children.iter().map(Level::memory_bytes).sum::<usize>()
    }

    /// Child levels at every depth.
    pub fn child_count(&self) -> usize {
        self.children.len() + self.children.iter().map(Level::child_count).sum::<usize>()
    }

    #[inline(always)]
    fn is_occupied(&self, c: usize) -> bool {
        self.occupied[c / 64] & (1 << (c % 64)) != 0
    }

    /// Triangles held by `blocks` (all lanes but the last block's filler).
    #[inline(always)]
    fn lanes_in(&self, blocks: &std::ops::Range<usize>) -> u64 {
        let last = &self.block_tris[blocks.end - 1];
        (4 * (blocks.len() - 1) + last.iter().filter(|&&t| t != NO_TRIANGLE).count()) as u64
    }

    /// Nearest hit nearer than `*t_best` in this level, updating `t_best`
    /// and `best`; `counts` gathers (cells visited, primitive tests).
    #[allow(clippy::too_many_arguments)]
    pub fn closest(
        &self,
        world: &World,
        ray: &Ray,
        ray4: &Ray4,
        tmin: f32,
        t_best: &mut f32,
        best: &mut Option<Hit>,
        counts: &mut [u64; 2],
        stats: &mut RayStats,
    ) {
        self.geometry.walk_cells(ray, tmin, *t_best, |c, t_exit| {
            counts[0] += 1;
            if !self.is_occupied(c) {
                return *t_best <= t_exit;
            }
            let (here, next) = (self.cells[c], self.cells[c + 1]);
            if here.child != NO_CHILD {
                self.children[here.child as usize].closest(world, ray, ray4, tmin, t_best, best, counts, stats);
            }
            let blocks = here.block as usize..next.block as usize;
            if !blocks.is_empty() {
                counts[1] += self.lanes_in(&blocks);
                for b in blocks {
                    if let Some((lane, t)) = self.blocks[b].nearest(ray4, tmin, *t_best) {
                        *t_best = t;
                        *best = Some(Hit {
                            t,
                            prim: PrimRef::new(Shape::Triangle, self.block_tris[b][lane] as usize),
                        });
                    }
                }
            }
            for &p in &self.others[here.other as usize..next.other as usize] {
                if let Some(t) = world.intersect_prim(p, ray, tmin, *t_best, stats) {
                    *t_best = t;
                    *best = Some(Hit { t, prim: p });
                }
            }
            *t_best <= t_exit
        });
    }

    /// Whether anything in this level is hit in `(tmin, tmax)`.
    #[allow(clippy::too_many_arguments)]
    pub fn any(
        &self,
        world: &World,
        ray: &Ray,
        ray4: &Ray4,
        tmin: f32,
        tmax: f32,
        counts: &mut [u64; 2],
        stats: &mut RayStats,
    ) -> bool {
        let mut hit = false;
        self.geometry.walk_cells(ray, tmin, tmax, |c, _| {
            counts[0] += 1;
            if !self.is_occupied(c) {
                return false;
            }
            let (here, next) = (self.cells[c], self.cells[c + 1]);
            if here.child != NO_CHILD
                && self.children[here.child as usize].any(world, ray, ray4, tmin, tmax, counts, stats)
            {
                hit = true;
                return true;
            }
            let blocks = here.block as usize..next.block as usize;
            if !blocks.is_empty() {
                let first = Tri4::first_hit(&self.blocks[blocks.clone()], ray4, tmin, tmax);
                counts[1] += first.map_or_else(|| self.lanes_in(&blocks), |n| n as u64);
                if first.is_some() {
                    hit = true;
                    return true;
                }
            }
            hit = self.others[here.other as usize..next.other as usize]
                .iter()
                .any(|&p| world.intersect_prim(p, ray, tmin, tmax, stats).is_some());
            hit
        });
        hit
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::grid::Grid;
    use crate::accel::{Accelerator, Linear};
    use crate::geometry::Triangle;

    /// A dense cluster of small triangles on a floor spanning the room: the
    /// cluster's cell gets a child, the floor stays with the parent.
    #[test]
    fn crowded_cell_gets_a_child_and_the_floor_stays_above_it() {
        let mut world = World::default();
        let mut tri = |a: Vec3, b: Vec3, c: Vec3| {
            world.triangles.push(Triangle::new(a, b, c, false));
            world.triangle_materials.push(0);
        };
        tri(
            Vec3::new(-50.0, 0.0, -50.0),
            Vec3::new(50.0, 0.0, -50.0),
            Vec3::new(-50.0, 0.0, 50.0),
        );
        tri(
            Vec3::new(50.0, 0.0, 50.0),
            Vec3::new(-50.0, 0.0, 50.0),
            Vec3::new(50.0, 0.0, -50.0),
        );
        for i in 0..200 {
            let p = Vec3::new(1.0 + (i % 10) as f32 * 0.05, 0.1 + (i / 10) as f32 * 0.05, 0.2);
            tri(p, p + Vec3::X * 0.04, p + Vec3::Y * 0.04);
        }
        tri(
            Vec3::new(-50.0, 50.0, 0.0),
            Vec3::new(-49.0, 50.0, 0.0),
            Vec3::new(-50.0, 51.0, 0.0),
        );
        let policy = NestPolicy {
            max_depth: 1,
            threshold: 16,
            cells_per_prim: 1.0,
        };
        let grid = Grid::build_nested(&world, [4, 4, 4], &policy).unwrap();
        assert_eq!(grid.child_count(), 1);
        let child = &grid.level.children[0];
        // The child holds the cluster and not the floor.
        let in_child: usize = child.block_tris.iter().flatten().filter(|&&t| t != NO_TRIANGLE).count();
        assert!(in_child >= 200 && child.block_tris.iter().flatten().all(|&t| t == NO_TRIANGLE || t >= 2));
        // And it sees what brute force sees.
        let mut s = RayStats::default();
        for k in 0..50 {
            let o = Vec3::new(1.25, 0.6, 5.0);
            let d = Vec3::new(-0.3 + k as f32 * 0.012, -0.2 + k as f32 * 0.005, -1.0);
            let ray = Ray::new(o, d);
            assert_eq!(
                grid.intersect(&world, &ray, 0.0, f32::INFINITY, &mut s),
                Linear.intersect(&world, &ray, 0.0, f32::INFINITY, &mut s),
                "ray {k}"
            );
        }
    }
}
