//! The validated scene model: plain data, every default filled in, every range already checked.
//!
//! Nothing here knows about JSON paths or wgpu. [`super::parse`] builds these from JSON and is
//! the only way in from the outside; renderers take a `&Scene` and trust it.
//!
//! Long for one concern: every type of the format with its defaults and limits, and the tests
//! that hold the types' key lists to the format document.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// Declares a struct of the format with `FIELDS`, the keys of its JSON object in declaration
/// order (the order messages list them in). A key is its field's name, as serde writes it: no
/// field here is renamed. A field marked `#[serde(skip)]` is not part of the format, and one
/// marked `#[serde(flatten)]` brings its own type's keys; neither is listed. The tests below
/// hold every list to what serde writes.
macro_rules! format_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident { $($body:tt)* }
    ) => {
        $(#[$meta])*
        pub struct $name { $($body)* }

        impl $name {
            /// The keys of this object in the scene format, in declaration order.
            pub const FIELDS: &'static [&'static str] = format_struct!(@keys [] keep $($body)*);
        }
    };
    // A field's attributes one at a time, then the field: listed unless an attribute said not.
    (@keys [$($key:expr,)*] $keep:ident #[serde(skip)] $($rest:tt)*) => {
        format_struct!(@keys [$($key,)*] skip $($rest)*)
    };
    (@keys [$($key:expr,)*] $keep:ident #[serde(flatten)] $($rest:tt)*) => {
        format_struct!(@keys [$($key,)*] skip $($rest)*)
    };
    (@keys [$($key:expr,)*] $keep:ident #[$attr:meta] $($rest:tt)*) => {
        format_struct!(@keys [$($key,)*] $keep $($rest)*)
    };
    (@keys [$($key:expr,)*] keep pub $field:ident : $ty:ty, $($rest:tt)*) => {
        format_struct!(@keys [$($key,)* stringify!($field),] keep $($rest)*)
    };
    (@keys [$($key:expr,)*] skip pub $field:ident : $ty:ty, $($rest:tt)*) => {
        format_struct!(@keys [$($key,)*] keep $($rest)*)
    };
    (@keys [$($key:expr,)*] keep) => {
        &[$($key),*]
    };
}

/// Declares an enum of the format whose variants are named by a key (`"sphere" => Sphere {..}`):
/// serde writes each variant under its key (the variant's `rename`), `KINDS` lists the keys in
/// declaration order, `fields_of(key)` gives a struct variant's keys (its field names, as for
/// `format_struct!`) and `key()` a value's. With `tag = "…";` first, the enum is internally
/// tagged: its key is written under `TAG`, beside the variant's fields.
macro_rules! format_enum {
    (
        $(tag = $tag:literal;)?
        $(#[$meta:meta])*
        pub enum $name:ident {
            $( $(#[$variant_meta:meta])* $key:literal => $variant:ident $body:tt, )*
        }
    ) => {
        $(#[$meta])*
        $(#[serde(tag = $tag)])?
        pub enum $name {
            $( $(#[$variant_meta])* #[serde(rename = $key)] $variant $body, )*
        }

        impl $name {
            $(
                /// The key that names the variant, beside the variant's own fields.
                pub const TAG: &'static str = $tag;
            )?
            /// The variants' keys, in declaration order.
            pub const KINDS: &'static [&'static str] = &[$($key),*];

            /// The keys of the variant named `key`: a struct variant's field names; none for a
            /// newtype variant (its value is not an object of this enum's) or an unknown key.
            pub fn fields_of(key: &str) -> &'static [&'static str] {
                match key {
                    $($key => format_enum!(@fields $body),)*
                    _ => &[],
                }
            }

            /// This value's variant key.
            pub fn key(&self) -> &'static str {
                match self {
                    $($name::$variant { .. } => $key,)*
                }
            }
        }
    };
    (@fields { $($(#[$field_meta:meta])* $field:ident : $ty:ty),* $(,)? }) => {
        &[$(stringify!($field)),*]
    };
    (@fields ( $($ty:ty),* $(,)? )) => {
        &[]
    };
}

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
/// The largest coordinate (a position, a translation, a scale factor, a vertex): a distance
/// between two such points, squared, stays below f32's largest value (3.4e38), as every
/// length on the GPU is computed (docs/scene-format.md#finite-numbers).
pub const MAX_COORDINATE: f64 = 1e18;
/// The brightest light or ambient colour channel and environment intensity: sixteen lights at
/// the attenuation guard's largest factor (10⁶), diffuse plus specular, stay below f32's
/// largest value, so no sum or product in the equation overflows.
pub const MAX_RADIANCE: f64 = 1e30;
/// The shortest direction accepted: the shaders' `MIN_VECTOR_LENGTH_SQ` guard (10⁻²⁴) is
/// this length squared; a shorter one would be normalised by one renderer and refused by the
/// other's guard.
pub const MIN_DIRECTION_LENGTH: f64 = 1e-12;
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

format_struct! {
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
    /// `crate::auto::resolve`).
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

format_struct! {
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub struct Image {
        pub width: u32,
        pub height: u32,
        pub background: Rgb,
    }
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

format_struct! {
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub struct Camera {
        pub eye: Vec3,
        pub target: Vec3,
        pub up: Vec3,
        pub fov_y_deg: f64,
        pub near: f64,
        pub far: f64,
    }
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

format_struct! {
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub struct Light {
        /// L_d
        pub diffuse: Rgb,
        /// L_s
        pub specular: Rgb,
        #[serde(flatten)]
        pub kind: LightKind,
    }
}

format_enum! {
    tag = "type";
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub enum LightKind {
        /// `direction` is the direction the light travels.
        "directional" => Directional { direction: Vec3 },
        "point" => Point {
            position: Vec3,
            attenuation: Attenuation,
        },
        "spot" => Spot {
            position: Vec3,
            direction: Vec3,
            cutoff_deg: f64,
            exponent: f64,
            attenuation: Attenuation,
        },
    }
}

impl LightKind {
    /// The light's `type`.
    pub fn type_name(&self) -> &'static str {
        self.key()
    }
}

format_struct! {
    /// f_att = 1 / (quadratic·d² + linear·d + constant); all ≥ 0, not all 0.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize)]
    pub struct Attenuation {
        pub constant: f64,
        pub linear: f64,
        pub quadratic: f64,
    }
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

format_struct! {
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
        /// k_e: light the surface emits, added unlit (OpenGL's GL_EMISSION; docs/scene-format.md).
        /// Canonical JSON writes it (and its map) only when set, so that every scene without
        /// emission keeps the content id it had before the field existed.
        #[serde(skip_serializing_if = "is_black")]
        pub emission: Rgb,
        /// An sRGB map multiplying k_e per fragment.
        #[serde(skip_serializing_if = "Option::is_none")]
        pub emission_map: Option<Texture>,
    }
}

fn is_black(rgb: &Rgb) -> bool {
    *rgb == [0.0; 3]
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
    emission: [0.0, 0.0, 0.0],
    emission_map: None,
};

impl Default for Material {
    fn default() -> Self {
        DEFAULT_MATERIAL
    }
}

format_struct! {
    /// A texture reference: `builtin:NAME`, an uploaded asset id, or a `data:image/png;base64,…`
    /// URI.
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub struct Texture {
        pub src: String,
        pub filter: Filter,
        pub mipmaps: bool,
    }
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

format_struct! {
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub struct Object {
        pub mesh: Mesh,
        pub material: MaterialRef,
        pub transform: Transform,
        /// Overrides `render.shading` for this object.
        pub shading: Option<ShadingChoice>,
    }
}

// An inline material is most of an object (272 bytes against a name's 24); a scene holds at most
// 256 objects, so boxing it would buy nothing measurable and cost every constructor a `Box`.
#[allow(clippy::large_enum_variant)]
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

format_enum! {
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub enum Mesh {
        /// UV sphere centred at the origin (defaults 1, 64, 32).
        "sphere" => Sphere {
            radius: f64,
            segments: u32,
            rings: u32,
        },
        /// XZ plane at y = 0 facing +Y, centred; `size` = [sx, sz].
        "plane" => Plane { size: [f64; 2], subdivisions: u32 },
        /// Axis-aligned cube centred at the origin; `size` is the edge length.
        "cube" => Cube { size: f64 },
        /// Torus around the Y axis: `major` radius of the ring, `minor` radius of the tube.
        "torus" => Torus {
            major: f64,
            minor: f64,
            segments: u32,
            rings: u32,
        },
        /// A glTF 2.0 asset, named like a texture.
        "gltf" => Gltf(String),
        /// An inline triangle mesh (a shadelab extension, for small test meshes).
        "triangles" => Triangles(TriangleMesh),
    }
}

format_struct! {
    /// Inline triangles in object space. Without `indices`, every three positions are a triangle;
    /// without `normals`, area-weighted vertex normals are computed.
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub struct TriangleMesh {
        pub positions: Vec<Vec3>,
        pub normals: Option<Vec<Vec3>>,
        pub uvs: Option<Vec<[f64; 2]>>,
        pub indices: Option<Vec<u32>>,
    }
}

impl Mesh {
    /// The farthest a point of the mesh is from its object-space origin (`None` for a glTF
    /// asset, whose positions are known only once it is loaded).
    pub fn extent(&self) -> Option<f64> {
        let norm = |p: &[f64]| p.iter().map(|c| c * c).sum::<f64>().sqrt();
        match self {
            Mesh::Sphere { radius, .. } => Some(*radius),
            Mesh::Plane { size, .. } => Some(norm(&[size[0] / 2.0, size[1] / 2.0])),
            Mesh::Cube { size } => Some(size / 2.0 * 3f64.sqrt()),
            Mesh::Torus { major, minor, .. } => Some(major + minor),
            Mesh::Gltf(_) => None,
            Mesh::Triangles(t) => Some(t.positions.iter().map(|p| norm(p)).fold(0.0, f64::max)),
        }
    }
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

format_struct! {
    /// M = T · Rz · Ry · Rx · S (rotate about X first).
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub struct Transform {
        pub translate: Vec3,
        pub rotate_deg: Vec3,
        pub scale: Vec3,
    }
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

format_struct! {
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub struct Environment {
        pub map: Texture,
        pub projection: Projection,
        pub intensity: f64,
        pub background: bool,
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    Equirect,
    Sphere,
}

format_struct! {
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

format_struct! {
    #[derive(Clone, Debug, PartialEq, Serialize)]
    pub struct CustomShader {
        pub wgsl: String,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use serde_json::Value;

    /// Whether `listed` names each key of the JSON object `written` exactly once, and nothing
    /// else; the error says what differs.
    pub(crate) fn same_keys(listed: &[&str], written: &Value) -> Result<(), String> {
        let Some(object) = written.as_object() else {
            return Err(format!("not a JSON object: {written}"));
        };
        let mut sorted = listed.to_vec();
        sorted.sort_unstable();
        if sorted.windows(2).any(|w| w[0] == w[1]) {
            return Err(format!("a key is listed twice: {listed:?}"));
        }
        let missing: Vec<&String> = object
            .keys()
            .filter(|k| !listed.contains(&k.as_str()))
            .collect();
        let extra: Vec<&&str> = listed
            .iter()
            .filter(|k| !object.contains_key(**k))
            .collect();
        if missing.is_empty() && extra.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "written but not listed: {missing:?}; listed but not written: {extra:?}"
            ))
        }
    }

    /// A light of each type, every mesh kind, every optional part present, and a non-default
    /// error budget: a scene whose canonical JSON writes every key of the format.
    fn full_scene() -> Scene {
        let texture = Some(Texture::new("builtin:checker"));
        let material = Material {
            diffuse_map: texture.clone(),
            bump_map: texture.clone(),
            normal_map: texture.clone(),
            emission: [0.5, 0.25, 0.0],
            emission_map: texture,
            ..DEFAULT_MATERIAL
        };
        let light = |kind| Light {
            diffuse: [1.0; 3],
            specular: [1.0; 3],
            kind,
        };
        let triangles = TriangleMesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            normals: None,
            uvs: None,
            indices: None,
        };
        let meshes = [
            DEFAULT_SPHERE,
            DEFAULT_PLANE,
            DEFAULT_CUBE,
            DEFAULT_TORUS,
            Mesh::Gltf("builtin:uv-sphere".into()),
            Mesh::Triangles(triangles),
        ];
        Scene {
            lights: vec![
                light(LightKind::Directional {
                    direction: [0.0, -1.0, 0.0],
                }),
                light(LightKind::Point {
                    position: [0.0, 1.0, 0.0],
                    attenuation: Attenuation::default(),
                }),
                light(LightKind::Spot {
                    position: [0.0, 1.0, 0.0],
                    direction: [0.0, -1.0, 0.0],
                    cutoff_deg: 30.0,
                    exponent: 2.0,
                    attenuation: Attenuation::default(),
                }),
            ],
            materials: BTreeMap::from([("m".to_owned(), material.clone())]),
            objects: meshes
                .into_iter()
                .map(|mesh| Object {
                    mesh,
                    material: MaterialRef::Inline(material.clone()),
                    transform: Transform::default(),
                    shading: Some(ShadingChoice::Method(Shading::Flat)),
                })
                .collect(),
            environment: Some(Environment {
                map: Texture::new("builtin:environment"),
                projection: Projection::Equirect,
                intensity: 1.0,
                background: false,
            }),
            render: RenderSettings {
                error_budget: 0.01,
                ..RenderSettings::default()
            },
            shader: Some(CustomShader { wgsl: "x".into() }),
            ..Scene::default()
        }
    }

    fn canonical(scene: &Scene) -> Value {
        serde_json::from_str(&scene.canonical_json()).expect("canonical JSON is JSON")
    }

    /// Every key list of the model against the keys the scene's canonical JSON writes.
    fn check_scene(json: &Value) -> Result<(), String> {
        let at = |what: &str, r: Result<(), String>| r.map_err(|e| format!("{what}: {e}"));
        at("scene", same_keys(Scene::FIELDS, json))?;
        at("image", same_keys(Image::FIELDS, &json["image"]))?;
        at("camera", same_keys(Camera::FIELDS, &json["camera"]))?;
        at("render", same_keys(RenderSettings::FIELDS, &json["render"]))?;
        let environment = &json["environment"];
        at("environment", same_keys(Environment::FIELDS, environment))?;
        at("texture", same_keys(Texture::FIELDS, &environment["map"]))?;
        at("shader", same_keys(CustomShader::FIELDS, &json["shader"]))?;
        for material in json["materials"]
            .as_object()
            .into_iter()
            .flat_map(|m| m.values())
        {
            at("material", same_keys(Material::FIELDS, material))?;
        }
        let mut light_kinds = Vec::new();
        for light in json["lights"].as_array().into_iter().flatten() {
            let kind = light[LightKind::TAG].as_str().unwrap_or_default();
            let mut keys = vec![LightKind::TAG];
            keys.extend(LightKind::fields_of(kind));
            keys.extend(Light::FIELDS);
            at(kind, same_keys(&keys, light))?;
            if let Some(attenuation) = light.get("attenuation") {
                at("attenuation", same_keys(Attenuation::FIELDS, attenuation))?;
            }
            light_kinds.push(kind.to_owned());
        }
        if light_kinds != LightKind::KINDS {
            return Err(format!("light types written: {light_kinds:?}"));
        }
        let mut mesh_kinds = Vec::new();
        for object in json["objects"].as_array().into_iter().flatten() {
            at("object", same_keys(Object::FIELDS, object))?;
            at(
                "transform",
                same_keys(Transform::FIELDS, &object["transform"]),
            )?;
            let mesh = object["mesh"].as_object().cloned().unwrap_or_default();
            let (kind, value) = mesh.iter().next().ok_or("an empty mesh")?;
            match kind.as_str() {
                // The newtype variants: a source string, and an object of TriangleMesh's.
                "gltf" if value.is_string() => {}
                "triangles" => at(kind, same_keys(TriangleMesh::FIELDS, value))?,
                _ => at(kind, same_keys(Mesh::fields_of(kind), value))?,
            }
            mesh_kinds.push(kind.clone());
        }
        if mesh_kinds != Mesh::KINDS {
            return Err(format!("mesh kinds written: {mesh_kinds:?}"));
        }
        Ok(())
    }

    #[test]
    fn every_key_list_is_what_serde_writes() {
        assert_eq!(check_scene(&canonical(&full_scene())), Ok(()));
        // Canonical JSON leaves `render.error_budget` out at its default (canonical.rs): the
        // one key of a default scene's objects that is not always written.
        let render = &canonical(&Scene::default())["render"];
        let without: Vec<&str> = RenderSettings::FIELDS
            .iter()
            .copied()
            .filter(|&k| k != "error_budget")
            .collect();
        assert_eq!(same_keys(&without, render), Ok(()));
    }

    #[test]
    fn the_key_check_catches_a_wrong_list() {
        let json = canonical(&full_scene());
        let camera = &json["camera"];
        // Negative controls: a key missing, a key too many, a key twice.
        assert!(same_keys(&Camera::FIELDS[1..], camera).is_err());
        let mut extra = Camera::FIELDS.to_vec();
        extra.push("zoom");
        assert!(same_keys(&extra, camera).is_err());
        let mut twice = Camera::FIELDS.to_vec();
        twice.push(Camera::FIELDS[0]);
        assert!(same_keys(&twice, camera).is_err());
        // Another light type's keys for a point light.
        let point = &json["lights"][1];
        let mut spot = vec![LightKind::TAG];
        spot.extend(LightKind::fields_of("spot"));
        spot.extend(Light::FIELDS);
        assert!(same_keys(&spot, point).is_err());
        // A scene missing a mesh kind is caught too.
        let mut scene = full_scene();
        scene.objects.pop();
        assert!(check_scene(&canonical(&scene)).is_err());
    }

    format_struct! {
        #[derive(Serialize)]
        pub struct Renamed {
            /// A documented field.
            pub kept: u32,
            #[serde(rename = "other")]
            pub renamed: u32,
            #[serde(skip)]
            #[allow(dead_code)] // only here to be left out
            pub hidden: u32,
        }
    }

    #[test]
    fn a_renamed_field_fails_the_check() {
        // The macro lists field names, skips `#[serde(skip)]`, and cannot see a rename: the
        // check against what serde writes is what catches one (a negative control).
        assert_eq!(Renamed::FIELDS, ["kept", "renamed"]);
        let written = serde_json::to_value(Renamed {
            kept: 1,
            renamed: 2,
            hidden: 3,
        })
        .expect("serialises");
        assert!(same_keys(Renamed::FIELDS, &written).is_err());
        assert_eq!(same_keys(&["kept", "other"], &written), Ok(()));
    }
}
