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

use super::query::{CellQuery, CellRay, WalkCounts};
use super::{GridGeometry, insert};
use crate::accel::simd::{Boxes4, Tri4, nearest_lane, widen};
use crate::geometry::Aabb;
use crate::stats::RayStats;
use crate::world::{Hit, PrimRef, Shape, World};
use glam::Vec3;

/// Filler in [`Level::block_tris`] lanes without a triangle.
pub(super) const NO_TRIANGLE: u32 = u32::MAX;
/// [`PackedCell::child`] of a cell without a child level.
const NO_CHILD: u32 = u32::MAX;
/// A cell of at least this many blocks keeps their boxes, and a ray tests
/// those (four at once) before the blocks. Below it the box test costs more
/// than the block tests it saves.
const BOXED_BLOCKS: usize = 3;

/// Which compiled copy of the cell walks ([`Level::closest`],
/// [`Level::any`]) a level runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WalkCode {
    /// The baseline (SSE2 on x86-64, scalar elsewhere), which runs on
    /// every CPU of the target.
    Baseline,
    /// The same code compiled for AVX-512 F and VL, chosen where the CPU
    /// has it: the same SSE arithmetic in VEX and EVEX encoding, so the
    /// same bits, and it tests two blocks of a cell as one 8-lane test.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl WalkCode {
    /// The fastest copy this CPU runs.
    fn detect() -> WalkCode {
        #[cfg(target_arch = "x86_64")]
        if crate::accel::kernel::cpu_has_avx512() {
            return WalkCode::Avx512;
        }
        WalkCode::Baseline
    }
}

/// The blocks a walk tests next: one, or two as one 8-lane test, which
/// stands for testing the first and then the second.
#[derive(Clone, Copy, Debug)]
enum Blocks {
    One(usize),
    Two(usize, usize),
}

/// When cells get child grids.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NestPolicy {
    /// Levels below the top; 0 is the plain uniform grid.
    pub max_depth: u32,
    /// A cell with more primitive references than this gets a child.
    pub threshold: usize,
    /// Child resolution: about this many cells per primitive of the cell.
    pub cells_per_prim: f32,
    /// At most this many primitives spanning the scene (see
    /// [`LargePrims`](super::large::LargePrims)) are kept out of the cells
    /// and tested once per ray; 0 keeps every primitive in the cells.
    pub large_prims: usize,
}

impl NestPolicy {
    pub const FLAT: NestPolicy = NestPolicy {
        max_depth: 0,
        threshold: usize::MAX,
        cells_per_prim: 0.0,
        large_prims: 0,
    };

    /// What `-accel nested` builds: a child only for a cell crowded enough
    /// that its walk pays for itself, two levels at most, and the floors
    /// and walls of a room kept out of the cells.
    pub const DEFAULT: NestPolicy = NestPolicy {
        max_depth: 2,
        threshold: 256,
        cells_per_prim: super::AUTO_CELLS_PER_PRIM,
        large_prims: 16,
    };
}

/// Where a cell's packed data starts (it ends where the next cell's does).
#[derive(Clone, Copy, Debug)]
struct PackedCell {
    block: u32,
    other: u32,
    child: u32,
    /// First group of the cell's block boxes in [`Level::block_boxes`] (a
    /// cell of fewer than [`BOXED_BLOCKS`] blocks has none).
    boxes: u32,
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
    /// The boxes of a boxed cell's blocks, four to a group, lane `i` of the
    /// cell's group `g` bounding its block `4 g + i`; unused lanes hold the
    /// inverted box, which no ray meets.
    block_boxes: Vec<Boxes4>,
    others: Vec<PrimRef>,
    children: Vec<Level>,
    /// Bit per cell, set when the cell holds anything. Most cells of a mesh
    /// grid are empty, and this table (a bit per cell) stays in cache where
    /// `cells` (16 bytes per cell) does not.
    occupied: Vec<u64>,
    /// Which copy of the walks runs; the same at every level.
    code: WalkCode,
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

/// The box of the first `lanes` triangles of a block, from the block's own
/// vertex and edges (already at hand; the world's per-triangle boxes were a
/// tenth of the grid build), padded as `World::bounds_of` pads them.
fn block_bounds(block: &Tri4, lanes: usize) -> Aabb {
    let mut b = Aabb::EMPTY;
    for lane in 0..lanes {
        let v0 = Vec3::new(block.v0[0][lane], block.v0[1][lane], block.v0[2][lane]);
        let e1 = Vec3::new(block.e1[0][lane], block.e1[1][lane], block.e1[2][lane]);
        let e2 = Vec3::new(block.e2[0][lane], block.e2[1][lane], block.e2[2][lane]);
        let (v1, v2) = (v0 + e1, v0 + e2);
        b = b.union(Aabb::new(v0.min(v1).min(v2), v0.max(v1).max(v2)));
    }
    b.padded_for_rounding()
}

/// Up to four triangles as one SIMD block, with the triangle index of each
/// lane ([`NO_TRIANGLE`] in unused ones).
pub(super) fn pack_block(world: &World, tris: &[PrimRef]) -> (Tri4, [u32; 4]) {
    let mut ids = [NO_TRIANGLE; 4];
    for (id, p) in ids.iter_mut().zip(tris) {
        *id = p.index() as u32;
    }
    (Tri4::from_prims(world, tris.iter().copied()), ids)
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
        // Room for every cell's blocks and box groups as if none had a child
        // (growing them by doubling copied tens of megabytes per build).
        let (mut nblocks, mut ngroups) = (0, 0);
        for c in 0..count {
            let list = &refs[cell_start[c] as usize..cell_start[c + 1] as usize];
            let blocks = list.iter().filter(|p| p.shape() == Shape::Triangle).count().div_ceil(4);
            nblocks += blocks;
            if blocks >= BOXED_BLOCKS {
                ngroups += blocks.div_ceil(4);
            }
        }
        let mut level = Level {
            geometry,
            cells: Vec::with_capacity(count + 1),
            blocks: Vec::with_capacity(nblocks),
            block_tris: Vec::with_capacity(nblocks),
            block_boxes: Vec::with_capacity(ngroups),
            others: Vec::new(),
            children: Vec::new(),
            occupied: vec![0; count.div_ceil(64)],
            code: WalkCode::detect(),
        };
        for c in 0..count {
            let list = &refs[cell_start[c] as usize..cell_start[c + 1] as usize];
            let mut entry = PackedCell {
                block: level.blocks.len() as u32,
                other: level.others.len() as u32,
                child: NO_CHILD,
                boxes: level.block_boxes.len() as u32,
            };
            if list.is_empty() {
                level.cells.push(entry);
                continue;
            }
            // A crowded cell's small primitives go to a child grid; the ones
            // spanning most of the cell (a floor, a wall) stay here, or they
            // would stretch the child over the whole cell and crowd it.
            let mut kept_here = None;
            if depth < policy.max_depth && list.len() > policy.threshold {
                let cell = geometry.cell_bounds(geometry.cell_at(c));
                let (big, small): (Vec<PrimRef>, Vec<PrimRef>) =
                    list.iter().partition(|&&p| world.bounds_of(p).spans(&cell));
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
                    kept_here = Some(big);
                }
            }
            let here = kept_here.as_deref().unwrap_or(list);
            let tris = here.iter().take_while(|p| p.shape() == Shape::Triangle).count();
            // Blocks take the triangles in insertion (mesh) order, which in
            // real meshes keeps neighbours together: their boxes are tight
            // (sorting them along a Morton curve gives no fewer tests).
            let boxed = tris.div_ceil(4) >= BOXED_BLOCKS;
            for (i, chunk) in here[..tris].chunks(4).enumerate() {
                let (block, ids) = pack_block(world, chunk);
                level.blocks.push(block);
                level.block_tris.push(ids);
                if boxed {
                    if i % 4 == 0 {
                        level.block_boxes.push(Boxes4::EMPTY);
                    }
                    let b = block_bounds(&block, chunk.len());
                    level
                        .block_boxes
                        .last_mut()
                        .expect("group pushed")
                        .set(i % 4, b.min, b.max);
                }
            }
            level.others.extend_from_slice(&here[tris..]);
            if !here.is_empty() || entry.child != NO_CHILD {
                level.occupied[c / 64] |= 1 << (c % 64);
            }
            level.cells.push(entry);
        }
        if !level.children.is_empty() {
            // The children took part of what was reserved.
            level.blocks.shrink_to_fit();
            level.block_tris.shrink_to_fit();
            level.block_boxes.shrink_to_fit();
        }
        level.cells.push(PackedCell {
            block: level.blocks.len() as u32,
            other: level.others.len() as u32,
            child: NO_CHILD,
            boxes: level.block_boxes.len() as u32,
        });
        level
    }

    /// Bytes of this level and its children.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(self.cells.as_slice())
            + std::mem::size_of_val(self.blocks.as_slice())
            + std::mem::size_of_val(self.block_tris.as_slice())
            + std::mem::size_of_val(self.block_boxes.as_slice())
            + std::mem::size_of_val(self.others.as_slice())
            + std::mem::size_of_val(self.occupied.as_slice())
            + self.children.iter().map(Level::memory_bytes).sum::<usize>()
    }

    /// Which copy of the walks runs.
    pub fn code(&self) -> WalkCode {
        self.code
    }

    /// Makes this level and its children run `code` (tests compare the
    /// copies); `code` must be one the CPU runs, as [`WalkCode::Baseline`]
    /// always is.
    pub fn set_code(&mut self, code: WalkCode) {
        assert!(
            code == WalkCode::Baseline || code == WalkCode::detect(),
            "{code:?} does not run here"
        );
        self.code = code;
        for child in &mut self.children {
            child.set_code(code);
        }
    }

    /// Child levels at every depth.
    pub fn child_count(&self) -> usize {
        self.children.len() + self.children.iter().map(Level::child_count).sum::<usize>()
    }

    #[inline(always)]
    fn is_occupied(&self, c: usize) -> bool {
        self.occupied[c / 64] & (1 << (c % 64)) != 0
    }

    /// Triangles in block `b` of a cell whose blocks end at `end`: only the
    /// last is partly filler.
    #[inline(always)]
    fn lanes_of(&self, b: usize, end: usize) -> u64 {
        if b + 1 < end {
            4
        } else {
            self.block_tris[b].iter().filter(|&&t| t != NO_TRIANGLE).count() as u64
        }
    }

    /// The blocks of cell `here` (followed by `next`) that `r` may hit in
    /// `(tmin, tmax)`, in order: all of them, or, for a boxed cell, those
    /// whose box the ray meets. `tmax` is read before each group of four.
    /// Each goes to `visit` as [`Blocks::One`], or with `PAIRS` (the
    /// AVX-512 copy) two at a time as [`Blocks::Two`] as long as two are
    /// left; a visit that returns true ends the cell.
    #[inline(always)]
    fn for_blocks_met<const PAIRS: bool>(
        &self,
        here: PackedCell,
        next: PackedCell,
        r: &CellRay,
        tmin: f32,
        tmax: impl Fn() -> f32,
        mut visit: impl FnMut(Blocks) -> bool,
    ) -> bool {
        let (first, end) = (here.block as usize, next.block as usize);
        if end - first < BOXED_BLOCKS {
            // Plain loops: `Iterator::any` stayed out of line, a call per
            // cell, compiled for the baseline in the AVX-512 copy too.
            let mut b = first;
            while PAIRS && b + 1 < end {
                if visit(Blocks::Two(b, b + 1)) {
                    return true;
                }
                b += 2;
            }
            while b < end {
                if visit(Blocks::One(b)) {
                    return true;
                }
                b += 1;
            }
            return false;
        }
        let groups = &self.block_boxes[here.boxes as usize..next.boxes as usize];
        for (g, boxes) in groups.iter().enumerate() {
            let mut met = r.meets(boxes, tmin, widen(tmax(), r.slack));
            // The lowest block left in `met`, taken out of it.
            let take = |met: &mut u32| {
                let b = first + 4 * g + met.trailing_zeros() as usize;
                *met &= *met - 1;
                b
            };
            while PAIRS && met & met.wrapping_sub(1) != 0 {
                let (a, b) = (take(&mut met), take(&mut met));
                if visit(Blocks::Two(a, b)) {
                    return true;
                }
            }
            while met != 0 {
                if visit(Blocks::One(take(&mut met))) {
                    return true;
                }
            }
        }
        false
    }

    /// Blocks `a` and `b` as one 8-lane test, lanes 0-3 `a`'s (see
    /// [`Tri4::intersect_two_avx`]); each lane as [`Tri4::intersect`]
    /// computes it.
    ///
    /// # Safety
    /// The CPU must have AVX: only the AVX-512 copy of the walks calls it.
    #[inline(always)]
    unsafe fn test_pair(&self, a: usize, b: usize, r: &CellRay, tmin: f32, tmax: f32) -> ([f32; 8], u32) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: the caller's promise.
            unsafe { Tri4::intersect_two_avx(&self.blocks[a], &self.blocks[b], r.ray, tmin, tmax) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let (ta, ma) = self.blocks[a].intersect(&r.ray4, tmin, tmax);
            let (tb, mb) = self.blocks[b].intersect(&r.ray4, tmin, tmax);
            let mut t = [0.0; 8];
            t[..4].copy_from_slice(&ta);
            t[4..].copy_from_slice(&tb);
            (t, ma | mb << 4)
        }
    }

    /// The nearest hit in this level nearer than `q.t`, updating `q`.
    pub fn closest(&self, world: &World, q: &mut CellQuery, counts: &mut WalkCounts, stats: &mut RayStats) {
        #[cfg(target_arch = "x86_64")]
        if self.code == WalkCode::Avx512 {
            // SAFETY: a level runs this copy only where the CPU has its
            // features (`WalkCode::detect`, `set_code`).
            return unsafe { self.closest_avx512(world, q, counts, stats) };
        }
        self.closest_walk::<false>(world, q, counts, stats);
    }

    /// # Safety
    /// The CPU must have AVX2, AVX-512 F and AVX-512 VL.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl")]
    unsafe fn closest_avx512(&self, world: &World, q: &mut CellQuery, counts: &mut WalkCounts, stats: &mut RayStats) {
        self.closest_walk::<true>(world, q, counts, stats);
    }

    /// The walk [`Level::closest`] runs, inlined into each copy, closures
    /// and all (a closure left out of line is shared by the copies and
    /// compiled for the baseline). `PAIRS`: test blocks two at a time
    /// (only the AVX-512 copy; see [`Level::for_blocks_met`]).
    #[inline(always)]
    fn closest_walk<const PAIRS: bool>(
        &self,
        world: &World,
        q: &mut CellQuery,
        counts: &mut WalkCounts,
        stats: &mut RayStats,
    ) {
        // The cell count and the best distance are locals, which stay in
        // registers over empty cells: through the references every cell
        // read and wrote memory.
        let mut cells = 0u64;
        let mut t_near = q.t;
        let (ray, inv_dir, tmin) = (q.ray.ray, q.ray.slab.inv_dir, q.tmin);
        self.geometry.walk_cells(
            ray,
            &inv_dir,
            tmin,
            t_near,
            #[inline(always)]
            |c, t_exit| {
                cells += 1;
                if self.is_occupied(c) {
                    // SAFETY: `PAIRS` only in the AVX-512 copy (`closest_avx512`).
                    t_near = unsafe { self.closest_in_cell_out::<PAIRS>(world, q, c, t_near, counts, stats) };
                }
                t_near <= t_exit
            },
        );
        q.t = t_near;
        counts.cells += cells;
    }

    /// One occupied cell of [`Level::closest_walk`]: its nearest hit
    /// nearer than `t_near`, through the out-of-line copy of
    /// [`Level::closest_in_cell`] that fits the walk's.
    ///
    /// Out of line, the cell test leaves the registers to the walk: inlined
    /// into it, LLVM kept the walk's crossing distances on the stack, and
    /// each step over an empty cell loaded them back and stored the one it
    /// advanced. Now a step over an empty cell touches no stack, and only
    /// an occupied cell pays for the call (its spills around it). The
    /// any-hit walk, which stops at its first hit, keeps its test inlined:
    /// there the call did not pay.
    ///
    /// # Safety
    /// `PAIRS` only in the AVX-512 copy, where the CPU has its features.
    #[inline(always)]
    unsafe fn closest_in_cell_out<const PAIRS: bool>(
        &self,
        world: &World,
        q: &mut CellQuery,
        c: usize,
        t_near: f32,
        counts: &mut WalkCounts,
        stats: &mut RayStats,
    ) -> f32 {
        #[cfg(target_arch = "x86_64")]
        if PAIRS {
            // SAFETY: the caller's promise.
            return unsafe { self.closest_in_cell_avx512(world, q, c, t_near, counts, stats) };
        }
        self.closest_in_cell_baseline(world, q, c, t_near, counts, stats)
    }

    #[inline(never)]
    fn closest_in_cell_baseline(
        &self,
        world: &World,
        q: &mut CellQuery,
        c: usize,
        t_near: f32,
        counts: &mut WalkCounts,
        stats: &mut RayStats,
    ) -> f32 {
        self.closest_in_cell::<false>(world, q, c, t_near, counts, stats)
    }

    /// # Safety
    /// The CPU must have AVX2, AVX-512 F and AVX-512 VL.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl")]
    #[inline(never)]
    unsafe fn closest_in_cell_avx512(
        &self,
        world: &World,
        q: &mut CellQuery,
        c: usize,
        t_near: f32,
        counts: &mut WalkCounts,
        stats: &mut RayStats,
    ) -> f32 {
        self.closest_in_cell::<true>(world, q, c, t_near, counts, stats)
    }

    /// The cell test of [`Level::closest_in_cell_out`]: the cell's child
    /// level, blocks and other primitives, for a hit nearer than `t_near`;
    /// returns the nearest distance, hit or not.
    #[inline(always)]
    fn closest_in_cell<const PAIRS: bool>(
        &self,
        world: &World,
        q: &mut CellQuery,
        c: usize,
        mut t_near: f32,
        counts: &mut WalkCounts,
        stats: &mut RayStats,
    ) -> f32 {
        let (here, next) = (self.cells[c], self.cells[c + 1]);
        if here.child != NO_CHILD {
            // The walk keeps its own bound in `t_near`; `q.t` is the
            // child's to start from and leave its nearest in.
            q.t = t_near;
            self.children[here.child as usize].closest(world, q, counts, stats);
            t_near = q.t;
        }
        let (r, tmin, tests, best) = (&q.ray, q.tmin, &mut counts.tests, &mut q.best);
        let end = next.block as usize;
        let t_cur = std::cell::Cell::new(t_near);
        // The bound of the block tests: through the best distance, so that
        // a hit exactly as near is seen and the closest-hit rule decides.
        let t_limit = std::cell::Cell::new(q.t_limit);
        let prim_of = |b: usize, lane: usize| PrimRef::new(Shape::Triangle, self.block_tris[b][lane] as usize);
        let mut found = |prim: PrimRef, t: f32| {
            if Hit::beats(t, prim, t_cur.get(), *best) {
                t_cur.set(t);
                t_limit.set(Hit::limit_above(t));
                *best = Some(Hit { t, prim });
            }
        };
        self.for_blocks_met::<PAIRS>(
            here,
            next,
            r,
            tmin,
            #[inline(always)]
            || t_cur.get(),
            #[inline(always)]
            |blocks| {
                match blocks {
                    Blocks::One(b) => {
                        *tests += self.lanes_of(b, end);
                        let block_prim = |lane| prim_of(b, lane);
                        if let Some((lane, t)) = self.blocks[b].nearest(&r.ray4, tmin, t_limit.get(), block_prim) {
                            found(block_prim(lane), t);
                        }
                    }
                    Blocks::Two(a, b) => {
                        *tests += self.lanes_of(a, end) + self.lanes_of(b, end);
                        // SAFETY: pairs come only in the AVX-512 copy.
                        let (t, mask) = unsafe { self.test_pair(a, b, r, tmin, t_limit.get()) };
                        let pair_prim = |lane: usize| prim_of(if lane < 4 { a } else { b }, lane % 4);
                        if let Some((lane, t)) = nearest_lane(&t, mask, pair_prim) {
                            found(pair_prim(lane), t);
                        }
                    }
                }
                false
            },
        );
        t_near = t_cur.get();
        let mut limit = t_limit.get();
        for &p in &self.others[here.other as usize..next.other as usize] {
            if let Some(t) = world.intersect_prim(p, r.ray, tmin, limit, stats)
                && Hit::beats(t, p, t_near, *best)
            {
                t_near = t;
                limit = Hit::limit_above(t);
                *best = Some(Hit { t, prim: p });
            }
        }
        q.t_limit = limit;
        t_near
    }

    /// Whether anything in this level is hit in `(tmin, tmax)`.
    pub fn any(
        &self,
        world: &World,
        r: &CellRay,
        tmin: f32,
        tmax: f32,
        counts: &mut WalkCounts,
        stats: &mut RayStats,
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self.code == WalkCode::Avx512 {
            // SAFETY: as in `closest`.
            return unsafe { self.any_avx512(world, r, tmin, tmax, counts, stats) };
        }
        self.any_walk::<false>(world, r, tmin, tmax, counts, stats)
    }

    /// # Safety
    /// The CPU must have AVX2, AVX-512 F and AVX-512 VL.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl")]
    unsafe fn any_avx512(
        &self,
        world: &World,
        r: &CellRay,
        tmin: f32,
        tmax: f32,
        counts: &mut WalkCounts,
        stats: &mut RayStats,
    ) -> bool {
        self.any_walk::<true>(world, r, tmin, tmax, counts, stats)
    }

    /// The walk [`Level::any`] runs (inlined as `closest_walk` is).
    #[inline(always)]
    fn any_walk<const PAIRS: bool>(
        &self,
        world: &World,
        r: &CellRay,
        tmin: f32,
        tmax: f32,
        counts: &mut WalkCounts,
        stats: &mut RayStats,
    ) -> bool {
        // Local counters, as in `closest_walk`.
        let (mut cells, mut tests) = (0u64, 0u64);
        let mut hit = false;
        self.geometry.walk_cells(
            r.ray,
            &r.slab.inv_dir,
            tmin,
            tmax,
            #[inline(always)]
            |c, _| {
                cells += 1;
                if !self.is_occupied(c) {
                    return false;
                }
                let (here, next) = (self.cells[c], self.cells[c + 1]);
                if here.child != NO_CHILD && self.children[here.child as usize].any(world, r, tmin, tmax, counts, stats)
                {
                    hit = true;
                    return true;
                }
                let end = next.block as usize;
                hit = self.for_blocks_met::<PAIRS>(
                    here,
                    next,
                    r,
                    tmin,
                    #[inline(always)]
                    || tmax,
                    #[inline(always)]
                    |blocks| match blocks {
                        Blocks::One(b) => {
                            tests += self.lanes_of(b, end);
                            self.blocks[b].intersect(&r.ray4, tmin, tmax).1 != 0
                        }
                        Blocks::Two(a, b) => {
                            // SAFETY: pairs come only in the AVX-512 copy.
                            let (_, mask) = unsafe { self.test_pair(a, b, r, tmin, tmax) };
                            // What testing `a` and then, if it missed, `b` counts.
                            tests += self.lanes_of(a, end) + if mask & 0xf == 0 { self.lanes_of(b, end) } else { 0 };
                            mask != 0
                        }
                    },
                );
                // A plain loop, as in `for_blocks_met`.
                for &p in &self.others[here.other as usize..next.other as usize] {
                    if hit {
                        break;
                    }
                    hit = world.intersect_prim(p, r.ray, tmin, tmax, stats).is_some();
                }
                hit
            },
        );
        counts.cells += cells;
        counts.tests += tests;
        hit
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::grid::{Grid, GridSpec};
    use crate::accel::{Accelerator, Linear};
    use crate::geometry::{Ray, Triangle};

    /// A one-cell grid of 10 clusters of 4 triangles (10 blocks, three box
    /// groups, the last part empty): rays see brute force's hits, and a ray
    /// aimed at one cluster tests only the blocks whose boxes it meets.
    #[test]
    fn boxed_cell_tests_only_the_blocks_a_ray_meets() {
        let mut world = World::default();
        for k in 0..10 {
            let base = Vec3::new(k as f32 * 2.0, (k % 3) as f32, 0.0);
            for i in 0..4 {
                let p = base + Vec3::new(0.1 * i as f32, 0.0, 0.05 * i as f32);
                world
                    .triangles
                    .push(Triangle::new(p, p + Vec3::X * 0.5, p + Vec3::Y * 0.5, false));
                world.triangle_materials.push(0);
            }
        }
        let grid = Grid::build(&world, [1, 1, 1]).unwrap();
        let level = &grid.level;
        assert_eq!((level.blocks.len(), level.block_boxes.len()), (10, 3));
        // Unused lanes of the last group hold the inverted box.
        assert_eq!(level.block_boxes[2].planes[0][2..], [f32::INFINITY; 2]);

        let mut s = RayStats::default();
        let mut any_hits = 0;
        for k in 0..400u32 {
            // Aimed at a point around cluster k % 10, from an angle.
            let (u, v) = ((k * 37 % 101) as f32 / 101.0, (k * 61 % 103) as f32 / 103.0);
            let c = k % 10;
            let target = Vec3::new(c as f32 * 2.0 + u * 0.9, (c % 3) as f32 + v * 0.6, 0.1);
            let o = target + Vec3::new(u - 0.5, v - 0.5, 6.0);
            let ray = Ray::new(o, target - o);
            let got = grid.intersect(&world, &ray, 0.0, f32::INFINITY, &mut s);
            assert_eq!(
                got,
                Linear.intersect(&world, &ray, 0.0, f32::INFINITY, &mut s),
                "ray {k}"
            );
            assert_eq!(
                grid.occluded(&world, &ray, 0.0, f32::INFINITY, &mut s),
                got.is_some(),
                "shadow ray {k}"
            );
            any_hits += got.is_some() as usize;
        }
        assert!(any_hits > 100, "the rays must hit something: {any_hits}");

        // Straight down the z axis through the middle of cluster 4 only.
        let ray = Ray::new(Vec3::new(8.2, 1.2, 5.0), Vec3::new(0.0, 0.0, -1.0));
        let mut s = RayStats::default();
        let hit = grid
            .intersect(&world, &ray, 0.0, f32::INFINITY, &mut s)
            .expect("hits cluster 4");
        assert!((16..20).contains(&hit.prim.index()), "{hit:?}");
        assert_eq!((s.intersections, s.cells_traversed), (4, 1));
    }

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
            large_prims: 0,
        };
        let grid = Grid::build_nested(&world, GridSpec::Cells([4, 4, 4]), &policy).unwrap();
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
