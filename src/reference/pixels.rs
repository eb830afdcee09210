//! The reference's pixel utilities other modules use: where a pixel is sampled (the MSAA
//! pattern), the resolve of its samples, encoding and quantising, the linear image, and the
//! silhouette mask that tells the pixels away from every edge.

use crate::color::{srgb_encode, to_unorm8};
use crate::scene::Encoding;
use glam::DVec3;

/// The 4× MSAA sample positions (the standard D3D/Vulkan/WebGPU pattern), as offsets from the
/// pixel's top-left corner in pixels, y growing downward.
pub const MSAA4_SAMPLE_POSITIONS: [[f64; 2]; 4] = [
    [0.375, 0.125],
    [0.875, 0.375],
    [0.125, 0.625],
    [0.625, 0.875],
];

/// Where the reference samples each pixel, as offsets from its top-left corner: the centre, or
/// with `render.msaa` 4 the [`MSAA4_SAMPLE_POSITIONS`].
pub fn sample_offsets(msaa: u32) -> &'static [[f64; 2]] {
    if msaa == 4 {
        &MSAA4_SAMPLE_POSITIONS
    } else {
        &[[0.5, 0.5]]
    }
}

/// The contract's resolve of a pixel's samples (linear RGB, each clamped to [0, 1]): their
/// average, as an sRGB or float target resolves; only the average is encoded. One sample is
/// itself.
pub fn resolve(samples: impl ExactSizeIterator<Item = [f64; 3]>) -> [f64; 3] {
    let count = samples.len().max(1) as f64;
    let mut sum = DVec3::ZERO;
    for rgb in samples {
        sum += DVec3::from(rgb).clamp(DVec3::ZERO, DVec3::ONE);
    }
    (sum / count).to_array()
}

/// A resolved linear pixel as the reference image's 8-bit RGB.
pub fn encode_pixel(linear: [f64; 3], encoding: Encoding) -> [u8; 3] {
    linear.map(|c| to_unorm8(encode_channel(c, encoding)))
}

/// The reference before encoding: per pixel (row-major, row 0 the top) the linear RGB of the
/// equation at the pixel centre, clamped to [0, 1], and the index (into `scene.objects`) of the
/// object seen there, `None` for the background. Multisampling is not applied here: only
/// [`render`] resolves 4× MSAA (the samples' clamped linear values averaged, then encoded).
#[derive(Clone, Debug, PartialEq)]
pub struct LinearImage {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[f64; 3]>,
    pub ids: Vec<Option<u32>>,
}

impl LinearImage {
    pub fn rgb_at(&self, x: u32, y: u32) -> [f64; 3] {
        self.rgb[(y * self.width + x) as usize]
    }

    pub fn id_at(&self, x: u32, y: u32) -> Option<u32> {
        self.ids[(y * self.width + x) as usize]
    }

    /// Encodes and quantises, exactly as [`render`] does for a single-sampled scene.
    pub fn encode(&self, encoding: Encoding) -> image::RgbaImage {
        let mut out = image::RgbaImage::new(self.width, self.height);
        for (pixel, rgb) in out.pixels_mut().zip(&self.rgb) {
            let [r, g, b] = rgb.map(|c| to_unorm8(encode_channel(c, encoding)));
            *pixel = image::Rgba([r, g, b, 255]);
        }
        out
    }
}

/// A linear channel value to the output encoding, clamped to [0, 1] first (not yet quantised).
pub fn encode_channel(linear: f64, encoding: Encoding) -> f64 {
    let c = linear.clamp(0.0, 1.0);
    match encoding {
        Encoding::Srgb => srgb_encode(c),
        Encoding::Linear => c,
    }
}

/// For each pixel of a `width × height` id image (as [`LinearImage::ids`]), whether it is away
/// from every silhouette: `true` when every pixel within `radius` (the (2r+1)² square around it,
/// clipped to the image) shows the same object (or the background) as it does. Tests compare the
/// GPU's tessellated meshes with the exact geometry only where this is true. If `ids` does not
/// hold `width × height` entries, nothing is marked away.
pub fn silhouette_mask(ids: &[Option<u32>], width: u32, height: u32, radius: u32) -> Vec<bool> {
    let (w, h) = (width as usize, height as usize);
    if ids.len() != w * h {
        return vec![false; ids.len()];
    }
    let r = radius as usize;
    let key = |id: Option<u32>| id.map_or(u64::MAX, u64::from);
    // Separable window min and max: a pixel is away iff its window's min equals its max.
    let mut row_min = vec![0u64; w * h];
    let mut row_max = vec![0u64; w * h];
    for y in 0..h {
        for x in 0..w {
            let (lo, hi) = (x.saturating_sub(r), (x + r).min(w - 1));
            let window = ids[y * w + lo..=y * w + hi].iter().map(|&id| key(id));
            row_min[y * w + x] = window.clone().min().unwrap_or(u64::MAX);
            row_max[y * w + x] = window.max().unwrap_or(0);
        }
    }
    let mut away = vec![false; w * h];
    for y in 0..h {
        let (lo, hi) = (y.saturating_sub(r), (y + r).min(h - 1));
        for x in 0..w {
            let min = (lo..=hi).map(|yy| row_min[yy * w + x]).min();
            let max = (lo..=hi).map(|yy| row_max[yy * w + x]).max();
            away[y * w + x] = min == max;
        }
    }
    away
}
