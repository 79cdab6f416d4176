//! An adaptive octree: the scene's box split at its centre into up to
//! eight children, each split again while it holds more than a leaf's
//! worth of primitives, down to a depth limit.
//!
//! A node splits only the axes at least half as long as its longest, so a
//! flat scene's nodes stay roughly cubic (quadtree-like) instead of
//! slicing a zero-thickness slab. Primitives go into every child they
//! overlap, by the same exact tests as the grid's cells. Each node keeps a
//! tight box: its cell clipped to the union of its primitives' boxes, so
//! a ray through the empty part of a cell skips it without a test.
//!
//! The walk is front to back: children are pushed in the order the ray's
//! direction signs give (the octant nearest the ray's origin first), and a
//! node is skipped once its entry lies beyond the closest hit so far.
//! Correctness does not rest on that order: every hit point lies in the
//! padded box of some leaf holding the primitive, and only boxes entered
//! past the closest hit are skipped.

use super::Accelerator;
use crate::geometry::{Aabb, Ray};
use crate::stats::RayStats;
use crate::world::{Hit, PrimRef, Shape, World};
use glam::Vec3;
use rayon::prelude::*;

/// How deep and how fine an octree is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OctreeShape {
    /// A node with at most this many primitives stays a leaf.
    pub leaf_size: usize,
    /// Nodes at this depth (the root is 0) stay leaves.
    pub max_depth: u32,
}

impl OctreeShape {
    /// The measured rule (bench/RESULTS.md, "The octree"): leaves of up to
    /// 8 primitives, and a depth limit six levels past one level per
    /// factor of four in primitives (a surface's primitives quarter with
    /// each level), at least 4 and at most 20: the slack lets a dense
    /// cluster in a large empty room (the stadium) be split as finely as
    /// an even mesh. Leaves of 16 built faster but traced primary rays up
    /// to 1.6x slower; leaves of 4 traced no faster and built 2x slower.
    pub fn for_primitives(prims: usize) -> OctreeShape {
        let levels = (prims.max(1) as f64).log(4.0).ceil() as u32;
        OctreeShape {
            leaf_size: 8,
            max_depth: (levels + 6).clamp(4, MAX_DEPTH),
        }
    }
}

/// The deepest an octree goes; bounds the walk's stack.
const MAX_DEPTH: u32 = 20;

/// A node: its tight, padded box and where its children or primitives are.
#[derive(Clone, Copy, Debug)]
struct Node {
    min: [f32; 3],
    max: [f32; 3],
    /// Inner node: index of its first child; leaf: of its first primitive.
    first: u32,
    /// Inner node: the octants that have children, one bit each (children
    /// stored from `first` in octant order); leaf: `LEAF | count`.
    meta: u32,
}

const LEAF: u32 = 1 << 31;

impl Node {
    fn is_leaf(&self) -> bool {
        self.meta & LEAF != 0
    }

    fn aabb(&self) -> Aabb {
        Aabb::new(Vec3::from(self.min), Vec3::from(self.max))
    }
}

/// The octree over a world's bounded primitives (planes are tested for
/// every ray, before it, as by every structure).
pub struct Octree {
    nodes: Vec<Node>,
    prims: Vec<PrimRef>,
    shape: OctreeShape,
    depth: u32,
}

/// One node being built: its cell and the primitives overlapping it.
struct Pending {
    cell: Aabb,
    prims: Vec<PrimRef>,
    depth: u32,
}

impl Octree {
    pub fn build(world: &World) -> Octree {
        Octree::build_shaped(world, OctreeShape::for_primitives(world.bounded_prims().count()))
    }

    pub fn build_shaped(world: &World, shape: OctreeShape) -> Octree {
        let shape = OctreeShape {
            leaf_size: shape.leaf_size.max(1),
            max_depth: shape.max_depth.min(MAX_DEPTH),
        };
        let root = super::grid::grid_bounds(world);
        let magnitude = root.min.abs().max(root.max.abs()).max_element();
        let mut tree = Octree {
            nodes: Vec::new(),
            prims: Vec::new(),
            shape,
            depth: 0,
        };
        let boxes: Vec<Aabb> = world.bounded_prims().map(|p| world.bounds_of(p)).collect();
        let all: Vec<PrimRef> = world.bounded_prims().collect();
        tree.nodes.push(Node {
            min: [0.0; 3],
            max: [0.0; 3],
            first: 0,
            meta: LEAF,
        });
        // Breadth first, a level at a time: a node's children are made
        // together, so they sit side by side in `nodes` as the walk reads
        // them, and a level's nodes are split in parallel (collected in
        // order, so the tree is the same for any thread count).
        let mut level = vec![(
            0usize,
            Pending {
                cell: root,
                prims: all,
                depth: 0,
            },
        )];
        // Past this many references every node left becomes a leaf, so no
        // scene copies its primitives without bound (the coarse levels,
        // built first, are all there).
        let reference_budget = 16 * boxes.len() + (1 << 20);
        while !level.is_empty() {
            let waiting: usize = level.iter().map(|(_, n)| n.prims.len()).sum();
            let may_split = tree.prims.len() + 2 * waiting < reference_budget;
            let made: Vec<(Aabb, Vec<(usize, Pending)>)> = level
                .par_iter()
                .map(|(_, node)| {
                    // A hair of slack, as in the grid's insertion: rounding
                    // never drops a primitive touching a cell, nor a hit on
                    // its face.
                    let slack =
                        Vec3::splat((node.cell.extent().max_element() * 1e-4).max(magnitude * 8.0 * f32::EPSILON));
                    let tight = node
                        .prims
                        .iter()
                        .fold(Aabb::EMPTY, |b, p| b.union(boxes[prim_slot(world, *p)]));
                    let cell = node.cell.padded(slack);
                    let bounds = Aabb::new(tight.min.max(cell.min), tight.max.min(cell.max)).padded_for_rounding();
                    let children = if may_split && node.prims.len() > shape.leaf_size && node.depth < shape.max_depth {
                        split(world, &boxes, node, slack, shape.leaf_size)
                    } else {
                        Vec::new()
                    };
                    (bounds, children)
                })
                .collect();
            let mut next = Vec::new();
            for ((at, node), (bounds, children)) in level.into_iter().zip(made) {
                tree.depth = tree.depth.max(node.depth);
                let (first, meta) = if children.is_empty() {
                    let first = tree.prims.len() as u32;
                    tree.prims.extend_from_slice(&node.prims);
                    (first, LEAF | node.prims.len() as u32)
                } else {
                    let first = tree.nodes.len() as u32;
                    let mut mask = 0;
                    for (octant, child) in children {
                        mask |= 1 << octant;
                        next.push((tree.nodes.len(), child));
                        tree.nodes.push(Node {
                            min: [0.0; 3],
                            max: [0.0; 3],
                            first: 0,
                            meta: LEAF,
                        });
                    }
                    (first, mask)
                };
                tree.nodes[at] = Node {
                    min: bounds.min.to_array(),
                    max: bounds.max.to_array(),
                    first,
                    meta,
                };
            }
            level = next;
        }
        tree.nodes.shrink_to_fit();
        tree.prims.shrink_to_fit();
        tree
    }

    /// Nodes, inner and leaves.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    pub fn leaf_count(&self) -> usize {
        self.nodes.iter().filter(|n| n.is_leaf()).count()
    }

    /// Primitive references held by the leaves.
    pub fn reference_count(&self) -> usize {
        self.prims.len()
    }

    /// The depth of the deepest leaf (the root alone: 0).
    pub fn depth(&self) -> u32 {
        self.depth
    }

    pub fn shape(&self) -> OctreeShape {
        self.shape
    }

    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>() + self.prims.len() * std::mem::size_of::<PrimRef>()
    }

    /// Walks the nodes the segment enters, nearest octant first, calling
    /// `leaf` with each leaf's primitives and the closest distance so far
    /// (the interval's end while nothing is held); `leaf` returns the new
    /// one, and `None` to stop the walk.
    #[inline(always)]
    fn walk(
        &self,
        ray: &Ray,
        tmin: f32,
        mut t_best: f32,
        stats: &mut RayStats,
        mut leaf: impl FnMut(&[PrimRef], f32, &mut RayStats) -> Option<f32>,
    ) {
        let inv = ray.inverse_direction();
        // Nearly every ray has a finite reciprocal on every axis and takes
        // the branch-free slab test; the rest the clip that handles zero
        // components exactly.
        let slabs = Slabs::new(ray);
        let enters = |node: &Node, t_best: f32| match &slabs {
            Some(s) => s.enter(node, tmin, t_best),
            None => node.aabb().clip_inverse(ray, &inv, tmin, t_best).map(|(t0, _)| t0),
        };
        let signs = (ray.direction.x < 0.0) as usize
            | ((ray.direction.y < 0.0) as usize) << 1
            | ((ray.direction.z < 0.0) as usize) << 2;
        let mut stack = [(0u32, 0f32); 7 * MAX_DEPTH as usize + 1];
        let Some(enter) = enters(&self.nodes[0], t_best) else {
            return;
        };
        stack[0] = (0, enter);
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (at, enter) = stack[top];
            // A node entered past the closest hit holds no nearer one.
            if enter > t_best {
                continue;
            }
            stats.cells_traversed += 1;
            let node = &self.nodes[at as usize];
            if node.is_leaf() {
                let count = (node.meta & !LEAF) as usize;
                let first = node.first as usize;
                match leaf(&self.prims[first..first + count], t_best, stats) {
                    Some(t) => t_best = t,
                    None => return,
                }
                continue;
            }
            // Push the far octants first so the near ones pop first.
            for order in (0..8).rev() {
                let octant = order ^ signs;
                let mask = node.meta;
                if mask & (1 << octant) == 0 {
                    continue;
                }
                let child = node.first + (mask & ((1 << octant) - 1)).count_ones();
                if let Some(t0) = enters(&self.nodes[child as usize], t_best) {
                    stack[top] = (child, t0);
                    top += 1;
                }
            }
        }
    }
}

/// A ray prepared for slab tests against node boxes: origin, finite
/// reciprocal direction, and which face of each axis is met first.
struct Slabs {
    origin: [f32; 3],
    inv: [f32; 3],
    negative: [bool; 3],
}

impl Slabs {
    fn new(ray: &Ray) -> Option<Slabs> {
        let d = ray.direction.to_array();
        let inv = d.map(|c| 1.0 / c);
        inv.iter().all(|c| c.is_finite()).then(|| Slabs {
            origin: ray.origin.to_array(),
            inv,
            negative: d.map(|c| c < 0.0),
        })
    }

    /// Where the segment `(tmin, t_best)` enters the node's box, if it does.
    #[inline(always)]
    fn enter(&self, node: &Node, tmin: f32, t_best: f32) -> Option<f32> {
        let mut t0 = tmin;
        let mut t1 = t_best;
        for axis in 0..3 {
            let (near, far) = if self.negative[axis] {
                (node.max[axis], node.min[axis])
            } else {
                (node.min[axis], node.max[axis])
            };
            let a = (near - self.origin[axis]) * self.inv[axis];
            let b = (far - self.origin[axis]) * self.inv[axis];
            t0 = if a > t0 { a } else { t0 };
            t1 = if b < t1 { b } else { t1 };
        }
        (t0 <= t1).then_some(t0)
    }
}

/// Index of a bounded primitive in [`World::bounded_prims`]'s order.
fn prim_slot(world: &World, p: PrimRef) -> usize {
    match p.shape() {
        Shape::Triangle => p.index(),
        Shape::Sphere => world.triangles.len() + p.index(),
        Shape::Ellipsoid => world.triangles.len() + world.spheres.len() + p.index(),
        Shape::Plane => unreachable!("planes are not stored in the octree"),
    }
}

/// The non-empty children of a node, by octant; none when splitting would
/// not separate its primitives (every child would hold them all).
fn split(world: &World, boxes: &[Aabb], node: &Pending, slack: Vec3, leaf_size: usize) -> Vec<(usize, Pending)> {
    let extent = node.cell.extent();
    let longest = extent.max_element();
    let centre = node.cell.center();
    let mut out = Vec::new();
    for octant in 0..8 {
        let mut min = node.cell.min;
        let mut max = node.cell.max;
        let mut skip = false;
        for axis in 0..3 {
            let upper = octant >> axis & 1 == 1;
            if extent[axis] >= 0.5 * longest {
                if upper {
                    min[axis] = centre[axis];
                } else {
                    max[axis] = centre[axis];
                }
            } else if upper {
                // An axis not split has only the lower octant.
                skip = true;
            }
        }
        if skip {
            continue;
        }
        let cell = Aabb::new(min, max);
        let test = cell.padded(slack);
        let prims: Vec<PrimRef> = node
            .prims
            .iter()
            .copied()
            .filter(|&p| {
                let b = boxes[prim_slot(world, p)];
                let touches = b.min.cmple(test.max).all() && b.max.cmpge(test.min).all();
                let inside = b.min.cmpge(test.min).all() && b.max.cmple(test.max).all();
                touches && (inside || world.touches(p, &test))
            })
            .collect();
        if !prims.is_empty() {
            out.push((
                octant,
                Pending {
                    cell,
                    prims,
                    depth: node.depth + 1,
                },
            ));
        }
    }
    // A split that leaves some child with all of a few primitives (two
    // triangles that cross, say) would repeat down to the depth limit
    // along their common line; many primitives are split on, as a child
    // holding them all may still part them one level further down.
    let count = node.prims.len();
    let fullest = out.iter().map(|(_, c)| c.prims.len()).max().unwrap_or(0);
    let all_everywhere = out.iter().all(|(_, c)| c.prims.len() == count);
    // Cells smaller than their primitives copy each into most children:
    // past a threefold copy the split buys little and costs memory.
    let copies: usize = out.iter().map(|(_, c)| c.prims.len()).sum();
    if all_everywhere || (fullest == count && count <= 4 * leaf_size) || copies > 3 * count {
        out.clear();
    }
    // The surface-area rule: split only where a ray that meets the node is
    // expected to test fewer primitives in the children (each in
    // proportion to its tight box's area, plus a child box test's cost)
    // than in the node. Without it, cells smaller than the primitives keep
    // splitting and copy each into many leaves.
    let tight = |prims: &[PrimRef], cell: &Aabb| {
        let b = prims
            .iter()
            .fold(Aabb::EMPTY, |b, p| b.union(boxes[prim_slot(world, *p)]));
        area(&Aabb::new(b.min.max(cell.min), b.max.min(cell.max)))
    };
    let whole = tight(&node.prims, &node.cell);
    if whole > 0.0 {
        let split_cost: f32 = out
            .iter()
            .map(|(_, c)| tight(&c.prims, &c.cell) / whole * (BOX_COST + c.prims.len() as f32))
            .sum();
        if split_cost >= count as f32 {
            out.clear();
        }
    }
    out
}

/// A child box test's cost in primitive tests, for the surface-area rule.
const BOX_COST: f32 = 0.5;

fn area(b: &Aabb) -> f32 {
    let e = b.extent().max(Vec3::ZERO);
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

impl Accelerator for Octree {
    fn intersect(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        let mut best = world.closest_plane(ray, tmin, tmax, stats);
        let start = best.map_or(tmax, |h| h.t);
        self.walk(ray, tmin, start, stats, |prims, mut t_best, stats| {
            for &p in prims {
                let limit = Hit::test_limit(t_best, best);
                if let Some(t) = world.intersect_prim(p, ray, tmin, limit, stats)
                    && Hit::beats(t, p, t_best, best)
                {
                    t_best = t;
                    best = Some(Hit { t, prim: p });
                }
            }
            Some(t_best)
        });
        best
    }

    fn occluded(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool {
        if world.any_plane(ray, tmin, tmax, stats) {
            return true;
        }
        let mut blocked = false;
        self.walk(ray, tmin, tmax, stats, |prims, t_best, stats| {
            blocked = prims
                .iter()
                .any(|&p| world.intersect_prim(p, ray, tmin, tmax, stats).is_some());
            (!blocked).then_some(t_best)
        });
        blocked
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{Linear, test_hit_bits, test_numbers};
    use crate::geometry::{Sphere, Triangle};

    fn random_world(seed: u32, triangles: usize, size: f32) -> World {
        let mut world = World::default();
        let mut next = test_numbers(seed);
        for _ in 0..triangles {
            let p = Vec3::new(next(), next(), next()) * 10.0;
            let e = Vec3::new(next(), next(), next()) * size;
            let f = Vec3::new(next(), next(), next()) * size;
            world.triangles.push(Triangle::new(p, p + e, p + f, false));
            world.triangle_materials.push(0);
        }
        for _ in 0..20 {
            let c = Vec3::new(next(), next(), next()) * 10.0;
            world.spheres.push(Sphere {
                center: c,
                radius: next() * 0.5,
            });
            world.sphere_materials.push(0);
        }
        world
    }

    fn random_rays(seed: u32, count: usize) -> Vec<Ray> {
        let mut next = test_numbers(seed);
        (0..count)
            .map(|_| {
                let o = Vec3::new(next(), next(), next()) * 14.0 - 2.0;
                let d = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5);
                Ray::new(o, d)
            })
            .collect()
    }

    /// Deep and shallow trees, tiny and large leaves: every one finds
    /// brute force's closest hits and occlusion.
    #[test]
    fn every_shape_of_tree_finds_brute_forces_hits() {
        let world = random_world(3, 1500, 0.6);
        let rays = random_rays(11, 2000);
        let reference = test_hit_bits(&Linear, &world, &rays);
        assert!(reference.iter().flatten().count() > 200);
        for (leaf_size, max_depth) in [(1, 20), (2, 3), (8, 0), (8, 10), (32, 6)] {
            let tree = Octree::build_shaped(&world, OctreeShape { leaf_size, max_depth });
            assert_eq!(
                test_hit_bits(&tree, &world, &rays),
                reference,
                "{leaf_size} {max_depth}"
            );
            let mut s = RayStats::default();
            for r in &rays {
                assert_eq!(
                    tree.occluded(&world, r, 0.0, 3.0, &mut s),
                    Linear.occluded(&world, r, 0.0, 3.0, &mut s)
                );
            }
            assert!(tree.depth() <= max_depth);
        }
    }

    /// Small primitives make a deep tree of small leaves; a flat scene
    /// splits only its two long axes.
    #[test]
    fn adapts_to_the_scene() {
        let world = random_world(5, 4000, 0.05);
        let tree = Octree::build(&world);
        assert!(tree.depth() >= 4, "depth {}", tree.depth());
        let per_leaf = tree.reference_count() as f64 / tree.leaf_count() as f64;
        assert!(per_leaf <= 8.0, "{per_leaf} references per leaf");

        let mut flat = World::default();
        let mut next = test_numbers(9);
        for _ in 0..2000 {
            let p = Vec3::new(next() * 10.0, next() * 10.0, 0.0);
            flat.triangles
                .push(Triangle::new(p, p + Vec3::X * 0.05, p + Vec3::Y * 0.05, false));
            flat.triangle_materials.push(0);
        }
        let tree = Octree::build(&flat);
        let inner = tree.nodes.iter().filter(|n| !n.is_leaf());
        assert!(inner.clone().count() > 10);
        for n in inner {
            assert_eq!(n.meta & 0b1111_0000, 0, "a flat scene's node split along z");
        }
        let rays: Vec<Ray> = random_rays(4, 1000)
            .into_iter()
            .map(|r| {
                Ray::new(
                    Vec3::from(r.origin) + Vec3::Z * 5.0,
                    Vec3::new(r.direction.x, r.direction.y, -1.0),
                )
            })
            .collect();
        assert_eq!(test_hit_bits(&tree, &flat, &rays), test_hit_bits(&Linear, &flat, &rays));
    }

    /// Every primitive stacked in one place: splitting cannot separate
    /// them, so the root stays a leaf instead of copying them 20 levels
    /// down.
    #[test]
    fn inseparable_primitives_stay_in_one_leaf() {
        let mut world = World::default();
        for _ in 0..100 {
            world.triangles.push(Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y, false));
            world.triangle_materials.push(0);
        }
        let tree = Octree::build(&world);
        assert_eq!(tree.node_count(), 1);
        assert_eq!(tree.reference_count(), 100);
    }
}
