//! The lab's side of `"auto"` (`crate::auto`): fitting its model to the lab's rows ([`fit`],
//! what `lab/auto-model.json` holds) and checking a resolution against the f64 ground truth on
//! the adapter ([`checked`], [`checked_on`]: what `shadelab render` and the server's workers
//! draw, since the model's level is not trusted).

use crate::auto::{
    fragments, map_kinds, method_index, regressor_vector, resolve_steered, AutoChoice, AutoModel,
    Coefficients, CostModel, Inputs, MapFloors, MethodError, Resolution, Steer, REGRESSORS,
};
use crate::scene::{Scene, Shading};

/// The share of the fit's rows predicted at or above their measurement: the margin added to
/// the least-squares fit is this quantile of its residuals (the worst residual, used before,
/// made every object as dear as the fit's worst case and auto bought 1.5–26× the triangles it
/// needed; a frame's FLIP sums many objects' and pixels' errors, whose misses partly cancel).
pub const MARGIN_QUANTILE: f64 = 0.9;
/// The error model is fitted on the rows whose frame FLIP lies in this range: where budgets
/// are (0.001 to 0.02), a decade either side. One power law over the whole ladder (8 × 4 at
/// FLIP 0.2 to 512 × 256 at 10⁻⁵) bends to fit both ends and is wrong near the budget, where
/// the choice is made; above the range a local fit over-predicts (the error saturates), which
/// is the safe side.
pub const FIT_FLIP: (f64, f64) = (1e-4, 0.05);
/// Below this the measured FLIP (and coverage) is rounding: the log fit is floored there.
const FLIP_FLOOR: f64 = 1e-6;
const COVERAGE_FLOOR: f64 = 1e-6;

/// The pixels an object of this extent draws: its bounding disc (the fit's estimate where a
/// row has no counted fragments).
fn disc_pixels(extent_px: f64) -> f64 {
    std::f64::consts::FRAC_PI_4 * extent_px * extent_px
}

// ---- The measured check ----------------------------------------------------------------------

/// What [`checked`] settled on: the resolution drawn, and its error as measured.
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
fn per_coverage(row: &super::results::Row) -> f64 {
    row.flip_mean.max(FLIP_FLOOR) / row.coverage.max(COVERAGE_FLOOR)
}

/// The value the error model's power law is fitted to for a row: ln of its FLIP per unit of
/// frame covered above its maps' floor.
fn target(row: &super::results::Row, floor: &MapFloors) -> f64 {
    (per_coverage(row) - floor.of(&row.maps))
        .max(FLIP_FLOOR)
        .ln()
}

/// Each kind of map's error floor for `method`: per scene with that map, its finest row's FLIP
/// per coverage where the error has flattened (the finest within 1.5× of the row with half its
/// segments, two steps down the ladder: falling slower than segments^-0.6; a power law still
/// falling has no floor in sight), the median over those scenes; 0 without one.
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
        let xs: Vec<[f64; REGRESSORS]> = used
            .iter()
            .map(|r| {
                let inputs = Inputs {
                    extent_px: r.extent_px,
                    disc_px: disc_pixels(r.extent_px),
                    shininess: r.shininess,
                    lights: &r.lights,
                    maps: &r.maps,
                };
                regressor_vector(&inputs, r.segments.unwrap_or(1))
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
            terms: Coefficients::from_array(b),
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
pub fn write_model(model: &AutoModel, path: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context as _;
    let text = serde_json::to_string_pretty(model)?;
    std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::auto::{predicted_frame_flip, resolve, tessellation_of, LADDER};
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
    fn synthetic(noise: f64) -> (Vec<Row>, Coefficients, CostModel) {
        let terms = Coefficients {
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
                    let x = regressor_vector(&Inputs::from_row(&r), segments);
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
            for i in (1..REGRESSORS).filter(|&i| i != 5) {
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
