//! `gridtrace converge`: how fast each sampler's picture approaches the
//! true one. Renders the scene once with many Sobol' samples per pixel as
//! the reference, then with the random, jittered and Sobol' samplers at
//! each requested count, and writes the RMS error of each against the
//! reference as a CSV table and a log-log plot whose legend gives each
//! sampler's fitted slope (-0.5 is plain Monte Carlo; steeper is better).

use super::args::{RenderArgs, parse_render_args};
use super::flags::FlagReader;
use super::plot::{LogLogPlot, Series};
use super::render_cmd::{RenderJob, build_accel};
use crate::accel::AccelKind;
use crate::error::{Error, Result};
use crate::image::{check_output_dir, write_atomically};
use crate::render::{Progress, ProgressMode, Sampler, Sampling, Scene, Tracer, render_sampled};
use glam::Vec3;
use std::fmt::Write;
use std::path::PathBuf;
use std::time::Instant;

/// The samplers compared, as the CSV and the legend name them.
pub const SAMPLERS: [&str; 3] = ["random", "jittered", "sobol"];

/// One measured render.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvergeRow {
    pub sampler: &'static str,
    pub spp: u32,
    pub rms_error: f64,
    pub seconds: f64,
}

struct ConvergeArgs {
    render: RenderArgs,
    spp: Vec<u32>,
    reference_spp: u32,
    csv: PathBuf,
    svg: PathBuf,
}

/// Most samples per pixel of the reference.
const MAX_REFERENCE_SPP: u32 = 1 << 20;

fn parse(words: &[String]) -> Result<ConvergeArgs> {
    let mut rest = Vec::new();
    let mut spp = vec![1, 4, 16, 64, 256];
    let mut reference_spp = 4096;
    let (mut csv, mut svg) = (PathBuf::from("converge.csv"), PathBuf::from("converge.svg"));
    let mut flags = FlagReader::new(words);
    while let Some((w, name)) = flags.next_word() {
        match name.as_deref() {
            Some("spp") => {
                let list = flags.value("a comma-separated list of sample counts, such as 1,4,16,64")?;
                spp = list
                    .split(',')
                    .map(|c| match c.trim().parse::<u32>() {
                        Ok(n) if (1..=65536).contains(&n) => Ok(n),
                        _ => Err(Error::Usage(format!(
                            "--spp: each count must be a whole number from 1 to 65536, found `{c}`"
                        ))),
                    })
                    .collect::<Result<_>>()?;
                spp.sort_unstable();
                spp.dedup();
            }
            Some("reference_spp") => reference_spp = flags.uint("a sample count", 1, MAX_REFERENCE_SPP)?,
            Some("csv") => csv = flags.path("a .csv file")?,
            Some("svg") => svg = flags.path("an .svg file")?,
            // Everything else is the render's, values included.
            _ => rest.push(w.to_string()),
        }
    }
    let largest = *spp.last().expect("the list has at least one count");
    if reference_spp < 4 * largest {
        return Err(Error::Usage(format!(
            "--reference-spp {reference_spp} must be at least 4 times the largest --spp ({largest}), or the \
             reference's own noise hides the error being measured"
        )));
    }
    let mut render = parse_render_args(&rest)?;
    if render.sampler != Sampler::Center {
        return Err(Error::Usage(
            "converge chooses the samplers itself: leave out -random_samples and its kin".into(),
        ));
    }
    render.quiet = true;
    // Brute force is the course's default for its statistics; here only
    // the pictures count, so the fastest structure is used.
    if render.accel.is_none() && render.grid.is_none() {
        render.accel = Some(AccelKind::Auto);
    }
    Ok(ConvergeArgs {
        render,
        spp,
        reference_spp,
        csv,
        svg,
    })
}

/// The sampler `name` at `n` samples per pixel, or `None` where it cannot
/// take `n` (the jittered grid needs a perfect square).
pub fn sampler_named(name: &str, n: u32) -> Option<Sampler> {
    match name {
        "random" => Some(Sampler::Random(n)),
        "jittered" => (n.isqrt() * n.isqrt() == n).then_some(Sampler::Jittered(n)),
        "sobol" => Some(Sampler::Sobol(n)),
        _ => None,
    }
}

/// The root mean square difference of two pictures, over pixels and
/// channels, each clamped to what an image shows ([0, 1]).
pub fn rms_error(a: &[Vec3], b: &[Vec3]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| {
            let d = (p.clamp(Vec3::ZERO, Vec3::ONE) - q.clamp(Vec3::ZERO, Vec3::ONE)).as_dvec3();
            d.length_squared()
        })
        .sum();
    (sum / (3 * a.len().max(1)) as f64).sqrt()
}

/// The least-squares slope of `ln y` against `ln x` over the points with
/// positive values; `None` with fewer than two.
pub fn log_log_slope(points: &[(f64, f64)]) -> Option<f64> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if logs.len() < 2 {
        return None;
    }
    let n = logs.len() as f64;
    let (mx, my) = (
        logs.iter().map(|p| p.0).sum::<f64>() / n,
        logs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

pub fn to_csv(rows: &[ConvergeRow]) -> String {
    let mut s = String::from("sampler,spp,rms_error,seconds\n");
    for r in rows {
        let _ = writeln!(s, "{},{},{:.6e},{:.4}", r.sampler, r.spp, r.rms_error, r.seconds);
    }
    s
}

/// The plot: RMS error against samples per pixel, both axes logarithmic,
/// one line per sampler with its fitted slope in the legend.
pub fn to_svg(rows: &[ConvergeRow], title: &str) -> Result<String> {
    let series = SAMPLERS
        .iter()
        .map(|&name| {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.sampler == name && r.rms_error > 0.0)
                .map(|r| (r.spp as f64, r.rms_error))
                .collect();
            let label = match log_log_slope(&points) {
                Some(slope) => format!("{name} (slope {slope:.2})"),
                None => name.to_string(),
            };
            Series { label, points }
        })
        .collect();
    LogLogPlot {
        title: title.to_string(),
        x_label: "samples per pixel".into(),
        y_label: "RMS error against the reference".into(),
        series,
    }
    .to_svg()
}

pub fn run_converge(words: &[String]) -> Result<()> {
    let a = parse(words)?;
    check_output_dir(&a.csv)?;
    check_output_dir(&a.svg)?;
    let job = RenderJob::from_args(a.render.clone())?;
    let scene: Scene = job.load_scene()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.render.threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Internal(format!("cannot start worker threads: {e}")))?;
    let built = build_accel(&job.args, &scene)?;
    let tracer = Tracer::new(&scene, built.accel(), job.shading());
    let progress = Progress::new(ProgressMode::Quiet, 1);
    let size = job.args.size;
    let render = |sampler: Sampler, seed: u64| {
        let sampling = Sampling {
            sampler,
            filter: job.args.filter,
            seed,
        };
        let t0 = Instant::now();
        let (frame, _) = pool.install(|| render_sampled(&scene, &tracer, size, &sampling, &progress));
        (frame.colors(), t0.elapsed().as_secs_f64())
    };
    // The reference's seed differs from every measured render's, so its
    // own noise is independent of theirs.
    let (reference, ref_seconds) = render(Sampler::Sobol(a.reference_spp), job.args.seed ^ 0x5eed_5eed_5eed);
    eprintln!(
        "reference: {} Sobol' samples per pixel, {ref_seconds:.1} s",
        a.reference_spp
    );
    let mut rows = Vec::new();
    for name in SAMPLERS {
        for &n in &a.spp {
            let Some(sampler) = sampler_named(name, n) else {
                eprintln!("{name:>9} {n:>6} spp: skipped (the jittered grid needs a perfect square)");
                continue;
            };
            let (image, seconds) = render(sampler, job.args.seed);
            let rms = rms_error(&image, &reference);
            eprintln!("{name:>9} {n:>6} spp: RMS error {rms:.5}, {seconds:.2} s");
            rows.push(ConvergeRow {
                sampler: name,
                spp: n,
                rms_error: rms,
                seconds,
            });
        }
    }
    write_atomically(&a.csv, to_csv(&rows).as_bytes())?;
    let title = job.scene_name();
    let (w, h) = size;
    let title = format!(
        "{title}, {w}x{h}: error against {} Sobol' samples per pixel",
        a.reference_spp
    );
    write_atomically(&a.svg, to_svg(&rows, &title)?.as_bytes())?;
    for name in SAMPLERS {
        let points: Vec<_> = rows
            .iter()
            .filter(|r| r.sampler == name)
            .map(|r| (r.spp as f64, r.rms_error))
            .collect();
        if let Some(slope) = log_log_slope(&points) {
            println!("{name}: slope {slope:.3}");
        }
    }
    println!("wrote {} and {}", a.csv.display(), a.svg.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slopes_of_power_laws() {
        let pts: Vec<_> = [1.0, 4.0, 16.0, 64.0]
            .iter()
            .map(|&x: &f64| (x, 0.3 * x.powf(-0.5)))
            .collect();
        assert!((log_log_slope(&pts).unwrap() + 0.5).abs() < 1e-12);
        let pts: Vec<_> = [2.0, 8.0].iter().map(|&x: &f64| (x, x.powf(-0.75))).collect();
        assert!((log_log_slope(&pts).unwrap() + 0.75).abs() < 1e-12);
        assert_eq!(log_log_slope(&[(1.0, 0.5)]), None);
        assert_eq!(log_log_slope(&[(1.0, 0.5), (1.0, 0.25)]), None);
    }

    #[test]
    fn rms_error_clamps_and_averages_channels() {
        let a = [Vec3::new(2.0, 0.0, 0.0), Vec3::ZERO];
        let b = [Vec3::new(0.0, 0.0, 0.0), Vec3::ZERO];
        // One channel of six differs by 1 after clamping.
        assert!((rms_error(&a, &b) - (1.0f64 / 6.0).sqrt()).abs() < 1e-12);
        assert_eq!(rms_error(&a, &a), 0.0);
    }

    #[test]
    fn jittered_takes_only_squares() {
        assert_eq!(sampler_named("jittered", 16), Some(Sampler::Jittered(16)));
        assert_eq!(sampler_named("jittered", 8), None);
        assert_eq!(sampler_named("sobol", 8), Some(Sampler::Sobol(8)));
    }
}
