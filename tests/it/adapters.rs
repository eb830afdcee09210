//! The fallback path: llvmpipe through GL renders the same WGSL (translated to GLSL by naga,
//! as for WebGL2) and must agree with lavapipe through Vulkan.

use shadelab::gpu::native::NativeRenderer;
use shadelab::metrics::{self, Tolerance};

#[test]
fn gl_fallback_matches_vulkan() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/scenes/sixteen-lights.json"
    ))
    .unwrap();
    let scene = shadelab::scene::parse_scene(&text).unwrap();
    let mut vulkan = NativeRenderer::new(Some("vulkan")).expect("lavapipe through Vulkan");
    let mut gl = NativeRenderer::new(Some("gl")).expect("llvmpipe through GL");
    assert_eq!(vulkan.adapter_info().backend, wgpu::Backend::Vulkan);
    assert_eq!(gl.adapter_info().backend, wgpu::Backend::Gl);
    let a = vulkan.render(&scene).unwrap();
    let b = gl.render(&scene).unwrap();
    let m = metrics::compare(&a, &b).unwrap();
    // Same WGSL through two compilers (SPIR-V and GLSL) on the same LLVM rasteriser: rounding
    // at most (measured: identical).
    let tol = Tolerance {
        pct_over_1: Some(0.1),
        pct_over_2: Some(0.05),
        max_abs: Some(8),
        ..Default::default()
    };
    metrics::within(&m, &tol).unwrap_or_else(|e| panic!("GL vs Vulkan: {e}\n{m}"));
}

#[test]
fn the_default_adapter_is_the_software_one() {
    let r = NativeRenderer::new(None).expect("a software adapter");
    assert_eq!(r.adapter_info().device_type, wgpu::DeviceType::Cpu);
}
