//! `-visualize_grid`: the grid's occupied cells drawn as opaque cubes.
//!
//! Each eye ray marches the grid with the same walk the tracer uses and
//! stops in the first cell holding at least one primitive. The cube face is
//! lit by the scene's lights (diffuse, no shadows) with the normal of the
//! cell face the ray crossed to enter that cell.

use super::light::illuminate;
use super::{Frame, Progress, Sample, Scene, pixel_to_plane, render_pixels};
use crate::accel::Grid;
use crate::image::from_byte;
use crate::image::heatmap::{round_scale, viridis};
use crate::stats::RayStats;
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridLook {
    /// Every occupied cell in one grey.
    Opaque,
    /// Cells coloured by how many primitives they hold (see [`count_color`]).
    Count,
}

/// The colour of a cell holding `count` primitives in `-visualize_grid_count`:
/// the cost images' viridis map, on the scale [`crate::image::heatmap::round_scale`]
/// gives the fullest cell's count, so the picture's legend reads it.
pub fn count_color(count: usize, max: usize) -> Vec3 {
    let (top, _) = round_scale(max as f64);
    Vec3::from(viridis(count as f64, top).map(from_byte))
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
            let color = match look {
                GridLook::Opaque => {
                    let mut color = scene.ambient * base;
                    for light in &scene.lights {
                        let lit = illuminate(light, p, (0.5, 0.5));
                        color += lit.color * base * normal.dot(lit.to_light).max(0.0);
                    }
                    color
                }
                // The map's colours stay readable against the legend: faces
                // are told apart by a mild shading toward the viewer only.
                GridLook::Count => base * (0.8 + 0.2 * normal.dot(-ray.direction()).abs()),
            };
            return Sample {
                color,
                t: Some(step.t_enter),
                normal,
            };
        }
        Sample {
            // Behind counted cells a neutral grey, which no count's colour is.
            color: match look {
                GridLook::Opaque => scene.background,
                GridLook::Count => Vec3::splat(0.5),
            },
            t: None,
            normal: Vec3::ZERO,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_take_the_cost_images_scale() {
        // The fullest of 37 primitives: a scale to 50, so 37 sits at 0.74.
        assert_eq!(count_color(37, 37), Vec3::from(viridis(37.0, 50.0).map(from_byte)));
        assert_eq!(count_color(0, 37), Vec3::from(viridis(0.0, 50.0).map(from_byte)));
        assert_ne!(count_color(5, 37), count_color(30, 37));
    }
}
