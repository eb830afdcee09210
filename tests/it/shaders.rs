//! Every WGSL file in `shaders/` parses and validates with naga, for every variant the
//! specialiser can produce, and translates to GLSL ES 300 (the WebGL2 path) for both entry
//! points. The uniform structs' naga layouts match the Rust structs the renderer uploads.

use naga::back::glsl;
use naga::valid::{Capabilities, ValidationFlags, Validator};
use shadelab::gpu::shader::ShaderKey;
use shadelab::gpu::uniforms::{FrameHeader, LightUniform, ObjectUniform};

/// The shader files validated here: the specialiser's (every variant) and the view overlay's
/// (one module, no variants). A file in `shaders/` that is not here is not validated: that
/// fails below.
const KNOWN_SHADERS: &[&str] = &["overlay.wgsl", "phong.wgsl"];

fn validate(source: &str, what: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{what}: {}", e.emit_to_string(source)));
    let info = Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{what}: {}", e.emit_to_string(source)));
    (module, info)
}

const SCENE_ENTRIES: &[(naga::ShaderStage, &str)] = &[
    (naga::ShaderStage::Vertex, "vs_main"),
    (naga::ShaderStage::Fragment, "fs_main"),
];

fn to_gles300(module: &naga::Module, info: &naga::valid::ModuleInfo, what: &str) {
    to_gles300_entries(module, info, what, SCENE_ENTRIES);
}

fn to_gles300_entries(
    module: &naga::Module,
    info: &naga::valid::ModuleInfo,
    what: &str,
    entries: &[(naga::ShaderStage, &str)],
) {
    for &(stage, entry) in entries {
        let options = glsl::Options {
            version: glsl::Version::Embedded {
                version: 300,
                is_webgl: true,
            },
            ..Default::default()
        };
        let pipeline = glsl::PipelineOptions {
            shader_stage: stage,
            entry_point: entry.to_string(),
            multiview: None,
        };
        let mut out = String::new();
        let mut writer = glsl::Writer::new(
            &mut out,
            module,
            info,
            &options,
            &pipeline,
            naga::proc::BoundsCheckPolicies::default(),
        )
        .unwrap_or_else(|e| panic!("{what} {entry}: GLSL ES 300 writer: {e}"));
        writer
            .write()
            .unwrap_or_else(|e| panic!("{what} {entry}: GLSL ES 300: {e}"));
        assert!(
            out.starts_with("#version 300 es"),
            "{what} {entry}: {}",
            &out[..40.min(out.len())]
        );
    }
}

/// The overlay's lines (`shadelab::gpu::overlay`): its one module validates and both entry
/// points translate to GLSL ES 300 (the WebGL2 path draws them too); its vertex input is the
/// renderer's `LineVertex`.
#[test]
fn the_overlay_shader_validates_and_translates_to_gles300() {
    let source = shadelab::gpu::renderer::OVERLAY_WGSL;
    let (module, info) = validate(source, "overlay.wgsl");
    to_gles300_entries(
        &module,
        &info,
        "overlay.wgsl",
        &[
            (naga::ShaderStage::Vertex, "vs_line"),
            (naga::ShaderStage::Fragment, "fs_line"),
        ],
    );
    assert_eq!(
        std::mem::size_of::<shadelab::gpu::overlay::LineVertex>(),
        24,
        "LineIn: two vec3<f32> at locations 0 and 1"
    );
}

#[test]
fn shaders_folder_holds_exactly_the_known_shaders() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
    let mut found: Vec<String> = std::fs::read_dir(dir)
        .expect("shaders/ exists")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    found.sort();
    assert!(!found.is_empty(), "shaders/ holds no WGSL");
    assert_eq!(
        found, KNOWN_SHADERS,
        "every shader file must have its variants validated here"
    );
}

#[test]
fn every_variant_validates_and_translates_to_gles300() {
    let keys = ShaderKey::all();
    assert!(
        keys.len() > 2000,
        "the specialiser's variants: {}",
        keys.len()
    );
    // Every variant is independent: on every core (the emission map doubled their number).
    use rayon::prelude::*;
    keys.par_iter().for_each(|key| {
        let source = key.wgsl();
        let what = format!("{key:?}");
        let (module, info) = validate(&source, &what);
        to_gles300(&module, &info, &what);
        // The entry point the renderer draws this variant with, when it is not fs_main.
        if key.fragment_entry() != "fs_main" {
            let entry = [(naga::ShaderStage::Fragment, key.fragment_entry())];
            to_gles300_entries(&module, &info, &what, &entry);
        }
    });
}

/// The screen-covering passes (the environment background, and MSAA's encode pass that reads
/// the resolved float target) and the floor's fragment entry (`fs_floor`, the same body in
/// every variant) translate for WebGL2 too, for every output.
#[test]
fn the_background_encode_and_floor_entries_translate_to_gles300() {
    use shadelab::gpu::shader::Output;
    let base = ShaderKey::all()
        .into_iter()
        .find(|k| k.reflection.is_some())
        .expect("a reflecting variant");
    for output in [Output::Srgb, Output::Linear, Output::Unclamped] {
        let key = ShaderKey { output, ..base };
        let what = format!("{key:?}");
        let (module, info) = validate(&key.wgsl(), &what);
        to_gles300_entries(
            &module,
            &info,
            &what,
            &[
                (naga::ShaderStage::Vertex, "vs_background"),
                (naga::ShaderStage::Fragment, "fs_background"),
                (naga::ShaderStage::Fragment, "fs_encode"),
                (naga::ShaderStage::Fragment, "fs_floor"),
            ],
        );
    }
}

#[test]
fn uniform_layouts_match_naga() {
    let key = ShaderKey::all()
        .into_iter()
        .find(|k| k.light_count == 16)
        .unwrap();
    let (module, _) = validate(&key.wgsl(), "layout");
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let size_of = |name: &str| {
        let (handle, _) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no struct {name}"));
        layouter[handle].size as usize
    };
    assert_eq!(size_of("Light"), std::mem::size_of::<LightUniform>());
    assert_eq!(size_of("Object"), std::mem::size_of::<ObjectUniform>());
    assert_eq!(
        size_of("Frame"),
        std::mem::size_of::<FrameHeader>() + 16 * std::mem::size_of::<LightUniform>()
    );
}

/// A negative control for the validator itself: a broken variant must be refused.
#[test]
fn a_broken_shader_is_refused() {
    let key = ShaderKey::all()[0];
    let broken = key.wgsl().replace("fn power(", "fn power_(");
    assert!(
        naga::front::wgsl::parse_str(&broken).is_err(),
        "an undefined function must not parse"
    );
    let no_header = shadelab::gpu::shader::PHONG_WGSL;
    assert!(
        naga::front::wgsl::parse_str(no_header).is_err(),
        "the source needs its header"
    );
}
