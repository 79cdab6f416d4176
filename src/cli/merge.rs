//! Tiles of one frame and `gridtrace merge`, which puts them together.
//!
//! A render with `-tile i/n` writes its image (the tile's pixels only)
//! and beside it `IMAGE.tile`, a few lines of text: the frame's size, the
//! tile's place in it, a digest of the scene and the flags, and the
//! tile's statistics. An OpenEXR tile needs no side file: its data window
//! is its place in the frame, and the record is an attribute in it. `merge` checks that the tiles come from one scene
//! and one set of flags and cover the frame exactly once, then writes the
//! frame and prints the summed statistics.

use crate::error::{Error, Result};
use crate::image::exr_window::read_part;
use crate::image::{from_rgb8, read_rgb8, write_image};
use crate::render::Window;
use crate::stats::RayStats;
use glam::Vec3;
use std::path::{Path, PathBuf};

/// What a tile's record holds.
#[derive(Clone, Debug, PartialEq)]
pub struct TileRecord {
    pub frame: (u32, u32),
    pub window: Window,
    pub digest: u64,
    pub stats: RayStats,
}

const MAGIC: &str = "gridtrace tile 1";

/// `image.png` -> `image.png.tile`.
pub fn tile_record_path(image: &Path) -> PathBuf {
    let mut name = image.as_os_str().to_owned();
    name.push(".tile");
    PathBuf::from(name)
}

impl TileRecord {
    pub fn to_text(&self) -> String {
        let w = &self.window;
        let s = &self.stats;
        format!(
            "{MAGIC}\nframe {} {}\nwindow {} {} {} {}\ndigest {:016x}\nnon_shadow_rays {}\nshadow_rays {}\n\
             intersections {}\ncells_traversed {}\n",
            self.frame.0,
            self.frame.1,
            w.x0,
            w.x1,
            w.y0,
            w.y1,
            self.digest,
            s.non_shadow_rays,
            s.shadow_rays,
            s.intersections,
            s.cells_traversed
        )
    }

    pub fn parse(text: &str, path: &Path) -> Result<TileRecord> {
        let bad = |what: &str| Error::file(path, format!("not a gridtrace tile record: {what}"));
        let mut lines = text.lines();
        if lines.next() != Some(MAGIC) {
            return Err(bad(&format!("the first line is not `{MAGIC}`")));
        }
        let mut field = |name: &str, count: usize| -> Result<Vec<u64>> {
            let line = lines.next().ok_or_else(|| bad(&format!("`{name}` is missing")))?;
            let mut words = line.split_whitespace();
            if words.next() != Some(name) {
                return Err(bad(&format!("expected `{name}`, found `{line}`")));
            }
            let radix = if name == "digest" { 16 } else { 10 };
            let values: Vec<u64> = words.filter_map(|w| u64::from_str_radix(w, radix).ok()).collect();
            if values.len() != count {
                return Err(bad(&format!("`{line}` should hold {count} numbers")));
            }
            Ok(values)
        };
        let frame = field("frame", 2)?;
        let window = field("window", 4)?;
        let digest = field("digest", 1)?[0];
        let mut counter = |name| field(name, 1).map(|v| v[0]);
        let stats = RayStats {
            non_shadow_rays: counter("non_shadow_rays")?,
            shadow_rays: counter("shadow_rays")?,
            intersections: counter("intersections")?,
            cells_traversed: counter("cells_traversed")?,
        };
        let small = |v: u64| u32::try_from(v).map_err(|_| bad("a size out of range"));
        let record = TileRecord {
            frame: (small(frame[0])?, small(frame[1])?),
            window: Window {
                x0: small(window[0])?,
                x1: small(window[1])?,
                y0: small(window[2])?,
                y1: small(window[3])?,
            },
            digest,
            stats,
        };
        let w = &record.window;
        if !(w.x0 < w.x1 && w.x1 <= record.frame.0 && w.y0 < w.y1 && w.y1 <= record.frame.1) {
            return Err(bad("its window does not lie in its frame"));
        }
        Ok(record)
    }
}

pub fn run_merge(words: &[String]) -> Result<()> {
    let mut output = None;
    let mut tiles = Vec::new();
    let mut quiet = false;
    let mut rest = words.iter();
    while let Some(w) = rest.next() {
        match w.as_str() {
            "-output" | "--output" | "-o" => {
                output = Some(PathBuf::from(rest.next().ok_or_else(|| {
                    Error::Usage("merge: -output expects the image to write".into())
                })?));
            }
            "-quiet" | "--quiet" => quiet = true,
            flag if flag.starts_with('-') && flag.len() > 1 => {
                return Err(Error::Usage(format!("merge: unknown flag `{flag}` (-output, -quiet)")));
            }
            tile => tiles.push(PathBuf::from(tile)),
        }
    }
    let output = output.ok_or_else(|| Error::Usage("merge needs -output FRAME.png and the tiles' images".into()))?;
    crate::image::check_output_path(&output)?;
    if tiles.is_empty() {
        return Err(Error::Usage("merge needs the tiles' images after -output".into()));
    }
    let (frame, pixels, stats) = merge_tiles(&tiles)?;
    write_image(&output, frame.0, frame.1, &pixels)?;
    if !quiet {
        println!(
            "merged {} tiles into {} ({}x{})",
            tiles.len(),
            output.display(),
            frame.0,
            frame.1
        );
        println!("  num non-shadow rays        {}", stats.non_shadow_rays);
        println!("  num shadow rays            {}", stats.shadow_rays);
        println!("  total intersections        {}", stats.intersections);
        println!("  total cells traversed      {}", stats.cells_traversed);
    }
    Ok(())
}

/// A tile image's size and pixels.
type TileImage = ((u32, u32), Vec<Vec3>);

/// A tile's record and its image: from an OpenEXR
/// tile (the record an attribute, the place its data window), or from an
/// 8-bit image and the `.tile` record beside it.
fn read_tile(tile: &Path) -> Result<(TileRecord, TileImage)> {
    if crate::image::ImageFormat::from_path(tile).ok() == Some(crate::image::ImageFormat::Exr) {
        let part = read_part(tile)?;
        let text = part
            .note
            .as_deref()
            .ok_or_else(|| Error::file(tile, "holds no gridtrace tile record: render tiles with -tile i/n"))?;
        let record = TileRecord::parse(text, tile)?;
        let w = record.window;
        if part.frame != record.frame || part.origin != (w.x0, w.y0) {
            return Err(Error::file(
                tile,
                format!(
                    "its data window at {:?} in a {:?} frame disagrees with its record ({}, {} in {:?})",
                    part.origin, part.frame, w.x0, w.y0, record.frame
                ),
            ));
        }
        return Ok((record, (part.size, part.pixels)));
    }
    let path = tile_record_path(tile);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::file(&path, e))?;
    let record = TileRecord::parse(&text, &path)?;
    let (w, h, rgb) = read_rgb8(tile)?;
    Ok((record, ((w, h), from_rgb8(&rgb))))
}

/// The frame the tiles make, its pixels, and the tiles' statistics summed.
pub fn merge_tiles(tiles: &[PathBuf]) -> Result<((u32, u32), Vec<Vec3>, RayStats)> {
    let mut records = Vec::new();
    let mut images = Vec::new();
    for tile in tiles {
        let (record, image) = read_tile(tile)?;
        records.push(record);
        images.push(image);
    }
    let first = &records[0];
    for (tile, r) in tiles.iter().zip(&records).skip(1) {
        if r.frame != first.frame || r.digest != first.digest {
            return Err(Error::Invalid(format!(
                "{} comes from another render than {}: its scene, flags or frame differ (digest {:016x}, not {:016x})",
                tile.display(),
                tiles[0].display(),
                r.digest,
                first.digest
            )));
        }
    }
    let (width, height) = first.frame;
    // Which tile covers each pixel, to find overlaps and holes.
    let mut owner: Vec<Option<usize>> = vec![None; width as usize * height as usize];
    let mut pixels = vec![Vec3::ZERO; owner.len()];
    let mut stats = RayStats::default();
    for (k, ((tile, r), image)) in tiles.iter().zip(&records).zip(images).enumerate() {
        let ((w, h), colors) = image;
        let win = r.window;
        if (w, h) != (win.width(), win.height()) {
            return Err(Error::Invalid(format!(
                "{} is {w}x{h} but its record places a {}x{} tile",
                tile.display(),
                win.width(),
                win.height()
            )));
        }
        for row in win.y0..win.y1 {
            for x in win.x0..win.x1 {
                let at = (row * width + x) as usize;
                if let Some(other) = owner[at] {
                    return Err(Error::Invalid(format!(
                        "{} and {} overlap at pixel ({x}, {row})",
                        tiles[other].display(),
                        tile.display()
                    )));
                }
                owner[at] = Some(k);
                pixels[at] = colors[((row - win.y0) * w + x - win.x0) as usize];
            }
        }
        stats.merge(&r.stats);
    }
    if let Some(hole) = owner.iter().position(Option::is_none) {
        let missing = owner.iter().filter(|o| o.is_none()).count();
        return Err(Error::Invalid(format!(
            "the tiles leave {missing} pixels of the {width}x{height} frame uncovered, the first at ({}, {})",
            hole as u32 % width,
            hole as u32 / width
        )));
    }
    Ok(((width, height), pixels, stats))
}
