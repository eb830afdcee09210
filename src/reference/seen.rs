//! What one sample of the reference sees, handed out by the tracer: a surface (its colour and
//! the terms of the equation it is the sum of), the environment, or the background.

use super::lighting::{Coefficients, LocalTerms};
use glam::DVec3;

/// What one sample sees: a surface, the environment (as the background) or the background colour.
// A surface's terms are most of a sample (496 bytes against 48): it lives on the stack for one
// sample at a time and is never stored in bulk, and boxing it would allocate for every pixel.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Seen {
    Surface(Surface),
    /// The environment map seen along `direction` (the ray's, unnormalised): intensity · E.
    Environment {
        direction: DVec3,
        radiance: DVec3,
    },
    /// `image.background`.
    Background(DVec3),
}

impl Seen {
    /// The sample's linear colour before the clamp.
    pub fn colour(&self) -> DVec3 {
        match self {
            Seen::Surface(surface) => surface.colour,
            Seen::Environment { radiance, .. } => *radiance,
            Seen::Background(colour) => *colour,
        }
    }

    /// The colour clamped to [0, 1]: the sample's value in the image before the resolve.
    pub fn clamped(&self) -> [f64; 3] {
        self.colour().to_array().map(|c| c.clamp(0.0, 1.0))
    }

    /// The index (into `scene.objects`) of the object seen, `None` for the background.
    pub fn id(&self) -> Option<u32> {
        match self {
            Seen::Surface(surface) => Some(surface.id),
            _ => None,
        }
    }
}

/// A surface point's colour (linear, unclamped) and, where the exact equation shaded it (every
/// object of the ground truth), the terms it is the sum of.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    pub id: u32,
    pub colour: DVec3,
    /// `None` for a Gouraud object drawn as such ([`Methods::AsDrawn`]).
    pub terms: Option<SurfaceTerms>,
}

/// Everything the equation used and gave at one surface point. The colour is
/// `local.total() + emission (+ reflection.term)`, in that order.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceTerms {
    /// The index of the object in `scene.objects`.
    pub object: u32,
    /// The ray's parameter at the hit, which is the view depth (the ray's forward component is 1).
    pub t: f64,
    /// The world position.
    pub p: DVec3,
    /// The surface's own (face) normal, unit, turned to the viewer.
    pub geometric_normal: DVec3,
    /// The shading normal before any bump or normal map (the exact surface normal, or a mesh's
    /// interpolated vertex normal), unit.
    pub interpolated_normal: DVec3,
    /// The normal the equation used: [`Self::interpolated_normal`] perturbed by the maps.
    pub n: DVec3,
    /// The unit view vector (surface → eye).
    pub v: DVec3,
    /// A double-sided object's back face (its normals were turned round).
    pub back_face: bool,
    /// k_a, k_d (times the diffuse map's colour), k_s and α.
    pub coefficients: Coefficients,
    /// The diffuse map's colour there (1 without one).
    pub diffuse_texel: DVec3,
    /// The emission map's colour there (1 without one).
    pub emission_texel: DVec3,
    pub local: LocalTerms,
    /// k_e ⊙ M_e.
    pub emission: DVec3,
    /// k_r ⊙ E(R), with an environment and a reflectivity.
    pub reflection: Option<ReflectionTerm>,
}

/// The reflection term k_r ⊙ E(R).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReflectionTerm {
    pub kr: DVec3,
    /// R = 2(n·v)n − v.
    pub r: DVec3,
    /// intensity · E(R).
    pub radiance: DVec3,
    pub term: DVec3,
}
