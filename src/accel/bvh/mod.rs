//! A bounding volume hierarchy: binned SAH build, collapsed to 4-wide nodes
//! (8-wide where the CPU has AVX2) laid out structure-of-arrays so one SIMD
//! slab test checks all child boxes, walked in near-to-far order with a
//! fixed stack (no allocation per ray).
//!
//! Leaves hold primitive references in leaf order, each leaf starting on a
//! multiple of four; a leaf of triangles is also copied into [`Tri4`] blocks
//! in that order, so its triangles are one or two SSE tests on adjacent
//! memory (4-wide nodes), or into [`Tri8`] records, two blocks to a record,
//! so they are one AVX test of one record (8-wide nodes).
//! Leaves holding any other shape are tested one primitive at a time
//! through [`World::intersect_prim`].

#[cfg(target_arch = "x86_64")]
use crate::accel::simd::Avx2;
use crate::accel::simd::{BoxTest, Boxes, Ray4, SlabRay, Tri4, Tri8, nearest_lane, origin_slack, widen, with_box_test};

use super::Accelerator;
use crate::geometry::{Aabb, Ray};
use crate::stats::RayStats;
use crate::world::{Hit, PrimRef, Shape, World};
use glam::{Vec3, Vec3A};

/// Most primitives a leaf may hold.
const MAX_LEAF: usize = 8;
/// SAH bins per axis.
const BINS: usize = 16;
/// SAH cost of one node visit relative to one 4-triangle block test.
const TRAVERSAL_COST: f32 = 1.0;
/// Binary depth past which nodes split at the median, bounding the depth so
/// the fixed traversal stack cannot overflow.
const MAX_DEPTH: usize = 60;
/// Traversal stack entries: at most `W - 1` pushes per level, and the
/// depth is bounded by [`MAX_DEPTH`] plus the median splits below it.
const STACK: usize = 1024;
const LEAF_BIT: u32 = 1 << 31;
/// Set in a leaf word when the leaf holds a shape other than triangles.
const GENERIC_BIT: u32 = 1 << 30;

/// A node of `W` children: 128 bytes (two cache lines) for 4, 256 for 8.
/// Unused lanes hold the inverted box, which no ray hits.
///
/// The child words come first, in the cache line of the first box row, so
/// the line they need is already on its way when the box test tells which
/// child to read: behind the boxes they had a line of their own, fetched
/// only after the test, one more cache miss on each step down a large tree
/// (terrain bounce rays 14% slower).
///
/// The leaf hints take what was padding, so the size stays two and four
/// lines: the end of an 8-wide node's fourth line, and the end of a 4-wide
/// node's second (its rows follow the child words at once, as [`Boxes`] is
/// 16-byte aligned).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node<const W: usize> {
    /// Inner lanes: index of the child node. Leaf lanes: [`leaf_entry`].
    child: [u32; W],
    boxes: Boxes<W>,
    /// Inner lanes: the first block of the child's own leaves (the leaf
    /// lanes of that child, which the collapse writes next to each other),
    /// or [`NO_HINT`] when the child has none; leaf lanes: [`NO_HINT`]. A
    /// walk that steps into the child asks for those blocks' lines with
    /// the child's own ([`Bvh::prefetch_child_leaves`]). Only ever a
    /// prefetch address: nothing reads through it.
    leaf_hint: [u32; W],
}

// Two and four lines, and the 8-wide rows on a 32-byte boundary, as the
// AVX test's aligned loads need (`Avx2::new`).
const _: () = assert!(size_of::<Node<4>>() == 128 && size_of::<Node<8>>() == 256);
const _: () = assert!(std::mem::offset_of!(Node<8>, boxes).is_multiple_of(32) && align_of::<Node<8>>() >= 32);

/// [`Node::leaf_hint`] of a lane with no leaves below it to ask for.
const NO_HINT: u32 = u32::MAX;

/// How much of a child's own leaves a step into it asks for: two 8-wide
/// records (four 4-wide blocks). On the 1M-triangle terrain (interleaved
/// runs, one thread, medians) bounce rays ran 0.7 to 5% faster with it
/// (the more, the busier the machine's memory), shadow queries of the same
/// rays 7 to 10%, primary rays 2.7%; 8 and 16 lines did no better, and
/// asking for the pushed children's leaves too, or going on after the
/// first hit, did not pay.
const LEAF_HINT_BYTES: usize = 12 * 64;

impl<const W: usize> Default for Node<W> {
    fn default() -> Self {
        Node {
            boxes: Boxes::EMPTY,
            child: [0; W],
            leaf_hint: [NO_HINT; W],
        }
    }
}

/// The nodes, 4-wide (SSE, the x86-64 baseline) or 8-wide (AVX2, where the
/// CPU has it), with the copy of the 8-wide traversals the CPU runs.
#[derive(Clone, Debug)]
enum Nodes {
    Four(Vec<Node<4>>),
    #[cfg(target_arch = "x86_64")]
    Eight(Vec<Node<8>>, Wide),
}

/// Which compiled copy of the 8-wide traversals runs: the AVX2 one, or the
/// same code compiled for AVX-512 (F and VL) where the CPU has it.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug, PartialEq)]
enum Wide {
    Avx2,
    Avx512,
}

/// Bits of a leaf reference holding the primitive count.
const COUNT_BITS: u32 = 4;

/// Most 4-primitive blocks a leaf word can address.
const MAX_BLOCKS: usize = 1 << (30 - COUNT_BITS);

/// A leaf as one word: the leaf bit, the generic bit, the first block (the
/// leaf's primitives are `prims[4 * block..][..count]`), the count. Stack
/// entries and node lanes use the same word, so popping a leaf needs no
/// second load.
fn leaf_entry(first_block: usize, count: usize, generic: bool) -> u32 {
    debug_assert!(count < 1 << COUNT_BITS && first_block < MAX_BLOCKS);
    LEAF_BIT | if generic { GENERIC_BIT } else { 0 } | (first_block as u32) << COUNT_BITS | count as u32
}

/// First block and primitive count of a leaf word.
#[inline(always)]
fn leaf_range(e: u32) -> (usize, usize) {
    (
        ((e & !(LEAF_BIT | GENERIC_BIT)) >> COUNT_BITS) as usize,
        (e & ((1 << COUNT_BITS) - 1)) as usize,
    )
}

/// Node `index` of a walk, unchecked: every index a walk reads is the root
/// (0, in a non-empty array) or a child word the build wrote, which
/// [`collapse`] only writes as the index of a node it pushed. The bounds
/// check was two instructions at every node test, about 2% of a bounce
/// ray's.
#[inline(always)]
fn node_at<const W: usize>(nodes: &[Node<W>], index: u32) -> &Node<W> {
    debug_assert!((index as usize) < nodes.len(), "node {index} of {}", nodes.len());
    // SAFETY: as above; `debug_assert` holds the invariant in tests.
    unsafe { nodes.get_unchecked(index as usize) }
}

/// The lanes `0..n` of a test, as a mask.
#[inline(always)]
fn lanes_below(n: usize) -> u32 {
    (1u32 << n) - 1
}

/// Blocks of four a leaf of `n` primitives takes.
#[inline(always)]
fn blocks(n: usize) -> usize {
    n.div_ceil(4)
}

#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Nodes,
    /// Leaf order; leaf `(block, count)` holds `prims[4 * block..][..count]`,
    /// the lanes after it up to the next multiple of four are filler.
    prims: Vec<PrimRef>,
    /// 4-wide nodes: `tri4[k]` holds the triangles among `prims[4 * k..4 *
    /// k + 4]` (in triangle leaves; zero lanes elsewhere, which never hit).
    /// Empty with 8-wide nodes.
    tri4: Vec<Tri4>,
    /// 8-wide nodes: the same blocks two to a record, block `k` in half `k
    /// & 1` of `tri8[k >> 1]`; a leaf of two blocks starts on an even block
    /// ([`LeafWriter`]), so every leaf is one record. Empty with 4-wide
    /// nodes.
    tri8: Vec<Tri8>,
    /// Whether a one-ray walk with no hit yet (closest-hit, or any-hit,
    /// which stops at its first) asks for the lines of the entries it
    /// pushes: only for structures of more than [`PREFETCH_ABOVE_BYTES`].
    prefetch_pushed: bool,
}

/// Structures larger than this (a last-level cache, about) prefetch what
/// their walks push. On the 1M-triangle terrain (100 MB) bounce rays, which
/// wait on memory at each step down, ran 3.5 to 7% faster with it (any-hit
/// queries of the same rays 8 to 13%, of the sphere's 5 to 10%); on the
/// 70k-triangle bunny (7 MB, in cache) bounce rays ran 1.5% slower, its
/// prefetches only extra work.
const PREFETCH_ABOVE_BYTES: usize = 32 << 20;

/// Filler for the lanes of a leaf's last block past its count; never read.
const FILLER: PrimRef = PrimRef(u32::MAX);

/// Writes leaves in the order the collapse meets them, so leaves of
/// neighbouring subtrees are neighbours in memory.
struct LeafWriter<'a> {
    world: &'a World,
    items: &'a [Item],
    prims: Vec<PrimRef>,
    tri4: Vec<Tri4>,
    /// Leaves of two blocks start on an even block (8-wide nodes: a leaf
    /// is then one [`Tri8`] record).
    pair_aligned: bool,
    /// An empty block left before a leaf of two blocks, which the next
    /// leaf of one block fills.
    hole: Option<usize>,
}

impl LeafWriter<'_> {
    fn write(&mut self, start: usize, count: usize) -> u32 {
        let items = &self.items[start..start + count];
        let generic = items.iter().any(|it| it.prim.shape() != Shape::Triangle);
        if blocks(count) == 1
            && let Some(hole) = self.hole.take()
        {
            let prims = items.iter().map(|it| it.prim);
            for (slot, p) in self.prims[4 * hole..4 * hole + 4].iter_mut().zip(prims.clone()) {
                *slot = p;
            }
            self.tri4[hole] = Tri4::from_prims(self.world, prims);
            return leaf_entry(hole, count, generic);
        }
        if self.pair_aligned && blocks(count) == 2 && self.tri4.len() % 2 == 1 {
            // At most one hole at a time: a second would need an odd start.
            debug_assert!(self.hole.is_none());
            self.hole = Some(self.tri4.len());
            self.prims.extend([FILLER; 4]);
            self.tri4.push(Tri4::default());
        }
        let first_block = self.tri4.len();
        assert!(
            first_block + blocks(count) <= MAX_BLOCKS,
            "BVH too large for 32-bit leaf words"
        );
        for chunk in items.chunks(4) {
            self.prims.extend(chunk.iter().map(|it| it.prim));
            self.prims.resize(self.prims.len().next_multiple_of(4), FILLER);
            self.tri4
                .push(Tri4::from_prims(self.world, chunk.iter().map(|it| it.prim)));
        }
        leaf_entry(first_block, count, generic)
    }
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

impl Stack<(u32, f32)> {
    /// Pushes `v` into the entries from `run` up, which are sorted far to
    /// near (by distance), keeping them so: an insertion step, so the
    /// nearest child pops first. It moves only entries strictly nearer
    /// than `v`, so on equal distances the later push ends on top.
    #[inline(always)]
    fn sort_in(&mut self, run: usize, v: (u32, f32)) {
        let mut j = self.len;
        self.push(v);
        // SAFETY: slots below `len` were written by `push`.
        while j > run && unsafe { self.items[j - 1].assume_init() }.1 < v.1 {
            self.items[j] = self.items[j - 1];
            j -= 1;
        }
        self.items[j] = std::mem::MaybeUninit::new(v);
    }
}

/// A primitive during the build: its box as two SIMD rows, so that a union
/// is one min and one max. (The rows' fourth lanes hold copies of the
/// third, as `Vec3A` keeps them; packing the primitive there instead made
/// them denormal floats, and the arithmetic on them took the slow path: the
/// build ran three times slower with fewer instructions.)
#[derive(Clone, Copy)]
struct Item {
    lo: Vec3A,
    hi: Vec3A,
    prim: PrimRef,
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
fn bins_of(place: Vec3A) -> [u32; 3] {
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
struct Rows {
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

/// Turns binary node `index` into a `W`-wide node by pulling up
/// grandchildren, always opening the child with the largest surface area.
/// Returns the node's index and the first block of its own leaves (its
/// [`Node::leaf_hint`] in the parent).
fn collapse<const W: usize>(
    binary: &[BinaryNode],
    index: usize,
    nodes: &mut Vec<Node<W>>,
    leaves: &mut LeafWriter,
) -> (u32, u32) {
    let mut lane_store = [0usize; W];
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
    while len < W {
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
    nodes.push(Node::default());
    let mut node = Node::<W>::default();
    let mut first_leaf_block = NO_HINT;
    for (lane, &c) in lanes.iter().enumerate() {
        let b = binary[c].bounds();
        node.boxes.set(lane, b.min, b.max);
        match binary[c] {
            BinaryNode::Leaf { start, count, .. } => {
                node.child[lane] = leaves.write(start, count);
                first_leaf_block = first_leaf_block.min(leaf_range(node.child[lane]).0 as u32);
            }
            BinaryNode::Inner { .. } => {
                (node.child[lane], node.leaf_hint[lane]) = collapse(binary, c, nodes, leaves);
            }
        }
    }
    nodes[me] = node;
    (me as u32, first_leaf_block)
}

impl Bvh {
    /// Builds 8-wide nodes where the CPU runs their AVX2 copy
    /// ([`super::cpu_has_avx2_wide`]), 4-wide otherwise.
    pub fn build(world: &World) -> Bvh {
        #[cfg(target_arch = "x86_64")]
        if super::cpu_has_avx2_wide() {
            let (nodes, prims, tri4) = Self::build_nodes::<8>(world);
            let tri8 = Tri8::pack(&tri4);
            let wide = if super::cpu_has_avx512() {
                Wide::Avx512
            } else {
                Wide::Avx2
            };
            return Self::assemble(Nodes::Eight(nodes, wide), prims, Vec::new(), tri8);
        }
        Self::build_four_wide(world)
    }

    /// The same BVH traced by the AVX2 copy of the 8-wide traversals even
    /// where the CPU has AVX-512 (tests compare the two); a 4-wide BVH
    /// unchanged.
    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
    pub fn avx2_only(mut self) -> Bvh {
        #[cfg(target_arch = "x86_64")]
        if let Nodes::Eight(_, wide) = &mut self.nodes {
            *wide = Wide::Avx2;
        }
        self
    }

    /// The copies of the walks this CPU can run, by the names
    /// [`Bvh::kernel`] gives them; the one [`Bvh::build`] picks comes first.
    /// Lets a user of `bench` set one copy against another on one machine.
    pub fn kernels() -> Vec<&'static str> {
        let mut names = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if super::cpu_has_avx2_wide() {
                if super::cpu_has_avx512() {
                    names.push("avx512-8");
                }
                names.push("avx2-8");
            }
            names.push("sse-4");
        }
        #[cfg(not(target_arch = "x86_64"))]
        names.push("scalar-4");
        names
    }

    /// A BVH traced by the named copy of the walks (one of
    /// [`Bvh::kernels`]), or `None` where this CPU cannot run it. Every copy
    /// returns the same hits (the tests hold them to it); only speed differs.
    pub fn build_for_kernel(world: &World, kernel: &str) -> Option<Bvh> {
        if !Self::kernels().contains(&kernel) {
            return None;
        }
        let bvh = match kernel {
            "sse-4" | "scalar-4" => Self::build_four_wide(world),
            "avx2-8" => Self::build(world).avx2_only(),
            _ => Self::build(world),
        };
        debug_assert_eq!(bvh.kernel(), kernel);
        Some(bvh)
    }

    /// Builds 4-wide nodes on any CPU (the baseline; tests compare both).
    pub fn build_four_wide(world: &World) -> Bvh {
        let (nodes, prims, tri4) = Self::build_nodes::<4>(world);
        Self::assemble(Nodes::Four(nodes), prims, tri4, Vec::new())
    }

    fn assemble(nodes: Nodes, prims: Vec<PrimRef>, tri4: Vec<Tri4>, tri8: Vec<Tri8>) -> Bvh {
        let mut bvh = Bvh {
            nodes,
            prims,
            tri4,
            tri8,
            prefetch_pushed: false,
        };
        bvh.prefetch_pushed = bvh.memory_bytes() > PREFETCH_ABOVE_BYTES;
        bvh
    }

    fn build_nodes<const W: usize>(world: &World) -> (Vec<Node<W>>, Vec<PrimRef>, Vec<Tri4>) {
        let mut items: Vec<Item> = world
            .bounded_prims()
            .map(|p| Item::new(world.bounds_of(p), p))
            .collect();
        let mut nodes = Vec::new();
        let mut binary = Vec::with_capacity(2 * items.len() / 2 + 1);
        let root = (!items.is_empty()).then(|| build_binary(&mut items, 0, 0, &mut binary));
        let mut leaves = LeafWriter {
            world,
            items: &items,
            prims: Vec::with_capacity(items.len() * 5 / 4),
            tri4: Vec::with_capacity(items.len() / 3),
            pair_aligned: W == 8,
            hole: None,
        };
        if let Some(root) = root {
            nodes.reserve(binary.len() / 2 + 1);
            collapse(&binary, root, &mut nodes, &mut leaves);
        }
        let LeafWriter { prims, tri4, .. } = leaves;
        (nodes, prims, tri4)
    }

    /// Which traversal code runs: `sse-4` (4-wide nodes; `scalar-4` off
    /// x86-64, where the box and triangle tests are the scalar ones),
    /// `avx2-8` or `avx512-8` (8-wide nodes, the AVX2 copy or the AVX-512
    /// one).
    pub fn kernel(&self) -> &'static str {
        match &self.nodes {
            Nodes::Four(_) if cfg!(target_arch = "x86_64") => "sse-4",
            Nodes::Four(_) => "scalar-4",
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(_, Wide::Avx2) => "avx2-8",
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(_, Wide::Avx512) => "avx512-8",
        }
    }

    pub fn node_count(&self) -> usize {
        match &self.nodes {
            Nodes::Four(n) => n.len(),
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(n, _) => n.len(),
        }
    }

    /// The record of a leaf starting at block `first` (8-wide nodes) and
    /// the leaf's lanes in it: both halves for two blocks, one for one (the
    /// other half is another leaf's, or empty).
    #[inline(always)]
    fn leaf_record(&self, first: usize, count: usize) -> (&Tri8, u32) {
        debug_assert!(
            first.is_multiple_of(2) || count <= 4,
            "a leaf of two blocks on an odd block"
        );
        debug_assert!(
            first >> 1 < self.tri8.len(),
            "record {} of {}",
            first >> 1,
            self.tri8.len()
        );
        // SAFETY: a leaf word names blocks the leaf writer wrote, and
        // `Tri8::pack` makes a record of every pair of them (the test
        // `walks_read_only_what_the_build_wrote` holds it).
        let record = unsafe { self.tri8.get_unchecked(first >> 1) };
        (record, lanes_below(count) << (4 * (first & 1)))
    }

    /// The primitive of lane `lane` of the 8-wide leaf record starting at
    /// block `first`, unchecked as the record is ([`Bvh::leaf_record`]):
    /// the lane is one of the leaf's, so inside the blocks it wrote.
    #[inline(always)]
    fn record_prim(&self, first: usize, lane: usize) -> PrimRef {
        let index = 8 * (first >> 1) + lane;
        debug_assert!(index < self.prims.len(), "primitive {index} of {}", self.prims.len());
        // SAFETY: as above.
        unsafe { *self.prims.get_unchecked(index) }
    }

    /// Bytes the structure itself takes (nodes, leaf references, the
    /// triangle blocks).
    pub fn memory_bytes(&self) -> usize {
        let nodes = match &self.nodes {
            Nodes::Four(n) => std::mem::size_of_val(n.as_slice()),
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(n, _) => std::mem::size_of_val(n.as_slice()),
        };
        nodes
            + self.prims.len() * std::mem::size_of::<PrimRef>()
            + std::mem::size_of_val(self.tri4.as_slice())
            + std::mem::size_of_val(self.tri8.as_slice())
    }

    /// Asks for the lines of a pushed stack entry (a node's four, a
    /// leaf's two triangle blocks) ahead of its pop: a bounce ray on a
    /// large mesh waits on memory at every step down (see `ClosestWalk`).
    #[inline(always)]
    fn prefetch<const W: usize>(&self, nodes: &[Node<W>], entry: u32) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            let (start, bytes) = if entry & LEAF_BIT == 0 {
                (
                    nodes.as_ptr().wrapping_add(entry as usize) as *const i8,
                    size_of::<Node<W>>(),
                )
            } else {
                let (first, count) = leaf_range(entry);
                if W == 8 {
                    (
                        self.tri8.as_ptr().wrapping_add(first >> 1) as *const i8,
                        size_of::<Tri8>(),
                    )
                } else {
                    (
                        self.tri4.as_ptr().wrapping_add(first) as *const i8,
                        blocks(count) * size_of::<Tri4>(),
                    )
                }
            };
            // Every line the range touches; an address past the arrays is
            // only a hint, never read.
            let mut offset = 0;
            while offset < bytes {
                // SAFETY: prefetching never faults.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(start.wrapping_add(offset)) };
                offset += 64;
            }
            // SAFETY: as above.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(start.wrapping_add(bytes - 1)) };
        }
    }

    /// Asks for the first [`LEAF_HINT_BYTES`] of a child's own leaves
    /// (`hint` is its [`Node::leaf_hint`]) as a walk steps into the child:
    /// the child's test picks one of them often, and its lines then come
    /// with the child's own instead of a memory wait after the test (as
    /// Embree's layout, which puts a node's leaves after it in memory,
    /// gets from the hardware's prefetchers).
    #[inline(always)]
    fn prefetch_child_leaves<const W: usize>(&self, hint: u32) {
        #[cfg(target_arch = "x86_64")]
        if hint != NO_HINT {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            let start = if W == 8 {
                self.tri8.as_ptr().wrapping_add(hint as usize >> 1) as *const i8
            } else {
                self.tri4.as_ptr().wrapping_add(hint as usize) as *const i8
            };
            for offset in (0..LEAF_HINT_BYTES).step_by(64) {
                // SAFETY: prefetching never faults; an address past the
                // arrays is only a hint.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(start.wrapping_add(offset)) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = hint;
    }

    /// Tests a leaf for a hit nearer than `*t_best`, updating it and `best`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn leaf_closest<const W: usize>(
        &self,
        world: &World,
        entry: u32,
        ray: &Ray,
        ray4: &Ray4,
        tmin: f32,
        t_best: &mut f32,
        best: &mut Option<Hit>,
        stats: &mut RayStats,
    ) {
        let (first, count) = leaf_range(entry);
        #[cfg(target_arch = "x86_64")]
        if W == 8 && entry & GENERIC_BIT == 0 {
            stats.intersections += count as u64;
            // SAFETY: 8-wide nodes are traced only by the AVX2 and AVX-512
            // copies, on CPUs that have them.
            let (record, lanes) = self.leaf_record(first, count);
            // The ray opaque here too, so the test broadcasts it from
            // memory in the leaf rather than LLVM splatting it once per
            // ray onto the stack (fourteen instructions of every ray's
            // setup, for seven reloads a leaf that a broadcast does as
            // cheaply): bunny bounce rays 741 -> 736 instructions, a ray
            // missing the box 231 -> 220.
            let (t, mask) = unsafe { record.intersect_avx(std::hint::black_box(ray), tmin, *t_best) };
            if let Some((lane, t)) = nearest_lane(&t, mask & lanes) {
                *t_best = t;
                *best = Some(Hit {
                    t,
                    prim: self.record_prim(first, lane),
                });
            }
            return;
        }
        if entry & GENERIC_BIT == 0 {
            stats.intersections += count as u64;
            for b in first..first + blocks(count) {
                if let Some((lane, t)) = self.tri4[b].nearest(ray4, tmin, *t_best) {
                    *t_best = t;
                    *best = Some(Hit {
                        t,
                        prim: self.prims[4 * b + lane],
                    });
                }
            }
        } else {
            // Opaque to the optimiser: without it LLVM hoists the per-ray
            // parts of the sphere and ellipsoid tests (the direction's
            // length, the ray splatted for the transform) out of the walk
            // and keeps them on the stack, about 24 instructions more per
            // ray even on a mesh, which has no such leaf (bunny bounce rays
            // 820 -> 785 instructions in the kernel). A function of its own
            // did the same for the setup but cost the loop more: the call
            // clobbers every vector register. The world likewise: without
            // it the loads of its shape arrays were hoisted and spilled
            // (bunny bounce rays 754 -> 741 instructions).
            let (ray, world) = std::hint::black_box((ray, world));
            for &p in &self.prims[4 * first..4 * first + count] {
                if let Some(t) = world.intersect_prim(p, ray, tmin, *t_best, stats) {
                    *t_best = t;
                    *best = Some(Hit { t, prim: p });
                }
            }
        }
    }

    /// Whether a leaf has any hit in `(tmin, tmax)`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn leaf_any<const W: usize>(
        &self,
        world: &World,
        entry: u32,
        ray: &Ray,
        ray4: &Ray4,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> bool {
        let (first, count) = leaf_range(entry);
        #[cfg(target_arch = "x86_64")]
        if W == 8 && entry & GENERIC_BIT == 0 {
            // SAFETY: as in `leaf_closest`.
            let (record, lanes) = self.leaf_record(first, count);
            let (_, mask) = unsafe { record.intersect_avx(std::hint::black_box(ray), tmin, tmax) };
            let mask = (mask & lanes) >> (4 * (first & 1));
            // The lanes a one-at-a-time loop would have tested.
            stats.intersections += if mask != 0 {
                mask.trailing_zeros() as u64 + 1
            } else {
                count as u64
            };
            return mask != 0;
        }
        if entry & GENERIC_BIT == 0 {
            let hit = Tri4::first_hit(&self.tri4[first..first + blocks(count)], ray4, tmin, tmax);
            stats.intersections += hit.unwrap_or(count) as u64;
            hit.is_some()
        } else {
            // As in `leaf_closest`.
            let (ray, world) = std::hint::black_box((ray, world));
            self.prims[4 * first..4 * first + count]
                .iter()
                .any(|&p| world.intersect_prim(p, ray, tmin, tmax, stats).is_some())
        }
    }

    /// Closest-hit traversal for one form of box test: descends into the
    /// nearest box hit without a stack round trip and pushes the others
    /// far to near (see [`ClosestWalk::step`]).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn closest<const W: usize, T: BoxTest<W>>(
        &self,
        nodes: &[Node<W>],
        world: &World,
        ray: &Ray,
        boxes: T,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> Option<Hit> {
        let mut walk = ClosestWalk::new(world, ray, boxes, tmin, tmax, self.prefetch_pushed, stats);
        if !nodes.is_empty() {
            let mut stack = Stack::new();
            // A copy of the walk without the prefetches for structures
            // that do not ask for them, so those pay no check for it at
            // every step down (bunny bounce rays 2% slower with the checks).
            if self.prefetch_pushed {
                while walk.step::<true>(&mut stack, self, nodes, world, stats) {}
            } else {
                while walk.step::<false>(&mut stack, self, nodes, world, stats) {}
            }
        }
        walk.best
    }

    /// Any-hit traversal for one form of box test; order does not matter,
    /// so the first box hit is descended into and the rest pushed.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn any<const W: usize, T: BoxTest<W>>(
        &self,
        nodes: &[Node<W>],
        world: &World,
        ray: &Ray,
        boxes: T,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> bool {
        if world.any_plane(ray, tmin, tmax, stats) {
            return true;
        }
        if nodes.is_empty() {
            return false;
        }
        // Two copies, as for the closest hit.
        if self.prefetch_pushed {
            self.any_walk::<W, T, true>(nodes, world, ray, boxes, tmin, tmax, stats)
        } else {
            self.any_walk::<W, T, false>(nodes, world, ray, boxes, tmin, tmax, stats)
        }
    }

    /// [`Bvh::any`]'s walk of a non-empty tree, prefetching where `FETCH`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn any_walk<const W: usize, T: BoxTest<W>, const FETCH: bool>(
        &self,
        nodes: &[Node<W>],
        world: &World,
        ray: &Ray,
        boxes: T,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> bool {
        let ray4 = Ray4::new(ray);
        let t_limit = widen(tmax, origin_slack(ray));
        // Until it stops, a shadow ray has no hit: it prefetches what it
        // pushes wherever the structure does (`FETCH`).
        let mut stack = Stack::<u32>::new();
        let mut cur = 0u32;
        loop {
            if cur & LEAF_BIT == 0 {
                let node = node_at(nodes, cur);
                let (_, mut mask) = boxes.test(&node.boxes, tmin, t_limit);
                if mask != 0 {
                    let first = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    while mask != 0 {
                        let lane = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        if FETCH {
                            self.prefetch(nodes, node.child[lane]);
                        }
                        stack.push(node.child[lane]);
                    }
                    cur = node.child[first];
                    if FETCH {
                        self.prefetch_child_leaves::<W>(node.leaf_hint[first]);
                    }
                    continue;
                }
            } else if self.leaf_any::<W>(world, cur, ray, &ray4, tmin, tmax, stats) {
                return true;
            }
            match stack.pop() {
                Some(e) => cur = e,
                None => return false,
            }
        }
    }
}

/// One ray's closest-hit traversal, resumable: [`ClosestWalk::step`] does
/// one node or leaf and leaves the next one in `cur`, so two rays can walk
/// side by side, each one's node tests filling the other's waits.
struct ClosestWalk<'r, const W: usize, T> {
    ray: &'r Ray,
    ray4: Ray4,
    boxes: T,
    tmin: f32,
    t_best: f32,
    best: Option<Hit>,
    /// [`origin_slack`] of the ray once worked out, NaN before.
    slack: f32,
    cull: f32,
    cur: u32,
    /// Prefetching what it pushes ([`Bvh::prefetch`]): asked for, and no
    /// hit yet (a ray with a hit culls most of what it pushed).
    fetch: bool,
}

impl<'r, const W: usize, T: BoxTest<W>> ClosestWalk<'r, W, T> {
    #[inline(always)]
    fn new(world: &World, ray: &'r Ray, boxes: T, tmin: f32, tmax: f32, prefetch: bool, stats: &mut RayStats) -> Self {
        let best = world.closest_plane(ray, tmin, tmax, stats);
        let t_best = best.map_or(tmax, |h| h.t);
        let mut walk = ClosestWalk {
            ray,
            ray4: Ray4::new(ray),
            boxes,
            tmin,
            t_best,
            best,
            slack: f32::NAN,
            cull: t_best,
            cur: 0,
            fetch: prefetch && best.is_none(),
        };
        if t_best != f32::INFINITY {
            walk.widen_cull();
        }
        walk
    }

    /// `cull` for the current `t_best`, widened by the ray's
    /// [`origin_slack`], which is worked out the first time it is needed:
    /// an unbounded ray with no hit never needs it (`widen` leaves an
    /// infinite distance infinite), and most bounce rays hit nothing, so
    /// they skip its division and maxima (about 20 instructions a ray).
    #[inline(always)]
    fn widen_cull(&mut self) {
        if self.slack.is_nan() {
            self.slack = origin_slack(self.ray);
        }
        self.cull = widen(self.t_best, self.slack);
    }

    /// Tests `cur` and moves on to the next node or leaf to test; false
    /// when the walk is over. `stack` is this walk's own (entries: a node
    /// index, or a leaf word, with the entry distance); it is kept out of
    /// the walk so the walk's few words stay in registers (inside, the
    /// single-ray traversal ran 9% more instructions).
    #[inline(always)]
    fn step<const FETCH: bool>(
        &mut self,
        stack: &mut Stack<(u32, f32)>,
        bvh: &Bvh,
        nodes: &[Node<W>],
        world: &World,
        stats: &mut RayStats,
    ) -> bool {
        let cur = self.cur;
        if cur & LEAF_BIT == 0 {
            let node = node_at(nodes, cur);
            let (dist, mut mask) = self.boxes.test(&node.boxes, self.tmin, self.cull);
            if mask != 0 {
                let first = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    self.cur = node.child[first];
                    if FETCH && self.fetch {
                        bvh.prefetch_child_leaves::<W>(node.leaf_hint[first]);
                    }
                    return true;
                }
                let second = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let a = (node.child[first], dist[first]);
                let b = (node.child[second], dist[second]);
                if mask == 0 {
                    // Two, the commonest case after one: push the far one
                    // (on a tie, the lower lane) and go on with the near
                    // one, no sort.
                    let (near, far) = if a.1 < b.1 { (a, b) } else { (b, a) };
                    if FETCH && self.fetch {
                        bvh.prefetch(nodes, far.0);
                        let near_lane = if a.1 < b.1 { first } else { second };
                        bvh.prefetch_child_leaves::<W>(node.leaf_hint[near_lane]);
                    }
                    stack.push(far);
                    self.cur = near.0;
                    return true;
                }
                // Three or more: push them all, sort the pushed run so the
                // nearest is on top (equal distances keep lane order, the
                // later lane on top), and go on with it.
                let run = stack.len;
                if FETCH && self.fetch {
                    bvh.prefetch(nodes, a.0);
                    bvh.prefetch(nodes, b.0);
                }
                stack.push(a);
                stack.sort_in(run, b);
                while mask != 0 {
                    let lane = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if FETCH && self.fetch {
                        bvh.prefetch(nodes, node.child[lane]);
                    }
                    stack.sort_in(run, (node.child[lane], dist[lane]));
                }
                debug_assert!(stack.len - run >= 3);
                let Some((entry, _)) = stack.pop() else {
                    unreachable!("three entries were pushed")
                };
                self.cur = entry;
                return true;
            }
        } else {
            let before = self.t_best;
            bvh.leaf_closest::<W>(
                world,
                cur,
                self.ray,
                &self.ray4,
                self.tmin,
                &mut self.t_best,
                &mut self.best,
                stats,
            );
            if self.t_best != before {
                self.widen_cull();
                self.fetch = false;
            }
        }
        loop {
            let Some((entry, near)) = stack.pop() else {
                return false;
            };
            if near <= self.cull {
                self.cur = entry;
                return true;
            }
        }
    }
}

impl Bvh {
    /// Two closest-hit walks interleaved step by step; each returns what
    /// [`Bvh::closest`] returns for its ray.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn closest_pair<const W: usize, T: BoxTest<W>>(
        &self,
        nodes: &[Node<W>],
        world: &World,
        rays: [&Ray; 2],
        tests: [T; 2],
        tmin: [f32; 2],
        tmax: [f32; 2],
        stats: &mut RayStats,
    ) -> [Option<Hit>; 2] {
        // No prefetch: each walk's waits are already filled by the other's
        // work (with it, eye rays in pairs ran 4 to 10% slower on the sphere
        // and the terrain).
        let mut a = ClosestWalk::new(world, rays[0], tests[0], tmin[0], tmax[0], false, stats);
        let mut b = ClosestWalk::new(world, rays[1], tests[1], tmin[1], tmax[1], false, stats);
        if nodes.is_empty() {
            return [a.best, b.best];
        }
        let (mut stack_a, mut stack_b) = (Stack::new(), Stack::new());
        let (mut a_on, mut b_on) = (true, true);
        while a_on && b_on {
            a_on = a.step::<false>(&mut stack_a, self, nodes, world, stats);
            b_on = b.step::<false>(&mut stack_b, self, nodes, world, stats);
        }
        while a_on {
            a_on = a.step::<false>(&mut stack_a, self, nodes, world, stats);
        }
        while b_on {
            b_on = b.step::<false>(&mut stack_b, self, nodes, world, stats);
        }
        [a.best, b.best]
    }
}

/// The slab rays of two rays that one traversal loop can walk side by
/// side: the same origin (eye rays of a pinhole camera), both taking the
/// octant test, in the same octant. Rays from different points (bounces)
/// walk different parts of the tree, and side by side their branches
/// predict worse than one at a time (bunny and sphere bounce rays 10-25%
/// slower when every same-octant pair was walked together), so they go
/// one by one; the origin is compared first, before any reciprocal.
#[inline(always)]
fn walkable_together(rays: [&Ray; 2], tmin: [f32; 2]) -> Option<[SlabRay; 2]> {
    if rays[0].origin != rays[1].origin {
        return None;
    }
    let slabs = [0, 1].map(|k| SlabRay::of(rays[k]));
    let fits = |k: usize| slabs[k].takes_octant_test(tmin[k]);
    (fits(0) && fits(1) && slabs[0].octant() == slabs[1].octant()).then_some(slabs)
}

/// The 8-wide traversals' entry points, compiled for a set of CPU
/// features: `$intersect`, `$pair` and `$occluded` behind
/// `#[target_feature(enable = $features)]`. The triangle blocks run the
/// same SSE operations as the baseline in VEX or EVEX encoding: the same
/// arithmetic in the same order (Rust never fuses a multiply and an add on
/// its own), so every copy returns the same bits.
#[cfg(target_arch = "x86_64")]
macro_rules! wide_traversals {
    ($intersect:ident, $pair:ident, $occluded:ident, $features:tt) => {
        impl Bvh {
            /// One ray's closest hit. `FUSED`: the fused octant test (any
            /// ray but an eye ray), or the two-step one the paired walk
            /// runs, so that an eye ray walked alone meets the boxes it
            /// meets beside another (the two round differently, and where
            /// a box face lies within that rounding of the interval's end
            /// they disagree on the box).
            ///
            /// # Safety
            /// The CPU must support the features this copy is compiled for.
            #[target_feature(enable = $features)]
            #[inline(never)]
            unsafe fn $intersect<const FUSED: bool>(
                &self,
                nodes: &[Node<8>],
                world: &World,
                ray: &Ray,
                tmin: f32,
                tmax: f32,
                stats: &mut RayStats,
            ) -> Option<Hit> {
                with_box_test!(SlabRay::of(ray), tmin, |t| {
                    // SAFETY: the caller's promise (which includes AVX2 and
                    // FMA); the walk tests only nodes' boxes, 32-byte aligned.
                    let t = unsafe { Avx2::<_, FUSED>::new(t) };
                    self.closest(nodes, world, ray, t, tmin, tmax, stats)
                })
            }

            /// # Safety
            /// The CPU must support the features this copy is compiled for.
            #[target_feature(enable = $features)]
            unsafe fn $pair(
                &self,
                nodes: &[Node<8>],
                world: &World,
                rays: [&Ray; 2],
                tmin: [f32; 2],
                tmax: [f32; 2],
                stats: &mut RayStats,
            ) -> [Option<Hit>; 2] {
                let Some([sa, sb]) = walkable_together(rays, tmin) else {
                    // SAFETY: the caller's promise.
                    return unsafe {
                        [
                            self.$intersect::<false>(nodes, world, rays[0], tmin[0], tmax[0], stats),
                            self.$intersect::<false>(nodes, world, rays[1], tmin[1], tmax[1], stats),
                        ]
                    };
                };
                with_box_test!(sa, tmin[0], |t| {
                    // SAFETY: the caller's promise (which includes AVX2 and
                    // FMA); nodes' boxes only, as above. The two-step form:
                    // two rays' fused constants spill.
                    let t = unsafe { Avx2::<_, false>::new(t) };
                    let u = t.same_form(&sb);
                    self.closest_pair(nodes, world, rays, [t, u], tmin, tmax, stats)
                })
            }

            /// # Safety
            /// The CPU must support the features this copy is compiled for.
            #[target_feature(enable = $features)]
            unsafe fn $occluded(
                &self,
                nodes: &[Node<8>],
                world: &World,
                ray: &Ray,
                tmin: f32,
                tmax: f32,
                stats: &mut RayStats,
            ) -> bool {
                with_box_test!(SlabRay::of(ray), tmin, |t| {
                    // SAFETY: the caller's promise (which includes AVX2 and
                    // FMA); nodes' boxes only, 32-byte aligned.
                    let t = unsafe { Avx2::<_, true>::new(t) };
                    self.any(nodes, world, ray, t, tmin, tmax, stats)
                })
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
// With BMI1, BMI2 and LZCNT too, LLVM takes a child out of the hit mask
// with `blsr` and shifts with `shlx`: on the AMD EPYC (Zen 3, which runs
// this copy) 1.6% fewer instructions per terrain bounce ray (1094 -> 1076
// in the walk, callgrind) and 2.2% per primary ray (860 -> 841);
// interleaved best of three, one thread, both orders: primary rays 1.3 to
// 2.5% faster, terrain bounce 4.5 and 5.4%, sphere bounce +5.6 and -2.1%,
// bunny bounce -1.2 and +0.6%. The same hits. The AVX-512 copy below
// keeps its own set: this was measured only where this copy runs.
wide_traversals!(
    intersect_avx2,
    intersect_pair_avx2,
    occluded_avx2,
    "avx2,fma,bmi1,bmi2,lzcnt,popcnt"
);
// The same code with AVX-512's 32 vector registers (the 256-bit operations
// in EVEX encoding): the ray's twelve box-test constants stay in registers
// instead of being reloaded from the stack, and the compare goes straight
// to a mask register. Interleaved best of three, one thread: bounce rays
// 3.5 to 9% faster, primary rays 5.5 to 12% (same hits).
#[cfg(target_arch = "x86_64")]
wide_traversals!(
    intersect_avx512,
    intersect_pair_avx512,
    occluded_avx512,
    "avx2,fma,avx512f,avx512vl"
);

/// The 4-wide walks, each its own function: inlined into the trait's
/// dispatch, their frame (the stack, 8 KiB) and its probes were set up on
/// every call, 8-wide or not.
impl Bvh {
    #[inline(never)]
    fn intersect_four(
        &self,
        nodes: &[Node<4>],
        world: &World,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> Option<Hit> {
        with_box_test!(SlabRay::of(ray), tmin, |t| self
            .closest(nodes, world, ray, t, tmin, tmax, stats))
    }

    #[inline(never)]
    fn occluded_four(
        &self,
        nodes: &[Node<4>],
        world: &World,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> bool {
        with_box_test!(SlabRay::of(ray), tmin, |t| self
            .any(nodes, world, ray, t, tmin, tmax, stats))
    }
}

impl Bvh {
    /// One ray's closest hit through the walk its nodes and the CPU call
    /// for; `FUSED` picks the 8-wide octant test's form (see the
    /// `wide_traversals!` entry point). The 4-wide walks have one form.
    #[inline(always)]
    fn closest_hit<const FUSED: bool>(
        &self,
        world: &World,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stats: &mut RayStats,
    ) -> Option<Hit> {
        match &self.nodes {
            Nodes::Four(nodes) => self.intersect_four(nodes, world, ray, tmin, tmax, stats),
            // SAFETY: 8-wide nodes are only built where the CPU has AVX2, FMA and
            // the bit-manipulation sets (`cpu_has_avx2_wide`),
            // and marked Avx512 only where it also has AVX-512 F and VL.
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx2) => unsafe {
                self.intersect_avx2::<FUSED>(nodes, world, ray, tmin, tmax, stats)
            },
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx512) => unsafe {
                self.intersect_avx512::<FUSED>(nodes, world, ray, tmin, tmax, stats)
            },
        }
    }
}

impl Accelerator for Bvh {
    fn intersect(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        self.closest_hit::<true>(world, ray, tmin, tmax, stats)
    }

    fn intersect_eye(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        self.closest_hit::<false>(world, ray, tmin, tmax, stats)
    }

    fn intersect_pair(
        &self,
        world: &World,
        rays: [&Ray; 2],
        tmin: [f32; 2],
        tmax: [f32; 2],
        stats: &mut RayStats,
    ) -> [Option<Hit>; 2] {
        match &self.nodes {
            Nodes::Four(nodes) => match walkable_together(rays, tmin) {
                Some([sa, sb]) => with_box_test!(sa, tmin[0], |t| {
                    let u = t.same_form(&sb);
                    self.closest_pair(nodes, world, rays, [t, u], tmin, tmax, stats)
                }),
                None => [
                    self.intersect(world, rays[0], tmin[0], tmax[0], stats),
                    self.intersect(world, rays[1], tmin[1], tmax[1], stats),
                ],
            },
            // SAFETY: as in `intersect`.
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx2) => unsafe {
                self.intersect_pair_avx2(nodes, world, rays, tmin, tmax, stats)
            },
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx512) => unsafe {
                self.intersect_pair_avx512(nodes, world, rays, tmin, tmax, stats)
            },
        }
    }

    fn occluded(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool {
        match &self.nodes {
            Nodes::Four(nodes) => self.occluded_four(nodes, world, ray, tmin, tmax, stats),
            // SAFETY: as in `intersect`.
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx2) => unsafe { self.occluded_avx2(nodes, world, ray, tmin, tmax, stats) },
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx512) => unsafe { self.occluded_avx512(nodes, world, ray, tmin, tmax, stats) },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Triangle;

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

    /// Prefetching what the walks push (on only above
    /// [`PREFETCH_ABOVE_BYTES`], so forced here on a small terrain) changes
    /// no hit and no count, in any walk, closest-hit or any-hit.
    #[test]
    fn prefetching_walks_find_and_count_the_same() {
        let mut world = World::default();
        let height = |i: usize, j: usize| ((i * 7 + j * 13) % 11) as f32 * 0.1;
        for i in 0..48 {
            for j in 0..48 {
                let p = |di: usize, dj: usize| Vec3::new((i + di) as f32, height(i + di, j + dj), (j + dj) as f32);
                world.triangles.push(Triangle::new(p(0, 0), p(1, 0), p(0, 1), false));
                world.triangles.push(Triangle::new(p(1, 0), p(1, 1), p(0, 1), false));
                world.triangle_materials.extend([0, 0]);
            }
        }
        let mut next = crate::accel::test_numbers(0x9e37_79b9);
        // Grazing rays from just above the surface, and rays from high up.
        let rays: Vec<Ray> = (0..2000)
            .map(|k| {
                let o = Vec3::new(48.0 * next(), if k % 2 == 0 { 1.2 } else { 30.0 }, 48.0 * next());
                let d = Vec3::new(next() - 0.5, next() - 0.8, next() - 0.5);
                Ray::new(o, d)
            })
            .collect();
        for plain in [
            Bvh::build(&world),
            Bvh::build(&world).avx2_only(),
            Bvh::build_four_wide(&world),
        ] {
            assert!(!plain.prefetch_pushed, "a small structure does not prefetch");
            let mut fetching = plain.clone();
            fetching.prefetch_pushed = true;
            for pair in rays.chunks(2) {
                let (a, b) = (&pair[0], &pair[1]);
                let mut counts = [RayStats::default(); 2];
                let found = [&plain, &fetching].map(|bvh| {
                    let s = &mut counts[usize::from(bvh.prefetch_pushed)];
                    let one = bvh.intersect(&world, a, 0.0, f32::INFINITY, s);
                    let eye = bvh.intersect_eye(&world, a, 0.0, f32::INFINITY, s);
                    let two = bvh.intersect_pair(
                        &world,
                        [a, &Ray::new(a.origin(), b.direction())],
                        [0.0; 2],
                        [f32::INFINITY; 2],
                        s,
                    );
                    let blocked = [8.0, f32::INFINITY].map(|tmax| bvh.occluded(&world, a, 0.0, tmax, s));
                    let hits = [one, eye, two[0], two[1]].map(|h| h.map(|h| (h.prim, h.t.to_bits())));
                    (hits, blocked)
                });
                assert_eq!(found[0], found[1], "{a:?}");
                assert_eq!(counts[0], counts[1], "{a:?}");
            }
        }
    }

    /// The 8-wide leaves' layout: a leaf of two blocks starts on an even
    /// block (one record), a hole left before one is filled by a later leaf
    /// of one block, and every triangle is in exactly one leaf, in the
    /// record lanes its primitive references name.
    #[test]
    fn eight_wide_leaves_are_one_record_each() {
        let world = clustered_world(60, 0);
        let (nodes, prims, tri4) = Bvh::build_nodes::<8>(&world);
        let records = Tri8::pack(&tri4);
        let mut seen = vec![0; world.triangles.len()];
        let (mut pairs, mut odd_singles) = (0, 0);
        for node in &nodes {
            for &c in &node.child {
                if c & LEAF_BIT == 0 {
                    // An inner child, or an unused lane (child 0).
                    continue;
                }
                let (first, count) = leaf_range(c);
                if count == 0 {
                    continue;
                }
                if count > 4 {
                    assert_eq!(first % 2, 0, "a leaf of {count} at block {first}");
                    pairs += 1;
                } else if first % 2 == 1 {
                    odd_singles += 1;
                }
                for lane in 0..count {
                    let p = prims[4 * first + lane];
                    seen[p.index()] += 1;
                    let slot = 4 * (first & 1) + lane;
                    let record = &records[first >> 1];
                    let tri = &world.triangles[p.index()];
                    assert_eq!(record.v0[0][slot], tri.v0.x);
                    assert_eq!(record.ng[2][slot], tri.ng.z);
                }
            }
        }
        assert!(seen.iter().all(|&n| n == 1), "{seen:?}");
        assert!(
            pairs > 0 && odd_singles > 0,
            "leaves of both kinds: {pairs} {odd_singles}"
        );
    }

    /// Each copy `kernels` names builds as that copy, the first is the one
    /// `build` picks, and all of them find the same hits; a name this CPU
    /// cannot run, or no copy's name, builds nothing.
    #[test]
    fn every_kernel_this_cpu_runs_can_be_asked_for_by_name() {
        let world = clustered_world(30, 10);
        let names = Bvh::kernels();
        assert_eq!(names[0], Bvh::build(&world).kernel());
        let mut numbers = crate::accel::test_numbers(0x2545_f491);
        let mut next = move || numbers() - 0.5;
        // From in front of the clusters' plane (z = 0) towards points near
        // a triangle's corner: some hit it, some a neighbour, some nothing.
        let rays: Vec<Ray> = (0..500)
            .map(|k| {
                let tri = &world.triangles[k % world.triangles.len()];
                let target = tri.v0 + Vec3::new(next() + 0.3, next() + 0.3, 0.0);
                let o = Vec3::new(10.0 * next(), 10.0 * next(), 10.0 + next());
                Ray::new(target + o, -o)
            })
            .collect();
        let hits_of = |bvh: &Bvh| crate::accel::test_hit_bits(bvh, &world, &rays);
        let reference = hits_of(&Bvh::build(&world));
        assert!(reference.iter().flatten().count() > 50, "the rays hit something");
        for name in &names {
            let bvh = Bvh::build_for_kernel(&world, name).expect("a copy this CPU runs");
            assert_eq!(bvh.kernel(), *name);
            assert_eq!(hits_of(&bvh), reference, "{name}");
        }
        for other in ["avx512-8", "avx2-8", "sse-4", "scalar-4", "neon-4", ""] {
            if !names.contains(&other) {
                assert!(Bvh::build_for_kernel(&world, other).is_none(), "{other}");
            }
        }
    }

    /// What the walks read without bounds checks ([`node_at`],
    /// [`Bvh::leaf_record`], [`Bvh::record_prim`]) is inside the arrays
    /// the build wrote: every inner child word names a node, every leaf
    /// word primitives, and a triangle leaf its blocks or record; for
    /// both widths, over leaves of every size, of triangles and of other
    /// shapes, and the smallest worlds.
    #[test]
    fn walks_read_only_what_the_build_wrote() {
        fn check<const W: usize>(world: &World) {
            let (nodes, prims, tri4) = Bvh::build_nodes::<W>(world);
            let records = Tri8::pack(&tri4);
            assert_eq!(nodes.is_empty(), world.bounded_prims().next().is_none());
            for node in &nodes {
                for &c in &node.child {
                    if c & LEAF_BIT == 0 {
                        assert!((c as usize) < nodes.len(), "node {c} of {}", nodes.len());
                        continue;
                    }
                    let (first, count) = leaf_range(c);
                    assert!(4 * first + count <= prims.len());
                    if c & GENERIC_BIT == 0 && count > 0 {
                        assert!(first + blocks(count) <= tri4.len());
                        assert!(first >> 1 < records.len());
                    }
                }
            }
        }
        for (clusters, spheres) in [(0, 0), (1, 0), (0, 1), (60, 0), (60, 25)] {
            let world = clustered_world(clusters, spheres);
            check::<4>(&world);
            check::<8>(&world);
        }
    }

    /// Each inner lane's leaf hint is the first block of its child's own
    /// leaves, or none when the child has no leaf lanes; leaf lanes and
    /// unused lanes have none. A hint names a block the build wrote, so
    /// what a step prefetches is that child's leaves.
    #[test]
    fn leaf_hints_name_the_first_block_of_the_childs_own_leaves() {
        fn check<const W: usize>(world: &World) -> usize {
            let (nodes, _, tri4) = Bvh::build_nodes::<W>(world);
            let used = |n: &Node<W>, lane: usize| n.boxes.planes[0][lane] <= n.boxes.planes[3][lane];
            let mut hinted = 0;
            for node in &nodes {
                for lane in 0..W {
                    let c = node.child[lane];
                    if !used(node, lane) || c & LEAF_BIT != 0 {
                        assert_eq!(node.leaf_hint[lane], NO_HINT, "a leaf or unused lane has a hint");
                        continue;
                    }
                    let child = &nodes[c as usize];
                    let own_leaves = (0..W)
                        .filter(|&l| used(child, l) && child.child[l] & LEAF_BIT != 0)
                        .map(|l| leaf_range(child.child[l]).0 as u32);
                    assert_eq!(node.leaf_hint[lane], own_leaves.min().unwrap_or(NO_HINT));
                    if node.leaf_hint[lane] != NO_HINT {
                        assert!((node.leaf_hint[lane] as usize) < tri4.len());
                        hinted += 1;
                    }
                }
            }
            hinted
        }
        for (clusters, spheres) in [(0, 0), (1, 0), (60, 0), (60, 25), (400, 0)] {
            let world = clustered_world(clusters, spheres);
            let hinted = [check::<4>(&world), check::<8>(&world)];
            if clusters >= 60 {
                assert!(
                    hinted.iter().all(|&h| h > 0),
                    "no hints in a tree of several levels: {hinted:?}"
                );
            }
        }
    }

    /// Clusters of 1 to 9 triangles far apart (leaves of every size),
    /// and `spheres` spheres among them (leaves of other shapes).
    fn clustered_world(clusters: usize, spheres: usize) -> World {
        let mut world = World::default();
        let mut k = 0;
        for cluster in 0..clusters {
            for _ in 0..(cluster * 7 % 9 + 1) {
                let base = Vec3::new(100.0 * cluster as f32, 0.1 * k as f32, 0.0);
                world
                    .triangles
                    .push(Triangle::new(base, base + Vec3::X, base + Vec3::Y, false));
                world.triangle_materials.push(0);
                k += 1;
            }
        }
        for i in 0..spheres {
            world.spheres.push(crate::geometry::Sphere {
                center: Vec3::new(37.0 * i as f32, 1.0, 0.5),
                radius: 0.4,
            });
            world.sphere_materials.push(0);
        }
        world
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
