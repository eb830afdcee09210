//! `"auto"`: per object, the cheapest shading method and tessellation predicted to keep the
//! whole frame's mean FLIP within `render.error_budget`.
//!
//! A render-time concern between the scene and the renderers: the CLI, the server and the
//! browser resolve a scene once ([`resolve`], [`resolved`]) and hand the renderers an ordinary
//! scene; `gpu` and `reference` import nothing from the lab. The lab fits the model
//! (`lab::auto_fit::fit`) and checks it against the f64 ground truth (`lab::auto_fit::checked`).
//!
//! The model ([`AutoModel`], data in `lab/auto-model.json`, embedded) has two halves:
//! - error: per method, `ln(flip_mean / coverage)` (the FLIP an object adds to the frame, per
//!   unit of the frame it covers) is linear in the object's features ([`Coefficients`]): its facet
//!   size on screen, its size, its shininess, the scene's light types and its maps. The fit is
//!   least squares in log space, then shifted up by a high quantile of its residuals
//!   (`lab::auto_fit::MARGIN_QUANTILE`), so that most rows it was fitted on are predicted at or above what
//!   was measured.
//!   A map adds a floor no tessellation removes ([`MapFloors`]), and Phong is never
//!   predicted above flat on the same mesh.
//! - cost: frame time is linear, per method, in the triangles and in the fragment-shader
//!   invocations ([`fragments`]: a fine mesh's tiny triangles each pay for a 4×4 block), scene
//!   by scene, so only the differences between configurations count.
//!
//! [`resolve`] turns a scene with `"auto"` into an ordinary scene: every auto object gets an
//! explicit method and, for spheres and tori, segments × rings from a fixed ladder; other
//! meshes keep their geometry. Pure data, no GPU: the browser runs it too. The lab's `checked`
//! keeps the model's ranking but not its level: it walks the resolutions the model gives at
//! scaled error levels and draws the coarsest that measures within the budget against the f64
//! ground truth (what `shadelab render` and the lab's judgement draw).
//! `crate::lab::regret` measures a resolved scene on the adapter against the f64 ground truth
//! and against the cheapest configuration that meets the budget.

pub mod regressors;

use crate::scene::{Mesh, Scene, Shading, ShadingChoice, MAX_TRIANGLES};
use regressors::{object_features, ObjectFeatures};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::OnceLock;

/// Segments tried for a sphere or torus, coarsest first; rings are half as many.
pub const LADDER: [u32; 13] = [8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512];
/// The lab's finest tessellation (segments × rings).
pub const FINEST: (u32, u32) = (512, 256);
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
    pub terms: Coefficients,
    /// The `lab::auto_fit::MARGIN_QUANTILE` quantile of the fit's residuals (ln units, ≥ 0): added to every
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
    pub fn of(&self, maps: &str) -> f64 {
        let floors = [self.surface_map, self.diffuse_map, self.reflection];
        map_kinds(maps)
            .into_iter()
            .zip(floors)
            .filter_map(|(has, f)| has.then_some(f))
            .sum()
    }
}

/// Whether `name` is in a `+`-joined list (`bump+diffuse`, `point+spot`).
pub(crate) fn listed(list: &str, name: &str) -> bool {
    list.split('+').any(|x| x == name)
}

/// The kinds of map the model tells apart, in [`MapFloors`]' order: a surface map (bump or
/// normal), a diffuse map, a reflection.
pub(crate) fn map_kinds(maps: &str) -> [bool; 3] {
    [
        listed(maps, "bump") || listed(maps, "normal"),
        listed(maps, "diffuse"),
        listed(maps, "reflection"),
    ]
}

/// The coefficients of the error model's features, one per feature (see [`regressor_vector`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Coefficients {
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

pub const REGRESSORS: usize = 13;

impl Coefficients {
    pub fn to_array(self) -> [f64; REGRESSORS] {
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

    pub fn from_array(a: [f64; REGRESSORS]) -> Self {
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

/// The features the error model multiplies by [`Coefficients`], in its order.
pub fn regressor_vector(inputs: &Inputs, segments: u32) -> [f64; REGRESSORS] {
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
/// (rms 12 % in log), `tests/it/work.rs` holds it to them.
pub fn fragments(disc_px: f64, triangles: u64) -> f64 {
    let disc = disc_px.max(0.0);
    let n = (triangles as f64 / 2.0).max(1.0);
    let m = n * disc / (n + disc).max(1e-9);
    disc + 4.0 * (disc * m).sqrt() + 12.0 * m
}

pub(crate) fn method_index(m: Shading) -> usize {
    match m {
        Shading::Flat => 0,
        Shading::Gouraud => 1,
        Shading::Phong => 2,
    }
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
        let x = regressor_vector(inputs, segments);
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
struct Configuration {
    method: Shading,
    tessellation: Option<(u32, u32)>,
    triangles: u64,
    ms: f64,
    flip: f64,
}

pub fn tessellation_of(mesh: &Mesh) -> Option<(u32, u32)> {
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
) -> Vec<Configuration> {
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
                    all.push(Configuration {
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
            all.push(Configuration {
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
                all.push(Configuration {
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
    let mut front: Vec<Configuration> = Vec::new();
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
    let fronts: Vec<Vec<Configuration>> = auto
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
