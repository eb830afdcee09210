//! The built-in textures, generated in code: deterministic (integer hashing, no randomness, no
//! files), and generated once per process (`OnceLock`). `docs/textures.md` describes each.
//!
//! | name | size | space |
//! |---|---|---|
//! | `checker` | 256×256, 8×8 squares of 32 texels | sRGB |
//! | `bricks` | 256×256, 4 bricks of 64×32 a row, 8 rows, 4-texel mortar | sRGB |
//! | `bricks-height` | 256×256, the height of `bricks` | linear |
//! | `bricks-normal` | 256×256, the normal map of `bricks-height` (bump_scale 1) | linear |
//! | `environment` | 512×256 equirect sky | sRGB |
//! | `environment-sphere` | 256×256 sphere map of the same sky | sRGB |

use super::Level;
use crate::color::{srgb_encode, to_unorm8};
use std::f64::consts::{PI, TAU};
use std::sync::OnceLock;

pub const CHECKER_SIZE: u32 = 256;
/// Texels per checker square (8×8 squares).
pub const CHECKER_SQUARE: u32 = 32;
/// The checker's two colours (sRGB bytes): the top-left square is `CHECKER_LIGHT`.
pub const CHECKER_LIGHT: [u8; 4] = [235, 225, 200, 255];
pub const CHECKER_DARK: [u8; 4] = [40, 50, 70, 255];

pub const BRICKS_SIZE: u32 = 256;
/// One brick with its share of mortar: 64 texels wide, 32 high; odd rows are offset by 32.
pub const BRICK_WIDTH: u32 = 64;
pub const BRICK_HEIGHT: u32 = 32;
/// Mortar on each side of a brick (so the lines are twice this wide).
pub const MORTAR_HALF_WIDTH: f64 = 2.0;
/// The width of the bevel from mortar up to the brick's face, in texels.
pub const BEVEL_WIDTH: f64 = 3.0;
/// Heights (before 8-bit rounding): mortar, and a brick's flat face (± a little roughness).
pub const MORTAR_HEIGHT: f64 = 0.05;
pub const FACE_HEIGHT: f64 = 0.9;
pub const FACE_ROUGHNESS: f64 = 0.03;

pub const ENVIRONMENT_SIZE: [u32; 2] = [512, 256];
pub const ENVIRONMENT_SPHERE_SIZE: u32 = 256;

/// The sun's direction in the built-in sky (world space, unit, toward the sun): up 35°, toward
/// +X and +Z (behind and to the right of a default camera, so a mirror ball shows it).
pub const SUN_DIRECTION: [f64; 3] = [
    0.579_227_965_339_569_1,
    0.573_576_436_351_046,
    0.579_227_965_339_569_1,
];
/// The sun disc's angular radius, in degrees.
pub const SUN_RADIUS_DEG: f64 = 2.5;

/// A built-in texture by name (the part after `builtin:`), `None` for an unknown name.
pub fn builtin(name: &str) -> Option<Level> {
    builtin_ref(name).cloned()
}

/// The cached built-in, without copying it.
pub fn builtin_ref(name: &str) -> Option<&'static Level> {
    static CHECKER: OnceLock<Level> = OnceLock::new();
    static BRICKS: OnceLock<Level> = OnceLock::new();
    static BRICKS_HEIGHT: OnceLock<Level> = OnceLock::new();
    static BRICKS_NORMAL: OnceLock<Level> = OnceLock::new();
    static ENVIRONMENT: OnceLock<Level> = OnceLock::new();
    static ENVIRONMENT_SPHERE: OnceLock<Level> = OnceLock::new();
    Some(match name {
        "checker" => CHECKER.get_or_init(checker),
        "bricks" => BRICKS.get_or_init(bricks),
        "bricks-height" => BRICKS_HEIGHT.get_or_init(bricks_height),
        "bricks-normal" => BRICKS_NORMAL
            .get_or_init(|| normal_map_from_height(BRICKS_HEIGHT.get_or_init(bricks_height))),
        "environment" => ENVIRONMENT.get_or_init(environment),
        "environment-sphere" => ENVIRONMENT_SPHERE.get_or_init(environment_sphere),
        _ => return None,
    })
}

fn generate(width: u32, height: u32, mut texel: impl FnMut(u32, u32) -> [u8; 4]) -> Level {
    let mut texels = Vec::with_capacity(width as usize * height as usize);
    for y in 0..height {
        for x in 0..width {
            texels.push(texel(x, y));
        }
    }
    Level {
        width,
        height,
        texels,
    }
}

fn checker() -> Level {
    generate(CHECKER_SIZE, CHECKER_SIZE, |x, y| {
        if (x / CHECKER_SQUARE + y / CHECKER_SQUARE) % 2 == 0 {
            CHECKER_LIGHT
        } else {
            CHECKER_DARK
        }
    })
}

/// A 32-bit integer hash (the "lowbias32" finaliser), for deterministic variation.
fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// A deterministic value in [0, 1) from up to three integers.
fn noise(a: u32, b: u32, c: u32) -> f64 {
    let h = hash(a ^ hash(b.wrapping_add(0x9e37_79b9) ^ hash(c.wrapping_add(0x85eb_ca6b))));
    f64::from(h) / 4_294_967_296.0
}

/// Where texel (x, y) of the brick pattern lies: the brick's id (row, column) and the distance
/// from the texel's centre to the edge of that brick's face, in texels (negative in mortar).
fn brick_at(x: u32, y: u32) -> ((u32, u32), f64) {
    let row = y / BRICK_HEIGHT;
    let offset = (row % 2) * (BRICK_WIDTH / 2);
    let shifted = (x + offset) % BRICKS_SIZE;
    let column = shifted / BRICK_WIDTH;
    let cx = f64::from(shifted % BRICK_WIDTH) + 0.5;
    let cy = f64::from(y % BRICK_HEIGHT) + 0.5;
    let (w, h) = (f64::from(BRICK_WIDTH), f64::from(BRICK_HEIGHT));
    let m = MORTAR_HALF_WIDTH;
    let d = (cx - m).min(w - m - cx).min(cy - m).min(h - m - cy);
    ((row, column), d)
}

/// The brick height field before quantisation, in [0, 1].
fn brick_height(x: u32, y: u32) -> f64 {
    let (_, d) = brick_at(x, y);
    if d < 0.0 {
        return MORTAR_HEIGHT;
    }
    let ramp = (d / BEVEL_WIDTH).min(1.0);
    let rough = FACE_ROUGHNESS * (noise(x, y, 7) - 0.5) * ramp;
    (MORTAR_HEIGHT + (FACE_HEIGHT - MORTAR_HEIGHT) * ramp + rough).clamp(0.0, 1.0)
}

fn bricks() -> Level {
    generate(BRICKS_SIZE, BRICKS_SIZE, |x, y| {
        let ((row, column), d) = brick_at(x, y);
        let grain = noise(x, y, 1) - 0.5;
        let linear: [f64; 3] = if d < 0.0 {
            let g = 0.36 + 0.04 * grain;
            [g, g * 0.97, g * 0.9]
        } else {
            // Each brick its own shade of red-brown; the bevel a little darker.
            let tone = noise(row, column, 3);
            let base = [
                0.30 + 0.12 * tone,
                0.075 + 0.04 * noise(row, column, 4),
                0.04 + 0.02 * tone,
            ];
            let edge = 0.75 + 0.25 * (d / BEVEL_WIDTH).min(1.0);
            base.map(|c| c * edge * (1.0 + 0.15 * grain))
        };
        let [r, g, b] = linear.map(|c| to_unorm8(srgb_encode(c.clamp(0.0, 1.0))));
        [r, g, b, 255]
    })
}

fn bricks_height() -> Level {
    generate(BRICKS_SIZE, BRICKS_SIZE, |x, y| {
        let h = to_unorm8(brick_height(x, y));
        [h, h, h, 255]
    })
}

/// The normal map of a height field (its red channel, linear, /255) by the spec's bump rule with
/// s = 1, wrapping at the edges: h_u = (h(x+1, y) − h(x−1, y))/2, h_v = (h(x, y−1) − h(x, y+1))/2,
/// N = normalize(−h_u, −h_v, 1), rgb = round((N + 1)/2 · 255). A normal map made so lights like
/// the height field as a bump map with `bump_scale` 1.
pub fn normal_map_from_height(height: &Level) -> Level {
    let (w, h) = (height.width.max(1), height.height.max(1));
    let at = |x: i64, y: i64| {
        let (x, y) = (
            x.rem_euclid(i64::from(w)) as u32,
            y.rem_euclid(i64::from(h)) as u32,
        );
        f64::from(height.texel(x, y)[0]) / 255.0
    };
    generate(height.width, height.height, |x, y| {
        let (x, y) = (i64::from(x), i64::from(y));
        let h_u = (at(x + 1, y) - at(x - 1, y)) / 2.0;
        let h_v = (at(x, y - 1) - at(x, y + 1)) / 2.0;
        let n = [-h_u, -h_v, 1.0];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let [r, g, b] = n.map(|c| to_unorm8((c / len + 1.0) / 2.0));
        [r, g, b, 255]
    })
}

/// The built-in sky's linear radiance in the world direction `dir` (any length; a zero one
/// counts as the horizon ahead, −Z). Above the horizon a gradient from a pale horizon to a deep
/// blue zenith, with the sun a hard-edged disc; below it, ground from earthy brown at the
/// horizon darkening toward the nadir. The horizon (y = 0) is a sharp edge.
pub fn sky_radiance(dir: [f64; 3]) -> [f64; 3] {
    let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
    let d = if len.is_finite() && len > 1e-12 {
        dir.map(|c| c / len)
    } else {
        [0.0, 0.0, -1.0]
    };
    let y = d[1];
    if y >= 0.0 {
        let cos_sun = d[0] * SUN_DIRECTION[0] + d[1] * SUN_DIRECTION[1] + d[2] * SUN_DIRECTION[2];
        if cos_sun >= SUN_RADIUS_DEG.to_radians().cos() {
            return [1.0, 0.97, 0.88];
        }
        let horizon = [0.70, 0.80, 0.95];
        let zenith = [0.06, 0.16, 0.50];
        let t = y.sqrt();
        std::array::from_fn(|k| horizon[k] + (zenith[k] - horizon[k]) * t)
    } else {
        let horizon = [0.20, 0.15, 0.09];
        let nadir = [0.05, 0.04, 0.03];
        let t = (-y).sqrt();
        std::array::from_fn(|k| horizon[k] + (nadir[k] - horizon[k]) * t)
    }
}

fn encode_sky(dir: [f64; 3]) -> [u8; 4] {
    let [r, g, b] = sky_radiance(dir).map(|c| to_unorm8(srgb_encode(c.clamp(0.0, 1.0))));
    [r, g, b, 255]
}

/// The equirect sky: texel (i, j) holds the sky in the direction of its centre
/// u = (i + ½)/W, v = (j + ½)/H under u = 0.5 + atan2(x, −z)/2π, v = acos(y)/π.
fn environment() -> Level {
    let [w, h] = ENVIRONMENT_SIZE;
    generate(w, h, |i, j| {
        let u = (f64::from(i) + 0.5) / f64::from(w);
        let v = (f64::from(j) + 0.5) / f64::from(h);
        let theta = v * PI;
        let azimuth = (u - 0.5) * TAU;
        let dir = [
            theta.sin() * azimuth.sin(),
            theta.cos(),
            -theta.sin() * azimuth.cos(),
        ];
        encode_sky(dir)
    })
}

/// The sphere map of the same sky, for a view looking down −Z with +Y up (view = world): texel
/// centre (u, v) is the point (x, y) = (2u − 1, 1 − 2v) of a mirror ball, its normal
/// n = (x, y, √(1 − x² − y²)), and it reflects R = 2 n_z n − (0, 0, 1) — the inverse of the
/// sphere formula. Texels outside the ball take its rim (R = −Z).
fn environment_sphere() -> Level {
    let size = ENVIRONMENT_SPHERE_SIZE;
    generate(size, size, |i, j| {
        let x = 2.0 * (f64::from(i) + 0.5) / f64::from(size) - 1.0;
        let y = 1.0 - 2.0 * (f64::from(j) + 0.5) / f64::from(size);
        let r2 = x * x + y * y;
        let (nx, ny, nz) = if r2 >= 1.0 {
            let r = r2.sqrt();
            (x / r, y / r, 0.0)
        } else {
            (x, y, (1.0 - r2).sqrt())
        };
        encode_sky([2.0 * nz * nx, 2.0 * nz * ny, 2.0 * nz * nz - 1.0])
    })
}
