use glam::Vec3;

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
}
