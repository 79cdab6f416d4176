//! Every command line of the course (assignments 1 to 7, COMMANDS.txt) runs
//! as it is, from a scratch working directory with `-input` pointing into the
//! read-only course data, and writes every image it names at the right size.

mod common;

use common::*;
use std::path::Path;

/// The course's image-writing flags: each file a line names, and the size
/// it must have for an image of `w` x `h` (the debug images of assignment
/// 7 are zoomed).
fn named_outputs(words: &[String], (w, h): (u32, u32)) -> Vec<(String, (u32, u32))> {
    let mut out = Vec::new();
    for (flag, count, at) in [("-output", 1, 0), ("-depth", 3, 2), ("-normals", 1, 0)] {
        if let Some(v) = flag_values(words, flag, count) {
            out.push((v[at].clone(), (w, h)));
        }
    }
    if let Some(v) = flag_values(words, "-render_samples", 2) {
        let zoom: u32 = v[1].parse().unwrap();
        out.push((v[0].clone(), (w * zoom, h * zoom)));
    }
    if let Some(v) = flag_values(words, "-render_filter", 2) {
        let zoom: u32 = v[1].parse().unwrap();
        out.push((v[0].clone(), (w * zoom + 1, h * zoom + 1)));
    }
    out
}

/// Golden images live in tests/golden/assignmentN/<name>.png. They were
/// produced by gridtrace itself (there are no course reference images) and
/// reviewed by eye on the contact sheet before being committed; this catches
/// regressions. `GRIDTRACE_UPDATE_GOLDEN=1` rewrites them instead.
fn check_golden(n: u32, name: &str, w: u32, h: u32, rgb: &[u8], line: &str) {
    let stem = Path::new(name).file_stem().unwrap().to_string_lossy().into_owned();
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/golden/assignment{n}/{stem}.png"));
    if std::env::var_os("GRIDTRACE_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        image::RgbImage::from_raw(w, h, rgb.to_vec())
            .unwrap()
            .save(&golden)
            .unwrap();
        return;
    }
    assert!(
        golden.is_file(),
        "`{line}`: no golden image {}; render it with GRIDTRACE_UPDATE_GOLDEN=1, look at it, commit it",
        golden.display()
    );
    let expected = image::open(&golden).unwrap().to_rgb8();
    assert_eq!(
        (expected.width(), expected.height()),
        (w, h),
        "{}: size",
        golden.display()
    );
    let cmp = compare_rgb(rgb, expected.as_raw());
    if !cmp.within_tolerance() {
        let diff = write_diff(&format!("assignment{n}-{stem}"), w, h, rgb, expected.as_raw());
        panic!(
            "`{line}`: {name} differs from {}: {} of {} pixels off by more than {CHANNEL_TOLERANCE} levels, \
             mean difference {:.3} levels; diff image written to {}",
            golden.display(),
            cmp.different_pixels,
            cmp.total_pixels,
            cmp.mean_difference,
            diff.display()
        );
    }
}

fn run_assignment(n: u32) -> usize {
    let scenes = scenes_dir().join(format!("assignment{n}"));
    let lines = course_commands(n);
    assert!(!lines.is_empty(), "assignment {n} has no command lines");
    for words in &lines {
        let cwd = scratch_dir(&format!("a{n}"));
        let mut args = words.clone();
        let i = args
            .iter()
            .position(|w| w == "-input")
            .expect("every course line has -input");
        args[i + 1] = scenes.join(&args[i + 1]).to_string_lossy().into_owned();
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = gridtrace(&argv, &cwd);
        let line = words.join(" ");
        assert!(
            out.status.success(),
            "`{line}` failed with {:?}:\n{}",
            out.status.code(),
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            stdout.contains("RAY TRACING STATISTICS"),
            "`{line}` printed no statistics"
        );
        let size = flag_values(words, "-size", 2).expect("every course line has -size");
        let (w, h): (u32, u32) = (size[0].parse().unwrap(), size[1].parse().unwrap());
        let outputs = named_outputs(words, (w, h));
        for (name, size) in &outputs {
            let (iw, ih, rgb) = read_tga(&cwd.join(name));
            assert_eq!((iw, ih), *size, "`{line}`: {name} has the wrong size");
            check_golden(n, name, iw, ih, &rgb, &line);
        }
        // Nothing else is left behind (no temporary files).
        let left: Vec<_> = std::fs::read_dir(&cwd)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|f| !outputs.iter().any(|(name, _)| name == f))
            .collect();
        assert!(left.is_empty(), "`{line}` left {left:?} behind");
        let _ = std::fs::remove_dir_all(&cwd);
    }
    lines.len()
}

#[test]
fn assignment1_commands() {
    assert_eq!(run_assignment(1), 7);
}

#[test]
fn assignment2_commands() {
    assert_eq!(run_assignment(2), 18);
}

#[test]
fn assignment3_commands() {
    assert_eq!(run_assignment(3), 14);
}

#[test]
fn assignment4_commands() {
    assert_eq!(run_assignment(4), 27);
}

#[test]
fn assignment5_commands() {
    assert_eq!(run_assignment(5), 20);
}

#[test]
fn assignment6_commands() {
    assert_eq!(run_assignment(6), 44);
}

#[test]
fn assignment7_commands() {
    assert_eq!(run_assignment(7), 62);
}

/// Every scene file of assignments 1 to 7 parses and flattens, including
/// those no command line uses (scene3_07) and the supersampling scenes.
#[test]
fn every_course_scene_parses() {
    let mut count = 0;
    for n in 1..=7 {
        let dir = scenes_dir().join(format!("assignment{n}"));
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "txt") && p.file_name().unwrap() != "COMMANDS.txt")
            .collect();
        files.sort();
        for f in files {
            let desc = gridtrace::scene::parse_scene_file(&f).unwrap_or_else(|e| panic!("{e}"));
            let scene = gridtrace::render::Scene::from_desc(desc).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            assert!(scene.world.primitive_count() > 0, "{}: no primitives", f.display());
            count += 1;
        }
    }
    assert_eq!(count, 7 + 16 + 12 + 14 + 12 + 18 + 6);
}

/// The course's own numbers (2003 page): the 12-triangle cube at 300x300
/// without shadows and without a grid traces 90000 rays and makes 1080000
/// intersection tests, 12 per ray.
#[test]
fn cube_statistics_match_the_course() {
    let scene = scenes_dir().join("assignment2/scene2_08_cube.txt");
    let cwd = scratch_dir("cube-stats");
    let out = gridtrace(
        &[
            "-input",
            scene.to_str().unwrap(),
            "-size",
            "300",
            "300",
            "-no_shadows",
            "-output",
            "c.tga",
        ],
        &cwd,
    );
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let field = |label: &str| -> String {
        stdout
            .lines()
            .find(|l| l.starts_with(&format!("  {label}")))
            .unwrap_or_else(|| panic!("no `{label}` in\n{stdout}"))[29..]
            .to_string()
    };
    assert_eq!(field("num pixels"), "90000 (300x300)");
    assert_eq!(field("num non-shadow rays"), "90000");
    assert_eq!(field("num shadow rays"), "0");
    assert_eq!(field("total intersections"), "1080000");
    assert_eq!(field("intersections per ray"), "12.0");
    assert_eq!(field("num grid cells"), "0 (0x0x0)");
    assert!(Path::new(&cwd.join("c.tga")).is_file());
}
