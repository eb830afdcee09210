//! Colour encodings: the sRGB transfer function (IEC 61966-2-1) and 8-bit quantisation.
//! The WGSL shaders state the same function for the GPU; this is the f64 statement.

/// Linear → sRGB-encoded, for a value already clamped to [0, 1].
pub fn srgb_encode(linear: f64) -> f64 {
    if linear <= 0.003_130_8 {
        12.92 * linear
    } else if linear >= 1.0 {
        // 1.055 · 1 − 0.055 rounds to 0.9999999999999999 in f64: say 1 exactly.
        1.0
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

/// sRGB-encoded → linear.
pub fn srgb_decode(encoded: f64) -> f64 {
    if encoded <= 0.040_45 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

/// A [0, 1] value to an 8-bit unorm, rounding to nearest as the GPU's unorm conversion does.
/// NaN maps to 0 so that no guard failure elsewhere can produce an undefined byte.
pub fn to_unorm8(v: f64) -> u8 {
    if v.is_nan() {
        return 0;
    }
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_and_hits_known_values() {
        for i in 0..=255 {
            let e = i as f64 / 255.0;
            assert!((srgb_encode(srgb_decode(e)) - e).abs() < 1e-12, "{i}");
        }
        // 0.5 linear is 188 in 8-bit sRGB (0.7354), the textbook value.
        assert_eq!(to_unorm8(srgb_encode(0.5)), 188);
        assert_eq!(to_unorm8(srgb_encode(0.0)), 0);
        assert_eq!(to_unorm8(srgb_encode(1.0)), 255);
    }
}
