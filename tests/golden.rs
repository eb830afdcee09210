//! Every scene in `tests/scenes/` rendered on the software adapter and compared twice:
//! with its golden image (`tests/golden/NAME.png`, written only by an explicit
//! `SHADELAB_UPDATE_GOLDEN=1` run; a missing golden fails), and with the f64 ground truth.
//! Each comparison's tolerance stands beside it with the reason. On failure the actual image
//! and a diff heatmap go to `tests/output/` (git-ignored).

use shadelab::gpu::native::NativeRenderer;
use shadelab::metrics::{self, Metrics, Tolerance};
use shadelab::scene::{self, Scene};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests")
}

/// One device for the whole test binary, as the server keeps one: this also tests reuse.
fn gpu() -> std::sync::MutexGuard<'static, NativeRenderer> {
    static GPU: OnceLock<Mutex<NativeRenderer>> = OnceLock::new();
    GPU.get_or_init(|| Mutex::new(NativeRenderer::new(None).expect("software adapter")))
        .lock()
        .unwrap_or_else(|e| e.into_inner())
}

pub fn load(name: &str) -> Scene {
    let path = root().join("scenes").join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    scene::parse_scene(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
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

/// GPU vs golden: the same WGSL on the same software adapter. A different llvmpipe build
/// (LLVM version, CPU features deciding FMA contraction) may round a few values the other
/// way, and flip the odd pixel on an edge; anything more is a real change.
const GOLDEN: Tolerance = Tolerance {
    max_abs: None,
    pct_over_1: Some(1.0),
    pct_over_2: Some(0.2),
    flip_mean: Some(0.005),
    psnr_db_min: None,
    mean_abs: Some(0.1),
};

fn check_golden(name: &str, actual: &image::RgbaImage) {
    let path = root().join("golden").join(format!("{name}.png"));
    if std::env::var("SHADELAB_UPDATE_GOLDEN").as_deref() == Ok("1") {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        actual.save(&path).unwrap();
        eprintln!("updated golden {}", path.display());
        return;
    }
    let golden = match image::open(&path) {
        Ok(g) => g.to_rgba8(),
        Err(e) => panic!(
            "{name}: no golden at {} ({e}); render it with SHADELAB_UPDATE_GOLDEN=1 cargo test --test golden",
            path.display()
        ),
    };
    let m = metrics::compare(&golden, actual).unwrap_or_else(|e| panic!("{name}: {e}"));
    if let Err(why) = metrics::within(&m, &GOLDEN) {
        let saved = save_failure(name, "golden", &golden, actual);
        panic!("{name}: GPU vs golden: {why}\n{m}\n{saved}");
    }
}

/// GPU vs the f64 ground truth, over the pixels at least `mask_radius` away from any
/// silhouette (the GPU draws tessellated meshes; the reference exact surfaces).
fn check_reference(
    name: &str,
    scene: &Scene,
    actual: &image::RgbaImage,
    tol: &Tolerance,
    mask_radius: u32,
) -> Metrics {
    let reference =
        shadelab::reference::render_linear(scene).unwrap_or_else(|e| panic!("{name}: {e}"));
    let expected = shadelab::reference::render(scene).unwrap_or_else(|e| panic!("{name}: {e}"));
    let (w, h) = (scene.image.width, scene.image.height);
    let mask = shadelab::reference::silhouette_mask(&reference.ids, w, h, mask_radius);
    let kept = mask.iter().filter(|&&m| m).count();
    assert!(
        kept * 2 > mask.len(),
        "{name}: the mask keeps only {kept} of {} pixels",
        mask.len()
    );
    let m =
        metrics::compare_masked(&expected, actual, &mask).unwrap_or_else(|e| panic!("{name}: {e}"));
    if let Err(why) = metrics::within(&m, tol) {
        let saved = save_failure(name, "reference", &expected, actual);
        panic!("{name}: GPU vs f64 reference: {why}\n{m}\n{saved}");
    }
    eprintln!("{name}: GPU vs reference: {m:?}");
    m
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

fn run(name: &str, vs_reference: Tolerance, mask_radius: u32) -> Metrics {
    let scene = load(name);
    let actual = gpu()
        .render(&scene)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    check_golden(name, &actual);
    check_reference(name, &scene, &actual, &vs_reference, mask_radius)
}

// Per-fragment Phong: the GPU evaluates the same equation in f32 at each pixel centre on a
// 512×256 sphere whose facets are far below a pixel; only f32 rounding and the tessellation's
// sub-pixel normal error remain. The target: within 1/255 on ≥ 99.9 % of the pixels
// away from silhouettes.
#[test]
fn point_phong_sphere() {
    let m = run("point-phong-sphere", tol(0.1, 0.0, 0.002, 0.2), 2);
    assert!(m.pct_over_1 <= 0.1, "the 1/255 target on 99.9 %: {m:?}");
}

// Gouraud interpolates vertex colours over the default 64×32 sphere: the highlight is
// smeared across facets, so the error against the exact answer is real (measured: 1.4 % of
// pixels over 1 unit, 0.9 % over 2, max 11, FLIP 0.0034); bounded at about twice that.
#[test]
fn directional_gouraud() {
    run("directional-gouraud", tol(3.0, 2.0, 0.008, 0.15), 2);
}

// The plane is exact geometry on both sides; the cone's hard edge is a discontinuity where
// f32 and f64 may decide a pixel differently: a one-pixel line of the edge.
#[test]
fn spot_cone_edge() {
    run("spot-cone-edge", tol(0.5, 0.5, 0.005, 0.1), 1);
}

// cos^20 falloff and quadratic attenuation over a plane and a fine sphere: smooth, so
// rounding only.
#[test]
fn spot_exponent_attenuation() {
    run("spot-exponent-attenuation", tol(0.5, 0.2, 0.005, 0.2), 2);
}

// Flat shading against exact normals: the cube is exact (its faces are flat), the 24×12
// torus is visibly faceted: a large, stated error (measured: 5.9 % of pixels over 1 unit,
// 5.4 % over 2, FLIP 0.015, all on the torus); bounded at under twice that.
#[test]
fn flat_cube_torus() {
    run("flat-cube-torus", tol(10.0, 9.0, 0.03, 1.0), 2);
}

// Smooth shading on a fine sphere: rounding only.
#[test]
fn blinn_attenuation() {
    run("blinn-attenuation", tol(0.1, 0.05, 0.002, 0.2), 2);
}

// Ambient only: a constant colour per object, so only the torus's silhouette differs, and
// FLIP's spatial filter carries that difference a few pixels into the kept area
// (measured 0.0016).
#[test]
fn ambient_only() {
    run("ambient-only", tol(0.0, 0.0, 0.004, 0.01), 2);
}

// α = 0: the specular is a step at n·l = 0 (full where lit, none past the terminator),
// so a pixel on the terminator may land on either side in f32.
#[test]
fn shininess_0() {
    run("shininess-0", tol(0.1, 0.05, 0.002, 0.2), 2);
}

// α = 10000: pow amplifies the f32 error of r·v near 1 by 10⁴, so the pinpoint highlight's
// few pixels may differ by several units.
#[test]
fn shininess_10000() {
    run("shininess-10000", tol(0.5, 0.3, 0.005, 0.2), 2);
}

// Rounding only; linear output quantises more coarsely in the darks than sRGB does.
#[test]
fn linear_encoding() {
    run("linear-encoding", tol(0.1, 0.05, 0.002, 0.2), 2);
}

// Sixteen lights with hard spot edges: rounding, and a spot edge pixel may flip
// (measured 0.02 % over 1 unit, none over 2).
#[test]
fn sixteen_lights() {
    run("sixteen-lights", tol(0.2, 0.1, 0.002, 0.05), 2);
}

// Planes are exact geometry: the culled one must be absent in both, the flipped one equal.
#[test]
fn double_sided_plane() {
    run("double-sided-plane", tol(0.1, 0.05, 0.002, 0.2), 2);
}

// 4× MSAA: the reference averages the same four sample positions, so even the cube's
// anti-aliased edges agree up to rounding (measured: one pixel of 24900 over 2 units).
#[test]
fn msaa4_cube() {
    run("msaa4-cube", tol(0.2, 0.2, 0.002, 0.05), 1);
}

// Negative scales: the winding seen on screen reverses, so the pipeline's front face must
// too; smooth shading on fine meshes, so rounding only where it is right.
#[test]
fn mirrored_transform() {
    run("mirrored-transform", tol(0.1, 0.05, 0.002, 0.2), 2);
}

// ---- Maps (issue 3): the GPU's hardware filtering against the f64 statement of the same
// rules (src/texture/). lavapipe filters 8-bit texels with fixed-point weights and computes
// derivatives per 2×2 quad; the reference filters in f64 with exact ray differentials.

// A slanted checker: mip selection and trilinear filtering; the black/white edges turn the
// filters' small weight differences into a few units (measured 0.9 % over 1, 0.5 % over 2).
#[test]
fn map_diffuse_checker_plane() {
    run("maps/diffuse-checker-plane", tol(2.0, 1.0, 0.006, 0.1), 1);
}

// Gouraud with a diffuse map: the light is interpolated (an approximation, as in
// directional-gouraud) but the bricks are applied per fragment; were the texture per vertex,
// the mortar lines would vanish and the error would be tens of percent (measured 3.8 % over
// 1 unit, 2.2 % over 2, before masking).
#[test]
fn map_diffuse_bricks_gouraud() {
    run("maps/diffuse-bricks-gouraud", tol(6.0, 4.0, 0.01, 0.3), 2);
}

// Bump mapping: four bilinear height samples a texel apart, in f32 vs f64.
#[test]
fn map_bump_bricks_plane() {
    run("maps/bump-bricks-plane", tol(0.5, 0.2, 0.008, 0.1), 1);
}

// The derived normal map, quantised to 8 bits per channel, through the tangent frame.
#[test]
fn map_normal_bricks_plane() {
    run("maps/normal-bricks-plane", tol(0.5, 0.2, 0.015, 0.25), 1);
}

// The tangent frame follows u around a sphere (T = ∂P/∂φ, B toward image up).
#[test]
fn map_normal_map_sphere() {
    run("maps/normal-map-sphere", tol(0.5, 0.1, 0.003, 0.1), 2);
}

// A mirror sphere and the equirect background: bilinear environment lookups at level 0; the
// sun's bright disc and the horizon line are where single units differ.
#[test]
fn map_reflection_equirect() {
    run("maps/reflection-equirect", tol(0.2, 0.1, 0.02, 0.3), 2);
}

// A sphere map in view space reflected by a torus.
#[test]
fn map_reflection_sphere_map() {
    run("maps/reflection-sphere-map", tol(0.3, 0.15, 0.004, 0.05), 2);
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
    let agree = tol(1.0, 0.3, 0.02, 0.3);
    let m = metrics::compare(&gpu_bump, &gpu_normal).unwrap();
    metrics::within(&m, &agree).unwrap_or_else(|e| panic!("GPU bump vs normal: {e}\n{m}"));
    let ref_bump = shadelab::reference::render(&bump).unwrap();
    let ref_normal = shadelab::reference::render(&normal).unwrap();
    let m = metrics::compare(&ref_bump, &ref_normal).unwrap();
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

/// Singular scenes: the float target must hold no NaN or Inf, and the 8-bit image must look
/// like what the scene says (checked per scene below).
fn singular(name: &str) -> (Scene, Vec<[f32; 4]>, image::RgbaImage) {
    let scene = load(&format!("singular/{name}"));
    let float = gpu()
        .render_float(&scene)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let bad = float
        .iter()
        .filter(|p| p.iter().any(|c| !c.is_finite()))
        .count();
    assert_eq!(bad, 0, "{name}: {bad} NaN/Inf pixels on the GPU");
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

/// Negative control for the whole harness: a render of a *different* scene must fail the
/// reference comparison at the tightest tolerance used above.
#[test]
fn negative_control_wrong_image_fails() {
    let scene = load("point-phong-sphere");
    let mut wrong = scene.clone();
    if let Some(l) = wrong.lights.first_mut() {
        l.diffuse = [0.9, 0.9, 0.9];
    }
    let actual = gpu().render(&wrong).unwrap();
    let expected = shadelab::reference::render(&scene).unwrap();
    let m = metrics::compare(&expected, &actual).unwrap();
    assert!(
        metrics::within(&m, &tol(0.1, 0.0, 0.002, 0.2)).is_err(),
        "a 10 % dimmer light passed: {m:?}"
    );
    assert!(
        metrics::within(&m, &GOLDEN).is_err(),
        "a 10 % dimmer light passed the golden bound: {m:?}"
    );
}
