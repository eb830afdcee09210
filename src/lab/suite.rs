//! A lab suite: `lab/suites/NAME.json`, naming scene files under `lab/` and the axes each is
//! measured along, the bounds the run must keep, and what else it measures (feature costs,
//! `"auto"` on held-out scenes). Read strictly: an unknown key or a value of the wrong kind is
//! an error naming where it is, so a typo cannot silently shrink a study. See `docs/lab.md`.

use crate::scene::{self, Scene, Shading, SpecularModel};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a suite could not be read; every variant is bad input (exit 2).
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    #[error("reading {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error("{path}: invalid scene: {errors}")]
    Scene { path: PathBuf, errors: String },
}

/// One map or projection choice applied to a scene before it is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// The object's material gets `bump_map: builtin:bricks-height` (no normal map).
    Bump,
    /// The object's material gets `normal_map: builtin:bricks-normal` (no bump map): the normal
    /// map derived from the same height field.
    Normal,
    /// The scene's environment becomes `builtin:environment`, equirect.
    Equirect,
    /// The scene's environment becomes `builtin:environment-sphere`, a sphere map.
    Sphere,
}

impl Variant {
    pub fn name(self) -> &'static str {
        match self {
            Variant::Bump => "bump",
            Variant::Normal => "normal",
            Variant::Equirect => "equirect",
            Variant::Sphere => "sphere",
        }
    }

    /// Applies the choice to `scene`, whose object `object` is the one studied.
    pub fn apply(self, scene: &mut Scene, object: usize) {
        use crate::scene::{Environment, MaterialRef, Projection, Texture};
        match self {
            Variant::Bump | Variant::Normal => {
                let Some(o) = scene.objects.get(object) else {
                    return;
                };
                let mut m = scene.material_of(o).clone();
                if self == Variant::Bump {
                    m.bump_map = Some(Texture::new("builtin:bricks-height"));
                    m.normal_map = None;
                } else {
                    m.normal_map = Some(Texture::new("builtin:bricks-normal"));
                    m.bump_map = None;
                }
                scene.objects[object].material = MaterialRef::Inline(m);
            }
            Variant::Equirect | Variant::Sphere => {
                let (src, projection) = if self == Variant::Equirect {
                    ("builtin:environment", Projection::Equirect)
                } else {
                    ("builtin:environment-sphere", Projection::Sphere)
                };
                let (intensity, background) = scene
                    .environment
                    .as_ref()
                    .map_or((1.0, false), |e| (e.intensity, e.background));
                scene.environment = Some(Environment {
                    map: Texture::new(src),
                    projection,
                    intensity,
                    background,
                });
            }
        }
    }
}

/// A scene of the suite and the axes it is measured along.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteScene {
    /// Path under `lab/` without `.json` (`scenes/sphere-point`).
    pub scene: String,
    /// The object the axes vary.
    #[serde(default)]
    pub object: usize,
    #[serde(default = "all_methods")]
    pub methods: Vec<Shading>,
    /// Segments × rings of the object's sphere or torus (a plane: subdivisions twice); empty:
    /// the scene's own.
    #[serde(default)]
    pub tessellations: Vec<[u32; 2]>,
    /// Empty: the scene's own.
    #[serde(default)]
    pub specular: Vec<SpecularModel>,
    /// Empty: the scene's own.
    #[serde(default)]
    pub msaa: Vec<u32>,
    #[serde(default)]
    pub variants: Vec<Variant>,
}

fn all_methods() -> Vec<Shading> {
    Shading::ALL.to_vec()
}

/// A bound the run must keep; a failing bound makes `shadelab lab` exit 1, naming it. Each
/// carries a `note`: what was measured when the bound was set (a bound sits just above it).
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Bound {
    /// Every row of `scenes` drawn with `method` from `min_segments` up (and with the MSAA and
    /// specular model given, if given) has `metric` ≤ `max`.
    Within {
        scenes: Vec<String>,
        method: Shading,
        #[serde(default)]
        min_segments: u32,
        #[serde(default)]
        msaa: Option<u32>,
        #[serde(default)]
        specular: Option<SpecularModel>,
        metric: String,
        max: f64,
        #[serde(default)]
        note: String,
    },
    /// Along rising segments from `min_segments` (each scene, specular model, MSAA and variant
    /// alone), `metric` never rises by more than `slack` (relative), and the finest is below
    /// the coarsest.
    Falls {
        scenes: Vec<String>,
        method: Shading,
        #[serde(default)]
        min_segments: u32,
        metric: String,
        #[serde(default)]
        slack: f64,
        #[serde(default)]
        note: String,
    },
    /// `"auto"` keeps every held-out scene within its budget.
    AutoWithinBudget {
        #[serde(default)]
        note: String,
    },
    /// On every held-out scene auto's frame time is within `max` × that of the cheapest
    /// configuration that meets the budget (exhaustive search, `crate::lab::regret`): it fails
    /// only where auto's whole interval lies above `max` × the cheapest's.
    AutoRegret {
        max: f64,
        #[serde(default)]
        note: String,
    },
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    #[serde(default)]
    pub description: String,
    /// Overrides every scene's image size.
    #[serde(default)]
    pub size: Option<[u32; 2]>,
    /// The least rounds every configuration is timed (the configurations of a scene are timed
    /// interleaved, a frame each a round, until every 95 % interval is within ±5 % of its
    /// median or `max_rounds`); at least 6, below which a median has no 95 % interval.
    #[serde(default = "default_runs")]
    pub runs: usize,
    /// The most rounds.
    #[serde(default = "default_max_rounds")]
    pub max_rounds: usize,
    /// `true` (the default): a configuration's method goes to every object of the scene and its
    /// fineness to every sphere, torus and plane, so no part of the frame is held fixed while
    /// one object is swept. `false`: only the studied object changes (the stability suite's
    /// cases, each about one object).
    #[serde(default = "default_sweep_every_object")]
    pub sweep_every_object: bool,
    /// The error budget drawn on the charts.
    #[serde(default = "default_budget")]
    pub budget: f64,
    /// Measure what each feature costs in the specialised and the general shader.
    #[serde(default)]
    pub features: bool,
    /// Scenes (paths under `lab/`) to evaluate `"auto"` on.
    #[serde(default)]
    pub heldout: Vec<String>,
    pub scenes: Vec<SuiteScene>,
    #[serde(default)]
    pub bounds: Vec<Bound>,
}

fn default_runs() -> usize {
    8
}

fn default_sweep_every_object() -> bool {
    true
}

fn default_max_rounds() -> usize {
    40
}

/// Fewer samples than this have no distribution-free 95 % interval of their median.
pub const MIN_RUNS: usize = 6;

fn default_budget() -> f64 {
    0.005
}

/// The `lab/` folder of the checkout `checkout` (the one the command line names, `--checkout`,
/// by default the current directory): the lab reads its inputs only from the paths it is given.
pub fn lab_dir(checkout: &Path) -> PathBuf {
    checkout.join("lab")
}

/// The suite file `name` names: a known suite's name (`quick`) or a path to a `.json` file.
pub fn suite_path(lab: &Path, name: &str) -> PathBuf {
    if name.ends_with(".json") || name.contains('/') {
        PathBuf::from(name)
    } else {
        lab.join("suites").join(format!("{name}.json"))
    }
}

/// Reads `path`; one under `lab` when `lab` has no `suites/` folder is refused first, naming
/// what is missing (the lab runs from a checkout of shadelab).
fn read(lab: &Path, path: &Path) -> Result<String, SuiteError> {
    if path.starts_with(lab) && !lab.join("suites").is_dir() {
        return Err(SuiteError::Read {
            path: path.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!(
                    "there is no {}/suites/ folder: the lab runs from a checkout of shadelab \
                     (the current directory, or `--checkout DIR`; or give a suite file's path)",
                    lab.display()
                ),
            ),
        });
    }
    std::fs::read_to_string(path).map_err(|source| SuiteError::Read {
        path: path.to_path_buf(),
        source,
    })
}

impl Suite {
    /// Reads and validates the suite file at `path` (of the checkout whose `lab/` is `lab`).
    pub fn load(lab: &Path, path: &Path) -> Result<Suite, SuiteError> {
        let suite: Suite =
            serde_json::from_str(&read(lab, path)?).map_err(|e| SuiteError::Invalid {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        let invalid = |message: String| SuiteError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if suite.runs < MIN_RUNS {
            return Err(invalid(format!(
                "runs: expected at least {MIN_RUNS} (fewer rounds have no 95 % interval of the median), got {}",
                suite.runs
            )));
        }
        if !(suite.budget > 0.0 && suite.budget <= 1.0) {
            return Err(invalid(format!(
                "budget: expected a mean FLIP in (0, 1], got {}",
                suite.budget
            )));
        }
        for (i, s) in suite.scenes.iter().enumerate() {
            if let Some(m) = s.msaa.iter().find(|&&m| m != 1 && m != 4) {
                return Err(invalid(format!(
                    "scenes[{i}].msaa: expected 1 or 4, got {m}"
                )));
            }
            if s.methods.is_empty() {
                return Err(invalid(format!("scenes[{i}].methods: expected a method")));
            }
        }
        Ok(suite)
    }
}

/// Reads and validates the scene at `lab/NAME.json`.
pub fn load_scene(lab: &Path, name: &str) -> Result<Scene, SuiteError> {
    let path = lab.join(format!("{name}.json"));
    scene::parse_scene(&read(lab, &path)?).map_err(|e| SuiteError::Scene {
        path,
        errors: e
            .0
            .iter()
            .map(|e| format!("{}: {}", e.path, e.message))
            .collect::<Vec<_>>()
            .join("; "),
    })
}

/// A scene's short name: the file stem of `scenes/sphere-point`.
pub fn scene_name(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}
