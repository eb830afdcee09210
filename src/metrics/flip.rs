//! NVIDIA FLIP (LDR), through the `nv-flip` bindings: the perceptual half of the metrics.

use image::RgbaImage;

use super::{check_pair, heatmap::magma, MetricsError};

/// Pixels per degree of visual angle used for every FLIP evaluation: FLIP's own default, about
/// a 0.7 m wide 4K monitor seen from 0.7 m.
pub const FLIP_PIXELS_PER_DEGREE: f32 = 67.0;

/// The FLIP LDR error map of `test` against `reference`: one value in 0..=1 a pixel, row-major.
/// Both images are read as sRGB-encoded RGB; alpha is ignored.
pub fn flip_map(reference: &RgbaImage, test: &RgbaImage) -> Result<Vec<f32>, MetricsError> {
    check_pair(reference, test)?;
    Ok(flip_values(reference, test))
}

/// The FLIP error map drawn with the magma ramp FLIP itself uses (0 → near-black, 1 → pale
/// yellow), alpha 255.
pub fn flip_heatmap(reference: &RgbaImage, test: &RgbaImage) -> Result<RgbaImage, MetricsError> {
    let (width, height) = reference.dimensions();
    let errors = flip_map(reference, test)?;
    let mut out = RgbaImage::new(width, height);
    for (pixel, &e) in out.pixels_mut().zip(&errors) {
        let [r, g, b] = magma(f64::from(e));
        *pixel = image::Rgba([r, g, b, 255]);
    }
    Ok(out)
}

/// FLIP on a pair already checked by [`check_pair`] (same size, non-empty, within
/// `MAX_PIXELS`), so the binding's size assertions cannot fire.
pub(super) fn flip_values(reference: &RgbaImage, test: &RgbaImage) -> Vec<f32> {
    let (width, height) = reference.dimensions();
    let reference = nv_flip::FlipImageRgb8::with_data(width, height, &rgb_bytes(reference));
    let test = nv_flip::FlipImageRgb8::with_data(width, height, &rgb_bytes(test));
    let errors = nv_flip::flip(reference, test, FLIP_PIXELS_PER_DEGREE).to_vec();
    // FLIP's error is in [0, 1] by construction; clamp and scrub NaN so that a numerical
    // surprise in the C++ can never leak into a mean or a tolerance check as NaN.
    errors
        .into_iter()
        .map(|e| if e.is_nan() { 1.0 } else { e.clamp(0.0, 1.0) })
        .collect()
}

/// Tightly packed RGB8, row-major, as the binding expects.
fn rgb_bytes(image: &RgbaImage) -> Vec<u8> {
    image
        .pixels()
        .flat_map(|p| [p.0[0], p.0[1], p.0[2]])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flip_map_has_one_value_per_pixel_and_checks_sizes() {
        let a = RgbaImage::from_pixel(5, 3, image::Rgba([40, 80, 120, 255]));
        let b = RgbaImage::from_pixel(5, 3, image::Rgba([120, 80, 40, 0]));
        let map = flip_map(&a, &b).unwrap();
        assert_eq!(map.len(), 15);
        assert!(map.iter().all(|&e| e > 0.0 && e <= 1.0), "{map:?}");
        assert!(flip_map(&a, &RgbaImage::new(3, 5)).is_err());
    }

    #[test]
    fn alpha_does_not_reach_flip() {
        let a = RgbaImage::from_pixel(4, 4, image::Rgba([40, 80, 120, 255]));
        let b = RgbaImage::from_pixel(4, 4, image::Rgba([40, 80, 120, 0]));
        assert!(flip_map(&a, &b).unwrap().iter().all(|&e| e == 0.0));
    }

    #[test]
    fn flip_heatmap_is_dark_where_equal_and_bright_where_not() {
        let a = RgbaImage::from_pixel(8, 8, image::Rgba([0, 0, 0, 255]));
        let mut b = a.clone();
        b.put_pixel(4, 4, image::Rgba([255, 255, 255, 255]));
        let map = flip_heatmap(&a, &b).unwrap();
        let luma = |p: &image::Rgba<u8>| u32::from(p.0[0]) + u32::from(p.0[1]) + u32::from(p.0[2]);
        assert!(
            luma(map.get_pixel(4, 4)) > 3 * 128,
            "{:?}",
            map.get_pixel(4, 4)
        );
        assert!(
            luma(map.get_pixel(0, 0)) < 3 * 16,
            "{:?}",
            map.get_pixel(0, 0)
        );
        assert!(map.pixels().all(|p| p.0[3] == 255));
    }
}
