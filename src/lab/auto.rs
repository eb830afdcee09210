//! `"auto"`: per object, the cheapest shading method and tessellation predicted to keep the
//! whole frame's mean FLIP within `render.error_budget`.
//!
//! The model ([`AutoModel`], data in `lab/auto-model.json`, embedded) is fitted on the lab's
//! rows ([`fit`]) and has two halves:
//! - error: per method, `ln(flip_mean / coverage)` (the FLIP an object adds to the frame, per
//!   unit of the frame it covers) is linear in the object's features ([`Terms`]): its facet
//!   size on screen, its size, its shininess, the scene's light types and its maps. The fit is
//!   least squares in log space, then shifted up by a high quantile of its residuals
//!   ([`MARGIN_QUANTILE`]), so that most rows it was fitted on are predicted at or above what
//!   was measured.
//!   A map adds a floor no tessellation removes ([`MapFloors`]), and Phong is never
//!   predicted above flat on the same mesh.
//! - cost: frame time is linear, per method, in the triangles and in the fragment-shader
//!   invocations ([`fragments`]: a fine mesh's tiny triangles each pay for a 4×4 block), scene
//!   by scene, so only the differences between configurations count.
//!
//! [`resolve`] turns a scene with `"auto"` into an ordinary scene: every auto object gets an
//! explicit method and, for spheres and tori, segments × rings from a fixed ladder; other
//! meshes keep their geometry. Pure data, no GPU: the browser runs it too. [`checked`] (native)
//! keeps the model's ranking but not its level: it walks the resolutions the model gives at
//! scaled error levels and draws the coarsest that measures within the budget against the f64
//! ground truth (what `shadelab render` and the lab's judgement draw).
//! `crate::lab::regret` measures a resolved scene on the adapter against the f64 ground truth
//! and against the cheapest configuration that meets the budget.

use super::features::{object_features, ObjectFeatures};
use crate::scene::{Mesh, Scene, Shading, ShadingChoice, MAX_TRIANGLES};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::OnceLock;

/// Segments tried for a sphere or torus, coarsest first; rings are half as many.
pub const LADDER: [u32; 13] = [8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512];
/// The lab's finest tessellation (segments × rings).
pub const FINEST: (u32, u32) = (512, 256);
/// The share of the fit's rows predicted at or above their measurement: the margin added to
/// the least-squares fit is this quantile of its residuals (the worst residual, used before,
/// made every object as dear as the fit's worst case and auto bought 1.5–26× the triangles it
/// needed; a frame's FLIP sums many objects' and pixels' errors, whose misses partly cancel).
#[cfg(not(target_arch = "wasm32"))]
pub const MARGIN_QUANTILE: f64 = 0.9;
/// The error model is fitted on the rows whose frame FLIP lies in this range: where budgets
/// are (0.001 to 0.02), a decade either side. One power law over the whole ladder (8 × 4 at
/// FLIP 0.2 to 512 × 256 at 10⁻⁵) bends to fit both ends and is wrong near the budget, where
/// the choice is made; above the range a local fit over-predicts (the error saturates), which
/// is the safe side.
#[cfg(not(target_arch = "wasm32"))]
pub const FIT_FLIP: (f64, f64) = (1e-4, 0.05);
/// Below this the measured FLIP (and coverage) is rounding: the log fit is floored there.
#[cfg(not(target_arch = "wasm32"))]
const FLIP_FLOOR: f64 = 1e-6;
#[cfg(not(target_arch = "wasm32"))]
const COVERAGE_FLOOR: f64 = 1e-6;

/// The fitted model, as `lab/auto-model.json` stores it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AutoModel {
    /// How it was made (the command, the suite).
    pub description: String,
    /// The scenes the rows came from (`lab/fit/…`): the held-out scenes must not be among them.
    pub fitted_on: Vec<String>,
    /// Rows the fit used.
    pub rows: usize,
    /// One error model per method.
    pub error: Vec<MethodError>,
    pub cost: CostModel,
}

/// `ln(flip_mean / coverage) = terms · features + margin` for one method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodError {
    pub method: Shading,
    pub terms: Terms,
    /// The [`MARGIN_QUANTILE`] quantile of the fit's residuals (ln units, ≥ 0): added to every
    /// prediction, so that that share of the rows it was fitted on is predicted at or above its
    /// measurement.
    pub margin: f64,
    /// The rows of this method the fit used.
    pub rows: usize,
    /// What each kind of map leaves however fine the mesh, FLIP per unit of the frame covered:
    /// added to the power law (which falls to 0 with the facets), so that a mapped surface is
    /// not predicted to need the finest mesh to reach an error its texture filtering sets.
    #[serde(default)]
    pub floor: MapFloors,
}

/// The error floor of each kind of map ([`MethodError::floor`]); 0 where the fit's finest
/// rows were still falling (no floor in sight).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MapFloors {
    pub surface_map: f64,
    pub diffuse_map: f64,
    pub reflection: f64,
}

impl MapFloors {
    /// The floor of an object with these maps: the sum of its maps' floors.
    fn of(&self, maps: &str) -> f64 {
        let floors = [self.surface_map, self.diffuse_map, self.reflection];
        map_kinds(maps)
            .into_iter()
            .zip(floors)
            .filter_map(|(has, f)| has.then_some(f))
            .sum()
    }
}

/// Whether `name` is in a `+`-joined list (`bump+diffuse`, `point+spot`).
fn listed(list: &str, name: &str) -> bool {
    list.split('+').any(|x| x == name)
}

/// The kinds of map the model tells apart, in [`MapFloors`]' order: a surface map (bump or
/// normal), a diffuse map, a reflection.
fn map_kinds(maps: &str) -> [bool; 3] {
    [
        listed(maps, "bump") || listed(maps, "normal"),
        listed(maps, "diffuse"),
        listed(maps, "reflection"),
    ]
}

/// The coefficients of the error model's features, one per feature (see [`feature_vector`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Terms {
    pub intercept: f64,
    /// ln of the facet size on screen: the object's extent in pixels over its segments.
    pub ln_facet_px: f64,
    /// ln of the object's extent in pixels.
    pub ln_extent_px: f64,
    /// ln(1 + α).
    pub ln_shininess: f64,
    /// ln(facet px) · ln(1 + α) / 10: a tight highlight on a coarse mesh (Gouraud's weakness).
    pub facet_x_shininess: f64,
    pub point: f64,
    pub spot: f64,
    pub directional: f64,
    /// A bump or normal map.
    pub surface_map: f64,
    pub diffuse_map: f64,
    pub reflection: f64,
    /// A bump or normal map × ln(facet px): how much less the error of a mapped surface
    /// falls with the tessellation (the map's own error, which facets do not remove).
    pub surface_map_x_facet: f64,
    /// A diffuse map × ln(facet px), likewise.
    pub diffuse_map_x_facet: f64,
}

const TERMS: usize = 13;

impl Terms {
    fn to_array(self) -> [f64; TERMS] {
        [
            self.intercept,
            self.ln_facet_px,
            self.ln_extent_px,
            self.ln_shininess,
            self.facet_x_shininess,
            self.point,
            self.spot,
            self.directional,
            self.surface_map,
            self.diffuse_map,
            self.reflection,
            self.surface_map_x_facet,
            self.diffuse_map_x_facet,
        ]
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn from_array(a: [f64; TERMS]) -> Self {
        Self {
            intercept: a[0],
            ln_facet_px: a[1],
            ln_extent_px: a[2],
            ln_shininess: a[3],
            facet_x_shininess: a[4],
            point: a[5],
            spot: a[6],
            directional: a[7],
            surface_map: a[8],
            diffuse_map: a[9],
            reflection: a[10],
            surface_map_x_facet: a[11],
            diffuse_map_x_facet: a[12],
        }
    }
}

/// What the fit knows of an object: exactly what the lab's rows record.
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs<'a> {
    pub extent_px: f64,
    /// The pixels its bounding disc covers in the frame (what the cost model draws).
    pub disc_px: f64,
    pub shininess: f64,
    /// `directional+point`, as [`ObjectFeatures::lights`].
    pub lights: &'a str,
    /// `bump+diffuse`, as [`ObjectFeatures::maps`].
    pub maps: &'a str,
}

impl<'a> From<&'a ObjectFeatures> for Inputs<'a> {
    fn from(f: &'a ObjectFeatures) -> Self {
        Self {
            extent_px: f.extent_px,
            disc_px: f.disc_px,
            shininess: f.shininess,
            lights: &f.lights,
            maps: &f.maps,
        }
    }
}

/// The features the error model multiplies by [`Terms`], in its order.
pub fn feature_vector(inputs: &Inputs, segments: u32) -> [f64; TERMS] {
    let extent = inputs.extent_px.max(1e-3);
    let ln_facet = (extent / f64::from(segments.max(1))).ln();
    let ln_shininess = inputs.shininess.max(0.0).ln_1p();
    let has = |list: &str, name: &str| f64::from(u8::from(listed(list, name)));
    let [surface_map, diffuse_map, reflection] =
        map_kinds(inputs.maps).map(|k| f64::from(u8::from(k)));
    [
        1.0,
        ln_facet,
        extent.ln(),
        ln_shininess,
        ln_facet * ln_shininess / 10.0,
        has(inputs.lights, "point"),
        has(inputs.lights, "spot"),
        has(inputs.lights, "directional"),
        surface_map,
        diffuse_map,
        reflection,
        surface_map * ln_facet,
        diffuse_map * ln_facet,
    ]
}

/// Frame time: `per_kilo_triangle_ms[method] · triangles / 1000 + per_mega_fragment_ms[method]
/// · fragments / 10⁶` on top of whatever the rest of the scene costs (which no choice changes),
/// where `fragments` is the fragment-shader invocations the object asks for ([`fragments`]).
/// Both costs are per method: Gouraud lights each vertex and interpolates a colour, flat and
/// Phong light each fragment (fit suite, 2026-12-22: 0.078 / 0.118 / 0.078 ms per thousand
/// triangles and 12.6 / 3.0 / 12.3 ms per million fragments, flat / Gouraud / Phong).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CostModel {
    /// ms per thousand triangles, flat, Gouraud, Phong.
    pub per_kilo_triangle_ms: [f64; 3],
    /// ms per million fragment-shader invocations, flat, Gouraud, Phong.
    pub per_mega_fragment_ms: [f64; 3],
}

/// The fragment-shader invocations an object covering `disc_px` pixels drawn with `triangles`
/// triangles asks for, on a rasteriser that shades the 4×4 blocks each triangle touches
/// (lavapipe: docs/renderer.md#work-counts), so that a fine mesh's tiny triangles each pay for
/// a block: its front-facing half, `n = triangles / 2`, of which at most about `disc_px` cover a
/// pixel centre (`m = n · disc_px / (n + disc_px)`), add `4 √(disc_px · m) + 12 m` to the
/// pixels covered. Fitted on the shape of `16 n (√a / 4 + 1)²` (blocks under a triangle of
/// area `a`); against the device's counts over the fit suite's 624 rows it is within 0.69–1.63×
/// (rms 12 % in log), `tests/work.rs` holds it to them.
pub fn fragments(disc_px: f64, triangles: u64) -> f64 {
    let disc = disc_px.max(0.0);
    let n = (triangles as f64 / 2.0).max(1.0);
    let m = n * disc / (n + disc).max(1e-9);
    disc + 4.0 * (disc * m).sqrt() + 12.0 * m
}

fn method_index(m: Shading) -> usize {
    match m {
        Shading::Flat => 0,
        Shading::Gouraud => 1,
        Shading::Phong => 2,
    }
}

/// The pixels an object of this extent draws: its bounding disc (the fit's estimate where a
/// row has no counted fragments).
#[cfg(not(target_arch = "wasm32"))]
fn disc_pixels(extent_px: f64) -> f64 {
    std::f64::consts::FRAC_PI_4 * extent_px * extent_px
}

impl AutoModel {
    /// The model the project ships (`lab/auto-model.json`). Should the embedded text not parse
    /// (a test guards it), every prediction is infinite and auto draws the finest Phong.
    pub fn builtin() -> &'static AutoModel {
        static MODEL: OnceLock<AutoModel> = OnceLock::new();
        MODEL.get_or_init(|| {
            serde_json::from_str(include_str!("../../lab/auto-model.json")).unwrap_or_else(|e| {
                log::error!("lab/auto-model.json does not parse: {e}");
                AutoModel::unfitted()
            })
        })
    }

    /// A model that predicts nothing (infinite error): auto then always draws the finest Phong.
    pub fn unfitted() -> Self {
        Self {
            description: "unfitted: every prediction is infinite".into(),
            fitted_on: Vec::new(),
            rows: 0,
            error: Vec::new(),
            cost: CostModel {
                per_kilo_triangle_ms: [0.0; 3],
                per_mega_fragment_ms: [0.0; 3],
            },
        }
    }

    /// The FLIP this object adds to the frame's mean, drawn with `method` at `segments`
    /// (conservative: the fit's worst residual included). Infinite without a fit for `method`.
    pub fn predict_flip(
        &self,
        inputs: &Inputs,
        coverage: f64,
        method: Shading,
        segments: u32,
    ) -> f64 {
        let Some(e) = self.error.iter().find(|e| e.method == method) else {
            return f64::INFINITY;
        };
        let x = feature_vector(inputs, segments);
        let ln: f64 = e.terms.to_array().iter().zip(x).map(|(c, x)| c * x).sum();
        let flip = coverage * ((ln + e.margin).exp() + e.floor.of(inputs.maps));
        let flip = if flip.is_nan() { f64::INFINITY } else { flip };
        // Per-fragment Phong is never less accurate than flat on the same mesh (flat is Phong's
        // lighting with the face normal: measured on all 234 pairs of the fit suite,
        // 2026-12-22). The two fits see different rows (each its own FIT_FLIP range) and can
        // say otherwise; the prediction keeps the fact.
        if method == Shading::Phong {
            flip.min(self.predict_flip(inputs, coverage, Shading::Flat, segments))
        } else {
            flip
        }
    }

    /// The part of the frame time this choice changes, ms.
    pub fn predict_ms(&self, inputs: &Inputs, method: Shading, triangles: u64) -> f64 {
        let m = method_index(method);
        self.cost.per_kilo_triangle_ms[m] * triangles as f64 / 1e3
            + self.cost.per_mega_fragment_ms[m] * fragments(inputs.disc_px, triangles) / 1e6
    }
}

/// What auto chose for one object; `Display` is the line `shadelab render` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AutoChoice {
    /// The object's JSON path (`objects[0]`).
    pub object: String,
    #[serde(skip)]
    pub index: usize,
    pub method: Shading,
    /// `None` where the geometry is the mesh's own (plane, cube, glTF, triangles).
    pub segments: Option<u32>,
    pub rings: Option<u32>,
    /// This object's predicted share of the frame's mean FLIP.
    pub predicted_flip: f64,
}

/// Two significant digits (`0.0021`, `0.13`), the way a budget is written.
fn two_digits(x: f64) -> String {
    if !x.is_finite() || x <= 0.0 {
        return format!("{x}");
    }
    let decimals = (1 - x.log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.decimals$}")
}

impl fmt::Display for AutoChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "auto: {}: {} ", self.object, self.method.name())?;
        match (self.segments, self.rings) {
            (Some(s), Some(r)) => write!(f, "{s}x{r}")?,
            _ => write!(f, "(its own geometry)")?,
        }
        write!(f, ", predicted FLIP {}", two_digits(self.predicted_flip))
    }
}

/// One configuration auto may give an object.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    method: Shading,
    tessellation: Option<(u32, u32)>,
    triangles: u64,
    ms: f64,
    flip: f64,
}

fn tessellation_of(mesh: &Mesh) -> Option<(u32, u32)> {
    match mesh {
        Mesh::Sphere {
            segments, rings, ..
        }
        | Mesh::Torus {
            segments, rings, ..
        } => Some((*segments, *rings)),
        _ => None,
    }
}

/// The segments of a UV sphere with this many triangles (s × s/2 quads make s² triangles):
/// how fine an imported mesh is, where it is known.
fn equivalent_segments(mesh: &Mesh) -> Option<u32> {
    let triangles = match mesh {
        Mesh::Triangles(t) => t.triangle_count(),
        // The built-in sphere is the 64×32 UV sphere; an uploaded asset is not known here.
        Mesh::Gltf(src) if src == "builtin:uv-sphere" => 2 * 64 * 32,
        _ => return None,
    };
    Some(((triangles as f64).sqrt() as u32).max(1))
}

/// The configurations auto may give `scene.objects[index]`, each with its predicted cost and
/// error, reduced to those no other is both cheaper and more accurate than, cheapest first.
fn candidates(
    scene: &Scene,
    index: usize,
    features: &ObjectFeatures,
    model: &AutoModel,
    steer: Steer,
) -> Vec<Candidate> {
    let object = &scene.objects[index];
    let material = scene.material_of(object);
    let inputs = Inputs::from(features);
    let coverage = features.disc_coverage;
    // Gouraud ignores bump and normal maps: whatever the model says, that is not the surface.
    let surface_maps = material.bump_map.is_some() || material.normal_map.is_some();
    let allowed: Vec<Shading> = Shading::ALL
        .into_iter()
        .filter(|m| !(surface_maps && *m == Shading::Gouraud))
        .collect();
    // A steer to one method the object cannot take leaves it all it can.
    let methods: Vec<Shading> = match steer.method {
        Some(m) if allowed.contains(&m) => vec![m],
        _ => allowed,
    };
    let mut all = Vec::new();
    match &object.mesh {
        Mesh::Sphere { .. } | Mesh::Torus { .. } => {
            for segments in LADDER {
                let rings = segments / 2;
                let triangles = 2 * u64::from(segments) * u64::from(rings);
                for &method in &methods {
                    all.push(Candidate {
                        method,
                        tessellation: Some((segments, rings)),
                        triangles,
                        ms: model.predict_ms(&inputs, method, triangles),
                        flip: model.predict_flip(&inputs, coverage, method, segments),
                    });
                }
            }
        }
        // Vertex normals are the face normals: Phong lights them exactly; flat the same up to
        // the rounding of its screen-derivative face normal (which tight highlights amplify),
        // Gouraud misses what falls inside a face. Phong, predicted at the fit's finest.
        // Per-fragment Phong is exact on them at any subdivision (measured: the lab's
        // spot-plane bound, max_abs 0 from 2 × 2 to 32 × 32; the cube within 1/255): predicted
        // 0, so a floor never takes the budget the objects on it need.
        Mesh::Plane { .. } | Mesh::Cube { .. } => {
            let triangles = object.mesh.triangle_count();
            all.push(Candidate {
                method: Shading::Phong,
                tessellation: None,
                triangles,
                ms: model.predict_ms(&inputs, Shading::Phong, triangles),
                flip: 0.0,
            });
        }
        mesh => {
            let triangles = mesh.triangle_count();
            for &method in &methods {
                let flip = match equivalent_segments(mesh) {
                    Some(s) => model.predict_flip(&inputs, coverage, method, s),
                    // Unknown fineness: only Phong, predicted as the fit's finest sphere.
                    None if method == Shading::Phong => {
                        model.predict_flip(&inputs, coverage, method, FINEST.0)
                    }
                    None => f64::INFINITY,
                };
                all.push(Candidate {
                    method,
                    tessellation: None,
                    triangles,
                    ms: model.predict_ms(&inputs, method, triangles),
                    flip,
                });
            }
        }
    }
    for c in &mut all {
        c.flip *= steer.scale;
    }
    // Nothing predicted (no fit for these methods): the finest, most per-fragment one.
    if all.iter().all(|c| !c.flip.is_finite()) {
        return all
            .into_iter()
            .max_by_key(|c| (c.triangles, method_index(c.method)))
            .into_iter()
            .collect();
    }
    all.retain(|c| c.flip.is_finite());
    // Cheapest first; among equal costs the finer, then the per-fragment method.
    all.sort_by(|a, b| {
        a.ms.total_cmp(&b.ms)
            .then(a.triangles.cmp(&b.triangles))
            .then(method_index(a.method).cmp(&method_index(b.method)))
    });
    let mut front: Vec<Candidate> = Vec::new();
    for c in all {
        if front.last().is_none_or(|last| c.flip < last.flip) {
            front.push(c);
        }
    }
    front
}

/// The FLIP an object that is not under auto adds to the frame, as the model sees it (0 where
/// the model has nothing to say: such an object's error is not auto's to spend).
fn fixed_flip(scene: &Scene, index: usize, features: &ObjectFeatures, model: &AutoModel) -> f64 {
    let object = &scene.objects[index];
    let method = scene.shading_of(object);
    if method == Shading::Phong && matches!(object.mesh, Mesh::Plane { .. } | Mesh::Cube { .. }) {
        return 0.0; // exact (see `candidates`)
    }
    let segments = tessellation_of(&object.mesh)
        .map(|(s, _)| s)
        .or_else(|| equivalent_segments(&object.mesh));
    match segments {
        Some(s) => {
            let flip =
                model.predict_flip(&Inputs::from(features), features.disc_coverage, method, s);
            if flip.is_finite() {
                flip
            } else {
                0.0
            }
        }
        None => 0.0,
    }
}

/// Resolves `"auto"`: the scene with every auto object given an explicit method (and, for a
/// sphere or torus, segments × rings), `render.shading` no longer `"auto"`, and one
/// [`AutoChoice`] per auto object. Objects not under auto are unchanged; a scene without auto
/// comes back as it is, with no choices.
///
/// Every auto object starts at its cheapest configuration; while the frame's predicted FLIP is
/// over `render.error_budget`, the object whose next step buys the most error per ms takes
/// it (never past the scene's triangle limit). If even the finest cannot meet the budget, the
/// finest is drawn and its prediction says so.
pub fn resolve(scene: &Scene, model: &AutoModel) -> (Scene, Vec<AutoChoice>) {
    let r = resolve_steered(scene, model, Steer::MODEL);
    (r.scene, r.choices)
}

/// How [`checked`] leans on the model: every predicted error times `scale` (the model's
/// error, as a frame's measurement shows it), and optionally every auto object drawn with one
/// `method` (where it can take it), so that a wrong ranking of methods is caught by measuring
/// each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Steer {
    pub scale: f64,
    pub method: Option<Shading>,
}

impl Steer {
    /// The model as fitted.
    pub const MODEL: Steer = Steer {
        scale: 1.0,
        method: None,
    };
}

/// A resolution and what the model predicts for it.
#[derive(Clone, Debug)]
pub struct Resolution {
    pub scene: Scene,
    pub choices: Vec<AutoChoice>,
    /// The predicted frame time the auto objects' choices add (ms; differences between
    /// resolutions of one scene are what it is for).
    pub predicted_ms: f64,
}

/// [`resolve`] with the model steered.
pub fn resolve_steered(scene: &Scene, model: &AutoModel, steer: Steer) -> Resolution {
    if !scene.uses_auto() {
        return Resolution {
            scene: scene.clone(),
            choices: Vec::new(),
            predicted_ms: 0.0,
        };
    }
    let features: Vec<ObjectFeatures> = (0..scene.objects.len())
        .filter_map(|i| object_features(scene, i))
        .collect();
    let auto: Vec<usize> = (0..scene.objects.len())
        .filter(|&i| scene.choice_of(&scene.objects[i]) == ShadingChoice::Auto)
        .collect();
    let fixed: f64 = (0..scene.objects.len())
        .filter(|i| !auto.contains(i))
        .map(|i| steer.scale * fixed_flip(scene, i, &features[i], model))
        .sum();
    let fixed_triangles: u64 = (0..scene.objects.len())
        .filter(|i| !auto.contains(i))
        .map(|i| scene.objects[i].mesh.triangle_count())
        .sum();
    let fronts: Vec<Vec<Candidate>> = auto
        .iter()
        .map(|&i| candidates(scene, i, &features[i], model, steer))
        .collect();
    let mut at = vec![0usize; auto.len()];
    let total = |at: &[usize]| -> (f64, u64) {
        fronts
            .iter()
            .zip(at)
            .fold((fixed, fixed_triangles), |(f, t), (front, &k)| {
                (f + front[k].flip, t + front[k].triangles)
            })
    };
    let budget = scene.render.error_budget;
    loop {
        let (flip, triangles) = total(&at);
        if flip <= budget {
            break;
        }
        let step = fronts
            .iter()
            .zip(&at)
            .enumerate()
            .filter(|(_, (front, &k))| k + 1 < front.len())
            .filter(|(_, (front, &k))| {
                triangles - front[k].triangles + front[k + 1].triangles <= MAX_TRIANGLES
            })
            .map(|(j, (front, &k))| {
                let (a, b) = (front[k], front[k + 1]);
                (j, (a.flip - b.flip) / (b.ms - a.ms).max(1e-9))
            })
            .max_by(|x, y| x.1.total_cmp(&y.1));
        match step {
            Some((j, _)) => at[j] += 1,
            None => break,
        }
    }

    let mut resolved = scene.clone();
    let mut choices = Vec::with_capacity(auto.len());
    let mut predicted_ms = 0.0;
    for ((&i, front), &k) in auto.iter().zip(&fronts).zip(&at) {
        let c = front[k];
        predicted_ms += c.ms;
        let object = &mut resolved.objects[i];
        object.shading = Some(ShadingChoice::Method(c.method));
        if let Some((s, r)) = c.tessellation {
            object.mesh.set_tessellation(s, r);
        }
        choices.push(AutoChoice {
            object: format!("objects[{i}]"),
            index: i,
            method: c.method,
            segments: c.tessellation.map(|t| t.0),
            rings: c.tessellation.map(|t| t.1),
            predicted_flip: c.flip,
        });
    }
    if resolved.render.shading == ShadingChoice::Auto {
        resolved.render.shading = ShadingChoice::Method(Shading::Phong);
    }
    resolved.tessellation_given.clear();
    Resolution {
        scene: resolved,
        choices,
        predicted_ms,
    }
}

/// The frame's predicted mean FLIP: the auto objects' choices plus what the others add.
pub fn predicted_frame_flip(scene: &Scene, model: &AutoModel, choices: &[AutoChoice]) -> f64 {
    let auto: f64 = choices.iter().map(|c| c.predicted_flip).sum();
    let fixed: f64 = (0..scene.objects.len())
        .filter(|i| !choices.iter().any(|c| c.index == *i))
        .filter_map(|i| Some(fixed_flip(scene, i, &object_features(scene, i)?, model)))
        .sum();
    auto + fixed
}

/// What to tell the user when auto's choice is predicted over the budget: no configuration it
/// knows was predicted within it, so it drew the most accurate it has.
pub fn over_budget_warning(
    scene: &Scene,
    model: &AutoModel,
    choices: &[AutoChoice],
) -> Option<String> {
    if choices.is_empty() {
        return None;
    }
    let predicted = predicted_frame_flip(scene, model, choices);
    let budget = scene.render.error_budget;
    (predicted > budget).then(|| {
        format!(
            "no configuration auto knows is predicted within the budget {budget} (the best: FLIP \
             {}); it draws the most accurate it predicts",
            two_digits(predicted)
        )
    })
}

/// `scene` resolved with the shipped model, borrowed when it has no auto object: what every
/// renderer draws.
pub fn resolved(scene: &Scene) -> std::borrow::Cow<'_, Scene> {
    if scene.uses_auto() {
        std::borrow::Cow::Owned(resolve(scene, AutoModel::builtin()).0)
    } else {
        std::borrow::Cow::Borrowed(scene)
    }
}

// ---- The measured check ----------------------------------------------------------------------

/// What [`checked`] settled on: the resolution drawn, and its error as measured.
#[cfg(not(target_arch = "wasm32"))]
#[derive(Clone, Debug)]
pub struct Checked {
    pub scene: Scene,
    pub choices: Vec<AutoChoice>,
    /// The frame's mean FLIP against the f64 ground truth, measured.
    pub flip_mean: f64,
    /// Whether it meets the budget; when none measured did, this is the most accurate.
    pub within_budget: bool,
    /// Resolutions rendered and measured to find it.
    pub measured: usize,
}

/// The model's errors are scaled by 2^(k/8) for k in this range while [`checked`] walks from
/// the coarsest resolution to the finest: 1/256 to 16 times what the model predicts (the fit's
/// scene-level residuals span e^-0.4 to e^+0.7 before its margin; the held-out scenes were
/// over-predicted 2-4x).
#[cfg(not(target_arch = "wasm32"))]
const CHECK_SCALE_EIGHTHS: std::ops::RangeInclusive<i32> = -64..=32;

/// `"auto"` with a measured check: the model proposes, the frame's FLIP against the f64 ground
/// truth decides. `measure` renders a resolved scene and returns its mean FLIP.
///
/// The model's ranking of configurations is kept but its level is not trusted: scaling every
/// predicted error by one factor gives a path of resolutions from the coarsest to the finest;
/// the coarsest on the path that measures within the budget is found by bisection. The walk is
/// made with the model's own mix of methods and with every auto object steered to each method
/// in turn (a model that ranks Gouraud wrongly is caught by measuring it); of the walks' finds,
/// the one predicted cheapest is drawn. About six renders a walk, fewer where walks share a
/// resolution. When nothing measured meets the budget, the most accurate measured is drawn
/// (`within_budget` false).
#[cfg(not(target_arch = "wasm32"))]
pub fn checked(
    scene: &Scene,
    model: &AutoModel,
    mut measure: impl FnMut(&Scene) -> anyhow::Result<f64>,
) -> anyhow::Result<Checked> {
    type Key = Vec<(Shading, Option<u32>)>;
    let key =
        |r: &Resolution| -> Key { r.choices.iter().map(|c| (c.method, c.segments)).collect() };
    let budget = scene.render.error_budget;
    let mut flips: std::collections::HashMap<Key, f64> = Default::default();
    let mut flip_of = |r: &Resolution| -> anyhow::Result<f64> {
        let k = key(r);
        if let Some(&f) = flips.get(&k) {
            return Ok(f);
        }
        let f = measure(&r.scene)?;
        flips.insert(k, f);
        Ok(f)
    };
    let mut within: Option<(Resolution, f64)> = None;
    let mut most_accurate: Option<(Resolution, f64)> = None;
    let steers = [
        None,
        Some(Shading::Flat),
        Some(Shading::Gouraud),
        Some(Shading::Phong),
    ];
    for method in steers {
        // The walk's distinct resolutions, coarsest first.
        let mut path: Vec<Resolution> = Vec::new();
        for k in CHECK_SCALE_EIGHTHS {
            let steer = Steer {
                scale: (f64::from(k) / 8.0).exp2(),
                method,
            };
            let r = resolve_steered(scene, model, steer);
            if path.last().is_none_or(|last| key(last) != key(&r)) {
                path.push(r);
            }
        }
        let Some(finest) = path.last() else { continue };
        let finest_flip = flip_of(finest)?;
        if most_accurate.as_ref().is_none_or(|(_, f)| finest_flip < *f) {
            most_accurate = Some((finest.clone(), finest_flip));
        }
        if finest_flip > budget {
            continue;
        }
        // The first on the path within the budget (the error falls along it).
        let (mut lo, mut hi) = (0, path.len() - 1);
        let mut hi_flip = finest_flip;
        while lo < hi {
            let mid = (lo + hi) / 2;
            let f = flip_of(&path[mid])?;
            if f <= budget {
                (hi, hi_flip) = (mid, f);
            } else {
                lo = mid + 1;
            }
        }
        let found = path.swap_remove(hi);
        if within
            .as_ref()
            .is_none_or(|(r, _)| found.predicted_ms < r.predicted_ms)
        {
            within = Some((found, hi_flip));
        }
    }
    let measured = flips.len();
    let (within_budget, (r, flip_mean)) = match (within, most_accurate) {
        (Some(w), _) => (true, w),
        (None, Some(m)) => (false, m),
        (None, None) => {
            let r = resolve_steered(scene, model, Steer::MODEL);
            let f = measure(&r.scene)?;
            (f <= budget, (r, f))
        }
    };
    Ok(Checked {
        scene: r.scene,
        choices: r.choices,
        flip_mean,
        within_budget,
        measured,
    })
}

/// [`checked`] on `gpu`: the f64 ground truth rendered once (with the scene's uploaded
/// `assets`), every resolution measured against it; what `shadelab render` and the server's
/// workers draw. With a `budget`, a check still measuring past it fails (the caller draws the
/// model's choice instead, within its render deadline).
#[cfg(not(target_arch = "wasm32"))]
pub fn checked_on(
    gpu: &mut crate::gpu::native::NativeRenderer,
    scene: &Scene,
    model: &AutoModel,
    assets: &dyn crate::texture::AssetLookup,
    budget: Option<std::time::Duration>,
) -> anyhow::Result<Checked> {
    let start = std::time::Instant::now();
    let truth = crate::reference::render_with(scene, assets, &Default::default())?;
    checked(scene, model, |s| {
        if let Some(budget) = budget.filter(|b| start.elapsed() > *b) {
            anyhow::bail!("the check took over {budget:?}");
        }
        let (image, _) = gpu.render_with_assets(s, Default::default(), assets)?;
        Ok(crate::metrics::compare(&truth, &image)?.flip_mean)
    })
}

// ---- Fitting ---------------------------------------------------------------------------------

/// Least squares `min |X b − y|² + λ|b|²` by the normal equations (a dozen unknowns), with a
/// small ridge so that a feature the rows never vary (no spot light in the data) gets 0
/// instead of a singular system.
#[cfg(not(target_arch = "wasm32"))]
fn least_squares<const N: usize>(xs: &[[f64; N]], ys: &[f64]) -> [f64; N] {
    let mut a = [[0.0; N]; N];
    let mut b = [0.0; N];
    for (x, &y) in xs.iter().zip(ys) {
        for i in 0..N {
            b[i] += x[i] * y;
            for j in 0..N {
                a[i][j] += x[i] * x[j];
            }
        }
    }
    // Relative to each column's own scale (pixels and triangles differ by 10⁶), plus a floor
    // for a column that is all zeros.
    for (i, row) in a.iter_mut().enumerate() {
        row[i] += 1e-9 * row[i] + 1e-12;
    }
    // Gaussian elimination with partial pivoting; the system is symmetric positive definite.
    for col in 0..N {
        let pivot = (col..N)
            .max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))
            .unwrap_or(col);
        a.swap(col, pivot);
        b.swap(col, pivot);
        let d = a[col][col];
        if d.abs() < 1e-300 {
            continue;
        }
        let pivot_row = a[col];
        for row in col + 1..N {
            let f = a[row][col] / d;
            for (x, p) in a[row].iter_mut().zip(pivot_row).skip(col) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        let s: f64 = (row + 1..N).map(|k| a[row][k] * x[k]).sum();
        x[row] = if a[row][row].abs() < 1e-300 {
            0.0
        } else {
            (b[row] - s) / a[row][row]
        };
    }
    x
}

/// A row's FLIP per unit of the frame covered.
#[cfg(not(target_arch = "wasm32"))]
fn per_coverage(row: &super::results::Row) -> f64 {
    row.flip_mean.max(FLIP_FLOOR) / row.coverage.max(COVERAGE_FLOOR)
}

/// The value the error model's power law is fitted to for a row: ln of its FLIP per unit of
/// frame covered above its maps' floor.
#[cfg(not(target_arch = "wasm32"))]
fn target(row: &super::results::Row, floor: &MapFloors) -> f64 {
    (per_coverage(row) - floor.of(&row.maps))
        .max(FLIP_FLOOR)
        .ln()
}

/// Each kind of map's error floor for `method`: per scene with that map, its finest row's FLIP
/// per coverage where the error has flattened (the finest within 1.5× of the row with half its
/// segments, two steps down the ladder: falling slower than segments^-0.6; a power law still
/// falling has no floor in sight), the median over those scenes; 0 without one.
#[cfg(not(target_arch = "wasm32"))]
fn map_floors(rows: &[super::results::Row], method: Shading) -> MapFloors {
    let floor_of = |kind: usize| -> f64 {
        let mut scenes: Vec<&str> = rows
            .iter()
            .filter(|r| r.method == method && r.segments.is_some() && map_kinds(&r.maps)[kind])
            .map(|r| r.scene.as_str())
            .collect();
        scenes.sort_unstable();
        scenes.dedup();
        let mut floors: Vec<f64> = scenes
            .iter()
            .filter_map(|scene| {
                let mut of: Vec<&super::results::Row> = rows
                    .iter()
                    .filter(|r| r.scene == *scene && r.method == method && r.segments.is_some())
                    .collect();
                of.sort_by_key(|r| r.segments);
                let finest = *of.last()?;
                let before = *of.get(of.len().checked_sub(3)?)?;
                (per_coverage(finest) * 1.5 >= per_coverage(before)).then(|| per_coverage(finest))
            })
            .collect();
        floors.sort_by(f64::total_cmp);
        floors.get(floors.len() / 2).copied().unwrap_or(0.0)
    };
    MapFloors {
        surface_map: floor_of(0),
        diffuse_map: floor_of(1),
        reflection: floor_of(2),
    }
}

/// Fits the model to lab rows (pure). Rows without a tessellation (cube, glTF) or that cover
/// nothing do not inform the error model; every row informs the cost model.
#[cfg(not(target_arch = "wasm32"))]
pub fn fit(rows: &[super::results::Row]) -> AutoModel {
    let mut error = Vec::new();
    for method in Shading::ALL {
        let floor = map_floors(rows, method);
        // Rows within twice their floor say more about the texture than about the facets.
        let used: Vec<&super::results::Row> = rows
            .iter()
            .filter(|r| r.method == method && r.segments.is_some() && r.coverage > 0.0)
            .filter(|r| r.flip_mean.is_finite() && r.extent_px > 0.0)
            .filter(|r| (FIT_FLIP.0..=FIT_FLIP.1).contains(&r.flip_mean))
            .filter(|r| per_coverage(r) > 2.0 * floor.of(&r.maps))
            .collect();
        if used.is_empty() {
            continue;
        }
        let xs: Vec<[f64; TERMS]> = used
            .iter()
            .map(|r| {
                let inputs = Inputs {
                    extent_px: r.extent_px,
                    disc_px: disc_pixels(r.extent_px),
                    shininess: r.shininess,
                    lights: &r.lights,
                    maps: &r.maps,
                };
                feature_vector(&inputs, r.segments.unwrap_or(1))
            })
            .collect();
        let ys: Vec<f64> = used.iter().map(|r| target(r, &floor)).collect();
        let b = least_squares(&xs, &ys);
        let mut residuals: Vec<f64> = xs
            .iter()
            .zip(&ys)
            .map(|(x, y)| y - x.iter().zip(b).map(|(x, b)| x * b).sum::<f64>())
            .collect();
        residuals.sort_by(f64::total_cmp);
        let at = ((residuals.len() as f64 * MARGIN_QUANTILE).ceil() as usize)
            .clamp(1, residuals.len())
            - 1;
        let margin = residuals[at].max(0.0);
        error.push(MethodError {
            method,
            terms: Terms::from_array(b),
            margin,
            rows: used.len(),
            floor,
        });
    }

    // Cost, scene by scene: ms ~ Σ_m [method = m]·(k_m·kilo-triangles + c_m·mega-fragments)
    // plus one constant per scene (what the rest of the scene costs), the fragments the device
    // counted (pipeline statistics) where the row has them. Least squares on the relative
    // error (weights 1/ms², so a 1 ms frame counts as much as a 100 ms one), the per-scene
    // constants partialled out by subtracting each scene's weighted means.
    let mut scenes: Vec<&str> = rows.iter().map(|r| r.scene.as_str()).collect();
    scenes.sort_unstable();
    scenes.dedup();
    const COST: usize = 6;
    let features = |r: &super::results::Row| {
        let counted = r.fragment_invocations.map(|f| f as f64);
        let f = counted.unwrap_or_else(|| fragments(disc_pixels(r.extent_px), r.triangles));
        let m = method_index(r.method);
        let mut x = [0.0; COST];
        x[m] = r.triangles as f64 / 1e3;
        x[3 + m] = f / 1e6;
        x
    };
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for scene in &scenes {
        let of: Vec<&super::results::Row> = rows
            .iter()
            .filter(|r| r.scene == *scene && r.frame_ms.is_finite() && r.frame_ms > 0.0)
            .collect();
        let weight = |r: &super::results::Row| 1.0 / (r.frame_ms * r.frame_ms);
        let total: f64 = of.iter().map(|r| weight(r)).sum();
        let mut mean_x = [0.0; COST];
        let mut mean_y = 0.0;
        for r in &of {
            let (x, w) = (features(r), weight(r) / total);
            for i in 0..COST {
                mean_x[i] += w * x[i];
            }
            mean_y += w * r.frame_ms;
        }
        for r in of {
            let (x, w) = (features(r), weight(r).sqrt());
            xs.push(std::array::from_fn::<f64, COST, _>(|i| {
                w * (x[i] - mean_x[i])
            }));
            ys.push(w * (r.frame_ms - mean_y));
        }
    }
    let c = least_squares(&xs, &ys);
    AutoModel {
        description: String::new(),
        fitted_on: scenes.iter().map(|s| s.to_string()).collect(),
        rows: rows.len(),
        error,
        cost: CostModel {
            per_kilo_triangle_ms: [c[0].max(0.0), c[1].max(0.0), c[2].max(0.0)],
            per_mega_fragment_ms: [c[3].max(0.0), c[4].max(0.0), c[5].max(0.0)],
        },
    }
}

/// Writes the model as pretty JSON (what `lab/auto-model.json` holds).
#[cfg(not(target_arch = "wasm32"))]
pub fn write_model(model: &AutoModel, path: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context as _;
    let text = serde_json::to_string_pretty(model)?;
    std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::lab::results::Row;
    use crate::scene::parse_scene;

    /// A row as the lab would record it, with the FLIP and time given.
    fn row(scene: &str, method: Shading, segments: u32, extent_px: f64, shininess: f64) -> Row {
        Row {
            triangles: 2 * u64::from(segments) * u64::from(segments / 2),
            coverage: 0.2,
            extent_px,
            shininess,
            ..crate::lab::results::sample_row(scene, method, Some(segments))
        }
    }

    /// Known parameters: FLIP per coverage = exp(terms · features), time linear in triangles
    /// with a per-scene offset and a per-method pixel cost.
    fn synthetic(noise: f64) -> (Vec<Row>, Terms, CostModel) {
        let terms = Terms {
            intercept: -6.0,
            ln_facet_px: 1.3,
            ln_extent_px: -0.2,
            ln_shininess: 0.3,
            facet_x_shininess: 0.5,
            point: 0.0, // every row has a point light: the intercept carries it
            spot: 0.4,
            directional: 0.0,
            surface_map: 0.0,
            diffuse_map: -0.25,
            reflection: 0.0,
            surface_map_x_facet: 0.0,
            diffuse_map_x_facet: 0.2,
        };
        let cost = CostModel {
            per_kilo_triangle_ms: [0.02, 0.05, 0.03],
            per_mega_fragment_ms: [1.0, 3.0, 5.0],
        };
        let mut rows = Vec::new();
        let mut k = 0u32;
        for (scene, extent, alpha, lights, maps, base_ms) in [
            ("a", 60.0, 8.0, "point", "", 5.0),
            ("b", 120.0, 32.0, "point", "diffuse", 9.0),
            ("c", 200.0, 400.0, "point+spot", "diffuse", 2.0),
            ("d", 90.0, 3000.0, "point+spot", "", 7.0),
            ("e", 300.0, 1.0, "point", "", 4.0),
            ("f", 40.0, 100.0, "point+spot", "diffuse", 6.0),
            ("g", 150.0, 10.0, "point", "", 3.0),
        ] {
            for method in Shading::ALL {
                for segments in LADDER {
                    let mut r = row(scene, method, segments, extent, alpha);
                    r.lights = lights.into();
                    r.maps = maps.into();
                    let x = feature_vector(&Inputs::from_row(&r), segments);
                    let ln: f64 = terms.to_array().iter().zip(x).map(|(c, x)| c * x).sum();
                    // Deterministic "noise": a fixed pattern in ±noise.
                    k += 1;
                    let wobble = noise * ((f64::from(k) * 2.399).sin());
                    r.flip_mean = r.coverage * (ln + wobble).exp();
                    let f = fragments(disc_pixels(extent), r.triangles);
                    // Half the rows carry the device's count, half leave it to the estimate.
                    r.fragment_invocations = (k % 2 == 0).then_some(f.round() as u64);
                    let f = r.fragment_invocations.map_or(f, |n| n as f64);
                    let m = method_index(method);
                    r.frame_ms = base_ms
                        + cost.per_kilo_triangle_ms[m] * r.triangles as f64 / 1e3
                        + cost.per_mega_fragment_ms[m] * f / 1e6;
                    rows.push(r);
                }
            }
        }
        // Per method, a different error law: shift Gouraud and flat up.
        for r in &mut rows {
            r.flip_mean *= match r.method {
                Shading::Flat => 4.0,
                Shading::Gouraud => 2.0,
                Shading::Phong => 1.0,
            };
        }
        (rows, terms, cost)
    }

    impl<'a> Inputs<'a> {
        fn from_row(r: &'a Row) -> Self {
            Inputs {
                extent_px: r.extent_px,
                disc_px: disc_pixels(r.extent_px),
                shininess: r.shininess,
                lights: &r.lights,
                maps: &r.maps,
            }
        }
    }

    #[test]
    fn fit_recovers_known_parameters_from_synthetic_rows() {
        let (rows, terms, cost) = synthetic(0.0);
        let model = fit(&rows);
        assert_eq!(model.rows, rows.len());
        assert_eq!(model.fitted_on, ["a", "b", "c", "d", "e", "f", "g"]);
        for e in &model.error {
            let shift = match e.method {
                Shading::Flat => 4f64.ln(),
                Shading::Gouraud => 2f64.ln(),
                Shading::Phong => 0.0,
            };
            let got = e.terms.to_array();
            let mut want = terms.to_array();
            want[0] += shift;
            // Point is present in every row, so it and the intercept share one value.
            let (got0, want0) = (got[0] + got[5], want[0] + want[5]);
            assert!(
                (got0 - want0).abs() < 1e-5,
                "{:?}: {got0} vs {want0}",
                e.method
            );
            for i in (1..TERMS).filter(|&i| i != 5) {
                assert!(
                    (got[i] - want[i]).abs() < 1e-5,
                    "{:?} term {i}: {} vs {}",
                    e.method,
                    got[i],
                    want[i]
                );
            }
            // Exact data: what is left is the ridge's bias (measured 1.1e-6).
            assert!(
                e.margin < 1e-5,
                "exact data leaves no residual: {}",
                e.margin
            );
        }
        for m in 0..3 {
            let (got, want) = (
                model.cost.per_kilo_triangle_ms[m],
                cost.per_kilo_triangle_ms[m],
            );
            assert!((got - want).abs() < 1e-6, "method {m}: {got} vs {want}");
            let (got, want) = (
                model.cost.per_mega_fragment_ms[m],
                cost.per_mega_fragment_ms[m],
            );
            assert!((got - want).abs() < 1e-5, "method {m}: {got} vs {want}");
        }
    }

    #[test]
    fn the_margin_covers_its_quantile_of_the_rows_it_saw() {
        let (rows, _, _) = synthetic(0.3);
        let model = fit(&rows);
        let covered = |m: &AutoModel, method: Shading| {
            let of: Vec<&Row> = rows
                .iter()
                .filter(|r| r.method == method)
                .filter(|r| (FIT_FLIP.0..=FIT_FLIP.1).contains(&r.flip_mean))
                .collect();
            assert!(
                of.len() > 50,
                "{method:?}: {} rows in the fitted range",
                of.len()
            );
            let at_or_above = of
                .iter()
                .filter(|r| {
                    m.predict_flip(
                        &Inputs::from_row(r),
                        r.coverage,
                        r.method,
                        r.segments.unwrap(),
                    ) >= r.flip_mean * (1.0 - 1e-9)
                })
                .count();
            at_or_above as f64 / of.len() as f64
        };
        for method in Shading::ALL {
            let share = covered(&model, method);
            // The margin is the 90th percentile residual: 90 % of the fitted rows, to the row.
            assert!(
                (MARGIN_QUANTILE..MARGIN_QUANTILE + 0.02).contains(&share),
                "{method:?}: {share}"
            );
        }
        assert!(
            model.error.iter().all(|e| e.margin > 0.1),
            "noise leaves a margin"
        );
        // Negative control: without the margin about half the rows are under-predicted.
        let mut bare = model.clone();
        for e in &mut bare.error {
            e.margin = 0.0;
        }
        for method in Shading::ALL {
            let share = covered(&bare, method);
            assert!((0.3..0.7).contains(&share), "{method:?}: {share}");
        }
    }

    #[test]
    fn resolve_follows_the_model_never_over_budget_and_cheaper_when_it_can() {
        let (rows, _, _) = synthetic(0.0);
        let model = fit(&rows);
        let scene = |scale: f64, budget: f64| {
            parse_scene(&format!(
                r#"{{"image": {{"width": 256, "height": 256}},
                    "render": {{"shading": "auto", "error_budget": {budget}}},
                    "lights": [{{"type": "point", "position": [2, 2, 3]}}],
                    "objects": [{{"mesh": {{"sphere": {{}}}}, "transform": {{"scale": {scale}}}}},
                                {{"mesh": {{"torus": {{}}}}, "transform": {{"translate": [2, 0, -3]}}}}]}}"#
            ))
            .unwrap()
        };
        let triangles =
            |s: &Scene| -> u64 { s.objects.iter().map(|o| o.mesh.triangle_count()).sum() };
        let mut last = u64::MAX;
        for budget in [0.0005, 0.001, 0.004, 0.02, 0.1] {
            let s = scene(1.0, budget);
            let (resolved, choices) = resolve(&s, &model);
            let predicted = predicted_frame_flip(&s, &model, &choices);
            assert!(predicted <= budget, "{budget}: {predicted} {choices:?}");
            let t = triangles(&resolved);
            assert!(
                t <= last,
                "a larger budget never costs more triangles: {t} > {last}"
            );
            last = t;
        }
        let big = triangles(&resolve(&scene(1.0, 0.002), &model).0);
        let small = triangles(&resolve(&scene(0.2, 0.002), &model).0);
        assert!(small <= big, "{small} > {big}");
        // An impossible budget: the finest Phong, and its prediction over budget says so.
        let (resolved, choices) = resolve(&scene(1.0, 1e-9), &model);
        assert!(choices
            .iter()
            .all(|c| c.method == Shading::Phong && c.segments == Some(512)));
        assert!(!resolved.uses_auto());
        // The unfitted model predicts nothing: the finest Phong everywhere.
        let (_, choices) = resolve(&scene(1.0, 0.5), &AutoModel::unfitted());
        assert!(choices
            .iter()
            .all(|c| c.segments == Some(512) && c.method == Shading::Phong));
    }

    /// `checked` in a made-up world whose error is `k · a_method / segments`: it finds the
    /// coarsest tessellation within the budget of the method it draws, whether the model
    /// over- or under-predicts that world, and measures a handful of resolutions to do it.
    /// Negative control: a world where nothing meets the budget draws the most accurate.
    #[test]
    fn the_measured_check_finds_the_coarsest_within_budget_whatever_the_models_level() {
        let scene = parse_scene(
            r#"{"image": {"width": 256, "height": 256},
                "render": {"shading": "auto", "error_budget": 0.005},
                "lights": [{"type": "point", "position": [2, 2, 3]}],
                "objects": [{"mesh": {"sphere": {}}}]}"#,
        )
        .unwrap();
        let model = AutoModel::builtin();
        let a = |m: Shading| match m {
            Shading::Flat => 2.0,
            Shading::Gouraud => 0.6,
            Shading::Phong => 0.3,
        };
        let drawn = |s: &Scene| -> (Shading, u32) {
            let o = &s.objects[0];
            let segments = tessellation_of(&o.mesh).expect("a sphere").0;
            (s.shading_of(o), segments)
        };
        let mut segments_at = Vec::new();
        for k in [0.1, 1.0, 5.0] {
            let world = |s: &Scene| {
                let (m, segments) = drawn(s);
                k * a(m) / f64::from(segments)
            };
            let mut renders = 0;
            let c = checked(&scene, model, |s| {
                renders += 1;
                Ok(world(s))
            })
            .unwrap();
            let (method, segments) = drawn(&c.scene);
            assert!(c.within_budget, "{k}: {c:?}");
            assert_eq!(c.flip_mean, world(&c.scene), "{k}");
            assert!(c.flip_mean <= 0.005, "{k}: {c:?}");
            // The next rung down the ladder of the same method is over the budget.
            let rung = LADDER.iter().position(|&s| s == segments).unwrap();
            if rung > 0 {
                let coarser = k * a(method) / f64::from(LADDER[rung - 1]);
                assert!(
                    coarser > 0.005,
                    "{k}: {method:?} {segments} is not the coarsest"
                );
            }
            assert_eq!(c.measured, renders, "each resolution measured once");
            assert!(renders <= 28, "{k}: {renders} renders");
            assert!(!c.scene.uses_auto());
            segments_at.push((k, method, segments, renders));
        }
        eprintln!("(k, method, segments, renders): {segments_at:?}");
        // Nothing within the budget: the most accurate measured, and it says so.
        let c = checked(&scene, model, |s| {
            let (m, segments) = drawn(s);
            Ok(1.0 + a(m) / f64::from(segments))
        })
        .unwrap();
        assert!(!c.within_budget);
        assert_eq!(drawn(&c.scene), (Shading::Phong, 512), "{c:?}");
        assert!(c.measured <= 4, "only each walk's finest: {c:?}");
    }

    #[test]
    fn the_shipped_model_parses_and_a_choice_prints_as_the_cli_line() {
        let text = include_str!("../../lab/auto-model.json");
        let model: AutoModel = serde_json::from_str(text).expect("lab/auto-model.json");
        assert_eq!(&model, AutoModel::builtin());
        let c = AutoChoice {
            object: "objects[2]".into(),
            index: 2,
            method: Shading::Gouraud,
            segments: Some(64),
            rings: Some(32),
            predicted_flip: 0.002_134,
        };
        assert_eq!(
            c.to_string(),
            "auto: objects[2]: gouraud 64x32, predicted FLIP 0.0021"
        );
        assert_eq!(
            serde_json::to_string(&c).unwrap(),
            r#"{"object":"objects[2]","method":"gouraud","segments":64,"rings":32,"predicted_flip":0.002134}"#
        );
    }
}
