//! A scene is made ready to draw once ([`SceneRenderer::prepare`]) and a frame only records it
//! ([`Prepared::record`] takes no device, so it cannot create a pipeline, a bind group or a
//! buffer, nor write one). Here: a prepared scene drawn again and again, with other scenes
//! (of other sizes, multisampled) prepared and drawn in between, draws what a fresh render of
//! it draws, every time — it holds its own uniforms and attachments.
//!
//! [`SceneRenderer::prepare`]: shadelab::gpu::SceneRenderer::prepare
//! [`Prepared::record`]: shadelab::gpu::Prepared::record

use shadelab::gpu::native::NativeRenderer;
use shadelab::scene;

fn scene(json: &str) -> scene::Scene {
    scene::parse_scene(json).unwrap()
}

#[test]
fn a_prepared_scene_draws_the_same_frame_every_time_whatever_is_prepared_between() {
    let a = scene(
        r#"{"image": {"width": 48, "height": 40},
            "lights": [{"type": "point", "position": [2, 2, 3]}],
            "objects": [{"mesh": {"sphere": {"segments": 16, "rings": 8}},
                         "material": {"kd": [0.8, 0.3, 0.2]}}]}"#,
    );
    // Another size, another sample count, another light and material: every uniform and
    // attachment differs from a's.
    let b = scene(
        r#"{"image": {"width": 64, "height": 32},
            "render": {"msaa": 4},
            "camera": {"eye": [2, 1.5, 3]},
            "lights": [{"type": "directional", "direction": [-1, -1, -1], "color": [0.2, 0.9, 0.4]}],
            "objects": [{"mesh": {"cube": {}}, "material": {"kd": [0.1, 0.5, 0.9]}}]}"#,
    );
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let fresh_a = gpu.render(&a).unwrap();
    let fresh_b = gpu.render(&b).unwrap();
    // The comparison can fail: the two scenes draw different frames.
    assert!(fresh_a != fresh_b);

    let prepared_a = gpu.prepare(&a).unwrap();
    let (aw, ah) = (a.image.width, a.image.height);
    assert!(
        gpu.draw(&prepared_a, aw, ah).unwrap() == fresh_a,
        "first draw"
    );
    assert!(
        gpu.draw(&prepared_a, aw, ah).unwrap() == fresh_a,
        "second draw"
    );

    let prepared_b = gpu.prepare(&b).unwrap();
    let (bw, bh) = (b.image.width, b.image.height);
    assert!(
        gpu.draw(&prepared_b, bw, bh).unwrap() == fresh_b,
        "b, prepared after a"
    );
    // a after b was prepared (new attachments, new uniforms) and after a render of a third
    // scene through the same renderer.
    gpu.render(&b).unwrap();
    assert!(
        gpu.draw(&prepared_a, aw, ah).unwrap() == fresh_a,
        "a, drawn after b was prepared and rendered"
    );
    // Negative control: a's frame is not what b's preparation draws.
    assert!(gpu.draw(&prepared_b, bw, bh).unwrap() != fresh_a);
}

/// A custom shader's alpha is never written: its pipelines mask alpha, so the target keeps the
/// clear's 1 and a browser canvas (premultiplied) stays opaque whatever the shader returns,
/// while its colour is written as returned.
#[test]
fn a_custom_shaders_alpha_is_not_written_but_its_colour_is() {
    let mut s = scene(
        r#"{"image": {"width": 32, "height": 32},
            "objects": [{"mesh": {"sphere": {"segments": 16, "rings": 8}}}]}"#,
    );
    let wgsl = shadelab::gpu::shader::FLOOR_WGSL.replace(
        "vec4<f32>(1.0, 1.0, 1.0, 1.0)",
        "vec4<f32>(0.5, 0.25, 0.125, 0.25)",
    );
    assert_ne!(wgsl, shadelab::gpu::shader::FLOOR_WGSL);
    s.shader = Some(scene::CustomShader { wgsl });
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let float = gpu.render_float(&s).unwrap();
    let centre = float[16 * 32 + 16];
    // The shader ran here (its colour, not the black background) ...
    assert_eq!(&centre[..3], &[0.5, 0.25, 0.125], "{centre:?}");
    // ... and its 0.25 alpha did not reach the target.
    assert_eq!(centre[3], 1.0, "{centre:?}");
    assert!(float.iter().all(|p| p[3] == 1.0));
}
