//! "Explain a pixel" (issue 13, item 10) against the f64 reference it explains.
//!
//! For several pixels of several scenes (point, spot and directional lights, Blinn, 4× MSAA,
//! a diffuse map, a normal map, an environment with reflection, background pixels) the
//! explanation's resolved value, encoded, must be the reference image's pixel — bit for bit,
//! since both come from the same tracer and the same resolve. Its terms are then checked
//! against the equation restated here from the spec (not the library's code): each vector and
//! factor from the explanation's own p, n and v, and the colour as their sum. Controls: a
//! neighbouring pixel's explanation and a scene with a changed light do not match.

use crate::server_support;

use glam::DVec3;
use serde_json::{json, Value};
use server_support::{decode_png, error_body, post_json, Server};
use shadelab::color::{srgb_encode, to_unorm8};
use shadelab::reference::explain::{explain, PixelExplanation, SampleExplanation};
use shadelab::reference::{self, ReferenceError, Seen};
use shadelab::scene::{Encoding, LightKind, Scene, SpecularModel};
use shadelab::texture::{NoAssets, TextureLimits};
use std::path::PathBuf;

fn scene_file(name: &str) -> Scene {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/scenes")
        .join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
    shadelab::scene::parse_scene(&text).unwrap_or_else(|e| panic!("{name}: {e:?}"))
}

fn explained(scene: &Scene, x: u32, y: u32) -> PixelExplanation {
    explain(scene, &NoAssets, &TextureLimits::default(), x, y)
        .unwrap_or_else(|e| panic!("({x}, {y}): {e}"))
}

fn rgb_at(image: &image::RgbaImage, x: u32, y: u32) -> [u8; 3] {
    let p = image.get_pixel(x, y).0;
    [p[0], p[1], p[2]]
}

/// Rounding only: the restated equation and the library's differ in operation order.
const TIGHT: f64 = 1e-9;

fn close3(what: &str, a: DVec3, b: DVec3) {
    assert!(
        (a - b).abs().max_element() <= TIGHT * (1.0 + b.abs().max_element()),
        "{what}: {a} vs {b}"
    );
}

fn close(what: &str, a: f64, b: f64) {
    assert!(
        (a - b).abs() <= TIGHT * (1.0 + b.abs()),
        "{what}: {a} vs {b}"
    );
}

/// The equation restated from docs/scene-format.md for one sample, from the explanation's own
/// p, n, v and coefficients; returns the sample's linear colour.
fn check_sample(scene: &Scene, s: &SampleExplanation) -> DVec3 {
    let colour = s.seen.colour();
    let Seen::Surface(surface) = &s.seen else {
        assert!(s.lights.is_empty(), "a background sample lists lights");
        if let Seen::Background(bg) = &s.seen {
            close3("background", *bg, DVec3::from(scene.image.background));
        }
        return colour;
    };
    let t = surface
        .terms
        .as_ref()
        .expect("the ground truth is exact everywhere");
    let eye = DVec3::from(scene.camera.eye);
    // p on the ray, at view depth t (the ray's forward component is 1).
    close3("p on the ray", (t.p - eye).normalize(), s.ray);
    let forward = (DVec3::from(scene.camera.target) - eye).normalize();
    close("t is the view depth", (t.p - eye).dot(forward), t.t);
    close3("v", t.v, (eye - t.p).normalize());
    close("|n|", t.n.length(), 1.0);
    let c = &t.coefficients;
    let (n, v, p) = (t.n, t.v, t.p);
    assert_eq!(s.lights.len(), scene.lights.len());
    let mut diffuse_light = DVec3::ZERO;
    let mut specular = DVec3::ZERO;
    for (j, (term, light)) in s.lights.iter().zip(&scene.lights).enumerate() {
        let at = |what: &str| format!("lights[{j}] {what}");
        let (l, distance, attenuation) = match &light.kind {
            LightKind::Directional { direction } => {
                (-DVec3::from(*direction).normalize(), None, None)
            }
            LightKind::Point {
                position,
                attenuation,
            }
            | LightKind::Spot {
                position,
                attenuation,
                ..
            } => {
                let to = DVec3::from(*position) - p;
                let d = to.length();
                let f = 1.0
                    / (attenuation.constant
                        + attenuation.linear * d
                        + attenuation.quadratic * d * d);
                (to / d, Some(d), Some(f))
            }
        };
        close3(&at("l"), term.at.l, l);
        assert_eq!(
            term.at.distance.is_some(),
            distance.is_some(),
            "{}",
            at("distance")
        );
        if let (Some(a), Some(b)) = (term.at.distance, distance) {
            close(&at("distance"), a, b);
        }
        close(
            &at("f_att"),
            term.at.attenuation,
            attenuation.unwrap_or(1.0),
        );
        let spot = match &light.kind {
            LightKind::Spot {
                direction,
                cutoff_deg,
                exponent,
                ..
            } => {
                let cos = DVec3::from(*direction).normalize().dot(-l);
                if cos >= cutoff_deg.to_radians().cos() {
                    cos.powf(*exponent)
                } else {
                    0.0
                }
            }
            _ => 1.0,
        };
        close(&at("f_spot"), term.at.spot, spot);
        close(&at("n·l"), term.n_dot_l, n.dot(l));
        let n_dot_l = n.dot(l);
        let (vector, cosine) = match scene.render.specular {
            SpecularModel::Phong => {
                let r = 2.0 * n_dot_l * n - l;
                (r, r.dot(v))
            }
            SpecularModel::Blinn => {
                let h = (l + v).normalize();
                (h, n.dot(h))
            }
        };
        let spec = if n_dot_l > 0.0 {
            assert!(term.specular_part.vector.is_some(), "{}", at("r/h"));
            close3(&at("r/h"), term.specular_part.vector.unwrap(), vector);
            close(&at("cosine"), term.specular_part.cosine, cosine);
            if c.shininess == 0.0 {
                1.0
            } else {
                cosine.max(0.0).powf(c.shininess)
            }
        } else {
            0.0
        };
        close(&at("specular factor"), term.specular_part.factor, spec);
        let f = term.at.attenuation * term.at.spot;
        let d = f * DVec3::from(light.diffuse) * n_dot_l.max(0.0);
        let sp = f * c.ks * DVec3::from(light.specular) * spec;
        close3(&at("diffuse light"), term.diffuse, d);
        close3(&at("specular"), term.specular, sp);
        diffuse_light += d;
        specular += sp;
    }
    close3(
        "ambient",
        t.local.ambient,
        c.ka * DVec3::from(scene.ambient),
    );
    close3("diffuse", t.local.diffuse, c.kd * diffuse_light);
    close3("specular", t.local.specular, specular);
    let reflection = t.reflection.map_or(DVec3::ZERO, |r| {
        close3("R", r.r, 2.0 * n.dot(v) * n - v);
        close3("k_r ⊙ E", r.term, r.kr * r.radiance);
        r.term
    });
    let sum = c.ka * DVec3::from(scene.ambient)
        + c.kd * diffuse_light
        + specular
        + t.emission
        + reflection;
    close3("the sum of the terms", colour, sum);
    colour
}

/// Checks pixel (x, y): the equation restated, the resolve, and the reference image's value.
fn check_pixel(scene: &Scene, image: &image::RgbaImage, x: u32, y: u32) -> PixelExplanation {
    let e = explained(scene, x, y);
    let expected_samples = if scene.render.msaa == 4 { 4 } else { 1 };
    assert_eq!(e.samples.len(), expected_samples);
    let mut sum = DVec3::ZERO;
    for s in &e.samples {
        let c = check_sample(scene, s);
        sum += c.clamp(DVec3::ZERO, DVec3::ONE);
    }
    close3(
        "resolve",
        DVec3::from(e.linear),
        sum / expected_samples as f64,
    );
    let encoded = e.linear.map(|c| {
        to_unorm8(match scene.render.encoding {
            Encoding::Srgb => srgb_encode(c),
            Encoding::Linear => c,
        })
    });
    assert_eq!(e.encoded, encoded, "({x}, {y}): the encoding");
    assert_eq!(
        e.encoded,
        rgb_at(image, x, y),
        "({x}, {y}): the explanation is not the reference's pixel"
    );
    e
}

/// A 7 × 7 grid of pixels over the image (corners included), and the centre.
fn pixels(scene: &Scene) -> Vec<(u32, u32)> {
    let (w, h) = (scene.image.width, scene.image.height);
    let mut out = vec![(w / 2, h / 2)];
    for i in 0..7 {
        for j in 0..7 {
            out.push((i * (w - 1) / 6, j * (h - 1) / 6));
        }
    }
    out
}

#[test]
fn the_explanation_is_the_reference_pixel_and_the_equation_term_by_term() {
    let scenes = [
        "point-phong-sphere",
        "spot-exponent-attenuation",
        "directional-gouraud",
        "blinn-attenuation",
        "msaa4-cube",
        "linear-encoding",
        "sixteen-lights",
        "maps/diffuse-checker-plane",
        "maps/normal-map-sphere",
        "maps/reflection-equirect",
    ];
    let mut kinds = std::collections::BTreeSet::new();
    for name in scenes {
        let scene = scene_file(name);
        let image = reference::render(&scene).unwrap();
        let (mut objects, mut background, mut textured, mut reflected) = (0, 0, 0, 0);
        for (x, y) in pixels(&scene) {
            let e = check_pixel(&scene, &image, x, y);
            for s in &e.samples {
                match &s.seen {
                    Seen::Surface(surface) => {
                        objects += 1;
                        let t = surface.terms.as_ref().unwrap();
                        textured += usize::from(
                            t.diffuse_texel != DVec3::ONE || t.n != t.interpolated_normal,
                        );
                        reflected += usize::from(t.reflection.is_some());
                        for (term, light) in s.lights.iter().zip(&scene.lights) {
                            if term.diffuse != DVec3::ZERO {
                                kinds.insert(match light.kind {
                                    LightKind::Directional { .. } => "directional",
                                    LightKind::Point { .. } => "point",
                                    LightKind::Spot { .. } => "spot",
                                });
                            }
                        }
                    }
                    _ => background += 1,
                }
            }
        }
        eprintln!("{name}: {objects} object samples, {background} background, {textured} mapped, {reflected} reflected");
        assert!(objects > 0, "{name}: no pixel on an object");
        if name.starts_with("maps/d") || name.starts_with("maps/n") {
            assert!(textured > 0, "{name}: no mapped sample");
        }
        if name.starts_with("maps/reflection") {
            assert!(reflected > 0, "{name}: no reflection");
        }
        if name == "point-phong-sphere" {
            assert!(background > 0, "{name}: no background pixel");
        }
    }
    assert_eq!(
        kinds.into_iter().collect::<Vec<_>>(),
        ["directional", "point", "spot"],
        "every light type lit some explained pixel"
    );
}

/// Controls: a neighbour's explanation is not this pixel's value (where they differ), and
/// changing a light changes the explanation away from the image's value.
#[test]
fn a_neighbour_or_a_changed_light_does_not_match() {
    let scene = scene_file("point-phong-sphere");
    let image = reference::render(&scene).unwrap();
    let (w, h) = (scene.image.width, scene.image.height);
    // A lit pixel on the sphere (n·l > 0.3) whose right-hand neighbour differs in the image.
    let (x, y) = (0..w - 1)
        .map(|x| (x, h / 2 + 7))
        .find(|&(x, y)| {
            let e = explained(&scene, x, y);
            e.samples[0].seen.id().is_some()
                && e.samples[0].lights.iter().any(|t| t.n_dot_l > 0.3)
                && rgb_at(&image, x, y) != rgb_at(&image, x + 1, y)
        })
        .expect("a row crossing the sphere varies");
    eprintln!(
        "control pixel ({x}, {y}): {:?}, its neighbour {:?}",
        rgb_at(&image, x, y),
        rgb_at(&image, x + 1, y)
    );
    let neighbour = explained(&scene, x + 1, y);
    assert_ne!(
        neighbour.encoded,
        rgb_at(&image, x, y),
        "the neighbour matched"
    );
    assert_eq!(neighbour.encoded, rgb_at(&image, x + 1, y));

    let mut dimmer = scene.clone();
    for light in &mut dimmer.lights {
        light.diffuse = light.diffuse.map(|c| c * 0.5);
    }
    let changed = explained(&dimmer, x, y);
    eprintln!("with the light halved: {:?}", changed.encoded);
    assert_ne!(
        changed.encoded,
        rgb_at(&image, x, y),
        "a halved light matched"
    );
    assert_eq!(
        changed.encoded,
        rgb_at(&reference::render(&dimmer).unwrap(), x, y)
    );
}

#[test]
fn a_pixel_outside_the_image_is_refused() {
    let scene = scene_file("point-phong-sphere");
    let (w, h) = (scene.image.width, scene.image.height);
    for (x, y) in [(w, 0), (0, h), (u32::MAX, u32::MAX)] {
        assert!(matches!(
            explain(&scene, &NoAssets, &TextureLimits::default(), x, y),
            Err(ReferenceError::OutsideImage { .. })
        ));
    }
    assert!(explain(&scene, &NoAssets, &TextureLimits::default(), w - 1, h - 1).is_ok());
}

/// The JSON `POST /api/explain` answers carries the same numbers, under its documented names.
#[test]
fn the_json_names_every_term() {
    let scene = scene_file("spot-exponent-attenuation");
    let (w, h) = (scene.image.width, scene.image.height);
    let e = explained(&scene, w / 2, h / 2);
    let j = e.to_json(&scene);
    assert_eq!(j["encoded"], serde_json::json!(e.encoded));
    let s = &j["samples"][0];
    assert_eq!(s["seen"], "object");
    assert!(s["object"]["path"]
        .as_str()
        .unwrap()
        .starts_with("objects["));
    let light = &s["lights"][0];
    assert_eq!(light["path"], "lights[0]");
    assert_eq!(light["type"], "spot");
    let Seen::Surface(surface) = &e.samples[0].seen else {
        panic!("the centre is on the sphere")
    };
    let t = surface.terms.as_ref().unwrap();
    let term = &e.samples[0].lights[0];
    assert_eq!(light["spot"].as_f64().unwrap(), term.at.spot);
    assert_eq!(light["attenuation"].as_f64().unwrap(), term.at.attenuation);
    assert!(light["r"].is_array(), "Phong names r");
    let kd_d = t.coefficients.kd * term.diffuse;
    assert_eq!(
        light["diffuse"],
        serde_json::json!([kd_d.x, kd_d.y, kd_d.z])
    );
    for key in [
        "p",
        "n",
        "n_geometric",
        "v",
        "ambient",
        "diffuse",
        "specular",
        "emission",
    ] {
        assert_eq!(s[key].as_array().map(Vec::len), Some(3), "{key}: {s:#}");
    }
}

/// `POST /api/explain` over HTTP: the answer is the library's explanation (the same JSON, with
/// the scene's id), its `encoded` is `/api/reference`'s pixel; bad coordinates are named.
#[test]
fn the_server_explains_a_pixel_and_names_bad_coordinates() {
    let server = Server::start("explain", &["--workers", "1"]);
    let scene = server_support::scene(64, 48, 0.2);
    let parsed = shadelab::scene::parse_value(&scene).unwrap();
    let r = post_json(&server, "/api/reference", &scene.to_string());
    assert_eq!(r.status(), 200, "{}", server.log_tail());
    let image = decode_png(&r.bytes().unwrap());
    let mut seen = Vec::new();
    for (x, y) in [(32, 24), (27, 19), (0, 0), (63, 47)] {
        let body = json!({"scene": scene, "x": x, "y": y});
        let r = post_json(&server, "/api/explain", &body.to_string());
        assert_eq!(r.status(), 200, "{}", server.log_tail());
        let answer: Value = r.json().unwrap();
        assert_eq!(
            answer["encoded"],
            json!(rgb_at(&image, x, y)),
            "({x}, {y}): {answer:#}"
        );
        let library = explained(&parsed, x, y).to_json(&parsed);
        assert_eq!(answer["samples"], library["samples"], "({x}, {y})");
        assert_eq!(answer["linear"], library["linear"]);
        assert_eq!(answer["id"], json!(parsed.content_id()));
        seen.push(answer["samples"][0]["seen"].as_str().unwrap().to_string());
    }
    assert_eq!(seen, ["object", "object", "background", "background"]);

    let refused = |body: Value| error_body(post_json(&server, "/api/explain", &body.to_string()));
    let paths = |b: &Value| -> Vec<String> {
        b["details"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d["path"].as_str().unwrap().to_string())
            .collect()
    };
    for (body, status, want) in [
        (json!({"scene": scene, "x": 64, "y": 0}), 400, vec!["x"]),
        (json!({"scene": scene, "x": 0, "y": 48}), 400, vec!["y"]),
        (
            json!({"scene": scene, "x": -1, "y": -5}),
            400,
            vec!["x", "y"],
        ),
        (json!({"scene": scene, "y": 0}), 422, vec!["x"]),
        (
            json!({"scene": scene, "x": 1.5, "y": "2"}),
            422,
            vec!["x", "y"],
        ),
        (
            json!({"scene": scene, "x": 1, "y": 2, "z": 3}),
            422,
            vec!["z"],
        ),
        (
            json!({"scene": {"lights": [{"type": "lamp"}]}, "x": 1, "y": 2}),
            422,
            vec!["scene.lights[0].type"],
        ),
        (json!({"x": 1, "y": 2}), 422, vec!["scene"]),
        (json!([1, 2]), 422, vec!["$"]),
    ] {
        let (got, b) = refused(body.clone());
        assert_eq!(
            (got, paths(&b)),
            (status, want.iter().map(|s| s.to_string()).collect()),
            "{body}: {b:#}"
        );
    }
    // Control: a pixel inside is accepted at the edge.
    let r = post_json(
        &server,
        "/api/explain",
        &json!({"scene": scene, "x": 63, "y": 0}).to_string(),
    );
    assert_eq!(r.status(), 200);
    server.assert_healthy();
}
