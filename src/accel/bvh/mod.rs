//! A bounding volume hierarchy: binned SAH build, collapsed to 4-wide nodes
//! laid out structure-of-arrays so one SIMD slab test checks all four child
//! boxes, walked in near-to-far order with a fixed stack (no allocation per
//! ray).
//!
//! Leaves hold primitive references in leaf order; triangles are also copied
//! into that order so a leaf's triangles sit next to each other in memory.

mod simd;

pub use simd::{BoxTester, Boxes4, SlabRay, intersect4_octant_scalar, intersect4_scalar};

use super::Accelerator;
use crate::geometry::{Aabb, Ray, Triangle};
use crate::stats::RayStats;
use crate::world::{Hit, PrimRef, Shape, World};
use glam::Vec3;

/// Most primitives a leaf may hold.
const MAX_LEAF: usize = 8;
/// SAH bins per axis.
const BINS: usize = 16;
/// SAH cost of one node visit relative to one primitive test.
const TRAVERSAL_COST: f32 = 1.0;
/// Binary depth past which nodes split at the median, bounding the depth so
/// the fixed traversal stack cannot overflow.
const MAX_DEPTH: usize = 60;
const STACK: usize = 256;
const LEAF_BIT: u32 = 1 << 31;

#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Node4 {
    boxes: Boxes4,
    /// Inner lanes: index of the child node. Leaf lanes: [`leaf_entry`].
    child: [u32; 4],
    /// Bit per lane in use.
    valid: u32,
}

/// Bits of a leaf reference holding the primitive count.
const COUNT_BITS: u32 = 4;

/// A leaf as one word: the leaf bit, the first primitive, the count. Stack
/// entries and node lanes use the same word, so popping a leaf needs no
/// second load.
fn leaf_entry(first: usize, count: usize) -> u32 {
    debug_assert!(count < 1 << COUNT_BITS && (first as u64) < 1 << (31 - COUNT_BITS));
    LEAF_BIT | (first as u32) << COUNT_BITS | count as u32
}

#[inline(always)]
fn leaf_range(e: u32) -> (usize, usize) {
    (
        ((e & !LEAF_BIT) >> COUNT_BITS) as usize,
        (e & ((1 << COUNT_BITS) - 1)) as usize,
    )
}

#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node4>,
    prims: Vec<PrimRef>,
    /// `tris[i]` is the triangle of `prims[i]` when that is a triangle.
    tris: Vec<Triangle>,
}

/// The traversal stack: fixed size, on the machine stack, never
/// initialised beyond what is pushed (a per-ray memset of the whole array
/// cost more than the traversal of a missing ray).
struct Stack<T: Copy> {
    items: [std::mem::MaybeUninit<T>; STACK],
    len: usize,
}

impl<T: Copy> Stack<T> {
    #[inline(always)]
    fn new() -> Self {
        Stack {
            items: [const { std::mem::MaybeUninit::uninit() }; STACK],
            len: 0,
        }
    }

    #[inline(always)]
    fn push(&mut self, v: T) {
        // The build bounds the depth (MAX_DEPTH), so 3 entries per level
        // fit; the index check keeps an impossible overflow a panic.
        self.items[self.len] = std::mem::MaybeUninit::new(v);
        self.len += 1;
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: every slot below `len` was written by `push`.
        Some(unsafe { self.items[self.len].assume_init() })
    }
}

struct Item {
    bounds: Aabb,
    centroid: Vec3,
    prim: PrimRef,
}

enum BinaryNode {
    Leaf { bounds: Aabb, start: usize, count: usize },
    Inner { bounds: Aabb, left: usize, right: usize },
}

impl BinaryNode {
    fn bounds(&self) -> Aabb {
        match self {
            BinaryNode::Leaf { bounds, .. } | BinaryNode::Inner { bounds, .. } => *bounds,
        }
    }
}

fn area(b: &Aabb) -> f32 {
    if b.is_empty() {
        return 0.0;
    }
    let e = b.extent();
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

fn build_binary(items: &mut [Item], start: usize, depth: usize, out: &mut Vec<BinaryNode>) -> usize {
    let (bounds, cb) = items.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), it| {
        (b.union(it.bounds), c.grow(it.centroid))
    });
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
        // One pass bins the items along all three axes at once; the bin
        // index is computed exactly as `partition` below recomputes it.
        let scale = Vec3::select(extent.cmpgt(Vec3::ZERO), Vec3::splat(BINS as f32) / extent, Vec3::ZERO);
        let mut counts = [[0usize; BINS]; 3];
        let mut boxes = [[Aabb::EMPTY; BINS]; 3];
        for it in items.iter() {
            for axis in 0..3 {
                let b = (((it.centroid[axis] - cb.min[axis]) * scale[axis]) as usize).min(BINS - 1);
                counts[axis][b] += 1;
                boxes[axis][b] = boxes[axis][b].union(it.bounds);
            }
        }
        for axis in 0..3 {
            if extent[axis] <= 0.0 {
                continue;
            }
            let (counts, boxes) = (&counts[axis], &boxes[axis]);
            let mut right_area = [0f32; BINS];
            let mut right_count = [0usize; BINS];
            let (mut acc, mut cnt) = (Aabb::EMPTY, 0);
            for b in (1..BINS).rev() {
                acc = acc.union(boxes[b]);
                cnt += counts[b];
                right_area[b] = area(&acc);
                right_count[b] = cnt;
            }
            let (mut acc, mut cnt) = (Aabb::EMPTY, 0);
            for split in 1..BINS {
                acc = acc.union(boxes[split - 1]);
                cnt += counts[split - 1];
                if cnt == 0 || right_count[split] == 0 {
                    continue;
                }
                let cost = area(&acc) * cnt as f32 + right_area[split] * right_count[split] as f32;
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
            if n <= MAX_LEAF && split_cost >= n as f32 {
                return leaf(out);
            }
            let scale = BINS as f32 / extent[axis];
            partition(items, |it| {
                (((it.centroid[axis] - cb.min[axis]) * scale) as usize).min(BINS - 1) < split
            })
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
            items.sort_unstable_by(|a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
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
    let left = build_binary(left_items, start, depth + 1, out);
    let right = build_binary(right_items, start + mid, depth + 1, out);
    out[index] = BinaryNode::Inner { bounds, left, right };
    index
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

/// Turns binary node `index` into a 4-wide node by pulling up grandchildren,
/// always opening the child with the largest surface area.
fn collapse(binary: &[BinaryNode], index: usize, nodes: &mut Vec<Node4>) -> u32 {
    let mut lane_store = [0usize; 4];
    let mut len = match &binary[index] {
        BinaryNode::Inner { left, right, .. } => {
            lane_store[0] = *left;
            lane_store[1] = *right;
            2
        }
        BinaryNode::Leaf { .. } => {
            lane_store[0] = index;
            1
        }
    };
    while len < 4 {
        let open = lane_store[..len]
            .iter()
            .enumerate()
            .filter(|(_, c)| matches!(binary[**c], BinaryNode::Inner { .. }))
            .max_by(|a, b| area(&binary[*a.1].bounds()).total_cmp(&area(&binary[*b.1].bounds())))
            .map(|(i, _)| i);
        let Some(i) = open else { break };
        if let BinaryNode::Inner { left, right, .. } = binary[lane_store[i]] {
            lane_store[i] = left;
            lane_store[len] = right;
            len += 1;
        }
    }
    let lanes = &lane_store[..len];
    let me = nodes.len();
    nodes.push(Node4::default());
    let mut node = Node4::default();
    for (lane, &c) in lanes.iter().enumerate() {
        let b = binary[c].bounds();
        for a in 0..3 {
            node.boxes.planes[a][lane] = b.min[a];
            node.boxes.planes[3 + a][lane] = b.max[a];
        }
        node.valid |= 1 << lane;
        match binary[c] {
            BinaryNode::Leaf { start, count, .. } => {
                node.child[lane] = leaf_entry(start, count);
            }
            BinaryNode::Inner { .. } => {
                node.child[lane] = collapse(binary, c, nodes);
            }
        }
    }
    nodes[me] = node;
    me as u32
}

impl Bvh {
    pub fn build(world: &World) -> Bvh {
        let mut items: Vec<Item> = world
            .bounded_prims()
            .map(|p| {
                let bounds = world.bounds_of(p);
                Item {
                    bounds,
                    centroid: bounds.center(),
                    prim: p,
                }
            })
            .collect();
        let mut nodes = Vec::new();
        if !items.is_empty() {
            let mut binary = Vec::with_capacity(2 * items.len() / 2 + 1);
            let root = build_binary(&mut items, 0, 0, &mut binary);
            nodes.reserve(binary.len() / 2 + 1);
            collapse(&binary, root, &mut nodes);
        }
        let prims: Vec<PrimRef> = items.iter().map(|it| it.prim).collect();
        let tris = prims
            .iter()
            .map(|p| match p.shape() {
                Shape::Triangle => world.triangles[p.index()],
                _ => Triangle::new(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, false),
            })
            .collect();
        Bvh { nodes, prims, tris }
    }

    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Bytes the structure itself takes (nodes, leaf references, the
    /// reordered triangle copies).
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node4>()
            + self.prims.len() * std::mem::size_of::<PrimRef>()
            + self.tris.len() * std::mem::size_of::<Triangle>()
    }

    #[inline(always)]
    fn test(&self, world: &World, i: usize, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<f32> {
        let p = self.prims[i];
        if p.shape() == Shape::Triangle {
            stats.intersections += 1;
            self.tris[i].intersect(ray, tmin, tmax)
        } else {
            world.intersect_prim(p, ray, tmin, tmax, stats)
        }
    }
}

impl Accelerator for Bvh {
    fn intersect(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        let mut best = world.closest_plane(ray, tmin, tmax, stats);
        let mut t_best = best.map_or(tmax, |h| h.t);
        if self.nodes.is_empty() {
            return best;
        }
        let slab = SlabRay::new(ray.origin, ray.direction);
        let boxes = BoxTester::new(&slab);
        // Boxes are culled against the best hit widened by the rounding of
        // the hit distances themselves (which grows with the origin's
        // coordinates): two coplanar primitives whose computed t differ by
        // an ulp are both tested, so the nearest is the one brute force finds.
        let origin_slack = ray.origin.abs().max_element() * (32.0 * f32::EPSILON) / ray.direction.length();
        let widen = |t: f32| t + t.abs() * (32.0 * f32::EPSILON) + origin_slack;
        // Entries: a node index, or a leaf (see `leaf_entry`).
        let mut stack = Stack::<(u32, f32)>::new();
        stack.push((0, tmin));
        while let Some((entry, near)) = stack.pop() {
            if near > widen(t_best) {
                continue;
            }
            if entry & LEAF_BIT != 0 {
                let (first, count) = leaf_range(entry);
                for i in first..first + count {
                    if let Some(t) = self.test(world, i, ray, tmin, t_best, stats) {
                        t_best = t;
                        best = Some(Hit { t, prim: self.prims[i] });
                    }
                }
                continue;
            }
            let node = &self.nodes[entry as usize];
            let (dist, mask) = boxes.test(&node.boxes, tmin, widen(t_best));
            let mut mask = mask & node.valid;
            // Hit lanes sorted far to near, pushed so the nearest pops first.
            let mut order = [(0u32, 0f32); 4];
            let mut k = 0;
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let e = node.child[lane];
                let mut j = k;
                while j > 0 && order[j - 1].1 < dist[lane] {
                    order[j] = order[j - 1];
                    j -= 1;
                }
                order[j] = (e, dist[lane]);
                k += 1;
            }
            for &o in &order[..k] {
                stack.push(o);
            }
        }
        best
    }

    fn occluded(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool {
        if world.any_plane(ray, tmin, tmax, stats) {
            return true;
        }
        if self.nodes.is_empty() {
            return false;
        }
        let slab = SlabRay::new(ray.origin, ray.direction);
        let boxes = BoxTester::new(&slab);
        let origin_slack = ray.origin.abs().max_element() * (32.0 * f32::EPSILON) / ray.direction.length();
        let t_limit = tmax + tmax.abs() * (32.0 * f32::EPSILON) + origin_slack;
        let mut stack = Stack::<u32>::new();
        stack.push(0);
        while let Some(entry) = stack.pop() {
            let node = &self.nodes[entry as usize];
            let (_, mask) = boxes.test(&node.boxes, tmin, t_limit);
            let mut mask = mask & node.valid;
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let e = node.child[lane];
                if e & LEAF_BIT != 0 {
                    let (first, count) = leaf_range(e);
                    for i in first..first + count {
                        if self.test(world, i, ray, tmin, tmax, stats).is_some() {
                            return true;
                        }
                    }
                } else {
                    stack.push(e);
                }
            }
        }
        false
    }
}
