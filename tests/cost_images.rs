//! Cost images: each pixel's tests and cells sum to the statistics' totals
//! for every structure, at one sample per pixel and with supersampling;
//! the image carries its legend under the picture.

mod common;

use common::*;
use gridtrace::accel::grid::GridSpec;
use gridtrace::accel::{self, AccelKind, BuildOptions};
use gridtrace::render::{Progress, ProgressMode, Sampler, Sampling, Tracer, render_costs, render_sampled};

#[test]
fn pixel_costs_sum_to_the_statistics_for_every_structure() {
    let scene = gridtrace::render::Scene::from_desc(
        gridtrace::scene::parse_scene_file(&scenes_dir().join("assignment6/scene6_06_bunny_mesh_5k.txt")).unwrap(),
    )
    .unwrap();
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let options = gridtrace::render::ShadingOptions {
        bounces: 2,
        ..Default::default()
    };
    let grid = BuildOptions {
        grid: GridSpec::Cells([12, 12, 12]),
        ..BuildOptions::default()
    };
    for sampler in [Sampler::Center, Sampler::Jittered(4)] {
        let sampling = Sampling {
            sampler,
            filter: None,
            seed: 0,
        };
        for (kind, options_for) in [
            (AccelKind::Linear, BuildOptions::default()),
            (AccelKind::Grid, grid.clone()),
            (AccelKind::Nested, BuildOptions::default()),
            (AccelKind::Octree, BuildOptions::default()),
            (AccelKind::Bvh, BuildOptions::default()),
        ] {
            let built = accel::build(&scene.world, kind, &options_for).unwrap();
            let tracer = Tracer::new(&scene, built.accel(), options);
            let (_, stats) = render_sampled(&scene, &tracer, (40, 30), &sampling, &progress);
            let (costs, cost_stats) = render_costs(&scene, &tracer, (40, 30), &sampling, &progress);
            assert_eq!(costs.len(), 40 * 30);
            let tests: u64 = costs.iter().map(|c| c.tests).sum();
            let cells: u64 = costs.iter().map(|c| c.cells).sum();
            assert_eq!(tests, stats.intersections, "{kind:?} {sampler:?}: tests");
            assert_eq!(cells, stats.cells_traversed, "{kind:?} {sampler:?}: cells");
            assert_eq!(cost_stats, stats, "{kind:?} {sampler:?}");
            assert!(costs.iter().any(|c| c.tests > 0) && costs.iter().all(|c| c.seconds >= 0.0));
            if kind == AccelKind::Grid {
                assert!(cells > 0);
            }
        }
    }
}

#[test]
fn cost_image_has_its_legend_below_the_picture() {
    let dir = scratch_dir("cost-image");
    let scene = scenes_dir().join("assignment6/scene6_05_bunny_mesh_1k.txt");
    for (cost, extra) in [
        ("tests", vec!["-accel", "bvh"]),
        ("cells", vec!["-grid", "8", "8", "8"]),
        ("time", vec![]),
    ] {
        let mut args = vec!["-input", scene.to_str().unwrap(), "-size", "300", "200", "-quiet"];
        args.extend(["-cost", cost, "-cost_image", "cost.tga"]);
        args.extend(extra);
        let o = gridtrace(&args, &dir);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (w, h, rgb) = read_tga(&dir.join("cost.tga"));
        assert_eq!((w, h), (300, 240), "{cost}");
        // The picture is not one colour, and the legend's bar runs from the
        // map's dark end to its bright end.
        let picture = &rgb[..(300 * 200 * 3) as usize];
        assert!(picture.chunks(3).any(|c| c != &picture[..3]), "{cost}: a flat picture");
        let bar_row = 200 + 3 + 7 + 3 + 4;
        let at = |x: u32| &rgb[((bar_row * 300 + x) * 3) as usize..][..3];
        let luma = |c: &[u8]| c[0] as u32 * 3 + c[1] as u32 * 6 + c[2] as u32;
        assert!(luma(at(10)) * 3 < luma(at(280)), "{cost}: {:?} {:?}", at(10), at(280));
    }
    // -visualize_grid_count: the same map and legend; the fullest cell
    // is drawn in the map's colour for its count on the legend's scale.
    let o = gridtrace(
        &[
            "-input",
            scene.to_str().unwrap(),
            "-size",
            "300",
            "200",
            "-grid",
            "8",
            "8",
            "8",
            "-visualize_grid_count",
            "-output",
            "count.tga",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, rgb) = read_tga(&dir.join("count.tga"));
    assert_eq!((w, h), (300, 240));
    let bar_row = 200 + 3 + 7 + 3 + 4;
    let at = |x: u32, y: u32| [0, 1, 2].map(|k| rgb[((y * 300 + x) * 3 + k) as usize]);
    let viridis_dark = gridtrace::image::heatmap::viridis(0.0, 1.0);
    assert!(at(8, bar_row).iter().zip(viridis_dark).all(|(a, b)| a.abs_diff(b) <= 1));
    let picture = &rgb[..(300 * 200 * 3) as usize];
    let greenish = picture.chunks(3).filter(|c| c[1] > c[0] && c[1] > c[2]).count();
    assert!(greenish > 100, "cells in the map's middle colours: {greenish}");

    let o = gridtrace(
        &[
            "-input",
            scene.to_str().unwrap(),
            "-cost",
            "money",
            "-cost_image",
            "c.tga",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(2));
}
