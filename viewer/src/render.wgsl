// Draws the folded mesh straight from a node-position buffer (the GPU solver's own, in the
// window) bound as a vertex buffer (WebGL2 has no storage buffers in the vertex stage), indexed
// by the triangle index buffer; flat normals from screen derivatives, two-sided material
// (Origami Simulator's front #ec008b, back #dddddd) or per-node strain colours.

struct Camera {
    view_proj: mat4x4<f32>,
    // xyz: direction towards the light (world); w unused.
    light: vec4<f32>,
    // x: 1 = colour by the per-node colours, 0 = the paper's two sides.
    mode: vec4<f32>,
}

@group(0) @binding(0) var<uniform> cam: Camera;

struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) color: vec3<f32>,
}

// One node: its position (xyz; w unused) and colour (rgb; a unused), both 16-byte records.
struct VIn {
    @location(0) pos: vec4<f32>,
    @location(1) color: vec4<f32>,
}

@vertex
fn vs(v: VIn) -> VOut {
    let p = v.pos.xyz;
    var o: VOut;
    o.clip = cam.view_proj * vec4<f32>(p, 1.0);
    o.world = p;
    o.color = v.color.xyz;
    return o;
}

@fragment
fn fs(v: VOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(cross(dpdx(v.world), dpdy(v.world)));
    var base = vec3<f32>(0.8667, 0.8667, 0.8667);
    if (front) {
        base = vec3<f32>(0.9255, 0.0, 0.5451);
    }
    if (cam.mode.x > 0.5) {
        base = v.color;
    }
    let d = abs(dot(n, normalize(cam.light.xyz)));
    return vec4<f32>(base * (0.35 + 0.65 * d), 1.0);
}
