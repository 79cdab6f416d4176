use super::layout::{GENERIC_BIT, LEAF_BIT, NO_HINT, blocks, leaf_range};
use super::*;
use crate::accel::Accelerator;
use crate::geometry::{Ray, Triangle};
use crate::stats::RayStats;
use glam::Vec3;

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
    for plain in Bvh::kernels().into_iter().map(|k| Bvh::build_for(&world, k)) {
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
    let (nodes, prims, tri4) = build::build_nodes::<8>(&world);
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
    for &kernel in &names {
        let bvh = Bvh::build_for(&world, kernel);
        assert_eq!(bvh.kernel(), kernel);
        assert_eq!(hits_of(&bvh), reference, "{kernel}");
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
        let (nodes, prims, tri4) = build::build_nodes::<W>(world);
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
        let (nodes, _, tri4) = build::build_nodes::<W>(world);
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

/// The depth counts node levels: one node for a handful of primitives,
/// and for many at least the levels a full tree of that width needs.
#[test]
fn depth_counts_the_levels_of_nodes() {
    let mut world = World::default();
    assert_eq!(Bvh::build(&world).depth(), 0);
    let mut next = crate::accel::test_numbers(5);
    for _ in 0..4 {
        let p = Vec3::new(next(), next(), next());
        world.triangles.push(Triangle::new(p, p + Vec3::X, p + Vec3::Y, false));
        world.triangle_materials.push(0);
    }
    assert_eq!(Bvh::build(&world).depth(), 1);
    for _ in 0..20_000 {
        let p = Vec3::new(next(), next(), next()) * 10.0;
        world
            .triangles
            .push(Triangle::new(p, p + Vec3::X * 0.05, p + Vec3::Y * 0.05, false));
        world.triangle_materials.push(0);
    }
    for kernel in Bvh::kernels() {
        let bvh = Bvh::build_for(&world, kernel);
        let width = if matches!(bvh.nodes, Nodes::Four(_)) { 4.0 } else { 8.0 };
        // 20,004 primitives in leaves of at most 8: 2,500 leaves or more.
        let least = (2500f64).log(width).ceil() as usize;
        assert!((least..=40).contains(&bvh.depth()), "{kernel}: depth {}", bvh.depth());
    }
}
