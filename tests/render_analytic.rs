//! Pictures whose every pixel can be worked out by hand: an orthographic
//! sphere's hit mask, depth and normals; a plane's horizon; a transformed
//! sphere against the same sphere written without a transform; and the
//! same bytes for any thread count.

use glam::Vec3;
use gridtrace::accel::grid::GridSpec;
use gridtrace::accel::{self, AccelKind, Accelerator, BuildOptions, Linear};
use gridtrace::render::{Frame, Progress, ProgressMode, Scene, ShadingOptions, Tracer, pixel_to_plane, render};
use gridtrace::scene::parse_scene;

mod common;
use std::path::Path;

fn scene(text: &str) -> Scene {
    Scene::from_desc(parse_scene(text, Path::new("analytic.txt")).unwrap()).unwrap()
}

fn frame_with(scene: &Scene, accel: &dyn Accelerator, w: u32, h: u32, options: ShadingOptions) -> Frame {
    let tracer = Tracer::new(scene, accel, options);
    render(scene, &tracer, w, h, &Progress::new(ProgressMode::Quiet, 1)).0
}

fn frame(scene: &Scene, w: u32, h: u32) -> Frame {
    frame_with(scene, &Linear, w, h, ShadingOptions::default())
}

const ORTHO_SPHERE: &str = "
OrthographicCamera { center 0 0 10 direction 0 0 -1 up 0 1 0 size 4 }
Background { color 0 0 1 }
Materials { numMaterials 1 PhongMaterial { diffuseColor 1 0 0 } }
Group { numObjects 1 MaterialIndex 0 Sphere { center 0 0 0 radius 1 } }
";

#[test]
fn orthographic_sphere_mask_depth_and_normals() {
    let s = scene(ORTHO_SPHERE);
    let (w, h) = (64, 64);
    let f = frame(&s, w, h);
    for row in 0..h {
        for i in 0..w {
            let j = h - 1 - row;
            let (x, y) = pixel_to_plane(i, j, w, h);
            let (px, py) = (x * 4.0, y * 4.0);
            let r2 = px * px + py * py;
            let sample = f.samples[(row * w + i) as usize];
            if r2 < 0.98 {
                // No lights: ambient forced to 1, so the flat diffuse colour.
                assert_eq!(sample.color, glam::Vec3::new(1.0, 0.0, 0.0), "pixel {i},{j}");
                let z = (1.0 - r2).sqrt();
                let t = sample.t.expect("hit");
                assert!((t - (10.0 - z)).abs() < 1e-4, "depth at {i},{j}: {t}");
                let n = sample.normal;
                assert!(
                    (n - glam::Vec3::new(px, py, z)).length() < 1e-3,
                    "normal at {i},{j}: {n:?}"
                );
            } else if r2 > 1.02 {
                assert_eq!(sample.color, glam::Vec3::new(0.0, 0.0, 1.0), "pixel {i},{j}");
                assert_eq!(sample.t, None);
            }
        }
    }
    // Depth image: t0 = 9 (white) .. t1 = 10 (black); the centre is at t = 9.
    let depth = f.depth_image(9.0, 10.0);
    let centre = depth[(32 * w + 32) as usize];
    assert!(centre.x > 0.99, "{centre:?}");
    assert_eq!(depth[0], glam::Vec3::ZERO);
}

#[test]
fn orthographic_rays_see_behind_the_camera() {
    // scene1_07's situation: the camera sits inside the sphere.
    let text = ORTHO_SPHERE.replace("center 0 0 10", "center 0 0 0");
    let f = frame(&scene(&text), 8, 8);
    let t = f.samples[(4 * 8 + 4) as usize].t.unwrap();
    assert!(
        t < 0.0 && t > -1.01,
        "the first hit is the back of the sphere behind the eye: {t}"
    );
}

#[test]
fn plane_horizon_row() {
    // Perspective camera looking along -z, 90 degrees, floor at y = -1: rows
    // below the middle see the floor, rows above see the background.
    let text = "
PerspectiveCamera { center 0 0 0 direction 0 0 -1 up 0 1 0 angle 90 }
Background { color 0 0 1 }
Materials { numMaterials 1 PhongMaterial { diffuseColor 0 1 0 } }
Group { numObjects 1 MaterialIndex 0 Plane { normal 0 1 0 offset -1 } }
";
    let f = frame(&scene(text), 20, 20);
    for row in 0..20u32 {
        let c = f.samples[(row * 20 + 10) as usize];
        if row < 10 {
            assert_eq!(c.t, None, "row {row} is sky");
        } else {
            let t = c.t.expect("floor");
            // The ray through the pixel centre at height y hits the floor at t = |d| / |y|.
            let (_, y) = pixel_to_plane(10, 19 - row, 20, 20);
            let d = glam::Vec3::new((10.5 - 10.0) / 20.0 * 2.0, 2.0 * y, -1.0);
            assert!((t - d.length() / (2.0 * y).abs()).abs() < 1e-3, "row {row}: {t}");
        }
    }
}

#[test]
fn transformed_sphere_matches_plain_sphere() {
    let lit = "
PerspectiveCamera { center 0 0 10 direction 0 0 -1 up 0 1 0 angle 30 }
Lights { numLights 1 DirectionalLight { direction -0.5 -0.5 -1 color 1 1 1 } }
Background { color 0 0 0 ambientLight 0.1 0.1 0.1 }
Materials { numMaterials 1 PhongMaterial { diffuseColor 1 1 1 specularColor 1 1 1 exponent 20 } }
";
    let plain = format!("{lit} Group {{ numObjects 1 MaterialIndex 0 Sphere {{ center 1 0.5 0 radius 2 }} }}");
    let transformed = format!(
        "{lit} Group {{ numObjects 1 MaterialIndex 0 Transform {{ Translate 1 0.5 0 YRotate 30 UniformScale 2 \
         Sphere {{ center 0 0 0 radius 1 }} }} }}"
    );
    // A non-uniform scale undone by a second transform: stays an ellipsoid
    // in the world, but must still look like the sphere.
    let ellipsoid = format!(
        "{lit} Group {{ numObjects 1 MaterialIndex 0 Transform {{ Translate 1 0.5 0 Scale 2 1 1 \
         Transform {{ Scale 1 2 2 Sphere {{ center 0 0 0 radius 1 }} }} }} }}"
    );
    let a = frame(&scene(&plain), 48, 48);
    for other in [&transformed, &ellipsoid] {
        let b = frame(&scene(other), 48, 48);
        let bytes = |f: &Frame| gridtrace::image::to_rgb8(&f.colors());
        let (ba, bb) = (bytes(&a), bytes(&b));
        let worst = ba.iter().zip(&bb).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
        assert!(worst <= 1, "transformed sphere differs by up to {worst} levels");
    }
}

#[test]
fn same_bytes_for_any_thread_count() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo.txt")).unwrap();
    let mesh = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo_torus.obj")).unwrap();
    let desc =
        gridtrace::scene::parse_scene_with_meshes(&text, Path::new("demo.txt"), &[("demo_torus.obj", &mesh)]).unwrap();
    let s = Scene::from_desc(desc).unwrap();
    let options = BuildOptions {
        grid: GridSpec::Cells([12, 6, 9]),
        ..BuildOptions::default()
    };
    let grid = accel::build(&s.world, AccelKind::Grid, &options).unwrap();
    let grid = grid.accel();
    let options = ShadingOptions {
        bounces: 4,
        min_weight: 0.01,
        ..ShadingOptions::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let f = pool.install(|| frame_with(&s, grid, 96, 72, options));
        gridtrace::image::to_rgb8(&f.colors())
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(5));
}

/// Random and jittered samples, filtered across tile borders, give the
/// same bytes for any thread count, and the same seed the same image;
/// another seed another image.
#[test]
fn supersampled_images_are_the_same_bytes_for_any_thread_count() {
    use gridtrace::render::{Filter, Progress, ProgressMode, Sampler, Sampling, Tracer, render_sampled};
    let s = scene(
        "PerspectiveCamera { center 0 0 5 direction 0 0 -1 up 0 1 0 angle 40 }
         Lights { numLights 1 DirectionalLight { direction -1 -1 -1 color 1 1 1 } }
         Materials { numMaterials 2 PhongMaterial { diffuseColor 1 0 0 } PhongMaterial { diffuseColor 0 1 0 } }
         Group { numObjects 2 MaterialIndex 0 Sphere { center 0 0 0 radius 1 }
                 MaterialIndex 1 Triangle { vertex0 -2 -2 -1 vertex1 2 -2 -1 vertex2 0 2 -1 } }",
    );
    for sampler in [Sampler::Random(5), Sampler::Jittered(9), Sampler::Uniform(4)] {
        let image = |threads: usize, seed: u64| {
            let sampling = Sampling {
                sampler,
                filter: Some(Filter::Gaussian(0.9)),
                seed,
            };
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let tracer = Tracer::new(&s, &Linear, ShadingOptions::default());
            let progress = Progress::new(ProgressMode::Quiet, 1);
            let (frame, _) = pool.install(|| render_sampled(&s, &tracer, (37, 29), &sampling, &progress));
            gridtrace::image::to_rgb8(&frame.colors())
        };
        let one = image(1, 7);
        assert_eq!(one, image(2, 7), "{sampler:?}");
        assert_eq!(one, image(5, 7), "{sampler:?}");
        if sampler != Sampler::Uniform(4) {
            assert_ne!(one, image(2, 8), "{sampler:?}: the seed moves the samples");
        }
    }
}

/// Without a sampler or filter flag the sampled render is the plain one,
/// byte for byte, and a uniform sample count of one is the pixel centre.
#[test]
fn one_centre_sample_is_the_plain_render() {
    use gridtrace::render::{Progress, ProgressMode, Sampler, Sampling, Tracer, render, render_sampled};
    let s = scene(
        "OrthographicCamera { center 0 0 10 direction 0 0 -1 up 0 1 0 size 3 }
         Materials { numMaterials 1 PhongMaterial { diffuseColor 1 0.5 0 } }
         Group { numObjects 1 MaterialIndex 0 Sphere { center 0 0 0 radius 1 } }",
    );
    let tracer = Tracer::new(&s, &Linear, ShadingOptions::default());
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let (plain, _) = render(&s, &tracer, 31, 17, &progress);
    let (sampled, _) = render_sampled(&s, &tracer, (31, 17), &Sampling::ONE, &progress);
    assert_eq!(plain.samples, sampled.samples);
    let uniform = Sampling {
        sampler: Sampler::Uniform(1),
        ..Sampling::ONE
    };
    let (one, _) = render_sampled(&s, &tracer, (31, 17), &uniform, &progress);
    assert_eq!(plain.colors(), one.colors());
}

/// An unoccluded QuadLight over a white plane: each pixel is the mean over
/// the light of what a point light there would give, which a fine
/// midpoint rule integrates; 1,024 stratified samples come within 1%.
/// Every structure renders the same picture, and any thread count the
/// same bytes.
#[test]
fn quad_light_matches_the_integral_and_every_structure() {
    use gridtrace::render::{Progress, ProgressMode, Tracer, render};
    let s = scene(
        "OrthographicCamera { center 0 5 0 direction 0 -1 0 up 0 0 -1 size 4 }
         Lights { numLights 1 QuadLight { corner -1 2 -1 edge1 2 0 0 edge2 0 0 2 color 0.5 0.5 0.5 } }
         Materials { numMaterials 1 PhongMaterial { diffuseColor 1 1 1 } }
         Group { numObjects 2 MaterialIndex 0 Plane { normal 0 1 0 offset 0 }
                 Sphere { center 0 -5 0 radius 1 } }",
    );
    let (w, h) = (8u32, 8u32);
    let options = ShadingOptions {
        light_samples: 1024,
        ..ShadingOptions::default()
    };
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let frame_of = |accel: &dyn Accelerator, threads: usize| {
        let tracer = Tracer::new(&s, accel, options);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| render(&s, &tracer, w, h, &progress)).0
    };
    let frame = frame_of(&Linear, 1);
    for row in 0..h {
        for i in 0..w {
            let j = h - 1 - row;
            let x = (i as f32 + 0.5 - w as f32 / 2.0) / w as f32 * 4.0;
            let z = -((j as f32 + 0.5 - h as f32 / 2.0) / h as f32 * 4.0);
            let k = 400;
            let mut sum = 0.0f64;
            for a in 0..k {
                for b in 0..k {
                    let q = Vec3::new(
                        -1.0 + 2.0 * (a as f32 + 0.5) / k as f32,
                        2.0,
                        -1.0 + 2.0 * (b as f32 + 0.5) / k as f32,
                    );
                    let l = q - Vec3::new(x, 0.0, z);
                    sum += (l.y / l.length()) as f64;
                }
            }
            let expected = 0.5 * sum / (k * k) as f64;
            let got = frame.samples[(row * w + i) as usize].color.x as f64;
            assert!(
                (got - expected).abs() <= 0.01 * expected,
                "pixel ({i}, {j}): {got} against {expected}"
            );
        }
    }
    let colors = frame.colors();
    assert_eq!(frame_of(&Linear, 3).colors(), colors, "thread count");
    for kind in [AccelKind::Grid, AccelKind::Nested, AccelKind::Octree, AccelKind::Bvh] {
        let built = accel::build(&s.world, kind, &BuildOptions::default()).unwrap();
        assert_eq!(frame_of(built.accel(), 2).colors(), colors, "{kind:?}");
    }
}

/// A thin lens: a plane in focus renders as through the pinhole (the lens
/// rays meet where the pinhole ray does, so only pixels on a checker edge
/// may differ), the same plane out of focus does not, and `lensRadius 0`
/// is the pinhole byte for byte.
#[test]
fn the_plane_in_focus_renders_as_through_the_pinhole() {
    let at = |lens: &str| {
        scene(&format!(
            "PerspectiveCamera {{ center 0 0 5 direction 0 0 -1 up 0 1 0 angle 40 {lens} }}
             Materials {{ numMaterials 3 PhongMaterial {{ diffuseColor 1 0 0 }} PhongMaterial {{ diffuseColor 0 0 1 }}
                 Checkerboard {{ Transform {{ UniformScale 2 }} materialIndex 0 materialIndex 1 }} }}
             Group {{ numObjects 1 MaterialIndex 2 Plane {{ normal 0 0 1 offset 0 }} }}"
        ))
    };
    let colors = |s: &Scene| gridtrace::image::to_rgb8(&frame(s, 64, 64).colors());
    let pinhole = colors(&at(""));
    assert_eq!(colors(&at("lensRadius 0 focusDistance 3")), pinhole);
    let differing = |img: Vec<u8>| img.chunks(3).zip(pinhole.chunks(3)).filter(|(a, b)| a != b).count();
    let in_focus = differing(colors(&at("lensRadius 0.3 focusDistance 5")));
    assert!(in_focus <= 64 * 64 * 3 / 100, "{in_focus} pixels differ in focus");
    let blurred = differing(colors(&at("lensRadius 0.3 focusDistance 2")));
    assert!(blurred > 64 * 64 / 10, "only {blurred} pixels differ out of focus");
}

/// Glossy reflection and refraction: `blur 0` is the perfect mirror and
/// clear glass byte for byte, with 16 samples, an area light and a lens,
/// so it takes no random numbers from the rest of the ray tree; a blur
/// softens the reflection of a checkerboard (neighbouring pixels differ
/// less) without darkening it on average by more than the few rays the
/// horizon drops.
#[test]
fn blur_zero_is_the_mirror_and_blur_softens_reflections() {
    use gridtrace::render::{Progress, ProgressMode, Sampler, Sampling, Tracer, render_sampled};
    let at = |blur: &str| {
        scene(&format!(
            "PerspectiveCamera {{ center 0 1 5 direction 0 -0.2 -1 up 0 1 0 angle 30 lensRadius 0.02 focusDistance 5 }}
             Lights {{ numLights 1 QuadLight {{ corner -1 4 -1 edge1 2 0 0 edge2 0 0 2 color 1 1 1 }} }}
             Background {{ color 0.2 0.2 0.2 ambientLight 0.2 0.2 0.2 }}
             Materials {{ numMaterials 5 PhongMaterial {{ diffuseColor 1 1 1 }} PhongMaterial {{ diffuseColor 0 0 0 }}
                 Checkerboard {{ Transform {{ Translate 0 0.5 0 UniformScale 0.5 }} materialIndex 0 materialIndex 1 }}
                 PhongMaterial {{ diffuseColor 0 0 0 reflectiveColor 0.9 0.9 0.9 {blur} }}
                 PhongMaterial {{ diffuseColor 0 0 0 transparentColor 0.9 0.9 0.9 indexOfRefraction 1.3 {blur} }} }}
             Group {{ numObjects 3 MaterialIndex 2 Plane {{ normal 0 1 0 offset -1 }}
                 MaterialIndex 3 Sphere {{ center -0.6 0 0 radius 0.55 }}
                 MaterialIndex 4 Sphere {{ center 0.6 0 0 radius 0.55 }} }}"
        ))
    };
    let colors = |s: &Scene| {
        let tracer = Tracer::new(
            s,
            &Linear,
            ShadingOptions {
                bounces: 3,
                light_samples: 2,
                ..ShadingOptions::default()
            },
        );
        let sampling = Sampling {
            sampler: Sampler::Jittered(16),
            filter: None,
            seed: 1,
        };
        let progress = Progress::new(ProgressMode::Quiet, 1);
        render_sampled(s, &tracer, (48, 32), &sampling, &progress).0.colors()
    };
    let mirror = colors(&at(""));
    assert_eq!(colors(&at("blur 0")), mirror);
    let glossy = colors(&at("blur 15"));
    assert_ne!(glossy, mirror);
    // Contrast between horizontal neighbours on the mirror sphere's rows.
    let roughness = |c: &[glam::Vec3]| -> f32 {
        (8..24)
            .flat_map(|row| (6..22).map(move |x| row * 48 + x))
            .map(|p| (c[p] - c[p + 1]).abs().element_sum())
            .sum()
    };
    assert!(
        roughness(&glossy) < 0.9 * roughness(&mirror),
        "glossy {} mirror {}",
        roughness(&glossy),
        roughness(&mirror)
    );
    let mean = |c: &[glam::Vec3]| c.iter().map(|v| v.element_sum()).sum::<f32>() / c.len() as f32;
    assert!(
        (mean(&glossy) - mean(&mirror)).abs() < 0.05 * mean(&mirror),
        "{} {}",
        mean(&glossy),
        mean(&mirror)
    );
}

/// `gridtrace converge` on the gallery's soft-shadow scene: a row for each
/// sampler and count, errors that fall as the count grows, stratified and
/// Sobol' samples falling faster than independent ones, and a plot whose
/// legend gives each fitted slope.
#[test]
fn converge_measures_every_sampler_and_stratification_pays() {
    let dir = common::scratch_dir("converge");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/gallery/soft_shadows.txt");
    let out = common::gridtrace(
        &[
            "converge",
            "-input",
            scene.to_str().unwrap(),
            "-size",
            "40",
            "30",
            "--spp",
            "1,4,16,64",
            "--reference-spp",
            "1024",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("converge.csv")).unwrap();
    let mut slopes = std::collections::HashMap::new();
    for sampler in ["random", "jittered", "sobol"] {
        let errors: Vec<(f64, f64)> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|f| f[0] == sampler)
            .map(|f| (f[1].parse().unwrap(), f[2].parse().unwrap()))
            .collect();
        assert_eq!(
            errors.iter().map(|e| e.0).collect::<Vec<f64>>(),
            [1.0, 4.0, 16.0, 64.0],
            "{sampler}"
        );
        assert!(errors.windows(2).all(|w| w[1].1 < w[0].1), "{sampler}: {errors:?}");
        slopes.insert(sampler, gridtrace::cli::converge::log_log_slope(&errors).unwrap());
    }
    assert!((-0.65..-0.35).contains(&slopes["random"]), "{slopes:?}");
    assert!(slopes["jittered"] < slopes["random"] - 0.1, "{slopes:?}");
    assert!(slopes["sobol"] < slopes["random"] - 0.1, "{slopes:?}");
    let svg = std::fs::read_to_string(dir.join("converge.svg")).unwrap();
    for sampler in ["random", "jittered", "sobol"] {
        let legend = format!("{sampler} (slope {:.2})", slopes[sampler]);
        assert!(svg.contains(&legend), "{legend} not in the plot");
    }
    assert!(svg.contains("samples per pixel") && svg.contains("RMS error"));
}

/// A unit sphere as a 96 x 48 latitude-longitude mesh, with its exact
/// normals (`vn` = the vertex) when `normals` is set.
fn sphere_obj(normals: bool) -> String {
    let (slices, stacks) = (96u32, 48u32);
    let mut obj = String::new();
    for j in 0..=stacks {
        let theta = std::f32::consts::PI * j as f32 / stacks as f32;
        for i in 0..slices {
            let phi = std::f32::consts::TAU * i as f32 / slices as f32;
            let p = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
            if normals {
                obj += &format!("vn {} {} {}\n", p.x, p.y, p.z);
            }
        }
    }
    let at = |i: u32, j: u32| j * slices + i % slices + 1;
    for j in 0..stacks {
        for i in 0..slices {
            let [a, b, c, d] = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            if normals {
                obj += &format!("f {a}//{a} {b}//{b} {c}//{c} {d}//{d}\n");
            } else {
                obj += &format!("f {a} {b} {c} {d}\n");
            }
        }
    }
    obj
}

/// Smooth shading: a sphere mesh with exact vertex normals renders within
/// a few levels of the analytic sphere at every pixel both cover (away
/// from the silhouette, where the mesh is inscribed), and so does the mesh
/// without normals under `--smooth`; flat, or with `--flat`, it is
/// visibly faceted.
#[test]
fn smooth_meshes_match_the_analytic_sphere_and_flat_ones_do_not() {
    use gridtrace::scene::{MeshNormals, parse_scene_with_meshes};
    let head = "PerspectiveCamera { center 0 0 4 direction 0 0 -1 up 0 1 0 angle 35 }
        Lights { numLights 1 DirectionalLight { direction -0.5 -0.6 -1 color 0.9 0.9 0.9 } }
        Background { color 0 0 0 ambientLight 0.1 0.1 0.1 }
        Materials { numMaterials 1 PhongMaterial { diffuseColor 0.8 0.6 0.4 specularColor 0.5 0.5 0.5 exponent 20 } }";
    let (with, without) = (sphere_obj(true), sphere_obj(false));
    let render_as = |object: &str, mode: MeshNormals| {
        let text = format!("{head} Group {{ numObjects 1 MaterialIndex 0 {object} }}");
        let meshes = [("with.obj", with.as_str()), ("without.obj", without.as_str())];
        let mut desc = parse_scene_with_meshes(&text, Path::new("s.txt"), &meshes).unwrap();
        desc.mesh_normals = mode;
        frame(&Scene::from_desc(desc).unwrap(), 96, 96)
    };
    let analytic = render_as("Sphere { center 0 0 0 radius 1 }", MeshNormals::File);
    // Largest difference in 8-bit levels where both images see the sphere,
    // and how many such pixels differ by more than 8 levels.
    let compare = |f: &Frame| {
        let (mut worst, mut far) = (0u8, 0usize);
        for (a, b) in f.samples.iter().zip(&analytic.samples) {
            if a.t.is_none() || b.t.is_none() {
                continue;
            }
            let (pa, pb) = (
                gridtrace::image::to_rgb8(&[a.color]),
                gridtrace::image::to_rgb8(&[b.color]),
            );
            let d = pa.iter().zip(&pb).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
            worst = worst.max(d);
            far += (d > 8) as usize;
        }
        (worst, far)
    };
    let (worst, far) = compare(&render_as("TriangleMesh { obj_file with.obj }", MeshNormals::File));
    assert!(
        worst <= 12 && far <= 20,
        "file normals: worst {worst}, {far} pixels over 8 levels"
    );
    let (worst, far) = compare(&render_as("TriangleMesh { obj_file without.obj }", MeshNormals::Smooth));
    assert!(
        worst <= 12 && far <= 20,
        "--smooth: worst {worst}, {far} pixels over 8 levels"
    );
    for (object, mode) in [
        ("TriangleMesh { obj_file without.obj }", MeshNormals::File),
        ("TriangleMesh { obj_file with.obj }", MeshNormals::Flat),
    ] {
        let (worst, far) = compare(&render_as(object, mode));
        assert!(
            worst > 12 && far > 100,
            "{object} {mode:?} is not faceted: worst {worst}, {far} pixels"
        );
    }
}
