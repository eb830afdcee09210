//! `shadelab serve` over real HTTP: every route's happy path, a restart keeping the store,
//! each kind of bad input with its status and JSON body, the security headers, same-origin
//! policy and rate limit.

use crate::server_support;

use base64::Engine as _;
use serde_json::{json, Value};
use server_support::*;

const B64: base64::engine::GeneralPurpose = base64::engine::general_purpose::STANDARD;

fn scene_json_value(text: &str) -> Value {
    serde_json::from_str(text).expect("scene JSON")
}

fn png_of(image: &image::RgbaImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut out, image::ImageFormat::Png)
        .expect("encode a PNG");
    out.into_inner()
}

/// GETs `path`: 200 with the id routes' immutable caching, and 304 when revalidated with its
/// ETag. Returns the body.
fn get_immutable(http: &reqwest::blocking::Client, server: &Server, path: &str) -> Vec<u8> {
    let r = http.get(server.url(path)).send().unwrap();
    assert_eq!(r.status(), 200, "GET {path}");
    assert_eq!(
        r.headers()["cache-control"],
        "public, max-age=31536000, immutable",
        "GET {path}"
    );
    let etag = r.headers()["etag"].to_str().unwrap().to_string();
    let body = r.bytes().unwrap().to_vec();
    let r = http
        .get(server.url(path))
        .header("if-none-match", &etag)
        .send()
        .unwrap();
    assert_eq!(r.status(), 304, "GET {path} with If-None-Match: {etag}");
    body
}

#[test]
fn every_route_answers_its_happy_path() {
    let server = Server::start("happy", &["--workers", "1"]);
    let http = client();

    // Liveness and info.
    let health: Value = http
        .get(server.url("/api/health"))
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert_eq!(health["status"], "ok");
    let info: Value = http
        .get(server.url("/api/info"))
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert!(info["adapter"].as_str().unwrap().contains("Cpu"), "{info}");
    assert_eq!(info["version"], env!("CARGO_PKG_VERSION"));
    for limit in [
        "max_body_bytes",
        "max_asset_bytes",
        "max_image_pixels",
        "max_triangles",
        "workers",
        "queue_length",
        "render_timeout_ms",
        "rate_per_second",
        "rate_burst",
    ] {
        assert!(info["limits"][limit].is_number(), "limits.{limit}: {info}");
    }

    // The playground page.
    let page = http.get(server.url("/")).send().unwrap();
    assert_eq!(page.status(), 200);
    assert!(page.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/html"));
    assert!(page.text().unwrap().contains("<html"));

    // Render: a PNG of the scene's size from the software adapter.
    let scene = scene(64, 48, 0.3).to_string();
    let r = post_json(&server, "/api/render", &scene);
    assert_eq!(r.status(), 200, "{}", server.log_tail());
    assert_eq!(r.headers()["content-type"], "image/png");
    let ms: f64 = r.headers()["x-render-ms"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(ms > 0.0);
    assert!(r.headers()["x-adapter"].to_str().unwrap().contains("Cpu"));
    assert_eq!(r.headers()["x-cache"], "miss");
    let gpu_png = r.bytes().unwrap().to_vec();
    let gpu = decode_png(&gpu_png);
    assert_eq!(gpu.dimensions(), (64, 48));
    let centre = gpu.get_pixel(32, 24).0;
    assert!(
        centre[0] > 40,
        "the sphere is lit at the centre: {centre:?}"
    );
    // The same scene again comes from the render cache, the same bytes.
    let again = post_json(&server, "/api/render", &scene);
    assert_eq!(again.headers()["x-cache"], "hit");
    assert_eq!(again.bytes().unwrap().to_vec(), gpu_png);

    // Reference: the f64 ground truth, same size.
    let r = post_json(&server, "/api/reference", &scene);
    assert_eq!(r.status(), 200, "{}", server.log_tail());
    assert_eq!(r.headers()["content-type"], "image/png");
    let reference = decode_png(&r.bytes().unwrap());
    assert_eq!(reference.dimensions(), (64, 48));

    // Compare: the server's own render matches exactly; a black image does not.
    let body = json!({"scene": serde_json::from_str::<Value>(&scene).unwrap(), "png": B64.encode(&gpu_png)});
    let r = post_json(&server, "/api/compare", &body.to_string());
    assert_eq!(r.status(), 200, "{}", server.log_tail());
    let compared: Value = r.json().unwrap();
    assert_eq!(compared["metrics"]["max_abs"], 0, "{compared}");
    assert!(
        compared["metrics"]["psnr_db"].is_null(),
        "identical: infinite PSNR"
    );
    let heat = decode_png(&B64.decode(compared["diff_png"].as_str().unwrap()).unwrap());
    assert_eq!(heat.dimensions(), (64, 48));
    let black = png_of(&image::RgbaImage::from_pixel(
        64,
        48,
        image::Rgba([0, 0, 0, 255]),
    ));
    let body = json!({"scene": serde_json::from_str::<Value>(&scene).unwrap(),
                      "png": format!("data:image/png;base64,{}", B64.encode(&black))});
    let compared: Value = post_json(&server, "/api/compare", &body.to_string())
        .json()
        .unwrap();
    assert!(
        compared["metrics"]["max_abs"].as_u64().unwrap() > 40,
        "{compared}"
    );
    assert!(compared["metrics"]["flip_mean"].as_f64().unwrap() > 0.0);

    // Store: 201 with the content id; the same scene again is 200 with the same id.
    let stored_text = format!("  {scene}\n");
    let r = post_json(&server, "/api/scenes", &stored_text);
    assert_eq!(r.status(), 201);
    let stored: Value = r.json().unwrap();
    let id = stored["id"].as_str().unwrap().to_string();
    assert_eq!(id.len(), 16);
    assert_eq!(stored["url"], format!("/s/{id}"));
    let r = post_json(&server, "/api/scenes", &scene);
    assert_eq!(r.status(), 200, "a repeat is not a new scene");
    assert_eq!(r.json::<Value>().unwrap()["id"], id.as_str());
    // GET returns the first posted body byte for byte, immutable.
    let body = get_immutable(&http, &server, &format!("/api/scenes/{id}"));
    assert_eq!(String::from_utf8(body).unwrap(), stored_text);
    // Its render, cached and immutable, with a 304 on revalidation.
    let body = get_immutable(&http, &server, &format!("/api/scenes/{id}/render.png"));
    assert_eq!(body, gpu_png, "the same scene, the same render");
    let r = http
        .get(server.url(&format!("/api/scenes/{id}/reference.png")))
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    // The playground opened on it, its render preloaded for the first picture; the page of
    // `/` preloads nothing (the control: the tag is the stored scene's alone).
    let r = http.get(server.url(&format!("/s/{id}"))).send().unwrap();
    assert_eq!(r.status(), 200);
    let page = r.text().unwrap();
    assert!(page.contains("<html"));
    let preload = format!(
        "<link rel=\"preload\" as=\"image\" fetchpriority=\"high\" href=\"/api/scenes/{id}/render.png\">"
    );
    assert!(page.contains(&preload), "{page}");
    assert!(
        page.find(&preload) < page.find("<script"),
        "before the scripts"
    );
    // And the picture itself where the frame will be, at the scene's size, labelled; on the
    // frame-only page (`?frame=1`) beside the canvas, the body already in its frame layout.
    let size = shadelab::scene::parse_scene(&scene).unwrap().image;
    let picture = format!(
        "<img id=\"first-picture\" src=\"/api/scenes/{id}/render.png\" width=\"{}\" height=\"{}\"",
        size.width, size.height
    );
    let slot = "<div id=\"canvas-slot\">";
    assert!(page.contains(&format!("{slot}{picture}")), "{page}");
    assert!(page.contains("<span id=\"first-picture-label\""), "{page}");
    assert!(!page.contains("<body class=\"frame\""), "{page}");
    let framed = http
        .get(server.url(&format!("/s/{id}?backend=webgl&frame=1")))
        .send()
        .unwrap();
    assert_eq!(framed.status(), 200);
    let framed = framed.text().unwrap();
    assert!(framed.contains("<body class=\"frame\""), "{framed}");
    let canvas_end = framed.find("</canvas>").unwrap() + "</canvas>".len();
    assert!(framed[canvas_end..].starts_with(&picture), "{framed}");
    assert!(!framed.contains(&format!("{slot}<img")), "{framed}");
    // The controls: `/` has no picture and no preload, and `?frame=1` is its frame layout only.
    let page_of = |path: &str| http.get(server.url(path)).send().unwrap().text().unwrap();
    let home = page_of("/");
    assert!(!home.contains("rel=\"preload\" as=\"image\""), "{home}");
    assert!(!home.contains("id=\"first-picture\""), "{home}");
    assert!(!home.contains("<body class=\"frame\""), "{home}");
    let home_frame = page_of("/?frame=1");
    assert!(home_frame.contains("<body class=\"frame\""), "{home_frame}");
    assert!(!home_frame.contains("id=\"first-picture\""), "{home_frame}");
    // Any query is a page (a repeated parameter too), and the first `frame` is the one read,
    // as the page's script reads it.
    for (path, frame) in [
        ("/?frame=1&frame=2", true),
        ("/?frame=2&frame=1&x=%ff", false),
    ] {
        let r = http.get(server.url(path)).send().unwrap();
        assert_eq!(r.status(), 200, "{path}");
        let text = r.text().unwrap();
        assert_eq!(
            text.contains("<body class=\"frame\""),
            frame,
            "{path}: {text}"
        );
    }

    // Assets: a PNG stored by the hash of its bytes, usable from a scene.
    let texture = png_of(&image::RgbaImage::from_fn(8, 8, |x, y| {
        image::Rgba([(x * 32) as u8, (y * 32) as u8, 128, 255])
    }));
    let upload = || {
        http.post(server.url("/api/assets"))
            .header("content-type", "image/png")
            .body(texture.clone())
            .send()
            .unwrap()
    };
    let r = upload();
    assert_eq!(r.status(), 201, "{}", server.log_tail());
    let asset: Value = r.json().unwrap();
    let asset_id = asset["id"].as_str().unwrap().to_string();
    assert!(asset_id.starts_with("asset:"), "{asset}");
    assert_eq!(upload().status(), 200, "the same bytes, the same asset");
    let r = http
        .get(server.url(asset["url"].as_str().unwrap()))
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "image/png");
    assert_eq!(r.bytes().unwrap().to_vec(), texture);
    let textured = json!({
        "image": {"width": 32, "height": 32},
        "lights": [{"type": "directional", "direction": [0, 0, -1]}],
        "materials": {"wall": {"diffuse_map": asset_id}},
        "objects": [{"mesh": {"cube": {}}, "material": "wall"}]
    });
    let r = post_json(&server, "/api/scenes", &textured.to_string());
    assert_eq!(r.status(), 201);
    let r = post_json(&server, "/api/render", &textured.to_string());
    assert_eq!(r.status(), 200, "{}", server.log_tail());
    let with_map = decode_png(&r.bytes().unwrap());
    let mut plain = textured.clone();
    plain["materials"]["wall"] = json!({});
    let r = post_json(&server, "/api/render", &plain.to_string());
    assert_ne!(
        decode_png(&r.bytes().unwrap()),
        with_map,
        "the worker received the asset's bytes and drew with them"
    );

    // The minimal custom shader of docs/custom-shaders.md renders: normals as colours.
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/custom-shaders.md"
    ))
    .unwrap();
    let wgsl = doc
        .split("```")
        .filter_map(|block| block.strip_prefix("wgsl\n"))
        .find(|block| block.contains("@fragment"))
        .expect("the documented minimal shader");
    let mut custom = scene_json_value(&scene);
    custom["shader"] = json!({"wgsl": wgsl});
    let r = post_json(&server, "/api/render", &custom.to_string());
    assert_eq!(r.status(), 200, "{}", r.text().unwrap_or_default());
    let normals = decode_png(&r.bytes().unwrap());
    let facing = normals.get_pixel(32, 24).0;
    assert!(
        facing[2] > 220 && facing[0] < 160,
        "the sphere's centre faces +z: {facing:?}"
    );

    // A glTF asset (one triangle, its buffer a data: URI) imports and is stored.
    let positions: Vec<u8> = [0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let gltf = json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": 36, "uri": format!("data:application/octet-stream;base64,{}", B64.encode(&positions))}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}]
    });
    let r = http
        .post(server.url("/api/assets"))
        .header("content-type", "model/gltf+json")
        .body(gltf.to_string())
        .send()
        .unwrap();
    assert_eq!(r.status(), 201, "{}", server.log_tail());
    let model: Value = r.json().unwrap();
    assert!(
        model["summary"].as_str().unwrap().contains("1 triangles"),
        "{model}"
    );

    // Metrics: Prometheus text with what just happened.
    let text = http
        .get(server.url("/api/metrics"))
        .send()
        .unwrap()
        .text()
        .unwrap();
    assert!(
        text.contains(
            r#"shadelab_http_requests_total{route="/api/render",method="POST",status="200"}"#
        ),
        "{text}"
    );
    assert!(server.metric(r#"shadelab_render_duration_seconds_count{kind="render"}"#) >= 2.0);
    assert!(server.metric(r#"shadelab_render_cache_lookups_total{result="hit"}"#) >= 1.0);
    assert_eq!(server.metric("shadelab_render_queue_depth"), 0.0);
    assert_eq!(server.metric("shadelab_workers_alive"), 1.0);
}

#[test]
fn a_stored_scene_survives_a_restart() {
    let dir = temp_dir("restart");
    let body = format!("{}\n", scene(32, 32, 0.7));
    let id = {
        let mut server = Server::start_in(&dir, &["--workers", "1"]);
        let r = post_json(&server, "/api/scenes", &body);
        assert_eq!(r.status(), 201);
        let id = r.json::<Value>().unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string();
        server.stop();
        id
    };
    let server = Server::start_in(&dir, &["--workers", "1"]);
    let r = client()
        .get(server.url(&format!("/api/scenes/{id}")))
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.text().unwrap(), body);
    let r = client()
        .get(server.url(&format!("/api/scenes/{id}/render.png")))
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(decode_png(&r.bytes().unwrap()).dimensions(), (32, 32));
}

/// The first detail whose path is `path`, or a failure naming the whole body.
fn detail<'a>(body: &'a Value, path: &str) -> &'a Value {
    body["details"]
        .as_array()
        .and_then(|d| d.iter().find(|d| d["path"] == path))
        .unwrap_or_else(|| panic!("no detail at `{path}`: {body}"))
}

#[test]
fn bad_input_is_refused_with_its_status_and_a_json_body() {
    let server = Server::start("bad-input", &["--workers", "1", "--max-body", "64KiB"]);
    let http = client();
    let valid = scene(32, 32, 0.2);

    let cases: Vec<(&str, reqwest::blocking::RequestBuilder, u16, Option<&str>)> = vec![
        (
            "malformed JSON",
            http.post(server.url("/api/render")).header("content-type", "application/json").body("{\"lights\": [}"),
            400,
            Some("$"),
        ),
        (
            "not UTF-8",
            http.post(server.url("/api/render")).header("content-type", "application/json").body(vec![0xff, 0xfe, b'{']),
            400,
            Some("$"),
        ),
        (
            "wrong content type",
            http.post(server.url("/api/render")).header("content-type", "text/plain").body(valid.to_string()),
            415,
            Some("$"),
        ),
        (
            "no content type",
            http.post(server.url("/api/scenes")).body(valid.to_string()),
            415,
            Some("$"),
        ),
        (
            "unknown field",
            http.post(server.url("/api/render")).header("content-type", "application/json").body(r#"{"lihgts": []}"#),
            422,
            Some("lihgts"),
        ),
        (
            "out of range",
            http.post(server.url("/api/render")).header("content-type", "application/json")
                .body(r#"{"image": {"width": 99999, "height": 0}}"#),
            422,
            Some("image.width"),
        ),
        (
            "over the server's pixel limit",
            http.post(server.url("/api/render")).header("content-type", "application/json")
                .body(r#"{"image": {"width": 4096, "height": 4096}}"#),
            422,
            Some("image"),
        ),
        (
            "body over the limit",
            http.post(server.url("/api/render")).header("content-type", "application/json")
                .body(format!("{{\"name\": \"{}\"}}", "x".repeat(100 * 1024))),
            413,
            Some("$"),
        ),
        (
            "a texture that is a file path",
            http.post(server.url("/api/render")).header("content-type", "application/json").body(
                json!({"materials": {"m": {"diffuse_map": "../../etc/passwd"}},
                       "objects": [{"mesh": {"sphere": {}}, "material": "m"}]}).to_string()),
            422,
            Some("materials.m.diffuse_map"),
        ),
        (
            "a texture that is a URL",
            http.post(server.url("/api/scenes")).header("content-type", "application/json").body(
                json!({"objects": [{"mesh": {"sphere": {}},
                                    "material": {"normal_map": {"src": "http://example.com/n.png"}}}]}).to_string()),
            422,
            Some("objects[0].material.normal_map.src"),
        ),
        (
            "a glTF that is a file path",
            http.post(server.url("/api/render")).header("content-type", "application/json").body(
                json!({"objects": [{"mesh": {"gltf": "/etc/passwd"}}]}).to_string()),
            422,
            Some("objects[0].mesh.gltf"),
        ),
        (
            "an asset that was never uploaded",
            http.post(server.url("/api/render")).header("content-type", "application/json").body(
                json!({"objects": [{"mesh": {"sphere": {}}, "material": {"diffuse_map": "asset:AAAAAAAAAAAAAAAA"}}]}).to_string()),
            422,
            Some("objects[0].material.diffuse_map"),
        ),
        (
            "compare without a PNG",
            http.post(server.url("/api/compare")).header("content-type", "application/json")
                .body(json!({"scene": valid, "extra": 1}).to_string()),
            422,
            Some("png"),
        ),
        (
            "compare with an invalid scene",
            http.post(server.url("/api/compare")).header("content-type", "application/json")
                .body(json!({"scene": {"lights": [{"type": "laser"}]}, "png": ""}).to_string()),
            422,
            Some("scene.lights[0].type"),
        ),
        (
            "compare with the wrong size",
            http.post(server.url("/api/compare")).header("content-type", "application/json").body(
                json!({"scene": valid, "png": B64.encode(png_of(&image::RgbaImage::new(8, 8)))}).to_string()),
            422,
            Some("png"),
        ),
        (
            "compare with bytes that are not a PNG",
            http.post(server.url("/api/compare")).header("content-type", "application/json")
                .body(json!({"scene": valid, "png": B64.encode(b"GIF89a not a png")}).to_string()),
            422,
            Some("png"),
        ),
        (
            "an asset of an unsupported type",
            http.post(server.url("/api/assets")).header("content-type", "image/svg+xml").body("<svg/>"),
            415,
            Some("$"),
        ),
        (
            "a PNG upload that is not a PNG",
            http.post(server.url("/api/assets")).header("content-type", "image/png").body(b"\x89PNG\r\n\x1a\ngarbage".to_vec()),
            422,
            Some("$"),
        ),
        (
            "a glTF upload naming an external file",
            http.post(server.url("/api/assets")).header("content-type", "model/gltf+json")
                .body(r#"{"asset": {"version": "2.0"}, "buffers": [{"uri": "../../etc/passwd", "byteLength": 4}]}"#),
            422,
            Some("$"),
        ),
        ("an unknown scene", http.get(server.url("/api/scenes/AAAAAAAAAAAAAAAA")), 404, Some("$")),
        ("a malformed scene id", http.get(server.url("/api/scenes/..%2F..%2Fetc%2Fpasswd")), 404, None),
        ("an unknown route", http.get(server.url("/api/nothing-here")), 404, Some("$")),
        ("a wrong method", http.delete(server.url("/api/render")), 405, Some("$")),
    ];
    for (what, request, status, path) in cases {
        let response = request.send().unwrap_or_else(|e| panic!("{what}: {e}"));
        let (got, body) = error_body(response);
        assert_eq!(got, status, "{what}: {body}");
        if let Some(path) = path {
            let d = detail(&body, path);
            assert!(!d["message"].as_str().unwrap().is_empty(), "{what}: {body}");
        }
        server.assert_healthy();
    }
    // The refused sources name what they refused, and nothing was read.
    let r = post_json(
        &server,
        "/api/render",
        &json!({"materials": {"m": {"diffuse_map": "../../etc/passwd"}}}).to_string(),
    );
    let (_, body) = error_body(r);
    let message = detail(&body, "materials.m.diffuse_map")["message"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(message.contains("never read"), "{message}");
    assert!(
        !body.to_string().contains("root:"),
        "no file content: {body}"
    );

    // Invalid WGSL: a diagnostic at the user's line.
    let source = shadelab::gpu::shader::PHONG_WGSL;
    let line = source
        .lines()
        .position(|l| l.starts_with("fn power("))
        .unwrap() as u64
        + 1;
    let broken = source.replacen("fn power(x: f32,", "fn power(x: f32 oops", 1);
    let mut s = scene(32, 32, 0.2);
    s["shader"] = json!({"wgsl": broken});
    let (status, body) = error_body(post_json(&server, "/api/render", &s.to_string()));
    assert_eq!(status, 422, "{body}");
    assert_eq!(body["error"], "invalid shader");
    let d = detail(&body, "shader.wgsl");
    assert_eq!(d["line"].as_u64(), Some(line), "{body}");
    assert!(d["column"].as_u64().unwrap() > 1, "{body}");
    // A shader missing an entry point is refused before any worker sees it.
    s["shader"] = json!({"wgsl": source.replacen("fn fs_main(", "fn fs_other(", 1)});
    let (status, body) = error_body(post_json(&server, "/api/scenes", &s.to_string()));
    assert_eq!(status, 422);
    assert!(detail(&body, "shader.wgsl")["message"]
        .as_str()
        .unwrap()
        .contains("fs_main"));

    // A shader that naga accepts but that breaks the pipeline's interface (a binding the
    // layout lacks) is refused by wgpu inside the worker: still the user's error, a 422.
    let extra = source
        .replacen(
            "@group(1) @binding(0) var<uniform> object: Object;",
            "@group(1) @binding(0) var<uniform> object: Object;\n@group(3) @binding(0) var<uniform> extra: vec4<f32>;",
            1,
        )
        .replacen("    return encode(color);\n}", "    return encode(color + extra.rgb);\n}", 1);
    assert_ne!(extra, source, "the shader's text changed: update this test");
    s["shader"] = json!({"wgsl": extra});
    let (status, body) = error_body(post_json(&server, "/api/render", &s.to_string()));
    assert_eq!(status, 422, "{body}");
    assert!(
        detail(&body, "shader.wgsl")["message"]
            .as_str()
            .unwrap()
            .contains("group: 3"),
        "{body}"
    );
    server.assert_healthy();

    // Nothing above was a server error, and the server is still fine.
    let text = http
        .get(server.url("/api/metrics"))
        .send()
        .unwrap()
        .text()
        .unwrap();
    assert!(!text.contains("status=\"5"), "no 5xx: {text}");
    let r = post_json(&server, "/api/render", &valid.to_string());
    assert_eq!(r.status(), 200);
}

#[test]
fn responses_carry_the_security_headers_and_refuse_other_origins() {
    let server = Server::start("security", &["--workers", "1"]);
    let http = client();
    for path in ["/", "/api/info", "/api/health", "/api/nothing"] {
        let r = http.get(server.url(path)).send().unwrap();
        let h = r.headers();
        let csp = h["content-security-policy"].to_str().unwrap();
        assert!(csp.contains("default-src 'self'"), "{path}: {csp}");
        assert!(
            csp.contains("script-src 'self' 'wasm-unsafe-eval'"),
            "{path}: {csp}"
        );
        assert!(!csp.contains("unsafe-inline"), "{path}: {csp}");
        assert_eq!(h["x-content-type-options"], "nosniff", "{path}");
        assert!(h.get("x-request-id").is_some(), "{path}");
        assert!(
            h.get("access-control-allow-origin").is_none(),
            "{path}: no CORS grants"
        );
    }
    // One inline script in the page, static/early-picture.js, and the page's CSP allows it by
    // its hash alone (every other response's CSP allows none).
    let r = http.get(server.url("/")).send().unwrap();
    let csp = r.headers()["content-security-policy"]
        .to_str()
        .unwrap()
        .to_string();
    let page = r.text().unwrap();
    assert_eq!(page.matches("<script>").count(), 1, "{page}");
    assert!(!page.contains("onload="), "{page}");
    let inline = page
        .split("<script>")
        .nth(1)
        .and_then(|rest| rest.split("</script>").next())
        .unwrap();
    let file = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/static/early-picture.js"
    ))
    .unwrap();
    assert_eq!(inline, file, "the inline script is static/early-picture.js");
    let allowed = |script: &str| {
        use sha2::Digest as _;
        csp.contains(&format!(
            "'sha256-{}'",
            B64.encode(sha2::Sha256::digest(script.as_bytes()))
        ))
    };
    assert!(allowed(inline), "{csp}");
    // Control: the same script changed by a character is not allowed.
    assert!(!allowed(&inline.replacen("6000", "6001", 1)), "{csp}");
    assert!(
        page.find("<script>") < page.find("rel=\"stylesheet\""),
        "before the style sheet"
    );
    let other = http.get(server.url("/api/info")).send().unwrap();
    assert!(
        !other.headers()["content-security-policy"]
            .to_str()
            .unwrap()
            .contains("sha256"),
        "only the page allows the script"
    );

    // Another origin's page can neither read nor drive the API; a preflight gets no grant.
    let scene = scene(16, 16, 0.5).to_string();
    let r = http
        .post(server.url("/api/scenes"))
        .header("content-type", "application/json")
        .header("origin", "http://evil.example")
        .body(scene.clone())
        .send()
        .unwrap();
    let (status, _) = error_body(r);
    assert_eq!(status, 403);
    let r = http
        .request(reqwest::Method::OPTIONS, server.url("/api/render"))
        .header("origin", "http://evil.example")
        .header("access-control-request-method", "POST")
        .send()
        .unwrap();
    assert!(r.headers().get("access-control-allow-origin").is_none());
    assert_eq!(r.status(), 403);
    // The page's own origin is fine.
    let own = server.base.clone();
    let r = http
        .post(server.url("/api/scenes"))
        .header("content-type", "application/json")
        .header("origin", own)
        .body(scene)
        .send()
        .unwrap();
    assert_eq!(r.status(), 201);

    // Nothing from the URL is echoed into HTML.
    let r = http
        .get(server.url("/s/%3Cscript%3Ealert(1)%3C%2Fscript%3E"))
        .send()
        .unwrap();
    assert_eq!(r.status(), 404);
    // The page itself (which says in one line that no such scene is stored), never raw JSON.
    assert!(
        r.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/html"),
        "{:?}",
        r.headers()
    );
    let text = r.text().unwrap();
    assert!(text.contains("id=\"view\""), "not the page: {text}");
    assert!(!text.contains("rel=\"preload\" as=\"image\""), "{text}");
    assert!(!text.contains("id=\"first-picture\""), "{text}");
    assert!(
        !text.contains("<script>") && !text.contains("alert(1)"),
        "{text}"
    );
    // Static files stay inside static/.
    for path in [
        "/../Cargo.toml",
        "/..%2FCargo.toml",
        "/%2e%2e/Cargo.toml",
        "/static/../../Cargo.toml",
    ] {
        let r = http.get(server.url(path)).send().unwrap();
        let status = r.status();
        let text = r.text().unwrap();
        assert!(
            !text.contains("[package]"),
            "{path} escaped static/ ({status})"
        );
    }
}

#[test]
fn the_rate_limit_answers_429_with_retry_after() {
    let server = Server::start("rate", &["--workers", "1", "--rate", "0.5", "--burst", "2"]);
    let body = scene(16, 16, 0.1).to_string();
    for _ in 0..2 {
        assert_eq!(
            post_json(&server, "/api/scenes", &body).status().as_u16() / 100,
            2
        );
    }
    let r = post_json(&server, "/api/scenes", &body);
    let retry: u64 = r.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(retry >= 1);
    let (status, body) = error_body(r);
    assert_eq!(status, 429, "{body}");
    // Reads are not limited; a link's render is, though it is a GET.
    server.assert_healthy();
    let r = client()
        .get(server.url("/api/render.png?scene=____"))
        .send()
        .unwrap();
    assert_eq!(r.status(), 429);
    assert_eq!(server.metric("shadelab_rate_limited_total"), 2.0);
}

/// The playground's files go out compressed when the client accepts it: the built ones as the
/// brotli or gzip copies beside them (`scripts/build-web` writes those), everything else
/// compressed as it is sent; each with `Content-Encoding` and `Vary: accept-encoding`. A client
/// that accepts neither gets the file as it is.
#[test]
fn static_files_are_sent_precompressed_or_compressed_with_vary() {
    use std::io::Read as _;
    let dir = temp_dir("compressed-static");
    let site = dir.join("site");
    std::fs::create_dir_all(site.join("pkg")).unwrap();
    std::fs::write(site.join("index.html"), "<!doctype html><title>t</title>").unwrap();
    let wasm: Vec<u8> = (0..20_000u32)
        .flat_map(|i| (i % 251).to_le_bytes())
        .collect();
    std::fs::write(site.join("pkg/x.wasm"), &wasm).unwrap();
    // Stand-ins for the copies: the server must send these bytes as they are.
    std::fs::write(site.join("pkg/x.wasm.br"), b"the brotli copy").unwrap();
    std::fs::write(site.join("pkg/x.wasm.gz"), b"the gzip copy").unwrap();
    let script = "console.log('hello');\n".repeat(200);
    std::fs::write(site.join("app.js"), &script).unwrap();
    let server = Server::start_in(&dir, &["--static", site.to_str().unwrap()]);
    let get = |path: &str, accept: Option<&str>| {
        let mut request = client().get(server.url(path));
        if let Some(a) = accept {
            request = request.header("accept-encoding", a);
        }
        let response = request.send().unwrap();
        assert_eq!(response.status(), 200, "{path}");
        let header = |name: &str| {
            response
                .headers()
                .get(name)
                .map(|v| v.to_str().unwrap().to_string())
        };
        let (encoding, vary) = (header("content-encoding"), header("vary"));
        (encoding, vary, response.bytes().unwrap().to_vec())
    };
    let (encoding, vary, body) = get("/pkg/x.wasm", Some("br, gzip"));
    assert_eq!(encoding.as_deref(), Some("br"));
    assert!(vary.unwrap_or_default().contains("accept-encoding"));
    assert_eq!(body, b"the brotli copy");
    let (encoding, _, body) = get("/pkg/x.wasm", Some("gzip"));
    assert_eq!(encoding.as_deref(), Some("gzip"));
    assert_eq!(body, b"the gzip copy");
    // Negative control: no Accept-Encoding, no encoding: the file itself.
    let (encoding, _, body) = get("/pkg/x.wasm", None);
    assert_eq!(encoding, None);
    assert_eq!(body, wasm);
    // A file without copies is compressed on the way out and decodes to the file.
    let (encoding, vary, body) = get("/app.js", Some("gzip"));
    assert_eq!(encoding.as_deref(), Some("gzip"));
    assert!(vary.unwrap_or_default().contains("accept-encoding"));
    assert!(body.len() < script.len() / 4, "{} bytes", body.len());
    let mut decoded = String::new();
    flate2::read::GzDecoder::new(&body[..])
        .read_to_string(&mut decoded)
        .unwrap();
    assert_eq!(decoded, script);
    let (encoding, _, body) = get("/app.js", None);
    assert_eq!(encoding, None);
    assert_eq!(body, script.as_bytes());
}

/// The built files' content-hashed copies are cached for a year and never revalidated; every
/// other file and the page are revalidated on each use (`no-cache`). The page names the copies
/// that `pkg/manifest.json` lists (each renderer build's glue and wasm, the editor bundle), so a
/// new build is seen on the next load, and preloads neither build (the page fetches the one the
/// browser can run).
#[test]
fn hashed_copies_are_immutable_and_the_page_names_them() {
    let dir = temp_dir("hashed-static");
    let site = dir.join("site");
    std::fs::create_dir_all(site.join("pkg")).unwrap();
    std::fs::write(
        site.join("index.html"),
        "<!doctype html><head><title>t</title></head><body></body>",
    )
    .unwrap();
    let glue = "/pkg/shadelab_web-0123456789abcdef.js";
    let wasm = "/pkg/shadelab_web_bg-fedcba9876543210.wasm";
    let gpu_glue = "/pkg/shadelab_webgpu-1123456789abcdef.js";
    let gpu_wasm = "/pkg/shadelab_webgpu_bg-fedcba9876543211.wasm";
    let editor = "/editor.bundle-00112233aabbccdd.js";
    for f in [
        glue,
        wasm,
        gpu_glue,
        gpu_wasm,
        editor,
        "/app.js",
        "/pkg/shadelab_web.js",
    ] {
        std::fs::write(site.join(&f[1..]), "export {};").unwrap();
    }
    let manifest = serde_json::json!({
        "imports": {"/pkg/shadelab_web.js": glue, "/pkg/shadelab_webgpu.js": gpu_glue, "/editor.bundle.js": editor},
        "renderers": {"webgl": {"wasm": wasm, "module": glue}, "webgpu": {"wasm": gpu_wasm, "module": gpu_glue}},
    });
    std::fs::write(site.join("pkg/manifest.json"), manifest.to_string()).unwrap();
    let server = Server::start_in(&dir, &["--static", site.to_str().unwrap()]);
    let get = |path: &str| {
        let response = client().get(server.url(path)).send().unwrap();
        assert_eq!(response.status(), 200, "{path}");
        let cache = response
            .headers()
            .get("cache-control")
            .map(|v| v.to_str().unwrap().to_string())
            .unwrap_or_default();
        (cache, response.text().unwrap())
    };
    for hashed in [glue, wasm, gpu_glue, gpu_wasm, editor] {
        assert_eq!(
            get(hashed).0,
            "public, max-age=31536000, immutable",
            "{hashed}"
        );
    }
    // Negative controls: the stable names and the app scripts are revalidated.
    for plain in ["/app.js", "/pkg/shadelab_web.js", "/pkg/manifest.json"] {
        assert_eq!(get(plain).0, "no-cache", "{plain}");
    }
    let (cache, page) = get("/");
    assert_eq!(cache, "no-cache");
    for (backend, module, wasm) in [("webgl", glue, wasm), ("webgpu", gpu_glue, gpu_wasm)] {
        let tag = format!(
            r#"<meta name="shadelab-renderer" data-backend="{backend}" data-module="{module}" data-wasm="{wasm}">"#
        );
        assert!(page.contains(&tag), "{tag} in {page}");
    }
    assert!(!page.contains("preload"), "a build is preloaded: {page}");
    assert!(
        page.contains(&format!(
            r#"<meta name="shadelab-editor" content="{editor}">"#
        )),
        "{page}"
    );
    assert!(page.find("shadelab-renderer").unwrap() < page.find("</head>").unwrap());

    // A manifest whose paths, or build names, are not plain is ignored: nothing from it reaches
    // the page.
    for hostile in [
        serde_json::json!({
            "imports": {},
            "renderers": {"webgl": {"wasm": wasm, "module": "/x.js\"><script>alert(1)</script>"}},
        }),
        serde_json::json!({
            "imports": {},
            "renderers": {"x\"><script>alert(1)</script>": {"wasm": wasm, "module": glue}},
        }),
    ] {
        std::fs::write(site.join("pkg/manifest.json"), hostile.to_string()).unwrap();
        let (_, page) = get("/");
        assert!(
            !page.contains("shadelab-renderer") && !page.contains("alert"),
            "{page}"
        );
    }
}

/// A client that writes its whole oversized body before reading anything (Python's `urllib`,
/// many SDKs) reads the 413, for a declared length and for a chunked body alike: the server
/// drains the body before answering (lingering close). A body within the limit still renders.
#[test]
fn an_oversized_body_sent_whole_before_reading_gets_the_413() {
    use std::io::{Read as _, Write as _};
    let server = Server::start("linger", &["--workers", "1", "--max-body", "64KiB"]);
    let addr = server.base.trim_start_matches("http://").to_string();
    // 8 MiB: far more than the socket buffers hold, so a server that stopped reading would
    // make the write fail (EPIPE / ECONNRESET) before the client ever read.
    let body = vec![b' '; 8 << 20];
    for chunked in [false, true] {
        let mut stream = std::net::TcpStream::connect(&addr).expect("connects");
        stream
            .set_read_timeout(Some(std::time::Duration::from_secs(60)))
            .unwrap();
        let framing = if chunked {
            "Transfer-Encoding: chunked".to_string()
        } else {
            format!("Content-Length: {}", body.len())
        };
        let head = format!(
            "POST /api/render HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n{framing}\r\n\r\n"
        );
        stream.write_all(head.as_bytes()).unwrap();
        let sent = if chunked {
            body.chunks(64 * 1024)
                .try_for_each(|c| {
                    stream.write_all(format!("{:x}\r\n", c.len()).as_bytes())?;
                    stream.write_all(c)?;
                    stream.write_all(b"\r\n")
                })
                .and_then(|_| stream.write_all(b"0\r\n\r\n"))
        } else {
            stream.write_all(&body)
        };
        sent.unwrap_or_else(|e| panic!("chunked {chunked}: the body could not be sent: {e}"));
        let mut answer = Vec::new();
        let _ = stream.read_to_end(&mut answer);
        let text = String::from_utf8_lossy(&answer);
        assert!(
            text.starts_with("HTTP/1.1 413"),
            "chunked {chunked}: {text}"
        );
        assert!(
            text.contains("the body exceeds the limit of 65536 bytes"),
            "{text}"
        );
    }
    // Within the limit: handed on whole, rendered.
    let r = client()
        .post(server.url("/api/render"))
        .header("content-type", "application/json")
        .body(scene(16, 16, 0.2).to_string())
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
}

/// The binary carries the site: copied into an empty directory, far from the source tree, and
/// started there, it serves the page (compressed), the wasm (its brotli copy when accepted, the
/// bytes themselves otherwise) and the editor bundle the page names, byte for byte what
/// `scripts/build-web` wrote. Control: a name the site lacks is the API's JSON 404.
#[test]
fn serve_from_an_empty_directory_answers_the_page_and_the_wasm() {
    use std::io::Read as _;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let Ok(manifest) = std::fs::read_to_string(root.join("static/pkg/manifest.json")) else {
        panic!("static/pkg/manifest.json is missing: run scripts/build-web before the tests");
    };
    let manifest: Value = serde_json::from_str(&manifest).unwrap();
    let dir = temp_dir("empty-cwd");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let exe = empty.join("shadelab");
    std::fs::copy(env!("CARGO_BIN_EXE_shadelab"), &exe).unwrap();
    let server =
        Server::try_start_exe(&exe, &empty, &dir, &["--workers", "1"], "shadelab=info").unwrap();
    let get = |path: &str, accept: Option<&str>| {
        let mut request = client().get(server.url(path));
        if let Some(a) = accept {
            request = request.header("accept-encoding", a);
        }
        let r = request.send().unwrap();
        let status = r.status().as_u16();
        let header = |name: &str| {
            r.headers()
                .get(name)
                .map(|v| v.to_str().unwrap().to_string())
        };
        let (encoding, kind) = (header("content-encoding"), header("content-type"));
        (status, encoding, kind, r.bytes().unwrap().to_vec())
    };
    // The page, gzip-compressed as sent, naming the hashed wasm.
    let (status, encoding, kind, body) = get("/", Some("gzip"));
    assert_eq!((status, encoding.as_deref()), (200, Some("gzip")));
    assert!(kind.unwrap().starts_with("text/html"));
    let mut page = String::new();
    flate2::read::GzDecoder::new(&body[..])
        .read_to_string(&mut page)
        .unwrap();
    let wasm = manifest["renderers"]["webgpu"]["wasm"].as_str().unwrap();
    assert!(page.contains(wasm), "the page does not name {wasm}");
    let webgl = manifest["renderers"]["webgl"]["wasm"].as_str().unwrap();
    assert!(page.contains(webgl), "the page does not name {webgl}");
    // The wasm: brotli copy when accepted, the file itself otherwise.
    let on_disk =
        |p: &str| std::fs::read(root.join("static").join(p.trim_start_matches('/'))).unwrap();
    let (status, encoding, kind, body) = get(wasm, Some("br, gzip"));
    assert_eq!((status, encoding.as_deref()), (200, Some("br")));
    assert_eq!(kind.as_deref(), Some("application/wasm"));
    assert_eq!(body, on_disk(&format!("{wasm}.br")));
    let (status, encoding, _, body) = get(wasm, None);
    assert_eq!((status, encoding), (200, None));
    assert!(body.starts_with(b"\0asm"));
    assert_eq!(body, on_disk(wasm));
    // HEAD: no body, the length GET sends.
    let head = client().head(server.url(wasm)).send().unwrap();
    assert_eq!(head.status(), 200);
    assert_eq!(
        head.headers()["content-length"].to_str().unwrap(),
        body.len().to_string()
    );
    assert!(head.bytes().unwrap().is_empty());
    let editor = manifest["imports"]["/editor.bundle.js"].as_str().unwrap();
    let (status, _, kind, _) = get(editor, Some("gzip"));
    assert_eq!(status, 200);
    assert!(kind.unwrap().contains("javascript"));
    // Control: not in the site.
    let (status, _, kind, _) = get("/pkg/nothing-here.wasm", None);
    assert_eq!(status, 404);
    assert!(kind.unwrap().contains("json"));
}

use crate::assets_support;

/// A render's warnings (what the glTF importer skipped or ignored) come back in `x-warnings`,
/// from the worker and from the render cache alike; a JPEG uploads as a texture; a glTF upload's
/// answer lists its warnings. Controls: a model with nothing to skip has no `x-warnings`; a JPEG
/// sent as PNG is refused.
#[test]
fn warnings_reach_the_api_and_jpegs_upload() {
    let server = Server::start("warnings", &["--workers", "1"]);
    let scenes = assets_support::conformance_scenes(32);
    let render = |scene: &Value| {
        client()
            .post(server.url("/api/render"))
            .header("content-type", "application/json")
            .body(scene.to_string())
            .send()
            .unwrap()
    };
    for (name, scene) in &scenes {
        for pass in ["miss", "hit"] {
            let r = render(scene);
            assert_eq!(r.status(), 200, "{name}");
            assert_eq!(r.headers()["x-cache"], pass, "{name}");
            let warnings = r
                .headers()
                .get("x-warnings")
                .map(|v| serde_json::from_str::<Value>(v.to_str().unwrap()).unwrap());
            if name == "gltf-ignored-extension" {
                let w = warnings.unwrap_or_else(|| panic!("{name} ({pass}): no x-warnings"));
                let all = w.as_array().unwrap();
                assert!(
                    all.iter().all(|w| w["path"] == "objects[0].mesh.gltf"),
                    "{w}"
                );
                assert!(
                    all.iter().any(|w| w["message"]
                        .as_str()
                        .unwrap()
                        .contains("KHR_materials_clearcoat")),
                    "{w}"
                );
            } else {
                assert!(warnings.is_none(), "{name} ({pass}): {warnings:?}");
            }
        }
    }
    let rgb = assets_support::picture(40, 24);
    let jpeg = assets_support::jpeg_baseline(40, 24, &rgb, 90);
    let upload = |mime: &str, bytes: &[u8]| {
        let r = client()
            .post(server.url("/api/assets"))
            .header("content-type", mime)
            .body(bytes.to_vec())
            .send()
            .unwrap();
        (r.status().as_u16(), r.json::<Value>().unwrap())
    };
    let (status, body) = upload("image/jpeg", &jpeg);
    assert_eq!(status, 201, "{body}");
    assert_eq!(body["summary"], "JPEG 40×24");
    let (status, body) = upload("image/png", &jpeg);
    assert_eq!(status, 422, "{body}");
    assert!(
        body["details"][0]["message"]
            .as_str()
            .unwrap()
            .contains("not a PNG"),
        "{body}"
    );
    let gltf = assets_support::quad_gltf(
        json!({}),
        &[],
        json!({"extensionsUsed": ["KHR_materials_clearcoat"], "points": true}),
    );
    let (status, body) = upload("model/gltf+json", &gltf);
    assert_eq!(status, 201, "{body}");
    let warnings = body["warnings"].as_array().unwrap();
    assert_eq!(warnings.len(), 2, "{body}");
}

/// The f64 reference reads a scene's uploaded assets as the GPU render does (a texture dropped
/// in the playground, then Validate against the exact ground truth): `/api/reference` and
/// `/api/compare` with `"against": "reference"` answer for an `asset:` diffuse map, and the
/// texture is in the picture (the control: the same scene without it differs by a mean of
/// 54.8 in 8-bit units, measured; the check asks for more than 5).
#[test]
fn the_reference_reads_uploaded_textures() {
    let server = Server::start("reference-assets", &["--workers", "1"]);
    let rgb = assets_support::picture(40, 24);
    let jpeg = assets_support::jpeg_baseline(40, 24, &rgb, 90);
    let r = client()
        .post(server.url("/api/assets"))
        .header("content-type", "image/jpeg")
        .body(jpeg)
        .send()
        .unwrap();
    assert_eq!(r.status(), 201);
    let id = r.json::<Value>().unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let scene = |map: Value| {
        json!({
            "image": {"width": 48, "height": 48},
            "camera": {"eye": [0, 0, 3]},
            "lights": [{"type": "directional", "direction": [0, 0, -1]}],
            "objects": [{"mesh": {"plane": {"size": [2, 2]}}, "transform": {"rotate_deg": [90, 0, 0]},
                         "material": {"kd": [1, 1, 1], "diffuse_map": map}}],
        })
    };
    let post = |route: &str, body: &Value| {
        let r = client()
            .post(server.url(route))
            .header("content-type", "application/json")
            .body(body.to_string())
            .send()
            .unwrap();
        (r.status().as_u16(), r.bytes().unwrap().to_vec())
    };
    let (status, textured) = post("/api/reference", &scene(json!(id)));
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&textured));
    let (status, plain) = post("/api/reference", &scene(Value::Null));
    assert_eq!(status, 200);
    let decode = |png: &[u8]| image::load_from_memory(png).unwrap().to_rgba8();
    let differ = shadelab::metrics::compare(&decode(&plain), &decode(&textured))
        .unwrap()
        .mean_abs;
    eprintln!("textured vs plain reference: mean difference {differ:.2}");
    assert!(
        differ > 5.0,
        "the texture is not in the reference: {differ}"
    );
    let (status, gpu) = post("/api/render", &scene(json!(id)));
    assert_eq!(status, 200);
    let (status, answer) = post(
        "/api/compare",
        &json!({"scene": scene(json!(id)), "png": B64.encode(&gpu), "against": "reference"}),
    );
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&answer));
    let answer: Value = serde_json::from_slice(&answer).unwrap();
    assert!(answer["metrics"]["mean_abs"].as_f64().is_some(), "{answer}");
}

/// `GET /api/render.png?scene=…` (a `#scene=` link's payload, deflated JSON in base64url): the
/// posted scene's render, byte for byte, cached like a stored scene's; each way a payload can
/// be wrong is its own error (the rate limit: the_rate_limit_answers_429_with_retry_after).
#[test]
fn a_links_render_is_the_posted_scenes_render() {
    use shadelab::scene::link::encode_payload as payload;
    // A body limit of 1 MiB, for the link that inflates past it.
    let server = Server::start("linked", &["--workers", "1", "--max-body", "1MiB"]);
    let http = client();
    let text = scene(24, 16, 0.5).to_string();
    let posted = post_json(&server, "/api/render", &text);
    assert_eq!(posted.status(), 200);
    let id = posted.headers()["x-scene-id"].to_str().unwrap().to_string();
    let posted = posted.bytes().unwrap().to_vec();
    let path = format!("/api/render.png?scene={}", payload(text.as_bytes()));
    // 200 with the immutable caching, then 304 to its ETag.
    let linked = get_immutable(&http, &server, &path);
    assert_eq!(linked, posted, "the link's render is the posted scene's");
    let r = http.get(server.url(&path)).send().unwrap();
    assert_eq!(r.headers()["x-scene-id"].to_str().unwrap(), id);
    assert_eq!(r.headers()["x-cache"], "hit");
    let etag = r.headers()["etag"].to_str().unwrap();
    assert!(etag.contains(&id), "the scene's id in its ETag: {etag}");
    // Control: another scene's link is another picture.
    let other = get_immutable(
        &http,
        &server,
        &format!(
            "/api/render.png?scene={}",
            payload(scene(24, 16, 0.9).to_string().as_bytes())
        ),
    );
    assert_ne!(other, posted);
    // Errors, each with its status and JSON body.
    let get = |path: &str| error_body(http.get(server.url(path)).send().unwrap());
    let (status, body) = get("/api/render.png");
    assert_eq!(status, 400, "{body}");
    assert!(
        body["details"][0]["message"]
            .as_str()
            .unwrap()
            .contains("?scene="),
        "{body}"
    );
    let (status, body) = get("/api/render.png?scene=a%2Bb%2F");
    assert_eq!(status, 400, "{body}");
    assert!(body.to_string().contains("not valid base64url"), "{body}");
    let (status, body) = get("/api/render.png?scene=____");
    assert_eq!(status, 400, "{body}");
    assert!(body.to_string().contains("does not inflate"), "{body}");
    let bomb = payload(&vec![b' '; 2 << 20]);
    let (status, body) = get(&format!("/api/render.png?scene={bomb}"));
    assert_eq!(status, 413, "{body}");
    let mut bad = scene_json_value(&text);
    bad["image"]["width"] = json!(-3);
    let (status, body) = get(&format!(
        "/api/render.png?scene={}",
        payload(bad.to_string().as_bytes())
    ));
    assert_eq!(status, 422, "{body}");
    assert!(body.to_string().contains("image.width"), "{body}");
}
