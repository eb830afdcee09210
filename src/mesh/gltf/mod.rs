//! glTF 2.0 import: `.gltf` JSON (buffers and images only as `data:` URIs) and `.glb`, into
//! triangle meshes with the node transforms baked in, and the materials the scene format maps.
//!
//! The `gltf` crate's JSON model does the parsing; everything after that is checked here,
//! because the bytes are hostile until shown otherwise: every index is looked up with `get`,
//! every byte range is computed with checked arithmetic and compared with its buffer view and
//! buffer before anything is read, and every count is held against [`GltfLimits`] before anything
//! is allocated. The crate's own GLB splitter and `import` functions are not used (the former
//! underflows on a short header, the latter read files). Nothing a file names is fetched or read:
//! external URIs are refused.
//!
//! Conventions: glTF's UV origin is the top-left texel, the project's too, so UVs pass through;
//! tangents missing from the file come from MikkTSpace ([`super::tangents`]), with the bitangent
//! B = w·(N × T) along image up. See `docs/gltf.md`.
//!
//! The importer's parts: `container` (the `.glb` chunks, the JSON's size, buffers and buffer
//! views), `nodes` (the node graph and world transforms), `primitives` (a mesh primitive
//! into an object-space triangle list), `accessors` (every accessor checked before it is read)
//! and `materials` (materials, textures, images).

mod accessors;
mod container;
mod materials;
mod nodes;
mod primitives;

use super::MeshData;
use crate::scene::model::{MAX_TEXTURE_SIDE, MAX_TRIANGLES};
use crate::scene::source::{AssetSource, GLTF_BINARY_MIME, GLTF_JSON_MIME};
pub use container::SUPPORTED_EXTENSIONS;
use container::{count_json_values, split_glb};
use glam::DMat3;
use gltf::json;
pub use materials::UvTransform;
use std::borrow::Cow;
use std::collections::HashMap;
use std::fmt;
use std::rc::Rc;
use std::sync::Arc;

/// Everything imported from one asset: a primitive per (node, mesh primitive) pair, in world
/// space, and what was skipped or ignored on the way.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfModel {
    pub primitives: Vec<GltfPrimitive>,
    /// Legal content that the importer skips or ignores (points and lines, skins, morph
    /// targets, unsupported optional extensions), one sentence each.
    pub warnings: Vec<String>,
}

impl GltfModel {
    pub fn triangle_count(&self) -> u64 {
        self.primitives
            .iter()
            .map(|p| p.mesh.triangle_count() as u64)
            .sum()
    }
}

/// One mesh primitive under one node: positions by the node's world matrix M, normals by its
/// inverse transpose (normalised), tangents' xyz by M (normalised) with w negated when
/// det M < 0. A mirroring M also reverses each triangle's winding, which keeps the front face
/// counter-clockwise and the normals outward.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfPrimitive {
    pub mesh: MeshData,
    pub material: GltfMaterial,
}

/// The part of a glTF material the scene format maps: `base_color` (baseColorFactor, linear
/// RGBA) → k_d, `base_color_texture` → the diffuse map (sRGB), `normal_texture` → the normal
/// map (linear), with `normal_scale` (normalTexture.scale, which scales the map's X and Y);
/// `emissive` (emissiveFactor × KHR_materials_emissive_strength) → the emission k_e,
/// `emissive_texture` → the emission map (sRGB); `unlit` (KHR_materials_unlit): the base
/// colour is emitted and nothing is lit. `uv_transform` (KHR_texture_transform) has already
/// been applied to the primitive's UVs.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfMaterial {
    pub base_color: [f64; 4],
    pub base_color_texture: Option<EmbeddedImage>,
    pub normal_texture: Option<EmbeddedImage>,
    pub normal_scale: f64,
    pub double_sided: bool,
    pub emissive: [f64; 3],
    pub emissive_texture: Option<EmbeddedImage>,
    pub unlit: bool,
    pub uv_transform: Option<UvTransform>,
}

/// glTF's default material: white, untextured, single-sided.
impl Default for GltfMaterial {
    fn default() -> Self {
        GltfMaterial {
            base_color: [1.0; 4],
            base_color_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            double_sided: false,
            emissive: [0.0; 3],
            emissive_texture: None,
            unlit: false,
            uv_transform: None,
        }
    }
}

/// The undecoded bytes of a PNG or JPEG image from the asset, shared by every material that
/// uses it. Only the signature and header have been checked (`format` from the signature,
/// `width`, `height` from the header); decoding, with its own limits, is the texture loader's.
#[derive(Clone, PartialEq, Eq)]
pub struct EmbeddedImage {
    pub bytes: Arc<[u8]>,
    pub format: crate::texture::ImageFormat,
    pub width: u32,
    pub height: u32,
}

impl fmt::Debug for EmbeddedImage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "EmbeddedImage({}×{} {}, {} bytes)",
            self.width,
            self.height,
            self.format.name(),
            self.bytes.len()
        )
    }
}

/// What one asset may cost. Every limit is checked before the memory it bounds is allocated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GltfLimits {
    /// Triangles over every primitive of every node (a mesh used by two nodes counts twice).
    /// Pass the scene's remaining budget when the asset is one object among others.
    pub max_triangles: u64,
    /// Output vertices over every primitive of every node.
    pub max_vertices: u64,
    /// The asset's size (`.gltf` JSON or `.glb`), in bytes.
    pub max_bytes: usize,
    /// (node, primitive) pairs visited, empty ones included: bounds the work of a hierarchy that
    /// instances a mesh of many primitives many times.
    pub max_primitives: usize,
    /// JSON values (objects, arrays, strings, numbers, …) in the glTF JSON. The parsed form of a
    /// value can be some hundred times the size of its text (`{}` as a node is 224 bytes), so the
    /// count is checked in a pass that allocates nothing, before the real parse.
    pub max_json_values: usize,
    /// An embedded image's width and height, from its PNG or JPEG header.
    pub max_image_side: u32,
}

impl Default for GltfLimits {
    /// The scene's triangle budget (4 million), 64 MiB of input.
    fn default() -> Self {
        GltfLimits {
            max_triangles: MAX_TRIANGLES,
            max_vertices: 3 * MAX_TRIANGLES,
            max_bytes: 64 * 1024 * 1024,
            max_primitives: 65_536,
            max_json_values: 250_000,
            max_image_side: MAX_TEXTURE_SIDE,
        }
    }
}

/// Why an asset was refused. Every message says where in the asset (a JSON path such as
/// `meshes[0].primitives[1].indices`) and what was expected.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GltfError {
    #[error("the glTF asset is {bytes} bytes; at most {max} are allowed")]
    TooLarge { bytes: usize, max: usize },
    #[error(
        "not a glTF asset: the bytes are neither binary glTF (a `.glb`, starting with `glTF`) \
         nor glTF JSON ({0})"
    )]
    NotGltf(String),
    #[error("malformed binary glTF (.glb): {0}")]
    Glb(String),
    #[error("the glTF JSON is not a glTF 2.0 document: {0}")]
    Json(String),
    #[error("glTF 1.0 is not supported; convert it to 2.0 (for example with the Khronos glTF-Pipeline or Blender's importer and exporter)")]
    Version1,
    #[error("{what}[{index}]: external URIs are refused: the importer reads no file and fetches nothing (uri `{uri}`); embed the data as a base64 `data:` URI or use a .glb")]
    ExternalUri {
        what: &'static str,
        index: usize,
        uri: String,
    },
    #[error("{path}: {message}")]
    Unsupported { path: String, message: String },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    #[error("{0}")]
    Limit(String),
    #[error("the glTF asset has no triangles to draw{0}")]
    NoTriangles(String),
}

fn invalid(path: impl Into<String>, message: impl Into<String>) -> GltfError {
    GltfError::Invalid {
        path: path.into(),
        message: message.into(),
    }
}

fn unsupported(path: impl Into<String>, message: impl Into<String>) -> GltfError {
    GltfError::Unsupported {
        path: path.into(),
        message: message.into(),
    }
}

/// Imports a `.gltf` (JSON; buffers and images as base64 `data:` URIs) or a `.glb`, told apart
/// by the `glTF` magic. Every mesh primitive of the default scene (the first scene when none is
/// named; every root node when there are no scenes; every mesh once when there are no nodes).
pub fn import(bytes: &[u8], limits: &GltfLimits) -> Result<GltfModel, GltfError> {
    if bytes.len() > limits.max_bytes {
        return Err(GltfError::TooLarge {
            bytes: bytes.len(),
            max: limits.max_bytes,
        });
    }
    let (json_bytes, bin) = if bytes.starts_with(b"glTF") {
        split_glb(bytes)?
    } else {
        (bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes), None)
    };
    count_json_values(json_bytes, limits.max_json_values, bin.is_some())?;
    let root: json::Root = serde_json::from_slice(json_bytes).map_err(|e| {
        if container::is_gltf_1(json_bytes) {
            GltfError::Version1
        } else {
            GltfError::Json(e.to_string())
        }
    })?;
    let mut importer = Importer::new(&root, bin, limits)?;
    if root
        .extensions_used
        .iter()
        .any(|e| e == "KHR_texture_transform")
    {
        importer.normal_transforms = materials::normal_texture_transforms(json_bytes)?;
    }
    importer.run()
}

/// Imports a glTF given as a `data:model/gltf+json;base64,…` or `data:model/gltf-binary;base64,…`
/// URI (how a scene embeds one). `builtin:` and `asset:` sources must be resolved to bytes by
/// the caller and passed to [`import`].
pub fn import_data_uri(src: &str, limits: &GltfLimits) -> Result<GltfModel, GltfError> {
    let Some(AssetSource::Data { mime, base64 }) = AssetSource::parse(src) else {
        return Err(unsupported(
            "",
            "expected a `data:model/gltf+json;base64,…` or `data:model/gltf-binary;base64,…` \
             URI (builtin and uploaded assets are resolved by the caller)",
        ));
    };
    if !mime.eq_ignore_ascii_case(GLTF_JSON_MIME) && !mime.eq_ignore_ascii_case(GLTF_BINARY_MIME) {
        return Err(unsupported(
            "",
            format!("a data URI of type `{mime}` is not a glTF asset"),
        ));
    }
    // Base64 decodes to three bytes per four characters: refuse before decoding.
    let decoded_len = base64.len() / 4 * 3;
    if decoded_len > limits.max_bytes.saturating_add(3) {
        return Err(GltfError::TooLarge {
            bytes: decoded_len,
            max: limits.max_bytes,
        });
    }
    let bytes = AssetSource::Data { mime, base64 }
        .decode()
        .ok_or_else(|| invalid("", "the data URI's payload is not valid base64"))?;
    import(&bytes, limits)
}

/// A primitive decoded in object space (tangents included), shared by every node using it.
type ObjectMesh = Rc<MeshData>;

struct Importer<'a> {
    root: &'a json::Root,
    /// Each buffer's bytes, cut to its `byteLength`.
    buffers: Vec<Cow<'a, [u8]>>,
    limits: &'a GltfLimits,
    warnings: Vec<String>,
    images: HashMap<usize, EmbeddedImage>,
    materials: HashMap<usize, GltfMaterial>,
    object_meshes: HashMap<(usize, usize), ObjectMesh>,
    /// Each material's `normalTexture.extensions.KHR_texture_transform` (read apart: gltf-json
    /// types the extension on textureInfo only), when the asset uses the extension.
    normal_transforms: Vec<Option<serde_json::Value>>,
    triangles: u64,
    vertices: u64,
    visited_primitives: usize,
}

impl Importer<'_> {
    fn run(mut self) -> Result<GltfModel, GltfError> {
        let mut primitives = Vec::new();
        for (mesh, world, node) in self.instances()? {
            let linear = DMat3::from_mat4(world);
            let det = linear.determinant();
            let normal_matrix = linear.inverse().transpose();
            if !(det.abs() > 0.0) || !normal_matrix.is_finite() {
                self.warnings.push(format!(
                    "nodes[{}]: the world transform is singular (determinant {det:e}); its mesh is \
                     skipped",
                    node.unwrap_or(0)
                ));
                continue;
            }
            let Some(json_mesh) = self.root.meshes.get(mesh) else {
                let path = node.map_or(String::new(), |n| format!("nodes[{n}].mesh"));
                return Err(invalid(
                    path,
                    format!(
                        "names mesh {mesh}, but the asset has {}",
                        count(self.root.meshes.len(), "mesh", "meshes")
                    ),
                ));
            };
            if json_mesh.primitives.iter().any(|p| p.targets.is_some()) {
                self.warn_once(format!(
                    "meshes[{mesh}]: morph targets are ignored (the base shape is drawn)"
                ));
            }
            for index in 0..json_mesh.primitives.len() {
                if let Some(p) = self.primitive(mesh, index, &world)? {
                    primitives.push(p);
                }
            }
        }
        if primitives.is_empty() {
            let why = if self.warnings.is_empty() {
                String::new()
            } else {
                format!(" ({})", self.warnings.join("; "))
            };
            return Err(GltfError::NoTriangles(why));
        }
        Ok(GltfModel {
            primitives,
            warnings: self.warnings,
        })
    }

    fn warn_once(&mut self, warning: String) {
        if !self.warnings.contains(&warning) {
            self.warnings.push(warning);
        }
    }
}

/// "1 mesh", "3 meshes".
fn count(n: usize, one: &str, many: &str) -> String {
    if n == 1 {
        format!("1 {one}")
    } else {
        format!("{n} {many}")
    }
}

fn count_of(n: usize, one: &str) -> String {
    count(n, one, &format!("{one}s"))
}
