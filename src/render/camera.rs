//! Orthographic and perspective cameras (docs/scene-format.md, "The top level").

use crate::geometry::Ray;
use crate::scene::CameraDesc;
use glam::Vec3;

/// A camera with an orthonormal basis. `direction` is normalised and `up`
/// re-orthogonalised as the course asks: horizontal = direction x up, then
/// up = horizontal x direction.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    center: Vec3,
    direction: Vec3,
    horizontal: Vec3,
    up: Vec3,
    projection: Projection,
}

#[derive(Clone, Copy, Debug)]
enum Projection {
    /// World-space side of the image plane along the image's larger side.
    Orthographic { size: f32 },
    /// tan(angle / 2), the angle spanning the image's larger side; a thin
    /// lens's radius (0 for a pinhole) and focus distance.
    Perspective {
        tan_half: f32,
        lens_radius: f32,
        focus_distance: f32,
    },
}

impl Camera {
    pub fn new(desc: &CameraDesc) -> Self {
        let (center, direction, up, projection) = match *desc {
            CameraDesc::Orthographic {
                center,
                direction,
                up,
                size,
            } => (center, direction, up, Projection::Orthographic { size }),
            CameraDesc::Perspective {
                center,
                direction,
                up,
                angle,
                lens_radius,
                focus_distance,
            } => (
                center,
                direction,
                up,
                Projection::Perspective {
                    tan_half: (angle / 2.0).tan(),
                    lens_radius,
                    focus_distance,
                },
            ),
        };
        let direction = direction.normalize();
        let horizontal = direction.cross(up).normalize();
        let up = horizontal.cross(direction);
        Camera {
            center,
            direction,
            horizontal,
            up,
            projection,
        }
    }

    /// True when every eye ray leaves one point (the perspective camera's
    /// centre), bit for bit: a packet of its eye rays then has one origin,
    /// and the BVH's frustum test one difference per face.
    pub fn rays_share_origin(&self) -> bool {
        matches!(self.projection, Projection::Perspective { lens_radius, .. } if lens_radius == 0.0)
    }

    /// Whether eye rays leave from a lens, each needing a point of it.
    pub fn has_lens(&self) -> bool {
        matches!(self.projection, Projection::Perspective { lens_radius, .. } if lens_radius > 0.0)
    }

    /// The eye ray through `(x, y)` (as [`Camera::ray`]) from the lens
    /// point `uv` (two numbers in `[0, 1)`, mapped uniformly onto the lens
    /// disc), aimed at where the pinhole ray meets the plane in focus. A
    /// pinhole camera ignores `uv`.
    pub fn lens_ray(&self, x: f32, y: f32, (u, v): (f32, f32)) -> Ray {
        let pinhole = self.ray(x, y);
        let Projection::Perspective {
            lens_radius,
            focus_distance,
            ..
        } = self.projection
        else {
            return pinhole;
        };
        if lens_radius == 0.0 {
            return pinhole;
        }
        let d = pinhole.direction();
        let focus = self.center + d * (focus_distance / d.dot(self.direction));
        // Uniform over the disc: the radius as the square root.
        let (r, phi) = (lens_radius * u.sqrt(), std::f32::consts::TAU * v);
        let origin = self.center + (r * phi.cos()) * self.horizontal + (r * phi.sin()) * self.up;
        Ray::new(origin, (focus - origin).normalize())
    }

    /// The smallest `t` an eye ray accepts: orthographic rays come from
    /// infinity (the course's rule), perspective rays start at the eye.
    pub fn tmin(&self) -> f32 {
        match self.projection {
            Projection::Orthographic { .. } => f32::NEG_INFINITY,
            Projection::Perspective { .. } => 0.0,
        }
    }

    /// The eye ray through image-plane point `(x, y)`, where the image's
    /// larger side spans `[-0.5, 0.5]` and y points up. Keeping the scale of
    /// the larger side for both axes keeps pixels square: a 400x200 image is
    /// the middle band of the 400x400 one.
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        match self.projection {
            Projection::Orthographic { size } => Ray::new(
                self.center + (x * size) * self.horizontal + (y * size) * self.up,
                self.direction,
            ),
            Projection::Perspective { tan_half, .. } => {
                let d = self.direction + (2.0 * x * tan_half) * self.horizontal + (2.0 * y * tan_half) * self.up;
                Ray::new(self.center, d.normalize())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_is_reorthogonalised() {
        let cam = Camera::new(&CameraDesc::Perspective {
            center: Vec3::ZERO,
            direction: Vec3::new(0.0, 0.0, -2.0),
            up: Vec3::new(0.0, 1.0, 1.0),
            angle: 90f32.to_radians(),
            lens_radius: 0.0,
            focus_distance: 1.0,
        });
        assert!((cam.up - Vec3::Y).length() < 1e-6);
        assert!((cam.horizontal - Vec3::X).length() < 1e-6);
        // The image corner at x = 0.5 is 45 degrees off axis.
        let r = cam.ray(0.5, 0.0);
        assert!((r.direction() - Vec3::new(1.0, 0.0, -1.0).normalize()).length() < 1e-6);
        assert_eq!(cam.tmin(), 0.0);
        // Every eye ray leaves the centre, bit for bit (what gives a
        // packet of them one origin).
        assert!(cam.rays_share_origin());
        assert_eq!(cam.ray(0.3, -0.2).origin, cam.ray(-0.1, 0.4).origin);
    }

    #[test]
    fn orthographic_rays_are_parallel_and_offset() {
        let cam = Camera::new(&CameraDesc::Orthographic {
            center: Vec3::new(0.0, 0.0, 10.0),
            direction: Vec3::NEG_Z,
            up: Vec3::Y,
            size: 4.0,
        });
        let r = cam.ray(0.5, -0.25);
        assert_eq!(r.direction(), Vec3::NEG_Z);
        assert!((r.origin() - Vec3::new(2.0, -1.0, 10.0)).length() < 1e-6);
        assert_eq!(cam.tmin(), f32::NEG_INFINITY);
        assert!(!cam.rays_share_origin());
    }
}
