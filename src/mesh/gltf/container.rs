//! The container: a `.glb`'s chunks, the JSON's size (counted before it is parsed), the buffers
//! (a base64 `data:` URI or the BIN chunk, cut to `byteLength`; external URIs refused) and the
//! byte ranges of buffer views.

use super::{count_of, invalid, unsupported, GltfError, GltfLimits, Importer};
use crate::scene::source::AssetSource;
use gltf::json;
use serde::de::{DeserializeSeed, MapAccess, SeqAccess, Visitor};
use std::borrow::Cow;
use std::cell::Cell;
use std::collections::HashMap;
use std::fmt;

/// Splits a `.glb` into its JSON chunk and optional BIN chunk, checking every length against
/// the bytes actually there.
pub(super) fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), GltfError> {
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
    if version == 1 {
        return Err(GltfError::Version1);
    }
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
pub(super) fn count_json_values(json: &[u8], max: usize, in_glb: bool) -> Result<(), GltfError> {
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

/// The extensions the importer implements (`docs/gltf.md#extensions`): an asset may require
/// these; any other required extension refuses the asset by name, any other used one is ignored
/// with a warning.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_materials_emissive_strength",
    "KHR_materials_unlit",
    "KHR_texture_transform",
];

/// A glTF 1.0 document, told apart from 2.0 before the 2.0 model parses it (which would fail on
/// 1.0's object-keyed collections with a type error): `asset.version` 1.x, or, without a
/// version, 1.0's shader programs and techniques or a `scene` named by string.
pub(super) fn is_gltf_1(json_bytes: &[u8]) -> bool {
    #[derive(serde::Deserialize)]
    struct Probe {
        asset: Option<ProbeAsset>,
        scene: Option<serde_json::Value>,
        programs: Option<serde::de::IgnoredAny>,
        techniques: Option<serde::de::IgnoredAny>,
    }
    #[derive(serde::Deserialize)]
    struct ProbeAsset {
        version: Option<serde_json::Value>,
    }
    // A lenient second look at a document the 2.0 model refused: only these fields, any types.
    let Ok(probe) = serde_json::from_slice::<Probe>(json_bytes) else {
        return false;
    };
    let version = probe.asset.and_then(|a| a.version);
    match version {
        Some(serde_json::Value::String(v)) => v.starts_with('1'),
        Some(serde_json::Value::Number(n)) => n.as_f64().is_some_and(|v| v < 2.0),
        _ => {
            probe.programs.is_some()
                || probe.techniques.is_some()
                || matches!(probe.scene, Some(serde_json::Value::String(_)))
        }
    }
}

impl<'a> Importer<'a> {
    pub(super) fn new(
        root: &'a json::Root,
        bin: Option<&'a [u8]>,
        limits: &'a GltfLimits,
    ) -> Result<Self, GltfError> {
        let version = root.asset.version.as_str();
        if version.starts_with("1.") {
            return Err(GltfError::Version1);
        }
        if !version.starts_with("2.") {
            return Err(unsupported(
                "asset.version",
                format!("glTF {version} is not supported; only glTF 2.0 is"),
            ));
        }
        let refused: Vec<&str> = root
            .extensions_required
            .iter()
            .map(String::as_str)
            .filter(|e| !SUPPORTED_EXTENSIONS.contains(e))
            .collect();
        match refused.as_slice() {
            [] => {}
            [one] => {
                return Err(unsupported(
                    "extensionsRequired",
                    format!("the asset requires the extension `{one}`, which is not supported"),
                ))
            }
            many => {
                return Err(unsupported(
                    "extensionsRequired",
                    format!(
                        "the asset requires the extensions `{}`, which are not supported",
                        many.join("`, `")
                    ),
                ))
            }
        }
        let mut warnings: Vec<String> = root
            .extensions_used
            .iter()
            .filter(|e| !SUPPORTED_EXTENSIONS.contains(&e.as_str()))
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
            normal_transforms: Vec::new(),
            triangles: 0,
            vertices: 0,
            visited_primitives: 0,
        })
    }

    /// The bytes of buffer view `view` and its byteStride, checked to lie inside its buffer.
    pub(super) fn view_bytes(
        &self,
        view: usize,
        path: &str,
    ) -> Result<(&[u8], Option<usize>), GltfError> {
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
}

fn external(what: &'static str, index: usize, uri: &str) -> GltfError {
    let shown: String = uri.chars().take(80).collect();
    GltfError::ExternalUri {
        what,
        index,
        uri: shown,
    }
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
