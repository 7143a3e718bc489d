//! The web page's examples menu (`viewer/web/examples/`, built into the page): each pattern
//! loads as the page loads it (from text, by its name) with no warning, and folds on the CPU
//! solver to its crease targets: the fold-angle RMS error under 1° at equilibrium (each is
//! flat-foldable at its angles, so the targets are reachable; 1° is far above the solver's
//! converged residual and far below a crease left unfolded, 90–180°).

use bar_hinge::{Convergence, CpuSolver, Params, Solver};
use std::path::Path;

#[test]
fn every_web_example_loads_cleanly_and_folds_to_its_targets() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../viewer/web/examples");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    assert!(names.len() >= 3, "{names:?}");
    for path in names {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&path).unwrap();
        let l = viewer::app::load_text(&text, &name, crease_mesh::Triangulation::Delaunay)
            .unwrap_or_else(|e| panic!("{}", e.message));
        assert!(l.warnings().is_empty(), "{name}: {:?}", l.warnings());
        let mut s = CpuSolver::new(l.model().unwrap(), Params::DEFAULT).unwrap();
        let report = s
            .until_converged(&Convergence::DEFAULT.with_max_steps(50_000))
            .unwrap();
        assert!(report.converged, "{name}: {report:?}");
        let err = s.fold_angle_rms_error_deg().unwrap();
        assert!(err < 1.0, "{name}: fold-angle RMS error {err}°");
    }
}
