//! The Open Job Description template renders a frame as tiles and merges
//! them, run locally by openjd-cli: the frame is the whole
//! render's bytes.

mod common;

use common::*;
use std::path::PathBuf;

/// openjd-cli: `GRIDTRACE_OPENJD`, else the virtual environment
/// `target/tools-venv` (which `.ci/run` makes, and this makes where it is
/// missing: `python3 -m venv` and `pip install openjd-cli`).
fn openjd() -> PathBuf {
    if let Some(path) = std::env::var_os("GRIDTRACE_OPENJD") {
        return path.into();
    }
    let venv = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/tools-venv");
    let openjd = venv.join("bin/openjd");
    if !openjd.exists() {
        let made = std::process::Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .status();
        let installed = made.is_ok_and(|s| s.success())
            && std::process::Command::new(venv.join("bin/pip"))
                .args(["install", "--quiet", "openjd-cli"])
                .status()
                .is_ok_and(|s| s.success());
        assert!(
            installed && openjd.exists(),
            "openjd-cli is needed: python3 -m venv target/tools-venv && target/tools-venv/bin/pip install openjd-cli \
             (or set GRIDTRACE_OPENJD)"
        );
    }
    openjd
}

#[test]
fn the_openjd_template_renders_tiles_and_merges_them_into_the_whole_render() {
    let dir = scratch_dir("openjd");
    let scene = scenes_dir().join("assignment6/scene6_05_bunny_mesh_1k.txt");
    let flags = "-jittered_samples 4 -gaussian_filter 0.8 -accel bvh";
    let mut whole = vec![
        "-input",
        scene.to_str().unwrap(),
        "-size",
        "90",
        "60",
        "-output",
        "whole.png",
        "-quiet",
    ];
    whole.extend(flags.split_whitespace());
    assert!(gridtrace(&whole, &dir).status.success());

    let template = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("jobs/gridtrace-tiles.yaml");
    let frame = dir.join("frame.png");
    let out = std::process::Command::new(openjd())
        .arg("run")
        .arg(&template)
        .args(["--step", "Merge", "--run-dependencies"])
        .arg("-p")
        .arg(format!("Scene={}", scene.display()))
        .arg("-p")
        .arg(format!("Output={}", frame.display()))
        .args(["-p", "Tiles=3", "-p", "Width=90", "-p", "Height=60"])
        .arg("-p")
        .arg(format!("Flags={flags}"))
        .arg("-p")
        .arg(format!("Gridtrace={}", env!("CARGO_BIN_EXE_gridtrace")))
        .current_dir(&dir)
        .output()
        .expect("openjd runs");
    let log = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "openjd failed:\n{log}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(log.contains("Chunks run: 4"), "three tiles and the merge:\n{log}");
    assert!(
        std::fs::read(&frame).unwrap() == std::fs::read(dir.join("whole.png")).unwrap(),
        "the merged frame differs from the whole render"
    );
}
