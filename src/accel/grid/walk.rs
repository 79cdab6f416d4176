//! 3DDDA (Amanatides & Woo): the cells a ray segment passes through, in
//! order, with the parameter interval spent in each.
//!
//! This one iterator serves the fast ray cast, the grid visualisation and the
//! `march` command, so what the user sees printed is what the tracer does.
//!
//! Ties: when the ray leaves a cell through an edge or a corner (two or three
//! axes cross at the same `t`), the walk steps one axis at a time, x before y
//! before z, visiting the cells in between with an empty interval. That keeps
//! every step a move to a face neighbour and never skips a cell the ray
//! touches.

use crate::geometry::{Aabb, Ray};
use glam::Vec3;

/// The box a grid covers and how it is divided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridGeometry {
    pub bounds: Aabb,
    pub cells: [u32; 3],
    pub cell_size: Vec3,
    /// `1 / cell_size`: locating a point multiplies (a division per axis
    /// was a visible part of each walk's setup).
    pub inv_cell_size: Vec3,
}

impl GridGeometry {
    pub fn new(bounds: Aabb, cells: [u32; 3]) -> Self {
        let n = Vec3::new(cells[0] as f32, cells[1] as f32, cells[2] as f32);
        let cell_size = bounds.extent() / n;
        GridGeometry {
            bounds,
            cells,
            cell_size,
            inv_cell_size: Vec3::ONE / cell_size,
        }
    }

    pub fn cell_count(&self) -> usize {
        self.cells.iter().map(|&n| n as usize).product()
    }

    /// Cell (i, j, k) of a linear index.
    pub fn cell_at(&self, linear: usize) -> [u32; 3] {
        let (nx, ny) = (self.cells[0] as usize, self.cells[1] as usize);
        [
            (linear % nx) as u32,
            (linear / nx % ny) as u32,
            (linear / (nx * ny)) as u32,
        ]
    }

    /// Linear index of cell (i, j, k): x fastest.
    #[inline]
    pub fn linear(&self, c: [u32; 3]) -> usize {
        (c[0] as usize) + self.cells[0] as usize * (c[1] as usize + self.cells[1] as usize * c[2] as usize)
    }

    pub fn cell_bounds(&self, c: [u32; 3]) -> Aabb {
        let lo = self.bounds.min + Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) * self.cell_size;
        let hi = self.bounds.min + Vec3::new((c[0] + 1) as f32, (c[1] + 1) as f32, (c[2] + 1) as f32) * self.cell_size;
        // The last cell ends exactly on the box, whatever the rounding.
        let hi = Vec3::select(
            glam::BVec3::new(
                c[0] + 1 == self.cells[0],
                c[1] + 1 == self.cells[1],
                c[2] + 1 == self.cells[2],
            ),
            self.bounds.max,
            hi,
        );
        Aabb::new(lo, hi)
    }

    /// The cell holding point `p`, clamped into the grid.
    pub fn cell_of(&self, p: Vec3) -> [u32; 3] {
        let rel = (p - self.bounds.min) * self.inv_cell_size;
        let mut c = [0u32; 3];
        for a in 0..3 {
            // Truncation is floor for the non-negative values kept; `as`
            // maps NaN to 0 (and saturates), and avoids a libm floor call.
            let v = rel[a];
            c[a] = if v > 0.0 { (v as u32).min(self.cells[a] - 1) } else { 0 };
        }
        c
    }

    pub fn center_of(&self, c: [u32; 3]) -> Vec3 {
        self.cell_bounds(c).center()
    }

    pub fn walk(&self, ray: &Ray, tmin: f32, tmax: f32) -> GridWalk {
        GridWalk::new(self, ray, tmin, tmax)
    }
}

/// `max` as one `maxss`: no NaN reaches the walk (its setup rejects a NaN
/// or infinite start), so the NaN rules of `f32::max` only cost instructions.
#[inline(always)]
fn max_f(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// The exit distance of a cell: the crossing, clamped to the segment.
#[inline(always)]
fn exit_clamp(crossing: f32, t_end: f32, t: f32) -> f32 {
    max_f(if crossing < t_end { crossing } else { t_end }, t)
}

/// One cell of a walk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellStep {
    pub cell: [u32; 3],
    pub t_enter: f32,
    pub t_exit: f32,
    /// Outward normal of the face crossed to enter this cell, pointing back
    /// at the ray (zero if the segment starts inside the cell).
    pub entered_normal: Vec3,
}

/// The stepping core of every walk, [`GridWalk`]'s and the tracer's
/// ([`GridGeometry::walk_cells`]): the current cell as a linear index, the
/// steps left before each axis leaves the grid, the `t` of the next
/// boundary on each axis and the `t` between boundaries. One field per axis
/// rather than arrays indexed by axis, so that inlined into a loop the
/// state stays in registers.
#[derive(Clone, Copy, Debug)]
struct Stepper {
    index: usize,
    left: (u32, u32, u32),
    stride: (isize, isize, isize),
    t_next: (f32, f32, f32),
    t_delta: (f32, f32, f32),
    /// Where the current cell's interval starts, and where the segment ends.
    t: f32,
    t_end: f32,
}

/// The boundary a walk crosses next: its distance, and the axis, as the two
/// comparisons that chose it (ties go to the lowest axis).
#[derive(Clone, Copy, Debug)]
struct Crossing {
    t: f32,
    y_first: bool,
    z_first: bool,
}

impl Crossing {
    fn axis(self) -> usize {
        if self.z_first {
            2
        } else if self.y_first {
            1
        } else {
            0
        }
    }
}

impl Stepper {
    /// The nearest boundary. Branching on the axis measured faster than
    /// computing it and indexing arrays (the state then leaves the
    /// registers).
    #[inline(always)]
    fn crossing(&self) -> Crossing {
        let (tx, ty, tz) = self.t_next;
        let y_first = ty < tx;
        let xy = if y_first { ty } else { tx };
        let z_first = tz < xy;
        Crossing {
            t: if z_first { tz } else { xy },
            y_first,
            z_first,
        }
    }

    /// The current cell's exit distance, given its crossing.
    #[inline(always)]
    fn exit(&self, c: Crossing) -> f32 {
        exit_clamp(c.t, self.t_end, self.t)
    }

    /// Steps across `c` into the next cell; false when that leaves the
    /// segment or the grid.
    #[inline(always)]
    fn advance(&mut self, c: Crossing) -> bool {
        if c.t >= self.t_end {
            return false;
        }
        if c.z_first {
            if self.left.2 == 0 {
                return false;
            }
            self.left.2 -= 1;
            self.index = self.index.wrapping_add_signed(self.stride.2);
            self.t_next.2 += self.t_delta.2;
        } else if c.y_first {
            if self.left.1 == 0 {
                return false;
            }
            self.left.1 -= 1;
            self.index = self.index.wrapping_add_signed(self.stride.1);
            self.t_next.1 += self.t_delta.1;
        } else {
            if self.left.0 == 0 {
                return false;
            }
            self.left.0 -= 1;
            self.index = self.index.wrapping_add_signed(self.stride.0);
            self.t_next.0 += self.t_delta.0;
        }
        self.t = max_f(self.t, c.t);
        true
    }
}

/// Where a walk starts: the stepping state, the first cell, the step
/// direction per axis, and (when asked for) the normal of the face the
/// segment enters the grid through.
struct Start {
    stepper: Stepper,
    cell: [u32; 3],
    step: [i32; 3],
    normal: Vec3,
}

/// The 3DDDA walk as an iterator of [`CellStep`]s (cells by their
/// coordinates, with the face entered through): what `march`, the grid
/// view and the tests read. It steps with the tracer's own core.
#[derive(Clone, Debug)]
pub struct GridWalk {
    stepper: Stepper,
    cell: [u32; 3],
    step: [i32; 3],
    normal: Vec3,
    done: bool,
}

fn axis_normal(axis: usize, sign: f32) -> Vec3 {
    let mut n = Vec3::ZERO;
    n[axis] = sign;
    n
}

impl GridWalk {
    pub fn new(g: &GridGeometry, ray: &Ray, tmin: f32, tmax: f32) -> Self {
        match start::<true>(g, ray, &ray.inverse_direction(), tmin, tmax) {
            Some(s) => GridWalk {
                stepper: s.stepper,
                cell: s.cell,
                step: s.step,
                normal: s.normal,
                done: false,
            },
            None => GridWalk {
                stepper: Stepper {
                    index: 0,
                    left: (0, 0, 0),
                    stride: (0, 0, 0),
                    t_next: (f32::INFINITY, f32::INFINITY, f32::INFINITY),
                    t_delta: (f32::INFINITY, f32::INFINITY, f32::INFINITY),
                    t: 0.0,
                    t_end: 0.0,
                },
                cell: [0; 3],
                step: [0; 3],
                normal: Vec3::ZERO,
                done: true,
            },
        }
    }
}

/// The walk's starting state, or `None` when the segment misses the grid;
/// the entered-face normal only when `NORMAL` (the tracer's hot path does
/// not need it).
#[inline(always)]
fn start<const NORMAL: bool>(g: &GridGeometry, ray: &Ray, inv: &[f32; 3], tmin: f32, tmax: f32) -> Option<Start> {
    // One reciprocal per axis serves the clip, the first crossings and
    // the steps.
    let (t0, t1) = g.bounds.clip_inverse(ray, inv, tmin, tmax)?;
    if t0.partial_cmp(&t1) == Some(std::cmp::Ordering::Greater) || t0.is_nan() || t0.is_infinite() {
        return None;
    }
    // Which face was crossed to enter: the axis with the latest slab
    // entry. Compared among the axes rather than against t0, whose
    // rounding differs; none if the segment starts inside the box.
    let mut normal = Vec3::ZERO;
    if NORMAL {
        let mut entry_axis = None;
        let mut latest = f32::NEG_INFINITY;
        for a in 0..3 {
            let d = ray.direction[a];
            if d != 0.0 {
                let face = if d > 0.0 { g.bounds.min[a] } else { g.bounds.max[a] };
                let t = (face - ray.origin[a]) / d;
                if t > latest {
                    latest = t;
                    entry_axis = Some(a);
                }
            }
        }
        if let Some(a) = entry_axis
            && latest > tmin
        {
            normal = axis_normal(a, -ray.direction[a].signum());
        }
    }
    // A start below the smallest normal f32 is taken as 0: the start
    // point moves by less than a subnormal step times the direction,
    // which no cell boundary can split (insertion grows every cell by far
    // more), while a product with a subnormal costs x86 a microcode assist
    // (over a hundred cycles) where denormals are not flushed.
    let t_start = if t0.abs() < f32::MIN_POSITIVE { 0.0 } else { t0 };
    let cell = g.cell_of(ray.at(t_start));
    let mut step = [0i32; 3];
    let mut t_next = [f32::INFINITY; 3];
    let mut t_delta = [f32::INFINITY; 3];
    let mut left = [0u32; 3];
    for a in 0..3 {
        let d = ray.direction[a];
        if d > 0.0 {
            step[a] = 1;
            let boundary = g.bounds.min[a] + (cell[a] + 1) as f32 * g.cell_size[a];
            t_next[a] = (boundary - ray.origin[a]) * inv[a];
            t_delta[a] = g.cell_size[a] * inv[a];
            left[a] = g.cells[a] - 1 - cell[a];
        } else if d < 0.0 {
            step[a] = -1;
            let boundary = g.bounds.min[a] + cell[a] as f32 * g.cell_size[a];
            t_next[a] = (boundary - ray.origin[a]) * inv[a];
            t_delta[a] = -g.cell_size[a] * inv[a];
            left[a] = cell[a];
        }
    }
    let [nx, ny, _] = g.cells.map(|n| n as isize);
    let stride = [1, nx, nx * ny];
    let stride = |a: usize| stride[a] * step[a] as isize;
    Some(Start {
        stepper: Stepper {
            index: g.linear(cell),
            left: (left[0], left[1], left[2]),
            stride: (stride(0), stride(1), stride(2)),
            t_next: (t_next[0], t_next[1], t_next[2]),
            t_delta: (t_delta[0], t_delta[1], t_delta[2]),
            t: t0,
            t_end: t1,
        },
        cell,
        step,
        normal,
    })
}

impl Iterator for GridWalk {
    type Item = CellStep;

    #[inline]
    fn next(&mut self) -> Option<CellStep> {
        if self.done {
            return None;
        }
        let c = self.stepper.crossing();
        let item = CellStep {
            cell: self.cell,
            t_enter: self.stepper.t,
            t_exit: self.stepper.exit(c),
            entered_normal: self.normal,
        };
        if self.stepper.advance(c) {
            let axis = c.axis();
            self.cell[axis] = self.cell[axis].wrapping_add_signed(self.step[axis]);
            self.normal = axis_normal(axis, -(self.step[axis] as f32));
        } else {
            self.done = true;
        }
        Some(item)
    }
}

impl GridGeometry {
    /// The walk the tracer runs: calls `visit(linear cell index, t_exit)`
    /// for each cell [`GridWalk`] yields, in the same order with the same
    /// exit distances (both step with one core), until `visit` returns
    /// `true` or the walk ends. No normals or cell coordinates are made.
    ///
    /// `inv_dir` is [`Ray::inverse_direction`], made once per ray for every
    /// level a nested grid walks.
    #[inline(always)]
    pub fn walk_cells(
        &self,
        ray: &Ray,
        inv_dir: &[f32; 3],
        tmin: f32,
        tmax: f32,
        mut visit: impl FnMut(usize, f32) -> bool,
    ) {
        let Some(Start { mut stepper, .. }) = start::<false>(self, ray, inv_dir, tmin, tmax) else {
            return;
        };
        loop {
            let c = stepper.crossing();
            if visit(stepper.index, stepper.exit(c)) || !stepper.advance(c) {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn vec3(r: std::ops::Range<f32>) -> impl Strategy<Value = Vec3> {
        (r.clone(), r.clone(), r).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    /// Directions with exact zeros and lattice diagonals as well as random ones.
    fn direction() -> impl Strategy<Value = Vec3> {
        prop_oneof![
            (-2i32..=2, -2i32..=2, -2i32..=2)
                .prop_filter("non-zero", |v| *v != (0, 0, 0))
                .prop_map(|(x, y, z)| Vec3::new(x as f32, y as f32, z as f32)),
            vec3(-1.0..1.0).prop_filter("non-zero", |d| d.length() > 1e-3),
        ]
    }

    fn origin() -> impl Strategy<Value = Vec3> {
        prop_oneof![
            // On cell faces of the grid below (unit cells from -2).
            (-3i32..=3, -3i32..=3, -3i32..=3).prop_map(|(x, y, z)| Vec3::new(x as f32, y as f32, z as f32)),
            vec3(-4.0..4.0),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        #[test]
        fn walk_visits_exactly_the_cells_the_segment_crosses(
            o in origin(),
            d in direction(),
            cells in (1u32..6, 1u32..6, 1u32..6),
            // Subnormal starts too (the walk starts them at the origin).
            tmin in prop_oneof![
                Just(0.0f32),
                Just(f32::NEG_INFINITY),
                Just(0.0f32.next_down()),
                Just(0.0f32.next_up()),
                0.0f32..2.0
            ],
            tmax in prop_oneof![Just(f32::INFINITY), 1.0f32..6.0],
        ) {
            let g = GridGeometry::new(
                Aabb::new(Vec3::splat(-2.0), Vec3::new(2.0, 1.0, 3.0)),
                [cells.0, cells.1, cells.2],
            );
            let ray = Ray::new(o, d);
            let steps: Vec<CellStep> = g.walk(&ray, tmin, tmax).collect();
            // Monotone t, face-neighbour steps, each cell once.
            for w in steps.windows(2) {
                prop_assert!(w[0].t_enter <= w[0].t_exit);
                prop_assert!(w[0].t_exit <= w[1].t_enter + 1e-5);
                let dist: i64 = (0..3).map(|a| (w[0].cell[a] as i64 - w[1].cell[a] as i64).abs()).sum();
                prop_assert_eq!(dist, 1, "not a face neighbour: {:?} -> {:?}", w[0].cell, w[1].cell);
            }
            let mut seen = std::collections::HashSet::new();
            for s in &steps {
                prop_assert!(seen.insert(s.cell), "cell {:?} visited twice", s.cell);
            }
            // Every cell the segment passes through with positive length is visited.
            for k in 0..cells.2 {
                for j in 0..cells.1 {
                    for i in 0..cells.0 {
                        let c = [i, j, k];
                        let b = g.cell_bounds(c);
                        // A ray lying in a face shared by two cells passes
                        // through neither interior; the walk takes one side
                        // (insertion slack puts primitives on the face in both).
                        let in_face = (0..3).any(|a| d[a] == 0.0 && (o[a] == b.min[a] || o[a] == b.max[a]));
                        if let Some((t0, t1)) = b.clip(&ray, tmin, tmax)
                            && !in_face
                            && t1 - t0 > 1e-4 * d.length().recip().max(1.0)
                        {
                            prop_assert!(seen.contains(&c), "cell {:?} crossed over ({}, {}) but not visited", c, t0, t1);
                        }
                    }
                }
            }
            // A miss visits nothing.
            if g.bounds.clip(&ray, tmin, tmax).is_none() {
                prop_assert!(steps.is_empty());
            }
            // The tracer's walk is the same walk.
            let mut fast: Vec<(usize, u32)> = Vec::new();
            g.walk_cells(&ray, &ray.inverse_direction(), tmin, tmax, |index, t_exit| {
                fast.push((index, t_exit.to_bits()));
                false
            });
            let slow: Vec<(usize, u32)> = steps.iter().map(|s| (g.linear(s.cell), s.t_exit.to_bits())).collect();
            prop_assert_eq!(fast, slow);
        }
    }
}
