//! Phong materials and solid textures (docs/scene-format.md, "Materials").
//!
//! A texture blends two earlier materials with a weight `w` in [0, 1] that
//! depends on the hit point: the result is `w * first + (1 - w) * second`.
//! Choices where the course is silent (see the README): Noise and Marble
//! clamp their value to [0, 1]; Wood rings go around the texture-space y
//! axis; reflective and transparent colours blend with the same weight, and
//! the index of refraction and the glossy blur come from the part with the
//! larger weight.

use super::noise::octave_noise;
use crate::scene::{MaterialDesc, NoiseKind, PhongDesc};
use glam::Vec3;

/// The blended, position-dependent parameters of a surface point, except the
/// specular lobe (exponents do not blend linearly; see [`Materials::specular`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    pub diffuse: Vec3,
    pub reflective: Vec3,
    pub transparent: Vec3,
    pub index_of_refraction: f32,
    /// Glossy cone half-angle, in radians.
    pub blur: f32,
}

impl Surface {
    fn of(p: &PhongDesc) -> Self {
        Surface {
            diffuse: p.diffuse,
            reflective: p.reflective,
            transparent: p.transparent,
            index_of_refraction: p.index_of_refraction,
            blur: p.blur.to_radians(),
        }
    }
}

#[derive(Clone, Debug)]
pub struct Materials {
    list: Vec<MaterialDesc>,
}

impl Materials {
    pub fn new(list: Vec<MaterialDesc>) -> Self {
        Materials { list }
    }

    /// For a texture: its two parts and the weight of the first at `p`.
    fn blend(&self, m: usize, p: Vec3) -> Option<(usize, usize, f32)> {
        match self.list[m] {
            MaterialDesc::Phong(_) => None,
            MaterialDesc::Checkerboard {
                texture_from_world,
                first,
                second,
            } => {
                let q = texture_from_world.transform_point3(p);
                let s = q.x.floor() as i64 + q.y.floor() as i64 + q.z.floor() as i64;
                Some((first, second, if s.rem_euclid(2) == 0 { 1.0 } else { 0.0 }))
            }
            MaterialDesc::Noise {
                kind,
                texture_from_world,
                first,
                second,
                octaves,
                frequency,
                amplitude,
            } => {
                let q = texture_from_world.transform_point3(p).as_dvec3();
                let n = octave_noise(q.to_array(), octaves);
                let (f, a) = (frequency as f64, amplitude as f64);
                let value = match kind {
                    NoiseKind::Noise => n,
                    NoiseKind::Marble => (f * q.x + a * n).sin(),
                    NoiseKind::Wood => (f * (q.x * q.x + q.z * q.z).sqrt() + a * n).sin(),
                };
                Some((first, second, value.clamp(0.0, 1.0) as f32))
            }
        }
    }

    pub fn surface(&self, m: usize, p: Vec3) -> Surface {
        match self.blend(m, p) {
            None => match &self.list[m] {
                MaterialDesc::Phong(ph) => Surface::of(ph),
                _ => unreachable!("blend() is None only for Phong materials"),
            },
            Some((a, _, w)) if w >= 1.0 => self.surface(a, p),
            Some((_, b, w)) if w <= 0.0 => self.surface(b, p),
            Some((a, b, w)) => {
                let (sa, sb) = (self.surface(a, p), self.surface(b, p));
                Surface {
                    diffuse: sa.diffuse * w + sb.diffuse * (1.0 - w),
                    reflective: sa.reflective * w + sb.reflective * (1.0 - w),
                    transparent: sa.transparent * w + sb.transparent * (1.0 - w),
                    index_of_refraction: if w >= 0.5 {
                        sa.index_of_refraction
                    } else {
                        sb.index_of_refraction
                    },
                    blur: if w >= 0.5 { sa.blur } else { sb.blur },
                }
            }
        }
    }

    /// The specular factor `k_s * (N.H)^e` at `p`, blended per part so that
    /// parts with different exponents keep their own highlights.
    pub fn specular(&self, m: usize, p: Vec3, n_dot_h: f32) -> Vec3 {
        match self.blend(m, p) {
            None => match &self.list[m] {
                MaterialDesc::Phong(ph) if ph.specular != Vec3::ZERO => ph.specular * n_dot_h.powf(ph.exponent),
                _ => Vec3::ZERO,
            },
            Some((a, _, w)) if w >= 1.0 => self.specular(a, p, n_dot_h),
            Some((_, b, w)) if w <= 0.0 => self.specular(b, p, n_dot_h),
            Some((a, b, w)) => self.specular(a, p, n_dot_h) * w + self.specular(b, p, n_dot_h) * (1.0 - w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Mat4;

    fn phong(diffuse: Vec3) -> MaterialDesc {
        MaterialDesc::Phong(PhongDesc {
            diffuse,
            ..Default::default()
        })
    }

    #[test]
    fn checkerboard_uses_floor_parity_across_zero() {
        let m = Materials::new(vec![
            phong(Vec3::X),
            phong(Vec3::Y),
            MaterialDesc::Checkerboard {
                texture_from_world: Mat4::IDENTITY,
                first: 0,
                second: 1,
            },
        ]);
        assert_eq!(m.surface(2, Vec3::new(0.5, 0.5, 0.5)).diffuse, Vec3::X);
        assert_eq!(m.surface(2, Vec3::new(-0.5, 0.5, 0.5)).diffuse, Vec3::Y);
        assert_eq!(m.surface(2, Vec3::new(-0.5, -0.5, 0.5)).diffuse, Vec3::X);
        assert_eq!(m.surface(2, Vec3::new(1.5, 0.5, 0.5)).diffuse, Vec3::Y);
    }

    #[test]
    fn marble_blends_between_parts() {
        let m = Materials::new(vec![
            phong(Vec3::ONE),
            phong(Vec3::ZERO),
            MaterialDesc::Noise {
                kind: NoiseKind::Marble,
                texture_from_world: Mat4::IDENTITY,
                first: 0,
                second: 1,
                octaves: 0,
                frequency: 1.0,
                amplitude: 1.0,
            },
        ]);
        // With no octaves marble is sin(x), clamped.
        let d = m.surface(2, Vec3::new(0.5, 0.0, 0.0)).diffuse;
        assert!((d.x - 0.5f32.sin()).abs() < 1e-6);
        assert_eq!(m.surface(2, Vec3::new(-0.5, 0.0, 0.0)).diffuse, Vec3::ZERO);
    }
}
