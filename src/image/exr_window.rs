//! OpenEXR files that hold part of a frame: the data window is the part's
//! rectangle, the display window the whole frame, so any EXR tool places
//! the part where it belongs. Pixels are 32-bit float RGB, stored without
//! loss, and a text attribute may carry a note (a tile's record).

use crate::error::{Error, Result};
use exr::prelude::*;
use glam::Vec3;
use std::io::Cursor;
use std::path::Path;

/// The attribute a part's note is stored under.
const NOTE: &str = "gridtrace.tile";

/// A part of a frame as an EXR file holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct ExrPart {
    /// The display window's size (its origin is 0, 0).
    pub frame: (u32, u32),
    /// The data window's top-left pixel in the frame.
    pub origin: (u32, u32),
    pub size: (u32, u32),
    /// Rows from the top.
    pub pixels: Vec<Vec3>,
    pub note: Option<String>,
}

/// The part's file, bytes to write.
pub fn encode_part(part: &ExrPart) -> Result<Vec<u8>> {
    let (w, h) = part.size;
    assert_eq!(part.pixels.len(), w as usize * h as usize);
    let mut attributes = LayerAttributes {
        layer_position: Vec2(part.origin.0 as i32, part.origin.1 as i32),
        ..LayerAttributes::default()
    };
    if let Some(note) = &part.note {
        let text = Text::new_or_none(note.as_str())
            .ok_or_else(|| Error::Internal("an EXR note must be Latin-1 text".into()))?;
        attributes.other.insert(Text::from(NOTE), AttributeValue::Text(text));
    }
    let pixels = &part.pixels;
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let c = pixels[p.y() * w as usize + p.x()];
        (c.x, c.y, c.z)
    });
    let layer = Layer::new((w as usize, h as usize), attributes, Encoding::SMALL_LOSSLESS, channels);
    let mut image = Image::from_layer(layer);
    image.attributes.display_window = IntegerBounds::new((0, 0), (part.frame.0 as usize, part.frame.1 as usize));
    let mut out = Cursor::new(Vec::new());
    image
        .write()
        .to_buffered(&mut out)
        .map_err(|e| Error::Internal(format!("cannot encode OpenEXR: {e}")))?;
    Ok(out.into_inner())
}

/// Reads a part written by [`encode_part`], or any RGB EXR file (a whole
/// frame is a part at 0, 0 of its own size).
pub fn read_part(path: &Path) -> Result<ExrPart> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, e))?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size, _| (size.width(), vec![Vec3::ZERO; size.width() * size.height()]),
            |(width, pixels): &mut (usize, Vec<Vec3>), p, (r, g, b): (f32, f32, f32)| {
                pixels[p.y() * *width + p.x()] = Vec3::new(r, g, b);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| Error::file(path, format!("not an RGB OpenEXR file: {e}")))?;
    let layer = &image.layer_data;
    let display = image.attributes.display_window;
    let position = layer.attributes.layer_position - display.position;
    let (Ok(x), Ok(y)) = (u32::try_from(position.x()), u32::try_from(position.y())) else {
        return Err(Error::file(path, "its data window starts outside its display window"));
    };
    let note = match layer.attributes.other.get(&Text::from(NOTE)) {
        Some(AttributeValue::Text(t)) => Some(t.to_string()),
        _ => None,
    };
    Ok(ExrPart {
        frame: (display.size.width() as u32, display.size.height() as u32),
        origin: (x, y),
        size: (layer.size.width() as u32, layer.size.height() as u32),
        pixels: layer.channel_data.pixels.1.clone(),
        note,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_part_keeps_its_place_its_note_and_its_exact_floats() {
        let pixels: Vec<Vec3> = (0..12)
            .map(|i| Vec3::new(i as f32 / 7.0, 0.1 + i as f32, f32::from_bits(0x3e4ccccd + i)))
            .collect();
        let part = ExrPart {
            frame: (40, 30),
            origin: (10, 20),
            size: (4, 3),
            pixels,
            note: Some("gridtrace tile 1\nframe 40 30\n".into()),
        };
        let dir = std::env::temp_dir().join(format!("gridtrace-exr-part-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("part.exr");
        std::fs::write(&path, encode_part(&part).unwrap()).unwrap();
        let back = read_part(&path).unwrap();
        let bits = |p: &ExrPart| {
            p.pixels
                .iter()
                .map(|c| c.to_array().map(f32::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&part));
        assert_eq!(back, part);
        // Another reader (the image crate) shows the whole frame, the part
        // in its place.
        let other = image::open(&path).unwrap().to_rgb32f();
        assert_eq!((other.width(), other.height()), (40, 30));
        assert_eq!(other.get_pixel(11, 20).0, part.pixels[1].to_array());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
