// The bar-and-hinge step on the GPU (METHOD.md §2–3), gather-only, no atomics.
//
// Per step, two dispatches:
//   elements: one thread per index i < max(F, C, B): face i's face-angle forces, crease i's
//             fold angle (unwrapped) and forces, bar i's axial + damping force, each written to
//             its own slots of elem_force (faces, then bars) and crease_force;
//   nodes:    one thread per node: gather its items (CSR), v += F dt, p += v dt.
// `reduce` sums |v|², max |v|, the mean bar strain and max |p| per workgroup; `publish` copies
// the positions into model order where the solver renumbered the nodes.
//
// Every index here is in the solver's own order (layout::Packed: nodes renumbered where the
// input's order is scattered, elements sorted by their smallest node).
//
// elem_force[3f + k]: face f's force on corner k; elem_force[3F + b]: the force on bar b's first
// node (faces and bars share one array, so that the elements kernel binds 8 storage buffers,
// WebGPU's default limit). crease_force[2c], [2c + 1]: crease c's force on p1 and on p2, with
// t1 and t2 in w; the forces on p3 and p4 follow from them. A node item is kind << 29 | index (kind 0 face, index
// 3f + k; 1 crease, index 4c + role; 2 bar, index b), bit 31 set meaning "subtract" (a bar's
// second node).

struct Params {
    dt: f32,
    axial_stiffness: f32,
    face_stiffness: f32,
    fold_stiffness: f32,
    facet_stiffness: f32,
    damping: f32,
    fold_factor: f32,
    crease_guard: f32,
    face_guard: f32,
    n_nodes: u32,
    n_faces: u32,
    n_creases: u32,
    n_bars: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct Bar {
    a: u32,
    b: u32,
    rest: f32,
    _pad: u32,
}

// Scalars only: 40 bytes a crease (a vec4 member would align it to 48).
struct Crease {
    p1: u32,
    p2: u32,
    p3: u32,
    p4: u32,
    face1: u32,
    face2: u32,
    rest: f32,
    // Stiffness replacing k_fold/k_facet, or negative for the global one.
    stiffness: f32,
    goal: f32,
    // 0: fold (mountain/valley), 1: facet.
    kind: u32,
}

struct Face {
    nodes: vec4<u32>,
    rest: vec4<f32>,
}

struct NodeRange {
    begin: u32,
    end: u32,
    fixed: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> theta: array<f32>;
@group(0) @binding(4) var<storage, read> bars: array<Bar>;
@group(0) @binding(5) var<storage, read> creases: array<Crease>;
@group(0) @binding(6) var<storage, read> faces: array<Face>;
@group(0) @binding(7) var<storage, read_write> elem_force: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> node_range: array<NodeRange>;
@group(0) @binding(9) var<storage, read> node_items: array<u32>;
@group(0) @binding(10) var<storage, read_write> partials: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> strain_out: array<f32>;
@group(0) @binding(14) var<storage, read_write> crease_force: array<vec4<f32>>;

const WG: u32 = 256u;
// Node items: kind << KIND_SHIFT | index, NEGATE on top (layout.rs names the same values).
const KIND_SHIFT: u32 = 29u;
const INDEX_MASK: u32 = 0x1fffffffu;
const NEGATE: u32 = 0x80000000u;
const FACE_ITEM: u32 = 0u;
const CREASE_ITEM: u32 = 1u;
const BAR_ITEM: u32 = 2u;

fn normalize_or_zero(v: vec3<f32>) -> vec3<f32> {
    let l = length(v);
    if (l > 0.0) {
        return v / l;
    }
    return vec3<f32>(0.0);
}

fn p3(i: u32) -> vec3<f32> {
    return pos[i].xyz;
}

fn face_normal(f: u32) -> vec3<f32> {
    let n = faces[f].nodes;
    let a = p3(n.x);
    return normalize_or_zero(cross(p3(n.y) - a, p3(n.z) - a));
}

// atan2 as bar-hinge's `atan2_f32` computes it (octant reduction, then Cephes' atanf
// polynomial; about 2e-7 relative), not the built-in: WGSL allows the built-in 4096 ulp of
// error and vendors differ, while this gives every GPU the CPU solver's angles.
fn atan2_poly(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let swap = ay > ax;
    let lo = select(ay, ax, swap);
    let hi = select(ax, ay, swap);
    if (hi == 0.0) {
        // atan2(±0, +0) = ±0, atan2(±0, −0) = ±π (sign of zero is lost here: both +).
        return select(0.0, 3.1415927, x < 0.0);
    }
    let big = lo > 0.41421357 * hi;
    let num = select(lo, lo - hi, big);
    let den = select(hi, lo + hi, big);
    let base = select(0.0, 0.7853982, big);
    let t = num / den;
    let z = t * t;
    let p = (((0.080537446 * z - 0.13877685) * z + 0.19977711) * z - 0.3333295) * z * t + t;
    var r = base + p;
    r = select(r, 1.5707964 - r, swap);
    r = select(r, 3.1415927 - r, x < 0.0);
    return select(r, -r, y < 0.0);
}

fn corner_angle(a: vec3<f32>, b: vec3<f32>, c: vec3<f32>) -> f32 {
    let u = b - a;
    let v = c - a;
    return atan2_poly(length(cross(u, v)), dot(u, v));
}

// Face f: the three corners' angle forces, summed per node.
fn face_work(f: u32) {
    let idx = faces[f].nodes;
    let rest = faces[f].rest;
    var p = array<vec3<f32>, 3>(p3(idx.x), p3(idx.y), p3(idx.z));
    let n = face_normal(f);
    var out = array<vec3<f32>, 3>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    let g2 = params.face_guard * params.face_guard;
    for (var k = 0u; k < 3u; k = k + 1u) {
        let k1 = (k + 1u) % 3u;
        let k2 = (k + 2u) % 3u;
        let a = p[k];
        let u = p[k1] - a;
        let v = p[k2] - a;
        let lu2 = dot(u, u);
        let lv2 = dot(v, v);
        if (lu2 < g2 || lv2 < g2) {
            continue;
        }
        let gb = -cross(n, u) / lu2;
        let gc = cross(n, v) / lv2;
        let alpha = atan2_poly(length(cross(u, v)), dot(u, v));
        let s = params.face_stiffness * (rest[k] - alpha);
        out[k] = out[k] + (-(gb + gc)) * s;
        out[k1] = out[k1] + gb * s;
        out[k2] = out[k2] + gc * s;
    }
    elem_force[3u * f] = vec4<f32>(out[0], 0.0);
    elem_force[3u * f + 1u] = vec4<f32>(out[1], 0.0);
    elem_force[3u * f + 2u] = vec4<f32>(out[2], 0.0);
}

fn unwrap(raw: f32, previous: f32) -> f32 {
    let tau = 6.283185307179586;
    var diff = raw - previous;
    if (diff < -5.0) {
        diff = diff + tau;
    } else if (diff > 5.0) {
        diff = diff - tau;
    }
    return previous + diff;
}

// A crease skipped by a guard this step exerts nothing (t = 0 makes p3's and p4's 0 too).
fn skip_crease(c: u32) {
    crease_force[2u * c] = vec4<f32>(0.0);
    crease_force[2u * c + 1u] = vec4<f32>(0.0);
}

fn crease_work(c: u32) {
    let cr = creases[c];
    let q1 = p3(cr.p1);
    let q2 = p3(cr.p2);
    let q3 = p3(cr.p3);
    let q4 = p3(cr.p4);
    let n1 = face_normal(cr.face1);
    let n2 = face_normal(cr.face2);
    let e = q4 - q3;
    let len = length(e);
    if (len < params.crease_guard) {
        skip_crease(c);
        return;
    }
    let eh = e / len;
    let x = clamp(dot(n1, n2), -1.0, 1.0);
    let y = dot(cross(n1, eh), n2);
    let th = unwrap(atan2_poly(y, x), theta[c]);
    theta[c] = th;
    let v1 = q1 - q3;
    let v2 = q2 - q3;
    let proj1 = dot(eh, v1);
    let proj2 = dot(eh, v2);
    let h1 = length(cross(eh, v1));
    let h2 = length(cross(eh, v2));
    if (h1 < params.crease_guard || h2 < params.crease_guard) {
        skip_crease(c);
        return;
    }
    let t1 = proj1 / len;
    let t2 = proj2 / len;
    var k = cr.stiffness;
    if (k < 0.0) {
        if (cr.kind == 0u) {
            k = params.fold_stiffness;
        } else {
            k = params.facet_stiffness;
        }
    }
    let mag = cr.rest * k * (cr.goal * params.fold_factor - th);
    let g1 = n1 / h1;
    let g2 = n2 / h2;
    crease_force[2u * c] = vec4<f32>(g1 * mag, t1);
    crease_force[2u * c + 1u] = vec4<f32>(g2 * mag, t2);
}

fn bar_work(b: u32) {
    let bar = bars[b];
    let d = p3(bar.b) - p3(bar.a);
    let l = length(d);
    let k = params.axial_stiffness / bar.rest;
    let c = 2.0 * params.damping * sqrt(k);
    var f = vec3<f32>(0.0);
    if (l != 0.0) {
        f = d * (k * (l - bar.rest) / l);
    }
    f = f + (vel[bar.b].xyz - vel[bar.a].xyz) * c;
    elem_force[3u * params.n_faces + b] = vec4<f32>(f, 0.0);
}

fn index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG;
}

@compute @workgroup_size(WG)
fn elements(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = index(gid, nwg);
    if (i < params.n_faces) {
        face_work(i);
    }
    if (i < params.n_creases) {
        crease_work(i);
    }
    if (i < params.n_bars) {
        bar_work(i);
    }
}

// The force a node item stands for (see the top of the file).
fn item_force(item: u32) -> vec3<f32> {
    let kind = (item >> KIND_SHIFT) & 3u;
    let i = item & INDEX_MASK;
    if (kind == FACE_ITEM) {
        return elem_force[i].xyz;
    }
    if (kind == BAR_ITEM) {
        return elem_force[3u * params.n_faces + i].xyz;
    }
    // kind == CREASE_ITEM
    let a = crease_force[2u * (i >> 2u)];
    let b = crease_force[2u * (i >> 2u) + 1u];
    switch (i & 3u) {
        case 0u: {
            return a.xyz;
        }
        case 1u: {
            return b.xyz;
        }
        case 2u: {
            return -(a.xyz * (1.0 - a.w) + b.xyz * (1.0 - b.w));
        }
        default: {
            return -(a.xyz * a.w + b.xyz * b.w);
        }
    }
}

@compute @workgroup_size(WG)
fn nodes(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = index(gid, nwg);
    if (i >= params.n_nodes) {
        return;
    }
    let r = node_range[i];
    if (r.fixed != 0u) {
        vel[i] = vec4<f32>(0.0);
        return;
    }
    let f = node_force(r);
    let v = vel[i].xyz + f * params.dt;
    vel[i] = vec4<f32>(v, 0.0);
    pos[i] = vec4<f32>(pos[i].xyz + v * params.dt, 0.0);
}

// The sum of a node's items, in their order.
fn node_force(r: NodeRange) -> vec3<f32> {
    var f = vec3<f32>(0.0);
    for (var k = r.begin; k < r.end; k = k + 1u) {
        let item = node_items[k];
        let v = item_force(item);
        if ((item & NEGATE) != 0u) {
            f = f - v;
        } else {
            f = f + v;
        }
    }
    return f;
}

var<workgroup> scratch: array<vec4<f32>, 256>;

// Per node: (|v|², |v|, mean |strain| of its bars, |p|), the strain also to strain_out;
// per workgroup: sums of x and z, max of
// y and w, into partials[workgroup]. A non-finite value propagates into the sums.
@compute @workgroup_size(WG)
fn reduce(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = index(gid, nwg);
    var s = vec4<f32>(0.0);
    if (i < params.n_nodes) {
        let v = vel[i].xyz;
        let vv = dot(v, v);
        var strain = 0.0;
        var n = 0u;
        let r = node_range[i];
        for (var k = r.begin; k < r.end; k = k + 1u) {
            let item = node_items[k];
            if (((item >> KIND_SHIFT) & 3u) == BAR_ITEM) {
                let bar = bars[item & INDEX_MASK];
                let l = length(p3(bar.b) - p3(bar.a));
                strain = strain + abs((l - bar.rest) / bar.rest);
                n = n + 1u;
            }
        }
        if (n > 0u) {
            strain = strain / f32(n);
        }
        strain_out[i] = strain;
        s = vec4<f32>(vv, sqrt(vv), strain, length(p3(i)));
        // NaN fails every comparison: make it visible to the max lanes too.
        if (!(vv == vv) || !(s.w == s.w)) {
            s = vec4<f32>(vv, 3.0e38, strain, 3.0e38);
        }
    }
    scratch[lid] = s;
    workgroupBarrier();
    for (var step = WG / 2u; step > 0u; step = step >> 1u) {
        if (lid < step) {
            let a = scratch[lid];
            let b = scratch[lid + step];
            scratch[lid] = vec4<f32>(a.x + b.x, max(a.y, b.y), a.z + b.z, max(a.w, b.w));
        }
        workgroupBarrier();
    }
    if (lid == 0u) {
        partials[wid.x + wid.y * nwg.x] = scratch[0];
    }
}

@group(0) @binding(12) var<storage, read_write> model_pos: array<vec4<f32>>;
@group(0) @binding(13) var<storage, read> node_at: array<u32>;

// Where the solver renumbered the nodes (layout::Packed): the positions copied into model
// order, for renderers that draw with the mesh's own indices.
@compute @workgroup_size(WG)
fn publish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = index(gid, nwg);
    if (i < params.n_nodes) {
        model_pos[i] = pos[node_at[i]];
    }
}

// ---------------------------------------------------------------------------------------
// Self-contact (bar-hinge's contact::explicit; the CPU twin of each piece is named there).
//
// Per step with contact, four dispatches: elements (as above), contact_pairs (a thread per
// listed pair: its closest features, distance and barrier gradient at the step's starting
// positions, into pair_force[4k + a] for its node a: the force in xyz, the pair's gap
// d − h/2 in w), then nodes_contact (a thread per node: the step of `nodes`, plus the sum of
// its pairs' forces, v += F_c dt, x += F_c dt², and its displacement limited to
// 0.45 × its smallest gap, to step_cap, and to what keeps it within drift_cap of where the
// pairs were found; each workgroup's momentum lost to the limits summed into pair_force),
// and contact_give_back (that momentum back to every node as one uniform velocity). The pairs come from the CPU (found every few batches); node i's pair
// slots are contact_items[contact_offsets[i] .. contact_offsets[i + 1]], each 4 × pair +
// slot, in the pairs' order.

struct ContactParams {
    // The sheet thickness h (model units).
    thickness: f32,
    // h / 2: no pair comes closer.
    core: f32,
    // κ, the barrier's energy scale.
    stiffness: f32,
    // The most a node moves in one step.
    step_cap: f32,
    // The farthest a node goes from its anchor (where the pairs were found).
    drift_cap: f32,
    n_pairs: u32,
    // pair_force[lost_at + g]: the momentum the limits took in nodes_contact's workgroup g
    // (xyz; w counts its fixed nodes).
    lost_at: u32,
    n_groups: u32,
}

// Node 0 against the triangle of nodes 1, 2, 3 (kind 0), or the segment of nodes 0, 1
// against that of nodes 2, 3 (kind 1); eps is the edge–edge mollifier's threshold.
struct ContactPair {
    nodes: vec4<u32>,
    kind: u32,
    eps: f32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(16) var<uniform> contact: ContactParams;
@group(0) @binding(17) var<storage, read> pairs: array<ContactPair>;
@group(0) @binding(18) var<storage, read_write> pair_force: array<vec4<f32>>;
@group(0) @binding(19) var<storage, read> contact_offsets: array<u32>;
@group(0) @binding(20) var<storage, read> contact_items: array<u32>;
@group(0) @binding(21) var<storage, read> anchor: array<vec4<f32>>;

const VERTEX_FACE: u32 = 0u;
// f32 stands for "no gap limit".
const NO_GAP: f32 = 3.0e38;

// The closest-feature distances (Near, point_triangle, segment_segment) are in
// distance.wgsl, compiled with this file.

// κ B and its derivative with respect to the squared distance s, for h/2 < d < h
// (barrier::Barrier::of_squared).
fn barrier_of_squared(s: f32, d: f32) -> vec2<f32> {
    let gap = contact.thickness - contact.core;
    let t = (d - contact.core) / gap;
    let ln = log(t);
    let b = -(t - 1.0) * (t - 1.0) * ln;
    let b1 = -2.0 * (t - 1.0) * ln - (t - 1.0) * (t - 1.0) / t;
    let t1 = 0.5 / (gap * d);
    return vec2<f32>(contact.stiffness * b, contact.stiffness * b1 * t1);
}

// One listed pair at the step's starting positions (explicit::pair_gradient, negated).
@compute @workgroup_size(WG)
fn contact_pairs(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = index(gid, nwg);
    if (k >= contact.n_pairs) {
        return;
    }
    let p = pairs[k];
    let x0 = p3(p.nodes.x);
    let x1 = p3(p.nodes.y);
    let x2 = p3(p.nodes.z);
    let x3 = p3(p.nodes.w);
    var near: Near;
    if (p.kind == VERTEX_FACE) {
        near = point_triangle(x0, x1, x2, x3);
    } else {
        near = segment_segment(x0, x1, x2, x3);
    }
    let s = dot(near.r, near.r);
    let d = sqrt(s);
    let gap = max(d - contact.core, 0.0);
    var g = array<vec3<f32>, 4>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    if (d > contact.core && d < contact.thickness) {
        let be = barrier_of_squared(s, d);
        let ds = array<vec3<f32>, 4>(
            2.0 * near.w.x * near.r,
            2.0 * near.w.y * near.r,
            2.0 * near.w.z * near.r,
            2.0 * near.w.w * near.r,
        );
        if (p.kind == VERTEX_FACE) {
            for (var a = 0u; a < 4u; a = a + 1u) {
                g[a] = be.y * ds[a];
            }
        } else {
            // IPC's mollifier m(c), c = |u × v|², and its gradient (barrier::mollifier).
            let u = x1 - x0;
            let v = x3 - x2;
            let uu = dot(u, u);
            let uv = dot(u, v);
            let vv = dot(v, v);
            let cu = cross(u, v);
            let c = dot(cu, cu);
            var m = 1.0;
            var m1 = 0.0;
            if (c < p.eps && p.eps > 0.0) {
                let q = c / p.eps;
                m = (2.0 - q) * q;
                m1 = (2.0 - 2.0 * q) / p.eps;
            }
            let du = 2.0 * (vv * u - uv * v);
            let dv = 2.0 * (uu * v - uv * u);
            let dc = array<vec3<f32>, 4>(-du, du, -dv, dv);
            for (var a = 0u; a < 4u; a = a + 1u) {
                g[a] = m * be.y * ds[a] + m1 * dc[a] * be.x;
            }
        }
    }
    for (var a = 0u; a < 4u; a = a + 1u) {
        pair_force[4u * k + a] = vec4<f32>(-g[a], gap);
    }
}

// Partial sums of one workgroup's momentum.
var<workgroup> lost_part: array<vec4<f32>, WG>;

// lost_part[0] = the sum of lost_part[0 .. WG], in a fixed tree order. Every invocation of
// the workgroup calls it.
fn sum_lost_part(li: u32) {
    for (var s = WG / 2u; s > 0u; s = s / 2u) {
        workgroupBarrier();
        if (li < s) {
            lost_part[li] = lost_part[li] + lost_part[li + s];
        }
    }
    workgroupBarrier();
}

// A node's step with contact (explicit::ExplicitContact::correct, with every pair measured),
// and its workgroup's sum of the momentum the limits took, into pair_force[lost_at + g].
@compute @workgroup_size(WG)
fn nodes_contact(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let i = index(gid, nwg);
    var lost = vec4<f32>(0.0);
    if (i < params.n_nodes) {
        lost = node_contact(i);
    }
    lost_part[li] = lost;
    sum_lost_part(li);
    if (li == 0u) {
        pair_force[contact.lost_at + wid.x + wid.y * nwg.x] = lost_part[0];
    }
}

// One node's step with contact; returns the velocity its limit took (xyz), w = 1 for a
// fixed node.
fn node_contact(i: u32) -> vec4<f32> {
    let r = node_range[i];
    if (r.fixed != 0u) {
        vel[i] = vec4<f32>(0.0);
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    let f = node_force(r);
    let x0 = pos[i].xyz;
    let v = vel[i].xyz + f * params.dt;
    let x1 = x0 + v * params.dt;
    var fc = vec3<f32>(0.0);
    var gap = NO_GAP;
    for (var k = contact_offsets[i]; k < contact_offsets[i + 1u]; k = k + 1u) {
        let q = pair_force[contact_items[k]];
        fc = fc + q.xyz;
        gap = min(gap, q.w);
    }
    let drift = length(x0 - anchor[i].xyz);
    let cap = max(min(min(contact.step_cap, 0.45 * gap), contact.drift_cap - drift), 0.0);
    var vc = v + fc * params.dt;
    var dx = (x1 - x0) + fc * params.dt * params.dt;
    let len = length(dx);
    var lost = vec3<f32>(0.0);
    if (len > cap) {
        let wanted = vc;
        dx = dx * (cap / len);
        vc = dx / params.dt;
        lost = vc - wanted;
    }
    vel[i] = vec4<f32>(vc, 0.0);
    pos[i] = vec4<f32>(x0 + dx, 0.0);
    return vec4<f32>(lost, 0.0);
}

// The momentum back to every node (explicit::give_back_momentum): each workgroup adds up
// nodes_contact's workgroup sums itself, in one fixed order (so every workgroup finds the
// same total), and gives its nodes −Σ lost / n as velocity and that times dt as motion;
// nothing when a node is fixed.
@compute @workgroup_size(WG)
fn contact_give_back(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    var s = vec4<f32>(0.0);
    for (var g = li; g < contact.n_groups; g = g + WG) {
        s = s + pair_force[contact.lost_at + g];
    }
    lost_part[li] = s;
    sum_lost_part(li);
    let t = lost_part[0];
    let i = index(gid, nwg);
    if (i >= params.n_nodes || t.w != 0.0) {
        return;
    }
    let u = vec4<f32>(-t.xyz / f32(params.n_nodes), 0.0);
    vel[i] = vel[i] + u;
    pos[i] = pos[i] + u * params.dt;
}
