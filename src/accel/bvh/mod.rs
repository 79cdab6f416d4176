//! A bounding volume hierarchy: binned SAH build, collapsed to 4-wide nodes
//! laid out structure-of-arrays so one SIMD slab test checks all four child
//! boxes, walked in near-to-far order with a fixed stack (no allocation per
//! ray).
//!
//! Leaves hold primitive references in leaf order; triangles are also copied
//! into that order so a leaf's triangles sit next to each other in memory.

mod simd;

pub use simd::{Boxes4, SlabRay, intersect4, intersect4_scalar};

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
    /// Inner lanes: index of the child node. Leaf lanes: first primitive.
    child: [u32; 4],
    /// Primitives in a leaf lane; 0 for inner lanes.
    count: [u32; 4],
    /// Bit per lane in use.
    valid: u32,
}

#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node4>,
    prims: Vec<PrimRef>,
    /// `tris[i]` is the triangle of `prims[i]` when that is a triangle.
    tris: Vec<Triangle>,
    planes: Vec<PrimRef>,
}

struct Item {
    bounds: Aabb,
    centroid: Vec3,
    prim: PrimRef,
}

enum BinaryNode {
    Leaf {
        bounds: Aabb,
        start: usize,
        count: usize,
    },
    Inner {
        bounds: Aabb,
        left: usize,
        right: usize,
    },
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

fn build_binary(
    items: &mut [Item],
    start: usize,
    depth: usize,
    out: &mut Vec<BinaryNode>,
) -> usize {
    let bounds = items.iter().fold(Aabb::EMPTY, |b, it| b.union(it.bounds));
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
    let cb = items.iter().fold(Aabb::EMPTY, |b, it| b.grow(it.centroid));
    let extent = cb.extent();
    // Best SAH split over every axis and bin boundary.
    let mut best: Option<(f32, usize, usize)> = None; // (cost, axis, split bin)
    if depth < MAX_DEPTH {
        for axis in 0..3 {
            if extent[axis] <= 0.0 {
                continue;
            }
            let scale = BINS as f32 / extent[axis];
            let mut counts = [0usize; BINS];
            let mut boxes = [Aabb::EMPTY; BINS];
            for it in items.iter() {
                let b = (((it.centroid[axis] - cb.min[axis]) * scale) as usize).min(BINS - 1);
                counts[b] += 1;
                boxes[b] = boxes[b].union(it.bounds);
            }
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
    out[index] = BinaryNode::Inner {
        bounds,
        left,
        right,
    };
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
    let mut lanes: Vec<usize> = match &binary[index] {
        BinaryNode::Inner { left, right, .. } => vec![*left, *right],
        BinaryNode::Leaf { .. } => vec![index],
    };
    while lanes.len() < 4 {
        let open = lanes
            .iter()
            .enumerate()
            .filter(|(_, c)| matches!(binary[**c], BinaryNode::Inner { .. }))
            .max_by(|a, b| area(&binary[*a.1].bounds()).total_cmp(&area(&binary[*b.1].bounds())))
            .map(|(i, _)| i);
        let Some(i) = open else { break };
        if let BinaryNode::Inner { left, right, .. } = binary[lanes[i]] {
            lanes[i] = left;
            lanes.push(right);
        }
    }
    let me = nodes.len();
    nodes.push(Node4::default());
    let mut node = Node4::default();
    for (lane, &c) in lanes.iter().enumerate() {
        let b = binary[c].bounds();
        for a in 0..3 {
            node.boxes.min[a][lane] = b.min[a];
            node.boxes.max[a][lane] = b.max[a];
        }
        node.valid |= 1 << lane;
        match binary[c] {
            BinaryNode::Leaf { start, count, .. } => {
                node.child[lane] = start as u32;
                node.count[lane] = count as u32;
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
        Bvh {
            nodes,
            prims,
            tris,
            planes: world.plane_prims().collect(),
        }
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

    #[inline]
    fn test(
        &self,
        world: &World,
        i: usize,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> Option<f32> {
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
    fn intersect(
        &self,
        world: &World,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_best = tmax;
        for &p in &self.planes {
            if let Some(t) = world.intersect_prim(p, ray, tmin, t_best, stats) {
                t_best = t;
                best = Some(Hit { t, prim: p });
            }
        }
        if self.nodes.is_empty() {
            return best;
        }
        let slab = SlabRay::new(ray.origin, ray.direction);
        // Boxes are culled against the best hit widened by the rounding of
        // the hit distances themselves (which grows with the origin's
        // coordinates): two coplanar primitives whose computed t differ by
        // an ulp are both tested, so the nearest is the one brute force finds.
        let origin_slack =
            ray.origin.abs().max_element() * (32.0 * f32::EPSILON) / ray.direction.length();
        let widen = |t: f32| t + t.abs() * (32.0 * f32::EPSILON) + origin_slack;
        // Entries: a node index, or LEAF_BIT | (node * 4 + lane).
        let mut stack = [(0u32, 0f32); STACK];
        let mut top = 1;
        stack[0] = (0, tmin);
        while top > 0 {
            top -= 1;
            let (entry, near) = stack[top];
            if near > widen(t_best) {
                continue;
            }
            if entry & LEAF_BIT != 0 {
                let (n, lane) = (((entry & !LEAF_BIT) >> 2) as usize, (entry & 3) as usize);
                let node = &self.nodes[n];
                let first = node.child[lane] as usize;
                for i in first..first + node.count[lane] as usize {
                    if let Some(t) = self.test(world, i, ray, tmin, t_best, stats) {
                        t_best = t;
                        best = Some(Hit {
                            t,
                            prim: self.prims[i],
                        });
                    }
                }
                continue;
            }
            let node = &self.nodes[entry as usize];
            let (dist, mask) = intersect4(&node.boxes, &slab, tmin, widen(t_best));
            let mut mask = mask & node.valid;
            // Hit lanes sorted far to near, pushed so the nearest pops first.
            let mut order = [(0u32, 0f32); 4];
            let mut k = 0;
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let e = if node.count[lane] > 0 {
                    LEAF_BIT | (entry << 2) | lane as u32
                } else {
                    node.child[lane]
                };
                let mut j = k;
                while j > 0 && order[j - 1].1 < dist[lane] {
                    order[j] = order[j - 1];
                    j -= 1;
                }
                order[j] = (e, dist[lane]);
                k += 1;
            }
            stack[top..top + k].copy_from_slice(&order[..k]);
            top += k;
        }
        best
    }

    fn occluded(
        &self,
        world: &World,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> bool {
        for &p in &self.planes {
            if world.intersect_prim(p, ray, tmin, tmax, stats).is_some() {
                return true;
            }
        }
        if self.nodes.is_empty() {
            return false;
        }
        let slab = SlabRay::new(ray.origin, ray.direction);
        let origin_slack =
            ray.origin.abs().max_element() * (32.0 * f32::EPSILON) / ray.direction.length();
        let t_limit = tmax + tmax.abs() * (32.0 * f32::EPSILON) + origin_slack;
        let mut stack = [0u32; STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            let (_, mask) = intersect4(&node.boxes, &slab, tmin, t_limit);
            let mut mask = mask & node.valid;
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if node.count[lane] > 0 {
                    let first = node.child[lane] as usize;
                    for i in first..first + node.count[lane] as usize {
                        if self.test(world, i, ray, tmin, tmax, stats).is_some() {
                            return true;
                        }
                    }
                } else {
                    stack[top] = node.child[lane];
                    top += 1;
                }
            }
        }
        false
    }
}
