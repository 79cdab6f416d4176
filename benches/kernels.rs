//! Micro-benchmarks of the hot kernels: one ray/triangle test, four at once
//! (SSE block), eight at once (two blocks in one AVX test, as the 8-wide
//! BVH's leaves), one 4-wide and one 8-wide ray/box test (SIMD and scalar),
//! one 3DDDA step (the reference iterator and the tracer's walk).
//!
//! `cargo bench --bench kernels`. Wall times on a shared machine are
//! noisy; compare runs made back to back, or count instructions with
//! callgrind.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use gridtrace::accel::grid::GridGeometry;
use gridtrace::accel::simd::{Aligned, BoxTest, Boxes, OctantTest, Ray4, SlabRay, Tri4, intersect_scalar};
use gridtrace::geometry::{Aabb, Ray, Triangle};
use std::hint::black_box;

/// `n` 8-box tests in a function compiled with AVX2 and FMA, as the tracer
/// runs them (called from plain code, the intrinsics would not be inlined).
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2_box_tests(
    test: &gridtrace::accel::simd::Avx2<OctantTest<0>>,
    boxes: &gridtrace::accel::simd::Boxes8,
    n: u64,
) -> u32 {
    let mut acc = 0;
    for _ in 0..n {
        acc ^= black_box(test).test(black_box(boxes), 0.0, f32::INFINITY).1;
    }
    acc
}

/// `n` two-block triangle tests in a function compiled with AVX, as the
/// 8-wide BVH runs them.
///
/// # Safety
/// The CPU must support AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn avx_two_block_tests(pair: &[Tri4; 2], ray: &Ray, n: u64) -> u32 {
    let mut acc = 0;
    for _ in 0..n {
        // SAFETY: the caller's promise.
        acc ^= unsafe {
            Tri4::intersect_two_avx(
                black_box(&pair[0]),
                black_box(&pair[1]),
                black_box(ray),
                0.0,
                f32::INFINITY,
            )
        }
        .1;
    }
    acc
}

fn kernels(c: &mut Criterion) {
    let tri = Triangle::new(
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        false,
    );
    let hit = Ray::new(Vec3::new(0.1, 0.2, 5.0), Vec3::new(0.01, -0.02, -1.0).normalize());
    let miss = Ray::new(Vec3::new(3.0, 0.2, 5.0), Vec3::new(0.0, 0.0, -1.0));
    c.bench_function("ray/triangle hit", |b| {
        b.iter(|| black_box(&tri).intersect(black_box(&hit), 0.0, f32::INFINITY))
    });
    c.bench_function("ray/triangle miss", |b| {
        b.iter(|| black_box(&tri).intersect(black_box(&miss), 0.0, f32::INFINITY))
    });

    let block = Tri4::new(&[tri; 4]);
    let hit4 = Ray4::new(&hit);
    c.bench_function("ray/4 triangles (SSE block, hit)", |b| {
        b.iter(|| black_box(&block).intersect(black_box(&hit4), 0.0, f32::INFINITY))
    });
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        let pair = [block, block];
        c.bench_function("ray/8 triangles (two blocks, one AVX test, hit)", |b| {
            b.iter_custom(|iters| {
                let start = std::time::Instant::now();
                // SAFETY: AVX detected.
                black_box(unsafe { avx_two_block_tests(&pair, &hit, iters) });
                start.elapsed()
            })
        });
    }

    fn diagonal_boxes<const W: usize>() -> Boxes<W> {
        let mut boxes = Boxes::<W>::EMPTY;
        for lane in 0..W {
            let o = lane as f32 * 4.0 / W as f32 - 1.5;
            boxes.set(lane, Vec3::splat(o - 0.4), Vec3::splat(o + 0.4));
        }
        boxes
    }
    // The AVX test's loads need the 8-wide rows on a 32-byte boundary, as
    // a node has them (`Avx2::new`).
    let (boxes4, boxes8) = (diagonal_boxes::<4>(), Aligned(diagonal_boxes::<8>()));
    let slab = SlabRay::new(Vec3::new(-5.0, -4.9, -5.1), Vec3::new(1.0, 1.0, 1.0).normalize());
    let octant = OctantTest::<0>::new(&slab);
    c.bench_function("ray/4 boxes (SSE octant)", |b| {
        b.iter(|| black_box(&octant).test(black_box(&boxes4), 0.0, f32::INFINITY))
    });
    c.bench_function("ray/4 boxes (scalar general)", |b| {
        b.iter(|| intersect_scalar(black_box(&boxes4), black_box(&slab), 0.0, f32::INFINITY))
    });
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: AVX2 and FMA detected; the boxes it tests are `boxes8`, aligned.
        let avx = unsafe { gridtrace::accel::simd::Avx2::new(octant) };
        c.bench_function("ray/8 boxes (AVX2 fused octant)", |b| {
            b.iter_custom(|iters| {
                let start = std::time::Instant::now();
                // SAFETY: AVX2 and FMA detected.
                black_box(unsafe { avx2_box_tests(&avx, &boxes8.0, iters) });
                start.elapsed()
            })
        });
    }
    c.bench_function("ray/8 boxes (scalar general)", |b| {
        b.iter(|| intersect_scalar(black_box(&boxes8.0), black_box(&slab), 0.0, f32::INFINITY))
    });

    let grid = GridGeometry::new(Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0)), [64, 64, 64]);
    let ray = Ray::new(Vec3::new(-2.0, -1.7, -1.9), Vec3::new(1.0, 0.93, 0.97));
    c.bench_function("3DDDA walk of 64^3, per step", |b| {
        b.iter_custom(|iters| {
            let start = std::time::Instant::now();
            let mut steps = 0u64;
            while steps < iters {
                for s in grid.walk(black_box(&ray), 0.0, f32::INFINITY) {
                    black_box(s);
                    steps += 1;
                }
            }
            start.elapsed().mul_f64(iters as f64 / steps as f64)
        })
    });
    c.bench_function("3DDDA walk of 64^3, tracer's walk_cells, per step", |b| {
        b.iter_custom(|iters| {
            let start = std::time::Instant::now();
            let mut steps = 0u64;
            while steps < iters {
                let ray = black_box(&ray);
                grid.walk_cells(ray, &ray.inverse_direction(), 0.0, f32::INFINITY, |c, t| {
                    black_box((c, t));
                    steps += 1;
                    false
                });
            }
            start.elapsed().mul_f64(iters as f64 / steps as f64)
        })
    });
}

criterion_group!(benches, kernels);
criterion_main!(benches);
