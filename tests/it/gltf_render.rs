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

/// One uploaded asset, as the server's store would hand it over.
struct OneAsset(std::sync::Arc<[u8]>);

impl shadelab::texture::AssetLookup for OneAsset {
    fn asset(&self, id: &str) -> Option<std::sync::Arc<[u8]>> {
        (id == "bigmesh0").then(|| self.0.clone())
    }
}

/// A `.gltf` of a 16×16-vertex grid on y = 0 (2×2, facing +Y), its 450 triangles written
/// `copies` times over with u8 indices, POSITION only: without NORMAL every triangle gets its
/// own three vertices, so the GPU's vertex buffer holds 3 × 450 × `copies` of them.
fn repeated_grid(copies: usize) -> Vec<u8> {
    const N: usize = 16;
    let positions: Vec<u8> = (0..N * N)
        .flat_map(|i| {
            let (x, z) = ((i % N) as f32, (i / N) as f32);
            let s = 2.0 / (N - 1) as f32;
            [x * s - 1.0, 0.0, z * s - 1.0]
        })
        .flat_map(f32::to_le_bytes)
        .collect();
    let mut quad_triangles = Vec::new();
    for r in 0..N - 1 {
        for c in 0..N - 1 {
            let a = (r * N + c) as u8;
            let (b, d, e) = (a + 1, a + N as u8, a + N as u8 + 1);
            // Counter-clockwise seen from +Y.
            quad_triangles.extend_from_slice(&[a, d, b, b, d, e]);
        }
    }
    let indices = quad_triangles.repeat(copies);
    let mut bin = positions.clone();
    bin.extend_from_slice(&indices);
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", b64(&bin))}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": positions.len()},
            {"buffer": 0, "byteOffset": positions.len(), "byteLength": indices.len()},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": N * N, "type": "VEC3",
             "min": [-1, 0, -1], "max": [1, 0, 1]},
            {"bufferView": 1, "componentType": 5121, "count": indices.len(), "type": "SCALAR"},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "nodes": [{"mesh": 0}],
    });
    serde_json::to_vec(&json).unwrap()
}

/// A mesh whose vertex buffer is larger than WebGL2's default 256 MiB buffer limit (1.9 million
/// triangles of an un-welded glTF: 274 MB of vertices) renders like one copy of it: the devices
/// are opened with buffers large enough for the whole triangle budget (`device_limits`).
#[test]
fn a_vertex_buffer_over_256_mib_renders() {
    let copies = 4223;
    let vertex_bytes = 3 * 450 * copies as u64 * 48;
    assert!(vertex_bytes > 256 << 20, "the test must exceed 256 MiB");
    let scene = serde_json::json!({
        "image": {"width": 64, "height": 64, "background": [0.2, 0.3, 0.4]},
        "camera": {"eye": [0, 3, 2], "target": [0, 0, 0]},
        "lights": [{"type": "point", "position": [0.5, 2, 1]}],
        "objects": [{"mesh": {"gltf": "asset:bigmesh0"}, "material": {"kd": [0.8, 0.6, 0.4]}}]
    });
    let scene = scene::parse_scene(&scene.to_string()).unwrap_or_else(|e| panic!("{e}"));
    let mut gpu = NativeRenderer::new(None).unwrap();
    let render = |gpu: &mut NativeRenderer, copies: usize| {
        let asset = OneAsset(repeated_grid(copies).into());
        gpu.render_with_assets(&scene, Default::default(), &asset)
            .map(|(image, _)| image)
    };
    let one = render(&mut gpu, 1).unwrap();
    let mut gpu = NativeRenderer::new(None).unwrap();
    let many = render(&mut gpu, copies).unwrap_or_else(|e| panic!("{e}"));
    let m = metrics::compare(&one, &many).unwrap();
    assert_eq!(
        m.max_abs, 0,
        "the repeated triangles draw the same plane:\n{m}"
    );
    // The plane is drawn, not only the background.
    let centre = one.get_pixel(32, 32).0;
    assert_ne!(
        &centre[..3],
        &one.get_pixel(0, 0).0[..3],
        "the plane covers the centre"
    );
}
