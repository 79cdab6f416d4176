//! `gridtrace sweep`: the analysis the course asks for ("which grid size is
//! fastest, and why"), produced by the tool: render one scene with a range of
//! grid resolutions, cubic and proportional to the scene's box, and write a
//! CSV table and an SVG plot of time, intersections per ray and cells
//! traversed per ray, marking the fastest.

use super::args::{RenderArgs, parse_render_args};
use super::flags::FlagReader;
use super::plot::{Figure, Panel, Series};
use super::render_cmd::RenderJob;
use crate::accel::grid::{GridSpec, grid_bounds};
use crate::accel::{self, AccelKind, BuildOptions};
use crate::error::{Error, Result};
use crate::image::{check_output_dir, write_atomically};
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
    check_output_dir(&a.csv)?;
    check_output_dir(&a.svg)?;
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
    let title = job.scene_name();
    write_atomically(&a.svg, to_svg(&rows, &title)?.as_bytes())?;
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

/// Three stacked panels sharing a logarithmic resolution axis: time,
/// intersections per ray and cells per ray, one line per grid shape, the
/// fastest row ringed in each.
pub fn to_svg(rows: &[SweepRow], title: &str) -> Result<String> {
    let panels: [(&str, bool, Metric); 3] = [
        ("time (ms)", true, SweepRow::total_ms),
        ("intersections per ray", true, |r| r.intersections_per_ray),
        ("cells traversed per ray", false, |r| r.cells_per_ray),
    ];
    let best = fastest(rows);
    let series = |value: Metric| {
        [
            ("cubic", "cubic r x r x r"),
            ("proportional", "proportional to the box"),
        ]
        .into_iter()
        .map(|(shape, label)| Series {
            label: label.into(),
            points: rows
                .iter()
                .filter(|r| r.shape == shape)
                .map(|r| (r.resolution as f64, value(r)))
                .collect(),
        })
        .collect()
    };
    Figure {
        title: format!("grid sweep: {title}"),
        x_label: "r, cells along the longest axis".into(),
        panels: panels
            .into_iter()
            .map(|(label, y_log, value)| Panel {
                y_label: label.into(),
                y_log,
                series: series(value),
                mark: best.map(|b| {
                    (
                        (b.resolution as f64, value(b)),
                        format!("fastest: {} {}x{}x{}", b.shape, b.cells[0], b.cells[1], b.cells[2]),
                    )
                }),
            })
            .collect(),
    }
    .to_svg()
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
        let svg = to_svg(&rows, "t<est>").unwrap();
        assert!(svg.contains("t&lt;est&gt;"));
        assert!(svg.contains(": cubic 4x4x4"));
    }
}
