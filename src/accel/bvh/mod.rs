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

mod build;
mod dispatch;
mod layout;
#[cfg(test)]
mod tests;
mod walk;

use crate::accel::Kernel;
use crate::accel::simd::{Tri4, Tri8};
use crate::world::{PrimRef, World};
use layout::Node;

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
/// their walks push: incoherent rays through a large tree wait on memory
/// at each step down, while in a tree that fits the cache the prefetches
/// are only extra work.
const PREFETCH_ABOVE_BYTES: usize = 32 << 20;

impl Bvh {
    /// The copies of the walks a BVH offers, by node width: 8-wide for
    /// AVX-512 and AVX2, 4-wide for SSE2 (and scalar off x86-64).
    pub const KERNELS: [Kernel; 4] = [Kernel::Avx512, Kernel::Avx2, Kernel::Sse, Kernel::Scalar];

    /// The copies this CPU runs, fastest first.
    pub fn kernels() -> Vec<Kernel> {
        Kernel::runnable(&Self::KERNELS)
    }

    /// Builds for the fastest copy of the walks this CPU runs.
    pub fn build(world: &World) -> Bvh {
        Self::build_for(world, Self::kernels()[0])
    }

    /// Builds for the given copy of the walks (8-wide nodes for the AVX
    /// copies, 4-wide otherwise).
    ///
    /// # Panics
    /// If the CPU does not run `kernel` ([`Kernel::runs_here`]): the walks
    /// would execute instructions it lacks.
    pub fn build_for(world: &World, kernel: Kernel) -> Bvh {
        assert!(
            Self::kernels().contains(&kernel),
            "this CPU does not run the BVH kernel {kernel}"
        );
        #[cfg(target_arch = "x86_64")]
        if let Kernel::Avx2 | Kernel::Avx512 = kernel {
            let (nodes, prims, tri4) = build::build_nodes::<8>(world);
            let tri8 = Tri8::pack(&tri4);
            let wide = if kernel == Kernel::Avx512 {
                Wide::Avx512
            } else {
                Wide::Avx2
            };
            return Self::assemble(Nodes::Eight(nodes, wide), prims, Vec::new(), tri8);
        }
        let (nodes, prims, tri4) = build::build_nodes::<4>(world);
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

    /// Which copy of the walks runs.
    pub fn kernel(&self) -> Kernel {
        match &self.nodes {
            Nodes::Four(_) if cfg!(target_arch = "x86_64") => Kernel::Sse,
            Nodes::Four(_) => Kernel::Scalar,
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(_, Wide::Avx2) => Kernel::Avx2,
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(_, Wide::Avx512) => Kernel::Avx512,
        }
    }

    pub fn node_count(&self) -> usize {
        match &self.nodes {
            Nodes::Four(n) => n.len(),
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(n, _) => n.len(),
        }
    }

    /// Levels of nodes on the longest path from the root to a leaf (0 for
    /// an empty scene).
    pub fn depth(&self) -> usize {
        fn levels<const W: usize>(nodes: &[layout::Node<W>]) -> usize {
            let mut deepest = 0;
            let mut stack = Vec::new();
            if !nodes.is_empty() {
                stack.push((0usize, 1usize));
            }
            while let Some((at, depth)) = stack.pop() {
                deepest = deepest.max(depth);
                for &child in &nodes[at].child {
                    // A leaf word ends the path; 0 is an unused lane, as the
                    // root is no node's child.
                    if child & layout::LEAF_BIT == 0 && child != 0 {
                        stack.push((child as usize, depth + 1));
                    }
                }
            }
            deepest
        }
        match &self.nodes {
            Nodes::Four(n) => levels(n),
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(n, _) => levels(n),
        }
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
}
