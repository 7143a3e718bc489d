//! How many of each thread's gathered element forces were written by another thread.
fn main() {
    for n in [625usize, 4225] {
        let m = bench::patterns::miura_with_nodes(n);
        let mesh = crease_mesh::build_mesh(&m.pattern, &crease_mesh::MeshOptions::for_fold(), "m")
            .unwrap();
        let model = bar_hinge::Model::new(&mesh, &Default::default()).unwrap();
        let (cb, bb, total) = model.element_layout();
        let owner = |slot: usize| -> usize {
            let (len, i) = if slot < cb {
                (model.faces.len(), slot / 3)
            } else if slot < bb {
                (model.creases.len(), (slot - cb) / 4)
            } else {
                (model.bars.len(), slot - bb)
            };
            (0..2).find(|&t| i < len * (t + 1) / 2).unwrap()
        };
        let nn = model.nodes();
        let mut foreign = 0;
        let mut all = 0;
        for i in 0..nn {
            let t = (0..2).find(|&t| i < nn * (t + 1) / 2).unwrap();
            for &item in model.gather.of(i) {
                let s = (item & !bar_hinge::Model::NEGATE) as usize;
                all += 1;
                if owner(s) != t {
                    foreign += 1;
                }
            }
        }
        println!(
            "{nn} nodes: {foreign} of {all} gathered forces from the other thread ({total} slots)"
        );
    }
}
