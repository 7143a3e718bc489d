// Crease lines over the mesh, from the same node-position vertex buffer as the faces; the
// pipeline-overridable constant KIND is the edge kind (one pipeline per kind): 0 mountain
// (red), 1 valley (blue), 2 facet (yellow), 3 border and cuts (black).

struct Camera {
    view_proj: mat4x4<f32>,
    light: vec4<f32>,
    mode: vec4<f32>,
}

@group(0) @binding(0) var<uniform> cam: Camera;
override KIND: u32 = 0u;

@vertex
fn vs(@location(0) pos: vec4<f32>) -> @builtin(position) vec4<f32> {
    return cam.view_proj * vec4<f32>(pos.xyz, 1.0);
}

@fragment
fn fs() -> @location(0) vec4<f32> {
    var c = vec3<f32>(0.0, 0.0, 0.0);
    if (KIND == 0u) {
        c = vec3<f32>(1.0, 0.0, 0.0);
    } else if (KIND == 1u) {
        c = vec3<f32>(0.0, 0.0, 1.0);
    } else if (KIND == 2u) {
        c = vec3<f32>(0.85, 0.75, 0.0);
    }
    return vec4<f32>(c, 1.0);
}
