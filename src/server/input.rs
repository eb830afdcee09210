//! From an HTTP request body to a scene the workers may render, one status per kind of fault:
//! wrong `Content-Type` 415, over the size limit 413, not UTF-8 or not JSON 400, anything the
//! scene format or the server's limits refuse 422 — each with the JSON path of the problem.
//!
//! Scene sources are checked by the scene parser itself: a texture or glTF named by a path or
//! URL (`../../etc/passwd`, `http://…`) is refused there, before anything could look at it.

use super::config::Limits;
use super::error::ApiError;
use super::protocol::Detail;
use crate::gpu::custom::check_scene;
use crate::scene::truncate;
use crate::scene::{AssetSource, Material, MaterialRef, Mesh, Scene, SceneErrors};
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::http::{header, HeaderMap, StatusCode};

/// A scene ready for a worker: parsed, within every limit, its shader validated.
#[derive(Clone, Debug)]
pub struct Validated {
    pub scene: Scene,
    /// The content id: base64url of the canonical JSON's hash.
    pub id: String,
    pub canonical: String,
    /// The `asset:` sources the scene names, each once, with the path of its first use.
    pub assets: Vec<(String, String)>,
}

/// A JSON request body a route takes, parsed off the async threads by the
/// [`super::extract::Posted`] extractor once the `Content-Type` and the body limit are checked.
pub trait ParseBody: Sized + Send + 'static {
    fn parse(bytes: Bytes, limits: &Limits) -> Result<Self, ApiError>;
}

/// `POST /api/render`'s and `/api/reference`'s body: a scene within the render limits.
pub struct ToRender(pub Validated);

impl ParseBody for ToRender {
    fn parse(bytes: Bytes, limits: &Limits) -> Result<Self, ApiError> {
        scene_request(&bytes, Some(limits)).map(ToRender)
    }
}

/// `POST /api/scenes`'s body: a scene (the render limits are not a stored scene's), and the
/// bytes as posted, which are what is stored.
pub struct ToStore {
    pub bytes: Bytes,
    pub v: Validated,
}

impl ParseBody for ToStore {
    fn parse(bytes: Bytes, _: &Limits) -> Result<Self, ApiError> {
        let v = scene_request(&bytes, None)?;
        Ok(ToStore { bytes, v })
    }
}

/// What a compare request measures the posted frame against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Against {
    /// The server's render on its GPU adapter (the default; the Validate button).
    Server,
    /// The f64 ground truth (`/api/reference`).
    Reference,
}

/// `POST /api/compare`'s body, parsed once ([`compare_request`]).
pub struct CompareRequest {
    pub v: Validated,
    /// The posted frame's PNG.
    pub png: Vec<u8>,
    /// With `"against": "reference"`, the scene whose ground truth the frame is compared with.
    pub reference: Option<Validated>,
}

impl ParseBody for CompareRequest {
    fn parse(bytes: Bytes, limits: &Limits) -> Result<Self, ApiError> {
        compare_request(&bytes, limits)
    }
}

/// `POST /api/explain`'s body ([`explain_request`]).
pub struct ExplainRequest {
    pub v: Validated,
    pub x: u32,
    pub y: u32,
}

impl ParseBody for ExplainRequest {
    fn parse(bytes: Bytes, limits: &Limits) -> Result<Self, ApiError> {
        explain_request(&bytes, limits)
    }
}

/// `path` under `prefix` (`scene` for the compare route's embedded scene).
pub fn prefixed(prefix: &str, path: &str) -> String {
    match (prefix, path) {
        ("", p) => p.to_string(),
        (pre, "$") => pre.to_string(),
        (pre, p) if p.starts_with('[') => format!("{pre}{p}"),
        (pre, p) => format!("{pre}.{p}"),
    }
}

/// The media type without parameters, lower-cased.
pub fn media_type(headers: &HeaderMap) -> Option<String> {
    let value = headers.get(header::CONTENT_TYPE)?.to_str().ok()?;
    Some(
        value
            .split(';')
            .next()
            .unwrap_or_default()
            .trim()
            .to_ascii_lowercase(),
    )
}

pub fn require_json(headers: &HeaderMap) -> Result<(), ApiError> {
    match media_type(headers).as_deref() {
        Some("application/json") => Ok(()),
        other => Err(ApiError::at(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported media type",
            "$",
            format!(
                "expected Content-Type: application/json, got {}",
                other.map_or("none".to_string(), |t| format!("`{}`", truncate(t, 64)))
            ),
        )),
    }
}

/// The 413 of a body over `limit` bytes (the router's lingering limit and the extractor's).
pub fn too_large(limit: u64) -> ApiError {
    ApiError::at(
        StatusCode::PAYLOAD_TOO_LARGE,
        "payload too large",
        "$",
        format!("the body exceeds the limit of {limit} bytes"),
    )
}

/// The body, or the size (413) or transport (400) fault that kept it from arriving.
pub fn body(body: Result<Bytes, BytesRejection>, limit: u64) -> Result<Bytes, ApiError> {
    body.map_err(|rejection| {
        let status = rejection.status();
        if status == StatusCode::PAYLOAD_TOO_LARGE {
            too_large(limit)
        } else {
            ApiError::at(status, "unreadable body", "$", rejection.body_text())
        }
    })
}

/// The body as JSON text: UTF-8 and well-formed, else 400 with serde's line and column.
pub fn json_text(bytes: &[u8]) -> Result<&str, ApiError> {
    let text = utf8(bytes)?;
    serde_json::from_str::<serde::de::IgnoredAny>(text).map_err(malformed)?;
    Ok(text)
}

/// The body as a JSON value: UTF-8 and well-formed, else 400.
pub fn json_value(bytes: &[u8]) -> Result<serde_json::Value, ApiError> {
    let text = utf8(bytes)?;
    serde_json::from_str(text).map_err(malformed)
}

fn utf8(bytes: &[u8]) -> Result<&str, ApiError> {
    std::str::from_utf8(bytes).map_err(|e| {
        ApiError::at(
            StatusCode::BAD_REQUEST,
            "malformed JSON",
            "$",
            format!("the body is not UTF-8: {e}"),
        )
    })
}

fn malformed(e: serde_json::Error) -> ApiError {
    ApiError::at(
        StatusCode::BAD_REQUEST,
        "malformed JSON",
        "$",
        format!("malformed JSON: {e}"),
    )
}

fn scene_errors(errors: SceneErrors, prefix: &str) -> ApiError {
    ApiError::invalid(
        "invalid scene",
        errors
            .0
            .into_iter()
            .map(|e| Detail::new(prefixed(prefix, &e.path), e.message))
            .collect(),
    )
}

/// Parses well-formed JSON text as a scene (422 with every error's path).
pub fn parse_text(text: &str) -> Result<Scene, ApiError> {
    crate::scene::parse_scene(text).map_err(|e| scene_errors(e, ""))
}

pub fn parse_value(value: &serde_json::Value, prefix: &str) -> Result<Scene, ApiError> {
    crate::scene::parse_value(value).map_err(|e| scene_errors(e, prefix))
}

/// The server's own render limits, tighter than the format's.
pub fn check_render_limits(scene: &Scene, limits: &Limits, prefix: &str) -> Result<(), ApiError> {
    let mut details = Vec::new();
    let pixels = scene.image.width as u64 * scene.image.height as u64;
    if pixels > limits.max_image_pixels {
        details.push(Detail::new(
            prefixed(prefix, "image"),
            format!(
                "{}×{} is {pixels} pixels; this server renders at most {} pixels",
                scene.image.width, scene.image.height, limits.max_image_pixels
            ),
        ));
    }
    let triangles: u64 = scene.objects.iter().map(|o| o.mesh.triangle_count()).sum();
    if triangles > limits.max_triangles {
        details.push(Detail::new(
            prefixed(prefix, "objects"),
            format!(
                "the scene has {triangles} triangles; this server renders at most {}",
                limits.max_triangles
            ),
        ));
    }
    if details.is_empty() {
        Ok(())
    } else {
        Err(ApiError::invalid(
            "scene exceeds the server's limits",
            details,
        ))
    }
}

/// Validates a custom shader with naga: every diagnostic at `shader.wgsl` with its line and
/// column in the user's own source.
pub fn check_shader(scene: &Scene, prefix: &str) -> Result<(), ApiError> {
    check_scene(scene).map_err(|diagnostics| {
        let path = prefixed(prefix, "shader.wgsl");
        ApiError::invalid(
            "invalid shader",
            diagnostics
                .into_iter()
                .map(|d| Detail {
                    path: path.clone(),
                    message: d.message,
                    line: (d.line > 0).then_some(d.line),
                    column: (d.line > 0).then_some(d.column),
                })
                .collect(),
        )
    })
}

fn material_key(name: &str) -> String {
    let plain = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if plain {
        format!("materials.{name}")
    } else {
        format!(
            "materials[{}]",
            serde_json::to_string(name).unwrap_or_default()
        )
    }
}

/// Every `asset:` source in the scene with the path of its first use, each id once.
pub fn asset_sources(scene: &Scene) -> Vec<(String, String)> {
    let mut found: Vec<(String, String)> = Vec::new();
    let mut note = |src: &str, path: String| {
        if let Some(AssetSource::Asset(_)) = AssetSource::parse(src) {
            if !found.iter().any(|(id, _)| id == src) {
                found.push((src.to_string(), path));
            }
        }
    };
    let material = |m: &Material, at: &str, note: &mut dyn FnMut(&str, String)| {
        for (field, map) in [
            ("diffuse_map", &m.diffuse_map),
            ("bump_map", &m.bump_map),
            ("normal_map", &m.normal_map),
        ] {
            if let Some(t) = map {
                note(&t.src, format!("{at}.{field}"));
            }
        }
    };
    for (name, m) in &scene.materials {
        material(m, &material_key(name), &mut note);
    }
    for (i, object) in scene.objects.iter().enumerate() {
        if let MaterialRef::Inline(m) = &object.material {
            material(m, &format!("objects[{i}].material"), &mut note);
        }
        if let Mesh::Gltf(src) = &object.mesh {
            note(src, format!("objects[{i}].mesh.gltf"));
        }
    }
    if let Some(env) = &scene.environment {
        note(&env.map.src, "environment.map".into());
    }
    found
}

/// A scene request's body (UTF-8 JSON of a scene) validated, within `limits` when rendering.
pub fn scene_request(bytes: &[u8], limits: Option<&Limits>) -> Result<Validated, ApiError> {
    let scene = parse_text(json_text(bytes)?)?;
    validate(scene, limits, "")
}

/// Everything but the asset lookup (which needs the store), for a scene at `prefix`.
pub fn validate(
    scene: Scene,
    limits: Option<&Limits>,
    prefix: &str,
) -> Result<Validated, ApiError> {
    if let Some(limits) = limits {
        check_render_limits(&scene, limits, prefix)?;
    }
    check_shader(&scene, prefix)?;
    let canonical = scene.canonical_json();
    let id = scene.content_id();
    let assets = asset_sources(&scene)
        .into_iter()
        .map(|(src, path)| (src, prefixed(prefix, &path)))
        .collect();
    Ok(Validated {
        scene,
        id,
        canonical,
        assets,
    })
}

/// `POST /api/compare`'s body, `{"scene": {...}, "png": "<base64 PNG>", "against"?}` (the PNG
/// may also be a whole `data:image/png;base64,` URL; `against` is `"server"`, the default, or
/// `"reference"`): the validated scene and the PNG's bytes, which must have the scene's image
/// size, and for `"reference"` the scene whose ground truth it is compared with. Every problem
/// is listed at once, the scene's under `scene.`; a bad `against` alone, before the rest.
pub fn compare_request(bytes: &[u8], limits: &Limits) -> Result<CompareRequest, ApiError> {
    use base64::Engine as _;
    const PNG_BASE64: base64::engine::GeneralPurpose = base64::engine::GeneralPurpose::new(
        &base64::alphabet::STANDARD,
        base64::engine::GeneralPurposeConfig::new()
            .with_decode_padding_mode(base64::engine::DecodePaddingMode::Indifferent),
    );
    let invalid = |details| ApiError::invalid("invalid compare request", details);
    let value = json_value(bytes)?;
    let Some(object) = value.as_object() else {
        return Err(invalid(vec![Detail::new(
            "$",
            "expected an object {\"scene\": {...}, \"png\": \"<base64 PNG>\"}",
        )]));
    };
    let against = match object.get("against") {
        None => Against::Server,
        Some(serde_json::Value::String(s)) if s == "server" => Against::Server,
        Some(serde_json::Value::String(s)) if s == "reference" => Against::Reference,
        Some(other) => {
            return Err(invalid(vec![Detail::new(
                "against",
                format!(
                    "expected \"server\" (the server's GPU render, the default) or \
                     \"reference\" (the f64 ground truth), got {other}"
                ),
            )]))
        }
    };
    let mut details: Vec<Detail> = object
        .keys()
        .filter(|k| !matches!(k.as_str(), "scene" | "png" | "against"))
        .map(|k| Detail::new(prefixed("", k), "unknown field; expected `scene` and `png`"))
        .collect();
    let png = match object.get("png") {
        Some(serde_json::Value::String(s)) => {
            let payload = s.strip_prefix("data:image/png;base64,").unwrap_or(s);
            PNG_BASE64
                .decode(payload.trim())
                .map_err(|e| details.push(Detail::new("png", format!("not valid base64: {e}"))))
                .ok()
        }
        Some(_) => {
            details.push(Detail::new("png", "expected a string: the PNG in base64"));
            None
        }
        None => {
            details.push(Detail::new("png", "missing: the PNG to compare, in base64"));
            None
        }
    };
    let scene = match object.get("scene") {
        Some(scene) => parse_value(scene, "scene")
            .map_err(|e| details.extend(e.details))
            .ok(),
        None => {
            details.push(Detail::new("scene", "missing: the scene the image shows"));
            None
        }
    };
    let (Some(scene), Some(png), true) = (scene, png, details.is_empty()) else {
        return Err(invalid(details));
    };
    let (w, h) = (scene.image.width, scene.image.height);
    match png_size(&png) {
        None => Err(invalid(vec![Detail::new(
            "png",
            "not a PNG (no PNG signature and header)",
        )])),
        Some((pw, ph)) if (pw, ph) != (w, h) => Err(invalid(vec![Detail::new(
            "png",
            format!("the PNG is {pw}×{ph}; the scene renders at {w}×{h}"),
        )])),
        Some(_) => {
            let v = validate(scene, Some(limits), "scene")?;
            let reference = match against {
                Against::Server => None,
                Against::Reference => {
                    Some(validate(reference_scene(&v.scene), Some(limits), "scene")?)
                }
            };
            Ok(CompareRequest { v, png, reference })
        }
    }
}

/// The scene whose ground truth is the same as `scene`'s: the reference shades every object
/// exactly (whatever its method) and intersects spheres, tori and planes analytically (whatever
/// their tessellation), so every method and tessellation of a sweep shares one cached reference.
fn reference_scene(scene: &Scene) -> Scene {
    use crate::scene::Shading;
    let mut s = scene.clone();
    s.render.shading = Shading::Phong.into();
    for object in &mut s.objects {
        object.shading = None;
        object.mesh.set_tessellation(64, 32);
    }
    s
}

/// `POST /api/explain`'s body, `{"scene": {...}, "x": column, "y": row}` (row 0 the top): the
/// validated scene and the pixel. A field missing or not an integer is 422 (with the scene's
/// errors under `scene.`, all listed at once); a pixel the image does not have is 400 at `x`
/// and/or `y`.
pub fn explain_request(bytes: &[u8], limits: &Limits) -> Result<ExplainRequest, ApiError> {
    let invalid = |details| ApiError::invalid("invalid explain request", details);
    let value = json_value(bytes)?;
    let Some(object) = value.as_object() else {
        return Err(invalid(vec![Detail::new(
            "$",
            "expected an object {\"scene\": {...}, \"x\": column, \"y\": row}",
        )]));
    };
    let mut details: Vec<Detail> = object
        .keys()
        .filter(|k| !matches!(k.as_str(), "scene" | "x" | "y"))
        .map(|k| {
            Detail::new(
                prefixed("", k),
                "unknown field; expected `scene`, `x` and `y`",
            )
        })
        .collect();
    // Integers only (a negative one is a pixel outside the image, judged below).
    let mut coordinate = |name: &str, what: &str| match object.get(name) {
        Some(v) if v.is_i64() || v.is_u64() => v.as_i64().or(Some(i64::MAX)),
        Some(_) => {
            details.push(Detail::new(
                name,
                format!("expected an integer: the pixel's {what}"),
            ));
            None
        }
        None => {
            details.push(Detail::new(name, format!("missing: the pixel's {what}")));
            None
        }
    };
    let x = coordinate("x", "column (0 = left)");
    let y = coordinate("y", "row (0 = top)");
    let scene = match object.get("scene") {
        Some(scene) => parse_value(scene, "scene")
            .map_err(|e| details.extend(e.details))
            .ok(),
        None => {
            details.push(Detail::new("scene", "missing: the scene to explain"));
            None
        }
    };
    let (Some(scene), Some(x), Some(y), true) = (scene, x, y, details.is_empty()) else {
        return Err(invalid(details));
    };
    let (w, h) = (scene.image.width, scene.image.height);
    let mut outside = Vec::new();
    let within = |c: i64, size: u32| u32::try_from(c).ok().filter(|&c| c < size);
    let (px, py) = (within(x, w), within(y, h));
    if px.is_none() {
        outside.push(Detail::new(
            "x",
            format!(
                "column {} is outside the image: 0 ≤ x < {w} (image.width)",
                object["x"]
            ),
        ));
    }
    if py.is_none() {
        outside.push(Detail::new(
            "y",
            format!(
                "row {} is outside the image: 0 ≤ y < {h} (image.height)",
                object["y"]
            ),
        ));
    }
    let (Some(px), Some(py)) = (px, py) else {
        return Err(ApiError::new(
            StatusCode::BAD_REQUEST,
            "pixel outside the image",
            outside,
        ));
    };
    Ok(ExplainRequest {
        v: validate(scene, Some(limits), "scene")?,
        x: px,
        y: py,
    })
}

/// A 16-character base64url content id.
pub fn is_scene_id(id: &str) -> bool {
    id.len() == 16 && id.bytes().all(is_base64url)
}

/// An uploaded asset's id (without `asset:`), as the scene parser accepts it.
pub fn is_asset_id(id: &str) -> bool {
    use crate::scene::{MAX_ASSET_ID_CHARS, MIN_ASSET_ID_CHARS};
    (MIN_ASSET_ID_CHARS..=MAX_ASSET_ID_CHARS).contains(&id.len()) && id.bytes().all(is_base64url)
}

fn is_base64url(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'-' || b == b'_'
}

/// Width and height from a PNG's header, if it has one.
pub fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
    const SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
    if bytes.get(..8)? != SIGNATURE || bytes.get(12..16)? != b"IHDR" {
        return None;
    }
    let be = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at + 4)?;
        Some(u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    };
    Some((be(16)?, be(20)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_prefixed() {
        assert_eq!(prefixed("", "lights[0]"), "lights[0]");
        assert_eq!(prefixed("scene", "$"), "scene");
        assert_eq!(prefixed("scene", "lights[0].type"), "scene.lights[0].type");
    }

    #[test]
    fn asset_sources_are_found_with_their_paths() {
        let scene = crate::scene::parse_scene(
            r#"{"materials": {"brick wall": {"diffuse_map": "asset:abcdefgh"}},
                "objects": [{"mesh": {"gltf": "asset:ijklmnop"},
                             "material": {"normal_map": "asset:abcdefgh"}}]}"#,
        )
        .unwrap();
        assert_eq!(
            asset_sources(&scene),
            vec![
                (
                    "asset:abcdefgh".to_string(),
                    r#"materials["brick wall"].diffuse_map"#.to_string()
                ),
                (
                    "asset:ijklmnop".to_string(),
                    "objects[0].mesh.gltf".to_string()
                ),
            ]
        );
    }

    #[test]
    fn ids_are_checked_by_form() {
        assert!(is_scene_id("AAAAAAAAAAAAAAAA"));
        assert!(!is_scene_id("AAAAAAAAAAAAAAA<"));
        assert!(!is_scene_id("../../etc/passwd"));
        assert!(is_asset_id("abcdefgh"));
        assert!(!is_asset_id("abc"));
    }
}
