// shadelab's view overlay (src/gpu/overlay.rs): the lines drawn over a scene in the playground
// when asked (docs/playground.md#what-the-view-shows) — the meshes' edges, their vertex normals,
// the lights' markers. The lines are in world space already and carry their colour, given in
// the space the scene pass writes (linear light when it is multisampled, display values when
// not), so nothing here depends on the scene's shader.

struct View {
    view_proj: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> view: View;

struct LineIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec3<f32>,
}

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
}

@vertex
fn vs_line(in: LineIn) -> LineOut {
    var out: LineOut;
    out.clip = view.view_proj * vec4<f32>(in.position, 1.0);
    out.color = in.color;
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.color, 1.0);
}
