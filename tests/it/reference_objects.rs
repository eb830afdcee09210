//! The reference's object BVH against the brute-force loop over every object: the same pixels,
//! bit for bit (every linear channel `==` as f64, and every object id), on scenes chosen to
//! stress it — many small objects, overlapping boxes, objects behind the camera or around it,
//! non-uniform scales and rotations, meshes, exact ties between coincident objects — and a
//! negative control that shows the comparison can fail.

use shadelab::reference::{
    render_linear_brute_force, render_linear_traversal, LinearImage, Methods, Traversal,
};
use shadelab::scene::{parse_scene, Scene};

fn scene(json: &str) -> Scene {
    parse_scene(json).unwrap_or_else(|e| panic!("{e}\n{json}"))
}

/// Every pixel where the two images differ in an id or in any bit of a linear channel.
fn mismatches(a: &LinearImage, b: &LinearImage) -> Vec<usize> {
    assert_eq!((a.width, a.height), (b.width, b.height));
    (0..a.rgb.len())
        .filter(|&i| a.ids[i] != b.ids[i] || a.rgb[i] != b.rgb[i])
        .collect()
}

/// Renders `scene` through the BVH and by brute force (both with `methods`) and asserts they are
/// the same, pixel for pixel; returns the BVH's image.
fn assert_same(name: &str, scene: &Scene, methods: Methods) -> LinearImage {
    let bvh = render_linear_traversal(scene, methods, Traversal::Bvh).unwrap();
    let brute = render_linear_traversal(scene, methods, Traversal::BruteForce).unwrap();
    let bad = mismatches(&bvh, &brute);
    if let Some(&i) = bad.first() {
        let (x, y) = (i as u32 % bvh.width, i as u32 / bvh.width);
        panic!(
            "{name} ({methods:?}): {} pixels differ, first ({x}, {y}): BVH {:?} {:?}, brute force {:?} {:?}",
            bad.len(),
            bvh.ids[i],
            bvh.rgb[i],
            brute.ids[i],
            brute.rgb[i]
        );
    }
    bvh
}

/// How many pixels show an object, and how many distinct objects are seen.
fn coverage(img: &LinearImage) -> (usize, usize) {
    let mut ids: Vec<u32> = img.ids.iter().flatten().copied().collect();
    let covered = ids.len();
    ids.sort_unstable();
    ids.dedup();
    (covered, ids.len())
}

const LIGHTS: &str = r#"[
    {"type": "directional", "direction": [-0.4, -1, -0.6], "color": [0.7, 0.7, 0.7]},
    {"type": "point", "position": [2, 3, 4], "color": [0.6, 0.6, 0.6]}
]"#;

/// 16 × 16 small spheres in a grid, a little staggered in depth, seen at an angle so that their
/// boxes overlap on screen.
fn grid_json(size: u32, moved: f64) -> String {
    let mut objects = vec![];
    for j in 0..16 {
        for i in 0..16 {
            let x = -2.25 + 0.3 * i as f64 + if i == 7 && j == 9 { moved } else { 0.0 };
            let y = -2.25 + 0.3 * j as f64;
            let z = 0.2 * ((i * 7 + j * 3) % 5) as f64 - 0.4;
            objects.push(format!(
                r#"{{"mesh": {{"sphere": {{"radius": 0.14}}}}, "transform": {{"translate": [{x}, {y}, {z}]}}, "material": {{"kd": [{}, 0.5, {}]}}}}"#,
                i as f64 / 15.0,
                j as f64 / 15.0
            ));
        }
    }
    format!(
        r#"{{"image": {{"width": {size}, "height": {size}}}, "camera": {{"eye": [1.5, 1, 6.5], "target": [0, 0, 0]}},
            "lights": {LIGHTS}, "objects": [{}]}}"#,
        objects.join(",\n")
    )
}

#[test]
fn bvh_gives_the_brute_force_pixels_bit_for_bit() {
    // 1. 256 small spheres at 128².
    let grid = scene(&grid_json(128, 0.0));
    assert_eq!(grid.objects.len(), 256);
    let img = assert_same("grid", &grid, Methods::Exact);
    let (covered, seen) = coverage(&img);
    assert!(
        covered > 3000 && seen > 200,
        "{covered} pixels, {seen} objects"
    );
    // The convenience entry point is the same loop.
    assert_eq!(render_linear_brute_force(&grid).unwrap(), img);

    // 2. A sphere, a torus, cubes and planes whose boxes overlap: a sphere in the torus's hole,
    // a cube through the sphere, a double-sided plane through the cube, a floor under them all.
    let mix = scene(&format!(
        r#"{{"image": {{"width": 96, "height": 80}}, "camera": {{"eye": [0.5, 1.8, 5], "target": [0, 0, 0]}},
        "lights": {LIGHTS}, "objects": [
        {{"mesh": {{"plane": {{"size": [8, 8]}}}}, "transform": {{"translate": [0, -1, 0]}}}},
        {{"mesh": {{"torus": {{"major": 1.2, "minor": 0.35}}}}, "transform": {{"rotate_deg": [70, 0, 0]}}, "material": {{"kd": [0.2, 0.6, 0.9]}}}},
        {{"mesh": {{"sphere": {{"radius": 0.8}}}}, "material": {{"kd": [0.9, 0.3, 0.2]}}}},
        {{"mesh": {{"cube": {{"size": 0.9}}}}, "transform": {{"translate": [0.5, 0.3, 0.4], "rotate_deg": [20, 35, 0]}}, "material": {{"kd": [0.9, 0.9, 0.2]}}}},
        {{"mesh": {{"plane": {{"size": [2, 1.5]}}}}, "transform": {{"translate": [0.5, 0.3, 0.4], "rotate_deg": [80, 10, 0]}}, "material": {{"kd": [0.5, 0.9, 0.5], "double_sided": true}}}},
        {{"mesh": {{"cube": {{"size": 3}}}}, "transform": {{"translate": [-2.5, 0, -2]}}, "material": {{"kd": [0.6, 0.6, 0.6]}}}},
        {{"mesh": {{"torus": {{"major": 0.5, "minor": 0.2}}}}, "transform": {{"translate": [-1.4, 0.6, 0.6], "rotate_deg": [0, 0, 30]}}}}
        ]}}"#
    ));
    let img = assert_same("mix", &mix, Methods::Exact);
    assert_eq!(coverage(&img).1, 7, "every object of the mix is seen");

    // 3. Objects behind the camera, one around it (seen from inside, double-sided), one cut by
    // the near plane, one beyond the far plane.
    let around = scene(&format!(
        r#"{{"image": {{"width": 80, "height": 80}}, "camera": {{"eye": [0, 0, 5], "target": [0, 0, 0], "near": 0.5, "far": 20}},
        "lights": {LIGHTS}, "objects": [
        {{"mesh": {{"sphere": {{"radius": 1}}}}, "transform": {{"translate": [0, 0, 8]}}}},
        {{"mesh": {{"cube": {{"size": 2}}}}, "transform": {{"translate": [0.5, 0, 6]}}}},
        {{"mesh": {{"sphere": {{"radius": 1}}}}, "transform": {{"translate": [-1, 0, 0]}}}},
        {{"mesh": {{"sphere": {{"radius": 0.3}}}}, "transform": {{"translate": [0.15, -0.1, 4.4]}}, "material": {{"double_sided": true, "kd": [0.2, 0.9, 0.2]}}}},
        {{"mesh": {{"sphere": {{"radius": 15}}}}, "transform": {{"translate": [0, 0, 5]}}, "material": {{"double_sided": true, "kd": [0.3, 0.3, 0.9]}}}},
        {{"mesh": {{"cube": {{"size": 1}}}}, "transform": {{"translate": [1, -1, -40]}}}}
        ]}}"#
    ));
    let img = assert_same("around the camera", &around, Methods::Exact);
    let (_, seen) = coverage(&img);
    assert_eq!(
        seen, 3,
        "the near-cut sphere, the one in front and the one around the eye"
    );
    assert!(img.ids.iter().all(|id| *id != Some(0) && *id != Some(5)));

    // 4. A flattened (non-uniformly scaled) sphere, a rotated torus and a sheared-looking
    // rotated, scaled cube, each among a few others.
    let scaled = scene(&format!(
        r#"{{"image": {{"width": 96, "height": 96}}, "camera": {{"eye": [0.3, 2.5, 4.5], "target": [0, 0, 0]}},
        "lights": {LIGHTS}, "objects": [
        {{"mesh": {{"sphere": {{"radius": 1}}}}, "transform": {{"translate": [-1, 0, 0], "scale": [1.4, 0.05, 0.9], "rotate_deg": [15, 30, 0]}}}},
        {{"mesh": {{"torus": {{"major": 0.9, "minor": 0.3}}}}, "transform": {{"translate": [1, 0.2, 0], "rotate_deg": [55, 25, 40]}}}},
        {{"mesh": {{"torus": {{"major": 0.6, "minor": 0.1}}}}, "transform": {{"translate": [0, 0.8, -1], "rotate_deg": [90, 0, 0], "scale": [1, 2, 0.5]}}}},
        {{"mesh": {{"cube": {{"size": 1}}}}, "transform": {{"translate": [0, -0.3, 1], "rotate_deg": [30, 45, 10], "scale": [2, 0.2, 0.6]}}}},
        {{"mesh": {{"sphere": {{"radius": 0.3}}}}, "transform": {{"translate": [-1, 0.1, 0]}}}}
        ]}}"#
    ));
    let img = assert_same("scaled and rotated", &scaled, Methods::Exact);
    assert_eq!(coverage(&img).1, 5);

    // 5. Meshes: the built-in glTF sphere, and the mix drawn as the GPU draws it (every shape a
    // tessellated triangle mesh, flat and Gouraud).
    let meshes = scene(&format!(
        r#"{{"image": {{"width": 80, "height": 80}}, "camera": {{"eye": [0, 1, 4], "target": [0, 0, 0]}},
        "lights": {LIGHTS}, "objects": [
        {{"mesh": {{"gltf": "builtin:uv-sphere"}}, "transform": {{"translate": [-0.6, 0, 0], "scale": [1, 0.7, 1]}}}},
        {{"mesh": {{"gltf": "builtin:mirror-quad"}}, "transform": {{"translate": [0.8, 0, 0.5], "rotate_deg": [0, 20, 0]}}, "material": {{"double_sided": true}}}},
        {{"mesh": {{"sphere": {{"radius": 0.5}}}}, "transform": {{"translate": [0.7, 0.2, 0]}}}}
        ]}}"#
    ));
    let img = assert_same("meshes", &meshes, Methods::Exact);
    assert_eq!(coverage(&img).1, 3);
    for shading in ["flat", "gouraud"] {
        let mut drawn = mix.clone();
        drawn.render.shading = scene(&format!(r#"{{"render": {{"shading": "{shading}"}}}}"#))
            .render
            .shading;
        assert_same(&format!("mix, {shading}"), &drawn, Methods::AsDrawn);
    }
}

#[test]
fn exact_ties_go_to_the_later_object_as_in_the_brute_force_loop() {
    // Coincident objects hit at exactly the same t: the brute-force loop accepts t ≤ t_max, so
    // the last of them in the list is seen. Among many other objects, so that the BVH visits
    // them in an order of its own.
    let mut objects = vec![];
    for k in 0..40 {
        let x = -2.0 + 0.1 * k as f64;
        objects.push(format!(
            r#"{{"mesh": {{"sphere": {{"radius": 0.2}}}}, "transform": {{"translate": [{x}, -1.2, 0]}}}}"#
        ));
    }
    let first_tied = objects.len();
    for k in 0..5 {
        objects.push(format!(
            r#"{{"mesh": {{"sphere": {{"radius": 0.7}}}}, "material": {{"kd": [{}, 0.2, 0.2]}}}}"#,
            0.2 * k as f64
        ));
        objects.push(format!(
            r#"{{"mesh": {{"cube": {{"size": 1}}}}, "transform": {{"translate": [1.5, 0.5, 0]}}, "material": {{"kd": [0.2, {}, 0.2]}}}}"#,
            0.2 * k as f64
        ));
    }
    for k in 0..10 {
        let x = -2.0 + 0.4 * k as f64;
        objects.push(format!(
            r#"{{"mesh": {{"cube": {{"size": 0.3}}}}, "transform": {{"translate": [{x}, 1.3, 0]}}}}"#
        ));
    }
    let tied = scene(&format!(
        r#"{{"image": {{"width": 64, "height": 64}}, "lights": {LIGHTS}, "objects": [{}]}}"#,
        objects.join(",")
    ));
    let img = assert_same("ties", &tied, Methods::Exact);
    let last_sphere = (first_tied + 8) as u32;
    let last_cube = (first_tied + 9) as u32;
    let centre = img.id_at(32, 32);
    assert_eq!(centre, Some(last_sphere));
    let ids: Vec<u32> = img.ids.iter().flatten().copied().collect();
    for k in 0..8 {
        let id = (first_tied + k) as u32;
        assert!(
            !ids.contains(&id),
            "object {id} is hidden by its later twin"
        );
    }
    assert!(ids.contains(&last_cube));
}

#[test]
fn the_comparison_catches_a_sphere_moved_by_a_hair() {
    // Negative control: one sphere of the grid moved by 1e-3 (well under a pixel's width there)
    // must make some pixel differ, in colour if not in id.
    let grid = scene(&grid_json(128, 0.0));
    let moved = scene(&grid_json(128, 1e-3));
    let a = render_linear_traversal(&grid, Methods::Exact, Traversal::Bvh).unwrap();
    let b = render_linear_brute_force(&moved).unwrap();
    let bad = mismatches(&a, &b);
    assert!(!bad.is_empty(), "a moved sphere went unnoticed");
    assert!(
        bad.len() < 500,
        "{} pixels: more than the one sphere",
        bad.len()
    );
    assert!(mismatches(&a, &a).is_empty());
}
