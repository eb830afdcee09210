//! The view overlay (`shadelab::gpu::overlay`) drawn by the real renderer on the software
//! adapter: light markers where the lights are, over everything; the wireframe on the visible
//! edges only (depth-tested against the scene); the normals where the vertices are. Each with
//! its control: the frame without the overlay has none of it.

use glam::{DMat4, DVec3, DVec4};
use image::RgbaImage;
use shadelab::gpu::native::NativeRenderer;
use shadelab::gpu::overlay::{Overlay, LIGHT_COLOR, NORMAL_COLOR, WIREFRAME_COLOR};
use shadelab::gpu::RenderOptions;
use shadelab::mesh;
use shadelab::scene::{self, Scene};

fn scene(json: &str) -> Scene {
    scene::parse_scene(json).unwrap()
}

fn rgb8(c: [f32; 3]) -> [u8; 3] {
    c.map(|v| (v * 255.0).round() as u8)
}

/// Where world point `p` lands in the image (pixel coordinates, y down), and whether it is in
/// front of the camera.
fn project(s: &Scene, p: DVec3) -> Option<(f64, f64)> {
    let vp: DMat4 = shadelab::gpu::uniforms::view_projection(s);
    let c: DVec4 = vp * p.extend(1.0);
    (c.w > 0.0).then(|| {
        let (w, h) = (s.image.width as f64, s.image.height as f64);
        ((c.x / c.w + 1.0) * 0.5 * w, (1.0 - c.y / c.w) * 0.5 * h)
    })
}

fn render(gpu: &mut NativeRenderer, s: &Scene, overlay: Overlay) -> RgbaImage {
    let options = RenderOptions {
        overlay,
        ..RenderOptions::default()
    };
    gpu.render_with(s, options).unwrap().0
}

/// Whether a pixel within `r` of (x, y) has colour `c` (within 40 of each channel: a
/// multisampled line's partly covered pixels are blends).
fn near(img: &RgbaImage, (x, y): (f64, f64), r: i64, c: [u8; 3]) -> bool {
    let (cx, cy) = (x.floor() as i64, y.floor() as i64);
    (-r..=r).any(|dy| {
        (-r..=r).any(|dx| {
            let (px, py) = (cx + dx, cy + dy);
            px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() && {
                let p = img.get_pixel(px as u32, py as u32).0;
                (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= 40)
            }
        })
    })
}

#[test]
fn light_markers_are_drawn_where_the_lights_are_over_everything() {
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    for msaa in [1, 4] {
        // The point light sits behind the sphere as the camera sees it: its marker is drawn
        // over the sphere all the same.
        let s = scene(&format!(
            r#"{{"image": {{"width": 96, "height": 80}}, "render": {{"msaa": {msaa}}},
                "camera": {{"eye": [0, 0, 6], "target": [0, 0, 0]}},
                "lights": [{{"type": "point", "position": [0.3, 0.2, -2]}},
                           {{"type": "spot", "position": [-1.6, 1.2, 0.5], "direction": [1, -1, -0.3], "cutoff_deg": 20}}],
                "objects": [{{"mesh": {{"sphere": {{"segments": 24, "rings": 12}}}},
                             "material": {{"kd": [0.2, 0.4, 0.9]}}}}]}}"#
        ));
        let lights = Overlay {
            lights: true,
            ..Overlay::default()
        };
        let plain = render(&mut gpu, &s, Overlay::default());
        let marked = render(&mut gpu, &s, lights);
        let yellow = rgb8(LIGHT_COLOR);
        for p in [[0.3, 0.2, -2.0], [-1.6, 1.2, 0.5]] {
            let at = project(&s, DVec3::from(p)).expect("in front");
            assert!(
                near(&marked, at, 1, yellow),
                "msaa {msaa}: no marker at {at:?}"
            );
            // The control: the frame without the overlay has no yellow there.
            assert!(
                !near(&plain, at, 1, yellow),
                "msaa {msaa}: yellow without the overlay"
            );
        }
        // Only the markers changed: every other pixel is the plain frame's.
        let changed = plain
            .pixels()
            .zip(marked.pixels())
            .filter(|(a, b)| a != b)
            .count();
        // Measured: 248 (one sample a pixel), 364 (4× MSAA: the lines' edges blend).
        assert!(
            (200..=400).contains(&changed),
            "msaa {msaa}: {changed} pixels changed"
        );
    }
}

#[test]
fn the_wireframe_shows_the_visible_edges_and_not_the_hidden_ones() {
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let json = r#"{"image": {"width": 160, "height": 128, "background": [0.6, 0.7, 0.8]},
        "camera": {"eye": [1.3, 0.9, 3.1], "target": [0, 0, 0]},
        "lights": [{"type": "point", "position": [2, 3, 4]}],
        "ambient": [0.3, 0.3, 0.3],
        "objects": [{"mesh": {"sphere": {"segments": 12, "rings": 6}}, "shading": "gouraud",
                     "material": {"kd": [0.9, 0.6, 0.3]}}]}"#;
    let s = scene(json);
    let wire = Overlay {
        wireframe: true,
        ..Overlay::default()
    };
    let plain = render(&mut gpu, &s, Overlay::default());
    let drawn = render(&mut gpu, &s, wire);
    let black = rgb8(WIREFRAME_COLOR);
    // The mesh's edges, as the renderer tessellates it, split by whether they face the eye.
    let data = mesh::build(&s.objects[0].mesh).unwrap();
    let eye = DVec3::from(s.camera.eye);
    let point = |i: u32| DVec3::from(data.positions[i as usize].map(f64::from));
    let normal = |i: u32| DVec3::from(data.normals[i as usize].map(f64::from));
    // Front: clearly facing the eye; back: clearly away; the edges between (about the
    // silhouette) may show or not, so a pixel near one of them is not judged.
    let (mut front, mut between, mut back) = (Vec::new(), Vec::new(), Vec::new());
    for t in data.indices.chunks_exact(3) {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let mid = (point(a) + point(b)) * 0.5;
            let facing = ((normal(a) + normal(b)).normalize()).dot((eye - mid).normalize());
            let (pa, pb) = (
                project(&s, point(a)).unwrap(),
                project(&s, point(b)).unwrap(),
            );
            if facing > 0.15 {
                front.push((pa, pb));
            } else if facing < -0.3 {
                back.push((pa, pb));
            } else {
                between.push((pa, pb));
            }
        }
    }
    let distance = |(x, y): (f64, f64), ((ax, ay), (bx, by)): ((f64, f64), (f64, f64))| {
        let (dx, dy) = (bx - ax, by - ay);
        let t = (((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy).max(1e-12)).clamp(0.0, 1.0);
        ((x - ax - t * dx).powi(2) + (y - ay - t * dy).powi(2)).sqrt()
    };
    let to_front = |p| {
        front
            .iter()
            .chain(&between)
            .map(|e| distance(p, *e))
            .fold(f64::MAX, f64::min)
    };
    let to_back = |p| {
        back.iter()
            .map(|e| distance(p, *e))
            .fold(f64::MAX, f64::min)
    };
    // Every front edge's midpoint is drawn black (control: not so without the overlay).
    let mut shown = 0;
    for &(a, b) in &front {
        let mid = ((a.0 + b.0) * 0.5, (a.1 + b.1) * 0.5);
        if near(&drawn, mid, 1, black) {
            shown += 1;
        }
        assert!(
            !near(&plain, mid, 0, black),
            "black at {mid:?} without the overlay"
        );
    }
    assert!(
        shown * 100 >= front.len() * 95,
        "{shown} of {} front edges drawn",
        front.len()
    );
    // Pixels on a back edge and away from every other one: hidden by the depth test. There are
    // many (the check has power), and none changed.
    let mut lone_back = 0;
    let mut changed_there = 0;
    for y in 0..s.image.height {
        for x in 0..s.image.width {
            let p = (x as f64 + 0.5, y as f64 + 0.5);
            if to_back(p) < 0.5 && to_front(p) > 2.5 {
                lone_back += 1;
                if plain.get_pixel(x, y) != drawn.get_pixel(x, y) {
                    changed_there += 1;
                }
            }
        }
    }
    // Measured: 434 such pixels; every one of the 104 front edges drawn.
    assert!(
        lone_back > 400,
        "{lone_back} pixels lie on back edges alone"
    );
    assert_eq!(
        changed_there, 0,
        "hidden edges drawn at {changed_there} of {lone_back}"
    );
}

#[test]
fn the_normals_start_at_the_vertices_and_point_out() {
    let mut gpu = NativeRenderer::new(None).expect("software adapter");
    let s = scene(
        r#"{"image": {"width": 128, "height": 128},
            "camera": {"eye": [0, 0, 4], "target": [0, 0, 0]},
            "lights": [{"type": "directional", "direction": [0, 0, -1]}],
            "objects": [{"mesh": {"cube": {}}, "transform": {"rotate_deg": [25, 35, 0], "scale": [0.8, 0.8, 0.8]}}]}"#,
    );
    let normals = Overlay {
        normals: true,
        ..Overlay::default()
    };
    let plain = render(&mut gpu, &s, Overlay::default());
    let drawn = render(&mut gpu, &s, normals);
    let cyan = rgb8(NORMAL_COLOR);
    // The front-facing face's corners: a normal starts at each.
    let m = s.objects[0].transform.matrix();
    let nm = s.objects[0].transform.normal_matrix();
    let data = mesh::build(&s.objects[0].mesh).unwrap();
    let eye = DVec3::from(s.camera.eye);
    let mut checked = 0;
    for (p, n) in data.positions.iter().zip(&data.normals) {
        let p = m.transform_point3(DVec3::from(p.map(f64::from)));
        let n = (nm * DVec3::from(n.map(f64::from))).normalize();
        if n.dot((eye - p).normalize()) > 0.3 {
            // Halfway along the drawn normal (6 % of the cube's bounds' diagonal).
            let tip = p + n * 0.03;
            let at = project(&s, tip).unwrap();
            assert!(near(&drawn, at, 1, cyan), "no normal near {at:?}");
            assert!(
                !near(&plain, at, 1, cyan),
                "cyan at {at:?} without the overlay"
            );
            checked += 1;
        }
    }
    assert!(checked >= 8, "{checked} vertices checked");
}
