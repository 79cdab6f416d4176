//! Directional and point lights (docs/scene-format.md, "Lights").

use crate::scene::LightDesc;
use glam::Vec3;

/// What a light sends to one point: unit direction towards the light, the
/// colour after attenuation, and the distance (infinite for directional).
#[derive(Clone, Copy, Debug)]
pub struct Illumination {
    pub to_light: Vec3,
    pub color: Vec3,
    pub distance: f32,
}

/// What `light` sends to `p`; an area light from its point at `(s, t)` of
/// its parallelogram.
pub fn illuminate(light: &LightDesc, p: Vec3, (s, t): (f32, f32)) -> Illumination {
    match *light {
        LightDesc::Quad {
            corner,
            edge1,
            edge2,
            color,
            attenuation,
        } => {
            let position = corner + s * edge1 + t * edge2;
            illuminate(
                &LightDesc::Point {
                    position,
                    color,
                    attenuation,
                },
                p,
                (s, t),
            )
        }
        LightDesc::Directional { direction, color } => Illumination {
            to_light: -direction,
            color,
            distance: f32::INFINITY,
        },
        LightDesc::Point {
            position,
            color,
            attenuation,
        } => {
            let offset = position - p;
            let d = offset.length();
            let denom = attenuation.x + attenuation.y * d + attenuation.z * d * d;
            // A non-positive falloff means no light, as the course clamps it.
            let factor = if denom > 0.0 { 1.0 / denom } else { 0.0 };
            Illumination {
                to_light: offset.normalize_or_zero(),
                color: color * factor,
                distance: d,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_attenuates() {
        let light = LightDesc::Point {
            position: Vec3::new(0.0, 4.0, 0.0),
            color: Vec3::ONE,
            attenuation: Vec3::new(0.0, 0.5, 0.25),
        };
        let i = illuminate(&light, Vec3::ZERO, (0.5, 0.5));
        assert_eq!(i.to_light, Vec3::Y);
        assert_eq!(i.distance, 4.0);
        assert!((i.color - Vec3::splat(1.0 / 6.0)).length() < 1e-6);
    }

    #[test]
    fn directional_light_points_back() {
        let light = LightDesc::Directional {
            direction: Vec3::NEG_Y,
            color: Vec3::ONE,
        };
        let i = illuminate(&light, Vec3::new(5.0, 5.0, 5.0), (0.5, 0.5));
        assert_eq!(i.to_light, Vec3::Y);
        assert!(i.distance.is_infinite());
    }
}
