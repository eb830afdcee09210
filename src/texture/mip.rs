//! Mip chains: a 2×2 box filter from each level to the next, in linear light for sRGB textures
//! (decode, average, re-encode, round) and on the raw values for linear data. The GPU uploads
//! these very levels, so both renderers sample the same chain.

use super::sample::texel_linear;
use super::{ColorSpace, Level, MipChain};
use crate::color::{srgb_encode, to_unorm8};

/// The chain from `base`: each level half the size of the one before (floor, at least 1) down to
/// 1×1, or just `base` when `mipmaps` is false. Level i + 1's texel (x, y) averages level i's
/// texels (2x, 2y), (2x + 1, 2y), (2x, 2y + 1), (2x + 1, 2y + 1), with a coordinate past the
/// last row or column clamped to it (a side of 1 stays 1). For an odd side the last column or
/// row is not covered, as with any plain 2×2 box filter.
pub fn mip_chain(base: Level, space: ColorSpace, mipmaps: bool) -> MipChain {
    let mut levels = vec![base];
    if mipmaps {
        while let Some(last) = levels.last() {
            if last.width <= 1 && last.height <= 1 {
                break;
            }
            if last.texels.len() != last.width as usize * last.height as usize {
                break; // not a consistent level: nothing to filter
            }
            let next = downsample(last, space);
            levels.push(next);
        }
    }
    MipChain { space, levels }
}

fn downsample(src: &Level, space: ColorSpace) -> Level {
    let (w, h) = ((src.width / 2).max(1), (src.height / 2).max(1));
    let mut texels = Vec::with_capacity(w as usize * h as usize);
    for y in 0..h {
        let (y0, y1) = (2 * y, (2 * y + 1).min(src.height - 1));
        for x in 0..w {
            let (x0, x1) = (2 * x, (2 * x + 1).min(src.width - 1));
            let quad = [
                src.texel(x0, y0),
                src.texel(x1, y0),
                src.texel(x0, y1),
                src.texel(x1, y1),
            ];
            texels.push(average(quad, space));
        }
    }
    Level {
        width: w,
        height: h,
        texels,
    }
}

fn average(quad: [[u8; 4]; 4], space: ColorSpace) -> [u8; 4] {
    match space {
        ColorSpace::Srgb => {
            let mut sum = [0.0f64; 4];
            for t in quad {
                let lin = texel_linear(t, space);
                for k in 0..4 {
                    sum[k] += lin[k];
                }
            }
            let mean = sum.map(|s| s / 4.0);
            [
                to_unorm8(srgb_encode(mean[0])),
                to_unorm8(srgb_encode(mean[1])),
                to_unorm8(srgb_encode(mean[2])),
                to_unorm8(mean[3]),
            ]
        }
        // Integer rounding, half up: (a + b + c + d + 2) / 4.
        ColorSpace::Linear => std::array::from_fn(|k| {
            let sum: u32 = quad.iter().map(|t| u32::from(t[k])).sum();
            ((sum + 2) / 4) as u8
        }),
    }
}
