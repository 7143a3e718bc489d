//! naga validates the viewer's WGSL (faces and lines), so a shader typo fails `cargo test`
//! even where no adapter exists.

fn validate(name: &str, source: &str, entries: &[&str]) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    let found: Vec<&str> = module
        .entry_points
        .iter()
        .map(|e| e.name.as_str())
        .collect();
    assert_eq!(found, entries, "{name}");
}

#[test]
fn render_wgsl_validates() {
    validate(
        "render.wgsl",
        include_str!("../src/render.wgsl"),
        &["vs", "fs"],
    );
}

#[test]
fn lines_wgsl_validates() {
    validate(
        "lines.wgsl",
        include_str!("../src/lines.wgsl"),
        &["vs", "fs"],
    );
}

/// The camera uniform's Rust layout matches the `Camera` of both shaders (each declares its
/// own copy: WGSL has no includes).
#[test]
fn camera_uniform_matches_the_shader() {
    for (name, src) in [
        ("render.wgsl", include_str!("../src/render.wgsl")),
        ("lines.wgsl", include_str!("../src/lines.wgsl")),
    ] {
        let module = naga::front::wgsl::parse_str(src).unwrap();
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Camera"))
            .unwrap_or_else(|| panic!("{name} has no Camera"));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{name}: Camera is not a struct")
        };
        assert_eq!(
            *span as usize,
            std::mem::size_of::<viewer::render::CameraUniform>(),
            "{name}"
        );
        let offsets: Vec<u32> = members.iter().map(|m| m.offset).collect();
        assert_eq!(
            offsets,
            vec![
                std::mem::offset_of!(viewer::render::CameraUniform, view_proj) as u32,
                std::mem::offset_of!(viewer::render::CameraUniform, light) as u32,
                std::mem::offset_of!(viewer::render::CameraUniform, mode) as u32,
            ],
            "{name}"
        );
    }
}
