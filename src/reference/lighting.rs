//! The lighting equation of scene format v1, stated once in Rust, in f64.
//!
//! The WGSL shaders are the other statement; both implement the normative equation of the
//! contract, `../shared/spec/scene-format.md` (the project's own statement of it is
//! `docs/scene-format.md`), and the *same* singular-case guards, which are the named constants
//! below (documented in `docs/reference.md`). Everything here is linear RGB and unclamped:
//! clamping and encoding belong to the output stage.
//!
//! ```text
//! I = k_e ⊙ M_e  +  k_a ⊙ L_a + Σ_i f_att,i · f_spot,i · (k_d ⊙ L_d,i · max(0, n·l_i) + S_i)  +  k_r ⊙ E(R)
//! ```
//!
//! k_e ⊙ M_e is the emission ([`emitted`]: the material's `emission` times its emission map's
//! colour, 1 without one), added unlit as OpenGL's GL_EMISSION is; it is 0 unless a material
//! sets it (a glTF's emissive factor and texture, or `KHR_materials_unlit`'s base colour).
//!
//! [`shade_with`] is the local part, with k_a and k_d already multiplied by a diffuse map's
//! colour; the reflection term adds k_r ⊙ E(R) with R = [`reflection_vector`] and E sampled by
//! `crate::texture` (see [`super::maps`] for the perturbed normals of bump and normal maps).

use crate::scene::{Light, LightKind, Material, Scene, SpecularModel};
use glam::DVec3;

/// A point light closer to the surface than this lights it head-on (l := n), and this is the
/// distance used in f_att: a light *on* the surface is neither undefined nor infinite.
pub const MIN_LIGHT_DISTANCE: f64 = 1e-6;
/// The attenuation denominator a·d² + b·d + c is never taken below this (f_att ≤ 1e6), so that a
/// purely quadratic or linear falloff stays finite at d → 0.
pub const MIN_ATTENUATION_DENOMINATOR: f64 = 1e-6;
/// A vector shorter than this has no direction: a normal falls back (interpolated → geometric
/// → view vector), a Blinn half vector l + v gives no specular, a light direction gives no light.
pub const MIN_VECTOR_LENGTH: f64 = 1e-12;

/// `v / |v|`, or `fallback` when `v` is shorter than [`MIN_VECTOR_LENGTH`] (or not finite).
/// `fallback` is returned as given: pass a unit vector.
pub fn normalize_or(v: DVec3, fallback: DVec3) -> DVec3 {
    let len = v.length();
    if len.is_finite() && len >= MIN_VECTOR_LENGTH {
        v / len
    } else {
        fallback
    }
}

/// The shading normal guard: the (interpolated or transformed) normal `n`, normalised; when it is
/// degenerate, the geometric (face) normal; when that is degenerate too, the view vector `v`.
pub fn shading_normal(n: DVec3, geometric: DVec3, v: DVec3) -> DVec3 {
    let fallback = normalize_or(geometric, normalize_or(v, DVec3::Z));
    normalize_or(n, fallback)
}

/// `base^exponent` as the equation uses it: exponent 0 is a factor of exactly 1 (never
/// pow(0, 0)); the base is clamped to [0, 1] so that rounding can neither produce a NaN (negative
/// base) nor a factor above 1.
pub fn guarded_pow(base: f64, exponent: f64) -> f64 {
    if exponent == 0.0 {
        return 1.0;
    }
    let base = if base.is_nan() {
        0.0
    } else {
        base.clamp(0.0, 1.0)
    };
    base.powf(exponent)
}

/// f_att = 1 / max(a·d² + b·d + c, [`MIN_ATTENUATION_DENOMINATOR`]), with d at least
/// [`MIN_LIGHT_DISTANCE`].
pub fn attenuation_factor(att: &crate::scene::Attenuation, distance: f64) -> f64 {
    let d = distance.max(MIN_LIGHT_DISTANCE);
    let denominator = att.quadratic * d * d + att.linear * d + att.constant;
    1.0 / denominator.max(MIN_ATTENUATION_DENOMINATOR)
}

/// f_spot for a spot light pointing along `direction` (any length), seen from the surface along
/// the unit light vector `l`: with s = normalize(direction) and cos φ = s·(−l),
/// (cos φ)^exponent inside the cone (cos φ ≥ cos cutoff), 0 outside; exponent 0 is a hard cone.
/// A zero-length direction gives 0 (no cone, no light).
pub fn spot_factor(direction: DVec3, cutoff_deg: f64, exponent: f64, l: DVec3) -> f64 {
    let s = normalize_or(direction, DVec3::ZERO);
    if s == DVec3::ZERO {
        return 0.0;
    }
    let cos_phi = s.dot(-l);
    if cos_phi >= cutoff_deg.to_radians().cos() {
        guarded_pow(cos_phi, exponent)
    } else {
        0.0
    }
}

/// The scalar specular factor of S (without k_s ⊙ L_s): 0 where n·l ≤ 0; else
/// Phong max(0, r·v)^α with r = 2(n·l)n − l, or Blinn max(0, n·h)^α with h = normalize(l + v)
/// (0 when l + v has no direction). α = 0 is a factor of 1. `n`, `l`, `v` are unit vectors.
pub fn specular_factor(model: SpecularModel, n: DVec3, l: DVec3, v: DVec3, shininess: f64) -> f64 {
    specular(model, n, l, v, shininess).factor
}

/// What [`specular_factor`] computes, with its parts: the vector the cosine is taken with
/// (Phong's r, Blinn's h; `None` where n·l ≤ 0, or Blinn's l + v has no direction) and the
/// cosine (r·v or n·h) before the clamp and the power.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Specular {
    pub vector: Option<DVec3>,
    pub cosine: f64,
    pub factor: f64,
}

/// [`specular_factor`] and its parts: the one statement of the specular term's cosine.
pub fn specular(model: SpecularModel, n: DVec3, l: DVec3, v: DVec3, shininess: f64) -> Specular {
    let none = Specular {
        vector: None,
        cosine: 0.0,
        factor: 0.0,
    };
    let n_dot_l = n.dot(l);
    if n_dot_l <= 0.0 {
        return none;
    }
    let (vector, cosine) = match model {
        SpecularModel::Phong => {
            let r = 2.0 * n_dot_l * n - l;
            (r, r.dot(v))
        }
        SpecularModel::Blinn => {
            let h = l + v;
            if h.length() < MIN_VECTOR_LENGTH {
                return none;
            }
            let h = h.normalize();
            (h, n.dot(h))
        }
    };
    Specular {
        vector: Some(vector),
        cosine,
        factor: guarded_pow(cosine.max(0.0), shininess),
    }
}

/// The light vector `l` (unit, surface → light) and the scalar f_att · f_spot of one light at
/// surface point `p` with unit normal `n`. A point or spot light closer than
/// [`MIN_LIGHT_DISTANCE`] lights the surface head-on: l = n.
pub fn light_vector_and_factor(light: &Light, p: DVec3, n: DVec3) -> (DVec3, f64) {
    let at = light_at(light, p, n);
    (at.l, at.factor())
}

/// One light as seen from a surface point: the unit light vector, the distance (`None` for a
/// directional light), f_att and f_spot (1 where the light has none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightAt {
    pub l: DVec3,
    pub distance: Option<f64>,
    pub attenuation: f64,
    pub spot: f64,
}

impl LightAt {
    /// f_att · f_spot.
    pub fn factor(&self) -> f64 {
        self.attenuation * self.spot
    }
}

/// [`light_vector_and_factor`] with the factor's parts: the one statement of l, f_att and f_spot.
pub fn light_at(light: &Light, p: DVec3, n: DVec3) -> LightAt {
    match &light.kind {
        LightKind::Directional { direction } => {
            let l = normalize_or(-DVec3::from(*direction), DVec3::ZERO);
            // A directionless sun lights nothing (the parser rejects it; this keeps the guard).
            let attenuation = if l == DVec3::ZERO { 0.0 } else { 1.0 };
            LightAt {
                l,
                distance: None,
                attenuation,
                spot: 1.0,
            }
        }
        LightKind::Point {
            position,
            attenuation,
        } => {
            let (l, d) = towards(DVec3::from(*position), p, n);
            LightAt {
                l,
                distance: Some(d),
                attenuation: attenuation_factor(attenuation, d),
                spot: 1.0,
            }
        }
        LightKind::Spot {
            position,
            direction,
            cutoff_deg,
            exponent,
            attenuation,
        } => {
            let (l, d) = towards(DVec3::from(*position), p, n);
            LightAt {
                l,
                distance: Some(d),
                attenuation: attenuation_factor(attenuation, d),
                spot: spot_factor(DVec3::from(*direction), *cutoff_deg, *exponent, l),
            }
        }
    }
}

/// Unit vector from `p` to `position` and the distance; l = n below [`MIN_LIGHT_DISTANCE`].
fn towards(position: DVec3, p: DVec3, n: DVec3) -> (DVec3, f64) {
    let to_light = position - p;
    let d = to_light.length();
    if d < MIN_LIGHT_DISTANCE || !d.is_finite() {
        (n, MIN_LIGHT_DISTANCE)
    } else {
        (to_light / d, d)
    }
}

/// R = 2(n·v)n − v: the view vector mirrored about the (unit) shading normal.
pub fn reflection_vector(n: DVec3, v: DVec3) -> DVec3 {
    2.0 * n.dot(v) * n - v
}

/// The coefficients of the local equation at one surface point: the material's, with k_a and
/// k_d multiplied by the diffuse map's colour there when it has one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    pub ka: DVec3,
    pub kd: DVec3,
    pub ks: DVec3,
    pub shininess: f64,
}

impl Coefficients {
    pub fn of(material: &Material) -> Self {
        Self {
            ka: DVec3::from(material.ka),
            kd: DVec3::from(material.kd),
            ks: DVec3::from(material.ks),
            shininess: material.shininess,
        }
    }
}

/// The local illumination at surface point `p` with shading normal `n` and view vector
/// `v` (= normalize(eye − p)): ambient plus every light of the scene, linear RGB, unclamped.
///
/// `n` and `v` should be unit vectors; degenerate ones are guarded rather than trusted
/// (v → n, n → v, both → +Z) so that the result is finite for any finite input.
pub fn shade(scene: &Scene, material: &Material, p: DVec3, n: DVec3, v: DVec3) -> DVec3 {
    shade_with(scene, &Coefficients::of(material), p, n, v)
}

/// [`shade`] with the coefficients given directly (a diffuse map's colour already applied):
/// k_a ⊙ L_a + k_d ⊙ D + S with D and S the [`light_sum`].
pub fn shade_with(scene: &Scene, c: &Coefficients, p: DVec3, n: DVec3, v: DVec3) -> DVec3 {
    local_terms(scene, c, p, n, v, |_, _| {}).total()
}

/// The local equation's three terms at one surface point (linear RGB, unclamped).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LocalTerms {
    /// k_a ⊙ L_a.
    pub ambient: DVec3,
    /// k_d ⊙ D, D the lights' [`LightSum::diffuse`].
    pub diffuse: DVec3,
    /// The lights' [`LightSum::specular`].
    pub specular: DVec3,
}

impl LocalTerms {
    /// ambient + diffuse + specular: [`shade_with`]'s value.
    pub fn total(&self) -> DVec3 {
        self.ambient + self.diffuse + self.specular
    }
}

/// [`shade_with`]'s terms, calling `each` with every light's index and [`LightTerm`] in order
/// (what "explain a pixel" lists: the terms are computed once, here, for both).
pub fn local_terms(
    scene: &Scene,
    c: &Coefficients,
    p: DVec3,
    n: DVec3,
    v: DVec3,
    each: impl FnMut(usize, &LightTerm),
) -> LocalTerms {
    let sum = light_sum_with(scene, c, p, n, v, each);
    LocalTerms {
        ambient: c.ka * DVec3::from(scene.ambient),
        diffuse: c.kd * sum.diffuse,
        specular: sum.specular,
    }
}

/// The emission term k_e ⊙ M_e: the light a surface gives off whatever lights it, `texel` its
/// emission map's colour at the point (linear; 1 without a map).
pub fn emitted(k_e: DVec3, texel: DVec3) -> DVec3 {
    k_e * texel
}

/// The lights' part of the equation, split as Gouraud shading interpolates it: the light that
/// k_d (and a diffuse map) multiplies, and the specular.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightSum {
    /// Σ_i f_att,i · f_spot,i · L_d,i · max(0, n·l_i), not yet times k_d.
    pub diffuse: DVec3,
    /// Σ_i f_att,i · f_spot,i · S_i (k_s included).
    pub specular: DVec3,
}

/// Every light of the scene at surface point `p` with normal `n` and view vector `v`, with the
/// guards of [`shade`].
pub fn light_sum(scene: &Scene, c: &Coefficients, p: DVec3, n: DVec3, v: DVec3) -> LightSum {
    light_sum_with(scene, c, p, n, v, |_, _| {})
}

/// One light's part of the equation at a surface point: the vectors and factors it is made of
/// and the light it adds (`diffuse` before k_d, `specular` with k_s), which [`light_sum`] sums.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightTerm {
    /// l, f_att, f_spot and the distance.
    pub at: LightAt,
    /// n·l (unclamped).
    pub n_dot_l: f64,
    /// r (Phong) or h (Blinn), the cosine and the specular factor.
    pub specular_part: Specular,
    /// f_att · f_spot · L_d · max(0, n·l) (0 where f_att · f_spot = 0).
    pub diffuse: DVec3,
    /// f_att · f_spot · k_s ⊙ L_s · the specular factor (0 where f_att · f_spot = 0).
    pub specular: DVec3,
}

/// One light at `p` with unit `n` and `v` (already guarded, as [`light_sum_with`] passes them).
pub fn light_term(
    light: &Light,
    model: SpecularModel,
    c: &Coefficients,
    p: DVec3,
    n: DVec3,
    v: DVec3,
) -> LightTerm {
    let at = light_at(light, p, n);
    let factor = at.factor();
    let specular_part = specular(model, n, at.l, v, c.shininess);
    let (diffuse, specular) = if factor == 0.0 {
        (DVec3::ZERO, DVec3::ZERO)
    } else {
        (
            factor * DVec3::from(light.diffuse) * n.dot(at.l).max(0.0),
            factor * c.ks * DVec3::from(light.specular) * specular_part.factor,
        )
    };
    LightTerm {
        at,
        n_dot_l: n.dot(at.l),
        specular_part,
        diffuse,
        specular,
    }
}

/// The unit normal and view vector the equation uses for the given ones (degenerate ones
/// guarded: v → n, n → v, both → +Z).
pub fn guarded_normal_and_view(n: DVec3, v: DVec3) -> (DVec3, DVec3) {
    let v = normalize_or(v, normalize_or(n, DVec3::Z));
    (normalize_or(n, v), v)
}

/// [`light_sum`], calling `each` with every light's index and term, in the scene's order.
pub fn light_sum_with(
    scene: &Scene,
    c: &Coefficients,
    p: DVec3,
    n: DVec3,
    v: DVec3,
    mut each: impl FnMut(usize, &LightTerm),
) -> LightSum {
    let (n, v) = guarded_normal_and_view(n, v);
    let mut sum = LightSum::default();
    for (i, light) in scene.lights.iter().enumerate() {
        let term = light_term(light, scene.render.specular, c, p, n, v);
        sum.diffuse += term.diffuse;
        sum.specular += term.specular;
        each(i, &term);
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Attenuation;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn attenuation_is_the_inverse_polynomial_and_guarded() {
        let att = Attenuation {
            constant: 0.5,
            linear: 0.25,
            quadratic: 0.125,
        };
        // d = 2: 0.125·4 + 0.25·2 + 0.5 = 1.5
        assert!(close(attenuation_factor(&att, 2.0), 1.0 / 1.5));
        // Purely quadratic at d = 0: the distance is 1e-6, the denominator 1e-12 → 1e-6.
        let quad = Attenuation {
            constant: 0.0,
            linear: 0.0,
            quadratic: 1.0,
        };
        assert!(close(attenuation_factor(&quad, 0.0), 1e6));
        // Purely linear just above the distance guard: b·d = 2e-6 ≥ 1e-6, not clamped.
        let lin = Attenuation {
            constant: 0.0,
            linear: 1.0,
            quadratic: 0.0,
        };
        assert!(close(attenuation_factor(&lin, 2e-6), 5e5));
        assert_eq!(attenuation_factor(&Attenuation::default(), 1e9), 1.0);
    }

    #[test]
    fn spot_is_a_cone_with_a_cosine_power() {
        let down = DVec3::new(0.0, -2.0, 0.0); // length does not matter
        let at = |deg: f64| {
            let phi = deg.to_radians();
            // l points from the surface up to the light, tilted by φ from the spot axis
            DVec3::new(phi.sin(), phi.cos(), 0.0)
        };
        assert_eq!(spot_factor(down, 30.0, 0.0, at(29.9)), 1.0);
        assert_eq!(spot_factor(down, 30.0, 0.0, at(30.1)), 0.0);
        assert!(close(
            spot_factor(down, 30.0, 4.0, at(20.0)),
            20f64.to_radians().cos().powi(4)
        ));
        assert_eq!(spot_factor(down, 90.0, 0.0, at(89.0)), 1.0);
        assert_eq!(spot_factor(down, 90.0, 0.0, at(91.0)), 0.0);
        assert_eq!(spot_factor(DVec3::ZERO, 30.0, 0.0, at(0.0)), 0.0);
    }

    #[test]
    fn specular_models_agree_at_the_mirror_direction_and_differ_off_it() {
        let n = DVec3::Y;
        let l = DVec3::new(1.0, 1.0, 0.0).normalize();
        let mirror = DVec3::new(-1.0, 1.0, 0.0).normalize();
        for model in [SpecularModel::Phong, SpecularModel::Blinn] {
            assert!(
                close(specular_factor(model, n, l, mirror, 50.0), 1.0),
                "{model:?}"
            );
        }
        let off = DVec3::new(-0.5, 1.0, 0.3).normalize();
        let phong = specular_factor(SpecularModel::Phong, n, l, off, 50.0);
        let blinn = specular_factor(SpecularModel::Blinn, n, l, off, 50.0);
        // Independently: r = 2(n·l)n − l, h = normalize(l + v).
        let r = 2.0 * n.dot(l) * n - l;
        assert!(close(phong, r.dot(off).powf(50.0)));
        assert!(close(blinn, n.dot((l + off).normalize()).powf(50.0)));
        assert!(blinn > phong + 0.01, "blinn {blinn} phong {phong}");
    }

    #[test]
    fn specular_guards() {
        let n = DVec3::Y;
        let l = DVec3::new(0.0, 1.0, 0.0);
        let away = DVec3::new(1.0, 0.0, 0.0);
        // α = 0: full specular wherever n·l > 0, even where r·v ≤ 0.
        assert_eq!(specular_factor(SpecularModel::Phong, n, l, away, 0.0), 1.0);
        assert_eq!(
            specular_factor(SpecularModel::Blinn, n, l, -DVec3::Y, 0.0),
            0.0
        );
        // n·l ≤ 0: nothing, whatever α.
        assert_eq!(specular_factor(SpecularModel::Phong, n, -l, away, 0.0), 0.0);
        // l + v = 0: Blinn has no half vector (n·l > 0 needs a grazing l here).
        let l2 = DVec3::new(1.0, 1e-3, 0.0).normalize();
        assert_eq!(specular_factor(SpecularModel::Blinn, n, l2, -l2, 8.0), 0.0);
        assert_eq!(guarded_pow(-1e-17, 0.5), 0.0);
        assert_eq!(guarded_pow(1.0 + 1e-15, 1e4), 1.0);
        assert_eq!(guarded_pow(0.0, 0.0), 1.0);
    }

    #[test]
    fn normal_guards_fall_back_in_order() {
        let g = DVec3::new(0.0, 0.0, 2.0);
        let v = DVec3::X;
        assert_eq!(shading_normal(DVec3::new(0.0, 3.0, 0.0), g, v), DVec3::Y);
        assert_eq!(shading_normal(DVec3::splat(1e-13), g, v), DVec3::Z);
        assert_eq!(shading_normal(DVec3::ZERO, DVec3::ZERO, v), DVec3::X);
        assert_eq!(
            shading_normal(DVec3::NAN, DVec3::ZERO, DVec3::ZERO),
            DVec3::Z
        );
    }

    #[test]
    fn a_light_on_the_surface_lights_it_head_on() {
        let light = Light {
            diffuse: [1.0; 3],
            specular: [1.0; 3],
            kind: LightKind::Point {
                position: [0.0, 1.0, 0.0],
                attenuation: Attenuation {
                    constant: 0.0,
                    linear: 0.0,
                    quadratic: 1.0,
                },
            },
        };
        let (l, f) = light_vector_and_factor(&light, DVec3::Y, DVec3::X);
        assert_eq!(l, DVec3::X);
        assert!(close(f, 1e6));
        let scene = Scene {
            lights: vec![light],
            ..Default::default()
        };
        let c = shade(&scene, &Material::default(), DVec3::Y, DVec3::X, DVec3::X);
        assert!(c.is_finite());
        // Head-on: diffuse 0.8·1e6 plus full specular (r = n = v) 0.5·1e6, plus ambient 0.1.
        assert!(close(c.x, 0.1 + 1.3e6), "{c}");
    }
}
