//! Mip chains: 2×2 box filter, in linear light for sRGB textures.

use super::{ColorSpace, Level, MipChain};

/// The chain from `base`: halving (floor, at least 1) down to 1×1, or just `base` without mips.
pub fn mip_chain(base: Level, space: ColorSpace, mipmaps: bool) -> MipChain {
    let _ = (base, space, mipmaps);
    todo!()
}
