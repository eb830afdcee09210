//! The bounds a run is judged by: each suite bound's check ([`Bound::check`]: `within`,
//! `falls`, auto's regret and budget on the held-out scenes) and the timing bounds every run
//! keeps (the A/A control agrees; nothing is faster than its scene's floor).

use crate::lab::results::*;
use crate::lab::suite::*;
use crate::scene::{Shading, SpecularModel};
use crate::timing::AaControl;

/// A numeric column of a row, by its CSV name.
pub fn metric(row: &Row, name: &str) -> Option<f64> {
    serde_json::to_value(row).ok()?.get(name)?.as_f64()
}

pub(super) fn number(v: f64) -> String {
    if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

/// Evaluates the suite's bounds on the run's rows ([`Bound::check`]), then the timing bounds
/// every run keeps. With `partial` (a filtered or interrupted run), a bound none of whose rows
/// were measured is left out rather than failed.
pub fn check_bounds(suite: &Suite, results: &LabResults, partial: bool) -> Vec<BoundResult> {
    let mut out: Vec<BoundResult> = suite
        .bounds
        .iter()
        .filter_map(|b| b.check(results, partial))
        .collect();
    out.extend(timing_bounds(results));
    out
}

impl Bound {
    /// Whether the run keeps this bound, and what it measured; `None` when `partial` and none
    /// of its rows were measured.
    pub fn check(&self, results: &LabResults, partial: bool) -> Option<BoundResult> {
        let rows = &results.rows;
        match self {
            Bound::Within {
                scenes,
                method,
                min_segments,
                msaa,
                specular,
                metric: name,
                max,
                ..
            } => within(
                rows,
                scenes,
                *method,
                *min_segments,
                *msaa,
                *specular,
                name,
                *max,
                partial,
            ),
            Bound::Falls {
                scenes,
                method,
                min_segments,
                metric: name,
                slack,
                ..
            } => falls(rows, scenes, *method, *min_segments, name, *slack, partial),
            Bound::AutoRegret { max, .. } => auto_regret(results, *max, partial),
            Bound::AutoWithinBudget { .. } => auto_within_budget(results, partial),
        }
    }
}

/// A bound on the held-out scenes when none was evaluated (a whole run fails it).
fn nothing_evaluated(label: String) -> BoundResult {
    BoundResult {
        name: label,
        holds: false,
        measured: "no held-out scene was evaluated".into(),
    }
}

/// [`Bound::Within`]: the worst of the bound's rows against `max`.
#[allow(clippy::too_many_arguments)]
fn within(
    rows: &[Row],
    scenes: &[String],
    method: Shading,
    min_segments: u32,
    msaa: Option<u32>,
    specular: Option<SpecularModel>,
    name: &str,
    max: f64,
    partial: bool,
) -> Option<BoundResult> {
    let picked: Vec<&Row> = rows
        .iter()
        .filter(|r| {
            scenes.contains(&r.scene)
                && r.method == method
                && r.segments.is_none_or(|s| s >= min_segments)
                && msaa.is_none_or(|m| r.msaa == m)
                && specular.is_none_or(|s| r.specular == s)
        })
        .collect();
    let mut only = String::new();
    if let Some(m) = msaa {
        only += &format!(", MSAA {m}");
    }
    if let Some(s) = specular {
        only += &format!(", {} specular", specular_name(s));
    }
    let from = if min_segments > 0 {
        format!(" from {min_segments} segments")
    } else {
        String::new()
    };
    let label = format!(
        "{}{from}{only} on {}: {name} ≤ {}",
        method_name(method),
        scenes.join(", "),
        number(max)
    );
    if picked.is_empty() {
        return (!partial).then(|| BoundResult {
            name: label,
            holds: false,
            measured: "no rows were measured".into(),
        });
    }
    let worst = picked
        .iter()
        .filter_map(|r| metric(r, name).map(|v| (v, r)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let (holds, measured) = match worst {
        Some((v, r)) => (
            v <= max,
            format!(
                "worst {} ({}{} {}{}) over {} rows",
                number(v),
                r.scene,
                match (r.segments, r.rings) {
                    (Some(s), Some(g)) => format!(" {s}×{g}"),
                    _ => String::new(),
                },
                specular_name(r.specular),
                if r.variant.is_empty() {
                    String::new()
                } else {
                    format!(" {}", r.variant)
                },
                picked.len()
            ),
        ),
        None => (false, format!("no numeric column {name:?}")),
    };
    Some(BoundResult {
        name: label,
        holds,
        measured,
    })
}

/// [`Bound::Falls`]: each series along rising segments never rises beyond `slack`.
#[allow(clippy::too_many_arguments)]
fn falls(
    rows: &[Row],
    scenes: &[String],
    method: Shading,
    min_segments: u32,
    name: &str,
    slack: f64,
    partial: bool,
) -> Option<BoundResult> {
    let from = if min_segments > 0 {
        format!(" from {min_segments} segments")
    } else {
        String::new()
    };
    let label = format!(
        "{} on {}: {name} falls as tessellation rises{from} (slack {:.0} %)",
        method_name(method),
        scenes.join(", "),
        slack * 100.0
    );
    let mut series: std::collections::BTreeMap<String, Vec<(u32, f64)>> = Default::default();
    for r in rows.iter().filter(|r| {
        scenes.contains(&r.scene)
            && r.method == method
            && r.segments.is_some_and(|s| s >= min_segments)
    }) {
        let key = format!(
            "{} {} msaa{} {}",
            r.scene,
            specular_name(r.specular),
            r.msaa,
            r.variant
        );
        if let (Some(s), Some(v)) = (r.segments, metric(r, name)) {
            series.entry(key).or_default().push((s, v));
        }
    }
    series.retain(|_, s| s.len() >= 2);
    if series.is_empty() {
        return (!partial).then(|| BoundResult {
            name: label,
            holds: false,
            measured: "fewer than two tessellations were measured".into(),
        });
    }
    let mut broken = Vec::new();
    let mut summary = Vec::new();
    for (key, mut s) in series {
        s.sort_by_key(|p| p.0);
        for pair in s.windows(2) {
            if pair[1].1 > pair[0].1 * (1.0 + slack) + 1e-12 {
                broken.push(format!(
                    "{key}: {} at {} > {} at {}",
                    number(pair[1].1),
                    pair[1].0,
                    number(pair[0].1),
                    pair[0].0
                ));
            }
        }
        let (first, last) = (s[0], s[s.len() - 1]);
        if last.1 >= first.1 && first.1 > 0.0 {
            broken.push(format!(
                "{key}: finest {} not below coarsest {}",
                number(last.1),
                number(first.1)
            ));
        }
        summary.push(format!(
            "{} {} → {}",
            key.trim(),
            number(first.1),
            number(last.1)
        ));
    }
    Some(BoundResult {
        name: label,
        holds: broken.is_empty(),
        measured: if broken.is_empty() {
            summary.join("; ")
        } else {
            broken.join("; ")
        },
    })
}

/// [`Bound::AutoRegret`]: auto within `max`× the cheapest on every held-out scene.
#[allow(clippy::too_many_arguments)]
fn auto_regret(results: &LabResults, max: f64, partial: bool) -> Option<BoundResult> {
    let label = format!(
        "auto: within {max}× the cheapest configuration that meets the budget (exhaustive search) on every held-out scene"
    );
    if results.auto.is_empty() {
        return (!partial).then(|| nothing_evaluated(label));
    }
    let words = |a: &AutoEvaluation| match &a.cheapest {
        Some(c) => format!(
            "{}: {:.2}× ({:.2} ms [{:.2}, {:.2}] against {} {:.2} ms [{:.2}, {:.2}])",
            a.scene,
            a.auto_over_cheapest.unwrap_or(f64::NAN),
            a.timing.median,
            a.timing.lo,
            a.timing.hi,
            c.configuration,
            c.timing.median,
            c.timing.lo,
            c.timing.hi
        ),
        None => format!("{}: nothing searched meets the budget", a.scene),
    };
    let over: Vec<String> = results
        .auto
        .iter()
        .filter(|a| a.timing.lo > max * a.cheapest.as_ref().map_or(f64::INFINITY, |c| c.timing.hi))
        .map(words)
        .collect();
    let worst = results
        .auto
        .iter()
        .filter(|a| a.auto_over_cheapest.is_some())
        .max_by(|a, b| {
            a.auto_over_cheapest
                .unwrap_or(0.0)
                .total_cmp(&b.auto_over_cheapest.unwrap_or(0.0))
        });
    Some(BoundResult {
        name: label,
        holds: over.is_empty(),
        measured: if over.is_empty() {
            worst.map_or("no scene had a cheapest".into(), |a| {
                format!("{} scenes; the worst {}", results.auto.len(), words(a))
            })
        } else {
            over.join("; ")
        },
    })
}

/// [`Bound::AutoWithinBudget`]: auto's measured FLIP within its budget on every held-out scene.
#[allow(clippy::too_many_arguments)]
fn auto_within_budget(results: &LabResults, partial: bool) -> Option<BoundResult> {
    let label = "auto: achieved FLIP ≤ budget on every held-out scene".to_string();
    if results.auto.is_empty() {
        return (!partial).then(|| nothing_evaluated(label));
    }
    let over: Vec<String> = results
        .auto
        .iter()
        .filter(|a| a.flip_mean > a.budget)
        .map(|a| {
            format!(
                "{}: {} > {}",
                a.scene,
                number(a.flip_mean),
                number(a.budget)
            )
        })
        .collect();
    let worst = results
        .auto
        .iter()
        .map(|a| a.flip_mean / a.budget)
        .fold(0.0, f64::max);
    Some(BoundResult {
        name: label,
        holds: over.is_empty(),
        measured: if over.is_empty() {
            format!(
                "{} scenes, worst at {:.0} % of its budget",
                results.auto.len(),
                worst * 100.0
            )
        } else {
            over.join("; ")
        },
    })
}

/// The bounds every run keeps whatever its suite says: each scene's A/A control agrees (the
/// two copies' intervals overlap), and no configuration is faster than its scene's floor
/// beyond both intervals (the floor draws the same geometry with a constant fragment shader).
pub fn timing_bounds(results: &LabResults) -> Vec<BoundResult> {
    let mut out = Vec::new();
    if !results.timings.is_empty() {
        let failed: Vec<String> = results
            .timings
            .iter()
            .filter(|t| !t.aa.agree)
            .map(|t| aa_words(&t.aa))
            .collect();
        out.push(BoundResult {
            name: format!("{TIMING_BOUND}every scene's A/A control agrees (one configuration timed twice under two names, interleaved)"),
            holds: failed.is_empty(),
            measured: if failed.is_empty() {
                results
                    .aa_control
                    .as_ref()
                    .map_or(String::new(), |aa| {
                        format!("{} scenes; the widest apart: {}", results.timings.len(), aa_words(aa))
                    })
            } else {
                format!("too noisy to rank: {}", failed.join("; "))
            },
        });
    }
    if !results.floors.is_empty() {
        let below: Vec<String> = results
            .rows
            .iter()
            .filter_map(|r| {
                let f = results.floors.iter().find(|f| f.scene == r.scene)?;
                r.timing().faster_beyond(&f.timing).then(|| {
                    format!(
                        "{} {} {}: {:.2} ms [{:.2}, {:.2}] below the floor's {:.2} [{:.2}, {:.2}]",
                        r.scene,
                        method_name(r.method),
                        crate::lab::chart::row_label(r),
                        r.frame_ms,
                        r.frame_ms_lo,
                        r.frame_ms_hi,
                        f.timing.median,
                        f.timing.lo,
                        f.timing.hi
                    )
                })
            })
            .collect();
        let closest = results
            .rows
            .iter()
            .filter_map(|r| {
                let f = results.floors.iter().find(|f| f.scene == r.scene)?;
                Some((r.frame_ms / f.frame_ms, r))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        out.push(BoundResult {
            name: format!(
                "{TIMING_BOUND}no configuration's interval lies wholly below its scene's floor"
            ),
            holds: below.is_empty(),
            measured: if below.is_empty() {
                closest.map_or(String::new(), |(ratio, r)| {
                    format!(
                        "{} rows; the nearest, {} {} {}, at {ratio:.2}× its floor",
                        results.rows.len(),
                        r.scene,
                        method_name(r.method),
                        crate::lab::chart::row_label(r)
                    )
                })
            } else {
                below.join("; ")
            },
        });
    }
    out
}

fn aa_words(aa: &AaControl) -> String {
    format!(
        "{}: {:.2} ms [{:.2}, {:.2}] and {:.2} ms [{:.2}, {:.2}], ratio {:.3}",
        aa.configuration, aa.a.median, aa.a.lo, aa.a.hi, aa.b.median, aa.b.lo, aa.b.hi, aa.ratio
    )
}
