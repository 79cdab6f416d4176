//! The walks: closest hit (one ray, or two side by side) and any hit,
//! generic over the node width and the form of box test, with a fixed
//! stack and no allocation per ray.

use super::Bvh;
use super::layout::{GENERIC_BIT, LEAF_BIT, NO_HINT, Node, blocks, leaf_range, node_at};
#[cfg(target_arch = "x86_64")]
use crate::accel::simd::FrustumTest;
use crate::accel::simd::{BoxTest, Ray4, SlabRay, Tri4, Tri8, nearest_lane, origin_slack, widen};
use crate::accel::{PACKET, Segment};
use crate::geometry::Ray;
use crate::stats::RayStats;
use crate::world::{Hit, PrimRef, World};

/// Traversal stack entries: at most `W - 1` pushes per level, and the
/// depth is bounded by [`MAX_DEPTH`] plus the median splits below it.
const STACK: usize = 1024;

/// How much of a child's own leaves a step into it asks for: two 8-wide
/// records (four 4-wide blocks): the leaves a step into a child most
/// often tests next, which on a large tree are not yet in the cache.
const LEAF_HINT_BYTES: usize = 12 * 64;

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

/// A stack entry's entry distance, which [`Stack::sort_in`] orders by.
trait Near: Copy {
    fn near(&self) -> f32;
}

impl Near for (u32, f32) {
    #[inline(always)]
    fn near(&self) -> f32 {
        self.1
    }
}

/// A packet walk's entry: the node or leaf, its entry distance, and (a
/// leaf) the rays that meet its box.
impl Near for (u32, f32, u32) {
    #[inline(always)]
    fn near(&self) -> f32 {
        self.1
    }
}

impl<T: Near> Stack<T> {
    /// Pushes `v` into the entries from `run` up, which are sorted far to
    /// near (by distance), keeping them so: an insertion step, so the
    /// nearest child pops first. It moves only entries strictly nearer
    /// than `v`, so on equal distances the later push ends on top.
    #[inline(always)]
    fn sort_in(&mut self, run: usize, v: T) {
        let mut j = self.len;
        self.push(v);
        // SAFETY: slots below `len` were written by `push`.
        while j > run && unsafe { self.items[j - 1].assume_init() }.near() < v.near() {
            self.items[j] = self.items[j - 1];
            j -= 1;
        }
        self.items[j] = std::mem::MaybeUninit::new(v);
    }
}

impl Bvh {
    /// Asks for the lines of a pushed stack entry (a node's four, a
    /// leaf's two triangle blocks) ahead of its pop: a bounce ray on a
    /// large mesh waits on memory at every step down (see `ClosestWalk`).
    #[inline(always)]
    pub(super) fn prefetch<const W: usize>(&self, nodes: &[Node<W>], entry: u32) {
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
    pub(super) fn prefetch_child_leaves<const W: usize>(&self, hint: u32) {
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

    /// Tests a leaf for a hit that beats `q`'s best ([`Hit::beats`]),
    /// updating `q`.
    #[inline(always)]
    fn leaf_closest<const W: usize>(&self, world: &World, entry: u32, q: &mut LeafQuery, stats: &mut RayStats) {
        let (first, count) = leaf_range(entry);
        let (ray, tmin) = (q.ray, q.tmin);
        #[cfg(target_arch = "x86_64")]
        if W == 8 && entry & GENERIC_BIT == 0 {
            stats.intersections += count as u64;
            // SAFETY: 8-wide nodes are traced only by the AVX2 and AVX-512
            // copies, on CPUs that have them.
            let (record, lanes) = self.leaf_record(first, count);
            // The ray opaque here too, so the test broadcasts it from
            // memory in the leaf rather than LLVM splatting it once per
            // ray onto the stack: most rays test few leaves, and every ray
            // would pay for the splat.
            let (t, mask) = unsafe { record.intersect_avx(std::hint::black_box(ray), tmin, q.t_limit) };
            if let Some((lane, t)) = nearest_lane(&t, mask & lanes, |l| self.record_prim(first, l)) {
                q.keep(t, self.record_prim(first, lane));
            }
            return;
        }
        if entry & GENERIC_BIT == 0 {
            stats.intersections += count as u64;
            for b in first..first + blocks(count) {
                let prim_of = |lane: usize| self.prims[4 * b + lane];
                if let Some((lane, t)) = self.tri4[b].nearest(&q.ray4, tmin, q.t_limit, prim_of) {
                    q.keep(t, prim_of(lane));
                }
            }
        } else {
            // Opaque to the optimiser: without it LLVM hoists the per-ray
            // parts of the sphere and ellipsoid tests (the direction's
            // length, the ray splatted for the transform) out of the walk
            // and keeps them on the stack, which every ray pays for even on
            // a mesh with no such leaf. A function of its own would clobber
            // every vector register at the call. The world likewise, whose
            // shape arrays' loads would be hoisted and spilled.
            let (ray, world) = std::hint::black_box((ray, world));
            for &p in &self.prims[4 * first..4 * first + count] {
                if let Some(t) = world.intersect_prim(p, ray, tmin, q.t_limit, stats) {
                    q.keep(t, p);
                }
            }
        }
    }

    /// Whether a leaf has any hit in the segment; `ray4` is its ray
    /// splatted for the 4-wide blocks.
    #[inline(always)]
    fn leaf_any<const W: usize>(
        &self,
        world: &World,
        entry: u32,
        seg: Segment,
        ray4: &Ray4,
        stats: &mut RayStats,
    ) -> bool {
        let (first, count) = leaf_range(entry);
        let Segment { ray, tmin, tmax } = seg;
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
    pub(super) fn closest<const W: usize, T: BoxTest<W>>(
        &self,
        nodes: &[Node<W>],
        world: &World,
        seg: Segment,
        boxes: T,
        stats: &mut RayStats,
    ) -> Option<Hit> {
        let mut walk = ClosestWalk::new(world, seg, boxes, self.prefetch_pushed, stats);
        if !nodes.is_empty() {
            let mut stack = Stack::new();
            // A copy of the walk without the prefetches for structures
            // that do not ask for them, so those pay no check for it at
            // every step down.
            if self.prefetch_pushed {
                while walk.step::<true>(&mut stack, self, nodes, world, stats) {}
            } else {
                while walk.step::<false>(&mut stack, self, nodes, world, stats) {}
            }
        }
        walk.q.best
    }

    /// Any-hit traversal for one form of box test; order does not matter,
    /// so the first box hit is descended into and the rest pushed.
    #[inline(always)]
    pub(super) fn any<const W: usize, T: BoxTest<W>>(
        &self,
        nodes: &[Node<W>],
        world: &World,
        seg: Segment,
        boxes: T,
        stats: &mut RayStats,
    ) -> bool {
        if world.any_plane(seg.ray, seg.tmin, seg.tmax, stats) {
            return true;
        }
        if nodes.is_empty() {
            return false;
        }
        // Two copies, as for the closest hit.
        if self.prefetch_pushed {
            self.any_walk::<W, T, true>(nodes, world, seg, boxes, stats)
        } else {
            self.any_walk::<W, T, false>(nodes, world, seg, boxes, stats)
        }
    }

    /// [`Bvh::any`]'s walk of a non-empty tree, prefetching where `FETCH`.
    #[inline(always)]
    fn any_walk<const W: usize, T: BoxTest<W>, const FETCH: bool>(
        &self,
        nodes: &[Node<W>],
        world: &World,
        seg: Segment,
        boxes: T,
        stats: &mut RayStats,
    ) -> bool {
        let ray4 = Ray4::new(seg.ray);
        let (tmin, t_limit) = (seg.tmin, widen(seg.tmax, origin_slack(seg.ray)));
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
            } else if self.leaf_any::<W>(world, cur, seg, &ray4, stats) {
                return true;
            }
            match stack.pop() {
                Some(e) => cur = e,
                None => return false,
            }
        }
    }
}

/// A ray's closest-hit query as the leaves see it: the ray (also splatted
/// for the 4-wide blocks), the start of its interval, and the nearest hit
/// so far, whose distance ends the interval.
struct LeafQuery<'r> {
    ray: &'r Ray,
    ray4: Ray4,
    tmin: f32,
    /// [`Hit::test_limit`] of the best so far: the bound the leaf tests
    /// take, so that a hit exactly as near as the best is seen. The walk
    /// keeps only this bound, not the best distance beside it: one value
    /// fewer in the registers of every step.
    t_limit: f32,
    best: Option<Hit>,
}

impl LeafQuery<'_> {
    /// Keeps a hit at `t` on `prim` if it beats the best so far; every
    /// hit a leaf reports lies below `t_limit`.
    #[inline(always)]
    fn keep(&mut self, t: f32, prim: PrimRef) {
        if Hit::beats(t, prim, self.best.map_or(f32::INFINITY, |b| b.t), self.best) {
            self.t_limit = Hit::limit_above(t);
            self.best = Some(Hit { t, prim });
        }
    }
}

/// One ray's closest-hit traversal, resumable: [`ClosestWalk::step`] does
/// one node or leaf and leaves the next one in `cur`, so two rays can walk
/// side by side, each one's node tests filling the other's waits.
struct ClosestWalk<'r, const W: usize, T> {
    q: LeafQuery<'r>,
    boxes: T,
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
    fn new(world: &World, seg: Segment<'r>, boxes: T, prefetch: bool, stats: &mut RayStats) -> Self {
        let Segment { ray, tmin, tmax } = seg;
        let best = world.closest_plane(ray, tmin, tmax, stats);
        let t_best = best.map_or(tmax, |h| h.t);
        let mut walk = ClosestWalk {
            q: LeafQuery {
                ray,
                ray4: Ray4::new(ray),
                tmin,
                t_limit: Hit::test_limit(t_best, best),
                best,
            },
            boxes,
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
    /// they skip its division and maxima.
    #[inline(always)]
    fn widen_cull(&mut self) {
        if self.slack.is_nan() {
            self.slack = origin_slack(self.q.ray);
        }
        self.cull = widen(self.q.best.map_or(self.q.t_limit, |b| b.t), self.slack);
    }

    /// Tests `cur` and moves on to the next node or leaf to test; false
    /// when the walk is over. `stack` is this walk's own (entries: a node
    /// index, or a leaf word, with the entry distance); it is kept out of
    /// the walk so the walk's few words stay in registers.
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
            let (dist, mut mask) = self.boxes.test(&node.boxes, self.q.tmin, self.cull);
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
            let before = self.q.t_limit;
            bvh.leaf_closest::<W>(world, cur, &mut self.q, stats);
            if self.q.t_limit != before {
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
    pub(super) fn closest_pair<const W: usize, T: BoxTest<W>>(
        &self,
        nodes: &[Node<W>],
        world: &World,
        segs: [Segment; 2],
        tests: [T; 2],
        stats: &mut RayStats,
    ) -> [Option<Hit>; 2] {
        // No prefetch: each walk's waits are already filled by the other's
        // work.
        let mut a = ClosestWalk::new(world, segs[0], tests[0], false, stats);
        let mut b = ClosestWalk::new(world, segs[1], tests[1], false, stats);
        if nodes.is_empty() {
            return [a.q.best, b.q.best];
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
        [a.q.best, b.q.best]
    }
}

/// The slab rays of two rays that one traversal loop can walk side by
/// side: the same origin (eye rays of a pinhole camera), both taking the
/// octant test, in the same octant. Rays from different points (bounces)
/// walk different parts of the tree, and side by side their branches
/// predict worse than one at a time, so they go one by one; the origin is
/// compared first, before any reciprocal.
#[inline(always)]
pub(super) fn walkable_together(rays: [&Ray; 2], tmin: [f32; 2]) -> Option<[SlabRay; 2]> {
    if rays[0].origin != rays[1].origin {
        return None;
    }
    let slabs = [0, 1].map(|k| SlabRay::of(rays[k]));
    let fits = |k: usize| slabs[k].takes_octant_test(tmin[k]);
    (fits(0) && fits(1) && slabs[0].octant() == slabs[1].octant()).then_some(slabs)
}

impl Bvh {
    /// The closest hits of the rays `segs[k]` for the bits `k` of the
    /// frustum's lanes ([`FrustumTest::lanes`]),
    /// walked as one packet: one frustum test per node for all of them
    /// ([`FrustumTest`]), nodes near to far by the packet's entry, and at
    /// each leaf a test of every ray that has not yet found a hit nearer
    /// than the leaf's entry. Each ray tests every leaf its own walk
    /// would, and its leaves the same way, so its hit is the one a walk of
    /// its own finds; its tests are counted in `stats[k]`.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(super) fn closest_packet(
        &self,
        nodes: &[Node<8>],
        world: &World,
        segs: &[Segment],
        frustum: FrustumTest<'_>,
        hits: &mut [Option<Hit>],
        stats: &mut [RayStats],
    ) {
        let lanes = frustum.lanes();
        let n = segs.len();
        debug_assert!(n <= PACKET && lanes != 0 && lanes >> n == 0);
        // Each ray's state in arrays of its own, not a [`LeafQuery`] each:
        // setting sixteen of those up cost more than a walk of a packet
        // that misses.
        let mut best: [Option<Hit>; PACKET] = [None; PACKET];
        let mut t_limit = [f32::INFINITY; PACKET];
        let mut slack = [f32::NAN; PACKET];
        let mut cull = [f32::INFINITY; PACKET];
        let mut starts = [0f32; PACKET];
        let mut tmin = f32::INFINITY;
        let mut m = lanes;
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            let Segment { ray, tmin: t0, tmax } = segs[k];
            best[k] = world.closest_plane(ray, t0, tmax, &mut stats[k]);
            let t_best = best[k].map_or(tmax, |h| h.t);
            t_limit[k] = Hit::test_limit(t_best, best[k]);
            cull[k] = t_best;
            if t_best != f32::INFINITY {
                cull[k] = packet_cull(ray, best[k], t_limit[k], &mut slack[k]);
            }
            tmin = tmin.min(t0);
            starts[k] = t0;
        }
        let far_of = |cull: &[f32; PACKET]| {
            let mut far = f32::NEG_INFINITY;
            let mut m = lanes;
            while m != 0 {
                far = far.max(cull[m.trailing_zeros() as usize]);
                m &= m - 1;
            }
            far
        };
        let mut far = far_of(&cull);
        let mut stack = Stack::<(u32, f32, u32)>::new();
        let (mut cur, mut cur_near, mut cur_lanes) = (0u32, tmin, lanes);
        if !nodes.is_empty() {
            'walk: loop {
                if cur & LEAF_BIT == 0 {
                    let node = node_at(nodes, cur);
                    let (dist, mut mask, meeting) =
                        packet_children(node, &frustum, (tmin, far), lanes, (&starts, &cull));
                    if mask != 0 {
                        let first = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        if mask == 0 {
                            (cur, cur_near, cur_lanes) = (node.child[first], dist[first], meeting[first]);
                            continue;
                        }
                        // Two or more: push them all, the nearest on top
                        // (as the one-ray walk sorts), and go on with it.
                        let run = stack.len;
                        stack.push((node.child[first], dist[first], meeting[first]));
                        while mask != 0 {
                            let lane = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            stack.sort_in(run, (node.child[lane], dist[lane], meeting[lane]));
                        }
                        let Some((entry, near, rays)) = stack.pop() else {
                            unreachable!("two entries were pushed")
                        };
                        (cur, cur_near, cur_lanes) = (entry, near, rays);
                        continue;
                    }
                } else {
                    let mut changed = false;
                    let mut m = cur_lanes;
                    while m != 0 {
                        let k = m.trailing_zeros() as usize;
                        m &= m - 1;
                        // The packet's entry is no later than this ray's, so
                        // a ray skips only a leaf its own walk would.
                        if cur_near > cull[k] {
                            continue;
                        }
                        let before = t_limit[k];
                        let seg = segs[k];
                        self.leaf_closest_lane(world, cur, seg, (&mut t_limit[k], &mut best[k]), &mut stats[k]);
                        if t_limit[k] != before {
                            cull[k] = packet_cull(seg.ray, best[k], t_limit[k], &mut slack[k]);
                            changed = true;
                        }
                    }
                    if changed {
                        far = far_of(&cull);
                    }
                }
                loop {
                    let Some((entry, near, rays)) = stack.pop() else {
                        break 'walk;
                    };
                    if near <= far {
                        (cur, cur_near, cur_lanes) = (entry, near, rays);
                        break;
                    }
                }
            }
        }
        let mut m = lanes;
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            hits[k] = best[k];
        }
    }

    /// Whether each ray `segs[k]` for the bits `k` of the frustum's lanes is
    /// blocked,
    /// walked as one packet: the frustum test per node, a leaf tested by
    /// the rays that meet its box and are not yet blocked, each with its
    /// own one-ray leaf test; the walk ends when every ray is blocked.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    pub(super) fn any_packet(
        &self,
        nodes: &[Node<8>],
        world: &World,
        segs: &[Segment],
        frustum: FrustumTest<'_>,
        blocked: &mut [bool],
        stats: &mut [RayStats],
    ) {
        let lanes = frustum.lanes();
        let mut open = 0u32;
        let mut starts = [0f32; PACKET];
        let mut limits = [f32::NEG_INFINITY; PACKET];
        let mut tmin = f32::INFINITY;
        let mut m = lanes;
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            let s = segs[k];
            blocked[k] = world.any_plane(s.ray, s.tmin, s.tmax, &mut stats[k]);
            if !blocked[k] {
                open |= 1 << k;
                starts[k] = s.tmin;
                // As the one-ray walk's interval end (`any_walk`).
                limits[k] = widen(s.tmax, origin_slack(s.ray));
                tmin = tmin.min(s.tmin);
            }
        }
        if open == 0 || nodes.is_empty() {
            return;
        }
        let far_of = |open: u32, limits: &[f32; PACKET]| {
            let (mut far, mut m) = (f32::NEG_INFINITY, open);
            while m != 0 {
                far = far.max(limits[m.trailing_zeros() as usize]);
                m &= m - 1;
            }
            far
        };
        let mut far = far_of(open, &limits);
        let mut stack = Stack::<(u32, u32)>::new();
        let (mut cur, mut cur_lanes) = (0u32, open);
        loop {
            if cur & LEAF_BIT == 0 {
                let node = node_at(nodes, cur);
                let (_, mut mask, meeting) =
                    packet_children(node, &frustum, (tmin, far), cur_lanes, (&starts, &limits));
                if mask != 0 {
                    let first = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    while mask != 0 {
                        let lane = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        stack.push((node.child[lane], meeting[lane]));
                    }
                    (cur, cur_lanes) = (node.child[first], meeting[first]);
                    continue;
                }
            } else {
                let mut m = cur_lanes & open;
                let before = open;
                while m != 0 {
                    let k = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if self.leaf_any_lane(world, cur, segs[k], &mut stats[k]) {
                        blocked[k] = true;
                        open &= !(1 << k);
                    }
                }
                if open == 0 {
                    return;
                }
                if open != before {
                    far = far_of(open, &limits);
                }
            }
            loop {
                let Some((entry, rays)) = stack.pop() else {
                    return;
                };
                if rays & open != 0 {
                    (cur, cur_lanes) = (entry, rays & open);
                    break;
                }
            }
        }
    }

    /// [`Bvh::leaf_any`] of an 8-wide leaf for one ray of a packet.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn leaf_any_lane(&self, world: &World, entry: u32, seg: Segment, stats: &mut RayStats) -> bool {
        if entry & GENERIC_BIT != 0 {
            return self.leaf_any::<8>(world, entry, seg, &Ray4::new(seg.ray), stats);
        }
        let (first, count) = leaf_range(entry);
        let (record, lanes) = self.leaf_record(first, count);
        // SAFETY: as in `leaf_closest`.
        let (_, mask) = unsafe { record.intersect_avx(seg.ray, seg.tmin, seg.tmax) };
        let mask = (mask & lanes) >> (4 * (first & 1));
        // The lanes a one-at-a-time loop would have tested, as `leaf_any`.
        stats.intersections += if mask != 0 {
            mask.trailing_zeros() as u64 + 1
        } else {
            count as u64
        };
        mask != 0
    }

    /// [`Bvh::leaf_closest`] of an 8-wide leaf for one ray of a packet,
    /// whose best so far and its test limit are `held`.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn leaf_closest_lane(
        &self,
        world: &World,
        entry: u32,
        seg: Segment,
        held: (&mut f32, &mut Option<Hit>),
        stats: &mut RayStats,
    ) {
        let (t_limit, best) = held;
        if entry & GENERIC_BIT == 0 {
            let (first, count) = leaf_range(entry);
            stats.intersections += count as u64;
            let (record, lanes) = self.leaf_record(first, count);
            // SAFETY: 8-wide nodes are traced only by the AVX2 and AVX-512
            // copies, on CPUs that have them.
            let (t, mask) = unsafe { record.intersect_avx(seg.ray, seg.tmin, *t_limit) };
            if let Some((lane, t)) = nearest_lane(&t, mask & lanes, |l| self.record_prim(first, l)) {
                let prim = self.record_prim(first, lane);
                if Hit::beats(t, prim, best.map_or(f32::INFINITY, |b| b.t), *best) {
                    *t_limit = Hit::limit_above(t);
                    *best = Some(Hit { t, prim });
                }
            }
            return;
        }
        // Other shapes: rare in a packet's leaves; the one-ray leaf test.
        let mut q = LeafQuery {
            ray: seg.ray,
            ray4: Ray4::new(seg.ray),
            tmin: seg.tmin,
            t_limit: *t_limit,
            best: *best,
        };
        self.leaf_closest::<8>(world, entry, &mut q, stats);
        (*t_limit, *best) = (q.t_limit, q.best);
    }
}

/// The children of `node` a packet of the rays `lanes` steps into: the
/// frustum's entry per lane, the mask of children it meets within `(tmin,
/// far)`, and the rays that go into each. A leaf child is tested ray by
/// ray ([`FrustumTest::rays_meeting`], each ray over `starts[k]` to
/// `ends[k]`), as one box ray by ray costs less than a leaf's triangles for
/// every ray, and left out where no ray meets it; an inner child takes all
/// of `lanes`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn packet_children(
    node: &Node<8>,
    frustum: &FrustumTest<'_>,
    (tmin, far): (f32, f32),
    lanes: u32,
    (starts, ends): (&[f32; PACKET], &[f32; PACKET]),
) -> ([f32; 8], u32, [u32; 8]) {
    let (dist, mut mask) = frustum.test(&node.boxes, tmin, far);
    let mut meeting = [lanes; 8];
    let mut leaves = mask & node_leaf_lanes(node);
    while leaves != 0 {
        let lane = leaves.trailing_zeros() as usize;
        leaves &= leaves - 1;
        meeting[lane] = frustum.rays_meeting(&node.boxes, lane, lanes, starts, ends);
        if meeting[lane] == 0 {
            mask &= !(1 << lane);
        }
    }
    (dist, mask, meeting)
}

/// The lanes of a node whose child is a leaf, as a mask.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn node_leaf_lanes(node: &Node<8>) -> u32 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__m256i, _mm256_castsi256_ps, _mm256_loadu_si256, _mm256_movemask_ps};
        // SAFETY: reads the node's eight child words; AVX is there where
        // a packet walks (`FrustumTest::new`'s promise), and the leaf bit
        // is each word's sign bit.
        unsafe {
            let words = _mm256_loadu_si256(node.child.as_ptr() as *const __m256i);
            _mm256_movemask_ps(_mm256_castsi256_ps(words)) as u32
        }
    }
}

/// A packet ray's cull distance for its best so far, as
/// [`ClosestWalk::widen_cull`] makes it: the origin's slack worked out the
/// first time it is needed.
#[inline(always)]
fn packet_cull(ray: &Ray, best: Option<Hit>, t_limit: f32, slack: &mut f32) -> f32 {
    if slack.is_nan() {
        *slack = origin_slack(ray);
    }
    widen(best.map_or(t_limit, |b| b.t), *slack)
}
