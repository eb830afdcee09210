//! The run's unit tests: the bounds on hand-made rows (with negative controls), the Pareto
//! marks, the map variants and the CSV columns.

use super::tables::csv_fields;
use super::*;
use crate::scene::{Attenuation, Light, LightKind, Shading};

fn point_light() -> Light {
    Light {
        diffuse: [1.0; 3],
        specular: [1.0; 3],
        kind: LightKind::Point {
            position: [1.0, 1.0, 1.0],
            attenuation: Attenuation::default(),
        },
    }
}

fn row(scene: &str, method: Shading, segments: u32, flip: f64, ms: f64) -> Row {
    Row {
        triangles: u64::from(segments * segments),
        frame_ms: ms,
        frame_ms_lo: ms * 0.98,
        frame_ms_hi: ms * 1.02,
        flip_mean: flip,
        max_abs: 3,
        pct_over_1: 0.5,
        mean_abs: 0.1,
        pct_over_2: 0.1,
        flip_interior: flip / 2.0,
        pct_over_1_interior: 0.2,
        ..sample_row(scene, method, Some(segments))
    }
}

fn results(rows: Vec<Row>) -> LabResults {
    LabResults {
        command: String::new(),
        suite: "test".into(),
        machine: String::new(),
        adapter: String::new(),
        runs: 1,
        seconds: 0.0,
        ..crate::lab::results::sample_results(rows)
    }
}

fn suite(bounds: &str) -> Suite {
    serde_json::from_str(&format!(r#"{{"scenes": [], "bounds": {bounds}}}"#)).unwrap()
}

#[test]
fn within_holds_only_from_the_stated_segments() {
    let rows = vec![
        row("s", Shading::Phong, 32, 0.02, 1.0),
        row("s", Shading::Phong, 64, 0.004, 2.0),
        row("s", Shading::Phong, 128, 0.002, 3.0),
    ];
    let s = suite(
        r#"[{"kind": "within", "scenes": ["s"], "method": "phong", "min_segments": 64,
             "metric": "flip_mean", "max": 0.005}]"#,
    );
    let b = check_bounds(&s, &results(rows.clone()), false);
    assert!(b[0].holds, "{b:?}");
    assert!(b[0].measured.contains("0.0040"), "{}", b[0].measured);
    // Negative control: from 32 segments the 0.02 row breaks it.
    let s32 = suite(
        r#"[{"kind": "within", "scenes": ["s"], "method": "phong", "min_segments": 32,
             "metric": "flip_mean", "max": 0.005}]"#,
    );
    let b = check_bounds(&s32, &results(rows), false);
    assert!(!b[0].holds && b[0].measured.contains("0.0200"), "{b:?}");
}

#[test]
fn falls_catches_a_rise_beyond_its_slack() {
    let s = suite(
        r#"[{"kind": "falls", "scenes": ["s"], "method": "gouraud", "metric": "flip_mean",
             "slack": 0.1}]"#,
    );
    let falling = vec![
        row("s", Shading::Gouraud, 8, 0.1, 1.0),
        row("s", Shading::Gouraud, 16, 0.05, 1.0),
        // A rise within the slack is noise, not a failure.
        row("s", Shading::Gouraud, 32, 0.054, 1.0),
    ];
    assert!(check_bounds(&s, &results(falling), false)[0].holds);
    let rising = vec![
        row("s", Shading::Gouraud, 8, 0.1, 1.0),
        row("s", Shading::Gouraud, 16, 0.05, 1.0),
        row("s", Shading::Gouraud, 32, 0.06, 1.0),
    ];
    let b = check_bounds(&s, &results(rising), false);
    assert!(!b[0].holds && b[0].measured.contains("at 32"), "{b:?}");
    // Nothing measured: a failure in a whole run, left out of a filtered one.
    assert!(!check_bounds(&s, &results(vec![]), false)[0].holds);
    assert!(check_bounds(&s, &results(vec![]), true).is_empty());
}

#[test]
fn the_timing_bounds_catch_a_row_below_its_floor_and_an_aa_that_disagrees() {
    use crate::timing::{AaControl, Estimate};
    let mut r = results(vec![
        row("s", Shading::Flat, 8, 0.1, 2.0),
        row("s", Shading::Phong, 64, 0.01, 5.0),
    ]);
    let floor = |ms: f64| SceneFloor {
        scene: "s".into(),
        frame_ms: ms,
        timing: Estimate {
            lo: ms * 0.97,
            hi: ms * 1.03,
            ..Estimate::exact(ms)
        },
    };
    let aa = |b: f64| SceneTiming {
        scene: "s".into(),
        aa: AaControl::new(
            "s: phong 64×32".into(),
            Estimate {
                lo: 4.9,
                hi: 5.1,
                ..Estimate::exact(5.0)
            },
            Estimate {
                lo: b - 0.1,
                hi: b + 0.1,
                ..Estimate::exact(b)
            },
        ),
        arms: 4,
        rounds: 8,
        converged: true,
        ranked: true,
    };
    r.floors = vec![floor(1.5)];
    r.timings = vec![aa(5.05)];
    r.aa_control = Some(r.timings[0].aa.clone());
    let b = timing_bounds(&r);
    assert_eq!(b.len(), 2);
    assert!(b.iter().all(|b| b.holds), "{b:?}");
    // Negative controls: the floor above the flat row beyond both intervals; the A/A copy
    // 20 % slower than its twin.
    r.floors = vec![floor(2.5)];
    r.timings = vec![aa(6.0)];
    let b = timing_bounds(&r);
    assert!(b.iter().all(|b| !b.holds), "{b:?}");
    assert!(b[0].measured.contains("too noisy to rank"), "{b:?}");
    assert!(b[1].measured.contains("flat 8×4"), "{b:?}");
}

#[test]
fn pareto_marks_only_the_undominated() {
    // Every time ±2 %.
    let mut rows = vec![
        row("s", Shading::Flat, 8, 0.1, 1.0),
        row("s", Shading::Phong, 8, 0.05, 1.0), // as fast and better: the flat row ties
        row("s", Shading::Phong, 64, 0.001, 5.0),
        row("s", Shading::Gouraud, 64, 0.01, 6.0), // slower beyond the intervals, worse
        row("t", Shading::Flat, 8, 0.5, 9.0),      // alone in its scene
        row("s", Shading::Flat, 16, 0.2, 1.5),     // slower beyond, and worse
    ];
    mark_pareto(&mut rows);
    let marks: Vec<(bool, bool)> = rows.iter().map(|r| (r.pareto, r.pareto_tie)).collect();
    assert_eq!(
        marks,
        [
            (true, true),
            (true, false),
            (true, false),
            (false, false),
            (true, false),
            (false, false)
        ]
    );
    // With the intervals gone the same times rank strictly: flat 8 is still not beaten
    // (equal time), and flat 16 still is.
    for r in &mut rows {
        (r.frame_ms_lo, r.frame_ms_hi) = (r.frame_ms, r.frame_ms);
    }
    rows[0].frame_ms = 1.01;
    rows[0].frame_ms_lo = 1.01;
    rows[0].frame_ms_hi = 1.01;
    mark_pareto(&mut rows);
    assert!(!rows[0].pareto, "slower by 1 % with exact times: dominated");
}

#[test]
fn variants_swap_the_map_and_the_projection() {
    let mut scene = Scene {
        lights: vec![point_light()],
        objects: vec![crate::scene::Object {
            mesh: crate::scene::DEFAULT_SPHERE,
            material: Default::default(),
            transform: Default::default(),
            shading: None,
        }],
        ..Scene::default()
    };
    Variant::Bump.apply(&mut scene, 0);
    let m = scene.material_of(&scene.objects[0]).clone();
    assert!(m.bump_map.is_some() && m.normal_map.is_none());
    Variant::Normal.apply(&mut scene, 0);
    let m = scene.material_of(&scene.objects[0]).clone();
    assert!(m.normal_map.is_some() && m.bump_map.is_none());
    Variant::Sphere.apply(&mut scene, 0);
    let env = scene.environment.clone().unwrap();
    assert_eq!(env.projection, crate::scene::Projection::Sphere);
    assert_eq!(env.map.src, "builtin:environment-sphere");
}

#[test]
fn csv_has_every_column_in_order() {
    let r = row("s", Shading::Phong, 64, 0.001, 5.0);
    let fields = csv_fields(&r);
    assert_eq!(fields.len(), CSV_COLUMNS.len());
    let json = serde_json::to_value(&r).unwrap();
    let keys: Vec<&String> = json.as_object().unwrap().keys().collect();
    // serde_json's map is sorted; compare as sets, then spot-check positions.
    let mut columns: Vec<&str> = CSV_COLUMNS.to_vec();
    columns.sort_unstable();
    let mut keys: Vec<&str> = keys.iter().map(|k| k.as_str()).collect();
    keys.sort_unstable();
    assert_eq!(columns, keys);
    assert_eq!(fields[2], "phong");
    assert_eq!(fields[4], "64");
    assert_eq!(metric(&r, "flip_mean"), Some(0.001));
    assert_eq!(metric(&r, "no_such_column"), None);
}
