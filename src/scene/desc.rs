//! The parsed scene as plain data: what the file says, before any geometry is
//! flattened or any acceleration structure is built.

use glam::{Mat4, Vec3};
use std::path::PathBuf;
use std::sync::Arc;

/// Everything one scene file describes.
#[derive(Clone, Debug)]
pub struct SceneDesc {
    pub camera: Option<CameraDesc>,
    pub background: Vec3,
    /// Ambient light after the course's no-light rule (no lights forces it to
    /// white so that Assignment 1 scenes show flat diffuse colours).
    pub ambient: Vec3,
    pub lights: Vec<LightDesc>,
    pub materials: Vec<MaterialDesc>,
    /// The top-level group; `None` renders the background only.
    pub root: Option<ObjectDesc>,
    /// Things the course parser would also have printed as warnings.
    pub warnings: Vec<String>,
    /// How meshes are shaded (`--smooth`, `--flat`); not part of the file.
    pub mesh_normals: MeshNormals,
}

impl Default for SceneDesc {
    fn default() -> Self {
        SceneDesc {
            camera: None,
            background: Vec3::splat(0.5),
            ambient: Vec3::ZERO,
            lights: Vec::new(),
            materials: Vec::new(),
            root: None,
            warnings: Vec::new(),
            mesh_normals: MeshNormals::File,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraDesc {
    Orthographic {
        center: Vec3,
        direction: Vec3,
        up: Vec3,
        size: f32,
    },
    Perspective {
        center: Vec3,
        direction: Vec3,
        up: Vec3,
        /// Full field of view, already in radians.
        angle: f32,
        /// A thin lens's radius (0: a pinhole) and the distance along the
        /// view direction of the plane in focus.
        lens_radius: f32,
        focus_distance: f32,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightDesc {
    Directional {
        direction: Vec3,
        color: Vec3,
    },
    Point {
        position: Vec3,
        color: Vec3,
        /// Constant, linear and quadratic coefficients.
        attenuation: Vec3,
    },
    /// An area light: the parallelogram `corner + s * edge1 + t * edge2`
    /// for `s, t` in `[0, 1]`, lighting a point as the mean of the point
    /// lights of its points would.
    Quad {
        corner: Vec3,
        edge1: Vec3,
        edge2: Vec3,
        color: Vec3,
        attenuation: Vec3,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhongDesc {
    pub diffuse: Vec3,
    pub specular: Vec3,
    pub exponent: f32,
    pub reflective: Vec3,
    pub transparent: Vec3,
    pub index_of_refraction: f32,
    /// Half-angle in degrees of the cone reflected and refracted rays are
    /// drawn from; 0 is a perfect mirror and a clear refraction.
    pub blur: f32,
}

impl Default for PhongDesc {
    fn default() -> Self {
        PhongDesc {
            diffuse: Vec3::ONE,
            specular: Vec3::ZERO,
            exponent: 1.0,
            reflective: Vec3::ZERO,
            transparent: Vec3::ZERO,
            index_of_refraction: 1.0,
            blur: 0.0,
        }
    }
}

/// Which blend a noise-based solid texture computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoiseKind {
    Noise,
    Marble,
    Wood,
}

/// A material. Textures refer to earlier materials by index, so the list is
/// acyclic by construction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaterialDesc {
    Phong(PhongDesc),
    Checkerboard {
        /// Texture space from world space.
        texture_from_world: Mat4,
        first: usize,
        second: usize,
    },
    Noise {
        kind: NoiseKind,
        texture_from_world: Mat4,
        first: usize,
        second: usize,
        octaves: u32,
        /// Unused (1.0) for plain Noise.
        frequency: f32,
        amplitude: f32,
    },
}

/// A triangle mesh read from an OBJ file, fan-triangulated.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub path: PathBuf,
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Vertex normals as the file gives them (not normalised).
    pub normals: Vec<Vec3>,
    /// Each triangle's corner normals (indices into `normals`, or
    /// [`NO_NORMALS`] for a flat triangle); empty when the whole mesh is flat.
    pub corner_normals: Vec<[u32; 3]>,
}

/// A triangle of a mesh that has no vertex normals.
pub const NO_NORMALS: [u32; 3] = [u32::MAX; 3];

impl Mesh {
    /// Area-weighted vertex normals: at each vertex the sum of the
    /// unnormalised normals of the triangles around it (the corners of
    /// triangle k are then `triangles[k]`).
    pub fn area_weighted_normals(&self) -> Vec<Vec3> {
        let mut sums = vec![Vec3::ZERO; self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            let n = (b - a).cross(c - a);
            for &i in t {
                sums[i as usize] += n;
            }
        }
        sums
    }
}

/// Which vertex normals meshes are shaded with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MeshNormals {
    /// The file's, where it has them; flat elsewhere.
    #[default]
    File,
    /// The file's, and area-weighted ones for meshes without any.
    Smooth,
    /// None: every mesh flat.
    Flat,
}

/// The object tree. Materials are captured at parse time, as in the course
/// parser (`MaterialIndex` is parser state, not scoping).
#[derive(Clone, Debug, PartialEq)]
pub enum ObjectDesc {
    Group(Vec<ObjectDesc>),
    Sphere {
        center: Vec3,
        radius: f32,
        material: usize,
    },
    Plane {
        normal: Vec3,
        offset: f32,
        material: usize,
    },
    Triangle {
        vertices: [Vec3; 3],
        material: usize,
    },
    Mesh {
        mesh: Arc<Mesh>,
        material: usize,
    },
    Transform {
        /// Parent space from the child's space.
        matrix: Mat4,
        child: Box<ObjectDesc>,
    },
}
