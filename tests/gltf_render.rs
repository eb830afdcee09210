//! glTF round trip through the renderers: a procedural mesh written by this test as `.gltf`
//! (data-URI buffer) and as `.glb` renders the same as the procedural mesh itself, on the GPU
//! and in the f64 reference.

use base64::Engine;
use shadelab::gpu::native::NativeRenderer;
use shadelab::mesh::MeshData;
use shadelab::metrics::{self, Tolerance};
use shadelab::scene::{self, Scene};

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn as_glb(m: &MeshData) -> Vec<u8> {
    shadelab::mesh::builtin::to_glb(m, true)
}

/// The same asset as `.gltf`: the GLB's JSON chunk with its BIN chunk as a data-URI buffer.
fn as_gltf(m: &MeshData) -> Vec<u8> {
    let glb = as_glb(m);
    let u32_at =
        |i: usize| u32::from_le_bytes([glb[i], glb[i + 1], glb[i + 2], glb[i + 3]]) as usize;
    let json_len = u32_at(12);
    let mut json: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin = &glb[20 + json_len + 8..];
    json["buffers"][0]["uri"] = format!("data:application/octet-stream;base64,{}", b64(bin)).into();
    serde_json::to_vec(&json).unwrap()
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
