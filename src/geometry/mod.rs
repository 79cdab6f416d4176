//! World-space geometry: rays, boxes and the four primitive shapes.
//!
//! Every shape here lives in world space. Transforms from the scene file are
//! folded into the shapes when the scene is flattened (see
//! [`crate::scene::flatten`]): triangles and planes transform exactly,
//! spheres stay spheres under similarity transforms and become
//! [`Ellipsoid`]s otherwise. Ray parameters `t` are therefore the same as the
//! course's "transform the ray into object space without renormalising"
//! approach, so depth images and statistics keep their meaning.

mod aabb;
pub mod overlap;
mod ray;
mod shapes;

pub use aabb::Aabb;
pub use ray::{Ray, reciprocal};
pub use shapes::{Ellipsoid, Plane, Sphere, Triangle};

pub use glam::{Mat3, Mat4, Vec3};
