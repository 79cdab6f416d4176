//! Line plots as SVG, drawn with plotters: stacked panels that share a
//! logarithmic x axis, each with its own y axis (linear or logarithmic),
//! labelled axes with round-valued ticks, and a legend boxed in an upper
//! corner of the panel, above the lines and clear of the axis labels.

use crate::error::{Error, Result};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

/// One line of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// One panel: its y axis and its lines.
#[derive(Clone, Debug)]
pub struct Panel {
    pub y_label: String,
    pub y_log: bool,
    pub series: Vec<Series>,
    /// A point drawn as a large ring, with its legend entry.
    pub mark: Option<((f64, f64), String)>,
}

/// Panels stacked top to bottom over one x axis.
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub panels: Vec<Panel>,
}

/// One panel with both axes logarithmic.
pub struct LogLogPlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

impl LogLogPlot {
    pub fn to_svg(self) -> Result<String> {
        Figure {
            title: self.title,
            x_label: self.x_label,
            panels: vec![Panel {
                y_label: self.y_label,
                y_log: true,
                series: self.series,
                mark: None,
            }],
        }
        .to_svg()
    }
}

/// Colours told apart with any common colour blindness (Okabe and Ito).
const COLOURS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
];

const WIDTH: u32 = 760;
const PANEL_HEIGHT: u32 = 300;

fn plot_error<E: std::fmt::Debug>(e: E) -> Error {
    Error::Internal(format!("drawing the plot: {e:?}"))
}

impl Figure {
    pub fn to_svg(&self) -> Result<String> {
        let mut svg = String::new();
        let panels = self.panels.len().max(1) as u32;
        {
            let root = SVGBackend::with_string(&mut svg, (WIDTH, 40 + panels * PANEL_HEIGHT)).into_drawing_area();
            root.fill(&WHITE).map_err(plot_error)?;
            let root = root.titled(&self.title, ("sans-serif", 20)).map_err(plot_error)?;
            let areas = root.split_evenly((panels as usize, 1));
            let all = || {
                self.panels
                    .iter()
                    .flat_map(|p| p.series.iter().flat_map(|s| s.points.iter()))
            };
            let (x0, x1) = padded_log_range(all().map(|p| p.0));
            for (panel, area) in self.panels.iter().zip(&areas) {
                let ys = || {
                    panel
                        .series
                        .iter()
                        .flat_map(|s| s.points.iter().map(|p| p.1))
                        .chain(panel.mark.iter().map(|m| m.0.1))
                };
                let x = log_axis(x0, x1);
                // The top third of each panel is headroom for the legend,
                // so it never covers a line.
                if panel.y_log {
                    let (y0, y1) = padded_log_range(ys());
                    let y1 = round_up(y1 * (y1 / y0).powf(0.5));
                    draw_panel(area, self, panel, x, log_axis(y0, y1))?;
                } else {
                    let hi = ys().fold(0.0f64, f64::max);
                    let top = if hi > 0.0 { hi * 1.5 } else { 1.0 };
                    draw_panel(area, self, panel, x, 0.0..top)?;
                }
            }
            root.present().map_err(plot_error)?;
        }
        Ok(svg)
    }
}

/// A logarithmic axis over `lo..hi` whose labelled ticks are 1, 2 and 5
/// times the powers of ten and whose grid lines are at every digit.
fn log_axis(lo: f64, hi: f64) -> impl AsRangedCoord<Value = f64, CoordDescType: ValueFormatter<f64>> {
    let within = |mantissas: &'static [f64]| {
        let first = lo.log10().floor() as i32;
        let last = hi.log10().ceil() as i32;
        (first..=last)
            .flat_map(move |e| mantissas.iter().map(move |m| m * 10f64.powi(e)))
            .filter(|v| (lo * (1.0 - 1e-9)..=hi * (1.0 + 1e-9)).contains(v))
            .collect::<Vec<f64>>()
    };
    (lo..hi)
        .log_scale()
        .with_key_points(within(&[1.0, 2.0, 5.0]))
        .with_light_points(within(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]))
}

/// A range holding every positive value, widened a little each way so no
/// point sits on the frame.
fn padded_log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (1.0, 10.0);
    }
    let (lo, hi) = if lo == hi { (lo / 2.0, hi * 2.0) } else { (lo, hi) };
    let pad = (hi / lo).powf(0.04);
    (round_down(lo / pad), round_up(hi * pad))
}

/// The largest 1, 2 or 5 times a power of ten at or below `v`, so an axis
/// starts on a labelled tick.
fn round_down(v: f64) -> f64 {
    let decade = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0]
        .iter()
        .map(|m| m * decade)
        .find(|&t| t <= v * (1.0 + 1e-9))
        .unwrap_or(decade)
}

/// The smallest 1, 2 or 5 times a power of ten at or above `v`.
fn round_up(v: f64) -> f64 {
    let decade = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * decade)
        .find(|&t| t >= v * (1.0 - 1e-9))
        .unwrap_or(10.0 * decade)
}

fn draw_panel<DB, X, Y>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    figure: &Figure,
    panel: &Panel,
    x: X,
    y: Y,
) -> Result<()>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc(figure.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_label_formatter(&|v| round_label(*v))
        .y_label_formatter(&|v| round_label(*v))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.12))
        .draw()
        .map_err(plot_error)?;
    for (k, s) in panel.series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), colour.stroke_width(2)))
            .map_err(plot_error)?
            .label(s.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(2)));
        chart
            .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(plot_error)?;
    }
    if let Some((at, label)) = &panel.mark {
        chart
            .draw_series(std::iter::once(Circle::new(*at, 8, BLACK.stroke_width(2))))
            .map_err(plot_error)?
            .label(label.as_str())
            .legend(|(x, y)| Circle::new((x + 11, y), 6, BLACK.stroke_width(2)));
    }
    // The legend goes in the upper corner the lines leave empty: the right
    // one unless a line ends in the upper half.
    let (y_lo, y_hi) = {
        let r = chart.y_range();
        (r.start, r.end)
    };
    let height_of = |y: f64| {
        if panel.y_log {
            (y.ln() - y_lo.ln()) / (y_hi.ln() - y_lo.ln())
        } else {
            (y - y_lo) / (y_hi - y_lo)
        }
    };
    let ends_high = panel
        .series
        .iter()
        .filter_map(|s| s.points.iter().max_by(|a, b| a.0.total_cmp(&b.0)))
        .any(|p| height_of(p.1) > 0.5);
    let corner = if ends_high {
        SeriesLabelPosition::UpperLeft
    } else {
        SeriesLabelPosition::UpperRight
    };
    chart
        .configure_series_labels()
        .position(corner)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.4))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(plot_error)?;
    Ok(())
}

/// A tick's value with as few digits as it needs: 1, 2.5, 0.01, 1e-5.
fn round_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        return format!("{v:.0e}");
    }
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(round_label(1.0), "1");
        assert_eq!(round_label(2.5), "2.5");
        assert_eq!(round_label(0.01), "0.01");
        assert_eq!(round_label(200.0), "200");
        assert_eq!(round_label(0.00001), "1e-5");
    }

    #[test]
    fn a_figure_has_its_labels_and_every_legend_entry() {
        let f = LogLogPlot {
            title: "a <scene>".into(),
            x_label: "samples per pixel".into(),
            y_label: "error".into(),
            series: vec![
                Series {
                    label: "random (slope -0.50)".into(),
                    points: vec![(1.0, 0.3), (4.0, 0.15), (16.0, 0.075)],
                },
                Series {
                    label: "sobol".into(),
                    points: vec![(1.0, 0.2), (16.0, 0.01)],
                },
            ],
        };
        let svg = f.to_svg().unwrap();
        for text in [
            "samples per pixel",
            "error",
            "random (slope -0.50)",
            "sobol",
            "a &lt;scene&gt;",
        ] {
            assert!(svg.contains(text), "{text} missing");
        }
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    }

    #[test]
    fn padded_ranges_hold_their_values() {
        let (lo, hi) = padded_log_range([2.1, 48.0, -1.0, 0.0].into_iter());
        assert_eq!((lo, hi), (1.0, 100.0));
        assert_eq!((round_down(0.0024), round_up(0.13)), (0.002, 0.2));
        assert_eq!(padded_log_range(std::iter::empty()), (1.0, 10.0));
    }
}
