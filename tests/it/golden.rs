//! Every scene in `tests/scenes/` (found on disk, not listed) rendered on the software adapter
//! and compared with its golden image (`tests/golden/NAME.png`, written only by an explicit
//! `SHADELAB_UPDATE_GOLDEN=1` run; a missing golden fails), with the f64 ground truth, with the
//! reference drawing flat and Gouraud as they are drawn, and with the general shader; bounds and
//! their reasons in `tests/accuracy.json` (`shadelab accuracy` reports the same numbers). On
//! failure the actual image and a diff heatmap go to `tests/output/` (git-ignored).

use shadelab::accuracy;
use shadelab::gpu::native::NativeRenderer;
use shadelab::metrics::{self, Tolerance};
use shadelab::scene::{self, Scene, Shading};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

fn root() -> PathBuf {
    accuracy::tests_dir(std::path::Path::new(env!("CARGO_MANIFEST_DIR")))
}

/// One device for the whole test binary, as the server keeps one: this also tests reuse.
fn gpu() -> std::sync::MutexGuard<'static, NativeRenderer> {
    static GPU: OnceLock<Mutex<NativeRenderer>> = OnceLock::new();
    GPU.get_or_init(|| Mutex::new(NativeRenderer::new(None).expect("software adapter")))
        .lock()
        .unwrap_or_else(|e| e.into_inner())
}

pub fn load(name: &str) -> Scene {
    accuracy::load_scene(&root(), name).unwrap_or_else(|e| panic!("{e}"))
}

fn output_dir() -> PathBuf {
    let dir = root().join("output");
    std::fs::create_dir_all(&dir).expect("tests/output");
    dir
}

fn save_failure(
    name: &str,
    what: &str,
    expected: &image::RgbaImage,
    actual: &image::RgbaImage,
) -> String {
    let dir = output_dir();
    let safe = name.replace('/', "-");
    let actual_path = dir.join(format!("{safe}-{what}-actual.png"));
    let _ = actual.save(&actual_path);
    if let Ok(diff) = metrics::diff_heatmap(expected, actual) {
        let _ = diff.save(dir.join(format!("{safe}-{what}-diff.png")));
    }
    format!("actual and diff written to {}", dir.display())
}

/// The bounds file every comparison here reads (`tests/accuracy.json`; `shadelab accuracy`
/// reports the same measurements and regenerates the README's table from them).
fn bounds() -> &'static accuracy::BoundsFile {
    static FILE: OnceLock<accuracy::BoundsFile> = OnceLock::new();
    FILE.get_or_init(|| accuracy::read_bounds(&accuracy::bounds_path(&root())).unwrap())
}

fn golden_image(name: &str) -> Option<image::RgbaImage> {
    let path = root().join("golden").join(format!("{name}.png"));
    image::open(&path).ok().map(|g| g.to_rgba8())
}

fn update_golden(name: &str, actual: &image::RgbaImage) -> bool {
    if std::env::var("SHADELAB_UPDATE_GOLDEN").as_deref() != Ok("1") {
        return false;
    }
    let path = root().join("golden").join(format!("{name}.png"));
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    actual.save(&path).unwrap();
    eprintln!("updated golden {}", path.display());
    true
}

/// GPU vs golden for a frame drawn outside the suite (with the suite's golden bound).
fn check_golden(name: &str, actual: &image::RgbaImage) {
    if update_golden(name, actual) {
        return;
    }
    let golden = golden_image(name).unwrap_or_else(|| {
        panic!(
            "{name}: no golden; render it with SHADELAB_UPDATE_GOLDEN=1 cargo test --test it golden::"
        )
    });
    let m = metrics::compare(&golden, actual).unwrap_or_else(|e| panic!("{name}: {e}"));
    if let Err(why) = metrics::within(&m, &bounds().golden.bound) {
        let saved = save_failure(name, "golden", &golden, actual);
        panic!("{name}: GPU vs golden: {why}\n{m}\n{saved}");
    }
}

/// The scene files, the goldens and the bounds match one to one: a scene without a golden or
/// without bounds, a golden without a scene, bounds without a scene each fail (the pairing's
/// own negative controls are unit tests of `accuracy::pairing_errors`).
#[test]
fn every_scene_has_its_golden_and_its_bounds() {
    let scenes = accuracy::names(&root().join("scenes"), "json");
    let goldens = accuracy::names(&root().join("golden"), "png");
    assert!(scenes.len() >= 20, "the scenes were not found: {scenes:?}");
    let errors = accuracy::pairing_errors(&scenes, &goldens, bounds());
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}

/// Every discovered scene: GPU vs golden (whole frame), vs the exact f64 reference and (flat
/// and Gouraud) vs the reference drawing the same method over the same mesh, each over the
/// interior with its worst pixel bounded; the general shader vs the specialised one; and no
/// NaN or Inf in the unclamped float result. Bounds and reasons: `tests/accuracy.json`.
#[test]
fn every_scene_meets_its_bounds() {
    let file = bounds();
    let mut failures = Vec::new();
    let mut report = Vec::new();
    for name in accuracy::names(&root().join("scenes"), "json") {
        let Some(b) = file.scenes.get(&name) else {
            continue; // every_scene_has_its_golden_and_its_bounds names it
        };
        let scene = load(&name);
        let first = gpu().render(&scene).unwrap();
        let golden = if update_golden(&name, &first) {
            Some(first)
        } else {
            golden_image(&name)
        };
        let m = accuracy::measure(&mut gpu(), &scene, b, golden.as_ref())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            m.exact.is_some() || m.as_drawn.is_some(),
            "{name}: no comparison with the reference"
        );
        report.push(format!("{name}: {:?}", accuracy::summaries(&m)));
        let failed = accuracy::check(file, b, &m);
        if !failed.is_empty() {
            for (what, c) in [("exact", &m.exact), ("as-drawn", &m.as_drawn)] {
                if let Some(c) = c {
                    save_failure(&name, what, &c.expected, &m.image);
                }
            }
            failures.push(format!("{name}: {}", failed.join("; ")));
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(
        failures.is_empty(),
        "{}\n(actual frames and diffs in {})",
        failures.join("\n"),
        output_dir().display()
    );
}

fn tol(pct_over_1: f64, pct_over_2: f64, flip_mean: f64, mean_abs: f64) -> Tolerance {
    Tolerance {
        max_abs: None,
        pct_over_1: Some(pct_over_1),
        pct_over_2: Some(pct_over_2),
        flip_mean: Some(flip_mean),
        psnr_db_min: None,
        mean_abs: Some(mean_abs),
    }
}

fn exact_bound(name: &str) -> &'static Tolerance {
    &bounds().scenes[name].exact.as_ref().unwrap().bound
}

/// Negative control for the reference comparison: a light 3 % brighter is a real error that
/// the point-phong bound must catch (and so must the golden bound).
#[test]
fn a_subtly_wrong_frame_fails_the_reference_and_golden_bounds() {
    let scene = load("point-phong-sphere");
    let mut wrong = scene.clone();
    for l in &mut wrong.lights {
        l.diffuse = l.diffuse.map(|c| c * 1.03);
        l.specular = l.specular.map(|c| c * 1.03);
    }
    let actual = gpu().render(&wrong).unwrap();
    let linear = shadelab::reference::render_linear(&scene).unwrap();
    let (w, h) = (scene.image.width, scene.image.height);
    let mask = shadelab::reference::silhouette_mask(&linear.ids, w, h, 2);
    let expected = shadelab::reference::render(&scene).unwrap();
    let m = metrics::compare_masked(&expected, &actual, &mask).unwrap();
    assert!(
        metrics::within(&m, exact_bound("point-phong-sphere")).is_err(),
        "a 3 % brighter light passed the reference bound: {m:?}"
    );
    let g = metrics::compare(&golden_image("point-phong-sphere").unwrap(), &actual).unwrap();
    assert!(
        metrics::within(&g, &bounds().golden.bound).is_err(),
        "a 3 % brighter light passed the golden bound: {g:?}"
    );
}

/// Negative control for the as-drawn oracle: GPU Gouraud against the f64 drawing of the same
/// mesh *flat* must fail the as-drawn bound (were the oracle the GPU's own output, or blind to
/// the method, it would pass), and so must per-fragment Phong.
#[test]
fn the_as_drawn_oracle_tells_the_methods_apart() {
    let name = "directional-gouraud";
    let scene = load(name);
    let b = &bounds().scenes[name];
    let bound = &b.as_drawn.as_ref().unwrap().bound;
    let actual = gpu().render(&scene).unwrap();
    let mut flat = scene.clone();
    flat.render.shading = Shading::Flat.into();
    for o in &mut flat.objects {
        o.shading = None;
    }
    let linear = shadelab::reference::render_linear(&scene).unwrap();
    let (w, h) = (scene.image.width, scene.image.height);
    let mask = shadelab::reference::silhouette_mask(&linear.ids, w, h, b.mask_radius);
    let as_flat = shadelab::reference::render_as_drawn(&flat).unwrap();
    let m = metrics::compare_masked(&as_flat, &actual, &mask).unwrap();
    assert!(
        metrics::within(&m, bound).is_err(),
        "Gouraud passed as flat: {m:?}"
    );
    let exact = shadelab::reference::render(&scene).unwrap();
    let m = metrics::compare_masked(&exact, &actual, &mask).unwrap();
    assert!(
        metrics::within(&m, bound).is_err(),
        "Gouraud passed the as-drawn bound against per-fragment Phong: {m:?}"
    );
}

/// Negative control for the general-shader comparison: the general shader drawing a scene
/// with one light 3 % brighter must fail the bound that the real general shader meets.
#[test]
fn a_general_shader_that_drew_differently_would_fail() {
    let scene = load("sixteen-lights");
    let specialised = gpu().render(&scene).unwrap();
    let mut brighter = scene.clone();
    brighter.lights[0].diffuse = brighter.lights[0].diffuse.map(|c| c * 1.03);
    let options = shadelab::gpu::RenderOptions {
        general_shader: true,
        ..Default::default()
    };
    let (general, _) = gpu().render_with(&brighter, options).unwrap();
    let m = metrics::compare(&specialised, &general).unwrap();
    assert!(
        metrics::within(&m, &bounds().general.bound).is_err(),
        "a 3 % brighter light passed the general-shader bound: {m:?}"
    );
}

/// The float check reads the value before the clamp: a scene brighter than 1 shows values
/// above 1 (the old check read after the clamp, where a NaN could not be seen either), and a
/// shader that computes a NaN is caught.
#[test]
fn the_float_check_sees_unclamped_values_and_catches_a_nan() {
    let mut bright = load("point-phong-sphere");
    for l in &mut bright.lights {
        l.diffuse = [4.0; 3];
    }
    let float = gpu().render_float(&bright).unwrap();
    let max = float
        .iter()
        .flat_map(|p| &p[..3])
        .fold(0f32, |m, &c| m.max(c));
    assert!(max > 1.5, "the float result is clamped: max {max}");
    // Negative control: the built-in shader with a NaN added to its result.
    let mut nan = load("point-phong-sphere");
    let wgsl = shadelab::gpu::shader::PHONG_WGSL.replacen(
        "    return encode(color);",
        "    let zero = color.x * 0.0;\n    return encode(color + vec3<f32>(zero / zero));",
        1,
    );
    assert_ne!(
        wgsl,
        shadelab::gpu::shader::PHONG_WGSL,
        "the NaN was not spliced in"
    );
    nan.shader = Some(shadelab::scene::CustomShader { wgsl });
    let float = gpu().render_float(&nan).unwrap();
    let bad = float
        .iter()
        .filter(|p| p[..3].iter().any(|c| !c.is_finite()))
        .count();
    assert!(bad > 1000, "a NaN shader left only {bad} non-finite pixels");
}

/// The contract's MSAA rule: samples averaged in linear light, only the average encoded. A
/// white sphere (ambient only) over black: an edge pixel a quarter, half, three quarters
/// covered is sRGB(0.25) = 137, sRGB(0.5) = 188, sRGB(0.75) = 225; averaging the encoded
/// values would give 64, 128, 191. With linear output the levels are 64, 128, 191.
#[test]
fn msaa_resolves_in_linear_light_on_the_gpu_and_in_the_reference() {
    let scene = |encoding: &str| {
        scene::parse_scene(&format!(
            r#"{{"image": {{"width": 96, "height": 96, "background": [0, 0, 0]}},
                "camera": {{"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40}},
                "ambient": [1, 1, 1], "lights": [],
                "objects": [{{"mesh": {{"sphere": {{"segments": 256, "rings": 128}}}},
                  "material": {{"ka": [1, 1, 1], "kd": [0, 0, 0], "ks": [0, 0, 0]}}}}],
                "render": {{"msaa": 4, "encoding": "{encoding}"}}}}"#
        ))
        .unwrap()
    };
    let srgb = [137u8, 188, 225];
    let encoded_average = [64u8, 128, 191];
    for (encoding, levels) in [("srgb", srgb), ("linear", encoded_average)] {
        let s = scene(encoding);
        let gpu_image = gpu().render(&s).unwrap();
        let ref_image = shadelab::reference::render(&s).unwrap();
        for (who, img) in [("GPU", &gpu_image), ("reference", &ref_image)] {
            edge_levels(img, levels, 1).unwrap_or_else(|e| panic!("{who}, {encoding}: {e}"));
        }
        if encoding == "srgb" {
            // Negative control: the same frame with its levels mapped to the encoded
            // average (what the old resolve drew) fails the check.
            let mut old = gpu_image.clone();
            for p in old.pixels_mut() {
                for c in &mut p.0[..3] {
                    if let Some(i) = srgb.iter().position(|&l| c.abs_diff(l) <= 1) {
                        *c = encoded_average[i];
                    }
                }
            }
            assert!(
                edge_levels(&old, srgb, 1).is_err(),
                "the old resolve passed"
            );
        }
    }
}

/// `Ok` when every pixel that is neither black nor white is within `slack` of one of the
/// three partial-coverage `levels`, and each level occurs.
fn edge_levels(img: &image::RgbaImage, levels: [u8; 3], slack: u8) -> Result<(), String> {
    let mut seen = [0usize; 3];
    let mut strays = Vec::new();
    for p in img.pixels() {
        let c = p.0[0];
        if c == 0 || c == 255 {
            continue;
        }
        match levels.iter().position(|&l| c.abs_diff(l) <= slack) {
            Some(i) => seen[i] += 1,
            None => strays.push(c),
        }
    }
    if !strays.is_empty() {
        strays.sort();
        strays.dedup();
        return Err(format!("edge values outside {levels:?}: {strays:?}"));
    }
    if seen.contains(&0) {
        return Err(format!("not every level occurs: {levels:?} seen {seen:?}"));
    }
    Ok(())
}

/// A bump map and the normal map derived from the same height field light the same, on the
/// GPU and in the reference (the spec's promise). Tolerance: the normal map holds 8-bit
/// normals, the bump map exact height differences.
#[test]
fn bump_map_and_derived_normal_map_agree() {
    let bump = load("maps/bump-bricks-plane");
    let normal = load("maps/normal-bricks-plane");
    let gpu_bump = gpu().render(&bump).unwrap();
    let gpu_normal = gpu().render(&normal).unwrap();
    // Measured: GPU max 2, mean 0.19, 0.07 % over 1, none over 2, FLIP 0.0099; reference
    // max 1, mean 0.13, none over 1, FLIP 0.0081.
    let agree = Tolerance {
        max_abs: Some(3),
        ..tol(0.15, 0.01, 0.012, 0.25)
    };
    let m = metrics::compare(&gpu_bump, &gpu_normal).unwrap();
    eprintln!("GPU bump vs normal: {m:?}");
    metrics::within(&m, &agree).unwrap_or_else(|e| panic!("GPU bump vs normal: {e}\n{m}"));
    let ref_bump = shadelab::reference::render(&bump).unwrap();
    let ref_normal = shadelab::reference::render(&normal).unwrap();
    let m = metrics::compare(&ref_bump, &ref_normal).unwrap();
    eprintln!("reference bump vs normal: {m:?}");
    metrics::within(&m, &agree).unwrap_or_else(|e| panic!("reference bump vs normal: {e}\n{m}"));
    // Negative control: the same plane with no map at all must not pass as equal.
    let mut flat = bump.clone();
    if let shadelab::scene::MaterialRef::Inline(mat) = &mut flat.objects[0].material {
        mat.bump_map = None;
    }
    let m = metrics::compare(&gpu_bump, &gpu().render(&flat).unwrap()).unwrap();
    assert!(
        metrics::within(&m, &agree).is_err(),
        "an unmapped plane passed as the bump map: {m:?}"
    );
}

/// Gouraud cannot use a normal map: the frame equals the same scene without the map, and the
/// scene's warnings say so.
#[test]
fn gouraud_ignores_normal_maps_and_says_so() {
    let scene = load("maps/gouraud-normal-map");
    let warnings = scene::warnings(&scene);
    assert!(
        warnings
            .iter()
            .any(|w| w.path == "objects[0]" && w.message.contains("ignored under gouraud")),
        "{warnings:?}"
    );
    let mut without = scene.clone();
    if let shadelab::scene::MaterialRef::Inline(mat) = &mut without.objects[0].material {
        mat.normal_map = None;
    }
    let a = gpu().render(&scene).unwrap();
    let b = gpu().render(&without).unwrap();
    assert_eq!(
        metrics::compare(&a, &b).unwrap().max_abs,
        0,
        "the map changed a gouraud frame"
    );
    check_golden("maps/gouraud-normal-map", &a);
}

/// Singular scenes (their float results are checked for NaN and Inf with every scene above):
/// the 8-bit image must also look like what the scene says (checked per scene below).
fn singular(name: &str) -> (Scene, Vec<[f32; 4]>, image::RgbaImage) {
    let scene = load(&format!("singular/{name}"));
    let float = gpu()
        .render_float(&scene)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let image = gpu().render(&scene).unwrap();
    check_golden(&format!("singular/{name}"), &image);
    let linear =
        shadelab::reference::render_linear(&scene).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(
        linear.rgb.iter().all(|p| p.iter().all(|c| c.is_finite())),
        "{name}: NaN/Inf in the reference"
    );
    (scene, float, image)
}

fn pixel(img: &image::RgbaImage, x: u32, y: u32) -> [u8; 3] {
    let p = img.get_pixel(x, y).0;
    [p[0], p[1], p[2]]
}

#[test]
fn singular_light_on_surface() {
    // The light touches the sphere at the image centre: f_att → 1/(1e-6 guard), saturated.
    let (_, _, img) = singular("light-on-surface");
    assert_eq!(
        pixel(&img, 64, 64),
        [255, 255, 255],
        "the touching point saturates"
    );
    assert!(
        pixel(&img, 64, 20).iter().all(|&c| c < 255),
        "far from the light it is not white"
    );
}

#[test]
fn singular_zero_scale() {
    // A flattened sphere is a disc seen edge-on and a zero cube is nothing: the background.
    let (_, float, _) = singular("zero-scale");
    let lit = float
        .iter()
        .filter(|p| p[0] > 0.0 || p[1] > 0.0 || p[2] > 0.0)
        .count();
    assert!(
        lit < float.len() / 50,
        "{lit} pixels drawn from a zero-volume scene"
    );
}

#[test]
fn singular_degenerate_triangles() {
    let (_, _, img) = singular("degenerate-triangles");
    // The good triangle is lit; the zero-normal triangles fall back to the face normal
    // (phong) or the view vector (gouraud), so they are lit too, not black.
    for (x, y, what) in [
        (85, 90, "the good triangle"),
        (40, 88, "zero normals, phong"),
        (79, 49, "zero normals, gouraud"),
    ] {
        let p = pixel(&img, x, y);
        assert!(p.iter().any(|&c| c > 40), "{what} at ({x},{y}) is {p:?}");
    }
}

#[test]
fn singular_shininess_10000_grazing() {
    let (_, _, img) = singular("shininess-10000-grazing");
    assert!(
        pixel(&img, 64, 64).iter().all(|&c| c > 200),
        "the highlight at the centre"
    );
}
