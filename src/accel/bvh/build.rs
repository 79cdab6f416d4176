//! The build: a binary tree split by the surface area heuristic over
//! binned centroids, then collapsed into `W`-wide nodes ([`super::layout`]).

use super::layout::{LeafWriter, Node, blocks, collapse};
use crate::accel::simd::Tri4;

use crate::geometry::Aabb;
use crate::world::{PrimRef, World};
use glam::{Vec3, Vec3A};

/// Most primitives a leaf may hold.
pub(super) const MAX_LEAF: usize = 8;
/// SAH bins per axis.
pub(super) const BINS: usize = 16;
/// SAH cost of one node visit relative to one 4-triangle block test.
pub(super) const TRAVERSAL_COST: f32 = 1.0;
/// Binary depth past which nodes split at the median, bounding the depth so
/// the fixed traversal stack cannot overflow.
pub(super) const MAX_DEPTH: usize = 60;

/// A primitive during the build: its box as two SIMD rows, so that a union
/// is one min and one max. The rows' fourth lanes hold copies of the
/// third, as `Vec3A` keeps them: a primitive index packed there would be a
/// denormal float, which sends the arithmetic down the CPU's slow path.
#[derive(Clone, Copy)]
pub(super) struct Item {
    lo: Vec3A,
    hi: Vec3A,
    pub(super) prim: PrimRef,
    /// The item's bin along each axis in the last binning pass, 4 bits
    /// each, for the partition that follows it.
    bins: u32,
}

impl Item {
    fn new(bounds: Aabb, prim: PrimRef) -> Item {
        Item {
            lo: bounds.min.into(),
            hi: bounds.max.into(),
            prim,
            bins: 0,
        }
    }

    /// The centre of the box, as [`Aabb::center`] computes it, lane by lane.
    #[inline(always)]
    fn centroid(&self) -> Vec3A {
        0.5 * (self.lo + self.hi)
    }

    #[inline(always)]
    fn set_bins(&mut self, bins: [u32; 3]) {
        self.bins = bins[0] | bins[1] << 4 | bins[2] << 8;
    }

    #[inline(always)]
    fn bin(&self, axis: usize) -> usize {
        (self.bins >> (4 * axis) & 15) as usize
    }
}

/// The bins of `place` (a centroid's offset times bins per unit) along the
/// three axes: truncated towards zero and clamped to the bins, as `as
/// usize` and `min` would give them (NaN to bin 0), four lanes at once.
#[inline(always)]
pub(super) fn bins_of(place: Vec3A) -> [u32; 3] {
    let clamped = place.max(Vec3A::ZERO).min(Vec3A::splat((BINS - 1) as f32));
    #[cfg(target_arch = "x86_64")]
    let lanes: [i32; 4] = {
        use std::arch::x86_64::_mm_cvttps_epi32;
        // SAFETY: SSE2 is part of the x86_64 baseline.
        unsafe { std::mem::transmute(_mm_cvttps_epi32(clamped.into())) }
    };
    #[cfg(not(target_arch = "x86_64"))]
    let lanes = clamped.to_array().map(|v| v as i32);
    [lanes[0] as u32, lanes[1] as u32, lanes[2] as u32]
}

/// A box as two SIMD rows.
#[derive(Clone, Copy)]
pub(super) struct Rows {
    lo: Vec3A,
    hi: Vec3A,
}

impl Rows {
    const EMPTY: Rows = Rows {
        lo: Vec3A::splat(f32::INFINITY),
        hi: Vec3A::splat(f32::NEG_INFINITY),
    };

    #[inline(always)]
    fn union(self, lo: Vec3A, hi: Vec3A) -> Rows {
        Rows {
            lo: self.lo.min(lo),
            hi: self.hi.max(hi),
        }
    }

    fn aabb(&self) -> Aabb {
        Aabb::new(self.lo.into(), self.hi.into())
    }

    /// [`area`] of a non-empty box, with the same operations.
    #[inline(always)]
    fn area(&self) -> f32 {
        let e = self.hi - self.lo;
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }
}

pub(super) enum BinaryNode {
    Leaf { bounds: Aabb, start: usize, count: usize },
    Inner { bounds: Aabb, left: usize, right: usize },
}

impl BinaryNode {
    pub(super) fn bounds(&self) -> Aabb {
        match self {
            BinaryNode::Leaf { bounds, .. } | BinaryNode::Inner { bounds, .. } => *bounds,
        }
    }
}

pub(super) fn area(b: &Aabb) -> f32 {
    if b.is_empty() {
        return 0.0;
    }
    let e = b.extent();
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

fn build_binary(items: &mut [Item], start: usize, depth: usize, out: &mut Vec<BinaryNode>) -> usize {
    let (rows, centroids) = items.iter().fold((Rows::EMPTY, Rows::EMPTY), |(b, c), it| {
        let m = it.centroid();
        (b.union(it.lo, it.hi), c.union(m, m))
    });
    let (bounds, cb) = (rows.aabb(), centroids.aabb());
    let n = items.len();
    let leaf = |out: &mut Vec<BinaryNode>| {
        out.push(BinaryNode::Leaf {
            bounds,
            start,
            count: n,
        });
        out.len() - 1
    };
    if n <= 2 {
        return leaf(out);
    }
    let extent = cb.extent();
    // Best SAH split over every axis and bin boundary.
    let mut best: Option<(f32, usize, usize)> = None; // (cost, axis, split bin)
    if depth < MAX_DEPTH {
        // One pass bins the items along all three axes at once and leaves
        // each item its bins, which `partition` below reads back.
        let scale = Vec3::select(extent.cmpgt(Vec3::ZERO), Vec3::splat(BINS as f32) / extent, Vec3::ZERO);
        let mut counts = [[0usize; BINS]; 3];
        let mut rows = [[Rows::EMPTY; BINS]; 3];
        let (origin, scale) = (Vec3A::from(cb.min), Vec3A::from(scale));
        for it in items.iter_mut() {
            let bins = bins_of((it.centroid() - origin) * scale);
            it.set_bins(bins);
            for axis in 0..3 {
                let b = bins[axis] as usize;
                counts[axis][b] += 1;
                rows[axis][b] = rows[axis][b].union(it.lo, it.hi);
            }
        }
        for axis in 0..3 {
            if extent[axis] <= 0.0 {
                continue;
            }
            let (counts, rows) = (&counts[axis], &rows[axis]);
            // Only splits just after a non-empty bin are weighed: the
            // splits after it up to the next non-empty bin part the items
            // the same way at the same cost, and the first of equal costs
            // is kept, so the choice is the one weighing all of them gives.
            let mut right_area = [0f32; BINS];
            let mut right_count = [0usize; BINS];
            let (mut acc, mut cnt) = (Rows::EMPTY, 0);
            for b in (1..BINS).rev() {
                if counts[b] > 0 {
                    acc = acc.union(rows[b].lo, rows[b].hi);
                    cnt += counts[b];
                }
                right_count[b] = cnt;
                if cnt > 0 && counts[b - 1] > 0 {
                    right_area[b] = acc.area();
                }
            }
            let (mut acc, mut cnt) = (Rows::EMPTY, 0);
            for split in 1..BINS {
                if counts[split - 1] == 0 {
                    continue;
                }
                acc = acc.union(rows[split - 1].lo, rows[split - 1].hi);
                cnt += counts[split - 1];
                if right_count[split] == 0 {
                    continue;
                }
                let cost = acc.area() * blocks(cnt) as f32 + right_area[split] * blocks(right_count[split]) as f32;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, split));
                }
            }
        }
    }
    let parent_area = area(&bounds).max(f32::MIN_POSITIVE);
    let mid = match best {
        Some((cost, axis, split)) => {
            let split_cost = TRAVERSAL_COST + cost / parent_area;
            if n <= MAX_LEAF && split_cost >= blocks(n) as f32 {
                return leaf(out);
            }
            partition(items, |it| it.bin(axis) < split)
        }
        None if n <= MAX_LEAF => return leaf(out),
        None => {
            // All centroids coincide (or the depth limit): split by count.
            let axis = if extent.x >= extent.y && extent.x >= extent.z {
                0
            } else if extent.y >= extent.z {
                1
            } else {
                2
            };
            items.sort_unstable_by(|a, b| a.centroid()[axis].total_cmp(&b.centroid()[axis]));
            n / 2
        }
    };
    let (left_items, right_items) = items.split_at_mut(mid);
    let index = out.len();
    out.push(BinaryNode::Leaf {
        bounds,
        start,
        count: 0,
    }); // placeholder
    let (left, right) = if n >= PARALLEL_FROM {
        // Both halves at once, each into its own list, appended in the
        // order the serial build writes them (node, left subtree, right
        // subtree): the tree is the same for any thread count.
        let (l, r) = rayon::join(
            || subtree(left_items, start, depth + 1),
            || subtree(right_items, start + mid, depth + 1),
        );
        (append_rebased(out, l), append_rebased(out, r))
    } else {
        let left = build_binary(left_items, start, depth + 1, out);
        let right = build_binary(right_items, start + mid, depth + 1, out);
        (left, right)
    };
    out[index] = BinaryNode::Inner { bounds, left, right };
    index
}

/// Items at or above which a node's two halves are built in parallel:
/// below it a task costs more to hand over than it saves.
const PARALLEL_FROM: usize = 4096;

/// A subtree's nodes, its root first.
fn subtree(items: &mut [Item], start: usize, depth: usize) -> Vec<BinaryNode> {
    let mut nodes = Vec::with_capacity(items.len());
    build_binary(items, start, depth, &mut nodes);
    nodes
}

/// Appends a subtree built on its own, its child indices moved by where it
/// lands; returns its root's index.
fn append_rebased(out: &mut Vec<BinaryNode>, nodes: Vec<BinaryNode>) -> usize {
    let offset = out.len();
    out.extend(nodes.into_iter().map(|node| match node {
        BinaryNode::Inner { bounds, left, right } => BinaryNode::Inner {
            bounds,
            left: left + offset,
            right: right + offset,
        },
        leaf => leaf,
    }));
    offset
}

/// Moves the items for which `left` holds to the front; returns how many.
fn partition(items: &mut [Item], left: impl Fn(&Item) -> bool) -> usize {
    let mut i = 0;
    for j in 0..items.len() {
        if left(&items[j]) {
            items.swap(i, j);
            i += 1;
        }
    }
    i
}

pub(super) fn build_nodes<const W: usize>(world: &World) -> (Vec<Node<W>>, Vec<PrimRef>, Vec<Tri4>) {
    let mut items: Vec<Item> = world
        .bounded_prims()
        .map(|p| Item::new(world.bounds_of(p), p))
        .collect();
    let mut nodes = Vec::new();
    let mut binary = Vec::with_capacity(2 * items.len() / 2 + 1);
    let root = (!items.is_empty()).then(|| build_binary(&mut items, 0, 0, &mut binary));
    let mut leaves = LeafWriter::new(world, &items, W == 8);
    if let Some(root) = root {
        nodes.reserve(binary.len() / 2 + 1);
        collapse(&binary, root, &mut nodes, &mut leaves);
    }
    let (prims, tri4) = leaves.finish();
    (nodes, prims, tri4)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Shape;

    /// The SIMD binning gives every lane the bin the scalar `as usize` and
    /// `min` give it, at bin edges, past the last bin, below zero and NaN.
    #[test]
    fn simd_bins_match_the_scalar_rule() {
        let scalar = |v: f32| (v as usize).min(BINS - 1) as u32;
        let values = [
            0.0,
            -0.0,
            0.999_999_9,
            1.0,
            7.5,
            14.999_999,
            15.0,
            15.5,
            16.0,
            1e9,
            -3.0,
            f32::NAN,
            f32::INFINITY,
            f32::MIN_POSITIVE,
        ];
        for w in values.windows(3) {
            let got = bins_of(Vec3A::new(w[0], w[1], w[2]));
            assert_eq!(got, [scalar(w[0]), scalar(w[1]), scalar(w[2])], "{w:?}");
        }
    }

    /// The parallel build writes the serial build's tree, node for node.
    #[test]
    fn one_thread_and_many_build_the_same_tree() {
        let mut world = World::default();
        let mut next = crate::accel::test_numbers(21);
        for _ in 0..20_000 {
            let p = Vec3::new(next(), next(), next()) * 10.0;
            world.triangles.push(crate::geometry::Triangle::new(
                p,
                p + Vec3::X * 0.1,
                p + Vec3::Y * 0.1,
                false,
            ));
            world.triangle_materials.push(0);
        }
        let shape = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut items: Vec<Item> = world
                .bounded_prims()
                .map(|p| Item::new(world.bounds_of(p), p))
                .collect();
            let mut out = Vec::new();
            pool.install(|| build_binary(&mut items, 0, 0, &mut out));
            let nodes: Vec<_> = out
                .iter()
                .map(|n| match n {
                    BinaryNode::Leaf { bounds, start, count } => (*bounds, *start, *count, 0),
                    BinaryNode::Inner { bounds, left, right } => (*bounds, *left, *right, 1),
                })
                .collect();
            let prims: Vec<PrimRef> = items.iter().map(|it| it.prim).collect();
            (nodes, prims)
        };
        let serial = shape(1);
        assert!(serial.0.len() > 2 * 20_000 / MAX_LEAF);
        assert!(shape(4) == serial);
    }

    /// An item keeps its primitive and its three bins through the build's
    /// packing.
    #[test]
    fn items_keep_their_primitive_and_bins() {
        let b = Aabb::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(1.0, 4.0, 2.0));
        let mut it = Item::new(b, PrimRef::new(Shape::Sphere, 12345));
        it.set_bins([15, 0, 9]);
        assert_eq!(it.prim, PrimRef::new(Shape::Sphere, 12345));
        assert_eq!((it.bin(0), it.bin(1), it.bin(2)), (15, 0, 9));
        assert_eq!(Vec3::from(it.centroid()), b.center());
        assert_eq!(Rows::EMPTY.union(it.lo, it.hi).area(), area(&b));
    }
}
