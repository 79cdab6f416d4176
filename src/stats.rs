//! Ray-tracing statistics as the course defines them (docs/scene-format.md, "Statistics").
//!
//! Counters are plain integers owned by one thread (one per render tile) and
//! merged once at the end: no atomics in the hot loop, and the totals do not
//! depend on how tiles were spread over threads.

use crate::geometry::Aabb;
use std::fmt::Write;
use std::time::Duration;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayStats {
    /// Eye, reflected and refracted rays actually traced.
    pub non_shadow_rays: u64,
    pub shadow_rays: u64,
    /// Ray/primitive tests (sphere, plane, triangle), hit or not.
    pub intersections: u64,
    /// Grid cells entered by marches.
    pub cells_traversed: u64,
}

impl RayStats {
    pub fn merge(&mut self, other: &RayStats) {
        self.non_shadow_rays += other.non_shadow_rays;
        self.shadow_rays += other.shadow_rays;
        self.intersections += other.intersections;
        self.cells_traversed += other.cells_traversed;
    }

    pub fn rays(&self) -> u64 {
        self.non_shadow_rays + self.shadow_rays
    }
}

/// What the statistics block reports besides the counters.
#[derive(Clone, Copy, Debug)]
pub struct RenderSummary {
    pub width: u32,
    pub height: u32,
    /// `None` when the scene has no bounded primitive.
    pub scene_bounds: Option<Aabb>,
    /// Grid resolution, or zeros without a grid.
    pub grid_cells: [u32; 3],
    pub elapsed: Duration,
    pub stats: RayStats,
}

const RULE: &str = "********************************************";

/// The course's Fall 2003 block: same labels, same order, the label padded to
/// 27 columns after two spaces. Deviations (documented in the README): the
/// time carries milliseconds and the rates divide by the measured time
/// (at least 1 ms) instead of whole seconds forced to at least 1; a scene with
/// no bounded object prints `NULL` bounds; counts are 64-bit.
pub fn format_block(s: &RenderSummary) -> String {
    let mut out = String::new();
    let field = |out: &mut String, label: &str, value: String| {
        let _ = writeln!(out, "  {label:<27}{value}");
    };
    out.push_str(RULE);
    out.push('\n');
    out.push_str("RAY TRACING STATISTICS\n");
    let ms = s.elapsed.as_millis();
    let (h, m, sec, milli) = (ms / 3_600_000, ms / 60_000 % 60, ms / 1000 % 60, ms % 1000);
    field(&mut out, "total time", format!("{h}:{m:02}:{sec:02}.{milli:03}"));
    field(
        &mut out,
        "num pixels",
        format!("{} ({}x{})", s.width as u64 * s.height as u64, s.width, s.height),
    );
    let bounds = match s.scene_bounds {
        Some(b) => format!(
            "({:.2} {:.2} {:.2}) -> ({:.2} {:.2} {:.2})",
            b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
        ),
        None => "NULL".to_string(),
    };
    field(&mut out, "scene bounds", bounds);
    let [nx, ny, nz] = s.grid_cells;
    field(
        &mut out,
        "num grid cells",
        format!("{} ({nx}x{ny}x{nz})", nx as u64 * ny as u64 * nz as u64),
    );
    let st = &s.stats;
    field(&mut out, "num non-shadow rays", st.non_shadow_rays.to_string());
    field(&mut out, "num shadow rays", st.shadow_rays.to_string());
    field(&mut out, "total intersections", st.intersections.to_string());
    field(&mut out, "total cells traversed", st.cells_traversed.to_string());
    let seconds = (s.elapsed.as_secs_f64()).max(0.001);
    let rays = st.rays() as f64;
    let ratio = |a: u64| if rays > 0.0 { a as f64 / rays } else { 0.0 };
    field(&mut out, "rays per second", format!("{:.1}", rays / seconds));
    let pixels = (s.width as u64 * s.height as u64).max(1) as f64;
    field(&mut out, "rays per pixel", format!("{:.1}", rays / pixels));
    field(
        &mut out,
        "intersections per ray",
        format!("{:.1}", ratio(st.intersections)),
    );
    field(
        &mut out,
        "cells traversed per ray",
        format!("{:.1}", ratio(st.cells_traversed)),
    );
    out.push_str(RULE);
    out.push('\n');
    out
}

/// A JSON value, enough for the statistics record: written by hand, as
/// the record is one flat-ish object of numbers and strings.
#[derive(Clone, Debug, PartialEq)]
pub enum Json {
    Null,
    Int(u64),
    Number(f64),
    Text(String),
    List(Vec<Json>),
    Object(Vec<(&'static str, Json)>),
}

impl std::fmt::Display for Json {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Json::Null => f.write_str("null"),
            Json::Int(v) => write!(f, "{v}"),
            // JSON has no NaN or infinity.
            Json::Number(v) if !v.is_finite() => f.write_str("null"),
            Json::Number(v) => write!(f, "{v}"),
            Json::Text(t) => {
                f.write_str("\"")?;
                for c in t.chars() {
                    match c {
                        '"' => f.write_str("\\\"")?,
                        '\\' => f.write_str("\\\\")?,
                        c if (c as u32) < 0x20 => write!(f, "\\u{:04x}", c as u32)?,
                        c => write!(f, "{c}")?,
                    }
                }
                f.write_str("\"")
            }
            Json::List(items) => {
                f.write_str("[")?;
                for (k, item) in items.iter().enumerate() {
                    if k > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{item}")?;
                }
                f.write_str("]")
            }
            Json::Object(fields) => {
                f.write_str("{")?;
                for (k, (name, value)) in fields.iter().enumerate() {
                    if k > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{}: {value}", Json::Text(name.to_string()))?;
                }
                f.write_str("}")
            }
        }
    }
}

/// The seconds each phase of a render took, from the start of the command.
#[derive(Clone, Copy, Debug, Default)]
pub struct Phases {
    /// Reading the scene file and its meshes.
    pub parse: Duration,
    /// Flattening the scene's groups and transforms into world primitives.
    pub flatten: Duration,
    /// Building the acceleration structure.
    pub build: Duration,
    pub render: Duration,
    /// Writing the images.
    pub write: Duration,
}

/// What a structure reports of itself in the record.
#[derive(Clone, Debug, Default)]
pub struct StructureFigures {
    pub name: &'static str,
    pub kernel: Option<String>,
    pub grid_cells: [u32; 3],
    /// Primitive references stored in grid cells.
    pub grid_references: usize,
    pub child_grids: usize,
    pub bvh_nodes: usize,
    pub bvh_depth: usize,
    pub octree_nodes: usize,
    pub octree_depth: u32,
    pub bytes: usize,
}

/// The machine-readable statistics: every counter of the block, the
/// phases' times and the structure's figures (documented field by field
/// in docs/stats.schema.json).
pub fn stats_record(
    command_line: &[String],
    summary: &RenderSummary,
    samples_per_pixel: u32,
    phases: &Phases,
    structure: &StructureFigures,
) -> Json {
    let st = &summary.stats;
    let seconds = |d: Duration| Json::Number(d.as_secs_f64());
    let bounds = match summary.scene_bounds {
        Some(b) => Json::List(
            [b.min, b.max]
                .iter()
                .map(|p| Json::List(p.to_array().iter().map(|&c| Json::Number(c as f64)).collect()))
                .collect(),
        ),
        None => Json::Null,
    };
    let cells = Json::List(structure.grid_cells.iter().map(|&c| Json::Int(c as u64)).collect());
    Json::Object(vec![
        ("format", Json::Text("gridtrace-stats-1".into())),
        (
            "command_line",
            Json::List(command_line.iter().map(|w| Json::Text(w.clone())).collect()),
        ),
        ("width", Json::Int(summary.width as u64)),
        ("height", Json::Int(summary.height as u64)),
        ("samples_per_pixel", Json::Int(samples_per_pixel as u64)),
        ("scene_bounds", bounds),
        (
            "counters",
            Json::Object(vec![
                ("non_shadow_rays", Json::Int(st.non_shadow_rays)),
                ("shadow_rays", Json::Int(st.shadow_rays)),
                ("intersections", Json::Int(st.intersections)),
                ("cells_traversed", Json::Int(st.cells_traversed)),
            ]),
        ),
        (
            "seconds",
            Json::Object(vec![
                ("parse", seconds(phases.parse)),
                ("flatten", seconds(phases.flatten)),
                ("build", seconds(phases.build)),
                ("render", seconds(phases.render)),
                ("write", seconds(phases.write)),
                ("first_pixel", seconds(phases.parse + phases.flatten + phases.build)),
            ]),
        ),
        (
            "structure",
            Json::Object(vec![
                ("name", Json::Text(structure.name.into())),
                ("kernel", structure.kernel.clone().map_or(Json::Null, Json::Text)),
                ("grid_cells", cells),
                ("grid_references", Json::Int(structure.grid_references as u64)),
                ("child_grids", Json::Int(structure.child_grids as u64)),
                ("bvh_nodes", Json::Int(structure.bvh_nodes as u64)),
                ("bvh_depth", Json::Int(structure.bvh_depth as u64)),
                ("octree_nodes", Json::Int(structure.octree_nodes as u64)),
                ("octree_depth", Json::Int(structure.octree_depth as u64)),
                ("bytes", Json::Int(structure.bytes as u64)),
            ]),
        ),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn block_has_the_course_layout() {
        let s = RenderSummary {
            width: 300,
            height: 300,
            scene_bounds: Some(Aabb::new(Vec3::splat(-1.0), Vec3::new(1.0, 1.0, 1.5))),
            grid_cells: [0, 0, 0],
            elapsed: Duration::from_millis(2500),
            stats: RayStats {
                non_shadow_rays: 90000,
                shadow_rays: 31656,
                intersections: 1080000,
                cells_traversed: 0,
            },
        };
        let text = format_block(&s);
        let expect = "\
********************************************
RAY TRACING STATISTICS
  total time                 0:00:02.500
  num pixels                 90000 (300x300)
  scene bounds               (-1.00 -1.00 -1.00) -> (1.00 1.00 1.50)
  num grid cells             0 (0x0x0)
  num non-shadow rays        90000
  num shadow rays            31656
  total intersections        1080000
  total cells traversed      0
  rays per second            48662.4
  rays per pixel             1.4
  intersections per ray      8.9
  cells traversed per ray    0.0
********************************************
";
        assert_eq!(text, expect);
    }
}
