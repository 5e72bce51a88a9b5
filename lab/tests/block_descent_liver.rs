//! The calibrated liver (`Material::liver_calibrated`, 650 nodes) settled by vertex
//! block descent at one substep of two sweeps per frame, against the finite-element
//! solution of the same mesh under the calibration's three loads (viscera-fem,
//! Mooney–Rivlin): the settled surface within 1 % of the organ's size at each load,
//! and the same equilibrium as the constraint mode it was fitted in (the sweeps'
//! fixed point is the equilibrium, whatever their number).

use viscera::{Material, SpringMode};
use viscera_lab::calibrate::{static_errors, CalibrationConfig};

fn errors(mode: SpringMode, substeps: u32, iterations: u32) -> Vec<f64> {
    let mut cfg = CalibrationConfig::default();
    cfg.settle.spring_mode = mode;
    cfg.settle.substeps = substeps;
    cfg.settle.iterations = iterations;
    let (per_load, settled) =
        static_errors(&cfg, &Material::liver_calibrated()).expect("FEM and scenes");
    assert!(
        settled,
        "{mode:?} {substeps} x {iterations}: every load settles"
    );
    per_load.iter().map(|p| p[1]).collect()
}

#[test]
fn calibrated_liver_at_one_substep_of_two_sweeps_is_within_one_percent_of_the_fem() {
    let vbd = errors(SpringMode::Vbd, 1, 2);
    let constraint = errors(SpringMode::Constraint, 8, 4);
    println!(
        "mean surface distance to the FEM over the organ's size, per load (%): vbd 1 x 2 \
         {:.3?}, constraint 8 x 4 {:.3?}",
        vbd.iter().map(|e| 100.0 * e).collect::<Vec<_>>(),
        constraint.iter().map(|e| 100.0 * e).collect::<Vec<_>>()
    );
    for (k, (v, c)) in vbd.iter().zip(&constraint).enumerate() {
        assert!(*v <= 0.01, "load {k}: {v} of the organ's size");
        assert!(
            (v - c).abs() < 2e-4,
            "load {k}: the same equilibrium: {v} vs {c}"
        );
    }
}
