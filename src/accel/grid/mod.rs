//! The uniform grid (the course's `Grid`, extended): primitives inserted into
//! every cell they overlap, rays marched through the cells with 3DDDA.
//!
//! Closest hit: test the primitives of each visited cell, keeping the nearest
//! hit found so far; stop at the end of the first cell whose exit lies beyond
//! that hit. This is the course's "accept a hit only inside the current
//! cell" rule, stated so that a primitive spanning several cells never needs
//! testing twice: every primitive that could be hit before the current cell's
//! exit overlaps a cell already visited, so it has been tested.
//!
//! Insertion is conservative (cell boxes grown by a hair) so that rounding
//! never drops a primitive from a cell its surface touches: the grid returns
//! exactly the hit brute force returns.
//!
//! Two ways to test a cell's primitives:
//! - *packed* (the default): each cell's triangles are copied into
//!   [`Tri4`] blocks next to each other, one SIMD test per four triangles;
//!   a triangle spanning several cells is tested in each (as the course's
//!   grid does), which costs less than asking a mailbox about every lane;
//! - *mailboxed* (`-mailbox`): the cell's primitive references, each tested
//!   once per ray however many cells it spans (the course's extra credit),
//!   remembered in a per-thread mailbox.
//!
//! Either way the hit is the one brute force finds: a retested triangle
//! gives the same distance, which never beats itself.

mod large;
mod packed;
mod query;
mod walk;

use large::LargePrims;
pub use packed::NestPolicy;
use packed::{Level, WalkCode};
use query::{CellQuery, CellRay, WalkCounts};

pub use walk::{CellStep, GridGeometry, GridWalk};

use super::{Accelerator, Kernel};
use crate::error::{Error, Result};
use crate::geometry::{Aabb, Ray};
use crate::stats::RayStats;
use crate::world::{Hit, PrimRef, Shape, World};
use glam::Vec3;
use std::cell::RefCell;
use std::sync::atomic::{AtomicU64, Ordering};

/// Most cells a grid may have: the cell table alone then takes 256 MiB.
pub const MAX_CELLS: u64 = 64 << 20;
/// Largest resolution `-grid auto` picks along one axis.
const AUTO_MAX_AXIS: u32 = 512;
/// Cells per primitive `-grid auto` aims for. With block boxes a crowded
/// cell costs little more than its boxes, so the fastest grids have about
/// a quarter cell per triangle rather than one (see `gridtrace sweep`):
/// fewer steps per ray, fewer mispredicted ones, a smaller cell table.
pub const AUTO_CELLS_PER_PRIM: f32 = 0.25;
/// Small scenes get at least this many cells (but no more than
/// [`AUTO_SMALL_CELLS_PER_PRIM`] per primitive): a few hundred cells cost
/// nothing to build, and a quarter cell per primitive would leave a scene
/// of a hundred triangles a 3x2x3 grid, too coarse to pay.
const AUTO_MIN_CELLS: f32 = 512.0;
const AUTO_SMALL_CELLS_PER_PRIM: f32 = 4.0;

/// Grid resolution as asked for: chosen from the contents, or given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridSpec {
    Auto,
    Cells([u32; 3]),
}

#[derive(Clone, Debug)]
pub struct Grid {
    /// Primitives spanning the scene, tested before the walk (a nested
    /// grid's; a uniform grid keeps every primitive in its cells).
    large: LargePrims,
    geometry: GridGeometry,
    /// Cell `c` holds `prims[cell_start[c]..cell_start[c + 1]]`.
    cell_start: Vec<u32>,
    prims: Vec<PrimRef>,
    /// The same cells packed for SIMD tests, crowded cells perhaps with
    /// child grids.
    level: Level,
    /// Offsets turning a PrimRef into a dense index, for the mailbox.
    dense_offset: [u32; 3],
    dense_len: usize,
    mailbox: bool,
    /// Distinguishes grids in the per-thread mailboxes.
    id: u64,
}

static NEXT_GRID_ID: AtomicU64 = AtomicU64::new(1);

/// Per-thread mailbox: the stamp of the last ray that tested each primitive.
/// Each thread owns its own, so there is no shared mutable state per
/// primitive and results cannot depend on scheduling.
#[derive(Default)]
struct Mailbox {
    owner: u64,
    stamps: Vec<u32>,
    ray: u32,
}

impl Mailbox {
    fn begin(&mut self, owner: u64, len: usize) {
        if self.owner != owner || self.stamps.len() != len {
            self.owner = owner;
            self.stamps.clear();
            self.stamps.resize(len, 0);
            self.ray = 0;
        }
        self.ray = self.ray.wrapping_add(1);
        if self.ray == 0 {
            self.stamps.fill(0);
            self.ray = 1;
        }
    }

    /// True the first time this ray meets primitive `i`.
    #[inline]
    fn first_visit(&mut self, i: usize) -> bool {
        let s = &mut self.stamps[i];
        if *s == self.ray {
            false
        } else {
            *s = self.ray;
            true
        }
    }
}

thread_local! {
    static MAILBOX: RefCell<Mailbox> = RefCell::new(Mailbox::default());
}

/// The box a grid over `world` spans: the bounded primitives' box, padded so
/// that primitives lying on its faces are inside and a flat scene still has
/// cells of non-zero thickness.
pub fn grid_bounds(world: &World) -> Aabb {
    grid_box_around(world.bounds())
}

/// The box a grid over contents bounded by `b` spans (see [`grid_bounds`]).
fn grid_box_around(b: Aabb) -> Aabb {
    if b.is_empty() {
        return Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0));
    }
    let ext = b.extent();
    let scale = ext
        .max_element()
        .max(b.min.abs().max_element())
        .max(b.max.abs().max_element())
        .max(1e-3);
    let pad = Vec3::splat(1e-4 * ext.max_element().max(1e-2 * scale)) + ext * 1e-4;
    b.padded(pad)
}

/// The resolution `-grid auto` chooses: about [`AUTO_CELLS_PER_PRIM`] cells
/// per bounded primitive ([`AUTO_MIN_CELLS`] at least, for small scenes),
/// with cubic cells shaped by the scene's box.
pub fn auto_resolution(world: &World) -> [u32; 3] {
    auto_resolution_over(world.bounded_prims().count(), &grid_bounds(world))
}

/// The resolution `-grid auto` chooses for `count` primitives in a grid
/// spanning `bounds`.
fn auto_resolution_over(count: usize, bounds: &Aabb) -> [u32; 3] {
    let n = count.max(1) as f32;
    let cells = (AUTO_CELLS_PER_PRIM * n).max((AUTO_SMALL_CELLS_PER_PRIM * n).min(AUTO_MIN_CELLS));
    let ext = bounds.extent();
    let volume = ext.x * ext.y * ext.z;
    let side = (volume / cells).cbrt();
    let pick = |e: f32| ((e / side).round() as u32).clamp(1, AUTO_MAX_AXIS);
    [pick(ext.x), pick(ext.y), pick(ext.z)]
}

pub fn check_resolution(cells: [u32; 3]) -> Result<()> {
    if cells.contains(&0) {
        return Err(Error::Usage(format!(
            "grid size {}x{}x{} has a zero axis: every axis needs at least 1 cell",
            cells[0], cells[1], cells[2]
        )));
    }
    let total = cells.iter().map(|&c| c as u64).product::<u64>();
    if total > MAX_CELLS {
        return Err(Error::Usage(format!(
            "grid size {}x{}x{} is {total} cells; at most {MAX_CELLS} are allowed (the cell table would not fit \
             comfortably in memory)",
            cells[0], cells[1], cells[2]
        )));
    }
    // A cell's entry in the table and its share of the lists, at least.
    crate::budget::check(
        || format!("a grid of {}x{}x{} cells", cells[0], cells[1], cells[2]),
        total * 16,
    )
}

/// Inserts `prims` into the cells of `geometry` they overlap: triangles by
/// an exact triangle/box test, spheres by sphere/box distance, ellipsoids
/// by their box. Returns the insertion slack and the cell lists
/// `refs[cell_start[c]..cell_start[c + 1]]`, each in the order of `prims`.
fn insert(
    world: &World,
    geometry: &GridGeometry,
    prims: impl Iterator<Item = PrimRef>,
) -> (Vec3, Vec<u32>, Vec<PrimRef>) {
    let count = geometry.cell_count();
    // A hair of slack so rounding never drops a touching primitive: a
    // fraction of a cell, but never less than a few f32 steps at the
    // grid's coordinates (thin cells of a flat scene are smaller than the
    // rounding of their own bounds).
    let magnitude = geometry.bounds.min.abs().max(geometry.bounds.max.abs());
    let slack = (geometry.cell_size * 1e-4).max(magnitude * (8.0 * f32::EPSILON));
    let mut pairs: Vec<(u32, PrimRef)> = Vec::new();
    for p in prims {
        let b = world.bounds_of(p).padded(slack);
        let lo = geometry.cell_of(b.min);
        let hi = geometry.cell_of(b.max);
        let single = lo == hi;
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let c = [i, j, k];
                    if single || world.touches(p, &geometry.cell_bounds(c).padded(slack)) {
                        pairs.push((geometry.linear(c) as u32, p));
                    }
                }
            }
        }
    }
    // Counting sort by cell; within a cell primitives keep their order.
    let mut cell_start = vec![0u32; count + 1];
    for &(c, _) in &pairs {
        cell_start[c as usize + 1] += 1;
    }
    for c in 0..count {
        cell_start[c + 1] += cell_start[c];
    }
    let mut fill = cell_start.clone();
    let mut refs = vec![PrimRef(0); pairs.len()];
    for (c, p) in pairs {
        let slot = &mut fill[c as usize];
        refs[*slot as usize] = p;
        *slot += 1;
    }
    (slack, cell_start, refs)
}

impl Grid {
    /// Builds a uniform grid of `cells` over the scene's bounded primitives
    /// (planes stay outside the cells).
    pub fn build(world: &World, cells: [u32; 3]) -> Result<Grid> {
        Self::build_nested(world, GridSpec::Cells(cells), &NestPolicy::FLAT)
    }

    /// Builds a grid whose crowded cells get child grids as `policy` says
    /// ([`NestPolicy::FLAT`]: none, and no primitive kept out of the
    /// cells). The grid spans the primitives left in the cells, and
    /// [`GridSpec::Auto`] sizes it for them.
    pub fn build_nested(world: &World, size: GridSpec, policy: &NestPolicy) -> Result<Grid> {
        let (large, in_cells, content) = LargePrims::split(world, world.bounded_prims(), policy.large_prims);
        let bounds = grid_box_around(content);
        let cells = match size {
            GridSpec::Cells(c) => c,
            GridSpec::Auto => auto_resolution_over(in_cells.len(), &bounds),
        };
        check_resolution(cells)?;
        let geometry = GridGeometry::new(bounds, cells);
        let (slack, cell_start, prims) = insert(world, &geometry, in_cells.into_iter());
        let level = Level::build(world, geometry, slack, &cell_start, &prims, policy, 0);
        let t = world.triangles.len() as u32;
        let s = world.spheres.len() as u32;
        Ok(Grid {
            large,
            geometry,
            cell_start,
            prims,
            level,
            dense_offset: [0, t, t + s],
            dense_len: (t + s) as usize + world.ellipsoids.len(),
            mailbox: false,
            id: NEXT_GRID_ID.fetch_add(1, Ordering::Relaxed),
        })
    }

    /// Child grids at every depth (0 for a uniform grid).
    pub fn child_count(&self) -> usize {
        self.level.child_count()
    }

    /// Primitives kept out of the cells and tested once per ray.
    pub fn large_count(&self) -> usize {
        self.large.len()
    }

    /// The copies of the cell walks a grid offers: the baseline, and the
    /// same code compiled for AVX-512.
    pub const KERNELS: [Kernel; 3] = [Kernel::Avx512, Kernel::Sse, Kernel::Scalar];

    /// The copies this CPU runs, fastest first; a build picks the first.
    pub fn kernels() -> Vec<Kernel> {
        Kernel::runnable(&Self::KERNELS)
    }

    /// Builds the grid `policy` describes (see [`Grid::build_nested`]) for
    /// the given copy of the cell walks, as [`crate::accel::Bvh::build_for`]
    /// builds a BVH for one.
    ///
    /// # Panics
    /// If the CPU does not run `kernel`.
    pub fn build_for(world: &World, size: GridSpec, policy: &NestPolicy, kernel: Kernel) -> Result<Grid> {
        Ok(Self::build_nested(world, size, policy)?.with_kernel(kernel))
    }

    /// The grid walked by the given copy of the cell walks, child grids
    /// included.
    ///
    /// # Panics
    /// If the CPU does not run `kernel`.
    pub fn with_kernel(mut self, kernel: Kernel) -> Self {
        assert!(
            Self::kernels().contains(&kernel),
            "this CPU does not run the grid kernel {kernel}"
        );
        self.level.set_code(match kernel {
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => WalkCode::Avx512,
            _ => WalkCode::Baseline,
        });
        self
    }

    /// Which copy of the cell walks runs.
    pub fn kernel(&self) -> Kernel {
        match self.level.code() {
            WalkCode::Baseline if cfg!(target_arch = "x86_64") => Kernel::Sse,
            WalkCode::Baseline => Kernel::Scalar,
            #[cfg(target_arch = "x86_64")]
            WalkCode::Avx512 => Kernel::Avx512,
        }
    }

    /// Tests primitive references with a mailbox, each primitive once per
    /// ray, instead of the packed blocks.
    pub fn with_mailbox(mut self) -> Self {
        self.mailbox = true;
        self
    }

    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    #[inline]
    pub fn cell_prims(&self, c: [u32; 3]) -> &[PrimRef] {
        self.cell_prims_at(self.geometry.linear(c))
    }

    #[inline(always)]
    fn cell_prims_at(&self, i: usize) -> &[PrimRef] {
        &self.prims[self.cell_start[i] as usize..self.cell_start[i + 1] as usize]
    }

    /// Bytes the structure takes: the cell tables, the references and the
    /// packed blocks.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(self.cell_start.as_slice())
            + std::mem::size_of_val(self.prims.as_slice())
            + self.level.memory_bytes()
            + self.large.memory_bytes()
    }

    /// Stored references over all cells (a primitive counts once per cell).
    pub fn reference_count(&self) -> usize {
        self.prims.len()
    }

    pub fn max_cell_count(&self) -> usize {
        self.cell_start
            .windows(2)
            .map(|w| (w[1] - w[0]) as usize)
            .max()
            .unwrap_or(0)
    }

    #[inline]
    fn dense(&self, p: PrimRef) -> usize {
        let base = match p.shape() {
            Shape::Triangle => self.dense_offset[0],
            Shape::Sphere => self.dense_offset[1],
            _ => self.dense_offset[2],
        };
        base as usize + p.index()
    }

    /// Runs `f` with this thread's mailbox prepared for a new ray (none if
    /// it is in use further up this thread's stack).
    #[inline]
    fn in_mailbox<R>(&self, f: impl FnOnce(Option<&mut Mailbox>) -> R) -> R {
        MAILBOX.with(|m| match m.try_borrow_mut() {
            Ok(mut mb) => {
                mb.begin(self.id, self.dense_len);
                f(Some(&mut mb))
            }
            Err(_) => f(None),
        })
    }
}

impl Grid {
    fn intersect_packed(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        let best = world.closest_plane(ray, tmin, tmax, stats);
        let mut q = CellQuery::new(CellRay::new(ray, tmin), tmin, best.map_or(tmax, |h| h.t), best);
        if !self.large.is_empty() {
            self.large.closest(world, &mut q, stats);
        }
        let mut counts = WalkCounts::default();
        self.level.closest(world, &mut q, &mut counts, stats);
        stats.cells_traversed += counts.cells;
        stats.intersections += counts.tests;
        q.best
    }

    fn occluded_packed(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool {
        if world.any_plane(ray, tmin, tmax, stats) {
            return true;
        }
        let r = CellRay::new(ray, tmin);
        if !self.large.is_empty() && self.large.any(world, &r, tmin, tmax, stats) {
            return true;
        }
        let mut counts = WalkCounts::default();
        let hit = self.level.any(world, &r, tmin, tmax, &mut counts, stats);
        stats.cells_traversed += counts.cells;
        stats.intersections += counts.tests;
        hit
    }

    fn intersect_mailboxed(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        let mut best = world.closest_plane(ray, tmin, tmax, stats);
        let mut t_best = best.map_or(tmax, |h| h.t);
        if !self.large.is_empty() {
            let mut q = CellQuery::new(CellRay::new(ray, tmin), tmin, t_best, best);
            self.large.closest(world, &mut q, stats);
            (t_best, best) = (q.t, q.best);
        }
        self.in_mailbox(|mut mailbox| {
            self.geometry
                .walk_cells(ray, &ray.inverse_direction(), tmin, t_best, |c, t_exit| {
                    stats.cells_traversed += 1;
                    for &p in self.cell_prims_at(c) {
                        if let Some(mb) = mailbox.as_deref_mut()
                            && !mb.first_visit(self.dense(p))
                        {
                            continue;
                        }
                        if let Some(t) = world.intersect_prim(p, ray, tmin, Hit::test_limit(t_best, best), stats)
                            && Hit::beats(t, p, t_best, best)
                        {
                            t_best = t;
                            best = Some(Hit { t, prim: p });
                        }
                    }
                    t_best <= t_exit
                });
        });
        best
    }

    fn occluded_mailboxed(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool {
        if world.any_plane(ray, tmin, tmax, stats)
            || (!self.large.is_empty() && self.large.any(world, &CellRay::new(ray, tmin), tmin, tmax, stats))
        {
            return true;
        }
        self.in_mailbox(|mut mailbox| {
            let mut hit = false;
            self.geometry
                .walk_cells(ray, &ray.inverse_direction(), tmin, tmax, |c, _| {
                    stats.cells_traversed += 1;
                    hit = self.cell_prims_at(c).iter().any(|&p| {
                        let first = mailbox.as_deref_mut().is_none_or(|mb| mb.first_visit(self.dense(p)));
                        first && world.intersect_prim(p, ray, tmin, tmax, stats).is_some()
                    });
                    hit
                });
            hit
        })
    }
}

impl Accelerator for Grid {
    fn intersect(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        if self.mailbox {
            self.intersect_mailboxed(world, ray, tmin, tmax, stats)
        } else {
            self.intersect_packed(world, ray, tmin, tmax, stats)
        }
    }

    fn occluded(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool {
        if self.mailbox {
            self.occluded_mailboxed(world, ray, tmin, tmax, stats)
        } else {
            self.occluded_packed(world, ray, tmin, tmax, stats)
        }
    }

    fn grid_cells(&self) -> [u32; 3] {
        self.geometry.cells
    }
}

/// The grid as a modelling primitive: one opaque/transparent flag per cell.
/// Spheres are rasterised by cell centres (a cell is opaque if its centre is
/// inside the sphere), other primitives mark the cells they overlap.
pub fn rasterize_occupancy(world: &World, cells: [u32; 3]) -> Result<(GridGeometry, Vec<bool>)> {
    check_resolution(cells)?;
    let grid = Grid::build(world, cells)?;
    let g = *grid.geometry();
    let mut opaque = vec![false; g.cell_count()];
    for k in 0..cells[2] {
        for j in 0..cells[1] {
            for i in 0..cells[0] {
                let c = [i, j, k];
                let center = g.center_of(c);
                opaque[g.linear(c)] = grid.cell_prims(c).iter().any(|&p| match p.shape() {
                    Shape::Sphere => {
                        let s = &world.spheres[p.index()];
                        (center - s.center).length_squared() <= s.radius * s.radius
                    }
                    _ => true,
                });
            }
        }
    }
    Ok((g, opaque))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(count: usize, ext: Vec3) -> [u32; 3] {
        auto_resolution_over(count, &Aabb::new(Vec3::ZERO, ext))
    }

    #[test]
    fn auto_gives_a_quarter_cell_per_primitive_and_small_scenes_512() {
        // Large scenes: a quarter cell per primitive, cubic cells.
        assert_eq!(cells(1_000_000, Vec3::ONE), [63, 63, 63]);
        assert_eq!(cells(40_000, Vec3::new(4.0, 1.0, 4.0)), [34, 9, 34]);
        // Small ones: 512 cells, or 4 per primitive below 128.
        assert_eq!(cells(1_000, Vec3::ONE), [8, 8, 8]);
        assert_eq!(cells(16, Vec3::ONE), [4, 4, 4]);
        assert_eq!(cells(0, Vec3::ONE), [2, 2, 2]);
        // Flat boxes keep at least one cell along the flat axis.
        assert_eq!(cells(4_000, Vec3::new(10.0, 0.001, 10.0))[1], 1);
    }

    /// Each copy `kernels` names walks as that copy, the first is the one a
    /// build picks, child grids included, and all find the same hits; a name
    /// this CPU cannot run gives nothing.
    #[test]
    fn every_kernel_this_cpu_runs_can_be_asked_for_by_name() {
        use crate::geometry::Triangle;
        let mut next = crate::accel::test_numbers(0x9e37_79b9);
        // Triangles spread over a large box, and a dense clump in one corner
        // that the nesting rule gives a child grid.
        let mut world = World::default();
        for k in 0..1200 {
            let (centre, size) = if k < 300 {
                (Vec3::new(next(), next(), next()) * 100.0, 3.0)
            } else {
                (Vec3::new(next(), next(), next()) * 2.0, 0.2)
            };
            let corner = |next: &mut dyn FnMut() -> f32| centre + Vec3::new(next(), next(), next()) * size;
            let (a, b, c) = (corner(&mut next), corner(&mut next), corner(&mut next));
            world.triangles.push(Triangle::new(a, b, c, false));
            world.triangle_materials.push(0);
        }
        let build = || Grid::build_nested(&world, GridSpec::Auto, &NestPolicy::DEFAULT).unwrap();
        assert!(build().child_count() > 0, "the clump has a child grid");
        let rays: Vec<Ray> = (0..600)
            .map(|k| {
                let target = if k % 2 == 0 {
                    Vec3::new(next(), next(), next()) * 2.0
                } else {
                    Vec3::new(next(), next(), next()) * 100.0
                };
                let origin = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 300.0;
                Ray::new(origin, target - origin)
            })
            .collect();
        let hits_of = |grid: &Grid| crate::accel::test_hit_bits(grid, &world, &rays);
        let reference = hits_of(&build());
        assert!(reference.iter().flatten().count() > 100, "the rays hit something");
        let names = Grid::kernels();
        assert_eq!(names[0], build().kernel());
        for &kernel in &names {
            let grid = build().with_kernel(kernel);
            assert_eq!(grid.kernel(), kernel);
            assert_eq!(hits_of(&grid), reference, "{kernel}");
        }
    }
}
