//! Whole-path checks over arbitrary bytes, run by the fuzz targets in
//! `fuzz/` and, over their committed corpora, by `tests/fuzz_corpus.rs`.
//! Each function accepts any input; it returns normally when gridtrace
//! keeps its promises (a located error or a picture) and panics where it
//! does not: a crash, a NaN pixel, or a structure whose closest hit differs
//! from brute force's.

use crate::accel::{self, AccelKind, BuildOptions};
use crate::geometry::Ray;
use crate::render::{Progress, ProgressMode, Scene, ShadingOptions, Tracer, pixel_to_plane, render};
use crate::scene::{
    lexer::text_of,
    obj::{parse_obj, parse_obj_in_pieces},
    parse_scene_with_meshes,
    ply::parse_ply,
};
use crate::stats::RayStats;
use std::path::Path;

/// A small mesh a fuzzed scene may name as `m.obj`.
const MESH: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 2 4\nf 2 3 4\n";

/// Scenes with more primitives than this are parsed but not rendered, so
/// each run stays short.
const MAX_RENDERED_PRIMITIVES: usize = 4096;

/// The scene tokenizer and parser: any bytes give a scene or an error.
pub fn scene(data: &[u8]) {
    if let Ok(text) = text_of(data, Path::new("fuzz.txt")) {
        let _ = parse_scene_with_meshes(text, Path::new("fuzz.txt"), &[("m.obj", MESH)]);
    }
}

/// The OBJ and PLY readers: any bytes give a mesh or an error, every
/// index of a mesh they return is in range, and an OBJ file split into
/// pieces reads as it does whole.
pub fn mesh(data: &[u8]) {
    let check = |m: &crate::scene::Mesh| {
        let n = m.positions.len() as u32;
        assert!(
            m.triangles.iter().flatten().all(|&i| i < n),
            "a vertex index out of range"
        );
        assert!(m.corner_normals.is_empty() || m.corner_normals.len() == m.triangles.len());
        let normals = m.normals.len() as u32;
        assert!(
            m.corner_normals.iter().flatten().all(|&i| i < normals || i == u32::MAX),
            "a normal index out of range"
        );
    };
    if let Ok(m) = parse_ply(data, Path::new("fuzz.ply")) {
        check(&m);
    }
    if let Ok(text) = text_of(data, Path::new("fuzz.obj")) {
        let whole = parse_obj(text, Path::new("fuzz.obj"));
        if let Ok(m) = &whole {
            check(m);
        }
        // Read in pieces the file gives the same mesh, or the same error.
        let split = parse_obj_in_pieces(text, Path::new("fuzz.obj"), 3);
        assert_eq!(
            whole.map_err(|e| e.to_string()),
            split.map_err(|e| e.to_string()),
            "the file read in pieces"
        );
    }
}

/// Scene text to a small picture through every structure: each eye ray's
/// closest hit is brute force's (the same primitive at the same distance),
/// the rendered images are identical, and no pixel is NaN.
pub fn render_all(data: &[u8]) {
    let Ok(text) = text_of(data, Path::new("fuzz.txt")) else {
        return;
    };
    let Ok(desc) = parse_scene_with_meshes(text, Path::new("fuzz.txt"), &[("m.obj", MESH)]) else {
        return;
    };
    let Ok(scene) = Scene::from_desc(desc) else {
        return;
    };
    if scene.world.primitive_count() > MAX_RENDERED_PRIMITIVES {
        return;
    }
    let (w, h) = (8, 6);
    let options = ShadingOptions {
        bounces: 2,
        light_samples: 2,
        ..ShadingOptions::default()
    };
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let eye_rays: Vec<Ray> = (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| {
            let (x, y) = pixel_to_plane(i, j, w, h);
            scene.camera.ray(x, y)
        })
        .collect();
    let tmin = scene.camera.tmin();
    let hits = |a: &dyn accel::Accelerator| {
        let mut stats = RayStats::default();
        eye_rays
            .iter()
            .map(|r| {
                a.intersect(&scene.world, r, tmin, f32::INFINITY, &mut stats)
                    .map(|h| (h.t.to_bits(), h.prim))
            })
            .collect::<Vec<_>>()
    };
    let picture = |a: &dyn accel::Accelerator| {
        let tracer = Tracer::new(&scene, a, options);
        let (frame, _) = render(&scene, &tracer, w, h, &progress);
        frame.colors()
    };
    let reference_hits = hits(&accel::Linear);
    let reference = picture(&accel::Linear);
    assert!(reference.iter().all(|c| !c.is_nan()), "a NaN pixel");
    for kind in [AccelKind::Grid, AccelKind::Nested, AccelKind::Octree, AccelKind::Bvh] {
        let Ok(built) = accel::build(&scene.world, kind, &BuildOptions::default()) else {
            continue;
        };
        assert_eq!(
            hits(built.accel()),
            reference_hits,
            "{kind:?}: closest hits differ from brute force"
        );
        let image = picture(built.accel());
        let same = image
            .iter()
            .zip(&reference)
            .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
        assert!(same, "{kind:?}: the picture differs from brute force");
    }
}
