//! The validated scene model: plain data, every default filled in, every range already checked.
//!
//! Nothing here knows about JSON paths or wgpu. [`super::parse`] builds these from JSON and is
//! the only way in from the outside; renderers take a `&Scene` and trust it.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// A linear RGB triple, one value per channel (red, green, blue computed separately).
pub type Rgb = [f64; 3];
/// A point or direction in world space.
pub type Vec3 = [f64; 3];

pub const MAX_LIGHTS: usize = 16;
pub const MAX_OBJECTS: usize = 256;
pub const MAX_IMAGE_SIDE: u32 = 4096;
pub const MIN_SEGMENTS: u32 = 3;
pub const MAX_SEGMENTS: u32 = 2048;
pub const MAX_SUBDIVISIONS: u32 = 2048;
/// The scene's total triangle budget, over all objects.
pub const MAX_TRIANGLES: u64 = 4_000_000;
pub const MAX_SHININESS: f64 = 10_000.0;
pub const MAX_NAME_CHARS: usize = 200;
/// Named materials per scene.
pub const MAX_MATERIALS: usize = 256;
/// The user's WGSL source, in bytes (256 KiB).
pub const MAX_SHADER_BYTES: usize = 256 * 1024;
/// The base64 payload of a `data:` URI (texture or glTF), in encoded bytes (16 MiB).
pub const MAX_DATA_URI_BYTES: usize = 16 * 1024 * 1024;
/// An embedded PNG's width and height, read from its header during validation.
pub const MAX_TEXTURE_SIDE: u32 = 8192;
/// Length bounds of an uploaded asset id (`asset:` then base64url characters).
pub const MIN_ASSET_ID_CHARS: usize = 8;
pub const MAX_ASSET_ID_CHARS: usize = 64;

/// The textures every renderer generates itself, named `builtin:NAME` in a scene.
pub const BUILTIN_TEXTURES: &[&str] = &[
    "checker",
    "bricks",
    "bricks-height",
    "bricks-normal",
    "environment",
    "environment-sphere",
];
/// The glTF meshes that ship built in, named `builtin:NAME`; the mesh module's `builtin` makes
/// their bytes. The list lives here, where sources are checked, so that the scene depends on
/// nothing of the mesh module.
pub const BUILTIN_MESHES: &[&str] = &["uv-sphere", "mirror-quad"];

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scene {
    pub version: u32,
    pub name: String,
    pub image: Image,
    pub camera: Camera,
    pub ambient: Rgb,
    pub lights: Vec<Light>,
    pub materials: BTreeMap<String, Material>,
    pub objects: Vec<Object>,
    pub environment: Option<Environment>,
    pub render: RenderSettings,
    pub shader: Option<CustomShader>,
    /// The objects (indices) drawn under `"auto"` whose sphere or torus gave `segments` or
    /// `rings` in the source: the choice replaces them (a warning says so). Not part of the
    /// format: canonical JSON writes an auto object's segments and rings only when they are in
    /// this set, so the text reads back to the same scene.
    #[serde(skip)]
    pub tessellation_given: BTreeSet<usize>,
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            version: 1,
            name: String::new(),
            image: Image::default(),
            camera: Camera::default(),
            ambient: [0.1, 0.1, 0.1],
            lights: Vec::new(),
            materials: BTreeMap::new(),
            objects: Vec::new(),
            environment: None,
            render: RenderSettings::default(),
            shader: None,
            tessellation_given: BTreeSet::new(),
        }
    }
}

impl Scene {
    /// The material an object uses: its inline material, or the named one (names are checked
    /// during parsing, so a missing name cannot reach here; the default is a safe fallback).
    pub fn material_of<'a>(&'a self, object: &'a Object) -> &'a Material {
        match &object.material {
            MaterialRef::Inline(m) => m,
            MaterialRef::Named(name) => self.materials.get(name).unwrap_or(&DEFAULT_MATERIAL),
        }
    }

    /// What an object asks for: its own override, else the scene's (`"auto"` included).
    pub fn choice_of(&self, object: &Object) -> ShadingChoice {
        object.shading.unwrap_or(self.render.shading)
    }

    /// Whether any object is drawn under `"auto"` (the scene must be resolved before drawing:
    /// `crate::lab::auto::resolve`).
    pub fn uses_auto(&self) -> bool {
        self.objects
            .iter()
            .any(|o| self.choice_of(o) == ShadingChoice::Auto)
    }

    /// The shading method an object is drawn with: its own override, else the scene's. Only
    /// meaningful once `"auto"` is resolved (renderers resolve first); an unresolved auto
    /// object answers per-fragment Phong, the most accurate method, and is a bug in debug
    /// builds.
    pub fn shading_of(&self, object: &Object) -> Shading {
        match self.choice_of(object) {
            ShadingChoice::Method(s) => s,
            ShadingChoice::Auto => {
                debug_assert!(
                    !self.uses_auto(),
                    "an unresolved \"auto\" reached a renderer"
                );
                Shading::Phong
            }
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub background: Rgb,
}

impl Default for Image {
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            background: [0.0, 0.0, 0.0],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub fov_y_deg: f64,
    pub near: f64,
    pub far: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            eye: [0.0, 0.0, 5.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 45.0,
            near: 0.1,
            far: 100.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Light {
    /// L_d
    pub diffuse: Rgb,
    /// L_s
    pub specular: Rgb,
    #[serde(flatten)]
    pub kind: LightKind,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum LightKind {
    /// `direction` is the direction the light travels.
    Directional { direction: Vec3 },
    Point {
        position: Vec3,
        attenuation: Attenuation,
    },
    Spot {
        position: Vec3,
        direction: Vec3,
        cutoff_deg: f64,
        exponent: f64,
        attenuation: Attenuation,
    },
}

impl LightKind {
    pub fn type_name(&self) -> &'static str {
        match self {
            LightKind::Directional { .. } => "directional",
            LightKind::Point { .. } => "point",
            LightKind::Spot { .. } => "spot",
        }
    }
}

/// f_att = 1 / (quadratic·d² + linear·d + constant); all ≥ 0, not all 0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Attenuation {
    pub constant: f64,
    pub linear: f64,
    pub quadratic: f64,
}

impl Default for Attenuation {
    fn default() -> Self {
        Self {
            constant: 1.0,
            linear: 0.0,
            quadratic: 0.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Material {
    pub ka: Rgb,
    pub kd: Rgb,
    pub ks: Rgb,
    pub shininess: f64,
    pub reflectivity: Rgb,
    pub diffuse_map: Option<Texture>,
    pub bump_map: Option<Texture>,
    pub bump_scale: f64,
    pub normal_map: Option<Texture>,
    pub double_sided: bool,
}

pub const DEFAULT_MATERIAL: Material = Material {
    ka: [1.0, 1.0, 1.0],
    kd: [0.8, 0.8, 0.8],
    ks: [0.5, 0.5, 0.5],
    shininess: 32.0,
    reflectivity: [0.0, 0.0, 0.0],
    diffuse_map: None,
    bump_map: None,
    bump_scale: 1.0,
    normal_map: None,
    double_sided: false,
};

impl Default for Material {
    fn default() -> Self {
        DEFAULT_MATERIAL
    }
}

/// A texture reference: `builtin:NAME`, an uploaded asset id, or a `data:image/png;base64,…` URI.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Texture {
    pub src: String,
    pub filter: Filter,
    pub mipmaps: bool,
}

impl Texture {
    /// A texture with the default sampling (linear, with mipmaps).
    pub fn new(src: impl Into<String>) -> Self {
        Self {
            src: src.into(),
            filter: Filter::Linear,
            mipmaps: true,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Filter {
    Linear,
    Nearest,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Object {
    pub mesh: Mesh,
    pub material: MaterialRef,
    pub transform: Transform,
    /// Overrides `render.shading` for this object.
    pub shading: Option<ShadingChoice>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MaterialRef {
    Named(String),
    Inline(Material),
}

impl Default for MaterialRef {
    fn default() -> Self {
        MaterialRef::Inline(Material::default())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mesh {
    /// UV sphere centred at the origin (defaults 1, 64, 32).
    Sphere {
        radius: f64,
        segments: u32,
        rings: u32,
    },
    /// XZ plane at y = 0 facing +Y, centred; `size` = [sx, sz].
    Plane { size: [f64; 2], subdivisions: u32 },
    /// Axis-aligned cube centred at the origin; `size` is the edge length.
    Cube { size: f64 },
    /// Torus around the Y axis: `major` radius of the ring, `minor` radius of the tube.
    Torus {
        major: f64,
        minor: f64,
        segments: u32,
        rings: u32,
    },
    /// A glTF 2.0 asset, named like a texture.
    Gltf(String),
    /// An inline triangle mesh (a shadelab extension, for small test meshes).
    Triangles(TriangleMesh),
}

/// Inline triangles in object space. Without `indices`, every three positions are a triangle;
/// without `normals`, area-weighted vertex normals are computed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TriangleMesh {
    pub positions: Vec<Vec3>,
    pub normals: Option<Vec<Vec3>>,
    pub uvs: Option<Vec<[f64; 2]>>,
    pub indices: Option<Vec<u32>>,
}

impl TriangleMesh {
    pub fn triangle_count(&self) -> u64 {
        match &self.indices {
            Some(i) => i.len() as u64 / 3,
            None => self.positions.len() as u64 / 3,
        }
    }
}

pub const DEFAULT_SPHERE: Mesh = Mesh::Sphere {
    radius: 1.0,
    segments: 64,
    rings: 32,
};
pub const DEFAULT_PLANE: Mesh = Mesh::Plane {
    size: [2.0, 2.0],
    subdivisions: 1,
};
pub const DEFAULT_CUBE: Mesh = Mesh::Cube { size: 2.0 };
pub const DEFAULT_TORUS: Mesh = Mesh::Torus {
    major: 1.0,
    minor: 0.25,
    segments: 64,
    rings: 32,
};

impl Mesh {
    /// The segments and rings of a sphere or torus (a plane: its subdivisions twice); `None`
    /// for the meshes the project does not tessellate.
    pub fn tessellation(&self) -> Option<(u32, u32)> {
        match self {
            Mesh::Sphere {
                segments, rings, ..
            }
            | Mesh::Torus {
                segments, rings, ..
            } => Some((*segments, *rings)),
            Mesh::Plane { subdivisions, .. } => Some((*subdivisions, *subdivisions)),
            _ => None,
        }
    }

    /// Sets a sphere's or torus's segments and rings (a plane's subdivisions to `segments`);
    /// the meshes the project does not tessellate are left as they are (`false`).
    pub fn set_tessellation(&mut self, segments: u32, rings: u32) -> bool {
        match self {
            Mesh::Sphere {
                segments: s,
                rings: r,
                ..
            }
            | Mesh::Torus {
                segments: s,
                rings: r,
                ..
            } => (*s, *r) = (segments, rings),
            Mesh::Plane { subdivisions, .. } => *subdivisions = segments,
            _ => return false,
        }
        true
    }

    /// Triangles this mesh tessellates into on the GPU (glTF counted after import).
    pub fn triangle_count(&self) -> u64 {
        match self {
            Mesh::Sphere {
                segments, rings, ..
            }
            | Mesh::Torus {
                segments, rings, ..
            } => 2 * *segments as u64 * *rings as u64,
            Mesh::Plane { subdivisions, .. } => 2 * (*subdivisions as u64).pow(2),
            Mesh::Cube { .. } => 12,
            Mesh::Gltf(_) => 0,
            Mesh::Triangles(t) => t.triangle_count(),
        }
    }
}

/// M = T · Rz · Ry · Rx · S (rotate about X first).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Transform {
    pub translate: Vec3,
    pub rotate_deg: Vec3,
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self {
            translate: [0.0; 3],
            rotate_deg: [0.0; 3],
            scale: [1.0; 3],
        }
    }
}

impl Transform {
    /// The object-to-world matrix, row-major-free: a glam f64 matrix (column-major).
    pub fn matrix(&self) -> glam::DMat4 {
        let [rx, ry, rz] = self.rotate_deg.map(f64::to_radians);
        glam::DMat4::from_translation(self.translate.into())
            * glam::DMat4::from_rotation_z(rz)
            * glam::DMat4::from_rotation_y(ry)
            * glam::DMat4::from_rotation_x(rx)
            * glam::DMat4::from_scale(self.scale.into())
    }

    /// The inverse transpose of the upper 3×3 of [`Self::matrix`], for normals. A singular
    /// transform (a zero scale) gives a zero matrix; renderers must guard the zero normal.
    pub fn normal_matrix(&self) -> glam::DMat3 {
        let m = glam::DMat3::from_mat4(self.matrix());
        let det = m.determinant();
        if det.abs() < 1e-300 || !det.is_finite() {
            return glam::DMat3::ZERO;
        }
        m.inverse().transpose()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Environment {
    pub map: Texture,
    pub projection: Projection,
    pub intensity: f64,
    pub background: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    Equirect,
    Sphere,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RenderSettings {
    pub shading: ShadingChoice,
    pub specular: SpecularModel,
    /// 1 or 4.
    pub msaa: u32,
    pub encoding: Encoding,
    /// The mean FLIP of the whole frame `"auto"` must stay within: finite, in (0, 1]. Left out
    /// of canonical JSON at its default, so scenes written before the field keep their ids.
    #[serde(skip_serializing_if = "is_default_error_budget")]
    pub error_budget: f64,
}

/// `render.error_budget` when a scene does not give it.
pub const DEFAULT_ERROR_BUDGET: f64 = 0.005;

fn is_default_error_budget(budget: &f64) -> bool {
    *budget == DEFAULT_ERROR_BUDGET
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            shading: ShadingChoice::Method(Shading::Phong),
            specular: SpecularModel::Phong,
            msaa: 1,
            encoding: Encoding::Srgb,
            error_budget: DEFAULT_ERROR_BUDGET,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shading {
    Flat,
    Gouraud,
    Phong,
}

impl Shading {
    pub const ALL: [Shading; 3] = [Shading::Flat, Shading::Gouraud, Shading::Phong];

    /// The name the format spells (`"flat"`, `"gouraud"`, `"phong"`).
    pub fn name(self) -> &'static str {
        match self {
            Shading::Flat => "flat",
            Shading::Gouraud => "gouraud",
            Shading::Phong => "phong",
        }
    }
}

/// What `render.shading` or an object's `shading` asks for: one method, or `"auto"`, which
/// the lab's model resolves into a method (and, for spheres and tori, a tessellation) per
/// object before anything is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShadingChoice {
    Method(Shading),
    Auto,
}

impl ShadingChoice {
    /// The method, or `None` for an unresolved `"auto"`.
    pub fn method(self) -> Option<Shading> {
        match self {
            ShadingChoice::Method(s) => Some(s),
            ShadingChoice::Auto => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ShadingChoice::Method(s) => s.name(),
            ShadingChoice::Auto => "auto",
        }
    }
}

impl From<Shading> for ShadingChoice {
    fn from(s: Shading) -> Self {
        ShadingChoice::Method(s)
    }
}

impl Serialize for ShadingChoice {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for ShadingChoice {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        match name.as_str() {
            "auto" => Ok(ShadingChoice::Auto),
            "flat" => Ok(ShadingChoice::Method(Shading::Flat)),
            "gouraud" => Ok(ShadingChoice::Method(Shading::Gouraud)),
            "phong" => Ok(ShadingChoice::Method(Shading::Phong)),
            other => Err(serde::de::Error::unknown_variant(
                other,
                &["flat", "gouraud", "phong", "auto"],
            )),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpecularModel {
    Phong,
    Blinn,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    Srgb,
    Linear,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CustomShader {
    pub wgsl: String,
}
