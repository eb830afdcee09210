//! The one Rust statement of texture sampling and of the environment projections. The WGSL
//! states the same rules; `docs/textures.md` lists them.
//!
//! - Texel centres are at ((i + 0.5)/W, (j + 0.5)/H); row 0 is v = 0 (the image's top).
//! - sRGB texels are decoded to linear light *before* filtering (the GPU's `*Srgb` formats).
//! - [`Filter::Linear`]: bilinear within a level; with several levels, trilinear between
//!   ⌊λ⌋ and ⌊λ⌋ + 1 weighted by fract(λ), λ clamped to [0, levels − 1].
//! - [`Filter::Nearest`]: the texel containing the point, and the nearest level, with ties
//!   going down (level = ⌈λ + ½⌉ − 1, as Vulkan states it).
//! - λ ≤ 0 is magnification: level 0.

use super::{Address, ColorSpace, Level, MipChain};
use crate::color::srgb_decode;
use crate::scene::{Filter, Projection};
use glam::DVec3;
use std::f64::consts::{PI, TAU};
use std::sync::OnceLock;

/// The level of detail λ = log2(ρ), ρ = max(|duv_dx ⊙ size|, |duv_dy ⊙ size|) (the GL spec's
/// scale factor, without its optional approximations): `duv_dx` is the change of uv from one
/// pixel to the next along x, `duv_dy` along y, and `size` = (width, height) of level 0.
///
/// ρ = 0 (or derivatives that are all NaN) gives −∞: magnification, level 0. An infinite
/// derivative (a grazing ray) gives +∞: the smallest level.
pub fn lod(duv_dx: [f64; 2], duv_dy: [f64; 2], width: u32, height: u32) -> f64 {
    let size = [f64::from(width.max(1)), f64::from(height.max(1))];
    let scaled = |d: [f64; 2]| (d[0] * size[0]).hypot(d[1] * size[1]);
    // f64::max ignores a NaN operand, so one bad derivative does not poison the other.
    let rho = scaled(duv_dx).max(scaled(duv_dy));
    if rho > 0.0 {
        rho.log2()
    } else {
        f64::NEG_INFINITY
    }
}

/// The 256 sRGB-encoded byte values decoded to linear light.
fn srgb_table() -> &'static [f64; 256] {
    static TABLE: OnceLock<[f64; 256]> = OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| srgb_decode(i as f64 / 255.0)))
}

/// A texel in linear light: sRGB colour channels decoded, linear data divided by 255. Alpha is
/// always linear.
pub fn texel_linear(texel: [u8; 4], space: ColorSpace) -> [f64; 4] {
    let [r, g, b, a] = texel;
    let alpha = f64::from(a) / 255.0;
    match space {
        ColorSpace::Srgb => {
            let t = srgb_table();
            [t[r as usize], t[g as usize], t[b as usize], alpha]
        }
        ColorSpace::Linear => [
            f64::from(r) / 255.0,
            f64::from(g) / 255.0,
            f64::from(b) / 255.0,
            alpha,
        ],
    }
}

/// An integer texel coordinate addressed into 0..n.
fn address_index(i: i64, n: u32, mode: Address) -> u32 {
    let n = i64::from(n.max(1));
    let i = match mode {
        Address::Repeat => i.rem_euclid(n),
        Address::ClampToEdge => i.clamp(0, n - 1),
    };
    i as u32
}

/// A texture coordinate made safe: NaN and ±∞ become 0; with repeat, only the fractional part
/// matters, so it is taken first (large coordinates keep their precision).
fn prepare_coordinate(c: f64, mode: Address) -> f64 {
    if !c.is_finite() {
        return 0.0;
    }
    match mode {
        Address::Repeat => c - c.floor(),
        Address::ClampToEdge => c,
    }
}

/// Samples one level with `filter` (bilinear, or the nearest texel) at `uv`, in linear light.
/// An empty or inconsistent level samples as transparent black.
pub fn sample_level(
    level: &Level,
    space: ColorSpace,
    filter: Filter,
    address: [Address; 2],
    uv: [f64; 2],
) -> [f64; 4] {
    let (w, h) = (level.width, level.height);
    if w == 0 || h == 0 || level.texels.len() != w as usize * h as usize {
        return [0.0; 4];
    }
    let u = prepare_coordinate(uv[0], address[0]) * f64::from(w);
    let v = prepare_coordinate(uv[1], address[1]) * f64::from(h);
    let fetch = |x: i64, y: i64| {
        let (x, y) = (
            address_index(x, w, address[0]),
            address_index(y, h, address[1]),
        );
        texel_linear(level.texel(x, y), space)
    };
    match filter {
        Filter::Nearest => fetch(u.floor() as i64, v.floor() as i64),
        Filter::Linear => {
            let (x, y) = (u - 0.5, v - 0.5);
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            let (i, j) = (x0 as i64, y0 as i64);
            let top = lerp4(fetch(i, j), fetch(i + 1, j), fx);
            let bottom = lerp4(fetch(i, j + 1), fetch(i + 1, j + 1), fx);
            lerp4(top, bottom, fy)
        }
    }
}

fn lerp4(a: [f64; 4], b: [f64; 4], t: f64) -> [f64; 4] {
    if t == 0.0 {
        return a;
    }
    std::array::from_fn(|k| (1.0 - t) * a[k] + t * b[k])
}

/// Samples a chain at `uv` and level of detail `lod` (see [`lod`]), in linear light: the rules
/// of this module's documentation. A NaN `lod` counts as 0.
pub fn sample(
    chain: &MipChain,
    filter: Filter,
    address: [Address; 2],
    uv: [f64; 2],
    lod: f64,
) -> [f64; 4] {
    let Some(last) = chain.levels.len().checked_sub(1) else {
        return [0.0; 4];
    };
    let lod = if lod.is_nan() { 0.0 } else { lod };
    let at = |i: usize| sample_level(&chain.levels[i], chain.space, filter, address, uv);
    match filter {
        Filter::Linear => {
            let lambda = lod.clamp(0.0, last as f64);
            let base = lambda.floor();
            let t = lambda - base;
            let i = base as usize;
            if t == 0.0 || i >= last {
                at(i.min(last))
            } else {
                lerp4(at(i), at(i + 1), t)
            }
        }
        Filter::Nearest => {
            // ⌈λ + ½⌉ − 1: λ = 0.5 is level 0, λ = 0.5 + ε is level 1.
            let level = ((lod + 0.5).ceil() - 1.0).clamp(0.0, last as f64);
            at(level as usize)
        }
    }
}

/// A direction shorter than this has none: it is taken as −Z (straight ahead of a default view).
const MIN_DIRECTION_LENGTH: f64 = 1e-12;

/// The texture coordinates of the world direction `r_world` (any length) in an environment map.
///
/// - equirect (world space, +Y up): u = 0.5 + atan2(R.x, −R.z)/(2π), v = acos(R.y)/π, so −Z is
///   the centre of the image, +X three quarters across, +Y the top row.
/// - sphere (view space, the viewer looking down −Z): R_v = world_to_view · R, then
///   m = 2·sqrt(R.x² + R.y² + (R.z + 1)²), u = R.x/m + 0.5, v = 0.5 − R.y/m. R_v = −Z
///   (m = 0) is the whole rim of the map; it gives the rim point (1, 0.5).
///
/// A zero or non-finite direction counts as −Z.
pub fn env_direction_to_uv(
    r_world: [f64; 3],
    projection: Projection,
    world_to_view: glam::DMat3,
) -> [f64; 2] {
    let unit = |r: DVec3| {
        let len = r.length();
        if len.is_finite() && len >= MIN_DIRECTION_LENGTH {
            r / len
        } else {
            -DVec3::Z
        }
    };
    let r = unit(DVec3::from(r_world));
    match projection {
        Projection::Equirect => [
            0.5 + r.x.atan2(-r.z) / TAU,
            r.y.clamp(-1.0, 1.0).acos() / PI,
        ],
        Projection::Sphere => {
            let r = unit(world_to_view * r);
            let m = 2.0 * (r.x * r.x + r.y * r.y + (r.z + 1.0) * (r.z + 1.0)).sqrt();
            if !(m > MIN_SPHERE_MAP_M) {
                return [1.0, 0.5];
            }
            [r.x / m + 0.5, 0.5 - r.y / m]
        }
    }
}

/// Below this m the sphere-map formula divides by (nearly) zero: R is (nearly) −Z in view space.
const MIN_SPHERE_MAP_M: f64 = 1e-9;
