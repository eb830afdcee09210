//! `"auto"`: the format (`render.error_budget`, `"auto"` where a method goes), the choice on
//! real scenes, and — on the held-out scenes the model was never fitted on — the FLIP the
//! software adapter achieves against the f64 ground truth, within each scene's budget. Then
//! the places a user meets it: `shadelab render`'s stderr and the API's `x-auto` header.

use crate::server_support;

use serde_json::Value;
use shadelab::auto::{self, AutoModel};
use shadelab::lab::auto_fit;
use shadelab::scene::{parse_scene, Mesh, Scene, Shading, ShadingChoice};
use std::path::{Path, PathBuf};

fn lab_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("lab")
}

fn heldout() -> Vec<(String, Scene)> {
    let dir = lab_dir().join("heldout");
    let mut scenes: Vec<(String, Scene)> = std::fs::read_dir(&dir)
        .expect("lab/heldout")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("a held-out scene");
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            let scene = parse_scene(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
            (name, scene)
        })
        .collect();
    scenes.sort_by(|a, b| a.0.cmp(&b.0));
    scenes
}

fn paths_of(json: &str) -> Vec<String> {
    match parse_scene(json) {
        Ok(_) => Vec::new(),
        Err(e) => e.0.into_iter().map(|e| e.path).collect(),
    }
}

#[test]
fn auto_and_the_error_budget_parse_and_bad_values_name_their_path() {
    let s = parse_scene(
        r#"{"render": {"shading": "auto", "error_budget": 0.01},
            "objects": [{"mesh": {"sphere": {}}}, {"mesh": {"cube": {}}, "shading": "flat"},
                        {"mesh": {"torus": {}}, "shading": "auto"}]}"#,
    )
    .unwrap();
    assert_eq!(s.render.shading, ShadingChoice::Auto);
    assert_eq!(s.render.error_budget, 0.01);
    assert_eq!(
        s.objects[1].shading,
        Some(ShadingChoice::Method(Shading::Flat))
    );
    assert_eq!(s.objects[2].shading, Some(ShadingChoice::Auto));
    assert_eq!(
        parse_scene("{}").unwrap().render.error_budget,
        0.005,
        "the default"
    );

    for bad in ["0", "-0.1", "1.5", "\"small\"", "null", "[0.1]"] {
        let json = format!(r#"{{"render": {{"error_budget": {bad}}}}}"#);
        assert_eq!(paths_of(&json), ["render.error_budget"], "{json}");
    }
    assert!(
        paths_of(r#"{"render": {"error_budget": 1}}"#).is_empty(),
        "1 is allowed"
    );
    assert_eq!(
        paths_of(r#"{"render": {"shading": "automatic"}}"#),
        ["render.shading"]
    );
    assert_eq!(
        paths_of(r#"{"objects": [{"mesh": {"cube": {}}, "shading": "Auto"}]}"#),
        ["objects[0].shading"]
    );
    let err = parse_scene(r#"{"render": {"error_budget": 2}}"#).unwrap_err();
    assert!(err.0[0].message.contains("<= 1"), "{}", err.0[0].message);
}

#[test]
fn canonical_json_round_trips_auto_and_keeps_old_ids() {
    // A scene without the new fields keeps its canonical text: no `error_budget` in it.
    let plain = parse_scene(r#"{"objects": [{"mesh": {"sphere": {}}}]}"#).unwrap();
    let text = plain.canonical_json();
    assert!(!text.contains("error_budget"), "{text}");
    assert!(text.contains(r#""segments":64"#), "{text}");
    let explicit_default = parse_scene(
        r#"{"render": {"error_budget": 0.005}, "objects": [{"mesh": {"sphere": {}}}]}"#,
    )
    .unwrap();
    assert_eq!(explicit_default.content_id(), plain.content_id());

    let auto = parse_scene(
        r#"{"render": {"shading": "auto", "error_budget": 0.002},
            "objects": [{"mesh": {"sphere": {}}}, {"mesh": {"torus": {"segments": 20}}},
                        {"mesh": {"sphere": {"rings": 9}}, "shading": "gouraud"}]}"#,
    )
    .unwrap();
    let text = auto.canonical_json();
    assert!(text.contains(r#""error_budget":0.002"#), "{text}");
    assert!(text.contains(r#""shading":"auto""#), "{text}");
    let again = parse_scene(&text).unwrap();
    assert_eq!(again, auto);
    assert_eq!(again.canonical_json(), text);
    // The auto sphere that gave nothing writes no tessellation; the one that did keeps it.
    let v: Value = serde_json::from_str(&text).unwrap();
    assert!(
        v["objects"][0]["mesh"]["sphere"].get("segments").is_none(),
        "{text}"
    );
    assert_eq!(v["objects"][1]["mesh"]["torus"]["segments"], 20);
    assert_eq!(
        v["objects"][2]["mesh"]["sphere"]["rings"], 9,
        "not under auto"
    );
    assert_ne!(auto.content_id(), plain.content_id());
}

fn sphere_scene(scale: f64, budget: f64, shininess: f64) -> Scene {
    parse_scene(&format!(
        r#"{{"image": {{"width": 256, "height": 256}},
            "render": {{"shading": "auto", "error_budget": {budget}}},
            "lights": [{{"type": "point", "position": [2, 2, 3]}}],
            "objects": [{{"mesh": {{"sphere": {{}}}}, "transform": {{"scale": {scale}}},
                         "material": {{"shininess": {shininess}}}}}]}}"#
    ))
    .unwrap()
}

fn triangles(scene: &Scene) -> u64 {
    scene.objects.iter().map(|o| o.mesh.triangle_count()).sum()
}

#[test]
fn resolve_spends_less_on_smaller_objects_and_larger_budgets_and_stays_within_budget() {
    let model = AutoModel::builtin();
    assert!(!model.error.is_empty(), "lab/auto-model.json is fitted");
    let cost = |s: &Scene| {
        let (resolved, choices) = auto::resolve(s, model);
        assert!(!resolved.uses_auto(), "nothing unresolved is left");
        assert_eq!(choices.len(), 1);
        let predicted: f64 = choices.iter().map(|c| c.predicted_flip).sum();
        assert!(predicted <= s.render.error_budget, "{choices:?}");
        (triangles(&resolved), choices[0].clone())
    };
    let big = cost(&sphere_scene(1.0, 0.002, 64.0));
    let small = cost(&sphere_scene(0.3, 0.002, 64.0));
    let loose = cost(&sphere_scene(1.0, 0.02, 64.0));
    assert!(small.0 <= big.0, "smaller object: {small:?} vs {big:?}");
    assert!(loose.0 <= big.0, "larger budget: {loose:?} vs {big:?}");
    assert!(
        small.0 < big.0 || loose.0 < big.0 || big.1.method != small.1.method,
        "the choice responds at all: {big:?} {small:?} {loose:?}"
    );
    // A scene without auto comes back unchanged, with no choices.
    let mut fixed = sphere_scene(1.0, 0.002, 64.0);
    fixed.render.shading = Shading::Gouraud.into();
    let (same, none) = auto::resolve(&fixed, model);
    assert_eq!(same, fixed);
    assert!(none.is_empty());
}

#[test]
fn only_tessellated_primitives_get_a_tessellation_and_explicit_methods_stay() {
    let scene = parse_scene(
        r#"{"render": {"shading": "auto"}, "lights": [{"type": "point", "position": [2, 2, 3]}],
            "objects": [{"mesh": {"cube": {}}, "transform": {"translate": [-2, 0, 0]}},
                        {"mesh": {"gltf": "builtin:uv-sphere"}},
                        {"mesh": {"sphere": {"segments": 10, "rings": 5}}, "shading": "flat"},
                        {"mesh": {"torus": {"segments": 10, "rings": 5}},
                         "material": {"bump_map": "builtin:bricks-height"},
                         "transform": {"translate": [2, 0, 0]}}]}"#,
    )
    .unwrap();
    let (resolved, choices) = auto::resolve(&scene, AutoModel::builtin());
    let objects: Vec<&str> = choices.iter().map(|c| c.object.as_str()).collect();
    assert_eq!(objects, ["objects[0]", "objects[1]", "objects[3]"]);
    assert_eq!(resolved.objects[0].mesh, scene.objects[0].mesh, "cube kept");
    assert_eq!(resolved.objects[1].mesh, scene.objects[1].mesh, "glTF kept");
    assert_eq!((choices[0].segments, choices[1].segments), (None, None));
    assert_eq!(resolved.objects[2], scene.objects[2], "not under auto");
    assert_ne!(
        choices[2].method,
        Shading::Gouraud,
        "gouraud ignores bump maps"
    );
    let Mesh::Torus {
        segments, rings, ..
    } = resolved.objects[3].mesh
    else {
        panic!("a torus")
    };
    assert_eq!(
        (Some(segments), Some(rings)),
        (choices[2].segments, choices[2].rings)
    );
    assert!(auto::LADDER.contains(&segments) && rings == segments / 2);
    assert!(choices[2].to_string().starts_with("auto: objects[3]: "));
}

/// The held-out scenes are different scenes from the ones fitted on: no name is shared, and
/// the model says which it was fitted on.
#[test]
fn the_heldout_scenes_were_not_fitted_on() {
    let scenes = heldout();
    assert!(scenes.len() >= 5, "{}", scenes.len());
    let model = AutoModel::builtin();
    assert!(!model.fitted_on.is_empty());
    for (name, scene) in &scenes {
        assert!(scene.uses_auto(), "{name}");
        assert!(
            !model
                .fitted_on
                .iter()
                .any(|f| f == name || f.ends_with(&format!("/{name}"))),
            "{name} is among {:?}",
            model.fitted_on
        );
    }
    let fit_dir = lab_dir().join("fit");
    let fitted: Vec<String> = std::fs::read_dir(fit_dir)
        .unwrap()
        .map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap())
        .collect();
    for (name, scene) in &scenes {
        let canonical = scene.canonical_json();
        for text in &fitted {
            let f = parse_scene(text).unwrap();
            assert_ne!(f.canonical_json(), canonical, "{name} is a fit scene");
        }
    }
}

fn flip_against_reference(
    gpu: &mut shadelab::gpu::native::NativeRenderer,
    scene: &Scene,
    truth: &image::RgbaImage,
) -> f64 {
    let image = gpu.render(scene).expect("render");
    shadelab::metrics::compare(truth, &image).unwrap().flip_mean
}

/// Every held-out scene, drawn under auto on the software adapter, is within its budget
/// against the f64 ground truth. Negative control: the same scene with every object flat at
/// 8×4 is over it (so the comparison can fail).
#[test]
fn auto_is_within_budget_on_every_heldout_scene() {
    let mut gpu = shadelab::gpu::native::NativeRenderer::new(None).expect("an adapter");
    let mut report = Vec::new();
    for (name, scene) in heldout() {
        let truth = shadelab::reference::render(&scene).expect("reference");
        let budget = scene.render.error_budget;
        let (resolved, choices) = auto::resolve(&scene, AutoModel::builtin());
        let achieved = flip_against_reference(&mut gpu, &resolved, &truth);
        // Drawing the unresolved scene resolves the same way.
        let direct = flip_against_reference(&mut gpu, &scene, &truth);
        assert_eq!(
            direct, achieved,
            "{name}: the renderer resolves as resolve() does"
        );

        let mut coarse = scene.clone();
        coarse.render.shading = Shading::Flat.into();
        for o in &mut coarse.objects {
            o.shading = Some(Shading::Flat.into());
            if let Mesh::Sphere {
                segments, rings, ..
            }
            | Mesh::Torus {
                segments, rings, ..
            } = &mut o.mesh
            {
                (*segments, *rings) = (8, 4);
            }
        }
        coarse.tessellation_given.clear();
        let control = flip_against_reference(&mut gpu, &coarse, &truth);
        report.push(format!(
            "{name}: budget {budget}, auto {achieved:.5}, flat 8x4 {control:.5}, {}",
            choices
                .iter()
                .map(|c| c.to_string())
                .collect::<Vec<_>>()
                .join("; ")
        ));
        // Measured (lavapipe, the model in lab/auto-model.json), auto | flat 8×4, budget:
        //   far-sphere-blinn    0.00094 | 0.01620   0.003  (phong 48x24)
        //   gltf-uv-sphere      0.00000 | 0.00726   0.005  (phong, its own 64×32 geometry)
        //   spot-cone-on-plane  0.00023 | 0.02095   0.005  (plane phong, ball phong 96x48)
        //   tight-highlight     0.00048 | 0.08470   0.005  (phong 192x96)
        //   torus-bricks        0.00307 | 0.11398   0.005  (flat 512x256, the worst: 61 %)
        //   two-spheres         0.00080 | 0.04758   0.005  (phong 128x64 and 64x32)
        assert!(
            control > budget,
            "{name}: the control is within budget ({control}), so the check could not fail"
        );
        assert!(
            achieved <= budget,
            "{name}: auto's FLIP {achieved} over budget {budget}\n{}",
            report.join("\n")
        );
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn the_exhaustive_search_judges_auto_and_catches_a_model_that_overspends() {
    use shadelab::lab::regret;
    use std::sync::atomic::AtomicBool;
    let mut gpu = shadelab::gpu::native::NativeRenderer::new(None).expect("an adapter");
    let (name, scene) = heldout()
        .into_iter()
        .find(|(n, _)| n == "far-sphere-blinn")
        .expect("the held-out far sphere");
    let stop = AtomicBool::new(false);
    let plan = shadelab::timing::Plan::LAB;
    let judge = |gpu: &mut _, model: &AutoModel| {
        regret::evaluate(gpu, &name, &scene, model, plan, &stop, |_| {})
            .expect("evaluate")
            .0
    };
    let e = judge(&mut gpu, AutoModel::builtin());
    assert_eq!(e.scene, name);
    assert_eq!(e.budget, scene.render.error_budget);
    assert_eq!(
        e.choices.len(),
        auto::resolve(&scene, AutoModel::builtin()).1.len()
    );
    assert!(e.flip_mean <= e.budget, "{e:?}");
    let cheapest = e
        .cheapest
        .as_ref()
        .expect("a configuration meets the budget");
    assert!(cheapest.flip_mean <= e.budget, "{e:?}");
    // The search walks each method's ladder from the coarsest up and stops at the first that
    // meets the budget: at most one contender a method, and something was searched.
    assert!(e.searched >= 3, "{e:?}");
    assert!(e.timing.lo <= e.frame_ms && e.frame_ms <= e.timing.hi);
    // The search's winner, drawn again, meets the budget as it said.
    let segments: u32 = cheapest
        .configuration
        .split(' ')
        .nth(1)
        .unwrap()
        .split('x')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let method = match cheapest.configuration.split(' ').next().unwrap() {
        "flat" => Shading::Flat,
        "gouraud" => Shading::Gouraud,
        _ => Shading::Phong,
    };
    let winner = regret::uniform(&scene, method, segments).unwrap();
    let truth = shadelab::reference::render(&scene).unwrap();
    let flip = flip_against_reference(&mut gpu, &winner, &truth);
    assert!(
        (flip - cheapest.flip_mean).abs() < 1e-9,
        "{flip} vs {cheapest:?}"
    );
    // Negative control: a model that predicts nothing draws the finest Phong (512 × 256), far
    // dearer than the cheapest; the regret bound catches it.
    let over = judge(&mut gpu, &AutoModel::unfitted());
    assert!(over.over_regret_bound, "{over:?}");
    assert!(
        over.auto_over_cheapest.unwrap() > regret::REGRET_BOUND,
        "{over:?}"
    );
}

#[test]
fn the_cli_prints_one_auto_line_per_auto_object() {
    let dir = server_support::temp_dir("auto-cli");
    let scene_path = lab_dir().join("heldout").join("two-spheres.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .arg("render")
        .arg(&scene_path)
        .arg("-o")
        .arg(dir.join("two.png"))
        .output()
        .expect("run shadelab");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("auto: ")).collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    let pattern = regex::Regex::new(
        r"^auto: objects\[(\d)\]: (flat|gouraud|phong) (\d+)x(\d+), predicted FLIP [0-9.]+$",
    )
    .unwrap();
    for (i, line) in lines.iter().enumerate() {
        let c = pattern.captures(line).unwrap_or_else(|| panic!("{line}"));
        assert_eq!(c[1].parse::<usize>().unwrap(), i, "{line}");
    }
    // The CLI draws the model's proposal checked against the f64 ground truth: the lines are
    // the check's choices (the same adapter measures the same), and the measured frame is
    // within the budget.
    let scene = parse_scene(&std::fs::read_to_string(&scene_path).unwrap()).unwrap();
    let mut gpu = shadelab::gpu::native::NativeRenderer::new(None).expect("an adapter");
    let checked = auto_fit::checked_on(
        &mut gpu,
        &scene,
        AutoModel::builtin(),
        &shadelab::texture::NoAssets,
        None,
    )
    .expect("check");
    let expected: Vec<String> = checked.choices.iter().map(ToString::to_string).collect();
    assert_eq!(lines, expected, "{stderr}");
    let measured: f64 = stderr
        .lines()
        .find_map(|l| l.strip_prefix("auto check: frame FLIP "))
        .and_then(|rest| rest.split(' ').next())
        .unwrap_or_else(|| panic!("no auto check line: {stderr}"))
        .parse()
        .unwrap();
    assert!(measured <= scene.render.error_budget, "{stderr}");
    assert!((measured - checked.flip_mean).abs() < 1e-4, "{stderr}");
    // No auto, no lines.
    let plain = dir.join("plain.json");
    std::fs::write(
        &plain,
        r#"{"image": {"width": 64, "height": 64}, "objects": [{"mesh": {"sphere": {}}}]}"#,
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .args(["render", plain.to_str().unwrap(), "-o"])
        .arg(dir.join("plain.png"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("auto: "), "{stderr}");
}

#[test]
fn the_api_says_what_auto_chose_in_x_auto() {
    // A check that always has time to finish, however loaded the machine (the default 4 s ran
    // out under the whole suite's load once, and the model's choice was drawn).
    let server = server_support::Server::start(
        "auto-api",
        &[
            "--workers",
            "1",
            "--auto-check",
            "60s",
            "--render-timeout",
            "90s",
        ],
    );
    let http = server_support::client();
    let text = std::fs::read_to_string(lab_dir().join("heldout").join("two-spheres.json")).unwrap();
    let scene = parse_scene(&text).unwrap();
    // The server draws what `shadelab render` draws: the model's proposal checked against the
    // ground truth (on the same adapter, the same measurements). The control: here the check
    // changes the model's choice, so a server drawing the model's would be caught.
    let mut gpu = shadelab::gpu::native::NativeRenderer::new(None).expect("an adapter");
    let checked = auto_fit::checked_on(
        &mut gpu,
        &scene,
        AutoModel::builtin(),
        &shadelab::texture::NoAssets,
        None,
    )
    .expect("check");
    let expected = serde_json::to_value(&checked.choices).unwrap();
    let (model_scene, model_choices) = auto::resolve(&scene, AutoModel::builtin());
    assert_ne!(
        serde_json::to_value(&model_choices).unwrap(),
        expected,
        "the check chose what the model did: the test cannot tell them apart"
    );

    let r = http
        .post(server.url("/api/render"))
        .header("content-type", "application/json")
        .body(text.clone())
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    let header: Value =
        serde_json::from_str(r.headers()["x-auto"].to_str().unwrap()).expect("x-auto is JSON");
    assert_eq!(header, expected);
    let png = image::load_from_memory(&r.bytes().unwrap())
        .unwrap()
        .to_rgba8();
    assert!(
        png == gpu.render(&checked.scene).unwrap(),
        "the server's PNG is not the checked resolution"
    );
    assert!(png != gpu.render(&model_scene).unwrap());
    assert_eq!(header[0]["object"], "objects[0]");
    assert!(header[0]["predicted_flip"].as_f64().is_some());
    assert!(header[1]["segments"].as_u64().is_some());

    // The stored scene's render says the same.
    let stored: Value = http
        .post(server.url("/api/scenes"))
        .header("content-type", "application/json")
        .body(text)
        .send()
        .unwrap()
        .json()
        .unwrap();
    let id = stored["id"].as_str().unwrap();
    let r = http
        .get(server.url(&format!("/api/scenes/{id}/render.png")))
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    let header: Value = serde_json::from_str(r.headers()["x-auto"].to_str().unwrap()).unwrap();
    assert_eq!(header, expected);
    // A checked render is cached (the control of the next test's uncached unchecked one).
    assert_eq!(r.headers()["x-cache"], "hit");

    // Without auto there is no header.
    let r = http
        .post(server.url("/api/render"))
        .header("content-type", "application/json")
        .body(r#"{"image": {"width": 32, "height": 32}, "objects": [{"mesh": {"cube": {}}}]}"#)
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    assert!(r.headers().get("x-auto").is_none());
}

/// A check that runs out of time draws the model's choice and says so in `x-auto`, and that
/// render is not cached: the next request checks again rather than serving it for good.
#[test]
fn an_unchecked_auto_render_is_not_cached() {
    let server =
        server_support::Server::start("auto-unchecked", &["--workers", "1", "--auto-check", "1ms"]);
    let text = std::fs::read_to_string(lab_dir().join("heldout").join("two-spheres.json")).unwrap();
    let scene = parse_scene(&text).unwrap();
    let (model_scene, model_choices) = auto::resolve(&scene, AutoModel::builtin());
    let mut gpu = shadelab::gpu::native::NativeRenderer::new(None).expect("an adapter");
    let model_png = gpu.render(&model_scene).unwrap();
    for attempt in 0..2 {
        let r = server_support::post_json(&server, "/api/render", &text);
        assert_eq!(r.status(), 200);
        assert_eq!(r.headers()["x-cache"], "miss", "request {attempt}: cached");
        let header: Value = serde_json::from_str(r.headers()["x-auto"].to_str().unwrap()).unwrap();
        assert_eq!(header, serde_json::to_value(&model_choices).unwrap());
        let png = server_support::decode_png(&r.bytes().unwrap());
        assert!(
            png == model_png,
            "request {attempt}: not the model's choice drawn"
        );
    }
}
