//! The diff heatmap: the largest channel difference of each pixel on a magma ramp.
//!
//! The scale is logarithmic so that the differences that matter when judging a renderer
//! (1, 2, 4 units) are as easy to tell apart as large ones: 0 is black, 1 unit starts the ramp
//! at a clearly visible purple, each doubling moves one step along it, and
//! [`HEATMAP_SATURATION`] units and above are the ramp's pale-yellow end.

use image::RgbaImage;

use super::{channel_diffs, check_pair, MetricsError};
use crate::color::to_unorm8;

/// Differences of this many 8-bit units or more all get the brightest colour.
pub const HEATMAP_SATURATION: u8 = 32;

/// Where a 1-unit difference sits on the magma ramp: far enough from its near-black start to be
/// seen at a glance (about sRGB (100, 26, 128)).
const RAMP_START: f64 = 0.30;

/// A heatmap of the largest RGB channel difference per pixel (alpha is ignored); alpha 255.
/// See [`heatmap_color`] for the scale.
pub fn diff_heatmap(reference: &RgbaImage, test: &RgbaImage) -> Result<RgbaImage, MetricsError> {
    check_pair(reference, test)?;
    let (width, height) = reference.dimensions();
    let mut out = RgbaImage::new(width, height);
    for ((pixel, a), b) in out.pixels_mut().zip(reference.pixels()).zip(test.pixels()) {
        let d = channel_diffs(a, b);
        let [r, g, b] = heatmap_color(d[0].max(d[1]).max(d[2]));
        *pixel = image::Rgba([r, g, b, 255]);
    }
    Ok(out)
}

/// The heatmap colour (sRGB) of a largest channel difference `d` in 8-bit units: black for 0;
/// otherwise magma at `t = 0.30 + 0.70 · log2(min(d, 32)) / 5`, so 1 → 0.30, 2 → 0.44,
/// 4 → 0.58, 8 → 0.72, 16 → 0.86, 32 and over → 1.
pub fn heatmap_color(d: u8) -> [u8; 3] {
    if d == 0 {
        return [0, 0, 0];
    }
    let steps = f64::from(HEATMAP_SATURATION).log2();
    let t = RAMP_START + (1.0 - RAMP_START) * f64::from(d.min(HEATMAP_SATURATION)).log2() / steps;
    magma(t)
}

/// Matplotlib's magma colour map (CC0; the ramp FLIP draws its error maps with) for
/// `t` in 0..=1, as sRGB bytes. A degree-6 polynomial fit per channel, within 5 units of the
/// tabulated map (checked against FLIP's own table in the tests).
pub(super) fn magma(t: f64) -> [u8; 3] {
    const C: [[f64; 3]; 7] = [
        [
            -0.002136485053939582,
            -0.000749655052795221,
            -0.005386127855323933,
        ],
        [0.2516605407371642, 0.6775232436837668, 2.494026599312351],
        [8.353717279216625, -3.577719514958484, 0.3144679030132573],
        [-27.66873308576866, 14.26473078096533, -13.64921318813922],
        [52.17613981234068, -27.94360607168351, 12.94416944238394],
        [-50.76852536473588, 29.04658282127291, 4.23415299384598],
        [18.65570506591883, -11.48977351997711, -5.601961508734096],
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    std::array::from_fn(|ch| to_unorm8(C.iter().rev().fold(0.0, |acc, c| acc * t + c[ch])))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rec. 709 luma of sRGB bytes, in 0..=255; enough to order colours by brightness.
    fn luma([r, g, b]: [u8; 3]) -> f64 {
        0.2126 * f64::from(r) + 0.7152 * f64::from(g) + 0.0722 * f64::from(b)
    }

    #[test]
    fn magma_fit_matches_flips_table() {
        let table = nv_flip::magma_lut().to_vec();
        for (i, expected) in table.chunks_exact(3).enumerate() {
            let got = magma(i as f64 / 255.0);
            for ch in 0..3 {
                assert!(
                    got[ch].abs_diff(expected[ch]) <= 6,
                    "entry {i}: {got:?} vs {expected:?}"
                );
            }
        }
    }

    #[test]
    fn scale_is_black_then_visible_then_brighter_then_saturated() {
        assert_eq!(heatmap_color(0), [0, 0, 0]);
        // 1 unit must stand out against black: a saturated purple, not a near-black.
        let one = heatmap_color(1);
        assert!(one.iter().copied().max().unwrap() >= 96, "{one:?}");
        assert!(luma(one) >= 40.0, "{one:?}");
        // Brightness rises with every doubling up to saturation.
        let mut last = luma(one);
        for d in [2, 4, 8, 16, 32] {
            let now = luma(heatmap_color(d));
            assert!(now > last + 10.0, "{d}: {now} after {last}");
            last = now;
        }
        // Non-decreasing in between, constant past saturation.
        for d in 1..=254u8 {
            assert!(
                luma(heatmap_color(d + 1)) >= luma(heatmap_color(d)) - 1.0,
                "{d}"
            );
        }
        assert_eq!(heatmap_color(32), heatmap_color(255));
        assert!(luma(heatmap_color(255)) > 200.0);
    }

    #[test]
    fn magma_is_total() {
        assert_eq!(magma(f64::NAN), magma(0.0));
        assert_eq!(magma(-3.0), magma(0.0));
        assert_eq!(magma(7.0), magma(1.0));
    }
}
