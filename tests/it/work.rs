//! The work a frame asks of the GPU (`NativeRenderer::work`, docs/renderer.md#work-counts), on
//! lavapipe: invocations from pipeline-statistics queries (llvmpipe counts fragment shader
//! invocations per 4×4 block a triangle touches, 16 each), or from the coverage; stage sizes
//! from the naga module. Every number is exact and the same on every run.

use shadelab::gpu::native::NativeRenderer;
use shadelab::gpu::work::{COVERAGE, PIPELINE_STATISTICS};
use shadelab::gpu::{RenderOptions, Work};
use shadelab::scene;
use std::collections::HashSet;

fn scene(json: &str) -> scene::Scene {
    scene::parse_scene(json).unwrap()
}

/// A square of side `half`×2 facing the camera, lit by the ambient only (white on black). With
/// `split`, its two triangles are two objects, red and green, so each one's pixels show.
fn quad(half: f64, split: bool) -> scene::Scene {
    let h = half;
    let material = |c: &str| format!(r#"{{"ka": {c}, "kd": [0, 0, 0], "ks": [0, 0, 0]}}"#);
    let tri = |p: &str, c: &str| {
        format!(
            r#"{{"mesh": {{"triangles": {{"positions": {p}}}}}, "material": {}}}"#,
            material(c)
        )
    };
    let objects = if split {
        format!(
            "{}, {}",
            tri(
                &format!("[[-{h}, -{h}, 0], [{h}, -{h}, 0], [-{h}, {h}, 0]]"),
                "[1, 0, 0]"
            ),
            tri(
                &format!("[[-{h}, {h}, 0], [{h}, -{h}, 0], [{h}, {h}, 0]]"),
                "[0, 1, 0]"
            )
        )
    } else {
        format!(
            r#"{{"mesh": {{"triangles": {{"positions": [[-{h}, -{h}, 0], [{h}, -{h}, 0], [-{h}, {h}, 0], [{h}, {h}, 0]],
                                          "indices": [0, 1, 2, 2, 1, 3]}}}}, "material": {}}}"#,
            material("[1, 1, 1]")
        )
    };
    scene(&format!(
        r#"{{"image": {{"width": 96, "height": 80}}, "ambient": [1, 1, 1], "objects": [{objects}]}}"#
    ))
}

fn sphere(shading: &str, segments: u32, rings: u32) -> scene::Scene {
    scene(&format!(
        r#"{{"image": {{"width": 128, "height": 128}},
            "render": {{"shading": "{shading}"}},
            "lights": [{{"type": "point", "position": [2, 2, 3]}}],
            "objects": [{{"mesh": {{"sphere": {{"segments": {segments}, "rings": {rings}}}}}}}]}}"#
    ))
}

fn work(gpu: &mut NativeRenderer, s: &scene::Scene, general: bool) -> Work {
    let options = RenderOptions {
        general_shader: general,
        ..RenderOptions::default()
    };
    let prepared = gpu.prepare_with(s, options).unwrap();
    gpu.work(&prepared).unwrap()
}

/// Pixels where `channel` is lit, and the 4×4 blocks (aligned to the image's corner) holding
/// at least one of them.
fn covered(image: &image::RgbaImage, channel: usize) -> (u64, u64) {
    let mut pixels = 0;
    let mut blocks = HashSet::new();
    for (x, y, px) in image.enumerate_pixels() {
        if px.0[channel] > 0 {
            pixels += 1;
            blocks.insert((x / 4, y / 4));
        }
    }
    (pixels, blocks.len() as u64)
}

#[test]
fn a_quads_invocations_are_its_vertices_and_its_pixels_or_blocks() {
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    assert!(
        gpu.has_pipeline_statistics(),
        "lavapipe has pipeline statistics"
    );
    let mut seen = Vec::new();
    for half in [1.0, 0.6] {
        // The two triangles apart: each one's pixels and 4×4 blocks from the image.
        let split = gpu.prepare(&quad(half, true)).unwrap();
        let image = gpu.draw(&split).unwrap();
        let (red_px, red_blocks) = covered(&image, 0);
        let (green_px, green_blocks) = covered(&image, 1);
        let pixels = red_px + green_px;
        assert!(pixels > 100, "{pixels}");

        let prepared = gpu.prepare(&quad(half, false)).unwrap();
        let white = gpu.draw(&prepared).unwrap();
        assert_eq!(covered(&white, 2).0, pixels, "the same square");
        let stats = gpu.work(&prepared).unwrap();
        let coverage = gpu.work_from_coverage(&prepared).unwrap();
        assert_eq!(stats.source, PIPELINE_STATISTICS);
        assert_eq!(coverage.source, COVERAGE);
        // Vertices: the statistics count the 4 distinct vertices of the indexed draw (its
        // vertex cache), the coverage the 6 indices submitted.
        assert_eq!(stats.vertex_invocations, 4);
        assert_eq!(coverage.vertex_invocations, 6);
        // Fragments: the coverage is the covered pixels; llvmpipe shades 4×4 blocks, and
        // counts 16 invocations for each block a triangle touches (a block on the diagonal
        // twice, once per triangle).
        assert_eq!(coverage.fragment_invocations, pixels);
        assert_eq!(
            stats.fragment_invocations,
            16 * (red_blocks + green_blocks),
            "{half}: {pixels} px, {red_blocks} + {green_blocks} blocks"
        );
        // The split quad's two draws add up to the same.
        let split_work = gpu.work(&split).unwrap();
        assert_eq!(split_work.fragment_invocations, stats.fragment_invocations);
        assert_eq!(split_work.vertex_invocations, 6, "3 distinct vertices each");
        // The units: invocations × size.
        assert_eq!(stats.vertex_work, 4 * stats.vs_size);
        assert_eq!(
            stats.fragment_work,
            stats.fragment_invocations * stats.fs_size
        );
        seen.push((
            pixels,
            stats.fragment_invocations,
            coverage.fragment_invocations,
        ));
    }
    // The negative control: the smaller square has fewer pixels and blocks.
    assert!(
        seen[1].0 < seen[0].0 && seen[1].1 < seen[0].1 && seen[1].2 < seen[0].2,
        "{seen:?}"
    );
}

#[test]
fn the_same_prepared_scene_counts_the_same_work_every_time() {
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let s = sphere("phong", 64, 32);
    let prepared = gpu.prepare(&s).unwrap();
    let first = gpu.work(&prepared).unwrap();
    // A frame between, and another scene's work.
    gpu.draw(&prepared).unwrap();
    let other = work(&mut gpu, &sphere("gouraud", 16, 8), false);
    assert_eq!(gpu.work(&prepared).unwrap(), first);
    assert_eq!(work(&mut gpu, &s, false), first, "prepared again");
    assert_eq!(
        gpu.work_from_coverage(&prepared).unwrap(),
        gpu.work_from_coverage(&prepared).unwrap()
    );
    // The control: another scene's count differs.
    assert_ne!(other, first);
}

#[test]
fn gouraud_moves_the_work_from_the_fragments_to_the_vertices() {
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let [flat, gouraud, phong] =
        ["flat", "gouraud", "phong"].map(|m| work(&mut gpu, &sphere(m, 64, 32), false));
    // The same mesh and pixels: the same invocations under every method.
    assert_eq!(gouraud.fragment_invocations, phong.fragment_invocations);
    assert_eq!(gouraud.vertex_invocations, phong.vertex_invocations);
    // Three fragment stages, three sizes.
    let sizes = HashSet::from([flat.fs_size, gouraud.fs_size, phong.fs_size]);
    assert_eq!(sizes.len(), 3, "{flat:?} {gouraud:?} {phong:?}");
    assert!(gouraud.fragment_work < phong.fragment_work);
    // The control: the comparison can go the other way — Gouraud's vertices do more.
    assert!(gouraud.vertex_work > phong.vertex_work);
    assert!(phong.fragment_work >= gouraud.fragment_work);
}

#[test]
fn the_specialised_shader_asks_less_than_the_general_one() {
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let s = sphere("phong", 32, 16);
    let specialised = work(&mut gpu, &s, false);
    let general = work(&mut gpu, &s, true);
    assert!(specialised.fs_size < general.fs_size);
    assert!(
        specialised.work() < general.work(),
        "{specialised:?} {general:?}"
    );
    // The control: the general one is not below; and where a stage does not depend on the
    // lights (Gouraud's fragments), specialising changes nothing.
    assert!(general.work() >= specialised.work());
    let g = sphere("gouraud", 32, 16);
    assert_eq!(
        work(&mut gpu, &g, false).fs_size,
        work(&mut gpu, &g, true).fs_size
    );
}

#[test]
fn vertex_work_rises_with_tessellation() {
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let works: Vec<Work> = [(8, 4), (16, 8), (64, 32)]
        .into_iter()
        .map(|(s, r)| work(&mut gpu, &sphere("gouraud", s, r), false))
        .collect();
    for pair in works.windows(2) {
        assert!(pair[0].vertex_work < pair[1].vertex_work, "{works:?}");
        // The control: the stage is the same, only the vertices are more.
        assert_eq!(pair[0].vs_size, pair[1].vs_size);
    }
}

/// The fragments auto's cost model expects (`auto::fragments`, from the object's disc and
/// its triangles) against the device's count, a sphere small and large from 8 × 4 to 512 × 256.
/// Measured 2026-12-22: 0.895–1.547× of the count over these eight (1.547 the small sphere at
/// 8 × 4; over the fit suite's 624 rows 0.69–1.63×); the bound sits just outside. Control: the
/// pixels alone (no per-triangle blocks) fall far short of the count, down to 0.060× on the
/// fine meshes, so the triangles' term is what the estimate stands on.
#[test]
fn the_cost_models_fragment_estimate_follows_the_device_count() {
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let mut worst_pixels_only = f64::INFINITY;
    for scale in [0.2, 1.0] {
        for (s, r) in [(8, 4), (32, 16), (128, 64), (512, 256)] {
            let mut sc = sphere("phong", s, r);
            sc.objects[0].transform.scale = [scale; 3];
            let counted = work(&mut gpu, &sc, false).fragment_invocations as f64;
            let f = shadelab::auto::regressors::object_features(&sc, 0).unwrap();
            let triangles = sc.objects[0].mesh.triangle_count();
            let estimate = shadelab::auto::fragments(f.disc_px, triangles);
            let ratio = estimate / counted;
            eprintln!(
                "scale {scale}, {s}×{r}: estimate / counted {ratio:.3}, pixels alone {:.3}",
                f.disc_px / counted
            );
            assert!(
                (0.85..=1.6).contains(&ratio),
                "scale {scale}, {s}×{r}: estimate {estimate:.0} against {counted} counted ({ratio:.2}×)"
            );
            worst_pixels_only = worst_pixels_only.min(f.disc_px / counted);
        }
    }
    assert!(worst_pixels_only < 0.07, "{worst_pixels_only}");
}
