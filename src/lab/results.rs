//! The lab's rows and what it writes: `results.csv` and `results.json` (the same rows; the JSON
//! adds the machine, adapter, versions, the command, the feature costs and the bounds), and the
//! Pareto front of each scene. The columns are the contract's (`../shared/spec/interfaces.md`);
//! the ones after `pareto` are the project's own, kept for the charts, the report and the fit of
//! `"auto"`.

use crate::scene::{Shading, SpecularModel};
use crate::timing::{AaControl, Estimate, Plan};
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
    /// Median wall-clock time of the timed frames (record, submit, read back a scene prepared
    /// once), ms; the configurations of a scene are timed interleaved (`crate::timing`).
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
    /// No other configuration of the same scene is faster beyond both timing intervals and at
    /// least as accurate (FLIP).
    pub pareto: bool,
    /// The 95 % interval of `frame_ms` (order statistics of the median) and the rounds timed.
    pub frame_ms_lo: f64,
    pub frame_ms_hi: f64,
    pub rounds: usize,
    // --- the project's own columns ---
    /// On the front only because the timing cannot tell it from a more accurate configuration
    /// that is at least as fast by the medians (the intervals overlap): a tie.
    pub pareto_tie: bool,
    /// The work the GPU is asked to do for one frame (`crate::gpu::work`): shader invocations
    /// and their size in naga expressions and statements. Deterministic. `None` where the
    /// adapter could not count.
    #[serde(default)]
    pub vertex_invocations: Option<u64>,
    #[serde(default)]
    pub fragment_invocations: Option<u64>,
    #[serde(default)]
    pub work: Option<u64>,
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
    /// Both timed interleaved with every other case: their intervals.
    pub specialised: Estimate,
    pub general: Estimate,
    /// The GPU work of each (deterministic; `None` where the adapter could not count).
    #[serde(default)]
    pub specialised_work: Option<u64>,
    #[serde(default)]
    pub general_work: Option<u64>,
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

/// How the names of the bounds every run keeps whatever its suite says begin
/// (`run::bounds::timing_bounds`: each scene's A/A control agrees; nothing beats its floor).
pub const TIMING_BOUND: &str = "timing: ";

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
    /// The run's A/A control: of every scene's, the one whose two copies differ most (each
    /// scene enters one configuration twice under two names). `agree` false: too noisy.
    pub aa_control: Option<AaControl>,
    /// Every scene's timing: its A/A control, rounds, whether it converged and was ranked.
    pub timings: Vec<SceneTiming>,
    /// How the configurations were timed (`crate::timing::Plan`).
    pub plan: Plan,
    /// The machine's load before and after, and what else was busy meanwhile.
    pub load: super::load::Load,
    /// The charts' x axis (`--x`): the frame time, or the deterministic work.
    #[serde(default)]
    pub x_axis: XAxis,
}

impl LabResults {
    /// The names of the bounds the run did not keep.
    pub fn failed_bounds(&self) -> Vec<&str> {
        self.bounds
            .iter()
            .filter(|b| !b.holds)
            .map(|b| b.name.as_str())
            .collect()
    }
}

/// What the error charts put on x.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum XAxis {
    /// `frame_ms` with its interval.
    #[default]
    Time,
    /// `work`: invocations × stage sizes, the same on every run and machine.
    Work,
}

/// What a scene's frame cannot go below on this adapter: the scene as written (its own meshes,
/// passes and readback) with a fragment shader that writes a constant, median warm frame, ms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneFloor {
    pub scene: String,
    pub frame_ms: f64,
    /// Timed interleaved with the scene's configurations: its interval.
    pub timing: Estimate,
}

/// One scene's A/A control and whether its rows could be ranked.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneTiming {
    pub scene: String,
    pub aa: AaControl,
    /// Configurations (the floor and the A/A copy included) timed interleaved.
    pub arms: usize,
    pub rounds: usize,
    /// Every interval within ±5 % of its median before the cap.
    pub converged: bool,
    /// `false` when the A/A control failed: the scene's chart says "too noisy to rank" and
    /// draws no front.
    pub ranked: bool,
}

/// `"auto"` measured on one held-out scene: what it chose, the FLIP it achieved against the
/// ground truth, and its frame time beside the cheapest configuration that meets the budget
/// (`crate::lab::regret`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AutoEvaluation {
    pub scene: String,
    pub budget: f64,
    /// One line per object, as `shadelab render` prints it.
    pub choices: Vec<String>,
    pub predicted_flip: f64,
    pub flip_mean: f64,
    pub frame_ms: f64,
    /// Auto's frame, timed interleaved with the exhaustive cheapest's.
    pub timing: Estimate,
    /// The cheapest configuration that meets the budget, found by exhaustive search over
    /// method × tessellation (every object under auto alike), measured, not predicted; `None`
    /// when none of them meets it.
    pub cheapest: Option<Cheapest>,
    /// `frame_ms / cheapest.frame_ms`.
    pub auto_over_cheapest: Option<f64>,
    /// Auto is slower than 1.25 × the cheapest beyond both intervals.
    pub over_regret_bound: bool,
    /// Configurations the exhaustive search measured.
    pub searched: usize,
    /// Resolutions auto's measured check rendered (`lab::auto_fit::checked`).
    #[serde(default)]
    pub checked: usize,
}

/// The exhaustive search's winner on one held-out scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cheapest {
    /// `phong 24x12` (every auto object), `plane phong` etc.
    pub configuration: String,
    pub flip_mean: f64,
    pub frame_ms: f64,
    pub timing: Estimate,
}

/// The Pareto rule with intervals, on (time, error) points: point `i` is dominated when some
/// other is faster beyond both intervals and at least as accurate. Returns, per point, whether
/// it is on the front and whether it is there only by a tie (some other point is more accurate
/// and, by the medians, at least as fast, but the intervals overlap). One rule for the lab and
/// the playground's sweep chart.
pub fn pareto_front(points: &[(Estimate, f64)]) -> Vec<(bool, bool)> {
    points
        .iter()
        .enumerate()
        .map(|(i, (t, e))| {
            let others = || points.iter().enumerate().filter(move |(j, _)| *j != i);
            let dominated = others().any(|(_, (tj, ej))| tj.faster_beyond(t) && ej <= e);
            let tie = !dominated
                && others()
                    .any(|(_, (tj, ej))| ej < e && tj.median <= t.median && !tj.faster_beyond(t));
            (!dominated, tie)
        })
        .collect()
}

/// Marks each row `pareto` (and `pareto_tie`) by [`pareto_front`] within its scene.
pub fn mark_pareto(rows: &mut [Row]) {
    let mut scenes: Vec<String> = rows.iter().map(|r| r.scene.clone()).collect();
    scenes.sort_unstable();
    scenes.dedup();
    for scene in scenes {
        let of: Vec<usize> = (0..rows.len())
            .filter(|&i| rows[i].scene == scene)
            .collect();
        let points: Vec<(Estimate, f64)> = of
            .iter()
            .map(|&i| (rows[i].timing(), rows[i].flip_mean))
            .collect();
        for (&i, (on, tie)) in of.iter().zip(pareto_front(&points)) {
            rows[i].pareto = on;
            rows[i].pareto_tie = tie;
        }
    }
}

impl Row {
    /// The row's time with its interval.
    pub fn timing(&self) -> Estimate {
        Estimate {
            median: self.frame_ms,
            lo: self.frame_ms_lo,
            hi: self.frame_ms_hi,
            rounds: self.rounds,
            converged: true,
        }
    }
}

/// A complete run of suite `quick` on "test" with `rows` and nothing else (budget 0.005, three
/// rounds, one second): the base the unit tests override with what each is about.
#[cfg(test)]
pub(crate) fn sample_results(rows: Vec<Row>) -> LabResults {
    LabResults {
        command: "shadelab lab".into(),
        suite: "quick".into(),
        complete: true,
        machine: "test".into(),
        adapter: "test".into(),
        versions: Default::default(),
        runs: 3,
        budget: 0.005,
        seconds: 1.0,
        rows,
        features: Vec::new(),
        bounds: Vec::new(),
        auto: Vec::new(),
        floors: Vec::new(),
        aa_control: None,
        timings: Vec::new(),
        plan: Plan::LAB,
        load: Default::default(),
        x_axis: Default::default(),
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
        frame_ms_lo: 0.0,
        frame_ms_hi: 0.0,
        rounds: 0,
        pareto_tie: false,
        vertex_invocations: None,
        fragment_invocations: None,
        work: None,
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
    "frame_ms_lo",
    "frame_ms_hi",
    "rounds",
    "pareto_tie",
    "vertex_invocations",
    "fragment_invocations",
    "work",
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

/// Whether the timing can tell the methods apart at the suite's size: over every pair of rows
/// that differ only in their method (same scene, object, tessellation, specular model, MSAA
/// and variant), how many the 95 % intervals separate, and the typical sizes of the difference
/// and of the interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MethodSeparation {
    pub pairs: usize,
    /// Pairs whose intervals do not overlap.
    pub separated: usize,
    /// Median of `|a − b| / min(a, b)` over the pairs, %.
    pub median_difference_pct: f64,
    /// Median half-width of the rows' intervals, % of their medians.
    pub median_half_width_pct: f64,
}

impl MethodSeparation {
    pub fn of(rows: &[Row]) -> Self {
        let same_but_method = |a: &Row, b: &Row| {
            a.method != b.method
                && (
                    &a.scene, &a.object, a.specular, a.segments, a.rings, a.msaa, &a.variant,
                ) == (
                    &b.scene, &b.object, b.specular, b.segments, b.rings, b.msaa, &b.variant,
                )
        };
        let timed: Vec<&Row> = rows.iter().filter(|r| r.frame_ms > 0.0).collect();
        let mut differences = Vec::new();
        let mut separated = 0;
        for (i, a) in timed.iter().enumerate() {
            for b in &timed[i + 1..] {
                if !same_but_method(a, b) {
                    continue;
                }
                differences.push((a.frame_ms - b.frame_ms).abs() / a.frame_ms.min(b.frame_ms));
                if a.frame_ms_hi < b.frame_ms_lo || b.frame_ms_hi < a.frame_ms_lo {
                    separated += 1;
                }
            }
        }
        let half_widths: Vec<f64> = timed
            .iter()
            .map(|r| (r.frame_ms_hi - r.frame_ms_lo) / (2.0 * r.frame_ms))
            .collect();
        MethodSeparation {
            pairs: differences.len(),
            separated,
            median_difference_pct: 100.0 * crate::timing::median(&differences),
            median_half_width_pct: 100.0 * crate::timing::median(&half_widths),
        }
    }
}

impl std::fmt::Display for MethodSeparation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} of {} pairs of rows that differ only in their method are told apart by their 95 % \
             intervals (median difference {:.1} %, median interval ±{:.1} %)",
            self.separated, self.pairs, self.median_difference_pct, self.median_half_width_pct
        )
    }
}

#[cfg(test)]
mod separation_tests {
    use super::*;

    fn timed(method: Shading, segments: u32, ms: f64, half: f64) -> Row {
        Row {
            frame_ms: ms,
            frame_ms_lo: ms - half,
            frame_ms_hi: ms + half,
            ..sample_row("s", method, Some(segments))
        }
    }

    /// Pairs are rows equal but for their method; separated means disjoint intervals.
    /// Negative control: overlapping intervals are not counted, nor rows that differ in more.
    #[test]
    fn only_same_mesh_method_pairs_count_and_only_disjoint_intervals_separate() {
        let rows = [
            timed(Shading::Flat, 16, 10.0, 0.5),
            timed(Shading::Phong, 16, 12.0, 0.5), // disjoint from flat 16
            timed(Shading::Gouraud, 16, 11.0, 0.6), // overlaps both
            timed(Shading::Phong, 32, 30.0, 0.5), // no partner on 32
        ];
        let s = MethodSeparation::of(&rows);
        assert_eq!(s.pairs, 3, "{s}");
        assert_eq!(s.separated, 1, "{s}");
        // Differences 20 %, 10 %, 9.1 %: the median is 10 %.
        assert!((s.median_difference_pct - 10.0).abs() < 1e-9, "{s}");
        // Half-widths 5 %, 4.17 %, 5.45 %, 1.67 %: the median of four.
        let expected = 100.0 * 0.5 * (0.5 / 10.0 + 0.5 / 12.0);
        assert!((s.median_half_width_pct - expected).abs() < 1e-9, "{s}");
    }
}
