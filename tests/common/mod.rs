//! Helpers shared by the integration tests: where the course data lives,
//! scratch folders, reading our own images, and image comparison with a
//! stated tolerance that writes a diff image on failure.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicU32, Ordering};

/// `../shared` beside the repository (read-only in CI), or
/// `$GRIDTRACE_SHARED`. Missing course data fails the test: nothing is
/// skipped silently.
pub fn shared_dir() -> PathBuf {
    let dir = std::env::var_os("GRIDTRACE_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    assert!(
        dir.join("scenes").is_dir(),
        "course data not found at {} (set GRIDTRACE_SHARED to the folder holding scenes/)",
        dir.display()
    );
    dir
}

pub fn scenes_dir() -> PathBuf {
    shared_dir().join("scenes")
}

/// A fresh empty folder under the target directory.
pub fn scratch_dir(name: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "{name}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn gridtrace(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gridtrace"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the gridtrace binary runs")
}

/// Width, height and RGB bytes (rows from the top) of a TGA file as
/// gridtrace writes it.
pub fn read_tga(path: &Path) -> (u32, u32, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(bytes.len() >= 18, "{}: too short for a TGA", path.display());
    assert_eq!(bytes[2], 2, "{}: not an uncompressed true-colour TGA", path.display());
    assert_eq!(bytes[16], 24, "{}: not 24 bits per pixel", path.display());
    let w = u16::from_le_bytes([bytes[12], bytes[13]]) as u32;
    let h = u16::from_le_bytes([bytes[14], bytes[15]]) as u32;
    let body = &bytes[18..];
    assert_eq!(body.len(), (w * h * 3) as usize, "{}: pixel data size", path.display());
    let rgb = body.chunks(3).flat_map(|p| [p[2], p[1], p[0]]).collect();
    (w, h, rgb)
}

/// The tolerance golden images are held to: a pixel counts as different if
/// any channel is off by more than `CHANNEL_TOLERANCE` levels; at most
/// `MAX_DIFFERENT_FRACTION` of the pixels may differ, and the mean absolute
/// channel difference must stay under `MAX_MEAN_DIFFERENCE` levels.
pub const CHANNEL_TOLERANCE: u8 = 8;
pub const MAX_DIFFERENT_FRACTION: f64 = 0.002;
pub const MAX_MEAN_DIFFERENCE: f64 = 0.5;

pub struct Comparison {
    pub different_pixels: usize,
    pub total_pixels: usize,
    pub mean_difference: f64,
}

impl Comparison {
    pub fn within_tolerance(&self) -> bool {
        (self.different_pixels as f64) <= MAX_DIFFERENT_FRACTION * self.total_pixels as f64
            && self.mean_difference <= MAX_MEAN_DIFFERENCE
    }
}

pub fn compare_rgb(a: &[u8], b: &[u8]) -> Comparison {
    assert_eq!(a.len(), b.len());
    let mut different = 0;
    let mut sum = 0u64;
    for (pa, pb) in a.chunks(3).zip(b.chunks(3)) {
        let d = (0..3).map(|i| pa[i].abs_diff(pb[i])).max().unwrap();
        if d > CHANNEL_TOLERANCE {
            different += 1;
        }
        sum += (0..3).map(|i| pa[i].abs_diff(pb[i]) as u64).sum::<u64>();
    }
    Comparison {
        different_pixels: different,
        total_pixels: a.len() / 3,
        mean_difference: sum as f64 / a.len().max(1) as f64,
    }
}

/// Writes `actual` and a diff image (absolute difference, amplified 4x) next
/// to each other under `target/golden-diff/`, returning the diff's path.
pub fn write_diff(name: &str, w: u32, h: u32, actual: &[u8], expected: &[u8]) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/golden-diff");
    std::fs::create_dir_all(&dir).unwrap();
    let diff: Vec<u8> = actual
        .iter()
        .zip(expected)
        .map(|(a, b)| a.abs_diff(*b).saturating_mul(4))
        .collect();
    let save = |file: &str, data: &[u8]| {
        let p = dir.join(file);
        image::RgbImage::from_raw(w, h, data.to_vec())
            .unwrap()
            .save(&p)
            .unwrap();
        p
    };
    save(&format!("{name}-actual.png"), actual);
    save(&format!("{name}-diff.png"), &diff)
}

/// The course command lines of one assignment, without the program name.
pub fn course_commands(assignment: u32) -> Vec<Vec<String>> {
    let path = scenes_dir().join(format!("assignment{assignment}/COMMANDS.txt"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .filter(|l| l.starts_with("raytracer "))
        .map(|l| l.split_whitespace().skip(1).map(String::from).collect())
        .collect()
}

/// The value words following flag `name` in a command line.
pub fn flag_values<'a>(words: &'a [String], name: &str, count: usize) -> Option<&'a [String]> {
    let i = words.iter().position(|w| w == name)?;
    words.get(i + 1..i + 1 + count)
}
