// Matrix-free preconditioned conjugate gradients in f64 (needs SHADER_F64), the twin of
// bar_hinge::ElementSystem::solve_cg: the Newton matrix kept as element blocks, each node
// gathering its own rows over its incidence lists (no atomics), 3×3 block-Jacobi
// preconditioner, deterministic two-level reductions. The host records many iterations per
// submission; once `done` is set every later dispatch of the batch changes nothing.

struct Dims {
    nodes: u32,
    // Workgroups of the per-node kernels (partial sums per reduction).
    groups: u32,
    // Offsets into `topo` of: node_bars offsets, items; node_faces offsets, items;
    // node_creases offsets, items; bar, face, crease node lists; the free flags.
    nb_off: u32,
    nb_items: u32,
    nf_off: u32,
    nf_items: u32,
    nc_off: u32,
    nc_items: u32,
    bars: u32,
    faces: u32,
    creases: u32,
    free: u32,
}

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> topo: array<u32>;
@group(0) @binding(2) var<storage, read> bar_blocks: array<f64>;
@group(0) @binding(3) var<storage, read> face_blocks: array<f64>;
@group(0) @binding(4) var<storage, read> crease_blocks: array<f64>;
// x, r, z, p, ap (3 nodes each), then the inverted diagonal blocks (9 nodes).
@group(0) @binding(5) var<storage, read_write> vecs: array<f64>;
// The scalars (S_* below), then two arrays of `groups` partial sums.
@group(0) @binding(6) var<storage, read_write> scal: array<f64>;

const WG: u32 = 256u;
const S_RZ: u32 = 0u;
const S_PAP: u32 = 1u;
const S_ALPHA: u32 = 2u;
const S_BETA: u32 = 3u;
const S_RR: u32 = 4u;
const S_BB: u32 = 5u;
const S_THRESHOLD: u32 = 6u;
const S_MU: u32 = 7u;
// 0 running, 1 converged, 2 pᵀAp ≤ 0 or not finite.
const S_DONE: u32 = 8u;
const S_ITERATIONS: u32 = 9u;
const S_TOL2: u32 = 10u;
const S_PARTIALS: u32 = 16u;

const V_X: u32 = 0u;
const V_R: u32 = 1u;
const V_Z: u32 = 2u;
const V_P: u32 = 3u;
const V_AP: u32 = 4u;
const V_PRE: u32 = 5u;

var<workgroup> red_a: array<f64, 256>;
var<workgroup> red_b: array<f64, 256>;

fn base(v: u32) -> u32 {
    return 3u * dims.nodes * v;
}

fn load(v: u32, j: u32) -> vec3<f64> {
    let o = base(v) + 3u * j;
    return vec3<f64>(vecs[o], vecs[o + 1u], vecs[o + 2u]);
}

fn store(v: u32, j: u32, a: vec3<f64>) {
    let o = base(v) + 3u * j;
    vecs[o] = a.x;
    vecs[o + 1u] = a.y;
    vecs[o + 2u] = a.z;
}

fn block_index(m: u32, a: u32, b: u32) -> u32 {
    return a * m - (a * a - a) / 2u + (b - a);
}

fn running() -> bool {
    return scal[S_DONE] == 0.0lf;
}

// A 3×3 block, row-major, times v (or its transpose times v).
fn mul3(m: array<f64, 9>, v: vec3<f64>, t: bool) -> vec3<f64> {
    if t {
        return vec3<f64>(
            m[0] * v.x + m[3] * v.y + m[6] * v.z,
            m[1] * v.x + m[4] * v.y + m[7] * v.z,
            m[2] * v.x + m[5] * v.y + m[8] * v.z);
    }
    return vec3<f64>(
        m[0] * v.x + m[1] * v.y + m[2] * v.z,
        m[3] * v.x + m[4] * v.y + m[5] * v.z,
        m[6] * v.x + m[7] * v.y + m[8] * v.z);
}

// The 3×3 block at offset o of each block array.
fn bar_block(o: u32) -> array<f64, 9> {
    var m: array<f64, 9>;
    for (var q = 0u; q < 9u; q++) {
        m[q] = bar_blocks[o + q];
    }
    return m;
}

fn face_block(o: u32) -> array<f64, 9> {
    var m: array<f64, 9>;
    for (var q = 0u; q < 9u; q++) {
        m[q] = face_blocks[o + q];
    }
    return m;
}

fn crease_block(o: u32) -> array<f64, 9> {
    var m: array<f64, 9>;
    for (var q = 0u; q < 9u; q++) {
        m[q] = crease_blocks[o + q];
    }
    return m;
}

// Node i's rows of (A + μ I) v, v being vector `src`.
fn row(i: u32, src: u32) -> vec3<f64> {
    var y = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
    let xi = load(src, i);
    for (var k = topo[dims.nb_off + i]; k < topo[dims.nb_off + i + 1u]; k++) {
        let item = topo[dims.nb_items + k];
        let bar = item >> 1u;
        let other = topo[dims.bars + 2u * bar + 1u - (item & 1u)];
        y += mul3(bar_block(9u * bar), xi - load(src, other), false);
    }
    for (var k = topo[dims.nf_off + i]; k < topo[dims.nf_off + i + 1u]; k++) {
        let item = topo[dims.nf_items + k];
        let f = item >> 2u;
        let a = item & 3u;
        for (var b = 0u; b < 3u; b++) {
            let j = topo[dims.faces + 3u * f + b];
            let o = 54u * f + 9u * block_index(3u, min(a, b), max(a, b));
            y += mul3(face_block(o), load(src, j), a > b);
        }
    }
    for (var k = topo[dims.nc_off + i]; k < topo[dims.nc_off + i + 1u]; k++) {
        let item = topo[dims.nc_items + k];
        let c = item >> 2u;
        let a = item & 3u;
        for (var b = 0u; b < 4u; b++) {
            let j = topo[dims.creases + 4u * c + b];
            let o = 90u * c + 9u * block_index(4u, min(a, b), max(a, b));
            y += mul3(crease_block(o), load(src, j), a > b);
        }
    }
    return y + scal[S_MU] * xi;
}

fn is_free(i: u32) -> bool {
    return topo[dims.free + i] != 0u;
}

// z = M⁻¹ r at node i.
fn precondition(i: u32, r: vec3<f64>) -> vec3<f64> {
    let o = base(V_PRE) + 9u * i;
    return vec3<f64>(
        vecs[o] * r.x + vecs[o + 1u] * r.y + vecs[o + 2u] * r.z,
        vecs[o + 3u] * r.x + vecs[o + 4u] * r.y + vecs[o + 5u] * r.z,
        vecs[o + 6u] * r.x + vecs[o + 7u] * r.y + vecs[o + 8u] * r.z);
}

// Sums red_a (and red_b) over the workgroup into the partials of group g.
fn partial_sums(l: u32, g: u32, two: bool) {
    for (var s = WG / 2u; s > 0u; s >>= 1u) {
        workgroupBarrier();
        if l < s {
            red_a[l] += red_a[l + s];
            red_b[l] += red_b[l + s];
        }
    }
    if l == 0u {
        scal[S_PARTIALS + g] = red_a[0];
        if two {
            scal[S_PARTIALS + dims.groups + g] = red_b[0];
        }
    }
}

// Sums the partials (one workgroup): red_a[0] = the first array's sum, red_b[0] the second's.
fn total(l: u32) {
    var a = 0.0lf;
    var b = 0.0lf;
    for (var g = l; g < dims.groups; g += WG) {
        a += scal[S_PARTIALS + g];
        b += scal[S_PARTIALS + dims.groups + g];
    }
    red_a[l] = a;
    red_b[l] = b;
    for (var s = WG / 2u; s > 0u; s >>= 1u) {
        workgroupBarrier();
        if l < s {
            red_a[l] += red_a[l + s];
            red_b[l] += red_b[l + s];
        }
    }
    workgroupBarrier();
}

// Each free node's diagonal block plus μ I, inverted as bar_hinge's invert3 does (the
// identity where it is singular); zero at fixed nodes.
@compute @workgroup_size(256)
fn precond(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= dims.nodes {
        return;
    }
    var m: array<f64, 9>;
    for (var k = 0u; k < 9u; k++) {
        m[k] = 0.0lf;
    }
    for (var k = topo[dims.nb_off + i]; k < topo[dims.nb_off + i + 1u]; k++) {
        let b = bar_block(9u * (topo[dims.nb_items + k] >> 1u));
        for (var q = 0u; q < 9u; q++) {
            m[q] += b[q];
        }
    }
    for (var k = topo[dims.nf_off + i]; k < topo[dims.nf_off + i + 1u]; k++) {
        let item = topo[dims.nf_items + k];
        let a = item & 3u;
        let b = face_block(54u * (item >> 2u) + 9u * block_index(3u, a, a));
        for (var q = 0u; q < 9u; q++) {
            m[q] += b[q];
        }
    }
    for (var k = topo[dims.nc_off + i]; k < topo[dims.nc_off + i + 1u]; k++) {
        let item = topo[dims.nc_items + k];
        let a = item & 3u;
        let b = crease_block(90u * (item >> 2u) + 9u * block_index(4u, a, a));
        for (var q = 0u; q < 9u; q++) {
            m[q] += b[q];
        }
    }
    let mu = scal[S_MU];
    m[0] += mu;
    m[4] += mu;
    m[8] += mu;
    let o = base(V_PRE) + 9u * i;
    if !is_free(i) {
        for (var q = 0u; q < 9u; q++) {
            vecs[o + q] = 0.0lf;
        }
        return;
    }
    var c: array<f64, 9>;
    c[0] = m[4] * m[8] - m[5] * m[7];
    c[1] = m[2] * m[7] - m[1] * m[8];
    c[2] = m[1] * m[5] - m[2] * m[4];
    c[3] = m[5] * m[6] - m[3] * m[8];
    c[4] = m[0] * m[8] - m[2] * m[6];
    c[5] = m[2] * m[3] - m[0] * m[5];
    c[6] = m[3] * m[7] - m[4] * m[6];
    c[7] = m[1] * m[6] - m[0] * m[7];
    c[8] = m[0] * m[4] - m[1] * m[3];
    let det = m[0] * c[0] + m[1] * c[3] + m[2] * c[6];
    var scale = 0.0lf;
    for (var q = 0u; q < 9u; q++) {
        scale = max(scale, abs(m[q]));
    }
    let singular = abs(det) <= 1e-300lf || abs(det) <= 1e-14lf * scale * scale * scale;
    for (var q = 0u; q < 9u; q++) {
        if singular {
            vecs[o + q] = select(0.0lf, 1.0lf, q % 4u == 0u);
        } else {
            vecs[o + q] = c[q] / det;
        }
    }
}

// x = 0, r = b (written into r by the host), z = M⁻¹ r, p = z; partial sums of rᵀz and rᵀr.
@compute @workgroup_size(256)
fn start(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) l: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    let i = gid.x;
    var a = 0.0lf;
    var b = 0.0lf;
    if i < dims.nodes {
        let r = load(V_R, i);
        let z = precondition(i, r);
        store(V_X, i, vec3<f64>(0.0lf, 0.0lf, 0.0lf));
        store(V_Z, i, z);
        store(V_P, i, z);
        a = dot(r, z);
        b = dot(r, r);
    }
    red_a[l] = a;
    red_b[l] = b;
    partial_sums(l, wid.x, true);
}

@compute @workgroup_size(256)
fn reduce_start(@builtin(local_invocation_index) l: u32) {
    total(l);
    if l == 0u {
        let bb = red_b[0];
        scal[S_RZ] = red_a[0];
        scal[S_RR] = bb;
        scal[S_BB] = bb;
        scal[S_THRESHOLD] = scal[S_TOL2] * bb;
        scal[S_ITERATIONS] = 0.0lf;
        scal[S_DONE] = select(0.0lf, 1.0lf, bb == 0.0lf);
    }
}

// ap = (A + μ I) p; partial sums of pᵀ ap.
@compute @workgroup_size(256)
fn matvec(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) l: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    let i = gid.x;
    var a = 0.0lf;
    if i < dims.nodes && running() {
        var y = vec3<f64>(0.0lf, 0.0lf, 0.0lf);
        if is_free(i) {
            y = row(i, V_P);
        }
        store(V_AP, i, y);
        a = dot(load(V_P, i), y);
    }
    red_a[l] = a;
    red_b[l] = 0.0lf;
    partial_sums(l, wid.x, false);
}

@compute @workgroup_size(256)
fn reduce_alpha(@builtin(local_invocation_index) l: u32) {
    total(l);
    if l == 0u && running() {
        let pap = red_a[0];
        scal[S_PAP] = pap;
        // Not > 0, or infinite (inf − inf is NaN, which is not 0).
        if !(pap > 0.0lf) || !(pap - pap == 0.0lf) {
            scal[S_DONE] = 2.0lf;
            scal[S_ALPHA] = 0.0lf;
        } else {
            scal[S_ALPHA] = scal[S_RZ] / pap;
        }
    }
}

// x += α p, r −= α ap, z = M⁻¹ r; partial sums of rᵀz and rᵀr.
@compute @workgroup_size(256)
fn update(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) l: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    let i = gid.x;
    var a = 0.0lf;
    var b = 0.0lf;
    if i < dims.nodes && running() {
        let alpha = scal[S_ALPHA];
        let p = load(V_P, i);
        store(V_X, i, load(V_X, i) + alpha * p);
        let r = load(V_R, i) - alpha * load(V_AP, i);
        store(V_R, i, r);
        let z = precondition(i, r);
        store(V_Z, i, z);
        a = dot(r, z);
        b = dot(r, r);
    }
    red_a[l] = a;
    red_b[l] = b;
    partial_sums(l, wid.x, true);
}

@compute @workgroup_size(256)
fn reduce_beta(@builtin(local_invocation_index) l: u32) {
    total(l);
    if l == 0u && running() {
        let rz_new = red_a[0];
        let rr = red_b[0];
        scal[S_RR] = rr;
        scal[S_ITERATIONS] += 1.0lf;
        if rr <= scal[S_THRESHOLD] {
            scal[S_DONE] = 1.0lf;
        } else {
            scal[S_BETA] = rz_new / scal[S_RZ];
            scal[S_RZ] = rz_new;
        }
    }
}

// p = z + β p.
@compute @workgroup_size(256)
fn direction(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i < dims.nodes && running() {
        store(V_P, i, load(V_Z, i) + scal[S_BETA] * load(V_P, i));
    }
}
