//! The render command line: the course's flags as they are
//! (`-input f -size 200 200 -output o.tga -grid 10 10 10 -stats`) and the
//! conventional `--input f` / `--shade-back` spellings of the same flags.
//!
//! Parsing has two stages, as in ripgrep: [`parse_render_args`] only
//! validates words and values into [`RenderArgs`]; the render command then
//! derives settings (formats from extensions, the accelerator) from them.

use super::flags::{FlagReader, did_you_mean};
use crate::error::{Error, Result};
use crate::render::{Filter, Sampler};
use std::path::PathBuf;

/// One flag: its course spelling (without the dash), how many values it takes
/// and what they are.
pub struct FlagSpec {
    pub name: &'static str,
    pub values: &'static str,
    pub help: &'static str,
}

const fn flag(name: &'static str, values: &'static str, help: &'static str) -> FlagSpec {
    FlagSpec { name, values, help }
}

/// Every render flag: `--help` and the README's flag table are both made
/// from this list ([`flag_table`]; a test holds the README to it).
pub const FLAGS: &[FlagSpec] = &[
    flag("input", "<scene.txt>", "scene file to render (required)"),
    flag(
        "output",
        "<file>",
        "colour image; .tga, .png, .ppm or .exr by extension",
    ),
    flag("size", "<w> <h>", "image size in pixels (default 200 200)"),
    flag(
        "depth",
        "<t0> <t1> <file>",
        "depth image: t <= t0 white, t >= t1 and misses black",
    ),
    flag("normals", "<file>", "normal image: |nx| |ny| |nz| as RGB, misses black"),
    flag("shade_back", "", "light back faces with the flipped normal"),
    flag(
        "shadows",
        "",
        "cast shadow rays (the default; accepted for the 2004 command lines)",
    ),
    flag("no_shadows", "", "do not cast shadow rays"),
    flag(
        "bounces",
        "<n>",
        "reflection/refraction depth below an eye ray (default 0, at most 64)",
    ),
    flag(
        "weight",
        "<w>",
        "do not cast secondary rays whose weight falls below w (default 0)",
    ),
    flag(
        "grid",
        "<nx> <ny> <nz> | auto",
        "trace through a uniform grid of that many cells (the course's RayCastFast); auto sizes it",
    ),
    flag(
        "accel",
        "linear|grid|nested|octree|bvh|auto",
        "the structure for every ray: linear (brute force, the default), grid (the default with -grid), \
         nested (child grids in crowded cells), octree (adaptive, walked front to back), bvh, auto (linear below 8 primitives, else bvh)",
    ),
    flag("visualize_grid", "", "render the grid's occupied cells as opaque cubes"),
    flag("visualize_grid_count", "", "the same, coloured by primitives per cell"),
    flag(
        "smooth",
        "",
        "meshes without vertex normals get area-weighted ones and are shaded smoothly",
    ),
    flag(
        "flat",
        "",
        "meshes ignore their files' vertex normals and are shaded flat",
    ),
    flag(
        "mailbox",
        "",
        "grid: test each primitive once per ray (a per-thread mailbox) instead of packed SIMD cells",
    ),
    flag(
        "no_mailbox",
        "",
        "grid: the packed cells (the default; undoes -mailbox)",
    ),
    flag(
        "no_packets",
        "",
        "trace eye rays one at a time, not in packets (the same picture; tests counted differ)",
    ),
    flag(
        "stats",
        "",
        "accepted; the statistics block is printed anyway, as in the 2003 edition",
    ),
    flag("random_samples", "<n>", "n samples per pixel, uniformly at random"),
    flag(
        "uniform_samples",
        "<n>",
        "n samples per pixel on a regular grid (n a perfect square)",
    ),
    flag(
        "jittered_samples",
        "<n>",
        "n samples per pixel, one at random in each cell of a grid (n a perfect square)",
    ),
    flag(
        "sobol_samples",
        "<n>",
        "n samples per pixel from an Owen-scrambled Sobol' sequence (best at powers of two)",
    ),
    flag(
        "box_filter",
        "<r>",
        "pixels from their samples within a square of half-side r pixels",
    ),
    flag(
        "tent_filter",
        "<r>",
        "pixels from their samples weighted by a tent of radius r pixels",
    ),
    flag(
        "gaussian_filter",
        "<sigma>",
        "pixels from their samples weighted by a Gaussian of sigma pixels, cut at 2 sigma",
    ),
    flag(
        "render_samples",
        "<file> <zoom>",
        "image of where every sample fell, each pixel zoom x zoom",
    ),
    flag(
        "render_filter",
        "<file> <zoom>",
        "image of the filter's weights around the centre pixel",
    ),
    flag(
        "light_samples",
        "<n>",
        "shadow samples per shading point for each QuadLight (default 1), spread over the pixel's samples",
    ),
    flag(
        "seed",
        "<n>",
        "seed of every random number (default 0); the same seed, the same image",
    ),
    flag(
        "time_limit",
        "<seconds>",
        "stop the render after this long (exit code 3); nothing is written unless -write_partial",
    ),
    flag(
        "write_partial",
        "",
        "with -time_limit: write the unfinished image, its unrendered tiles black",
    ),
    flag(
        "crop",
        "<x0> <x1> <y0> <y1>",
        "render only columns x0..x1 and rows y0..y1 (from the top) of the frame, exactly as the whole render has them",
    ),
    flag(
        "tile",
        "<i>/<n>",
        "render tile i of n (bands of whole rows, from the top) for `gridtrace merge`; writes OUTPUT.tile beside the image",
    ),
    flag(
        "cost_image",
        "<file>",
        "a heat map of what each pixel's rays cost (see -cost), on the viridis map with its scale",
    ),
    flag(
        "cost",
        "tests|cells|time",
        "what -cost_image shows: primitive tests (the default), grid cells entered, or microseconds",
    ),
    flag(
        "max_memory",
        "<size>",
        "refuse, before allocating, an image, kept samples, grid or meshes needing more (512M, 4G; default: half the physical memory)",
    ),
    flag(
        "stats_json",
        "<file>",
        "the statistics, each phase's time and the structure's size as JSON (docs/stats.schema.json)",
    ),
    flag(
        "threads",
        "<n>",
        "worker threads (default: all cores); the image does not depend on it",
    ),
    flag("quiet", "", "no statistics, progress or notes; errors only"),
    flag(
        "gui",
        "",
        "the course's OpenGL preview: accepted, reported once as not used",
    ),
    flag(
        "tessellation",
        "<theta> <phi>",
        "the course's OpenGL preview: accepted, reported once as not used",
    ),
    flag(
        "gouraud",
        "",
        "the course's OpenGL preview: accepted, reported once as not used",
    ),
];

/// The render flags as a Markdown table, for the README.
pub fn flag_table() -> String {
    let cell = |s: &str| s.replace('|', "\\|");
    let mut out = String::from("| flag | values | meaning |\n|---|---|---|\n");
    for f in FLAGS {
        out += &format!(
            "| `-{}` / `--{}` | {} | {} |\n",
            f.name,
            f.name.replace('_', "-"),
            if f.values.is_empty() {
                String::new()
            } else {
                format!("`{}`", cell(f.values))
            },
            cell(f.help)
        );
    }
    out
}

pub use crate::accel::grid::GridSpec;

#[derive(Clone, Debug, PartialEq)]
pub struct RenderArgs {
    pub input: Option<PathBuf>,
    pub output: Option<PathBuf>,
    pub size: (u32, u32),
    pub depth: Option<(f32, f32, PathBuf)>,
    pub normals: Option<PathBuf>,
    pub shade_back: bool,
    pub shadows: bool,
    pub bounces: u32,
    pub weight: f32,
    pub grid: Option<GridSpec>,
    pub visualize_grid: bool,
    pub visualize_grid_count: bool,
    pub mailbox: bool,
    /// Eye rays in packets (`-no_packets` turns it off).
    pub eye_packets: bool,
    /// `-smooth` / `-flat`: which vertex normals meshes are shaded with.
    pub mesh_normals: crate::scene::MeshNormals,
    pub accel: Option<crate::accel::AccelKind>,
    pub threads: Option<usize>,
    /// `-random_samples` and its kin: where each pixel's samples go.
    pub sampler: Sampler,
    /// `-box_filter` and its kin.
    pub filter: Option<Filter>,
    pub seed: u64,
    /// `-time_limit`, in seconds.
    pub time_limit: Option<f32>,
    /// `-write_partial`.
    pub write_partial: bool,
    /// `-stats_json`.
    pub stats_json: Option<PathBuf>,
    /// `-max_memory`, in bytes.
    pub max_memory: Option<u64>,
    /// `-cost_image`.
    pub cost_image: Option<PathBuf>,
    /// `-crop`: x0, x1, y0, y1.
    pub crop: Option<[u32; 4]>,
    /// `-tile`: index and count.
    pub tile: Option<(u32, u32)>,
    /// `-cost`.
    pub cost: crate::render::CostMeasure,
    /// The words the flags were read from, for the record in `-stats_json`.
    pub words: Vec<String>,
    /// `-light_samples`: shadow samples per area light and shading point.
    pub light_samples: u32,
    /// `-render_samples file zoom`.
    pub render_samples: Option<(PathBuf, u32)>,
    /// `-render_filter file zoom`.
    pub render_filter: Option<(PathBuf, u32)>,
    pub quiet: bool,
    /// Preview-only flags that were given, reported once as not used.
    pub ignored: Vec<String>,
}

impl Default for RenderArgs {
    fn default() -> Self {
        RenderArgs {
            input: None,
            output: None,
            size: (200, 200),
            depth: None,
            normals: None,
            shade_back: false,
            shadows: true,
            bounces: 0,
            weight: 0.0,
            grid: None,
            visualize_grid: false,
            visualize_grid_count: false,
            mailbox: false,
            eye_packets: true,
            mesh_normals: crate::scene::MeshNormals::File,
            accel: None,
            threads: None,
            sampler: Sampler::Center,
            filter: None,
            seed: 0,
            time_limit: None,
            write_partial: false,
            stats_json: None,
            max_memory: None,
            cost_image: None,
            crop: None,
            tile: None,
            cost: crate::render::CostMeasure::Tests,
            words: Vec::new(),
            light_samples: 1,
            render_samples: None,
            render_filter: None,
            quiet: false,
            ignored: Vec::new(),
        }
    }
}

/// Deepest recursion accepted for `-bounces`: far beyond what any weight
/// threshold lets through, and shallow enough for the thread stacks.
pub const MAX_BOUNCES: u32 = 64;
/// Largest image side: the TGA header stores 16-bit sizes.
pub const MAX_SIDE: u32 = 16384;
/// Most samples per pixel.
pub const MAX_SAMPLES: u32 = 65536;
/// Widest filter, in pixels.
pub const MAX_FILTER: f32 = 64.0;

pub fn parse_render_args(words: &[String]) -> Result<RenderArgs> {
    let mut a = RenderArgs {
        words: words.to_vec(),
        ..RenderArgs::default()
    };
    let mut w = FlagReader::new(words);
    while let Some((word, name)) = w.next_word() {
        let Some(name) = name else {
            return Err(Error::Usage(format!(
                "unexpected `{word}`: flags start with `-` (e.g. -input scene.txt)"
            )));
        };
        match name.as_str() {
            "input" | "i" => a.input = Some(w.path("a scene file")?),
            "output" | "o" => a.output = Some(w.path("an image file")?),
            "size" => {
                let width = w.uint("the width", 1, MAX_SIDE)?;
                let height = w.uint("the height", 1, MAX_SIDE)?;
                a.size = (width, height);
            }
            "depth" => {
                let t0 = w.float("t0, t1 and a file")?;
                let t1 = w.float("t1 and a file")?;
                if t1 == t0 {
                    return Err(Error::Usage(format!("-depth: t0 and t1 must differ, both are {t0}")));
                }
                let file = w.path("a file after t0 and t1")?;
                a.depth = Some((t0, t1, file));
            }
            "normals" => a.normals = Some(w.path("an image file")?),
            "shade_back" => a.shade_back = true,
            "shadows" => a.shadows = true,
            "no_shadows" => a.shadows = false,
            "bounces" => a.bounces = w.uint("a depth", 0, MAX_BOUNCES)?,
            "weight" => {
                let v = w.float("a weight")?;
                if v < 0.0 {
                    return Err(Error::Usage(format!("-weight must not be negative, found {v}")));
                }
                a.weight = v;
            }
            "grid" => {
                a.grid = Some(if w.take_if("auto") {
                    GridSpec::Auto
                } else {
                    let nx = w.uint("nx", 1, u32::MAX)?;
                    let ny = w.uint("ny", 1, u32::MAX)?;
                    let nz = w.uint("nz", 1, u32::MAX)?;
                    GridSpec::Cells([nx, ny, nz])
                });
            }
            "visualize_grid" => a.visualize_grid = true,
            "visualize_grid_count" => a.visualize_grid_count = true,
            "smooth" => a.mesh_normals = crate::scene::MeshNormals::Smooth,
            "flat" => a.mesh_normals = crate::scene::MeshNormals::Flat,
            "mailbox" => a.mailbox = true,
            "no_mailbox" => a.mailbox = false,
            "no_packets" => a.eye_packets = false,
            "accel" => {
                let v = w.value("linear, grid, nested, octree, bvh or auto")?;
                a.accel = Some(v.parse().map_err(|e: String| Error::Usage(format!("-accel: {e}")))?);
            }
            "random_samples" | "uniform_samples" | "jittered_samples" | "sobol_samples" => {
                let n = w.uint("a sample count", 1, MAX_SAMPLES)?;
                let square = n.isqrt() * n.isqrt() == n;
                a.sampler = match name.as_str() {
                    "random_samples" => Sampler::Random(n),
                    "sobol_samples" => Sampler::Sobol(n),
                    _ if !square => {
                        return Err(Error::Usage(format!(
                            "-{name} places samples on a square grid: the count must be a perfect square \
                             (4, 9, 16, ...), found {n}"
                        )));
                    }
                    "uniform_samples" => Sampler::Uniform(n),
                    _ => Sampler::Jittered(n),
                };
            }
            "box_filter" | "tent_filter" | "gaussian_filter" => {
                let what = if name == "gaussian_filter" {
                    "a sigma"
                } else {
                    "a radius"
                };
                let r = w.float(what)?;
                if r <= 0.0 || r > MAX_FILTER {
                    return Err(Error::Usage(format!(
                        "-{name}: {what} must be above 0 and at most {MAX_FILTER} pixels, found {r}"
                    )));
                }
                a.filter = Some(match name.as_str() {
                    "box_filter" => Filter::Box(r),
                    "tent_filter" => Filter::Tent(r),
                    _ => Filter::Gaussian(r),
                });
            }
            "render_samples" | "render_filter" => {
                let file = w.path("an image file and a zoom")?;
                let zoom = w.uint("the zoom", 1, 64)?;
                if name == "render_samples" {
                    a.render_samples = Some((file, zoom));
                } else {
                    a.render_filter = Some((file, zoom));
                }
            }
            "seed" => a.seed = w.uint("a seed", 0, u32::MAX)? as u64,
            "time_limit" => {
                let t = w.float("a time in seconds")?;
                if !(t > 0.0 && t <= 1e7) {
                    return Err(Error::Usage(format!(
                        "-time_limit: a time in seconds must be above 0 and at most 10000000, found {t}"
                    )));
                }
                a.time_limit = Some(t);
            }
            "write_partial" => a.write_partial = true,
            "stats_json" => a.stats_json = Some(w.path("a JSON file")?),
            "cost_image" => a.cost_image = Some(w.path("an image file")?),
            "crop" => {
                let mut c = [0u32; 4];
                for (v, what) in c.iter_mut().zip(["x0", "x1", "y0", "y1"]) {
                    *v = w.uint(what, 0, MAX_SIDE)?;
                }
                a.crop = Some(c);
            }
            "tile" => {
                let text = w.value("a tile as i/n (0/4 is the first of four)")?;
                let parsed = text
                    .split_once('/')
                    .and_then(|(i, n)| Some((i.parse::<u32>().ok()?, n.parse::<u32>().ok()?)))
                    .filter(|&(i, n)| (1..=4096).contains(&n) && i < n);
                a.tile = Some(parsed.ok_or_else(|| {
                    Error::Usage(format!(
                        "-tile expects i/n with 0 <= i < n <= 4096 (0/4 is the first of four), found `{text}`"
                    ))
                })?);
            }
            "cost" => {
                let name = w.value("tests, cells or time")?;
                a.cost = crate::render::CostMeasure::named(name)
                    .ok_or_else(|| Error::Usage(format!("-cost expects tests, cells or time, found `{name}`")))?;
            }
            "max_memory" => {
                let text = w.value("a size (512M, 4G)")?;
                a.max_memory = Some(crate::budget::parse_size(text).ok_or_else(|| {
                    Error::Usage(format!("-max_memory expects a size such as 512M or 4G, found `{text}`"))
                })?);
            }
            "light_samples" => a.light_samples = w.uint("a sample count", 1, MAX_SAMPLES)?,
            "stats" => {}
            "threads" | "j" => a.threads = Some(w.uint("a thread count", 1, 1024)? as usize),
            "quiet" | "q" => a.quiet = true,
            "gui" | "gouraud" => a.ignored.push(format!("-{name}")),
            "tessellation" => {
                w.float("theta and phi steps")?;
                w.float("the phi steps")?;
                a.ignored.push("-tessellation".into());
            }
            _ => {
                let known: Vec<&str> = FLAGS.iter().map(|f| f.name).collect();
                let hint = did_you_mean(&name, &known);
                return Err(Error::Usage(format!(
                    "unknown flag `{word}`{hint} (gridtrace --help lists them)"
                )));
            }
        }
    }
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<RenderArgs> {
        let words: Vec<String> = s.split_whitespace().map(String::from).collect();
        parse_render_args(&words)
    }

    fn err(s: &str) -> String {
        parse(s).unwrap_err().to_string()
    }

    #[test]
    fn course_line_parses() {
        let a = parse("-input s.txt -size 300 200 -output o.tga -grid 10 10 7 -stats -shadows -bounces 5 -weight 0.01")
            .unwrap();
        assert_eq!(a.input, Some(PathBuf::from("s.txt")));
        assert_eq!(a.size, (300, 200));
        assert_eq!(a.grid, Some(GridSpec::Cells([10, 10, 7])));
        assert!(a.shadows);
        assert_eq!(a.bounces, 5);
        assert_eq!(a.weight, 0.01);
    }

    #[test]
    fn long_spellings_are_the_same_flags() {
        let a = parse("--input s.txt --shade-back --no-shadows --grid auto").unwrap();
        assert!(a.shade_back);
        assert!(!a.shadows);
        assert_eq!(a.grid, Some(GridSpec::Auto));
    }

    #[test]
    fn depth_takes_negative_numbers() {
        let a = parse("-input s.txt -depth -2 2 d.tga").unwrap();
        assert_eq!(a.depth, Some((-2.0, 2.0, PathBuf::from("d.tga"))));
    }

    #[test]
    fn preview_flags_are_recorded_as_ignored() {
        let a = parse("-input s.txt -gui -tessellation 10 5 -gouraud").unwrap();
        assert_eq!(a.ignored, vec!["-gui", "-tessellation", "-gouraud"]);
    }

    #[test]
    fn errors_name_the_flag() {
        assert_eq!(
            err("-inptu s.txt"),
            "unknown flag `-inptu`; did you mean -input? (gridtrace --help lists them)"
        );
        assert_eq!(
            err("-size 0 0"),
            "-size: the width must be between 1 and 16384, found 0"
        );
        assert_eq!(
            err("-size 200"),
            "-size expects the height, found the end of the command line"
        );
        assert_eq!(
            err("-bounces -1"),
            "-bounces: a depth must be between 0 and 64, found -1"
        );
        assert_eq!(
            err("-grid 10 0 10"),
            "-grid: ny must be between 1 and 4294967295, found 0"
        );
        assert_eq!(err("-weight x"), "-weight expects a weight (a number), found `x`");
        assert_eq!(
            err("-output"),
            "-output expects an image file, found the end of the command line"
        );
        assert_eq!(
            err("-size 2.5 3"),
            "-size expects the width (a whole number), found `2.5`"
        );
        assert_eq!(
            err("scene.txt"),
            "unexpected `scene.txt`: flags start with `-` (e.g. -input scene.txt)"
        );
    }
}
