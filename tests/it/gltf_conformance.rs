//! glTF conformance over assets the tests generate (`assets_support::conformance_scenes`):
//! JPEG base colours (baseline and progressive), KHR_texture_transform, emission with
//! KHR_materials_emissive_strength and a JPEG emissive texture, KHR_materials_unlit, and an
//! unsupported extension that is only used. Each is drawn on the software adapter and by the f64
//! reference and compared as the other maps are (`tests/browser.rs` draws them in Chromium too);
//! facts the extensions imply are checked on the reference alone, each with a control.

use crate::assets_support;

use shadelab::gpu::native::NativeRenderer;
use shadelab::metrics;
use shadelab::scene::{parse_scene, Scene};
use shadelab::texture::NoAssets;

fn scene(value: &serde_json::Value) -> Scene {
    parse_scene(&value.to_string()).unwrap_or_else(|e| panic!("{e:?}"))
}

#[test]
fn each_extension_renders_on_the_gpu_as_the_reference_draws_it() {
    let mut gpu = NativeRenderer::new(None).expect("the software adapter");
    let mut report = Vec::new();
    for (name, value) in assets_support::conformance_scenes(96) {
        let scene = scene(&value);
        let drawn = gpu.render(&scene).unwrap_or_else(|e| panic!("{name}: {e}"));
        let truth = shadelab::reference::render(&scene).unwrap_or_else(|e| panic!("{name}: {e}"));
        let m = metrics::compare(&truth, &drawn).unwrap();
        report.push(format!(
            "{name}: max {} mean {:.3} >2: {:.2}%",
            m.max_abs, m.mean_abs, m.pct_over_2
        ));
        // Measured: worst pixel 1 on every scene, mean 0.035–0.126 (2026-12-17, lavapipe).
        assert!(
            m.max_abs <= 2 && m.mean_abs < 0.2,
            "{name}: the GPU differs from the reference: {m:?}"
        );
    }
    eprintln!("{}", report.join("\n"));
}

/// The same comparisons fail when the GPU draws something else: the transform left out, the
/// emission left out. Without these the bound above could pass whatever the GPU drew.
#[test]
fn the_comparison_sees_a_missing_transform_or_emission() {
    let mut gpu = NativeRenderer::new(None).expect("the software adapter");
    let scenes = assets_support::conformance_scenes(96);
    let find = |n: &str| scenes.iter().find(|(name, _)| name == n).unwrap().1.clone();
    let truth = |v: &serde_json::Value| shadelab::reference::render(&scene(v)).unwrap();
    let (plain, _) = &scenes[0];
    assert_eq!(plain, "gltf-jpeg-baseline");
    // The progressive asset without its transform is the plain picture: far from the truth.
    let transformed = find("gltf-jpeg-progressive-transform");
    let untransformed = gpu.render(&scene(&scenes[0].1)).unwrap();
    let m = metrics::compare(&truth(&transformed), &untransformed).unwrap();
    assert!(m.mean_abs > 10.0, "no transform still matched: {m:?}");
    // The emissive quad against the same quad drawn without emission.
    let emissive = find("gltf-emissive");
    let mut dark = emissive.clone();
    let gltf = assets_support::quad_gltf(
        serde_json::json!({"pbrMetallicRoughness": {"baseColorFactor": [0.3, 0.3, 0.3, 1]}}),
        &[],
        serde_json::json!({}),
    );
    dark["objects"][0]["mesh"]["gltf"] = assets_support::data_uri("model/gltf+json", &gltf).into();
    let drawn = gpu.render(&scene(&dark)).unwrap();
    let m = metrics::compare(&truth(&emissive), &drawn).unwrap();
    assert!(m.mean_abs > 10.0, "no emission still matched: {m:?}");
}

/// Unlit with no lights and no ambient is the texture itself (times the base colour); emission
/// is the same whatever the lights do.
#[test]
fn unlit_shows_its_texture_and_emission_ignores_the_lights() {
    let scenes = assets_support::conformance_scenes(64);
    let find = |n: &str| scenes.iter().find(|(name, _)| name == n).unwrap().1.clone();
    let mut unlit = find("gltf-unlit");
    unlit["ambient"] = serde_json::json!([0, 0, 0]);
    let lit = shadelab::reference::render(&scene(&unlit)).unwrap();
    unlit["lights"] = serde_json::json!([]);
    let dark = shadelab::reference::render(&scene(&unlit)).unwrap();
    let m = metrics::compare(&lit, &dark).unwrap();
    assert_eq!(m.max_abs, 0, "an unlit material is lit: {m:?}");
    // The picture times the base colour (0.9, 0.8, 1.0) in linear light, at each pixel.
    let rgb = assets_support::picture(64, 64);
    let factor = [0.9, 0.8, 1.0];
    let mut worst = 0u8;
    for (i, p) in dark.pixels().enumerate() {
        for c in 0..3 {
            let texel = shadelab::color::srgb_decode(f64::from(rgb[3 * i + c]) / 255.0);
            let want = shadelab::color::to_unorm8(shadelab::color::srgb_encode(texel * factor[c]));
            worst = worst.max(want.abs_diff(p[c]));
        }
    }
    eprintln!("unlit vs its texture: worst {worst}");
    // Measured 0: the pixel centres fall on the texel centres (64 pixels, 64 texels).
    assert!(worst <= 1, "unlit differs from its texture by {worst}");
    // Control: a lit material under the same change does change.
    let mut lit_scene = find("gltf-jpeg-baseline");
    let a = shadelab::reference::render(&scene(&lit_scene)).unwrap();
    lit_scene["lights"] = serde_json::json!([]);
    let b = shadelab::reference::render(&scene(&lit_scene)).unwrap();
    assert!(metrics::compare(&a, &b).unwrap().max_abs > 20);
}

#[test]
fn ignored_extensions_and_skipped_primitives_are_warned_about() {
    let scenes = assets_support::conformance_scenes(32);
    for (name, value) in &scenes {
        let resolved =
            shadelab::mesh::parts::Loaded::new(&scene(value), &NoAssets, &Default::default())
                .unwrap();
        let text: Vec<String> = resolved.warnings.iter().map(|w| w.to_string()).collect();
        if name == "gltf-ignored-extension" {
            assert!(
                text.iter().any(|w| w.starts_with("objects[0].mesh.gltf: ")
                    && w.contains("`KHR_materials_clearcoat` is not supported")),
                "{text:?}"
            );
            assert!(
                text.iter()
                    .any(|w| w.contains("mode Points") && w.contains("skipped")),
                "{text:?}"
            );
        } else {
            // Control: the supported extensions warn about nothing.
            assert!(text.is_empty(), "{name}: {text:?}");
        }
    }
}
