//! The f64 ground truth against facts computed by hand, independently of its code.
//!
//! Scenes are built as Rust values (the JSON parser is tested on its own). Expected values are
//! derived here from the spec's equation; tolerances are stated beside each comparison.

use glam::DVec3;
use shadelab::color::{srgb_encode, to_unorm8};
use shadelab::reference::{self, LinearImage, ReferenceError};
use shadelab::scene::*;

/// f64 reference against a closed form: only rounding separates them.
const EXACT: f64 = 1e-9;

fn material(ka: f64, kd: Rgb, ks: Rgb, shininess: f64) -> Material {
    Material {
        ka: [ka; 3],
        kd,
        ks,
        shininess,
        ..Default::default()
    }
}

fn object(mesh: Mesh, material: Material) -> Object {
    Object {
        mesh,
        material: MaterialRef::Inline(material),
        transform: Transform::default(),
        shading: None,
    }
}

fn sphere(radius: f64) -> Mesh {
    Mesh::Sphere {
        radius,
        segments: 64,
        rings: 32,
    }
}

fn directional(direction: Vec3, diffuse: Rgb, specular: Rgb) -> Light {
    Light {
        diffuse,
        specular,
        kind: LightKind::Directional { direction },
    }
}

/// An odd-sized square image, so that the centre pixel's ray is exactly the view axis.
fn scene(size: u32, objects: Vec<Object>, lights: Vec<Light>) -> Scene {
    Scene {
        image: Image {
            width: size,
            height: size,
            background: [0.0; 3],
        },
        objects,
        lights,
        ..Default::default()
    }
}

fn linear(scene: &Scene) -> LinearImage {
    reference::render_linear(scene).expect("renders")
}

fn centre(img: &LinearImage) -> [f64; 3] {
    img.rgb_at(img.width / 2, img.height / 2)
}

fn srgb8(linear: f64) -> u8 {
    to_unorm8(srgb_encode(linear.clamp(0.0, 1.0)))
}

fn assert_close(got: [f64; 3], want: [f64; 3], tolerance: f64, what: &str) {
    for c in 0..3 {
        assert!(
            (got[c] - want[c]).abs() <= tolerance,
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

fn assert_all_finite(img: &LinearImage) {
    for (i, rgb) in img.rgb.iter().enumerate() {
        assert!(
            rgb.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)),
            "pixel {i}: {rgb:?}"
        );
    }
}

/// World x on the plane `depth` in front of a camera (default 45° fov, square image) that the
/// centre row's pixel `x` looks at: x_world = depth · ndc_x · tan(fov/2).
fn world_x_of_column(x: u32, width: u32, depth: f64) -> f64 {
    let ndc = 2.0 * (x as f64 + 0.5) / width as f64 - 1.0;
    depth * ndc * 22.5f64.to_radians().tan()
}

#[test]
fn head_on_directional_light_gives_ambient_plus_diffuse_plus_specular() {
    let (ka, kd, ks) = (0.2, [0.5, 0.3, 0.1], [0.2, 0.1, 0.05]);
    let (ld, ls) = ([0.8, 0.9, 1.0], [0.5, 0.5, 0.5]);
    let mut s = scene(
        65,
        vec![object(sphere(1.0), material(ka, kd, ks, 32.0))],
        vec![directional([0.0, 0.0, -1.0], ld, ls)],
    );
    s.ambient = [0.1, 0.2, 0.3];
    // n = l = v = r = +Z at the centre: every factor is 1.
    let want: [f64; 3] = std::array::from_fn(|c| ka * s.ambient[c] + kd[c] * ld[c] + ks[c] * ls[c]);
    let img = linear(&s);
    assert_close(centre(&img), want, EXACT, "centre");
    assert_eq!(img.id_at(32, 32), Some(0));
    assert_eq!(img.id_at(0, 0), None);
    let png = reference::render(&s).unwrap();
    assert_eq!(
        png.get_pixel(32, 32).0,
        [srgb8(want[0]), srgb8(want[1]), srgb8(want[2]), 255]
    );
    assert_eq!(png.get_pixel(0, 0).0, [0, 0, 0, 255]);
}

#[test]
fn point_light_attenuation_scales_diffuse() {
    let kd = [0.9, 0.6, 0.3];
    let attenuation = Attenuation {
        constant: 0.5,
        linear: 0.25,
        quadratic: 0.125,
    };
    let light = Light {
        diffuse: [1.0; 3],
        specular: [0.0; 3],
        kind: LightKind::Point {
            position: [0.0, 0.0, 3.0],
            attenuation,
        },
    };
    let mut s = scene(
        65,
        vec![object(sphere(1.0), material(0.0, kd, [0.0; 3], 32.0))],
        vec![light],
    );
    s.ambient = [0.0; 3];
    // Surface at z = 1, light at z = 3: d = 2, a·d² + b·d + c = 0.5 + 0.5 + 0.5 = 1.5.
    let img = linear(&s);
    assert_close(centre(&img), kd.map(|k| k / 1.5), EXACT, "attenuated");
    // Without attenuation the same pixel is kd itself: the factor is really applied.
    if let LightKind::Point { attenuation, .. } = &mut s.lights[0].kind {
        *attenuation = Attenuation::default();
    }
    assert_close(centre(&linear(&s)), kd, EXACT, "unattenuated");
}

/// A plane seen from straight above, lit by a spot light 2 above it pointing down.
fn spot_scene(exponent: f64) -> Scene {
    let light = Light {
        diffuse: [1.0; 3],
        specular: [1.0; 3],
        kind: LightKind::Spot {
            position: [0.0, 2.0, 0.0],
            direction: [0.0, -1.0, 0.0],
            cutoff_deg: 30.0,
            exponent,
            attenuation: Attenuation::default(),
        },
    };
    let mut s = scene(
        201,
        vec![object(
            Mesh::Plane {
                size: [20.0, 20.0],
                subdivisions: 1,
            },
            material(1.0, [0.8; 3], [0.0; 3], 32.0),
        )],
        vec![light],
    );
    s.camera = Camera {
        eye: [0.0, 5.0, 0.0],
        up: [0.0, 0.0, -1.0],
        ..Default::default()
    };
    s
}

#[test]
fn spot_light_cone_edge_and_exponent() {
    let width = 201;
    let row = width / 2;
    // Columns whose centre-row points lie just inside and just outside the 30° cone.
    let angle = |x: u32| world_x_of_column(x, width, 5.0).atan2(2.0).to_degrees();
    let inside = (row..width)
        .take_while(|&x| angle(x) < 30.0)
        .last()
        .unwrap();
    let outside = inside + 1;
    assert!(
        angle(inside) > 29.0 && angle(outside) < 31.0,
        "the edge is resolved"
    );

    for exponent in [0.0, 3.0] {
        let img = linear(&spot_scene(exponent));
        let ambient = 0.1;
        let x = world_x_of_column(inside, width, 5.0);
        let cos = 2.0 / (x * x + 4.0).sqrt(); // n·l = cos φ on a flat floor below the spot
        let want = ambient + 0.8 * cos * cos.powf(exponent);
        assert_close(img.rgb_at(inside, row), [want; 3], EXACT, "just inside");
        assert_close(
            img.rgb_at(outside, row),
            [ambient; 3],
            EXACT,
            "just outside: ambient only",
        );
        assert_close(
            img.rgb_at(row, row),
            [ambient + 0.8; 3],
            EXACT,
            "on the axis",
        );
    }
}

/// Sphere seen head-on, lit by a directional light 60° off the view axis.
fn specular_scene(model: SpecularModel, light_angle_deg: f64, shininess: f64) -> Scene {
    let a = light_angle_deg.to_radians();
    let mut s = scene(
        65,
        vec![object(
            sphere(1.0),
            material(0.0, [0.0; 3], [1.0; 3], shininess),
        )],
        vec![directional([-a.sin(), 0.0, -a.cos()], [1.0; 3], [1.0; 3])],
    );
    s.render.specular = model;
    s
}

#[test]
fn blinn_and_phong_differ_off_the_mirror_direction_and_agree_on_it() {
    let alpha = 8.0;
    // At the centre n = v = +Z; with l at θ from n: r·v = cos θ, n·h = cos(θ/2).
    let theta = 60f64.to_radians();
    let phong = centre(&linear(&specular_scene(SpecularModel::Phong, 60.0, alpha)))[0];
    let blinn = centre(&linear(&specular_scene(SpecularModel::Blinn, 60.0, alpha)))[0];
    assert!(
        (phong - theta.cos().powf(alpha)).abs() < EXACT,
        "phong {phong}"
    );
    assert!(
        (blinn - (theta / 2.0).cos().powf(alpha)).abs() < EXACT,
        "blinn {blinn}"
    );
    assert!(blinn - phong > 0.2);
    // l = v is the mirror direction of v about n: both are 1 there.
    let phong = linear(&specular_scene(SpecularModel::Phong, 0.0, alpha));
    let blinn = linear(&specular_scene(SpecularModel::Blinn, 0.0, alpha));
    assert_close(
        centre(&phong),
        [1.0; 3],
        EXACT,
        "phong at the mirror direction",
    );
    assert_close(
        centre(&blinn),
        [1.0; 3],
        EXACT,
        "blinn at the mirror direction",
    );
    // …and nowhere else do they coincide on this sphere: Blinn's lobe is wider.
    let wider = phong
        .rgb
        .iter()
        .zip(&blinn.rgb)
        .filter(|(p, b)| b[0] > p[0] + 1e-3)
        .count();
    let on_sphere = phong.ids.iter().filter(|id| id.is_some()).count();
    assert!(wider > on_sphere / 2, "{wider} of {on_sphere}");
}

#[test]
fn shininess_zero_is_full_specular_and_ten_thousand_a_pinpoint() {
    // Camera at z = 5 sees only n.z > 0.2 of the unit sphere, so n·l > 0 everywhere for l = +Z.
    let img = linear(&specular_scene(SpecularModel::Phong, 0.0, 0.0));
    let on_sphere: Vec<_> = (0..img.rgb.len())
        .filter(|&i| img.ids[i].is_some())
        .collect();
    assert!(on_sphere.len() > 300);
    for &i in &on_sphere {
        assert_close(img.rgb[i], [1.0; 3], EXACT, "α = 0 → factor 1");
    }
    let count_bright = |img: &LinearImage| img.rgb.iter().filter(|c| c[0] > 0.5).count();
    let sharp = linear(&specular_scene(SpecularModel::Phong, 0.0, 10_000.0));
    let broad = linear(&specular_scene(SpecularModel::Phong, 0.0, 10.0));
    assert_close(centre(&sharp), [1.0; 3], EXACT, "peak");
    // Off-centre by x on the sphere, r·v ≈ cos(2.25·x). cos^10000 > 0.5 needs 2.25·x < 0.012,
    // far inside the centre pixel (x ≈ 0.05 per pixel); cos^10 > 0.5 allows about 3 pixels.
    assert!(count_bright(&sharp) == 1, "{}", count_bright(&sharp));
    assert!(count_bright(&broad) > 20, "{}", count_bright(&broad));
    assert_all_finite(&sharp);
}

#[test]
fn linear_and_srgb_encodings() {
    let mut s = scene(9, vec![], vec![]);
    s.image.background = [0.5, 0.2, 0.0];
    let srgb = reference::render(&s).unwrap();
    // 0.5 → 0.7354 → 188; 0.2 → 0.4845 → 124 (sRGB); linear: 128 and 51.
    assert_eq!(srgb.get_pixel(4, 4).0, [188, 124, 0, 255]);
    s.render.encoding = Encoding::Linear;
    assert_eq!(
        reference::render(&s).unwrap().get_pixel(4, 4).0,
        [128, 51, 0, 255]
    );
    // Out-of-range colours clamp before encoding.
    s.image.background = [2.0, -1.0, 1.0];
    assert_eq!(
        reference::render(&s).unwrap().get_pixel(0, 0).0,
        [255, 0, 255, 255]
    );
}

#[test]
fn a_plane_seen_from_below_is_culled_unless_double_sided() {
    let mut m = material(1.0, [0.5; 3], [0.25; 3], 32.0);
    let light = directional([0.0, 1.0, 0.0], [1.0; 3], [1.0; 3]); // travels up: lights the bottom
    let mut s = scene(
        33,
        vec![object(
            Mesh::Plane {
                size: [10.0, 10.0],
                subdivisions: 1,
            },
            m.clone(),
        )],
        vec![light],
    );
    s.camera = Camera {
        eye: [0.0, -5.0, 0.0],
        up: [0.0, 0.0, 1.0],
        ..Default::default()
    };
    let culled = linear(&s);
    assert!(culled.ids.iter().all(Option::is_none), "back face culled");
    m.double_sided = true;
    s.objects[0].material = MaterialRef::Inline(m);
    let shown = linear(&s);
    assert!(
        shown.ids.iter().all(|id| *id == Some(0)),
        "double-sided plane fills the view"
    );
    // Flipped normal −Y faces the viewer and the light: ambient + diffuse + specular (r = v).
    assert_close(
        centre(&shown),
        [0.1 + 0.5 + 0.25; 3],
        EXACT,
        "lit from below",
    );
    // Seen from above, the same light is behind the surface: ambient only.
    s.camera = Camera {
        eye: [0.0, 5.0, 0.0],
        up: [0.0, 0.0, -1.0],
        ..Default::default()
    };
    assert_close(centre(&linear(&s)), [0.1; 3], EXACT, "unlit side");
}

#[test]
fn the_near_plane_cuts_a_sphere_open() {
    let lit = |double_sided| {
        let mut m = material(1.0, [0.5; 3], [0.0; 3], 32.0);
        m.double_sided = double_sided;
        let mut s = scene(
            101,
            vec![object(sphere(1.0), m)],
            vec![directional([0.0, 0.0, -1.0], [1.0; 3], [1.0; 3])],
        );
        s.camera.near = 4.2; // the front cap (depth 4 … 4.2, |x| < 0.6) is clipped
        s
    };
    let single = linear(&lit(false));
    let row = |img: &LinearImage| {
        (0..101)
            .map(|x| img.id_at(x, 50).is_some())
            .collect::<Vec<_>>()
    };
    // Background, the ring still in front of the near plane, the hole (the back is culled), ring.
    let runs = row(&single).windows(2).filter(|w| w[0] != w[1]).count();
    assert_eq!(runs, 4, "{:?}", row(&single));
    assert_eq!(single.id_at(50, 50), None);

    let double = linear(&lit(true));
    assert!(
        row(&double).iter().filter(|&&hit| hit).count()
            > row(&single).iter().filter(|&&h| h).count()
    );
    // The inside of the back at depth 6, normal turned to the viewer (+Z): facing the light.
    assert_eq!(double.id_at(50, 50), Some(0));
    assert_close(
        centre(&double),
        [0.1 + 0.5; 3],
        EXACT,
        "inside of the far half",
    );

    // Camera inside a sphere: only its back-facing inside is there to see.
    let mut inside = lit(false);
    inside.camera = Camera {
        eye: [0.0, 0.0, 0.5],
        ..Default::default()
    };
    assert!(linear(&inside).ids.iter().all(Option::is_none));
    inside.objects[0].material = lit(true).objects[0].material.clone();
    assert!(linear(&inside).ids.iter().all(|id| *id == Some(0)));

    // The far plane clips too.
    let mut far = lit(false);
    far.camera.near = 0.1;
    far.camera.far = 3.9;
    assert!(linear(&far).ids.iter().all(Option::is_none));
}

#[test]
fn the_torus_hole_shows_the_background() {
    let mut s = scene(
        101,
        vec![object(
            Mesh::Torus {
                major: 1.0,
                minor: 0.25,
                segments: 64,
                rings: 32,
            },
            material(1.0, [0.8; 3], [0.0; 3], 32.0),
        )],
        vec![directional([0.0, -1.0, 0.0], [1.0; 3], [1.0; 3])],
    );
    s.image.background = [0.0, 0.0, 1.0];
    s.camera = Camera {
        eye: [0.0, 5.0, 0.0],
        up: [0.0, 0.0, -1.0],
        ..Default::default()
    };
    let img = linear(&s);
    assert_eq!(img.id_at(50, 50), None);
    assert_close(centre(&img), [0.0, 0.0, 1.0], 0.0, "background in the hole");
    // The column looking at the top of the tube (x = 1 at depth 4.75) is on the torus, lit
    // almost head-on; columns inside the inner radius 0.75 are the hole.
    let tube_top = (50..101).min_by(|&a, &b| {
        let d = |x| (world_x_of_column(x, 101, 4.75) - 1.0).abs();
        d(a).total_cmp(&d(b))
    });
    let tube_top = tube_top.unwrap();
    assert_eq!(img.id_at(tube_top, 50), Some(0));
    assert!(
        img.rgb_at(tube_top, 50)[0] > 0.85,
        "{:?}",
        img.rgb_at(tube_top, 50)
    );
    let hole_edge = (50..101)
        .take_while(|&x| world_x_of_column(x, 101, 5.0) < 0.7)
        .last()
        .unwrap();
    assert!((50..=hole_edge).all(|x| img.id_at(x, 50).is_none()));
    assert_all_finite(&img);

    // Edge-on, the silhouette is the tube's outline: 2·(R + r) wide, 2r high, no holes.
    s.camera = Camera::default();
    let side = linear(&s);
    let covered = |y: u32| (0..101).filter(|&x| side.id_at(x, y).is_some()).count();
    assert!(
        covered(50) > 2 * covered(50 - 4) / 3,
        "the ring is solid across the middle rows"
    );
    assert_eq!(covered(50 - 12), 0, "nothing above the tube");
}

#[test]
fn rotated_scaled_shapes_use_inverse_transpose_normals() {
    // Ellipsoid: unit sphere scaled [1, 1, 0.25] then turned 45° about Y. At the centre pixel the
    // ray −Z through its centre; in object space along u = Ry(−45°)·(0,0,−1).
    let mut o = object(sphere(1.0), material(0.0, [1.0; 3], [0.0; 3], 32.0));
    o.transform = Transform {
        rotate_deg: [0.0, 45.0, 0.0],
        scale: [1.0, 1.0, 0.25],
        ..Default::default()
    };
    let s = scene(
        65,
        vec![o],
        vec![directional([0.0, 0.0, -1.0], [1.0; 3], [0.0; 3])],
    );
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let u = DVec3::new(h, 0.0, -h); // Ry(−45°) applied to (0, 0, −1)
                                    // The ray enters where it comes from: at −s·u, on x² + z²/0.25² = 1.
    let p = -u / (u.x * u.x + u.z * u.z / 0.0625).sqrt();
    let n_object = DVec3::new(p.x, 0.0, p.z / 0.0625); // ∇ of the implicit function
                                                       // Back to world: Ry(45°) maps object (x, z) to (x·c + z·s, −x·s + z·c) with c = s = h.
    let ry45 = |n: DVec3| DVec3::new(h * n.x + h * n.z, 0.0, -h * n.x + h * n.z);
    let want = ry45(n_object).normalize().z; // n·l with l = +Z, kd 1, no ambient
                                             // Negative control: the normal transformed by M (Ry·S) instead of M⁻ᵀ differs visibly.
    let wrong = ry45(n_object * DVec3::new(1.0, 1.0, 0.25)).normalize().z;
    assert!((want - wrong).abs() > 0.05, "{want} {wrong}");
    let mut s = s;
    s.ambient = [0.0; 3];
    assert_close(centre(&linear(&s)), [want; 3], EXACT, "ellipsoid normal");

    // Cube turned 45° about Y: both faces beside the centre edge tilt 45° from the light.
    let mut cube = object(
        Mesh::Cube { size: 1.0 },
        material(0.0, [1.0; 3], [0.0; 3], 32.0),
    );
    cube.transform.rotate_deg = [0.0, 45.0, 0.0];
    let mut s = scene(
        65,
        vec![cube],
        vec![directional([0.0, 0.0, -1.0], [1.0; 3], [0.0; 3])],
    );
    s.ambient = [0.0; 3];
    let img = linear(&s);
    for x in [28, 36] {
        assert_close(img.rgb_at(x, 32), [h; 3], EXACT, "cube face at 45°");
    }
}

#[test]
fn singular_scenes_stay_finite_and_sane() {
    // A point light on the sphere's surface, purely quadratic falloff (c = 0): d → 0.
    let light = Light {
        diffuse: [1.0; 3],
        specular: [1.0; 3],
        kind: LightKind::Point {
            position: [0.0, 0.0, 1.0],
            attenuation: Attenuation {
                constant: 0.0,
                linear: 0.0,
                quadratic: 1.0,
            },
        },
    };
    let s = scene(
        65,
        vec![object(sphere(1.0), Material::default())],
        vec![light.clone()],
    );
    let img = linear(&s);
    assert_all_finite(&img);
    assert_close(
        centre(&img),
        [1.0; 3],
        0.0,
        "the light's own spot saturates",
    );
    // Far round the sphere the light is behind the surface: ambient k_a·L_a only.
    let rim = (0..65).find(|&x| img.id_at(x, 32).is_some()).unwrap();
    assert_close(img.rgb_at(rim, 32), [0.1; 3], EXACT, "rim: ambient");

    // Zero scale (whole or one axis), degenerate triangles, zero normals, and every light type
    // placed on surfaces: nothing may panic or produce NaN/Inf.
    let mut flat = object(sphere(1.0), Material::default());
    flat.transform.scale = [1.0, 0.0, 1.0];
    let mut gone = object(
        Mesh::Torus {
            major: 1.0,
            minor: 0.3,
            segments: 8,
            rings: 8,
        },
        Material::default(),
    );
    gone.transform.scale = [0.0; 3];
    let collinear = object(
        Mesh::Triangles(TriangleMesh {
            positions: vec![
                [0.0; 3],
                [1.0, 1.0, 1.0],
                [2.0, 2.0, 2.0],
                [0.0; 3],
                [0.0; 3],
                [0.0; 3],
            ],
            normals: None,
            uvs: None,
            indices: None,
        }),
        Material::default(),
    );
    let s = scene(33, vec![flat, gone, collinear], vec![light.clone()]);
    let img = linear(&s);
    assert!(
        img.ids.iter().all(Option::is_none),
        "zero-scale objects and degenerate triangles are invisible"
    );
    assert_all_finite(&img);

    let spot = Light {
        diffuse: [1.0; 3],
        specular: [1.0; 3],
        kind: LightKind::Spot {
            position: [0.0, 0.0, 1.0],
            direction: [0.0, 0.0, -1.0],
            cutoff_deg: 90.0,
            exponent: 10_000.0,
            attenuation: Attenuation {
                constant: 0.0,
                linear: 1.0,
                quadratic: 0.0,
            },
        },
    };
    let mut everything = scene(
        65,
        vec![
            object(
                sphere(1.0),
                Material {
                    shininess: 10_000.0,
                    double_sided: true,
                    ..Default::default()
                },
            ),
            object(
                Mesh::Cube { size: 0.5 },
                Material {
                    shininess: 0.0,
                    ..Default::default()
                },
            ),
            object(
                Mesh::Torus {
                    major: 0.5,
                    minor: 0.5,
                    segments: 8,
                    rings: 8,
                },
                Material::default(),
            ),
            object(
                Mesh::Plane {
                    size: [10.0, 10.0],
                    subdivisions: 1,
                },
                Material::default(),
            ),
        ],
        vec![
            light,
            spot,
            directional([0.0, 0.0, -1.0], [1.0; 3], [1.0; 3]),
        ],
    );
    for model in [SpecularModel::Phong, SpecularModel::Blinn] {
        everything.render.specular = model;
        for eye in [
            [0.0, 0.0, 5.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.3, 0.2, 0.99],
        ] {
            everything.camera.eye = eye;
            assert_all_finite(&linear(&everything));
        }
    }
}

/// A unit quad in the XZ plane facing +Y as two triangles, with the given vertex normals.
fn quad(normals: Option<Vec<Vec3>>) -> Mesh {
    Mesh::Triangles(TriangleMesh {
        positions: vec![
            [-1.0, 0.0, -1.0],
            [-1.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 0.0, -1.0],
        ],
        normals,
        uvs: None,
        indices: Some(vec![0, 1, 2, 0, 2, 3]),
    })
}

#[test]
fn a_triangle_quad_renders_like_the_plane_it_matches() {
    let m = material(1.0, [0.7, 0.5, 0.3], [0.4; 3], 20.0);
    let light = Light {
        diffuse: [1.0; 3],
        specular: [1.0; 3],
        kind: LightKind::Point {
            position: [0.3, 1.0, 0.8],
            attenuation: Attenuation::default(),
        },
    };
    let build = |mesh: Mesh| {
        let mut o = object(mesh, m.clone());
        o.transform.rotate_deg = [60.0, 10.0, 0.0];
        let mut s = scene(64, vec![o], vec![light.clone()]);
        s.camera.eye = [0.5, 1.0, 4.0];
        s
    };
    let plane = linear(&build(Mesh::Plane {
        size: [2.0, 2.0],
        subdivisions: 1,
    }));
    let computed = linear(&build(quad(None))); // area-weighted normals: +Y
    let zero = linear(&build(quad(Some(vec![[0.0; 3]; 4])))); // zero normals → face normal
    let away = reference::silhouette_mask(&plane.ids, 64, 64, 1);
    let mut compared = 0;
    // Skip the silhouette itself: the two meshes' edges need not agree to the pixel.
    for i in (0..plane.rgb.len()).filter(|&i| away[i]) {
        assert_eq!(plane.ids[i], computed.ids[i]);
        assert_eq!(plane.ids[i], zero.ids[i]);
        if plane.ids[i].is_some() {
            assert_close(computed.rgb[i], plane.rgb[i], EXACT, "computed normals");
            assert_close(zero.rgb[i], plane.rgb[i], EXACT, "zero normals");
            compared += 1;
        }
    }
    assert!(compared > 1000, "{compared}");
    // Tilted vertex normals really are interpolated (negative control for the comparison).
    let tilted = linear(&build(quad(Some(vec![[0.5, 1.0, 0.0]; 4]))));
    assert!(
        (0..plane.rgb.len()).any(|i| away[i] && (tilted.rgb[i][0] - plane.rgb[i][0]).abs() > 0.01)
    );
}

#[test]
fn shading_method_does_not_change_the_ground_truth() {
    let mut s = specular_scene(SpecularModel::Phong, 30.0, 16.0);
    let phong = linear(&s);
    for method in Shading::ALL {
        s.objects[0].shading = Some(method.into());
        s.render.shading = method.into();
        assert_eq!(linear(&s), phong, "{method:?}");
    }
}

#[test]
fn msaa_averages_linear_samples_then_encodes() {
    // A grey (linear 0.5, encoded 0.7354 → 188) tilted quad on black: an edge pixel holding k of
    // its 4 samples is the encoding of k/4 of the *linear* grey (the contract's rule):
    // sRGB(0.125) = 99, sRGB(0.25) = 137, sRGB(0.375) = 165. Averaging the encoded values
    // instead (what an 8-bit target would do) gives 47, 94, 141.
    let mut quad = object(
        Mesh::Plane {
            size: [2.0, 2.0],
            subdivisions: 1,
        },
        material(1.0, [0.0; 3], [0.0; 3], 32.0),
    );
    // 7° off the axes: the rotated-grid samples project onto the edge normals almost evenly.
    quad.transform.rotate_deg = [90.0, 0.0, 7.0];
    let mut s = scene(64, vec![quad], vec![]);
    s.ambient = [0.5; 3];
    let single = reference::render(&s).unwrap();
    s.render.msaa = 4;
    let multi = reference::render(&s).unwrap();
    let grey = 0.5;
    let level: [u8; 5] = std::array::from_fn(|k| to_unorm8(srgb_encode(grey * k as f64 / 4.0)));
    assert_eq!(level, [0, 99, 137, 165, 188]);
    let encoded_average: [u8; 5] =
        std::array::from_fn(|k| to_unorm8(srgb_encode(grey) * k as f64 / 4.0));
    assert_eq!(encoded_average, [0, 47, 94, 141, 188]);
    assert!(
        multi
            .pixels()
            .all(|p| !encoded_average[1..4].contains(&p.0[0])),
        "a pixel holds an average of encoded samples"
    );
    let mut counts = [0usize; 5];
    for (a, b) in single.pixels().zip(multi.pixels()) {
        let k = level.iter().position(|&v| v == b.0[0]);
        let k = k.unwrap_or_else(|| panic!("msaa value {} is not k/4 of {grey}", b.0[0]));
        counts[k] += 1;
        assert_eq!(b.0[3], 255);
        // The quad is convex: 4 covered samples enclose a covered centre, and vice versa.
        assert!(
            !(k == 4 && a.0[0] == 0 || k == 0 && a.0[0] == 188),
            "{a:?} → {b:?}"
        );
    }
    assert!(
        counts[1] > 0 && counts[2] > 0 && counts[3] > 0,
        "{counts:?}"
    );
    assert!(counts[0] > 1000 && counts[4] > 500, "{counts:?}");
}

#[test]
fn row_zero_is_the_top_and_x_grows_right() {
    let mut up = object(sphere(0.4), Material::default());
    up.transform.translate = [0.0, 1.2, 0.0];
    let mut right = object(Mesh::Cube { size: 0.6 }, Material::default());
    right.transform.translate = [1.2, 0.0, 0.0];
    let img = linear(&scene(33, vec![up, right], vec![]));
    // y = 1.2 at depth 5 is ndc 0.58 up, row (1 − 0.58)·16.5 ≈ 7; x = 1.2 is column 26.
    assert_eq!(img.id_at(16, 7), Some(0));
    assert_eq!(img.id_at(16, 33 - 1 - 7), None);
    assert_eq!(img.id_at(26, 16), Some(1));
    assert_eq!(img.id_at(33 - 1 - 26, 16), None);
}

#[test]
fn silhouette_mask_marks_pixels_near_id_changes() {
    let (w, h) = (6u32, 5u32);
    let mut ids = vec![None; 30];
    ids[2 * 6 + 2] = Some(7); // a one-pixel object at (2, 2)
    let mask = reference::silhouette_mask(&ids, w, h, 1);
    for y in 0..h as usize {
        for x in 0..w as usize {
            let near = x.abs_diff(2) <= 1 && y.abs_diff(2) <= 1;
            assert_eq!(mask[y * 6 + x], !near, "({x}, {y})");
        }
    }
    let wide = reference::silhouette_mask(&ids, w, h, 2);
    assert_eq!(
        wide.iter().filter(|&&a| a).count(),
        5,
        "only column 5 is 3 away"
    );
    assert!(reference::silhouette_mask(&ids, w, h, 0).iter().all(|&a| a));
    assert!(
        reference::silhouette_mask(&ids, 5, 5, 1)
            .iter()
            .all(|&a| !a),
        "size mismatch"
    );
    // Two objects meeting: the boundary is a silhouette even with no background.
    let halves: Vec<_> = (0..30).map(|i| Some(u32::from(i % 6 >= 3))).collect();
    let mask = reference::silhouette_mask(&halves, w, h, 1);
    assert!((0..30).all(|i| mask[i] != (2..=3).contains(&(i % 6))));
}

#[test]
fn unsupported_features_are_named() {
    let mut s = scene(8, vec![object(sphere(1.0), Material::default())], vec![]);
    let tex = Texture {
        src: "builtin:checker".into(),
        filter: Filter::Linear,
        mipmaps: true,
    };
    s.environment = Some(Environment {
        map: tex.clone(),
        projection: Projection::Equirect,
        intensity: 1.0,
        background: false,
    });
    assert!(
        reference::render(&s).is_ok(),
        "an environment nothing reflects is fine"
    );
    // Reflections and maps are rendered (tests/it/reference_maps.rs checks how).
    s.objects[0].material = MaterialRef::Inline(Material {
        reflectivity: [0.5; 3],
        bump_map: Some(tex.clone()),
        ..Default::default()
    });
    assert!(reference::render(&s).is_ok());
    // A texture that cannot be loaded is an error at its path.
    s.objects[0].material = MaterialRef::Inline(Material {
        diffuse_map: Some(Texture::new("asset:notuploaded")),
        ..Default::default()
    });
    let Err(ReferenceError::Assets(errors)) = reference::render(&s) else {
        panic!()
    };
    assert_eq!(errors[0].path, "objects[0].material.diffuse_map");
    // A glTF asset that cannot be had is an error at its mesh's path.
    s.objects[0] = object(Mesh::Gltf("asset:notuploaded".into()), Material::default());
    let Err(ReferenceError::Assets(errors)) = reference::render(&s) else {
        panic!()
    };
    assert_eq!(errors[0].path, "objects[0].mesh.gltf");
}

/// Timing, not a check: `cargo test --release --test it reference::timing -- --ignored --nocapture`.
#[test]
#[ignore]
fn timing_512_sphere_plane_four_lights() {
    let mut floor = object(
        Mesh::Plane {
            size: [10.0, 10.0],
            subdivisions: 1,
        },
        Material::default(),
    );
    floor.transform.translate = [0.0, -1.0, 0.0];
    let lights = vec![
        directional([-1.0, -1.0, -1.0], [0.5; 3], [0.5; 3]),
        Light {
            diffuse: [0.5; 3],
            specular: [0.5; 3],
            kind: LightKind::Point {
                position: [2.0, 2.0, 3.0],
                attenuation: Attenuation::default(),
            },
        },
        Light {
            diffuse: [0.3; 3],
            specular: [0.3; 3],
            kind: LightKind::Point {
                position: [-2.0, 1.0, 2.0],
                attenuation: Attenuation {
                    constant: 1.0,
                    linear: 0.1,
                    quadratic: 0.01,
                },
            },
        },
        Light {
            diffuse: [1.0; 3],
            specular: [1.0; 3],
            kind: LightKind::Spot {
                position: [0.0, 4.0, 0.0],
                direction: [0.0, -1.0, 0.0],
                cutoff_deg: 25.0,
                exponent: 2.0,
                attenuation: Attenuation::default(),
            },
        },
    ];
    let mut s = scene(
        512,
        vec![object(sphere(1.0), Material::default()), floor],
        lights,
    );
    s.camera.eye = [0.0, 1.5, 5.0];
    let _ = reference::render(&s).unwrap(); // warm the thread pool
    let time = |s: &Scene, what: &str| {
        let start = std::time::Instant::now();
        let img = reference::render(s).unwrap();
        eprintln!("{what}: {:.1} ms", start.elapsed().as_secs_f64() * 1e3);
        assert_eq!(img.dimensions(), (512, 512));
    };
    time(&s, "512² sphere + plane + 4 lights, msaa 1");
    s.render.msaa = 4;
    time(&s, "512² sphere + plane + 4 lights, msaa 4");
    s.render.msaa = 1;

    // The analytic sphere replaced by a 100 352-triangle tessellation (BVH build included).
    let data = shadelab::mesh::sphere(1.0, 224, 224);
    let to_f64 = |p: &[f32; 3]| p.map(f64::from);
    s.objects[0].mesh = Mesh::Triangles(TriangleMesh {
        positions: data.positions.iter().map(to_f64).collect(),
        normals: Some(data.normals.iter().map(to_f64).collect()),
        uvs: None,
        indices: Some(data.indices.clone()),
    });
    time(
        &s,
        &format!(
            "512² {}-triangle mesh + plane + 4 lights",
            data.triangle_count()
        ),
    );
    s.objects[0].mesh = Mesh::Torus {
        major: 1.0,
        minor: 0.4,
        segments: 64,
        rings: 32,
    };
    time(&s, "512² torus + plane + 4 lights");
}
#[test]
fn exact_shapes_agree_with_fine_tessellations_through_the_bvh() {
    // Two independent paths to one picture: the analytic intersection (quadratic, slabs, the
    // quartic's root isolation) and Möller–Trumbore over a BVH of crate::mesh's tessellation
    // with its analytic vertex normals. They differ by the tessellation only: positions within
    // R(1 − cos(π/segments)) ≈ 1e-4, normals within ~1e-4 rad; lit with α = 32 that is well
    // under 3e-3 (one 8-bit unit is 3.9e-3). Silhouettes (radius 2) are excluded.
    let shapes = [
        Mesh::Sphere {
            radius: 1.0,
            segments: 256,
            rings: 128,
        },
        Mesh::Torus {
            major: 1.0,
            minor: 0.4,
            segments: 256,
            rings: 128,
        },
        Mesh::Cube { size: 1.5 },
    ];
    for shape in shapes {
        let light = Light {
            diffuse: [0.8; 3],
            specular: [1.0; 3],
            kind: LightKind::Point {
                position: [2.0, 3.0, 4.0],
                attenuation: Attenuation::default(),
            },
        };
        let m = material(1.0, [0.7; 3], [0.5; 3], 32.0);
        let mut exact = scene(96, vec![object(shape.clone(), m)], vec![light]);
        exact.objects[0].transform.rotate_deg = [35.0, 20.0, 0.0];
        exact.camera.eye = [0.0, 0.5, 4.0];
        let data = shadelab::mesh::build(&shape).unwrap();
        let to_f64 = |p: &[f32; 3]| p.map(f64::from);
        let mut tessellated = exact.clone();
        tessellated.objects[0].mesh = Mesh::Triangles(TriangleMesh {
            positions: data.positions.iter().map(to_f64).collect(),
            normals: Some(data.normals.iter().map(to_f64).collect()),
            uvs: None,
            indices: Some(data.indices.clone()),
        });
        let (a, b) = (linear(&exact), linear(&tessellated));
        let away = reference::silhouette_mask(&a.ids, 96, 96, 2);
        let mut worst = 0.0f64;
        let mut compared = 0;
        for i in (0..a.rgb.len()).filter(|&i| away[i]) {
            assert_eq!(
                a.ids[i], b.ids[i],
                "{shape:?}: pixel {i} away from the silhouette"
            );
            if a.ids[i].is_some() {
                compared += 1;
                for c in 0..3 {
                    worst = worst.max((a.rgb[i][c] - b.rgb[i][c]).abs());
                }
            }
        }
        eprintln!("{shape:?}: {compared} pixels, worst {worst:.2e}");
        assert!(compared > 1500, "{shape:?}: {compared}");
        assert!(worst < 3e-3, "{shape:?}: worst {worst}");
    }
}
