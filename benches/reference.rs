//! `cargo bench --bench reference`: what the f64 ground truth costs as a scene's objects
//! multiply. One sphere, then 16, 64 and 256 spheres over the same part of the frame at 512²,
//! timed interleaved in shuffled rounds (`shadelab::timing`), each a median with its 95 %
//! interval. The object BVH's bound: 256 spheres cost at most 5× one sphere
//! (`SHADELAB_BENCH_REFERENCE_BOUND` sets another), judged on the intervals (the ratio of the
//! 256-sphere interval's low end to the one-sphere's high end). Exit status 1 when it fails.
//!
//! `SHADELAB_BENCH_RUNS` sets the least rounds (default 6).

use shadelab::scene::parse_scene;
use shadelab::timing::{interleave, Plan};
use std::time::Instant;

/// `n × n` spheres in a grid filling the middle of the frame (one sphere when `n` = 1, of
/// the grid's size), one point light, 512².
fn grid(n: usize) -> shadelab::scene::Scene {
    let size = 2.4 / n as f64;
    let objects: Vec<String> = (0..n * n)
        .map(|k| {
            let (i, j) = ((k % n) as f64, (k / n) as f64);
            let x = -1.2 + size * (i + 0.5);
            let y = -1.2 + size * (j + 0.5);
            format!(
                r#"{{"mesh": {{"sphere": {{}}}}, "material": {{"shininess": 32}},
                    "transform": {{"translate": [{x}, {y}, 0], "scale": {}}}}}"#,
                size * 0.45
            )
        })
        .collect();
    parse_scene(&format!(
        r#"{{"image": {{"width": 512, "height": 512}},
            "lights": [{{"type": "point", "position": [2, 3, 4]}}],
            "objects": [{}]}}"#,
        objects.join(",")
    ))
    .expect("the bench scene parses")
}

fn main() {
    let runs: usize = std::env::var("SHADELAB_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(6)
        .max(6);
    let bound: f64 = std::env::var("SHADELAB_BENCH_REFERENCE_BOUND")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5.0);
    let grids = [1usize, 4, 8, 16];
    let scenes: Vec<_> = grids.iter().map(|&n| grid(n)).collect();
    let plan = Plan {
        warmup_rounds: 1,
        min_rounds: runs,
        max_rounds: 3 * runs,
        ..Plan::LAB
    };
    let estimates = interleave::<shadelab::reference::ReferenceError>(
        scenes.len(),
        plan,
        1,
        |i| {
            let start = Instant::now();
            std::hint::black_box(shadelab::reference::render(&scenes[i])?);
            Ok(start.elapsed().as_secs_f64() * 1e3)
        },
        |round, max| eprintln!("reference bench: round {round}/{max}"),
    )
    .expect("the reference renders");
    println!("| spheres | f64 reference, 512² (ms) [95 %] | × one sphere |\n|---:|---:|---:|");
    for (n, e) in grids.iter().zip(&estimates) {
        println!(
            "| {} | {:.1} [{:.1}, {:.1}] | {:.2}× |",
            n * n,
            e.median,
            e.lo,
            e.hi,
            e.median / estimates[0].median
        );
    }
    let (one, many) = (estimates[0], estimates[grids.len() - 1]);
    let judged = many.lo / one.hi;
    println!(
        "\n256 spheres against one: {:.2}× by the medians, at least {judged:.2}× by the intervals; bound {bound}×",
        many.median / one.median
    );
    if judged > bound {
        eprintln!("reference bench: FAILS: 256 spheres cost more than {bound}× one sphere");
        std::process::exit(1);
    }
}
