//! A scene is made ready to draw once ([`SceneRenderer::prepare`]) and a frame only records it
//! ([`Prepared::record`] takes no device, so it cannot create a pipeline, a bind group or a
//! buffer, nor write one). Here: a prepared scene drawn again and again, with other scenes
//! (of other sizes, multisampled) prepared and drawn in between, draws what a fresh render of
//! it draws, every time — it holds its own uniforms and attachments.
//!
//! [`SceneRenderer::prepare`]: shadelab::gpu::SceneRenderer::prepare
//! [`Prepared::record`]: shadelab::gpu::Prepared::record

use shadelab::gpu::native::NativeRenderer;
use shadelab::gpu::shader::ShaderKey;
use shadelab::scene;

fn scene(json: &str) -> scene::Scene {
    scene::parse_scene(json).unwrap()
}

/// The shader variants `s` draws with, one per object, as the renderer chose them.
fn shader_keys(gpu: &mut NativeRenderer, s: &scene::Scene) -> Vec<ShaderKey> {
    gpu.prepare(s).unwrap().shader_keys()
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
    assert!(gpu.draw(&prepared_a).unwrap() == fresh_a, "first draw");
    assert!(gpu.draw(&prepared_a).unwrap() == fresh_a, "second draw");

    let prepared_b = gpu.prepare(&b).unwrap();
    assert!(
        gpu.draw(&prepared_b).unwrap() == fresh_b,
        "b, prepared after a"
    );
    // a after b was prepared (new attachments, new uniforms) and after a render of a third
    // scene through the same renderer.
    gpu.render(&b).unwrap();
    assert!(
        gpu.draw(&prepared_a).unwrap() == fresh_a,
        "a, drawn after b was prepared and rendered"
    );
    // Negative control: a's frame is not what b's preparation draws.
    assert!(gpu.draw(&prepared_b).unwrap() != fresh_a);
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
    // The built-in shader with its output's colour and alpha replaced.
    let wgsl = shadelab::gpu::shader::PHONG_WGSL.replacen(
        "    return encode(color);",
        "    return vec4<f32>(0.5, 0.25, 0.125, 0.25 + color.x * 0.0);",
        1,
    );
    assert_ne!(wgsl, shadelab::gpu::shader::PHONG_WGSL);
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

/// The floor (`RenderOptions::floor`) draws every object, custom shader or not, with the
/// constant fragment shader `fs_floor`: white where the scene draws an object, the background
/// elsewhere, the same pixels covered.
#[test]
fn the_floor_draws_every_object_white_on_the_background() {
    use shadelab::gpu::RenderOptions;
    let mut s = scene(
        r#"{"image": {"width": 40, "height": 40, "background": [0.2, 0.2, 0.2]},
            "lights": [{"type": "point", "position": [2, 2, 3]}],
            "objects": [{"mesh": {"sphere": {"segments": 16, "rings": 8}},
                         "material": {"kd": [0.8, 0.3, 0.2]}}]}"#,
    );
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let floor = RenderOptions {
        floor: true,
        ..RenderOptions::default()
    };
    let shaded = gpu.render(&s).unwrap();
    let background = shaded.get_pixel(0, 0).0;
    let (floor_image, _) = gpu.render_with(&s, floor).unwrap();
    let mut object = 0;
    for (a, b) in shaded.pixels().zip(floor_image.pixels()) {
        if a.0 == background {
            assert_eq!(b.0, background);
        } else {
            object += 1;
            assert_eq!(b.0, [255, 255, 255, 255]);
        }
    }
    assert!(object > 200, "{object} object pixels");
    // Negative control: the shaded frame is not the floor's.
    assert!(shaded != floor_image);
    // A custom shader is replaced too.
    s.shader = Some(scene::CustomShader {
        wgsl: shadelab::gpu::shader::PHONG_WGSL.to_string(),
    });
    assert!(gpu.render_with(&s, floor).unwrap().0 == floor_image);
}

/// The normal's guard (its fallback to the face normal when it is too short to normalise) is
/// left out exactly where no interpolated normal can be too short: smooth shading, one sample
/// a pixel, a mesh whose normals never vanish and a transform that keeps them in range; and
/// the frame drawn without it is the frame drawn with it.
#[test]
fn the_normal_guard_is_left_out_only_where_no_normal_can_vanish() {
    let with = |objects: &str, render: &str| {
        scene(&format!(
            r#"{{"image": {{"width": 48, "height": 40}}, "render": {render},
                "lights": [{{"type": "point", "position": [2, 2, 3]}}],
                "objects": [{objects}]}}"#
        ))
    };
    let sphere = r#"{"mesh": {"sphere": {"segments": 16, "rings": 8}}}"#;
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let guards = |gpu: &mut NativeRenderer, s: &scene::Scene| -> Vec<bool> {
        shader_keys(gpu, s).iter().map(|k| k.normal_guard).collect()
    };
    let smooth = with(sphere, "{}");
    assert_eq!(
        guards(&mut gpu, &smooth),
        [false],
        "a sphere, smooth, one sample"
    );
    // The controls: each condition taken away in turn keeps the guard.
    let cases = [
        (with(sphere, r#"{"msaa": 4}"#), "four samples"),
        (with(sphere, r#"{"shading": "flat"}"#), "flat shading"),
        (with(sphere, r#"{"shading": "gouraud"}"#), "gouraud shading"),
        (
            with(
                r#"{"mesh": {"sphere": {"segments": 16, "rings": 8}}, "transform": {"scale": [1, 0, 1]}}"#,
                "{}",
            ),
            "a zero scale",
        ),
        (
            with(
                r#"{"mesh": {"triangles": {"positions": [[0,0,0],[1,0,0],[0,1,0]],
                                           "normals": [[0,0,1],[0,0,-1],[0,0,1]]}}}"#,
                "{}",
            ),
            "normals facing apart",
        ),
        (
            with(
                r#"{"mesh": {"triangles": {"positions": [[0,0,0],[1,0,0],[0,1,0]],
                                           "normals": [[0,0,0],[0,0,0],[0,0,0]]}}}"#,
                "{}",
            ),
            "zero normals",
        ),
    ];
    for (s, what) in &cases {
        assert_eq!(guards(&mut gpu, s), [true], "{what}");
    }
    // Whether a frame drawn without the guard is right is what every golden and reference
    // comparison of a smooth one-sample scene checks (tests/it/golden.rs, tests/it/reference.rs).
}

/// The attenuation factor is left out exactly where every point and spot light's
/// 1/(ad² + bd + c) is the constant 1 (a = b = 0, c = 1, the default); a directional light
/// never attenuates. Left out, the frame is the frame the factor draws: 1/(0·d² + 0·d + 1) is 1
/// exactly in f32 (the accuracy suite's general-shader comparison, which always computes the
/// factor, checks the same on every scene).
#[test]
fn the_attenuation_factor_is_left_out_only_where_every_factor_is_one() {
    let with = |lights: &str| {
        scene(&format!(
            r#"{{"image": {{"width": 48, "height": 40}}, "lights": [{lights}],
                "objects": [{{"mesh": {{"sphere": {{"segments": 16, "rings": 8}}}},
                              "material": {{"kd": [0.8, 0.3, 0.2], "ks": [0.5, 0.5, 0.5]}}}}]}}"#
        ))
    };
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let attenuated = |gpu: &mut NativeRenderer, s: &scene::Scene| -> Vec<bool> {
        shader_keys(gpu, s).iter().map(|k| k.attenuated).collect()
    };
    let point = r#"{"type": "point", "position": [2, 2, 3]}"#;
    let spot =
        r#"{"type": "spot", "position": [0, 3, 2], "direction": [0, -1, -0.6], "cutoff_deg": 40}"#;
    let sun = r#"{"type": "directional", "direction": [-1, -1, -1]}"#;
    for (lights, what) in [
        (point.to_string(), "a point light, default attenuation"),
        (format!("{point}, {spot}, {sun}"), "point, spot and directional, default attenuation"),
        (
            r#"{"type": "point", "position": [2, 2, 3], "attenuation": {"constant": 1, "linear": 0, "quadratic": 0}}"#.to_string(),
            "a point light with (1, 0, 0) written out",
        ),
        (sun.to_string(), "a directional light only"),
    ] {
        assert_eq!(attenuated(&mut gpu, &with(&lights)), [false], "{what}");
    }
    // The controls: any coefficient away from (1, 0, 0) on a point or spot light keeps it.
    for (lights, what) in [
        (
            r#"{"type": "point", "position": [2, 2, 3], "attenuation": {"constant": 1, "linear": 0.1, "quadratic": 0}}"#.to_string(),
            "a linear term",
        ),
        (
            r#"{"type": "point", "position": [2, 2, 3], "attenuation": {"constant": 1, "linear": 0, "quadratic": 0.02}}"#.to_string(),
            "a quadratic term",
        ),
        (
            format!(
                r#"{point}, {{"type": "spot", "position": [0, 3, 2], "direction": [0, -1, -0.6], "cutoff_deg": 40, "attenuation": {{"constant": 2, "linear": 0, "quadratic": 0}}}}"#
            ),
            "a spot light's constant 2, beside a default point light",
        ),
    ] {
        assert_eq!(attenuated(&mut gpu, &with(&lights)), [true], "{what}");
    }
    // The frame without the factor is the frame with it: the general shader computes it.
    let s = with(&format!("{point}, {spot}"));
    let specialised = gpu.render(&s).unwrap();
    let options = shadelab::gpu::RenderOptions {
        general_shader: true,
        ..Default::default()
    };
    let (general, _) = gpu.render_with(&s, options).unwrap();
    assert!(
        specialised == general,
        "the frame changed without the factor"
    );
    // The comparison can fail: a light with a linear term draws another frame.
    let dimmer = with(&format!(
        r#"{{"type": "point", "position": [2, 2, 3], "attenuation": {{"constant": 1, "linear": 0.1, "quadratic": 0}}}}, {spot}"#
    ));
    assert!(gpu.render(&dimmer).unwrap() != specialised);
}
