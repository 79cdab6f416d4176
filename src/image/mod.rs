//! Image files: 24-bit TGA as the course writes it, PNG, binary PPM and
//! float OpenEXR, chosen by the file extension.
//!
//! Colours arrive as linear floats, rows from the top. The 8-bit formats use
//! the course's conversion, `int(255 c)` clamped to 0..255 (truncation, not
//! rounding); EXR keeps the floats. Files are written to a temporary file in
//! the same folder and renamed into place, so a failed or interrupted render
//! never leaves a partial image behind.

pub mod exr_window;
pub mod font;
pub mod heatmap;

use crate::error::{Error, Result};
use glam::Vec3;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Tga,
    Png,
    Ppm,
    Exr,
}

impl ImageFormat {
    pub fn from_path(path: &Path) -> Result<Self> {
        if is_stdout(path) {
            return Ok(ImageFormat::Png);
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "tga" => Ok(ImageFormat::Tga),
            "png" => Ok(ImageFormat::Png),
            "ppm" => Ok(ImageFormat::Ppm),
            "exr" => Ok(ImageFormat::Exr),
            _ => Err(Error::Usage(format!(
                "{}: unknown image format `.{ext}`: use .tga, .png, .ppm or .exr (or `-` for PNG on standard output)",
                path.display()
            ))),
        }
    }
}

/// Checks, before any rendering, that `path` can be written: a known
/// extension and an existing folder.
pub fn check_output_path(path: &Path) -> Result<()> {
    // A folder first: its name has no extension, and "unknown format"
    // would not say what is wrong.
    check_output_dir(path)?;
    ImageFormat::from_path(path).map(|_| ())
}

/// Checks, before any work, that a file can be made at `path`: its folder
/// exists and `path` is not itself a folder.
pub fn check_output_dir(path: &Path) -> Result<()> {
    if is_stdout(path) {
        return Ok(());
    }
    let dir = parent_dir(path);
    if !dir.is_dir() {
        return Err(Error::Usage(format!(
            "{}: cannot write it: folder {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    if path.is_dir() {
        return Err(Error::Usage(format!("{}: is a folder, not a file", path.display())));
    }
    // The temporary file goes beside the output: find out now, before any
    // work, whether the folder takes one.
    let probe = dir.join(format!(".gridtrace-probe.{}.tmp", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(Error::Usage(format!(
            "{}: cannot write in folder {}: {e}",
            path.display(),
            dir.display()
        ))),
    }
}

/// `-` (or `/dev/stdout`, which has no extension to choose a format by)
/// names standard output (PNG), for piping into another program.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-" || path.as_os_str() == "/dev/stdout"
}

fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The course's float-to-byte conversion.
#[inline]
pub fn to_byte(c: f32) -> u8 {
    // `as` saturates and maps NaN to 0.
    (c * 255.0).clamp(0.0, 255.0) as u8
}

/// RGB bytes, rows from the top.
pub fn to_rgb8(pixels: &[Vec3]) -> Vec<u8> {
    pixels
        .iter()
        .flat_map(|c| [to_byte(c.x), to_byte(c.y), to_byte(c.z)])
        .collect()
}

/// The colour that [`to_byte`] turns back into the byte `v`: the middle of
/// its interval, so an 8-bit picture (a tile, a legend) passes through the
/// float writers unchanged.
pub fn from_byte(v: u8) -> f32 {
    (v as f32 + 0.5) / 255.0
}

/// [`from_byte`] for each pixel of RGB bytes.
pub fn from_rgb8(rgb: &[u8]) -> Vec<Vec3> {
    rgb.chunks(3)
        .map(|c| Vec3::new(from_byte(c[0]), from_byte(c[1]), from_byte(c[2])))
        .collect()
}

/// Encodes the image in memory in the given format.
pub fn encode(format: ImageFormat, width: u32, height: u32, pixels: &[Vec3]) -> Result<Vec<u8>> {
    assert_eq!(pixels.len(), width as usize * height as usize);
    let mut out = Vec::new();
    match format {
        ImageFormat::Tga => {
            let mut header = [0u8; 18];
            header[2] = 2;
            header[12..14].copy_from_slice(&(width as u16).to_le_bytes());
            header[14..16].copy_from_slice(&(height as u16).to_le_bytes());
            header[16] = 24;
            header[17] = 0x20; // top-left origin
            out.extend_from_slice(&header);
            for c in pixels {
                out.extend_from_slice(&[to_byte(c.z), to_byte(c.y), to_byte(c.x)]);
            }
        }
        ImageFormat::Ppm => {
            out.extend_from_slice(format!("P6\n{width} {height}\n255\n").as_bytes());
            out.extend_from_slice(&to_rgb8(pixels));
        }
        ImageFormat::Png => {
            let img = image::RgbImage::from_raw(width, height, to_rgb8(pixels)).expect("buffer size matches");
            img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
                .map_err(|e| Error::Internal(format!("PNG encoding failed: {e}")))?;
        }
        ImageFormat::Exr => {
            let floats: Vec<f32> = pixels.iter().flat_map(|c| c.to_array()).collect();
            let img = image::Rgb32FImage::from_raw(width, height, floats).expect("buffer size matches");
            img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::OpenExr)
                .map_err(|e| Error::Internal(format!("EXR encoding failed: {e}")))?;
        }
    }
    Ok(out)
}

/// Writes the image atomically (temporary file, then rename).
pub fn write_image(path: &Path, width: u32, height: u32, pixels: &[Vec3]) -> Result<()> {
    if width > u16::MAX as u32 || height > u16::MAX as u32 {
        return Err(Error::Usage(format!(
            "{}: images are limited to 65535 pixels a side",
            path.display()
        )));
    }
    let bytes = encode(ImageFormat::from_path(path)?, width, height, pixels)?;
    write_atomically(path, &bytes)
}

pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    if is_stdout(path) {
        let mut out = std::io::stdout().lock();
        return out
            .write_all(bytes)
            .and_then(|_| out.flush())
            .map_err(|e| Error::write("standard output", e));
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = parent_dir(path).join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = BufWriter::new(std::fs::File::create(&tmp)?);
        f.write_all(bytes)?;
        f.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        if crate::stop::requested() == Some(crate::stop::Reason::Signal) {
            // Interrupted while writing: keep the old file, drop the new.
            return Err(std::io::Error::other(INTERRUPTED));
        }
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        if e.to_string() == INTERRUPTED {
            Error::Interrupted
        } else {
            Error::write(path, e)
        }
    })
}

const INTERRUPTED: &str = "interrupted";

/// Reads an image as RGB bytes, rows from the top: uncompressed 24-bit TGA
/// as gridtrace writes it, or PNG.
pub fn read_rgb8(path: &Path) -> Result<(u32, u32, Vec<u8>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, e))?;
    if ImageFormat::from_path(path)? == ImageFormat::Tga {
        return decode_tga(&bytes).ok_or_else(|| Error::file(path, "not an uncompressed 24-bit TGA"));
    }
    let img = image::load_from_memory(&bytes)
        .map_err(|e| Error::file(path, e))?
        .to_rgb8();
    Ok((img.width(), img.height(), img.into_raw()))
}

fn decode_tga(bytes: &[u8]) -> Option<(u32, u32, Vec<u8>)> {
    if bytes.len() < 18 || bytes[2] != 2 || bytes[16] != 24 {
        return None;
    }
    let w = u16::from_le_bytes([bytes[12], bytes[13]]) as u32;
    let h = u16::from_le_bytes([bytes[14], bytes[15]]) as u32;
    let body = bytes.get(18 + bytes[0] as usize..)?;
    if body.len() < (w * h * 3) as usize {
        return None;
    }
    let top_down = bytes[17] & 0x20 != 0;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    for row in 0..h {
        let src_row = if top_down { row } else { h - 1 - row };
        for x in 0..w {
            let s = ((src_row * w + x) * 3) as usize;
            let d = ((row * w + x) * 3) as usize;
            rgb[d..d + 3].copy_from_slice(&[body[s + 2], body[s + 1], body[s]]);
        }
    }
    Some((w, h, rgb))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tga_layout_matches_the_course() {
        let px = [Vec3::new(1.0, 0.5, 0.0), Vec3::new(2.0, -1.0, 0.999)];
        let bytes = encode(ImageFormat::Tga, 2, 1, &px).unwrap();
        assert_eq!(bytes.len(), 18 + 6);
        assert_eq!(
            &bytes[..18],
            &[0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 1, 0, 24, 0x20]
        );
        // B, G, R with truncation: 0.5 -> 127, 0.999 -> 254.
        assert_eq!(&bytes[18..], &[0, 127, 255, 254, 0, 255]);
    }

    #[test]
    fn tga_round_trip() {
        let px = [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::ZERO,
            Vec3::ONE,
        ];
        let bytes = encode(ImageFormat::Tga, 2, 2, &px).unwrap();
        let (w, h, rgb) = decode_tga(&bytes).unwrap();
        assert_eq!((w, h), (2, 2));
        assert_eq!(rgb, to_rgb8(&px));
    }

    #[test]
    fn ppm_header() {
        let bytes = encode(ImageFormat::Ppm, 1, 1, &[Vec3::ONE]).unwrap();
        assert_eq!(bytes, b"P6\n1 1\n255\n\xff\xff\xff");
    }

    #[test]
    fn png_and_exr_decode_to_what_was_written() {
        let px = [Vec3::new(0.25, 0.5, 1.0), Vec3::new(2.5, 0.0, 0.125)];
        let png = image::load_from_memory(&encode(ImageFormat::Png, 2, 1, &px).unwrap())
            .unwrap()
            .to_rgb8();
        assert_eq!(png.as_raw(), &to_rgb8(&px));
        // EXR keeps the linear floats, above 1 included.
        let exr = image::load_from_memory(&encode(ImageFormat::Exr, 2, 1, &px).unwrap())
            .unwrap()
            .to_rgb32f();
        let floats: Vec<f32> = px.iter().flat_map(|c| c.to_array()).collect();
        assert_eq!(exr.as_raw(), &floats);
    }

    #[test]
    fn unknown_extension_is_a_usage_error() {
        assert!(ImageFormat::from_path(Path::new("a.jpg")).is_err());
        assert_eq!(ImageFormat::from_path(Path::new("a.PNG")).unwrap(), ImageFormat::Png);
    }
}
