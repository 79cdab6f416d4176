//! How a built BVH lies in memory: nodes of `W` child boxes with their
//! child words and leaf hints, leaves as one word each, and the leaf
//! writer that lays triangle leaves out as 4-wide blocks (and 8-wide
//! records) in the order the collapse meets them.

use super::Bvh;
use super::build::{BinaryNode, Item, area};
use crate::accel::simd::{Boxes, Tri4, Tri8};
use crate::world::{PrimRef, Shape, World};

pub(super) const LEAF_BIT: u32 = 1 << 31;
/// Set in a leaf word when the leaf holds a shape other than triangles.
pub(super) const GENERIC_BIT: u32 = 1 << 30;

/// A node of `W` children: 128 bytes (two cache lines) for 4, 256 for 8.
/// Unused lanes hold the inverted box, which no ray hits.
///
/// The child words come first, in the cache line of the first box row, so
/// the line they need is already on its way when the box test tells which
/// child to read: behind the boxes they had a line of their own, fetched
/// only after the test, one more cache miss on each step down a large tree.
///
/// The leaf hints take what was padding, so the size stays two and four
/// lines: the end of an 8-wide node's fourth line, and the end of a 4-wide
/// node's second (its rows follow the child words at once, as [`Boxes`] is
/// 16-byte aligned).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(super) struct Node<const W: usize> {
    /// Inner lanes: index of the child node. Leaf lanes: [`leaf_entry`].
    pub(super) child: [u32; W],
    pub(super) boxes: Boxes<W>,
    /// Inner lanes: the first block of the child's own leaves (the leaf
    /// lanes of that child, which the collapse writes next to each other),
    /// or [`NO_HINT`] when the child has none; leaf lanes: [`NO_HINT`]. A
    /// walk that steps into the child asks for those blocks' lines with
    /// the child's own ([`Bvh::prefetch_child_leaves`]). Only ever a
    /// prefetch address: nothing reads through it.
    pub(super) leaf_hint: [u32; W],
}

// Two and four lines, and the 8-wide rows on a 32-byte boundary, as the
// AVX test's aligned loads need (`Avx2::new`).
const _: () = assert!(size_of::<Node<4>>() == 128 && size_of::<Node<8>>() == 256);
const _: () = assert!(std::mem::offset_of!(Node<8>, boxes).is_multiple_of(32) && align_of::<Node<8>>() >= 32);

/// [`Node::leaf_hint`] of a lane with no leaves below it to ask for.
pub(super) const NO_HINT: u32 = u32::MAX;

impl<const W: usize> Default for Node<W> {
    fn default() -> Self {
        Node {
            boxes: Boxes::EMPTY,
            child: [0; W],
            leaf_hint: [NO_HINT; W],
        }
    }
}

/// Bits of a leaf reference holding the primitive count.
pub(super) const COUNT_BITS: u32 = 4;

/// Most 4-primitive blocks a leaf word can address.
pub(super) const MAX_BLOCKS: usize = 1 << (30 - COUNT_BITS);

/// A leaf as one word: the leaf bit, the generic bit, the first block (the
/// leaf's primitives are `prims[4 * block..][..count]`), the count. Stack
/// entries and node lanes use the same word, so popping a leaf needs no
/// second load.
pub(super) fn leaf_entry(first_block: usize, count: usize, generic: bool) -> u32 {
    debug_assert!(count < 1 << COUNT_BITS && first_block < MAX_BLOCKS);
    LEAF_BIT | if generic { GENERIC_BIT } else { 0 } | (first_block as u32) << COUNT_BITS | count as u32
}

/// First block and primitive count of a leaf word.
#[inline(always)]
pub(super) fn leaf_range(e: u32) -> (usize, usize) {
    (
        ((e & !(LEAF_BIT | GENERIC_BIT)) >> COUNT_BITS) as usize,
        (e & ((1 << COUNT_BITS) - 1)) as usize,
    )
}

/// Node `index` of a walk, unchecked: every index a walk reads is the root
/// (0, in a non-empty array) or a child word the build wrote, which
/// [`collapse`] only writes as the index of a node it pushed, so the
/// bounds check at every node test would never fail.
#[inline(always)]
pub(super) fn node_at<const W: usize>(nodes: &[Node<W>], index: u32) -> &Node<W> {
    debug_assert!((index as usize) < nodes.len(), "node {index} of {}", nodes.len());
    // SAFETY: as above; `debug_assert` holds the invariant in tests.
    unsafe { nodes.get_unchecked(index as usize) }
}

/// The lanes `0..n` of a test, as a mask.
#[inline(always)]
pub(super) fn lanes_below(n: usize) -> u32 {
    (1u32 << n) - 1
}

/// Blocks of four a leaf of `n` primitives takes.
#[inline(always)]
pub(super) fn blocks(n: usize) -> usize {
    n.div_ceil(4)
}

/// Filler for the lanes of a leaf's last block past its count; never read.
pub(super) const FILLER: PrimRef = PrimRef(u32::MAX);

/// Writes leaves in the order the collapse meets them, so leaves of
/// neighbouring subtrees are neighbours in memory.
pub(super) struct LeafWriter<'a> {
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

impl<'a> LeafWriter<'a> {
    /// A writer for `items`' leaves; `pair_aligned` for 8-wide nodes.
    pub(super) fn new(world: &'a World, items: &'a [Item], pair_aligned: bool) -> Self {
        LeafWriter {
            world,
            items,
            prims: Vec::with_capacity(items.len() * 5 / 4),
            tri4: Vec::with_capacity(items.len() / 3),
            pair_aligned,
            hole: None,
        }
    }

    /// The leaf order's primitive references and triangle blocks.
    pub(super) fn finish(self) -> (Vec<PrimRef>, Vec<Tri4>) {
        (self.prims, self.tri4)
    }

    pub(super) fn write(&mut self, start: usize, count: usize) -> u32 {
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

/// Turns binary node `index` into a `W`-wide node by pulling up
/// grandchildren, always opening the child with the largest surface area.
/// Returns the node's index and the first block of its own leaves (its
/// [`Node::leaf_hint`] in the parent).
pub(super) fn collapse<const W: usize>(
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
    /// The record of a leaf starting at block `first` (8-wide nodes) and
    /// the leaf's lanes in it: both halves for two blocks, one for one (the
    /// other half is another leaf's, or empty).
    #[inline(always)]
    pub(super) fn leaf_record(&self, first: usize, count: usize) -> (&Tri8, u32) {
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
    pub(super) fn record_prim(&self, first: usize, lane: usize) -> PrimRef {
        let index = 8 * (first >> 1) + lane;
        debug_assert!(index < self.prims.len(), "primitive {index} of {}", self.prims.len());
        // SAFETY: as above.
        unsafe { *self.prims.get_unchecked(index) }
    }
}
