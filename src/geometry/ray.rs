use glam::{Vec3, Vec3A};

/// A ray `origin + t * direction`.
///
/// The direction is not required to be unit length; eye, shadow and
/// secondary rays built by the renderer are normalised so that `t` is a
/// distance, but intersection routines never assume it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub direction: Vec3,
}

impl Ray {
    pub fn new(origin: Vec3, direction: Vec3) -> Self {
        Ray { origin, direction }
    }

    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.direction
    }

    /// `1 / d` per axis of the direction, 0 where `d` is (slab tests never
    /// divide by those axes). Made once per ray, it serves the box clip, the
    /// grid walk's setup at every level and the BVH's box tests.
    #[inline(always)]
    pub fn inverse_direction(&self) -> [f32; 3] {
        reciprocal(self.direction)
    }
}

/// `1 / d` per component, 0 where `d` is (see [`Ray::inverse_direction`]).
/// Three lanes at once; lane by lane the same IEEE division, so the same
/// bits as `if c == 0.0 { 0.0 } else { 1.0 / c }` (a BVH property test
/// holds it to that).
#[inline(always)]
pub fn reciprocal(d: Vec3) -> [f32; 3] {
    let d = Vec3A::from(d);
    Vec3A::select(d.cmpeq(Vec3A::ZERO), Vec3A::ZERO, Vec3A::ONE / d).to_array()
}
