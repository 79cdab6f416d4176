//! Bad input gets one clear message (file:line:column where it applies,
//! what was expected, what was found), exit code 2, no panic, and no output
//! file, partial or empty.

mod common;

use common::*;

const CAMERA: &str = "OrthographicCamera { center 0 0 10 direction 0 0 -1 up 0 1 0 size 5 }\n";
const MATS: &str = "Materials { numMaterials 1 PhongMaterial { diffuseColor 1 0 0 } }\n";

fn good_group() -> String {
    "Group { numObjects 1 MaterialIndex 0 Sphere { center 0 0 0 radius 1 } }\n".into()
}

/// (name, scene text or None for the default good scene, extra flags,
/// expected stderr text). `SCENE` in the expectation stands for the scene path.
fn cases() -> Vec<(&'static str, Option<String>, Vec<&'static str>, String)> {
    let s = |t: &str| Some(t.to_string());
    vec![
        (
            "unknown top-level keyword",
            s(&format!("{CAMERA}Lightz {{ }}")),
            vec![],
            "SCENE:2:1: expected OrthographicCamera, PerspectiveCamera, Background, Lights, Materials or Group, found `Lightz`".into(),
        ),
        (
            "missing camera field",
            s("OrthographicCamera { center 0 0 10 up 0 1 0 size 5 }"),
            vec![],
            "SCENE:1:36: expected `direction`, found `up`".into(),
        ),
        (
            "bad number",
            s("OrthographicCamera { center 0 0 1o direction 0 0 -1 up 0 1 0 size 5 }"),
            vec![],
            "SCENE:1:33: expected a number for center, found `1o`".into(),
        ),
        (
            "NaN",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 Sphere {{ center 0 nan 0 radius 1 }} }}")),
            vec![],
            "SCENE:3:56: expected a finite number for center, found `nan`".into(),
        ),
        (
            "MaterialIndex out of range",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 1 Sphere {{ center 0 0 0 radius 1 }} }}")),
            vec![],
            "SCENE:3:36: MaterialIndex 1 is out of range: the scene has 1 materials (0..0)".into(),
        ),
        (
            "no material before a primitive",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 Sphere {{ center 0 0 0 radius 1 }} }}")),
            vec![],
            "SCENE:3:22: Sphere has no material: no MaterialIndex was given before it".into(),
        ),
        (
            "forward texture reference",
            s(&format!(
                "{CAMERA}Materials {{ numMaterials 2 Checkerboard {{ materialIndex 0 materialIndex 1 }} \
                 PhongMaterial {{ }} }}\n{}",
                good_group()
            )),
            vec![],
            "SCENE:2:57: materialIndex 0 must refer to an earlier material (0..-1) of the list: this texture is material 0".into(),
        ),
        (
            "numObjects larger than the group",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 2 MaterialIndex 0 Sphere {{ center 0 0 0 radius 1 }} }}")),
            vec![],
            "SCENE:3:71: numObjects is 2 but the group holds only 1 objects".into(),
        ),
        (
            "numObjects smaller than the group",
            s(&format!(
                "{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 Sphere {{ center 0 0 0 radius 1 }} \
                 Sphere {{ center 1 0 0 radius 1 }} }}"
            )),
            vec![],
            "SCENE:3:71: expected `}` after 1 objects (numObjects), found `Sphere`".into(),
        ),
        (
            "numLights mismatch",
            s(&format!("{CAMERA}Lights {{ numLights 2 DirectionalLight {{ direction 0 0 -1 color 1 1 1 }} }}")),
            vec![],
            "SCENE:2:72: numLights is 2 but only 1 lights were given".into(),
        ),
        (
            "unknown Phong field",
            s(&format!("{CAMERA}Materials {{ numMaterials 1 PhongMaterial {{ diffuse 1 0 0 }} }}")),
            vec![],
            "SCENE:2:44: expected a PhongMaterial field (diffuseColor, specularColor, exponent, reflectiveColor, transparentColor, indexOfRefraction, blur) or `}`, found `diffuse`".into(),
        ),
        (
            "blur out of range",
            s(&format!("{CAMERA}Materials {{ numMaterials 1 PhongMaterial {{ blur 120 }} }}")),
            vec![],
            "SCENE:2:49: blur is a cone's half-angle in degrees, from 0 to 90; found 120".into(),
        ),
        (
            "integer written as float",
            s(&format!("{CAMERA}Materials {{ numMaterials 1.0 PhongMaterial {{ }} }}")),
            vec![],
            "SCENE:2:26: expected an integer for numMaterials, found `1.0`".into(),
        ),
        (
            "glued brace",
            s("OrthographicCamera{ center 0 0 10 }"),
            vec![],
            "SCENE:1:1: expected OrthographicCamera, PerspectiveCamera, Background, Lights, Materials or Group, found `OrthographicCamera{`".into(),
        ),
        (
            "truncated file",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 Sphere {{ center 0 0")),
            vec![],
            "SCENE:3:57: expected center, found end of file".into(),
        ),
        (
            "transform without object",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 Transform {{ Scale 1 1 1 }} }}")),
            vec![],
            "SCENE:3:62: expected an object inside the Transform, found `}`".into(),
        ),
        (
            "misspelt transform op",
            s(&format!(
                "{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 Transform {{ Scael 1 1 1 Sphere {{ center 0 0 0 radius 1 }} }} }}"
            )),
            vec![],
            "SCENE:3:50: expected a transform operation or an object, found `Scael`".into(),
        ),
        (
            "negative radius",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 Sphere {{ center 0 0 0 radius -1 }} }}")),
            vec![],
            "SCENE:3:67: sphere radius must be positive, found -1".into(),
        ),
        (
            "missing obj file",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 TriangleMesh {{ obj_file nothere.obj }} }}")),
            vec![],
            "SCENE:3:62: cannot find mesh file `nothere.obj`: looked in DIR/nothere.obj (beside the scene) and DIR/nothere.obj (working directory)".into(),
        ),
        (
            "ply header malformed",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 TriangleMesh {{ ply_file bad.ply }} }}")),
            vec![],
            "bad.ply:4:10: expected a PLY type (char, uchar, short, ushort, int, uint, float, double), found `flaot`".into(),
        ),
        (
            "ply face index out of range",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 TriangleMesh {{ ply_file range.ply }} }}")),
            vec![],
            "range.ply:13:7: face index 5 is out of range: the file has 3 vertices".into(),
        ),
        (
            "obj face index out of range",
            s(&format!("{CAMERA}{MATS}Group {{ numObjects 1 MaterialIndex 0 TriangleMesh {{ obj_file bad.obj }} }}")),
            vec![],
            "bad.obj:4:7: vertex index 7 is out of range: the file has 3 vertices".into(),
        ),
        (
            "no camera",
            s(&format!("{MATS}{}", good_group())),
            vec![],
            "the scene has no camera".into(),
        ),
        ("size zero", None, vec!["-size", "0", "0"], "-size: the width must be between 1 and 16384, found 0".into()),
        ("size missing values", None, vec!["-size", "10"], "-size expects the height, found the end of the command line".into()),
        ("unknown flag", None, vec!["-shadow"], "unknown flag `-shadow`; did you mean -shadows?".into()),
        ("output folder missing", None, vec!["-output", "no/such/dir/o.tga"], "folder no/such/dir does not exist".into()),
        ("unknown image format", None, vec!["-output", "o.jpg"], "unknown image format `.jpg`".into()),
        ("grid with a zero axis", None, vec!["-grid", "4", "0", "4"], "-grid: ny must be between 1 and 4294967295, found 0".into()),
        (
            "grid too large",
            None,
            vec!["-grid", "4096", "4096", "4096"],
            "grid size 4096x4096x4096 is 68719476736 cells; at most 67108864 are allowed".into(),
        ),
        ("visualize without grid", None, vec!["-visualize_grid"], "-visualize_grid needs a grid".into()),
        ("bounces negative", None, vec!["-bounces", "-2"], "-bounces: a depth must be between 0 and 64, found -2".into()),
        ("depth with equal range", None, vec!["-depth", "1", "1", "d.tga"], "-depth: t0 and t1 must differ".into()),
        ("no samples", None, vec!["-random_samples", "0"], "-random_samples: a sample count must be between 1 and 65536, found 0".into()),
        ("negative samples", None, vec!["-jittered_samples", "-4"], "-jittered_samples: a sample count must be between 1 and 65536, found -4".into()),
        (
            "samples not a square",
            None,
            vec!["-uniform_samples", "8"],
            "-uniform_samples places samples on a square grid: the count must be a perfect square (4, 9, 16, ...), found 8".into(),
        ),
        ("zero filter radius", None, vec!["-tent_filter", "0"], "-tent_filter: a radius must be above 0 and at most 64 pixels, found 0".into()),
        ("negative sigma", None, vec!["-gaussian_filter", "-1"], "-gaussian_filter: a sigma must be above 0 and at most 64 pixels, found -1".into()),
        ("zoom zero", None, vec!["-render_samples", "s.tga", "0"], "-render_samples: the zoom must be between 1 and 64, found 0".into()),
        ("zoom missing", None, vec!["-render_filter", "f.tga"], "-render_filter expects the zoom, found the end of the command line".into()),
    ]
}

const BAD_PLY_HEADER: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty flaot x\nend_header\n";
const PLY_INDEX_OUT_OF_RANGE: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
    property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n";

#[test]
fn bad_input_table() {
    let cases = cases();
    assert!(cases.len() >= 25);
    for (name, scene, flags, expected) in cases {
        let dir = scratch_dir("bad");
        std::fs::write(dir.join("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap();
        std::fs::write(dir.join("bad.ply"), BAD_PLY_HEADER).unwrap();
        std::fs::write(dir.join("range.ply"), PLY_INDEX_OUT_OF_RANGE).unwrap();
        let scene_path = dir.join("scene.txt");
        let text = scene.unwrap_or_else(|| format!("{CAMERA}{MATS}{}", good_group()));
        std::fs::write(&scene_path, text).unwrap();
        let mut args = vec!["-input", scene_path.to_str().unwrap()];
        if !flags.contains(&"-output") {
            args.extend(["-output", "out.tga"]);
        }
        args.extend(flags.iter().copied());
        let out = gridtrace(&args, &dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let expected = expected
            .replace("SCENE", scene_path.to_str().unwrap())
            .replace("DIR", dir.to_str().unwrap());
        assert_eq!(out.status.code(), Some(2), "{name}: exit code; stderr:\n{stderr}");
        if std::env::var_os("SHOW_ALL").is_some() && !stderr.contains(&expected) {
            eprintln!("{name}:\n  want {expected}\n  got  {stderr}");
            continue;
        }
        assert!(
            stderr.contains(&expected),
            "{name}: expected\n  {expected}\nin stderr:\n  {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{name}: panicked");
        assert_eq!(stderr.lines().count(), 1, "{name}: one message, not {stderr:?}");
        let images: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|f| !["scene.txt", "bad.obj", "bad.ply", "range.ply"].contains(&f.as_str()))
            .collect();
        assert!(images.is_empty(), "{name}: left {images:?} behind");
    }
}

#[test]
fn unreadable_input_and_wrong_extension() {
    let dir = scratch_dir("bad-io");
    let out = gridtrace(&["-input", "missing.txt", "-output", "o.tga"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("gridtrace: missing.txt: "));
    std::fs::write(dir.join("scene.dat"), "").unwrap();
    let out = gridtrace(&["-input", "scene.dat"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("scene files end in .txt"));
    let out = gridtrace(&[], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("gridtrace demo"));
}

/// `bench --kernel` takes only a copy of the BVH's or the grid's walks
/// that this CPU runs; the refusals come before any file is read, and name
/// what would do.
#[test]
fn bench_refuses_a_kernel_it_cannot_run() {
    let dir = scratch_dir("bad-kernel");
    let base = ["bench", "--obj", "absent.obj", "--rays", "absent.rays"];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        let out = gridtrace(&args, &dir);
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        stderr
    };
    let stderr = run(&["--kernel", "neon-16"]);
    assert!(stderr.contains("this CPU runs the BVH kernels "), "{stderr}");
    assert!(stderr.contains("found `neon-16`"), "{stderr}");
    assert!(
        stderr.contains("sse") || stderr.contains("scalar"),
        "the 4-wide copy runs everywhere: {stderr}"
    );
    let stderr = run(&["--grid", "auto", "--kernel", "sse-4"]);
    assert!(stderr.contains("this CPU runs the grid kernels "), "{stderr}");
    assert!(stderr.contains("found `sse-4`"), "{stderr}");
    let stderr = run(&["--accel", "linear", "--kernel", "sse"]);
    assert!(stderr.contains("--accel linear has one"), "{stderr}");
    // A name this CPU runs passes the check, and the missing mesh is what fails.
    let stderr = run(&["--kernel", if cfg!(target_arch = "x86_64") { "sse" } else { "scalar" }]);
    assert!(stderr.contains("absent.obj"), "{stderr}");
}

/// A reader that stops early (`gridtrace bench ... | head -3`) closes the
/// pipe; the binary ends quietly, by SIGPIPE as Unix tools do, instead of
/// panicking in `println!`.
#[cfg(unix)]
#[test]
fn a_closed_stdout_pipe_ends_the_process_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gridtrace"))
        .arg("--help")
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .expect("the gridtrace binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "stderr:\n{stderr}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "status {:?}, stderr:\n{stderr}",
        out.status
    );
}

/// Hostile input: a file that is not text is an error at its first bad
/// byte, and Groups nested a hundred thousand deep are an error, never a
/// stack overflow; both exit 2 and write nothing.
#[test]
fn binary_and_deeply_nested_scenes_are_located_errors() {
    let dir = scratch_dir("hostile");
    let run = |name: &str, bytes: &[u8]| {
        std::fs::write(dir.join(name), bytes).unwrap();
        let out = gridtrace(&["-input", name, "-output", "o.tga"], &dir);
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(!dir.join("o.tga").exists(), "{name}: an image was written");
        stderr
    };
    let stderr = run("binary.txt", b"Group {\n\x89PNG\r\n\x1a\n\x00\x00");
    assert!(
        stderr.contains("binary.txt:2:1: expected text, found the byte 0x89"),
        "{stderr}"
    );
    let stderr = run("nul.txt", b"Materials { numMaterials 0 \x00 }");
    assert!(
        stderr.contains("nul.txt:1:28: expected text, found a NUL byte"),
        "{stderr}"
    );
    let mut deep = String::from("Materials { numMaterials 1 PhongMaterial { } } Group { numObjects 1 MaterialIndex 0 ");
    deep += &"Group { numObjects 1 ".repeat(100_000);
    deep += "Sphere { center 0 0 0 radius 1 }";
    deep += &" }".repeat(100_001);
    let stderr = run("deep.txt", deep.as_bytes());
    assert!(stderr.contains("nest 1000 deep at most"), "{stderr}");
}
