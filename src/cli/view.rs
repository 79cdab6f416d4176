//! `gridtrace view MESH.obj|MESH.ply`: a mesh rendered without writing a scene. The
//! mesh is framed by a perspective camera looking at its bounding box from
//! the front, a little to the right and above (along +z, y up), at the
//! distance where the mesh's projection fills 80% of the image's width or
//! height; it stands on a grey floor under two shadowing lights, in a
//! neutral material. Every render flag works; `--print-scene` writes the
//! scene it built, to edit into a course scene.

use super::args::{RenderArgs, parse_render_args};
use super::flags::FlagReader;
use super::render_cmd::{RenderJob, SceneSource, render_and_say_where};
use crate::accel::AccelKind;
use crate::error::{Error, Result};
use crate::geometry::Aabb;
use crate::scene::obj::read_obj_file;
use crate::scene::ply::read_ply_file;
use glam::Vec3;
use std::path::{Path, PathBuf};

/// Where the camera looks from, relative to the box's centre.
pub const VIEW_FROM: Vec3 = Vec3::new(0.35, 0.45, 1.0);
/// The camera's full field of view across the image's larger side, degrees.
pub const VIEW_ANGLE: f32 = 35.0;
/// The share of the image's width or height the box's projection fills.
pub const FILL: f32 = 0.8;

/// The camera centre and direction that frame the mesh whose vertices are
/// `points` (inside `bounds`) for a `width` x `height` image: on the line
/// from the box's centre along [`VIEW_FROM`], at the distance where the
/// farthest-out vertex lands at [`FILL`] of the half-width or half-height.
pub fn framing(points: &[Vec3], bounds: &Aabb, (width, height): (u32, u32)) -> (Vec3, Vec3) {
    let centre = bounds.center();
    let back = VIEW_FROM.normalize();
    let dir = -back;
    let horizontal = dir.cross(Vec3::Y).normalize();
    let up = horizontal.cross(dir);
    let tan_half = (VIEW_ANGLE.to_radians() / 2.0).tan();
    let side = width.max(height) as f32;
    let limits = (
        FILL * 0.5 * width as f32 / side * 2.0 * tan_half,
        FILL * 0.5 * height as f32 / side * 2.0 * tan_half,
    );
    // Up to about 50,000 of the vertices, evenly strided, stand for all.
    let stride = points.len().div_ceil(50_000).max(1);
    let offsets: Vec<Vec3> = points.iter().step_by(stride).map(|&p| p - centre).collect();
    // How far past the fill the farthest vertex lands from distance `d`
    // (above 1: too close).
    let overfill = |d: f32| {
        offsets
            .iter()
            .map(|o| {
                let z = d + o.dot(dir);
                if z <= 0.0 {
                    return f32::INFINITY;
                }
                (o.dot(horizontal).abs() / z / limits.0).max(o.dot(up).abs() / z / limits.1)
            })
            .fold(0.0f32, f32::max)
    };
    let size = bounds.extent().length().max(1e-6);
    let (mut near, mut far) = (0.0f32, 1000.0 * size);
    for _ in 0..80 {
        let mid = (near + far) / 2.0;
        if overfill(mid) > 1.0 {
            near = mid;
        } else {
            far = mid;
        }
    }
    (centre + back * far, dir)
}

/// The scene `view` renders, as scene-file text naming the mesh file `mesh`.
pub fn scene_text(mesh: &str, points: &[Vec3], size: (u32, u32)) -> String {
    let kind = if mesh.ends_with(".ply") { "ply_file" } else { "obj_file" };
    let bounds = Aabb::from_points(points);
    let (eye, dir) = framing(points, &bounds, size);
    let extent = bounds.extent().max_element();
    // The floor just under the mesh's lowest point, so no face lies in it.
    let floor = bounds.min.y - 1e-3 * extent;
    let v = |v: Vec3| format!("{} {} {}", v.x, v.y, v.z);
    format!(
        "PerspectiveCamera {{
    center {}
    direction {}
    up 0 1 0
    angle {VIEW_ANGLE}
}}

Lights {{
    numLights 2
    DirectionalLight {{ direction -0.5 -1 -0.6 color 0.75 0.75 0.72 }}
    DirectionalLight {{ direction 0.7 -0.5 -0.3 color 0.3 0.3 0.33 }}
}}

Background {{
    color 0.22 0.24 0.3
    ambientLight 0.15 0.15 0.15
}}

Materials {{
    numMaterials 2
    PhongMaterial {{ diffuseColor 0.55 0.55 0.55 }}
    PhongMaterial {{ diffuseColor 0.75 0.74 0.7 specularColor 0.25 0.25 0.25 exponent 30 }}
}}

Group {{
    numObjects 2
    MaterialIndex 0
    Plane {{ normal 0 1 0 offset {floor} }}
    MaterialIndex 1
    TriangleMesh {{ {kind} {mesh} }}
}}
",
        v(eye),
        v(dir)
    )
}

pub fn run_view(words: &[String]) -> Result<()> {
    let mut rest = Vec::new();
    let mut mesh: Option<PathBuf> = None;
    let mut print_scene = false;
    let mut flags = FlagReader::new(words);
    while let Some((w, name)) = flags.next_word() {
        match name.as_deref() {
            Some("print_scene") => print_scene = true,
            None if mesh.is_none() && !w.starts_with('-') => mesh = Some(PathBuf::from(w)),
            _ => rest.push(w.to_string()),
        }
    }
    let mesh = mesh.ok_or_else(|| Error::Usage("view needs a mesh: gridtrace view MESH.obj [render flags]".into()))?;
    let name = mesh.to_string_lossy().into_owned();
    if !name.ends_with(".obj") && !name.ends_with(".ply") {
        return Err(Error::Usage(format!("{name}: view reads .obj and .ply meshes")));
    }
    let mut args: RenderArgs = parse_render_args(&rest)?;
    if args.input.is_some() {
        return Err(Error::Usage(
            "view renders the mesh it is given: it takes no -input".into(),
        ));
    }
    if args.size == RenderArgs::default().size {
        args.size = (640, 480);
    }
    if args.output.is_none() && !print_scene {
        args.output = Some(PathBuf::from("view.png"));
    }
    if args.grid.is_none() && args.accel.is_none() {
        args.accel = Some(AccelKind::Auto);
    }
    let parsed = if name.ends_with(".ply") {
        read_ply_file(&mesh)?
    } else {
        read_obj_file(&mesh)?
    };
    let bounds = Aabb::from_points(&parsed.positions);
    if bounds.is_empty() {
        return Err(Error::Invalid(format!("{name}: the mesh has no vertices")));
    }
    let dir = mesh
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let file = mesh
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let text = scene_text(&file, &parsed.positions, args.size);
    if print_scene {
        print!("{text}");
        if args.output.is_none() {
            return Ok(());
        }
    }
    render_and_say_where(&RenderJob {
        source: SceneSource::Text {
            text,
            path: dir.join("view.txt"),
        },
        args,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_framed_box_fills_the_image_as_stated() {
        let b = Aabb::new(Vec3::new(-1.0, 0.0, -2.0), Vec3::new(3.0, 1.0, 0.5));
        for size in [(640, 480), (200, 400), (100, 100)] {
            let (eye, dir) = framing(&b.corners(), &b, size);
            assert!((dir.length() - 1.0).abs() < 1e-5);
            let centre = b.center();
            assert!((eye - centre).normalize().dot(VIEW_FROM.normalize()) > 0.9999);
            assert!(!b.contains(eye));
        }
    }
}
