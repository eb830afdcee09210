//! Mirrored UVs (the idea of Khronos' NormalTangentMirrorTest): a floor whose right half has
//! its u mirrored, lit symmetrically, with a normal map that tilts the normal toward +u and
//! toward image up. With correct tangent frames (MikkTSpace's handedness w flips on the
//! mirrored half, B = w·(N × T) still points to image up) the frame is mirror-symmetric and
//! each half is as bright as the expected tilted normal says. A flipped-green normal map is the
//! negative control: it tilts the normal away from image up and must fail the brightness check.

use base64::Engine;
use glam::DVec3;
use shadelab::gpu::native::NativeRenderer;
use shadelab::scene::{self, Scene};

const W: u32 = 128;
const H: u32 = 64;

/// A 4×4 normal map holding one tangent-space normal, encoded as the spec says.
fn normal_map_uri(n: DVec3) -> String {
    let n = n.normalize();
    let rgb = [n.x, n.y, n.z].map(|c| ((c + 1.0) / 2.0 * 255.0).round() as u8);
    let img = image::RgbaImage::from_pixel(4, 4, image::Rgba([rgb[0], rgb[1], rgb[2], 255]));
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(png)
    )
}

/// The decoded tangent-space normal the GPU will see (8-bit quantised, 2·rgb − 1).
fn decoded(n: DVec3) -> DVec3 {
    let n = n.normalize();
    let q = |c: f64| ((c + 1.0) / 2.0 * 255.0).round() / 255.0 * 2.0 - 1.0;
    DVec3::new(q(n.x), q(n.y), q(n.z))
}

fn scene(tilt: DVec3) -> Scene {
    // Two quads in the XZ plane facing +Y: u runs left to right on the left half and right to
    // left on the right half (mirrored); v runs along +Z (image down, seen from above).
    let json = serde_json::json!({
        "image": {"width": W, "height": H},
        "camera": {"eye": [0, 3, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y_deg": 30},
        "ambient": [0.0, 0.0, 0.0],
        "lights": [{"type": "directional", "direction": [0, -1, 0.8]}],
        "objects": [{
            "mesh": {"triangles": {
                "positions": [[-1, 0, -0.5], [-1, 0, 0.5], [0, 0, -0.5], [0, 0, 0.5], [1, 0, -0.5], [1, 0, 0.5]],
                "normals": [[0, 1, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0]],
                "uvs": [[0, 0], [0, 1], [1, 0], [1, 1], [0, 0], [0, 1]],
                "indices": [0, 1, 2, 2, 1, 3, 2, 3, 4, 4, 3, 5]
            }},
            "material": {"ka": [0, 0, 0], "kd": [0.8, 0.8, 0.8], "ks": [0, 0, 0], "normal_map": normal_map_uri(tilt)}
        }]
    });
    scene::parse_scene(&json.to_string()).unwrap()
}

fn luminance(img: &image::RgbaImage, x: u32, y: u32) -> f64 {
    let p = img.get_pixel(x, y).0;
    (p[0] as f64 + p[1] as f64 + p[2] as f64) / 3.0
}

/// The 8-bit value the lighting equation gives for world normal `n` at the floor's centre.
fn expected(scene: &Scene, n: DVec3) -> f64 {
    let material = scene.material_of(&scene.objects[0]);
    let p = DVec3::ZERO;
    let v = DVec3::from(scene.camera.eye) - p;
    let c = shadelab::reference::lighting::shade(scene, material, p, n, v);
    let c = shadelab::color::srgb_encode(c.x.clamp(0.0, 1.0));
    (c * 255.0).round()
}

/// (symmetric?, left-half error, right-half error) in 8-bit units.
fn check(tilt: DVec3) -> (bool, f64, f64) {
    let s = scene(tilt);
    let img = NativeRenderer::new(None).unwrap().render(&s).unwrap();
    let mut symmetric = true;
    for y in 8..H - 8 {
        for x in 8..W / 2 - 2 {
            if (luminance(&img, x, y) - luminance(&img, W - 1 - x, y)).abs() > 1.0 {
                symmetric = false;
            }
        }
    }
    // The correct world normals: on the left T = +X, on the mirrored right T = −X; B is image
    // up (−Z) on both; N = +Y.
    let t = decoded(DVec3::new(0.4, 0.4, 1.0));
    let left = DVec3::X * t.x - DVec3::Z * t.y + DVec3::Y * t.z;
    let right = -DVec3::X * t.x - DVec3::Z * t.y + DVec3::Y * t.z;
    let left_err = (luminance(&img, W / 4, H / 2) - expected(&s, left)).abs();
    let right_err = (luminance(&img, 3 * W / 4, H / 2) - expected(&s, right)).abs();
    (symmetric, left_err, right_err)
}

#[test]
fn mirrored_half_lights_like_the_unmirrored_half() {
    let (symmetric, left, right) = check(DVec3::new(0.4, 0.4, 1.0));
    assert!(
        symmetric,
        "the mirrored half lights differently from its mirror image"
    );
    // f32 vs f64 and one sRGB rounding: within 1 unit.
    assert!(
        left <= 1.0 && right <= 1.0,
        "off the expected brightness by {left} and {right} units"
    );
}

#[test]
fn flipped_green_normal_map_fails() {
    let (_, left, right) = check(DVec3::new(0.4, -0.4, 1.0));
    assert!(
        left > 2.0 && right > 2.0,
        "a flipped-green map passed: {left}, {right} units off"
    );
}
