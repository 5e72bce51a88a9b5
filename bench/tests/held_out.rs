//! The shipped calibrated liver on a load it was not fitted to: a sideways load
//! (`+y`; the fit's loads are all downward) on the fit's 650-node procedural liver,
//! scored against the Mooney–Rivlin FEM solved for that load.

use viscera::Material;
use viscera_bench::held_out::{score_case, Case};

/// What the check printed for the shipped `Material::liver_calibrated` on this case
/// (`viscera calibrate --held-out`, docs/calibration.md): mean surface distance
/// 0.651 % of L. The runs are deterministic; the bound leaves 15 % for floating-point
/// differences between machines and is below what the springs twice as stiff score
/// (0.840 %).
const BOUND: f64 = 0.0075;

fn sideways() -> Case {
    Case::new("sideways", false, 650, 0.10, [0.0, 1.0, 0.0]).expect("a valid case")
}

/// The error is measured against an FEM solved for the held-out load (its tip moved
/// sideways, by the requested 10 % of L), is finite, under a third of what the
/// undeformed shape scores, and within the bound.
#[test]
fn calibrated_liver_on_a_sideways_load() {
    let m = Material::liver_calibrated();
    let r = score_case(&sideways(), &[("method", m)], None, false).expect("runs");
    let s = r.score("method").expect("scored");
    let t = r.fem_tip_displacement_m;
    let tip = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    println!(
        "{} nodes, F = {:.5} N, FEM u_max {:.2} mm ({:.2} % of L), tip moved ({:.2}, {:.2}, {:.2}) mm; rest shape {:.3} %; method: E {:.3} %, max {:.3} %, u_max / FEM's {:.3}, settled {}",
        r.mesh[0],
        r.force_n,
        1e3 * r.fem_max_displacement_m,
        100.0 * r.fem_max_displacement_m / r.largest_dimension_m,
        1e3 * t[0],
        1e3 * t[1],
        1e3 * t[2],
        100.0 * r.rest_mean_rel,
        100.0 * s.mean_rel,
        100.0 * s.max_rel,
        s.displacement_ratio,
        s.settled
    );
    // The reference is the FEM under the held-out load: Mooney-Rivlin, its largest
    // displacement the searched 10 % of L (to the search's 2 %), its loaded tip moved
    // along +y.
    assert!(
        r.fem_material.starts_with("mooney-rivlin"),
        "{}",
        r.fem_material
    );
    let rel = r.fem_max_displacement_m / r.largest_dimension_m;
    assert!((rel / 0.10 - 1.0).abs() < 0.02, "FEM u_max {rel} of L");
    assert!(t[1] > 0.9 * tip, "the FEM tip moved along {t:?}, not +y");
    assert!(s.settled, "the run did not settle");
    assert!(s.mean_rel.is_finite() && s.max_rel.is_finite());
    assert!(
        s.mean_rel < r.rest_mean_rel / 3.0,
        "E {} against the rest shape's {}",
        s.mean_rel,
        r.rest_mean_rel
    );
    assert!(s.mean_rel < BOUND, "held-out E {} over {BOUND}", s.mean_rel);
}

/// The same case fails the bound with the calibrated springs twice as stiff: the bound
/// tells the fitted material from a wrong one. Half as stiff is not caught, and that is
/// a finding of the check, asserted here: sideways the fitted springs are too stiff
/// (the shipped material's largest displacement is 0.79 of the FEM's), so halving them
/// moves the largest displacement to the FEM's and `E` stays about the same.
#[test]
fn a_stiffer_material_fails_the_held_out_bound() {
    let m = Material::liver_calibrated();
    let scaled = |f: f32| Material {
        k1: f * m.k1,
        k2: f * m.k2,
        ..m
    };
    let models = [
        ("shipped", m),
        ("springs x2", scaled(2.0)),
        ("springs x0.5", scaled(0.5)),
    ];
    let r = score_case(&sideways(), &models, None, false).expect("runs");
    for s in &r.scores {
        println!(
            "{}: E {:.3} %, u_max / FEM's {:.3}",
            s.model,
            100.0 * s.mean_rel,
            s.displacement_ratio
        );
    }
    let [shipped, stiff, soft] = [0, 1, 2].map(|k| &r.scores[k]);
    assert!(
        stiff.mean_rel > BOUND,
        "springs x2 score {} within the bound",
        stiff.mean_rel
    );
    assert!(
        shipped.displacement_ratio < 0.85,
        "{}",
        shipped.displacement_ratio
    );
    assert!(
        (soft.displacement_ratio - 1.0).abs() < (shipped.displacement_ratio - 1.0).abs(),
        "half-stiff {} vs shipped {}",
        soft.displacement_ratio,
        shipped.displacement_ratio
    );
}

/// Bad cases are refused with a message naming what is wrong.
#[test]
fn bad_cases_are_refused() {
    let e = Case::new("c", false, 650, 0.7, [0.0, 0.0, -1.0]).unwrap_err();
    assert!(e.contains("fraction"), "{e}");
    let e = Case::new("c", false, 650, 0.1, [0.0, 0.0, 0.0]).unwrap_err();
    assert!(e.contains("direction"), "{e}");
    let e = Case::new("c", false, 650, 0.1, [f64::NAN, 0.0, 1.0]).unwrap_err();
    assert!(e.contains("direction"), "{e}");
    let e = Case::new("c", false, 5, 0.1, [0.0, 0.0, -1.0]).unwrap_err();
    assert!(e.contains("nodes"), "{e}");
}
