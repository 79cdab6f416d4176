//! Rendering: cameras, lights, materials and the recursive tracer, run in
//! parallel over image tiles.
//!
//! Each tile is traced by one task with its own statistics counters; tiles
//! are collected in order and counters summed afterwards, so the image and
//! the statistics are the same bytes for any number of threads.

pub mod camera;
pub mod light;
pub mod material;
pub mod noise;
pub mod points;
pub mod progress;
pub mod sampling;
pub mod shade;
pub mod visualize;

pub use camera::Camera;
pub use material::Materials;
pub use points::Pattern;
pub use progress::{Progress, ProgressMode};
pub use sampling::{Filter, SampleRng, Sampler};
pub use shade::{ShadingOptions, Tracer};

use crate::accel::PACKET;
use crate::error::{Error, Result};
use crate::geometry::Aabb;
use crate::geometry::Ray;
use crate::scene::{LightDesc, SceneDesc, flatten};
use crate::stats::RayStats;
use crate::world::World;
use glam::Vec3;
use rayon::prelude::*;

/// A scene ready to render: flattened primitives plus everything shading
/// needs.
pub struct Scene {
    pub camera: Camera,
    pub world: World,
    pub materials: Materials,
    pub lights: Vec<LightDesc>,
    pub ambient: Vec3,
    pub background: Vec3,
    pub warnings: Vec<String>,
}

impl Scene {
    pub fn from_desc(desc: SceneDesc) -> Result<Self> {
        let camera = desc.camera.as_ref().map(Camera::new).ok_or_else(|| {
            Error::Invalid("the scene has no camera (OrthographicCamera or PerspectiveCamera)".into())
        })?;
        let world = flatten(&desc)?;
        Ok(Scene {
            camera,
            world,
            materials: Materials::new(desc.materials),
            lights: desc.lights,
            ambient: desc.ambient,
            background: desc.background,
            warnings: desc.warnings,
        })
    }

    /// The course's "scene bounds": the box of the bounded primitives.
    pub fn bounds(&self) -> Option<Aabb> {
        let b = self.world.bounds();
        (!b.is_empty()).then_some(b)
    }
}

impl<'a> Tracer<'a> {
    /// A tracer for `scene` casting its rays through `accel`.
    pub fn new(scene: &'a Scene, accel: &'a dyn crate::accel::Accelerator, options: ShadingOptions) -> Self {
        Tracer {
            world: &scene.world,
            accel,
            materials: &scene.materials,
            lights: &scene.lights,
            ambient: scene.ambient,
            background: scene.background,
            options,
        }
    }
}

/// What one pixel's eye ray found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub color: Vec3,
    /// Hit parameter of the eye ray, `None` for a miss.
    pub t: Option<f32>,
    /// Unit geometric normal at the eye hit (zero for a miss).
    pub normal: Vec3,
}

impl Sample {
    /// What a ray that hits nothing shows before shading: black.
    pub const MISS: Sample = Sample {
        color: Vec3::ZERO,
        t: None,
        normal: Vec3::ZERO,
    };

    /// An eye ray's sample from what the tracer returns: its colour and,
    /// for a hit, its distance and normal.
    pub fn traced((color, hit): (Vec3, Option<(f32, Vec3)>)) -> Sample {
        Sample {
            color,
            t: hit.map(|h| h.0),
            normal: hit.map(|h| h.1).unwrap_or(Vec3::ZERO),
        }
    }
}

/// How each pixel is sampled and its samples turned back into a pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampling {
    pub sampler: Sampler,
    /// `None`: the mean of the pixel's own samples.
    pub filter: Option<Filter>,
    /// Seeds the random and jittered samplers.
    pub seed: u64,
}

impl Sampling {
    /// One ray through each pixel's centre, the picture as it is without
    /// any sampling flag.
    pub const ONE: Sampling = Sampling {
        sampler: Sampler::Center,
        filter: None,
        seed: 0,
    };
}

/// One traced sample of a pixel: its offset inside the pixel (x to the
/// right, y upwards, each in `[0, 1)`) and what its eye ray found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubSample {
    pub offset: (f32, f32),
    pub sample: Sample,
}

/// A rendered picture, rows from the top.
#[derive(Clone, Debug)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub samples: Vec<Sample>,
}

/// Side of the square tiles the image is cut into for threads.
pub const TILE: u32 = 16;

/// A rectangle of a frame's pixels: columns `x0..x1` and rows `y0..y1`
/// counted from the top (a crop window, or a farm's tile of the frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub x0: u32,
    pub x1: u32,
    pub y0: u32,
    pub y1: u32,
}

impl Window {
    pub fn full(width: u32, height: u32) -> Window {
        Window {
            x0: 0,
            x1: width,
            y0: 0,
            y1: height,
        }
    }

    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    pub fn contains(&self, x: u32, row: u32) -> bool {
        (self.x0..self.x1).contains(&x) && (self.y0..self.y1).contains(&row)
    }

    /// Grown by `margin` pixels on every side, within a frame of `size`.
    pub fn grown(&self, margin: u32, (width, height): (u32, u32)) -> Window {
        Window {
            x0: self.x0.saturating_sub(margin),
            x1: (self.x1 + margin).min(width),
            y0: self.y0.saturating_sub(margin),
            y1: (self.y1 + margin).min(height),
        }
    }

    /// Tile `index` of `count` of a frame: bands of whole rows, as even as
    /// the rows allow, from the top.
    pub fn tile(index: u32, count: u32, (width, height): (u32, u32)) -> Window {
        let row = |k: u32| (height as u64 * k as u64 / count as u64) as u32;
        Window {
            x0: 0,
            x1: width,
            y0: row(index),
            y1: row(index + 1),
        }
    }

    /// The items of `from` (laid out over `outer`, `per_pixel` to a pixel)
    /// that fall in this window, in its order.
    pub fn cut<T: Clone>(&self, outer: &Window, per_pixel: usize, from: &[T]) -> Vec<T> {
        let mut out = Vec::with_capacity(self.width() as usize * self.height() as usize * per_pixel);
        for row in self.y0..self.y1 {
            let start = ((row - outer.y0) * outer.width() + self.x0 - outer.x0) as usize * per_pixel;
            out.extend_from_slice(&from[start..start + self.width() as usize * per_pixel]);
        }
        out
    }
}

/// Image-plane coordinates of the centre of pixel `(i, j)`, `j` counted from
/// the bottom row, where the larger image side spans [-0.5, 0.5].
pub fn pixel_to_plane(i: u32, j: u32, width: u32, height: u32) -> (f32, f32) {
    let side = width.max(height) as f32;
    (
        (i as f32 + 0.5 - width as f32 / 2.0) / side,
        (j as f32 + 0.5 - height as f32 / 2.0) / side,
    )
}

/// Runs `pixel(i, j_from_bottom, stats)` for every pixel, in parallel over
/// tiles on the current rayon pool, and returns the samples (rows from the
/// top) with the merged statistics.
pub fn render_pixels<F>(width: u32, height: u32, progress: &Progress, pixel: F) -> (Frame, RayStats)
where
    F: Fn(u32, u32, &mut RayStats) -> Sample + Sync,
{
    render_runs(width, height, progress, |i0, i1, j, stats, out| {
        out.extend((i0..i1).map(|i| pixel(i, j, stats)));
    })
}

/// [`render_pixels`] by runs of a row: `run(i0, i1, j_from_bottom, stats,
/// out)` pushes the samples of pixels `i0..i1` of row `j`, left to right,
/// so a caller can trace neighbouring pixels together.
pub fn render_runs<F>(width: u32, height: u32, progress: &Progress, run: F) -> (Frame, RayStats)
where
    F: Fn(u32, u32, u32, &mut RayStats, &mut Vec<Sample>) + Sync,
{
    let (samples, stats) = render_tiles(width, height, 1, Sample::MISS, progress, run);
    (Frame { width, height, samples }, stats)
}

/// The tiles of an image traced in parallel: `run(i0, i1, j_from_bottom,
/// stats, out)` pushes `per_pixel` items for each pixel of `i0..i1` of row
/// `j`, left to right. Returns the items in image order (rows from the
/// top, `per_pixel` to a pixel) and the merged statistics.
fn render_tiles<T, F>(
    width: u32,
    height: u32,
    per_pixel: usize,
    blank: T,
    progress: &Progress,
    run: F,
) -> (Vec<T>, RayStats)
where
    T: Clone + Send + Sync,
    F: Fn(u32, u32, u32, &mut RayStats, &mut Vec<T>) + Sync,
{
    render_window_tiles(
        (width, height),
        Window::full(width, height),
        per_pixel,
        blank,
        progress,
        run,
    )
}

/// [`render_tiles`] over the pixels of `window` of a frame of `size` only;
/// `run` is given the frame's coordinates, and the items come back in the
/// window's order.
fn render_window_tiles<T, F>(
    (_, height): (u32, u32),
    window: Window,
    per_pixel: usize,
    blank: T,
    progress: &Progress,
    run: F,
) -> (Vec<T>, RayStats)
where
    T: Clone + Send + Sync,
    F: Fn(u32, u32, u32, &mut RayStats, &mut Vec<T>) + Sync,
{
    let (width, window_height) = (window.width(), window.height());
    // Tiles on the frame's grid of TILE-sized squares, cut by the window:
    // a tile's runs then start on a multiple of STRIP (or the window's
    // edge), so eye-ray strips are whole inside any window.
    let (cx0, cy0) = (window.x0 / TILE, window.y0 / TILE);
    let tiles_x = window.x1.div_ceil(TILE) - cx0;
    let tiles_y = window.y1.div_ceil(TILE) - cy0;
    let bounds = |tile: u32| {
        let (tx, ty) = (cx0 + tile % tiles_x, cy0 + tile / tiles_x);
        let (x0, y0) = ((tx * TILE).max(window.x0), (ty * TILE).max(window.y0));
        let (x1, y1) = (((tx + 1) * TILE).min(window.x1), ((ty + 1) * TILE).min(window.y1));
        (x0, x1, y0, y1)
    };
    let results: Vec<(Vec<T>, RayStats)> = (0..tiles_x * tiles_y)
        .into_par_iter()
        .map(|tile| {
            let (x0, x1, y0, y1) = bounds(tile);
            let mut stats = RayStats::default();
            let items = ((x1 - x0) * (y1 - y0)) as usize * per_pixel;
            let mut out = Vec::with_capacity(items);
            if crate::stop::requested().is_some() {
                // Stopping: the tiles left stay blank.
                out.resize(items, blank.clone());
            } else {
                for row in y0..y1 {
                    run(x0, x1, height - 1 - row, &mut stats, &mut out);
                }
            }
            progress.advance();
            (out, stats)
        })
        .collect();
    progress.finish();

    let mut items = vec![blank; width as usize * window_height as usize * per_pixel];
    let mut total = RayStats::default();
    for (tile, (out, stats)) in results.into_iter().enumerate() {
        let (x0, x1, y0, _) = bounds(tile as u32);
        let (x0, y0) = (x0 - window.x0, y0 - window.y0);
        let w = (x1 - window.x0 - x0) as usize;
        for (k, s) in out.into_iter().enumerate() {
            let (pixel, sub) = (k / per_pixel, k % per_pixel);
            let (dx, dy) = ((pixel % w) as u32, (pixel / w) as u32);
            items[((y0 + dy) * width + x0 + dx) as usize * per_pixel + sub] = s;
        }
        total.merge(&stats);
    }
    (items, total)
}

/// Ray traces the scene through `tracer` (the normal render).
pub fn render(scene: &Scene, tracer: &Tracer, width: u32, height: u32, progress: &Progress) -> (Frame, RayStats) {
    let eyes = EyeSamples::new(scene, tracer, (width, height), &Sampling::ONE);
    render_runs(width, height, progress, |i0, i1, j, stats, out| {
        let mut own = Vec::with_capacity(1);
        eyes.trace_row(tracer, (i0, i1, j), &mut own, false, |_, own, s, _| {
            stats.merge(s);
            out.push(own[0].sample);
        });
    })
}

/// Ray traces the scene with `sampling.sampler`'s samples in every pixel and
/// reconstructs each pixel through `sampling.filter`. Returns the frame
/// (each pixel's colour filtered, its depth and normal those of its first
/// sample) and the statistics. [`Sampling::ONE`] gives exactly [`render`]'s
/// frame. Without a filter only one pixel's samples are held at a time, so
/// memory does not grow with the sample count.
pub fn render_sampled(
    scene: &Scene,
    tracer: &Tracer,
    size: (u32, u32),
    sampling: &Sampling,
    progress: &Progress,
) -> (Frame, RayStats) {
    let (frame, _, stats) = sample_frame(scene, tracer, size, None, sampling, progress, false);
    (frame, stats)
}

/// The pixels of `window` of [`render_sampled`]'s frame, bit for bit, and
/// the statistics of their rays alone. The pixels a filter reaches around
/// the window are traced too, for their samples, but not counted; so
/// windows that cover a frame once give its picture and its statistics.
pub fn render_sampled_window(
    scene: &Scene,
    tracer: &Tracer,
    size: (u32, u32),
    window: Window,
    sampling: &Sampling,
    progress: &Progress,
) -> (Frame, RayStats) {
    let (frame, _, stats) = sample_frame(scene, tracer, size, Some(window), sampling, progress, false);
    (frame, stats)
}

/// [`render_sampled`], also returning every sample (rows from the top,
/// `sampler.count()` to a pixel), for the picture of where they fell.
pub fn render_sampled_keeping(
    scene: &Scene,
    tracer: &Tracer,
    size: (u32, u32),
    sampling: &Sampling,
    progress: &Progress,
) -> (Frame, Vec<SubSample>, RayStats) {
    sample_frame(scene, tracer, size, None, sampling, progress, true)
}

fn sample_frame(
    scene: &Scene,
    tracer: &Tracer,
    (width, height): (u32, u32),
    window: Option<Window>,
    sampling: &Sampling,
    progress: &Progress,
    keep: bool,
) -> (Frame, Vec<SubSample>, RayStats) {
    if window.is_none() && sampling.sampler == Sampler::Center && sampling.filter.is_none() && sampling.seed == 0 {
        let (frame, stats) = render(scene, tracer, width, height, progress);
        let subs = if keep { frame.centre_samples() } else { Vec::new() };
        return (frame, subs, stats);
    }
    let n = sampling.sampler.count() as usize;
    // A pixel's samples are held until the end only where a filter or the
    // caller needs them; otherwise each pixel is reduced to its mean at once.
    let hold = keep || sampling.filter.is_some();
    let per_pixel = if hold { n } else { 1 };
    let blank = SubSample {
        offset: (0.5, 0.5),
        sample: Sample::MISS,
    };
    let eyes = EyeSamples::new(scene, tracer, (width, height), sampling);
    let window = window.unwrap_or(Window::full(width, height));
    // The pixels whose samples the filter reaches from inside the window.
    let margin = sampling.filter.map_or(0, |f| f.support());
    let traced = window.grown(margin, (width, height));
    let (subs, stats) = render_window_tiles(
        (width, height),
        traced,
        per_pixel,
        blank,
        progress,
        |i0, i1, j, stats, out| {
            let mut own = Vec::with_capacity(n);
            eyes.trace_row(tracer, (i0, i1, j), &mut own, false, |i, own, s, _| {
                // The margin's pixels are traced for the filter, not counted.
                if window.contains(i, height - 1 - j) {
                    stats.merge(s);
                }
                if hold {
                    out.extend_from_slice(own);
                } else {
                    let mut first = own[0];
                    first.sample.color = sampling::own_mean(own);
                    out.push(first);
                }
            });
        },
    );
    // The filter's sums run over the traced pixels as over a frame: within
    // the window they reach the same neighbours in the same order.
    let samples: Vec<Sample> = if hold {
        let colors = sampling::reconstruct(traced.width(), traced.height(), n, &subs, sampling.filter);
        colors
            .into_iter()
            .zip(subs.chunks(n))
            .map(|(color, own)| Sample { color, ..own[0].sample })
            .collect()
    } else {
        subs.iter().map(|s| s.sample).collect()
    };
    let (samples, subs) = match (traced == window, keep) {
        (true, _) => (samples, if keep { subs } else { Vec::new() }),
        (false, true) => (window.cut(&traced, 1, &samples), window.cut(&traced, per_pixel, &subs)),
        (false, false) => (window.cut(&traced, 1, &samples), Vec::new()),
    };
    let (width, height) = (window.width(), window.height());
    (Frame { width, height, samples }, subs, stats)
}

/// Eye rays of a row go in packets of this many neighbouring pixels where
/// a pixel has one sample, in strips starting at multiples of it in the
/// frame: every tiling and window forms the same packets, so a ray's
/// count of tests (which depends on the rays beside it) is the same in
/// each. It divides [`TILE`], so only a window's edge cuts a strip.
const STRIP: u32 = PACKET as u32;
const _: () = assert!(TILE.is_multiple_of(STRIP));

/// One packet of eye rays' samples: their offsets in their pixels, rays,
/// random numbers, and what tracing them returned and counted.
struct EyePacket {
    offsets: [(f32, f32); PACKET],
    rays: [Ray; PACKET],
    rngs: [SampleRng; PACKET],
    stats: [RayStats; PACKET],
    traced: [(Vec3, Option<(f32, Vec3)>); PACKET],
}

impl Default for EyePacket {
    fn default() -> Self {
        EyePacket {
            offsets: [(0.5, 0.5); PACKET],
            rays: [Ray::new(Vec3::ZERO, Vec3::Z); PACKET],
            rngs: [SampleRng::new(0, 0, 0, 1, Pattern::Stratified); PACKET],
            stats: [RayStats::default(); PACKET],
            traced: [(Vec3::ZERO, None); PACKET],
        }
    }
}

impl EyePacket {
    /// Makes samples `0..len` with `sample(k)` and traces them as one
    /// packet ([`Tracer::trace_eye_packet`]), each counted on its own.
    fn trace(
        &mut self,
        tracer: &Tracer,
        tmin: f32,
        len: usize,
        sample: impl Fn(usize) -> ((f32, f32), Ray, SampleRng),
    ) {
        for k in 0..len {
            (self.offsets[k], self.rays[k], self.rngs[k]) = sample(k);
            self.stats[k] = RayStats::default();
        }
        tracer.trace_eye_packet(
            &self.rays[..len],
            tmin,
            &mut self.rngs[..len],
            &mut self.stats[..len],
            &mut self.traced[..len],
        );
    }
}

/// Where the samples of a frame's pixels come from and how they are
/// traced: the one walk of a pixel's samples that the plain render, every
/// sampled render and the cost pass share.
struct EyeSamples<'a> {
    scene: &'a Scene,
    sampling: &'a Sampling,
    width: u32,
    height: u32,
    /// Samples per pixel.
    n: usize,
    /// Whether eye rays go in packets ([`Tracer::trace_eye_packet`]).
    packets: bool,
}

impl<'a> EyeSamples<'a> {
    fn new(scene: &'a Scene, tracer: &Tracer, (width, height): (u32, u32), sampling: &'a Sampling) -> Self {
        EyeSamples {
            scene,
            sampling,
            width,
            height,
            n: sampling.sampler.count() as usize,
            packets: tracer.options.eye_packets,
        }
    }

    /// Sample `k` of pixel `(i, j)` (`j` from the bottom): its offset in
    /// the pixel, its eye ray (through the lens where the camera has one,
    /// which takes the sample's next two numbers) and its random numbers.
    #[inline]
    fn sample(&self, i: u32, j: u32, k: usize) -> ((f32, f32), Ray, SampleRng) {
        let (width, height) = (self.width, self.height);
        let s = self.sampling;
        let pixel = (height - 1 - j) as u64 * width as u64 + i as u64;
        let (ox, oy) = s.sampler.offset(pixel, k as u32, s.seed);
        let mut rng = SampleRng::new(s.seed, pixel, k as u32, self.n as u32, s.sampler.pattern());
        let side = width.max(height) as f32;
        let x = (i as f32 + ox - width as f32 / 2.0) / side;
        let y = (j as f32 + oy - height as f32 / 2.0) / side;
        let camera = &self.scene.camera;
        let ray = if camera.has_lens() {
            camera.lens_ray(x, y, rng.next2())
        } else {
            camera.ray(x, y)
        };
        ((ox, oy), ray, rng)
    }

    /// Traces pixels `i0..i1` of row `j` (from the bottom) and calls
    /// `emit(i, samples, stats, seconds)` for each, left to right, with its
    /// samples, the statistics of their rays, and (`timed`) the seconds
    /// they took. Packets where the camera allows: a strip of pixels where
    /// a pixel has one sample (the whole strip is traced even where the
    /// run cuts it, so it is the same packet in any run), a pixel's
    /// samples [`PACKET`] at a time otherwise. A strip's time is shared
    /// evenly among its pixels.
    fn trace_row(
        &self,
        tracer: &Tracer,
        (i0, i1, j): (u32, u32, u32),
        own: &mut Vec<SubSample>,
        timed: bool,
        mut emit: impl FnMut(u32, &[SubSample], &RayStats, f32),
    ) {
        let tmin = self.scene.camera.tmin();
        let clock = || timed.then(std::time::Instant::now);
        let seconds = |start: Option<std::time::Instant>| start.map_or(0.0, |t| t.elapsed().as_secs_f32());
        let mut packet = EyePacket::default();
        let sub = |offset, traced| SubSample {
            offset,
            sample: Sample::traced(traced),
        };
        if self.packets && self.n == 1 {
            let mut i = i0;
            while i < i1 {
                let s0 = i - i % STRIP;
                let len = ((s0 + STRIP).min(self.width) - s0) as usize;
                let start = clock();
                packet.trace(tracer, tmin, len, |k| self.sample(s0 + k as u32, j, 0));
                let share = seconds(start) / len as f32;
                let end = (s0 + len as u32).min(i1);
                for p in i..end {
                    let k = (p - s0) as usize;
                    own.clear();
                    own.push(sub(packet.offsets[k], packet.traced[k]));
                    emit(p, own, &packet.stats[k], share);
                }
                i = end;
            }
            return;
        }
        for i in i0..i1 {
            own.clear();
            let mut pixel = RayStats::default();
            let start = clock();
            if self.packets {
                for first in (0..self.n).step_by(PACKET) {
                    let len = (self.n - first).min(PACKET);
                    packet.trace(tracer, tmin, len, |k| self.sample(i, j, first + k));
                    for k in 0..len {
                        pixel.merge(&packet.stats[k]);
                        own.push(sub(packet.offsets[k], packet.traced[k]));
                    }
                }
            } else {
                for k in 0..self.n {
                    let (offset, ray, mut rng) = self.sample(i, j, k);
                    own.push(sub(offset, tracer.trace_eye(&ray, tmin, &mut rng, &mut pixel)));
                }
            }
            emit(i, own, &pixel, seconds(start));
        }
    }
}

/// What one pixel's rays cost: primitive tests, grid cells entered, and
/// seconds, summed over its samples and their whole ray trees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelCost {
    pub tests: u64,
    pub cells: u64,
    pub seconds: f32,
}

/// Which cost a cost image shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CostMeasure {
    /// Ray/primitive tests, as the statistics count them.
    #[default]
    Tests,
    /// Grid cells entered.
    Cells,
    /// Time, in microseconds.
    Time,
}

impl CostMeasure {
    pub fn named(name: &str) -> Option<CostMeasure> {
        Some(match name {
            "tests" => CostMeasure::Tests,
            "cells" => CostMeasure::Cells,
            "time" => CostMeasure::Time,
            _ => return None,
        })
    }

    pub fn of(self, cost: &PixelCost) -> f64 {
        match self {
            CostMeasure::Tests => cost.tests as f64,
            CostMeasure::Cells => cost.cells as f64,
            CostMeasure::Time => cost.seconds as f64 * 1e6,
        }
    }

    /// What the legend says is measured.
    pub fn title(self) -> &'static str {
        match self {
            CostMeasure::Tests => "primitive tests per pixel",
            CostMeasure::Cells => "grid cells entered per pixel",
            CostMeasure::Time => "microseconds per pixel",
        }
    }
}

/// Traces every pixel's samples as the sampled render does and records
/// each pixel's cost (rows from the top). The counts are the render's own:
/// they sum to its statistics, which are returned too; the times are
/// measured per pixel, so they vary from run to run.
pub fn render_costs(
    scene: &Scene,
    tracer: &Tracer,
    size: (u32, u32),
    sampling: &Sampling,
    progress: &Progress,
) -> (Vec<PixelCost>, RayStats) {
    let eyes = EyeSamples::new(scene, tracer, size, sampling);
    render_tiles(
        size.0,
        size.1,
        1,
        PixelCost::default(),
        progress,
        |i0, i1, j, stats, out| {
            let mut own = Vec::with_capacity(eyes.n);
            eyes.trace_row(tracer, (i0, i1, j), &mut own, true, |_, _, s, seconds| {
                stats.merge(s);
                out.push(PixelCost {
                    tests: s.intersections,
                    cells: s.cells_traversed,
                    seconds,
                });
            });
        },
    )
}

impl Frame {
    /// Each pixel's one sample as a [`SubSample`] at the pixel's centre.
    pub fn centre_samples(&self) -> Vec<SubSample> {
        self.samples
            .iter()
            .map(|&sample| SubSample {
                offset: (0.5, 0.5),
                sample,
            })
            .collect()
    }

    pub fn colors(&self) -> Vec<Vec3> {
        self.samples.iter().map(|s| s.color).collect()
    }

    /// Depth visualisation: white at `t <= t0`, black at `t >= t1` and for
    /// misses (the handout's rule: clamp, do not cut).
    pub fn depth_image(&self, t0: f32, t1: f32) -> Vec<Vec3> {
        self.samples
            .iter()
            .map(|s| match s.t {
                Some(t) => Vec3::splat(((t1 - t) / (t1 - t0)).clamp(0.0, 1.0)),
                None => Vec3::ZERO,
            })
            .collect()
    }

    /// Normal visualisation: |n| per axis as RGB, misses black.
    pub fn normal_image(&self) -> Vec<Vec3> {
        self.samples.iter().map(|s| s.normal.abs()).collect()
    }
}
