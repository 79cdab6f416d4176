//! Pictures of a value per pixel (what each pixel's rays cost) on the
//! viridis colour map, perceptually even and readable in grey, with a
//! legend strip below: the map's bar, round-valued ticks from 0 to the
//! scale's top, and a title saying what is measured.

use super::font::{GLYPH_HEIGHT, GLYPH_WIDTH, draw_text};
use glam::Vec3;
use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};

/// Height of the legend strip under the picture.
const LEGEND: u32 = 40;
/// The narrowest canvas, so the legend's labels have room.
const MIN_WIDTH: u32 = 240;

/// The top of the scale: the smallest 1, 2 or 5 times a power of ten at
/// or above `max`, and the step between its ticks (4 to 5 steps).
pub fn round_scale(max: f64) -> (f64, f64) {
    if max.is_nan() || max <= 0.0 {
        return (1.0, 0.25);
    }
    let decade = 10f64.powf(max.log10().floor());
    let top = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * decade)
        .find(|&t| t >= max * (1.0 - 1e-12))
        .unwrap_or(10.0 * decade);
    let lead = top / 10f64.powf(top.log10().floor());
    // 1 -> 0.25 steps read poorly; 1 and 5 take fifths, 2 takes halves.
    let step = if (lead - 2.0).abs() < 1e-9 {
        top / 4.0
    } else {
        top / 5.0
    };
    (top, step)
}

/// The colour of `value` on a scale from 0 to `top`.
pub fn viridis(value: f64, top: f64) -> [u8; 3] {
    let c = ViridisRGB.get_color((value / top).clamp(0.0, 1.0) as f32);
    [c.0, c.1, c.2]
}

/// `values` (rows from the top) as a heat map with its legend: returns the
/// canvas's width and height and its pixels as linear colours that the
/// 8-bit writers turn back into exactly these bytes.
pub fn heatmap(width: u32, height: u32, values: &[f64], title: &str) -> (u32, u32, Vec<Vec3>) {
    let max = values.iter().copied().fold(0.0, f64::max);
    heatmap_to(width, height, values, title, max)
}

/// [`heatmap`] on a scale that reaches at least `max`, so that several
/// maps (one per structure) can share one scale.
pub fn heatmap_to(width: u32, height: u32, values: &[f64], title: &str, max: f64) -> (u32, u32, Vec<Vec3>) {
    let (top, _) = round_scale(max);
    let mut rgb = vec![0u8; (width * height * 3) as usize];
    for (pixel, &v) in rgb.chunks_exact_mut(3).zip(values) {
        pixel.copy_from_slice(&viridis(v, top));
    }
    with_legend(width, height, &rgb, title, max)
}

/// A picture (8-bit RGB, rows from the top) with the legend strip of a
/// viridis scale reaching at least `max` below it: the title, the bar,
/// and round-valued ticks from 0.
pub fn with_legend(width: u32, height: u32, picture: &[u8], title: &str, max: f64) -> (u32, u32, Vec<Vec3>) {
    let (top, step) = round_scale(max);
    let canvas_w = width.max(MIN_WIDTH);
    let canvas_h = height + LEGEND;
    let mut rgb = vec![0u8; (canvas_w * canvas_h * 3) as usize];
    for (y, row) in picture.chunks_exact(width as usize * 3).enumerate() {
        let i = y * canvas_w as usize * 3;
        rgb[i..i + row.len()].copy_from_slice(row);
    }
    // The legend: title, bar, ticks and their labels, in light grey on black.
    let grey = [220, 220, 220];
    let y0 = height + 3;
    draw_text(&mut rgb, canvas_w, 6, y0, title, grey);
    let (bar_x0, bar_x1) = (8, canvas_w - 16);
    let bar_y = y0 + GLYPH_HEIGHT + 3;
    for x in bar_x0..=bar_x1 {
        let c = viridis((x - bar_x0) as f64 / (bar_x1 - bar_x0) as f64 * top, top);
        for y in bar_y..bar_y + 8 {
            let i = ((y * canvas_w + x) * 3) as usize;
            rgb[i..i + 3].copy_from_slice(&c);
        }
    }
    let ticks = (top / step).round() as u32;
    for t in 0..=ticks {
        let value = step * t as f64;
        let x = bar_x0 + ((bar_x1 - bar_x0) as f64 * value / top).round() as u32;
        for y in bar_y + 8..bar_y + 11 {
            let i = ((y * canvas_w + x) * 3) as usize;
            rgb[i..i + 3].copy_from_slice(&grey);
        }
        let label = tick_label(value);
        let half = (label.len() as u32 * (GLYPH_WIDTH + 1)) / 2;
        draw_text(&mut rgb, canvas_w, x.saturating_sub(half), bar_y + 12, &label, grey);
    }
    (canvas_w, canvas_h, super::from_rgb8(&rgb))
}

/// A tick's value as people write it: `0`, `250`, `1.5`, `20k`, `2M`.
fn tick_label(v: f64) -> String {
    let (scaled, suffix) = if v >= 1e6 {
        (v / 1e6, "M")
    } else if v >= 1e4 {
        (v / 1e3, "k")
    } else {
        (v, "")
    };
    let text = format!("{:.2}", scaled);
    let text = text.trim_end_matches('0').trim_end_matches('.');
    format!("{text}{suffix}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_end_on_round_values() {
        assert_eq!(round_scale(37.0), (50.0, 10.0));
        assert_eq!(round_scale(50.0), (50.0, 10.0));
        assert_eq!(round_scale(120.0), (200.0, 50.0));
        assert_eq!(round_scale(0.8), (1.0, 0.2));
        assert_eq!(round_scale(0.0), (1.0, 0.25));
        assert_eq!(tick_label(250.0), "250");
        assert_eq!(tick_label(20_000.0), "20k");
        assert_eq!(tick_label(0.2), "0.2");
        assert_eq!(tick_label(2_500_000.0), "2.5M");
    }

    #[test]
    fn the_map_runs_dark_to_bright_and_writes_back_exactly() {
        let dark = viridis(0.0, 1.0);
        let bright = viridis(1.0, 1.0);
        let luma = |c: [u8; 3]| c[0] as u32 * 3 + c[1] as u32 * 6 + c[2] as u32;
        assert!(luma(dark) < luma(viridis(0.5, 1.0)) && luma(viridis(0.5, 1.0)) < luma(bright));
        let (w, h, pixels) = heatmap(4, 2, &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], "tests");
        assert_eq!((w, h), (MIN_WIDTH, 2 + LEGEND));
        let byte = |c: f32| crate::image::to_byte(c);
        let back = pixels[3].to_array().map(byte);
        assert_eq!(back, viridis(3.0, 10.0));
    }
}
