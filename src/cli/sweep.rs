//! `gridtrace sweep`: the analysis the course asks for ("which grid size is
//! fastest, and why"), produced by the tool: render one scene with a range of
//! grid resolutions, cubic and proportional to the scene's box, and write a
//! CSV table and an SVG plot of time, intersections per ray and cells
//! traversed per ray, marking the fastest.

use super::args::{RenderArgs, parse_render_args};
use super::flags::FlagReader;
use super::render_cmd::RenderJob;
use crate::accel::grid::{GridSpec, grid_bounds};
use crate::accel::{self, AccelKind, BuildOptions};
use crate::error::{Error, Result};
use crate::image::write_atomically;
use crate::render::{Progress, ProgressMode, Scene, Tracer, render};
use std::fmt::Write;
use std::path::PathBuf;
use std::time::Instant;

/// One measured resolution.
#[derive(Clone, Debug)]
pub struct SweepRow {
    pub shape: &'static str,
    /// Cells along the longest axis (the x coordinate of the plot).
    pub resolution: u32,
    pub cells: [u32; 3],
    pub build_ms: f64,
    pub render_ms: f64,
    pub intersections_per_ray: f64,
    pub cells_per_ray: f64,
    pub references_per_primitive: f64,
}

impl SweepRow {
    pub fn total_ms(&self) -> f64 {
        self.build_ms + self.render_ms
    }
}

struct SweepArgs {
    render: RenderArgs,
    from: u32,
    to: u32,
    repeat: u32,
    csv: PathBuf,
    svg: PathBuf,
}

fn parse(words: &[String]) -> Result<SweepArgs> {
    let mut rest = Vec::new();
    let (mut from, mut to, mut repeat) = (1u32, 64u32, 3u32);
    let (mut csv, mut svg) = (PathBuf::from("sweep.csv"), PathBuf::from("sweep.svg"));
    let mut flags = FlagReader::new(words);
    while let Some((w, name)) = flags.next_word() {
        match name.as_deref() {
            Some("from") => from = flags.uint("a resolution", 1, 1024)?,
            Some("to") => to = flags.uint("a resolution", 1, 1024)?,
            Some("repeat") => repeat = flags.uint("a count", 1, 100)?,
            Some("csv") => csv = flags.path("a .csv file")?,
            Some("svg") => svg = flags.path("an .svg file")?,
            // Everything else is the render's, values included.
            _ => rest.push(w.to_string()),
        }
    }
    if from > to {
        return Err(Error::Usage(format!("--from {from} is above --to {to}")));
    }
    let mut render = parse_render_args(&rest)?;
    render.quiet = true;
    Ok(SweepArgs {
        render,
        from,
        to,
        repeat,
        csv,
        svg,
    })
}

/// Resolutions from `from` to `to`, about 12% apart, always including both
/// ends.
pub fn resolution_steps(from: u32, to: u32) -> Vec<u32> {
    let mut v = vec![from];
    let mut r = from as f64;
    loop {
        r = (r * 1.12).max(r + 1.0);
        let n = r.round() as u32;
        if n >= to {
            break;
        }
        v.push(n);
    }
    if to != from {
        v.push(to);
    }
    v
}

/// Cells per axis for a resolution: `r` on every axis (cubic), or `r` on the
/// longest axis and the others in proportion so that cells are near cubes.
pub fn shaped_cells(scene: &Scene, r: u32, proportional: bool) -> [u32; 3] {
    if !proportional {
        return [r; 3];
    }
    let e = grid_bounds(&scene.world).extent();
    let longest = e.max_element();
    [e.x, e.y, e.z].map(|a| ((a / longest * r as f32).round() as u32).max(1))
}

pub fn measure(scene: &Scene, job: &RenderJob, cells: [u32; 3], repeat: u32) -> Result<SweepRow> {
    let (w, h) = job.args.size;
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let mut best: Option<SweepRow> = None;
    for _ in 0..repeat {
        let t0 = Instant::now();
        let options = BuildOptions {
            grid: GridSpec::Cells(cells),
            ..BuildOptions::default()
        };
        let grid = accel::build(&scene.world, AccelKind::Grid, &options)?;
        let build_ms = t0.elapsed().as_secs_f64() * 1e3;
        let tracer = Tracer::new(scene, grid.accel(), job.shading());
        let t1 = Instant::now();
        let (_, stats) = render(scene, &tracer, w, h, &progress);
        let render_ms = t1.elapsed().as_secs_f64() * 1e3;
        let rays = stats.rays().max(1) as f64;
        let row = SweepRow {
            shape: "",
            resolution: 0,
            cells,
            build_ms,
            render_ms,
            intersections_per_ray: stats.intersections as f64 / rays,
            cells_per_ray: stats.cells_traversed as f64 / rays,
            references_per_primitive: grid.grid().map_or(0, |g| g.reference_count()) as f64
                / scene.world.bounded_prims().count().max(1) as f64,
        };
        if best.as_ref().is_none_or(|b| row.total_ms() < b.total_ms()) {
            best = Some(row);
        }
    }
    Ok(best.expect("repeat >= 1"))
}

pub fn run_sweep(words: &[String]) -> Result<()> {
    let a = parse(words)?;
    for p in [&a.csv, &a.svg] {
        let dir = p
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(std::path::Path::new("."));
        if !dir.is_dir() {
            return Err(Error::Usage(format!(
                "{}: folder {} does not exist",
                p.display(),
                dir.display()
            )));
        }
    }
    let job = RenderJob::from_args(a.render.clone())?;
    let scene = job.load_scene()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.render.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Internal(format!("cannot start worker threads: {e}")))?;
    let mut rows = Vec::new();
    for r in resolution_steps(a.from, a.to) {
        for (shape, proportional) in [("cubic", false), ("proportional", true)] {
            let cells = shaped_cells(&scene, r, proportional);
            let mut row = pool.install(|| measure(&scene, &job, cells, a.repeat))?;
            row.shape = shape;
            row.resolution = r;
            eprintln!(
                "{shape:>12} {:>4}x{:<4}x{:<4} {:>9.1} ms  {:>6.1} isect/ray  {:>6.1} cells/ray",
                cells[0],
                cells[1],
                cells[2],
                row.total_ms(),
                row.intersections_per_ray,
                row.cells_per_ray
            );
            rows.push(row);
        }
    }
    write_atomically(&a.csv, to_csv(&rows).as_bytes())?;
    let title = job
        .args
        .input
        .as_ref()
        .and_then(|p| p.file_name())
        .map(|p| p.to_string_lossy().into_owned())
        .unwrap_or_default();
    write_atomically(&a.svg, to_svg(&rows, &title).as_bytes())?;
    if let Some(best) = fastest(&rows) {
        println!(
            "fastest: {} {}x{}x{} ({:.1} ms, {:.1} intersections/ray, {:.1} cells/ray); wrote {} and {}",
            best.shape,
            best.cells[0],
            best.cells[1],
            best.cells[2],
            best.total_ms(),
            best.intersections_per_ray,
            best.cells_per_ray,
            a.csv.display(),
            a.svg.display()
        );
    }
    Ok(())
}

pub fn fastest(rows: &[SweepRow]) -> Option<&SweepRow> {
    rows.iter().min_by(|a, b| a.total_ms().total_cmp(&b.total_ms()))
}

pub fn to_csv(rows: &[SweepRow]) -> String {
    let mut s = String::from(
        "shape,resolution,nx,ny,nz,cells,build_ms,render_ms,total_ms,intersections_per_ray,cells_per_ray,references_per_primitive\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}",
            r.shape,
            r.resolution,
            r.cells[0],
            r.cells[1],
            r.cells[2],
            r.cells.iter().map(|&c| c as u64).product::<u64>(),
            r.build_ms,
            r.render_ms,
            r.total_ms(),
            r.intersections_per_ray,
            r.cells_per_ray,
            r.references_per_primitive
        );
    }
    s
}

/// One plotted quantity of a row.
type Metric = fn(&SweepRow) -> f64;

/// Three stacked panels sharing a logarithmic resolution axis.
pub fn to_svg(rows: &[SweepRow], title: &str) -> String {
    let (w, panel_h, left, top) = (720.0, 200.0, 70.0, 40.0);
    let plot_w = w - left - 30.0;
    let panels: [(&str, Metric); 3] = [
        ("time (ms)", SweepRow::total_ms),
        ("intersections per ray", |r| r.intersections_per_ray),
        ("cells traversed per ray", |r| r.cells_per_ray),
    ];
    let h = top + panels.len() as f64 * (panel_h + 50.0);
    let rmin = rows.iter().map(|r| r.resolution).min().unwrap_or(1).max(1) as f64;
    let rmax = rows.iter().map(|r| r.resolution).max().unwrap_or(1).max(2) as f64;
    let x_of = |r: u32| left + ((r as f64).ln() - rmin.ln()) / (rmax.ln() - rmin.ln()).max(1e-9) * plot_w;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{left}" y="20" font-size="14">grid sweep: {}</text>"#,
        xml_escape(title)
    );
    let best = fastest(rows);
    for (p, (label, value)) in panels.iter().enumerate() {
        let y0 = top + p as f64 * (panel_h + 50.0);
        // Logarithmic: the interesting part is the minimum, a factor of a
        // hundred below the coarse-grid end.
        let vmax = rows.iter().map(value).fold(1e-9f64, f64::max);
        let vmin = rows
            .iter()
            .map(value)
            .fold(f64::INFINITY, f64::min)
            .clamp(1e-9, vmax / 1.5);
        let y_of = |v: f64| y0 + panel_h - (v.max(vmin).ln() - vmin.ln()) / (vmax.ln() - vmin.ln()) * panel_h;
        let _ = writeln!(
            s,
            r#"<rect x="{left}" y="{y0}" width="{plot_w}" height="{panel_h}" fill="none" stroke="black"/>"#
        );
        let _ = writeln!(s, r#"<text x="{left}" y="{}" >{label} (log scale)</text>"#, y0 - 6.0);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{vmax:.1}</text>"#,
            left - 4.0,
            y0 + 10.0
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{vmin:.1}</text>"#,
            left - 4.0,
            y0 + panel_h
        );
        for r in resolution_ticks(rmin as u32, rmax as u32) {
            let x = x_of(r);
            let _ = writeln!(
                s,
                r#"<line x1="{x}" y1="{}" x2="{x}" y2="{}" stroke="black"/><text x="{x}" y="{}" text-anchor="middle">{r}</text>"#,
                y0 + panel_h,
                y0 + panel_h + 4.0,
                y0 + panel_h + 16.0
            );
        }
        for (shape, color) in [("cubic", "#1f5fbf"), ("proportional", "#d0621a")] {
            let pts: Vec<String> = rows
                .iter()
                .filter(|r| r.shape == shape)
                .map(|r| format!("{:.1},{:.1}", x_of(r.resolution), y_of(value(r))))
                .collect();
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{color}" stroke-width="2"/>"#,
                pts.join(" ")
            );
        }
        if let Some(b) = best {
            let _ = writeln!(
                s,
                r#"<circle cx="{:.1}" cy="{:.1}" r="5" fill="none" stroke="red" stroke-width="2"/>"#,
                x_of(b.resolution),
                y_of(value(b))
            );
        }
    }
    let ly = h - 28.0;
    let _ = writeln!(
        s,
        "<text x=\"{left}\" y=\"{ly}\"><tspan fill=\"#1f5fbf\">cubic r x r x r</tspan>   \
         <tspan fill=\"#d0621a\">proportional to the box (r on the longest axis)</tspan>   \
         <tspan fill=\"red\">o fastest{}</tspan></text>",
        best.map(|b| format!(": {} {}x{}x{}", b.shape, b.cells[0], b.cells[1], b.cells[2]))
            .unwrap_or_default()
    );
    let _ = writeln!(
        s,
        "<text x=\"{left}\" y=\"{}\">x axis: r, the cells along the longest axis (log scale)</text>",
        ly + 16.0
    );
    s.push_str("</svg>\n");
    s
}

fn resolution_ticks(lo: u32, hi: u32) -> Vec<u32> {
    [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024]
        .into_iter()
        .filter(|&t| t >= lo && t <= hi)
        .collect()
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_cover_the_range() {
        let s = resolution_steps(1, 64);
        assert_eq!(s.first(), Some(&1));
        assert_eq!(s.last(), Some(&64));
        assert!(s.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(resolution_steps(5, 5), vec![5]);
    }

    #[test]
    fn csv_and_svg_mark_the_fastest() {
        let row = |r: u32, ms: f64| SweepRow {
            shape: "cubic",
            resolution: r,
            cells: [r; 3],
            build_ms: 0.0,
            render_ms: ms,
            intersections_per_ray: 10.0 / r as f64,
            cells_per_ray: r as f64,
            references_per_primitive: 1.0,
        };
        let rows = vec![row(1, 50.0), row(4, 10.0), row(16, 30.0)];
        assert_eq!(fastest(&rows).unwrap().resolution, 4);
        let csv = to_csv(&rows);
        assert_eq!(csv.lines().count(), 4);
        assert!(csv.contains("cubic,4,4,4,4,64,0.000,10.000,10.000,2.500,4.000,1.000"));
        let svg = to_svg(&rows, "t<est>");
        assert!(svg.contains("t&lt;est&gt;"));
        assert!(svg.contains(": cubic 4x4x4"));
    }
}
