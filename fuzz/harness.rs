//! What each fuzz target checks, one function per target. The targets in `fuzz_targets/` and
//! the regression test `tests/it/server_fuzz_regressions.rs` (which replays `fuzz/regressions/`)
//! both include this file, so a crash found by fuzzing stays a test with the same assertions.
//!
//! Every input that reaches the server untrusted is here: scene JSON, PNG bytes (uploads and the
//! browser's frame), glTF uploads, custom WGSL (validated in the server process itself), and
//! the worker pipe protocol. The property is always "no panic, no unbounded allocation", plus
//! what each parser promises on success.
#![allow(dead_code)]

use shadelab::mesh::gltf::{import, GltfLimits};
use shadelab::scene::parse_scene;
use shadelab::server::protocol::{read_message, Reply, Request};
use shadelab::texture::{decode_png, TextureLimits};

/// Scene JSON: errors have paths and messages; a valid scene's canonical JSON reads back to
/// the same scene, is a fixed point, and gives the same content id.
pub fn scene_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_scene(text) {
        Ok(scene) => {
            let canonical = scene.canonical_json();
            let again = match parse_scene(&canonical) {
                Ok(s) => s,
                Err(e) => panic!("canonical JSON does not parse: {e}\n{canonical}"),
            };
            assert_eq!(again, scene, "canonical JSON reads back to the same scene");
            assert_eq!(
                again.canonical_json(),
                canonical,
                "canonical JSON is a fixed point"
            );
            assert_eq!(again.content_id(), scene.content_id());
            let _ = shadelab::scene::warnings(&scene);
            let _ = shadelab::server::input::asset_sources(&scene);
        }
        Err(errors) => {
            assert!(!errors.0.is_empty(), "an error without a detail");
            for e in &errors.0 {
                assert!(!e.path.is_empty() && !e.message.is_empty(), "{e:?}");
            }
        }
    }
}

/// PNG bytes through the textures' decoder (uploads) and the server's frame decoder (compare):
/// limits hold, the header reader agrees with the decoder.
pub fn png_decode(data: &[u8]) {
    let limits = TextureLimits {
        max_side: 1024,
        max_pixels: 512 * 1024,
        max_bytes: 1 << 20,
    };
    if let Ok(level) = decode_png(data, &limits) {
        assert!(level.width <= limits.max_side && level.height <= limits.max_side);
        assert!(u64::from(level.width) * u64::from(level.height) <= limits.max_pixels);
        assert_eq!(
            level.texels.len(),
            level.width as usize * level.height as usize
        );
        assert_eq!(
            shadelab::server::input::png_size(data),
            Some((level.width, level.height)),
            "the server's header check agrees with the decoder"
        );
    }
    if let Ok(frame) = shadelab::server::worker::decode_frame(data, 16, 16) {
        assert_eq!(frame.dimensions(), (16, 16));
    }
}

/// glTF and GLB bytes through the importer, under small limits: on success every index is in
/// range and the limits hold.
pub fn gltf_import(data: &[u8]) {
    let limits = GltfLimits {
        max_triangles: 100_000,
        max_vertices: 300_000,
        max_bytes: 1 << 20,
        max_primitives: 1024,
        max_json_values: 100_000,
        max_image_side: 1024,
    };
    if let Ok(model) = import(data, &limits) {
        assert!(model.triangle_count() <= limits.max_triangles);
        for p in &model.primitives {
            let n = p.mesh.positions.len();
            assert!(
                p.mesh.indices.iter().all(|&i| (i as usize) < n),
                "index out of range"
            );
            assert_eq!(p.mesh.normals.len(), n);
        }
    }
}

/// Custom WGSL through naga, as `POST /api/render` validates it in the server process: no
/// panic, and every located diagnostic points into the user's text.
pub fn wgsl_validate(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let key = shadelab::gpu::ShaderKey::all()[0];
    if let Err(diagnostics) = shadelab::gpu::custom::validate(text, key) {
        assert!(!diagnostics.is_empty());
        let lines = text.split('\n').count() as u32;
        for d in &diagnostics {
            assert!(!d.message.is_empty());
            assert!(d.line <= lines, "line {} of {lines}: {d:?}", d.line);
        }
    }
}

/// The worker pipe protocol: a decoded message re-encodes and decodes to the same message; headers
/// either parse or are an error.
pub fn worker_message(data: &[u8]) {
    let mut input = data;
    if let Ok(Some(message)) = read_message(&mut input, 1 << 20) {
        let bytes = message.encode();
        let back = read_message(&mut bytes.as_slice(), 1 << 20)
            .expect("a re-encoded message reads")
            .expect("and is not empty");
        assert_eq!(back, message);
        let _ = message.header::<Request>();
        let _ = message.header::<Reply>();
    }
}
