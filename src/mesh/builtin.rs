//! Built-in test meshes (`builtin:NAME` in a `gltf` mesh), generated in code as `.glb` bytes
//! and read back through the same importer as any uploaded asset, so they exercise it too.
//!
//! - `uv-sphere`: the 64×32 UV sphere, with NORMAL, TEXCOORD_0 and TANGENT.
//! - `mirror-quad`: two unit quads side by side facing +Z whose right half has its u mirrored
//!   (after Khronos' NormalTangentMirrorTest), without TANGENT, so MikkTSpace must generate
//!   frames of opposite handedness on the two halves.

use super::MeshData;

/// The names `builtin:NAME` accepts for meshes: the scene's list, which the parser checks
/// against ([`glb`] makes each one's bytes).
pub const NAMES: &[&str] = crate::scene::model::BUILTIN_MESHES;

/// The `.glb` bytes of a built-in mesh.
pub fn glb(name: &str) -> Option<Vec<u8>> {
    match name {
        "uv-sphere" => Some(to_glb(&super::sphere(1.0, 64, 32), true)),
        "mirror-quad" => Some(to_glb(&mirror_quad(), false)),
        _ => None,
    }
}

fn mirror_quad() -> MeshData {
    let positions = vec![
        [-1.0, -0.5, 0.0],
        [-1.0, 0.5, 0.0],
        [0.0, -0.5, 0.0],
        [0.0, 0.5, 0.0],
        [1.0, -0.5, 0.0],
        [1.0, 0.5, 0.0],
    ];
    MeshData {
        normals: vec![[0.0, 0.0, 1.0]; 6],
        // v grows downward (image rows): the top edge (y = 0.5) is v = 0.
        uvs: vec![
            [0.0, 1.0],
            [0.0, 0.0],
            [1.0, 1.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [0.0, 0.0],
        ],
        tangents: vec![[1.0, 0.0, 0.0, 1.0]; 6],
        indices: vec![0, 2, 1, 1, 2, 3, 2, 4, 3, 3, 4, 5],
        positions,
    }
}

/// A mesh as a `.glb`: one node, one primitive, POSITION, NORMAL, TEXCOORD_0 (and TANGENT
/// when `tangents`), u32 indices, no material.
pub fn to_glb(m: &MeshData, tangents: bool) -> Vec<u8> {
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut push = |bytes: Vec<u8>, target: u32| {
        let offset = bin.len();
        let length = bytes.len();
        bin.extend_from_slice(&bytes);
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        views.push(serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": length, "target": target}));
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    push(f32s(m.positions.as_flattened()), 34962);
    push(f32s(m.normals.as_flattened()), 34962);
    push(f32s(m.uvs.as_flattened()), 34962);
    push(
        m.indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
        34963,
    );
    if tangents {
        push(f32s(m.tangents.as_flattened()), 34962);
    }
    let (lo, hi) = m
        .positions
        .iter()
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
            (
                [0, 1, 2].map(|k| lo[k].min(p[k])),
                [0, 1, 2].map(|k| hi[k].max(p[k])),
            )
        });
    let n = m.positions.len();
    let mut attributes = serde_json::json!({"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2});
    let mut accessors = vec![
        serde_json::json!({"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi}),
        serde_json::json!({"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"}),
        serde_json::json!({"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC2"}),
        serde_json::json!({"bufferView": 3, "componentType": 5125, "count": m.indices.len(), "type": "SCALAR"}),
    ];
    if tangents {
        attributes["TANGENT"] = 4.into();
        accessors.push(
            serde_json::json!({"bufferView": 4, "componentType": 5126, "count": n, "type": "VEC4"}),
        );
    }
    let json = serde_json::json!({
        "asset": {"version": "2.0", "generator": "shadelab builtin"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": attributes, "indices": 3}]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
    });
    let mut json = serde_json::to_vec(&json).unwrap_or_default();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::gltf::{import, GltfLimits};

    #[test]
    fn every_builtin_imports() {
        for name in NAMES {
            let bytes = glb(name).unwrap();
            let model =
                import(&bytes, &GltfLimits::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(model.triangle_count() > 0, "{name}");
        }
        assert!(glb("nope").is_none());
    }

    #[test]
    fn the_mirror_quad_gets_opposite_handedness_on_its_halves() {
        let model = import(&glb("mirror-quad").unwrap(), &GltfLimits::default()).unwrap();
        let m = &model.primitives[0].mesh;
        let w_at = |x_sign: f32| {
            m.positions
                .iter()
                .zip(&m.tangents)
                .filter(|(p, _)| p[0] * x_sign > 0.5)
                .map(|(_, t)| t[3])
                .collect::<Vec<_>>()
        };
        let (left, right) = (w_at(-1.0), w_at(1.0));
        assert!(!left.is_empty() && !right.is_empty());
        assert!(
            left.iter().all(|&w| w == left[0]) && right.iter().all(|&w| w == -left[0]),
            "{left:?} {right:?}"
        );
    }
}
