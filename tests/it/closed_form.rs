//! Closed-form checks of what the GPU path and the f64 reference share, so that an error there
//! would cancel in every GPU-vs-reference comparison (issue 10, item 9): the object transform and
//! its normal matrix, the built-in meshes' tangent frames, and the mip chain.
//!
//! Every expected value is computed here: rotation matrices written out from the right-hand rule,
//! points and normals turned by hand, the surfaces' partial derivatives, the sRGB curve of
//! IEC 61966-2-1 and a 2×2 box filter. Nothing expected comes from the code under test. Each
//! comparator has a negative control, a deliberately wrong input that must fail it, and each
//! bound stands just above what was measured (the measured value beside it).

use shadelab::gpu::uniforms::object_uniform;
use shadelab::mesh::gltf::{import, GltfLimits};
use shadelab::mesh::{self, MeshData};
use shadelab::reference::maps;
use shadelab::scene::{self, Scene, Transform};
use shadelab::texture::{mip_chain, ColorSpace, Level};
use std::f64::consts::{PI, TAU};

type V3 = [f64; 3];
/// A 3×3 matrix as rows: `m[row][column]`, acting on column vectors.
type M3 = [[f64; 3]; 3];

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scaled(a: V3, s: f64) -> V3 {
    a.map(|x| x * s)
}
fn length(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn normalize(a: V3) -> V3 {
    scaled(a, 1.0 / length(a))
}
fn f64x3(a: [f32; 3]) -> V3 {
    a.map(f64::from)
}
fn xyz(t: [f32; 4]) -> V3 {
    [t[0], t[1], t[2]].map(f64::from)
}

/// The angle between two directions, in radians: 0 when they agree, π when opposite (so a
/// normal pointing the wrong way fails as badly as possible).
fn angle(a: V3, b: V3) -> f64 {
    length(cross(a, b)).atan2(dot(a, b))
}

// ---------------------------------------------------------------------------------------------
// Transforms

fn mat_mul(a: M3, b: M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}
fn apply(m: M3, v: V3) -> V3 {
    std::array::from_fn(|i| dot(m[i], v))
}

/// Right-handed rotations by `deg` degrees, written out: about X turns +Y toward +Z, about Y
/// turns +Z toward +X, about Z turns +X toward +Y.
fn rot_x(deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}
fn rot_y(deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}
fn rot_z(deg: f64) -> M3 {
    let (s, c) = deg.to_radians().sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}
fn diag(s: V3) -> M3 {
    [[s[0], 0.0, 0.0], [0.0, s[1], 0.0], [0.0, 0.0, s[2]]]
}

/// The spec's linear part, Rz · Ry · Rx · S (rotate about X first).
fn spec_linear(t: &Transform) -> M3 {
    let [x, y, z] = t.rotate_deg;
    mat_mul(
        rot_z(z),
        mat_mul(rot_y(y), mat_mul(rot_x(x), diag(t.scale))),
    )
}

/// A plausible bug for the negative controls: the rotations composed the other way round
/// (Rx · Ry · Rz · S, rotate about Z first).
fn wrong_order_linear(t: &Transform) -> M3 {
    let [x, y, z] = t.rotate_deg;
    mat_mul(
        rot_x(x),
        mat_mul(rot_y(y), mat_mul(rot_z(z), diag(t.scale))),
    )
}

fn transform(translate: V3, rotate_deg: V3, scale: V3) -> Transform {
    Transform {
        translate,
        rotate_deg,
        scale,
    }
}

/// What a transform does, as the renderers see it: a point's image and a normal's image (not
/// normalised).
struct Mapping {
    point: Box<dyn Fn(V3) -> V3>,
    normal: Box<dyn Fn(V3) -> V3>,
}

/// The project's f64 matrices (`Transform::matrix`, `Transform::normal_matrix`), which the
/// reference traces with.
fn project_f64(t: &Transform) -> Mapping {
    let m = t.matrix();
    let n = t.normal_matrix();
    Mapping {
        point: Box::new(move |p| m.transform_point3(p.into()).into()),
        normal: Box::new(move |v| (n * glam::DVec3::from(v)).into()),
    }
}

/// The GPU's object block (`gpu::uniforms::object_uniform`): the f32 column-major model matrix
/// and normal matrix that `shaders/phong.wgsl` multiplies with, read back here column by column.
fn project_gpu(t: &Transform) -> Mapping {
    let s = scene_with_transform(t);
    let u = object_uniform(&s.objects[0], s.material_of(&s.objects[0]), 1.0);
    gpu_mapping(u.model, u.normal_matrix)
}

fn gpu_mapping(model: [[f32; 4]; 4], normal: [[f32; 4]; 3]) -> Mapping {
    let column = |c: [f32; 4]| [c[0], c[1], c[2]].map(f64::from);
    Mapping {
        point: Box::new(move |p| {
            let mut out = column(model[3]);
            for (k, &x) in p.iter().enumerate() {
                out = add(out, scaled(column(model[k]), x));
            }
            out
        }),
        normal: Box::new(move |v| {
            let mut out = [0.0; 3];
            for (k, &x) in v.iter().enumerate() {
                out = add(out, scaled(column(normal[k]), x));
            }
            out
        }),
    }
}

/// A one-object scene whose transform is `t`, through the scene parser (so the JSON route to
/// the matrices is the one tested).
fn scene_with_transform(t: &Transform) -> Scene {
    let json = serde_json::json!({
        "lights": [{"type": "point", "position": [2, 2, 3]}],
        "objects": [{"mesh": {"sphere": {}}, "transform": {
            "translate": t.translate, "rotate_deg": t.rotate_deg, "scale": t.scale}}]
    });
    let s = scene::parse_value(&json).expect("a valid scene");
    assert_eq!(s.objects[0].transform, *t, "the parser keeps the transform");
    s
}

/// Largest component error of `mapping.point` against `expected` over `points`.
fn point_error(mapping: &Mapping, cases: &[(V3, V3)], bound: f64) -> Result<f64, String> {
    let mut worst: f64 = 0.0;
    for &(p, want) in cases {
        let got = (mapping.point)(p);
        let e = sub(got, want).iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if !(e <= bound) {
            return Err(format!(
                "point {p:?} → {got:?}, expected {want:?} (error {e:e})"
            ));
        }
        worst = worst.max(e);
    }
    Ok(worst)
}

/// Largest angle between `mapping.normal` and the expected direction over `normals`.
fn normal_error(mapping: &Mapping, cases: &[(V3, V3)], bound: f64) -> Result<f64, String> {
    let mut worst: f64 = 0.0;
    for &(n, want) in cases {
        let got = (mapping.normal)(n);
        let e = angle(got, want);
        if !(e <= bound) {
            return Err(format!(
                "normal {n:?} → {got:?}, expected the direction {want:?} ({e:e} rad off)"
            ));
        }
        worst = worst.max(e);
    }
    Ok(worst)
}

/// Quarter turns against the literals: the only error is cos 90° = 6.1e-17 instead of 0, and
/// rounding in the products. The GPU's f32 copies hold the same values (every entry is 0, ±1,
/// a scale factor, a translation or cos 90°, all close to their f32 roundings), and measure the
/// same (worst for both: points 4.4e-16, normals 7.9e-17 rad).
const QUARTER_POINT: f64 = 1e-15;
const QUARTER_ANGLE: f64 = 2e-16;

/// The hand computation. With S = diag(2, 0.5, 3), T = (1, 2, 3), the point p = (1, 1, 1) and the
/// plane x + y = 0 (normal n = (1, 1, 0)):
///
/// - S p = (2, 0.5, 3). A normal goes through M⁻ᵀ = R S⁻¹ (R is orthonormal, so R⁻ᵀ = R), and
///   S⁻¹ n = (0.5, 2, 0) ∝ (1, 4, 0).
/// - Turning by 90°: Rx (x, y, z) = (x, −z, y); Ry (x, y, z) = (z, y, −x); Rz (x, y, z) = (−y, x, z).
///
/// Each case: the rotation, then p's image and n's image direction worked out by those rules.
fn hand_cases() -> Vec<(V3, V3, V3)> {
    vec![
        // No turn: p → (2, 0.5, 3) + T; n → (1, 4, 0).
        ([0.0, 0.0, 0.0], [3.0, 2.5, 6.0], [1.0, 4.0, 0.0]),
        // Rx: (2, 0.5, 3) → (2, −3, 0.5), + T = (3, −1, 3.5); (1, 4, 0) → (1, 0, 4).
        ([90.0, 0.0, 0.0], [3.0, -1.0, 3.5], [1.0, 0.0, 4.0]),
        // Ry: (2, 0.5, 3) → (3, 0.5, −2), + T = (4, 2.5, 1); (1, 4, 0) → (0, 4, −1).
        ([0.0, 90.0, 0.0], [4.0, 2.5, 1.0], [0.0, 4.0, -1.0]),
        // Rz: (2, 0.5, 3) → (−0.5, 2, 3), + T = (0.5, 4, 6); (1, 4, 0) → (−4, 1, 0).
        ([0.0, 0.0, 90.0], [0.5, 4.0, 6.0], [-4.0, 1.0, 0.0]),
        // Rx then Ry: (2, −3, 0.5) → (0.5, −3, −2), + T = (1.5, −1, 1); (1, 0, 4) → (4, 0, −1).
        ([90.0, 90.0, 0.0], [1.5, -1.0, 1.0], [4.0, 0.0, -1.0]),
        // Rx then Rz: (2, −3, 0.5) → (3, 2, 0.5), + T = (4, 4, 3.5); (1, 0, 4) → (0, 1, 4).
        ([90.0, 0.0, 90.0], [4.0, 4.0, 3.5], [0.0, 1.0, 4.0]),
        // Ry then Rz: (3, 0.5, −2) → (−0.5, 3, −2), + T = (0.5, 5, 1); (0, 4, −1) → (−4, 0, −1).
        ([0.0, 90.0, 90.0], [0.5, 5.0, 1.0], [-4.0, 0.0, -1.0]),
        // All three: (0.5, −3, −2) → (3, 0.5, −2), + T = (4, 2.5, 1); (4, 0, −1) → (0, 4, −1).
        ([90.0, 90.0, 90.0], [4.0, 2.5, 1.0], [0.0, 4.0, -1.0]),
    ]
}

const HAND_SCALE: V3 = [2.0, 0.5, 3.0];
const HAND_TRANSLATE: V3 = [1.0, 2.0, 3.0];
const HAND_POINT: V3 = [1.0, 1.0, 1.0];
const HAND_NORMAL: V3 = [1.0, 1.0, 0.0];

#[test]
fn quarter_turns_with_non_uniform_scale_match_the_hand_computation() {
    // The brief's own example first: rotate_deg [90, 0, 0] maps (0, 1, 0) to (0, 0, 1), and
    // (0, 0, 1) to (0, −1, 0).
    let rx = transform([0.0; 3], [90.0, 0.0, 0.0], [1.0; 3]);
    let axes = [
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [0.0, -1.0, 0.0]),
    ];
    point_error(&project_f64(&rx), &axes, QUARTER_POINT).unwrap();
    point_error(&project_gpu(&rx), &axes, QUARTER_POINT).unwrap();

    let (mut worst_f64, mut worst_f32) = ([0.0f64; 2], [0.0f64; 2]);
    for (rotate, image, normal) in hand_cases() {
        let t = transform(HAND_TRANSLATE, rotate, HAND_SCALE);
        let points = [(HAND_POINT, image)];
        let normals = [(HAND_NORMAL, normal)];
        let what = |e: String| format!("rotate_deg {rotate:?}: {e}");
        for (mapping, worst) in [
            (project_f64(&t), &mut worst_f64),
            (project_gpu(&t), &mut worst_f32),
        ] {
            let e = point_error(&mapping, &points, QUARTER_POINT)
                .unwrap_or_else(|e| panic!("{}", what(e)));
            worst[0] = worst[0].max(e);
            let e = normal_error(&mapping, &normals, QUARTER_ANGLE)
                .unwrap_or_else(|e| panic!("{}", what(e)));
            worst[1] = worst[1].max(e);
        }

        // Negative controls on the same comparators. The rotations composed the other way round
        // move the point (every case that turns about two axes or more)...
        let turns = rotate.iter().filter(|&&d| d != 0.0).count();
        let wrong = spec_mapping(wrong_order_linear(&t), HAND_TRANSLATE);
        if turns >= 2 {
            assert!(
                point_error(&wrong, &points, QUARTER_POINT).is_err(),
                "{rotate:?}: the wrong order passed"
            );
        }
        // ...and a normal carried by M itself instead of M⁻ᵀ points elsewhere under this scale.
        let m = spec_linear(&t);
        let by_m = Mapping {
            point: Box::new(|p| p),
            normal: Box::new(move |v| apply(m, v)),
        };
        assert!(
            normal_error(&by_m, &normals, QUARTER_ANGLE).is_err(),
            "{rotate:?}: M n passed for M⁻ᵀ n"
        );
    }
    eprintln!("worst f64: {worst_f64:?}; worst f32: {worst_f32:?}");
}

/// `M⁻ᵀ` without inverting anything: for a, b spanning the plane of normal n = a × b,
/// (M a) × (M b) = det(M) · M⁻ᵀ (a × b). So the image of n is the cross product of the images of
/// two vectors in its plane, turned over when M mirrors (det < 0). Here det(M) = sx·sy·sz, since
/// the rotations have determinant 1.
fn normal_by_cross_product(m: M3, scale: V3, n: V3) -> V3 {
    let helper = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let a = cross(helper, n);
    let b = cross(n, a); // a × b = a × (n × a) = |a|² n
    let det = scale[0] * scale[1] * scale[2];
    scaled(cross(apply(m, a), apply(m, b)), det.signum())
}

/// A point mapping from a matrix written out here (for the negative controls; its normal
/// mapping is unused).
fn spec_mapping(linear: M3, translate: V3) -> Mapping {
    Mapping {
        point: Box::new(move |p| add(apply(linear, p), translate)),
        normal: Box::new(|v| v),
    }
}

/// Arbitrary angles, non-uniform and mirroring scales: the project's matrices against the spec's
/// product written out above, and normals against the cross-product construction.
#[test]
fn arbitrary_rotations_follow_t_rz_ry_rx_s_and_normals_the_inverse_transpose() {
    let transforms = [
        transform([0.5, -1.0, 2.0], [30.0, -50.0, 110.0], [2.0, 0.5, 3.0]),
        transform([-3.0, 0.25, 1.0], [-75.0, 20.0, 35.0], [0.3, 4.0, 1.5]),
        transform([0.0, 0.0, -4.0], [200.0, 10.0, -95.0], [2.0, 0.5, 3.0]),
        // A mirror (det < 0): normals must still point out of the surface.
        transform([1.0, 1.0, 1.0], [15.0, 65.0, -40.0], [-1.5, 0.5, 2.0]),
        // One axis alone at a time, at an angle where sine and cosine are both far from 0.
        transform([0.0; 3], [37.0, 0.0, 0.0], [2.0, 0.5, 3.0]),
        transform([0.0; 3], [0.0, 37.0, 0.0], [2.0, 0.5, 3.0]),
        transform([0.0; 3], [0.0, 0.0, 37.0], [2.0, 0.5, 3.0]),
    ];
    let points: [V3; 4] = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.7, -1.3, 2.1],
    ];
    let normals: [V3; 5] = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 1.0, 0.0],
        [-0.3, 0.8, 0.52],
    ];
    // General angles: the matrices' own rounding, f64 or f32 (measured worst: f64 points
    // 8.9e-16, normals 2.3e-16 rad; f32 points 2.0e-7, normals 3.4e-8 rad).
    let (f64_point, f64_angle, f32_point, f32_angle) = (2e-15, 5e-16, 3e-7, 6e-8);
    let (mut worst_f64, mut worst_f32) = ([0.0f64; 2], [0.0f64; 2]);
    for t in &transforms {
        let linear = spec_linear(t);
        let point_cases: Vec<(V3, V3)> = points
            .iter()
            .map(|&p| (p, add(apply(linear, p), t.translate)))
            .collect();
        let normal_cases: Vec<(V3, V3)> = normals
            .iter()
            .map(|&n| (n, normal_by_cross_product(linear, t.scale, n)))
            .collect();
        for (mapping, bounds, worst) in [
            (project_f64(t), (f64_point, f64_angle), &mut worst_f64),
            (project_gpu(t), (f32_point, f32_angle), &mut worst_f32),
        ] {
            let e = point_error(&mapping, &point_cases, bounds.0)
                .unwrap_or_else(|e| panic!("{t:?}: {e}"));
            worst[0] = worst[0].max(e);
            let e = normal_error(&mapping, &normal_cases, bounds.1)
                .unwrap_or_else(|e| panic!("{t:?}: {e}"));
            worst[1] = worst[1].max(e);
        }
        // Negative controls: the other composition order, and normals carried by M.
        let turns = t.rotate_deg.iter().filter(|&&d| d != 0.0).count();
        let wrong = spec_mapping(wrong_order_linear(t), t.translate);
        if turns >= 2 {
            assert!(
                point_error(&wrong, &point_cases, f64_point).is_err(),
                "{t:?}: Rx·Ry·Rz passed for Rz·Ry·Rx"
            );
        }
        let by_m = Mapping {
            point: Box::new(|p| p),
            normal: Box::new(move |v| apply(linear, v)),
        };
        assert!(
            normal_error(&by_m, &normal_cases, f64_angle).is_err(),
            "{t:?}: M n passed for M⁻ᵀ n"
        );
    }
    eprintln!("worst f64: {worst_f64:?}; worst f32: {worst_f32:?}");

    // The GPU block read with its columns taken as rows (a transposed upload) must fail too.
    let t = &transforms[0];
    let s = scene_with_transform(t);
    let u = object_uniform(&s.objects[0], s.material_of(&s.objects[0]), 1.0);
    let transposed: [[f32; 4]; 4] = std::array::from_fn(|c| std::array::from_fn(|r| u.model[r][c]));
    let linear = spec_linear(t);
    let cases: Vec<(V3, V3)> = points
        .iter()
        .map(|&p| (p, add(apply(linear, p), t.translate)))
        .collect();
    assert!(point_error(&gpu_mapping(transposed, u.normal_matrix), &cases, f32_point).is_err());
}

/// The GPU flips the front face of a mirrored object: its block carries the sign of det(M), which
/// is the sign of sx·sy·sz.
#[test]
fn the_gpu_block_carries_the_sign_of_the_determinant() {
    for (scale, sign) in [
        ([2.0, 0.5, 3.0], 1.0),
        ([-2.0, 0.5, 3.0], -1.0),
        ([-2.0, -0.5, 3.0], 1.0),
        ([-2.0, -0.5, -3.0], -1.0),
    ] {
        let t = transform([1.0, 0.0, 0.0], [30.0, 40.0, 50.0], scale);
        let s = scene_with_transform(&t);
        let u = object_uniform(&s.objects[0], s.material_of(&s.objects[0]), 1.0);
        assert_eq!(u.maps[2], sign, "scale {scale:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Tangent frames

/// What a surface's parametrisation says at (u, v): the point, the outward unit normal, ∂P/∂u and
/// ∂P/∂v. `None` where ∂P/∂u vanishes (no "+u" direction exists there).
type Surface = dyn Fn(f64, f64) -> (V3, V3, Option<V3>, V3);

/// The spec's UV sphere: φ = 2πu from +X toward −Z, θ = πv from +Y,
/// P = r (sin θ cos φ, cos θ, −sin θ sin φ), so
/// ∂P/∂u = 2π r sin θ (−sin φ, 0, −cos φ) and ∂P/∂v = π r (cos θ cos φ, −sin θ, −cos θ sin φ).
fn sphere_surface(r: f64) -> Box<Surface> {
    Box::new(move |u, v| {
        let (sp, cp) = (TAU * u).sin_cos();
        let (st, ct) = (PI * v).sin_cos();
        let n = [st * cp, ct, -st * sp];
        // At the poles (sin θ = 0) every u is the same point and ∂P/∂u = 0.
        let du = (st.abs() > 1e-9).then(|| scaled([-sp, 0.0, -cp], TAU * r * st));
        let dv = scaled([ct * cp, -st, -ct * sp], PI * r);
        (scaled(n, r), n, du, dv)
    })
}

/// The torus as `mesh::torus` documents it: around Y, φ = 2πu from +X toward −Z, θ = 2πv around
/// the tube, P = ((R + r cos θ) cos φ, r sin θ, −(R + r cos θ) sin φ), so
/// ∂P/∂u = 2π (R + r cos θ)(−sin φ, 0, −cos φ) and ∂P/∂v = 2π r (−sin θ cos φ, cos θ, sin θ sin φ);
/// the outward normal is (cos θ cos φ, sin θ, −cos θ sin φ). R > r, so ∂P/∂u never vanishes.
fn torus_surface(major: f64, minor: f64) -> Box<Surface> {
    Box::new(move |u, v| {
        let (sp, cp) = (TAU * u).sin_cos();
        let (st, ct) = (TAU * v).sin_cos();
        let ring = major + minor * ct;
        let p = [ring * cp, minor * st, -ring * sp];
        let n = [ct * cp, st, -ct * sp];
        let du = scaled([-sp, 0.0, -cp], TAU * ring);
        let dv = scaled([-st * cp, ct, st * sp], TAU * minor);
        (p, n, Some(du), dv)
    })
}

/// The frame the spec asks for at (u, v): T = ∂P/∂u normalised (along +u), and the handedness w
/// that makes B = w (N × T) point toward image up, −∂P/∂v.
fn analytic_frame(surface: &Surface, u: f64, v: f64) -> Option<(V3, f64)> {
    let (_, n, du, dv) = surface(u, v);
    let t = normalize(du?);
    let w = dot(cross(n, t), scaled(dv, -1.0)).signum();
    Some((t, w))
}

struct FrameReport {
    worst_position: f64,
    worst_normal: f64,
    worst_tangent: f64,
    checked: usize,
    skipped: usize,
}

/// Every vertex of `mesh` against the surface at the vertex's own uv: position and normal (so the
/// uv is the parametrisation's), tangent direction within `tangent_bound` radians, and w exactly.
/// Vertices where ∂P/∂u vanishes are counted, not checked.
fn check_frames(
    mesh: &MeshData,
    surface: &Surface,
    tangent_bound: f64,
) -> Result<FrameReport, String> {
    // Positions and normals are the parametrisation's, stored in f32, at uvs stored in f32
    // (measured worst: positions 3.8e-7 on the sphere of radius 2.5, normals 2.3e-7 rad).
    let (position_bound, normal_bound) = (5e-7, 3e-7);
    let mut report = FrameReport {
        worst_position: 0.0,
        worst_normal: 0.0,
        worst_tangent: 0.0,
        checked: 0,
        skipped: 0,
    };
    for i in 0..mesh.positions.len() {
        let [u, v] = mesh.uvs[i].map(f64::from);
        let (p, n, _, _) = surface(u, v);
        let e = length(sub(f64x3(mesh.positions[i]), p));
        if !(e <= position_bound) {
            return Err(format!("vertex {i} (uv {u}, {v}): position off by {e:e}"));
        }
        report.worst_position = report.worst_position.max(e);
        let e = angle(f64x3(mesh.normals[i]), n);
        if !(e <= normal_bound) {
            return Err(format!("vertex {i} (uv {u}, {v}): normal {e:e} rad off"));
        }
        report.worst_normal = report.worst_normal.max(e);
        let Some((t, w)) = analytic_frame(surface, u, v) else {
            report.skipped += 1;
            continue;
        };
        let got = mesh.tangents[i];
        let e = angle(xyz(got), t);
        if !(e <= tangent_bound) {
            return Err(format!(
                "vertex {i} (uv {u}, {v}): tangent {got:?} is {e:e} rad from ∂P/∂u {t:?}"
            ));
        }
        if f64::from(got[3]) != w {
            return Err(format!(
                "vertex {i} (uv {u}, {v}): handedness {} where B toward −v needs {w}",
                got[3]
            ));
        }
        report.worst_tangent = report.worst_tangent.max(e);
        report.checked += 1;
    }
    Ok(report)
}

/// The negative controls of [`check_frames`]: the same mesh with each tangent turned 90° about
/// its normal, and with each handedness flipped, must both fail.
fn assert_wrong_frames_fail(mesh: &MeshData, surface: &Surface, tangent_bound: f64, name: &str) {
    let mut turned = mesh.clone();
    for (t, n) in turned.tangents.iter_mut().zip(&mesh.normals) {
        let b = cross(f64x3(*n), xyz(*t));
        *t = [b[0] as f32, b[1] as f32, b[2] as f32, t[3]];
    }
    assert!(
        check_frames(&turned, surface, tangent_bound).is_err(),
        "{name}: tangents turned by 90° passed"
    );
    let mut flipped = mesh.clone();
    for t in &mut flipped.tangents {
        t[3] = -t[3];
    }
    assert!(
        check_frames(&flipped, surface, tangent_bound).is_err(),
        "{name}: flipped handedness passed"
    );
}

/// The primitives store the analytic tangent in f32, at uvs stored in f32 (measured worst:
/// 1.6e-7 rad).
const STORED_TANGENT: f64 = 2e-7;

/// The sphere's tangents at every vertex but the poles. At a pole (v = 0 or 1) the whole row of
/// vertices is one point, ∂P/∂u = 2πr sin θ (…) is zero, and "along +u" has no direction: the
/// mesh stores its column's limit direction there, a convention rather than a derivative, so the
/// pole rows are counted and left out.
#[test]
fn sphere_tangents_are_du_and_b_points_to_image_up() {
    let builtin = import(
        &mesh::builtin::glb("uv-sphere").expect("the built-in sphere"),
        &GltfLimits::default(),
    )
    .expect("imports");
    let cases = [
        (
            "default sphere",
            mesh::build(&scene::DEFAULT_SPHERE).unwrap(),
            1.0,
            64,
        ),
        ("sphere 2.5, 7×5", mesh::sphere(2.5, 7, 5), 2.5, 7),
        ("sphere 0.5, 3×3", mesh::sphere(0.5, 3, 3), 0.5, 3),
        (
            "builtin:uv-sphere (through glTF)",
            builtin.primitives[0].mesh.clone(),
            1.0,
            64,
        ),
    ];
    for (name, m, radius, segments) in cases {
        let surface = sphere_surface(radius);
        let r =
            check_frames(&m, &surface, STORED_TANGENT).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            r.skipped,
            2 * (segments + 1),
            "{name}: only the two pole rows skipped"
        );
        assert!(r.checked > 0, "{name}");
        eprintln!(
            "{name}: {} vertices, worst position {:e}, normal {:e}, tangent {:e} rad",
            r.checked, r.worst_position, r.worst_normal, r.worst_tangent
        );
        assert_wrong_frames_fail(&m, &surface, STORED_TANGENT, name);
    }
}

#[test]
fn torus_tangents_are_du_and_b_points_to_image_up() {
    let cases = [
        (
            "default torus",
            mesh::build(&scene::DEFAULT_TORUS).unwrap(),
            1.0,
            0.25,
        ),
        ("torus 1.5/0.4, 9×7", mesh::torus(1.5, 0.4, 9, 7), 1.5, 0.4),
        (
            "fat torus 1/0.9, 5×3",
            mesh::torus(1.0, 0.9, 5, 3),
            1.0,
            0.9,
        ),
    ];
    for (name, m, major, minor) in cases {
        let surface = torus_surface(major, minor);
        let r =
            check_frames(&m, &surface, STORED_TANGENT).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((r.skipped, r.checked), (0, m.positions.len()), "{name}");
        eprintln!(
            "{name}: {} vertices, worst position {:e}, normal {:e}, tangent {:e} rad",
            r.checked, r.worst_position, r.worst_normal, r.worst_tangent
        );
        assert_wrong_frames_fail(&m, &surface, STORED_TANGENT, name);
    }
}

/// MikkTSpace (what a glTF file without TANGENT gets) on the 64×32 sphere with its tangents
/// removed. It averages the tangents of the faces around a vertex. Away from the UV seam the two
/// sides of every vertex balance and the result is ∂P/∂u up to f32 rounding. On the seam columns
/// (u = 0 and u = 1: separate vertices, since their uvs differ) each copy sees only the faces on
/// its own side, so its tangent tilts toward the chords, most on the rings next to the poles and
/// not at all on the equator. Each band is bounded just above its measured worst; the
/// handedness must be exact everywhere.
#[test]
fn mikktspace_on_a_sphere_is_du_off_the_seam() {
    let mut m = mesh::sphere(1.0, 64, 32);
    m.tangents.clear();
    mesh::tangents::assign_mikktspace(&mut m);
    assert_eq!(m.tangents.len(), m.positions.len());
    let sphere = sphere_surface(1.0);
    // Every vertex but the poles (measured worst: 4.9e-2 rad, the seam next to the poles; 4.8e-3
    // next to the equator, 2.4e-16 on it).
    let everywhere = 5.5e-2;
    let r = check_frames(&m, &sphere, everywhere).unwrap_or_else(|e| panic!("MikkTSpace: {e}"));
    assert_eq!(r.skipped, 2 * 65, "only the pole rows are skipped");
    // Off the seam (measured worst: 4.1e-7 rad): the same surface with ∂P/∂u withheld there.
    let off_seam_bound = 5e-7;
    let off_seam = move |u: f64, v: f64| {
        let (p, n, du, dv) = sphere(u, v);
        let seam = u == 0.0 || u == 1.0;
        (p, n, du.filter(|_| !seam), dv)
    };
    let r_off = check_frames(&m, &off_seam, off_seam_bound)
        .unwrap_or_else(|e| panic!("MikkTSpace off the seam: {e}"));
    assert_eq!(r_off.skipped, 2 * 65 + 2 * 31, "poles and seam skipped");
    eprintln!(
        "MikkTSpace: {} vertices, worst tangent {:e} rad; off the seam ({}) {:e} rad",
        r.checked, r.worst_tangent, r_off.checked, r_off.worst_tangent
    );
    assert_wrong_frames_fail(&m, &off_seam, off_seam_bound, "MikkTSpace");
}

/// The reference's own parametrisations (`reference::maps`, which it builds its frames from at
/// every hit) against the same derivatives, on a grid of points that are not vertices: uv, the
/// tangent along ∂P/∂u, and `up` along −∂P/∂v.
#[test]
fn the_references_parametrisations_have_the_analytic_frames() {
    type Point = Box<dyn Fn(glam::DVec3) -> maps::SurfacePoint>;
    let cases: [(&str, Box<Surface>, Point); 2] = [
        (
            "sphere r = 1.7",
            sphere_surface(1.7),
            Box::new(|p| maps::sphere(p, 1.7)),
        ),
        (
            "torus 1.2/0.45",
            torus_surface(1.2, 0.45),
            Box::new(|p| maps::torus(p, 1.2, 0.45)),
        ),
    ];
    // f64 throughout, through atan2 and acos of the point (measured worst: uv 2.2e-16, angles
    // 1.1e-15 rad, on the torus).
    let (uv_bound, angle_bound) = (5e-16, 1.5e-15);
    let check = |surface: &Surface, point: &Point, swap: bool| -> Result<(f64, f64), String> {
        let (mut worst_uv, mut worst_angle) = (0.0f64, 0.0f64);
        for i in 0..23 {
            for j in 1..17 {
                let (u, v) = ((i as f64 + 0.3) / 23.0, (j as f64 - 0.4) / 16.0);
                let (p, _, du, dv) = surface(u, v);
                let s = point(p.into());
                let (tangent, up) = if swap {
                    (s.up, s.tangent)
                } else {
                    (s.tangent, s.up)
                };
                let e = (s.uv[0] - u).abs().max((s.uv[1] - v).abs());
                let a = angle(tangent.into(), du.expect("no pole on this grid"))
                    .max(angle(up.into(), scaled(dv, -1.0)));
                if !(e <= uv_bound && a <= angle_bound) {
                    return Err(format!("uv ({u}, {v}): uv {:?}, frame {a:e} rad off", s.uv));
                }
                worst_uv = worst_uv.max(e);
                worst_angle = worst_angle.max(a);
            }
        }
        Ok((worst_uv, worst_angle))
    };
    for (name, surface, point) in &cases {
        let worst = check(&**surface, point, false).unwrap_or_else(|e| panic!("{name}: {e}"));
        eprintln!("{name}: worst uv {:e}, frame {:e} rad", worst.0, worst.1);
        // Negative control: tangent and up exchanged.
        assert!(
            check(&**surface, point, true).is_err(),
            "{name}: swapped frame passed"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Mip chains

/// sRGB → linear (IEC 61966-2-1), written out here.
fn srgb_to_linear(e: f64) -> f64 {
    if e <= 0.04045 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}
/// linear → sRGB (IEC 61966-2-1).
fn linear_to_srgb(l: f64) -> f64 {
    if l <= 0.0031308 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// A deterministic image with every byte value likely: xorshift bytes.
fn noise_level(width: u32, height: u32, seed: u64) -> Level {
    let mut state = seed | 1;
    let mut byte = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 24) as u8
    };
    Level {
        width,
        height,
        texels: (0..width * height)
            .map(|_| [byte(), byte(), byte(), byte()])
            .collect(),
    }
}

/// How the expected level is made from the one before.
#[derive(Clone, Copy, PartialEq)]
enum Box2 {
    /// docs/textures.md: texels (2x, 2y) … (2x + 1, 2y + 1), clamped to the last column and row;
    /// sRGB colour averaged in linear light.
    AsDocumented,
    /// Negative control: the box one texel further along the longer side.
    Shifted,
    /// Negative control: sRGB bytes averaged as they are (gamma-space averaging).
    EncodedAverage,
}

/// The exact value (on the 0–255 scale, unrounded) of every texel of the level after `src`.
fn box_filter(src: &Level, space: ColorSpace, how: Box2) -> (u32, u32, Vec<[f64; 4]>) {
    let (w, h) = ((src.width / 2).max(1), (src.height / 2).max(1));
    let (sx, sy) = match how {
        Box2::Shifted if src.width >= src.height => (1, 0),
        Box2::Shifted => (0, 1),
        _ => (0, 0),
    };
    let texel = |x: u32, y: u32| {
        let (x, y) = ((x + sx).min(src.width - 1), (y + sy).min(src.height - 1));
        src.texels[(y * src.width + x) as usize]
    };
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let quad = [
                (2 * x, 2 * y),
                (2 * x + 1, 2 * y),
                (2 * x, 2 * y + 1),
                (2 * x + 1, 2 * y + 1),
            ]
            .map(|(x, y)| texel(x, y));
            out.push(std::array::from_fn(|k| {
                let bytes = quad.map(|t| f64::from(t[k]));
                let colour = k < 3 && space == ColorSpace::Srgb && how != Box2::EncodedAverage;
                if colour {
                    let mean = bytes
                        .iter()
                        .map(|&b| srgb_to_linear(b / 255.0))
                        .sum::<f64>()
                        / 4.0;
                    255.0 * linear_to_srgb(mean)
                } else {
                    bytes.iter().sum::<f64>() / 4.0
                }
            }));
        }
    }
    (w, h, out)
}

/// Every level of `chain` after the first against the box filter of the level before it: the
/// same size, and each byte the nearest to the exact average (within ½, plus f64 slack). Returns
/// the largest distance from the exact value, for the colour channels and for alpha.
fn check_chain(levels: &[Level], space: ColorSpace, how: Box2) -> Result<[f64; 2], String> {
    let mut worst = [0.0f64; 2];
    for (i, pair) in levels.windows(2).enumerate() {
        let (w, h, exact) = box_filter(&pair[0], space, how);
        let next = &pair[1];
        if (next.width, next.height) != (w, h) {
            return Err(format!(
                "level {}: {}×{}, expected {w}×{h}",
                i + 1,
                next.width,
                next.height
            ));
        }
        for (k, (got, want)) in next.texels.iter().zip(&exact).enumerate() {
            for c in 0..4 {
                let e = (f64::from(got[c]) - want[c]).abs();
                if !(e <= 0.5 + 1e-9) {
                    return Err(format!(
                        "level {} texel {k} channel {c}: {} where the box gives {:.4}",
                        i + 1,
                        got[c],
                        want[c]
                    ));
                }
                let k = usize::from(c == 3);
                worst[k] = worst[k].max(e);
            }
        }
    }
    Ok(worst)
}

#[test]
fn mip_levels_are_the_box_filter_computed_here() {
    // Power-of-two and not, and sides of 1 (clamped).
    for (width, height) in [(8, 8), (16, 4), (7, 5), (13, 11), (1, 6), (5, 1)] {
        for space in [ColorSpace::Srgb, ColorSpace::Linear] {
            let base = noise_level(width, height, u64::from(width * 31 + height));
            let chain = mip_chain(base.clone(), space, true);
            let name = format!("{width}×{height} {space:?}");
            let last = chain.levels.last().unwrap();
            assert_eq!((last.width, last.height), (1, 1), "{name}: ends at 1×1");
            assert!(chain.levels.len() > 1, "{name}");
            assert_eq!(chain.levels[0], base, "{name}: level 0 is the image");
            // Nearest byte to the exact average, the bound of rounding itself (measured worst
            // distance: sRGB colour 0.4990; exactly 0.5 for the ties of linear data and alpha,
            // which the documented rules round up).
            let worst = check_chain(&chain.levels, space, Box2::AsDocumented)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            eprintln!(
                "{name}: {} levels, worst colour {:.6}, alpha {:.6}",
                chain.levels.len(),
                worst[0],
                worst[1]
            );
            // Negative controls, level 1 only (deeper levels are made from the level above).
            let first = &chain.levels[..2];
            assert!(
                check_chain(first, space, Box2::Shifted).is_err(),
                "{name}: a box shifted by one texel passed"
            );
            if space == ColorSpace::Srgb {
                assert!(
                    check_chain(first, space, Box2::EncodedAverage).is_err(),
                    "{name}: averaging encoded bytes passed"
                );
            }
        }
    }
}
