// Closest features and squared distances of contact pairs (bar-hinge's contact::distance),
// in f32. Compiled with solver.wgsl (the barrier's forces) and with broad.wgsl (the pair
// search); it uses nothing of either.

// The closest points of a pair: r runs from one feature's closest point to the other's,
// r = Σ w[a] x[a], so the squared distance is |r|² and its gradient on node a is 2 w[a] r
// (distance::squared_gradient's form).
struct Near {
    r: vec3<f32>,
    w: vec4<f32>,
}

fn unit(i: u32) -> vec4<f32> {
    return vec4<f32>(vec4<u32>(0u, 1u, 2u, 3u) == vec4<u32>(i));
}

// Point p (node ip) to the segment a b (nodes ia, ib): distance::point_segment.
fn point_segment(p: vec3<f32>, a: vec3<f32>, b: vec3<f32>, ip: u32, ia: u32, ib: u32) -> Near {
    let e = b - a;
    let ee = dot(e, e);
    var t = 0.0;
    if (ee > 0.0) {
        t = dot(p - a, e) / ee;
    }
    if (t <= 0.0) {
        return Near(p - a, unit(ip) - unit(ia));
    }
    if (t >= 1.0) {
        return Near(p - b, unit(ip) - unit(ib));
    }
    return Near((p - a) - t * e, unit(ip) - (1.0 - t) * unit(ia) - t * unit(ib));
}

// The nearer of two, the first on a tie (distance::nearest).
fn nearer(a: Near, b: Near) -> Near {
    if (dot(b.r, b.r) < dot(a.r, a.r)) {
        return b;
    }
    return a;
}

// Node 0 to the triangle 1 2 3 (distance::point_triangle). The plane is taken where the
// triangle is not degenerate (|n|² above 1e-12 of its longer edge's length⁴: f32's
// threshold; f64's is 1e-24) and the projection falls inside.
fn point_triangle(x0: vec3<f32>, x1: vec3<f32>, x2: vec3<f32>, x3: vec3<f32>) -> Near {
    let e1 = x2 - x1;
    let e2 = x3 - x1;
    let n = cross(e1, e2);
    let nn = dot(n, n);
    let scale = max(dot(e1, e1), dot(e2, e2));
    if (nn > 1e-12 * scale * scale) {
        let w = x0 - x1;
        let b2 = dot(cross(w, e2), n) / nn;
        let b3 = dot(cross(e1, w), n) / nn;
        if (b2 >= 0.0 && b3 >= 0.0 && b2 + b3 <= 1.0) {
            return Near(n * (dot(w, n) / nn), vec4<f32>(1.0, -(1.0 - b2 - b3), -b2, -b3));
        }
    }
    let a = point_segment(x0, x1, x2, 0u, 1u, 2u);
    let b = point_segment(x0, x2, x3, 0u, 2u, 3u);
    let c = point_segment(x0, x3, x1, 0u, 3u, 1u);
    return nearer(nearer(a, b), c);
}

// Segment 0 1 to segment 2 3 (distance::segment_segment). Lines are taken where the
// segments are not near parallel (sin² of their angle above 1e-6: f32's threshold; f64's
// is 1e-12) and both closest points fall inside; otherwise an end is closest.
fn segment_segment(x0: vec3<f32>, x1: vec3<f32>, x2: vec3<f32>, x3: vec3<f32>) -> Near {
    let u = x1 - x0;
    let v = x3 - x2;
    let w = x0 - x2;
    let a = dot(u, u);
    let b = dot(u, v);
    let c = dot(v, v);
    let d = dot(u, w);
    let e = dot(v, w);
    let den = a * c - b * b;
    if (den > 1e-6 * a * c) {
        let s = (b * e - c * d) / den;
        let t = (a * e - b * d) / den;
        if (s > 0.0 && s < 1.0 && t > 0.0 && t < 1.0) {
            return Near(w + s * u - t * v, vec4<f32>(1.0 - s, s, -(1.0 - t), -t));
        }
    }
    let p = point_segment(x0, x2, x3, 0u, 2u, 3u);
    let q = point_segment(x1, x2, x3, 1u, 2u, 3u);
    let r = point_segment(x2, x0, x1, 2u, 0u, 1u);
    let s = point_segment(x3, x0, x1, 3u, 0u, 1u);
    return nearer(nearer(nearer(p, q), r), s);
}
