//! Correctness is the contract: the grid and the BVH return exactly what
//! brute force returns, on random scenes and rays (property tests) and on
//! every course command line (whole images, with several grid resolutions
//! and the BVH).

mod common;

use common::*;
use glam::{Affine3A, Vec3};
use gridtrace::accel::grid::{NestPolicy, auto_resolution};
use gridtrace::accel::{self, AccelKind, Accelerator, BuildOptions, Bvh, Grid, Linear, Segment, Structure};
use gridtrace::cli::RenderJob;
use gridtrace::cli::args::{GridSpec, parse_render_args};
use gridtrace::geometry::{Ellipsoid, Plane, Ray, Sphere, Triangle};
use gridtrace::render::{Progress, ProgressMode, Tracer, render};
use gridtrace::stats::RayStats;
use gridtrace::world::World;
use proptest::prelude::*;
use std::collections::BTreeSet;

// ---------------------------------------------------------------- random scenes

/// Coordinates snap to a coarse lattice half the time, so that vertices,
/// centres and ray origins land exactly on cell faces of the small grids
/// the tests use.
fn coord() -> impl Strategy<Value = f32> {
    prop_oneof![(-8i32..=8).prop_map(|k| k as f32 * 0.5), -4.0f32..4.0]
}

fn point() -> impl Strategy<Value = Vec3> {
    (coord(), coord(), coord()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

#[derive(Clone, Debug)]
enum Prim {
    Sphere(Vec3, f32),
    Triangle(Vec3, Vec3, Vec3),
    Ellipsoid(Vec3, f32, Vec3, f32),
    Plane(Vec3, f32),
}

fn prim(flat: bool) -> impl Strategy<Value = Prim> {
    let flatten = move |p: Vec3| if flat { Vec3::new(p.x, p.y, 0.5) } else { p };
    prop_oneof![
        3 => (point(), 0.05f32..2.0).prop_map(move |(c, r)| Prim::Sphere(flatten(c), r)),
        6 => (point(), point(), point()).prop_map(move |(a, b, c)| Prim::Triangle(flatten(a), flatten(b), flatten(c))),
        2 => (point(), 0.1f32..1.5, (0.2f32..3.0, 0.2f32..3.0, 0.2f32..3.0), -3.0f32..3.0)
            .prop_map(|(c, r, (sx, sy, sz), angle)| Prim::Ellipsoid(c, r, Vec3::new(sx, sy, sz), angle)),
        1 => ((-1i32..=1, -1i32..=1, -1i32..=1), coord()).prop_map(|((x, y, z), o)| {
            let n = Vec3::new(x as f32, y as f32, z as f32);
            Prim::Plane(if n == Vec3::ZERO { Vec3::Y } else { n }, o)
        }),
    ]
}

/// Scenes full of exact ties: every primitive of `prims` twice (a mesh
/// loaded twice), coplanar triangles overlapping on an axis-aligned and on
/// a tilted plane, and equal spheres at one centre, in an order that puts
/// copies far apart in the flattened scene.
fn tied(prims: Vec<Prim>, shift: f32) -> Vec<Prim> {
    let mut all = prims.clone();
    // Overlapping coplanar triangles: a floor tile and a decal on it.
    let (a, b, c) = (
        Vec3::new(-3.0, -1.0, -3.0),
        Vec3::new(3.0, -1.0, -3.0),
        Vec3::new(-3.0, -1.0, 3.0),
    );
    all.push(Prim::Triangle(a, b, c));
    all.push(Prim::Sphere(Vec3::new(shift, 0.5, 0.0), 0.75));
    all.push(Prim::Triangle(a + Vec3::X * shift, b, c + Vec3::Z * shift));
    // The same on a tilted plane: the second triangle's vertices are
    // affine combinations of the first's, exactly on its plane.
    let (p, q, r) = (
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(2.0, 1.0, 1.0),
        Vec3::new(-1.0, 2.0, 3.0),
    );
    all.push(Prim::Triangle(p, q, r));
    all.extend(prims);
    all.push(Prim::Triangle(p, (p + q) * 0.5, (p + r) * 0.5));
    all.push(Prim::Sphere(Vec3::new(shift, 0.5, 0.0), 0.75));
    all
}

/// Bounded primitives lying in the plane z = 0.5 (planes and spheres would
/// give the box thickness).
fn flat_prim() -> impl Strategy<Value = Prim> {
    prim(true).prop_map(|p| match p {
        Prim::Triangle(..) => p,
        Prim::Sphere(c, _) | Prim::Ellipsoid(c, ..) => {
            let c = Vec3::new(c.x, c.y, 0.5);
            Prim::Triangle(c, c + Vec3::X, c + Vec3::Y)
        }
        Prim::Plane(n, o) => Prim::Triangle(Vec3::new(o, 0.0, 0.5), Vec3::new(n.x, n.y, 0.5), Vec3::new(0.0, o, 0.5)),
    })
}

fn build_world(prims: &[Prim]) -> World {
    let mut w = World::default();
    for p in prims {
        match *p {
            Prim::Sphere(c, r) => {
                w.spheres.push(Sphere { center: c, radius: r });
                w.sphere_materials.push(0);
            }
            Prim::Triangle(a, b, c) => {
                w.triangles.push(Triangle::new(a, b, c, false));
                w.triangle_materials.push(0);
            }
            Prim::Ellipsoid(c, r, scale, angle) => {
                let m = Affine3A::from_translation(c) * Affine3A::from_rotation_y(angle) * Affine3A::from_scale(scale);
                w.ellipsoids.push(Ellipsoid::new(
                    Sphere {
                        center: Vec3::ZERO,
                        radius: r,
                    },
                    m,
                ));
                w.ellipsoid_materials.push(0);
            }
            Prim::Plane(n, o) => {
                w.planes.push(Plane::new(n, o).unwrap());
                w.plane_materials.push(0);
            }
        }
    }
    w
}

fn direction() -> impl Strategy<Value = Vec3> {
    prop_oneof![
        // Axis-parallel, both signs.
        (0usize..3, prop::bool::ANY).prop_map(|(a, neg)| {
            let mut d = Vec3::ZERO;
            d[a] = if neg { -1.0 } else { 1.0 };
            d
        }),
        // Lattice diagonals hit edges and corners exactly.
        (-1i32..=1, -1i32..=1, -1i32..=1)
            .prop_filter("non-zero", |v| *v != (0, 0, 0))
            .prop_map(|(x, y, z)| Vec3::new(x as f32, y as f32, z as f32)),
        (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
            .prop_filter("non-zero", |(x, y, z)| x * x + y * y + z * z > 1e-4)
            .prop_map(|(x, y, z)| Vec3::new(x, y, z).normalize()),
    ]
}

fn ray() -> impl Strategy<Value = (Ray, f32)> {
    let origin = (point(), prop::bool::weighted(0.3)).prop_map(|(p, far)| if far { p * 3.0 } else { p });
    // `next_down(0.0)`, a subnormal, is where the bench's rays start.
    let tmin = prop_oneof![
        Just(0.0f32),
        Just(f32::NEG_INFINITY),
        Just(1e-3f32),
        Just(0.0f32.next_down())
    ];
    (origin, direction(), tmin).prop_map(|(o, d, tmin)| (Ray::new(o, d), tmin))
}

fn resolution() -> impl Strategy<Value = [u32; 3]> {
    prop_oneof![
        Just([1, 1, 1]),
        Just([4, 4, 4]),
        Just([17, 3, 29]),
        (1u32..12, 1u32..12, 1u32..12).prop_map(|(a, b, c)| [a, b, c])
    ]
}

fn soak_cases(default: u32) -> u32 {
    std::env::var("GRIDTRACE_PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Child grids for any cell with more than two primitives, two levels
/// deep: small random scenes get nested cells too.
const EAGER_NESTING: NestPolicy = NestPolicy {
    max_depth: 2,
    threshold: 2,
    cells_per_prim: 2.0,
    large_prims: 3,
};

/// The twelve triangles of a closed box room `[-s, s]^3`, to put random
/// scenes in (the stadium's case: walls that span the scene).
fn room(s: f32) -> Vec<Prim> {
    let c = |i: usize| {
        Vec3::new(
            if i & 4 != 0 { s } else { -s },
            if i & 2 != 0 { s } else { -s },
            if i & 1 != 0 { s } else { -s },
        )
    };
    let faces = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    faces
        .iter()
        .flat_map(|f| {
            [
                Prim::Triangle(c(f[0]), c(f[1]), c(f[2])),
                Prim::Triangle(c(f[0]), c(f[2]), c(f[3])),
            ]
        })
        .collect()
}

/// Every structure the tests hold to brute force, as `accel::build` makes
/// them: the uniform grid at `cells` and at its auto size, mailboxed or
/// not, the nested grid (eager at `cells` when `eager`, else at 4x4x4, and
/// the default at the auto size), and the BVH; the grids and the BVH in
/// every copy of their walks this CPU runs.
fn variants(cells: [u32; 3], eager: bool) -> Vec<(AccelKind, BuildOptions)> {
    let at = |grid: GridSpec| BuildOptions {
        grid,
        ..BuildOptions::default()
    };
    let eager_at = BuildOptions {
        nesting: Some(EAGER_NESTING),
        ..at(GridSpec::Cells(if eager { cells } else { [4, 4, 4] }))
    };
    let mut v = Vec::new();
    for kernel in Grid::kernels() {
        let k = Some(kernel);
        v.push((
            AccelKind::Grid,
            BuildOptions {
                kernel: k,
                ..at(GridSpec::Cells(cells))
            },
        ));
        v.push((
            AccelKind::Grid,
            BuildOptions {
                kernel: k,
                ..at(GridSpec::Auto)
            },
        ));
        v.push((
            AccelKind::Nested,
            BuildOptions {
                kernel: k,
                ..eager_at.clone()
            },
        ));
        v.push((
            AccelKind::Nested,
            BuildOptions {
                kernel: k,
                ..at(GridSpec::Auto)
            },
        ));
    }
    for spec in [GridSpec::Cells(cells), GridSpec::Auto] {
        v.push((
            AccelKind::Grid,
            BuildOptions {
                mailbox: true,
                ..at(spec)
            },
        ));
    }
    v.push((
        AccelKind::Nested,
        BuildOptions {
            mailbox: true,
            ..eager_at
        },
    ));
    v.push((AccelKind::Octree, BuildOptions::default()));
    for kernel in Bvh::kernels() {
        v.push((
            AccelKind::Bvh,
            BuildOptions {
                kernel: Some(kernel),
                ..BuildOptions::default()
            },
        ));
    }
    v
}

/// A variant's name in a failure message.
fn variant_name((kind, o): &(AccelKind, BuildOptions)) -> String {
    format!(
        "{} {:?}{}{} kernel {}",
        kind.name(),
        o.grid,
        if o.nesting.is_some() { " eager" } else { "" },
        if o.mailbox { " mailboxed" } else { "" },
        o.kernel.map_or("default", |k| k.name())
    )
}

fn check_scene(prims: &[Prim], cells: [u32; 3], rays: &[(Ray, f32)]) -> Result<(), TestCaseError> {
    let world = build_world(prims);
    let variants = variants(cells, true);
    let grids: Vec<Structure> = variants
        .iter()
        .map(|(kind, options)| accel::build(&world, *kind, options).unwrap())
        .collect();
    let grids: Vec<&dyn Accelerator> = grids.iter().map(|g| g.accel()).collect();
    for grid in &grids {
        check_pairs(*grid, &world, rays)?;
        check_packets(*grid, &world, rays)?;
    }
    for (ray, tmin) in rays {
        let mut s = RayStats::default();
        let expect = Linear.intersect(&world, ray, *tmin, f32::INFINITY, &mut s);
        let blocked = Linear.occluded(&world, ray, *tmin, 5.0, &mut s);
        for grid in &grids {
            let got = grid.intersect(&world, ray, *tmin, f32::INFINITY, &mut s);
            let eye = grid.intersect_eye(&world, ray, *tmin, f32::INFINITY, &mut s);
            // The closest-hit rule: the same t to the bit and the same
            // primitive, ties included, from every query form.
            let key = |h: Option<gridtrace::world::Hit>| h.map(|h| (h.t.to_bits(), h.prim));
            prop_assert_eq!(key(eye), key(got), "eye ray differs for {:?}", ray);
            prop_assert_eq!(
                key(got),
                key(expect),
                "closest hit differs for {:?} (cells {:?})",
                ray,
                cells
            );
            prop_assert_eq!(
                grid.occluded(&world, ray, *tmin, 5.0, &mut s),
                blocked,
                "any-hit differs for {:?}",
                ray
            );
        }
        // Every copy of a grid's walks (AVX-512: blocks two at a time)
        // counts the tests and cells the baseline copy (one block at a
        // time) counts.
        for (i, (kind, options)) in variants.iter().enumerate() {
            if !matches!(kind, AccelKind::Grid | AccelKind::Nested) {
                continue;
            }
            let same = |o: &BuildOptions| {
                BuildOptions {
                    kernel: None,
                    ..o.clone()
                } == BuildOptions {
                    kernel: None,
                    ..options.clone()
                }
            };
            for (j, _) in variants
                .iter()
                .enumerate()
                .skip(i + 1)
                .filter(|(_, (k, o))| k == kind && same(o))
            {
                let mut counted = [RayStats::default(); 2];
                for (k, copy) in [i, j].into_iter().enumerate() {
                    grids[copy].intersect(&world, ray, *tmin, f32::INFINITY, &mut counted[k]);
                    grids[copy].occluded(&world, ray, *tmin, 5.0, &mut counted[k]);
                }
                prop_assert_eq!(counted[0], counted[1], "statistics differ between copies for {:?}", ray);
            }
        }
    }
    Ok(())
}

/// `intersect_pair` returns, ray for ray, what `intersect_eye` returns (the
/// same primitive and the same bits of t) and counts the same tests: for
/// neighbours in the list, and for rays sharing an origin (eye rays, which
/// the BVH walks side by side when they share an octant too).
fn check_pairs(accel: &dyn Accelerator, world: &World, rays: &[(Ray, f32)]) -> Result<(), TestCaseError> {
    for w in rays.windows(2) {
        let ((a, ta), (b, tb)) = (w[0], w[1]);
        let near = a.direction() + 0.05 * b.direction();
        let near = if near.length_squared() > 1e-6 {
            near
        } else {
            a.direction()
        };
        let pairs = [
            (a, b, ta, tb),
            (a, Ray::new(a.origin(), b.direction()), ta, ta),
            (a, Ray::new(a.origin(), near), ta, ta),
        ];
        for (a, b, ta, tb) in pairs {
            let tmax = [f32::INFINITY, 4.0];
            let (mut one, mut two) = (RayStats::default(), RayStats::default());
            let singles = [
                accel.intersect_eye(world, &a, ta, tmax[0], &mut one),
                accel.intersect_eye(world, &b, tb, tmax[1], &mut one),
            ];
            let paired = accel.intersect_pair(world, [&a, &b], [ta, tb], tmax, &mut two);
            for (s, p) in singles.iter().zip(&paired) {
                prop_assert_eq!(s.map(|h| (h.prim, h.t.to_bits())), p.map(|h| (h.prim, h.t.to_bits())));
            }
            prop_assert_eq!(
                one.intersections,
                two.intersections,
                "tests counted for {:?} {:?}",
                a,
                b
            );
        }
    }
    Ok(())
}

/// `intersect_packet` returns, ray for ray, what `intersect_eye` returns,
/// and `occluded_packet` what `occluded` returns: packets of 2 to 16 rays
/// from the first ray's origin, some in a narrow cone around one ray's
/// direction (which the BVH walks as one packet), some along every ray's
/// direction (mixed octants, split into packets by octant), and rays from
/// every ray's own origin in one direction (shadow rays toward a distant
/// light), with open and bounded intervals side by side.
fn check_packets(accel: &dyn Accelerator, world: &World, rays: &[(Ray, f32)]) -> Result<(), TestCaseError> {
    let Some(&(first, t0)) = rays.first() else {
        return Ok(());
    };
    let o = first.origin();
    let spread: Vec<Ray> = rays.iter().map(|(r, _)| Ray::new(o, r.direction())).collect();
    for (c, (centre, _)) in rays.iter().enumerate().take(4) {
        let d = centre.direction();
        let coherent: Vec<Ray> = (0..16)
            .map(|k| {
                let (u, v) = ((k % 4) as f32 - 1.5, (k / 4) as f32 - 1.5);
                Ray::new(o, d + 0.01 * d.length() * Vec3::new(u, v, 0.5 * u - v))
            })
            .collect();
        let parallel: Vec<Ray> = rays.iter().take(16).map(|(r, _)| Ray::new(r.origin(), d)).collect();
        for group in [&coherent[..], &spread[..spread.len().min(16)], &parallel[..]] {
            for n in [2, 5, 8, 16].into_iter().filter(|&n| n <= group.len()) {
                let tmax = |k: usize| if (k + c) % 3 == 2 { 4.0 } else { f32::INFINITY };
                let segs: Vec<Segment> = group[..n]
                    .iter()
                    .enumerate()
                    .map(|(k, ray)| Segment {
                        ray,
                        tmin: t0,
                        tmax: tmax(k),
                    })
                    .collect();
                let mut hits = vec![None; n];
                let mut blocked = vec![false; n];
                let mut counted = vec![RayStats::default(); n];
                accel.intersect_packet(world, &segs, &mut hits, &mut counted);
                accel.occluded_packet(world, &segs, &mut blocked, &mut counted);
                for (k, s) in segs.iter().enumerate() {
                    let mut one = RayStats::default();
                    prop_assert_eq!(
                        blocked[k],
                        accel.occluded(world, s.ray, s.tmin, s.tmax, &mut one),
                        "lane {} of {} blocked differs for {:?}",
                        k,
                        n,
                        s.ray
                    );
                    let alone = accel.intersect_eye(world, s.ray, s.tmin, s.tmax, &mut one);
                    prop_assert_eq!(
                        hits[k].map(|h| (h.prim, h.t.to_bits())),
                        alone.map(|h| (h.prim, h.t.to_bits())),
                        "lane {} of {} differs for {:?}",
                        k,
                        n,
                        s.ray
                    );
                }
            }
        }
    }
    Ok(())
}

/// A case a random seed found: an eye ray leaving the scene box's face
/// x = 4 almost along it, over an interval starting at 1e-3. The BVH's
/// fused box test (widened exit 1e-3) met the root box and tested its
/// leaf; the paired walk's two-step one (exit 0) did not. Walked alone, an
/// eye ray must meet the boxes it meets beside another.
#[test]
fn eye_ray_along_a_box_face_counts_alike_alone_and_paired() {
    let dot = Prim::Sphere(Vec3::ZERO, 0.05);
    let prims = [
        dot.clone(),
        dot.clone(),
        Prim::Triangle(Vec3::new(4.0, 0.0, 3.5), Vec3::ZERO, Vec3::new(0.0, 2.5, 0.0)),
        dot.clone(),
        dot,
    ];
    let origin = Vec3::new(4.0, 0.0, 0.0);
    let rays = [
        (Ray::new(origin, Vec3::new(0.0019347586, 0.99080074, 0.13531478)), 1e-3),
        (Ray::new(origin, Vec3::Y), 1e-3),
    ];
    check_scene(&prims, [1, 1, 1], &rays).unwrap();
}

proptest! {
    // GRIDTRACE_PROPTEST_CASES raises the count for a long soak; the
    // allowance for rejected inputs (filtered directions) grows with it.
    #![proptest_config(ProptestConfig {
        cases: soak_cases(400),
        max_local_rejects: 65_536.max(soak_cases(400) * 4),
        max_global_rejects: 1024.max(soak_cases(400) / 4),
        ..ProptestConfig::default()
    })]

    #[test]
    fn grid_closest_and_any_hit_match_brute_force(
        prims in prop::collection::vec(prim(false), 1..24),
        cells in resolution(),
        rays in prop::collection::vec(ray(), 40),
    ) {
        check_scene(&prims, cells, &rays)?;
    }

    /// Random scenes inside a room ten times their size, whose walls the
    /// nested grids keep out of their cells (the stadium's case).
    #[test]
    fn scenes_in_a_room_match_brute_force(
        prims in prop::collection::vec(prim(false), 0..24),
        cells in resolution(),
        rays in prop::collection::vec(ray(), 40),
    ) {
        let mut all = room(40.0);
        all.extend(prims);
        let nested = accel::build(&build_world(&all), AccelKind::Nested, &BuildOptions::default()).unwrap();
        prop_assert_eq!(nested.grid().unwrap().large_count(), 12, "the walls are kept out of the cells");
        check_scene(&all, cells, &rays)?;
    }

    /// Scenes of exact ties (duplicated primitives, coplanar overlapping
    /// triangles, equal spheres at one centre): every structure names the
    /// primitive brute force names, the first in the scene's order.
    #[test]
    fn ties_resolve_as_brute_force_does(
        prims in prop::collection::vec(prim(false), 0..12),
        shift in prop_oneof![Just(0.0f32), Just(0.5f32), -1.0f32..1.0],
        cells in resolution(),
        rays in prop::collection::vec(ray(), 40),
    ) {
        check_scene(&tied(prims, shift), cells, &rays)?;
    }

    /// Scenes whose box has zero thickness along z.
    #[test]
    fn flat_scenes_match_brute_force(
        prims in prop::collection::vec(flat_prim(), 1..16),
        cells in resolution(),
        rays in prop::collection::vec(ray(), 40),
    ) {
        check_scene(&prims, cells, &rays)?;
    }
}

// ---------------------------------------------------------------- course scenes

/// Renders one command line with brute force and with each grid, and
/// demands byte-identical colour images and identical ray counts.
fn identity_for_line(words: &[String], assignment: u32) -> (usize, usize) {
    let mut args = parse_render_args(words).unwrap();
    let input = args.input.clone().unwrap();
    args.input = Some(scenes_dir().join(format!("assignment{assignment}")).join(input));
    let course_grid = args.grid;
    args.grid = None;
    let job = RenderJob::from_args(args).unwrap();
    let scene = job.load_scene().unwrap();
    let (w, h) = job.args.size;
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let render_with = |accel: &dyn Accelerator| {
        let tracer = Tracer::new(&scene, accel, job.shading());
        let (frame, stats) = render(&scene, &tracer, w, h, &progress);
        (gridtrace::image::to_rgb8(&frame.colors()), stats)
    };
    let (reference, ref_stats) = render_with(&Linear);
    let mut resolutions: BTreeSet<[u32; 3]> = [[10, 10, 10], [1, 1, 1], [17, 3, 29]].into_iter().collect();
    resolutions.insert(auto_resolution(&scene.world));
    if let Some(GridSpec::Cells(c)) = course_grid {
        resolutions.insert(c);
    }
    let mut builds = Vec::new();
    for cells in &resolutions {
        let options = BuildOptions {
            grid: GridSpec::Cells(*cells),
            ..BuildOptions::default()
        };
        builds.push((AccelKind::Grid, options));
    }
    builds.extend(variants([4, 4, 4], false));
    let mut differing = 0;
    for variant in &builds {
        let name = variant_name(variant);
        let built = accel::build(&scene.world, variant.0, &variant.1).unwrap();
        let (img, stats) = render_with(built.accel());
        let diff = img.chunks(3).zip(reference.chunks(3)).filter(|(a, b)| a != b).count();
        differing += diff;
        assert_eq!(
            diff,
            0,
            "{}: {name} differs from brute force in {diff} pixels",
            words.join(" ")
        );
        assert_eq!(
            stats.non_shadow_rays,
            ref_stats.non_shadow_rays,
            "{}: {name}",
            words.join(" ")
        );
        assert_eq!(stats.shadow_rays, ref_stats.shadow_rays, "{}: {name}", words.join(" "));
    }
    (builds.len(), differing)
}

fn identity_for_assignment(n: u32) -> usize {
    let mut seen = BTreeSet::new();
    let mut compared = 0;
    for words in course_commands(n) {
        if words.iter().any(|w| w.starts_with("-visualize_grid")) {
            continue;
        }
        // Lines that differ only in output names or preview flags render the same picture.
        let key: Vec<String> = words
            .iter()
            .filter(|w| !w.ends_with(".tga") && !["-gui", "-gouraud", "-stats"].contains(&w.as_str()))
            .filter(|w| *w != "-grid")
            .cloned()
            .collect();
        if !seen.insert(key) {
            continue;
        }
        let (grids, _) = identity_for_line(&words, n);
        compared += grids;
    }
    compared
}

#[test]
fn course_scenes_identical_with_grids_a1_to_a4() {
    let n: usize = (1..=4).map(identity_for_assignment).sum();
    assert!(n > 100, "compared only {n} renders");
}

#[test]
fn course_scenes_identical_with_grids_a5_a6() {
    let n: usize = (5..=6).map(identity_for_assignment).sum();
    assert!(n > 40, "compared only {n} renders");
}

/// The command line reaches every structure: `-accel nested`, `-mailbox`,
/// `-accel bvh` and `-grid auto` render the picture brute force renders, and
/// the statistics name the grid they used.
#[test]
fn command_line_structures_render_the_brute_force_picture() {
    let dir = scratch_dir("cli-structures");
    let input = scenes_dir().join("assignment6/scene6_06_bunny_mesh_5k.txt");
    let input = input.to_str().unwrap();
    let render = |name: &str, extra: &[&str]| {
        let out = format!("{name}.tga");
        let mut args = vec!["-input", input, "-size", "48", "48", "-output", &out];
        args.extend_from_slice(extra);
        let o = gridtrace(&args, &dir);
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        (
            read_tga(&dir.join(&out)).2,
            String::from_utf8_lossy(&o.stdout).into_owned(),
        )
    };
    let (reference, _) = render("brute", &[]);
    for (name, extra, grid_line) in [
        ("nested", &["-accel", "nested"][..], true),
        ("nested-sized", &["-accel", "nested", "-grid", "3", "3", "3"][..], true),
        ("mailbox", &["-grid", "auto", "-mailbox"][..], true),
        ("packed", &["-grid", "7", "5", "9"][..], true),
        ("octree", &["-accel", "octree"][..], false),
        ("bvh", &["-accel", "bvh"][..], false),
    ] {
        let (img, stats) = render(name, extra);
        assert!(img == reference, "{extra:?} differs from brute force");
        let cells = stats.lines().find(|l| l.contains("num grid cells")).unwrap_or_default();
        assert_eq!(!cells.contains("0 (0x0x0)"), grid_line, "{extra:?}: {cells}");
    }
}

/// The course's 1k bunny loaded twice with two materials, so every hit on
/// it is an exact tie: every structure shows the first mesh's material, as
/// brute force does, in every pixel, with the same ray counts.
#[test]
fn duplicated_meshes_render_as_brute_force_with_every_structure() {
    let obj = std::fs::read_to_string(scenes_dir().join("assignment6/bunny_1k.obj")).unwrap();
    let text = "
        PerspectiveCamera { center -0.084519 0.313242 0.855356 direction 0.049361 -0.139598 -0.988977
                            up 0 1 0 angle 26 }
        Lights { numLights 2 DirectionalLight { direction 0.4 -0.8 -0.3 color 0.3 0.3 0.3 }
                 DirectionalLight { direction -0.3 -1 -0.5 color 0.5 0.5 0.5 } }
        Background { color 0.2 0 0.6 ambientLight 0.2 0.2 0.2 }
        Materials { numMaterials 3
            PhongMaterial { diffuseColor 0.79 0.66 0.44 specularColor 0.4 0.4 0.4 exponent 10 }
            PhongMaterial { diffuseColor 0.15 0.9 0.3 }
            PhongMaterial { diffuseColor 0.9 0.1 0.1 } }
        Group { numObjects 3
            MaterialIndex 0 TriangleMesh { obj_file bunny_1k.obj }
            MaterialIndex 1 Plane { normal 0 1 0 offset 0.06 }
            MaterialIndex 2 TriangleMesh { obj_file bunny_1k.obj } }";
    let desc =
        gridtrace::scene::parse_scene_with_meshes(text, "twice.txt".as_ref(), &[("bunny_1k.obj", &obj)]).unwrap();
    let scene = gridtrace::render::Scene::from_desc(desc).unwrap();
    let (w, h) = (128, 128);
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let render_with = |accel: &dyn Accelerator| {
        let tracer = Tracer::new(&scene, accel, gridtrace::render::ShadingOptions::default());
        let (frame, stats) = render(&scene, &tracer, w, h, &progress);
        (gridtrace::image::to_rgb8(&frame.colors()), stats)
    };
    let (reference, ref_stats) = render_with(&Linear);
    // The second mesh's red shows nowhere: brute force keeps the first.
    assert!(
        !reference.chunks(3).any(|p| p[0] > 150 && p[1] < 60),
        "a red pixel in the reference"
    );
    let mut builds = variants([4, 4, 4], false);
    for cells in [[1, 1, 1], [10, 10, 10], [17, 3, 29]] {
        let options = BuildOptions {
            grid: GridSpec::Cells(cells),
            ..BuildOptions::default()
        };
        builds.push((AccelKind::Grid, options));
    }
    for variant in &builds {
        let built = accel::build(&scene.world, variant.0, &variant.1).unwrap();
        let (img, stats) = render_with(built.accel());
        let diff = img.chunks(3).zip(reference.chunks(3)).filter(|(a, b)| a != b).count();
        assert_eq!(
            diff,
            0,
            "{} differs from brute force in {diff} pixels",
            variant_name(variant)
        );
        assert_eq!(stats.shadow_rays, ref_stats.shadow_rays, "{}", variant_name(variant));
    }
}

/// Every distribution effect at once (a thin lens, an area light sampled
/// four times per shading point, glossy reflection and refraction, 16
/// jittered samples and a Gaussian filter that crosses pixels): every
/// structure renders brute force's picture, byte for byte, and casts the
/// same number of rays.
#[test]
fn every_effect_renders_as_brute_force_with_every_structure() {
    let obj = std::fs::read_to_string(scenes_dir().join("assignment6/bunny_1k.obj")).unwrap();
    let text = "
        PerspectiveCamera { center -0.08 0.3 0.86 direction 0.05 -0.14 -0.99 up 0 1 0 angle 30
                            lensRadius 0.01 focusDistance 0.8 }
        Lights { numLights 2
            QuadLight { corner -0.3 0.8 0.2 edge1 0.4 0 0 edge2 0 0 -0.3 color 0.9 0.9 0.8 }
            DirectionalLight { direction -0.3 -1 -0.5 color 0.2 0.2 0.2 } }
        Background { color 0.2 0.1 0.4 ambientLight 0.1 0.1 0.1 }
        Materials { numMaterials 3
            PhongMaterial { diffuseColor 0.79 0.66 0.44 specularColor 0.4 0.4 0.4 exponent 10
                            reflectiveColor 0.3 0.3 0.3 blur 8 }
            PhongMaterial { diffuseColor 0.3 0.5 0.3 reflectiveColor 0.4 0.4 0.4 blur 20 }
            PhongMaterial { diffuseColor 0.1 0.1 0.1 transparentColor 0.7 0.7 0.7
                            indexOfRefraction 1.4 blur 5 } }
        Group { numObjects 3
            MaterialIndex 0 TriangleMesh { obj_file bunny_1k.obj }
            MaterialIndex 1 Plane { normal 0 1 0 offset 0.06 }
            MaterialIndex 2 Sphere { center 0.12 0.12 0 radius 0.06 } }";
    let desc =
        gridtrace::scene::parse_scene_with_meshes(text, "effects.txt".as_ref(), &[("bunny_1k.obj", &obj)]).unwrap();
    let scene = gridtrace::render::Scene::from_desc(desc).unwrap();
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let options = gridtrace::render::ShadingOptions {
        bounces: 3,
        light_samples: 4,
        shade_back: true,
        ..Default::default()
    };
    let sampling = gridtrace::render::Sampling {
        sampler: gridtrace::render::Sampler::Jittered(16),
        filter: Some(gridtrace::render::Filter::Gaussian(0.8)),
        seed: 3,
    };
    let render_with = |accel: &dyn Accelerator| {
        let tracer = Tracer::new(&scene, accel, options);
        let (frame, stats) = gridtrace::render::render_sampled(&scene, &tracer, (48, 48), &sampling, &progress);
        (gridtrace::image::to_rgb8(&frame.colors()), stats)
    };
    let (reference, ref_stats) = render_with(&Linear);
    assert!(ref_stats.shadow_rays > 48 * 48 * 16 * 4, "{}", ref_stats.shadow_rays);
    for variant in &variants([6, 6, 6], false) {
        let built = accel::build(&scene.world, variant.0, &variant.1).unwrap();
        let (img, stats) = render_with(built.accel());
        let diff = img.chunks(3).zip(reference.chunks(3)).filter(|(a, b)| a != b).count();
        assert_eq!(
            diff,
            0,
            "{} differs from brute force in {diff} pixels",
            variant_name(variant)
        );
        assert_eq!(stats.shadow_rays, ref_stats.shadow_rays, "{}", variant_name(variant));
        assert_eq!(
            stats.non_shadow_rays,
            ref_stats.non_shadow_rays,
            "{}",
            variant_name(variant)
        );
    }
}
