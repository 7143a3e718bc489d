//! The solver choice on an open device (`Backend::on_device`, what the window uses), on a real
//! adapter (lavapipe in CI): auto folds on the CPU where the model does not fit the device's
//! buffers or the adapter is a software one, `gpu` refuses with the reason.

use bar_hinge::Params;
use std::path::Path;
use viewer::backend::{Backend, SolverChoice};

/// The first adapter and a device on it with `limits` (None, or a failure under
/// `ORIGAMI_REQUIRE_GPU=1`, where there is no adapter).
fn device_with(
    limits: impl Fn(wgpu::Limits) -> wgpu::Limits,
) -> Option<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo)> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let Some(adapter) = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
        .into_iter()
        .next()
    else {
        assert!(
            !std::env::var("ORIGAMI_REQUIRE_GPU").is_ok_and(|v| v == "1"),
            "ORIGAMI_REQUIRE_GPU=1 but there is no GPU adapter"
        );
        eprintln!("skipped: no GPU adapter");
        return None;
    };
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: limits(adapter.limits()),
        ..Default::default()
    }))
    .expect("a device");
    Some((device, queue, adapter.get_info()))
}

#[test]
fn auto_folds_on_the_cpu_what_does_not_fit_the_gpu() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/patterns/origami-simulator/Tessellations/huffmanWaterbomb.svg");
    let model = viewer::app::load(Some(&path), 0).unwrap().model().unwrap();
    // 16 KiB storage bindings: the 800-odd triangles' forces (48 bytes each) do not fit.
    let Some((device, queue, mut info)) = device_with(|l| wgpu::Limits {
        max_storage_buffer_binding_size: 16 << 10,
        ..l
    }) else {
        return;
    };
    // Present the adapter as a hardware one, so that auto's software rule does not decide.
    info.device_type = wgpu::DeviceType::DiscreteGpu;
    let p = Params::DEFAULT;
    let (b, note) = Backend::on_device(
        SolverChoice::Auto,
        &device,
        &queue,
        &info,
        model.clone(),
        p,
        "w",
    )
    .unwrap();
    assert_eq!(b.name(), "cpu");
    let note = note.expect("auto says why");
    assert!(
        note.contains("16384 bytes") && note.contains("CPU solver"),
        "{note}"
    );
    let e = Backend::on_device(
        SolverChoice::Gpu,
        &device,
        &queue,
        &info,
        model.clone(),
        p,
        "w",
    )
    .err()
    .expect("gpu refuses");
    assert_eq!(e.code, viewer::app::Exit::Gpu);
    assert!(e.message.contains("16384 bytes"), "{}", e.message);

    // With the adapter's own limits the same model runs on the GPU, unless the adapter is a
    // software one, which auto passes over.
    let Some((device, queue, info)) = device_with(|l| l) else {
        return;
    };
    let (b, note) = Backend::on_device(
        SolverChoice::Auto,
        &device,
        &queue,
        &info,
        model.clone(),
        p,
        "w",
    )
    .unwrap();
    if info.device_type == wgpu::DeviceType::Cpu && std::env::var_os("WGPU_ADAPTER_NAME").is_none()
    {
        assert_eq!(b.name(), "cpu");
        assert!(note.unwrap().contains("software"));
    } else {
        assert_eq!(b.name(), format!("gpu:{}", info.name));
        assert!(note.is_none());
    }
    let (b, _) =
        Backend::on_device(SolverChoice::Gpu, &device, &queue, &info, model, p, "w").unwrap();
    assert_eq!(b.name(), format!("gpu:{}", info.name));
}

/// The window's Settle button (`app::settle_explicit`, the line `controls::settle_line`
/// shows) on the backends the window drives, the CPU and the adapter's GPU solver, with the
/// window's contact: `birdBase.svg` stopped after 300 steps (still folding, over 30° from
/// its targets) ends at rest, no layer through another, on the fold its explicit run
/// reaches when it converges (1.85°; within 0.05°, as `origami fold` measures it), and
/// both backends on the same equilibrium (the GPU's state differs from the CPU's in its
/// last digits: within 1e-3°).
#[test]
fn the_settle_button_brings_an_explicit_run_to_rest_on_the_cpu_and_the_gpu() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/patterns/origami-simulator/Bases/birdBase.svg");
    let loaded = viewer::app::load(Some(&path), 0).unwrap();
    let model = loaded.model().unwrap();
    let contact = bar_hinge::contact::ContactOptions::DEFAULT;
    let settle = |mut b: Backend| -> f64 {
        b.set_contact(Some(contact), "bird").unwrap();
        b.solver_mut().step(300).unwrap();
        let before = b.solver().fold_angle_rms_error_deg().unwrap();
        assert!(before > 30.0, "{before}° from the targets after 300 steps");
        let r = viewer::app::settle_explicit(b.solver_mut(), Some(contact));
        let line = viewer::window::controls::settle_line(r.clone(), "bird");
        let r = r.unwrap();
        assert!(r.converged && r.residual <= 1e-6, "{r:?}");
        assert!(line.starts_with("settled in"), "{line}");
        assert_eq!(r.rms_before, before);
        let s = b.solver().read_state().unwrap();
        assert!(s.vel.iter().all(|v| *v == glam::Vec3::ZERO), "not at rest");
        let m = b.solver().model();
        assert_eq!(viewer::app::intersecting_pairs(m, &s.pos), 0);
        let rms = b.solver().fold_angle_rms_error_deg().unwrap();
        assert!((rms - 1.85).abs() <= 0.05, "settled at {rms}°");
        rms
    };
    let cpu = settle(
        Backend::new(SolverChoice::Cpu, model.clone(), Params::DEFAULT, "bird")
            .unwrap()
            .0,
    );
    let Some((device, queue, info)) = device_with(|l| l) else {
        return;
    };
    let (gpu, _) = Backend::on_device(
        SolverChoice::Gpu,
        &device,
        &queue,
        &info,
        model,
        Params::DEFAULT,
        "bird",
    )
    .unwrap();
    assert!(gpu.gpu().is_some());
    let on_gpu = settle(gpu);
    assert!(
        (on_gpu - cpu).abs() <= 1e-3,
        "gpu {on_gpu}° against cpu {cpu}°"
    );
}
