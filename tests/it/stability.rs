//! Where methods fail (`docs/stability.md`): what the test suite holds for each stability case
//! of `lab/stability/`, on the real software adapter against the real f64 reference. Each bound
//! sits just above (or below) what was measured, with the measurement beside it; the document
//! quotes these constants. Every comparator has a negative control.

use shadelab::gpu::native::NativeRenderer;
use shadelab::metrics::{self, Metrics};
use shadelab::scene::{self, Mesh, Scene, Shading};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

// Case 1: a highlight inside a coarse triangle.
/// Gouraud's brightest pixel at 8×4, as a share of the ground truth's.
const GOURAUD_PEAK_SHARE_MAX: f64 = 0.65; // measured 0.586 (149 of 255)
/// Phong's brightest pixel at 8×4, as a share of the ground truth's.
const PHONG_PEAK_SHARE_MIN: f64 = 0.99; // measured 1.000
/// Phong at 64×32 inside the silhouettes, mean FLIP.
const PHONG_HIGHLIGHT_FLIP_MAX: f64 = 0.004; // measured 0.0035
                                             // Case 2: Mach bands.
/// Flat at 16×8 inside the silhouettes, mean FLIP (a floor: the failure is real).
const FLAT_MACH_FLIP_MIN: f64 = 0.07; // measured 0.079
/// Phong at 16×8 inside the silhouettes, mean FLIP.
const PHONG_MACH_FLIP_MAX: f64 = 0.025; // measured 0.022
                                        // Case 3: a spot cone on a coarse plane.
/// Phong and flat on the single-quad floor, whole frame, mean FLIP.
const PHONG_SPOT_FLIP_MAX: f64 = 0.0005; // measured 0 for both: bit-identical
/// Gouraud on the single-quad floor, whole frame, mean FLIP (a floor).
const GOURAUD_SPOT_FLIP_MIN: f64 = 0.1; // measured 0.107
                                        // Case 4: grazing maps.
/// FLIP of no-mipmap GPU frame against the mipmapped ground truth over the mipmapped GPU frame's.
const NOMIP_OVER_MIP_FLIP_RATIO_MIN: f64 = 10.0; // measured 10.95
/// The mipmapped GPU frame against its ground truth, mean FLIP.
const MIP_GRAZING_FLIP_MAX: f64 = 0.0095; // measured 0.0085
/// The bump-mapped floor at a grazing view against its ground truth, mean FLIP.
const BUMP_GRAZING_FLIP_MAX: f64 = 0.0058; // measured 0.0052
                                           // Case 5: shininess.
/// Phong at 64×32 against the ground truth inside the silhouettes, for α = 0, 1, 10⁴.
const PHONG_SHININESS_FLIP_MAX: f64 = 0.006; // measured 0.0032, 0.0054, 0.0033 for α = 0, 1, 10⁴
                                             // Case 6: lights on and in surfaces.
/// Phong with the light inside the sphere, inside the silhouettes, mean FLIP.
const PHONG_INSIDE_FLIP_MAX: f64 = 0.002; // measured 0.0018
/// Saturated pixels under Phong at 16×8 with the light on the sphere (the truth has none).
const PHONG_FACET_WHITE_MIN: usize = 250; // measured 304 (64×32: 30; flat 16×8: 402)
                                          // Case 7: scale and depth.
/// Phong at 10⁻³ and 10³ scale against the unit-scale GPU frame, mean FLIP.
const SCALE_FLIP_MAX: f64 = 0.0005; // measured 0 for both: bit-identical
/// Near/far 0.5/20 against the ground truth, whole frame, mean FLIP.
const SANE_DEPTH_FLIP_MAX: f64 = 0.0005; // measured 0: bit-identical
/// Share (%) of floor pixels where the lower (red) floor shows through, near/far 10⁻³/10⁴.
const EXTREME_LOWER_SHARE_MIN: f64 = 50.0; // measured 56.5
                                           // Case 8: degenerate UVs.
/// Phong against the ground truth, whole frame, mean FLIP.
const DEGENERATE_UV_FLIP_MAX: f64 = 0.008; // measured 0.0075
                                           // Case 9: mirrored UVs.
/// Phong against the ground truth, both scenes, inside the silhouettes, mean FLIP.
const MIRRORED_FLIP_MAX: f64 = 0.0045; // measured 0.0021 quad, 0.0040 spheres
                                       // Case 10: double-sided back faces.
/// Phong against the ground truth, whole frame, mean FLIP.
const DOUBLE_SIDED_FLIP_MAX: f64 = 0.0005; // measured 0: bit-identical

fn lab() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("lab/stability")
}

/// One device for the whole binary.
fn gpu() -> std::sync::MutexGuard<'static, NativeRenderer> {
    static GPU: OnceLock<Mutex<NativeRenderer>> = OnceLock::new();
    GPU.get_or_init(|| Mutex::new(NativeRenderer::new(None).expect("software adapter")))
        .lock()
        .unwrap_or_else(|e| e.into_inner())
}

fn load(name: &str) -> Scene {
    let path = lab().join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    scene::parse_scene(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The scene drawn with `method` everywhere and object 0 tessellated `tess` (a plane's
/// subdivisions in `tess.0`), as the lab's axes do.
fn configured(scene: &Scene, method: Shading, tess: Option<(u32, u32)>) -> Scene {
    let mut s = scene.clone();
    s.render.shading = method.into();
    for o in &mut s.objects {
        o.shading = None;
    }
    if let Some((seg, rings)) = tess {
        match &mut s.objects[0].mesh {
            Mesh::Sphere {
                segments, rings: r, ..
            }
            | Mesh::Torus {
                segments, rings: r, ..
            } => {
                *segments = seg;
                *r = rings;
            }
            Mesh::Plane { subdivisions, .. } => *subdivisions = seg,
            other => panic!("no tessellation for {other:?}"),
        }
    }
    s
}

fn render(scene: &Scene) -> image::RgbaImage {
    gpu().render(scene).expect("GPU render")
}

fn reference(scene: &Scene) -> image::RgbaImage {
    shadelab::reference::render(scene).expect("reference render")
}

/// Every value of the GPU's float target is finite.
fn assert_finite(name: &str, scene: &Scene) {
    let float = gpu().render_float(scene).expect("GPU float render");
    let bad = float
        .iter()
        .filter(|p| p.iter().any(|c| !c.is_finite()))
        .count();
    assert_eq!(bad, 0, "{name}: {bad} NaN/Inf pixels on the GPU");
}

/// GPU frame against the ground truth over the pixels at least 2 pixels from a silhouette.
fn interior(scene: &Scene, actual: &image::RgbaImage) -> Metrics {
    let linear = shadelab::reference::render_linear(scene).expect("reference");
    let mask =
        shadelab::reference::silhouette_mask(&linear.ids, scene.image.width, scene.image.height, 2);
    metrics::compare_masked(&reference(scene), actual, &mask).expect("compare")
}

fn whole(expected: &image::RgbaImage, actual: &image::RgbaImage) -> Metrics {
    metrics::compare(expected, actual).expect("compare")
}

/// The brightest pixel's mean of R, G and B.
fn peak(img: &image::RgbaImage) -> f64 {
    img.pixels()
        .map(|p| (p.0[0] as f64 + p.0[1] as f64 + p.0[2] as f64) / 3.0)
        .fold(0.0, f64::max)
}

#[test]
fn highlight_gouraud_misses_the_peak() {
    let base = load("highlight-in-triangle");
    let truth = reference(&configured(&base, Shading::Phong, Some((8, 4))));
    let gouraud = render(&configured(&base, Shading::Gouraud, Some((8, 4))));
    let phong = render(&configured(&base, Shading::Phong, Some((8, 4))));
    let (pt, pg, pp) = (peak(&truth), peak(&gouraud), peak(&phong));
    eprintln!(
        "highlight peaks: truth {pt:.1}, gouraud {pg:.1} ({:.3}), phong {pp:.1} ({:.3})",
        pg / pt,
        pp / pt
    );
    assert!(pg / pt <= GOURAUD_PEAK_SHARE_MAX, "gouraud found the peak");
    assert!(pp / pt >= PHONG_PEAK_SHARE_MIN, "phong missed the peak");
    // Negative control: the ground truth itself reaches its own peak and fails the bound.
    assert!(peak(&truth) / pt > GOURAUD_PEAK_SHARE_MAX);
}

#[test]
fn highlight_phong_interior_matches_reference() {
    let base = load("highlight-in-triangle");
    let fine = configured(&base, Shading::Phong, Some((64, 32)));
    let m = interior(&fine, &render(&fine));
    eprintln!("highlight phong 64x32 interior: {m:?}");
    assert!(m.flip_mean <= PHONG_HIGHLIGHT_FLIP_MAX, "{m:?}");
    // Negative control: Gouraud at 8×4 is drawn against the same 64×32 ground truth.
    let coarse = render(&configured(&base, Shading::Gouraud, Some((8, 4))));
    let bad = interior(&fine, &coarse);
    eprintln!("highlight gouraud 8x4 interior: {bad:?}");
    assert!(bad.flip_mean > PHONG_HIGHLIGHT_FLIP_MAX, "{bad:?}");
}

#[test]
fn mach_bands_flat_worst_gouraud_between_phong_best() {
    let base = load("mach-bands");
    let err = |method, tess| {
        let s = configured(&base, method, Some(tess));
        interior(&s, &render(&s)).flip_mean
    };
    let (flat, gouraud, phong) = (
        err(Shading::Flat, (16, 8)),
        err(Shading::Gouraud, (16, 8)),
        err(Shading::Phong, (16, 8)),
    );
    let (flat_fine, gouraud_fine) = (
        err(Shading::Flat, (64, 32)),
        err(Shading::Gouraud, (64, 32)),
    );
    eprintln!(
        "mach bands 16x8: flat {flat:.5} gouraud {gouraud:.5} phong {phong:.5}; 64x32: flat {flat_fine:.5} gouraud {gouraud_fine:.5}"
    );
    assert!(flat >= FLAT_MACH_FLIP_MIN, "flat's facets vanished: {flat}");
    assert!(
        gouraud < flat && phong < gouraud,
        "{flat} {gouraud} {phong}"
    );
    assert!(phong <= PHONG_MACH_FLIP_MAX, "{phong}");
    assert!(flat_fine < flat && gouraud_fine < gouraud);
    // Negative control: Phong is not over the flat floor.
    assert!(phong < FLAT_MACH_FLIP_MIN);
}

#[test]
fn spot_cone_gouraud_loses_the_cone_phong_keeps_it() {
    let base = load("spot-cone-coarse");
    let quad = |m| configured(&base, m, Some((1, 1)));
    let truth = reference(&quad(Shading::Phong));
    let phong = whole(&truth, &render(&quad(Shading::Phong)));
    let flat = whole(&truth, &render(&quad(Shading::Flat)));
    let gouraud_img = render(&quad(Shading::Gouraud));
    let gouraud = whole(&truth, &gouraud_img);
    eprintln!(
        "spot cone 1 quad: phong {:.5} flat {:.5} gouraud {:.5}",
        phong.flip_mean, flat.flip_mean, gouraud.flip_mean
    );
    assert!(phong.flip_mean <= PHONG_SPOT_FLIP_MAX, "{phong:?}");
    assert!(flat.flip_mean <= PHONG_SPOT_FLIP_MAX, "{flat:?}");
    assert!(gouraud.flip_mean >= GOURAUD_SPOT_FLIP_MIN, "{gouraud:?}");
    // Gouraud's floor is the floor without the spot light at all.
    let mut dark = quad(Shading::Gouraud);
    dark.lights.clear();
    let unlit = render(&dark);
    let same = whole(&unlit, &gouraud_img);
    assert!(same.max_abs <= 1, "gouraud drew some of the cone: {same:?}");
    // Negative control: Phong's frame is far from the unlit floor.
    let phong_vs_unlit = whole(&unlit, &render(&quad(Shading::Phong)));
    assert!(phong_vs_unlit.max_abs > 100, "{phong_vs_unlit:?}");
}

#[test]
fn grazing_checker_without_mipmaps_aliases() {
    let mip = configured(&load("grazing-checker-mipmaps"), Shading::Phong, None);
    let nomip = configured(&load("grazing-checker-nomips"), Shading::Phong, None);
    let truth = reference(&mip);
    let with = whole(&truth, &render(&mip));
    let without = whole(&truth, &render(&nomip));
    let ratio = without.flip_mean / with.flip_mean;
    eprintln!(
        "grazing checker vs mipmapped truth: mipmaps {:.5}, none {:.5}, ratio {ratio:.2}",
        with.flip_mean, without.flip_mean
    );
    assert!(with.flip_mean <= MIP_GRAZING_FLIP_MAX, "{with:?}");
    assert!(ratio >= NOMIP_OVER_MIP_FLIP_RATIO_MIN, "{ratio}");
    // Negative control: without mipmaps against its own (unfiltered) ground truth it agrees,
    // so the ratio measures aliasing, not a broken sampler.
    let own = whole(&reference(&nomip), &render(&nomip));
    eprintln!("no mipmaps vs its own truth: {:.5}", own.flip_mean);
    assert!(own.flip_mean <= MIP_GRAZING_FLIP_MAX, "{own:?}");
}

#[test]
fn grazing_bump_matches_reference() {
    let base = configured(&load("grazing-bump"), Shading::Phong, None);
    let m = whole(&reference(&base), &render(&base));
    eprintln!("grazing bump vs truth: {m:?}");
    assert!(m.flip_mean <= BUMP_GRAZING_FLIP_MAX, "{m:?}");
    // Negative control: the floor without its bump map, against the same truth.
    let mut plain = base.clone();
    if let scene::MaterialRef::Inline(mat) = &mut plain.objects[0].material {
        mat.bump_map = None;
    }
    let bad = whole(&reference(&base), &render(&plain));
    assert!(bad.flip_mean > BUMP_GRAZING_FLIP_MAX, "{bad:?}");
}

#[test]
fn shininess_extremes_are_finite_and_phong_matches() {
    for name in ["shininess-0", "shininess-1", "shininess-10000"] {
        let base = load(name);
        for method in Shading::ALL {
            for tess in [(16, 8), (64, 32)] {
                assert_finite(name, &configured(&base, method, Some(tess)));
            }
        }
        let s = configured(&base, Shading::Phong, Some((64, 32)));
        let m = interior(&s, &render(&s));
        eprintln!("{name} phong 64x32 interior: {m:?}");
        assert!(m.flip_mean <= PHONG_SHININESS_FLIP_MAX, "{name}: {m:?}");
    }
    // Negative control: α = 1 drawn against α = 10⁴'s ground truth.
    let broad = configured(&load("shininess-1"), Shading::Phong, Some((64, 32)));
    let tight = configured(&load("shininess-10000"), Shading::Phong, Some((64, 32)));
    let m = interior(&tight, &render(&broad));
    assert!(m.flip_mean > PHONG_SHININESS_FLIP_MAX, "{m:?}");
}

#[test]
fn shininess_1e6_is_refused_with_its_path() {
    let path = lab().join("refused/shininess-1e6.json");
    let text = std::fs::read_to_string(&path).expect("the refused scene");
    let errors = scene::parse_scene(&text).expect_err("α = 10⁶ must be refused");
    assert!(
        errors
            .0
            .iter()
            .any(|e| e.path == "materials.shiny.shininess" && e.message.contains("10000")),
        "{errors}"
    );
    // Negative control: the same scene at the cap parses.
    let capped = text.replace("1000000", "10000");
    assert_ne!(capped, text);
    scene::parse_scene(&capped).expect("α = 10⁴ parses");
}

fn white(img: &image::RgbaImage) -> usize {
    img.pixels()
        .filter(|p| p.0[0] == 255 && p.0[1] == 255 && p.0[2] == 255)
        .count()
}

#[test]
fn light_singularities_stay_finite() {
    for name in ["light-on-surface", "light-inside"] {
        let base = load(name);
        for method in Shading::ALL {
            for tess in [(16, 8), (64, 32)] {
                assert_finite(name, &configured(&base, method, Some(tess)));
            }
        }
    }
    // The light sits on the exact sphere, so every chord to it runs inside: n·l < 0 on the
    // whole surface and the ground truth is unlit. The tessellated facets lie inside the sphere,
    // so under Phong and flat the light is just outside them, at a tiny d: a saturated spot
    // that shrinks as the mesh approaches the sphere. Gouraud's vertices lie on the sphere,
    // like the truth.
    let on = load("light-on-surface");
    let truth = reference(&configured(&on, Shading::Phong, Some((16, 8))));
    let phong = render(&configured(&on, Shading::Phong, Some((16, 8))));
    let phong_fine = render(&configured(&on, Shading::Phong, Some((64, 32))));
    let flat = render(&configured(&on, Shading::Flat, Some((16, 8))));
    let gouraud = render(&configured(&on, Shading::Gouraud, Some((16, 8))));
    let (wt, wp, wpf, wf, wg) = (
        white(&truth),
        white(&phong),
        white(&phong_fine),
        white(&flat),
        white(&gouraud),
    );
    eprintln!(
        "light on surface, white pixels: truth {wt}, phong 16x8 {wp}, phong 64x32 {wpf}, flat 16x8 {wf}, gouraud 16x8 {wg}"
    );
    assert_eq!(wt, 0, "the ground truth is lit by a light on its surface");
    assert_eq!(wg, 0, "gouraud's vertices are on the sphere");
    assert!(wp >= PHONG_FACET_WHITE_MIN, "{wp}");
    assert!(wpf < wp, "the spot did not shrink: {wpf} vs {wp}");
    let inside = configured(&load("light-inside"), Shading::Phong, Some((64, 32)));
    let m = interior(&inside, &render(&inside));
    eprintln!("light inside phong: {m:?}");
    assert!(m.flip_mean <= PHONG_INSIDE_FLIP_MAX, "{m:?}");
    // Negative control: the frame with the inner light moved outside differs.
    let mut outside = inside.clone();
    if let scene::LightKind::Point { position, .. } = &mut outside.lights[0].kind {
        *position = [0.0, 1.0, 3.0];
    }
    let bad = interior(&inside, &render(&outside));
    assert!(bad.flip_mean > PHONG_INSIDE_FLIP_MAX, "{bad:?}");
}

#[test]
fn scale_does_not_change_the_image() {
    let unit = render(&configured(&load("scale-unit"), Shading::Phong, None));
    for name in ["scale-tiny", "scale-huge"] {
        let m = whole(
            &unit,
            &render(&configured(&load(name), Shading::Phong, None)),
        );
        eprintln!("{name} vs unit: {m:?}");
        assert!(m.flip_mean <= SCALE_FLIP_MAX, "{name}: {m:?}");
    }
    // Negative control: the unit scene with its light moved is not the same image.
    let mut moved = configured(&load("scale-unit"), Shading::Phong, None);
    if let scene::LightKind::Point { position, .. } = &mut moved.lights[0].kind {
        *position = [-2.0, 3.0, 3.0];
    }
    let m = whole(&unit, &render(&moved));
    assert!(m.flip_mean > SCALE_FLIP_MAX, "{m:?}");
}

/// Share (%) of the floor's pixels where the lower, red floor wins over the green one.
fn lower_share(img: &image::RgbaImage) -> f64 {
    let floor = img.pixels().filter(|p| p.0[0] > 20 || p.0[1] > 20).count();
    let red = img.pixels().filter(|p| p.0[0] > p.0[1] + 10).count();
    100.0 * red as f64 / floor.max(1) as f64
}

#[test]
fn extreme_near_far_z_fights() {
    let sane = configured(&load("near-far-sane"), Shading::Phong, None);
    let extreme = configured(&load("near-far-extreme"), Shading::Phong, None);
    let sane_img = render(&sane);
    let m = whole(&reference(&sane), &sane_img);
    eprintln!("near/far sane vs truth: {m:?}");
    assert!(m.flip_mean <= SANE_DEPTH_FLIP_MAX, "{m:?}");
    let extreme_img = render(&extreme);
    let (gpu_share, truth_share, sane_share) = (
        lower_share(&extreme_img),
        lower_share(&reference(&extreme)),
        lower_share(&sane_img),
    );
    eprintln!(
        "lower floor shows: extreme GPU {gpu_share:.2} %, extreme truth {truth_share:.2} %, sane GPU {sane_share:.2} %"
    );
    assert!(gpu_share >= EXTREME_LOWER_SHARE_MIN, "{gpu_share}");
    assert_eq!(truth_share, 0.0, "the ground truth has no depth buffer");
    // Negative control: the sane near plane keeps the counter below the bound.
    assert!(sane_share < EXTREME_LOWER_SHARE_MIN, "{sane_share}");
}

#[test]
fn degenerate_uvs_stay_finite() {
    let base = load("degenerate-uvs");
    for method in Shading::ALL {
        assert_finite("degenerate-uvs", &configured(&base, method, None));
    }
    let s = configured(&base, Shading::Phong, None);
    let img = render(&s);
    let m = whole(&reference(&s), &img);
    eprintln!("degenerate uvs phong vs truth: {m:?}");
    assert!(m.flip_mean <= DEGENERATE_UV_FLIP_MAX, "{m:?}");
    let (w, h) = img.dimensions();
    let p = img.get_pixel(w * 3 / 4, h / 2).0;
    assert!(
        p[..3].iter().any(|&c| c > 40),
        "the degenerate half is {p:?}"
    );
    // Negative control: the strip without its normal map is a different image.
    let mut plain = s.clone();
    if let scene::MaterialRef::Inline(mat) = &mut plain.objects[0].material {
        mat.normal_map = None;
    }
    let bad = whole(&reference(&s), &render(&plain));
    assert!(bad.flip_mean > DEGENERATE_UV_FLIP_MAX, "{bad:?}");
}

/// `builtin:bricks-normal` with its green channel flipped (a DirectX-convention map), as a data
/// URI.
fn flipped_green_normal_map() -> String {
    use base64::Engine;
    let level = shadelab::texture::builtin("bricks-normal").expect("builtin");
    let mut img = image::RgbaImage::new(level.width, level.height);
    for (px, t) in img.pixels_mut().zip(&level.texels) {
        *px = image::Rgba([t[0], 255 - t[1], t[2], 255]);
    }
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("png");
    format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(png)
    )
}

#[test]
fn mirrored_uvs_match_reference() {
    for name in ["mirrored-uvs-quad", "mirrored-transform-normal-map"] {
        let s = configured(&load(name), Shading::Phong, None);
        let m = interior(&s, &render(&s));
        eprintln!("{name} phong interior: {m:?}");
        assert!(m.flip_mean <= MIRRORED_FLIP_MAX, "{name}: {m:?}");
    }
    // Negative control: the sphere pair with a green-flipped map, against the right truth.
    let s = configured(&load("mirrored-transform-normal-map"), Shading::Phong, None);
    let mut flipped = s.clone();
    let uri = flipped_green_normal_map();
    for o in &mut flipped.objects {
        if let scene::MaterialRef::Inline(mat) = &mut o.material {
            mat.normal_map = Some(scene::Texture::new(uri.clone()));
        }
    }
    let bad = interior(&s, &render(&flipped));
    eprintln!("flipped green: {bad:?}");
    assert!(bad.flip_mean > MIRRORED_FLIP_MAX, "{bad:?}");
}

#[test]
fn double_sided_back_faces_lit_single_sided_culled() {
    let base = load("double-sided");
    let linear = shadelab::reference::render_linear(&base).expect("reference");
    let (w, h) = (base.image.width, base.image.height);
    // The double-sided plane's pixels in the ground truth; the culled one mirrors them in x.
    let left: Vec<(u32, u32)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| linear.id_at(x, y) == Some(0))
        .collect();
    assert!(
        !left.is_empty(),
        "the double-sided plane is not in the truth"
    );
    let cx = left.iter().map(|p| p.0 as f64).sum::<f64>() / left.len() as f64;
    let cy = left.iter().map(|p| p.1 as f64).sum::<f64>() / left.len() as f64;
    let (lx, ly) = (cx.round() as u32, cy.round() as u32);
    let rx = w - 1 - lx;
    for method in Shading::ALL {
        let img = render(&configured(&base, method, None));
        let l = img.get_pixel(lx, ly).0;
        let r = img.get_pixel(rx, ly).0;
        eprintln!("double-sided {method:?}: left {l:?} right {r:?}");
        assert!(
            l[1] > 100 && l[1] > l[0] && l[1] > l[2],
            "{method:?}: left is {l:?}"
        );
        assert_eq!(
            &r[..3],
            &[0, 0, 0],
            "{method:?}: the culled plane drew {r:?}"
        );
    }
    let s = configured(&base, Shading::Phong, None);
    let m = whole(&reference(&s), &render(&s));
    eprintln!("double-sided phong vs truth: {m:?}");
    assert!(m.flip_mean <= DOUBLE_SIDED_FLIP_MAX, "{m:?}");
    // Negative control: both planes single-sided lose the green plane.
    let mut culled = s.clone();
    if let scene::MaterialRef::Inline(mat) = &mut culled.objects[0].material {
        mat.double_sided = false;
    }
    let bad = whole(&reference(&s), &render(&culled));
    assert!(bad.flip_mean > DOUBLE_SIDED_FLIP_MAX, "{bad:?}");
}
