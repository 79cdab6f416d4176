//! Eye rays in packets: the pictures are byte for byte those of eye rays
//! traced one at a time (`-no_packets`), for the course's bunny scenes with
//! every structure, at one sample and at several per pixel; the rays
//! counted are the same, and a packet's counts of tests do not depend on
//! how the frame is cut into tiles or windows.

mod common;

use common::*;
use gridtrace::accel::{self, AccelKind, BuildOptions};
use gridtrace::render::{
    Progress, ProgressMode, Sampler, Sampling, ShadingOptions, Tracer, Window, render_costs, render_sampled,
    render_sampled_window,
};

/// A statistics line's value (`-stats` output).
fn stat(text: &str, label: &str) -> Option<String> {
    text.lines()
        .find(|l| l.trim_start().starts_with(label))
        .map(|l| l.split_whitespace().last().unwrap_or_default().to_string())
}

#[test]
fn packets_render_the_pictures_of_single_rays() {
    let dir = scratch_dir("packets");
    for (scene, extra) in [
        ("assignment6/scene6_07_bunny_mesh_40k.txt", &["-shadows"][..]),
        (
            "assignment6/scene6_05_bunny_mesh_1k.txt",
            &["-jittered_samples", "9"][..],
        ),
        (
            "assignment6/scene6_06_bunny_mesh_5k.txt",
            &["-uniform_samples", "16", "-shadows"][..],
        ),
    ] {
        let input = scenes_dir().join(scene);
        for accel in ["bvh", "grid", "octree"] {
            let mut pictures = Vec::new();
            let mut outputs = Vec::new();
            for packets in [true, false] {
                let out = format!("{accel}-{packets}.tga");
                let mut args = vec![
                    "-input",
                    input.to_str().unwrap(),
                    "-size",
                    "96",
                    "80",
                    "-accel",
                    accel,
                    "-output",
                    &out,
                    "-stats",
                ];
                args.extend(extra);
                if !packets {
                    args.push("-no_packets");
                }
                let o = gridtrace(&args, &dir);
                assert!(
                    o.status.success(),
                    "{scene} {accel}: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
                pictures.push(std::fs::read(dir.join(&out)).unwrap());
                outputs.push(String::from_utf8_lossy(&o.stdout).into_owned());
            }
            if pictures[0] != pictures[1] {
                let (w, h, a) = read_tga(&dir.join(format!("{accel}-true.tga")));
                let (_, _, b) = read_tga(&dir.join(format!("{accel}-false.tga")));
                let diff = write_diff(&format!("packets-{accel}"), w, h, &a, &b);
                panic!(
                    "{scene} {accel}: packets change the picture; diff in {}",
                    diff.display()
                );
            }
            for label in ["num non-shadow rays", "num shadow rays"] {
                let counted = stat(&outputs[0], label);
                assert!(counted.is_some(), "{scene}: no `{label}` line");
                assert_eq!(counted, stat(&outputs[1], label), "{scene} {accel}: {label}");
            }
        }
    }
}

/// Shadow rays toward an area light (its points drawn per sample) and eye
/// rays through a thin lens (an origin per sample) go in packets too: the
/// bunny under a rectangle light, and the bundled demo (lens, area light,
/// glossy and glass bounces), each the same bytes as one ray at a time.
#[test]
fn area_lights_and_lenses_in_packets_render_the_same_bytes() {
    let dir = scratch_dir("packets-effects");
    let quad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/scenes/bunny_quad_light.txt");
    let quad = quad.to_str().unwrap();
    let quad_flags = [
        "-input",
        quad,
        "-size",
        "64",
        "64",
        "-random_samples",
        "4",
        "-accel",
        "bvh",
    ];
    let demo_flags = ["demo", "-size", "64", "48"];
    for (name, flags) in [("quad", &quad_flags[..]), ("demo", &demo_flags[..])] {
        let mut pictures = Vec::new();
        for packets in [true, false] {
            let out = dir.join(format!("{name}-{packets}.tga"));
            let mut args = flags.to_vec();
            args.extend(["-output", out.to_str().unwrap()]);
            if !packets {
                args.push("-no_packets");
            }
            // The scene names its mesh as the course's bunny, found from the
            // working directory (nothing is written there).
            let o = gridtrace(&args, &scenes_dir().join("assignment6"));
            assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
            pictures.push(std::fs::read(&out).unwrap());
        }
        if pictures[0] != pictures[1] {
            let (w, h, a) = read_tga(&dir.join(format!("{name}-true.tga")));
            let (_, _, b) = read_tga(&dir.join(format!("{name}-false.tga")));
            let diff = write_diff(&format!("packets-{name}"), w, h, &a, &b);
            panic!("{name}: packets change the picture; diff in {}", diff.display());
        }
    }
}

/// The BVH walks packets whose tests depend on their rays; windows of any
/// place and size (a crop cuts strips of pixels in two) and tiles count
/// what the whole frame counts for their pixels, and the cost pass counts
/// the render's tests pixel by pixel.
#[test]
fn packet_counts_do_not_depend_on_the_window() {
    let scene = gridtrace::render::Scene::from_desc(
        gridtrace::scene::parse_scene_file(&scenes_dir().join("assignment6/scene6_06_bunny_mesh_5k.txt")).unwrap(),
    )
    .unwrap();
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let built = accel::build(&scene.world, AccelKind::Bvh, &BuildOptions::default()).unwrap();
    let size = (75, 61);
    for packets in [true, false] {
        let options = ShadingOptions {
            eye_packets: packets,
            ..ShadingOptions::default()
        };
        let tracer = Tracer::new(&scene, built.accel(), options);
        for sampling in [
            Sampling::ONE,
            Sampling {
                sampler: Sampler::Jittered(4),
                filter: None,
                seed: 3,
            },
        ] {
            let (whole, stats) = render_sampled(&scene, &tracer, size, &sampling, &progress);
            let (costs, _) = render_costs(&scene, &tracer, size, &sampling, &progress);
            let colors = gridtrace::image::to_rgb8(&whole.colors());
            // Columns 5..38 and 38..75 cut strips of sixteen pixels.
            let mut summed = gridtrace::stats::RayStats::default();
            for window in [
                Window {
                    x0: 5,
                    x1: 38,
                    y0: 0,
                    y1: 61,
                },
                Window {
                    x0: 38,
                    x1: 75,
                    y0: 0,
                    y1: 61,
                },
                Window {
                    x0: 0,
                    x1: 5,
                    y0: 0,
                    y1: 61,
                },
            ] {
                let (part, s) = render_sampled_window(&scene, &tracer, size, window, &sampling, &progress);
                let expected = window.cut(&Window::full(size.0, size.1), 3, &colors);
                assert!(
                    gridtrace::image::to_rgb8(&part.colors()) == expected,
                    "packets {packets} {sampling:?}: window {window:?}"
                );
                let tests: u64 = (window.y0..window.y1)
                    .flat_map(|y| (window.x0..window.x1).map(move |x| (y * size.0 + x) as usize))
                    .map(|p| costs[p].tests)
                    .sum();
                assert_eq!(
                    s.intersections, tests,
                    "packets {packets} {sampling:?}: window {window:?}"
                );
                summed.merge(&s);
            }
            assert_eq!(summed, stats, "packets {packets} {sampling:?}");
        }
    }
}
