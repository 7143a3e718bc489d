//! Self-contact in the implicit solver: real flat-folding patterns fold at 100 % with no
//! layer passing through another in any state the solve passes through, every pair at
//! least half the thickness apart, and still folded (fold-angle error within 10° of the
//! contact-free run's, far below the flat sheet's).

use bar_hinge::contact::intersect::{intersecting_pairs, triangles_cross};
use bar_hinge::contact::{Contact, ContactOptions};
use bar_hinge::{metrics, ImplicitOptions, ImplicitSolver, Model, ModelOptions, Params, Solver};
use std::sync::{Arc, Mutex};
use tests::*;

/// What the observer saw over a whole solve.
#[derive(Debug, Default)]
struct Seen {
    states: usize,
    crossing_states: usize,
    /// The smallest distance between contact pairs (model units) in any state.
    min_distance: f64,
}

/// Every vertex-disjoint triangle pair tested: the brute-force count the grid's must equal.
fn brute_force_crossings(x: &[[f64; 3]], faces: &[[u32; 3]], tol: f64) -> usize {
    let mut n = 0;
    for f in 0..faces.len() {
        for g in f + 1..faces.len() {
            if faces[f].iter().any(|v| faces[g].contains(v)) {
                continue;
            }
            let t = |f: usize| faces[f].map(|i| x[i as usize]);
            n += triangles_cross(&t(f), &t(g), tol) as usize;
        }
    }
    n
}

/// A state's positions in `f64` (model order), as the contact functions take them.
fn positions(s: &bar_hinge::State) -> Vec<[f64; 3]> {
    s.pos.iter().map(|p| p.as_dvec3().to_array()).collect()
}

/// The tolerance of the crossing count: 1e-9 model radii (f64 states; a real crossing is
/// of the order of the thickness, 4e-3).
const TOL: f64 = 1e-9;

fn fold(model: &Model, contact: Option<ContactOptions>) -> (ImplicitSolver, Arc<Mutex<Seen>>) {
    fold_with(model, ImplicitOptions::DEFAULT.with_contact(contact))
}

/// [`fold`] with any options.
fn fold_with(model: &Model, o: ImplicitOptions) -> (ImplicitSolver, Arc<Mutex<Seen>>) {
    let contact = o.contact;
    let seen = Arc::new(Mutex::new(Seen {
        min_distance: f64::INFINITY,
        ..Seen::default()
    }));
    let watch = Arc::clone(&seen);
    let faces = model.faces.clone();
    let check = contact.map(|c| {
        Contact::new(
            model,
            Contact::barrier_of(&c, Params::DEFAULT.fold_stiffness as f64),
        )
    });
    let small = faces.len() <= 64;
    let s = ImplicitSolver::new(model.clone(), Params::DEFAULT, o)
        .unwrap()
        .with_observer(Box::new(move |x| {
            let mut w = watch.lock().unwrap();
            w.states += 1;
            let crossing = intersecting_pairs(x, &faces, TOL).len();
            if small {
                assert_eq!(crossing, brute_force_crossings(x, &faces, TOL));
            }
            w.crossing_states += (crossing > 0) as usize;
            if let Some(c) = &check {
                let pairs = c.pairs(x, None, c.barrier.thickness);
                w.min_distance = w.min_distance.min(c.min_distance(x, &pairs));
            }
        }));
    (s, seen)
}

/// What [`fold_and_check`] measured: the fold-angle RMS errors with contact, without it and
/// of the flat sheet, the contact-free fold's crossing pairs, and the report.
struct Checked {
    rms: f64,
    free_rms: f64,
    flat: f64,
    crossed_without: usize,
    free_iterations: u64,
    report: bar_hinge::ImplicitReport,
}

/// Folds the shared pattern `name` without contact and with the options `o` (contact on),
/// and checks what every fold with contact must show: converged, no crossing in any state the
/// solve passes through, every pair at least half the thickness apart, and layers that did
/// come within the thickness (contact acted).
fn fold_and_check(name: &str, o: ImplicitOptions) -> Checked {
    let h = ContactOptions::DEFAULT_THICKNESS;
    let path = patterns().join("origami-simulator").join(name);
    let (_, mesh) = load(&path);
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let (mut free, _) = fold(&model, None);
    assert!(free.solve().unwrap().converged, "{name} without contact");
    let (mut s, seen) = fold_with(&model, o);
    let r = s.solve().unwrap().clone();
    assert!(r.converged, "{name}: {:?}", r.warnings);
    let seen = seen.lock().unwrap();
    assert!(seen.states >= r.iterations as usize, "{name}: {seen:?}");
    assert_eq!(seen.crossing_states, 0, "{name}: {seen:?}");
    assert!(seen.min_distance >= 0.5 * h, "{name}: {seen:?}");
    assert!(r.contact_pairs > 0 && r.min_distance < h, "{name}: {r:?}");
    Checked {
        rms: s.fold_angle_rms_error_deg().unwrap(),
        free_rms: free.fold_angle_rms_error_deg().unwrap(),
        flat: metrics::fold_angle_rms_error_deg(&model, &vec![0.0; model.creases.len()], 100.0),
        crossed_without: intersecting_pairs(free.positions(), &model.faces, TOL).len(),
        free_iterations: free.report().iterations,
        report: r,
    }
}

#[test]
fn flat_folded_bases_fold_without_any_layer_passing_through_another() {
    let mut crossed_without = 0;
    for name in [
        "Bases/birdBase.svg",
        "Bases/squareBase.svg",
        "Bases/frogBase.svg",
        "Bases/waterbombBase.svg",
    ] {
        let o = ImplicitOptions::DEFAULT.with_contact(Some(ContactOptions::DEFAULT));
        let c = fold_and_check(name, o);
        crossed_without += c.crossed_without;
        let (rms, free_rms, flat) = (c.rms, c.free_rms, c.flat);
        assert!(
            rms <= free_rms + 10.0,
            "{name}: {rms}° against {free_rms}° without contact"
        );
        assert!(rms < 0.1 * flat, "{name}: {rms}° against {flat}° flat");
        // The issue's cost bound: at most 3× the contact-free Newton iterations (measured:
        // 1.3–2.4× on these four, e.g. the frog base 26 against 11).
        let (with, without) = (c.report.iterations, c.free_iterations);
        assert!(
            with <= 3 * without,
            "{name}: {with} Newton iterations with contact, {without} without"
        );
    }
    // Without contact the frog base's layers pass through each other (164 pairs measured):
    // the count is not vacuous.
    assert!(crossed_without > 0);
}

/// Layers pressed together jam the crane's quasi-static path (its increments halve below
/// [`bar_hinge::implicit::CONTACT_MIN_INCREMENT`] at 75 %): the solver then goes on from
/// its last converged increment as a dynamic path (backward Euler, then the static
/// equilibrium). The flapping bird, which jammed in the same way until the exact Hessian's
/// unshifted steps were taken with contact too, now folds quasi-statically; with a time
/// step its whole fold is a dynamic path. Each reaches 100 % with no crossing in any state
/// the solve passes through, within 10° of its contact-free fold.
#[test]
fn jammed_folds_with_contact_finish_along_a_dynamic_path() {
    let with = ImplicitOptions::DEFAULT.with_contact(Some(ContactOptions::DEFAULT));
    let stall_note = "the quasi-static continuation stalled";
    let stalled = Some(stall_note);
    // Measured at the default thickness (0.25 % of the radius): 9.6° for the bird (9.4°
    // with the time step), whose contact-free fold reaches its targets (3e-6°): the
    // explicit solver with contact ends at 9.7° on it too (BENCHMARKS.md), the cost of the
    // layers stacked where the wings lie on the body (11.8° at the earlier 0.4 %); 25.1°
    // for the crane, against 18.6° for its contact-free equilibrium, which has 221 crossing
    // pairs. Both within the issue's 10° of their contact-free folds. Against the flat
    // sheet's error (156° and 139°): the bird within a tenth, as the bases; the crane within
    // a fifth (0.18 measured), its contact-free equilibrium being at 0.13 already.
    for (name, o, why, above, of_flat) in [
        ("Origami/flappingBird.svg", with.clone(), None, 10.0, 0.1),
        (
            "Origami/flappingBird.svg",
            with.clone().with_time_step(Some(1.0)),
            Some("folded as a dynamic path"),
            10.0,
            0.1,
        ),
        (
            "Origami/traditionalCrane.svg",
            with.clone(),
            stalled,
            10.0,
            0.2,
        ),
    ] {
        let c = fold_and_check(name, o);
        let notes = &c.report.notes;
        match why {
            Some(why) => assert!(notes.iter().any(|n| n.contains(why)), "{name}: {notes:?}"),
            // Folded quasi-statically: no stall, no dynamic path.
            None => assert!(
                !notes.iter().any(|n| n.contains(stall_note)),
                "{name}: {notes:?}"
            ),
        }
        let (rms, free_rms, flat) = (c.rms, c.free_rms, c.flat);
        assert!(
            rms <= free_rms + above,
            "{name}, {why:?}: {rms}° against {free_rms}° without contact"
        );
        assert!(
            rms < of_flat * flat,
            "{name}, {why:?}: {rms}° against {flat}° flat"
        );
    }
}

/// A 4 × 1 strip folded in half along a valley at x = 2 (each half two squares): at 100 %
/// the two halves are pressed flat on each other by the crease. Without contact they
/// coincide; with it they stay apart by at least half the thickness, and within it.
#[test]
fn a_sheet_folded_onto_itself_keeps_its_layers_apart() {
    let fold = r#"{
      "file_spec": 1.1,
      "vertices_coords": [[0,0],[1,0],[2,0],[3,0],[4,0],[0,1],[1,1],[2,1],[3,1],[4,1]],
      "edges_vertices": [[0,1],[1,2],[2,3],[3,4],[5,6],[6,7],[7,8],[8,9],[0,5],[4,9],
                         [1,6],[2,7],[3,8]],
      "edges_assignment": ["B","B","B","B","B","B","B","B","B","B","F","V","F"],
      "edges_foldAngle": [null,null,null,null,null,null,null,null,null,null,0,180,0]
    }"#;
    let cp = fold_io::read_fold(fold, "strip.fold", &fold_io::FoldReadOptions::DEFAULT).unwrap();
    let mesh =
        crease_mesh::build_mesh(&cp, &crease_mesh::MeshOptions::for_fold(), "strip").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let h = 0.02;
    let contact = ContactOptions::DEFAULT.with_thickness(h);
    let mut free =
        ImplicitSolver::new(model.clone(), Params::DEFAULT, ImplicitOptions::DEFAULT).unwrap();
    free.solve().unwrap();
    let c = Contact::new(&model, Contact::barrier_of(&contact, 0.7));
    let all = c.pairs(free.positions(), None, h);
    // Without contact the halves lie on each other.
    assert!(c.min_distance(free.positions(), &all) < 1e-3 * h);
    let o = ImplicitOptions::DEFAULT.with_contact(Some(contact));
    let mut s = ImplicitSolver::new(model.clone(), Params::DEFAULT, o).unwrap();
    let r = s.solve().unwrap().clone();
    assert!(r.converged, "{r:?}");
    let pairs = c.pairs(s.positions(), None, h);
    let d = c.min_distance(s.positions(), &pairs);
    assert!(d >= 0.5 * h && d < h, "{d} for thickness {h}");
    // The sheet is still folded in half: the crease within a few degrees of flat.
    let crease = model
        .edge_crease
        .iter()
        .flatten()
        .copied()
        .find(|&k| model.crease_target[k as usize] > 3.0)
        .unwrap();
    let theta = s.read_state().unwrap().theta[crease as usize].to_degrees();
    assert!(theta > 170.0, "{theta}");
}

/// The explicit CPU solver with contact at its defaults: checked every 100 steps, no
/// crossing pair and no pair closer than h/2, and the result still folded. Contact-free,
/// the bird base crosses (8 pairs at convergence, measured).
#[test]
fn the_explicit_solver_folds_bases_without_crossings() {
    use bar_hinge::{Convergence, CpuSolver};
    let mut crossed_without = 0;
    for name in [
        "Bases/birdBase.svg",
        "Bases/squareBase.svg",
        "Bases/waterbombBase.svg",
    ] {
        let path = patterns().join("origami-simulator").join(name);
        let (_, mesh) = load(&path);
        let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
        let mut free = CpuSolver::new(model.clone(), Params::DEFAULT).unwrap();
        free.until_converged(&Convergence::default()).unwrap();
        let free_rms = free.fold_angle_rms_error_deg().unwrap();
        let x = |s: &CpuSolver| positions(s.state());
        crossed_without += intersecting_pairs(&x(&free), &model.faces, 1e-6).len();

        let mut s = CpuSolver::new(model.clone(), Params::DEFAULT)
            .unwrap()
            .with_contact(Some(ContactOptions::DEFAULT));
        check_contact_run(name, &model, &x(&s), 150, || {
            s.step(100).unwrap();
            x(&s)
        });
        let rms = s.fold_angle_rms_error_deg().unwrap();
        check_still_folded(name, &model, rms, free_rms);
    }
    assert!(crossed_without > 0);
}

/// While no pair comes within h, contact changes nothing: the explicit solver's free runs
/// (many steps in one go, each node limited to where no pair can enter h) give bit-for-bit
/// the contact-free states. The Miura-ori at 40 % never brings two layers within h.
#[test]
fn free_runs_are_the_contact_free_dynamics_bit_for_bit() {
    use bar_hinge::CpuSolver;
    let (_, mesh) = load(&patterns().join("origami-simulator/Tessellations/miura-ori.svg"));
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let params = Params::DEFAULT.with_fold_percent(40.0);
    let mut free = CpuSolver::new(model.clone(), params).unwrap();
    let mut with = CpuSolver::new(model, params)
        .unwrap()
        .with_contact(Some(ContactOptions::DEFAULT));
    for _ in 0..10 {
        free.step(150).unwrap();
        with.step(150).unwrap();
        assert_eq!(free.state().pos, with.state().pos);
        assert_eq!(free.state().vel, with.state().vel);
    }
    let c = with.contact().unwrap();
    // Runs, not single steps: fewer runs than steps.
    assert!(
        c.free_runs > 0 && c.free_runs < 1500,
        "{} runs",
        c.free_runs
    );
}

/// The CPU solver's narrowing search margin on a sheet folded flat: `miura-ori.svg` folded
/// to 100 % by the implicit solver with contact (its layers stacked within the thickness of
/// each other), then 1,000 explicit steps from that state with the margin narrowing (the
/// default) and with the full one. The narrowed margin lists at most half as many pairs (a
/// quarter when this was written: its reach fell from `h` plus the full margin, `7.4 h`, to
/// `2.2 h`); every state looked at has no crossing pair and every pair at least `h/2`
/// apart; and the two runs stay within `h/10` of each other (the same bits when this was
/// written: they can differ only where a node's limit comes from a pair that one list has
/// and the other not, or where the narrowed step cap clips a step).
#[test]
fn a_narrowed_margin_lists_fewer_pairs_on_a_flat_stack() {
    use bar_hinge::CpuSolver;
    let name = "Tessellations/miura-ori.svg";
    let h = ContactOptions::DEFAULT_THICKNESS;
    let (_, mesh) = load(&patterns().join("origami-simulator").join(name));
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let (mut flat, _) = fold(&model, Some(ContactOptions::DEFAULT));
    assert!(flat.solve().unwrap().converged);
    let start = flat.read_state().unwrap();
    let x = |s: &CpuSolver| positions(s.state());
    let run = |full: bool| {
        let mut s = CpuSolver::new(model.clone(), Params::DEFAULT)
            .unwrap()
            .with_contact(Some(ContactOptions::DEFAULT))
            .with_full_contact_margin(full);
        s.write_state(&start).unwrap();
        let mut listed = 0;
        check_contact_run(name, &model, &x(&s), 10, || {
            s.step(100).unwrap();
            listed += s.contact().unwrap().pairs().len();
            x(&s)
        });
        (x(&s), listed, s.contact().unwrap().search_reach())
    };
    let (narrow, full) = (run(false), run(true));
    assert!(
        2 * narrow.1 <= full.1,
        "{} pairs against {}",
        narrow.1,
        full.1
    );
    assert!(narrow.2 < full.2, "reach {} against {}", narrow.2, full.2);
    let apart = narrow
        .0
        .iter()
        .zip(&full.0)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    assert!(apart <= 0.1 * h, "the runs are {apart} apart");
}

/// The explicit solver with contact gives the same bits on any number of threads: the pairs
/// are measured and their gradients taken in parallel, but forces are summed in the pairs'
/// order (the Miura-ori folding flat at 100 %, with pairs within the thickness: the
/// barrier's forces and limits at work).
#[test]
fn explicit_contact_is_the_same_on_any_thread_count() {
    use bar_hinge::CpuSolver;
    let (_, mesh) = load(&patterns().join("origami-simulator/Tessellations/miura-ori.svg"));
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let run = |threads: usize| {
        let mut s = CpuSolver::new(model.clone(), Params::DEFAULT)
            .unwrap()
            .with_threads(threads)
            .with_contact(Some(ContactOptions::DEFAULT));
        s.step(6000).unwrap();
        let c = s.contact().unwrap();
        let x = positions(s.state());
        let within = c.contact.pairs(&x, None, c.contact.barrier.thickness).len();
        (s.state().pos.clone(), within, c.searches)
    };
    let one = run(1);
    assert!(one.1 > 0, "no pair within the thickness");
    for threads in [2, 3] {
        assert_eq!(run(threads), one, "{threads} threads");
    }
}

/// An explicit run with contact that stagnates (its layers in contact hovering: BENCHMARKS.md,
/// "Contact") is settled by Newton's method from where it hovers: converged, at rest, no
/// crossing pair, every pair at least h/2 apart, and the fold the run hovered at, not
/// another (its fold-angle error within 1° of the hovering state's: measured changes of
/// 0.0–0.8° over the 13 shared patterns whose runs stagnate). On `simpleVertex.svg` the
/// implicit solver folding from flat ends at the same equilibrium, so the settled fold
/// matches it to 1e-3° (the two agree to 2e-7° in release builds).
#[test]
fn explicit_runs_that_stagnate_settle_to_a_static_equilibrium() {
    use bar_hinge::{settle, Convergence, CpuSolver, StopReason, SETTLE_ITERATIONS};
    let h = ContactOptions::DEFAULT_THICKNESS;
    for name in ["SimpleFolds/simpleVertex.svg", "Bases/pinwheelBase.svg"] {
        let (_, mesh) = load(&patterns().join("origami-simulator").join(name));
        let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
        let mut s = CpuSolver::new(model.clone(), Params::DEFAULT)
            .unwrap()
            .with_contact(Some(ContactOptions::DEFAULT));
        let r = s.until_converged(&Convergence::default()).unwrap();
        assert_eq!(r.stop_reason, StopReason::Stagnated, "{name}: {r:?}");
        let hovering = s.fold_angle_rms_error_deg().unwrap();
        assert!(s.probe().unwrap().max_speed > 1e-4, "{name}: not moving");
        let settled = settle(
            &model,
            &Params::DEFAULT,
            Some(ContactOptions::DEFAULT),
            s.state(),
            SETTLE_ITERATIONS,
        )
        .unwrap();
        assert!(settled.converged, "{name}: {settled:?}");
        assert!(settled.residual <= 1e-6, "{name}: {}", settled.residual);
        assert!(settled.iterations >= 1, "{name}");
        assert_eq!(settled.state.steps, s.state().steps, "{name}");
        assert!(
            settled.state.vel.iter().all(|v| *v == glam::Vec3::ZERO),
            "{name}"
        );
        let x = positions(&settled.state);
        assert_eq!(
            intersecting_pairs(&x, &model.faces, 1e-6).len(),
            0,
            "{name}"
        );
        let c = Contact::new(&model, Contact::barrier_of(&ContactOptions::DEFAULT, 0.7));
        let pairs = c.pairs(&x, None, h);
        let d = c.min_distance(&x, &pairs);
        assert!(d >= 0.5 * h && d < h, "{name}: {d}");
        s.write_state(&settled.state).unwrap();
        let rms = s.fold_angle_rms_error_deg().unwrap();
        assert!(
            (rms - hovering).abs() <= 1.0,
            "{name}: {hovering}° → {rms}°"
        );
        if name.contains("simpleVertex") {
            let (mut implicit, _) = fold(&model, Some(ContactOptions::DEFAULT));
            assert!(implicit.solve().unwrap().converged);
            let theirs = implicit.fold_angle_rms_error_deg().unwrap();
            assert!((rms - theirs).abs() <= 1e-3, "{rms}° against {theirs}°");
        }
    }
}
