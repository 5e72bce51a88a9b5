//! The physically calibrated liver (`Tissue::liver_calibrated`, `viscera calibrate
//! --tissue`) against the finite-element solution (viscera-fem, Mooney–Rivlin) of the
//! 650-node procedural liver under the calibration's three loads: its elastic part,
//! mapped onto the mesh, settles with a mean surface distance to the FEM below
//! `BOUND` of the organ's size, averaged over the loads, and the unfitted
//! `Tissue::liver()` does not (so the bound tells the two apart).

use viscera::Tissue;
use viscera_lab::calibrate::{tissue_static_errors, CalibrationConfig};

/// A little above the fit error `viscera calibrate --tissue` printed (docs/tissue.md).
const BOUND: f64 = 0.0035;

fn error(t: &Tissue) -> (f64, Vec<f64>) {
    let (per_load, settled) =
        tissue_static_errors(&CalibrationConfig::default(), t).expect("FEM and scenes");
    assert!(settled, "every load settles");
    let per: Vec<f64> = per_load.iter().map(|p| p[1]).collect();
    (per.iter().sum::<f64>() / per.len() as f64, per)
}

#[test]
fn calibrated_tissue_liver_is_close_to_the_fem_and_the_unfitted_one_is_not() {
    let (fitted, per) = error(&Tissue::liver_calibrated());
    let (liver, liver_per) = error(&Tissue::liver());
    println!(
        "mean surface distance to the FEM over the organ's size (%): Tissue::liver_calibrated \
         {:.3} (per load {:.3?}), Tissue::liver {:.3} (per load {:.3?})",
        100.0 * fitted,
        per.iter().map(|e| 100.0 * e).collect::<Vec<_>>(),
        100.0 * liver,
        liver_per.iter().map(|e| 100.0 * e).collect::<Vec<_>>()
    );
    assert!(fitted < BOUND, "fitted: {fitted} of the organ's size");
    assert!(liver > BOUND, "unfitted: {liver} of the organ's size");
}
