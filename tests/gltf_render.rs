//! glTF round trip through the renderers: a procedural mesh written by this test as `.gltf`
//! (data-URI buffer) and as `.glb` renders the same as the procedural mesh itself, on the GPU
//! and in the f64 reference.

use base64::Engine;
use shadelab::gpu::native::NativeRenderer;
use shadelab::mesh::MeshData;
use shadelab::metrics::{self, Tolerance};
use shadelab::scene::{self, Scene};

/// The mesh's attributes as one little-endian buffer: positions, normals, uvs, tangents,
/// indices; and the glTF JSON describing it (`uri` set for `.gltf`, absent for `.glb`).
fn gltf_parts(m: &MeshData, uri: Option<String>) -> (serde_json::Value, Vec<u8>) {
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut push = |bytes: &[u8], target: u32| {
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        views.push(serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target}));
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    push(&f32s(m.positions.as_flattened()), 34962);
    push(&f32s(m.normals.as_flattened()), 34962);
    push(&f32s(m.uvs.as_flattened()), 34962);
    push(&f32s(m.tangents.as_flattened()), 34962);
    push(
        &m.indices
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect::<Vec<u8>>(),
        34963,
    );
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
    let mut buffer = serde_json::json!({"byteLength": bin.len()});
    if let Some(uri) = uri {
        buffer["uri"] = uri.into();
    }
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2, "TANGENT": 3},
            "indices": 4
        }]}],
        "buffers": [buffer],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5126, "count": n, "type": "VEC4"},
            {"bufferView": 4, "componentType": 5125, "count": m.indices.len(), "type": "SCALAR"}
        ]
    });
    (json, bin)
}

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn as_gltf(m: &MeshData) -> Vec<u8> {
    let (_, bin) = gltf_parts(m, None);
    let uri = format!("data:application/octet-stream;base64,{}", b64(&bin));
    serde_json::to_vec(&gltf_parts(m, Some(uri)).0).unwrap()
}

fn as_glb(m: &MeshData) -> Vec<u8> {
    let (json, bin) = gltf_parts(m, None);
    let mut json = serde_json::to_vec(&json).unwrap();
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

fn scene_with(mesh: serde_json::Value) -> Scene {
    let json = serde_json::json!({
        "image": {"width": 160, "height": 160},
        "lights": [{"type": "point", "position": [2, 2, 3]}],
        "objects": [{"mesh": mesh, "transform": {"rotate_deg": [20, 30, 0]},
                     "material": {"kd": [0.7, 0.5, 0.3], "normal_map": "builtin:bricks-normal"}}]
    });
    scene::parse_scene(&json.to_string()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn gltf_and_glb_render_like_the_procedural_mesh() {
    let procedural = serde_json::json!({"sphere": {"segments": 48, "rings": 24}});
    let data = shadelab::mesh::sphere(1.0, 48, 24);
    let gltf = format!("data:model/gltf+json;base64,{}", b64(&as_gltf(&data)));
    let glb = format!("data:model/gltf-binary;base64,{}", b64(&as_glb(&data)));

    let mut gpu = NativeRenderer::new(None).unwrap();
    let expected = gpu.render(&scene_with(procedural)).unwrap();
    // The same vertices through an importer: f32 data round-trips exactly, so the frames are
    // equal but for rounding in the normal map's tangent frame (none measured).
    let same = Tolerance {
        max_abs: Some(1),
        pct_over_1: Some(0.0),
        ..Default::default()
    };
    for (name, src) in [("gltf", &gltf), ("glb", &glb)] {
        let scene = scene_with(serde_json::json!({ "gltf": src }));
        let actual = gpu.render(&scene).unwrap_or_else(|e| panic!("{name}: {e}"));
        let m = metrics::compare(&expected, &actual).unwrap();
        metrics::within(&m, &same)
            .unwrap_or_else(|e| panic!("{name} vs procedural (GPU): {e}\n{m}"));
    }

    // The reference traces the imported triangles (BVH) where it intersects the procedural
    // sphere exactly, so compare the two glTF routes with each other there.
    let a = shadelab::reference::render(&scene_with(serde_json::json!({ "gltf": &gltf }))).unwrap();
    let b = shadelab::reference::render(&scene_with(serde_json::json!({ "gltf": &glb }))).unwrap();
    assert_eq!(
        metrics::compare(&a, &b).unwrap().max_abs,
        0,
        ".gltf and .glb differ in the reference"
    );

    // Negative control: a different mesh written the same way must not pass.
    let other = shadelab::mesh::sphere(0.9, 48, 24);
    let src = format!("data:model/gltf-binary;base64,{}", b64(&as_glb(&other)));
    let actual = gpu
        .render(&scene_with(serde_json::json!({ "gltf": src })))
        .unwrap();
    let m = metrics::compare(&expected, &actual).unwrap();
    assert!(
        metrics::within(&m, &same).is_err(),
        "a smaller sphere passed: {m:?}"
    );
}
