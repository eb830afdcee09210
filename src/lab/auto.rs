//! `"auto"`: being written (branch `auto`). The runner's call site, until it lands.

/// Placeholder until the auto branch is merged: refuses, so no held-out row is invented.
#[cfg(not(target_arch = "wasm32"))]
pub fn evaluate(
    _gpu: &mut crate::gpu::native::NativeRenderer,
    name: &str,
    _scene: &crate::scene::Scene,
    _runs: usize,
) -> anyhow::Result<crate::lab::results::AutoEvaluation> {
    anyhow::bail!("auto is not built yet: cannot evaluate {name}")
}
