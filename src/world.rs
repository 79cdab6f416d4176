//! The flattened scene: every primitive in world space, grouped by shape so
//! each intersection loop runs over one tightly packed array.
//!
//! A [`PrimRef`] names one primitive by shape and index in 32 bits, which is
//! what acceleration structures store in their cells and leaves.

use crate::geometry::{Aabb, Ellipsoid, Plane, Ray, Sphere, Triangle};
use crate::stats::RayStats;
use glam::Vec3;

/// Shape kind in the top two bits, index in the low 30.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PrimRef(pub u32);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    Triangle,
    Sphere,
    Ellipsoid,
    Plane,
}

impl PrimRef {
    const INDEX_BITS: u32 = 30;
    pub const MAX_INDEX: u32 = (1 << Self::INDEX_BITS) - 1;

    pub fn new(shape: Shape, index: usize) -> Self {
        debug_assert!(index as u64 <= Self::MAX_INDEX as u64);
        let tag = match shape {
            Shape::Triangle => 0,
            Shape::Sphere => 1,
            Shape::Ellipsoid => 2,
            Shape::Plane => 3,
        };
        PrimRef((tag << Self::INDEX_BITS) | index as u32)
    }

    #[inline]
    pub fn shape(self) -> Shape {
        match self.0 >> Self::INDEX_BITS {
            0 => Shape::Triangle,
            1 => Shape::Sphere,
            2 => Shape::Ellipsoid,
            _ => Shape::Plane,
        }
    }

    #[inline]
    pub fn index(self) -> usize {
        (self.0 & Self::MAX_INDEX) as usize
    }
}

/// The closest hit of a ray: its parameter and which primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: PrimRef,
}

impl Hit {
    /// The closest-hit rule every structure keeps, brute force's: whether a
    /// hit at `t` on `prim` is kept over `best`, the nearest so far, whose
    /// distance is `t_best` (the interval's open end while there is none).
    /// Nearer wins; at exactly the same `t` the primitive that comes first
    /// in the flattened scene's order (triangles, spheres, ellipsoids,
    /// planes, each by index: [`PrimRef`]'s order) wins. So a mesh loaded
    /// twice, or a decal on a floor, shows the same primitive whichever
    /// structure finds it.
    #[inline(always)]
    pub fn beats(t: f32, prim: PrimRef, t_best: f32, best: Option<Hit>) -> bool {
        t < t_best || (t == t_best && best.is_some_and(|b| prim < b.prim))
    }

    /// How far a primitive test must accept hits for [`Hit::beats`] to see
    /// every one it could keep: through `t_best` itself where a hit is held
    /// (one exactly as near may still win), short of it where `t_best` is
    /// the interval's open end.
    #[inline(always)]
    pub fn test_limit(t_best: f32, best: Option<Hit>) -> f32 {
        if best.is_some() {
            Hit::limit_above(t_best)
        } else {
            t_best
        }
    }

    /// The test limit once a hit at `t` (finite) is held: the next float
    /// above it, with a short path for the positive distances nearly every
    /// hit has (their bits, plus one).
    #[inline(always)]
    pub fn limit_above(t: f32) -> f32 {
        if t > 0.0 {
            f32::from_bits(t.to_bits() + 1)
        } else {
            t.next_up()
        }
    }
}

/// All primitives of a scene in world space, with their materials.
#[derive(Clone, Debug, Default)]
pub struct World {
    pub triangles: Vec<Triangle>,
    pub triangle_materials: Vec<u32>,
    pub spheres: Vec<Sphere>,
    pub sphere_materials: Vec<u32>,
    pub ellipsoids: Vec<Ellipsoid>,
    pub ellipsoid_materials: Vec<u32>,
    /// Unbounded: never stored in a grid cell, tested for every ray.
    pub planes: Vec<Plane>,
    pub plane_materials: Vec<u32>,
    /// Unit world-space normals at the corners of the first triangles,
    /// [`World::FLAT`] for a flat one; triangles past its end are flat.
    /// Empty when no mesh has vertex normals.
    pub vertex_normals: Vec<[Vec3; 3]>,
}

impl World {
    /// The corner normals of a flat triangle.
    pub const FLAT: [Vec3; 3] = [Vec3::ZERO; 3];

    pub fn primitive_count(&self) -> usize {
        self.triangles.len() + self.spheres.len() + self.ellipsoids.len() + self.planes.len()
    }

    /// Every bounded primitive, in a fixed order (triangles, spheres,
    /// ellipsoids): the order brute force tests them in.
    pub fn bounded_prims(&self) -> impl Iterator<Item = PrimRef> + '_ {
        (0..self.triangles.len())
            .map(|i| PrimRef::new(Shape::Triangle, i))
            .chain((0..self.spheres.len()).map(|i| PrimRef::new(Shape::Sphere, i)))
            .chain((0..self.ellipsoids.len()).map(|i| PrimRef::new(Shape::Ellipsoid, i)))
    }

    pub fn plane_prims(&self) -> impl Iterator<Item = PrimRef> + '_ {
        (0..self.planes.len()).map(|i| PrimRef::new(Shape::Plane, i))
    }

    /// World box of a bounded primitive (planes give the empty box), grown
    /// by a few f32 steps: the intersection routines work from stored edges
    /// and matrices, and a hit they report may lie an ulp outside the box
    /// of the nominal vertices. Acceleration structures rely on the box
    /// containing every hit.
    pub fn bounds_of(&self, p: PrimRef) -> Aabb {
        let b = match p.shape() {
            Shape::Triangle => self.triangles[p.index()].bounds(),
            Shape::Sphere => self.spheres[p.index()].bounds(),
            Shape::Ellipsoid => self.ellipsoids[p.index()].bounds,
            Shape::Plane => return Aabb::EMPTY,
        };
        b.padded_for_rounding()
    }

    /// Box of everything bounded: the course's "scene bounds" (planes are
    /// left out, as the course's group box leaves them out).
    pub fn bounds(&self) -> Aabb {
        self.bounded_prims()
            .fold(Aabb::EMPTY, |b, p| b.union(self.bounds_of(p)))
    }

    /// Whether a bounded primitive touches `cell`, for inserting it into
    /// a structure's cells: triangles by an exact triangle/box test,
    /// spheres by sphere/box distance, ellipsoids by their box (which the
    /// caller's box overlap already is).
    pub fn touches(&self, p: PrimRef, cell: &Aabb) -> bool {
        use crate::geometry::overlap::{sphere_box_overlap, triangle_box_overlap};
        match p.shape() {
            Shape::Triangle => triangle_box_overlap(self.triangles[p.index()].vertices(), cell),
            Shape::Sphere => {
                let s = &self.spheres[p.index()];
                sphere_box_overlap(s.center, s.radius, cell)
            }
            Shape::Ellipsoid | Shape::Plane => true,
        }
    }

    /// One ray/primitive test, counted in `stats` whether or not it hits.
    #[inline(always)]
    pub fn intersect_prim(&self, p: PrimRef, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<f32> {
        stats.intersections += 1;
        match p.shape() {
            Shape::Triangle => self.triangles[p.index()].intersect(ray, tmin, tmax),
            Shape::Sphere => self.spheres[p.index()].intersect(ray, tmin, tmax),
            Shape::Ellipsoid => self.ellipsoids[p.index()].intersect(ray, tmin, tmax),
            Shape::Plane => self.planes[p.index()].intersect(ray, tmin, tmax),
        }
    }

    /// The nearest plane hit in `(tmin, tmax)`. Planes are unbounded, so
    /// every accelerator tests them all for every ray, before its structure.
    #[inline]
    pub fn closest_plane(&self, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> Option<Hit> {
        let mut best = None;
        let mut t_best = tmax;
        for p in self.plane_prims() {
            if let Some(t) = self.intersect_prim(p, ray, tmin, t_best, stats) {
                t_best = t;
                best = Some(Hit { t, prim: p });
            }
        }
        best
    }

    /// Whether any plane is hit in `(tmin, tmax)`.
    #[inline]
    pub fn any_plane(&self, ray: &Ray, tmin: f32, tmax: f32, stats: &mut RayStats) -> bool {
        self.plane_prims()
            .any(|p| self.intersect_prim(p, ray, tmin, tmax, stats).is_some())
    }

    /// Unit geometric normal at the hit, oriented as the primitive defines it
    /// (sphere outward, triangle by its winding, plane as written).
    pub fn normal_at(&self, hit: &Hit, ray: &Ray) -> Vec3 {
        let i = hit.prim.index();
        match hit.prim.shape() {
            Shape::Triangle => self.triangles[i].normal,
            Shape::Sphere => self.spheres[i].normal_at(ray.at(hit.t)),
            Shape::Ellipsoid => self.ellipsoids[i].normal_at(ray, hit.t),
            Shape::Plane => self.planes[i].normal,
        }
    }

    /// The normal shading uses at hit point `p`: for a triangle with vertex
    /// normals, their interpolation at `p`'s barycentric coordinates,
    /// turned to `geometric`'s side; otherwise `geometric` itself, bit for
    /// bit.
    pub fn shading_normal(&self, hit: &Hit, p: Vec3, geometric: Vec3) -> Vec3 {
        if hit.prim.shape() != Shape::Triangle {
            return geometric;
        }
        let Some(corners) = self.vertex_normals.get(hit.prim.index()) else {
            return geometric;
        };
        if *corners == Self::FLAT {
            return geometric;
        }
        let t = &self.triangles[hit.prim.index()];
        let d = p - t.v0;
        let area2 = t.ng.length_squared();
        if area2 == 0.0 {
            return geometric;
        }
        let u = d.cross(t.e2).dot(t.ng) / area2;
        let v = t.e1.cross(d).dot(t.ng) / area2;
        let n = ((1.0 - u - v) * corners[0] + u * corners[1] + v * corners[2]).normalize_or_zero();
        if n == Vec3::ZERO {
            geometric
        } else if n.dot(geometric) < 0.0 {
            -n
        } else {
            n
        }
    }

    pub fn material_of(&self, p: PrimRef) -> usize {
        let i = p.index();
        (match p.shape() {
            Shape::Triangle => self.triangle_materials[i],
            Shape::Sphere => self.sphere_materials[i],
            Shape::Ellipsoid => self.ellipsoid_materials[i],
            Shape::Plane => self.plane_materials[i],
        }) as usize
    }
}
