//! The accuracy metrics against hand-computed values, FLIP's behaviour on a test pattern, the
//! heatmap, and the negative control every comparator needs: a deliberately wrong image must
//! fail every bound of the kind the golden tests use.

use image::{Rgba, RgbaImage};
use shadelab::metrics::{
    compare, compare_masked, diff_heatmap, flip_map, heatmap_color, within, Metrics, MetricsError,
    Tolerance,
};

/// A 64 × 64 pattern with gradients (red across, green down) and an 8-pixel blue checkerboard,
/// so that shifts, channel swaps and offsets all change it substantially.
fn pattern() -> RgbaImage {
    RgbaImage::from_fn(64, 64, |x, y| {
        let blue = if (x / 8 + y / 8) % 2 == 0 { 40 } else { 200 };
        Rgba([(x * 4) as u8, (y * 4) as u8, blue, 255])
    })
}

/// Deterministic noise in [-1, 1] per pixel and channel (a small integer hash, no RNG crate).
fn noise(x: u32, y: u32, channel: u32) -> f64 {
    let mut h = x.wrapping_mul(0x9E37_79B1)
        ^ y.wrapping_mul(0x85EB_CA77)
        ^ channel.wrapping_mul(0xC2B2_AE3D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    f64::from(h & 0xFFFF) / 32767.5 - 1.0
}

/// `image` with each RGB channel moved by `round(amplitude · noise)`, clamped to 0..=255.
fn with_noise(image: &RgbaImage, amplitude: f64) -> RgbaImage {
    let mut out = image.clone();
    for (x, y, p) in out.enumerate_pixels_mut() {
        for c in 0..3 {
            let v = f64::from(p.0[c]) + (amplitude * noise(x, y, c as u32)).round();
            p.0[c] = v.clamp(0.0, 255.0) as u8;
        }
    }
    out
}

/// `image` with every RGB channel moved by `delta`, saturating.
fn offset(image: &RgbaImage, delta: i16) -> RgbaImage {
    let mut out = image.clone();
    for p in out.pixels_mut() {
        for c in 0..3 {
            p.0[c] = (i16::from(p.0[c]) + delta).clamp(0, 255) as u8;
        }
    }
    out
}

/// The bounds of the kind golden tests use (lavapipe vs the f64 reference: rounding only).
fn strict() -> Tolerance {
    Tolerance {
        max_abs: Some(2),
        pct_over_2: Some(0.1),
        flip_mean: Some(0.01),
        psnr_db_min: Some(40.0),
        ..Tolerance::default()
    }
}

#[test]
fn identical_images_are_all_zero() {
    let a = pattern();
    let m = compare(&a, &a).unwrap();
    assert_eq!(
        m,
        Metrics {
            width: 64,
            height: 64,
            pixels: 4096,
            max_abs: 0,
            mean_abs: 0.0,
            rmse: 0.0,
            psnr_db: f64::INFINITY,
            pct_over_1: 0.0,
            pct_over_2: 0.0,
            flip_mean: 0.0,
        }
    );
    assert_eq!(within(&m, &strict()), Ok(()));
    let json = serde_json::to_string(&m).unwrap();
    assert!(json.contains(r#""psnr_db":null"#), "{json}");
}

/// Reference: four pixels of (100, 100, 100). Test, row-major:
/// p0 = (100, 100, 100) but alpha 0 → differences 0, 0, 0 (alpha ignored)
/// p1 = (101, 100, 100)            → 1, 0, 0  (largest 1)
/// p2 = (100,  98, 100)            → 0, 2, 0  (largest 2)
/// p3 = (104,  97, 100)            → 4, 3, 0  (largest 4)
fn hand_pair() -> (RgbaImage, RgbaImage) {
    let reference = RgbaImage::from_pixel(2, 2, Rgba([100, 100, 100, 255]));
    let mut test = reference.clone();
    test.put_pixel(0, 0, Rgba([100, 100, 100, 0]));
    test.put_pixel(1, 0, Rgba([101, 100, 100, 255]));
    test.put_pixel(0, 1, Rgba([100, 98, 100, 255]));
    test.put_pixel(1, 1, Rgba([104, 97, 100, 128]));
    (reference, test)
}

#[test]
fn small_image_matches_hand_computation() {
    let (reference, test) = hand_pair();
    let m = compare(&reference, &test).unwrap();
    // 12 channel values; Σ|d| = 1 + 2 + 4 + 3 = 10; Σd² = 1 + 4 + 16 + 9 = 30.
    assert_eq!((m.width, m.height, m.pixels, m.max_abs), (2, 2, 4, 4));
    assert_eq!(m.mean_abs, 10.0 / 12.0);
    assert_eq!(m.rmse, 2.5f64.sqrt()); // √(30 / 12)
                                       // 20·log10(255 / √2.5) = 20·log10(161.2762…) = 44.1514… dB
    assert!((m.psnr_db - 44.151_39).abs() < 1e-4, "{}", m.psnr_db);
    assert_eq!(m.pct_over_1, 50.0); // p2, p3 of 4
    assert_eq!(m.pct_over_2, 25.0); // p3 of 4
    assert!(m.flip_mean > 0.0 && m.flip_mean < 1.0, "{}", m.flip_mean);
}

#[test]
fn mask_excludes_pixels() {
    let (reference, test) = hand_pair();
    // Without p3: 9 channel values; Σ|d| = 3; Σd² = 5; largest differences 0, 1, 2.
    let m = compare_masked(&reference, &test, &[true, true, true, false]).unwrap();
    assert_eq!((m.width, m.height, m.pixels, m.max_abs), (2, 2, 3, 2));
    assert_eq!(m.mean_abs, 3.0 / 9.0);
    assert_eq!(m.rmse, (5.0f64 / 9.0).sqrt());
    assert_eq!(m.pct_over_1, 100.0 / 3.0); // p2 of 3
    assert_eq!(m.pct_over_2, 0.0);
    // Only the identical pixel: every statistic is zero, FLIP averaged over that pixel alone.
    let m = compare_masked(&reference, &test, &[true, false, false, false]).unwrap();
    assert_eq!((m.pixels, m.max_abs, m.rmse), (1, 0, 0.0));
    assert_eq!(m.psnr_db, f64::INFINITY);
    let flip = flip_map(&reference, &test).unwrap();
    assert_eq!(m.flip_mean, f64::from(flip[0]));
    // A full mask is the unmasked comparison.
    assert_eq!(
        compare_masked(&reference, &test, &[true; 4]).unwrap(),
        compare(&reference, &test).unwrap()
    );
}

#[test]
fn mask_hides_a_wrong_region_from_every_metric_but_not_from_the_rest() {
    // A silhouette-like band of wrong pixels: masked out, the comparison passes the strict
    // bounds; unmasked, it fails them. FLIP near the band still sees it (its filters reach
    // across), so the band is widened by a margin in the mask, as the golden tests do.
    let reference = pattern();
    let mut test = reference.clone();
    for y in 0..64 {
        for x in 30..34 {
            test.put_pixel(x, y, Rgba([255, 0, 255, 255]));
        }
    }
    let mask: Vec<bool> = (0..64 * 64)
        .map(|i| !(20..44).contains(&(i % 64)))
        .collect();
    let masked = compare_masked(&reference, &test, &mask).unwrap();
    assert_eq!(masked.pixels, 40 * 64);
    assert_eq!((masked.max_abs, masked.pct_over_2), (0, 0.0));
    assert_eq!(within(&masked, &strict()), Ok(()), "{masked}");
    assert!(within(&compare(&reference, &test).unwrap(), &strict()).is_err());
}

#[test]
fn alpha_differences_are_ignored() {
    let a = pattern();
    let mut b = a.clone();
    for (i, p) in b.pixels_mut().enumerate() {
        p.0[3] = (i * 7) as u8;
    }
    let m = compare(&a, &b).unwrap();
    assert_eq!((m.max_abs, m.mean_abs, m.flip_mean), (0, 0.0, 0.0));
    assert_eq!(m.psnr_db, f64::INFINITY);
    let heat = diff_heatmap(&a, &b).unwrap();
    assert!(heat.pixels().all(|p| p.0 == [0, 0, 0, 255]));
}

#[test]
fn different_sizes_are_an_error_not_a_comparison() {
    let a = pattern();
    let b = RgbaImage::new(64, 63);
    let expected = MetricsError::SizeMismatch {
        reference: (64, 64),
        test: (64, 63),
    };
    assert_eq!(compare(&a, &b), Err(expected.clone()));
    assert_eq!(
        compare_masked(&a, &b, &[true; 64 * 64]),
        Err(expected.clone())
    );
    assert_eq!(diff_heatmap(&a, &b), Err(expected.clone()));
    assert_eq!(flip_map(&a, &b), Err(expected.clone()));
    assert!(expected.to_string().contains("64×63"), "{expected}");
    let empty = RgbaImage::new(0, 0);
    assert!(matches!(
        compare(&empty, &empty),
        Err(MetricsError::Empty { .. })
    ));
    assert!(matches!(
        compare_masked(&a, &a, &[true; 10]),
        Err(MetricsError::MaskLength { .. })
    ));
}

#[test]
fn flip_rises_monotonically_with_noise_amplitude() {
    let reference = pattern();
    let amplitudes = [0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0];
    let flips: Vec<f64> = amplitudes
        .iter()
        .map(|&a| {
            compare(&reference, &with_noise(&reference, a))
                .unwrap()
                .flip_mean
        })
        .collect();
    assert_eq!(flips[0], 0.0);
    for (pair, amps) in flips.windows(2).zip(amplitudes.windows(2)) {
        assert!(
            pair[1] > pair[0],
            "FLIP {flips:?} not rising at amplitude {}",
            amps[1]
        );
    }
    assert!(flips[7] > 0.1, "{flips:?}");
}

#[test]
fn flip_is_small_for_a_one_unit_change() {
    // FLIP is not exactly blind to 1-unit changes: its colour term is steepest for the smallest
    // differences, so a uniform 1-unit shift of every channel scores about 0.02–0.04 on any
    // content (see docs/metrics.md). Signed rounding noise is largely averaged away by its
    // spatial filters. Both stay an order of magnitude below a visibly wrong image.
    let reference = pattern();
    let wrong = compare(&reference, &offset(&reference, 20))
        .unwrap()
        .flip_mean;
    // Sparse rounding noise, as a renderer that rounds differently shows it (±1 in one channel
    // of every tenth pixel): within the strict golden bounds, FLIP included.
    let mut sparse = reference.clone();
    for (x, y, p) in sparse.enumerate_pixels_mut() {
        let n = noise(x, y, 7);
        if n.abs() < 0.1 {
            let c = (x + y) as usize % 3;
            p.0[c] = if n < 0.0 {
                p.0[c].saturating_sub(1)
            } else {
                p.0[c].saturating_add(1)
            };
        }
    }
    let sparse = compare(&reference, &sparse).unwrap();
    assert_eq!(sparse.max_abs, 1);
    assert!(
        sparse.pct_over_1 == 0.0 && sparse.mean_abs > 0.0,
        "{sparse}"
    );
    assert_eq!(within(&sparse, &strict()), Ok(()), "{sparse}");
    // Dense rounding noise (±1 on about half of all channel values): about 0.013, so a 0.01
    // FLIP bound is only for comparisons whose 1-unit differences are sparse.
    let noisy = compare(&reference, &with_noise(&reference, 1.0)).unwrap();
    assert_eq!(noisy.max_abs, 1);
    assert!(noisy.flip_mean > sparse.flip_mean, "{noisy}");
    let rounding = Tolerance {
        flip_mean: Some(0.02),
        ..strict()
    };
    assert_eq!(within(&noisy, &rounding), Ok(()), "{noisy}");
    for delta in [1, -1] {
        let m = compare(&reference, &offset(&reference, delta)).unwrap();
        assert_eq!((m.max_abs, m.pct_over_1), (1, 0.0));
        // A systematic 1-unit bias: small, but above FLIP's rounding-noise level.
        assert!(
            m.flip_mean < 0.05 && m.flip_mean < wrong / 5.0,
            "{delta}: {m}"
        );
        assert!(m.flip_mean > noisy.flip_mean, "{delta}: {m}");
    }
}

#[test]
fn negative_control_wrong_images_fail_every_strict_bound() {
    let reference = pattern();
    let swapped = {
        let mut out = reference.clone();
        for p in out.pixels_mut() {
            p.0.swap(0, 2);
        }
        out
    };
    let shifted = RgbaImage::from_fn(64, 64, |x, y| *reference.get_pixel(x.saturating_sub(3), y));
    let brighter = offset(&reference, 20);
    for (name, wrong) in [
        ("channels swapped", swapped),
        ("shifted 3 px", shifted),
        ("+20 units", brighter),
    ] {
        let m = compare(&reference, &wrong).unwrap();
        let message = within(&m, &strict()).expect_err(name);
        for bound in ["max_abs", "pct_over_2", "flip_mean", "psnr_db"] {
            assert!(
                message.contains(bound),
                "{name}: {bound} not violated: {message}\n{m}"
            );
        }
        // Each bound separately, too: none of them alone lets the wrong image through.
        assert!(m.max_abs > 2 && m.pct_over_2 > 0.1, "{name}\n{m}");
        assert!(m.flip_mean > 0.01 && m.psnr_db < 40.0, "{name}\n{m}");
        // Even a FLIP bound five times looser, as dense 1-unit differences need, still fails.
        assert!(m.flip_mean > 0.05, "{name}\n{m}");
    }
}

#[test]
fn heatmap_is_black_where_equal_and_visible_where_not() {
    let reference = pattern();
    let mut test = reference.clone();
    // One pixel per difference size, largest channel difference 1, 2, 8, 40.
    let cases = [(1u32, 1u8), (2, 2), (3, 8), (4, 40)];
    for &(x, d) in &cases {
        let p = test.get_pixel_mut(x, 10);
        p.0[1] = p.0[1].saturating_add(d);
        p.0[3] = 0; // alpha plays no part
    }
    let heat = diff_heatmap(&reference, &test).unwrap();
    assert_eq!(heat.dimensions(), (64, 64));
    assert!(heat.pixels().all(|p| p.0[3] == 255));
    for (x, y, p) in heat.enumerate_pixels() {
        let changed = y == 10 && (1..=4).contains(&x);
        assert_eq!(p.0 == [0, 0, 0, 255], !changed, "({x}, {y}): {:?}", p.0);
    }
    let luma = |p: &Rgba<u8>| {
        0.2126 * f64::from(p.0[0]) + 0.7152 * f64::from(p.0[1]) + 0.0722 * f64::from(p.0[2])
    };
    let one = heat.get_pixel(1, 10);
    // A 1-unit difference must be plain to see: a bright channel, not a near-black.
    assert!(
        one.0[..3].iter().any(|&c| c >= 96) && luma(one) >= 40.0,
        "{:?}",
        one.0
    );
    let lumas: Vec<f64> = (1..=4).map(|x| luma(heat.get_pixel(x, 10))).collect();
    assert!(lumas.windows(2).all(|w| w[1] > w[0]), "{lumas:?}");
    // 40 units is past saturation: the brightest colour.
    assert_eq!(heat.get_pixel(4, 10).0[..3], heatmap_color(255));
}
