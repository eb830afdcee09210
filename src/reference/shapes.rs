//! Exact ray–surface intersection for the analytic primitives, in object space, in f64.
//!
//! Every function takes a ray `origin + t·dir` (not normalised: `t` is the camera's view depth,
//! kept through the object transform) and an acceptance test, and returns the nearest root that
//! the test accepts — not merely the nearest root — so that a root clipped by the near plane or
//! culled as a back face lets the one behind it through, as the GPU's clipping and culling do.

use super::roots::{Polynomial, MAX_DEGREE};
use glam::DVec3;

/// A surface crossing in object space: the ray parameter and the outward geometric normal
/// (not normalised), which for these exact surfaces is also the shading normal.
#[derive(Clone, Copy, Debug)]
pub struct ShapeHit {
    pub t: f64,
    pub normal: DVec3,
}

/// `x > 0` and finite (false for NaN).
fn is_positive(x: f64) -> bool {
    x > 0.0 && x.is_finite()
}

/// Sphere of `radius` at the origin; the normal is exactly radial.
pub fn sphere(
    origin: DVec3,
    dir: DVec3,
    radius: f64,
    mut accept: impl FnMut(f64, DVec3) -> bool,
) -> Option<ShapeHit> {
    if !is_positive(radius) {
        return None;
    }
    let a = dir.length_squared();
    if !is_positive(a) {
        return None;
    }
    let half_b = origin.dot(dir);
    // Discriminant from the ray's closest approach to the centre, which keeps its precision
    // when the sphere is small and far away (|o|² − r² would cancel).
    let closest = origin - (half_b / a) * dir;
    let discriminant = a * (radius * radius - closest.length_squared());
    if discriminant < 0.0 {
        return None;
    }
    let c = origin.length_squared() - radius * radius;
    let q = -half_b - half_b.signum() * discriminant.sqrt();
    let (mut t0, mut t1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    [t0, t1].into_iter().find_map(|t| {
        let normal = origin + t * dir;
        (t.is_finite() && accept(t, normal)).then_some(ShapeHit { t, normal })
    })
}

/// Finite plane at y = 0 spanning |x| ≤ sx/2, |z| ≤ sz/2, normal +Y.
pub fn plane(
    origin: DVec3,
    dir: DVec3,
    size: [f64; 2],
    mut accept: impl FnMut(f64, DVec3) -> bool,
) -> Option<ShapeHit> {
    if dir.y == 0.0 {
        return None;
    }
    let t = -origin.y / dir.y;
    let p = origin + t * dir;
    let inside = p.x.abs() <= 0.5 * size[0] && p.z.abs() <= 0.5 * size[1];
    (inside && t.is_finite() && accept(t, DVec3::Y)).then_some(ShapeHit {
        t,
        normal: DVec3::Y,
    })
}

/// Axis-aligned cube of edge `size` centred at the origin; per-face normals.
pub fn cube(
    origin: DVec3,
    dir: DVec3,
    size: f64,
    mut accept: impl FnMut(f64, DVec3) -> bool,
) -> Option<ShapeHit> {
    if !is_positive(size) {
        return None;
    }
    let half = 0.5 * size;
    let mut t_enter = f64::NEG_INFINITY;
    let mut t_exit = f64::INFINITY;
    let mut enter_normal = DVec3::ZERO;
    let mut exit_normal = DVec3::ZERO;
    for axis in 0..3 {
        let (o, d) = (origin[axis], dir[axis]);
        if d == 0.0 {
            // Parallel to this slab: inside it for every t, or never.
            if o.abs() > half {
                return None;
            }
            continue;
        }
        let mut unit = DVec3::ZERO;
        unit[axis] = 1.0;
        // Entering through the face the ray travels towards: −axis face if d > 0.
        let (near_face, far_face) = if d > 0.0 {
            (-half, half)
        } else {
            (half, -half)
        };
        let t_near = (near_face - o) / d;
        let t_far = (far_face - o) / d;
        if t_near > t_enter {
            t_enter = t_near;
            enter_normal = unit * near_face.signum();
        }
        if t_far < t_exit {
            t_exit = t_far;
            exit_normal = unit * far_face.signum();
        }
    }
    let overlap = t_enter <= t_exit; // false for NaN too
    if !overlap || !t_enter.is_finite() || !t_exit.is_finite() {
        return None;
    }
    [(t_enter, enter_normal), (t_exit, exit_normal)]
        .into_iter()
        .find(|&(t, normal)| accept(t, normal))
        .map(|(t, normal)| ShapeHit { t, normal })
}

/// Torus around the Y axis: the circle of radius `major` in the XZ plane, swept by a tube of
/// radius `minor`. Implicit f(p) = (|p|² + R² − r²)² − 4R²(x² + z²); normal = ∇f.
///
/// The quartic is set up along the unit-length direction from the ray's point of closest
/// approach to the centre, so its coefficients stay well conditioned (|t| ≤ R + r for every
/// root), and solved exactly by [`Polynomial::roots_in`].
pub fn torus(
    origin: DVec3,
    dir: DVec3,
    major: f64,
    minor: f64,
    mut accept: impl FnMut(f64, DVec3) -> bool,
) -> Option<ShapeHit> {
    if !(is_positive(major) || major == 0.0) || !is_positive(minor) {
        return None;
    }
    let length = dir.length();
    if !is_positive(length) {
        return None;
    }
    let d = dir / length;
    // p(s) = c + s·d with c the closest point to the centre; t = (s + s_c) / |dir|.
    let s_c = -origin.dot(d);
    let c = origin + s_c * d;
    let bound = major + minor;
    let c2 = c.length_squared();
    if c2 > bound * bound {
        return None; // misses the bounding sphere
    }
    let (r2, big2) = (minor * minor, major * major);
    let k = c2 + big2 - r2;
    let dxz = d.x * d.x + d.z * d.z;
    let cd_xz = c.x * d.x + c.z * d.z;
    let cxz = c.x * c.x + c.z * c.z;
    // (s² + k)² − 4R²(dxz s² + 2 cd_xz s + cxz), using c·d = 0 and |d| = 1.
    let quartic = Polynomial::new(&[
        k * k - 4.0 * big2 * cxz,
        -8.0 * big2 * cd_xz,
        2.0 * k - 4.0 * big2 * dxz,
        0.0,
        1.0,
    ]);
    let half_chord = (bound * bound - c2).sqrt();
    let mut roots = [0.0; MAX_DEGREE];
    let n = quartic.roots_in(-half_chord, half_chord, &mut roots);
    roots[..n].iter().find_map(|&s| {
        let t = (s + s_c) / length;
        let p = c + s * d;
        let normal =
            4.0 * (p.length_squared() + big2 - r2) * p - 8.0 * big2 * DVec3::new(p.x, 0.0, p.z);
        (t.is_finite() && accept(t, normal)).then_some(ShapeHit { t, normal })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn any(_: f64, _: DVec3) -> bool {
        true
    }

    #[test]
    fn sphere_roots_and_normals() {
        let hit = sphere(DVec3::new(0.0, 0.0, 5.0), -DVec3::Z, 1.0, any).unwrap();
        assert!((hit.t - 4.0).abs() < 1e-14);
        assert!((hit.normal - DVec3::Z).length() < 1e-14);
        // Rejecting the front root gives the back one, with an outward (away) normal.
        let back = sphere(DVec3::new(0.0, 0.0, 5.0), -DVec3::Z, 1.0, |t, _| t > 4.5).unwrap();
        assert!((back.t - 6.0).abs() < 1e-14 && back.normal.z < 0.0);
        assert!(sphere(DVec3::new(0.0, 1.01, 5.0), -DVec3::Z, 1.0, any).is_none());
        assert!(sphere(DVec3::new(0.0, 0.0, 5.0), -DVec3::Z, 0.0, any).is_none());
    }

    #[test]
    fn cube_enters_and_exits_through_faces() {
        let hit = cube(
            DVec3::new(0.2, 0.1, 5.0),
            DVec3::new(0.0, 0.0, -2.0),
            2.0,
            any,
        )
        .unwrap();
        assert!((hit.t - 2.0).abs() < 1e-14 && hit.normal == DVec3::Z);
        let exit = cube(DVec3::new(0.2, 0.1, 5.0), -DVec3::Z, 2.0, |t, _| t > 5.0).unwrap();
        assert!((exit.t - 6.0).abs() < 1e-14 && exit.normal == -DVec3::Z);
        let side = cube(DVec3::new(5.0, 0.3, 0.0), -DVec3::X, 1.0, any).unwrap();
        assert!((side.t - 4.5).abs() < 1e-14 && side.normal == DVec3::X);
        assert!(cube(DVec3::new(0.0, 1.5, 5.0), -DVec3::Z, 2.0, any).is_none());
    }

    #[test]
    fn plane_is_finite() {
        let down = DVec3::new(0.0, -1.0, 0.0);
        assert!(
            (plane(DVec3::new(0.9, 2.0, -0.9), down, [2.0, 2.0], any)
                .unwrap()
                .t
                - 2.0)
                .abs()
                < 1e-15
        );
        assert!(plane(DVec3::new(1.1, 2.0, 0.0), down, [2.0, 2.0], any).is_none());
        assert!(plane(DVec3::new(0.0, 2.0, 0.0), DVec3::X, [2.0, 2.0], any).is_none());
    }

    #[test]
    fn torus_hits_the_tube_and_misses_the_hole() {
        // Down the Y axis through the hole: nothing.
        assert!(torus(DVec3::new(0.0, 5.0, 0.0), -DVec3::Y, 1.0, 0.25, any).is_none());
        // Down through the tube centre at x = 1: the top of the tube at y = 0.25.
        let hit = torus(
            DVec3::new(1.0, 5.0, 0.0),
            DVec3::new(0.0, -2.0, 0.0),
            1.0,
            0.25,
            any,
        )
        .unwrap();
        assert!((hit.t - 4.75 / 2.0).abs() < 1e-12, "{}", hit.t);
        assert!((hit.normal.normalize() - DVec3::Y).length() < 1e-9);
        // Along the X axis: four crossings, at |x| = 1.25 and 0.75.
        let mut ts = vec![];
        let _ = torus(DVec3::new(-5.0, 0.0, 0.0), DVec3::X, 1.0, 0.25, |t, _| {
            ts.push(t);
            false
        });
        let want = [3.75, 4.25, 5.75, 6.25];
        assert_eq!(ts.len(), 4, "{ts:?}");
        for (got, want) in ts.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn torus_grazing_hit_is_found() {
        // A ray tangent-ish to the top of the tube: y = 0.25 − 1e-9, crossing x = 1 along z.
        let y = 0.25 - 1e-9;
        let hit = torus(DVec3::new(1.0, y, -5.0), DVec3::Z, 1.0, 0.25, any);
        assert!(hit.is_some());
        let above = torus(DVec3::new(1.0, 0.25 + 1e-9, -5.0), DVec3::Z, 1.0, 0.25, any);
        assert!(above.is_none());
    }
}
