//! Texture maps in the ground truth: each surface's uv parametrisation exactly as `crate::mesh`
//! tessellates it, the tangent frame, λ from ray differentials, and the normals of bump and
//! normal maps. Sampling itself is `crate::texture::sample`, the one statement of it.
//!
//! Everything about a surface point is in object space; the caller takes vectors to world space
//! (tangents by M, normals by M⁻ᵀ).

use crate::texture::{sample_level, Address, MipChain};
use glam::DVec3;
use std::f64::consts::{PI, TAU};

use super::lighting::normalize_or;
use crate::scene::Filter;

/// A surface point's texture coordinates and what the tangent frame and λ are made from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    pub uv: [f64; 2],
    /// The tangent (+u, image right) and the image-up direction (−v), not normalised: the
    /// frame's T is made from `tangent`, and B = w·(N × T) takes the sign of `up`.
    pub tangent: DVec3,
    pub up: DVec3,
    /// Two vectors spanning the tangent plane and the change of uv along each: a small step
    /// α·span[0] + β·span[1] changes uv by α·uv_per_span[0] + β·uv_per_span[1].
    pub span: [DVec3; 2],
    pub uv_per_span: [[f64; 2]; 2],
}

/// Analytic parametrisations: span = (∂P/∂u, ∂P/∂v), so uv changes by (α, β).
const IDENTITY: [[f64; 2]; 2] = [[1.0, 0.0], [0.0, 1.0]];

/// The azimuth φ ∈ [0, 2π) of (x, z) measured from +X toward −Z, with its cosine and sine.
fn azimuth(x: f64, z: f64) -> (f64, f64, f64) {
    let rho = x.hypot(z);
    if !(rho > 0.0) {
        return (0.0, 1.0, 0.0);
    }
    let phi = (-z).atan2(x).rem_euclid(TAU);
    (phi, x / rho, -z / rho)
}

/// UV sphere: P = r(sin θ cos φ, cos θ, −sin θ sin φ), u = φ/2π, v = θ/π.
pub fn sphere(p: DVec3, radius: f64) -> SurfacePoint {
    let r = radius.max(f64::MIN_POSITIVE);
    let (phi, cp, sp) = azimuth(p.x, p.z);
    let cos_t = (p.y / r).clamp(-1.0, 1.0);
    let sin_t = (p.x.hypot(p.z) / r).min(1.0);
    let theta = cos_t.acos();
    // The mesh's tangent: ∂P/∂φ without its sin θ factor, so it is defined at the poles.
    let tangent = DVec3::new(-sp, 0.0, -cp);
    let dp_du = TAU * r * sin_t * tangent;
    let dp_dv = PI * r * DVec3::new(cos_t * cp, -sin_t, -cos_t * sp);
    SurfacePoint {
        uv: [phi / TAU, theta / PI],
        tangent,
        up: -dp_dv,
        span: [dp_du, dp_dv],
        uv_per_span: IDENTITY,
    }
}

/// Plane at y = 0: u = x/sx + ½ along +X, v = z/sz + ½ along +Z.
pub fn plane(p: DVec3, size: [f64; 2]) -> SurfacePoint {
    let dp_du = DVec3::new(size[0], 0.0, 0.0);
    let dp_dv = DVec3::new(0.0, 0.0, size[1]);
    let safe = |x: f64, s: f64| if s > 0.0 { x / s } else { 0.0 };
    SurfacePoint {
        uv: [safe(p.x, size[0]) + 0.5, safe(p.z, size[1]) + 0.5],
        tangent: DVec3::X,
        up: -DVec3::Z,
        span: [dp_du, dp_dv],
        uv_per_span: IDENTITY,
    }
}

/// The cube's faces as `crate::mesh::cube` builds them: (outward normal, +u direction); image up
/// is N × T and v runs against it: P = (N + (2u − 1)T − (2v − 1)(N × T))·size/2.
const CUBE_FACES: [(DVec3, DVec3); 6] = [
    (DVec3::X, DVec3::NEG_Z),
    (DVec3::NEG_X, DVec3::Z),
    (DVec3::Y, DVec3::X),
    (DVec3::NEG_Y, DVec3::X),
    (DVec3::Z, DVec3::X),
    (DVec3::NEG_Z, DVec3::NEG_X),
];

/// A cube face point; `normal` is the face's outward normal (the hit's).
pub fn cube(p: DVec3, normal: DVec3, size: f64) -> SurfacePoint {
    let h = 0.5 * size;
    let (n, t) = CUBE_FACES
        .iter()
        .copied()
        .max_by(|a, b| a.0.dot(normal).total_cmp(&b.0.dot(normal)))
        .unwrap_or(CUBE_FACES[0]);
    let b = n.cross(t);
    let q = if h > 0.0 { p / h } else { DVec3::ZERO };
    SurfacePoint {
        uv: [(q.dot(t) + 1.0) / 2.0, (1.0 - q.dot(b)) / 2.0],
        tangent: t,
        up: b,
        span: [2.0 * h * t, -2.0 * h * b],
        uv_per_span: IDENTITY,
    }
}

/// Torus: P = ((R + r cos θ) cos φ, r sin θ, −(R + r cos θ) sin φ), u = φ/2π, v = θ/2π.
pub fn torus(p: DVec3, major: f64, minor: f64) -> SurfacePoint {
    let (phi, cp, sp) = azimuth(p.x, p.z);
    let theta = p.y.atan2(p.x.hypot(p.z) - major).rem_euclid(TAU);
    let (st, ct) = theta.sin_cos();
    let tangent = DVec3::new(-sp, 0.0, -cp);
    let dp_du = TAU * (major + minor * ct) * tangent;
    let dp_dv = TAU * minor * DVec3::new(-st * cp, ct, st * sp);
    SurfacePoint {
        uv: [phi / TAU, theta / TAU],
        tangent,
        up: -dp_dv,
        span: [dp_du, dp_dv],
        uv_per_span: IDENTITY,
    }
}

/// A triangle's point from its corners' uvs and tangents (xyz, w) and the barycentric weights,
/// interpolated as the GPU interpolates its vertex attributes (the weights of a ray hit are the
/// perspective-correct ones). `normal` is the interpolated object-space vertex normal; image up
/// is sign(w)·(N × T).
pub fn triangle(
    uvs: [[f64; 2]; 3],
    tangents: [[f64; 4]; 3],
    weights: [f64; 3],
    edges: [DVec3; 2],
    normal: DVec3,
) -> SurfacePoint {
    let mix2 = |k: usize| weights[0] * uvs[0][k] + weights[1] * uvs[1][k] + weights[2] * uvs[2][k];
    let mix4 = |k: usize| {
        weights[0] * tangents[0][k] + weights[1] * tangents[1][k] + weights[2] * tangents[2][k]
    };
    let tangent = DVec3::new(mix4(0), mix4(1), mix4(2));
    let w = if mix4(3) >= 0.0 { 1.0 } else { -1.0 };
    let delta = |i: usize| [uvs[i][0] - uvs[0][0], uvs[i][1] - uvs[0][1]];
    SurfacePoint {
        uv: [mix2(0), mix2(1)],
        tangent,
        up: w * normal.cross(tangent),
        span: edges,
        uv_per_span: [delta(1), delta(2)],
    }
}

/// The uv change from the hit at `p` (on the plane through `p` with normal `plane_normal`) to
/// where the neighbouring pixel's ray `origin + s·neighbour` crosses that tangent plane: Igehy's
/// ray differentials, which is what the GPU's dpdx/dpdy of the interpolated uv measure. A
/// neighbour ray parallel to the plane, or crossing it behind the eye, gives ±∞ (the smallest
/// mip level, as at a grazing angle).
pub fn uv_step(
    origin: DVec3,
    neighbour: DVec3,
    p: DVec3,
    plane_normal: DVec3,
    surface: &SurfacePoint,
) -> [f64; 2] {
    let denominator = plane_normal.dot(neighbour);
    let s = plane_normal.dot(p - origin) / denominator;
    if !s.is_finite() || s <= 0.0 {
        return [f64::INFINITY; 2];
    }
    let step = origin + s * neighbour - p;
    let [a1, a2] = surface.span;
    let (g11, g12, g22) = (a1.dot(a1), a1.dot(a2), a2.dot(a2));
    let (r1, r2) = (a1.dot(step), a2.dot(step));
    let det = g11 * g22 - g12 * g12;
    // Least squares in the span; where the span degenerates (a pole) each axis on its own.
    let (alpha, beta) = if det > 1e-12 * g11 * g22 && det.is_finite() {
        ((g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det)
    } else {
        let along = |r: f64, g: f64| if g > 0.0 { r / g } else { 0.0 };
        (along(r1, g11), along(r2, g22))
    };
    let [j1, j2] = surface.uv_per_span;
    let du = [alpha * j1[0] + beta * j2[0], alpha * j1[1] + beta * j2[1]];
    du.map(|x| if x.is_nan() { 0.0 } else { x })
}

/// An orthonormal tangent frame (world space): T, B = w·(N × T), N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentFrame {
    pub t: DVec3,
    pub b: DVec3,
    pub n: DVec3,
}

/// Below this length (after Gram–Schmidt) a tangent has no direction: no frame, no mapping.
pub const MIN_TANGENT_LENGTH: f64 = 1e-9;

/// Gram–Schmidt of `tangent` against the unit normal `n`, and B = w·(N × T) with w the sign
/// that makes B point along `up` (w = 1 when `up` says nothing). `None` when the tangent is
/// (nearly) parallel to the normal or not finite: the caller keeps the unmapped normal.
pub fn tangent_frame(n: DVec3, tangent: DVec3, up: DVec3) -> Option<TangentFrame> {
    let t = tangent - n * n.dot(tangent);
    let len = t.length();
    if !(len >= MIN_TANGENT_LENGTH) || !len.is_finite() {
        return None;
    }
    let t = t / len;
    let b = n.cross(t);
    let w = if b.dot(up) < 0.0 { -1.0 } else { 1.0 };
    Some(TangentFrame { t, b: w * b, n })
}

/// A bump map's height gradient at `uv`: central differences one texel apart on level 0 with
/// the texture's filter (bilinear by default), repeat, red channel —
/// h_u = (h(uv + (1/W, 0)) − h(uv − (1/W, 0)))/2 and h_v = (h(uv − (0, 1/H)) − h(uv + (0, 1/H)))/2
/// (image up is −v).
pub fn bump_gradient(chain: &MipChain, filter: Filter, uv: [f64; 2]) -> [f64; 2] {
    let Some(level) = chain.levels.first() else {
        return [0.0; 2];
    };
    let (du, dv) = (
        1.0 / f64::from(level.width.max(1)),
        1.0 / f64::from(level.height.max(1)),
    );
    let h =
        |u: f64, v: f64| sample_level(level, chain.space, filter, [Address::Repeat; 2], [u, v])[0];
    let [u, v] = uv;
    [
        (h(u + du, v) - h(u - du, v)) / 2.0,
        (h(u, v - dv) - h(u, v + dv)) / 2.0,
    ]
}

/// The bump-mapped normal n' = normalize(T·(−s·h_u) + B·(−s·h_v) + N); N if that degenerates.
pub fn bump_normal(frame: &TangentFrame, gradient: [f64; 2], scale: f64) -> DVec3 {
    let n = frame.t * (-scale * gradient[0]) + frame.b * (-scale * gradient[1]) + frame.n;
    normalize_or(n, frame.n)
}

/// The normal-mapped normal from a sampled (linear) rgb: N_ts = 2·rgb − 1, its x and y scaled
/// by `xy_scale` (glTF's normalTexture.scale; 1 otherwise), n' = normalize(T·x + B·y + N·z);
/// N if that degenerates.
pub fn normal_map_normal(frame: &TangentFrame, rgb: [f64; 3], xy_scale: f64) -> DVec3 {
    let [x, y, z] = rgb.map(|c| 2.0 * c - 1.0);
    let n = frame.t * (x * xy_scale) + frame.b * (y * xy_scale) + frame.n * z;
    normalize_or(n, frame.n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh;

    /// Each analytic parametrisation against the tessellated mesh's vertices: same uv, same
    /// tangent, and `up` on the side of B = w·(N × T) that the mesh's handedness gives.
    #[test]
    fn parametrisations_match_the_meshes() {
        type Parametrisation = Box<dyn Fn(DVec3, DVec3) -> SurfacePoint>;
        let cases: Vec<(mesh::MeshData, Parametrisation)> = vec![
            (mesh::sphere(1.5, 16, 8), Box::new(|p, _| sphere(p, 1.5))),
            (
                mesh::plane([3.0, 2.0], 4),
                Box::new(|p, _| plane(p, [3.0, 2.0])),
            ),
            (mesh::cube(2.0), Box::new(|p, n| cube(p, n, 2.0))),
            (
                mesh::torus(1.0, 0.3, 16, 8),
                Box::new(|p, _| torus(p, 1.0, 0.3)),
            ),
        ];
        for (k, (m, point)) in cases.iter().enumerate() {
            for i in 0..m.positions.len() {
                let p = DVec3::from(m.positions[i].map(f64::from));
                let n = DVec3::from(m.normals[i].map(f64::from));
                let uv = m.uvs[i].map(f64::from);
                let t = m.tangents[i];
                let s = point(p, n);
                // The seam column (u = 1) and the poles (any u) are the same points as u = 0.
                let du = (s.uv[0] - uv[0]).rem_euclid(1.0);
                let pole = n.y.abs() > 1.0 - 1e-6 && k == 0;
                assert!(
                    pole || du.min(1.0 - du) < 1e-5,
                    "case {k} vertex {i}: {:?} vs {uv:?}",
                    s.uv
                );
                assert!(
                    (s.uv[1] - uv[1]).abs() < 1e-5 || (k == 3 && (s.uv[1] - uv[1]).abs() > 0.99),
                    "case {k} vertex {i}: {:?} vs {uv:?}",
                    s.uv
                );
                let tv = DVec3::new(t[0].into(), t[1].into(), t[2].into());
                assert!(
                    pole || (s.tangent.normalize() - tv).length() < 1e-5,
                    "case {k} vertex {i}"
                );
                let b = f64::from(t[3]) * n.cross(tv);
                if !pole {
                    assert!(b.dot(s.up) > 0.0, "case {k} vertex {i}: handedness");
                }
            }
        }
    }

    #[test]
    fn uv_steps_on_a_plane_seen_head_on() {
        // Looking down at the plane from y = 2: a neighbour ray one unit to the right at depth 1
        // crosses y = 0 two units to the right, which is 2/sx in u.
        let s = plane(DVec3::ZERO, [4.0, 4.0]);
        let down = DVec3::new(0.0, -1.0, 0.0);
        let step = uv_step(
            DVec3::new(0.0, 2.0, 0.0),
            down + DVec3::X,
            DVec3::ZERO,
            DVec3::Y,
            &s,
        );
        assert!(
            (step[0] - 0.5).abs() < 1e-15 && step[1].abs() < 1e-15,
            "{step:?}"
        );
        // Parallel to the plane: infinite.
        let flat = uv_step(
            DVec3::new(0.0, 2.0, 0.0),
            DVec3::X,
            DVec3::ZERO,
            DVec3::Y,
            &s,
        );
        assert!(flat[0].is_infinite());
    }

    #[test]
    fn frames_are_orthonormal_and_follow_up() {
        let f = tangent_frame(DVec3::Y, DVec3::new(1.0, 0.3, 0.0), -DVec3::Z).unwrap();
        assert!((f.t - DVec3::X).length() < 1e-15);
        assert!((f.b + DVec3::Z).length() < 1e-15, "{:?}", f.b);
        let mirrored = tangent_frame(DVec3::Y, DVec3::X, DVec3::Z).unwrap();
        assert!((mirrored.b - DVec3::Z).length() < 1e-15);
        assert!(tangent_frame(DVec3::Y, DVec3::Y, DVec3::Z).is_none());
        assert!(tangent_frame(DVec3::Y, DVec3::NAN, DVec3::Z).is_none());
    }

    #[test]
    fn flat_maps_leave_the_normal_alone() {
        let f = tangent_frame(DVec3::Z, DVec3::X, DVec3::Y).unwrap();
        assert_eq!(bump_normal(&f, [0.0, 0.0], 3.0), DVec3::Z);
        let n = normal_map_normal(&f, [0.5, 0.5, 1.0], 1.0);
        assert!((n - DVec3::Z).length() < 1e-15);
        // +x in tangent space (red high) leans toward T.
        let n = normal_map_normal(&f, [1.0, 0.5, 0.5], 1.0);
        assert!((n - DVec3::X).length() < 1e-15);
        // A rising height along u tilts the normal against T.
        assert!(bump_normal(&f, [0.1, 0.0], 1.0).x < 0.0);
        assert!(normal_map_normal(&f, [0.5, 0.5, 0.0], 1.0).is_finite());
    }
}
