//! An animation as glTF 2.0 binary (`.glb`, the JSON built with `gltf-json`): one mesh whose
//! base positions are frame 0 (input units), one morph target per frame (glTF targets are
//! displacements: frame k's positions minus frame 0's, so target 0 is zero), and an
//! animation that samples the morph weights at `fps` (keyframe k: weight 1 on target k, 0 on
//! the others, linear between keyframes). The sheet's two sides are two primitives over the
//! same vertices: the triangles as meshed with Origami Simulator's front colour (#ec008b),
//! and reversed with its back colour (#dddddd), each single-sided. Texture coordinates are
//! the flat pattern's x, y scaled into 0 … 1.

use super::Animation;
use crate::app::{self, Loaded};
use gj::validation::{Checked::Valid, USize64};
use gltf_json as gj;
use serde_json::json;

/// Appends `bytes` to the binary chunk (4-byte aligned) and a view over them.
fn view(
    root: &mut gj::Root,
    bin: &mut Vec<u8>,
    bytes: &[u8],
    target: Option<gj::buffer::Target>,
) -> gj::Index<gj::buffer::View> {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let offset = bin.len();
    bin.extend_from_slice(bytes);
    root.push(gj::buffer::View {
        buffer: gj::Index::new(0),
        byte_length: USize64::from(bytes.len()),
        byte_offset: Some(USize64::from(offset)),
        byte_stride: None,
        name: None,
        target: target.map(Valid),
        extensions: None,
        extras: Default::default(),
    })
}

/// An accessor over a new view of `data` (`f32` or `u32` components, `n` per element);
/// `bounds` adds the per-component min and max that POSITION and animation inputs need.
#[allow(clippy::too_many_arguments)]
fn accessor(
    root: &mut gj::Root,
    bin: &mut Vec<u8>,
    bytes: &[u8],
    count: usize,
    component: gj::accessor::ComponentType,
    type_: gj::accessor::Type,
    target: Option<gj::buffer::Target>,
    bounds: Option<(Vec<f32>, Vec<f32>)>,
) -> gj::Index<gj::Accessor> {
    let v = view(root, bin, bytes, target);
    let (min, max) = match bounds {
        Some((lo, hi)) => (Some(json!(lo)), Some(json!(hi))),
        None => (None, None),
    };
    root.push(gj::Accessor {
        buffer_view: Some(v),
        byte_offset: None,
        count: USize64::from(count),
        component_type: Valid(gj::accessor::GenericComponentType(component)),
        extensions: None,
        extras: Default::default(),
        type_: Valid(type_),
        min,
        max,
        name: None,
        normalized: false,
        sparse: None,
    })
}

/// Per-component min and max of `[x, y, z]` points.
fn bounds3(points: &[[f32; 3]]) -> (Vec<f32>, Vec<f32>) {
    let mut lo = vec![f32::INFINITY; 3];
    let mut hi = vec![f32::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if points.is_empty() {
        (vec![0.0; 3], vec![0.0; 3])
    } else {
        (lo, hi)
    }
}

/// sRGB (as the colour pickers give it) to the linear factors glTF materials take.
fn linear(srgb: f32) -> f32 {
    if srgb <= 0.04045 {
        srgb / 12.92
    } else {
        ((srgb + 0.055) / 1.055).powf(2.4)
    }
}

fn material(rgb: [f32; 3], name: &str) -> gj::Material {
    let mut m = gj::Material::default();
    m.pbr_metallic_roughness.base_color_factor =
        gj::material::PbrBaseColorFactor([linear(rgb[0]), linear(rgb[1]), linear(rgb[2]), 1.0]);
    m.pbr_metallic_roughness.metallic_factor = gj::material::StrengthFactor(0.0);
    m.pbr_metallic_roughness.roughness_factor = gj::material::StrengthFactor(0.8);
    m.double_sided = false;
    m.name = Some(name.into());
    m
}

/// The `.glb` bytes of `anim`.
pub fn write(l: &Loaded, anim: &Animation, fps: f64) -> Result<Vec<u8>, String> {
    let model = &anim.model;
    let frames: Vec<Vec<[f32; 3]>> = anim
        .states
        .iter()
        .map(|s| {
            app::folded_state(l, model, s)
                .positions
                .iter()
                .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
                .collect()
        })
        .collect();
    let Some(base) = frames.first() else {
        return Err("no frames".into());
    };
    let n = base.len();
    let mut root = gj::Root {
        asset: gj::Asset {
            generator: Some(format!("origami-rs {}", env!("CARGO_PKG_VERSION"))),
            version: "2.0".into(),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut bin: Vec<u8> = Vec::new();
    use gj::accessor::{ComponentType as C, Type as T};
    use gj::buffer::Target::{ArrayBuffer, ElementArrayBuffer};
    let positions = accessor(
        &mut root,
        &mut bin,
        bytemuck::cast_slice(base),
        n,
        C::F32,
        T::Vec3,
        Some(ArrayBuffer),
        Some(bounds3(base)),
    );
    // Flat-pattern texture coordinates, x and y into 0 … 1 (v down, as glTF's images).
    let flat = &l.mesh.flat;
    let (lo, hi) = flat
        .iter()
        .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        });
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-30);
    let uv: Vec<[f32; 2]> = flat
        .iter()
        .map(|p| {
            [
                ((p[0] - lo[0]) / span) as f32,
                (1.0 - (p[1] - lo[1]) / span) as f32,
            ]
        })
        .collect();
    let texcoords = accessor(
        &mut root,
        &mut bin,
        bytemuck::cast_slice(&uv),
        n,
        C::F32,
        T::Vec2,
        Some(ArrayBuffer),
        None,
    );
    let mut targets = Vec::with_capacity(frames.len());
    for f in &frames {
        if f.len() != n {
            return Err("frames with different vertex counts".into());
        }
        let d: Vec<[f32; 3]> = f
            .iter()
            .zip(base)
            .map(|(p, b)| [p[0] - b[0], p[1] - b[1], p[2] - b[2]])
            .collect();
        let a = accessor(
            &mut root,
            &mut bin,
            bytemuck::cast_slice(&d),
            n,
            C::F32,
            T::Vec3,
            Some(ArrayBuffer),
            Some(bounds3(&d)),
        );
        targets.push(gj::mesh::MorphTarget {
            positions: Some(a),
            normals: None,
            tangents: None,
        });
    }
    let front: Vec<u32> = l
        .mesh
        .triangles
        .iter()
        .flat_map(|t| t.map(|i| i as u32))
        .collect();
    let back: Vec<u32> = l
        .mesh
        .triangles
        .iter()
        .flat_map(|t| [t[0] as u32, t[2] as u32, t[1] as u32])
        .collect();
    let primitive = |root: &mut gj::Root, bin: &mut Vec<u8>, idx: &[u32], mat| {
        let indices = accessor(
            root,
            bin,
            bytemuck::cast_slice(idx),
            idx.len(),
            C::U32,
            T::Scalar,
            Some(ElementArrayBuffer),
            None,
        );
        let mut attributes = std::collections::BTreeMap::new();
        attributes.insert(Valid(gj::mesh::Semantic::Positions), positions);
        attributes.insert(Valid(gj::mesh::Semantic::TexCoords(0)), texcoords);
        gj::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: Some(mat),
            mode: Valid(gj::mesh::Mode::Triangles),
            targets: Some(targets.clone()),
        }
    };
    let front_m = root.push(material([0.9255, 0.0, 0.5451], "front"));
    let back_m = root.push(material([0.8667, 0.8667, 0.8667], "back"));
    let p_front = primitive(&mut root, &mut bin, &front, front_m);
    let p_back = primitive(&mut root, &mut bin, &back, back_m);
    let k = frames.len();
    let mesh = root.push(gj::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some(l.name.clone()),
        primitives: vec![p_front, p_back],
        weights: Some(vec![0.0; k]),
    });
    let node = root.push(gj::Node {
        mesh: Some(mesh),
        ..Default::default()
    });
    let scene = root.push(gj::Scene {
        extensions: None,
        extras: Default::default(),
        name: None,
        nodes: vec![node],
    });
    root.scene = Some(scene);
    // The animation: keyframe i at i / fps, all weights 0 but target i's.
    let times: Vec<f32> = (0..k).map(|i| (i as f64 / fps) as f32).collect();
    let mut weights = vec![0f32; k * k];
    for i in 0..k {
        weights[i * k + i] = 1.0;
    }
    let last = *times.last().unwrap_or(&0.0);
    let input = accessor(
        &mut root,
        &mut bin,
        bytemuck::cast_slice(&times),
        k,
        C::F32,
        T::Scalar,
        None,
        Some((vec![0.0], vec![last])),
    );
    let output = accessor(
        &mut root,
        &mut bin,
        bytemuck::cast_slice(&weights),
        k * k,
        C::F32,
        T::Scalar,
        None,
        None,
    );
    root.push(gj::Animation {
        extensions: None,
        extras: Default::default(),
        channels: vec![gj::animation::Channel {
            sampler: gj::Index::new(0),
            target: gj::animation::Target {
                extensions: None,
                extras: Default::default(),
                node,
                path: Valid(gj::animation::Property::MorphTargetWeights),
            },
            extensions: None,
            extras: Default::default(),
        }],
        name: Some("fold".into()),
        samplers: vec![gj::animation::Sampler {
            extensions: None,
            extras: Default::default(),
            input,
            interpolation: Valid(gj::animation::Interpolation::Linear),
            output,
        }],
    });
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    root.push(gj::Buffer {
        byte_length: USize64::from(bin.len()),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let mut text = gj::serialize::to_vec(&root).map_err(|e| e.to_string())?;
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    // The GLB container: header, JSON chunk, BIN chunk (glTF 2.0 §4.4).
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let total = u32::try_from(total).map_err(|_| "over 4 GiB: too large for a .glb".to_string())?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
}
