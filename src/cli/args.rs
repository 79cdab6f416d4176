//! The render command line: the course's flags as they are
//! (`-input f -size 200 200 -output o.tga -grid 10 10 10 -stats`) and the
//! conventional `--input f` / `--shade-back` spellings of the same flags.
//!
//! Parsing has two stages, as in ripgrep: [`parse_render_args`] only
//! validates words and values into [`RenderArgs`]; the render command then
//! derives settings (formats from extensions, the accelerator) from them.

use crate::error::{Error, Result};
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

/// Every render flag. The README's table is written from this list.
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
        "maximum reflection/refraction depth below an eye ray (default 0)",
    ),
    flag(
        "weight",
        "<w>",
        "do not cast secondary rays whose weight falls below w (default 0)",
    ),
    flag(
        "grid",
        "<nx> <ny> <nz> | auto",
        "trace through a uniform grid of that many cells",
    ),
    flag("visualize_grid", "", "render the grid's occupied cells as opaque cubes"),
    flag(
        "visualize_grid_count",
        "",
        "like -visualize_grid, coloured by objects per cell",
    ),
    flag(
        "accel",
        "linear|grid|nested|bvh|auto",
        "acceleration structure (default: linear, or grid with -grid; nested: child grids in crowded cells)",
    ),
    flag(
        "mailbox",
        "",
        "grid: test each primitive once per ray (scalar, with a mailbox) instead of packed SIMD cells",
    ),
    flag(
        "no_mailbox",
        "",
        "grid: packed cells, every cell tests its triangles (the default; undoes -mailbox)",
    ),
    flag(
        "stats",
        "",
        "print the statistics block (printed by default; accepted for the course lines)",
    ),
    flag(
        "threads",
        "<n>",
        "worker threads (default: all cores); the image does not depend on it",
    ),
    flag("quiet", "", "no statistics, progress or notes; errors only"),
    flag("gui", "", "course OpenGL preview: accepted and ignored"),
    flag(
        "tessellation",
        "<theta> <phi>",
        "course OpenGL preview: accepted and ignored",
    ),
    flag("gouraud", "", "course OpenGL preview: accepted and ignored"),
];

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
    pub accel: Option<crate::accel::AccelKind>,
    pub threads: Option<usize>,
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
            accel: None,
            threads: None,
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

/// `-input`, `--input` and `--shade-back` all name `input`/`shade_back`.
pub fn normalize_flag(word: &str) -> Option<String> {
    let name = word.strip_prefix("--").or_else(|| word.strip_prefix('-'))?;
    if name.is_empty() || name.starts_with('-') {
        return None;
    }
    Some(name.replace('-', "_"))
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + (ca != cb) as usize).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The nearest known flag name, if it is near enough to be a typo.
pub fn suggest(name: &str, known: &[&str]) -> Option<String> {
    known
        .iter()
        .map(|k| (edit_distance(name, k), *k))
        .filter(|(d, k)| *d <= 2.max(k.len() / 3))
        .min()
        .map(|(_, k)| k.to_string())
}

/// Reads the `--flag value` words of a subcommand (bench, contact-sheet):
/// one place for "expects a value" and "takes a number from lo to hi".
pub struct FlagReader<'a> {
    words: std::slice::Iter<'a, String>,
    current: String,
}

impl<'a> FlagReader<'a> {
    pub fn new(words: &'a [String]) -> Self {
        FlagReader {
            words: words.iter(),
            current: String::new(),
        }
    }

    /// The next flag as written and as normalised (`None` if it is not a flag).
    pub fn next_flag(&mut self) -> Option<(String, Option<String>)> {
        let w = self.words.next()?;
        self.current = w.clone();
        Some((w.clone(), normalize_flag(w)))
    }

    /// The value after the current flag.
    pub fn value(&mut self, what: &str) -> Result<String> {
        self.words
            .next()
            .cloned()
            .ok_or_else(|| Error::Usage(format!("{} expects {what}", self.current)))
    }

    /// A number in `lo..=hi` after the current flag.
    pub fn number<T>(&mut self, what: &str, lo: T, hi: T) -> Result<T>
    where
        T: std::str::FromStr + PartialOrd + std::fmt::Display + Copy,
    {
        let v = self.value(what)?;
        v.parse::<T>()
            .ok()
            .filter(|n| *n >= lo && *n <= hi)
            .ok_or_else(|| Error::Usage(format!("{} takes {what} from {lo} to {hi}, found `{v}`", self.current)))
    }
}

struct Words<'a> {
    words: &'a [String],
    pos: usize,
}

impl Words<'_> {
    fn value(&mut self, flag: &str, what: &str) -> Result<&str> {
        match self.words.get(self.pos) {
            Some(w) if normalize_flag(w).is_none() || w.parse::<f64>().is_ok() => {
                self.pos += 1;
                Ok(w)
            }
            found => Err(Error::Usage(format!(
                "-{flag} expects {what}, found {}",
                found
                    .map(|w| format!("`{w}`"))
                    .unwrap_or_else(|| "the end of the command line".into())
            ))),
        }
    }

    fn float(&mut self, flag: &str, what: &str) -> Result<f32> {
        let w = self.value(flag, what)?;
        match w.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(Error::Usage(format!("-{flag} expects {what} (a number), found `{w}`"))),
        }
    }

    fn uint(&mut self, flag: &str, what: &str, min: u32, max: u32) -> Result<u32> {
        let w = self.value(flag, what)?;
        match w.parse::<i64>() {
            Ok(v) if v >= min as i64 && v <= max as i64 => Ok(v as u32),
            Ok(v) => Err(Error::Usage(format!(
                "-{flag}: {what} must be between {min} and {max}, found {v}"
            ))),
            Err(_) => Err(Error::Usage(format!(
                "-{flag} expects {what} (a whole number), found `{w}`"
            ))),
        }
    }

    fn path(&mut self, flag: &str, what: &str) -> Result<PathBuf> {
        Ok(PathBuf::from(self.value(flag, what)?))
    }
}

pub fn parse_render_args(words: &[String]) -> Result<RenderArgs> {
    let mut a = RenderArgs::default();
    let mut w = Words { words, pos: 0 };
    while let Some(word) = words.get(w.pos) {
        w.pos += 1;
        let Some(name) = normalize_flag(word) else {
            return Err(Error::Usage(format!(
                "unexpected `{word}`: flags start with `-` (e.g. -input scene.txt)"
            )));
        };
        match name.as_str() {
            "input" | "i" => a.input = Some(w.path("input", "a scene file")?),
            "output" | "o" => a.output = Some(w.path("output", "an image file")?),
            "size" => {
                let width = w.uint("size", "the width", 1, MAX_SIDE)?;
                let height = w.uint("size", "the height", 1, MAX_SIDE)?;
                a.size = (width, height);
            }
            "depth" => {
                let t0 = w.float("depth", "t0, t1 and a file")?;
                let t1 = w.float("depth", "t1 and a file")?;
                if t1 == t0 {
                    return Err(Error::Usage(format!("-depth: t0 and t1 must differ, both are {t0}")));
                }
                let file = w.path("depth", "a file after t0 and t1")?;
                a.depth = Some((t0, t1, file));
            }
            "normals" => a.normals = Some(w.path("normals", "an image file")?),
            "shade_back" => a.shade_back = true,
            "shadows" => a.shadows = true,
            "no_shadows" => a.shadows = false,
            "bounces" => a.bounces = w.uint("bounces", "a depth", 0, MAX_BOUNCES)?,
            "weight" => {
                let v = w.float("weight", "a weight")?;
                if v < 0.0 {
                    return Err(Error::Usage(format!("-weight must not be negative, found {v}")));
                }
                a.weight = v;
            }
            "grid" => {
                if words.get(w.pos).map(String::as_str) == Some("auto") {
                    w.pos += 1;
                    a.grid = Some(GridSpec::Auto);
                } else {
                    let nx = w.uint("grid", "nx", 1, u32::MAX)?;
                    let ny = w.uint("grid", "ny", 1, u32::MAX)?;
                    let nz = w.uint("grid", "nz", 1, u32::MAX)?;
                    a.grid = Some(GridSpec::Cells([nx, ny, nz]));
                }
            }
            "visualize_grid" => a.visualize_grid = true,
            "visualize_grid_count" => a.visualize_grid_count = true,
            "mailbox" => a.mailbox = true,
            "no_mailbox" => a.mailbox = false,
            "accel" => {
                let v = w.value("accel", "linear, grid, bvh or auto")?;
                a.accel = Some(v.parse().map_err(|e: String| Error::Usage(format!("-accel: {e}")))?);
            }
            "stats" => {}
            "threads" | "j" => a.threads = Some(w.uint("threads", "a thread count", 1, 1024)? as usize),
            "quiet" | "q" => a.quiet = true,
            "gui" | "gouraud" => a.ignored.push(format!("-{name}")),
            "tessellation" => {
                w.float("tessellation", "theta and phi steps")?;
                w.float("tessellation", "the phi steps")?;
                a.ignored.push("-tessellation".into());
            }
            _ => {
                let known: Vec<&str> = FLAGS.iter().map(|f| f.name).collect();
                let hint = suggest(&name, &known)
                    .map(|s| format!("; did you mean -{s}?"))
                    .unwrap_or_default();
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
