//! The scene format end to end through the public API: defaults, every kind of error with its
//! path and message, all errors reported together, canonical JSON round trips, content ids,
//! warnings, and a bad scene never panicking.

use base64::engine::general_purpose::STANDARD;
use base64::Engine as _;
use serde_json::{json, Value};
use shadelab::scene::*;

const MINIMAL: &str = r#"{ "lights": [{ "type": "point", "position": [2, 2, 3] }],
  "objects": [{ "mesh": { "sphere": {} } }] }"#;

fn parse(json: &str) -> Scene {
    match parse_scene(json) {
        Ok(scene) => scene,
        Err(e) => panic!("expected a valid scene, got {e}\n{json}"),
    }
}

fn errors(json: &str) -> Vec<SceneError> {
    match parse_scene(json) {
        Ok(scene) => panic!("expected errors, got a valid scene: {scene:?}\n{json}"),
        Err(SceneErrors(errors)) => errors,
    }
}

/// The scene has exactly one error, at `path`, whose message contains every one of `parts`.
fn assert_one_error(json: &str, path: &str, parts: &[&str]) {
    let errors = errors(json);
    assert_eq!(errors.len(), 1, "expected one error, got {errors:#?}");
    let e = &errors[0];
    assert_eq!(e.path, path, "wrong path for {e:?}");
    for part in parts {
        assert!(
            e.message.contains(part),
            "message {:?} lacks {part:?}",
            e.message
        );
    }
}

/// A scene with one object whose inline material is `material`.
fn with_material(material: Value) -> String {
    json!({"objects": [{"mesh": {"sphere": {}}, "material": material}]}).to_string()
}

fn png_data_uri(width: u32, height: u32) -> String {
    let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec();
    png.extend_from_slice(&width.to_be_bytes());
    png.extend_from_slice(&height.to_be_bytes());
    png.extend_from_slice(&[8, 6, 0, 0, 0]);
    format!("data:image/png;base64,{}", STANDARD.encode(&png))
}

// ---- Defaults ------------------------------------------------------------------------------

#[test]
fn minimal_scene_gets_every_default_of_the_spec() {
    let s = parse(MINIMAL);
    // Literal values from the spec, not the model's Default impls: the two must agree.
    assert_eq!(s.version, 1);
    assert_eq!(s.name, "");
    assert_eq!(
        (s.image.width, s.image.height, s.image.background),
        (512, 512, [0.0; 3])
    );
    assert_eq!(s.camera.eye, [0.0, 0.0, 5.0]);
    assert_eq!(s.camera.target, [0.0, 0.0, 0.0]);
    assert_eq!(s.camera.up, [0.0, 1.0, 0.0]);
    assert_eq!(
        (s.camera.fov_y_deg, s.camera.near, s.camera.far),
        (45.0, 0.1, 100.0)
    );
    assert_eq!(s.ambient, [0.1, 0.1, 0.1]);
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.lights[0].diffuse, [1.0; 3]);
    assert_eq!(s.lights[0].specular, [1.0; 3]);
    assert_eq!(
        s.lights[0].kind,
        LightKind::Point {
            position: [2.0, 2.0, 3.0],
            attenuation: Attenuation {
                constant: 1.0,
                linear: 0.0,
                quadratic: 0.0
            },
        }
    );
    assert!(s.materials.is_empty());
    assert_eq!(s.objects.len(), 1);
    let o = &s.objects[0];
    assert_eq!(
        o.mesh,
        Mesh::Sphere {
            radius: 1.0,
            segments: 64,
            rings: 32
        }
    );
    let MaterialRef::Inline(m) = &o.material else {
        panic!("expected the default inline material")
    };
    assert_eq!(m.ka, [1.0; 3]);
    assert_eq!(m.kd, [0.8; 3]);
    assert_eq!(m.ks, [0.5; 3]);
    assert_eq!(m.shininess, 32.0);
    assert_eq!(m.reflectivity, [0.0; 3]);
    assert_eq!(
        (&m.diffuse_map, &m.bump_map, &m.normal_map),
        (&None, &None, &None)
    );
    assert_eq!(m.bump_scale, 1.0);
    assert!(!m.double_sided);
    assert_eq!(o.transform.translate, [0.0; 3]);
    assert_eq!(o.transform.rotate_deg, [0.0; 3]);
    assert_eq!(o.transform.scale, [1.0; 3]);
    assert_eq!(o.shading, None);
    assert_eq!(s.environment, None);
    assert_eq!(s.render.shading, Shading::Phong.into());
    assert_eq!(s.render.specular, SpecularModel::Phong);
    assert_eq!(s.render.msaa, 1);
    assert_eq!(s.render.encoding, Encoding::Srgb);
    assert_eq!(s.shader, None);
}

#[test]
fn an_empty_object_is_the_default_scene() {
    assert_eq!(parse("{}"), Scene::default());
}

#[test]
fn mesh_defaults_match_the_spec() {
    let mesh = |m: Value| {
        parse(&json!({"objects": [{"mesh": m}]}).to_string()).objects[0]
            .mesh
            .clone()
    };
    assert_eq!(
        mesh(json!({"plane": {}})),
        Mesh::Plane {
            size: [2.0, 2.0],
            subdivisions: 1
        }
    );
    assert_eq!(mesh(json!({"cube": {}})), Mesh::Cube { size: 2.0 });
    assert_eq!(
        mesh(json!({"torus": {}})),
        Mesh::Torus {
            major: 1.0,
            minor: 0.25,
            segments: 64,
            rings: 32
        }
    );
}

#[test]
fn spot_light_defaults_and_color_overrides() {
    let s = parse(
        r#"{"lights": [{"type": "spot", "position": [0, 3, 0], "direction": [0, -1, 0],
                        "color": [2, 2, 2], "specular": [0.5, 0.5, 0.5]}]}"#,
    );
    let light = &s.lights[0];
    assert_eq!(
        light.diffuse, [2.0; 3],
        "color sets diffuse, and may exceed 1"
    );
    assert_eq!(
        light.specular, [0.5; 3],
        "an explicit specular wins over color"
    );
    let LightKind::Spot {
        cutoff_deg,
        exponent,
        attenuation,
        ..
    } = light.kind
    else {
        panic!("expected a spot light, got {:?}", light.kind)
    };
    assert_eq!((cutoff_deg, exponent), (30.0, 0.0));
    assert_eq!(attenuation, Attenuation::default());
}

#[test]
fn integers_may_be_integral_floats_but_not_fractions() {
    let s = parse(r#"{"image": {"width": 64.0, "height": 32}}"#);
    assert_eq!((s.image.width, s.image.height), (64, 32));
    assert_one_error(
        r#"{"image": {"width": 64.5}}"#,
        "image.width",
        &["expected an integer in 1..=4096", "got 64.5"],
    );
}

#[test]
fn textures_accept_both_forms() {
    let s = parse(&with_material(json!({
        "diffuse_map": "builtin:checker",
        "normal_map": {"src": "builtin:bricks-normal", "filter": "nearest", "mipmaps": false},
        "bump_map": {"src": "asset:AbCd_-0123456789"},
    })));
    let m = s.material_of(&s.objects[0]);
    assert_eq!(m.diffuse_map, Some(Texture::new("builtin:checker")));
    assert_eq!(
        m.normal_map,
        Some(Texture {
            src: "builtin:bricks-normal".into(),
            filter: Filter::Nearest,
            mipmaps: false
        })
    );
    assert_eq!(m.bump_map, Some(Texture::new("asset:AbCd_-0123456789")));
}

#[test]
fn embedded_png_and_gltf_are_accepted() {
    let glb = format!(
        "data:model/gltf-binary;base64,{}",
        STANDARD.encode(b"glTF\x02\0\0\0\x0c\0\0\0")
    );
    let gltf = format!(
        "data:model/gltf+json;base64,{}",
        STANDARD.encode(br#"{"asset":{"version":"2.0"}}"#)
    );
    let s = parse(
        &json!({"objects": [
            {"mesh": {"gltf": glb}, "material": {"diffuse_map": png_data_uri(4, 4)}},
            {"mesh": {"gltf": gltf}},
            {"mesh": {"gltf": "asset:0123456789abcdef"}},
        ]})
        .to_string(),
    );
    assert_eq!(s.objects.len(), 3);
    assert_eq!(
        s.objects[2].mesh,
        Mesh::Gltf("asset:0123456789abcdef".into())
    );
}

#[test]
fn scale_may_be_a_number_or_a_triple_and_zero() {
    let s = parse(
        r#"{"objects": [{"mesh": {"cube": {}}, "transform": {"scale": 2}},
                        {"mesh": {"cube": {}}, "transform": {"scale": [1, 0, -1]}}]}"#,
    );
    assert_eq!(s.objects[0].transform.scale, [2.0; 3]);
    assert_eq!(s.objects[1].transform.scale, [1.0, 0.0, -1.0]);
}

#[test]
fn triangles_extension_reads_positions_normals_uvs_indices() {
    let s = parse(
        r#"{"objects": [{"mesh": {"triangles": {
            "positions": [[0,0,0],[1,0,0],[0,1,0],[1,1,0]],
            "normals": [[0,0,1],[0,0,1],[0,0,1],[0,0,0]],
            "uvs": [[0,0],[1,0],[0,1],[1,1]],
            "indices": [0,1,2, 2,1,3]}}}]}"#,
    );
    let Mesh::Triangles(t) = &s.objects[0].mesh else {
        panic!("expected triangles")
    };
    assert_eq!(t.positions.len(), 4);
    assert_eq!(t.indices.as_deref(), Some([0, 1, 2, 2, 1, 3].as_slice()));
    assert_eq!(t.triangle_count(), 2);
}

// ---- Each invalid case: path and message ---------------------------------------------------

#[test]
fn misspelt_field_is_reported_with_a_suggestion() {
    assert_one_error(
        r#"{"lights": [{"type": "point", "position": [0, 1, 0], "difuse": [1, 1, 1]}]}"#,
        "lights[0].difuse",
        &["unknown field `difuse`", "did you mean `diffuse`?"],
    );
    assert_one_error(
        r#"{"camra": {}}"#,
        "camra",
        &["unknown field `camra`", "did you mean `camera`?"],
    );
}

#[test]
fn wrong_type_says_what_was_expected() {
    assert_one_error(
        r#"{"image": {"width": "512"}}"#,
        "image.width",
        &["expected an integer in 1..=4096", r#"got the string "512""#],
    );
    assert_one_error(
        &with_material(json!({"double_sided": "yes"})),
        "objects[0].material.double_sided",
        &["expected true or false"],
    );
    assert_one_error(
        r#"{"ambient": 0.2}"#,
        "ambient",
        &["expected an RGB triple", "got 0.2"],
    );
}

#[test]
fn out_of_range_coefficient_names_the_material() {
    assert_one_error(
        r#"{"materials": {"shiny": {"ks": [0.5, 1.5, 0.5]}}}"#,
        "materials.shiny.ks",
        &[
            "expected an RGB triple [r, g, b] with each value in 0..=1",
            "got [0.5, 1.5, 0.5]",
        ],
    );
    assert_one_error(
        r#"{"materials": {"my shiny": {"shininess": 20000}}}"#,
        r#"materials["my shiny"].shininess"#,
        &["expected a number in 0..=10000", "got 20000"],
    );
}

#[test]
fn image_side_must_be_1_to_4096() {
    for bad in ["0", "99999", "-1"] {
        assert_one_error(
            &format!(r#"{{"image": {{"width": {bad}}}}}"#),
            "image.width",
            &["expected an integer in 1..=4096", &format!("got {bad}")],
        );
    }
    assert_one_error(
        r#"{"image": {"background": [0, 0, 2]}}"#,
        "image.background",
        &["0..=1"],
    );
}

#[test]
fn at_most_16_lights() {
    let light = json!({"type": "directional", "direction": [0, -1, 0]});
    let scene = json!({"lights": vec![light; 17]}).to_string();
    assert_one_error(&scene, "lights", &["at most 16 lights, got 17"]);
}

#[test]
fn segment_counts_are_bounded() {
    assert_one_error(
        r#"{"objects": [{"mesh": {"sphere": {"segments": 1000000}}}]}"#,
        "objects[0].mesh.sphere.segments",
        &[
            "expected an integer in 3..=2048",
            "segment and ring counts are bounded",
            "got 1000000",
        ],
    );
    assert_one_error(
        r#"{"objects": [{"mesh": {"torus": {"rings": 2}}}]}"#,
        "objects[0].mesh.torus.rings",
        &["3..=2048"],
    );
}

#[test]
fn attenuation_may_not_be_all_zero() {
    assert_one_error(
        r#"{"lights": [{"type": "point", "position": [0, 1, 0],
                        "attenuation": {"constant": 0, "linear": 0, "quadratic": 0}}]}"#,
        "lights[0].attenuation",
        &["at least one of constant, linear, quadratic > 0"],
    );
    assert_one_error(
        r#"{"lights": [{"type": "point", "position": [0, 1, 0], "attenuation": {"linear": -1}}]}"#,
        "lights[0].attenuation.linear",
        &["expected a number >= 0, got -1"],
    );
}

#[test]
fn spot_cutoff_is_0_to_90() {
    assert_one_error(
        r#"{"lights": [{"type": "spot", "position": [0, 1, 0], "direction": [0, -1, 0],
                        "cutoff_deg": 91}]}"#,
        "lights[0].cutoff_deg",
        &["expected a number in 0..=90, got 91"],
    );
}

#[test]
fn unknown_material_name_gets_a_suggestion() {
    assert_one_error(
        r#"{"materials": {"shiny": {}, "matte": {}}, "objects": [{"mesh": {"cube": {}}, "material": "shinny"}]}"#,
        "objects[0].material",
        &["unknown material `shinny`", "did you mean `shiny`?"],
    );
    assert_one_error(
        r#"{"objects": [{"mesh": {"cube": {}}, "material": "gold"}]}"#,
        "objects[0].material",
        &["unknown material `gold`", "defines none"],
    );
}

#[test]
fn file_paths_and_urls_are_never_read() {
    for src in [
        "../../etc/passwd",
        "http://x/y.png",
        "/etc/passwd",
        "C:\\tex.png",
        "file:///x.png",
        "tex.png",
    ] {
        assert_one_error(
            &with_material(json!({"diffuse_map": src})),
            "objects[0].material.diffuse_map",
            &[
                "is not a texture source",
                "file paths and URLs are never read",
            ],
        );
    }
    assert_one_error(
        &with_material(json!({"normal_map": {"src": "http://x/y.png"}})),
        "objects[0].material.normal_map.src",
        &["file paths and URLs are never read"],
    );
    assert_one_error(
        r#"{"objects": [{"mesh": {"gltf": "../model.glb"}}]}"#,
        "objects[0].mesh.gltf",
        &["is not a glTF source", "file paths and URLs are never read"],
    );
}

#[test]
fn bad_texture_sources_are_explained() {
    let at = "objects[0].material.diffuse_map";
    assert_one_error(
        &with_material(json!({"diffuse_map": "builtin:chekcer"})),
        at,
        &[
            "unknown builtin texture `chekcer`",
            "did you mean `checker`?",
        ],
    );
    assert_one_error(
        &with_material(json!({"diffuse_map": "asset:short"})),
        at,
        &["8 to 64 base64url"],
    );
    assert_one_error(
        &with_material(json!({"diffuse_map": "data:image/gif;base64,AAAA"})),
        at,
        &["unsupported data URI type `image/gif`"],
    );
    assert_one_error(
        &with_material(json!({"diffuse_map": "data:image/jpeg;base64,AAAA"})),
        at,
        &["does not hold a JPEG"],
    );
    assert_one_error(
        &with_material(json!({"diffuse_map": "data:image/png;base64,%%%%"})),
        at,
        &["not valid base64"],
    );
    assert_one_error(
        &with_material(
            json!({"diffuse_map": format!("data:image/png;base64,{}", STANDARD.encode(b"GIF89a......"))}),
        ),
        at,
        &["does not hold a PNG"],
    );
    assert_one_error(
        &with_material(json!({"diffuse_map": png_data_uri(9000, 4)})),
        at,
        &["9000×4", "1..=8192"],
    );
    assert_one_error(
        &with_material(json!({"diffuse_map": {"src": "builtin:checker", "filter": "bilinear"}})),
        "objects[0].material.diffuse_map.filter",
        &["unknown texture filter `bilinear`", "linear, nearest"],
    );
    assert_one_error(
        r#"{"objects": [{"mesh": {"gltf": "builtin:teapot"}}]}"#,
        "objects[0].mesh.gltf",
        &["unknown builtin mesh `teapot`"],
    );
}

#[test]
fn unknown_light_type_gets_a_suggestion() {
    assert_one_error(
        r#"{"lights": [{"type": "pont", "position": [0, 1, 0]}]}"#,
        "lights[0].type",
        &["unknown light type `pont`", "did you mean `point`?"],
    );
    assert_one_error(
        r#"{"lights": [{"position": [0, 1, 0]}]}"#,
        "lights[0].type",
        &["missing required field `type`", "directional, point, spot"],
    );
}

#[test]
fn each_light_type_takes_only_its_own_fields() {
    assert_one_error(
        r#"{"lights": [{"type": "directional", "direction": [0, -1, 0], "position": [0, 1, 0]}]}"#,
        "lights[0].position",
        &[
            "unknown field `position` for a directional light",
            "only point and spot lights have it",
        ],
    );
    assert_one_error(
        r#"{"lights": [{"type": "point", "position": [0, 1, 0], "cutoff_deg": 10}]}"#,
        "lights[0].cutoff_deg",
        &[
            "unknown field `cutoff_deg` for a point light",
            "only spot lights",
        ],
    );
    assert_one_error(
        r#"{"lights": [{"type": "directional", "direction": [0, 0, 0]}]}"#,
        "lights[0].direction",
        &["expected a non-zero direction"],
    );
    assert_one_error(
        r#"{"lights": [{"type": "spot", "position": [0, 1, 0]}]}"#,
        "lights[0].direction",
        &["missing required field `direction`"],
    );
}

#[test]
fn mesh_needs_exactly_one_kind() {
    assert_one_error(
        r#"{"objects": [{"mesh": {"sphere": {}, "cube": {}}}]}"#,
        "objects[0].mesh",
        &["expected exactly one mesh kind, got 2: sphere, cube"],
    );
    assert_one_error(
        r#"{"objects": [{"mesh": {}}]}"#,
        "objects[0].mesh",
        &["expected exactly one of sphere"],
    );
    assert_one_error(
        r#"{"objects": [{"mesh": {"sphre": {}}}]}"#,
        "objects[0].mesh.sphre",
        &["did you mean `sphere`?"],
    );
    assert_one_error(
        r#"{"objects": [{}]}"#,
        "objects[0].mesh",
        &["missing required field `mesh`"],
    );
}

#[test]
fn camera_rules() {
    assert_one_error(
        r#"{"camera": {"fov_y_deg": 180}}"#,
        "camera.fov_y_deg",
        &["strictly between 0 and 180"],
    );
    assert_one_error(
        r#"{"camera": {"near": 5, "far": 1}}"#,
        "camera.far",
        &["expected far > near (5), got 1"],
    );
    assert_one_error(
        r#"{"camera": {"near": 0}}"#,
        "camera.near",
        &["expected a number > 0, got 0"],
    );
    assert_one_error(
        r#"{"camera": {"eye": [1, 2, 3], "target": [1, 2, 3]}}"#,
        "camera.target",
        &["different from the eye"],
    );
    assert_one_error(
        r#"{"camera": {"eye": [0, 5, 0], "target": [0, 0, 0]}}"#,
        "camera.up",
        &["not parallel to the view direction"],
    );
    assert_one_error(
        r#"{"camera": {"up": [0, 0, 0]}}"#,
        "camera.up",
        &["non-zero up"],
    );
}

#[test]
fn torus_tube_must_be_thinner_than_the_ring() {
    assert_one_error(
        r#"{"objects": [{"mesh": {"torus": {"major": 1, "minor": 1}}}]}"#,
        "objects[0].mesh.torus.minor",
        &["expected minor < major (1), got 1"],
    );
}

#[test]
fn triangle_mesh_rules() {
    let tri = |t: Value| json!({"objects": [{"mesh": {"triangles": t}}]}).to_string();
    let at = "objects[0].mesh.triangles";
    assert_one_error(
        &tri(json!({"positions": [[0,0,0],[1,0,0]]})),
        &format!("{at}.positions"),
        &["at least 3 positions"],
    );
    assert_one_error(
        &tri(json!({"positions": [[0,0,0],[1,0,0],[0,1,0],[1,1,1]]})),
        &format!("{at}.positions"),
        &["multiple of 3 positions"],
    );
    assert_one_error(
        &tri(json!({"positions": [[0,0,0],[1,0,0],[0,1,0]], "normals": [[0,0,1]]})),
        &format!("{at}.normals"),
        &["expected 3 normals (one per position), got 1"],
    );
    assert_one_error(
        &tri(json!({"positions": [[0,0,0],[1,0,0],[0,1,0]], "indices": [0, 1, 3]})),
        &format!("{at}.indices[2]"),
        &["expected an integer in 0..=2", "got 3"],
    );
    assert_one_error(
        &tri(json!({"positions": [[0,0,0],[1,0,0],[0,1,0]], "indices": [0, 1]})),
        &format!("{at}.indices"),
        &["multiple of 3 indices"],
    );
    assert_one_error(
        &tri(json!({"positions": [[0,0,0],[1,0,"x"],[0,1,0]]})),
        &format!("{at}.positions[1]"),
        &["expected a position [x, y, z]"],
    );
}

#[test]
fn scene_wide_limits() {
    let objects = vec![json!({"mesh": {"cube": {}}}); 257];
    assert_one_error(
        &json!({"objects": objects}).to_string(),
        "objects",
        &["at most 256 objects, got 257"],
    );
    assert_one_error(
        r#"{"objects": [{"mesh": {"plane": {"subdivisions": 2048}}}]}"#,
        "objects",
        &["8388608 triangles", "at most 4000000"],
    );
    assert_one_error(
        &format!(r#"{{"name": "{}"}}"#, "n".repeat(201)),
        "name",
        &["at most 200 characters, got 201"],
    );
    assert_one_error(
        r#"{"version": 2}"#,
        "version",
        &["expected version 1", "got 2"],
    );
    assert_one_error(
        r#"{"render": {"msaa": 2}}"#,
        "render.msaa",
        &["expected 1 or 4"],
    );
    assert_one_error(
        r#"{"render": {"specular": "blin"}}"#,
        "render.specular",
        &["did you mean `blinn`?"],
    );
    assert_one_error(
        &json!({"shader": {"wgsl": "x".repeat(256 * 1024 + 1)}}).to_string(),
        "shader.wgsl",
        &["at most 262144 bytes"],
    );
    assert_one_error(
        r#"{"environment": {"intensity": 2}}"#,
        "environment.map",
        &["missing required field `map`"],
    );
}

#[test]
fn whole_document_problems_are_at_the_root() {
    assert_one_error("{\"objects\": [", "$", &["malformed JSON"]);
    assert_one_error(
        "[1, 2]",
        "$",
        &["expected a scene (a JSON object), got [1, 2]"],
    );
    assert_one_error(
        r#"{"ambient": [0,0,0], "ambient": [1,1,1]}"#,
        "$",
        &["duplicate key `ambient`"],
    );
    assert_one_error("1e999", "$", &["malformed JSON"]);
}

#[test]
fn five_independent_mistakes_are_all_reported() {
    let errors = errors(
        r#"{
        "image": {"width": 0},
        "camera": {"fov_y_deg": -10},
        "lights": [{"type": "point", "position": [0, 1, 0], "difuse": [1, 1, 1]}],
        "materials": {"shiny": {"kd": [2, 0, 0]}},
        "objects": [{"mesh": {"sphere": {"segments": 1}}, "material": "shiny"}]
    }"#,
    );
    let paths: Vec<&str> = errors.iter().map(|e| e.path.as_str()).collect();
    assert_eq!(
        paths,
        [
            "image.width",
            "camera.fov_y_deg",
            "lights[0].difuse",
            "materials.shiny.kd",
            "objects[0].mesh.sphere.segments"
        ],
        "{errors:#?}"
    );
    let shown = SceneErrors(errors).to_string();
    assert!(
        shown.contains("image.width: expected an integer in 1..=4096"),
        "{shown}"
    );
}

// ---- Canonical JSON and content ids --------------------------------------------------------

fn rich_scene() -> String {
    let glb = format!(
        "data:model/gltf-binary;base64,{}",
        STANDARD.encode(b"glTF\x02\0\0\0\x0c\0\0\0")
    );
    json!({
        "version": 1,
        "name": "rich \"quoted\" ünïcode\n",
        "image": {"width": 320, "height": 240.0, "background": [0.1, 0.2, 0.30000000000000004]},
        "camera": {"eye": [3, 2, 6], "target": [0, 0.5, 0], "up": [0, 1, 0], "fov_y_deg": 50.5, "near": 0.01, "far": 1e6},
        "ambient": [0.05, 0.05, 0.05],
        "lights": [
            {"type": "directional", "direction": [-1, -1, -0.0], "color": [1.5, 1.5, 1.5]},
            {"type": "point", "position": [2, 2, 3], "diffuse": [1, 0.5, 0], "attenuation": {"quadratic": 0.05}},
            {"type": "spot", "position": [0, 4, 0], "direction": [0, -1, 0], "cutoff_deg": 25,
             "exponent": 8, "specular": [0, 0, 0], "attenuation": {"constant": 0.5, "linear": 0.1}}
        ],
        "materials": {
            "bricks": {"diffuse_map": "builtin:bricks", "bump_map": {"src": "builtin:bricks-height", "filter": "nearest"},
                        "bump_scale": -2.5, "ks": [0.1, 0.1, 0.1], "shininess": 8},
            "mirror": {"reflectivity": [0.9, 0.9, 0.9], "kd": [0, 0, 0], "shininess": 0, "double_sided": true},
            "pic": {"diffuse_map": png_data_uri(2, 2), "normal_map": {"src": "asset:abcdEFGH_-12", "mipmaps": false}}
        },
        "objects": [
            {"mesh": {"sphere": {"radius": 0.75, "segments": 48, "rings": 24}}, "material": "mirror"},
            {"mesh": {"plane": {"size": [10, 10], "subdivisions": 4}}, "material": "bricks", "shading": "gouraud"},
            {"mesh": {"cube": {"size": 1.25}}, "material": {"kd": [0.2, 0.4, 0.6]},
             "transform": {"translate": [-2, 0.625, 0], "rotate_deg": [0, 45, 0], "scale": 1.5}},
            {"mesh": {"torus": {"major": 1.5, "minor": 0.3, "segments": 32, "rings": 16}}, "shading": "flat",
             "transform": {"scale": [1, 0.5, 1e-3]}},
            {"mesh": {"gltf": glb}, "material": "pic"},
            {"mesh": {"triangles": {"positions": [[0,0,0],[1,0,0],[0,1,0]], "normals": [[0,0,1],[0,0,1],[0,0,1]],
                                     "uvs": [[0,0],[1,0],[0,1]]}}},
            {"mesh": {"triangles": {"positions": [[0,0,0],[1,0,0],[0,1,0],[1,1,0]], "indices": [0,1,2,2,1,3]}}}
        ],
        "environment": {"map": "builtin:environment-sphere", "projection": "sphere", "intensity": 0.8, "background": true},
        "render": {"shading": "phong", "specular": "blinn", "msaa": 4, "encoding": "linear"},
        "shader": {"wgsl": "@fragment fn fs_main() -> @location(0) vec4<f32> { return vec4(1.0); }"}
    })
    .to_string()
}

#[test]
fn canonical_json_round_trips_and_is_idempotent() {
    let scene = parse(&rich_scene());
    let canonical = scene.canonical_json();
    assert_eq!(parse_scene(&canonical), Ok(scene.clone()), "{canonical}");
    assert_eq!(parse(&canonical).canonical_json(), canonical);
    // Form: no whitespace outside strings, sorted keys, resolved light colour, object textures.
    assert!(
        canonical
            .starts_with(r#"{"ambient":[0.05,0.05,0.05],"camera":{"eye":[3,2,6],"far":1000000,"#),
        "{canonical}"
    );
    assert!(
        !canonical.contains(": ") && !canonical.contains(", "),
        "{canonical}"
    );
    assert!(canonical.contains(r#""diffuse":[1.5,1.5,1.5],"direction":[-1,-1,0],"specular":[1.5,1.5,1.5],"type":"directional""#), "{canonical}");
    assert!(
        canonical
            .contains(r#""diffuse_map":{"filter":"linear","mipmaps":true,"src":"builtin:bricks"}"#),
        "{canonical}"
    );
    assert!(!canonical.contains("color"), "{canonical}");
}

#[test]
fn canonical_json_of_every_default_round_trips() {
    let scene = parse(MINIMAL);
    let canonical = scene.canonical_json();
    assert_eq!(parse_scene(&canonical), Ok(scene));
    assert!(canonical.contains(r#""environment":null"#), "{canonical}");
    assert!(canonical.contains(r#""segments":64"#), "{canonical}");
}

#[test]
fn content_id_is_pinned() {
    // Stored scenes and share links are addressed by this id: changing the canonical form (or
    // a default) changes every id. Update only deliberately, with a migration note.
    let scene = parse(MINIMAL);
    let id = scene.content_id();
    assert_eq!(id.len(), 16);
    assert_eq!(
        id,
        "Ysuyz0sOZ8hLVjB1",
        "canonical text: {}",
        scene.canonical_json()
    );
}

#[test]
fn same_scene_same_id() {
    let base = parse(MINIMAL).content_id();
    let variants = [
        // Keys reordered, whitespace changed.
        "{\n\"objects\" : [ { \"mesh\" : { \"sphere\" : { } } } ] ,\t\"lights\":[{\"position\":[2,2,3],\"type\":\"point\"}]}",
        // 1 vs 1.0, -0 vs 0.
        r#"{"lights": [{"type": "point", "position": [2.0, 2.0, 3.0]}],
            "objects": [{"mesh": {"sphere": {"segments": 64.0}}, "transform": {"translate": [-0.0, 0, -0]}}]}"#,
        // Every default explicit.
        r#"{"version": 1, "name": "", "image": {"width": 512, "height": 512, "background": [0, 0, 0]},
            "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 45, "near": 0.1, "far": 100},
            "ambient": [0.1, 0.1, 0.1],
            "lights": [{"type": "point", "position": [2, 2, 3], "color": [1, 1, 1], "diffuse": [1, 1, 1],
                        "attenuation": {"constant": 1, "linear": 0, "quadratic": 0}}],
            "materials": {},
            "objects": [{"mesh": {"sphere": {"radius": 1, "segments": 64, "rings": 32}},
                         "material": {"ka": [1, 1, 1], "kd": [0.8, 0.8, 0.8], "ks": [0.5, 0.5, 0.5], "shininess": 32,
                                      "reflectivity": [0, 0, 0], "diffuse_map": null, "bump_scale": 1, "double_sided": false},
                         "transform": {"translate": [0, 0, 0], "rotate_deg": [0, 0, 0], "scale": 1}, "shading": null}],
            "environment": null, "render": {"shading": "phong", "specular": "phong", "msaa": 1, "encoding": "srgb"},
            "shader": null}"#,
    ];
    for v in variants {
        assert_eq!(parse(v).content_id(), base, "{v}");
    }
    // A texture's string form and its explicit default object form are the same scene.
    let string_form = parse(&with_material(json!({"diffuse_map": "builtin:checker"})));
    let object_form = parse(&with_material(
        json!({"diffuse_map": {"src": "builtin:checker", "filter": "linear", "mipmaps": true}}),
    ));
    assert_eq!(string_form.content_id(), object_form.content_id());
}

#[test]
fn a_changed_value_changes_the_id() {
    let base = parse(MINIMAL).content_id();
    let changed = [
        r#"{"lights": [{"type": "point", "position": [2, 2, 3.0001]}], "objects": [{"mesh": {"sphere": {}}}]}"#,
        r#"{"lights": [{"type": "point", "position": [2, 2, 3]}], "objects": [{"mesh": {"sphere": {"rings": 33}}}]}"#,
        r#"{"name": "x", "lights": [{"type": "point", "position": [2, 2, 3]}], "objects": [{"mesh": {"sphere": {}}}]}"#,
        r#"{"lights": [{"type": "point", "position": [2, 2, 3]}], "objects": [{"mesh": {"sphere": {}}}], "render": {"msaa": 4}}"#,
    ];
    for v in changed {
        assert_ne!(parse(v).content_id(), base, "{v}");
    }
}

// ---- Warnings ------------------------------------------------------------------------------

#[test]
fn gouraud_with_a_normal_map_warns() {
    let s = parse(
        r#"{"lights": [{"type": "directional", "direction": [0, -1, 0]}],
            "materials": {"bumpy": {"normal_map": "builtin:bricks-normal"}},
            "objects": [{"mesh": {"sphere": {}}, "material": "bumpy"},
                        {"mesh": {"sphere": {}}, "material": "bumpy", "shading": "gouraud"}],
            "render": {"shading": "phong"}}"#,
    );
    let w = warnings(&s);
    assert_eq!(w.len(), 1, "{w:#?}");
    assert_eq!(w[0].path, "objects[1]");
    assert!(
        w[0].message
            .contains("bump/normal map ignored under gouraud shading"),
        "{w:?}"
    );

    let global = parse(
        r#"{"lights": [{"type": "directional", "direction": [0, -1, 0]}],
            "objects": [{"mesh": {"cube": {}}, "material": {"bump_map": "builtin:bricks-height"}}],
            "render": {"shading": "gouraud"}}"#,
    );
    assert_eq!(
        warnings(&global)
            .iter()
            .map(|w| w.path.as_str())
            .collect::<Vec<_>>(),
        ["objects[0]"]
    );
}

#[test]
fn spot_with_zero_cutoff_warns() {
    let s = parse(
        r#"{"lights": [{"type": "spot", "position": [0, 1, 0], "direction": [0, -1, 0], "cutoff_deg": 0}],
            "objects": [{"mesh": {"plane": {}}}]}"#,
    );
    let w = warnings(&s);
    assert_eq!(w.len(), 1, "{w:#?}");
    assert_eq!(w[0].path, "lights[0].cutoff_deg");
    assert!(w[0].message.contains("lights nothing"), "{w:?}");
}

#[test]
fn reflectivity_without_environment_warns() {
    let s = parse(
        r#"{"lights": [{"type": "directional", "direction": [0, -1, 0]}],
            "objects": [{"mesh": {"sphere": {}}, "material": {"reflectivity": [1, 1, 1]}}]}"#,
    );
    let w = warnings(&s);
    assert_eq!(w.len(), 1, "{w:#?}");
    assert!(w[0].message.contains("no environment"), "{w:?}");
}

// ---- Robustness ----------------------------------------------------------------------------

/// Every leaf of `v`, as a list of JSON pointers.
fn leaf_pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => m
            .iter()
            .for_each(|(k, v)| leaf_pointers(v, format!("{at}/{k}"), out)),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, v)| leaf_pointers(v, format!("{at}/{i}"), out)),
        _ => out.push(at),
    }
}

#[test]
fn no_mutation_of_a_rich_scene_panics_and_valid_ones_round_trip() {
    let original: Value = serde_json::from_str(&rich_scene()).expect("the rich scene is JSON");
    let mut pointers = Vec::new();
    leaf_pointers(&original, String::new(), &mut pointers);
    let replacements = [
        json!(null),
        json!(-1),
        json!(0),
        json!(1e308),
        json!(-0.0),
        json!(0.5),
        json!("builtin:checker"),
        json!("../x"),
        json!([]),
        json!([1, 2, 3]),
        json!({}),
        json!(true),
    ];
    let (mut valid, mut invalid) = (0, 0);
    for pointer in &pointers {
        for replacement in &replacements {
            let mut v = original.clone();
            if let Some(slot) = v.pointer_mut(pointer) {
                *slot = replacement.clone();
            }
            match parse_value(&v) {
                Ok(scene) => {
                    valid += 1;
                    assert_eq!(
                        parse_scene(&scene.canonical_json()).as_ref(),
                        Ok(&scene),
                        "{pointer} = {replacement}"
                    );
                    let _ = warnings(&scene);
                }
                Err(SceneErrors(errors)) => {
                    invalid += 1;
                    assert!(!errors.is_empty());
                    for e in &errors {
                        assert!(
                            !e.path.is_empty() && !e.message.is_empty(),
                            "{pointer} = {replacement}: {e:?}"
                        );
                    }
                }
            }
        }
    }
    // The mutations must exercise both outcomes, or this test proves nothing.
    assert!(
        valid > 50 && invalid > 50,
        "valid {valid}, invalid {invalid}"
    );
}

#[test]
fn error_count_is_capped_for_huge_broken_meshes() {
    let positions = vec![json!("x"); 10_000];
    let errors = errors(
        &json!({"objects": [{"mesh": {"triangles": {"positions": positions}}}]}).to_string(),
    );
    assert_eq!(errors.len(), 101);
    assert_eq!(errors[100].path, "$");
    assert!(
        errors[100].message.contains("more errors not shown"),
        "{:?}",
        errors[100]
    );
}

// ---- The reference's examples --------------------------------------------------------------

/// Every ```json block in docs/scene-format.md is a valid scene (fragments use ```jsonc), and a
/// block that is already canonical is exactly the canonical text of the block before it.
#[test]
fn every_example_in_the_docs_is_a_valid_scene() {
    let doc = include_str!("../../docs/scene-format.md");
    let mut blocks = Vec::new();
    let mut lines = doc.lines();
    while let Some(line) = lines.next() {
        if line.trim() == "```json" {
            let body: Vec<&str> = lines.by_ref().take_while(|l| l.trim() != "```").collect();
            blocks.push(body.join("\n"));
        }
    }
    assert!(
        blocks.len() >= 4,
        "expected the docs' example scenes, found {}",
        blocks.len()
    );
    let mut previous: Option<Scene> = None;
    for block in &blocks {
        let scene = parse(block);
        assert!(
            warnings(&scene).is_empty(),
            "example warns: {:?}\n{block}",
            warnings(&scene)
        );
        if block.starts_with(r#"{"ambient""#) {
            let before = previous
                .as_ref()
                .expect("a canonical example follows its source");
            assert_eq!(
                block,
                &before.canonical_json(),
                "the documented canonical form is stale"
            );
            assert_eq!(before.content_id(), "Ysuyz0sOZ8hLVjB1");
            assert!(
                doc.contains("`Ysuyz0sOZ8hLVjB1`"),
                "the documented id is stale"
            );
        }
        previous = Some(scene);
    }
}

/// The contract's finite-number rule: every number must stay finite where the GPU computes it
/// (f32). A number beyond f32, a light or ambient brighter than the lighting sum can hold, a
/// coordinate whose square overflows, a placed mesh that reaches that far, and a direction too
/// short to normalise are refused with their path; the values just inside each bound parse.
#[test]
fn numbers_that_overflow_f32_or_directions_too_short_are_refused() {
    let light = |extra: Value| {
        let mut l = json!({"type": "point", "position": [0, 2, 2]});
        l.as_object_mut()
            .unwrap()
            .extend(extra.as_object().unwrap().clone());
        json!({"lights": [l]}).to_string()
    };
    assert_one_error(
        &light(json!({"color": [1e39, 1, 1]})),
        "lights[0].color",
        &["overflows f32", "3.4028235e38"],
    );
    assert_one_error(
        &light(json!({"diffuse": [1e31, 0, 0]})),
        "lights[0].diffuse",
        &["0..=1e30", "overflows f32"],
    );
    parse(&light(json!({"diffuse": [1e30, 0, 0]})));
    assert_one_error(
        &json!({"lights": [{"type": "directional", "direction": [-1e-13, 0, 0]}]}).to_string(),
        "lights[0].direction",
        &["at least 1e-12 long", "too short to normalise"],
    );
    parse(&json!({"lights": [{"type": "directional", "direction": [-1e-12, 0, 0]}]}).to_string());
    assert_one_error(
        &json!({"lights": [{"type": "spot", "position": [0, 1, 0], "direction": [0, -1, 0],
            "exponent": 1e39}]})
        .to_string(),
        "lights[0].exponent",
        &["overflows f32"],
    );
    assert_one_error(
        &json!({"ambient": [2e30, 0, 0]}).to_string(),
        "ambient",
        &["0..=1e30"],
    );
    assert_one_error(
        &light(json!({"position": [0, 1e19, 0]})),
        "lights[0].position",
        &["within ±1e18"],
    );
    assert_one_error(
        &json!({"camera": {"eye": [0, 0, 2e18]}}).to_string(),
        "camera.eye",
        &["within ±1e18"],
    );
    // Each number in range, their product not: a radius of 1e10 scaled by 1e10.
    assert_one_error(
        &json!({"objects": [{"mesh": {"sphere": {"radius": 1e10}},
            "transform": {"scale": 1e10}}]})
        .to_string(),
        "objects[0].transform",
        &["reaches 1e20", "overflows f32"],
    );
    parse(
        &json!({"objects": [{"mesh": {"sphere": {"radius": 1e8}},
            "transform": {"scale": 1e9}}]})
        .to_string(),
    );
    assert_one_error(
        &json!({"objects": [{"mesh": {"triangles": {"positions": [[0, 0, 0], [1e19, 0, 0], [0, 1, 0]]}}}]})
            .to_string(),
        "objects[0].mesh.triangles.positions[1]",
        &["within ±1e18"],
    );
    assert_one_error(
        &json!({"environment": {"map": "builtin:environment", "intensity": 1e31}}).to_string(),
        "environment.intensity",
        &["0..=1e30"],
    );
}
