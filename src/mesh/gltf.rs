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

use super::tangents::{assign_mikktspace, fallback_tangent};
use super::{flat_faces, MeshData};
use crate::scene::model::{MAX_TEXTURE_SIDE, MAX_TRIANGLES};
use crate::scene::source::{AssetSource, GLTF_BINARY_MIME, GLTF_JSON_MIME};
use glam::{DMat3, DMat4, DQuat, DVec3};
use gltf::json;
use json::accessor::{ComponentType, Type};
use json::mesh::{Mode, Semantic};
use json::validation::Checked;
use serde::de::{DeserializeSeed, MapAccess, SeqAccess, Visitor};
use std::borrow::Cow;
use std::cell::Cell;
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
/// map (linear), with `normal_scale` (normalTexture.scale, which scales the map's X and Y).
#[derive(Clone, Debug, PartialEq)]
pub struct GltfMaterial {
    pub base_color: [f64; 4],
    pub base_color_texture: Option<EmbeddedImage>,
    pub normal_texture: Option<EmbeddedImage>,
    pub normal_scale: f64,
    pub double_sided: bool,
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
        }
    }
}

/// The undecoded bytes of a PNG image from the asset, shared by every material that uses it.
/// Only the signature and header have been checked (`width`, `height` come from the header);
/// decoding, with its own limits, is the texture loader's job.
#[derive(Clone, PartialEq, Eq)]
pub struct EmbeddedImage {
    pub bytes: Arc<[u8]>,
    pub width: u32,
    pub height: u32,
}

impl fmt::Debug for EmbeddedImage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "EmbeddedImage({}×{} PNG, {} bytes)",
            self.width,
            self.height,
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
    /// An embedded image's width and height, from its PNG header.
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
    let root: json::Root =
        serde_json::from_slice(json_bytes).map_err(|e| GltfError::Json(e.to_string()))?;
    Importer::new(&root, bin, limits)?.run()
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

/// Splits a `.glb` into its JSON chunk and optional BIN chunk, checking every length against
/// the bytes actually there.
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), GltfError> {
    let u32_at = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(version), Some(length)) = (u32_at(4), u32_at(8)) else {
        return Err(GltfError::Glb(format!(
            "truncated: {} bytes, less than the 12-byte header",
            bytes.len()
        )));
    };
    if version != 2 {
        return Err(GltfError::Glb(format!(
            "version {version}; only binary glTF version 2 is supported"
        )));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(GltfError::Glb(format!(
            "truncated: the header says the file is {length} bytes, but it is {}",
            bytes.len()
        )));
    }
    let bytes = &bytes[..length];
    let (Some(json_len), Some(json_type)) = (u32_at(12), bytes.get(16..20)) else {
        return Err(GltfError::Glb(
            "truncated: the file ends before the JSON chunk's header".into(),
        ));
    };
    if json_type != b"JSON" {
        return Err(GltfError::Glb(
            "the first chunk must be the JSON chunk (type `JSON`)".into(),
        ));
    }
    let json_end = 20usize.saturating_add(json_len as usize);
    let Some(json) = bytes.get(20..json_end) else {
        return Err(GltfError::Glb(format!(
            "truncated: the JSON chunk claims {json_len} bytes, but only {} follow its header",
            length - 20
        )));
    };
    // Further chunks start 4-byte aligned; the first `BIN` one is the binary buffer, chunks of
    // other types are skipped (as the format asks).
    let mut at = json_end.saturating_add(3) & !3;
    let mut bin = None;
    while at < length {
        let (Some(chunk_len), Some(chunk_type)) = (u32_at(at), bytes.get(at + 4..at + 8)) else {
            return Err(GltfError::Glb(format!(
                "truncated: a chunk header at byte {at} is incomplete"
            )));
        };
        let start = at + 8;
        let end = start.saturating_add(chunk_len as usize);
        let Some(data) = bytes.get(start..end) else {
            return Err(GltfError::Glb(format!(
                "truncated: the chunk at byte {at} claims {chunk_len} bytes, but only {} follow \
                 its header",
                length - start
            )));
        };
        if chunk_type == b"BIN\0" && bin.is_none() {
            bin = Some(data);
        }
        at = end.saturating_add(3) & !3;
    }
    Ok((json, bin))
}

/// Counts the JSON's values without building anything, so that a document whose parsed form
/// would be huge is refused before it is parsed. Also the syntax check: bytes that are not JSON
/// are not a glTF asset.
fn count_json_values(json: &[u8], max: usize, in_glb: bool) -> Result<(), GltfError> {
    let left = Cell::new(max);
    let exceeded = Cell::new(false);
    let mut de = serde_json::Deserializer::from_slice(json);
    let result = CountValues {
        left: &left,
        exceeded: &exceeded,
    }
    .deserialize(&mut de)
    .and_then(|()| de.end());
    match result {
        Ok(()) => Ok(()),
        Err(_) if exceeded.get() => Err(GltfError::Limit(format!(
            "the glTF JSON has more than {max} values (objects, arrays, strings, numbers); at \
             most {max} are allowed"
        ))),
        Err(e) if in_glb => Err(GltfError::Glb(format!("the JSON chunk is not JSON: {e}"))),
        Err(e) => Err(GltfError::NotGltf(e.to_string())),
    }
}

#[derive(Clone, Copy)]
struct CountValues<'c> {
    left: &'c Cell<usize>,
    exceeded: &'c Cell<bool>,
}

impl CountValues<'_> {
    fn tick<E: serde::de::Error>(self) -> Result<(), E> {
        match self.left.get().checked_sub(1) {
            Some(left) => {
                self.left.set(left);
                Ok(())
            }
            None => {
                self.exceeded.set(true);
                Err(E::custom("too many JSON values"))
            }
        }
    }
}

impl<'de> DeserializeSeed<'de> for CountValues<'_> {
    type Value = ();
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for CountValues<'_> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_bool<E: serde::de::Error>(self, _: bool) -> Result<(), E> {
        self.tick()
    }
    fn visit_i64<E: serde::de::Error>(self, _: i64) -> Result<(), E> {
        self.tick()
    }
    fn visit_u64<E: serde::de::Error>(self, _: u64) -> Result<(), E> {
        self.tick()
    }
    fn visit_f64<E: serde::de::Error>(self, _: f64) -> Result<(), E> {
        self.tick()
    }
    fn visit_str<E: serde::de::Error>(self, _: &str) -> Result<(), E> {
        self.tick()
    }
    fn visit_unit<E: serde::de::Error>(self) -> Result<(), E> {
        self.tick()
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        self.tick()?;
        while seq.next_element_seed(self)?.is_some() {}
        Ok(())
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        self.tick()?;
        while map.next_key_seed(self)?.is_some() {
            map.next_value_seed(self)?;
        }
        Ok(())
    }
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
    triangles: u64,
    vertices: u64,
    visited_primitives: usize,
}

impl<'a> Importer<'a> {
    fn new(
        root: &'a json::Root,
        bin: Option<&'a [u8]>,
        limits: &'a GltfLimits,
    ) -> Result<Self, GltfError> {
        let version = root.asset.version.as_str();
        if !version.starts_with("2.") {
            return Err(unsupported(
                "asset.version",
                format!("glTF {version} is not supported; only glTF 2.0 is"),
            ));
        }
        if let Some(required) = root.extensions_required.first() {
            return Err(unsupported(
                "extensionsRequired",
                format!("the asset requires the extension `{required}`, which is not supported"),
            ));
        }
        let mut warnings: Vec<String> = root
            .extensions_used
            .iter()
            .map(|e| format!("the extension `{e}` is not supported and is ignored"))
            .collect();
        // Refuse every external reference up front, used or not: the importer reads nothing.
        for (index, image) in root.images.iter().enumerate() {
            if let Some(uri) = image.uri.as_deref().filter(|u| !u.starts_with("data:")) {
                return Err(external("images", index, uri));
            }
        }
        let mut buffers = Vec::with_capacity(root.buffers.len());
        for (index, buffer) in root.buffers.iter().enumerate() {
            let path = format!("buffers[{index}]");
            let data: Cow<'a, [u8]> = match buffer.uri.as_deref() {
                Some(uri) if !uri.starts_with("data:") => {
                    return Err(external("buffers", index, uri))
                }
                Some(uri) => Cow::Owned(decode_buffer_uri(uri, &path)?),
                None if index == 0 && bin.is_some() => Cow::Borrowed(bin.unwrap_or_default()),
                None => {
                    return Err(invalid(
                        path,
                        "has no uri; only the first buffer of a .glb may (it is the BIN chunk)",
                    ))
                }
            };
            let declared = buffer.byte_length.0;
            if declared > data.len() as u64 {
                return Err(invalid(
                    path,
                    format!(
                        "byteLength is {declared}, but its data holds only {} bytes",
                        data.len()
                    ),
                ));
            }
            buffers.push(match data {
                Cow::Borrowed(b) => Cow::Borrowed(&b[..declared as usize]),
                Cow::Owned(mut b) => {
                    b.truncate(declared as usize);
                    Cow::Owned(b)
                }
            });
        }
        if bin.is_some() && root.buffers.first().is_none_or(|b| b.uri.is_some()) {
            warnings.push("the .glb's BIN chunk is not used by any buffer".into());
        }
        Ok(Importer {
            root,
            buffers,
            limits,
            warnings,
            images: HashMap::new(),
            materials: HashMap::new(),
            object_meshes: HashMap::new(),
            triangles: 0,
            vertices: 0,
            visited_primitives: 0,
        })
    }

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

    /// Every (mesh, world matrix, node) of the default scene, walking the hierarchy with an
    /// explicit stack (a deep chain must not overflow the call stack) and refusing a node
    /// reached twice (a cycle, or a node with two parents: the nodes must form trees).
    #[allow(clippy::type_complexity)]
    fn instances(&mut self) -> Result<Vec<(usize, DMat4, Option<usize>)>, GltfError> {
        let root = self.root;
        let nodes = &root.nodes;
        let roots: Vec<(usize, String)> = match root.scene.map(|s| s.value()).or(
            // No default scene named: the first one, as viewers do.
            (!root.scenes.is_empty()).then_some(0),
        ) {
            Some(s) => {
                let scene = root.scenes.get(s).ok_or_else(|| {
                    invalid(
                        "scene",
                        format!(
                            "names scene {s}, but the asset has {}",
                            count(root.scenes.len(), "scene", "scenes")
                        ),
                    )
                })?;
                scene
                    .nodes
                    .iter()
                    .enumerate()
                    .map(|(i, n)| (n.value(), format!("scenes[{s}].nodes[{i}]")))
                    .collect()
            }
            None if nodes.is_empty() => {
                if !root.meshes.is_empty() {
                    self.warnings.push(
                        "the asset has no nodes; each mesh is drawn once, untransformed".into(),
                    );
                }
                return Ok((0..root.meshes.len())
                    .map(|m| (m, DMat4::IDENTITY, None))
                    .collect());
            }
            None => {
                let mut is_child = vec![false; nodes.len()];
                for node in nodes {
                    for child in node.children.iter().flatten() {
                        if let Some(c) = is_child.get_mut(child.value()) {
                            *c = true;
                        }
                    }
                }
                (0..nodes.len())
                    .filter(|&n| !is_child[n])
                    .map(|n| (n, format!("nodes[{n}]")))
                    .collect()
            }
        };

        let mut visited = vec![false; nodes.len()];
        let mut out = Vec::new();
        let mut stack: Vec<(usize, DMat4, String)> = roots
            .into_iter()
            .rev()
            .map(|(n, path)| (n, DMat4::IDENTITY, path))
            .collect();
        while let Some((n, parent, path)) = stack.pop() {
            let Some(node) = nodes.get(n) else {
                return Err(invalid(
                    path,
                    format!(
                        "names node {n}, but the asset has {}",
                        count(nodes.len(), "node", "nodes")
                    ),
                ));
            };
            if std::mem::replace(&mut visited[n], true) {
                return Err(invalid(
                    path,
                    format!(
                        "reaches nodes[{n}] a second time; the node hierarchy must be a set of \
                         trees (no cycles, one parent a node)"
                    ),
                ));
            }
            let world = parent * local_matrix(node, n)?;
            if !world.is_finite() {
                return Err(invalid(
                    format!("nodes[{n}]"),
                    "its world transform overflows (non-finite)",
                ));
            }
            if let Some(mesh) = node.mesh {
                if node.skin.is_some() {
                    self.warnings.push(format!(
                        "nodes[{n}]: the skin is ignored; the mesh is drawn unposed, with the \
                         node's transform"
                    ));
                }
                out.push((mesh.value(), world, Some(n)));
            }
            for (i, child) in node
                .children
                .as_deref()
                .unwrap_or_default()
                .iter()
                .enumerate()
                .rev()
            {
                stack.push((child.value(), world, format!("nodes[{n}].children[{i}]")));
            }
        }
        Ok(out)
    }

    /// One primitive under one world matrix; `None` for a primitive that is skipped.
    fn primitive(
        &mut self,
        mesh: usize,
        index: usize,
        world: &DMat4,
    ) -> Result<Option<GltfPrimitive>, GltfError> {
        self.visited_primitives += 1;
        if self.visited_primitives > self.limits.max_primitives {
            return Err(GltfError::Limit(format!(
                "the asset draws more than {} primitives (counting each node that uses a mesh); \
                 at most {} are allowed",
                self.limits.max_primitives, self.limits.max_primitives
            )));
        }
        let root = self.root;
        let prim = &root.meshes[mesh].primitives[index];
        let path = format!("meshes[{mesh}].primitives[{index}]");
        let mode = match prim.mode {
            Checked::Valid(m @ (Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) => m,
            Checked::Valid(other) => {
                self.warn_once(format!(
                    "{path}: mode {other:?} is not drawn (only triangles are); skipped"
                ));
                return Ok(None);
            }
            Checked::Invalid => {
                return Err(invalid(
                    format!("{path}.mode"),
                    "is not a glTF primitive mode (0 to 6)",
                ))
            }
        };

        // Budget first, from the accessors' counts, before anything is read or allocated.
        let position = attribute(prim, Semantic::Positions)
            .ok_or_else(|| invalid(format!("{path}.attributes"), "has no POSITION"))?;
        let vertex_count = self
            .accessor(position, &format!("{path}.attributes.POSITION"))?
            .count
            .0;
        let corner_count = match prim.indices {
            Some(i) => {
                self.accessor(i.value(), &format!("{path}.indices"))?
                    .count
                    .0
            }
            None => vertex_count,
        };
        let triangles = match mode {
            Mode::Triangles if corner_count % 3 != 0 => {
                let what = if prim.indices.is_some() {
                    "indices"
                } else {
                    "vertices (no indices)"
                };
                return Err(invalid(
                    path,
                    format!(
                        "has {corner_count} {what}, which is not a multiple of 3 (mode TRIANGLES)"
                    ),
                ));
            }
            Mode::Triangles => corner_count / 3,
            _ => corner_count.saturating_sub(2),
        };
        if triangles == 0 {
            self.warn_once(format!("{path}: no triangles; skipped"));
            return Ok(None);
        }
        self.triangles = self.triangles.saturating_add(triangles);
        if self.triangles > self.limits.max_triangles {
            return Err(GltfError::Limit(format!(
                "the asset has more than {max} triangles (counting each node that uses a mesh); \
                 at most {max} are allowed (the scene's triangle budget)",
                max = self.limits.max_triangles
            )));
        }
        if vertex_count > self.limits.max_vertices {
            return Err(self.vertex_limit());
        }

        let object = match self.object_meshes.get(&(mesh, index)) {
            Some(m) => m.clone(),
            None => {
                let m = Rc::new(self.decode(mesh, index, mode, &path)?);
                self.object_meshes.insert((mesh, index), m.clone());
                m
            }
        };
        self.vertices = self.vertices.saturating_add(object.positions.len() as u64);
        if self.vertices > self.limits.max_vertices {
            return Err(self.vertex_limit());
        }
        let material = match prim.material {
            Some(m) => self.material(m.value(), &format!("{path}.material"))?,
            None => GltfMaterial::default(),
        };
        Ok(Some(GltfPrimitive {
            mesh: bake(&object, world),
            material,
        }))
    }

    fn vertex_limit(&self) -> GltfError {
        GltfError::Limit(format!(
            "the asset has more than {max} vertices (counting each node that uses a mesh); at \
             most {max} are allowed",
            max = self.limits.max_vertices
        ))
    }

    /// Reads a primitive's attributes and indices into an object-space triangle list with
    /// normals (area-weighted when absent) and tangents (the file's, else MikkTSpace).
    fn decode(
        &mut self,
        mesh: usize,
        index: usize,
        mode: Mode,
        path: &str,
    ) -> Result<MeshData, GltfError> {
        let root = self.root;
        let prim = &root.meshes[mesh].primitives[index];
        let max = self.limits.max_vertices;
        let attr_path = |name: &str| format!("{path}.attributes.{name}");
        let float = |c: ComponentType, normalized: bool| c == ComponentType::F32 && !normalized;

        let position = attribute(prim, Semantic::Positions).unwrap_or_default();
        let positions: Vec<[f32; 3]> =
            self.read_floats(position, &attr_path("POSITION"), "VEC3 FLOAT", float, max)?;
        let vertices = positions.len();
        let per_vertex = |name: &str, len: usize| -> Result<(), GltfError> {
            if len == vertices {
                Ok(())
            } else {
                Err(invalid(
                    attr_path(name),
                    format!("has {len} elements, but POSITION has {vertices}"),
                ))
            }
        };
        let normals = match attribute(prim, Semantic::Normals) {
            Some(a) => {
                let n: Vec<[f32; 3]> =
                    self.read_floats(a, &attr_path("NORMAL"), "VEC3 FLOAT", float, max)?;
                per_vertex("NORMAL", n.len())?;
                Some(n)
            }
            None => None,
        };
        let uvs = match attribute(prim, Semantic::TexCoords(0)) {
            Some(a) => {
                let uv_types = |c: ComponentType, normalized: bool| {
                    float(c, normalized)
                        || (normalized && matches!(c, ComponentType::U8 | ComponentType::U16))
                };
                let uv: Vec<[f32; 2]> = self.read_floats(
                    a,
                    &attr_path("TEXCOORD_0"),
                    "VEC2 FLOAT, or VEC2 normalized UNSIGNED_BYTE or UNSIGNED_SHORT",
                    uv_types,
                    max,
                )?;
                per_vertex("TEXCOORD_0", uv.len())?;
                Some(uv)
            }
            None => None,
        };
        let tangents = match attribute(prim, Semantic::Tangents) {
            Some(a) => {
                let t: Vec<[f32; 4]> =
                    self.read_floats(a, &attr_path("TANGENT"), "VEC4 FLOAT", float, max)?;
                per_vertex("TANGENT", t.len())?;
                Some(t)
            }
            None => None,
        };

        let corners = match prim.indices {
            Some(i) => {
                let indices_path = format!("{path}.indices");
                let indices = self.read_indices(i.value(), &indices_path)?;
                if let Some((k, &bad)) = indices
                    .iter()
                    .enumerate()
                    .find(|&(_, &v)| v as usize >= vertices)
                {
                    return Err(invalid(
                        indices_path,
                        format!(
                            "index {bad} (element {k}) is out of range: the primitive has \
                             {vertices} vertices"
                        ),
                    ));
                }
                indices
            }
            None => {
                let n = u32::try_from(vertices).map_err(|_| self.vertex_limit())?;
                (0..n).collect()
            }
        };
        let indices = triangle_list(&corners, mode);

        let normals_given = normals.is_some();
        let mut m = MeshData {
            uvs: uvs.clone().unwrap_or_else(|| vec![[0.0, 0.0]; vertices]),
            positions,
            normals: normals.unwrap_or_default(),
            tangents: Vec::new(),
            indices,
        };
        if !normals_given {
            // glTF: "When normals are not specified, client implementations MUST calculate
            // flat normals" — every triangle its own corners, with its face normal.
            m = flat_faces(&m);
        }
        match (tangents, uvs) {
            // glTF: without normals, supplied tangents are ignored (they belong to the normals
            // the file did not give).
            (Some(t), _) if normals_given => {
                m.tangents = t
                    .iter()
                    .zip(&m.normals)
                    .map(|(t, &n)| unit_tangent(*t, n))
                    .collect();
            }
            (t, Some(_)) => {
                if t.is_some() {
                    self.warn_once(format!(
                        "{path}: TANGENT without NORMAL is ignored (as glTF requires); tangents \
                         are generated"
                    ));
                }
                assign_mikktspace(&mut m);
            }
            (_, None) => m.tangents = m.normals.iter().map(|&n| fallback_tangent(n)).collect(),
        }
        Ok(m)
    }

    fn accessor(&self, index: usize, path: &str) -> Result<&'a json::Accessor, GltfError> {
        let root = self.root;
        root.accessors.get(index).ok_or_else(|| {
            invalid(
                path,
                format!(
                    "names accessor {index}, but the asset has {}",
                    count(root.accessors.len(), "accessor", "accessors")
                ),
            )
        })
    }

    /// The component type and element type of accessor `index`, checked to be one `accept`s
    /// with `N` components; `expected` describes those for the error.
    fn typed_accessor<const N: usize>(
        &self,
        index: usize,
        path: &str,
        expected: &str,
        accept: impl Fn(ComponentType, bool) -> bool,
    ) -> Result<(&'a json::Accessor, ComponentType), GltfError> {
        let accessor = self.accessor(index, path)?;
        let here = format!("accessors[{index}]");
        let Checked::Valid(json::accessor::GenericComponentType(component)) =
            accessor.component_type
        else {
            return Err(invalid(
                format!("{here}.componentType"),
                "is not a glTF component type (5120 BYTE, 5121 UNSIGNED_BYTE, 5122 SHORT, 5123 \
                 UNSIGNED_SHORT, 5125 UNSIGNED_INT or 5126 FLOAT)",
            ));
        };
        let Checked::Valid(ty) = accessor.type_ else {
            return Err(invalid(
                format!("{here}.type"),
                "is not a glTF accessor type (SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3 or MAT4)",
            ));
        };
        if ty.multiplicity() != N
            || matches!(ty, Type::Mat2)
            || !accept(component, accessor.normalized)
        {
            return Err(invalid(
                path,
                format!(
                    "expected {expected}; {here} is {}{} {}",
                    if accessor.normalized {
                        "normalized "
                    } else {
                        ""
                    },
                    type_name(ty),
                    component_name(component)
                ),
            ));
        }
        Ok((accessor, component))
    }

    /// The bytes of buffer view `view` and its byteStride, checked to lie inside its buffer.
    fn view_bytes(&self, view: usize, path: &str) -> Result<(&[u8], Option<usize>), GltfError> {
        let root = self.root;
        let vpath = format!("bufferViews[{view}]");
        let v = root.buffer_views.get(view).ok_or_else(|| {
            invalid(
                path,
                format!(
                    "names buffer view {view}, but the asset has {}",
                    count_of(root.buffer_views.len(), "buffer view")
                ),
            )
        })?;
        let b = v.buffer.value();
        let buffer = self.buffers.get(b).ok_or_else(|| {
            invalid(
                format!("{vpath}.buffer"),
                format!(
                    "names buffer {b}, but the asset has {}",
                    count_of(self.buffers.len(), "buffer")
                ),
            )
        })?;
        let start = v.byte_offset.map_or(0, |o| o.0);
        let length = v.byte_length.0;
        let bytes = start
            .checked_add(length)
            .filter(|&end| end <= buffer.len() as u64)
            .and_then(|end| buffer.get(start as usize..end as usize))
            .ok_or_else(|| {
                invalid(
                    &vpath,
                    format!(
                        "bytes {start}..{start}+{length} run past the end of buffers[{b}] ({} \
                         bytes)",
                        buffer.len()
                    ),
                )
            })?;
        Ok((bytes, v.byte_stride.map(|s| s.0)))
    }

    /// The element bytes of an accessor (or of a sparse part) in buffer view `view`: element
    /// `i` starts at `i * stride` of the returned slice. Checks that `offset + stride·(count−1)
    /// + element` stays inside the view and the view inside its buffer.
    fn elements(
        &self,
        view: usize,
        offset: u64,
        count: u64,
        element: usize,
        packed: bool,
        path: &str,
    ) -> Result<(&[u8], usize), GltfError> {
        let vpath = format!("bufferViews[{view}]");
        let (view_bytes, byte_stride) = self.view_bytes(view, path)?;
        let length = view_bytes.len() as u64;

        let stride = match byte_stride {
            Some(s) if !packed => {
                if s < element {
                    return Err(invalid(
                        format!("{vpath}.byteStride"),
                        format!("is {s}, smaller than one element of {path} ({element} bytes)"),
                    ));
                }
                s
            }
            _ => element,
        };
        if count == 0 {
            return Ok((&[], stride));
        }
        let needed = (count - 1)
            .checked_mul(stride as u64)
            .and_then(|x| x.checked_add(element as u64))
            .and_then(|x| x.checked_add(offset));
        match needed {
            Some(needed) if needed <= length => Ok((
                view_bytes.get(offset as usize..).unwrap_or_default(),
                stride,
            )),
            _ => Err(invalid(
                path,
                format!(
                    "{count} elements of {element} bytes every {stride} from byte {offset} run \
                     past the end of {vpath} ({length} bytes)"
                ),
            )),
        }
    }

    /// Reads accessor `index` as `N` floats per element (normalized integers scaled to [0, 1]
    /// or [−1, 1]), sparse substitution included. Refuses non-finite values.
    fn read_floats<const N: usize>(
        &self,
        index: usize,
        path: &str,
        expected: &str,
        accept: impl Fn(ComponentType, bool) -> bool,
        max_count: u64,
    ) -> Result<Vec<[f32; N]>, GltfError> {
        let (accessor, component) = self.typed_accessor::<N>(index, path, expected, accept)?;
        let normalized = accessor.normalized;
        let size = component.size();
        let read = |bytes: &[u8], stride: usize, i: usize| -> Option<[f32; N]> {
            let base = i.checked_mul(stride)?;
            let mut out = [0.0f32; N];
            for (k, o) in out.iter_mut().enumerate() {
                *o = scalar(
                    bytes.get(base + k * size..base + (k + 1) * size)?,
                    component,
                    normalized,
                );
            }
            Some(out)
        };
        let values = self.read_elements(index, size * N, max_count, path, [0.0; N], read)?;
        if let Some(i) = values.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
            return Err(invalid(
                path,
                format!("element {i} is not finite (NaN or infinite)"),
            ));
        }
        Ok(values)
    }

    fn read_indices(&self, index: usize, path: &str) -> Result<Vec<u32>, GltfError> {
        let is_index = |c: ComponentType, normalized: bool| {
            !normalized
                && matches!(
                    c,
                    ComponentType::U8 | ComponentType::U16 | ComponentType::U32
                )
        };
        let (_, component) = self.typed_accessor::<1>(
            index,
            path,
            "SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
            is_index,
        )?;
        let size = component.size();
        let read = |bytes: &[u8], stride: usize, i: usize| -> Option<u32> {
            let at = i.checked_mul(stride)?;
            index_value(bytes.get(at..at + size)?, component)
        };
        // Indices are bounded by the triangle budget, already checked against their count.
        self.read_elements(index, size, u64::MAX, path, 0, read)
    }

    /// Element `i` of an accessor as read by `read(bytes, stride, i)`: from its buffer view
    /// (zeros without one), then the sparse substitutions.
    fn read_elements<T: Copy>(
        &self,
        index: usize,
        element: usize,
        max_count: u64,
        path: &str,
        zero: T,
        read: impl Fn(&[u8], usize, usize) -> Option<T>,
    ) -> Result<Vec<T>, GltfError> {
        let accessor = self.accessor(index, path)?;
        let here = format!("accessors[{index}]");
        let count = accessor.count.0;
        if count > max_count {
            return Err(GltfError::Limit(format!(
                "{path} ({here}): count {count} is more than the {max_count} vertices allowed"
            )));
        }
        let short = || invalid(&here, "a read ran past the checked range (internal error)");
        // Check the ranges before allocating: `count` elements are then known to be in the file.
        let dense = match accessor.buffer_view {
            Some(view) => Some(self.elements(
                view.value(),
                accessor.byte_offset.map_or(0, |o| o.0),
                count,
                element,
                false,
                &here,
            )?),
            None if accessor.sparse.is_none() => {
                // glTF would make it all zeros; as geometry that is only a way to make a tiny
                // file allocate a lot.
                return Err(invalid(
                    &here,
                    "has no bufferView (and is not sparse); all-zero accessors are not supported",
                ));
            }
            None => None,
        };
        let sparse = match &accessor.sparse {
            Some(s) => Some(self.sparse_parts(index, s, count, element)?),
            None => None,
        };
        let mut values: Vec<T> = match dense {
            Some((bytes, stride)) => (0..count as usize)
                .map(|i| read(bytes, stride, i).ok_or_else(short))
                .collect::<Result<_, _>>()?,
            None => vec![zero; usize::try_from(count).map_err(|_| short())?],
        };
        if let Some(((index_bytes, index_type), (value_bytes, value_stride))) = sparse {
            let isize = index_type.size();
            for j in 0..value_bytes.len() / value_stride.max(1) {
                let at = index_bytes
                    .get(j * isize..(j + 1) * isize)
                    .ok_or_else(short)?;
                let target = index_value(at, index_type).ok_or_else(short)? as usize;
                let slot = values.get_mut(target).ok_or_else(|| {
                    invalid(
                        format!("{here}.sparse.indices"),
                        format!("index {target} (element {j}) is out of range: the accessor has {count} elements"),
                    )
                })?;
                *slot = read(value_bytes, value_stride, j).ok_or_else(short)?;
            }
        }
        Ok(values)
    }

    /// The index and value byte ranges of a sparse accessor, checked; the value slice holds
    /// exactly `sparse.count` elements.
    #[allow(clippy::type_complexity)]
    fn sparse_parts(
        &self,
        index: usize,
        sparse: &json::accessor::sparse::Sparse,
        count: u64,
        element: usize,
    ) -> Result<((&[u8], ComponentType), (&[u8], usize)), GltfError> {
        let here = format!("accessors[{index}].sparse");
        let n = sparse.count.0;
        if n > count {
            return Err(invalid(
                format!("{here}.count"),
                format!("is {n}, more than the accessor's {count} elements"),
            ));
        }
        let Checked::Valid(json::accessor::IndexComponentType(index_type)) =
            sparse.indices.component_type
        else {
            return Err(invalid(
                format!("{here}.indices.componentType"),
                "expected 5121 UNSIGNED_BYTE, 5123 UNSIGNED_SHORT or 5125 UNSIGNED_INT",
            ));
        };
        let (index_bytes, _) = self.elements(
            sparse.indices.buffer_view.value(),
            sparse.indices.byte_offset.0,
            n,
            index_type.size(),
            true,
            &format!("{here}.indices"),
        )?;
        let (value_bytes, stride) = self.elements(
            sparse.values.buffer_view.value(),
            sparse.values.byte_offset.0,
            n,
            element,
            true,
            &format!("{here}.values"),
        )?;
        let value_bytes = value_bytes.get(..n as usize * element).unwrap_or_default();
        Ok(((index_bytes, index_type), (value_bytes, stride)))
    }

    fn material(&mut self, index: usize, path: &str) -> Result<GltfMaterial, GltfError> {
        if let Some(m) = self.materials.get(&index) {
            return Ok(m.clone());
        }
        let root = self.root;
        let m = root.materials.get(index).ok_or_else(|| {
            invalid(
                path,
                format!(
                    "names material {index}, but the asset has {}",
                    count_of(root.materials.len(), "material")
                ),
            )
        })?;
        let here = format!("materials[{index}]");
        let pbr = &m.pbr_metallic_roughness;
        let factor = pbr.base_color_factor.0.map(f64::from);
        let base_color = factor.map(|x| x.clamp(0.0, 1.0));
        if factor != base_color {
            self.warn_once(format!(
                "{here}.pbrMetallicRoughness.baseColorFactor: {factor:?} is clamped to [0, 1]"
            ));
        }
        let base_color_texture = match &pbr.base_color_texture {
            Some(info) => Some(self.texture(
                info.index.value(),
                info.tex_coord,
                &format!("{here}.pbrMetallicRoughness.baseColorTexture"),
            )?),
            None => None,
        };
        let (normal_texture, normal_scale) = match &m.normal_texture {
            Some(info) => {
                let scale = f64::from(info.scale);
                if !scale.is_finite() {
                    return Err(invalid(
                        format!("{here}.normalTexture.scale"),
                        "is not finite",
                    ));
                }
                let image = self.texture(
                    info.index.value(),
                    info.tex_coord,
                    &format!("{here}.normalTexture"),
                )?;
                (Some(image), scale)
            }
            None => (None, 1.0),
        };
        let material = GltfMaterial {
            base_color,
            base_color_texture,
            normal_texture,
            normal_scale,
            double_sided: m.double_sided,
        };
        self.materials.insert(index, material.clone());
        Ok(material)
    }

    fn texture(
        &mut self,
        index: usize,
        tex_coord: u32,
        path: &str,
    ) -> Result<EmbeddedImage, GltfError> {
        if tex_coord != 0 {
            return Err(unsupported(
                format!("{path}.texCoord"),
                format!("is {tex_coord}; only TEXCOORD_0 is supported"),
            ));
        }
        let root = self.root;
        let texture = root.textures.get(index).ok_or_else(|| {
            invalid(
                format!("{path}.index"),
                format!(
                    "names texture {index}, but the asset has {}",
                    count_of(root.textures.len(), "texture")
                ),
            )
        })?;
        self.image(texture.source.value(), &format!("textures[{index}].source"))
    }

    fn image(&mut self, index: usize, path: &str) -> Result<EmbeddedImage, GltfError> {
        if let Some(image) = self.images.get(&index) {
            return Ok(image.clone());
        }
        let root = self.root;
        let image = root.images.get(index).ok_or_else(|| {
            invalid(
                path,
                format!(
                    "names image {index}, but the asset has {}",
                    count_of(root.images.len(), "image")
                ),
            )
        })?;
        let here = format!("images[{index}]");
        let (bytes, mime): (Cow<[u8]>, Option<&str>) = match (&image.uri, image.buffer_view) {
            (Some(uri), _) => {
                let Some(AssetSource::Data { mime, base64 }) = AssetSource::parse(uri) else {
                    return Err(invalid(
                        format!("{here}.uri"),
                        "expected a base64 data URI (`data:image/png;base64,…`)",
                    ));
                };
                let bytes = AssetSource::Data { mime, base64 }.decode().ok_or_else(|| {
                    invalid(
                        format!("{here}.uri"),
                        "the data URI's payload is not valid base64",
                    )
                })?;
                (Cow::Owned(bytes), Some(mime))
            }
            (None, Some(view)) => {
                let (bytes, _) = self.view_bytes(view.value(), &format!("{here}.bufferView"))?;
                (
                    Cow::Borrowed(bytes),
                    image.mime_type.as_ref().map(|m| m.0.as_str()),
                )
            }
            (None, None) => {
                return Err(invalid(here, "has neither a uri nor a bufferView"));
            }
        };
        let is_jpeg = bytes.starts_with(&[0xFF, 0xD8, 0xFF])
            || mime.is_some_and(|m| m.eq_ignore_ascii_case("image/jpeg"));
        if is_jpeg || mime.is_some_and(|m| !m.eq_ignore_ascii_case("image/png")) {
            let what = if is_jpeg {
                "image/jpeg"
            } else {
                mime.unwrap_or_default()
            };
            return Err(unsupported(
                here,
                format!("only PNG images are supported (this one is {what})"),
            ));
        }
        let (width, height) = png_size(&bytes).ok_or_else(|| {
            unsupported(
                &here,
                "is not a PNG image (no PNG signature and header); only PNG images are supported",
            )
        })?;
        let max = self.limits.max_image_side;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(invalid(
                here,
                format!("the PNG is {width}×{height}; each side must be in 1..={max}"),
            ));
        }
        let image = EmbeddedImage {
            bytes: Arc::from(bytes.into_owned()),
            width,
            height,
        };
        self.images.insert(index, image.clone());
        Ok(image)
    }
}

fn external(what: &'static str, index: usize, uri: &str) -> GltfError {
    let shown: String = uri.chars().take(80).collect();
    GltfError::ExternalUri {
        what,
        index,
        uri: shown,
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

fn attribute(prim: &json::mesh::Primitive, semantic: Semantic) -> Option<usize> {
    prim.attributes
        .get(&Checked::Valid(semantic))
        .map(|a| a.value())
}

fn decode_buffer_uri(uri: &str, path: &str) -> Result<Vec<u8>, GltfError> {
    const MIMES: [&str; 2] = ["application/octet-stream", "application/gltf-buffer"];
    let Some(source @ AssetSource::Data { mime, .. }) = AssetSource::parse(uri) else {
        return Err(invalid(
            format!("{path}.uri"),
            "expected a base64 data URI (`data:application/octet-stream;base64,…`)",
        ));
    };
    if !MIMES.iter().any(|m| m.eq_ignore_ascii_case(mime)) {
        let shown: String = mime.chars().take(48).collect();
        return Err(invalid(
            format!("{path}.uri"),
            format!(
                "a data URI of type `{shown}`; expected `data:application/octet-stream;base64,…` \
                 or `data:application/gltf-buffer;base64,…`"
            ),
        ));
    }
    source.decode().ok_or_else(|| {
        invalid(
            format!("{path}.uri"),
            "the data URI's payload is not valid base64",
        )
    })
}

fn local_matrix(node: &json::Node, index: usize) -> Result<DMat4, GltfError> {
    let m = match node.matrix {
        Some(m) => DMat4::from_cols_array(&m.map(f64::from)),
        None => {
            let t = node.translation.unwrap_or([0.0; 3]).map(f64::from);
            let s = node.scale.unwrap_or([1.0; 3]).map(f64::from);
            let r = node
                .rotation
                .map_or([0.0, 0.0, 0.0, 1.0], |q| q.0)
                .map(f64::from);
            let q = DQuat::from_array(r);
            let len = q.length();
            if !(len > 1e-6) || !len.is_finite() {
                return Err(invalid(
                    format!("nodes[{index}].rotation"),
                    format!("{r:?} is not a rotation quaternion (it has no length)"),
                ));
            }
            DMat4::from_scale_rotation_translation(DVec3::from(s), q / len, DVec3::from(t))
        }
    };
    if m.is_finite() {
        Ok(m)
    } else {
        Err(invalid(
            format!("nodes[{index}]"),
            "its transform is not finite",
        ))
    }
}

/// The primitive's corners as a triangle list, by glTF's rules for strips and fans.
fn triangle_list(corners: &[u32], mode: Mode) -> Vec<u32> {
    match mode {
        Mode::TriangleStrip => (0..corners.len().saturating_sub(2))
            .flat_map(|i| {
                // p_i = {v_i, v_{i+(1+i%2)}, v_{i+(2−i%2)}}: every other triangle swaps two
                // vertices so that all keep the first one's winding.
                [corners[i], corners[i + 1 + i % 2], corners[i + 2 - i % 2]]
            })
            .collect(),
        Mode::TriangleFan => (0..corners.len().saturating_sub(2))
            .flat_map(|i| [corners[i + 1], corners[i + 2], corners[0]])
            .collect(),
        _ => corners.to_vec(),
    }
}

/// The object-space primitive placed by `world`.
fn bake(object: &MeshData, world: &DMat4) -> MeshData {
    let linear = DMat3::from_mat4(*world);
    let normal_matrix = linear.inverse().transpose();
    let mirrored = linear.determinant() < 0.0;
    let f32x3 = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
    let f64x3 = |a: [f32; 3]| DVec3::from(a.map(f64::from));
    let normals: Vec<[f32; 3]> = object
        .normals
        .iter()
        .map(|&n| f32x3((normal_matrix * f64x3(n)).normalize_or_zero()))
        .collect();
    let tangents = object
        .tangents
        .iter()
        .zip(&normals)
        .map(|(t, &n)| {
            let w = if mirrored { -t[3] } else { t[3] };
            unit_tangent(
                {
                    let v = f32x3(linear * f64x3([t[0], t[1], t[2]]));
                    [v[0], v[1], v[2], w]
                },
                n,
            )
        })
        .collect();
    let mut indices = object.indices.clone();
    if mirrored {
        // A mirroring transform turns the winding clockwise; swap to keep fronts CCW.
        for tri in indices.chunks_exact_mut(3) {
            tri.swap(1, 2);
        }
    }
    MeshData {
        positions: object
            .positions
            .iter()
            .map(|&p| f32x3(world.transform_point3(f64x3(p))))
            .collect(),
        normals,
        uvs: object.uvs.clone(),
        tangents,
        indices,
    }
}

/// `t` with unit xyz and w = ±1 (glTF requires both; a zero tangent gets one perpendicular to
/// the normal).
fn unit_tangent(t: [f32; 4], normal: [f32; 3]) -> [f32; 4] {
    let v = DVec3::new(t[0].into(), t[1].into(), t[2].into()).normalize_or_zero();
    if v == DVec3::ZERO {
        let f = fallback_tangent(normal);
        return [f[0], f[1], f[2], if t[3] < 0.0 { -1.0 } else { 1.0 }];
    }
    [
        v.x as f32,
        v.y as f32,
        v.z as f32,
        if t[3] < 0.0 { -1.0 } else { 1.0 },
    ]
}

fn scalar(bytes: &[u8], component: ComponentType, normalized: bool) -> f32 {
    let b = |i: usize| bytes.get(i).copied().unwrap_or(0);
    let (value, scale) = match component {
        ComponentType::F32 => return f32::from_le_bytes([b(0), b(1), b(2), b(3)]),
        ComponentType::U8 => (f64::from(b(0)), 255.0),
        ComponentType::I8 => (f64::from(b(0) as i8), 127.0),
        ComponentType::U16 => (f64::from(u16::from_le_bytes([b(0), b(1)])), 65535.0),
        ComponentType::I16 => (f64::from(i16::from_le_bytes([b(0), b(1)])), 32767.0),
        ComponentType::U32 => (
            f64::from(u32::from_le_bytes([b(0), b(1), b(2), b(3)])),
            4294967295.0,
        ),
    };
    if normalized {
        (value / scale).max(-1.0) as f32
    } else {
        value as f32
    }
}

fn index_value(bytes: &[u8], component: ComponentType) -> Option<u32> {
    Some(match component {
        ComponentType::U8 => u32::from(*bytes.first()?),
        ComponentType::U16 => u32::from(u16::from_le_bytes(bytes.get(..2)?.try_into().ok()?)),
        ComponentType::U32 => u32::from_le_bytes(bytes.get(..4)?.try_into().ok()?),
        _ => return None,
    })
}

/// Width and height from a PNG's signature and IHDR chunk.
fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
    const SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
    if bytes.get(..8)? != SIGNATURE || bytes.get(12..16)? != b"IHDR" {
        return None;
    }
    let be = |at: usize| -> Option<u32> {
        Some(u32::from_be_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
    };
    Some((be(16)?, be(20)?))
}

fn type_name(ty: Type) -> &'static str {
    match ty {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

fn component_name(c: ComponentType) -> &'static str {
    match c {
        ComponentType::I8 => "BYTE",
        ComponentType::U8 => "UNSIGNED_BYTE",
        ComponentType::I16 => "SHORT",
        ComponentType::U16 => "UNSIGNED_SHORT",
        ComponentType::U32 => "UNSIGNED_INT",
        ComponentType::F32 => "FLOAT",
    }
}
