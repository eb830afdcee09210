//! The lab's side of `"auto"` (`crate::auto`): fitting its model to the lab's rows ([`fit`],
//! what `lab/auto-model.json` holds) and checking a resolution against the f64 ground truth on
//! the adapter ([`checked`], [`checked_on`]: what `shadelab render` and the server's workers
//! draw, since the model's level is not trusted).
//!
//! The files: this one (the fit), `check.rs` (the measured check).

mod check;

pub use check::{checked, checked_on, Checked};

use crate::auto::{
    fragments, map_kinds, method_index, regressor_vector, AutoModel, Coefficients, CostModel,
    Inputs, MapFloors, MethodError, REGRESSORS,
};
use crate::scene::Shading;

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
mod tests;
