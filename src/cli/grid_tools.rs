//! Subcommands that show the grid itself: `voxels` prints the occupancy of
//! each z slice, `march` prints the cells a ray visits.

use super::args::{GridSpec, parse_render_args};
use super::flags::{FlagReader, did_you_mean};
use super::render_cmd::RenderJob;
use crate::accel::grid::{GridGeometry, auto_resolution, rasterize_occupancy};
use crate::error::{Error, Result};
use crate::geometry::{Aabb, Ray};
use glam::Vec3;
use std::fmt::Write;

/// `gridtrace voxels -input scene.txt -grid 4 4 4`.
pub fn run_voxels(words: &[String]) -> Result<()> {
    let args = parse_render_args(words)?;
    let grid = args.grid;
    let job = RenderJob::from_args(args)?;
    let scene = job.load_scene()?;
    let cells = match grid {
        Some(GridSpec::Cells(c)) => c,
        Some(GridSpec::Auto) => auto_resolution(&scene.world),
        None => return Err(Error::Usage("voxels needs -grid nx ny nz".into())),
    };
    let (g, opaque) = rasterize_occupancy(&scene.world, cells)?;
    print!("{}", format_voxels(&g, &opaque));
    Ok(())
}

/// One block per z slice, rows from the top (y = ny - 1) down, `#` for an
/// opaque cell and `.` for an empty one.
pub fn format_voxels(g: &GridGeometry, opaque: &[bool]) -> String {
    let [nx, ny, nz] = g.cells;
    let (b, s) = (g.bounds, g.cell_size);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "grid {nx}x{ny}x{nz} over ({:.3} {:.3} {:.3}) -> ({:.3} {:.3} {:.3}); {} of {} cells opaque",
        b.min.x,
        b.min.y,
        b.min.z,
        b.max.x,
        b.max.y,
        b.max.z,
        opaque.iter().filter(|&&o| o).count(),
        opaque.len()
    );
    for k in 0..nz {
        let z0 = b.min.z + k as f32 * s.z;
        let _ = writeln!(out, "z slice {k} ({:.3} .. {:.3}):", z0, z0 + s.z);
        for j in (0..ny).rev() {
            let row: String = (0..nx)
                .map(|i| if opaque[g.linear([i, j, k])] { '#' } else { '.' })
                .collect();
            let _ = writeln!(out, "  {row}");
        }
    }
    out
}

/// `gridtrace march --bounds ... --cells ... --origin ... --direction ...`.
pub fn run_march(words: &[String]) -> Result<()> {
    let mut bounds = None;
    let mut cells = None;
    let mut origin = None;
    let mut direction = None;
    let mut tmin = 0.0f32;
    let mut flags = FlagReader::new(words);
    while let Some((w, name)) = flags.next_word() {
        match name.as_deref() {
            Some("bounds") => {
                let v = flags.floats::<6>("X0 Y0 Z0 X1 Y1 Z1")?;
                bounds = Some(Aabb::new(Vec3::new(v[0], v[1], v[2]), Vec3::new(v[3], v[4], v[5])));
            }
            Some("cells") => {
                let mut c = [0; 3];
                for n in &mut c {
                    *n = flags.uint("NX NY NZ", 1, 4096)?;
                }
                cells = Some(c);
            }
            Some("origin") => origin = Some(Vec3::from_array(flags.floats::<3>("X Y Z")?)),
            Some("direction") => direction = Some(Vec3::from_array(flags.floats::<3>("X Y Z")?)),
            Some("tmin") => tmin = flags.float("a distance")?,
            _ => {
                let hint = did_you_mean(
                    name.as_deref().unwrap_or(w),
                    &["bounds", "cells", "origin", "direction", "tmin"],
                );
                return Err(Error::Usage(format!("march: unknown argument `{w}`{hint}")));
            }
        }
    }
    let need = |what: &str| Error::Usage(format!("march needs {what}"));
    let bounds = bounds.ok_or_else(|| need("--bounds X0 Y0 Z0 X1 Y1 Z1"))?;
    if !(bounds.min.cmplt(bounds.max).all()) {
        return Err(Error::Usage("--bounds: each minimum must be below its maximum".into()));
    }
    let cells = cells.ok_or_else(|| need("--cells NX NY NZ"))?;
    let origin = origin.ok_or_else(|| need("--origin X Y Z"))?;
    let direction = direction.ok_or_else(|| need("--direction X Y Z"))?;
    if direction == Vec3::ZERO {
        return Err(Error::Usage("--direction must not be zero".into()));
    }
    let g = GridGeometry::new(bounds, cells);
    print!("{}", format_march(&g, &Ray::new(origin, direction), tmin));
    Ok(())
}

/// `i j k t_enter t_exit nx ny nz` per visited cell; `t` is in units of the
/// given (not normalised) direction.
pub fn format_march(g: &GridGeometry, ray: &Ray, tmin: f32) -> String {
    let mut out = String::new();
    for s in g.walk(ray, tmin, f32::INFINITY) {
        let n = s.entered_normal;
        let _ = writeln!(
            out,
            "{} {} {} {:.4} {:.4} {} {} {}",
            s.cell[0], s.cell[1], s.cell[2], s.t_enter, s.t_exit, n.x as i32, n.y as i32, n.z as i32
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn course_grid() -> GridGeometry {
        GridGeometry::new(Aabb::new(Vec3::splat(-2.0), Vec3::splat(2.0)), [4, 4, 4])
    }

    fn march(o: [f32; 3], d: [f32; 3]) -> String {
        format_march(&course_grid(), &Ray::new(Vec3::from(o), Vec3::from(d)), 0.0)
    }

    #[test]
    fn origin_inside_the_grid() {
        assert_eq!(
            march([0.5, 0.5, 0.5], [1.0, 0.0, 0.0]),
            "2 2 2 0.0000 0.5000 0 0 0\n3 2 2 0.5000 1.5000 -1 0 0\n"
        );
        assert_eq!(
            march([0.5, 0.5, 0.5], [0.0, 0.0, -1.0]),
            "2 2 2 0.0000 0.5000 0 0 0\n2 2 1 0.5000 1.5000 0 0 1\n2 2 0 1.5000 2.5000 0 0 1\n"
        );
    }

    #[test]
    fn origin_outside_along_x() {
        assert_eq!(
            march([-2.5, 0.5, 0.5], [1.0, 0.0, 0.0]),
            "0 2 2 0.5000 1.5000 -1 0 0\n1 2 2 1.5000 2.5000 -1 0 0\n\
             2 2 2 2.5000 3.5000 -1 0 0\n3 2 2 3.5000 4.5000 -1 0 0\n"
        );
        // Pointing away: a miss visits nothing.
        assert_eq!(march([-2.5, 0.5, 0.5], [-1.0, 0.0, 0.0]), "");
    }

    #[test]
    fn two_dimensional_walk() {
        // x = -3 + 5t, y = -2 + 2t: enters through x = -2 at t = 0.2; x
        // crossings at 0.4, 0.6, 0.8; y crossing at 0.5; leaves at t = 1.
        assert_eq!(
            march([-3.0, -2.0, 0.5], [5.0, 2.0, 0.0]),
            "0 0 2 0.2000 0.4000 -1 0 0\n1 0 2 0.4000 0.5000 -1 0 0\n1 1 2 0.5000 0.6000 0 -1 0\n\
             2 1 2 0.6000 0.8000 -1 0 0\n3 1 2 0.8000 1.0000 -1 0 0\n"
        );
        // Mirrored through the centre: the mirrored cells, faces flipped.
        assert_eq!(
            march([3.0, 2.0, 0.5], [-5.0, -2.0, 0.0]),
            "3 3 2 0.2000 0.4000 1 0 0\n2 3 2 0.4000 0.5000 1 0 0\n2 2 2 0.5000 0.6000 0 1 0\n\
             1 2 2 0.6000 0.8000 1 0 0\n0 2 2 0.8000 1.0000 1 0 0\n"
        );
        // The negated direction from the same origin misses.
        assert_eq!(march([-3.0, -2.0, 0.5], [-5.0, -2.0, 0.0]), "");
    }

    #[test]
    fn voxel_slices_print_top_row_first() {
        let g = GridGeometry::new(Aabb::new(Vec3::ZERO, Vec3::new(2.0, 2.0, 1.0)), [2, 2, 1]);
        let text = format_voxels(&g, &[true, false, false, false]);
        assert!(text.ends_with("z slice 0 (0.000 .. 1.000):\n  ..\n  #.\n"), "{text}");
    }
}
