//! The pipeline cache is bounded: a custom shader edited a hundred times (each edit a new
//! source, so a new pipeline) leaves at most `MAX_PIPELINES`, the least recently used going
//! first, and every frame is still drawn right.

use shadelab::gpu::native::NativeRenderer;
use shadelab::gpu::renderer::MAX_PIPELINES;
use shadelab::gpu::shader::PHONG_WGSL;
use shadelab::scene::{self, CustomShader};

#[test]
fn a_custom_shader_edited_a_hundred_times_leaves_a_bounded_cache() {
    let base = scene::parse_scene(
        r#"{"image": {"width": 48, "height": 48},
            "lights": [{"type": "point", "position": [2, 2, 3]}],
            "objects": [{"mesh": {"sphere": {"segments": 16, "rings": 8}}}]}"#,
    )
    .unwrap();
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let expected = gpu.render(&base).unwrap();
    let mut most = 0;
    for edit in 0..100 {
        let mut s = base.clone();
        s.shader = Some(CustomShader {
            wgsl: format!("{PHONG_WGSL}\n// edit {edit}\n"),
        });
        let image = gpu.render(&s).unwrap();
        assert!(
            image == expected,
            "edit {edit}: the built-in shader with a comment drew something else"
        );
        most = most.max(gpu.pipeline_count());
        assert!(
            gpu.pipeline_count() <= MAX_PIPELINES,
            "edit {edit}: {} pipelines",
            gpu.pipeline_count()
        );
    }
    // The bound was reached (so eviction, not a lack of new pipelines, kept it there), and the
    // built-in shader's pipeline, used again now, is rebuilt and draws the same.
    assert_eq!(most, MAX_PIPELINES, "the cache never filled");
    assert!(gpu.render(&base).unwrap() == expected);
    assert!(gpu.pipeline_count() <= MAX_PIPELINES);
}
