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

/// Marching state: current cell, the `t` of the next boundary on each axis,
/// the `t` between boundaries, and the step direction.
#[derive(Clone, Debug)]
pub struct GridWalk {
    cell: [i64; 3],
    cells: [i64; 3],
    step: [i64; 3],
    t_next: [f32; 3],
    t_delta: [f32; 3],
    t: f32,
    t_end: f32,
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
        Self::setup::<true>(g, ray, &ray.inverse_direction(), tmin, tmax)
    }

    /// The walk's starting state; the entered-face normal only when
    /// `NORMAL` (the tracer's hot path does not need it).
    #[inline(always)]
    fn setup<const NORMAL: bool>(g: &GridGeometry, ray: &Ray, inv: &[f32; 3], tmin: f32, tmax: f32) -> Self {
        let mut walk = GridWalk {
            cell: [0; 3],
            cells: g.cells.map(|n| n as i64),
            step: [0; 3],
            t_next: [f32::INFINITY; 3],
            t_delta: [f32::INFINITY; 3],
            t: 0.0,
            t_end: 0.0,
            normal: Vec3::ZERO,
            done: true,
        };
        // One reciprocal per axis serves the clip, the first crossings and
        // the steps.
        let Some((t0, t1)) = g.bounds.clip_inverse(ray, inv, tmin, tmax) else {
            return walk;
        };
        if t0.partial_cmp(&t1) == Some(std::cmp::Ordering::Greater) || t0.is_nan() || t0.is_infinite() {
            return walk;
        }
        // Which face was crossed to enter: the axis with the latest slab
        // entry. Compared among the axes rather than against t0, whose
        // rounding differs; none if the segment starts inside the box.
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
            walk.normal = match entry_axis {
                Some(a) if latest > tmin => axis_normal(a, -ray.direction[a].signum()),
                _ => Vec3::ZERO,
            };
        }
        // A start below the smallest normal f32 is taken as 0: the start
        // point moves by less than a subnormal step times the direction,
        // which no cell boundary can split (insertion grows every cell by
        // far more), while a product with a subnormal costs x86 a microcode
        // assist (over a hundred cycles, three per ray) where denormals are
        // not flushed. The bench's open interval around Embree's `tnear =
        // 0` starts at `next_down(0.0)`, a subnormal: a quarter of a bunny
        // bounce ray's time went there.
        let t_start = if t0.abs() < f32::MIN_POSITIVE { 0.0 } else { t0 };
        let start = g.cell_of(ray.at(t_start));
        #[allow(clippy::needless_range_loop)] // four arrays share the axis index
        for a in 0..3 {
            let d = ray.direction[a];
            walk.cell[a] = start[a] as i64;
            if d > 0.0 {
                walk.step[a] = 1;
                let boundary = g.bounds.min[a] + (start[a] + 1) as f32 * g.cell_size[a];
                walk.t_next[a] = (boundary - ray.origin[a]) * inv[a];
                walk.t_delta[a] = g.cell_size[a] * inv[a];
            } else if d < 0.0 {
                walk.step[a] = -1;
                let boundary = g.bounds.min[a] + start[a] as f32 * g.cell_size[a];
                walk.t_next[a] = (boundary - ray.origin[a]) * inv[a];
                walk.t_delta[a] = -g.cell_size[a] * inv[a];
            }
        }
        walk.t = t0;
        walk.t_end = t1;
        walk.done = false;
        walk
    }
}

impl Iterator for GridWalk {
    type Item = CellStep;

    #[inline]
    fn next(&mut self) -> Option<CellStep> {
        if self.done {
            return None;
        }
        // Nearest boundary; ties go to the lowest axis.
        let mut axis = 0;
        if self.t_next[1] < self.t_next[axis] {
            axis = 1;
        }
        if self.t_next[2] < self.t_next[axis] {
            axis = 2;
        }
        let crossing = self.t_next[axis];
        let item = CellStep {
            cell: [self.cell[0] as u32, self.cell[1] as u32, self.cell[2] as u32],
            t_enter: self.t,
            t_exit: exit_clamp(crossing, self.t_end, self.t),
            entered_normal: self.normal,
        };
        if crossing >= self.t_end {
            self.done = true;
        } else {
            self.cell[axis] += self.step[axis];
            if self.cell[axis] < 0 || self.cell[axis] >= self.cells[axis] {
                self.done = true;
            }
            self.t = max_f(self.t, crossing);
            self.t_next[axis] += self.t_delta[axis];
            self.normal = axis_normal(axis, -(self.step[axis] as f32));
        }
        Some(item)
    }
}

impl GridGeometry {
    /// The walk the tracer runs: calls `visit(linear cell index, t_exit)`
    /// for the same cells in the same order with the same exit distances as
    /// [`GridWalk`] (it starts from the same state and makes the same
    /// comparisons and additions), until `visit` returns `true` or the walk
    /// ends. The state lives in locals, one set per axis, so a step is a
    /// few register operations: the cell is tracked by its linear index and
    /// the steps left before each axis leaves the grid, and no normals are
    /// made.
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
        let w = GridWalk::setup::<false>(self, ray, inv_dir, tmin, tmax);
        if w.done {
            return;
        }
        let [nx, ny, _] = self.cells.map(|n| n as isize);
        let unit = [1, nx, nx * ny];
        let stride = |a: usize| unit[a] * w.step[a] as isize;
        let left = |a: usize| match w.step[a] {
            1 => (w.cells[a] - 1 - w.cell[a]) as u32,
            -1 => w.cell[a] as u32,
            _ => 0,
        };
        let (sx, sy, sz) = (stride(0), stride(1), stride(2));
        let (mut lx, mut ly, mut lz) = (left(0), left(1), left(2));
        let [mut tx, mut ty, mut tz] = w.t_next;
        let [dx, dy, dz] = w.t_delta;
        let (mut t, t_end) = (w.t, w.t_end);
        let mut index = self.linear(w.cell.map(|c| c as u32));
        loop {
            // Nearest boundary; ties go to the lowest axis (as GridWalk).
            // Branching on the axis measured faster than computing it and
            // indexing arrays (the state then leaves the registers).
            let y_first = ty < tx;
            let xy = if y_first { ty } else { tx };
            let z_first = tz < xy;
            let crossing = if z_first { tz } else { xy };
            if visit(index, exit_clamp(crossing, t_end, t)) || crossing >= t_end {
                return;
            }
            if z_first {
                if lz == 0 {
                    return;
                }
                lz -= 1;
                index = index.wrapping_add_signed(sz);
                tz += dz;
            } else if y_first {
                if ly == 0 {
                    return;
                }
                ly -= 1;
                index = index.wrapping_add_signed(sy);
                ty += dy;
            } else {
                if lx == 0 {
                    return;
                }
                lx -= 1;
                index = index.wrapping_add_signed(sx);
                tx += dx;
            }
            t = max_f(t, crossing);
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
