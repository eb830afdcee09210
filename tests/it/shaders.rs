//! Every WGSL file in `shaders/` parses and validates with naga, for every flag combination
//! the specialiser can produce at the light counts where the source changes kind (and each once
//! at a count between: [`validated_keys`]), and translates to GLSL ES 300 (the WebGL2 path) for
//! both entry points. The uniform structs' naga layouts match the Rust structs the renderer uploads.

use naga::back::glsl;
use naga::valid::{Capabilities, ValidationFlags, Validator};
use shadelab::gpu::shader::ShaderKey;
use shadelab::gpu::uniforms::{FrameHeader, LightUniform, ObjectUniform};
use shadelab::scene::MAX_LIGHTS;

/// The shader files validated here: the specialiser's ([`validated_keys`]) and the view overlay's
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

/// The light counts at which every variant is validated: none, one and two (where
/// `LIGHT_SLOTS - 1` and the first `if LIGHT_COUNT > k` guards change), and the most a scene may
/// hold (every guard true, the longest `lights` array). The count reaches the source only
/// through those sixteen guards, their indices `min(k, LIGHT_SLOTS - 1)` and the array's length.
const EVERY_VARIANT_AT: [u8; 4] = [0, 1, 2, MAX_LIGHTS as u8];

/// The variants validated: every one at the counts above; each flag combination once more at
/// one count between (3 to 15 in turn, by its position among its count's variants). All
/// 191,040 took 455 s of CPU (235 s on two cores, 2.4 ms each, three quarters of it the WGSL
/// parse): the largest single cost of the test suite, spent mostly on counts whose variants
/// differ from their neighbours' only in the two constants' values.
fn validated_keys() -> Vec<ShaderKey> {
    let all = ShaderKey::all();
    let between = (3..MAX_LIGHTS as u8).count();
    let mut position = std::collections::BTreeMap::<u8, usize>::new();
    all.into_iter()
        .filter(|key| {
            let n = position.entry(key.light_count).or_default();
            let i = *n;
            *n += 1;
            EVERY_VARIANT_AT.contains(&key.light_count)
                || i % between == usize::from(key.light_count - 3)
        })
        .collect()
}

/// What `keys` leaves out of [`validated_keys`]'s promise: a flag combination validated at no
/// count between, or a count between that never meets some value of some flag.
fn coverage_gaps(keys: &[ShaderKey]) -> Vec<String> {
    use std::collections::BTreeSet;
    let flags = |k: &ShaderKey| ShaderKey {
        light_count: 0,
        ..*k
    };
    // Every flag combination exists at the most lights.
    let combinations: BTreeSet<ShaderKey> = ShaderKey::all()
        .iter()
        .filter(|k| k.light_count == MAX_LIGHTS as u8)
        .map(flags)
        .collect();
    let mut gaps = Vec::new();
    let between: BTreeSet<ShaderKey> = keys
        .iter()
        .filter(|k| !EVERY_VARIANT_AT.contains(&k.light_count))
        .map(flags)
        .collect();
    let missed = combinations.difference(&between).count();
    if missed > 0 {
        gaps.push(format!("{missed} flag combinations at no count between"));
    }
    type Dimension = (&'static str, fn(&ShaderKey) -> String);
    let dimensions: [Dimension; 9] = [
        ("light types", |k| {
            format!("{} {} {}", k.has_directional, k.has_point, k.has_spot)
        }),
        ("specular", |k| format!("{:?}", k.specular)),
        ("shading, surface map, reflection", |k| {
            format!("{:?} {:?} {:?}", k.shading, k.surface, k.reflection)
        }),
        ("sides", |k| k.double_sided.to_string()),
        ("output", |k| format!("{:?}", k.output)),
        ("diffuse map", |k| k.diffuse_map.to_string()),
        ("emission map", |k| k.emission_map.to_string()),
        ("normal guard", |k| k.normal_guard.to_string()),
        ("attenuation", |k| k.attenuated.to_string()),
    ];
    for count in 3..MAX_LIGHTS as u8 {
        for (name, value) in dimensions {
            let wanted: BTreeSet<String> = combinations.iter().map(value).collect();
            let met: BTreeSet<String> = keys
                .iter()
                .filter(|k| k.light_count == count)
                .map(value)
                .collect();
            for v in wanted.difference(&met) {
                gaps.push(format!("{count} lights: {name} {v}"));
            }
        }
    }
    gaps
}

#[test]
fn every_flag_combination_validates_and_translates_to_gles300() {
    let keys = validated_keys();
    let all = ShaderKey::all();
    assert!(
        all.len() > 2000 && keys.len() > 40_000,
        "the specialiser's variants: {} of {} validated",
        keys.len(),
        all.len()
    );
    assert_eq!(coverage_gaps(&keys), Vec::<String>::new());
    // Negative controls: a count between without Blinn, and the interior counts dropped.
    let thinned: Vec<ShaderKey> = keys
        .iter()
        .filter(|k| !(k.light_count == 7 && k.specular == shadelab::scene::SpecularModel::Blinn))
        .copied()
        .collect();
    let gaps = coverage_gaps(&thinned);
    assert!(
        gaps.iter().any(|g| g == "7 lights: specular Blinn"),
        "{gaps:?}"
    );
    let boundaries_only: Vec<ShaderKey> = keys
        .iter()
        .filter(|k| EVERY_VARIANT_AT.contains(&k.light_count))
        .copied()
        .collect();
    assert!(
        coverage_gaps(&boundaries_only)[0].ends_with("flag combinations at no count between"),
        "{:?}",
        coverage_gaps(&boundaries_only)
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
