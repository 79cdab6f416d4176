//! Tiles and crop windows: for every split of the frame into 1 to 8
//! tiles, with jittered samples and a Gaussian filter whose support crosses
//! the tile borders, and with every structure, the tiles put together are
//! the whole render byte for byte, and their statistics sum to its.

mod common;

use common::*;
use gridtrace::accel::{self, AccelKind, BuildOptions};
use gridtrace::render::{
    Filter, Progress, ProgressMode, Sampler, Sampling, Tracer, Window, render_sampled, render_sampled_window,
};

#[test]
fn tiles_put_together_are_the_whole_render() {
    let scene = gridtrace::render::Scene::from_desc(
        gridtrace::scene::parse_scene_file(&scenes_dir().join("assignment6/scene6_05_bunny_mesh_1k.txt")).unwrap(),
    )
    .unwrap();
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let options = gridtrace::render::ShadingOptions {
        bounces: 1,
        ..Default::default()
    };
    let size = (37, 29);
    for sampling in [
        Sampling {
            sampler: Sampler::Jittered(4),
            filter: Some(Filter::Gaussian(0.9)),
            seed: 5,
        },
        Sampling::ONE,
    ] {
        for kind in [
            AccelKind::Linear,
            AccelKind::Grid,
            AccelKind::Nested,
            AccelKind::Octree,
            AccelKind::Bvh,
        ] {
            let built = accel::build(&scene.world, kind, &BuildOptions::default()).unwrap();
            let tracer = Tracer::new(&scene, built.accel(), options);
            let (whole, whole_stats) = render_sampled(&scene, &tracer, size, &sampling, &progress);
            let whole = gridtrace::image::to_rgb8(&whole.colors());
            for count in 1..=8 {
                let mut joined = Vec::new();
                let mut stats = gridtrace::stats::RayStats::default();
                for index in 0..count {
                    let window = Window::tile(index, count, size);
                    let (tile, s) = render_sampled_window(&scene, &tracer, size, window, &sampling, &progress);
                    assert_eq!((tile.width, tile.height), (window.width(), window.height()));
                    joined.extend(gridtrace::image::to_rgb8(&tile.colors()));
                    stats.merge(&s);
                }
                assert!(
                    joined == whole,
                    "{kind:?} {sampling:?}: {count} tiles differ from the whole"
                );
                assert_eq!(stats, whole_stats, "{kind:?} {sampling:?}: {count} tiles");
            }
            // A crop in the middle is the middle of the whole.
            let crop = Window {
                x0: 5,
                x1: 30,
                y0: 3,
                y1: 20,
            };
            let (tile, _) = render_sampled_window(&scene, &tracer, size, crop, &sampling, &progress);
            let expected = crop.cut(&Window::full(size.0, size.1), 3, &whole);
            assert!(
                gridtrace::image::to_rgb8(&tile.colors()) == expected,
                "{kind:?}: the crop"
            );
        }
    }
}

/// `-tile i/n` writes the tile and its record; `merge` puts them back into
/// the whole render's bytes and sums the statistics; a missing, doubled or
/// foreign tile is an error (exit 2) that writes nothing.
#[test]
fn merge_rebuilds_the_frame_and_refuses_bad_sets() {
    let dir = scratch_dir("merge");
    let scene = scenes_dir().join("assignment6/scene6_05_bunny_mesh_1k.txt");
    let scene = scene.to_str().unwrap();
    let flags = [
        "-size",
        "70",
        "50",
        "-jittered_samples",
        "4",
        "-gaussian_filter",
        "1",
        "-grid",
        "8",
        "8",
        "8",
    ];
    let render = |extra: &[&str]| {
        let mut args = vec!["-input", scene];
        args.extend(flags);
        args.extend(extra);
        let o = gridtrace(&args, &dir);
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let block = render(&["-output", "whole.tga"]);
    for i in 0..3 {
        render(&["-tile", &format!("{i}/3"), "-output", &format!("t{i}.tga")]);
    }
    let o = gridtrace(&["merge", "-output", "merged.tga", "t2.tga", "t0.tga", "t1.tga"], &dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read(dir.join("merged.tga")).unwrap() == std::fs::read(dir.join("whole.tga")).unwrap());
    let merged = String::from_utf8_lossy(&o.stdout).into_owned();
    for label in [
        "num non-shadow rays",
        "num shadow rays",
        "total intersections",
        "total cells traversed",
    ] {
        let value = |text: &str| {
            text.lines()
                .find(|l| l.trim_start().starts_with(label))
                .map(|l| l.split_whitespace().last().unwrap().to_string())
        };
        assert_eq!(value(&merged), value(&block), "{label}");
    }
    render(&["-seed", "9", "-tile", "2/3", "-output", "foreign.tga"]);
    for (tiles, expected) in [
        (vec!["t0.tga", "t1.tga"], "uncovered"),
        (vec!["t0.tga", "t1.tga", "t1.tga", "t2.tga"], "overlap"),
        (vec!["t0.tga", "t1.tga", "foreign.tga"], "comes from another render"),
        (vec!["whole.tga"], "whole.tga.tile"),
    ] {
        let mut args = vec!["merge", "-output", "bad.tga"];
        args.extend(tiles.iter().copied());
        let o = gridtrace(&args, &dir);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{tiles:?}: {stderr}");
        assert!(stderr.contains(expected), "{tiles:?}: `{expected}` not in {stderr}");
        assert!(!dir.join("bad.tga").exists());
    }
    let o = gridtrace(&["-input", scene, "-tile", "3/3", "-output", "x.tga"], &dir);
    assert_eq!(o.status.code(), Some(2));

    // OpenEXR tiles: no side file, the place is the data window, the
    // record an attribute; merged they give the whole render's floats
    // (to .exr) and bytes (to .tga).
    render(&["-output", "whole.exr"]);
    for i in 0..4 {
        render(&["-tile", &format!("{i}/4"), "-output", &format!("e{i}.exr")]);
        assert!(!dir.join(format!("e{i}.exr.tile")).exists());
        let part = gridtrace::image::exr_window::read_part(&dir.join(format!("e{i}.exr"))).unwrap();
        assert_eq!(part.frame, (70, 50));
        assert!(part.origin.1 > 0 || i == 0, "tile {i} starts at {:?}", part.origin);
    }
    let o = gridtrace(
        &["merge", "-output", "merged.exr", "e3.exr", "e1.exr", "e0.exr", "e2.exr"],
        &dir,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let floats = |name: &str| {
        let part = gridtrace::image::exr_window::read_part(&dir.join(name)).unwrap();
        assert_eq!((part.origin, part.size), ((0, 0), (70, 50)), "{name}");
        part.pixels
            .iter()
            .map(|c| c.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert!(
        floats("merged.exr") == floats("whole.exr"),
        "EXR tiles merged differ from the whole render"
    );
    let o = gridtrace(
        &[
            "merge",
            "-output",
            "merged-exr.tga",
            "e0.exr",
            "e1.exr",
            "e2.exr",
            "e3.exr",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read(dir.join("merged-exr.tga")).unwrap() == std::fs::read(dir.join("whole.tga")).unwrap());
    render(&["-crop", "10", "40", "5", "25", "-output", "crop.exr"]);
    let crop = gridtrace::image::exr_window::read_part(&dir.join("crop.exr")).unwrap();
    assert_eq!((crop.frame, crop.origin, crop.size), ((70, 50), (10, 5), (30, 20)));
    let o = gridtrace(&["merge", "-output", "bad.tga", "e0.exr", "whole.exr"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no gridtrace tile record"));
    let o = gridtrace(
        &["-input", scene, "-crop", "0", "300", "0", "10", "-output", "x.tga"],
        &dir,
    );
    assert_eq!(o.status.code(), Some(2));
}
