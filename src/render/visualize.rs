//! `-visualize_grid`: the grid's occupied cells drawn as opaque cubes.
//!
//! Each eye ray marches the grid with the same walk the tracer uses and
//! stops in the first cell holding at least one primitive. The cube face is
//! lit by the scene's lights (diffuse, no shadows) with the normal of the
//! cell face the ray crossed to enter that cell.

use super::light::illuminate;
use super::{Frame, Progress, Sample, Scene, pixel_to_plane, render_pixels};
use crate::accel::Grid;
use crate::stats::RayStats;
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridLook {
    /// Every occupied cell in one grey.
    Opaque,
    /// Cells coloured by how many primitives they hold (see [`count_color`]).
    Count,
}

/// The colour ramp of `-visualize_grid_count`: 1 primitive is blue, then
/// cyan, green, yellow, and red for the fullest cell of the grid.
pub fn count_color(count: usize, max: usize) -> Vec3 {
    const STOPS: [Vec3; 5] = [
        Vec3::new(0.1, 0.2, 1.0),
        Vec3::new(0.0, 0.9, 0.9),
        Vec3::new(0.1, 0.9, 0.1),
        Vec3::new(1.0, 0.9, 0.0),
        Vec3::new(1.0, 0.1, 0.0),
    ];
    if max <= 1 {
        return STOPS[0];
    }
    let x = (count.saturating_sub(1) as f32 / (max - 1) as f32).clamp(0.0, 1.0) * 4.0;
    let i = (x.floor() as usize).min(3);
    STOPS[i].lerp(STOPS[i + 1], x - i as f32)
}

pub fn render_grid(
    scene: &Scene,
    grid: &Grid,
    look: GridLook,
    width: u32,
    height: u32,
    progress: &Progress,
) -> (Frame, RayStats) {
    let max = grid.max_cell_count();
    let tmin = scene.camera.tmin();
    render_pixels(width, height, progress, |i, j, stats: &mut RayStats| {
        let (x, y) = pixel_to_plane(i, j, width, height);
        let ray = scene.camera.ray(x, y);
        stats.non_shadow_rays += 1;
        for step in grid.geometry().walk(&ray, tmin, f32::INFINITY) {
            stats.cells_traversed += 1;
            let n = grid.cell_prims(step.cell).len();
            if n == 0 {
                continue;
            }
            let normal = if step.entered_normal == Vec3::ZERO {
                -ray.direction()
            } else {
                step.entered_normal
            };
            let base = match look {
                GridLook::Opaque => Vec3::splat(0.8),
                GridLook::Count => count_color(n, max),
            };
            let p = ray.at(step.t_enter);
            let mut color = scene.ambient * base;
            for light in &scene.lights {
                let lit = illuminate(light, p, (0.5, 0.5));
                color += lit.color * base * normal.dot(lit.to_light).max(0.0);
            }
            return Sample {
                color,
                t: Some(step.t_enter),
                normal,
            };
        }
        Sample {
            color: scene.background,
            t: None,
            normal: Vec3::ZERO,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends() {
        assert_eq!(count_color(1, 10), Vec3::new(0.1, 0.2, 1.0));
        assert_eq!(count_color(10, 10), Vec3::new(1.0, 0.1, 0.0));
        assert_eq!(count_color(3, 1), Vec3::new(0.1, 0.2, 1.0));
    }
}
