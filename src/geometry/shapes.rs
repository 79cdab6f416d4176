//! The primitive shapes and their ray intersection routines.
//!
//! Each `intersect` returns the parameter of the nearest hit strictly inside
//! the open interval `(tmin, tmax)`, or `None`. Orthographic eye rays use
//! `tmin = -inf` (the course treats them as coming from infinity), so the
//! routines never assume `tmin >= 0`.

use super::{Aabb, Ray};
use glam::{Affine3A, Mat3, Vec3};

/// Nearest root of `a t^2 + 2 h t + c = 0` inside `(tmin, tmax)`.
///
/// Uses the cancellation-free form of the quadratic formula so that rays
/// starting far from a small sphere still get accurate hit points.
#[inline]
fn nearest_quadratic_root(a: f32, h: f32, c: f32, tmin: f32, tmax: f32) -> Option<f32> {
    let disc = h * h - a * c;
    if disc < 0.0 || a == 0.0 {
        return None;
    }
    let q = -(h + disc.sqrt().copysign(h));
    let (mut t0, mut t1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    if t0 > tmin && t0 < tmax {
        Some(t0)
    } else if t1 > tmin && t1 < tmax {
        Some(t1)
    } else {
        None
    }
}

/// A world-space sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
}

impl Sphere {
    #[inline]
    pub fn intersect(&self, ray: &Ray, tmin: f32, tmax: f32) -> Option<f32> {
        let oc = ray.origin() - self.center;
        let a = ray.direction().length_squared();
        let h = ray.direction().dot(oc);
        let c = oc.length_squared() - self.radius * self.radius;
        nearest_quadratic_root(a, h, c, tmin, tmax)
    }

    /// Outward unit normal at a point on the surface.
    pub fn normal_at(&self, p: Vec3) -> Vec3 {
        (p - self.center).normalize_or_zero()
    }

    pub fn bounds(&self) -> Aabb {
        Aabb::new(
            self.center - Vec3::splat(self.radius),
            self.center + Vec3::splat(self.radius),
        )
    }
}

/// A sphere seen through a non-similarity affine transform.
///
/// The ray is taken into the sphere's own space without renormalising its
/// direction, so the returned `t` is the world-space ray parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    pub sphere: Sphere,
    pub object_from_world: Affine3A,
    /// Inverse transpose of the linear part of `world_from_object`: takes
    /// object-space normals to world space.
    pub world_normal_from_object: Mat3,
    /// World-space box of the transformed sphere.
    pub bounds: Aabb,
}

impl Ellipsoid {
    pub fn new(sphere: Sphere, world_from_object: Affine3A) -> Self {
        let linear = Mat3::from(world_from_object.matrix3);
        let bounds = Self::tight_bounds(&sphere, world_from_object);
        Ellipsoid {
            sphere,
            object_from_world: world_from_object.inverse(),
            world_normal_from_object: linear.inverse().transpose(),
            bounds,
        }
    }

    /// The exact box of an affinely transformed sphere: along world axis `i`
    /// the half extent is `r * |row i of the linear part|`.
    fn tight_bounds(sphere: &Sphere, m: Affine3A) -> Aabb {
        let center = m.transform_point3(sphere.center);
        let lin = Mat3::from(m.matrix3).transpose();
        let half = Vec3::new(lin.x_axis.length(), lin.y_axis.length(), lin.z_axis.length()) * sphere.radius;
        Aabb::new(center - half, center + half)
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, tmin: f32, tmax: f32) -> Option<f32> {
        let local = self.ray_in_object_space(ray);
        self.sphere.intersect(&local, tmin, tmax)
    }

    fn ray_in_object_space(&self, ray: &Ray) -> Ray {
        Ray::new(
            self.object_from_world.transform_point3(ray.origin()),
            self.object_from_world.transform_vector3(ray.direction()),
        )
    }

    pub fn normal_at(&self, ray: &Ray, t: f32) -> Vec3 {
        let local = self.ray_in_object_space(ray);
        let n_obj = local.at(t) - self.sphere.center;
        (self.world_normal_from_object * n_obj).normalize_or_zero()
    }
}

/// The infinite plane `normal . p = offset`, with a unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: Vec3,
    pub offset: f32,
}

impl Plane {
    /// Builds the plane from the file's (possibly non-unit) normal; dividing
    /// both sides by `|normal|` keeps the same set of points.
    pub fn new(normal: Vec3, offset: f32) -> Option<Self> {
        let len = normal.length();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        Some(Plane {
            normal: normal / len,
            offset: offset / len,
        })
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, tmin: f32, tmax: f32) -> Option<f32> {
        let denom = self.normal.dot(ray.direction());
        if denom == 0.0 {
            return None;
        }
        let t = (self.offset - self.normal.dot(ray.origin())) / denom;
        (t > tmin && t < tmax).then_some(t)
    }
}

/// A world-space triangle laid out for the hit test: one vertex, the two
/// edges from it and their cross product `ng = e1 x e2` (not normalised),
/// so the hot loop does no subtraction of vertices and no product of edges.
///
/// `normal` is the unit geometric normal `(v1 - v0) x (v2 - v0)` of the
/// triangle as written in its own space, carried to world space; a mirroring
/// transform (negative determinant) flips the cross product of the world
/// edges, so the normal is stored rather than recomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub v0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
    /// `e1 x e2` as computed here, bit for bit: the SIMD blocks copy it.
    pub ng: Vec3,
    pub normal: Vec3,
}

impl Triangle {
    /// A triangle from its vertices; `flip_normal` is set when the vertices
    /// went through a mirroring transform.
    pub fn new(v0: Vec3, v1: Vec3, v2: Vec3, flip_normal: bool) -> Self {
        let e1 = v1 - v0;
        let e2 = v2 - v0;
        let ng = e1.cross(e2);
        let n = ng.normalize_or_zero();
        Triangle {
            v0,
            e1,
            e2,
            ng,
            normal: if flip_normal { -n } else { n },
        }
    }

    pub fn vertices(&self) -> [Vec3; 3] {
        [self.v0, self.v0 + self.e1, self.v0 + self.e2]
    }

    /// Cramer's rule on `o + t d = v0 + u e1 + v e2`, in the form Embree's
    /// triangle test uses: with `c = v0 - o`, `r = c x d` and `den = ng . d`,
    /// `u = r . e2 / den`, `v = -(r . e1) / den`, `t = ng . c / den`. The
    /// barycentric tests compare the numerators, signed as if `den` were
    /// positive, with `|den|`; the distance is one correctly rounded
    /// quotient. With `ng` stored, that is 33 operations where Möller and
    /// Trumbore's form (which makes its cross products per ray) takes 42,
    /// and it needs no product of edges. The SIMD blocks
    /// (`accel::simd::tri`) compute exactly this, operation for operation,
    /// so every accelerator returns its bits.
    ///
    /// Not watertight: a ray exactly through a shared edge may hit both
    /// neighbours or (rarely) neither; every accelerator calls this same
    /// arithmetic, so they agree with each other.
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray, tmin: f32, tmax: f32) -> Option<f32> {
        let d = ray.direction();
        let c = self.v0 - ray.origin();
        let r = c.cross(d);
        let den = self.ng.dot(d);
        if den == 0.0 {
            return None;
        }
        let sign = den.to_bits() & 0x8000_0000;
        let signed = |x: f32, s: u32| f32::from_bits(x.to_bits() ^ s);
        let abs_den = signed(den, sign);
        let u = signed(r.dot(self.e2), sign);
        let v = signed(r.dot(self.e1), sign ^ 0x8000_0000);
        // NaN fails each comparison, so it rejects.
        if !(u >= 0.0 && v >= 0.0 && u + v <= abs_den) {
            return None;
        }
        let t = signed(self.ng.dot(c), sign) / abs_den;
        (t > tmin && t < tmax).then_some(t)
    }

    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(&self.vertices())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_hit_from_outside_and_inside() {
        let s = Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
        };
        let r = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        assert_eq!(s.intersect(&r, 0.0, f32::INFINITY), Some(4.0));
        let inside = Ray::new(Vec3::ZERO, Vec3::Z);
        assert_eq!(s.intersect(&inside, 0.0, f32::INFINITY), Some(1.0));
        // Orthographic rays see the back-side root too when tmin is -inf.
        assert_eq!(s.intersect(&inside, f32::NEG_INFINITY, f32::INFINITY), Some(-1.0));
        assert_eq!(s.intersect(&r, 0.0, 3.9), None);
    }

    #[test]
    fn ellipsoid_matches_scaled_sphere() {
        let unit = Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
        };
        let m = Affine3A::from_scale(Vec3::new(2.0, 1.0, 1.0));
        let e = Ellipsoid::new(unit, m);
        let r = Ray::new(Vec3::new(-5.0, 0.0, 0.0), Vec3::X);
        assert_eq!(e.intersect(&r, 0.0, f32::INFINITY), Some(3.0));
        assert_eq!(e.bounds.min, Vec3::new(-2.0, -1.0, -1.0));
        let n = e.normal_at(&r, 3.0);
        assert!((n - Vec3::NEG_X).length() < 1e-6);
        // Off-axis normal follows the inverse transpose, not the transform.
        let r2 = Ray::new(Vec3::new(2.0f32.sqrt(), 5.0, 0.0), Vec3::NEG_Y);
        let t = e.intersect(&r2, 0.0, f32::INFINITY).unwrap();
        let n2 = e.normal_at(&r2, t);
        let expect = Vec3::new(0.5f32.sqrt() / 2.0, 0.5f32.sqrt(), 0.0).normalize();
        assert!((n2 - expect).length() < 1e-5, "{n2:?}");
    }

    #[test]
    fn plane_normalises_and_keeps_its_points() {
        let p = Plane::new(Vec3::new(0.0, 2.0, 0.0), -4.0).unwrap();
        assert_eq!(p.normal, Vec3::Y);
        assert_eq!(p.offset, -2.0);
        let r = Ray::new(Vec3::ZERO, Vec3::NEG_Y);
        assert_eq!(p.intersect(&r, 0.0, f32::INFINITY), Some(2.0));
        assert!(Plane::new(Vec3::ZERO, 1.0).is_none());
        let parallel = Ray::new(Vec3::ZERO, Vec3::X);
        assert_eq!(p.intersect(&parallel, 0.0, f32::INFINITY), None);
    }

    #[test]
    fn triangle_hit_and_miss() {
        let t = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y, false);
        assert_eq!(t.normal, Vec3::Z);
        let hit = Ray::new(Vec3::new(0.25, 0.25, 1.0), Vec3::NEG_Z);
        assert_eq!(t.intersect(&hit, 0.0, f32::INFINITY), Some(1.0));
        let miss = Ray::new(Vec3::new(0.75, 0.75, 1.0), Vec3::NEG_Z);
        assert_eq!(t.intersect(&miss, 0.0, f32::INFINITY), None);
        let flipped = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y, true);
        assert_eq!(flipped.normal, Vec3::NEG_Z);
    }
}
