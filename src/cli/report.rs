//! `gridtrace report`: the course's analysis ("which structure and grid
//! size is fastest, and why") as one self-contained HTML page. The scene
//! is rendered once with each structure; the page shows the picture, a
//! table of build time, memory, tests and cells per ray, render time and
//! speed-up over brute force, each structure's cost image on one shared
//! scale, and the grid-size sweep plot with the fastest size ringed.
//! Images are inline PNG, plots inline SVG: the file needs no network and
//! no other file.

use super::args::{RenderArgs, parse_render_args};
use super::flags::FlagReader;
use super::render_cmd::RenderJob;
use super::sweep::{self, SweepRow};
use crate::accel::grid::GridSpec;
use crate::accel::{self, AccelKind, BuildOptions};
use crate::error::{Error, Result};
use crate::image::heatmap::heatmap_to;
use crate::image::{ImageFormat, encode, write_atomically};
use crate::render::{Progress, ProgressMode, Scene, Tracer, render_costs, render_sampled};
use crate::stats::RayStats;
use base64::Engine;
use glam::Vec3;
use std::fmt::Write;
use std::path::PathBuf;
use std::time::Instant;

struct ReportArgs {
    render: RenderArgs,
    html: PathBuf,
    /// Brute force is run only if its estimated render time is below this.
    brute_limit: f64,
    sweep_from: u32,
    sweep_to: u32,
    /// Runs per structure and per sweep size, the best kept.
    repeat: u32,
}

fn parse(words: &[String]) -> Result<ReportArgs> {
    let mut rest = Vec::new();
    let mut brute_limit = 60.0;
    let (mut sweep_from, mut sweep_to) = (2u32, 64u32);
    let mut repeat = 3;
    let mut flags = FlagReader::new(words);
    while let Some((w, name)) = flags.next_word() {
        match name.as_deref() {
            Some("brute_limit") => brute_limit = flags.uint("seconds", 0, 86_400)? as f64,
            Some("sweep_from") => sweep_from = flags.uint("a resolution", 1, 1024)?,
            Some("sweep_to") => sweep_to = flags.uint("a resolution", 1, 1024)?,
            Some("repeat") => repeat = flags.uint("a count", 1, 100)?,
            _ => rest.push(w.to_string()),
        }
    }
    if sweep_from > sweep_to {
        return Err(Error::Usage(format!(
            "--sweep-from {sweep_from} is above --sweep-to {sweep_to}"
        )));
    }
    let mut render = parse_render_args(&rest)?;
    render.quiet = true;
    let html = render
        .output
        .take()
        .ok_or_else(|| Error::Usage("report needs -output report.html".into()))?;
    if html.extension().and_then(|e| e.to_str()) != Some("html") {
        return Err(Error::Usage(format!(
            "{}: the report is an HTML page: -output must end in .html",
            html.display()
        )));
    }
    if render.accel.is_some() || render.visualize_grid || render.visualize_grid_count {
        return Err(Error::Usage(
            "report renders with every structure itself: -accel and -visualize_grid do not go with it".into(),
        ));
    }
    Ok(ReportArgs {
        render,
        html,
        brute_limit,
        sweep_from,
        sweep_to,
        repeat,
    })
}

/// One structure's run.
struct Run {
    label: String,
    build_ms: f64,
    render_ms: f64,
    bytes: usize,
    stats: RayStats,
    /// Primitive tests per pixel, for its cost image.
    tests: Vec<f64>,
    /// Whether its picture has brute force's exact bytes (`None`: brute
    /// force was not run).
    same_picture: Option<bool>,
}

impl Run {
    fn total_ms(&self) -> f64 {
        self.build_ms + self.render_ms
    }
}

/// What the page says of brute force.
enum Brute {
    Ran(Box<Run>),
    /// Skipped: the estimated render time, in ms.
    Skipped(f64),
}

pub fn run_report(words: &[String]) -> Result<()> {
    let a = parse(words)?;
    crate::image::check_output_dir(&a.html)?;
    let job = RenderJob::from_args(a.render.clone())?;
    let scene = job.load_scene()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.render.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Internal(format!("cannot start worker threads: {e}")))?;
    let (width, height) = a.render.size;
    let course_cells = match a.render.grid {
        Some(GridSpec::Cells(c)) => c,
        _ => [10; 3],
    };
    let grid = |spec| BuildOptions {
        grid: spec,
        ..BuildOptions::default()
    };
    let mut picture = None;
    let repeat = a.repeat;
    let mut run = |kind: AccelKind, options: BuildOptions, label: Option<String>| -> Result<Run> {
        pool.install(|| {
            // The best of `repeat` builds and renders (brute force: one),
            // as a shared machine only ever slows a run down.
            let quiet = Progress::new(ProgressMode::Quiet, 1);
            let mut best = None;
            for _ in 0..if kind == AccelKind::Linear { 1 } else { repeat } {
                let t0 = Instant::now();
                let built = accel::build(&scene.world, kind, &options)?;
                let build_ms = t0.elapsed().as_secs_f64() * 1e3;
                let tracer = Tracer::new(&scene, built.accel(), job.shading());
                let t1 = Instant::now();
                let (frame, stats) = render_sampled(&scene, &tracer, (width, height), &job.sampling(), &quiet);
                let render_ms = t1.elapsed().as_secs_f64() * 1e3;
                if best
                    .as_ref()
                    .is_none_or(|b: &(f64, f64, _, _, _)| build_ms + render_ms < b.0 + b.1)
                {
                    best = Some((build_ms, render_ms, built, frame, stats));
                }
            }
            let (build_ms, render_ms, built, frame, stats) = best.expect("at least one run");
            let tracer = Tracer::new(&scene, built.accel(), job.shading());
            let (costs, _) = render_costs(&scene, &tracer, (width, height), &job.sampling(), &quiet);
            let colors = frame.colors();
            let same_picture = picture.as_ref().map(|p: &Vec<Vec3>| same_bits(p, &colors));
            if picture.is_none() {
                picture = Some(colors);
            }
            let cells = built.accel().grid_cells();
            let label = label.unwrap_or_else(|| match kind {
                AccelKind::Grid => format!("grid {}x{}x{} (auto)", cells[0], cells[1], cells[2]),
                AccelKind::Nested => format!("nested grid, top {}x{}x{}", cells[0], cells[1], cells[2]),
                AccelKind::Octree => "octree".into(),
                AccelKind::Bvh => "BVH".into(),
                _ => "brute force".into(),
            });
            eprintln!("{label}: build {build_ms:.1} ms, render {render_ms:.1} ms");
            Ok(Run {
                label,
                build_ms,
                render_ms,
                bytes: built.memory_bytes(),
                stats,
                tests: costs.iter().map(|c| c.tests as f64).collect(),
                same_picture,
            })
        })
    };
    // Brute force first, so every other picture is compared with it,
    // unless an eighth-size render says it would take too long.
    let estimate_ms = pool.install(|| estimate_brute_ms(&scene, &job))?;
    let brute = if estimate_ms <= a.brute_limit * 1e3 {
        Brute::Ran(Box::new(run(AccelKind::Linear, BuildOptions::default(), None)?))
    } else {
        eprintln!("brute force: skipped, estimated {:.0} s", estimate_ms / 1e3);
        Brute::Skipped(estimate_ms)
    };
    let [x, y, z] = course_cells;
    let runs = vec![
        run(
            AccelKind::Grid,
            grid(GridSpec::Cells(course_cells)),
            Some(format!("grid {x}x{y}x{z} (course size)")),
        )?,
        run(AccelKind::Grid, grid(GridSpec::Auto), None)?,
        run(AccelKind::Nested, BuildOptions::default(), None)?,
        run(AccelKind::Octree, BuildOptions::default(), None)?,
        run(AccelKind::Bvh, BuildOptions::default(), None)?,
    ];
    let mut rows: Vec<SweepRow> = Vec::new();
    for r in sweep::resolution_steps(a.sweep_from, a.sweep_to) {
        for (shape, proportional) in [("cubic", false), ("proportional", true)] {
            let cells = sweep::shaped_cells(&scene, r, proportional);
            let mut row = pool.install(|| sweep::measure(&scene, &job, cells, a.repeat))?;
            row.shape = shape;
            row.resolution = r;
            rows.push(row);
        }
    }
    eprintln!("grid sweep: {} sizes", rows.len());
    let title = job.scene_name();
    let plot = sweep::to_svg(&rows, &title)?;
    let page = Page {
        title: &title,
        command: &a.render.words,
        size: (width, height),
        samples: job.sampling().sampler.count(),
        primitives: scene.world.primitive_count(),
        picture: picture.as_deref().unwrap_or_default(),
        brute: &brute,
        runs: &runs,
        sweep: &rows,
        plot: &plot,
    };
    write_atomically(&a.html, page.html()?.as_bytes())?;
    println!("wrote {}", a.html.display());
    Ok(())
}

/// Brute force's render time at full size, from an eighth-size render
/// (time grows with the pixel count).
fn estimate_brute_ms(scene: &Scene, job: &RenderJob) -> Result<f64> {
    let (w, h) = job.args.size;
    let small = ((w / 8).max(1), (h / 8).max(1));
    let built = accel::build(&scene.world, AccelKind::Linear, &BuildOptions::default())?;
    let tracer = Tracer::new(scene, built.accel(), job.shading());
    let t = Instant::now();
    render_sampled(
        scene,
        &tracer,
        small,
        &job.sampling(),
        &Progress::new(ProgressMode::Quiet, 1),
    );
    let scale = (w as f64 * h as f64) / (small.0 as f64 * small.1 as f64);
    Ok(t.elapsed().as_secs_f64() * 1e3 * scale)
}

fn same_bits(a: &[Vec3], b: &[Vec3]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits))
}

/// Everything the page shows.
struct Page<'a> {
    title: &'a str,
    command: &'a [String],
    size: (u32, u32),
    samples: u32,
    primitives: usize,
    picture: &'a [Vec3],
    brute: &'a Brute,
    runs: &'a [Run],
    sweep: &'a [SweepRow],
    plot: &'a str,
}

fn png_data_url(width: u32, height: u32, pixels: &[Vec3]) -> Result<String> {
    let png = encode(ImageFormat::Png, width, height, pixels)?;
    Ok(format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(png)
    ))
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A byte count as people read it: `812 B`, `3.4 MB`.
fn bytes_text(bytes: usize) -> String {
    match bytes {
        0 => "0".into(),
        b if b < 1 << 10 => format!("{b} B"),
        b if b < 1 << 20 => format!("{:.1} KB", b as f64 / 1024.0),
        b => format!("{:.1} MB", b as f64 / (1024.0 * 1024.0)),
    }
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}\
table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:4px 8px;text-align:right}\
th{background:#eee}td:first-child,th:first-child{text-align:left}\
.costs{display:flex;flex-wrap:wrap;gap:12px}.costs figure{margin:0}\
figcaption{font-size:90%;text-align:center}code{background:#f4f4f4}";

/// Marks the page with how many of its images decoded and how many plots
/// it holds, for a browser test to read back.
const CHECK_SCRIPT: &str = "window.addEventListener('load',function(){\
var i=Array.prototype.slice.call(document.images);\
document.body.setAttribute('data-images',i.filter(function(x){return x.complete&&x.naturalWidth>0}).length+'/'+i.length);\
document.body.setAttribute('data-plots',document.querySelectorAll('svg').length);});";

impl Page<'_> {
    fn html(&self) -> Result<String> {
        let (w, h) = self.size;
        let mut s = String::new();
        let title = escape(self.title);
        let _ = write!(
            s,
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
             <title>gridtrace report: {title}</title><style>{STYLE}</style></head><body>\n\
             <h1>Acceleration structures on {title}</h1>\n<p>{w}x{h} pixels, {} sample{} per pixel, {} primitives. \
             Command: <code>gridtrace report {}</code></p>\n",
            self.samples,
            if self.samples == 1 { "" } else { "s" },
            self.primitives,
            escape(&self.command.join(" "))
        );
        let _ = write!(
            s,
            "<h2>The picture</h2>\n<img alt=\"the rendered scene\" src=\"{}\">\n",
            png_data_url(w, h, self.picture)?
        );
        s += &self.table();
        s += &self.findings();
        s += &self.cost_images()?;
        let _ = write!(
            s,
            "<h2>Grid size</h2>\n<p>The uniform grid rendered at every size from {} to {} cells along the \
             scene's longest axis, cubic and in proportion to the scene's box; the fastest is ringed.</p>\n{}\n",
            self.sweep.first().map_or(0, |r| r.resolution),
            self.sweep.last().map_or(0, |r| r.resolution),
            self.plot.find("<svg").map_or(self.plot, |at| &self.plot[at..])
        );
        let _ = write!(s, "<script>{CHECK_SCRIPT}</script>\n</body></html>\n");
        Ok(s)
    }

    fn brute_ms(&self) -> (f64, bool) {
        match self.brute {
            Brute::Ran(r) => (r.total_ms(), false),
            Brute::Skipped(ms) => (*ms, true),
        }
    }

    fn table(&self) -> String {
        let mut s = String::from(
            "<h2>Structures</h2>\n<table><tr><th>structure</th><th>build (ms)</th><th>memory</th>\
             <th>tests per ray</th><th>cells per ray</th><th>render (ms)</th><th>speed-up over brute force</th>\
             <th>same picture as brute force</th></tr>\n",
        );
        let (brute_ms, estimated) = self.brute_ms();
        let row = |s: &mut String, r: &Run| {
            let rays = r.stats.rays().max(1) as f64;
            // Brute force and the BVH enter no cells.
            let cells = match r.stats.cells_traversed {
                0 => "&ndash;".to_string(),
                n => format!("{:.1}", n as f64 / rays),
            };
            let _ = writeln!(
                s,
                "<tr><td>{}</td><td>{:.1}</td><td>{}</td><td>{:.1}</td><td>{}</td><td>{:.1}</td><td>{:.1}x{}</td><td>{}</td></tr>",
                escape(&r.label),
                r.build_ms,
                bytes_text(r.bytes),
                r.stats.intersections as f64 / rays,
                cells,
                r.render_ms,
                brute_ms / r.total_ms().max(1e-3),
                if estimated { " (est.)" } else { "" },
                match r.same_picture {
                    Some(true) => "yes",
                    Some(false) => "NO",
                    None => "&ndash;",
                }
            );
        };
        match self.brute {
            Brute::Ran(r) => row(&mut s, r),
            Brute::Skipped(ms) => {
                let _ = writeln!(
                    s,
                    "<tr><td>brute force</td><td colspan=\"7\">not run: an eighth-size render puts it at {:.0} s \
                     (--brute-limit)</td></tr>",
                    ms / 1e3
                );
            }
        }
        for r in self.runs {
            row(&mut s, r);
        }
        s += "</table>\n<p>Times are wall-clock on every core, the best of --repeat runs (brute force: one); \
              build and render are the structure's own, the speed-up compares build plus render. Tests are ray/primitive tests and cells the grid \
              cells (or octree nodes) entered, as the statistics count them.</p>\n";
        s
    }

    /// The page's answer to the course's question, from the figures.
    fn findings(&self) -> String {
        let mut s = String::from("<h2>Findings</h2>\n<ul>\n");
        if let Some(best) = self.runs.iter().min_by(|a, b| a.total_ms().total_cmp(&b.total_ms())) {
            let rays = best.stats.rays().max(1) as f64;
            let _ = writeln!(
                s,
                "<li>Fastest: <b>{}</b>, {:.1} ms with {:.1} tests per ray.</li>",
                escape(&best.label),
                best.total_ms(),
                best.stats.intersections as f64 / rays
            );
        }
        if let Some(best) = sweep::fastest(self.sweep) {
            let [x, y, z] = best.cells;
            let _ = writeln!(
                s,
                "<li>Fastest grid size: {x}x{y}x{z} ({}), {:.1} ms: {:.1} tests and {:.1} cells per ray. Coarser \
                 grids test more primitives per ray; finer ones walk more (mostly empty) cells and cost more to \
                 build.</li>",
                best.shape,
                best.total_ms(),
                best.intersections_per_ray,
                best.cells_per_ray
            );
        }
        let differ: Vec<&str> = self
            .runs
            .iter()
            .filter(|r| r.same_picture == Some(false))
            .map(|r| r.label.as_str())
            .collect();
        match (self.brute, differ.is_empty()) {
            (Brute::Ran(_), true) => s += "<li>Every structure rendered brute force's picture, bit for bit.</li>\n",
            (Brute::Ran(_), false) => {
                let _ = writeln!(
                    s,
                    "<li>Pictures differ from brute force: {}.</li>",
                    escape(&differ.join(", "))
                );
            }
            (Brute::Skipped(_), _) => s += "<li>Brute force was not run, so pictures were not compared.</li>\n",
        }
        s += "</ul>\n";
        s
    }

    fn cost_images(&self) -> Result<String> {
        let (w, h) = self.size;
        let shared = self
            .runs
            .iter()
            .flat_map(|r| r.tests.iter().copied())
            .fold(0.0, f64::max);
        let mut s = String::from(
            "<h2>Where the tests are</h2>\n<p>Ray/primitive tests per pixel, all the pixel's rays (eye, shadow, \
             reflected, refracted) together; the structures share one scale, brute force (every primitive \
             for every ray) has its own.</p>\n<div class=\"costs\">\n",
        );
        let mut figure = |r: &Run, max: f64| -> Result<()> {
            let (cw, ch, pixels) = heatmap_to(w, h, &r.tests, &format!("tests, {}", r.label), max);
            let _ = writeln!(
                s,
                "<figure><img alt=\"tests per pixel, {0}\" src=\"{1}\"><figcaption>{0}</figcaption></figure>",
                escape(&r.label),
                png_data_url(cw, ch, &pixels)?
            );
            Ok(())
        };
        if let Brute::Ran(r) = self.brute {
            figure(r, r.tests.iter().copied().fold(0.0, f64::max))?;
        }
        for r in self.runs {
            figure(r, shared)?;
        }
        s += "</div>\n";
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_sizes_read_well() {
        assert_eq!(
            escape("<a href=\"x\">&</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;"
        );
        assert_eq!(bytes_text(812), "812 B");
        assert_eq!(bytes_text(3 << 20), "3.0 MB");
    }

    #[test]
    fn needs_an_html_output_and_no_structure_of_its_own() {
        let words = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
        let err = |s: &str| parse(&words(s)).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err("-input a.txt").contains("-output report.html"));
        assert!(err("-input a.txt -output r.png").contains("must end in .html"));
        assert!(err("-input a.txt -output r.html -accel bvh").contains("every structure"));
        assert!(err("-input a.txt -output r.html --sweep-from 9 --sweep-to 3").contains("above"));
        let a = parse(&words("-input a.txt -size 40 30 -output r.html --brute-limit 5")).unwrap();
        assert_eq!(
            (a.html, a.brute_limit, a.render.size),
            (PathBuf::from("r.html"), 5.0, (40, 30))
        );
    }
}
