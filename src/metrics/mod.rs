//! Image comparison: the accuracy metrics, the diff heatmap and tolerance checks.
//!
//! One definition serves the CLI (`shadelab compare`), the HTTP API, the UI and the tests; it is
//! written out in `docs/metrics.md`. In short, on two same-size RGBA8 images, over RGB only
//! (alpha is ignored), in 8-bit units, with `d` a channel's absolute difference:
//!
//! - `max_abs`: the largest `d`; `mean_abs`, `rmse`: mean of `d` and root mean of `d²` over every
//!   counted channel value (three a pixel);
//! - `psnr_db`: `20·log10(255 / rmse)`, `+∞` for identical images (JSON `null`);
//! - `pct_over_1`, `pct_over_2`: percentage (0–100) of counted pixels whose largest channel `d`
//!   exceeds 1 or 2;
//! - `flip_mean`: mean of the NVIDIA FLIP LDR error map at 67 pixels per degree, the first image
//!   being the reference.
//!
//! Different sizes are an error ([`MetricsError::SizeMismatch`]), never a comparison.

mod flip;
mod heatmap;
mod tolerance;

pub use flip::{flip_heatmap, flip_map, FLIP_PIXELS_PER_DEGREE};
pub use heatmap::{diff_heatmap, heatmap_color, HEATMAP_SATURATION};
pub use tolerance::{
    browser_vs_server, browser_vs_server_interior, within, InteriorBound, Tolerance,
};

use image::RgbaImage;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The largest image, in pixels, that is compared. FLIP keeps a dozen float images of this
/// size in memory (about 150 bytes a pixel), so the bound keeps a hostile upload from
/// exhausting memory; 8192 × 8192 is well beyond any scene shadelab renders.
pub const MAX_PIXELS: u64 = 8192 * 8192;

/// Why two images could not be compared.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MetricsError {
    /// The images differ in size: an error, never a comparison.
    #[error(
        "image sizes differ: reference is {}×{}, test is {}×{}",
        reference.0, reference.1, test.0, test.1
    )]
    SizeMismatch {
        /// Reference width and height.
        reference: (u32, u32),
        /// Test width and height.
        test: (u32, u32),
    },
    /// An image has no pixels.
    #[error("images are empty ({width}×{height}): there is nothing to compare")]
    Empty { width: u32, height: u32 },
    /// An image has more than [`MAX_PIXELS`] pixels.
    #[error("images of {width}×{height} are too large to compare (at most {MAX_PIXELS} pixels)")]
    TooLarge { width: u32, height: u32 },
    /// The mask does not have one entry per pixel.
    #[error("mask has {actual} entries, expected {expected} (one per pixel, row-major)")]
    MaskLength { expected: usize, actual: usize },
    /// The mask selects no pixel, so every statistic would be undefined.
    #[error("mask selects no pixels: there is nothing to compare")]
    EmptyMask,
}

/// The accuracy metrics of a test image against a reference. Values are in 8-bit units over
/// RGB; see the module documentation and `docs/metrics.md` for the exact definitions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Pixels counted: `width × height`, or the mask's `true` entries for [`compare_masked`].
    pub pixels: u64,
    /// Largest absolute channel difference.
    pub max_abs: u8,
    /// Mean absolute channel difference over the `3 × pixels` channel values.
    pub mean_abs: f64,
    /// Root mean square channel difference over the `3 × pixels` channel values.
    pub rmse: f64,
    /// `20·log10(255 / rmse)`; `f64::INFINITY` when `rmse` is 0, serialised as JSON `null`.
    #[serde(
        serialize_with = "infinite_as_null",
        deserialize_with = "null_as_infinite"
    )]
    pub psnr_db: f64,
    /// Percentage (0..=100) of pixels whose largest channel difference exceeds 1.
    pub pct_over_1: f64,
    /// Percentage (0..=100) of pixels whose largest channel difference exceeds 2.
    pub pct_over_2: f64,
    /// Mean of the FLIP LDR error map (each value in 0..=1) over the counted pixels.
    pub flip_mean: f64,
}

// JSON has no infinity; `null` is the honest spelling of "no noise at all". serde_json would
// write `null` for a non-finite float anyway, but saying so keeps other formats honest too.
pub fn infinite_as_null<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    if value.is_finite() {
        serializer.serialize_some(value)
    } else {
        serializer.serialize_none()
    }
}

pub fn null_as_infinite<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(deserializer)?.unwrap_or(f64::INFINITY))
}

/// Compares `test` with `reference` over every pixel.
pub fn compare(reference: &RgbaImage, test: &RgbaImage) -> Result<Metrics, MetricsError> {
    check_pair(reference, test)?;
    let (flip, stats) = rayon::join(
        || flip::flip_values(reference, test),
        || Stats::gather(reference, test, None),
    );
    Ok(stats.finish(reference, &flip, None))
}

/// Compares `test` with `reference` counting only pixels whose `mask` entry is `true`
/// (row-major, one entry per pixel) — for example to leave out silhouette edges, where
/// rasterisation and ray casting legitimately disagree.
///
/// FLIP is computed on the whole image (its filters need the neighbourhood) and its error map
/// is then averaged over the mask.
pub fn compare_masked(
    reference: &RgbaImage,
    test: &RgbaImage,
    mask: &[bool],
) -> Result<Metrics, MetricsError> {
    compare_whole_and_masked(reference, test, mask).map(|(_, masked)| masked)
}

/// [`compare`] and [`compare_masked`] of the same pair at once, computing the FLIP map once:
/// the whole frame's metrics, then the masked ones.
pub fn compare_whole_and_masked(
    reference: &RgbaImage,
    test: &RgbaImage,
    mask: &[bool],
) -> Result<(Metrics, Metrics), MetricsError> {
    check_pair(reference, test)?;
    let expected = pixel_count(reference);
    if mask.len() != expected {
        return Err(MetricsError::MaskLength {
            expected,
            actual: mask.len(),
        });
    }
    if !mask.iter().any(|&m| m) {
        return Err(MetricsError::EmptyMask);
    }
    let (flip, (whole, masked)) = rayon::join(
        || flip::flip_values(reference, test),
        || {
            (
                Stats::gather(reference, test, None),
                Stats::gather(reference, test, Some(mask)),
            )
        },
    );
    Ok((
        whole.finish(reference, &flip, None),
        masked.finish(reference, &flip, Some(mask)),
    ))
}

/// Checks that two images can be compared: same size, not empty, not too large.
fn check_pair(reference: &RgbaImage, test: &RgbaImage) -> Result<(), MetricsError> {
    if reference.dimensions() != test.dimensions() {
        return Err(MetricsError::SizeMismatch {
            reference: reference.dimensions(),
            test: test.dimensions(),
        });
    }
    let (width, height) = reference.dimensions();
    if width == 0 || height == 0 {
        return Err(MetricsError::Empty { width, height });
    }
    if u64::from(width) * u64::from(height) > MAX_PIXELS {
        return Err(MetricsError::TooLarge { width, height });
    }
    Ok(())
}

/// `width × height`; only called after [`check_pair`], so it fits comfortably in `usize`.
fn pixel_count(image: &RgbaImage) -> usize {
    image.width() as usize * image.height() as usize
}

/// The RGB channel differences of one pixel pair.
fn channel_diffs(a: &image::Rgba<u8>, b: &image::Rgba<u8>) -> [u8; 3] {
    [
        a.0[0].abs_diff(b.0[0]),
        a.0[1].abs_diff(b.0[1]),
        a.0[2].abs_diff(b.0[2]),
    ]
}

/// Exact integer sums; the floating-point statistics are derived once at the end.
#[derive(Default)]
struct Stats {
    pixels: u64,
    max_abs: u8,
    sum_abs: u64,
    sum_sq: u64,
    over_1: u64,
    over_2: u64,
}

impl Stats {
    fn gather(reference: &RgbaImage, test: &RgbaImage, mask: Option<&[bool]>) -> Stats {
        let mut stats = Stats::default();
        for (i, (a, b)) in reference.pixels().zip(test.pixels()).enumerate() {
            if mask.is_some_and(|m| !m[i]) {
                continue;
            }
            let d = channel_diffs(a, b);
            let largest = d[0].max(d[1]).max(d[2]);
            stats.pixels += 1;
            stats.max_abs = stats.max_abs.max(largest);
            for c in d {
                stats.sum_abs += u64::from(c);
                stats.sum_sq += u64::from(c) * u64::from(c);
            }
            stats.over_1 += u64::from(largest > 1);
            stats.over_2 += u64::from(largest > 2);
        }
        stats
    }

    fn finish(self, reference: &RgbaImage, flip: &[f32], mask: Option<&[bool]>) -> Metrics {
        // Callers guarantee at least one counted pixel (non-empty image, non-empty mask).
        let pixels = self.pixels.max(1) as f64;
        let values = 3.0 * pixels;
        let rmse = (self.sum_sq as f64 / values).sqrt();
        let psnr_db = if self.sum_sq == 0 {
            f64::INFINITY
        } else {
            20.0 * (255.0 / rmse).log10()
        };
        let flip_sum: f64 = match mask {
            None => flip.iter().map(|&e| f64::from(e)).sum(),
            Some(mask) => flip
                .iter()
                .zip(mask)
                .filter(|(_, &m)| m)
                .map(|(&e, _)| f64::from(e))
                .sum(),
        };
        Metrics {
            width: reference.width(),
            height: reference.height(),
            pixels: self.pixels,
            max_abs: self.max_abs,
            mean_abs: self.sum_abs as f64 / values,
            rmse,
            psnr_db,
            pct_over_1: 100.0 * self.over_1 as f64 / pixels,
            pct_over_2: 100.0 * self.over_2 as f64 / pixels,
            flip_mean: flip_sum / pixels,
        }
    }
}

impl std::fmt::Display for Metrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let total = u64::from(self.width) * u64::from(self.height);
        write!(f, "size        {}×{}", self.width, self.height)?;
        if self.pixels == total {
            writeln!(f, " ({} pixels)", self.pixels)?;
        } else {
            writeln!(f, " ({} of {} pixels, masked)", self.pixels, total)?;
        }
        writeln!(f, "max_abs     {}", self.max_abs)?;
        writeln!(f, "mean_abs    {:.4}", self.mean_abs)?;
        writeln!(f, "rmse        {:.4}", self.rmse)?;
        if self.psnr_db.is_finite() {
            writeln!(f, "psnr_db     {:.2} dB", self.psnr_db)?;
        } else {
            writeln!(f, "psnr_db     inf (identical RGB)")?;
        }
        writeln!(f, "pct_over_1  {:.3} %", self.pct_over_1)?;
        writeln!(f, "pct_over_2  {:.3} %", self.pct_over_2)?;
        write!(f, "flip_mean   {:.5}", self.flip_mean)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgba;

    fn solid(width: u32, height: u32, rgba: [u8; 4]) -> RgbaImage {
        RgbaImage::from_pixel(width, height, Rgba(rgba))
    }

    #[test]
    fn identical_images_have_zero_error_and_infinite_psnr() {
        let a = solid(3, 2, [10, 20, 30, 255]);
        let m = compare(&a, &a).unwrap();
        assert_eq!((m.width, m.height, m.pixels, m.max_abs), (3, 2, 6, 0));
        assert_eq!((m.mean_abs, m.rmse, m.flip_mean), (0.0, 0.0, 0.0));
        assert_eq!((m.pct_over_1, m.pct_over_2), (0.0, 0.0));
        assert_eq!(m.psnr_db, f64::INFINITY);
    }

    #[test]
    fn one_pixel_images_work() {
        // FLIP's filters are far wider than one pixel; edge clamping must still give a value.
        let m = compare(&solid(1, 1, [0, 0, 0, 255]), &solid(1, 1, [255, 0, 0, 255])).unwrap();
        assert_eq!(m.max_abs, 255);
        assert_eq!(m.mean_abs, 85.0);
        assert!(m.flip_mean > 0.1 && m.flip_mean <= 1.0, "{}", m.flip_mean);
    }

    #[test]
    fn errors_are_reported_in_order() {
        let a = solid(2, 2, [0; 4]);
        assert_eq!(
            compare(&a, &solid(2, 3, [0; 4])),
            Err(MetricsError::SizeMismatch {
                reference: (2, 2),
                test: (2, 3)
            })
        );
        let empty = RgbaImage::new(0, 5);
        assert_eq!(
            compare(&empty, &empty),
            Err(MetricsError::Empty {
                width: 0,
                height: 5
            })
        );
        assert_eq!(
            compare_masked(&a, &a, &[true; 3]),
            Err(MetricsError::MaskLength {
                expected: 4,
                actual: 3
            })
        );
        assert_eq!(
            compare_masked(&a, &a, &[false; 4]),
            Err(MetricsError::EmptyMask)
        );
    }

    #[test]
    fn too_large_images_are_refused_before_any_work() {
        // 8193 × 8192 is one column over the bound; the buffers are allocated lazily by the OS.
        let a = RgbaImage::new(8193, 8192);
        assert_eq!(
            compare(&a, &a),
            Err(MetricsError::TooLarge {
                width: 8193,
                height: 8192
            })
        );
    }

    #[test]
    fn infinite_psnr_serialises_as_null_and_reads_back() {
        let a = solid(2, 2, [1, 2, 3, 255]);
        let m = compare(&a, &a).unwrap();
        let json = serde_json::to_value(&m).unwrap();
        assert!(json["psnr_db"].is_null(), "{json}");
        assert_eq!(json["max_abs"], 0);
        let back: Metrics = serde_json::from_value(json).unwrap();
        assert_eq!(back, m);

        let b = solid(2, 2, [2, 2, 3, 255]);
        let m = compare(&a, &b).unwrap();
        let json = serde_json::to_value(&m).unwrap();
        assert!(json["psnr_db"].as_f64().unwrap().is_finite());
        assert_eq!(serde_json::from_value::<Metrics>(json).unwrap(), m);
    }

    #[test]
    fn display_names_every_metric() {
        let a = solid(2, 2, [1, 2, 3, 255]);
        let text = compare(&a, &a).unwrap().to_string();
        for name in [
            "size",
            "max_abs",
            "mean_abs",
            "rmse",
            "psnr_db",
            "pct_over_1",
            "pct_over_2",
            "flip_mean",
        ] {
            assert!(text.contains(name), "{name} missing from\n{text}");
        }
        assert!(text.contains("inf"), "{text}");
        let masked = compare_masked(&a, &a, &[true, false, true, true]).unwrap();
        assert!(masked.to_string().contains("3 of 4 pixels"), "{masked}");
    }
}
