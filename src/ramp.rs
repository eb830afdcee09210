//! The heatmap's colour ramp: the colour of a difference of `d` 8-bit units. Apart from the
//! metrics (which are native-only) so that the browser draws the heatmap's legend with the very
//! function the server draws the heatmap with (`metrics::diff_heatmap`).

use crate::color::to_unorm8;

/// Differences of this many 8-bit units or more all get the brightest colour.
pub const HEATMAP_SATURATION: u8 = 32;

/// Where a 1-unit difference sits on the magma ramp: far enough from its near-black start to be
/// seen at a glance (about sRGB (100, 26, 128)).
const RAMP_START: f64 = 0.30;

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
pub fn magma(t: f64) -> [u8; 3] {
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
