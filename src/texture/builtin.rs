//! The built-in textures, generated in code: deterministic, and cached after the first use.

use super::Level;

/// The sun's direction in the built-in sky (world space, unit, toward the sun).
pub const SUN_DIRECTION: [f64; 3] = [0.0, 0.0, 0.0];

/// A built-in texture by name (the part after `builtin:`), `None` for an unknown name.
pub fn builtin(name: &str) -> Option<Level> {
    let _ = name;
    todo!()
}

/// The built-in sky's linear radiance in world direction `dir` (any length).
pub fn sky_radiance(dir: [f64; 3]) -> [f64; 3] {
    let _ = dir;
    todo!()
}
