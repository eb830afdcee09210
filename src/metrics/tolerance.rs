//! Tolerances: the bounds a comparison must meet, checked all at once.

use serde::{Deserialize, Serialize};

use super::Metrics;

/// Upper bounds on the metrics (and a lower bound on PSNR). `None` leaves a metric unchecked;
/// the default checks nothing. State each bound's reason beside it where it is used.
///
/// ```
/// use shadelab::metrics::Tolerance;
/// // lavapipe vs f64: rounding only.
/// let tol = Tolerance { max_abs: Some(2), pct_over_1: Some(1.0), ..Tolerance::default() };
/// # let _ = tol;
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tolerance {
    /// Largest allowed `max_abs`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_abs: Option<u8>,
    /// Largest allowed `pct_over_1`, in percent (0..=100).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pct_over_1: Option<f64>,
    /// Largest allowed `pct_over_2`, in percent (0..=100).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pct_over_2: Option<f64>,
    /// Largest allowed `flip_mean`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flip_mean: Option<f64>,
    /// Smallest allowed `psnr_db` (identical images, +∞, always pass).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub psnr_db_min: Option<f64>,
    /// Largest allowed `mean_abs`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_abs: Option<f64>,
}

/// `Ok(())` if `m` meets every bound in `tol`; otherwise a message naming every violated bound
/// with its value, e.g. `max_abs 20 > 2; psnr_db 22.11 dB < 40 dB`.
///
/// A NaN metric or bound counts as a violation, so a broken measurement never passes.
pub fn within(m: &Metrics, tol: &Tolerance) -> Result<(), String> {
    let mut violations = Vec::new();
    if let Some(bound) = tol.max_abs {
        if m.max_abs > bound {
            violations.push(format!("max_abs {} > {bound}", m.max_abs));
        }
    }
    let mut upper = |name: &str, value: f64, bound: Option<f64>, unit: &str| {
        if let Some(bound) = bound {
            if !at_most(value, bound) {
                violations.push(format!("{name} {value:.4}{unit} > {bound}{unit}"));
            }
        }
    };
    upper("mean_abs", m.mean_abs, tol.mean_abs, "");
    upper("pct_over_1", m.pct_over_1, tol.pct_over_1, " %");
    upper("pct_over_2", m.pct_over_2, tol.pct_over_2, " %");
    upper("flip_mean", m.flip_mean, tol.flip_mean, "");
    if let Some(bound) = tol.psnr_db_min {
        if !at_most(bound, m.psnr_db) {
            violations.push(format!("psnr_db {:.2} dB < {bound} dB", m.psnr_db));
        }
    }
    if violations.is_empty() {
        Ok(())
    } else {
        Err(violations.join("; "))
    }
}

/// The tolerance between a browser's frame and the server's `/api/render` of the same scene:
/// the bound the playground's Validate button states, read from the file the page itself
/// fetches (`static/tolerance.json`), with its stated reason. `textured` picks the wider bound
/// for scenes that sample a map or an environment.
pub fn browser_vs_server(textured: bool) -> (Tolerance, &'static str) {
    let file = browser_file();
    if textured {
        (file.textured.clone(), &file.textured_why)
    } else {
        (file.tolerance.clone(), &file.why)
    }
}

/// The bound on the worst pixel away from silhouettes between a browser's frame and the
/// server's (`interior` in `static/tolerance.json`): the whole frame's worst pixel may be 255
/// where the two rasterisers cover an edge pixel differently, an interior one may not.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InteriorBound {
    /// Pixels closer than this to a silhouette (of the f64 reference's object ids) are left out.
    pub mask_radius: u32,
    /// Largest allowed `max_abs` over the rest, for scenes without maps…
    pub max_abs: u8,
    /// …and for scenes that sample a map or an environment.
    pub textured_max_abs: u8,
    pub why: String,
}

impl InteriorBound {
    pub fn max_abs(&self, textured: bool) -> u8 {
        if textured {
            self.textured_max_abs
        } else {
            self.max_abs
        }
    }
}

pub fn browser_vs_server_interior() -> InteriorBound {
    browser_file().interior.clone()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BrowserFile {
    why: String,
    tolerance: Tolerance,
    textured_why: String,
    textured: Tolerance,
    interior: InteriorBound,
}

fn browser_file() -> &'static BrowserFile {
    static FILE: std::sync::OnceLock<BrowserFile> = std::sync::OnceLock::new();
    FILE.get_or_init(|| {
        serde_json::from_str(include_str!("../../static/tolerance.json"))
            .expect("static/tolerance.json is a valid tolerance file")
    })
}

/// `value <= bound`, false when either is NaN: the test is phrased as "passes" so that NaN fails.
fn at_most(value: f64, bound: f64) -> bool {
    value <= bound
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics() -> Metrics {
        Metrics {
            width: 4,
            height: 4,
            pixels: 16,
            max_abs: 3,
            mean_abs: 0.5,
            rmse: 1.0,
            psnr_db: 48.13,
            pct_over_1: 10.0,
            pct_over_2: 5.0,
            flip_mean: 0.02,
        }
    }

    #[test]
    fn default_checks_nothing() {
        assert_eq!(within(&metrics(), &Tolerance::default()), Ok(()));
    }

    #[test]
    fn bounds_are_inclusive() {
        let tol = Tolerance {
            max_abs: Some(3),
            pct_over_1: Some(10.0),
            pct_over_2: Some(5.0),
            flip_mean: Some(0.02),
            psnr_db_min: Some(48.13),
            mean_abs: Some(0.5),
        };
        assert_eq!(within(&metrics(), &tol), Ok(()));
    }

    #[test]
    fn every_violation_is_named() {
        let tol = Tolerance {
            max_abs: Some(2),
            pct_over_1: Some(9.0),
            pct_over_2: Some(4.0),
            flip_mean: Some(0.01),
            psnr_db_min: Some(50.0),
            mean_abs: Some(0.4),
        };
        let message = within(&metrics(), &tol).unwrap_err();
        for name in [
            "max_abs 3 > 2",
            "mean_abs",
            "pct_over_1",
            "pct_over_2",
            "flip_mean",
            "psnr_db 48.13 dB < 50 dB",
        ] {
            assert!(message.contains(name), "{name} missing from {message}");
        }
        assert_eq!(message.matches("; ").count(), 5, "{message}");
    }

    #[test]
    fn only_violated_bounds_are_named() {
        let tol = Tolerance {
            max_abs: Some(2),
            flip_mean: Some(1.0),
            ..Tolerance::default()
        };
        assert_eq!(within(&metrics(), &tol), Err("max_abs 3 > 2".to_string()));
    }

    #[test]
    fn nan_never_passes_and_infinite_psnr_always_does() {
        let mut m = metrics();
        m.flip_mean = f64::NAN;
        let tol = Tolerance {
            flip_mean: Some(1.0),
            ..Tolerance::default()
        };
        assert!(within(&m, &tol).is_err());
        m.psnr_db = f64::INFINITY;
        let tol = Tolerance {
            psnr_db_min: Some(1000.0),
            ..Tolerance::default()
        };
        assert_eq!(within(&m, &tol), Ok(()));
    }

    #[test]
    fn reads_from_json_and_refuses_unknown_bounds() {
        let tol: Tolerance = serde_json::from_str(r#"{"max_abs": 2, "psnr_db_min": 40}"#).unwrap();
        assert_eq!(tol.max_abs, Some(2));
        assert_eq!(tol.psnr_db_min, Some(40.0));
        assert_eq!(tol.flip_mean, None);
        assert!(serde_json::from_str::<Tolerance>(r#"{"max_abs_typo": 2}"#).is_err());
    }

    #[test]
    fn the_browser_tolerance_bounds_something_and_textures_widen_it() {
        let (plain, why) = browser_vs_server(false);
        let (textured, textured_why) = browser_vs_server(true);
        assert!(!why.is_empty() && !textured_why.is_empty());
        let (p, t) = (plain.flip_mean.unwrap(), textured.flip_mean.unwrap());
        assert!(0.0 < p && p <= t, "flip_mean {p} vs textured {t}");
        let (p, t) = (plain.pct_over_2.unwrap(), textured.pct_over_2.unwrap());
        assert!(0.0 < p && p <= t, "pct_over_2 {p} vs textured {t}");
        // A frame off by 4/255 everywhere is refused by both.
        let off = Metrics {
            max_abs: 4,
            pct_over_2: 100.0,
            flip_mean: 0.05,
            ..metrics()
        };
        assert!(within(&off, &plain).is_err() && within(&off, &textured).is_err());
    }
}
