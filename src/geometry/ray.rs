use glam::{Vec3, Vec3A};

/// A ray `origin + t * direction`.
///
/// The direction is not required to be unit length; eye, shadow and
/// secondary rays built by the renderer are normalised so that `t` is a
/// distance, but intersection routines never assume it.
///
/// Both vectors are 16-byte SIMD values (`Vec3A`, the fourth lane unused),
/// so a ray is written as two whole 16-byte words, and the structures'
/// per-ray setup reads it the same way ([`Ray::read_whole`]). A caller
/// builds a ray just before it asks for a hit, and a read that does not
/// match one of the caller's stores (a `Vec3` is written as 8 and 4 bytes;
/// the setup read 8 bytes across two of them) cannot take its data from
/// the store buffer: it waits for the stores to reach the cache, at the
/// head of the ray's chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3A,
    pub direction: Vec3A,
}

impl Ray {
    #[inline]
    pub fn new(origin: Vec3, direction: Vec3) -> Self {
        Ray {
            origin: origin.into(),
            direction: direction.into(),
        }
    }

    pub fn at(&self, t: f32) -> Vec3 {
        (self.origin + t * self.direction).into()
    }

    /// The ray read as its two whole 16-byte words, once: see the type's
    /// doc. Volatile, so that the compiler reads no lane of either word
    /// from memory again on its own (a narrower read of a word just
    /// stored cannot be forwarded either).
    #[inline(always)]
    pub fn read_whole(&self) -> Ray {
        // SAFETY: reads of two valid, aligned `Vec3A`s.
        unsafe {
            Ray {
                origin: std::ptr::read_volatile(&self.origin),
                direction: std::ptr::read_volatile(&self.direction),
            }
        }
    }

    /// The origin as a plain vector.
    #[inline(always)]
    pub fn origin(&self) -> Vec3 {
        self.origin.into()
    }

    /// The direction as a plain vector.
    #[inline(always)]
    pub fn direction(&self) -> Vec3 {
        self.direction.into()
    }

    /// `1 / d` per axis of the direction, 0 where `d` is (slab tests never
    /// divide by those axes). Made once per ray, it serves the box clip, the
    /// grid walk's setup at every level and the BVH's box tests.
    #[inline(always)]
    pub fn inverse_direction(&self) -> [f32; 3] {
        reciprocal(self.direction())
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
