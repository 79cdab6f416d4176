//! The recursive tracer: local Phong shading with shadows, then reflection
//! and refraction (docs/scene-format.md, "Shading").

use super::light::{Illumination, illuminate};
use super::material::Materials;
use super::sampling::SampleRng;
use crate::accel::{Accelerator, PACKET, Segment};
use crate::geometry::Ray;
use crate::scene::LightDesc;
use crate::stats::RayStats;
use crate::world::{Hit, World};
use glam::Vec3;

/// How rays are shaded; the course's flags.
#[derive(Clone, Copy, Debug)]
pub struct ShadingOptions {
    pub shadows: bool,
    pub shade_back: bool,
    /// Secondary segments allowed below an eye ray (`-bounces`).
    pub bounces: u32,
    /// Rays whose accumulated weight falls below this are not cast (`-weight`).
    pub min_weight: f32,
    /// Shadow samples per shading point for each area light
    /// (`-light_samples`).
    pub light_samples: u32,
    /// Eye rays traced in packets where the camera's rays share an origin
    /// (`-no_packets` turns it off): the same picture, faster; the counts
    /// of tests differ.
    pub eye_packets: bool,
}

impl Default for ShadingOptions {
    fn default() -> Self {
        ShadingOptions {
            shadows: true,
            shade_back: false,
            bounces: 0,
            min_weight: 0.0,
            light_samples: 1,
            eye_packets: true,
        }
    }
}

/// Everything a ray needs to be shaded; shared read-only by all threads.
pub struct Tracer<'a> {
    pub world: &'a World,
    pub accel: &'a dyn Accelerator,
    pub materials: &'a Materials,
    pub lights: &'a [LightDesc],
    pub ambient: Vec3,
    pub background: Vec3,
    pub options: ShadingOptions,
}

/// Where a secondary ray leaving `p` in direction `dir` starts: pushed off
/// the surface along the normal, to the side the ray leaves from, so it
/// cannot re-hit the surface it leaves. The push grows with the size of the
/// coordinates, since f32 spacing does.
#[inline]
pub fn offset_origin(p: Vec3, normal: Vec3, dir: Vec3) -> Vec3 {
    let eps = 1e-4 * p.abs().max_element().max(1.0);
    let side = if dir.dot(normal) >= 0.0 { 1.0 } else { -1.0 };
    p + (eps * side) * normal
}

/// Mirror direction; independent of which way `normal` faces.
#[inline]
pub fn reflect(d: Vec3, normal: Vec3) -> Vec3 {
    (d - 2.0 * d.dot(normal) * normal).normalize()
}

/// The mirror direction about the shading normal, or about the geometric
/// one where the first would send the ray through the surface it leaves
/// (and for flat surfaces, where the two are the same).
fn reflect_about(d: Vec3, shading: Vec3, geometric: Vec3) -> Vec3 {
    if shading != geometric {
        let r = reflect(d, shading);
        if r.dot(geometric) * d.dot(geometric) < 0.0 {
            return r;
        }
    }
    reflect(d, geometric)
}

/// Refracted direction and the index of the medium it enters, or `None` on
/// total internal reflection. `normal` is the geometric normal: the side test
/// does not depend on `-shade_back`.
pub fn refract(d: Vec3, normal: Vec3, current_ior: f32, material_ior: f32) -> Option<(Vec3, f32)> {
    let entering = d.dot(normal) < 0.0;
    let (n, eta_i, eta_t) = if entering {
        (normal, current_ior, material_ior)
    } else {
        (-normal, material_ior, 1.0)
    };
    let i = -d;
    let eta = eta_i / eta_t;
    let cos = n.dot(i);
    let k = 1.0 - eta * eta * (1.0 - cos * cos);
    if k < 0.0 {
        return None;
    }
    let t = (eta * cos - k.sqrt()) * n - eta * i;
    Some((t.normalize(), eta_t))
}

/// A direction drawn uniformly over the solid angle of the cone of
/// half-angle `half_angle` (radians) around the unit vector `axis`, from
/// two numbers in `[0, 1)`.
pub fn cone_direction(axis: Vec3, half_angle: f32, (u, v): (f32, f32)) -> Vec3 {
    let cos_theta = 1.0 - u * (1.0 - half_angle.cos());
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * v;
    let (a, b) = axis.any_orthonormal_pair();
    (axis * cos_theta + (a * phi.cos() + b * phi.sin()) * sin_theta).normalize()
}

/// Where a secondary ray stands in its tree: how deep, its weight, and the
/// index of refraction of the medium it travels in.
#[derive(Clone, Copy, Debug)]
pub struct Bounce {
    pub depth: u32,
    pub weight: f32,
    pub ior: f32,
}

impl Bounce {
    /// An eye ray's.
    pub const EYE: Bounce = Bounce {
        depth: 0,
        weight: 1.0,
        ior: 1.0,
    };
}

impl Tracer<'_> {
    /// Traces a ray and returns its colour; counts it as a non-shadow ray.
    pub fn trace(&self, ray: &Ray, tmin: f32, at: Bounce, rng: &mut SampleRng, stats: &mut RayStats) -> Vec3 {
        stats.non_shadow_rays += 1;
        match self.accel.intersect(self.world, ray, tmin, f32::INFINITY, stats) {
            Some(hit) => self.shade(ray, &hit, at, rng, stats),
            None => self.background,
        }
    }

    /// The eye ray's trace, also returning its hit for depth and normal
    /// images (one ray at a time: `-no_packets`).
    pub fn trace_eye(
        &self,
        ray: &Ray,
        tmin: f32,
        rng: &mut SampleRng,
        stats: &mut RayStats,
    ) -> (Vec3, Option<(f32, Vec3)>) {
        stats.non_shadow_rays += 1;
        let hit = self.accel.intersect(self.world, ray, tmin, f32::INFINITY, stats);
        self.shade_eye(ray, hit, rng, stats)
    }

    /// [`Tracer::trace_eye`] for up to [`PACKET`] eye rays, their hits
    /// found together ([`crate::accel::Accelerator::intersect_packet`]):
    /// the same colours and hits as one call each. Ray `k`'s whole tree is
    /// counted in `stats[k]`; its count of tests depends on the rays beside
    /// it, so a renderer forms the same packets in any tiling.
    pub fn trace_eye_packet(
        &self,
        rays: &[Ray],
        tmin: f32,
        rngs: &mut [SampleRng],
        stats: &mut [RayStats],
        out: &mut [(Vec3, Option<(f32, Vec3)>)],
    ) {
        let n = rays.len();
        let segs: [Segment; PACKET] = std::array::from_fn(|k| Segment {
            ray: &rays[k.min(n - 1)],
            tmin,
            tmax: f32::INFINITY,
        });
        let mut hits = [None; PACKET];
        self.accel
            .intersect_packet(self.world, &segs[..n], &mut hits[..n], &mut stats[..n]);
        for k in 0..n {
            stats[k].non_shadow_rays += 1;
            out[k] = self.shade_eye(&rays[k], hits[k], &mut rngs[k], &mut stats[k]);
        }
    }

    fn shade_eye(
        &self,
        ray: &Ray,
        hit: Option<Hit>,
        rng: &mut SampleRng,
        stats: &mut RayStats,
    ) -> (Vec3, Option<(f32, Vec3)>) {
        match hit {
            Some(hit) => {
                let normal = self.world.normal_at(&hit, ray);
                (self.shade(ray, &hit, Bounce::EYE, rng, stats), Some((hit.t, normal)))
            }
            None => (self.background, None),
        }
    }

    fn shade(&self, ray: &Ray, hit: &Hit, at: Bounce, rng: &mut SampleRng, stats: &mut RayStats) -> Vec3 {
        let Bounce { depth, weight, ior } = at;
        let p = ray.at(hit.t);
        let d = ray.direction();
        let geometric = self.world.normal_at(hit, ray);
        // Smooth meshes light by the interpolated normal; which side was
        // hit, and where secondary rays start, follow the geometric one.
        let shading = self.world.shading_normal(hit, p, geometric);
        let n = if self.options.shade_back && geometric.dot(d) > 0.0 {
            -shading
        } else {
            shading
        };
        let material = self.world.material_of(hit.prim);
        let surface = self.materials.surface(material, p);
        let view = -d;

        let mut color = self.ambient * surface.diffuse;
        // What one light point sends to `p`: nothing when shadowed, else
        // its diffuse and specular light.
        let direct = |lit: Illumination, stats: &mut RayStats| {
            if self.options.shadows {
                stats.shadow_rays += 1;
                let shadow = Ray::new(offset_origin(p, geometric, lit.to_light), lit.to_light);
                if self.accel.occluded(self.world, &shadow, 0.0, lit.distance, stats) {
                    return None;
                }
            }
            let n_dot_l = n.dot(lit.to_light);
            // Both terms are gated on the light being in front of the
            // surface (the course's OpenGL default).
            (n_dot_l > 0.0).then(|| {
                let h = (lit.to_light + view).normalize_or_zero();
                (
                    lit.color * surface.diffuse * n_dot_l,
                    lit.color * self.materials.specular(material, p, n.dot(h).max(0.0)),
                )
            })
        };
        for light in self.lights {
            if let LightDesc::Quad { .. } = light {
                // The mean over the light's points, spread over this
                // pixel's samples together.
                let n_samples = self.options.light_samples.max(1);
                let points = rng.next_set(n_samples);
                let mut sum = Vec3::ZERO;
                for m in 0..n_samples {
                    let st = points.point(m);
                    if let Some((diffuse, specular)) = direct(illuminate(light, p, st), stats) {
                        sum += diffuse + specular;
                    }
                }
                color += sum / n_samples as f32;
            } else if let Some((diffuse, specular)) = direct(illuminate(light, p, (0.5, 0.5)), stats) {
                color += diffuse;
                color += specular;
            }
        }

        if depth < self.options.bounces {
            if surface.reflective != Vec3::ZERO {
                let w = weight * surface.reflective.length();
                let mirror = reflect_about(d, shading, geometric);
                // A glossy ray that would leave through the surface is
                // dropped: it adds nothing, as a lobe cut by the horizon.
                let r = self.glossy(mirror, geometric, surface.blur, rng);
                if w >= self.options.min_weight
                    && let Some(r) = r
                {
                    let child = Ray::new(offset_origin(p, geometric, r), r);
                    let next = Bounce {
                        depth: depth + 1,
                        weight: w,
                        ior,
                    };
                    color += surface.reflective * self.trace(&child, 0.0, next, rng, stats);
                }
            }
            if surface.transparent != Vec3::ZERO {
                let w = weight * surface.transparent.length();
                if w >= self.options.min_weight
                    && let Some((clear, new_ior)) = self.refract_through(d, shading, geometric, ior, surface)
                    && let Some(t) = self.glossy(clear, geometric, surface.blur, rng)
                {
                    let child = Ray::new(offset_origin(p, geometric, t), t);
                    let next = Bounce {
                        depth: depth + 1,
                        weight: w,
                        ior: new_ior,
                    };
                    color += surface.transparent * self.trace(&child, 0.0, next, rng, stats);
                }
            }
        }
        color
    }

    /// The refracted direction about the shading normal, or about the
    /// geometric one where the first would not cross the surface.
    fn refract_through(
        &self,
        d: Vec3,
        shading: Vec3,
        geometric: Vec3,
        ior: f32,
        surface: super::material::Surface,
    ) -> Option<(Vec3, f32)> {
        let crosses = |t: Vec3| t.dot(geometric) * d.dot(geometric) > 0.0;
        match refract(d, shading, ior, surface.index_of_refraction) {
            Some((t, new_ior)) if shading == geometric || crosses(t) => Some((t, new_ior)),
            _ => refract(d, geometric, ior, surface.index_of_refraction),
        }
    }

    /// The direction a secondary ray takes around the perfect one: itself
    /// for `blur` 0 (no random numbers used), else drawn from the cone,
    /// `None` where the drawn direction crosses to the other side of the
    /// surface than `perfect`.
    fn glossy(&self, perfect: Vec3, normal: Vec3, blur: f32, rng: &mut SampleRng) -> Option<Vec3> {
        if blur == 0.0 {
            return Some(perfect);
        }
        let dir = cone_direction(perfect, blur, rng.next2());
        (dir.dot(normal) * perfect.dot(normal) > 0.0).then_some(dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refraction_with_equal_indices_goes_straight() {
        let d = Vec3::new(1.0, -1.0, 0.0).normalize();
        let (t, ior) = refract(d, Vec3::Y, 1.0, 1.0).unwrap();
        assert!((t - d).length() < 1e-6);
        assert_eq!(ior, 1.0);
    }

    #[test]
    fn total_internal_reflection_inside_dense_glass() {
        // Leaving glass of index 2 at 45 degrees: sin = 1.41 > 1.
        let d = Vec3::new(1.0, 1.0, 0.0).normalize();
        assert!(refract(d, Vec3::Y, 2.0, 2.0).is_none());
        // Snell's law when entering.
        let d = Vec3::new(1.0, -1.0, 0.0).normalize();
        let (t, ior) = refract(d, Vec3::Y, 1.0, 1.5).unwrap();
        assert_eq!(ior, 1.5);
        assert!((t.x - (0.5f32.sqrt() / 1.5)).abs() < 1e-6);
    }

    #[test]
    fn cone_directions_fill_the_cone_uniformly() {
        let axis = Vec3::new(1.0, 2.0, -0.5).normalize();
        let half = 20f32.to_radians();
        let n = 64;
        let (mut inner, mut mean) = (0, Vec3::ZERO);
        for a in 0..n {
            for b in 0..n {
                let uv = ((a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32);
                let d = cone_direction(axis, half, uv);
                assert!((d.length() - 1.0).abs() < 1e-5);
                let angle = d.dot(axis).clamp(-1.0, 1.0).acos();
                assert!(angle <= half + 1e-4, "{angle}");
                // Uniform in solid angle: the inner cone whose cap has half
                // the area holds half the directions.
                let half_cap = (1.0 - 0.5 * (1.0 - half.cos())).acos();
                inner += (angle < half_cap) as u32;
                mean += d;
            }
        }
        assert!((inner as f32 / (n * n) as f32 - 0.5).abs() < 0.02, "{inner}");
        assert!(mean.normalize().dot(axis) > 0.9999);
        assert!((cone_direction(axis, 0.0, (0.3, 0.7)) - axis).length() < 1e-6);
    }

    #[test]
    fn offset_goes_to_the_leaving_side() {
        let p = Vec3::ZERO;
        assert!(offset_origin(p, Vec3::Y, Vec3::new(0.0, 1.0, 1.0)).y > 0.0);
        assert!(offset_origin(p, Vec3::Y, Vec3::new(0.0, -1.0, 1.0)).y < 0.0);
        let r = reflect(Vec3::new(1.0, -1.0, 0.0).normalize(), Vec3::NEG_Y);
        assert!((r - Vec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-6);
    }
}
