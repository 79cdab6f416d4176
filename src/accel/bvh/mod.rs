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
/// their walks push. On the 1M-triangle terrain (100 MB) bounce rays, which
/// wait on memory at each step down, ran 3.5 to 7% faster with it (any-hit
/// queries of the same rays 8 to 13%, of the sphere's 5 to 10%); on the
/// 70k-triangle bunny (7 MB, in cache) bounce rays ran 1.5% slower, its
/// prefetches only extra work.
const PREFETCH_ABOVE_BYTES: usize = 32 << 20;

impl Bvh {
    /// Builds 8-wide nodes where the CPU runs their AVX2 copy
    /// ([`super::cpu_has_avx2_wide`]), 4-wide otherwise.
    pub fn build(world: &World) -> Bvh {
        #[cfg(target_arch = "x86_64")]
        if super::cpu_has_avx2_wide() {
            let (nodes, prims, tri4) = build::build_nodes::<8>(world);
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
