//! `gridtrace contact-sheet`: runs every course command line (assignments 1
//! to 7) and tiles all the images they write into one labelled PNG, so a
//! person can review every course scene at a glance.

use super::args::parse_render_args;
use super::flags::{FlagReader, did_you_mean};
use super::render_cmd::{RenderJob, run_render};
use crate::error::{Error, Result};
use crate::image::font::draw_text;
use crate::image::{read_rgb8, write_atomically};
use std::path::{Path, PathBuf};

const LABEL_HEIGHT: u32 = 10;

pub struct SheetArgs {
    pub scenes: PathBuf,
    pub output: PathBuf,
    pub keep: Option<PathBuf>,
    pub thumb: u32,
    pub columns: u32,
}

fn parse(words: &[String]) -> Result<SheetArgs> {
    let mut a = SheetArgs {
        scenes: PathBuf::new(),
        output: PathBuf::from("contact_sheet.png"),
        keep: None,
        thumb: 100,
        columns: 10,
    };
    let mut scenes = None;
    let mut flags = FlagReader::new(words);
    while let Some((w, name)) = flags.next_word() {
        match name.as_deref() {
            Some("scenes") => scenes = Some(flags.path("the course scenes folder")?),
            Some("output" | "o") => a.output = flags.path("a .png file")?,
            Some("keep") => a.keep = Some(flags.path("a folder for the images")?),
            Some("thumb") => a.thumb = flags.uint("a size in pixels", 16, 1024)?,
            Some("columns") => a.columns = flags.uint("a count", 1, 100)?,
            _ => {
                let hint = did_you_mean(
                    name.as_deref().unwrap_or(w),
                    &["scenes", "output", "keep", "thumb", "columns"],
                );
                return Err(Error::Usage(format!("contact-sheet: unknown argument `{w}`{hint}")));
            }
        }
    }
    a.scenes = scenes.ok_or_else(|| Error::Usage("contact-sheet needs --scenes DIR (the course's scenes/)".into()))?;
    Ok(a)
}

/// Runs every course line with its outputs redirected into `dir`; returns
/// (label, image path) for each distinct image, in command-file order.
pub fn render_course(scenes: &Path, dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let mut images: Vec<(String, PathBuf)> = Vec::new();
    for n in 1..=7 {
        let commands = scenes.join(format!("assignment{n}/COMMANDS.txt"));
        let text = std::fs::read_to_string(&commands).map_err(|e| Error::file(&commands, e))?;
        let out_dir = dir.join(format!("assignment{n}"));
        std::fs::create_dir_all(&out_dir).map_err(|e| Error::write(&out_dir, e))?;
        for line in text.lines().filter(|l| l.starts_with("raytracer ")) {
            let words: Vec<String> = line.split_whitespace().skip(1).map(String::from).collect();
            let mut args = parse_render_args(&words)?;
            args.input = args.input.map(|i| scenes.join(format!("assignment{n}")).join(i));
            args.quiet = true;
            let mut named = Vec::new();
            let mut redirect = |p: &mut PathBuf| {
                let name = p.file_name().map(PathBuf::from).unwrap_or_default();
                *p = out_dir.join(&name);
                named.push(p.clone());
            };
            if let Some(o) = args.output.as_mut() {
                redirect(o);
            }
            if let Some(d) = args.depth.as_mut() {
                redirect(&mut d.2);
            }
            if let Some(o) = args.normals.as_mut() {
                redirect(o);
            }
            if let Some(r) = args.render_samples.as_mut() {
                redirect(&mut r.0);
            }
            if let Some(r) = args.render_filter.as_mut() {
                redirect(&mut r.0);
            }
            run_render(&RenderJob::from_args(args)?)?;
            for p in named {
                let label = p
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                if !images.iter().any(|(l, _)| *l == label) {
                    images.push((label, p));
                }
            }
        }
    }
    Ok(images)
}

/// Box-filters an image down to fit a `side` x `side` square.
fn thumbnail(w: u32, h: u32, rgb: &[u8], side: u32) -> (u32, u32, Vec<u8>) {
    let scale = (w.max(h) as f32 / side as f32).max(1.0);
    let (tw, th) = (
        ((w as f32 / scale).round() as u32).max(1),
        ((h as f32 / scale).round() as u32).max(1),
    );
    let mut out = vec![0u8; (tw * th * 3) as usize];
    for ty in 0..th {
        for tx in 0..tw {
            let (x0, x1) = (tx * w / tw, ((tx + 1) * w / tw).max(tx * w / tw + 1));
            let (y0, y1) = (ty * h / th, ((ty + 1) * h / th).max(ty * h / th + 1));
            let mut sum = [0u32; 3];
            for y in y0..y1.min(h) {
                for x in x0..x1.min(w) {
                    for c in 0..3 {
                        sum[c] += rgb[((y * w + x) * 3) as usize + c] as u32;
                    }
                }
            }
            let count = (x1.min(w) - x0) * (y1.min(h) - y0);
            for c in 0..3 {
                out[((ty * tw + tx) * 3) as usize + c] = (sum[c] / count.max(1)) as u8;
            }
        }
    }
    (tw, th, out)
}

pub fn run_contact_sheet(words: &[String]) -> Result<()> {
    let a = parse(words)?;
    crate::image::check_output_path(&a.output)?;
    let temp;
    let dir = match &a.keep {
        Some(d) => d.clone(),
        None => {
            temp = std::env::temp_dir().join(format!("gridtrace-sheet-{}", std::process::id()));
            temp.clone()
        }
    };
    let images = render_course(&a.scenes, &dir)?;
    let cell_w = a.thumb + 4;
    let cell_h = a.thumb + LABEL_HEIGHT + 4;
    let cols = a.columns.min(images.len().max(1) as u32);
    let rows = (images.len() as u32).div_ceil(cols);
    let (sw, sh) = (cols * cell_w, rows * cell_h);
    let mut sheet = vec![40u8; (sw * sh * 3) as usize];
    for (k, (label, path)) in images.iter().enumerate() {
        let (w, h, rgb) = read_rgb8(path)?;
        let (tw, th, t) = thumbnail(w, h, &rgb, a.thumb);
        let (ox, oy) = ((k as u32 % cols) * cell_w + 2, (k as u32 / cols) * cell_h + 2);
        for y in 0..th {
            let src = &t[(y * tw * 3) as usize..((y + 1) * tw * 3) as usize];
            let d = (((oy + y) * sw + ox) * 3) as usize;
            sheet[d..d + src.len()].copy_from_slice(src);
        }
        draw_text(&mut sheet, sw, ox, oy + a.thumb + 2, label, [230, 230, 230]);
    }
    let img = image::RgbImage::from_raw(sw, sh, sheet).expect("sheet buffer size");
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| Error::Internal(format!("PNG encoding failed: {e}")))?;
    write_atomically(&a.output, &bytes)?;
    if a.keep.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    eprintln!("wrote {} ({} images)", a.output.display(), images.len());
    Ok(())
}
