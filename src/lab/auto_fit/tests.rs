//! The fit's and the check's unit tests: known parameters recovered from synthetic rows, the
//! margin's quantile, resolve against the model, the measured check against models of the
//! wrong level, and the shipped model.

use super::*;
use crate::auto::{predicted_frame_flip, resolve, tessellation_of, AutoChoice, LADDER};
use crate::lab::results::Row;
use crate::scene::parse_scene;
use crate::scene::Scene;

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
    let triangles = |s: &Scene| -> u64 { s.objects.iter().map(|o| o.mesh.triangle_count()).sum() };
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
    let text = include_str!("../../../lab/auto-model.json");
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
