//! The texture module against facts computed by hand: built-in sizes and rules, decode limits on
//! hostile files, mip chain shapes and values, every sampling rule, the LOD formula and both
//! environment projections. Expected values are derived here, not by calling the code under
//! test; tolerances are stated beside each comparison.

use glam::{DMat3, DVec3};
use shadelab::color::{srgb_decode, srgb_encode, to_unorm8};
use shadelab::scene::*;
use shadelab::texture::builtin::{CHECKER_DARK, CHECKER_LIGHT};
use shadelab::texture::*;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Rounding only: f64 sums of a handful of terms.
const EXACT: f64 = 1e-12;

fn level(width: u32, height: u32, texels: Vec<[u8; 4]>) -> Level {
    assert_eq!(texels.len(), (width * height) as usize);
    Level {
        width,
        height,
        texels,
    }
}

fn grey(v: u8) -> [u8; 4] {
    [v, v, v, 255]
}

fn encode_png(width: u32, height: u32, rgba: &[u8]) -> Vec<u8> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgba, width, height, image::ExtendedColorType::Rgba8)
        .expect("encodes");
    out
}

/// CRC-32 (IEEE), bit by bit: enough for a 17-byte chunk.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A PNG signature and a well-formed IHDR chunk (8-bit RGBA) claiming `width × height`, then
/// an IDAT with a few bytes: what a decompression bomb starts with.
fn png_header_claiming(width: u32, height: u32) -> Vec<u8> {
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
    let idat = b"IDAT\x78\x9c\x63\x00\x00";
    png.extend_from_slice(&5u32.to_be_bytes());
    png.extend_from_slice(idat);
    png.extend_from_slice(&crc32(idat).to_be_bytes());
    png
}

fn fnv1a(level: &Level) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in level.texels.iter().flatten() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

// ---------------------------------------------------------------------------------------------
// Built-ins

#[test]
fn every_builtin_exists_with_its_documented_size() {
    let sizes = [
        ("checker", 256, 256),
        ("bricks", 256, 256),
        ("bricks-height", 256, 256),
        ("bricks-normal", 256, 256),
        ("environment", 512, 256),
        ("environment-sphere", 256, 256),
    ];
    for name in BUILTIN_TEXTURES {
        assert!(
            sizes.iter().any(|(n, _, _)| n == name),
            "{name} is listed in BUILTIN_TEXTURES but not documented here"
        );
    }
    for (name, w, h) in sizes {
        let t = builtin(name).unwrap_or_else(|| panic!("{name} missing"));
        assert_eq!((t.width, t.height), (w, h), "{name}");
        assert_eq!(t.texels.len(), (w * h) as usize, "{name}");
        assert!(t.texels.iter().all(|p| p[3] == 255), "{name}: opaque");
    }
    assert!(builtin("nope").is_none());
    assert!(builtin("").is_none());
}

/// The generators are pure integer hashing and f64 arithmetic: the same bytes on every run and
/// every machine. These fingerprints pin them (the goldens depend on them): regenerate them only
/// when a built-in is changed on purpose, and say so in docs/textures.md.
#[test]
fn builtins_are_deterministic() {
    for name in BUILTIN_TEXTURES {
        let a = builtin(name).unwrap();
        let b = builtin(name).unwrap();
        assert_eq!(a, b, "{name}");
        println!("{name}: {:#018x}", fnv1a(&a));
    }
    let pinned = [
        ("checker", 0xdfc4_4b3a_1da2_2325u64),
        ("bricks", 0xf4d0_bb10_d64b_2f24),
        ("bricks-height", 0xe99e_f627_23a5_ab39),
        ("bricks-normal", 0x136b_0d0c_bf9d_1b5a),
        ("environment", 0x7ae6_d904_6e69_8eb5),
        ("environment-sphere", 0xc40f_727d_55b6_5f11),
    ];
    for (name, want) in pinned {
        assert_eq!(
            fnv1a(&builtin(name).unwrap()),
            want,
            "{name} changed; if on purpose, update the fingerprint"
        );
    }
}

#[test]
fn checker_has_eight_squares_a_side() {
    let t = builtin("checker").unwrap();
    assert_eq!(t.texel(0, 0), CHECKER_LIGHT);
    assert_eq!(t.texel(31, 31), CHECKER_LIGHT);
    assert_eq!(t.texel(32, 0), CHECKER_DARK);
    assert_eq!(t.texel(0, 32), CHECKER_DARK);
    assert_eq!(t.texel(32, 32), CHECKER_LIGHT);
    assert_eq!(t.texel(255, 255), CHECKER_LIGHT); // (7 + 7) even
    assert_eq!(t.texel(255, 0), CHECKER_DARK);
}

#[test]
fn bricks_height_is_low_in_mortar_and_high_on_faces() {
    let h = builtin("bricks-height").unwrap();
    let c = builtin("bricks").unwrap();
    let at = |x, y| f64::from(h.texel(x, y)[0]) / 255.0;
    // Mortar: the first and last two columns and rows of every brick cell.
    for (x, y) in [(0, 10), (1, 10), (63, 10), (20, 0), (20, 31), (32, 40)] {
        assert!(at(x, y) < 0.1, "mortar at ({x}, {y}): {}", at(x, y));
    }
    // Faces: well inside a brick (row 0 bricks span x 2..62, y 2..30; row 1 shifted by 32).
    for (x, y) in [(32, 16), (10, 10), (0, 48), (100, 80)] {
        assert!(at(x, y) > 0.85, "face at ({x}, {y}): {}", at(x, y));
    }
    // The bevel rises monotonically from the mortar to the face along a row.
    let ramp: Vec<f64> = (1..6).map(|x| at(x, 16)).collect();
    assert!(ramp.windows(2).all(|w| w[1] > w[0]), "{ramp:?}");
    // Mortar is greyer and lighter than the red-brown brick faces.
    let mortar = c.texel(0, 10);
    let face = c.texel(32, 16);
    assert!(face[0] > face[1] + 40, "brick red: {face:?}");
    assert!(
        (i32::from(mortar[0]) - i32::from(mortar[2])).abs() < 25,
        "mortar grey: {mortar:?}"
    );
    // Grey in every channel.
    assert!(h.texels.iter().all(|p| p[0] == p[1] && p[1] == p[2]));
}

/// `bricks-normal` is the spec's rule applied to `bricks-height`, texel by texel, restated here.
#[test]
fn bricks_normal_is_the_rule_applied_to_bricks_height() {
    let h = builtin("bricks-height").unwrap();
    let n = builtin("bricks-normal").unwrap();
    let (w, hh) = (h.width as i64, h.height as i64);
    let height = |x: i64, y: i64| {
        let (x, y) = (x.rem_euclid(w), y.rem_euclid(hh));
        f64::from(h.texels[(y * w + x) as usize][0]) / 255.0
    };
    let mut tilted = 0;
    for y in 0..hh {
        for x in 0..w {
            let h_u = (height(x + 1, y) - height(x - 1, y)) / 2.0;
            let h_v = (height(x, y - 1) - height(x, y + 1)) / 2.0;
            let len = (h_u * h_u + h_v * h_v + 1.0).sqrt();
            let want = [-h_u / len, -h_v / len, 1.0 / len]
                .map(|c| ((c + 1.0) / 2.0 * 255.0).round() as u8);
            let got = n.texels[(y * w + x) as usize];
            assert_eq!([got[0], got[1], got[2]], want, "texel ({x}, {y})");
            if want != [128, 128, 255] {
                tilted += 1;
            }
        }
    }
    // A negative control on the data: the bevels must actually tilt the normals somewhere.
    assert!(tilted > 5000, "only {tilted} tilted texels");
    // Orientation: the left bevel of a brick rises toward +x, so its normal leans to −x (red
    // below 128); the top bevel rises downward (toward −B), so its normal leans up (+y, green
    // above 128).
    assert!(n.texel(3, 16)[0] < 128, "{:?}", n.texel(3, 16));
    assert!(n.texel(32, 3)[1] > 128, "{:?}", n.texel(32, 3));
}

#[test]
fn environment_has_sky_above_a_sharp_horizon_and_ground_below_and_a_sun() {
    let e = builtin("environment").unwrap();
    let lin = |p: [u8; 4]| [0, 1, 2].map(|k| srgb_decode(f64::from(p[k]) / 255.0));
    let top = lin(e.texel(100, 0));
    let above = lin(e.texel(100, 127));
    let below = lin(e.texel(100, 128));
    let bottom = lin(e.texel(100, 255));
    assert!(top[2] > top[0] + 0.2, "zenith is blue: {top:?}");
    assert!(
        above[2] > 0.8 && above[0] > 0.5,
        "pale horizon sky: {above:?}"
    );
    assert!(
        below[0] > below[2] && below[0] < 0.3,
        "earthy ground: {below:?}"
    );
    assert!(above[1] - below[1] > 0.5, "a sharp horizon");
    assert!(bottom[0] < below[0], "ground darkens toward the nadir");
    // The sun: the brightest texel is at the sun's direction under the equirect formula, which
    // restated here for SUN_DIRECTION = (cos 35° cos 45°, sin 35°, cos 35° sin 45°) is
    // u = 0.5 + atan2(x, −z)/2π = 0.5 + 135°/360°, v = (90° − 35°)/180°.
    let (u, v) = (0.5 + 135.0 / 360.0, 55.0 / 180.0);
    let (x, y) = ((u * 512.0) as u32, (v * 256.0) as u32);
    let sun = e.texel(x, y);
    assert!(
        sun.iter().take(3).all(|&c| c > 240),
        "sun at ({x}, {y}): {sun:?}"
    );
    let brightest = e
        .texels
        .iter()
        .map(|p| u32::from(p[0]) + u32::from(p[1]) + u32::from(p[2]))
        .max()
        .unwrap();
    let sun_sum = u32::from(sun[0]) + u32::from(sun[1]) + u32::from(sun[2]);
    assert_eq!(sun_sum, brightest);
    // Small: a disc of radius 2.5° is about 3.6 texels at 0.70° per texel across.
    let lit = e.texels.iter().filter(|p| p[0] > 250 && p[2] > 230).count();
    assert!((20..=120).contains(&lit), "{lit} sun texels");
}

/// The sphere map shows the same sky: each of its texels against the equirect map sampled in the
/// texel's direction, R = 2 n_z n − (0, 0, 1) with n = (x, y, √(1 − x² − y²)) (restated here),
/// away from the horizon and the sun's edge where either map's texels straddle an edge.
#[test]
fn environment_sphere_is_the_same_sky() {
    let s = builtin("environment-sphere").unwrap();
    let e = mip_chain(builtin("environment").unwrap(), ColorSpace::Srgb, false);
    let sun = DVec3::from(SUN_DIRECTION);
    let mut compared = 0;
    for j in 0..256u32 {
        for i in 0..256u32 {
            let x = 2.0 * (f64::from(i) + 0.5) / 256.0 - 1.0;
            let y = 1.0 - 2.0 * (f64::from(j) + 0.5) / 256.0;
            let r2 = x * x + y * y;
            if r2 > 0.9 {
                continue; // near the rim a texel spans a large solid angle
            }
            let nz = (1.0 - r2).sqrt();
            let r = DVec3::new(2.0 * nz * x, 2.0 * nz * y, 2.0 * nz * nz - 1.0);
            if r.y.abs() < 0.03 || (r.dot(sun).acos().to_degrees() - 2.5).abs() < 2.0 {
                continue;
            }
            let uv = [
                0.5 + r.x.atan2(-r.z) / std::f64::consts::TAU,
                r.y.acos() / std::f64::consts::PI,
            ];
            let want = sample(
                &e,
                Filter::Linear,
                [Address::Repeat, Address::ClampToEdge],
                uv,
                0.0,
            );
            let got = s.texel(i, j);
            for k in 0..3 {
                let want8 = to_unorm8(srgb_encode(want[k]));
                // Both maps quantise the same smooth sky; bilinear on the equirect map adds at
                // most the gradient across one texel: 3 units.
                assert!(
                    (i32::from(got[k]) - i32::from(want8)).abs() <= 3,
                    "texel ({i}, {j}) channel {k}: {} vs {want8}",
                    got[k]
                );
            }
            compared += 1;
        }
    }
    assert!(compared > 30_000, "{compared}");
    // Outside the ball: the rim direction −Z, which is the equirect map's centre column just
    // above the horizon (v = 0.5 is the horizon; its sky side is row 127).
    let corner = s.texel(0, 0);
    for (i, j) in [(255, 0), (0, 255), (255, 255)] {
        assert_eq!(s.texel(i, j), corner, "every corner is the rim direction");
    }
    let ahead = builtin("environment").unwrap().texel(256, 127);
    assert!(corner[2] > corner[0], "{corner:?}");
    for k in 0..3 {
        // The sky's gradient is steepest at the horizon (it follows √y): row 127 is 0.006 up.
        assert!(
            (i32::from(corner[k]) - i32::from(ahead[k])).abs() <= 10,
            "{corner:?} {ahead:?}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Decoding

#[test]
fn pngs_decode_to_their_pixels() {
    let rgba: Vec<u8> = (0..3 * 2 * 4).map(|i| (i * 11) as u8).collect();
    let png = encode_png(3, 2, &rgba);
    let got = decode_png(&png, &TextureLimits::default()).expect("decodes");
    assert_eq!((got.width, got.height), (3, 2));
    assert_eq!(
        got.texels.concat(),
        rgba,
        "row 0 is the top row of the file"
    );
    // Greyscale and 16-bit files expand to RGBA8.
    let mut out = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut out),
        &[0u8, 0, 0xff, 0xff],
        2,
        1,
        image::ExtendedColorType::L16,
    )
    .unwrap();
    let grey16 = decode_png(&out, &TextureLimits::default()).expect("16-bit grey");
    assert_eq!(grey16.texels, vec![[0, 0, 0, 255], [255, 255, 255, 255]]);
}

#[test]
fn hostile_images_are_refused_cleanly() {
    let limits = TextureLimits::default();
    assert_eq!(
        decode_png(b"GIF89a not a png at all", &limits),
        Err(TextureError::NotPng)
    );
    assert_eq!(decode_png(b"", &limits), Err(TextureError::NotPng));
    assert!(matches!(
        decode_png(b"\x89PNG\r\n\x1a\n\0\0", &limits),
        Err(TextureError::Corrupt(_))
    ));

    let rgba: Vec<u8> = (0..64 * 64 * 4).map(|i| (i * 7 % 251) as u8).collect();
    let png = encode_png(64, 64, &rgba);
    for cut in [png.len() / 2, png.len() - 13, 40] {
        let err = decode_png(&png[..cut], &limits).expect_err("truncated");
        assert!(
            matches!(err, TextureError::Corrupt(_)),
            "cut at {cut}: {err:?}"
        );
        assert!(err.to_string().contains("truncated"), "{err}");
    }

    // A decompression bomb's header: refused from the header alone, at once.
    let bomb = png_header_claiming(30_000, 30_000);
    let start = Instant::now();
    let err = decode_png(&bomb, &limits).expect_err("bomb");
    let elapsed = start.elapsed();
    assert!(
        matches!(
            err,
            TextureError::TooLarge {
                width: 30_000,
                height: 30_000,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("30000×30000"), "{err}");
    // Allocating and zeroing 3.6 GB takes seconds; reading 24 bytes takes microseconds.
    assert!(elapsed < Duration::from_millis(50), "{elapsed:?}");
    // Within each side's limit but over the pixel budget.
    let tight = TextureLimits {
        max_side: 4096,
        max_pixels: 1000,
        max_bytes: 1 << 20,
    };
    assert!(matches!(
        decode_png(&png_header_claiming(100, 100), &tight),
        Err(TextureError::TooLarge { .. })
    ));
    assert!(matches!(
        decode_png(&png_header_claiming(0, 10), &limits),
        Err(TextureError::TooLarge { .. })
    ));
    // A header within limits whose data is missing: corrupt, not a panic.
    assert!(matches!(
        decode_png(&png_header_claiming(16, 16), &limits),
        Err(TextureError::Corrupt(_))
    ));
    // The file itself too large.
    let small = TextureLimits {
        max_bytes: 100,
        ..limits
    };
    assert!(matches!(
        decode_png(&png, &small),
        Err(TextureError::FileTooLarge { .. })
    ));
}

struct OneAsset(Arc<[u8]>);

impl AssetLookup for OneAsset {
    fn asset(&self, id: &str) -> Option<Arc<[u8]>> {
        (id == "abcdefgh").then(|| self.0.clone())
    }
}

#[test]
fn sources_load_from_builtins_assets_and_data_uris_only() {
    use base64::Engine as _;
    let limits = TextureLimits::default();
    let png = encode_png(1, 1, &[1, 2, 3, 4]);
    let assets = OneAsset(png.clone().into());
    assert_eq!(
        load("builtin:checker", &NoAssets, &limits).unwrap().width,
        256
    );
    assert_eq!(
        load("asset:abcdefgh", &assets, &limits).unwrap().texels,
        vec![[1, 2, 3, 4]]
    );
    assert!(matches!(
        load("asset:abcdefgh", &NoAssets, &limits),
        Err(TextureError::UnknownAsset(_))
    ));
    let uri = format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&png)
    );
    assert_eq!(
        load(&uri, &NoAssets, &limits).unwrap().texels,
        vec![[1, 2, 3, 4]]
    );
    for (src, what) in [
        ("/etc/passwd", "a path"),
        ("https://example.invalid/a.png", "a URL"),
        ("data:image/gif;base64,AAAA", "another type"),
        ("data:image/jpeg;base64,AAAA", "not a JPEG"),
        ("data:image/png;base64,!!!", "bad base64"),
        ("builtin:nope", "an unknown builtin"),
    ] {
        assert!(load(src, &NoAssets, &limits).is_err(), "{what}");
    }
}

#[test]
fn scene_textures_resolve_once_and_errors_name_their_paths() {
    let mut scene = Scene::default();
    let brick = Material {
        diffuse_map: Some(Texture::new("builtin:bricks")),
        bump_map: Some(Texture::new("builtin:bricks-height")),
        ..Default::default()
    };
    scene.materials.insert("brick".into(), brick);
    scene.objects.push(Object {
        mesh: DEFAULT_SPHERE,
        material: MaterialRef::Inline(Material {
            diffuse_map: Some(Texture::new("builtin:bricks")),
            normal_map: Some(Texture {
                src: "builtin:bricks-normal".into(),
                filter: Filter::Nearest,
                mipmaps: false,
            }),
            ..Default::default()
        }),
        transform: Transform::default(),
        shading: None,
    });
    scene.environment = Some(Environment {
        map: Texture::new("builtin:environment"),
        projection: Projection::Equirect,
        intensity: 1.0,
        background: false,
    });
    let set = load_textures(&scene, &NoAssets, &TextureLimits::default()).expect("resolves");
    assert_eq!(set.len(), 4, "bricks is shared by two materials");
    let bricks = set
        .get(&Texture::new("builtin:bricks"), ColorSpace::Srgb)
        .unwrap();
    assert_eq!(bricks.levels.len(), 9, "256 → 1 is nine levels");
    assert_eq!(bricks.space, ColorSpace::Srgb);
    assert!(set
        .get(&Texture::new("builtin:bricks"), ColorSpace::Linear)
        .is_none());
    let normal = Texture {
        src: "builtin:bricks-normal".into(),
        filter: Filter::Nearest,
        mipmaps: false,
    };
    assert_eq!(
        set.get(&normal, ColorSpace::Linear).unwrap().levels.len(),
        1
    );

    // Failures, all at once, each at its path.
    scene.materials.get_mut("brick").unwrap().diffuse_map = Some(Texture::new("asset:missing01"));
    let shiny = Material {
        bump_map: Some(Texture::new("data:image/png;base64,R0lGODlh")),
        ..Default::default()
    };
    scene.materials.insert("my shiny".into(), shiny);
    if let MaterialRef::Inline(m) = &mut scene.objects[0].material {
        m.normal_map = Some(Texture::new("builtin:nope"));
    }
    scene.environment.as_mut().unwrap().map = Texture::new("asset:missing02");
    let errors = load_textures(&scene, &NoAssets, &TextureLimits::default()).expect_err("fails");
    let paths: Vec<&str> = errors.iter().map(|e| e.path.as_str()).collect();
    assert_eq!(
        paths,
        [
            "materials.brick.diffuse_map",
            "materials[\"my shiny\"].bump_map",
            "objects[0].material.normal_map",
            "environment.map"
        ]
    );
    assert!(
        errors[0].message.contains("missing01"),
        "{}",
        errors[0].message
    );
    assert!(
        errors[1].message.contains("not a PNG"),
        "{}",
        errors[1].message
    );
}

// ---------------------------------------------------------------------------------------------
// Mip chains

#[test]
fn mip_chain_sizes_halve_with_floor_down_to_one() {
    let sizes = |w: u32, h: u32| -> Vec<(u32, u32)> {
        let base = level(w, h, vec![grey(7); (w * h) as usize]);
        mip_chain(base, ColorSpace::Linear, true)
            .levels
            .iter()
            .map(|l| {
                assert_eq!(l.texels.len(), (l.width * l.height) as usize);
                (l.width, l.height)
            })
            .collect()
    };
    assert_eq!(sizes(5, 3), [(5, 3), (2, 1), (1, 1)]);
    assert_eq!(sizes(7, 1), [(7, 1), (3, 1), (1, 1)]);
    assert_eq!(sizes(1, 6), [(1, 6), (1, 3), (1, 1)]);
    assert_eq!(sizes(256, 256).len(), 9);
    assert_eq!(sizes(1, 1), [(1, 1)]);
    let base = level(4, 4, vec![grey(7); 16]);
    assert_eq!(mip_chain(base, ColorSpace::Srgb, false).levels.len(), 1);
}

#[test]
fn mips_average_in_linear_light_for_srgb_and_raw_for_linear() {
    let quad = vec![grey(0), grey(255), grey(255), grey(0)];
    let srgb = mip_chain(level(2, 2, quad.clone()), ColorSpace::Srgb, true);
    // Linear mean 0.5 → sRGB 0.7354 → 188 (not 128, the mean of the bytes).
    assert_eq!(srgb.levels[1].texels, vec![[188, 188, 188, 255]]);
    let linear = mip_chain(level(2, 2, quad), ColorSpace::Linear, true);
    assert_eq!(
        linear.levels[1].texels,
        vec![[128, 128, 128, 255]],
        "(0+255+255+0)/4 = 127.5 → 128"
    );
    // A side of 1: the single column is clamped, so (a, a, b, b) are averaged.
    let column = mip_chain(
        level(1, 2, vec![[0, 0, 0, 0], [255, 100, 3, 255]]),
        ColorSpace::Linear,
        true,
    );
    assert_eq!(column.levels[1].texels, vec![[128, 50, 2, 128]]);
    // Odd width: level 1 texel 0 averages columns 0 and 1 only.
    let odd = mip_chain(
        level(3, 1, vec![grey(10), grey(20), grey(200)]),
        ColorSpace::Linear,
        true,
    );
    assert_eq!(odd.levels[1].texels, vec![grey(15)]);
}

// ---------------------------------------------------------------------------------------------
// Sampling

const REPEAT: [Address; 2] = [Address::Repeat, Address::Repeat];
const CLAMP: [Address; 2] = [Address::ClampToEdge, Address::ClampToEdge];

fn one_level(l: Level, space: ColorSpace) -> MipChain {
    MipChain {
        space,
        levels: vec![l],
    }
}

fn close4(got: [f64; 4], want: [f64; 4], tol: f64, what: &str) {
    for k in 0..4 {
        assert!(
            (got[k] - want[k]).abs() <= tol,
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

#[test]
fn bilinear_returns_texels_at_their_centres_and_means_halfway() {
    let texels = vec![
        [0, 10, 20, 255],
        [255, 30, 40, 0],
        [100, 50, 60, 255],
        [0, 70, 80, 255],
        [7, 90, 100, 255],
        [9, 110, 120, 255],
    ];
    let l = level(3, 2, texels.clone());
    for space in [ColorSpace::Srgb, ColorSpace::Linear] {
        let chain = one_level(l.clone(), space);
        let dec = |t: [u8; 4]| -> [f64; 4] {
            let c = |b: u8| match space {
                ColorSpace::Srgb => srgb_decode(f64::from(b) / 255.0),
                ColorSpace::Linear => f64::from(b) / 255.0,
            };
            [c(t[0]), c(t[1]), c(t[2]), f64::from(t[3]) / 255.0]
        };
        for j in 0..2 {
            for i in 0..3 {
                let uv = [(i as f64 + 0.5) / 3.0, (j as f64 + 0.5) / 2.0];
                let got = sample(&chain, Filter::Linear, CLAMP, uv, 0.0);
                close4(got, dec(texels[j * 3 + i]), 1e-9, "at a texel centre");
            }
        }
        // Halfway between texels (0,0) and (1,0): the mean of the decoded values.
        let a = dec(texels[0]);
        let b = dec(texels[1]);
        let got = sample(&chain, Filter::Linear, CLAMP, [1.0 / 3.0, 0.25], 0.0);
        close4(
            got,
            std::array::from_fn(|k| (a[k] + b[k]) / 2.0),
            1e-9,
            "halfway",
        );
        // The centre of four texels: their mean.
        let c = dec(texels[3]);
        let d = dec(texels[4]);
        let got = sample(&chain, Filter::Linear, CLAMP, [1.0 / 3.0, 0.5], 0.0);
        close4(
            got,
            std::array::from_fn(|k| (a[k] + b[k] + c[k] + d[k]) / 4.0),
            1e-9,
            "centre of four",
        );
    }
    // sRGB is decoded before filtering: halfway between 0 and 255 is linear 0.5, not 127.5/255.
    let bw = one_level(level(2, 1, vec![grey(0), grey(255)]), ColorSpace::Srgb);
    let mid = sample(&bw, Filter::Linear, CLAMP, [0.5, 0.5], 0.0);
    assert!((mid[0] - 0.5).abs() < EXACT, "{mid:?}");
}

#[test]
fn addressing_repeats_and_clamps() {
    let l = level(4, 1, vec![grey(0), grey(60), grey(120), grey(240)]);
    let chain = one_level(l, ColorSpace::Linear);
    let at = |u: f64, address| sample(&chain, Filter::Linear, address, [u, 0.5], 0.0)[0];
    // Repeat: u and u ± 1 agree; the left edge blends the last texel with the first.
    for u in [0.125, 0.3, 0.8] {
        for k in [-2.0, -1.0, 1.0, 5.0] {
            assert!(
                (at(u + k, REPEAT) - at(u, REPEAT)).abs() < 1e-9,
                "u = {u} + {k}"
            );
        }
    }
    assert!((at(0.0, REPEAT) - (0.0 + 240.0) / 2.0 / 255.0).abs() < 1e-12);
    // Clamp: the edge texel, however far out.
    assert!((at(0.0, CLAMP) - 0.0).abs() < 1e-12);
    assert!((at(-3.0, CLAMP) - 0.0).abs() < 1e-12);
    assert!((at(7.0, CLAMP) - 240.0 / 255.0).abs() < 1e-12);
    // Mixed: repeat in u, clamp in v.
    let tall = one_level(level(1, 2, vec![grey(0), grey(255)]), ColorSpace::Linear);
    let mixed = [Address::Repeat, Address::ClampToEdge];
    assert_eq!(
        sample(&tall, Filter::Linear, mixed, [0.3, -1.0], 0.0)[0],
        0.0
    );
    assert_eq!(
        sample(&tall, Filter::Linear, mixed, [0.3, 2.0], 0.0)[0],
        1.0
    );
    // Non-finite coordinates are not NaN colours.
    for uv in [[f64::NAN, 0.5], [f64::INFINITY, f64::NEG_INFINITY]] {
        let c = sample(&chain, Filter::Linear, REPEAT, uv, f64::NAN);
        assert!(c.iter().all(|x| x.is_finite()), "{uv:?}");
    }
}

#[test]
fn nearest_picks_the_texel_containing_the_point() {
    let l = level(4, 1, vec![grey(0), grey(60), grey(120), grey(240)]);
    let chain = one_level(l, ColorSpace::Linear);
    let at = |u: f64| (sample(&chain, Filter::Nearest, REPEAT, [u, 0.5], 0.0)[0] * 255.0).round();
    assert_eq!(at(0.0), 0.0);
    assert_eq!(at(0.2499), 60.0 * 0.0);
    assert_eq!(at(0.25), 60.0, "a texel's left edge belongs to it");
    assert_eq!(at(0.99), 240.0);
    assert_eq!(at(1.1), 0.0);
    assert_eq!(at(-0.1), 240.0);
}

/// Levels of constant values 0, 64, 128, 255 (linear data), so each level is recognisable.
fn marked_chain() -> MipChain {
    let values = [0u8, 64, 128, 255];
    MipChain {
        space: ColorSpace::Linear,
        levels: values
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let side = 8u32 >> i;
                level(side, side, vec![grey(v); (side * side) as usize])
            })
            .collect(),
    }
}

#[test]
fn trilinear_mixes_levels_by_the_fraction_of_lambda() {
    let chain = marked_chain();
    let at = |lambda: f64| sample(&chain, Filter::Linear, REPEAT, [0.3, 0.6], lambda)[0] * 255.0;
    let cases = [
        (-3.0, 0.0), // magnification: level 0
        (0.0, 0.0),
        (0.25, 0.75 * 0.0 + 0.25 * 64.0),
        (1.5, 0.5 * 64.0 + 0.5 * 128.0),
        (2.0, 128.0),
        (2.9, 0.1 * 128.0 + 0.9 * 255.0),
        (3.0, 255.0),
        (11.0, 255.0), // clamped to the last level
        (f64::INFINITY, 255.0),
    ];
    for (lambda, want) in cases {
        assert!(
            (at(lambda) - want).abs() < 1e-9,
            "λ = {lambda}: {} vs {want}",
            at(lambda)
        );
    }
    // Without mips only level 0 exists, whatever λ.
    let single = MipChain {
        space: ColorSpace::Linear,
        levels: vec![chain.levels[0].clone()],
    };
    assert_eq!(
        sample(&single, Filter::Linear, REPEAT, [0.3, 0.6], 5.0)[0],
        0.0
    );
}

#[test]
fn nearest_picks_the_nearest_level_rounding_half_down() {
    let chain = marked_chain();
    let at = |lambda: f64| {
        (sample(&chain, Filter::Nearest, REPEAT, [0.3, 0.6], lambda)[0] * 255.0).round() as u8
    };
    let cases = [
        (-1.0, 0),
        (0.0, 0),
        (0.5, 0), // the tie goes down
        (0.500_001, 64),
        (1.0, 64),
        (1.5, 64),
        (1.6, 128),
        (2.5, 128),
        (2.51, 255),
        (40.0, 255),
    ];
    for (lambda, want) in cases {
        assert_eq!(at(lambda), want, "λ = {lambda}");
    }
}

#[test]
fn lod_is_log2_of_the_larger_scaled_derivative() {
    let close = |got: f64, want: f64| assert!((got - want).abs() < EXACT, "{got} vs {want}");
    // One texel per pixel: λ = 0; two: 1; a quarter: −2.
    close(lod([1.0 / 256.0, 0.0], [0.0, 1.0 / 256.0], 256, 256), 0.0);
    close(lod([2.0 / 256.0, 0.0], [0.0, 1.0 / 256.0], 256, 256), 1.0);
    close(
        lod([0.25 / 256.0, 0.0], [0.0, 0.25 / 256.0], 256, 256),
        -2.0,
    );
    // The larger of the two: y dominates.
    close(lod([1.0 / 256.0, 0.0], [0.0, 8.0 / 256.0], 256, 256), 3.0);
    // Scaled per axis by (W, H), then the Euclidean length: (3/512·512, 4/256·256) → 5.
    close(
        lod([3.0 / 512.0, 4.0 / 256.0], [0.0, 0.0], 512, 256),
        5f64.log2(),
    );
    // Along v on a 512×256 texture: 1/64 · 256 = 4 → 2.
    close(lod([0.0, 1.0 / 64.0], [0.0, 0.0], 512, 256), 2.0);
    // Sign does not matter.
    close(
        lod([-3.0 / 512.0, -4.0 / 256.0], [0.0, 0.0], 512, 256),
        5f64.log2(),
    );
    // No change at all: −∞, i.e. magnification.
    assert_eq!(lod([0.0; 2], [0.0; 2], 256, 256), f64::NEG_INFINITY);
    assert_eq!(
        lod([f64::NAN; 2], [f64::NAN; 2], 256, 256),
        f64::NEG_INFINITY
    );
    close(lod([f64::NAN, 0.0], [0.0, 2.0 / 256.0], 256, 256), 1.0);
}

// ---------------------------------------------------------------------------------------------
// Environment projections

fn close2(got: [f64; 2], want: [f64; 2], what: &str) {
    for k in 0..2 {
        assert!(
            (got[k] - want[k]).abs() < 1e-12,
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

#[test]
fn equirect_on_the_six_axes() {
    let uv = |r: [f64; 3]| env_direction_to_uv(r, Projection::Equirect, DMat3::IDENTITY);
    // u = 0.5 + atan2(x, −z)/2π, v = acos(y)/π.
    close2(uv([0.0, 0.0, -1.0]), [0.5, 0.5], "−Z: the centre");
    close2(uv([1.0, 0.0, 0.0]), [0.75, 0.5], "+X");
    close2(uv([-1.0, 0.0, 0.0]), [0.25, 0.5], "−X");
    let back = uv([0.0, 0.0, 1.0]);
    assert!(
        (back[0].rem_euclid(1.0)).min(1.0 - back[0].rem_euclid(1.0)) < 1e-12,
        "+Z: u ≡ 0"
    );
    assert!((back[1] - 0.5).abs() < 1e-12);
    assert!(uv([0.0, 1.0, 0.0])[1].abs() < 1e-12, "+Y: the top row");
    assert!(
        (uv([0.0, -1.0, 0.0])[1] - 1.0).abs() < 1e-12,
        "−Y: the bottom row"
    );
    // Length does not matter; a zero direction is not NaN.
    close2(uv([3.0, 0.0, 0.0]), [0.75, 0.5], "+X long");
    assert!(uv([0.0; 3]).iter().all(|c| c.is_finite()));
    // The equirect map ignores the view.
    let turned = DMat3::from_rotation_y(1.0);
    close2(
        env_direction_to_uv([1.0, 0.0, 0.0], Projection::Equirect, turned),
        [0.75, 0.5],
        "world space",
    );
}

#[test]
fn sphere_map_on_the_six_axes() {
    let uv = |r: [f64; 3]| env_direction_to_uv(r, Projection::Sphere, DMat3::IDENTITY);
    let q = 1.0 / (2.0 * 2f64.sqrt()); // x/m for a unit axis ⟂ Z: m = 2√2
    close2(
        uv([0.0, 0.0, 1.0]),
        [0.5, 0.5],
        "+Z, back at the viewer: the centre",
    );
    close2(uv([1.0, 0.0, 0.0]), [0.5 + q, 0.5], "+X");
    close2(uv([-1.0, 0.0, 0.0]), [0.5 - q, 0.5], "−X");
    close2(uv([0.0, 1.0, 0.0]), [0.5, 0.5 - q], "+Y: up the image");
    close2(uv([0.0, -1.0, 0.0]), [0.5, 0.5 + q], "−Y");
    let away = uv([0.0, 0.0, -1.0]);
    assert!(away.iter().all(|c| c.is_finite()), "−Z: m = 0 is guarded");
    let rim = ((away[0] - 0.5).powi(2) + (away[1] - 0.5).powi(2)).sqrt();
    assert!((rim - 0.5).abs() < 1e-9, "−Z is on the rim: {away:?}");
    // In view space: a camera looking down world −X (up +Y) has right = forward × up = −Z, so
    // its world_to_view has the rows right (0, 0, −1), up (0, 1, 0), back (1, 0, 0).
    let world_to_view = DMat3::from_cols(DVec3::Z, DVec3::Y, -DVec3::X);
    assert!((world_to_view * DVec3::Z + DVec3::X).length() < 1e-15);
    close2(
        env_direction_to_uv([0.0, 0.0, 1.0], Projection::Sphere, world_to_view),
        [0.5 - q, 0.5],
        "world +Z is to that camera's left",
    );
    close2(
        env_direction_to_uv([1.0, 0.0, 0.0], Projection::Sphere, world_to_view),
        [0.5, 0.5],
        "world +X points back at that camera",
    );
}

// ---------------------------------------------------------------------------------------------
// JPEG

use crate::assets_support;
use assets_support::{jpeg_baseline, jpeg_frame_markers, jpeg_progressive, picture};

/// Mean and worst absolute difference per channel between decoded RGBA texels and RGB source.
fn jpeg_error(level: &Level, rgb: &[u8]) -> (f64, u8) {
    let mut sum = 0u64;
    let mut worst = 0u8;
    for (t, s) in level.texels.iter().zip(rgb.chunks_exact(3)) {
        for c in 0..3 {
            let d = t[c].abs_diff(s[c]);
            sum += u64::from(d);
            worst = worst.max(d);
        }
        assert_eq!(t[3], 255, "a JPEG is opaque");
    }
    (sum as f64 / (3 * level.texels.len()) as f64, worst)
}

#[test]
fn baseline_and_progressive_jpegs_decode_to_their_pictures() {
    let (w, h) = (72, 40);
    let rgb = picture(w, h);
    let limits = TextureLimits::default();
    let baseline = jpeg_baseline(w, h, &rgb, 95);
    let progressive = jpeg_progressive(w, h, &rgb, 95);
    // The two files are what their names say (SOF0 vs SOF2), so both decoder paths run.
    assert_eq!(jpeg_frame_markers(&baseline), vec![0xC0]);
    assert_eq!(jpeg_frame_markers(&progressive), vec![0xC2]);
    for (name, bytes) in [("baseline", &baseline), ("progressive", &progressive)] {
        assert_eq!(
            image_size(bytes).unwrap(),
            (ImageFormat::Jpeg, w, h),
            "{name}"
        );
        let level = decode_image(bytes, &limits).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((level.width, level.height), (w, h), "{name}");
        let (mean, worst) = jpeg_error(&level, &rgb);
        // Measured (quality 95): baseline mean 0.655, worst 8; progressive mean 0.655, worst 6.
        assert!(
            mean < 1.0 && worst <= 9,
            "{name}: mean {mean:.3}, worst {worst}"
        );
        // Control: the same comparison against the picture mirrored is far off.
        let mirrored: Vec<u8> = rgb
            .chunks_exact(3 * w as usize)
            .rev()
            .flatten()
            .copied()
            .collect();
        let (mean, _) = jpeg_error(&level, &mirrored);
        assert!(mean > 10.0, "{name}: the control is close ({mean:.2})");
        // The same texels however the image arrives: as an upload or as a data URI.
        let assets = MapAssets(Arc::new(bytes.to_vec()));
        assert_eq!(load("asset:abcdefgh", &assets, &limits).unwrap(), level);
        let uri = assets_support::data_uri("image/jpeg", bytes);
        assert_eq!(load(&uri, &NoAssets, &limits).unwrap(), level);
        // A data URI whose type disagrees with its bytes is refused, naming both.
        let wrong = assets_support::data_uri("image/png", bytes);
        let err = load(&wrong, &NoAssets, &limits).unwrap_err().to_string();
        assert!(err.contains("image/png") && err.contains("JPEG"), "{err}");
    }
}

struct MapAssets(Arc<Vec<u8>>);

impl AssetLookup for MapAssets {
    fn asset(&self, id: &str) -> Option<Arc<[u8]>> {
        (id == "abcdefgh").then(|| Arc::from(self.0.as_slice()))
    }
}

#[test]
fn hostile_jpegs_are_refused_cleanly() {
    let (w, h) = (48, 32);
    let jpeg = jpeg_baseline(w, h, &picture(w, h), 90);
    let limits = TextureLimits::default();
    // Over a side limit: refused from the frame header, before any pixel.
    let narrow = TextureLimits {
        max_side: 40,
        ..limits
    };
    assert!(matches!(
        decode_jpeg(&jpeg, &narrow),
        Err(TextureError::TooLarge {
            width: 48,
            height: 32,
            ..
        })
    ));
    let tight = TextureLimits {
        max_pixels: 1000,
        ..limits
    };
    assert!(matches!(
        decode_jpeg(&jpeg, &tight),
        Err(TextureError::TooLarge { .. })
    ));
    let small = TextureLimits {
        max_bytes: 100,
        ..limits
    };
    assert!(matches!(
        decode_image(&jpeg, &small),
        Err(TextureError::FileTooLarge { .. })
    ));
    // Truncated anywhere: an error, never a panic (the decoder may fill a cut scan with
    // grey, which is what other decoders do too; a cut header is always an error).
    for cut in [3, 20, 100, 160] {
        assert!(
            decode_jpeg(&jpeg[..cut], &limits).is_err(),
            "cut at {cut} decoded"
        );
    }
    for cut in (0..jpeg.len()).step_by(37) {
        let _ = decode_image(&jpeg[..cut], &limits);
    }
    // Neither signature.
    assert_eq!(
        decode_image(b"GIF89a....", &limits),
        Err(TextureError::NotAnImage)
    );
    assert_eq!(
        decode_jpeg(b"\x89PNG", &limits),
        Err(TextureError::NotAnImage)
    );
    // The frame header claims 30000 × 30000: refused at once.
    let mut bomb = jpeg.clone();
    let sof = bomb
        .windows(2)
        .position(|p| p == [0xFF, 0xC0])
        .expect("SOF0");
    bomb[sof + 5..sof + 7].copy_from_slice(&30000u16.to_be_bytes());
    bomb[sof + 7..sof + 9].copy_from_slice(&30000u16.to_be_bytes());
    let start = Instant::now();
    let err = decode_jpeg(&bomb, &limits).expect_err("bomb");
    assert!(err.to_string().contains("30000×30000"), "{err}");
    assert!(
        start.elapsed() < Duration::from_millis(50),
        "{:?}",
        start.elapsed()
    );
}
