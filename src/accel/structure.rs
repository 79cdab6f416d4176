//! The one place a structure is built by name: [`build`] takes the kind
//! a user asks for (`-accel`) and its options, and returns the structure
//! with its name, kernel and size. The renderer, `bench`, `sweep` and the
//! tests all build through it.

use super::grid::{GridSpec, NestPolicy};
use super::octree::OctreeShape;
use super::{Accelerator, Bvh, Grid, Kernel, Linear, Octree};
use crate::error::{Error, Result};
use crate::world::World;

/// The accelerators a user can ask for by name (`-accel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AccelKind {
    Linear,
    Grid,
    /// The grid with child grids in crowded cells.
    Nested,
    Bvh,
    /// An adaptive octree, walked front to back.
    Octree,
    /// Chosen from the scene by [`auto_kind`].
    Auto,
}

impl std::str::FromStr for AccelKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "linear" | "none" | "brute" => Ok(AccelKind::Linear),
            "grid" => Ok(AccelKind::Grid),
            "nested" => Ok(AccelKind::Nested),
            "bvh" => Ok(AccelKind::Bvh),
            "octree" => Ok(AccelKind::Octree),
            "auto" => Ok(AccelKind::Auto),
            _ => Err(format!(
                "unknown accelerator `{s}`: use linear, grid, nested, octree, bvh or auto"
            )),
        }
    }
}

/// Primitive count below which testing everything beats any structure.
pub const AUTO_LINEAR_BELOW: usize = 8;

/// The rule behind `-accel auto`: brute force for a handful of primitives,
/// the BVH otherwise (it matched or beat the best uniform grid on every
/// scene measured; see bench/RESULTS.md).
pub fn auto_kind(world: &World) -> AccelKind {
    if world.bounded_prims().count() < AUTO_LINEAR_BELOW {
        AccelKind::Linear
    } else {
        AccelKind::Bvh
    }
}

/// How to build a structure beyond its kind.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// A grid's resolution (the top level's, for a nested grid).
    pub grid: GridSpec,
    /// A nested grid's rule for child grids; `None`: [`NestPolicy::DEFAULT`].
    pub nesting: Option<NestPolicy>,
    /// A grid's cells tested through a per-thread mailbox (each primitive
    /// once per ray) instead of packed blocks.
    pub mailbox: bool,
    /// The copy of the walks to run; `None`: the fastest this CPU runs.
    pub kernel: Option<Kernel>,
    /// An octree's leaf size and depth; `None`: [`OctreeShape::for_primitives`].
    pub octree: Option<OctreeShape>,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            grid: GridSpec::Auto,
            nesting: None,
            mailbox: false,
            kernel: None,
            octree: None,
        }
    }
}

impl AccelKind {
    /// The copies of the walks this CPU runs for the kind, fastest first
    /// (none for brute force and the octree, which have one).
    pub fn kernels(self) -> Vec<Kernel> {
        match self {
            AccelKind::Linear | AccelKind::Octree => Vec::new(),
            AccelKind::Grid | AccelKind::Nested => Grid::kernels(),
            AccelKind::Bvh | AccelKind::Auto => Bvh::kernels(),
        }
    }

    /// The name a user writes for it (`-accel NAME`).
    pub fn name(self) -> &'static str {
        match self {
            AccelKind::Linear => "linear",
            AccelKind::Grid => "grid",
            AccelKind::Nested => "nested",
            AccelKind::Bvh => "bvh",
            AccelKind::Octree => "octree",
            AccelKind::Auto => "auto",
        }
    }
}

/// A built structure of any kind (one per render, so the variants' sizes
/// do not matter).
#[allow(clippy::large_enum_variant)]
enum Built {
    Linear(Linear),
    Grid(Grid),
    Bvh(Bvh),
    Octree(Octree),
}

/// What [`build`] returns: the structure and what it is.
pub struct Structure {
    built: Built,
    kind: AccelKind,
}

impl Structure {
    pub fn accel(&self) -> &dyn Accelerator {
        match &self.built {
            Built::Linear(a) => a,
            Built::Grid(a) => a,
            Built::Bvh(a) => a,
            Built::Octree(a) => a,
        }
    }

    pub fn grid(&self) -> Option<&Grid> {
        match &self.built {
            Built::Grid(g) => Some(g),
            _ => None,
        }
    }

    pub fn octree(&self) -> Option<&Octree> {
        match &self.built {
            Built::Octree(o) => Some(o),
            _ => None,
        }
    }

    pub fn bvh(&self) -> Option<&Bvh> {
        match &self.built {
            Built::Bvh(b) => Some(b),
            _ => None,
        }
    }

    /// The kind built (`auto` resolved): a nested grid that needed no
    /// child grids is still `nested`.
    pub fn kind(&self) -> AccelKind {
        self.kind
    }

    /// The kind's name, as `-accel` spells it.
    pub fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// The copy of the walks that runs; `None` for brute force.
    pub fn kernel(&self) -> Option<Kernel> {
        match &self.built {
            Built::Linear(_) | Built::Octree(_) => None,
            Built::Grid(g) => Some(g.kernel()),
            Built::Bvh(b) => Some(b.kernel()),
        }
    }

    /// Bytes of the structure itself, without the scene.
    pub fn memory_bytes(&self) -> usize {
        match &self.built {
            Built::Linear(_) => 0,
            Built::Grid(g) => g.memory_bytes(),
            Built::Bvh(b) => b.memory_bytes(),
            Built::Octree(o) => o.memory_bytes(),
        }
    }
}

/// The kernel named `name` for structures of `kind` (`auto` meaning the
/// BVH), if this CPU runs it; otherwise a usage error that lists the ones
/// it runs.
pub fn parse_kernel(kind: AccelKind, name: &str) -> Result<Kernel> {
    let runs = kind.kernels();
    if runs.is_empty() {
        return Err(Error::Usage(format!(
            "--kernel picks a BVH's or a grid's traversal code; --accel {} has one",
            kind.name()
        )));
    }
    match name.parse::<Kernel>() {
        Ok(k) if runs.contains(&k) => Ok(k),
        _ => {
            let names: Vec<&str> = runs.iter().map(|k| k.name()).collect();
            let what = match kind {
                AccelKind::Grid | AccelKind::Nested => "grid",
                _ => "BVH",
            };
            Err(Error::Usage(format!(
                "--kernel: this CPU runs the {what} kernels {}, found `{name}`",
                names.join(", ")
            )))
        }
    }
}

/// Builds the structure of `kind` over the world. A kernel this CPU does
/// not run for that kind, or a kernel for brute force, is a usage error.
pub fn build(world: &World, kind: AccelKind, options: &BuildOptions) -> Result<Structure> {
    let kind = if kind == AccelKind::Auto {
        auto_kind(world)
    } else {
        kind
    };
    if let Some(k) = options.kernel {
        parse_kernel(kind, k.name())?;
    }
    let built = match kind {
        AccelKind::Linear | AccelKind::Auto => Built::Linear(Linear),
        AccelKind::Octree => Built::Octree(match options.octree {
            Some(shape) => Octree::build_shaped(world, shape),
            None => Octree::build(world),
        }),
        AccelKind::Bvh => Built::Bvh(match options.kernel {
            Some(k) => Bvh::build_for(world, k),
            None => Bvh::build(world),
        }),
        AccelKind::Grid | AccelKind::Nested => {
            let policy = match (kind, &options.nesting) {
                (AccelKind::Nested, Some(p)) => *p,
                (AccelKind::Nested, None) => NestPolicy::DEFAULT,
                _ => NestPolicy::FLAT,
            };
            let grid = match options.kernel {
                Some(k) => Grid::build_for(world, options.grid, &policy, k)?,
                None => Grid::build_nested(world, options.grid, &policy)?,
            };
            Built::Grid(if options.mailbox { grid.with_mailbox() } else { grid })
        }
    };
    Ok(Structure { built, kind })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Ray, Triangle};
    use glam::Vec3;

    /// Every kind builds with exactly the kernels this CPU runs for it,
    /// reports the one it was asked for, and finds the same hits with each.
    #[test]
    fn builds_with_every_kernel_the_cpu_runs_and_no_other() {
        let mut world = World::default();
        let mut next = crate::accel::test_numbers(7);
        for _ in 0..200 {
            let p = Vec3::new(next(), next(), next()) * 10.0;
            world.triangles.push(Triangle::new(p, p + Vec3::X, p + Vec3::Y, false));
            world.triangle_materials.push(0);
        }
        let rays: Vec<Ray> = (0..300)
            .map(|_| Ray::new(Vec3::new(5.0, 5.0, -20.0), Vec3::new(next() - 0.5, next() - 0.5, 1.0)))
            .collect();
        let reference = crate::accel::test_hit_bits(&Linear, &world, &rays);
        assert!(reference.iter().flatten().count() > 10, "the rays hit something");
        for kind in [
            AccelKind::Linear,
            AccelKind::Grid,
            AccelKind::Nested,
            AccelKind::Octree,
            AccelKind::Bvh,
        ] {
            let runs = kind.kernels();
            for kernel in Kernel::ALL {
                let options = BuildOptions {
                    kernel: Some(kernel),
                    ..BuildOptions::default()
                };
                match build(&world, kind, &options) {
                    Ok(s) => {
                        assert!(runs.contains(&kernel), "{kind:?} built for {kernel}");
                        assert_eq!(s.kernel(), Some(kernel));
                        assert_eq!(s.name(), kind.name());
                        let hits = crate::accel::test_hit_bits(s.accel(), &world, &rays);
                        assert_eq!(hits, reference, "{kind:?} {kernel}");
                    }
                    Err(e) => {
                        assert!(!runs.contains(&kernel), "{kind:?} {kernel}: {e}");
                        assert_eq!(e.exit_code(), 2);
                    }
                }
            }
            let s = build(&world, kind, &BuildOptions::default()).unwrap();
            assert_eq!(s.kernel(), runs.first().copied(), "{kind:?} picks the fastest");
        }
    }
}
