//! Hostile input: numbers at the edges of what a float holds in every
//! field, degenerate geometry and cameras, counts that lie, requests that
//! would take the machine's memory, and a file-size limit while writing.
//! Each is a clear error or a sensible picture: never a panic, a hang, a
//! NaN pixel or a partial file.

mod common;

use common::*;

/// A scene that uses every kind of number field: both cameras' fields
/// (perspective here), each light, Phong fields with reflection,
/// refraction and blur, a solid texture, each primitive, a transform, and a
/// mesh.
const EVERY_FIELD: &str = "PerspectiveCamera { center 0 1 8 direction 0 -0.1 -1 up 0 1 0 angle 40 }
Lights { numLights 3
  DirectionalLight { direction -0.3 -1 -0.5 color 0.8 0.8 0.8 }
  PointLight { position 2 3 2 color 0.6 0.6 0.6 attenuation 1 0.1 0.01 }
  QuadLight { corner -1 4 -1 edge1 2 0 0 edge2 0 0 2 color 1 1 1 }
}
Background { color 0.1 0.2 0.3 ambientLight 0.2 0.2 0.2 }
Materials { numMaterials 3
  PhongMaterial { diffuseColor 0.8 0.3 0.3 specularColor 0.5 0.5 0.5 exponent 20
    reflectiveColor 0.3 0.3 0.3 transparentColor 0.2 0.2 0.2 indexOfRefraction 1.5 blur 5 }
  PhongMaterial { diffuseColor 0.2 0.7 0.2 }
  Checkerboard { Transform { Scale 2 2 2 }
    materialIndex 0 materialIndex 1 }
}
Group { numObjects 5
  MaterialIndex 0 Sphere { center 0 1 0 radius 1 }
  MaterialIndex 2 Plane { normal 0 1 0 offset -1 }
  MaterialIndex 1 Triangle { vertex0 -3 0 -2 vertex1 -1 0 -2 vertex2 -2 2 -2 }
  MaterialIndex 1 Transform { Translate 2 0 0 Scale 0.5 1 0.5 ZRotate 30 Sphere { center 0 1 0 radius 1 } }
  Transform { Translate -2 0 1 UniformScale 0.8 TriangleMesh { obj_file m.obj } }
}
";

/// Byte ranges of the numbers in a scene text.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in text.char_indices().chain([(text.len(), ' ')]) {
        if c.is_whitespace() {
            if let Some(s) = start.take()
                && text[s..i].parse::<f64>().is_ok()
            {
                out.push((s, i));
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    out
}

/// Every number of the scene replaced, one at a time, by NaN, the
/// infinities, 1e38, -1e38, 0 and a subnormal: the scene is a located
/// error, or it renders through every structure to brute force's picture
/// with no NaN pixel (`selfcheck::render_all`, the render fuzz target's
/// check).
#[test]
fn every_field_at_the_edges_of_a_float_is_an_error_or_a_clean_picture() {
    let fields = numbers(EVERY_FIELD);
    assert!(fields.len() >= 100, "{} numbers", fields.len());
    let mut errors = 0;
    let mut rendered = 0;
    for &(s, e) in &fields {
        for value in ["nan", "inf", "-inf", "1e38", "-1e38", "0", "1e-40"] {
            let text = format!("{}{value}{}", &EVERY_FIELD[..s], &EVERY_FIELD[e..]);
            let parsed = gridtrace::scene::parse_scene_with_meshes(
                &text,
                "edge.txt".as_ref(),
                &[(
                    "m.obj",
                    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 2 4\nf 2 3 4\n",
                )],
            );
            match parsed.map(gridtrace::render::Scene::from_desc) {
                Ok(Ok(_)) => rendered += 1,
                Ok(Err(e)) | Err(e) => {
                    let message = e.to_string();
                    assert!(!message.is_empty());
                    errors += 1;
                }
            }
            let outcome = std::panic::catch_unwind(|| gridtrace::selfcheck::render_all(text.as_bytes()));
            assert!(
                outcome.is_ok(),
                "`{}` in place of `{}` at byte {s}",
                value,
                &EVERY_FIELD[s..e]
            );
        }
    }
    assert!(errors > 0 && rendered > 0, "{errors} errors, {rendered} renders");
}

fn run(dir: &std::path::Path, args: &[&str]) -> (Option<i32>, String) {
    let out = gridtrace(args, dir);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    (out.status.code(), stderr)
}

/// Degenerate geometry and cameras render or fail clearly: zero-area
/// triangles, zero-radius spheres, a zero scale, a camera direction of
/// zero or along `up`, and a one-pixel image.
#[test]
fn degenerate_geometry_and_cameras() {
    let dir = scratch_dir("degenerate");
    let mats = "Materials { numMaterials 1 PhongMaterial { diffuseColor 1 1 1 } }\n\
                Lights { numLights 1 DirectionalLight { direction 0 -1 -1 color 1 1 1 } }\n";
    let camera = "PerspectiveCamera { center 0 0 5 direction 0 0 -1 up 0 1 0 angle 30 }\n";
    let cases: [(&str, String, Option<&str>); 6] = [
        (
            "zero-area triangle",
            format!(
                "{camera}{mats}Group {{ numObjects 1 MaterialIndex 0 Triangle {{ vertex0 0 0 0 vertex1 1 1 1 vertex2 2 2 2 }} }}"
            ),
            None,
        ),
        (
            "zero-radius sphere",
            format!("{camera}{mats}Group {{ numObjects 1 MaterialIndex 0 Sphere {{ center 0 0 0 radius 0 }} }}"),
            Some("radius"),
        ),
        (
            "zero scale",
            format!(
                "{camera}{mats}Group {{ numObjects 1 MaterialIndex 0 Transform {{ Scale 0 1 1 Sphere {{ center 0 0 0 radius 1 }} }} }}"
            ),
            Some("singular"),
        ),
        (
            "camera direction zero",
            format!(
                "PerspectiveCamera {{ center 0 0 5 direction 0 0 0 up 0 1 0 angle 30 }}\n{mats}Group {{ numObjects 0 }}"
            ),
            Some("direction"),
        ),
        (
            "camera direction along up",
            format!(
                "PerspectiveCamera {{ center 0 0 5 direction 0 2 0 up 0 1 0 angle 30 }}\n{mats}Group {{ numObjects 0 }}"
            ),
            Some("up"),
        ),
        (
            "one pixel",
            format!("{camera}{mats}Group {{ numObjects 1 MaterialIndex 0 Sphere {{ center 0 0 0 radius 1 }} }}"),
            None,
        ),
    ];
    for (name, scene, error) in cases {
        std::fs::write(dir.join("s.txt"), scene).unwrap();
        let _ = std::fs::remove_file(dir.join("o.tga"));
        let size = if name == "one pixel" { "1" } else { "16" };
        let (code, stderr) = run(
            &dir,
            &["-input", "s.txt", "-size", size, size, "-output", "o.tga", "-quiet"],
        );
        match error {
            None => {
                assert_eq!(code, Some(0), "{name}: {stderr}");
                let (w, h, _) = read_tga(&dir.join("o.tga"));
                assert_eq!((w, h), (size.parse().unwrap(), size.parse().unwrap()), "{name}");
            }
            Some(word) => {
                assert_eq!(code, Some(2), "{name}: {stderr}");
                assert!(stderr.contains(word), "{name}: `{word}` not in {stderr}");
                assert!(!dir.join("o.tga").exists(), "{name}: wrote an image");
            }
        }
    }
}

/// The peak resident memory of the largest child process so far, in KB.
fn children_peak_kb() -> i64 {
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage fills the struct it is given.
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    usage.ru_maxrss
}

/// Counts that lie and requests past the memory budget are refused before
/// anything is allocated from them, with the figure they would need; no
/// run of this test takes more than 64 MB.
#[test]
fn lying_counts_and_requests_past_the_budget_are_refused_up_front() {
    let dir = scratch_dir("budget");
    std::fs::write(
        dir.join("lies.txt"),
        "Materials { numMaterials 1 PhongMaterial { } } Group { numObjects 2000000000 }",
    )
    .unwrap();
    assert!(std::fs::metadata(dir.join("lies.txt")).unwrap().len() <= 100);
    let (code, stderr) = run(&dir, &["-input", "lies.txt", "-output", "o.png"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("numObjects"), "{stderr}");

    let bunny = scenes_dir().join("assignment6/bunny_1k.obj");
    std::fs::copy(&bunny, dir.join("bunny.obj")).unwrap();
    // The bunny's 1k triangles placed 3^10 = 59049 times by nested groups:
    // 59M triangles from a 2 MB scene, each copied when flattened.
    let mut nested = String::from("TriangleMesh { obj_file bunny.obj }");
    for _ in 0..10 {
        nested = format!("Group {{ numObjects 3 {nested} {nested} {nested} }}");
    }
    let instanced = format!(
        "OrthographicCamera {{ center 0 0 10 direction 0 0 -1 up 0 1 0 size 5 }}\n\
         Materials {{ numMaterials 1 PhongMaterial {{ }} }}\nGroup {{ numObjects 1 MaterialIndex 0 {nested} }}\n"
    );
    std::fs::write(dir.join("instanced.txt"), &instanced).unwrap();

    let cases: [(&[&str], &str); 6] = [
        (
            &["-input", "lies.txt", "-size", "16384", "16384", "-max_memory", "1G"],
            "a 16384x16384 image would need",
        ),
        (
            &[
                "-input",
                "lies.txt",
                "-size",
                "2000",
                "2000",
                "-jittered_samples",
                "4096",
                "-tent_filter",
                "1",
            ],
            "keeping 4096 samples a pixel of a 2000x2000 image",
        ),
        (
            &[
                "-input",
                "lies.txt",
                "-grid",
                "400",
                "400",
                "400",
                "-max_memory",
                "256M",
            ],
            "a grid of 400x400x400 cells",
        ),
        (
            &["-input", "instanced.txt", "-max_memory", "2G"],
            "the flattened scene (",
        ),
        (
            &["-input", "instanced.txt", "-size", "1", "1", "-max_memory", "20K"],
            "the mesh bunny.obj",
        ),
        (
            &["-input", "lies.txt", "-max_memory", "lots"],
            "-max_memory expects a size",
        ),
    ];
    for (args, expected) in cases {
        let mut args = args.to_vec();
        args.extend(["-output", "o.png"]);
        let (code, stderr) = run(&dir, &args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: `{expected}` not in {stderr}");
        assert!(stderr.contains("-max_memory") || expected.starts_with('-'), "{stderr}");
        assert!(!dir.join("o.png").exists());
    }
    let peak = children_peak_kb();
    assert!(peak < 64 * 1024, "a refused run peaked at {peak} KB");
}

/// A file-size limit (`ulimit -f`) passed while writing, as a full disk
/// would be: the error names the file, exit code 1 (not the user's
/// error), no temporary file remains and the old image is untouched.
#[test]
fn a_file_size_limit_while_writing_is_an_error_that_names_the_file() {
    let dir = scratch_dir("ulimit");
    std::fs::write(dir.join("big.png"), b"the old picture").unwrap();
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f 8 && exec '{}' demo -size 256 192 -output big.png -quiet",
            env!("CARGO_BIN_EXE_gridtrace")
        ))
        .current_dir(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("big.png") && stderr.contains("File too large"),
        "{stderr}"
    );
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["big.png"], "files left: {left:?}");
    assert_eq!(std::fs::read(dir.join("big.png")).unwrap(), b"the old picture");
}

/// `/dev/stdout` works as `-` does (PNG on standard output, statistics on
/// stderr); a folder as the output is refused as a folder.
#[test]
fn dev_stdout_and_a_folder_as_the_output() {
    let dir = scratch_dir("stdout-path");
    let out = gridtrace(&["demo", "-size", "16", "12", "-output", "/dev/stdout"], &dir);
    assert_eq!(out.status.code(), Some(0));
    assert!(out.stdout.starts_with(b"\x89PNG\r\n\x1a\n"));
    assert!(String::from_utf8_lossy(&out.stderr).contains("RAY TRACING STATISTICS"));
    let (code, stderr) = run(&dir, &["demo", "-size", "16", "12", "-output", dir.to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(stderr.contains("is a folder"), "{stderr}");
}
