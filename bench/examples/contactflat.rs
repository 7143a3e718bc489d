//! Quick timing of the explicit CPU step with contact on a Miura-ori folded flat (the
//! implicit solver with contact folds it to 100 %, cached in `/tmp/contactflat_N_G.bin`; then
//! the explicit solver steps from that state at rest, with and without contact), with a
//! checksum of the final positions, for comparing builds. `SIZES` = node counts (default
//! 625), `GAMMA` = the Miura-ori's folded facet tilt in degrees (default 90: flat), `T` =
//! threads (default 1), `STEPS` = steps timed (default 2,000), `DIAG` set: the listed pairs'
//! distances and the steps' sizes. For profiling; the recorded figures come from the
//! criterion benchmark `contact/explicit_step_flat`.
use bar_hinge::contact::ContactOptions;
use bar_hinge::Solver;
fn main() {
    let sizes: Vec<usize> = std::env::var("SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![625]);
    let threads: usize = std::env::var("T")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(1);
    let steps: u64 = std::env::var("STEPS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(2000);
    let gamma: f64 = std::env::var("GAMMA")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(90.0);
    for n in sizes {
        let k = ((n as f64).sqrt().round() as usize)
            .saturating_sub(1)
            .max(1);
        let m = bench::patterns::miura(k, k, 1.0, 1.0, 60f64.to_radians(), gamma.to_radians());
        let mesh = crease_mesh::build_mesh(&m.pattern, &crease_mesh::MeshOptions::for_fold(), "m")
            .unwrap();
        let model = bar_hinge::Model::new(&mesh, &Default::default()).unwrap();
        let nodes = model.nodes();
        let mut params = bar_hinge::Params::DEFAULT;
        params.fold_percent = 100.0;
        let cache = format!("/tmp/contactflat_{nodes}_{gamma}.bin");
        let flat = match std::fs::read(&cache) {
            Ok(bytes) => {
                let f: Vec<f32> = bytes
                    .chunks(4)
                    .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                    .collect();
                let pos = f[..3 * nodes]
                    .chunks(3)
                    .map(|c| glam::Vec3::new(c[0], c[1], c[2]))
                    .collect();
                bar_hinge::State {
                    pos,
                    vel: vec![glam::Vec3::ZERO; nodes],
                    theta: f[3 * nodes..].to_vec(),
                    steps: 0,
                }
            }
            Err(_) => {
                let t = std::time::Instant::now();
                let mut imp = bar_hinge::implicit::ImplicitSolver::new(
                    model.clone(),
                    params,
                    bar_hinge::implicit::ImplicitOptions::DEFAULT
                        .with_contact(Some(ContactOptions::DEFAULT)),
                )
                .unwrap();
                imp.advance(1000).unwrap();
                let flat = imp.read_state().unwrap();
                eprintln!(
                    "{nodes} nodes folded in {:.1} s, {} iterations, RMS {:.2}°",
                    t.elapsed().as_secs_f64(),
                    flat.steps,
                    imp.fold_angle_rms_error_deg().unwrap(),
                );
                let mut bytes = Vec::new();
                for p in &flat.pos {
                    for c in p.to_array() {
                        bytes.extend_from_slice(&c.to_le_bytes());
                    }
                }
                for t in &flat.theta {
                    bytes.extend_from_slice(&t.to_le_bytes());
                }
                std::fs::write(&cache, bytes).unwrap();
                flat
            }
        };
        for on in [false, true] {
            let mut s = bar_hinge::CpuSolver::new(model.clone(), params)
                .unwrap()
                .with_threads(threads)
                .with_contact(on.then_some(ContactOptions::DEFAULT));
            s.write_state(&flat).unwrap();
            s.step(200).unwrap();
            if on && std::env::var("DIAG").is_ok() {
                let mut worst = Vec::new();
                for _ in 0..300 {
                    let a = s.state().pos.clone();
                    s.step(1).unwrap();
                    let mut all: Vec<f32> = a
                        .iter()
                        .zip(&s.state().pos)
                        .map(|(p, q)| (*p - *q).length())
                        .collect();
                    worst.push(all.iter().copied().fold(0.0f32, f32::max));
                    if worst.len() == 300 {
                        all.sort_by(|a, b| b.partial_cmp(a).unwrap());
                        let c = s.contact().unwrap();
                        eprintln!(
                            "last step: nodes moved > 1e-4: {}, > 1e-5: {}, top {:?}, limited {}, \
                             searches {}",
                            all.iter().filter(|&&d| d > 1e-4).count(),
                            all.iter().filter(|&&d| d > 1e-5).count(),
                            &all[..5],
                            c.limited,
                            c.searches
                        );
                    }
                }
                worst.sort_by(|a, b| a.partial_cmp(b).unwrap());
                eprintln!(
                    "largest step over 300 steps: median {:.2e}, 90% {:.2e}, max {:.2e}",
                    worst[150], worst[270], worst[299]
                );
            }
            let t = std::time::Instant::now();
            s.step(steps).unwrap();
            let dt = t.elapsed().as_secs_f64();
            let c = s.contact();
            if let Some(c) = c.filter(|_| std::env::var("DIAG").is_ok()) {
                let h = c.contact.barrier.thickness;
                let x: Vec<[f64; 3]> = s
                    .state()
                    .pos
                    .iter()
                    .map(|p| p.as_dvec3().to_array())
                    .collect();
                let mut hist = [0usize; 8];
                for p in c.pairs() {
                    let d = bar_hinge::contact::barrier::pair_squared_distance(
                        p.kind,
                        &p.nodes.map(|i| x[i as usize]),
                    )
                    .sqrt();
                    hist[((d / h) as usize).min(7)] += 1;
                }
                eprintln!("h {h:.3e}, pairs by distance / h: {hist:?}");
            }
            let sum: f64 = s
                .state()
                .pos
                .iter()
                .enumerate()
                .map(|(i, p)| (i as f64 + 1.0) * (p.x as f64 + 2.0 * p.y as f64 + 3.0 * p.z as f64))
                .sum();
            println!(
                "{nodes} nodes, contact {on}: {:.0} steps/s, pairs {}, checksum {sum:.17e}",
                steps as f64 / dt,
                c.map_or(0, |c| c.pairs().len()),
            );
        }
    }
}
