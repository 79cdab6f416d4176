//! Meshes as people bring them: PLY files, smooth shading's inputs, and
//! `gridtrace view` on every real-world mesh of the course data.

mod common;

use common::*;
use gridtrace::scene::obj::read_obj_file;
use gridtrace::scene::ply::{parse_ply, write_ply};

/// The Stanford bunny and the dragon written as PLY by our own writer, in
/// ASCII, little-endian and big-endian binary, read back to the same
/// vertices and triangles as the OBJ; as a scene's `ply_file` they render
/// the OBJ's picture byte for byte.
#[test]
fn ply_twins_of_the_obj_meshes_read_the_same() {
    let meshes = shared_dir().join("scenes/meshes");
    for name in ["stanford-bunny", "dragon"] {
        let obj = read_obj_file(&meshes.join(format!("{name}.obj"))).unwrap();
        for binary in [None, Some(false), Some(true)] {
            let bytes = write_ply(&obj, binary);
            let ply = parse_ply(&bytes, format!("{name}.ply").as_ref()).unwrap();
            assert_eq!(ply.positions, obj.positions, "{name} {binary:?}");
            assert_eq!(ply.triangles, obj.triangles, "{name} {binary:?}");
        }
    }
    let dir = scratch_dir("ply-scene");
    let obj = meshes.join("stanford-bunny.obj");
    std::fs::copy(&obj, dir.join("bunny.obj")).unwrap();
    let mesh = read_obj_file(&obj).unwrap();
    std::fs::write(dir.join("bunny.ply"), write_ply(&mesh, Some(true))).unwrap();
    let render = |kind: &str, file: &str| {
        let o = gridtrace(
            &[
                "view",
                file,
                "-size",
                "64",
                "48",
                "-output",
                &format!("{kind}.tga"),
                "-quiet",
            ],
            &dir,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        read_tga(&dir.join(format!("{kind}.tga"))).2
    };
    assert!(
        render("obj", "bunny.obj") == render("ply", "bunny.ply"),
        "the PLY renders differently"
    );
}

/// `gridtrace view` frames every real-world mesh: the mesh's pixels (those
/// whose normal is not the floor's straight up) span 50 to 95% of the
/// image's width or height, and `--print-scene` prints a scene that
/// renders the same picture as a course scene file.
#[test]
fn view_frames_every_mesh() {
    let dir = scratch_dir("view");
    let meshes = shared_dir().join("scenes/meshes");
    let mut names: Vec<_> = std::fs::read_dir(&meshes)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .collect();
    names.sort();
    assert!(names.len() >= 4, "{names:?}");
    let (w, h) = (160usize, 120usize);
    for mesh in &names {
        let m = mesh.to_str().unwrap();
        let o = gridtrace(
            &[
                "view", m, "-size", "160", "120", "-output", "v.tga", "-normals", "n.tga", "-quiet",
            ],
            &dir,
        );
        assert!(o.status.success(), "{m}: {}", String::from_utf8_lossy(&o.stderr));
        let (iw, ih, normals) = read_tga(&dir.join("n.tga"));
        assert_eq!((iw as usize, ih as usize), (w, h));
        let on_mesh = |x: usize, y: usize| normals[(y * w + x) * 3..(y * w + x) * 3 + 3] != [0, 255, 0];
        let columns: Vec<usize> = (0..w).filter(|&x| (0..h).any(|y| on_mesh(x, y))).collect();
        let rows: Vec<usize> = (0..h).filter(|&y| (0..w).any(|x| on_mesh(x, y))).collect();
        let span = |v: &[usize], n: usize| (v.last().unwrap() - v[0] + 1) as f64 / n as f64;
        let (sw, sh) = (span(&columns, w), span(&rows, h));
        assert!(
            (0.5..=0.95).contains(&sw) || (0.5..=0.95).contains(&sh),
            "{m}: the mesh spans {:.0}% of the width and {:.0}% of the height",
            sw * 100.0,
            sh * 100.0
        );
    }
    // The printed scene, saved beside the mesh's copy, renders the same bytes.
    let bunny = meshes.join("stanford-bunny.obj");
    let o = gridtrace(
        &["view", bunny.to_str().unwrap(), "-size", "160", "120", "--print-scene"],
        &dir,
    );
    assert!(o.status.success());
    std::fs::write(dir.join("bunny_view.txt"), &o.stdout).unwrap();
    std::fs::copy(&bunny, dir.join("stanford-bunny.obj")).unwrap();
    let a = gridtrace(
        &[
            "view",
            bunny.to_str().unwrap(),
            "-size",
            "160",
            "120",
            "-output",
            "a.tga",
            "-quiet",
        ],
        &dir,
    );
    let b = gridtrace(
        &[
            "-input",
            "bunny_view.txt",
            "-size",
            "160",
            "120",
            "-output",
            "b.tga",
            "-accel",
            "bvh",
            "-quiet",
        ],
        &dir,
    );
    assert!(
        a.status.success() && b.status.success(),
        "{}",
        String::from_utf8_lossy(&b.stderr)
    );
    assert!(
        read_tga(&dir.join("a.tga")).2 == read_tga(&dir.join("b.tga")).2,
        "the printed scene renders differently"
    );
}

/// `gridtrace convert` writes a PLY (binary little-endian unless asked)
/// that reads back to the OBJ's mesh; the dragon split into pieces reads
/// as it does whole; and `-stats_json` records the statistics block's
/// counters with each phase's time.
#[test]
fn convert_writes_a_ply_twin_and_stats_json_records_the_render() {
    let dir = scratch_dir("convert");
    let meshes = shared_dir().join("scenes/meshes");
    let obj_path = meshes.join("dragon.obj");
    let obj = read_obj_file(&obj_path).unwrap();
    let text = std::fs::read_to_string(&obj_path).unwrap();
    for pieces in [2, 5, 16] {
        let split = gridtrace::scene::obj::parse_obj_in_pieces(&text, &obj_path, pieces).unwrap();
        assert_eq!(split.positions, obj.positions, "{pieces} pieces");
        assert_eq!(split.triangles, obj.triangles, "{pieces} pieces");
    }
    for (flag, format) in [
        (None, "binary_little_endian"),
        (Some("--big-endian"), "binary_big_endian"),
        (Some("--ascii"), "ascii"),
    ] {
        let out = dir.join("dragon.ply");
        let mut args = vec!["convert", obj_path.to_str().unwrap(), out.to_str().unwrap()];
        args.extend(flag);
        let o = gridtrace(&args, &dir);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&out).unwrap();
        assert!(bytes.starts_with(format!("ply\nformat {format} 1.0").as_bytes()));
        let ply = parse_ply(&bytes, &out).unwrap();
        assert_eq!(
            (ply.positions, ply.triangles),
            (obj.positions.clone(), obj.triangles.clone())
        );
    }
    let o = gridtrace(&["convert", obj_path.to_str().unwrap(), "out.obj"], &dir);
    assert_eq!(o.status.code(), Some(2));

    let scene = dir.join("scene.txt");
    std::fs::write(
        &scene,
        "PerspectiveCamera { center 0 0.1 0.4 direction 0 0 -1 up 0 1 0 angle 40 }\n\
         Lights { numLights 1 DirectionalLight { direction 0 -1 -1 color 1 1 1 } }\n\
         Background { color 0 0 0 ambientLight 0.1 0.1 0.1 }\n\
         Materials { numMaterials 1 PhongMaterial { diffuseColor 0.8 0.8 0.8 } }\n\
         Group { numObjects 1 MaterialIndex 0 TriangleMesh { ply_file dragon.ply } }\n",
    )
    .unwrap();
    let o = gridtrace(
        &[
            "-input",
            "scene.txt",
            "-size",
            "40",
            "30",
            "-accel",
            "bvh",
            "-stats_json",
            "s.json",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let block = String::from_utf8_lossy(&o.stdout).to_string();
    let record = std::fs::read_to_string(dir.join("s.json")).unwrap();
    let number = |label: &str| {
        let line = block.lines().find(|l| l.trim_start().starts_with(label)).unwrap();
        line.split_whitespace().last().unwrap().to_string()
    };
    for (label, key) in [
        ("num non-shadow rays", "non_shadow_rays"),
        ("num shadow rays", "shadow_rays"),
        ("total intersections", "intersections"),
    ] {
        let field = format!("\"{key}\": {}", number(label));
        assert!(record.contains(&field), "{field} not in {record}");
    }
    for key in ["parse", "flatten", "build", "render", "write", "first_pixel"] {
        assert!(record.contains(&format!("\"{key}\": ")), "{key} not in {record}");
    }
    assert!(record.contains("\"name\": \"bvh\"") && record.contains("\"command_line\": [\"-input\", \"scene.txt\""));
}
