//! What a walk through the cells carries: the ray prepared once for every
//! cell and level ([`CellRay`]), the closest-hit query ([`CellQuery`]) and
//! the counts ([`WalkCounts`]).

use crate::accel::simd::{BoxTest, Boxes4, GeneralTest, OctantTest, Ray4, SlabRay, origin_slack};
use crate::geometry::Ray;
use crate::world::{Hit, PrimRef};

/// A ray prepared once for every cell and level it visits: splatted for the
/// triangle blocks, inverted for the block boxes.
pub struct CellRay<'a> {
    pub ray: &'a Ray,
    pub(super) slab: SlabRay,
    /// Which box test fits the ray and its interval: its octant (see
    /// [`SlabRay::octant`]), or [`GENERAL_FORM`] where the octant test does
    /// not apply ([`SlabRay::takes_octant_test`]).
    form: u8,
    pub(super) ray4: Ray4,
    /// How far past a distance a box test must look (the BVH's margin).
    pub(super) slack: f32,
}

/// One ray's closest-hit query through the cells: the ray, the start of
/// its interval, and the nearest hit found so far, whose distance `t` ends
/// the interval. The ray is held by value: behind a reference loaded from
/// the query, LLVM could not tell that the hit's stores leave the ray's
/// splatted lanes alone, and reloaded them for every block.
pub struct CellQuery<'a> {
    pub ray: CellRay<'a>,
    pub tmin: f32,
    pub t: f32,
    /// [`Hit::test_limit`] of `t` and `best`, kept beside them so that no
    /// cell works it out again.
    pub t_limit: f32,
    pub best: Option<Hit>,
}

impl<'a> CellQuery<'a> {
    /// The query of a ray over `(tmin, t)`, holding `best` (whose distance
    /// is `t`) if a hit was found before the cells.
    #[inline(always)]
    pub fn new(ray: CellRay<'a>, tmin: f32, t: f32, best: Option<Hit>) -> Self {
        CellQuery {
            ray,
            tmin,
            t,
            t_limit: Hit::test_limit(t, best),
            best,
        }
    }

    /// Keeps a hit at `t` on `prim` if it beats the best so far
    /// ([`Hit::beats`]).
    #[inline(always)]
    pub fn keep(&mut self, t: f32, prim: PrimRef) {
        if Hit::beats(t, prim, self.t, self.best) {
            self.t = t;
            self.t_limit = Hit::limit_above(t);
            self.best = Some(Hit { t, prim });
        }
    }
}

/// What a walk through the cells counts: cells visited and primitive tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WalkCounts {
    pub cells: u64,
    pub tests: u64,
}

/// [`CellRay::form`] of rays that take the general box test.
const GENERAL_FORM: u8 = 8;

impl<'a> CellRay<'a> {
    #[inline(always)]
    pub fn new(ray: &'a Ray, tmin: f32) -> Self {
        let slab = SlabRay::of(ray);
        CellRay {
            ray,
            slab,
            form: if slab.takes_octant_test(tmin) {
                slab.octant()
            } else {
                GENERAL_FORM
            },
            ray4: Ray4::new(ray),
            slack: origin_slack(ray),
        }
    }

    /// The mask of the four boxes the ray meets in `[tmin, tmax]`.
    ///
    /// The fixed-octant test is chosen here, per group of boxes, rather
    /// than by compiling the whole walk once per octant as the BVH does:
    /// nine copies of the walk cost more in code than they save, and this
    /// branch goes the same way for the whole ray.
    #[inline(always)]
    pub(super) fn meets(&self, b: &Boxes4, tmin: f32, tmax: f32) -> u32 {
        macro_rules! octant {
            ($($n:literal)*) => {
                match self.form {
                    $($n => OctantTest::<$n>::new(&self.slab).test(b, tmin, tmax).1,)*
                    _ => GeneralTest::new(&self.slab).test(b, tmin, tmax).1,
                }
            };
        }
        octant!(0 1 2 3 4 5 6 7)
    }
}
