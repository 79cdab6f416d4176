//! `gridtrace bench`: trace the rays of a ray file written by
//! `embree_bench --write-rays` through one of our structures, and report
//! in embree_bench's `key=value` style, so both tracers are measured on the
//! same mesh and the very same rays and checked ray for ray.
//!
//! Ray file (little-endian): `GTRAYS01`, a u64 slot count, then per slot
//! 8 f32 (origin, tnear, direction, tfar) and Embree's hit (f32 t, +inf for a
//! miss; f32 unused; u32 triangle index). A slot with tfar < 0 is padding.

use super::flags::{FlagReader, did_you_mean};
use crate::accel::grid::GridSpec;
use crate::accel::octree::OctreeShape;
use crate::accel::{self, AccelKind, Accelerator, BuildOptions, Kernel, PACKET, Segment, Structure, parse_kernel};
use crate::error::{Error, Result};
use crate::geometry::{Ray, Triangle};
use crate::scene::obj::read_obj_file;
use crate::stats::RayStats;
use crate::world::World;
use glam::Vec3;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One ray of a ray file with Embree's answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchRay {
    pub origin: Vec3,
    pub tnear: f32,
    pub direction: Vec3,
    pub tfar: f32,
    pub embree_t: f32,
    pub embree_prim: u32,
}

const MAGIC: &[u8; 8] = b"GTRAYS01";
const RECORD: usize = 44;

pub fn read_rays(path: &Path) -> Result<Vec<BenchRay>> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, e))?;
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(Error::file(path, "not a ray file (no GTRAYS01 header)"));
    }
    let n = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes")) as usize;
    let body = &bytes[16..];
    if n.checked_mul(RECORD) != Some(body.len()) {
        return Err(Error::file(
            path,
            format!(
                "header says {n} slots but the file holds {} bytes of records",
                body.len()
            ),
        ));
    }
    let f = |r: &[u8], i: usize| f32::from_le_bytes(r[4 * i..4 * i + 4].try_into().expect("4 bytes"));
    Ok(body
        .chunks_exact(RECORD)
        .map(|r| BenchRay {
            origin: Vec3::new(f(r, 0), f(r, 1), f(r, 2)),
            tnear: f(r, 3),
            direction: Vec3::new(f(r, 4), f(r, 5), f(r, 6)),
            tfar: f(r, 7),
            embree_t: f(r, 8),
            embree_prim: u32::from_le_bytes(r[40..44].try_into().expect("4 bytes")),
        })
        .collect())
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Query {
    Closest,
    Any,
}

struct BenchArgs {
    obj: PathBuf,
    rays: PathBuf,
    accel: AccelKind,
    grid: Option<[u32; 3]>,
    query: Query,
    threads: Option<usize>,
    repeat: usize,
    pairs: bool,
    /// Closest hits in packets of this many consecutive slots
    /// (`--packet N`, 2 to 16), as the renderer traces its eye rays.
    packet: Option<usize>,
    /// The copy of the BVH's or the grid's walks to time (`--kernel`),
    /// where not the one the CPU would pick.
    kernel: Option<Kernel>,
    /// An octree's leaf size and depth limit (`--octree-leaf`,
    /// `--octree-depth`), where not the measured rule's.
    octree: (Option<usize>, Option<u32>),
}

/// `bench`'s flags, for suggestions.
const KNOWN: &[&str] = &[
    "obj",
    "rays",
    "accel",
    "grid",
    "query",
    "threads",
    "repeat",
    "pairs",
    "packet",
    "kernel",
    "octree_leaf",
    "octree_depth",
];

fn parse(words: &[String]) -> Result<BenchArgs> {
    let mut obj = None;
    let mut rays = None;
    let mut accel = None;
    let mut grid = None;
    let mut grid_given = false;
    let mut query = Query::Closest;
    let mut threads = None;
    let mut repeat = 5;
    let mut pairs = false;
    let mut packet = None;
    let mut kernel = None;
    let mut octree = (None, None);
    let mut flags = FlagReader::new(words);
    while let Some((w, name)) = flags.next_word() {
        let mut value = |what: &str| flags.value(what).map(str::to_string);
        match name.as_deref() {
            Some("obj") => obj = Some(PathBuf::from(value("an .obj file")?)),
            Some("rays") => rays = Some(PathBuf::from(value("a .rays file")?)),
            Some("accel") => {
                accel = Some(
                    value("linear, grid, nested, octree or bvh")?
                        .parse()
                        .map_err(|e: String| Error::Usage(format!("--accel: {e}")))?,
                )
            }
            Some("grid") => {
                let v = value("auto or NX,NY,NZ")?;
                grid = if v == "auto" {
                    None
                } else {
                    let parts: Vec<u32> = v.split(',').filter_map(|p| p.parse().ok()).collect();
                    match parts[..] {
                        [x, y, z] if x > 0 && y > 0 && z > 0 => Some([x, y, z]),
                        _ => {
                            return Err(Error::Usage(format!("--grid takes auto or NX,NY,NZ, found `{v}`")));
                        }
                    }
                };
                grid_given = true;
            }
            Some("query") => {
                query = match value("closest or any")?.as_str() {
                    "closest" => Query::Closest,
                    "any" => Query::Any,
                    other => {
                        return Err(Error::Usage(format!("--query takes closest or any, found `{other}`")));
                    }
                }
            }
            Some("threads") => threads = Some(flags.uint("a count", 1, 1024)? as usize),
            Some("repeat") => repeat = flags.uint("a count", 1, 1000)? as usize,
            Some("pairs") => pairs = true,
            Some("packet") => packet = Some(flags.uint("a packet size", 2, PACKET as u32)? as usize),
            Some("kernel") => kernel = Some(value("a kernel name")?),
            Some("octree_leaf") => octree.0 = Some(flags.uint("a primitive count", 1, 1 << 20)? as usize),
            Some("octree_depth") => octree.1 = Some(flags.uint("a depth", 0, 20)?),
            _ => {
                let hint = did_you_mean(name.as_deref().unwrap_or(w), KNOWN);
                return Err(Error::Usage(format!("bench: unknown argument `{w}`{hint}")));
            }
        }
    }
    let accel = accel.unwrap_or(if grid_given { AccelKind::Grid } else { AccelKind::Bvh });
    // Before any file is read: a kernel this CPU cannot run is the user's
    // error, not a failure halfway through.
    let kernel = kernel.map(|name| parse_kernel(accel, &name)).transpose()?;
    Ok(BenchArgs {
        obj: obj.ok_or_else(|| Error::Usage("bench needs --obj MESH.obj".into()))?,
        rays: rays.ok_or_else(|| Error::Usage("bench needs --rays FILE.rays".into()))?,
        accel,
        grid,
        query,
        threads,
        repeat,
        pairs,
        packet,
        kernel,
        octree,
    })
}

/// CPU time of the whole process (all threads), in seconds.
fn process_cpu_seconds() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut u);
        let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        tv(u.ru_utime) + tv(u.ru_stime)
    }
}

/// Peak resident set size in MiB, from /proc (Linux).
pub fn peak_rss_mib() -> Option<f64> {
    proc_mib("/proc/self/status", "VmHWM:")
}

/// MiB of the process's memory in transparent huge pages now, from /proc
/// (Linux): whether the structures got the 2 MiB pages the binary's
/// allocator asks for ([`crate::huge_pages`]), which depends on the
/// system's setting and on free contiguous memory.
pub fn huge_pages_mib() -> Option<f64> {
    proc_mib("/proc/self/smaps_rollup", "AnonHugePages:")
}

/// The `key  N kB` line of a /proc file, in MiB.
fn proc_mib(file: &str, key: &str) -> Option<f64> {
    let text = std::fs::read_to_string(file).ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Slots traced per task: 4 tiles of 8x8, as embree_bench groups them.
const CHUNK: usize = 256;

/// Traces every valid slot once; `out[i]` gets the hit t (or +inf).
fn trace_pass(world: &World, accel: &dyn Accelerator, rays: &[BenchRay], query: Query, out: &mut [f32]) -> RayStats {
    out.par_chunks_mut(CHUNK)
        .zip(rays.par_chunks(CHUNK))
        .map(|(out, rays)| {
            let mut stats = RayStats::default();
            for (o, r) in out.iter_mut().zip(rays) {
                if r.tfar < 0.0 {
                    continue;
                }
                // `slot_ray`'s ray and interval, written out: through the
                // call the loop was placed worse and traced slower, for the
                // same work.
                let ray = Ray::new(r.origin, r.direction);
                let (t0, t1) = (r.tnear.next_down(), r.tfar.next_up());
                *o = match query {
                    Query::Closest => accel
                        .intersect(world, &ray, t0, t1, &mut stats)
                        .map_or(f32::INFINITY, |h| h.t),
                    Query::Any => {
                        if accel.occluded(world, &ray, t0, t1, &mut stats) {
                            0.0
                        } else {
                            f32::INFINITY
                        }
                    }
                };
            }
            stats
        })
        .reduce(RayStats::default, |mut a, b| {
            a.merge(&b);
            a
        })
}

/// The ray and the open interval the bench traces for a slot: Embree's
/// interval is closed, ours open, so it is widened by one step each way.
fn slot_ray(r: &BenchRay) -> (Ray, f32, f32) {
    (Ray::new(r.origin, r.direction), r.tnear.next_down(), r.tfar.next_up())
}

/// [`trace_pass`] for closest hits, consecutive valid slots two at a time
/// through [`Accelerator::intersect_pair`], as the renderer traces its eye
/// rays (the same hits; a structure may walk the two side by side). Its own
/// function: folded into `trace_pass` behind a flag, it slowed the one-ray
/// loop down, though the tracer ran the same instructions.
fn trace_pass_pairs(world: &World, accel: &dyn Accelerator, rays: &[BenchRay], out: &mut [f32]) -> RayStats {
    let t_of = |h: Option<crate::world::Hit>| h.map_or(f32::INFINITY, |h| h.t);
    out.par_chunks_mut(CHUNK)
        .zip(rays.par_chunks(CHUNK))
        .map(|(out, rays)| {
            let mut stats = RayStats::default();
            let mut waiting: Option<usize> = None;
            for (i, r) in rays.iter().enumerate() {
                if r.tfar < 0.0 {
                    continue;
                }
                let Some(w) = waiting.take() else {
                    waiting = Some(i);
                    continue;
                };
                let ((ra, a0, a1), (rb, b0, b1)) = (slot_ray(&rays[w]), slot_ray(r));
                let [ha, hb] = accel.intersect_pair(world, [&ra, &rb], [a0, b0], [a1, b1], &mut stats);
                (out[w], out[i]) = (t_of(ha), t_of(hb));
            }
            if let Some(w) = waiting {
                let (ray, t0, t1) = slot_ray(&rays[w]);
                out[w] = t_of(accel.intersect_eye(world, &ray, t0, t1, &mut stats));
            }
            stats
        })
        .reduce(RayStats::default, |mut a, b| {
            a.merge(&b);
            a
        })
}

/// [`trace_pass`], each run of `size` consecutive slots (embree_bench
/// writes them as 2x2, 4x2 and 4x4 pixel blocks) through
/// [`Accelerator::intersect_packet`] or [`Accelerator::occluded_packet`]
/// with its valid slots, as the renderer traces eye rays.
fn trace_pass_packets(
    world: &World,
    accel: &dyn Accelerator,
    rays: &[BenchRay],
    (size, query): (usize, Query),
    out: &mut [f32],
) -> RayStats {
    out.par_chunks_mut(CHUNK)
        .zip(rays.par_chunks(CHUNK))
        .map(|(out, rays)| {
            let mut stats = RayStats::default();
            let mut lane_stats = [RayStats::default(); PACKET];
            let mut hits = [None; PACKET];
            let mut blocked = [false; PACKET];
            let mut slots = [0usize; PACKET];
            let mut packet: [(Ray, f32, f32); PACKET] = [(Ray::new(Vec3::ZERO, Vec3::Z), 0.0, 0.0); PACKET];
            for (start, group) in rays.chunks(size).enumerate() {
                let mut n = 0;
                for (i, r) in group.iter().enumerate() {
                    if r.tfar >= 0.0 {
                        (packet[n], slots[n]) = (slot_ray(r), start * size + i);
                        n += 1;
                    }
                }
                let segs: [Segment; PACKET] = std::array::from_fn(|k| {
                    let (ray, tmin, tmax) = &packet[k];
                    Segment {
                        ray,
                        tmin: *tmin,
                        tmax: *tmax,
                    }
                });
                match query {
                    Query::Closest => accel.intersect_packet(world, &segs[..n], &mut hits[..n], &mut lane_stats[..n]),
                    Query::Any => accel.occluded_packet(world, &segs[..n], &mut blocked[..n], &mut lane_stats[..n]),
                }
                for k in 0..n {
                    out[slots[k]] = match query {
                        Query::Closest => hits[k].map_or(f32::INFINITY, |h| h.t),
                        Query::Any if blocked[k] => 0.0,
                        Query::Any => f32::INFINITY,
                    };
                    stats.merge(&std::mem::take(&mut lane_stats[k]));
                }
            }
            stats
        })
        .reduce(RayStats::default, |mut a, b| {
            a.merge(&b);
            a
        })
}

/// Rays whose hit/miss differs from Embree's, or (closest hits) whose t
/// differs by more than 1e-4 relative.
pub fn mismatches(rays: &[BenchRay], ours: &[f32], query: Query) -> usize {
    rays.iter()
        .zip(ours)
        .filter(|&(r, &t)| {
            if r.tfar < 0.0 {
                return false;
            }
            let (eh, oh) = (r.embree_t.is_finite(), t.is_finite());
            if eh != oh {
                return true;
            }
            query == Query::Closest && eh && (t - r.embree_t).abs() > 1e-4 * r.embree_t.abs().max(1e-30)
        })
        .count()
}

fn build(a: &BenchArgs, world: &World) -> Result<Structure> {
    let options = BuildOptions {
        grid: a.grid.map_or(GridSpec::Auto, GridSpec::Cells),
        kernel: a.kernel,
        octree: match a.octree {
            (None, None) => None,
            (leaf, depth) => {
                let rule = OctreeShape::for_primitives(world.triangles.len());
                Some(OctreeShape {
                    leaf_size: leaf.unwrap_or(rule.leaf_size),
                    max_depth: depth.unwrap_or(rule.max_depth),
                })
            }
        },
        ..BuildOptions::default()
    };
    accel::build(world, a.accel, &options)
}

pub fn run_bench(words: &[String]) -> Result<()> {
    let a = parse(words)?;
    let t = Instant::now();
    let mesh = read_obj_file(&a.obj)?;
    let mut world = World::default();
    for tri in &mesh.triangles {
        let [p0, p1, p2] = tri.map(|i| mesh.positions[i as usize]);
        world.triangles.push(Triangle::new(p0, p1, p2, false));
        world.triangle_materials.push(0);
    }
    let b = world.bounds();
    println!(
        "mesh file={} vertices={} triangles={} load_ms={:.1} bounds={},{},{}:{},{},{}",
        a.obj.display(),
        mesh.positions.len(),
        world.triangles.len(),
        t.elapsed().as_secs_f64() * 1e3,
        b.min.x,
        b.min.y,
        b.min.z,
        b.max.x,
        b.max.y,
        b.max.z
    );
    let rays = read_rays(&a.rays)?;
    let valid = rays.iter().filter(|r| r.tfar >= 0.0).count();
    let label = a
        .rays
        .file_stem()
        .and_then(|s| s.to_str())
        .and_then(|s| s.rsplit('-').next())
        .unwrap_or("rays")
        .to_string();
    println!("rays file={} slots={} rays={valid}", a.rays.display(), rays.len());

    // Build: best of 3, one thread (the builds are sequential).
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| Error::Internal(format!("cannot start worker threads: {e}")))?;
    let mut best: Option<(f64, f64)> = None;
    let mut built = None;
    for _ in 0..3 {
        let (c0, t0) = (process_cpu_seconds(), Instant::now());
        let s = one.install(|| build(&a, &world))?;
        let (wall, cpu) = (t0.elapsed().as_secs_f64() * 1e3, (process_cpu_seconds() - c0) * 1e3);
        if best.is_none_or(|(w, _)| wall < w) {
            best = Some((wall, cpu));
        }
        built = Some(s);
    }
    let built = built.expect("built three times");
    let (wall, cpu) = best.expect("three builds");
    let mesh_bytes = world.triangles.len() * std::mem::size_of::<Triangle>();
    let structure = built.memory_bytes();
    let mut cells = match built.grid() {
        Some(g) => {
            let c = g.geometry().cells;
            format!(
                " cells={}x{}x{} child_grids={} large_prims={}",
                c[0],
                c[1],
                c[2],
                g.child_count(),
                g.large_count(),
            )
        }
        None => match built.octree() {
            Some(o) => format!(
                " nodes={} leaves={} depth={} references={}",
                o.node_count(),
                o.leaf_count(),
                o.depth(),
                o.reference_count()
            ),
            None => String::new(),
        },
    };
    if let Some(k) = built.kernel() {
        cells += &format!(" kernel={k}");
    }
    println!(
        "build accel={}{cells} threads=1 wall_ms_best={wall:.2} cpu_ms_best={cpu:.2} structure_bytes_per_triangle={:.1} \
         bytes_per_triangle={:.1}",
        built.name(),
        structure as f64 / world.triangles.len().max(1) as f64,
        (structure + mesh_bytes) as f64 / world.triangles.len().max(1) as f64
    );

    let all = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if all > 1 {
        // The same build on every thread, best of 3: what the parallel
        // parts of the build (the BVH's subtrees, the octree's levels) buy.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(all)
            .build()
            .map_err(|e| Error::Internal(format!("cannot start worker threads: {e}")))?;
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t0 = Instant::now();
            drop(pool.install(|| build(&a, &world))?);
            best = best.min(t0.elapsed().as_secs_f64() * 1e3);
        }
        println!(
            "parallel_build accel={} threads={all} wall_ms_best={best:.2} speedup_over_1={:.2}",
            built.name(),
            wall / best
        );
    }
    let thread_counts: Vec<usize> = match a.threads {
        Some(n) => vec![n],
        None if all > 1 => vec![1, all],
        None => vec![1],
    };
    let mut out = vec![f32::INFINITY; rays.len()];
    // Pairs are for closest hits; any-hit queries are traced one by one.
    let paired = a.pairs && a.query == Query::Closest;
    let packet = a.packet;
    for &threads in &thread_counts {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::Internal(format!("cannot start worker threads: {e}")))?;
        let accel = built.accel();
        let trace = |out: &mut [f32]| {
            if let Some(size) = packet {
                trace_pass_packets(&world, accel, &rays, (size, a.query), out)
            } else if paired {
                trace_pass_pairs(&world, accel, &rays, out)
            } else {
                trace_pass(&world, accel, &rays, a.query, out)
            }
        };
        let counted = pool.install(|| trace(&mut out)); // warm-up
        let (mut walls, mut cpus) = (Vec::new(), Vec::new());
        for _ in 0..a.repeat {
            let (c0, t0) = (process_cpu_seconds(), Instant::now());
            pool.install(|| trace(&mut out));
            walls.push(t0.elapsed().as_secs_f64());
            cpus.push(process_cpu_seconds() - c0);
        }
        let cpu_best = cpus.iter().copied().fold(f64::INFINITY, f64::min);
        let (wall, cpu) = (median(&mut walls), median(&mut cpus));
        let hits = out.iter().filter(|t| t.is_finite()).count();
        let sum_t: f64 = out.iter().filter(|t| t.is_finite()).map(|&t| t as f64).sum();
        let n = valid as f64;
        println!(
            "trace accel={} rays={label} query={} threads={threads} nrays={valid} hits={hits} sum_t={:.6} \
             wall_ms_median={:.3} cpu_ms_median={:.3} mrays_wall_median={:.3} mrays_per_core_cpu_median={:.3} \
             mrays_per_core_cpu_best={:.3} mismatches={} isect_per_ray={:.2} cells_per_ray={:.2} pairs={} packet={}",
            built.name(),
            if a.query == Query::Closest { "closest" } else { "any" },
            if a.query == Query::Closest { sum_t } else { 0.0 },
            wall * 1e3,
            cpu * 1e3,
            n / wall * 1e-6,
            n / cpu.max(1e-9) * 1e-6,
            n / cpu_best.max(1e-9) * 1e-6,
            mismatches(&rays, &out, a.query),
            counted.intersections as f64 / n.max(1.0),
            counted.cells_traversed as f64 / n.max(1.0),
            if paired { "yes" } else { "no" },
            packet.unwrap_or(1)
        );
    }
    // Read while the mesh, the structure and the rays are all alive.
    let huge = huge_pages_mib().map_or(String::new(), |mib| format!(" huge_pages_mib={mib:.1}"));
    if let Some(rss) = peak_rss_mib() {
        println!("memory peak_rss_mib={rss:.1}{huge}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(o: [f32; 3], d: [f32; 3], tfar: f32, t: f32, prim: u32) -> Vec<u8> {
        let mut v = Vec::new();
        for x in [o[0], o[1], o[2], 0.0, d[0], d[1], d[2], tfar, t, 0.0] {
            v.extend_from_slice(&x.to_le_bytes());
        }
        v.extend_from_slice(&prim.to_le_bytes());
        v
    }

    #[test]
    fn ray_file_round_trip_and_mismatch_count() {
        let dir = std::env::temp_dir().join(format!("gridtrace-rays-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t-primary.rays");
        let mut bytes = b"GTRAYS01".to_vec();
        bytes.extend_from_slice(&3u64.to_le_bytes());
        bytes.extend(record([0.0, 0.0, 5.0], [0.0, 0.0, -1.0], f32::INFINITY, 5.0, 0));
        bytes.extend(record(
            [0.0, 0.0, 5.0],
            [0.0, 0.0, 1.0],
            f32::INFINITY,
            f32::INFINITY,
            u32::MAX,
        ));
        bytes.extend(record([0.0; 3], [1.0, 0.0, 0.0], -1.0, f32::INFINITY, u32::MAX));
        std::fs::write(&path, &bytes).unwrap();
        let rays = read_rays(&path).unwrap();
        assert_eq!(rays.len(), 3);
        assert_eq!(rays[0].embree_t, 5.0);
        assert_eq!(rays[2].tfar, -1.0);

        // One triangle at z = 0 under the first ray.
        let mut world = World::default();
        world.triangles.push(Triangle::new(
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            false,
        ));
        world.triangle_materials.push(0);
        let bvh = crate::accel::Bvh::build(&world);
        let mut out = vec![f32::INFINITY; 3];
        trace_pass(&world, &bvh, &rays, Query::Closest, &mut out);
        assert_eq!(out[0], 5.0);
        let mut paired = vec![f32::INFINITY; 3];
        trace_pass_pairs(&world, &bvh, &rays, &mut paired);
        let bits = |v: &[f32]| v.iter().map(|t| t.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&paired), bits(&out));
        assert_eq!(mismatches(&rays, &out, Query::Closest), 0);
        out[0] = 5.1;
        assert_eq!(mismatches(&rays, &out, Query::Closest), 1);
        std::fs::write(&path, &bytes[..20]).unwrap();
        assert!(read_rays(&path).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
