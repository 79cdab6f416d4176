//! Acceleration structures behind one small interface.
//!
//! An accelerator answers two questions about a ray segment `(tmin, tmax)`:
//! the closest hit ([`Accelerator::intersect`]) and whether anything is hit
//! at all ([`Accelerator::occluded`], for shadow rays). Every implementation
//! must return exactly what brute force returns; the tests hold them to it.

pub mod bvh;
pub mod grid;
mod linear;
pub mod simd;

pub use bvh::Bvh;
pub use grid::Grid;
pub use linear::Linear;

use crate::geometry::Ray;
use crate::stats::RayStats;
use crate::world::{Hit, World};

/// Whether the CPU runs the BVH's AVX2 copy of its 8-wide walks: AVX2 and
/// FMA, and the bit-manipulation sets the copy is also compiled with
/// (BMI1, BMI2, LZCNT, POPCNT; every Intel and AMD CPU with AVX2 has them).
#[cfg(target_arch = "x86_64")]
pub(crate) fn cpu_has_avx2_wide() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// Whether the CPU runs the AVX-512 copies of the hot loops (F and VL: the
/// 256-bit operations in EVEX encoding, with 32 vector registers).
#[cfg(target_arch = "x86_64")]
pub(crate) fn cpu_has_avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
}

/// Numbers in [0, 1] for the unit tests' random scenes and rays
/// (xorshift32): the same sequence from a seed on every run and machine.
#[cfg(test)]
pub(crate) fn test_numbers(mut seed: u32) -> impl FnMut() -> f32 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed as f32 / u32::MAX as f32
    }
}

/// Each ray's closest hit from `tmin = 0`, as the bits of its `t`: what
/// the unit tests compare between copies of one structure's walks.
#[cfg(test)]
pub(crate) fn test_hit_bits(accel: &dyn Accelerator, world: &World, rays: &[Ray]) -> Vec<Option<u32>> {
    let mut stats = RayStats::default();
    rays.iter()
        .map(|r| {
            accel
                .intersect(world, r, 0.0, f32::INFINITY, &mut stats)
                .map(|h| h.t.to_bits())
        })
        .collect()
}

pub trait Accelerator: Sync {
    /// Closest hit with `tmin < t < tmax`.
    fn intersect(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit>;

    /// The closest hit of an eye ray, found as [`Accelerator::intersect_pair`]
    /// finds each of its two: the renderer traces every eye ray of a camera
    /// whose rays it pairs with one of the two, so a ray's hit and
    /// statistics never depend on whether, or beside which ray, it was
    /// walked. The same `t` as `intersect`, and
    /// the same primitive but for exact ties; a structure may test its
    /// boxes in another (equally conservative) form for eye rays, so the
    /// count of tests may differ from `intersect`'s where a box's face lies
    /// within rounding of the interval's end.
    fn intersect_eye(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        self.intersect(world, ray, tmin, tmax, stats)
    }

    /// The closest hits of two rays, each (hit and statistics) what
    /// [`Accelerator::intersect_eye`] returns for it, whatever its partner;
    /// a structure may walk them side by side.
    fn intersect_pair(
        &self,
        world: &World,
        rays: [&Ray; 2],
        tmin: [f32; 2],
        tmax: [f32; 2],
        stats: &mut RayStats,
    ) -> [Option<Hit>; 2] {
        [
            self.intersect_eye(world, rays[0], tmin[0], tmax[0], stats),
            self.intersect_eye(world, rays[1], tmin[1], tmax[1], stats),
        ]
    }

    /// Whether any primitive is hit with `tmin < t < tmax`; may stop early.
    fn occluded(&self, world: &World, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool;

    /// Grid resolution for the statistics block; zeros when not a grid.
    fn grid_cells(&self) -> [u32; 3] {
        [0; 3]
    }
}

/// The accelerators a user can ask for by name (`-accel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AccelKind {
    Linear,
    Grid,
    /// The grid with child grids in crowded cells.
    Nested,
    Bvh,
    /// Chosen from the scene by [`auto_kind`].
    Auto,
}

impl std::str::FromStr for AccelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "linear" | "none" | "brute" => Ok(AccelKind::Linear),
            "grid" => Ok(AccelKind::Grid),
            "nested" => Ok(AccelKind::Nested),
            "bvh" => Ok(AccelKind::Bvh),
            "auto" => Ok(AccelKind::Auto),
            _ => Err(format!(
                "unknown accelerator `{s}`: use linear, grid, nested, bvh or auto"
            )),
        }
    }
}

/// Primitive count below which testing everything beats any structure.
pub const AUTO_LINEAR_BELOW: usize = 8;

/// The rule behind `-accel auto`: brute force for a handful of primitives,
/// the BVH otherwise (it matched or beat the best uniform grid on every
/// scene measured; see the README).
pub fn auto_kind(world: &World) -> AccelKind {
    if world.bounded_prims().count() < AUTO_LINEAR_BELOW {
        AccelKind::Linear
    } else {
        AccelKind::Bvh
    }
}

/// A built accelerator of any kind (one per render, so the variants' sizes
/// do not matter).
#[allow(clippy::large_enum_variant)]
pub enum Built {
    Linear(Linear),
    Grid(Grid),
    Bvh(Bvh),
}

impl Built {
    pub fn as_accel(&self) -> &dyn Accelerator {
        match self {
            Built::Linear(a) => a,
            Built::Grid(a) => a,
            Built::Bvh(a) => a,
        }
    }

    pub fn grid(&self) -> Option<&Grid> {
        match self {
            Built::Grid(g) => Some(g),
            _ => None,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Built::Linear(_) => "linear",
            Built::Grid(_) => "grid",
            Built::Bvh(_) => "bvh",
        }
    }
}
