//! The one Rust statement of texture sampling and of the environment projections.

use super::{Address, ColorSpace, Level, MipChain};
use crate::scene::{Filter, Projection};

/// The level of detail λ = log2(ρ), ρ = max(|duv_dx ⊙ size|, |duv_dy ⊙ size|).
pub fn lod(duv_dx: [f64; 2], duv_dy: [f64; 2], width: u32, height: u32) -> f64 {
    let _ = (duv_dx, duv_dy, width, height);
    todo!()
}

/// A texel in linear light: sRGB texels decoded, linear ones /255. Alpha is always linear.
pub fn texel_linear(texel: [u8; 4], space: ColorSpace) -> [f64; 4] {
    let _ = (texel, space);
    todo!()
}

/// Samples one level with `filter` (bilinear or nearest texel).
pub fn sample_level(
    level: &Level,
    space: ColorSpace,
    filter: Filter,
    address: [Address; 2],
    uv: [f64; 2],
) -> [f64; 4] {
    let _ = (level, space, filter, address, uv);
    todo!()
}

/// Samples a chain at `uv` and level of detail `lod`, in linear light.
pub fn sample(
    chain: &MipChain,
    filter: Filter,
    address: [Address; 2],
    uv: [f64; 2],
    lod: f64,
) -> [f64; 4] {
    let _ = (chain, filter, address, uv, lod);
    todo!()
}

/// The texture coordinates of world direction `r_world` in an environment map.
pub fn env_direction_to_uv(
    r_world: [f64; 3],
    projection: Projection,
    world_to_view: glam::DMat3,
) -> [f64; 2] {
    let _ = (r_world, projection, world_to_view);
    todo!()
}
