use super::Ray;
use glam::Vec3;

/// An axis-aligned box. The empty box has `min > max` on every axis so that
/// growing it by any point gives that point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    pub fn new(min: Vec3, max: Vec3) -> Self {
        Aabb { min, max }
    }

    pub fn from_points(points: &[Vec3]) -> Self {
        points.iter().fold(Self::EMPTY, |b, &p| b.grow(p))
    }

    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    pub fn grow(self, p: Vec3) -> Self {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    pub fn union(self, other: Aabb) -> Self {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The box grown by `pad` on every side.
    pub fn padded(&self, pad: Vec3) -> Self {
        Aabb {
            min: self.min - pad,
            max: self.max + pad,
        }
    }

    /// The box grown by a few ulps of its largest coordinates, so that every
    /// point a primitive's intersection test can return (computed with
    /// rounding) lies inside it.
    pub fn padded_for_rounding(&self) -> Self {
        self.padded(self.min.abs().max(self.max.abs()) * (4.0 * f32::EPSILON))
    }

    /// Whether this box covers at least half of `region` along two axes or
    /// more: a floor or a wall of it rather than something standing in it.
    pub fn spans(&self, region: &Aabb) -> bool {
        let covered = self.max.min(region.max) - self.min.max(region.min);
        let half = region.extent() * 0.5;
        (0..3).filter(|&a| covered[a] >= half[a]).count() >= 2
    }

    /// The parameter interval `[t_enter, t_exit]` over which the ray is inside
    /// the box, clipped to `[tmin, tmax]`, or `None` if it is empty.
    ///
    /// Zero direction components are handled without NaN: such an axis either
    /// contains the origin (no constraint) or excludes the ray entirely.
    pub fn clip(&self, ray: &Ray, tmin: f32, tmax: f32) -> Option<(f32, f32)> {
        self.clip_inverse(ray, &ray.inverse_direction(), tmin, tmax)
    }

    /// [`Aabb::clip`] with the ray's [`Ray::inverse_direction`] made by the
    /// caller, who needs it again (the grid walk).
    #[inline(always)]
    pub fn clip_inverse(&self, ray: &Ray, inv_dir: &[f32; 3], tmin: f32, tmax: f32) -> Option<(f32, f32)> {
        let mut t0 = tmin;
        let mut t1 = tmax;
        #[allow(clippy::needless_range_loop)] // ray, box and reciprocal share the axis
        for axis in 0..3 {
            let o = ray.origin[axis];
            let (lo, hi) = (self.min[axis], self.max[axis]);
            if ray.direction[axis] == 0.0 {
                if o < lo || o > hi {
                    return None;
                }
                continue;
            }
            let inv = inv_dir[axis];
            let mut ta = (lo - o) * inv;
            let mut tb = (hi - o) * inv;
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            // Plain compares (one maxss/minss each): with d != 0 and finite
            // inputs no NaN arises, and f32::max's NaN rules would only add
            // work to the grid's per-ray path.
            t0 = if ta > t0 { ta } else { t0 };
            t1 = if tb < t1 { tb } else { t1 };
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }

    /// The 8 corners, for bounding transformed boxes.
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_handles_axis_parallel_rays() {
        let b = Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0));
        let inside = Ray::new(Vec3::new(-5.0, 0.0, 0.0), Vec3::X);
        assert_eq!(b.clip(&inside, f32::NEG_INFINITY, f32::INFINITY), Some((4.0, 6.0)));
        let outside = Ray::new(Vec3::new(-5.0, 2.0, 0.0), Vec3::X);
        assert_eq!(b.clip(&outside, f32::NEG_INFINITY, f32::INFINITY), None);
        let behind = Ray::new(Vec3::new(5.0, 0.0, 0.0), Vec3::X);
        assert_eq!(b.clip(&behind, 0.0, f32::INFINITY), None);
    }

    #[test]
    fn empty_box_grows_to_a_point() {
        let p = Vec3::new(1.0, 2.0, 3.0);
        let b = Aabb::EMPTY.grow(p);
        assert!(!b.is_empty());
        assert_eq!(b.min, p);
        assert_eq!(b.max, p);
        assert!(Aabb::EMPTY.is_empty());
    }

    #[test]
    fn floors_and_walls_span_a_room_and_furniture_does_not() {
        let room = Aabb::new(Vec3::new(-10.0, 0.0, -10.0), Vec3::new(10.0, 5.0, 10.0));
        let floor = Aabb::new(Vec3::new(-10.0, 0.0, -10.0), Vec3::new(10.0, 0.0, 10.0));
        let half_wall = Aabb::new(Vec3::new(0.0, 0.0, -10.0), Vec3::new(0.0, 2.5, 10.0));
        let chair = Aabb::new(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 3.0, 1.0));
        // Half the room along x only: one axis is not enough.
        let beam = Aabb::new(Vec3::new(-5.0, 4.0, 0.0), Vec3::new(5.0, 4.1, 0.1));
        assert!(floor.spans(&room) && half_wall.spans(&room) && room.spans(&room));
        assert!(!chair.spans(&room) && !beam.spans(&room));
        // Just under half along the second axis.
        let short = Aabb::new(Vec3::new(0.0, 0.0, -10.0), Vec3::new(0.0, 2.49, 10.0));
        assert!(!short.spans(&room));
    }
}
