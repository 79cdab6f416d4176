//! The walks' entry points by node width and CPU: the 8-wide walks
//! compiled once for AVX2 and once for AVX-512, the 4-wide ones for the
//! baseline, and the [`Accelerator`] methods that pick one.

#[cfg(target_arch = "x86_64")]
use super::Wide;
use super::layout::Node;
use super::walk::walkable_together;
use super::{Bvh, Nodes};
#[cfg(target_arch = "x86_64")]
use crate::accel::simd::{Avx2, FrustumTest, PacketRays};
use crate::accel::simd::{BoxTest, SlabRay, with_box_test};
use crate::accel::{Accelerator, PACKET, Segment};
use crate::geometry::Ray;
use crate::stats::RayStats;
use crate::world::{Hit, World};

/// The 8-wide traversals' entry points, compiled for a set of CPU
/// features: `$intersect`, `$pair` and `$occluded` behind
/// `#[target_feature(enable = $features)]`. The triangle blocks run the
/// same SSE operations as the baseline in VEX or EVEX encoding: the same
/// arithmetic in the same order (Rust never fuses a multiply and an add on
/// its own), so every copy returns the same bits.
#[cfg(target_arch = "x86_64")]
macro_rules! wide_traversals {
    ($intersect:ident, $pair:ident, $packet:ident, $occluded:ident, $occluded_packet:ident, $features:tt) => {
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
                    self.closest(nodes, world, Segment { ray, tmin, tmax }, t, stats)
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
                    self.closest_pair(nodes, world, segments(rays, tmin, tmax), [t, u], stats)
                })
            }

            /// The closest hits of `segs` ([`Accelerator::intersect_packet`]):
            /// the rays that take the octant test go as one packet per
            /// octant ([`Bvh::closest_packet`]); a ray alone in its octant,
            /// or one that takes the general test, walks alone.
            ///
            /// # Safety
            /// The CPU must support the features this copy is compiled for.
            #[target_feature(enable = $features)]
            unsafe fn $packet(
                &self,
                nodes: &[Node<8>],
                world: &World,
                segs: &[Segment],
                hits: &mut [Option<Hit>],
                stats: &mut [RayStats],
            ) {
                // SAFETY: the caller's promise (which includes AVX2).
                let (rays, octants, mut alone) = unsafe { octant_packets(segs) };
                for (signs, &lanes) in octants.iter().enumerate() {
                    if lanes != 0 {
                        // SAFETY: the caller's promise (which includes AVX2
                        // and FMA); the walk tests only nodes' boxes,
                        // 32-byte aligned.
                        let frustum = unsafe { FrustumTest::new(&rays, signs as u8, lanes) };
                        self.closest_packet(nodes, world, segs, frustum, hits, stats);
                    }
                }
                while alone != 0 {
                    let k = alone.trailing_zeros() as usize;
                    alone &= alone - 1;
                    let s = segs[k];
                    // SAFETY: the caller's promise.
                    hits[k] = unsafe { self.$intersect::<false>(nodes, world, s.ray, s.tmin, s.tmax, &mut stats[k]) };
                }
            }

            /// Whether each of `segs` is blocked
            /// ([`Accelerator::occluded_packet`]): packets by octant as in
            /// the closest-hit form ([`Bvh::any_packet`]).
            ///
            /// # Safety
            /// The CPU must support the features this copy is compiled for.
            #[target_feature(enable = $features)]
            unsafe fn $occluded_packet(
                &self,
                nodes: &[Node<8>],
                world: &World,
                segs: &[Segment],
                blocked: &mut [bool],
                stats: &mut [RayStats],
            ) {
                // SAFETY: the caller's promise (which includes AVX2).
                let (rays, octants, mut alone) = unsafe { octant_packets(segs) };
                for (signs, &lanes) in octants.iter().enumerate() {
                    if lanes != 0 {
                        // SAFETY: as in the closest-hit form.
                        let frustum = unsafe { FrustumTest::new(&rays, signs as u8, lanes) };
                        self.any_packet(nodes, world, segs, frustum, blocked, stats);
                    }
                }
                while alone != 0 {
                    let k = alone.trailing_zeros() as usize;
                    alone &= alone - 1;
                    let s = segs[k];
                    // SAFETY: the caller's promise.
                    blocked[k] = unsafe { self.$occluded(nodes, world, s.ray, s.tmin, s.tmax, &mut stats[k]) };
                }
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
                    self.any(nodes, world, Segment { ray, tmin, tmax }, t, stats)
                })
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
// With BMI1, BMI2 and LZCNT too, LLVM takes a child out of the hit mask
// with `blsr` and shifts with `shlx`, which shortens every node step.
// Every CPU with AVX2 has these sets.
wide_traversals!(
    intersect_avx2,
    intersect_pair_avx2,
    intersect_packet_avx2,
    occluded_avx2,
    occluded_packet_avx2,
    "avx2,fma,bmi1,bmi2,lzcnt,popcnt"
);
// The same code with AVX-512's 32 vector registers (the 256-bit operations
// in EVEX encoding): the ray's twelve box-test constants stay in registers
// instead of being reloaded from the stack, and the compare goes straight
// to a mask register. The same arithmetic, so the same hits.
#[cfg(target_arch = "x86_64")]
wide_traversals!(
    intersect_avx512,
    intersect_pair_avx512,
    intersect_packet_avx512,
    occluded_avx512,
    occluded_packet_avx512,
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
        with_box_test!(SlabRay::of(ray), tmin, |t| self.closest(
            nodes,
            world,
            Segment { ray, tmin, tmax },
            t,
            stats
        ))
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
        with_box_test!(SlabRay::of(ray), tmin, |t| self.any(
            nodes,
            world,
            Segment { ray, tmin, tmax },
            t,
            stats
        ))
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
                    self.closest_pair(nodes, world, segments(rays, tmin, tmax), [t, u], stats)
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

    fn intersect_packet(&self, world: &World, segs: &[Segment], hits: &mut [Option<Hit>], stats: &mut [RayStats]) {
        assert!(segs.len() <= PACKET, "a packet of {} rays", segs.len());
        match &self.nodes {
            // SAFETY: as in `intersect`.
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx2) if !segs.is_empty() => unsafe {
                self.intersect_packet_avx2(nodes, world, segs, hits, stats)
            },
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx512) if !segs.is_empty() => unsafe {
                self.intersect_packet_avx512(nodes, world, segs, hits, stats)
            },
            _ => {
                for (k, s) in segs.iter().enumerate() {
                    hits[k] = self.intersect_eye(world, s.ray, s.tmin, s.tmax, &mut stats[k]);
                }
            }
        }
    }

    fn occluded_packet(&self, world: &World, segs: &[Segment], blocked: &mut [bool], stats: &mut [RayStats]) {
        assert!(segs.len() <= PACKET, "a packet of {} rays", segs.len());
        match &self.nodes {
            // SAFETY: as in `intersect`.
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx2) if !segs.is_empty() => unsafe {
                self.occluded_packet_avx2(nodes, world, segs, blocked, stats)
            },
            #[cfg(target_arch = "x86_64")]
            Nodes::Eight(nodes, Wide::Avx512) if !segs.is_empty() => unsafe {
                self.occluded_packet_avx512(nodes, world, segs, blocked, stats)
            },
            _ => {
                for (k, s) in segs.iter().enumerate() {
                    blocked[k] = self.occluded(world, s.ray, s.tmin, s.tmax, &mut stats[k]);
                }
            }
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

/// `segs` (at least one) prepared for packet walks, and split into packets:
/// the rays of each octant, where two or more take the octant test there
/// (an interval starting no earlier than the origin, no zero direction
/// component: [`SlabRay::takes_octant_test`]); the rays left over, as a
/// mask, walk alone.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn octant_packets(segs: &[Segment]) -> (PacketRays, [u32; 8], u32) {
    let n = segs.len();
    let mut rays = [(segs[0].ray.origin, segs[0].ray.direction); PACKET];
    let mut starts_at_origin = 0u32;
    for (k, s) in segs.iter().enumerate() {
        rays[k] = (s.ray.origin, s.ray.direction);
        if s.tmin > -f32::MIN_POSITIVE {
            starts_at_origin |= 1 << k;
        }
    }
    // SAFETY: the caller's promise.
    let prepared = unsafe { PacketRays::new(&rays[..n]) };
    let mut alone = (1u32 << n) - 1;
    let mut octants = [0u32; 8];
    for (signs, octant) in octants.iter_mut().enumerate() {
        let lanes = prepared.in_octant(signs as u8, starts_at_origin);
        if lanes.count_ones() >= 2 {
            alone &= !lanes;
            *octant = lanes;
        }
    }
    (prepared, octants, alone)
}

/// Two rays' segments.
#[inline(always)]
fn segments<'r>(rays: [&'r Ray; 2], tmin: [f32; 2], tmax: [f32; 2]) -> [Segment<'r>; 2] {
    [0, 1].map(|k| Segment {
        ray: rays[k],
        tmin: tmin[k],
        tmax: tmax[k],
    })
}
