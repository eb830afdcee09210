//! The f64 ground truth with texture maps, against facts derived here: a head-on checker shows
//! its exact texels, a bump map at scale 0 is no bump map, the derived normal map lights like its
//! height field (and a flipped-green one does not), a mirrored plane is the mirror image, a
//! mirror ball shows the sky above and the ground below, and the background shows the
//! environment. Tolerances are stated beside each comparison.

use glam::DVec3;
use shadelab::color::{srgb_decode, srgb_encode, to_unorm8};
use shadelab::reference::{self, LinearImage};
use shadelab::scene::*;
use shadelab::texture::{
    builtin, builtin_ref, sample_level, Address, AssetLookup, ColorSpace, Level, TextureLimits,
    SUN_DIRECTION,
};
use std::f64::consts::{PI, TAU};
use std::sync::Arc;

fn object(mesh: Mesh, material: Material) -> Object {
    Object {
        mesh,
        material: MaterialRef::Inline(material),
        transform: Transform::default(),
        shading: None,
    }
}

fn plane(size: f64) -> Mesh {
    Mesh::Plane {
        size: [size, size],
        subdivisions: 1,
    }
}

/// A `size`² image looking straight down −Y at the 2×2 plane from height `h`, image up = −Z,
/// with the field of view that makes the plane fill the image exactly: pixel (x, y) sees
/// uv ((x + ½)/size, (y + ½)/size).
fn looking_down(size: u32, h: f64, objects: Vec<Object>, lights: Vec<Light>) -> Scene {
    Scene {
        image: Image {
            width: size,
            height: size,
            background: [0.0; 3],
        },
        camera: Camera {
            eye: [0.0, h, 0.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 0.0, -1.0],
            fov_y_deg: 2.0 * (1.0 / h).atan().to_degrees(),
            near: 0.1,
            far: 100.0,
        },
        ambient: [0.0; 3],
        objects,
        lights,
        ..Default::default()
    }
}

fn linear(scene: &Scene) -> LinearImage {
    reference::render_linear(scene).expect("renders")
}

fn max_difference(a: &LinearImage, b: &LinearImage) -> f64 {
    a.rgb
        .iter()
        .zip(&b.rgb)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max)
}

/// The largest difference in 8-bit sRGB units, as the images would be written.
fn max_difference_8bit(a: &LinearImage, b: &LinearImage) -> i32 {
    let e = |c: f64| i32::from(to_unorm8(srgb_encode(c)));
    a.rgb
        .iter()
        .zip(&b.rgb)
        .flat_map(|(p, q)| (0..3).map(move |k| (e(p[k]) - e(q[k])).abs()))
        .max()
        .unwrap_or(0)
}

fn directional(direction: Vec3) -> Light {
    Light {
        diffuse: [1.0; 3],
        specular: [1.0; 3],
        kind: LightKind::Directional { direction },
    }
}

#[test]
fn a_head_on_checker_shows_its_exact_texels() {
    let material = Material {
        ka: [1.0; 3],
        kd: [0.0; 3],
        ks: [0.0; 3],
        diffuse_map: Some(Texture::new("builtin:checker")),
        ..Default::default()
    };
    let mut scene = looking_down(256, 2.0, vec![object(plane(2.0), material)], vec![]);
    // I = k_a ⊙ tex ⊙ L_a with L_a = 1: the output is the texture, encoded back to its bytes.
    scene.ambient = [1.0; 3];
    let image = reference::render(&scene).expect("renders");
    let checker = builtin("checker").unwrap();
    let mut wrong = 0;
    for y in 0..256 {
        for x in 0..256 {
            let want = checker.texel(x, y);
            let got = image.get_pixel(x, y).0;
            if got[..3] != want[..3] {
                wrong += 1;
            }
        }
    }
    // Pixel centres fall on texel centres and λ = 0 (one texel a pixel): exact, every pixel.
    assert_eq!(wrong, 0, "{wrong} pixels differ from the checker's texels");
    // A negative control: the same comparison against the checker flipped vertically (what a
    // v-convention error would render) fails nearly everywhere.
    let flipped = (0..256)
        .flat_map(|y| (0..256).map(move |x| (x, y)))
        .filter(|&(x, y)| image.get_pixel(x, y).0[..3] != checker.texel(x, 255 - y)[..3])
        .count();
    assert!(flipped > 60_000, "{flipped}");
}

/// Minification picks the mip level: seen from twice as high (λ = 1, with the plane filling the
/// middle half of a 256² image), each pixel is level 1's texel — the 2×2 average in linear light.
#[test]
fn a_checker_seen_from_twice_as_far_samples_level_one() {
    let material = Material {
        ka: [1.0; 3],
        kd: [0.0; 3],
        ks: [0.0; 3],
        diffuse_map: Some(Texture::new("builtin:bricks")),
        ..Default::default()
    };
    let mut scene = looking_down(256, 2.0, vec![object(plane(2.0), material)], vec![]);
    scene.ambient = [1.0; 3];
    scene.camera.eye = [0.0, 4.0, 0.0]; // same fov: the plane now spans pixels 64..192
    let image = linear(&scene);
    let bricks = builtin("bricks").unwrap();
    let dec = |b: u8| srgb_decode(f64::from(b) / 255.0);
    let mut worst: f64 = 0.0;
    for y in 64..192u32 {
        for x in 64..192u32 {
            // Level 1 texel (x − 64, y − 64) averages level 0's 2×2 block at (2i, 2j).
            let (i, j) = (2 * (x - 64), 2 * (y - 64));
            for k in 0..3 {
                let mean = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)]
                    .iter()
                    .map(|&(a, b)| dec(bricks.texel(a, b)[k]))
                    .sum::<f64>()
                    / 4.0;
                // Level 1 stores the mean re-encoded to 8 bits: at most half a unit of sRGB.
                let stored = dec(to_unorm8(srgb_encode(mean)));
                worst = worst.max((image.rgb_at(x, y)[k] - stored).abs());
            }
        }
    }
    // λ = 1 up to rounding (a trilinear weight of ~1e-15 on level 2).
    assert!(worst < 1e-9, "worst {worst}");
}

fn bump_material(scale: f64) -> Material {
    Material {
        ka: [0.0; 3],
        kd: [0.8; 3],
        ks: [0.3; 3],
        shininess: 20.0,
        bump_map: Some(Texture::new("builtin:bricks-height")),
        bump_scale: scale,
        ..Default::default()
    }
}

#[test]
fn a_bump_map_at_scale_zero_is_no_bump_map() {
    let light = directional([1.0, -1.0, -0.5]);
    let sphere = Mesh::Sphere {
        radius: 1.0,
        segments: 64,
        rings: 32,
    };
    let mut scene = Scene {
        image: Image {
            width: 96,
            height: 96,
            background: [0.0; 3],
        },
        lights: vec![light],
        objects: vec![object(sphere.clone(), bump_material(0.0))],
        ..Default::default()
    };
    let zero = linear(&scene);
    scene.objects[0].material = MaterialRef::Inline(Material {
        bump_map: None,
        ..bump_material(0.0)
    });
    let none = linear(&scene);
    // Renormalising a unit vector: the last bit at most.
    assert!(max_difference(&zero, &none) < 1e-12);
    // The negative control: at scale 1 the relief shows.
    scene.objects[0].material = MaterialRef::Inline(bump_material(1.0));
    let bumped = linear(&scene);
    assert!(
        max_difference(&bumped, &none) > 0.1,
        "{}",
        max_difference(&bumped, &none)
    );
}

fn normal_material(src: &str) -> Material {
    Material {
        bump_map: None,
        normal_map: Some(Texture::new(src)),
        ..bump_material(1.0)
    }
}

/// Assets for the negative control: the normal map with its green channel inverted (a DirectX
/// map where OpenGL's is expected).
struct FlippedGreen(Arc<[u8]>);

impl AssetLookup for FlippedGreen {
    fn asset(&self, id: &str) -> Option<Arc<[u8]>> {
        (id == "flippedgreen").then(|| self.0.clone())
    }
}

fn flipped_green_png() -> Arc<[u8]> {
    use image::ImageEncoder;
    let normal = builtin_ref("bricks-normal").unwrap();
    let bytes: Vec<u8> = normal
        .texels
        .iter()
        .flat_map(|&[r, g, b, a]| [r, 255 - g, b, a])
        .collect();
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&bytes, 256, 256, image::ExtendedColorType::Rgba8)
        .unwrap();
    png.into()
}

fn bump_and_normal_scenes(scene: &Scene) -> (LinearImage, LinearImage, LinearImage) {
    let mut bump = scene.clone();
    bump.objects[0].material = MaterialRef::Inline(bump_material(1.0));
    let mut normal = scene.clone();
    normal.objects[0].material = MaterialRef::Inline(normal_material("builtin:bricks-normal"));
    let mut flipped = scene.clone();
    flipped.objects[0].material = MaterialRef::Inline(normal_material("asset:flippedgreen"));
    let assets = FlippedGreen(flipped_green_png());
    let limits = TextureLimits::default();
    (
        linear(&bump),
        linear(&normal),
        reference::render_linear_with(&flipped, &assets, &limits).expect("renders"),
    )
}

/// The spec: "a normal map derived from a height field by this rule must light exactly like the
/// bump map itself". With pixel centres on texel centres the bump map's bilinear central
/// differences are exactly the per-texel ones the normal map was made from; what separates them
/// is the normal map's 8-bit quantisation.
#[test]
fn the_derived_normal_map_lights_like_the_bump_map() {
    // Light grazing from the upper left and from the side, so that every bevel shows.
    let lights = vec![
        directional([1.0, -0.6, 0.8]),
        directional([-0.5, -0.4, -1.0]),
    ];
    let scene = looking_down(
        256,
        2.0,
        vec![object(plane(2.0), bump_material(1.0))],
        lights,
    );
    let (bump, normal, flipped) = bump_and_normal_scenes(&scene);
    let aligned = max_difference_8bit(&bump, &normal);
    println!(
        "texel-aligned: bump vs normal map {aligned} units, linear {:.4}",
        max_difference(&bump, &normal)
    );
    // 8-bit normals are within ~0.2° of the exact ones: at most 2 units of 8-bit sRGB.
    assert!(aligned <= 2, "bump vs derived normal map: {aligned} units");
    // The negative control: a flipped green channel turns the vertical bevels' lighting round.
    let wrong = max_difference_8bit(&bump, &flipped);
    assert!(wrong > 20, "flipped green: only {wrong} units");

    // Magnified and oblique (λ < 0: both at level 0, between texel centres): the bump map
    // interpolates heights, the normal map normalised normals, which differ a little more.
    let mut oblique = scene.clone();
    oblique.camera.eye = [0.15, 0.3, 0.55];
    oblique.camera.target = [0.0, 0.0, 0.2];
    oblique.camera.up = [0.0, 1.0, 0.0];
    oblique.camera.fov_y_deg = 30.0;
    oblique.image.width = 160;
    oblique.image.height = 120;
    let (bump, normal, flipped) = bump_and_normal_scenes(&oblique);
    let between = max_difference_8bit(&bump, &normal);
    let mean: f64 = bump
        .rgb
        .iter()
        .zip(&normal.rgb)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).sum::<f64>() / 3.0)
        .sum::<f64>()
        / bump.rgb.len() as f64;
    println!("oblique: bump vs normal map {between} units (mean linear {mean:.5})");
    // Interpolating normalised normals instead of heights, and 8-bit normals: measured 1 unit.
    // (Where the view minifies, λ > 0, the normal map is mip-filtered and the bump map is not,
    // by the fixed sampling rules: 9 units were measured at one to two texels a pixel.)
    assert!(between <= 2, "oblique: {between} units");
    assert!(max_difference_8bit(&bump, &flipped) > 20);
}

/// A plane mirrored in x (scale −1) renders as the mirror image of the plane itself, maps
/// included: the tangent frame's handedness follows the transform (B along M·(image up)), so
/// the relief is mirrored, not inverted. The light lies in the mirror plane (x = 0), so the
/// lighting is symmetric too.
#[test]
fn a_mirrored_plane_is_the_mirror_image() {
    let lights = vec![directional([0.0, -0.6, 0.8])];
    for material in [
        bump_material(1.0),
        normal_material("builtin:bricks-normal"),
        Material {
            diffuse_map: Some(Texture::new("builtin:bricks")),
            ..bump_material(1.0)
        },
    ] {
        let scene = looking_down(128, 2.0, vec![object(plane(2.0), material)], lights.clone());
        let plain = linear(&scene);
        let mut mirrored = scene.clone();
        mirrored.objects[0].transform.scale = [-1.0, 1.0, 1.0];
        let mirror = linear(&mirrored);
        let mut worst: f64 = 0.0;
        for y in 0..128 {
            for x in 0..128 {
                let a = plain.rgb_at(x, y);
                let b = mirror.rgb_at(127 - x, y);
                for k in 0..3 {
                    worst = worst.max((a[k] - b[k]).abs());
                }
            }
        }
        // The same samples at mirrored positions: rounding only.
        assert!(worst < 1e-9, "mirrored: {worst}");
        // A negative control for the comparison: the image flipped top to bottom instead, which
        // is what an inverted bitangent would light like (the light comes from image up, −Z),
        // differs; only the plain diffuse map is unlit by the relief, and its bricks are not
        // symmetric top to bottom.
        let mut upside_down: f64 = 0.0;
        for y in 0..128 {
            for x in 0..128 {
                let (a, b) = (plain.rgb_at(x, y), mirror.rgb_at(127 - x, 127 - y));
                for k in 0..3 {
                    upside_down = upside_down.max((a[k] - b[k]).abs());
                }
            }
        }
        assert!(upside_down > 0.05, "{upside_down}");
    }
}

fn mirror_ball(projection: Projection, map: &str) -> Scene {
    Scene {
        image: Image {
            width: 101,
            height: 101,
            background: [0.0; 3],
        },
        camera: Camera {
            eye: [0.0, 0.0, 5.0],
            fov_y_deg: 30.0,
            ..Default::default()
        },
        ambient: [0.0; 3],
        objects: vec![object(
            Mesh::Sphere {
                radius: 1.0,
                segments: 64,
                rings: 32,
            },
            Material {
                ka: [0.0; 3],
                kd: [0.0; 3],
                ks: [0.0; 3],
                reflectivity: [1.0; 3],
                ..Default::default()
            },
        )],
        environment: Some(Environment {
            map: Texture::new(map),
            projection,
            intensity: 1.0,
            background: false,
        }),
        ..Default::default()
    }
}

/// The reflected direction at pixel (x, y) of [`mirror_ball`]'s 101² image, by hand: the ray,
/// its hit on the unit sphere, R = 2(n·v)n − v.
fn reflected(x: u32, y: u32) -> Option<DVec3> {
    let eye = DVec3::new(0.0, 0.0, 5.0);
    let tan = (15f64).to_radians().tan();
    let ndc = |p: u32| 2.0 * (f64::from(p) + 0.5) / 101.0 - 1.0;
    let d = DVec3::new(ndc(x) * tan, -ndc(y) * tan, -1.0).normalize();
    let b = eye.dot(d);
    let disc = b * b - (eye.length_squared() - 1.0);
    if disc < 0.0 {
        return None;
    }
    let p = eye + (-b - disc.sqrt()) * d;
    let (n, v) = (p.normalize(), -d);
    Some(2.0 * n.dot(v) * n - v)
}

#[test]
fn a_mirror_ball_shows_the_sky_above_and_the_ground_below() {
    let scene = mirror_ball(Projection::Equirect, "builtin:environment");
    let image = linear(&scene);
    let env = builtin("environment").unwrap();
    let (mut sky, mut ground) = (0, 0);
    for y in 0..101 {
        for x in 0..101 {
            let Some(r) = reflected(x, y) else {
                assert_eq!(image.id_at(x, y), None, "({x}, {y})");
                continue;
            };
            let c = image.rgb_at(x, y);
            if image.id_at(x, y).is_none() {
                continue; // the silhouette's last sliver
            }
            // E(R) by the spec's equirect formula, restated here, sampled bilinear at level 0.
            let uv = [
                0.5 + r.x.atan2(-r.z) / TAU,
                r.y.clamp(-1.0, 1.0).acos() / PI,
            ];
            let want = sample_level(
                &env,
                ColorSpace::Srgb,
                Filter::Linear,
                [Address::Repeat, Address::ClampToEdge],
                uv,
            );
            let near_sun = r.normalize().dot(DVec3::from(SUN_DIRECTION)) > 5f64.to_radians().cos();
            if r.y > 0.05 && !near_sun {
                assert!(c[2] > c[0] + 0.1, "sky at ({x}, {y}): {c:?}");
                sky += 1;
            } else if r.y < -0.05 {
                assert!(c[0] > c[2] && c[0] < 0.3, "ground at ({x}, {y}): {c:?}");
                ground += 1;
            }
            // The hand-computed R and the reference's agree to rounding, except where a hair's
            // change of R crosses the horizon, the sun's edge or a texel: allow one texel's step.
            for k in 0..3 {
                assert!(
                    (c[k] - want[k]).abs() < 0.02 || r.y.abs() < 0.02,
                    "({x}, {y}) {c:?} {want:?}"
                );
            }
        }
    }
    // The upper half of the ball reflects the sky; below the middle row it is mostly ground.
    assert!(sky > 1500 && ground > 1000, "sky {sky}, ground {ground}");
    let top = image.rgb_at(50, 25);
    let bottom = image.rgb_at(50, 75);
    assert!(
        top[2] > top[0] && bottom[0] > bottom[2],
        "{top:?} {bottom:?}"
    );
}

/// The sphere-map projection in view space: the same ball reflects the same sky. The map is the
/// ball as an orthographic camera at +Z sees it, so with this (near-orthographic, narrow) view
/// the image is nearly the map itself.
#[test]
fn a_mirror_ball_with_the_sphere_map_shows_the_same_sky() {
    let equirect = linear(&mirror_ball(Projection::Equirect, "builtin:environment"));
    let sphere = linear(&mirror_ball(
        Projection::Sphere,
        "builtin:environment-sphere",
    ));
    let mut compared = 0;
    for y in 0..101 {
        for x in 0..101 {
            let Some(r) = reflected(x, y) else { continue };
            let near_sun = r.normalize().dot(DVec3::from(SUN_DIRECTION)) > 6f64.to_radians().cos();
            if sphere.id_at(x, y).is_none() || r.y.abs() < 0.05 || r.z < -0.5 || near_sun {
                continue; // the horizon, the sun's edge, and the rim where a sphere map is coarsest
            }
            let (a, b) = (equirect.rgb_at(x, y), sphere.rgb_at(x, y));
            for k in 0..3 {
                // Two maps of one sky at different resolutions: the sun's edge aside, a few
                // hundredths in linear light.
                assert!(
                    (a[k] - b[k]).abs() < 0.06 || (a[0] > 0.9),
                    "({x}, {y}) {a:?} {b:?}"
                );
            }
            compared += 1;
        }
    }
    assert!(compared > 3000, "{compared}");
    let top = sphere.rgb_at(50, 25);
    let bottom = sphere.rgb_at(50, 75);
    assert!(
        top[2] > top[0] && bottom[0] > bottom[2],
        "{top:?} {bottom:?}"
    );
}

#[test]
fn background_true_fills_the_background_from_the_environment() {
    let mut scene = Scene {
        image: Image {
            width: 64,
            height: 48,
            background: [1.0, 0.0, 0.0],
        },
        environment: Some(Environment {
            map: Texture::new("builtin:environment"),
            projection: Projection::Equirect,
            intensity: 0.5,
            background: true,
        }),
        ..Default::default()
    };
    let image = linear(&scene);
    let env = builtin("environment").unwrap();
    let tan = (22.5f64).to_radians().tan();
    for y in 0..48 {
        for x in 0..64 {
            // The camera ray by hand: default camera at +Z looking down −Z, fov 45°, aspect 4:3.
            let ndc_x = 2.0 * (f64::from(x) + 0.5) / 64.0 - 1.0;
            let ndc_y = 1.0 - 2.0 * (f64::from(y) + 0.5) / 48.0;
            let d = DVec3::new(ndc_x * tan * 64.0 / 48.0, ndc_y * tan, -1.0).normalize();
            let uv = [0.5 + d.x.atan2(-d.z) / TAU, d.y.acos() / PI];
            let e = sample_level(
                &env,
                ColorSpace::Srgb,
                Filter::Linear,
                [Address::Repeat, Address::ClampToEdge],
                uv,
            );
            let got = image.rgb_at(x, y);
            for k in 0..3 {
                // intensity · E, to rounding.
                assert!(
                    (got[k] - 0.5 * e[k]).abs() < 1e-9,
                    "({x}, {y}): {got:?} vs {e:?}"
                );
            }
        }
    }
    assert!(
        image.rgb_at(32, 0)[2] > image.rgb_at(32, 0)[0],
        "sky at the top"
    );
    assert!(
        image.rgb_at(32, 47)[0] > image.rgb_at(32, 47)[2],
        "ground at the bottom"
    );
    // background: false keeps image.background.
    scene.environment.as_mut().unwrap().background = false;
    assert_eq!(linear(&scene).rgb_at(5, 5), [1.0, 0.0, 0.0]);
}

/// Maps on every shape, from awkward angles, with singular parts (a sphere's poles seen end-on,
/// a grazing plane, zero uvs on triangles, a flattened object): no NaN, no Inf, anywhere.
#[test]
fn maps_never_make_a_nan() {
    let everything = Material {
        diffuse_map: Some(Texture::new("builtin:checker")),
        normal_map: Some(Texture::new("builtin:bricks-normal")),
        reflectivity: [0.5; 3],
        double_sided: true,
        ..Default::default()
    };
    let bumpy = Material {
        bump_map: Some(Texture {
            src: "builtin:bricks-height".into(),
            filter: Filter::Nearest,
            mipmaps: false,
        }),
        bump_scale: 40.0,
        ..everything.clone()
    };
    let mut objects = vec![];
    let meshes = [
        Mesh::Sphere {
            radius: 1.0,
            segments: 8,
            rings: 4,
        },
        plane(3.0),
        Mesh::Cube { size: 1.0 },
        Mesh::Torus {
            major: 1.0,
            minor: 0.4,
            segments: 8,
            rings: 4,
        },
        Mesh::Triangles(TriangleMesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            normals: None,
            uvs: None,
            indices: None,
        }),
    ];
    for (i, mesh) in meshes.iter().enumerate() {
        for (j, material) in [&everything, &bumpy].into_iter().enumerate() {
            let mut o = object(mesh.clone(), material.clone());
            o.transform.translate = [i as f64 * 2.5 - 5.0, j as f64 * 2.5 - 1.0, 0.0];
            o.transform.rotate_deg = [90.0 * j as f64, 0.0, 0.0];
            objects.push(o);
        }
    }
    let mut flat = object(meshes[0].clone(), everything.clone());
    flat.transform.scale = [1.0, 0.0, 1.0];
    objects.push(flat);
    for projection in [Projection::Equirect, Projection::Sphere] {
        let scene = Scene {
            image: Image {
                width: 120,
                height: 60,
                background: [0.0; 3],
            },
            camera: Camera {
                eye: [0.0, 8.0, 9.0],
                ..Default::default()
            },
            lights: vec![directional([0.0, -1.0, 0.0])],
            objects: objects.clone(),
            environment: Some(Environment {
                map: Texture::new("builtin:environment"),
                projection,
                intensity: 2.0,
                background: true,
            }),
            ..Default::default()
        };
        let image = linear(&scene);
        assert!(image.rgb.iter().flatten().all(|c| c.is_finite()));
        assert!(image.ids.iter().filter(|id| id.is_some()).count() > 500);
    }
}

/// Levels are consistent with the GPU's upload: a level's texel count is width × height.
#[test]
fn builtins_used_as_maps_are_consistent_levels() {
    for name in BUILTIN_TEXTURES {
        let l: Level = builtin(name).unwrap();
        assert_eq!(l.texels.len(), (l.width * l.height) as usize);
    }
}

fn png_of(level: &Level) -> Vec<u8> {
    use image::ImageEncoder;
    let bytes: Vec<u8> = level.texels.iter().flatten().copied().collect();
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(
            &bytes,
            level.width,
            level.height,
            image::ExtendedColorType::Rgba8,
        )
        .unwrap();
    png
}

fn base64(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

use crate::assets_support;
use assets_support::{QUAD_INDICES, QUAD_POSITIONS, QUAD_UVS};

/// A `.gltf` (JSON, everything in data URIs) of the 2×2 quad at y = 0 facing +Y, with a base
/// colour factor and texture and, if `normal_scale` is given, the bricks normal map at that
/// scale.
fn quad_gltf(base_color: [f64; 3], normal_scale: Option<f64>) -> String {
    let checker = png_of(builtin_ref("checker").unwrap());
    let normal = png_of(builtin_ref("bricks-normal").unwrap());
    let [r, g, b] = base_color;
    let mut material = serde_json::json!({
        "pbrMetallicRoughness": {"baseColorFactor": [r, g, b, 1], "baseColorTexture": {"index": 0}}
    });
    if let Some(scale) = normal_scale {
        material["normalTexture"] = serde_json::json!({"index": 1, "scale": scale});
    }
    let images = [("image/png", checker), ("image/png", normal)];
    let gltf = assets_support::quad_gltf(material, &images, serde_json::json!({}));
    String::from_utf8(gltf).expect("JSON is UTF-8")
}

fn gltf_object(gltf: &str, material: Material) -> Object {
    object(
        Mesh::Gltf(format!(
            "data:model/gltf+json;base64,{}",
            base64(gltf.as_bytes())
        )),
        material,
    )
}

/// glTF primitives are traced with their own materials: baseColorFactor is k_d, the base colour
/// texture the diffuse map and normalTexture the normal map, every other term the object's. The
/// same quad as inline triangles with those maps as data URIs renders the same.
#[test]
fn a_gltf_quad_renders_like_the_same_inline_triangles() {
    let lights = vec![directional([1.0, -0.6, 0.8])];
    let object_material = Material {
        ka: [0.3; 3],
        kd: [0.1, 0.1, 0.1], // replaced by the base colour
        ks: [0.4; 3],
        shininess: 12.0,
        ..Default::default()
    };
    let base_color = [0.9, 0.6, 0.3];
    let gltf = quad_gltf(base_color, Some(1.0));
    let mut scene = looking_down(
        96,
        2.0,
        vec![gltf_object(&gltf, object_material.clone())],
        lights,
    );
    let imported = linear(&scene);
    assert!(
        imported.ids.iter().all(|id| *id == Some(0)),
        "the quad fills the view"
    );

    let data_uri = |name: &str| {
        format!(
            "data:image/png;base64,{}",
            base64(&png_of(builtin_ref(name).unwrap()))
        )
    };
    let inline = Material {
        kd: base_color,
        diffuse_map: Some(Texture::new(data_uri("checker"))),
        normal_map: Some(Texture::new(data_uri("bricks-normal"))),
        ..object_material.clone()
    };
    let f64s = |p: [f32; 3]| p.map(f64::from);
    scene.objects[0] = object(
        Mesh::Triangles(TriangleMesh {
            positions: QUAD_POSITIONS.map(f64s).to_vec(),
            normals: Some(vec![[0.0, 1.0, 0.0]; 4]),
            uvs: Some(QUAD_UVS.map(|uv| uv.map(f64::from)).to_vec()),
            indices: Some(QUAD_INDICES.map(u32::from).to_vec()),
        }),
        inline,
    );
    let triangles = linear(&scene);
    // Same vertex data, the same MikkTSpace tangents and the same textures: the same image up
    // to the f32 rounding of the imported attributes (measured 1.2e-8).
    let d = max_difference(&imported, &triangles);
    assert!(d < 1e-6, "glTF vs inline triangles: {d}");

    // normalTexture.scale multiplies N_ts.xy: at 0 the map is flat.
    scene.objects[0] = gltf_object(&quad_gltf(base_color, Some(0.0)), object_material.clone());
    let flat = linear(&scene);
    scene.objects[0] = gltf_object(&quad_gltf(base_color, None), object_material);
    let none = linear(&scene);
    assert!(max_difference(&flat, &none) < 1e-12);
    // The negative control: at scale 1 the relief shows.
    assert!(max_difference(&imported, &none) > 0.05);
}

/// Timing, not a check: `cargo test --test it reference_maps::timing -- --ignored --nocapture`.
#[test]
#[ignore]
fn timing_512_maps() {
    let sphere = Mesh::Sphere {
        radius: 1.0,
        segments: 64,
        rings: 32,
    };
    let mut floor = object(
        plane(8.0),
        Material {
            diffuse_map: Some(Texture::new("builtin:bricks")),
            bump_map: Some(Texture::new("builtin:bricks-height")),
            ..Default::default()
        },
    );
    floor.transform.translate = [0.0, -1.0, 0.0];
    let lights = vec![
        directional([1.0, -1.0, -0.5]),
        directional([-1.0, -0.5, -1.0]),
    ];
    let base = Scene {
        image: Image {
            width: 512,
            height: 512,
            background: [0.0; 3],
        },
        camera: Camera {
            eye: [0.0, 1.5, 5.0],
            ..Default::default()
        },
        lights,
        ..Default::default()
    };
    let env = Environment {
        map: Texture::new("builtin:environment"),
        projection: Projection::Equirect,
        intensity: 1.0,
        background: true,
    };
    let cases: Vec<(&str, Scene)> = vec![
        ("plain sphere + plane", {
            let mut s = base.clone();
            s.objects = vec![
                object(sphere.clone(), Material::default()),
                object(plane(8.0), Material::default()),
            ];
            s.objects[1].transform.translate = [0.0, -1.0, 0.0];
            s
        }),
        ("diffuse + normal sphere, diffuse + bump plane", {
            let mut s = base.clone();
            s.objects = vec![
                object(
                    sphere.clone(),
                    Material {
                        diffuse_map: Some(Texture::new("builtin:checker")),
                        normal_map: Some(Texture::new("builtin:bricks-normal")),
                        ..Default::default()
                    },
                ),
                floor.clone(),
            ];
            s
        }),
        ("mirror sphere + mapped plane + environment background", {
            let mut s = base.clone();
            s.objects = vec![
                object(
                    sphere.clone(),
                    Material {
                        reflectivity: [0.9; 3],
                        kd: [0.05; 3],
                        ..Default::default()
                    },
                ),
                floor.clone(),
            ];
            s.environment = Some(env.clone());
            s
        }),
    ];
    let _ = linear(&cases[0].1); // warm the thread pool and the built-ins
    for (name, scene) in &cases {
        let start = std::time::Instant::now();
        let runs = 3;
        for _ in 0..runs {
            let _ = linear(scene);
        }
        println!(
            "{name}: {:.0} ms",
            start.elapsed().as_secs_f64() * 1000.0 / runs as f64
        );
    }
}
