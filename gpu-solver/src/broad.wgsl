// The contact pairs' broad phase on the GPU (broad.rs drives it): every vertex–triangle and
// edge–edge pair within `reach` at the positions now, by bar-hinge's Contact::pairs rules and
// in its order, and each node's list of its pair slots. Integer atomics only (counts and
// cursors); every list an atomic fills in arbitrary order is sorted before it is used, so the
// result does not depend on the scheduling.
//
// A sort-based uniform grid. Each triangle's box, inflated by reach, and each edge's, inflated
// by reach / 2, is entered in every cell it overlaps (cells 1 / inv_cell wide): the entries are
// counted per primitive (grid_count), the counts scanned, the entries written in primitive
// order (grid_fill, which also counts them per hash bucket), the buckets scanned and the
// entries scattered into bucket order (grid_scatter). A vertex looks up its own cell among the
// triangles' entries; an edge looks up every cell of its box among the edges' entries and
// takes a later edge only from the first cell both boxes share, so nothing is found twice.
// Pairs are counted per query (pairs_count: vertices in model order, then edges), the counts
// scanned, the pairs written and each query's run sorted by partner (pairs_write): vertex–face
// pairs by vertex then triangle, edge–edge pairs by edge then partner. Then each node's slots
// 4 × pair + a are counted (slots_count), scanned, written (slots_fill) and sorted
// (slots_sort). scan_* is a three-pass exclusive scan of whichever array its group binds.
// looks measures the drift since the pairs were found and the motion since the last look.
//
// This file is compiled with distance.wgsl (point_triangle, segment_segment).

const WG: u32 = 256u;
// Cells per axis are offset by HALF and clamped within 21 bits (bar-hinge's broad::Grid).
const HALF: f32 = 1048576.0;
const VERTEX_FACE: u32 = 0u;
const EDGE_EDGE: u32 = 1u;

struct BroadParams {
    n_nodes: u32,
    n_faces: u32,
    n_edges: u32,
    // The hash table's length − 1 (a power of two).
    table_mask: u32,
    inv_cell: f32,
    // Pairs closer than this are listed.
    reach: f32,
    // h: pairs closer than this at rest are left out.
    thickness: f32,
    n_entries: u32,
    n_pairs: u32,
    // A primitive over this many cells (a box far larger than the grid's cells: a bar much
    // longer than the mesh's mean element, or a diverging state) stops the search: status[0]
    // is set and the caller searches on the CPU instead. At most 4,096, and small enough
    // that no count of all the entries overflows 32 bits.
    max_cells: u32,
    _pad1: u32,
    _pad2: u32,
}

struct ScanParams {
    n: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// solver.wgsl's ContactPair.
struct BroadPair {
    nodes: vec4<u32>,
    kind: u32,
    eps: f32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> bp: BroadParams;
// Positions, GPU order.
@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
// Rest positions, model order.
@group(0) @binding(2) var<storage, read> rest: array<vec4<f32>>;
// Model node → GPU node.
@group(0) @binding(3) var<storage, read> node_at: array<u32>;
// Model nodes of the triangles, then of the edges (z = y), w = 0 and 1.
@group(0) @binding(4) var<storage, read> prims: array<vec4<u32>>;
// Per primitive: its cells, scanned to its first entry (n_faces + n_edges + 1).
@group(0) @binding(5) var<storage, read_write> prim_cells: array<atomic<u32>>;
// (cell x, y, z offset by HALF, primitive), primitive order.
@group(0) @binding(6) var<storage, read_write> entries: array<vec4<u32>>;
// Per bucket: its entries, scanned to its first (table + 1).
@group(0) @binding(7) var<storage, read_write> buckets: array<atomic<u32>>;
// Per bucket: the next free place while scattering (starts as a copy of buckets).
@group(0) @binding(8) var<storage, read_write> cursor: array<atomic<u32>>;
// The entries in bucket order.
@group(0) @binding(9) var<storage, read_write> sorted: array<vec4<u32>>;
// Per query: its pairs, scanned to its first (n_nodes + n_edges + 1).
@group(0) @binding(10) var<storage, read_write> query_pairs: array<atomic<u32>>;
@group(0) @binding(11) var<storage, read_write> out_pairs: array<BroadPair>;
// Each pair's partner (triangle or edge index): its query's sort key.
@group(0) @binding(12) var<storage, read_write> partner: array<u32>;
// [0]: a primitive spanned more than MAX_CELLS cells.
@group(0) @binding(13) var<storage, read_write> status: array<atomic<u32>>;
// Per GPU node: its slots, scanned to its first (n_nodes + 1): solver.wgsl's contact_offsets.
@group(0) @binding(14) var<storage, read_write> node_slots: array<atomic<u32>>;
@group(0) @binding(15) var<storage, read_write> slot_cursor: array<atomic<u32>>;
// solver.wgsl's contact_items.
@group(0) @binding(16) var<storage, read_write> items: array<u32>;
// Where the nodes were when the pairs were found, and at the last look (GPU order).
@group(0) @binding(17) var<storage, read> anchor: array<vec4<f32>>;
@group(0) @binding(18) var<storage, read_write> last: array<vec4<f32>>;
// [0]: the largest drift from anchor; [1]: the largest motion since the last look.
@group(0) @binding(19) var<storage, read_write> looks: array<f32>;
@group(0) @binding(20) var<uniform> scan: ScanParams;
@group(0) @binding(21) var<storage, read_write> scan_data: array<atomic<u32>>;
@group(0) @binding(22) var<storage, read_write> scan_sums: array<u32>;

var<workgroup> shared_u: array<u32, WG>;
var<workgroup> shared_f: array<vec2<f32>, WG>;

fn thread(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG;
}

fn n_prims() -> u32 {
    return bp.n_faces + bp.n_edges;
}

// Position of model node i.
fn at(i: u32) -> vec3<f32> {
    return pos[node_at[i]].xyz;
}

struct Box {
    lo: vec3<f32>,
    hi: vec3<f32>,
}

fn finite(v: vec3<f32>) -> bool {
    return all(abs(v) < vec3<f32>(1e30));
}

// Primitive p's box, inflated as the grid enters it.
fn prim_box(p: u32) -> Box {
    let q = prims[p];
    let a = at(q.x);
    let b = at(q.y);
    let c = at(q.z);
    var r = bp.reach;
    if (p >= bp.n_faces) {
        r = 0.5 * bp.reach;
    }
    return Box(min(min(a, b), c) - vec3<f32>(r), max(max(a, b), c) + vec3<f32>(r));
}

fn cell_of(v: vec3<f32>) -> vec3<u32> {
    let c = clamp(floor(v * bp.inv_cell), vec3<f32>(-HALF + 1.0), vec3<f32>(HALF - 2.0));
    return vec3<u32>(c + vec3<f32>(HALF));
}

fn bucket_of(c: vec3<u32>, grid: u32) -> u32 {
    var h = c.x * 0x9e3779b1u ^ c.y * 0x85ebca77u ^ c.z * 0xc2b2ae3du ^ grid * 0x27d4eb2fu;
    h = h ^ (h >> 15u);
    h = h * 0x2c1b3c6du;
    h = h ^ (h >> 12u);
    return h & bp.table_mask;
}

fn grid_of(p: u32) -> u32 {
    return u32(p >= bp.n_faces);
}

// The cells of a box: (lo, spans), spans zero where it is not finite or too large.
fn cells_of(b: Box) -> array<vec3<u32>, 2> {
    if (!finite(b.lo) || !finite(b.hi)) {
        return array<vec3<u32>, 2>(vec3<u32>(0u), vec3<u32>(0u));
    }
    let lo = cell_of(b.lo);
    let span = cell_of(b.hi) - lo + vec3<u32>(1u);
    let most = bp.max_cells;
    if (span.x > most || span.y > most || span.z > most
        || span.x * span.y > most || span.x * span.y * span.z > most) {
        atomicMax(&status[0], 1u);
        return array<vec3<u32>, 2>(lo, vec3<u32>(0u));
    }
    return array<vec3<u32>, 2>(lo, span);
}

@compute @workgroup_size(WG)
fn grid_count(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = thread(gid, nwg);
    if (p >= n_prims()) {
        return;
    }
    let s = cells_of(prim_box(p))[1];
    atomicStore(&prim_cells[p], s.x * s.y * s.z);
}

@compute @workgroup_size(WG)
fn grid_fill(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = thread(gid, nwg);
    if (p >= n_prims()) {
        return;
    }
    let c = cells_of(prim_box(p));
    var k = atomicLoad(&prim_cells[p]);
    let grid = grid_of(p);
    for (var z = 0u; z < c[1].z; z = z + 1u) {
        for (var y = 0u; y < c[1].y; y = y + 1u) {
            for (var x = 0u; x < c[1].x; x = x + 1u) {
                let cell = c[0] + vec3<u32>(x, y, z);
                entries[k] = vec4<u32>(cell, p);
                atomicAdd(&buckets[bucket_of(cell, grid)], 1u);
                k = k + 1u;
            }
        }
    }
}

@compute @workgroup_size(WG)
fn grid_scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let e = thread(gid, nwg);
    if (e >= bp.n_entries) {
        return;
    }
    let entry = entries[e];
    let b = bucket_of(entry.xyz, grid_of(entry.w));
    sorted[atomicAdd(&cursor[b], 1u)] = entry;
}

fn overlaps(a: Box, b: Box) -> bool {
    return all(a.lo <= b.hi) && all(b.lo <= a.hi);
}

fn sq(n: Near) -> f32 {
    return dot(n.r, n.r);
}

fn rest_at(i: u32) -> vec3<f32> {
    return rest[i].xyz;
}

// Query q's pairs: counted (write false), or written from `first` and sorted by partner.
fn query(q: u32, write: bool, first: u32) -> u32 {
    var n = 0u;
    let r2 = bp.reach * bp.reach;
    let h2 = bp.thickness * bp.thickness;
    if (q < bp.n_nodes) {
        // Vertex q against the triangles whose boxes hold it.
        let v = at(q);
        if (!finite(v)) {
            return 0u;
        }
        let cell = cell_of(v);
        let b = bucket_of(cell, 0u);
        for (var k = atomicLoad(&buckets[b]); k < atomicLoad(&buckets[b + 1u]); k = k + 1u) {
            let e = sorted[k];
            if (any(e.xyz != cell) || e.w >= bp.n_faces) {
                continue;
            }
            let t = prims[e.w].xyz;
            if (any(t == vec3<u32>(q))) {
                continue;
            }
            let box = prim_box(e.w);
            if (!(all(box.lo <= v) && all(v <= box.hi))) {
                continue;
            }
            if (sq(point_triangle(v, at(t.x), at(t.y), at(t.z))) >= r2) {
                continue;
            }
            if (sq(point_triangle(rest_at(q), rest_at(t.x), rest_at(t.y), rest_at(t.z))) < h2) {
                continue;
            }
            if (write) {
                place(first, n, e.w, BroadPair(
                    vec4<u32>(node_at[q], node_at[t.x], node_at[t.y], node_at[t.z]),
                    VERTEX_FACE, 0.0, 0u, 0u));
            }
            n = n + 1u;
        }
        return n;
    }
    // Edge ie against the later edges whose boxes overlap its own, each from the first
    // cell both boxes share.
    let ie = q - bp.n_nodes;
    let pe = bp.n_faces + ie;
    let qb = prim_box(pe);
    let c = cells_of(qb);
    let a = prims[pe].xy;
    for (var z = 0u; z < c[1].z; z = z + 1u) {
        for (var y = 0u; y < c[1].y; y = y + 1u) {
            for (var x = 0u; x < c[1].x; x = x + 1u) {
                let cell = c[0] + vec3<u32>(x, y, z);
                let b = bucket_of(cell, 1u);
                for (var k = atomicLoad(&buckets[b]); k < atomicLoad(&buckets[b + 1u]); k = k + 1u) {
                    let e = sorted[k];
                    if (any(e.xyz != cell) || e.w <= pe) {
                        continue;
                    }
                    let fb = prim_box(e.w);
                    if (!overlaps(qb, fb) || any(max(c[0], cell_of(fb.lo)) != cell)) {
                        continue;
                    }
                    let o = prims[e.w].xy;
                    if (a.x == o.x || a.x == o.y || a.y == o.x || a.y == o.y) {
                        continue;
                    }
                    if (sq(segment_segment(at(a.x), at(a.y), at(o.x), at(o.y))) >= r2) {
                        continue;
                    }
                    let r0 = rest_at(a.x);
                    let r1 = rest_at(a.y);
                    let r2_ = rest_at(o.x);
                    let r3 = rest_at(o.y);
                    if (sq(segment_segment(r0, r1, r2_, r3)) < h2) {
                        continue;
                    }
                    if (write) {
                        let eps = 1e-3 * dot(r1 - r0, r1 - r0) * dot(r3 - r2_, r3 - r2_);
                        place(first, n, e.w - bp.n_faces, BroadPair(
                            vec4<u32>(node_at[a.x], node_at[a.y], node_at[o.x], node_at[o.y]),
                            EDGE_EDGE, eps, 0u, 0u));
                    }
                    n = n + 1u;
                }
            }
        }
    }
    return n;
}

// Puts the query's n-th pair into its run from `first`, keeping the run sorted by partner.
fn place(first: u32, n: u32, key: u32, p: BroadPair) {
    var k = first + n;
    while (k > first && partner[k - 1u] > key) {
        partner[k] = partner[k - 1u];
        out_pairs[k] = out_pairs[k - 1u];
        k = k - 1u;
    }
    partner[k] = key;
    out_pairs[k] = p;
}

@compute @workgroup_size(WG)
fn pairs_count(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let q = thread(gid, nwg);
    if (q >= bp.n_nodes + bp.n_edges) {
        return;
    }
    atomicStore(&query_pairs[q], query(q, false, 0u));
}

@compute @workgroup_size(WG)
fn pairs_write(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let q = thread(gid, nwg);
    if (q >= bp.n_nodes + bp.n_edges) {
        return;
    }
    query(q, true, atomicLoad(&query_pairs[q]));
}

@compute @workgroup_size(WG)
fn slots_count(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = thread(gid, nwg);
    if (k >= bp.n_pairs) {
        return;
    }
    let n = out_pairs[k].nodes;
    atomicAdd(&node_slots[n.x], 1u);
    atomicAdd(&node_slots[n.y], 1u);
    atomicAdd(&node_slots[n.z], 1u);
    atomicAdd(&node_slots[n.w], 1u);
}

@compute @workgroup_size(WG)
fn slots_fill(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = thread(gid, nwg);
    if (k >= bp.n_pairs) {
        return;
    }
    let n = out_pairs[k].nodes;
    items[atomicAdd(&slot_cursor[n.x], 1u)] = 4u * k;
    items[atomicAdd(&slot_cursor[n.y], 1u)] = 4u * k + 1u;
    items[atomicAdd(&slot_cursor[n.z], 1u)] = 4u * k + 2u;
    items[atomicAdd(&slot_cursor[n.w], 1u)] = 4u * k + 3u;
}

// Node i's slots in ascending order: the pairs' order, as the CPU's Csr::build lists them.
@compute @workgroup_size(WG)
fn slots_sort(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread(gid, nwg);
    if (i >= bp.n_nodes) {
        return;
    }
    let a = atomicLoad(&node_slots[i]);
    let b = atomicLoad(&node_slots[i + 1u]);
    for (var k = a + 1u; k < b; k = k + 1u) {
        let v = items[k];
        var j = k;
        while (j > a && items[j - 1u] > v) {
            items[j] = items[j - 1u];
            j = j - 1u;
        }
        items[j] = v;
    }
}

// One workgroup: the largest drift from the anchor and motion since the last look, and the
// positions now kept as the last look's.
@compute @workgroup_size(WG)
fn looks_at(@builtin(local_invocation_index) li: u32) {
    var m = vec2<f32>(0.0);
    for (var i = li; i < bp.n_nodes; i = i + WG) {
        let p = pos[i];
        let d = p.xyz - anchor[i].xyz;
        let e = p.xyz - last[i].xyz;
        m = max(m, vec2<f32>(dot(d, d), dot(e, e)));
        last[i] = p;
    }
    shared_f[li] = m;
    for (var s = WG / 2u; s > 0u; s = s / 2u) {
        workgroupBarrier();
        if (li < s) {
            shared_f[li] = max(shared_f[li], shared_f[li + s]);
        }
    }
    workgroupBarrier();
    if (li == 0u) {
        looks[0] = sqrt(shared_f[0].x);
        looks[1] = sqrt(shared_f[0].y);
    }
}

// shared_u[li] = the sum of every invocation's v up to li's own (Hillis–Steele). Every
// invocation of the workgroup calls it.
fn inclusive_scan(li: u32, v: u32) {
    shared_u[li] = v;
    for (var s = 1u; s < WG; s = s * 2u) {
        workgroupBarrier();
        var add = 0u;
        if (li >= s) {
            add = shared_u[li - s];
        }
        workgroupBarrier();
        shared_u[li] = shared_u[li] + add;
    }
    workgroupBarrier();
}

// Exclusive scan, pass 1: each workgroup's WG elements scanned in place, its total kept.
@compute @workgroup_size(WG)
fn scan_local(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
    let i = thread(gid, nwg);
    var v = 0u;
    if (i < scan.n) {
        v = atomicLoad(&scan_data[i]);
    }
    inclusive_scan(li, v);
    if (i < scan.n) {
        atomicStore(&scan_data[i], shared_u[li] - v);
    }
    let w = wid.x + wid.y * nwg.x;
    if (li == WG - 1u && w * WG < scan.n) {
        scan_sums[w] = shared_u[li];
    }
}

// Pass 2, one workgroup: the workgroups' totals scanned (each thread a run of them); the
// grand total written after the data.
@compute @workgroup_size(WG)
fn scan_blocks(@builtin(local_invocation_index) li: u32) {
    let blocks = (scan.n + WG - 1u) / WG;
    let per = (blocks + WG - 1u) / WG;
    let a = min(li * per, blocks);
    let b = min(a + per, blocks);
    var run = 0u;
    for (var k = a; k < b; k = k + 1u) {
        let v = scan_sums[k];
        scan_sums[k] = run;
        run = run + v;
    }
    inclusive_scan(li, run);
    let before = shared_u[li] - run;
    for (var k = a; k < b; k = k + 1u) {
        scan_sums[k] = scan_sums[k] + before;
    }
    if (li == WG - 1u) {
        atomicStore(&scan_data[scan.n], shared_u[li]);
    }
}

// Pass 3: each element plus the total of the workgroups before its own.
@compute @workgroup_size(WG)
fn scan_add(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    let i = thread(gid, nwg);
    if (i >= scan.n) {
        return;
    }
    atomicAdd(&scan_data[i], scan_sums[wid.x + wid.y * nwg.x]);
}
