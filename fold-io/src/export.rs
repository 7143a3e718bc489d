//! Mesh exports of a folded state: Wavefront OBJ and binary STL.

use crate::pattern::{bounding_box, FoldedState};

/// Writes OBJ text: `v` positions, `vt` flat-pattern texture coordinates (the flat pattern
/// fitted into the unit square, aspect kept), `f` triangles with texture indices, and the
/// edges as comment lines `#e <v1> <v2> <assignment> <angle>` (1-based like `f`; the angle in
/// degrees, `null` when free).
pub fn write_obj(state: &FoldedState) -> String {
    let mut s = String::from("# origami-rs folded state\n");
    s.push_str(&format!(
        "# {} vertices, {} triangles, {} edges\n",
        state.positions.len(),
        state.triangles.len(),
        state.edges.len()
    ));
    for p in &state.positions {
        s.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    let flat3: Vec<[f64; 3]> = state.flat.iter().map(|p| [p[0], p[1], 0.0]).collect();
    if let Some((lo, hi)) = bounding_box(&flat3) {
        let size = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-300);
        for p in &state.flat {
            s.push_str(&format!(
                "vt {} {}\n",
                (p[0] - lo[0]) / size,
                (p[1] - lo[1]) / size
            ));
        }
    }
    let uv = state.flat.len() == state.positions.len();
    for t in &state.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        if uv {
            s.push_str(&format!("f {a}/{a} {b}/{b} {c}/{c}\n"));
        } else {
            s.push_str(&format!("f {a} {b} {c}\n"));
        }
    }
    for e in &state.edges {
        let angle = e.fold_angle.map_or("null".to_string(), |a| a.to_string());
        s.push_str(&format!(
            "#e {} {} {} {}\n",
            e.vertices[0] + 1,
            e.vertices[1] + 1,
            e.assignment.letter(),
            angle
        ));
    }
    s
}

/// Writes binary STL: an 80-byte header, the triangle count, then per triangle its unit
/// normal, three vertices (f32, little-endian) and a zero attribute word. With
/// `double_sided`, every triangle is written a second time reversed so that slicers and
/// viewers that cull back faces show both sides of the paper.
pub fn write_stl(state: &FoldedState, double_sided: bool) -> Vec<u8> {
    let copies = if double_sided { 2 } else { 1 };
    let n = state.triangles.len() * copies;
    let mut out = Vec::with_capacity(84 + 50 * n);
    let mut header = [0u8; 80];
    let text = b"origami-rs binary STL";
    header[..text.len()].copy_from_slice(text);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(n as u32).to_le_bytes());
    for pass in 0..copies {
        for t in &state.triangles {
            let mut v = t.map(|i| state.positions[i]);
            if pass == 1 {
                v.swap(1, 2);
            }
            let u = [v[1][0] - v[0][0], v[1][1] - v[0][1], v[1][2] - v[0][2]];
            let w = [v[2][0] - v[0][0], v[2][1] - v[0][1], v[2][2] - v[0][2]];
            let mut nrm = [
                u[1] * w[2] - u[2] * w[1],
                u[2] * w[0] - u[0] * w[2],
                u[0] * w[1] - u[1] * w[0],
            ];
            let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
            if len > 0.0 {
                nrm = nrm.map(|x| x / len);
            }
            for x in nrm {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
            for p in v {
                for x in p {
                    out.extend_from_slice(&(x as f32).to_le_bytes());
                }
            }
            out.extend_from_slice(&0u16.to_le_bytes());
        }
    }
    out
}
