//! `"auto"` with a measured check: the model proposes a path of resolutions from the coarsest
//! to the finest, the frame's FLIP against the f64 ground truth on the adapter decides
//! ([`checked`], [`checked_on`]: what `shadelab render` and the server's workers draw).

use crate::auto::{resolve_steered, AutoChoice, AutoModel, Resolution, Steer};
use crate::scene::{Scene, Shading};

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
