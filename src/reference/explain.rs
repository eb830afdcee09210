//! "Explain a pixel": the equation at one pixel of the ground truth, term by term.
//!
//! Nothing here computes a term. The samples are traced by the reference's own tracer (the
//! same [`super::sample_offsets`], the same rays, the same hit and maps), and the per-light
//! terms are the ones [`super::lighting::local_terms`] sums into the colour, handed out as it
//! computes them; the samples are resolved and encoded by the same [`super::resolve`] and
//! [`super::encode_pixel`] as [`super::render`]. So [`PixelExplanation::encoded`] *is* the
//! reference image's pixel (tests/it/explain.rs checks it against whole renders).

use super::lighting::{Coefficients, LightTerm};
use super::{
    encode_pixel, resolve, sample_offsets, Methods, ReferenceError, Seen, Surface, Tracer,
};
use crate::scene::{Encoding, LightKind, Scene, SpecularModel};
use crate::texture::{AssetLookup, TextureLimits};
use glam::DVec3;
use serde_json::{json, Value};

/// One pixel of the reference, explained: each sample it is resolved from and the result.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelExplanation {
    pub x: u32,
    pub y: u32,
    pub encoding: Encoding,
    pub specular_model: SpecularModel,
    /// One sample at the pixel's centre, or the four of 4× MSAA.
    pub samples: Vec<SampleExplanation>,
    /// The resolve: the samples' clamped linear colours averaged.
    pub linear: [f64; 3],
    /// `linear` encoded and quantised: the reference image's RGB at (x, y).
    pub encoded: [u8; 3],
}

/// One ray of a pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleExplanation {
    /// The image point, in pixels from the image's top-left corner.
    pub at: [f64; 2],
    /// The ray's world direction, unit.
    pub ray: DVec3,
    pub seen: Seen,
    /// Each light's term, in `scene.lights` order (empty unless a surface was hit).
    pub lights: Vec<LightTerm>,
}

/// Explains pixel (x, y) (row 0 the top) of [`super::render_with`]'s image of `scene`.
pub fn explain(
    scene: &Scene,
    assets: &dyn AssetLookup,
    limits: &TextureLimits,
    x: u32,
    y: u32,
) -> Result<PixelExplanation, ReferenceError> {
    let (width, height) = (scene.image.width, scene.image.height);
    if x >= width || y >= height {
        return Err(ReferenceError::OutsideImage {
            x,
            y,
            width,
            height,
        });
    }
    let tracer = Tracer::new(scene, assets, limits, Methods::Exact)?;
    let samples: Vec<SampleExplanation> = sample_offsets(scene.render.msaa)
        .iter()
        .map(|[dx, dy]| {
            let (px, py) = (f64::from(x) + dx, f64::from(y) + dy);
            let mut lights = Vec::with_capacity(scene.lights.len());
            let seen = tracer.sample_with(px, py, |_, term| lights.push(*term));
            SampleExplanation {
                at: [px, py],
                ray: tracer.camera.ray_through(px, py).normalize(),
                seen,
                lights,
            }
        })
        .collect();
    let linear = resolve(samples.iter().map(|s| s.seen.clamped()));
    Ok(PixelExplanation {
        x,
        y,
        encoding: scene.render.encoding,
        specular_model: scene.render.specular,
        encoded: encode_pixel(linear, scene.render.encoding),
        linear,
        samples,
    })
}

fn v3(v: DVec3) -> Value {
    json!([v.x, v.y, v.z])
}

fn light_type(kind: &LightKind) -> &'static str {
    match kind {
        LightKind::Directional { .. } => "directional",
        LightKind::Point { .. } => "point",
        LightKind::Spot { .. } => "spot",
    }
}

impl PixelExplanation {
    /// The explanation as the JSON `POST /api/explain` answers (docs/server.md#explain).
    /// `scene` is the scene explained (for the lights' types).
    pub fn to_json(&self, scene: &Scene) -> Value {
        let specular_vector = match self.specular_model {
            SpecularModel::Phong => "r",
            SpecularModel::Blinn => "h",
        };
        let samples: Vec<Value> = self
            .samples
            .iter()
            .map(|s| sample_json(s, scene, specular_vector))
            .collect();
        json!({
            "x": self.x,
            "y": self.y,
            "width": scene.image.width,
            "height": scene.image.height,
            "msaa": self.samples.len(),
            "encoding": match self.encoding { Encoding::Srgb => "srgb", Encoding::Linear => "linear" },
            "specular": match self.specular_model { SpecularModel::Phong => "phong", SpecularModel::Blinn => "blinn" },
            "specular_vector": specular_vector,
            "samples": samples,
            "linear": self.linear,
            "encoded": self.encoded,
        })
    }
}

fn coefficients_json(c: &Coefficients) -> Value {
    json!({ "ka": v3(c.ka), "kd": v3(c.kd), "ks": v3(c.ks), "shininess": c.shininess })
}

fn sample_json(s: &SampleExplanation, scene: &Scene, specular_vector: &str) -> Value {
    let mut out = json!({
        "at": s.at,
        "ray": v3(s.ray),
        "linear": v3(s.seen.colour()),
        "clamped": s.seen.clamped(),
    });
    let fields = match &s.seen {
        Seen::Background(colour) => json!({ "seen": "background", "background": v3(*colour) }),
        Seen::Environment {
            direction,
            radiance,
        } => json!({
            "seen": "environment",
            "direction": v3(direction.normalize()),
            "radiance": v3(*radiance),
        }),
        Seen::Surface(Surface {
            id, terms: None, ..
        }) => json!({
            "seen": "object",
            "object": { "index": id, "path": format!("objects[{id}]") },
        }),
        Seen::Surface(Surface {
            id, terms: Some(t), ..
        }) => {
            let kd = t.coefficients.kd;
            let lights: Vec<Value> = s
                .lights
                .iter()
                .zip(&scene.lights)
                .enumerate()
                .map(|(j, (term, light))| {
                    json!({
                        "path": format!("lights[{j}]"),
                        "type": light_type(&light.kind),
                        "l": v3(term.at.l),
                        "distance": term.at.distance,
                        "attenuation": term.at.attenuation,
                        "spot": term.at.spot,
                        "factor": term.at.factor(),
                        "n_dot_l": term.n_dot_l,
                        "diffuse_factor": term.n_dot_l.max(0.0),
                        specular_vector: term.specular_part.vector.map(v3),
                        "specular_cosine": term.specular_part.cosine,
                        "specular_factor": term.specular_part.factor,
                        "diffuse_light": v3(term.diffuse),
                        "diffuse": v3(kd * term.diffuse),
                        "specular": v3(term.specular),
                    })
                })
                .collect();
            json!({
                "seen": "object",
                "object": { "index": id, "path": format!("objects[{}]", t.object) },
                "t": t.t,
                "p": v3(t.p),
                "n_geometric": v3(t.geometric_normal),
                "n_interpolated": v3(t.interpolated_normal),
                "n": v3(t.n),
                "v": v3(t.v),
                "back_face": t.back_face,
                "coefficients": coefficients_json(&t.coefficients),
                "diffuse_texel": v3(t.diffuse_texel),
                "emission_texel": v3(t.emission_texel),
                "ambient": v3(t.local.ambient),
                "lights": lights,
                "diffuse": v3(t.local.diffuse),
                "specular": v3(t.local.specular),
                "emission": v3(t.emission),
                "reflection": t.reflection.map(|r| json!({
                    "kr": v3(r.kr),
                    "r": v3(r.r),
                    "radiance": v3(r.radiance),
                    "term": v3(r.term),
                })),
            })
        }
    };
    if let (Value::Object(out), Value::Object(fields)) = (&mut out, fields) {
        out.extend(fields);
    }
    out
}
