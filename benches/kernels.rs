//! Micro-benchmarks of the hot kernels: one ray/triangle test, one 4-wide
//! ray/box test (SIMD and scalar), one 3DDDA step.
//!
//! `cargo bench --bench kernels`. Wall times on this shared machine are
//! noisy; compare runs made back to back, or count instructions with
//! callgrind.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use gridtrace::accel::bvh::{BoxTester, Boxes4, SlabRay, intersect4_scalar};
use gridtrace::accel::grid::GridGeometry;
use gridtrace::geometry::{Aabb, Ray, Triangle};
use std::hint::black_box;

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

    let mut boxes = Boxes4::default();
    for lane in 0..4 {
        let o = lane as f32 - 1.5;
        for a in 0..3 {
            boxes.planes[a][lane] = o - 0.4;
            boxes.planes[3 + a][lane] = o + 0.4;
        }
    }
    let slab = SlabRay::new(Vec3::new(-5.0, -4.9, -5.1), Vec3::new(1.0, 1.0, 1.0).normalize());
    let tester = BoxTester::new(&slab);
    c.bench_function("ray/4 boxes (SIMD octant)", |b| {
        b.iter(|| black_box(&tester).test(black_box(&boxes), 0.0, f32::INFINITY))
    });
    c.bench_function("ray/4 boxes (scalar general)", |b| {
        b.iter(|| intersect4_scalar(black_box(&boxes), black_box(&slab), 0.0, f32::INFINITY))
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
}

criterion_group!(benches, kernels);
criterion_main!(benches);
