//! The lab's rows and what it writes: `results.csv` and `results.json` (the same rows; the JSON
//! adds the machine, adapter, versions, the command, the feature costs and the bounds), and the
//! Pareto front of each scene. The columns are the contract's (`../shared/spec/interfaces.md`);
//! the ones after `pareto` are the project's own, kept for the charts, the report and the fit of
//! `"auto"`.

use crate::scene::{Shading, SpecularModel};
use serde::{Deserialize, Serialize};

/// One measured configuration: a scene's object drawn one way, its time and its error against
/// the f64 ground truth over the whole frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The scene's file stem (`lab/scenes/NAME.json`).
    pub scene: String,
    /// The object the configuration varies, as a JSON path (`objects[0]`).
    pub object: String,
    pub method: Shading,
    pub specular: SpecularModel,
    /// Segments and rings of a sphere or torus (a plane's subdivisions in `segments`), `None`
    /// where the project does not tessellate the mesh (cube, glTF, triangles).
    pub segments: Option<u32>,
    pub rings: Option<u32>,
    pub msaa: u32,
    /// The map or projection choice (`bump`, `normal`, `equirect`, `sphere`), or empty.
    pub variant: String,
    /// Triangles of the whole frame.
    pub triangles: u64,
    /// Median wall-clock time of the warm frames (render, submit, readback), ms.
    pub frame_ms: f64,
    /// Median GPU time from timestamp queries, ms, where the adapter has them.
    pub gpu_ms: Option<f64>,
    pub flip_mean: f64,
    /// `+∞` for an exact match (JSON `null`, CSV `inf`).
    #[serde(
        serialize_with = "crate::metrics::infinite_as_null",
        deserialize_with = "crate::metrics::null_as_infinite"
    )]
    pub psnr_db: f64,
    pub max_abs: u8,
    pub pct_over_1: f64,
    /// No other configuration of the same scene is both faster and more accurate (FLIP).
    pub pareto: bool,
    // --- the project's own columns ---
    pub mean_abs: f64,
    pub pct_over_2: f64,
    /// FLIP and the share over 1/255 counting only the pixels at least 2 pixels from the
    /// ground truth's silhouettes (where a tessellated outline cannot differ from the exact
    /// one): what the method costs inside the surfaces.
    pub flip_interior: f64,
    pub pct_over_1_interior: f64,
    /// Share (0..=1) of the frame's pixels the object covers in the ground truth.
    pub coverage: f64,
    /// The object's bounding sphere's projected diameter, in pixels.
    pub extent_px: f64,
    /// The object's material shininess α.
    pub shininess: f64,
    /// The light types of the scene, sorted and joined with `+` (`directional+point`).
    pub lights: String,
    /// The maps the object's material uses, joined with `+` (`bump+diffuse`), or empty.
    pub maps: String,
    /// The rendered frame and its diff heatmap against the ground truth, relative to the
    /// output folder.
    pub image: String,
    pub diff: String,
}

/// What one feature costs: the same scene with and without it, in the scene's specialised
/// pipeline and in the general sixteen-slot shader.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureCost {
    /// `point lights`, `spot lights`, `directional lights`, `diffuse map`, `bump map`, …
    pub feature: String,
    /// Light count (1, 4, 16), or 1 for a map.
    pub count: u32,
    pub specialised_ms: f64,
    pub general_ms: f64,
}

/// A bound the suite states, and whether the run kept it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundResult {
    /// What is bounded, in words (`phong from 64 segments on smooth-sphere: flip_mean ≤ 0.005`).
    pub name: String,
    pub holds: bool,
    /// The measured values, in words (`worst 0.0021 at 64×32`).
    pub measured: String,
}

/// Everything a lab run produced; written as `results.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LabResults {
    /// The command line that produced this run.
    pub command: String,
    pub suite: String,
    /// `false` when the run was interrupted (Ctrl-C): the rows are the configurations that
    /// finished, each whole.
    pub complete: bool,
    /// Host name, CPU count and model, OS.
    pub machine: String,
    pub adapter: String,
    /// `shadelab`, `wgpu`, `naga` versions.
    pub versions: std::collections::BTreeMap<String, String>,
    /// Warm frames timed per configuration (the median is reported).
    pub runs: usize,
    /// The error budget drawn on the charts (mean FLIP of the frame).
    pub budget: f64,
    /// Seconds the run took.
    pub seconds: f64,
    pub rows: Vec<Row>,
    pub features: Vec<FeatureCost>,
    pub bounds: Vec<BoundResult>,
    /// `"auto"` on the held-out scenes the fit never saw.
    pub auto: Vec<AutoEvaluation>,
    /// Each scene's floor: its frame drawn with the constant fragment shader `fs_floor`
    /// (`RenderOptions::floor`), timed like the configurations; drawn on its chart.
    #[serde(default)]
    pub floors: Vec<SceneFloor>,
}

/// What a scene's frame cannot go below on this adapter: the scene as written (its own meshes,
/// passes and readback) with a fragment shader that writes a constant, median warm frame, ms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneFloor {
    pub scene: String,
    pub frame_ms: f64,
}

/// `"auto"` measured on one held-out scene: what it chose, the FLIP it achieved against the
/// ground truth, and its frame time beside always-Phong at the finest tessellation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AutoEvaluation {
    pub scene: String,
    pub budget: f64,
    /// One line per object, as `shadelab render` prints it.
    pub choices: Vec<String>,
    pub predicted_flip: f64,
    pub flip_mean: f64,
    pub frame_ms: f64,
    /// The same scene, every object per-fragment Phong at 512 × 256 (the lab's finest).
    pub finest_phong_ms: f64,
    pub finest_phong_flip: f64,
}

/// Marks each row `pareto` when no other row of the same scene is both faster (frame time) and
/// more accurate (FLIP), one of them strictly.
pub fn mark_pareto(rows: &mut [Row]) {
    let keys: Vec<(String, f64, f64)> = rows
        .iter()
        .map(|r| (r.scene.clone(), r.frame_ms, r.flip_mean))
        .collect();
    for (i, row) in rows.iter_mut().enumerate() {
        let (scene, t, e) = &keys[i];
        row.pareto = !keys.iter().enumerate().any(|(j, (s, tj, ej))| {
            j != i && s == scene && tj <= t && ej <= e && (tj < t || ej < e)
        });
    }
}

/// A row of `scene`'s `objects[0]` drawn with `method` on `segments` × `segments / 2`, every
/// error zero (PSNR 40), coverage 0.3, 200 px, α 32, one point light, no images: the base the
/// unit tests override with what each is about.
#[cfg(test)]
pub(crate) fn sample_row(scene: &str, method: Shading, segments: Option<u32>) -> Row {
    Row {
        scene: scene.into(),
        object: "objects[0]".into(),
        method,
        specular: SpecularModel::Phong,
        segments,
        rings: segments.map(|s| s / 2),
        msaa: 1,
        variant: String::new(),
        triangles: 0,
        frame_ms: 0.0,
        gpu_ms: None,
        flip_mean: 0.0,
        psnr_db: 40.0,
        max_abs: 0,
        pct_over_1: 0.0,
        pareto: false,
        mean_abs: 0.0,
        pct_over_2: 0.0,
        flip_interior: 0.0,
        pct_over_1_interior: 0.0,
        coverage: 0.3,
        extent_px: 200.0,
        shininess: 32.0,
        lights: "point".into(),
        maps: String::new(),
        image: String::new(),
        diff: String::new(),
    }
}

/// The method's name as the contract spells it in the CSV.
pub fn method_name(shading: Shading) -> &'static str {
    match shading {
        Shading::Flat => "flat",
        Shading::Gouraud => "gouraud",
        Shading::Phong => "phong",
    }
}

pub fn specular_name(specular: SpecularModel) -> &'static str {
    match specular {
        SpecularModel::Phong => "phong",
        SpecularModel::Blinn => "blinn",
    }
}

/// The CSV columns, in order.
pub const CSV_COLUMNS: &[&str] = &[
    "scene",
    "object",
    "method",
    "specular",
    "segments",
    "rings",
    "msaa",
    "variant",
    "triangles",
    "frame_ms",
    "gpu_ms",
    "flip_mean",
    "psnr_db",
    "max_abs",
    "pct_over_1",
    "pareto",
    "mean_abs",
    "pct_over_2",
    "flip_interior",
    "pct_over_1_interior",
    "coverage",
    "extent_px",
    "shininess",
    "lights",
    "maps",
    "image",
    "diff",
];
