//! The committed model (`--depth-repair learned`, compiled in) on a fixed view: the analytic tabletop of the
//! `depth` crate at 256², corrupted by the paper preset with fixed seeds. Its error on the removed pixels is
//! stored here; a change of the weights, the network or the pre-fill moves it.

use depth::repair::{Repair, RepairInput};
use depth::synthetic::tabletop_view;
use depth::{corrupt_view, MaterialTags, Spec};

/// MAE (m) of the committed model on the removed pixels of the view below, and the tolerance (float
/// kernels may differ in the last bits between CPUs). The analytic view is not what the model trained on
/// (a flat-shaded plane and box): the `rgb` fill it corrects is nearer the truth here (3.94 mm).
const STORED_MAE_M: f64 = 0.004_819_47;
const TOLERANCE_M: f64 = 2e-5;

fn mae_on_removed(repair: &Repair) -> (f64, usize) {
    let mut view = tabletop_view("front", 256, 256);
    let clean = view.depth.clone();
    let spec = Spec::parse("paper", &["front"]).unwrap();
    let seed = |_: &str, model: &str| 2026 + model.len() as u64;
    corrupt_view(
        &mut view,
        spec.models_for("front"),
        &seed,
        &MaterialTags::default(),
    )
    .unwrap();
    let invalid: Vec<bool> = view.depth.iter().map(|&z| z <= 0.0 || !z.is_finite()).collect();
    let out = repair.repair(&RepairInput {
        width: 256,
        height: 256,
        depth: &view.depth,
        rgb: &view.rgb,
        invalid: &invalid,
    });
    let removed: Vec<usize> = (0..clean.len())
        .filter(|&i| invalid[i] && clean[i] > 0.0)
        .collect();
    let sum: f64 = removed.iter().map(|&i| (out[i] - clean[i]).abs() as f64).sum();
    (sum / removed.len() as f64, removed.len())
}

#[test]
fn the_committed_file_reads_and_writes_back_to_the_same_bytes() {
    let file = repair_net::TensorFile::from_bytes(repair_net::DEFAULT_WEIGHTS, "learned").unwrap();
    assert!(
        file.to_bytes() == repair_net::DEFAULT_WEIGHTS,
        "the weights file does not round-trip"
    );
    repair_net::Weights::from_file(&file, "learned").unwrap();
}

#[test]
fn the_committed_model_reproduces_its_stored_error_on_a_fixed_view() {
    let learned = Repair::Learned(repair_net::default_model().unwrap());
    assert_eq!(learned.name(), "learned");
    let (mae, removed) = mae_on_removed(&learned);
    let (rgb, _) = mae_on_removed(&Repair::parse("rgb").unwrap());
    assert!(removed > 5000, "the corruption removed only {removed} pixels");
    assert!(
        (mae - STORED_MAE_M).abs() <= TOLERANCE_M,
        "the committed model's MAE on the fixed view is {mae:.8} m, stored {STORED_MAE_M:.8} m (rgb: {rgb:.8} m)"
    );
}
