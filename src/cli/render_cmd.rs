//! The render command: resolved settings from the flags, then load, build,
//! trace, write, report.

use super::args::{GridSpec, RenderArgs, parse_render_args};
use super::merge::{TileRecord, tile_record_path};
use crate::accel::grid::check_resolution;
use crate::accel::{self, AccelKind, BuildOptions, Structure};
use crate::error::{Error, Result};
use crate::image::exr_window::{ExrPart, encode_part};
use crate::image::heatmap::heatmap;
use crate::image::{check_output_path, write_image};
use crate::render::sampling::{filter_image, samples_image};
use crate::render::visualize::{GridLook, render_grid};
use crate::render::{
    Filter, Progress, ProgressMode, Sampler, Sampling, Scene, ShadingOptions, Tracer, Window, render_costs,
    render_sampled, render_sampled_keeping, render_sampled_window,
};
use crate::scene::{parse_scene, parse_scene_file, parse_scene_with_meshes};
use crate::stats::{Phases, RenderSummary, StructureFigures, format_block, stats_record};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The bundled example scene and its mesh, embedded in the binary.
pub const DEMO_SCENE: &str = include_str!("../../assets/demo.txt");
pub const DEMO_MESH: (&str, &str) = ("demo_torus.obj", include_str!("../../assets/demo_torus.obj"));

#[derive(Clone, Debug)]
pub enum SceneSource {
    File(PathBuf),
    Demo,
    /// Scene text made by the program, read as if it were the file `path`
    /// (meshes are looked for beside it).
    Text {
        text: String,
        path: PathBuf,
    },
}

/// Settings derived from the flags, checked before any work is done.
#[derive(Clone, Debug)]
pub struct RenderJob {
    pub source: SceneSource,
    pub args: RenderArgs,
}

impl RenderJob {
    pub fn from_args(args: RenderArgs) -> Result<Self> {
        let input = args
            .input
            .clone()
            .ok_or_else(|| Error::Usage("no scene given: use -input scene.txt (or `gridtrace demo`)".into()))?;
        Ok(RenderJob {
            source: SceneSource::File(input),
            args,
        })
    }

    fn outputs(&self) -> Vec<&Path> {
        let a = &self.args;
        a.output
            .iter()
            .map(PathBuf::as_path)
            .chain(a.depth.iter().map(|d| d.2.as_path()))
            .chain(a.normals.iter().map(PathBuf::as_path))
            .chain(a.render_samples.iter().map(|r| r.0.as_path()))
            .chain(a.render_filter.iter().map(|r| r.0.as_path()))
            .chain(a.cost_image.iter().map(PathBuf::as_path))
            .collect()
    }

    pub fn load_scene(&self) -> Result<Scene> {
        Scene::from_desc(self.parse_scene()?)
    }

    /// The scene as written, before flattening.
    pub fn parse_scene(&self) -> Result<crate::scene::SceneDesc> {
        let mut desc = match &self.source {
            SceneSource::File(path) => {
                if !path.to_string_lossy().ends_with(".txt") {
                    return Err(Error::Usage(format!(
                        "{}: scene files end in .txt (as the course's parser requires)",
                        path.display()
                    )));
                }
                parse_scene_file(path)?
            }
            SceneSource::Demo => parse_scene_with_meshes(DEMO_SCENE, Path::new("demo.txt"), &[DEMO_MESH])?,
            SceneSource::Text { text, path } => parse_scene(text, path)?,
        };
        desc.mesh_normals = self.args.mesh_normals;
        Ok(desc)
    }

    /// The scene file's name, for titles ("" for the demo).
    pub fn scene_name(&self) -> String {
        self.args
            .input
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|p| p.to_string_lossy().into_owned())
            .unwrap_or_default()
    }

    /// The part of the frame `-crop` or `-tile` asks for, checked against
    /// the image size and the flags it cannot go with.
    pub fn window(&self) -> Result<Option<Window>> {
        let a = &self.args;
        let (width, height) = a.size;
        let window = match (a.crop, a.tile) {
            (Some(_), Some(_)) => return Err(Error::Usage("-crop and -tile each choose the pixels: give one".into())),
            (Some([x0, x1, y0, y1]), None) => {
                if !(x0 < x1 && x1 <= width && y0 < y1 && y1 <= height) {
                    return Err(Error::Usage(format!(
                        "-crop {x0} {x1} {y0} {y1}: expected x0 < x1 <= {width} and y0 < y1 <= {height} (the image size)"
                    )));
                }
                Window { x0, x1, y0, y1 }
            }
            (None, Some((index, count))) => {
                if count > height {
                    return Err(Error::Usage(format!(
                        "-tile {index}/{count}: a {height}-row image splits into at most {height} tiles"
                    )));
                }
                if a.output.as_ref().is_some_and(|o| crate::image::is_stdout(o)) {
                    return Err(Error::Usage(
                        "-tile writes a record beside its image: give -output a file".into(),
                    ));
                }
                Window::tile(index, count, (width, height))
            }
            (None, None) => return Ok(None),
        };
        if a.visualize_grid || a.visualize_grid_count || a.cost_image.is_some() || a.render_samples.is_some() {
            return Err(Error::Usage(
                "-crop and -tile render the picture only: not with -visualize_grid, -cost_image or -render_samples"
                    .into(),
            ));
        }
        Ok(Some(window))
    }

    /// What makes two tiles parts of one frame: the scene file's bytes and
    /// every flag but those that choose the pixels, the files written, the
    /// threads and the messages.
    pub fn digest(&self) -> Result<u64> {
        let mut flags = self.args.clone();
        flags.crop = None;
        flags.tile = None;
        flags.output = None;
        flags.depth = None;
        flags.normals = None;
        flags.stats_json = None;
        flags.threads = None;
        flags.quiet = false;
        flags.words = Vec::new();
        let mut bytes = format!("{flags:?}").into_bytes();
        if let SceneSource::File(path) = &self.source {
            bytes.extend(std::fs::read(path).map_err(|e| Error::file(path, e))?);
        }
        // FNV-1a: a stable hash, the same on every machine and build.
        Ok(bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
        }))
    }

    /// The sampling the flags ask for.
    pub fn sampling(&self) -> Sampling {
        Sampling {
            sampler: self.args.sampler,
            filter: self.args.filter,
            seed: self.args.seed,
        }
    }

    pub fn shading(&self) -> ShadingOptions {
        ShadingOptions {
            shadows: self.args.shadows,
            shade_back: self.args.shade_back,
            bounces: self.args.bounces,
            min_weight: self.args.weight,
            light_samples: self.args.light_samples,
            eye_packets: self.args.eye_packets,
        }
    }
}

pub fn run_demo(words: &[String]) -> Result<()> {
    let mut args = parse_render_args(words)?;
    if args.input.is_some() {
        return Err(Error::Usage(
            "demo renders the bundled scene: it takes no -input".into(),
        ));
    }
    if args.output.is_none() {
        args.output = Some(PathBuf::from("demo.png"));
    }
    if args.size == RenderArgs::default().size {
        args.size = (512, 384);
    }
    // The scene's soft shadow, glossy sphere and depth of field need many
    // samples per pixel; 16 keeps the render near two seconds on two cores.
    if args.sampler == Sampler::Center {
        args.sampler = Sampler::Sobol(16);
        if args.filter.is_none() {
            args.filter = Some(Filter::Gaussian(0.5));
        }
    }
    if args.bounces == 0 {
        args.bounces = 5;
        args.weight = args.weight.max(0.01);
    }
    if args.grid.is_none() && args.accel.is_none() {
        args.accel = Some(AccelKind::Auto);
    }
    render_and_say_where(&RenderJob {
        source: SceneSource::Demo,
        args,
    })
}

/// [`run_render`], then "wrote FILE" on stderr unless `-quiet`: for the
/// subcommands that choose the output name themselves.
pub fn render_and_say_where(job: &RenderJob) -> Result<()> {
    run_render(job)?;
    if !job.args.quiet
        && let Some(out) = &job.args.output
    {
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

/// Which structure the flags ask for. Without `-accel` or `-grid` the
/// renderer casts by brute force (the course's `RayCast`), so the
/// statistics keep the course's meaning; `-grid` alone is the uniform grid.
pub fn resolve_accel(args: &RenderArgs) -> Result<AccelKind> {
    match (args.accel, args.grid) {
        (None, None) => Ok(AccelKind::Linear),
        (None, Some(_)) | (Some(AccelKind::Grid), _) => Ok(AccelKind::Grid),
        (Some(AccelKind::Nested), _) => Ok(AccelKind::Nested),
        (Some(k), Some(_)) => Err(Error::Usage(format!(
            "-grid sets the grid's size; it does not go with -accel {}",
            format!("{k:?}").to_lowercase()
        ))),
        (Some(k), None) => Ok(k),
    }
}

/// Refuses an image, or the samples a filter keeps, that would pass the
/// memory budget.
fn check_image_memory(job: &RenderJob) -> Result<()> {
    let (w, h) = job.args.size;
    let pixels = w as u64 * h as u64;
    // The frame, its colours and the encoded file.
    let per_pixel = std::mem::size_of::<crate::render::Sample>() as u64 + 16;
    crate::budget::check(|| format!("a {w}x{h} image"), pixels * per_pixel)?;
    let sampling = job.sampling();
    if job.args.render_samples.is_some() || sampling.filter.is_some() {
        let spp = sampling.sampler.count() as u64;
        let bytes = pixels * spp * std::mem::size_of::<crate::render::SubSample>() as u64;
        crate::budget::check(
            || format!("keeping {spp} samples a pixel of a {w}x{h} image for its filter"),
            bytes,
        )?;
    }
    Ok(())
}

/// Builds the structure the flags ask for over the scene.
pub fn build_accel(args: &RenderArgs, scene: &Scene) -> Result<Structure> {
    let options = BuildOptions {
        grid: args.grid.unwrap_or(GridSpec::Auto),
        mailbox: args.mailbox,
        ..BuildOptions::default()
    };
    accel::build(&scene.world, resolve_accel(args)?, &options)
}

pub fn run_render(job: &RenderJob) -> Result<()> {
    let a = &job.args;
    for out in job.outputs() {
        check_output_path(out)?;
    }
    if let Some(bytes) = a.max_memory {
        crate::budget::set_limit(bytes);
    }
    if let Some(GridSpec::Cells(cells)) = a.grid {
        check_resolution(cells)?;
    }
    check_image_memory(job)?;
    let window = job.window()?;
    let kind = resolve_accel(a)?;
    if (a.visualize_grid || a.visualize_grid_count) && !matches!(kind, AccelKind::Grid | AccelKind::Nested) {
        return Err(Error::Usage(
            "-visualize_grid needs a grid: add -grid nx ny nz (or -grid auto)".into(),
        ));
    }
    if let Some(path) = &a.stats_json {
        crate::image::check_output_dir(path)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Internal(format!("cannot start worker threads: {e}")))?;
    let begin = Instant::now();
    let mut phases = Phases::default();
    // Large meshes are read on the worker threads too.
    let desc = pool.install(|| job.parse_scene())?;
    phases.parse = begin.elapsed();
    let scene = Scene::from_desc(desc)?;
    phases.flatten = begin.elapsed() - phases.parse;
    if !a.quiet {
        for w in &scene.warnings {
            eprintln!("note: {w}");
        }
        if !a.ignored.is_empty() {
            eprintln!(
                "note: {} only drive the course's OpenGL preview; gridtrace does not use them",
                a.ignored.join(", ")
            );
        }
    }

    let (width, height) = a.size;
    let start = Instant::now();
    if let Some(seconds) = a.time_limit {
        crate::stop::set_deadline(start + std::time::Duration::from_secs_f32(seconds));
    }
    let built = build_accel(a, &scene)?;
    phases.build = start.elapsed();
    let tracer = Tracer::new(&scene, built.accel(), job.shading());
    let mode = if a.quiet {
        ProgressMode::Quiet
    } else {
        ProgressMode::Auto
    };
    let tiles = (width.div_ceil(crate::render::TILE) * height.div_ceil(crate::render::TILE)) as u64;
    let progress = Progress::new(mode, tiles);
    let visualize = if a.visualize_grid_count {
        Some(GridLook::Count)
    } else if a.visualize_grid {
        Some(GridLook::Opaque)
    } else {
        None
    };
    let sampling = job.sampling();
    let (frame, subs, stats) = match (visualize, built.grid()) {
        (Some(look), Some(g)) => {
            let (frame, stats) = pool.install(|| render_grid(&scene, g, look, width, height, &progress));
            let centres = frame.centre_samples();
            (frame, centres, stats)
        }
        (Some(_), None) => {
            return Err(Error::Usage(
                "-visualize_grid needs a grid: add -grid nx ny nz (or -grid auto)".into(),
            ));
        }
        (None, _) if window.is_some() => {
            let window = window.unwrap_or(Window::full(width, height));
            let (frame, stats) =
                pool.install(|| render_sampled_window(&scene, &tracer, (width, height), window, &sampling, &progress));
            (frame, Vec::new(), stats)
        }
        (None, _) if a.render_samples.is_some() => {
            pool.install(|| render_sampled_keeping(&scene, &tracer, (width, height), &sampling, &progress))
        }
        (None, _) => {
            let (frame, stats) =
                pool.install(|| render_sampled(&scene, &tracer, (width, height), &sampling, &progress));
            (frame, Vec::new(), stats)
        }
    };
    let elapsed = start.elapsed();
    phases.render = elapsed - phases.build;
    let stopped = crate::stop::requested();
    match stopped {
        Some(crate::stop::Reason::Signal) => return Err(Error::Interrupted),
        Some(crate::stop::Reason::TimeLimit) if !a.write_partial => {
            return Err(Error::TimeLimit { partial: false });
        }
        _ => {}
    }

    if let Some((out, zoom)) = &a.render_samples {
        let per_pixel = subs.len() / (width as usize * height as usize).max(1);
        let (w, h, image) = samples_image(width, height, per_pixel.max(1), &subs, *zoom);
        write_image(out, w, h, &image)?;
    }
    if let Some((out, zoom)) = &a.render_filter {
        // Without a filter flag a pixel is the mean of its own samples: a
        // box of half-side half a pixel.
        let (w, h, image) = filter_image(width, height, a.filter.unwrap_or(Filter::Box(0.5)), *zoom);
        write_image(out, w, h, &image)?;
    }

    // A window's images are the window's pixels.
    let (frame_size, (width, height)) = ((width, height), (frame.width, frame.height));
    if let (Some(out), Some(GridLook::Count), Some(grid)) = (&a.output, visualize, built.grid()) {
        // The cells on the cost images' map, with its legend below.
        let rgb = crate::image::to_rgb8(&frame.colors());
        let max = grid.max_cell_count() as f64;
        let (w, h, pixels) = crate::image::heatmap::with_legend(width, height, &rgb, "primitives per cell", max);
        write_image(out, w, h, &pixels)?;
    } else if let Some(out) = &a.output {
        let record = match (window, a.tile) {
            (Some(window), Some(_)) => Some(TileRecord {
                frame: frame_size,
                window,
                digest: job.digest()?,
                stats,
            }),
            _ => None,
        };
        match window {
            // An OpenEXR window keeps its place in the frame (its data
            // window), and a tile's record rides in it as an attribute.
            Some(w) if crate::image::ImageFormat::from_path(out)? == crate::image::ImageFormat::Exr => {
                let part = ExrPart {
                    frame: frame_size,
                    origin: (w.x0, w.y0),
                    size: (width, height),
                    pixels: frame.colors(),
                    note: record.map(|r| r.to_text()),
                };
                crate::image::write_atomically(out, &encode_part(&part)?)?;
            }
            _ => {
                write_image(out, width, height, &frame.colors())?;
                if let Some(record) = record {
                    crate::image::write_atomically(&tile_record_path(out), record.to_text().as_bytes())?;
                }
            }
        }
    }
    if let Some((t0, t1, out)) = &a.depth {
        write_image(out, width, height, &frame.depth_image(*t0, *t1))?;
    }
    if let Some(out) = &a.normals {
        write_image(out, width, height, &frame.normal_image())?;
    }
    if let Some(out) = &a.cost_image {
        // A second pass, as the first pairs neighbouring pixels' rays and
        // so cannot say which pixel a test belongs to; its counts are the
        // same as the render's.
        let quiet = Progress::new(ProgressMode::Quiet, tiles);
        let (costs, _) = pool.install(|| render_costs(&scene, &tracer, (width, height), &sampling, &quiet));
        let values: Vec<f64> = costs.iter().map(|c| a.cost.of(c)).collect();
        let title = format!("{}, {}", a.cost.title(), built.name());
        let (w, h, pixels) = heatmap(width, height, &values, &title);
        write_image(out, w, h, &pixels)?;
    }
    phases.write = start.elapsed() - elapsed;
    let summary = RenderSummary {
        width,
        height,
        scene_bounds: scene.bounds(),
        grid_cells: built.accel().grid_cells(),
        elapsed,
        stats,
    };
    if let Some(path) = &a.stats_json {
        let record = stats_record(&a.words, &summary, sampling.sampler.count(), &phases, &figures(&built));
        crate::image::write_atomically(path, format!("{record}\n").as_bytes())?;
    }
    if stopped.is_some() {
        return Err(Error::TimeLimit { partial: true });
    }
    if !a.quiet {
        // With the image on standard output the statistics go to stderr.
        if job.outputs().iter().any(|p| crate::image::is_stdout(p)) {
            eprint!("{}", format_block(&summary));
        } else {
            print!("{}", format_block(&summary));
        }
    }
    Ok(())
}

/// The structure's figures for the statistics record.
fn figures(built: &Structure) -> StructureFigures {
    let grid = built.grid();
    StructureFigures {
        name: built.name(),
        kernel: built.kernel().map(|k| k.name().to_string()),
        grid_cells: built.accel().grid_cells(),
        grid_references: grid.map_or(0, |g| g.reference_count()),
        child_grids: grid.map_or(0, |g| g.child_count()),
        bvh_nodes: built.bvh().map_or(0, |b| b.node_count()),
        bvh_depth: built.bvh().map_or(0, |b| b.depth()),
        octree_nodes: built.octree().map_or(0, |o| o.node_count()),
        octree_depth: built.octree().map_or(0, |o| o.depth()),
        bytes: built.memory_bytes(),
    }
}
