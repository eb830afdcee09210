// The floor (docs/performance.md): the scene's geometry drawn with a fragment shader that
// writes a constant, so that a frame's time can be read as a multiple of what drawing the same
// triangles, passes and readback costs at the least. Used as a custom shader (the specialiser's
// header is prepended; it names these constants) by `shadelab bench` and the browser bench page.
const SHADING_FLAT: u32 = 0u;
const SHADING_GOURAUD: u32 = 1u;
const SHADING_PHONG: u32 = 2u;
const SURFACE_NONE: u32 = 0u;
const SURFACE_BUMP: u32 = 1u;
const SURFACE_NORMAL: u32 = 2u;
const REFLECT_NONE: u32 = 0u;
const REFLECT_EQUIRECT: u32 = 1u;
const REFLECT_SPHERE: u32 = 2u;

struct Frame {
    view_proj: mat4x4<f32>,
}

struct Object {
    model: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> object: Object;

@vertex
fn vs_main(@location(0) position: vec3<f32>) -> @builtin(position) vec4<f32> {
    return frame.view_proj * (object.model * vec4<f32>(position, 1.0));
}

@fragment
fn fs_main() -> @location(0) vec4<f32> {
    return vec4<f32>(1.0, 1.0, 1.0, 1.0);
}
