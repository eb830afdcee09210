// shadelab's lighting shader: the only WGSL copy, used by the browser and the server alike.
//
// The specialiser (src/gpu/shader.rs) prepends a header of `const` declarations naming what
// the scene uses, so each scene's pipeline contains only that:
//   LIGHT_COUNT: u32          lights in the scene (the loop bound; 0 means ambient only)
//   LIGHT_SLOTS: u32          max(LIGHT_COUNT, 1), the uniform array's length
//   HAS_DIRECTIONAL, HAS_POINT, HAS_SPOT: bool   which light types occur
//   SPECULAR_BLINN: bool      Blinn's half vector instead of Phong's mirror vector
//   SHADING: u32              SHADING_FLAT, SHADING_GOURAUD or SHADING_PHONG
//   DOUBLE_SIDED: bool        back faces drawn, normals flipped to face the viewer
//   ENCODE_SRGB: bool         sRGB transfer function on output, else linear
//
// The equation is the normative one of docs/scene-format.md; src/reference/lighting.rs is its
// f64 statement, and the guards below are the same constants.

const SHADING_FLAT: u32 = 0u;
const SHADING_GOURAUD: u32 = 1u;
const SHADING_PHONG: u32 = 2u;

const LIGHT_DIRECTIONAL: u32 = 0u;
const LIGHT_POINT: u32 = 1u;
const LIGHT_SPOT: u32 = 2u;

// Singular-case guards, identical to the reference's.
const MIN_LIGHT_DISTANCE: f32 = 1e-6;
const MIN_ATTENUATION_DENOMINATOR: f32 = 1e-6;
const MIN_VECTOR_LENGTH_SQ: f32 = 1e-24;

struct Light {
    // xyz: position (point, spot); w: the light type.
    position: vec4<f32>,
    // xyz: unit direction the light travels (directional, spot); w: cos(cutoff) (spot).
    direction: vec4<f32>,
    // rgb: L_d; w: the spot exponent.
    diffuse: vec4<f32>,
    // rgb: L_s.
    specular: vec4<f32>,
    // x: constant c, y: linear b, z: quadratic a.
    attenuation: vec4<f32>,
}

struct Frame {
    view_proj: mat4x4<f32>,
    // xyz: the eye in world space.
    eye: vec4<f32>,
    // rgb: L_a.
    ambient: vec4<f32>,
    lights: array<Light, LIGHT_SLOTS>,
}

struct Object {
    model: mat4x4<f32>,
    // The inverse transpose of the model matrix's upper 3×3, as three columns.
    normal_matrix: mat3x3<f32>,
    ka: vec4<f32>,
    kd: vec4<f32>,
    // rgb: k_s; w: the shininess α.
    ks: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> object: Object;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    // Gouraud only: the light that multiplies k_d, and the specular, per vertex (front side;
    // the back side for double-sided objects).
    @location(3) diffuse_light: vec3<f32>,
    @location(4) specular_light: vec3<f32>,
    @location(5) back_diffuse_light: vec3<f32>,
    @location(6) back_specular_light: vec3<f32>,
}

// The light arriving at a point, split so that Gouraud can interpolate the parts separately:
// I = k_a ⊙ L_a + k_d ⊙ diffuse + specular.
struct Lighting {
    diffuse: vec3<f32>,
    specular: vec3<f32>,
}

fn safe_normalize(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let len_sq = dot(v, v);
    if len_sq < MIN_VECTOR_LENGTH_SQ {
        return fallback;
    }
    return v * inverseSqrt(len_sq);
}

// x^a for x in [0, 1], with a = 0 meaning 1 (never pow(0, 0)) and 0^a = 0 for a > 0.
fn power(x: f32, a: f32) -> f32 {
    if a == 0.0 {
        return 1.0;
    }
    let base = clamp(x, 0.0, 1.0);
    if base <= 0.0 {
        return 0.0;
    }
    return pow(base, a);
}

fn attenuation_factor(att: vec3<f32>, d: f32) -> f32 {
    let denominator = att.z * d * d + att.y * d + att.x;
    return 1.0 / max(denominator, MIN_ATTENUATION_DENOMINATOR);
}

fn specular_factor(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, shininess: f32) -> f32 {
    if SPECULAR_BLINN {
        let h_sum = l + v;
        if dot(h_sum, h_sum) < MIN_VECTOR_LENGTH_SQ {
            return 0.0;
        }
        return power(dot(n, normalize(h_sum)), shininess);
    } else {
        let r = 2.0 * dot(n, l) * n - l;
        return power(dot(r, v), shininess);
    }
}

// Σ_i f_att · f_spot · (L_d · max(0, n·l) [times k_d later] + S_i), for unit n and v.
fn light_sum(p: vec3<f32>, n: vec3<f32>, v: vec3<f32>) -> Lighting {
    var out = Lighting(vec3<f32>(0.0), vec3<f32>(0.0));
    let shininess = object.ks.w;
    for (var i = 0u; i < LIGHT_COUNT; i++) {
        let light = frame.lights[i];
        let kind = u32(light.position.w);
        var l = vec3<f32>(0.0);
        var factor = 1.0;
        if HAS_DIRECTIONAL && kind == LIGHT_DIRECTIONAL {
            l = -light.direction.xyz;
        } else if (HAS_POINT && kind == LIGHT_POINT) || (HAS_SPOT && kind == LIGHT_SPOT) {
            let to_light = light.position.xyz - p;
            var d = length(to_light);
            if d < MIN_LIGHT_DISTANCE {
                // A light on the surface lights it head-on.
                l = n;
                d = MIN_LIGHT_DISTANCE;
            } else {
                l = to_light / d;
            }
            factor = attenuation_factor(light.attenuation.xyz, d);
            if HAS_SPOT && kind == LIGHT_SPOT {
                let cos_phi = dot(light.direction.xyz, -l);
                if cos_phi >= light.direction.w {
                    factor *= power(cos_phi, light.diffuse.w);
                } else {
                    factor = 0.0;
                }
            }
        } else {
            continue;
        }
        let n_dot_l = dot(n, l);
        if n_dot_l <= 0.0 || factor == 0.0 {
            continue;
        }
        out.diffuse += factor * light.diffuse.rgb * n_dot_l;
        out.specular += factor * light.specular.rgb * specular_factor(n, l, v, shininess);
    }
    out.specular *= object.ks.rgb;
    return out;
}

fn encode(linear: vec3<f32>) -> vec4<f32> {
    let c = clamp(linear, vec3<f32>(0.0), vec3<f32>(1.0));
    if ENCODE_SRGB {
        let lo = 12.92 * c;
        let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
        return vec4<f32>(select(hi, lo, c <= vec3<f32>(0.0031308)), 1.0);
    }
    return vec4<f32>(c, 1.0);
}

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = object.model * vec4<f32>(in.position, 1.0);
    out.clip = frame.view_proj * world;
    out.world = world.xyz;
    out.normal = object.normal_matrix * in.normal;
    out.uv = in.uv;
    out.diffuse_light = vec3<f32>(0.0);
    out.specular_light = vec3<f32>(0.0);
    out.back_diffuse_light = vec3<f32>(0.0);
    out.back_specular_light = vec3<f32>(0.0);
    if SHADING == SHADING_GOURAUD {
        let v = safe_normalize(frame.eye.xyz - out.world, vec3<f32>(0.0, 0.0, 1.0));
        // No face normal exists per vertex: a zero normal falls back to the view vector.
        let n = safe_normalize(out.normal, v);
        let front = light_sum(out.world, n, v);
        out.diffuse_light = front.diffuse;
        out.specular_light = front.specular;
        if DOUBLE_SIDED {
            let back = light_sum(out.world, -n, v);
            out.back_diffuse_light = back.diffuse;
            out.back_specular_light = back.specular;
        }
    }
    return out;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let v = safe_normalize(frame.eye.xyz - in.world, vec3<f32>(0.0, 0.0, 1.0));
    var lit: Lighting;
    if SHADING == SHADING_GOURAUD {
        if DOUBLE_SIDED && !front_facing {
            lit = Lighting(in.back_diffuse_light, in.back_specular_light);
        } else {
            lit = Lighting(in.diffuse_light, in.specular_light);
        }
    } else {
        // The triangle's own plane, oriented toward the viewer: every visible face is either
        // front-facing or a double-sided back face whose normal is flipped to face the viewer.
        let face = safe_normalize(cross(dpdx(in.world), dpdy(in.world)), v);
        let face_n = select(-face, face, dot(face, v) >= 0.0);
        var n = face_n;
        if SHADING == SHADING_PHONG {
            n = safe_normalize(in.normal, face_n);
            if DOUBLE_SIDED && !front_facing {
                n = -n;
            }
        }
        lit = light_sum(in.world, n, v);
    }
    let color = object.ka.rgb * frame.ambient.rgb + object.kd.rgb * lit.diffuse + lit.specular;
    return encode(color);
}
