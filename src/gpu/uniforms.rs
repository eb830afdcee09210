//! The uniform blocks of `shaders/phong.wgsl`, laid out byte for byte, and how a scene fills
//! them. Pure data: no wgpu here.

use super::shader::LightSet;
use crate::scene::{LightKind, Material, Object, Scene};
use bytemuck::{Pod, Zeroable};
use glam::{DMat4, DVec3};

/// `struct Light` in the shader: five vec4s.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct LightUniform {
    pub position: [f32; 4],
    pub direction: [f32; 4],
    pub diffuse: [f32; 4],
    pub specular: [f32; 4],
    pub attenuation: [f32; 4],
}

/// `struct Frame` without its light array, which follows it in the buffer.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct FrameHeader {
    pub view_proj: [[f32; 4]; 4],
    pub inverse_view_proj: [[f32; 4]; 4],
    /// mat3x3 columns padded to vec4.
    pub world_to_view: [[f32; 4]; 3],
    pub eye: [f32; 4],
    pub ambient: [f32; 4],
    /// x: the environment's intensity.
    pub environment: [f32; 4],
}

/// `struct Object` in the shader (mat3x3 columns are padded to vec4).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ObjectUniform {
    pub model: [[f32; 4]; 4],
    pub normal_matrix: [[f32; 4]; 3],
    pub ka: [f32; 4],
    pub kd: [f32; 4],
    pub ks: [f32; 4],
    pub reflectivity: [f32; 4],
    /// x: bump_scale, y: normal-map xy scale, z: sign of det(model).
    pub maps: [f32; 4],
    /// rgb: k_e, the emission.
    pub emission: [f32; 4],
}

/// The frame buffer's size: the header and sixteen light slots, whatever the variant reads.
pub const FRAME_BUFFER_SIZE: u64 = (std::mem::size_of::<FrameHeader>()
    + crate::scene::MAX_LIGHTS * std::mem::size_of::<LightUniform>())
    as u64;

const LIGHT_DIRECTIONAL: f32 = 0.0;
const LIGHT_POINT: f32 = 1.0;
const LIGHT_SPOT: f32 = 2.0;

fn v3(a: [f64; 3], w: f32) -> [f32; 4] {
    [a[0] as f32, a[1] as f32, a[2] as f32, w]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    DVec3::from(a).normalize_or_zero().into()
}

/// The camera's view matrix: look_at(eye, target, up), right-handed, looking down −Z.
pub fn view_matrix(scene: &Scene) -> DMat4 {
    let c = &scene.camera;
    DMat4::look_at_rh(c.eye.into(), c.target.into(), c.up.into())
}

/// The camera's view-projection: look_at, perspective with WebGPU's [0, 1] depth.
pub fn view_projection(scene: &Scene) -> DMat4 {
    let c = &scene.camera;
    let aspect = scene.image.width as f64 / scene.image.height as f64;
    let proj = DMat4::perspective_rh(c.fov_y_deg.to_radians(), aspect, c.near, c.far);
    proj * view_matrix(scene)
}

fn mat3_columns(m: glam::DMat3) -> [[f32; 4]; 3] {
    let m = m.as_mat3();
    [m.x_axis, m.y_axis, m.z_axis].map(|c| [c.x, c.y, c.z, 0.0])
}

/// The frame block: camera, ambient, and the scene's lights in its slots. The general
/// (unspecialised) shader reads sixteen slots; unused ones are black directional lights.
pub fn frame_bytes(scene: &Scene, lights: LightSet) -> Vec<u8> {
    let view_proj = view_projection(scene);
    let header = FrameHeader {
        view_proj: view_proj.as_mat4().to_cols_array_2d(),
        inverse_view_proj: view_proj.inverse().as_mat4().to_cols_array_2d(),
        world_to_view: mat3_columns(glam::DMat3::from_mat4(view_matrix(scene))),
        eye: v3(scene.camera.eye, 1.0),
        ambient: v3(scene.ambient, 0.0),
        environment: [
            scene
                .environment
                .as_ref()
                .map_or(0.0, |e| e.intensity as f32),
            0.0,
            0.0,
            0.0,
        ],
    };
    let mut slots = vec![LightUniform::default(); crate::scene::MAX_LIGHTS];
    for (slot, light) in slots.iter_mut().zip(&scene.lights) {
        debug_assert!(lights.covers(&light.kind));
        *slot = light_uniform(light);
    }
    let mut bytes = bytemuck::bytes_of(&header).to_vec();
    bytes.extend_from_slice(bytemuck::cast_slice(&slots));
    bytes
}

fn light_uniform(light: &crate::scene::Light) -> LightUniform {
    let mut u = LightUniform {
        diffuse: v3(light.diffuse, 0.0),
        specular: v3(light.specular, 0.0),
        ..Default::default()
    };
    match &light.kind {
        LightKind::Directional { direction } => {
            u.position = [0.0, 0.0, 0.0, LIGHT_DIRECTIONAL];
            u.direction = v3(unit(*direction), 0.0);
        }
        LightKind::Point {
            position,
            attenuation,
        } => {
            u.position = v3(*position, LIGHT_POINT);
            u.attenuation = v3(
                [
                    attenuation.constant,
                    attenuation.linear,
                    attenuation.quadratic,
                ],
                0.0,
            );
        }
        LightKind::Spot {
            position,
            direction,
            cutoff_deg,
            exponent,
            attenuation,
        } => {
            u.position = v3(*position, LIGHT_SPOT);
            u.direction = v3(unit(*direction), cutoff_deg.to_radians().cos() as f32);
            u.diffuse[3] = *exponent as f32;
            u.attenuation = v3(
                [
                    attenuation.constant,
                    attenuation.linear,
                    attenuation.quadratic,
                ],
                0.0,
            );
        }
    }
    u
}

/// The object block. `normal_scale` scales a normal map's xy (glTF's normalTexture.scale; 1
/// for the scene's own maps).
pub fn object_uniform(object: &Object, material: &Material, normal_scale: f64) -> ObjectUniform {
    let matrix = object.transform.matrix();
    let mirror = if matrix.determinant() < 0.0 {
        -1.0
    } else {
        1.0
    };
    ObjectUniform {
        model: matrix.as_mat4().to_cols_array_2d(),
        normal_matrix: mat3_columns(object.transform.normal_matrix()),
        ka: v3(material.ka, 0.0),
        kd: v3(material.kd, 0.0),
        ks: v3(material.ks, material.shininess as f32),
        reflectivity: v3(material.reflectivity, 0.0),
        maps: [material.bump_scale as f32, normal_scale as f32, mirror, 0.0],
        emission: v3(material.emission, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_match_the_wgsl_structs() {
        // WGSL: Light is 5 × vec4 = 80 bytes; Frame's header 2 mat4 + mat3x3 + 3 vec4 = 224;
        // Object: mat4 (64) + mat3x3 (3 × 16) + 6 × vec4 = 208.
        assert_eq!(std::mem::size_of::<LightUniform>(), 80);
        assert_eq!(std::mem::size_of::<FrameHeader>(), 224);
        assert_eq!(std::mem::size_of::<ObjectUniform>(), 208);
        assert_eq!(FRAME_BUFFER_SIZE, 224 + 16 * 80);
    }
}
