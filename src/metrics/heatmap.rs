//! The diff heatmap: the largest channel difference of each pixel on a magma ramp.
//!
//! The scale is logarithmic so that the differences that matter when judging a renderer
//! (1, 2, 4 units) are as easy to tell apart as large ones: 0 is black, 1 unit starts the ramp
//! at a clearly visible purple, each doubling moves one step along it, and
//! [`HEATMAP_SATURATION`] units and above are the ramp's pale-yellow end.

use image::RgbaImage;

use super::{channel_diffs, check_pair, MetricsError};

pub(super) use crate::ramp::magma;
pub use crate::ramp::{heatmap_color, HEATMAP_SATURATION};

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
