//! Recursive-descent parser for the 6.837 scene format (docs/scene-format.md).
//!
//! ```text
//! Materials { numMaterials 1  PhongMaterial { diffuseColor 1 0 0 } }
//! Group { numObjects 1  MaterialIndex 0  Sphere { center 0 0 0 radius 1 } }
//! ```
//!
//! Every error names the file, line and column of the offending token and
//! says what was expected and what was found.

use super::desc::*;
use super::lexer::{Token, text_of, tokenize};
use super::{obj, ply};
use crate::error::{Error, Location, Result};
use glam::{Mat4, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Reads and parses a scene file; OBJ meshes are loaded as they are met.
pub fn parse_scene_file(path: &Path) -> Result<SceneDesc> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, e))?;
    parse_scene(text_of(&bytes, path)?, path)
}

/// Parses scene text; `path` names the file in messages, and its folder is
/// the first place OBJ files are looked for.
pub fn parse_scene(text: &str, path: &Path) -> Result<SceneDesc> {
    parse_scene_with_meshes(text, path, &[])
}

/// Like [`parse_scene`], but OBJ names listed in `embedded` (name, text) are
/// read from memory instead of the file system: the bundled demo scene.
pub fn parse_scene_with_meshes(text: &str, path: &Path, embedded: &[(&str, &str)]) -> Result<SceneDesc> {
    let (tokens, end) = tokenize(text);
    let mut parser = Parser {
        tokens,
        pos: 0,
        end,
        file: path.to_path_buf(),
        scene_dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        current_material: None,
        meshes: HashMap::new(),
        depth: 0,
        embedded,
    };
    parser.scene()
}

/// Deepest nesting of Groups and Transforms a scene may have.
pub const MAX_NESTING: u32 = 1000;

struct Parser<'a> {
    tokens: Vec<Token<'a>>,
    pos: usize,
    end: (u32, u32),
    file: PathBuf,
    scene_dir: PathBuf,
    /// The material every primitive parsed from now on captures.
    current_material: Option<usize>,
    /// Meshes already read, so a file used by several objects is read once.
    meshes: HashMap<String, Arc<Mesh>>,
    /// Groups and Transforms open around the object being read.
    depth: u32,
    embedded: &'a [(&'a str, &'a str)],
}

fn describe(tok: Option<&Token>) -> String {
    match tok {
        Some(t) => format!("`{}`", t.text),
        None => "end of file".to_string(),
    }
}

impl<'a> Parser<'a> {
    fn location_of(&self, tok: Option<&Token>) -> Location {
        let (line, column) = tok.map(|t| (t.line, t.column)).unwrap_or(self.end);
        Location {
            file: self.file.clone(),
            line,
            column,
        }
    }

    fn error_at(&self, index: usize, message: String) -> Error {
        Error::Parse {
            location: self.location_of(self.tokens.get(index)),
            message,
        }
    }

    /// "expected X, found Y" at the next token.
    fn expected(&self, what: &str) -> Error {
        let found = describe(self.tokens.get(self.pos));
        self.error_at(self.pos, format!("expected {what}, found {found}"))
    }

    fn peek(&self) -> Option<&'a str> {
        self.tokens.get(self.pos).map(|t| t.text)
    }

    fn next(&mut self, what: &str) -> Result<&'a str> {
        match self.tokens.get(self.pos) {
            Some(t) => {
                self.pos += 1;
                Ok(t.text)
            }
            None => Err(self.expected(what)),
        }
    }

    fn expect(&mut self, word: &str) -> Result<()> {
        if self.peek() == Some(word) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.expected(&format!("`{word}`")))
        }
    }

    fn float(&mut self, what: &str) -> Result<f32> {
        let at = self.pos;
        let text = self.next(what)?;
        match text.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(self.error_at(at, format!("expected a finite number for {what}, found `{text}`"))),
            Err(_) => Err(self.error_at(at, format!("expected a number for {what}, found `{text}`"))),
        }
    }

    fn int(&mut self, what: &str) -> Result<i64> {
        let at = self.pos;
        let text = self.next(what)?;
        text.parse::<i64>()
            .map_err(|_| self.error_at(at, format!("expected an integer for {what}, found `{text}`")))
    }

    fn count(&mut self, what: &str) -> Result<usize> {
        let at = self.pos;
        let n = self.int(what)?;
        usize::try_from(n).map_err(|_| self.error_at(at, format!("{what} must not be negative, found {n}")))
    }

    fn vec3(&mut self, what: &str) -> Result<Vec3> {
        Ok(Vec3::new(self.float(what)?, self.float(what)?, self.float(what)?))
    }

    /// `keyword VEC3`, in a strictly ordered block.
    fn field_vec3(&mut self, keyword: &str) -> Result<Vec3> {
        self.expect(keyword)?;
        self.vec3(keyword)
    }

    fn field_float(&mut self, keyword: &str) -> Result<f32> {
        self.expect(keyword)?;
        self.float(keyword)
    }

    fn scene(&mut self) -> Result<SceneDesc> {
        let mut scene = SceneDesc::default();
        while let Some(word) = self.peek() {
            match word {
                "OrthographicCamera" | "PerspectiveCamera" => scene.camera = Some(self.camera()?),
                "Background" => self.background(&mut scene)?,
                "Lights" => scene.lights = self.lights()?,
                "Materials" => scene.materials = self.materials()?,
                "Group" => {
                    let materials = scene.materials.len();
                    scene.root = Some(self.group(materials)?);
                }
                _ => {
                    return Err(
                        self.expected("OrthographicCamera, PerspectiveCamera, Background, Lights, Materials or Group")
                    );
                }
            }
        }
        if scene.lights.is_empty() {
            scene.ambient = Vec3::ONE;
            scene
                .warnings
                .push("the scene has no lights: ambient light set to 1 1 1 (as the course parser does)".into());
        }
        Ok(scene)
    }

    fn camera(&mut self) -> Result<CameraDesc> {
        let kind = self.next("a camera")?;
        self.expect("{")?;
        let center = self.field_vec3("center")?;
        let dir_at = self.pos + 1;
        let direction = self.field_vec3("direction")?;
        let up_at = self.pos + 1;
        let up = self.field_vec3("up")?;
        if direction.length_squared() == 0.0 {
            return Err(self.error_at(dir_at, "camera direction must not be zero".into()));
        }
        if direction.cross(up).length_squared() <= 1e-12 * direction.length_squared() * up.length_squared() {
            return Err(self.error_at(up_at, "camera up must not be zero or parallel to direction".into()));
        }
        let camera = if kind == "OrthographicCamera" {
            let at = self.pos + 1;
            let size = self.field_float("size")?;
            if size <= 0.0 {
                return Err(self.error_at(at, format!("orthographic size must be positive, found {size}")));
            }
            CameraDesc::Orthographic {
                center,
                direction,
                up,
                size,
            }
        } else {
            let at = self.pos + 1;
            let angle = self.field_float("angle")?;
            if !(angle > 0.0 && angle < 180.0) {
                return Err(self.error_at(
                    at,
                    format!("perspective angle must be between 0 and 180 degrees, found {angle}"),
                ));
            }
            let (mut lens_radius, mut focus_distance) = (0.0, 1.0);
            if self.peek() == Some("lensRadius") {
                let at = self.pos + 1;
                lens_radius = self.field_float("lensRadius")?;
                if lens_radius < 0.0 {
                    return Err(self.error_at(at, format!("lensRadius must not be negative, found {lens_radius}")));
                }
                let at = self.pos + 1;
                focus_distance = self.field_float("focusDistance")?;
                if focus_distance <= 0.0 {
                    return Err(self.error_at(at, format!("focusDistance must be positive, found {focus_distance}")));
                }
            }
            CameraDesc::Perspective {
                center,
                direction,
                up,
                angle: angle.to_radians(),
                lens_radius,
                focus_distance,
            }
        };
        self.expect("}")?;
        Ok(camera)
    }

    fn background(&mut self, scene: &mut SceneDesc) -> Result<()> {
        self.expect("Background")?;
        self.expect("{")?;
        loop {
            match self.peek() {
                Some("color") => scene.background = self.field_vec3("color")?,
                Some("ambientLight") => scene.ambient = self.field_vec3("ambientLight")?,
                Some("}") => break,
                _ => return Err(self.expected("`color`, `ambientLight` or `}`")),
            }
        }
        self.expect("}")
    }

    /// A light's optional `attenuation c l q`; without it no falloff.
    fn attenuation(&mut self) -> Result<Vec3> {
        if self.peek() == Some("attenuation") {
            self.field_vec3("attenuation")
        } else {
            Ok(Vec3::new(1.0, 0.0, 0.0))
        }
    }

    fn lights(&mut self) -> Result<Vec<LightDesc>> {
        self.expect("Lights")?;
        self.expect("{")?;
        self.expect("numLights")?;
        let n = self.count("numLights")?;
        let mut lights = Vec::with_capacity(n.min(1024));
        for _ in 0..n {
            lights.push(match self.peek() {
                Some("DirectionalLight") => {
                    self.pos += 1;
                    self.expect("{")?;
                    let at = self.pos + 1;
                    let direction = self.field_vec3("direction")?;
                    if direction.length_squared() == 0.0 {
                        return Err(self.error_at(at, "light direction must not be zero".into()));
                    }
                    let color = self.field_vec3("color")?;
                    self.expect("}")?;
                    LightDesc::Directional {
                        direction: direction.normalize(),
                        color,
                    }
                }
                Some("PointLight") => {
                    self.pos += 1;
                    self.expect("{")?;
                    let position = self.field_vec3("position")?;
                    let color = self.field_vec3("color")?;
                    let attenuation = self.attenuation()?;
                    self.expect("}")?;
                    LightDesc::Point {
                        position,
                        color,
                        attenuation,
                    }
                }
                Some("QuadLight") => {
                    self.pos += 1;
                    self.expect("{")?;
                    let corner = self.field_vec3("corner")?;
                    let at = self.pos;
                    let edge1 = self.field_vec3("edge1")?;
                    let edge2 = self.field_vec3("edge2")?;
                    if edge1.cross(edge2).length_squared() == 0.0 {
                        return Err(self.error_at(
                            at,
                            "a QuadLight's edges must span a parallelogram: neither zero nor parallel".into(),
                        ));
                    }
                    let color = self.field_vec3("color")?;
                    let attenuation = self.attenuation()?;
                    self.expect("}")?;
                    LightDesc::Quad {
                        corner,
                        edge1,
                        edge2,
                        color,
                        attenuation,
                    }
                }
                Some("}") => {
                    return Err(self.error_at(
                        self.pos,
                        format!("numLights is {n} but only {} lights were given", lights.len()),
                    ));
                }
                _ => return Err(self.expected("DirectionalLight, PointLight or QuadLight")),
            });
        }
        if self.peek() != Some("}") {
            return Err(self.expected(&format!("`}}` after {n} lights (numLights)")));
        }
        self.expect("}")?;
        Ok(lights)
    }

    fn materials(&mut self) -> Result<Vec<MaterialDesc>> {
        self.expect("Materials")?;
        self.expect("{")?;
        self.expect("numMaterials")?;
        let n = self.count("numMaterials")?;
        let mut materials = Vec::with_capacity(n.min(1024));
        for _ in 0..n {
            if self.peek() == Some("}") {
                return Err(self.error_at(
                    self.pos,
                    format!("numMaterials is {n} but only {} materials were given", materials.len()),
                ));
            }
            let index = materials.len();
            materials.push(self.material(index)?);
        }
        if self.peek() != Some("}") {
            return Err(self.expected(&format!("`}}` after {n} materials (numMaterials)")));
        }
        self.expect("}")?;
        Ok(materials)
    }

    fn material(&mut self, index: usize) -> Result<MaterialDesc> {
        match self.peek() {
            Some("PhongMaterial") | Some("Material") => {
                self.pos += 1;
                self.phong().map(MaterialDesc::Phong)
            }
            Some(kind @ ("Checkerboard" | "Noise" | "Marble" | "Wood")) => {
                self.pos += 1;
                self.texture(kind, index)
            }
            _ => Err(self.expected("PhongMaterial, Material, Checkerboard, Noise, Marble or Wood")),
        }
    }

    fn phong(&mut self) -> Result<PhongDesc> {
        self.expect("{")?;
        let mut m = PhongDesc::default();
        loop {
            match self.peek() {
                Some("diffuseColor") => m.diffuse = self.field_vec3("diffuseColor")?,
                Some("specularColor") => m.specular = self.field_vec3("specularColor")?,
                Some("exponent") => m.exponent = self.field_float("exponent")?,
                Some("reflectiveColor") => m.reflective = self.field_vec3("reflectiveColor")?,
                Some("transparentColor") => m.transparent = self.field_vec3("transparentColor")?,
                Some("indexOfRefraction") => {
                    let at = self.pos + 1;
                    m.index_of_refraction = self.field_float("indexOfRefraction")?;
                    if m.index_of_refraction <= 0.0 {
                        return Err(self.error_at(at, "indexOfRefraction must be positive".into()));
                    }
                }
                Some("blur") => {
                    let at = self.pos + 1;
                    m.blur = self.field_float("blur")?;
                    if !(0.0..=90.0).contains(&m.blur) {
                        return Err(self.error_at(
                            at,
                            format!("blur is a cone's half-angle in degrees, from 0 to 90; found {}", m.blur),
                        ));
                    }
                }
                Some("}") => break,
                _ => {
                    return Err(self.expected(
                        "a PhongMaterial field (diffuseColor, specularColor, exponent, reflectiveColor, \
                         transparentColor, indexOfRefraction, blur) or `}`",
                    ));
                }
            }
        }
        self.expect("}")?;
        Ok(m)
    }

    /// A reference from a texture to an earlier material.
    fn texture_part(&mut self, index: usize) -> Result<usize> {
        self.expect("materialIndex")?;
        let at = self.pos;
        let i = self.int("materialIndex")?;
        if i < 0 || i as usize >= index {
            return Err(self.error_at(
                at,
                format!(
                    "materialIndex {i} must refer to an earlier material (0..{}) of the list: \
                     this texture is material {index}",
                    index as i64 - 1
                ),
            ));
        }
        Ok(i as usize)
    }

    fn texture(&mut self, kind: &str, index: usize) -> Result<MaterialDesc> {
        self.expect("{")?;
        let texture_from_world = if self.peek() == Some("Transform") {
            self.pos += 1;
            self.expect("{")?;
            let m = self.transform_ops()?;
            self.expect("}")
                .map_err(|_| self.expected("a transform operation or `}`"))?;
            m
        } else {
            Mat4::IDENTITY
        };
        let first = self.texture_part(index)?;
        let second = self.texture_part(index)?;
        let material = if kind == "Checkerboard" {
            MaterialDesc::Checkerboard {
                texture_from_world,
                first,
                second,
            }
        } else {
            self.expect("octaves")?;
            let at = self.pos;
            let octaves = self.int("octaves")?;
            if !(0..=32).contains(&octaves) {
                return Err(self.error_at(at, format!("octaves must be between 0 and 32, found {octaves}")));
            }
            let (noise_kind, frequency, amplitude) = match kind {
                "Noise" => (NoiseKind::Noise, 1.0, 1.0),
                _ => {
                    let f = self.field_float("frequency")?;
                    let a = self.field_float("amplitude")?;
                    let k = if kind == "Marble" {
                        NoiseKind::Marble
                    } else {
                        NoiseKind::Wood
                    };
                    (k, f, a)
                }
            };
            MaterialDesc::Noise {
                kind: noise_kind,
                texture_from_world,
                first,
                second,
                octaves: octaves as u32,
                frequency,
                amplitude,
            }
        };
        self.expect("}")?;
        Ok(material)
    }

    /// Reads transform operations until a token that is not one, composing
    /// them as the course does: each op multiplies on the right, so the first
    /// op listed is applied last.
    fn transform_ops(&mut self) -> Result<Mat4> {
        let mut m = Mat4::IDENTITY;
        loop {
            let op = match self.peek() {
                Some("Scale") => {
                    self.pos += 1;
                    Mat4::from_scale(self.vec3("Scale")?)
                }
                Some("UniformScale") => {
                    self.pos += 1;
                    Mat4::from_scale(Vec3::splat(self.float("UniformScale")?))
                }
                Some("Translate") => {
                    self.pos += 1;
                    Mat4::from_translation(self.vec3("Translate")?)
                }
                Some("XRotate") => {
                    self.pos += 1;
                    Mat4::from_rotation_x(self.float("XRotate")?.to_radians())
                }
                Some("YRotate") => {
                    self.pos += 1;
                    Mat4::from_rotation_y(self.float("YRotate")?.to_radians())
                }
                Some("ZRotate") => {
                    self.pos += 1;
                    Mat4::from_rotation_z(self.float("ZRotate")?.to_radians())
                }
                Some("Rotate") => {
                    self.pos += 1;
                    self.expect("{")?;
                    let at = self.pos;
                    let axis = self.vec3("the Rotate axis")?;
                    let degrees = self.float("the Rotate angle")?;
                    self.expect("}")?;
                    if axis.length_squared() == 0.0 {
                        return Err(self.error_at(at, "Rotate axis must not be zero".into()));
                    }
                    Mat4::from_axis_angle(axis.normalize(), degrees.to_radians())
                }
                Some("Matrix") => {
                    self.pos += 1;
                    self.expect("{")?;
                    let mut rows = [0f32; 16];
                    for v in rows.iter_mut() {
                        *v = self.float("a Matrix entry")?;
                    }
                    self.expect("}")?;
                    // The file is row-major; glam is column-major.
                    Mat4::from_cols_array(&rows).transpose()
                }
                _ => return Ok(m),
            };
            m *= op;
        }
    }

    /// An object; Groups and Transforms nest at most [`MAX_NESTING`] deep,
    /// so a hostile file cannot overflow the stack of the parser, the
    /// flattening or the tree's drop.
    fn object(&mut self, materials: usize) -> Result<ObjectDesc> {
        if !matches!(self.peek(), Some("Group" | "Transform")) {
            return self.object_here(materials);
        }
        if self.depth >= MAX_NESTING {
            return Err(self.error_at(
                self.pos,
                format!("Groups and Transforms nest {MAX_NESTING} deep at most"),
            ));
        }
        self.depth += 1;
        let object = self.object_here(materials);
        self.depth -= 1;
        object
    }

    fn object_here(&mut self, materials: usize) -> Result<ObjectDesc> {
        match self.peek() {
            Some("Group") => self.group(materials),
            Some("Sphere") => {
                let at = self.pos;
                self.pos += 1;
                self.expect("{")?;
                let center = self.field_vec3("center")?;
                let r_at = self.pos + 1;
                let radius = self.field_float("radius")?;
                if radius <= 0.0 {
                    return Err(self.error_at(r_at, format!("sphere radius must be positive, found {radius}")));
                }
                self.expect("}")?;
                Ok(ObjectDesc::Sphere {
                    center,
                    radius,
                    material: self.material_for(at)?,
                })
            }
            Some("Plane") => {
                let at = self.pos;
                self.pos += 1;
                self.expect("{")?;
                let n_at = self.pos + 1;
                let normal = self.field_vec3("normal")?;
                if normal.length_squared() == 0.0 {
                    return Err(self.error_at(n_at, "plane normal must not be zero".into()));
                }
                let offset = self.field_float("offset")?;
                self.expect("}")?;
                Ok(ObjectDesc::Plane {
                    normal,
                    offset,
                    material: self.material_for(at)?,
                })
            }
            Some("Triangle") => {
                let at = self.pos;
                self.pos += 1;
                self.expect("{")?;
                let vertices = [
                    self.field_vec3("vertex0")?,
                    self.field_vec3("vertex1")?,
                    self.field_vec3("vertex2")?,
                ];
                self.expect("}")?;
                Ok(ObjectDesc::Triangle {
                    vertices,
                    material: self.material_for(at)?,
                })
            }
            Some("TriangleMesh") => {
                let at = self.pos;
                self.pos += 1;
                self.expect("{")?;
                let ply = self.peek() == Some("ply_file");
                if ply {
                    self.pos += 1;
                } else {
                    self.expect("obj_file")?;
                }
                let name_at = self.pos;
                let (what, ext) = if ply { ("a .ply", ".ply") } else { ("an .obj", ".obj") };
                let name = self.next(&format!("{what} file name"))?;
                if !name.ends_with(ext) {
                    return Err(self.error_at(name_at, format!("expected {what} file name, found `{name}`")));
                }
                self.expect("}")?;
                let material = self.material_for(at)?;
                let mesh = self.mesh(name, name_at)?;
                Ok(ObjectDesc::Mesh { mesh, material })
            }
            Some("Transform") => {
                self.pos += 1;
                self.expect("{")?;
                let matrix = self.transform_ops()?;
                if self.peek() == Some("}") {
                    return Err(self.expected("an object inside the Transform"));
                }
                let child = self
                    .object(materials)
                    .map_err(|e| self.upgrade_object_error(e, "a transform operation or an object"))?;
                self.expect("}")?;
                Ok(ObjectDesc::Transform {
                    matrix,
                    child: Box::new(child),
                })
            }
            _ => Err(self.expected("an object (Group, Sphere, Plane, Triangle, TriangleMesh or Transform)")),
        }
    }

    /// Inside a Transform, an unknown word could be a misspelt op as well as a
    /// misspelt object: say both.
    fn upgrade_object_error(&self, e: Error, what: &str) -> Error {
        match &e {
            Error::Parse { message, .. } if message.starts_with("expected an object (") => self.expected(what),
            _ => e,
        }
    }

    fn group(&mut self, materials: usize) -> Result<ObjectDesc> {
        self.expect("Group")?;
        self.expect("{")?;
        self.expect("numObjects")?;
        let n = self.count("numObjects")?;
        let mut children = Vec::with_capacity(n.min(1 << 16));
        while children.len() < n {
            match self.peek() {
                Some("MaterialIndex") => self.material_index(materials)?,
                Some("}") => {
                    return Err(self.error_at(
                        self.pos,
                        format!("numObjects is {n} but the group holds only {} objects", children.len()),
                    ));
                }
                _ => children.push(self.object(materials)?),
            }
        }
        // A trailing MaterialIndex is legal: it affects what follows.
        while self.peek() == Some("MaterialIndex") {
            self.material_index(materials)?;
        }
        if self.peek() != Some("}") {
            return Err(self.expected(&format!("`}}` after {n} objects (numObjects)")));
        }
        self.expect("}")?;
        Ok(ObjectDesc::Group(children))
    }

    /// `MaterialIndex i`: sets the material every following primitive takes.
    fn material_index(&mut self, materials: usize) -> Result<()> {
        self.expect("MaterialIndex")?;
        let at = self.pos;
        let i = self.int("MaterialIndex")?;
        if i < 0 || i as usize >= materials {
            return Err(self.error_at(
                at,
                format!(
                    "MaterialIndex {i} is out of range: the scene has {materials} materials (0..{})",
                    materials as i64 - 1
                ),
            ));
        }
        self.current_material = Some(i as usize);
        Ok(())
    }

    fn material_for(&self, at: usize) -> Result<usize> {
        self.current_material.ok_or_else(|| {
            let what = self.tokens[at].text;
            self.error_at(
                at,
                format!("{what} has no material: no MaterialIndex was given before it"),
            )
        })
    }

    fn mesh(&mut self, name: &str, at: usize) -> Result<Arc<Mesh>> {
        if let Some(m) = self.meshes.get(name) {
            return Ok(m.clone());
        }
        let read = |path: &Path| {
            if name.ends_with(".ply") {
                ply::read_ply_file(path)
            } else {
                obj::read_obj_file(path)
            }
        };
        if let Some((_, text)) = self.embedded.iter().find(|(n, _)| *n == name) {
            let mesh = if name.ends_with(".ply") {
                ply::parse_ply(text.as_bytes(), Path::new(name))?
            } else {
                obj::parse_obj(text, Path::new(name))?
            };
            let mesh = Arc::new(mesh);
            self.meshes.insert(name.to_string(), mesh.clone());
            return Ok(mesh);
        }
        let beside = self.scene_dir.join(name);
        let cwd = std::env::current_dir().unwrap_or_default().join(name);
        let path = if beside.is_file() {
            beside
        } else if cwd.is_file() {
            PathBuf::from(name)
        } else {
            return Err(self.error_at(
                at,
                format!(
                    "cannot find mesh file `{name}`: looked in {} (beside the scene) and {} (working directory)",
                    beside.display(),
                    cwd.display()
                ),
            ));
        };
        // Reading holds the file and the mesh, which is no larger.
        let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
        crate::budget::check(
            || format!("the mesh {name} ({})", crate::budget::size_text(bytes)),
            2 * bytes,
        )?;
        let mesh = Arc::new(read(&path)?);
        self.meshes.insert(name.to_string(), mesh.clone());
        Ok(mesh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<SceneDesc> {
        parse_scene_with_meshes(
            text,
            Path::new("t.txt"),
            &[("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")],
        )
    }

    fn err(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    const ONE_MATERIAL: &str = "Materials { numMaterials 1 PhongMaterial { } }";

    /// A scene with one material and `objects` in its group.
    fn with_objects(n: usize, objects: &str) -> String {
        format!("{ONE_MATERIAL} Group {{ numObjects {n} MaterialIndex 0 {objects} }}")
    }

    fn root(text: &str) -> Vec<ObjectDesc> {
        match parse(text).unwrap().root {
            Some(ObjectDesc::Group(children)) => children,
            other => panic!("not a group: {other:?}"),
        }
    }

    #[test]
    fn cameras() {
        let s = parse("OrthographicCamera { center 0 0 10 direction 0 0 -1 up 0 1 0 size 5 }").unwrap();
        assert_eq!(
            s.camera,
            Some(CameraDesc::Orthographic {
                center: Vec3::new(0.0, 0.0, 10.0),
                direction: Vec3::new(0.0, 0.0, -1.0),
                up: Vec3::Y,
                size: 5.0
            })
        );
        let s = parse("PerspectiveCamera { center 0 0 10 direction 0 0 -1 up 0 1 0 angle 30 }").unwrap();
        assert!(
            matches!(s.camera, Some(CameraDesc::Perspective { angle, .. }) if (angle - 30f32.to_radians()).abs() < 1e-6)
        );
        let s = parse(
            "PerspectiveCamera { center 0 0 1 direction 0 0 -1 up 0 1 0 angle 30 lensRadius 0.1 focusDistance 4 }",
        );
        assert!(
            matches!(s.unwrap().camera, Some(CameraDesc::Perspective { lens_radius, focus_distance, .. })
            if lens_radius == 0.1 && focus_distance == 4.0)
        );
        let e =
            err("PerspectiveCamera { center 0 0 1 direction 0 0 -1 up 0 1 0 angle 30 lensRadius -1 focusDistance 4 }");
        assert!(e.contains("lensRadius must not be negative"), "{e}");
        assert_eq!(
            err("PerspectiveCamera { center 0 0 10 up 0 1 0 }"),
            "t.txt:1:35: expected `direction`, found `up`"
        );
    }

    #[test]
    fn background_fields_in_any_order_with_defaults() {
        const LIGHT: &str = "Lights { numLights 1 DirectionalLight { direction 0 -1 0 color 1 1 1 } }";
        let s = parse(LIGHT).unwrap();
        assert_eq!((s.background, s.ambient), (Vec3::splat(0.5), Vec3::ZERO));
        let s = parse(&format!(
            "{LIGHT} Background {{ ambientLight 0.1 0.2 0.3 color 1 0 0 }}"
        ))
        .unwrap();
        assert_eq!((s.background, s.ambient), (Vec3::X, Vec3::new(0.1, 0.2, 0.3)));
        // Without lights, a white ambient light, and a note saying so.
        let s = parse("Background { ambientLight 0.1 0.2 0.3 }").unwrap();
        assert_eq!(s.ambient, Vec3::ONE);
        assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
        assert!(err("Background { colour 1 0 0 }").starts_with("t.txt:1:14: expected"));
    }

    #[test]
    fn lights() {
        let s = parse(
            "Lights { numLights 2 DirectionalLight { direction 0 -1 0 color 1 1 1 } \
             PointLight { position 1 2 3 color 1 0 0 attenuation 1 0.5 0.25 } }",
        )
        .unwrap();
        assert_eq!(s.lights.len(), 2);
        assert!(
            matches!(s.lights[1], LightDesc::Point { attenuation, .. } if attenuation == Vec3::new(1.0, 0.5, 0.25))
        );
        let s = parse("Lights { numLights 1 PointLight { position 1 2 3 color 1 0 0 } }").unwrap();
        assert!(matches!(s.lights[0], LightDesc::Point { attenuation, .. } if attenuation == Vec3::X));
        assert!(err("Lights { numLights 2 DirectionalLight { direction 0 -1 0 color 1 1 1 } }").contains("t.txt:1:"));
        let s = parse("Lights { numLights 1 QuadLight { corner 0 2 0 edge1 1 0 0 edge2 0 0 1 color 1 1 1 } }").unwrap();
        assert!(
            matches!(s.lights[0], LightDesc::Quad { edge2, attenuation, .. } if edge2 == Vec3::Z && attenuation == Vec3::X)
        );
        let e = err("Lights { numLights 1 QuadLight { corner 0 2 0 edge1 1 0 0 edge2 2 0 0 color 1 1 1 } }");
        assert!(
            e.starts_with("t.txt:1:47: a QuadLight's edges must span a parallelogram"),
            "{e}"
        );
    }

    #[test]
    fn materials_and_textures() {
        let s = parse(
            "Materials { numMaterials 4 \
             Material { diffuseColor 1 0 0 } \
             PhongMaterial { exponent 20 specularColor 1 1 1 reflectiveColor 0.5 0.5 0.5 \
                             transparentColor 0 0 0 indexOfRefraction 1.5 } \
             Checkerboard { Transform { UniformScale 2 } materialIndex 0 materialIndex 1 } \
             Marble { materialIndex 0 materialIndex 2 octaves 4 frequency 2 amplitude 3 } }",
        )
        .unwrap();
        assert_eq!(s.materials.len(), 4);
        assert!(matches!(s.materials[0], MaterialDesc::Phong(p) if p.diffuse == Vec3::X && p.exponent == 1.0));
        assert!(matches!(s.materials[1], MaterialDesc::Phong(p) if p.index_of_refraction == 1.5 && p.exponent == 20.0));
        assert!(
            matches!(s.materials[2], MaterialDesc::Checkerboard { first: 0, second: 1, texture_from_world } if texture_from_world != Mat4::IDENTITY)
        );
        assert!(matches!(
            s.materials[3],
            MaterialDesc::Noise {
                kind: NoiseKind::Marble,
                first: 0,
                second: 2,
                octaves: 4,
                ..
            }
        ));
        // A texture names earlier materials only.
        let e = err("Materials { numMaterials 1 Checkerboard { materialIndex 0 materialIndex 0 } }");
        assert!(e.contains("must refer to an earlier material"), "{e}");
        let e = err("Materials { numMaterials 2 Material { } Noise { materialIndex 0 materialIndex 0 octaves 99 } }");
        assert!(e.contains("octaves must be between 0 and 32, found 99"), "{e}");
    }

    #[test]
    fn primitives_capture_the_current_material() {
        let text = "Materials { numMaterials 2 Material { } Material { } } \
                    Group { numObjects 3 MaterialIndex 1 Sphere { center 0 0 0 radius 1 } \
                    Group { numObjects 1 MaterialIndex 0 Plane { normal 0 1 0 offset -2 } } \
                    Triangle { vertex0 0 0 0 vertex1 1 0 0 vertex2 0 1 0 } }";
        let objects = root(text);
        assert!(matches!(objects[0], ObjectDesc::Sphere { material: 1, radius, .. } if radius == 1.0));
        assert!(
            matches!(&objects[1], ObjectDesc::Group(g) if matches!(g[0], ObjectDesc::Plane { material: 0, offset, .. } if offset == -2.0))
        );
        // MaterialIndex is parser state: it outlives the group that set it.
        assert!(matches!(objects[2], ObjectDesc::Triangle { material: 0, .. }));
    }

    #[test]
    fn meshes_and_transforms() {
        let objects = root(&with_objects(
            2,
            "TriangleMesh { obj_file tri.obj } Transform { Translate 1 0 0 Scale 2 2 2 Sphere { center 0 0 0 radius 1 } }",
        ));
        assert!(matches!(&objects[0], ObjectDesc::Mesh { mesh, material: 0 } if mesh.triangles.len() == 1));
        let ObjectDesc::Transform { matrix, .. } = &objects[1] else {
            panic!("{:?}", objects[1])
        };
        // The first op listed is applied last: scale, then move.
        assert_eq!(matrix.transform_point3(Vec3::X), Vec3::new(3.0, 0.0, 0.0));
        let objects = root(&with_objects(
            1,
            "Transform { Matrix { 1 0 0 5  0 1 0 0  0 0 1 0  0 0 0 1 } Rotate { 0 0 2 90 } Sphere { center 0 0 0 radius 1 } }",
        ));
        let ObjectDesc::Transform { matrix, .. } = &objects[0] else {
            panic!()
        };
        // Row by row, composed like every other op; the axis normalised.
        assert!((matrix.transform_point3(Vec3::X) - Vec3::new(5.0, 1.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn located_errors() {
        assert_eq!(
            err("Lightz { }"),
            "t.txt:1:1: expected OrthographicCamera, PerspectiveCamera, Background, Lights, Materials or Group, found `Lightz`"
        );
        assert_eq!(
            err(&with_objects(1, "Sphere { center 0 0 0 radius }")),
            format!(
                "t.txt:1:{}: expected a number for radius, found `}}`",
                ONE_MATERIAL.len() + 68
            )
        );
        let e = err(&with_objects(2, "Sphere { center 0 0 0 radius 1 }"));
        assert!(e.contains("numObjects is 2 but the group holds only 1 objects"), "{e}");
        let e = err(&format!(
            "{ONE_MATERIAL} Group {{ numObjects 1 MaterialIndex 1 Sphere {{ center 0 0 0 radius 1 }} }}"
        ));
        assert!(e.contains("MaterialIndex 1 is out of range"), "{e}");
        let e =
            err("Materials { numMaterials 1 Material { } } Group { numObjects 1 Sphere { center 0 0 0 radius 1 } }");
        assert!(e.contains("Sphere has no material"), "{e}");
        let e = err(&with_objects(1, "TriangleMesh { obj_file absent.obj }"));
        assert!(e.contains("cannot find mesh file `absent.obj`"), "{e}");
        let e = err(&with_objects(1, "TriangleMesh { obj_file mesh.txt }"));
        assert!(e.contains("expected an .obj file name"), "{e}");
        let e = err(&with_objects(1, "Transform { Translate 1 0 0 }"));
        assert!(e.contains("expected an object inside the Transform"), "{e}");
        let e = err(&with_objects(
            1,
            "Transform { Skew 1 Sphere { center 0 0 0 radius 1 } }",
        ));
        assert!(e.contains("expected a transform operation or an object"), "{e}");
        assert!(err("Group {").contains("t.txt:1:"), "the end of the file is located");
    }

    /// Nesting far past the limit is an error, not a stack overflow; at the
    /// limit a scene still parses.
    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let nest = |n: usize| {
            let mut text = format!("{ONE_MATERIAL} Group {{ numObjects 1 MaterialIndex 0 ");
            text += &"Transform { Translate 0 0 0 Group { numObjects 1 ".repeat(n);
            text += "Sphere { center 0 0 0 radius 1 }";
            text += &" } }".repeat(n);
            text + " }"
        };
        let e = err(&nest(100_000));
        assert!(e.contains("nest 1000 deep at most"), "{e}");
        assert!(parse(&nest(MAX_NESTING as usize / 2 - 1)).is_ok());
    }

    #[test]
    fn a_file_that_is_not_text_is_located() {
        let path = Path::new("b.txt");
        let e = text_of(b"Group {\n  \xff\xfe }", path).unwrap_err().to_string();
        assert_eq!(e, "b.txt:2:3: expected text, found the byte 0xff, which is not UTF-8");
        let e = text_of(b"ab\0c", path).unwrap_err().to_string();
        assert_eq!(e, "b.txt:1:3: expected text, found a NUL byte");
        assert_eq!(text_of("caf\u{e9} ok".as_bytes(), path).unwrap(), "caf\u{e9} ok");
    }
}
