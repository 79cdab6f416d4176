//! Flattening: the object tree becomes world-space primitives.
//!
//! Transforms are concatenated down to each primitive and folded into it, so
//! acceleration structures see every primitive (transformed ones included)
//! and the hot loop never transforms a ray. Triangles and planes transform
//! exactly; a sphere under a similarity stays a sphere, under anything else
//! it becomes an [`Ellipsoid`] that keeps its inverse matrix.

use super::desc::{MeshNormals, NO_NORMALS, ObjectDesc, SceneDesc};
use crate::error::{Error, Result};
use crate::geometry::{Ellipsoid, Plane, Sphere, Triangle};
use crate::world::{PrimRef, World};
use glam::{Affine3A, Mat3, Mat4, Vec3};

pub fn flatten(scene: &SceneDesc) -> Result<World> {
    let mut world = World::default();
    if let Some(root) = &scene.root {
        // A mesh placed many times is copied each time: a small file can
        // name more triangles than memory holds, so count them first.
        let (triangles, others) = count(root);
        let bytes = triangles * (std::mem::size_of::<Triangle>() + 4 + 36) as u64 + others * 96;
        crate::budget::check(
            || format!("the flattened scene ({triangles} triangles, {others} other primitives)"),
            bytes,
        )?;
        walk(root, Mat4::IDENTITY, scene.mesh_normals, &mut world)?;
    }
    if world.primitive_count() as u64 > PrimRef::MAX_INDEX as u64 {
        return Err(Error::Invalid(format!(
            "the scene has {} primitives; at most {} are supported",
            world.primitive_count(),
            PrimRef::MAX_INDEX
        )));
    }
    Ok(world)
}

/// `Some(scale)` if the linear part is a rotation (or mirror) times a
/// uniform scale, to a relative tolerance that keeps float noise from
/// turning rotated spheres into ellipsoids.
fn similarity_scale(linear: Mat3) -> Option<f32> {
    let g = linear.transpose() * linear;
    let s2 = (g.x_axis.x + g.y_axis.y + g.z_axis.z) / 3.0;
    if s2 <= 0.0 {
        return None;
    }
    let tol = 1e-5 * s2;
    let diag_ok = [g.x_axis.x, g.y_axis.y, g.z_axis.z]
        .iter()
        .all(|d| (d - s2).abs() <= tol);
    let off_ok = [g.x_axis.y, g.x_axis.z, g.y_axis.z].iter().all(|o| o.abs() <= tol);
    (diag_ok && off_ok).then(|| s2.sqrt())
}

fn singular() -> Error {
    Error::Invalid(
        "a Transform has a singular matrix (zero scale?), so a sphere or plane under it cannot be placed".into(),
    )
}

/// Triangles and other primitives the tree flattens into.
fn count(obj: &ObjectDesc) -> (u64, u64) {
    match obj {
        ObjectDesc::Group(children) => children.iter().map(count).fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1)),
        ObjectDesc::Transform { child, .. } => count(child),
        ObjectDesc::Triangle { .. } => (1, 0),
        ObjectDesc::Mesh { mesh, .. } => (mesh.triangles.len() as u64, 0),
        ObjectDesc::Sphere { .. } | ObjectDesc::Plane { .. } => (0, 1),
    }
}

fn walk(obj: &ObjectDesc, m: Mat4, normals_mode: MeshNormals, world: &mut World) -> Result<()> {
    let linear = Mat3::from_mat4(m);
    match obj {
        ObjectDesc::Group(children) => {
            for c in children {
                walk(c, m, normals_mode, world)?;
            }
        }
        ObjectDesc::Transform { matrix, child } => walk(child, m * *matrix, normals_mode, world)?,
        ObjectDesc::Sphere {
            center,
            radius,
            material,
        } => {
            let sphere = Sphere {
                center: *center,
                radius: *radius,
            };
            if let Some(s) = similarity_scale(linear) {
                world.spheres.push(Sphere {
                    center: m.transform_point3(*center),
                    radius: radius * s,
                });
                world.sphere_materials.push(*material as u32);
            } else {
                if linear.determinant() == 0.0 {
                    return Err(singular());
                }
                world.ellipsoids.push(Ellipsoid::new(sphere, Affine3A::from_mat4(m)));
                world.ellipsoid_materials.push(*material as u32);
            }
        }
        ObjectDesc::Plane {
            normal,
            offset,
            material,
        } => {
            if linear.determinant() == 0.0 {
                return Err(singular());
            }
            let n_world = linear.inverse().transpose() * *normal;
            let point = *normal * (*offset / normal.length_squared());
            let p_world = m.transform_point3(point);
            let plane = Plane::new(n_world, n_world.dot(p_world)).ok_or_else(singular)?;
            world.planes.push(plane);
            world.plane_materials.push(*material as u32);
        }
        ObjectDesc::Triangle { vertices, material } => {
            push_triangle(world, m, vertices, *material);
        }
        ObjectDesc::Mesh { mesh, material } => {
            world.triangles.reserve(mesh.triangles.len());
            let first = world.triangles.len();
            for tri in &mesh.triangles {
                let v = tri.map(|i| mesh.positions[i as usize]);
                push_triangle(world, m, &v, *material);
            }
            let computed;
            let (normals, corners) = match normals_mode {
                MeshNormals::Flat => (&[][..], &[][..]),
                MeshNormals::Smooth if mesh.corner_normals.is_empty() => {
                    computed = mesh.area_weighted_normals();
                    (&computed[..], &mesh.triangles[..])
                }
                _ => (&mesh.normals[..], &mesh.corner_normals[..]),
            };
            if !corners.is_empty() {
                // Normals go through the inverse transpose, as the
                // triangles' own normals do.
                let to_world = Mat3::from_mat4(m).inverse().transpose();
                let normals: Vec<Vec3> = normals.iter().map(|&n| (to_world * n).normalize_or_zero()).collect();
                world.vertex_normals.resize(first, World::FLAT);
                world.vertex_normals.extend(corners.iter().map(|c| {
                    if *c == NO_NORMALS {
                        World::FLAT
                    } else {
                        c.map(|i| normals[i as usize])
                    }
                }));
            }
        }
    }
    Ok(())
}

fn push_triangle(world: &mut World, m: Mat4, v: &[Vec3; 3], material: usize) {
    let flip = Mat3::from_mat4(m).determinant() < 0.0;
    let w = v.map(|p| m.transform_point3(p));
    world.triangles.push(Triangle::new(w[0], w[1], w[2], flip));
    world.triangle_materials.push(material as u32);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn similarity_detection() {
        let rot = Mat3::from_rotation_y(0.7) * Mat3::from_rotation_x(-1.2);
        assert!((similarity_scale(rot * 3.0).unwrap() - 3.0).abs() < 1e-5);
        assert!(similarity_scale(Mat3::from_diagonal(Vec3::new(1.0, 2.0, 1.0))).is_none());
        assert!(similarity_scale(Mat3::from_diagonal(Vec3::new(-2.0, 2.0, 2.0))).is_some());
    }

    #[test]
    fn mirrored_triangle_keeps_the_inverse_transpose_normal() {
        let mut world = World::default();
        let v = [Vec3::ZERO, Vec3::X, Vec3::Y];
        push_triangle(&mut world, Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)), &v, 0);
        // Object normal +z; the inverse transpose of diag(-1,1,1) keeps +z.
        assert_eq!(world.triangles[0].normal, Vec3::Z);
    }

    #[test]
    fn transformed_plane() {
        let obj = ObjectDesc::Transform {
            matrix: Mat4::from_translation(Vec3::new(0.0, 3.0, 0.0)),
            child: Box::new(ObjectDesc::Plane {
                normal: Vec3::Y,
                offset: -2.0,
                material: 0,
            }),
        };
        let mut world = World::default();
        walk(&obj, Mat4::IDENTITY, MeshNormals::File, &mut world).unwrap();
        assert_eq!(world.planes[0].normal, Vec3::Y);
        assert!((world.planes[0].offset - 1.0).abs() < 1e-6);
    }
}
