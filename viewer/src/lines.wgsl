// Crease lines over the mesh, pulled from the same node-position buffer as the faces; the
// instance index is the edge kind: 0 mountain (red), 1 valley (blue), 2 facet (yellow),
// 3 border and cuts (black).

struct Camera {
    view_proj: mat4x4<f32>,
    light: vec4<f32>,
    mode: vec4<f32>,
}

@group(0) @binding(0) var<uniform> cam: Camera;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) kind: u32,
}

@vertex
fn vs(@builtin(vertex_index) node: u32, @builtin(instance_index) kind: u32) -> VOut {
    var o: VOut;
    o.clip = cam.view_proj * vec4<f32>(positions[node].xyz, 1.0);
    o.kind = kind;
    return o;
}

@fragment
fn fs(v: VOut) -> @location(0) vec4<f32> {
    var c = vec3<f32>(0.0, 0.0, 0.0);
    if (v.kind == 0u) {
        c = vec3<f32>(1.0, 0.0, 0.0);
    } else if (v.kind == 1u) {
        c = vec3<f32>(0.0, 0.0, 1.0);
    } else if (v.kind == 2u) {
        c = vec3<f32>(0.85, 0.75, 0.0);
    }
    return vec4<f32>(c, 1.0);
}
