//! The stress matrix (`viscera stress`): the outcome rules on synthetic records (held,
//! recovered, failed; a run rolled back in most frames is failed), every case's
//! outcome consistent with those rules and with what the run recorded, the three
//! models under one substep policy, and the outcomes `STABILITY.md` quotes.

use viscera::experiments::stress::{
    classify, pulled_and_released, reference_share, reference_spread, run_case, CaseResult, Model,
    Outcome, RunRecord, CASES, REFERENCE_SUBSTEP, RETURN_TOLERANCE,
};
use viscera::{Material, SolverSettings};

/// A record of `n` frames, `hostile` of them hostile, faulted at the given frames
/// (1-based), with a sane end state.
fn record(n: usize, hostile: usize, faulted: &[usize]) -> RunRecord {
    RunRecord {
        hostile_frames: hostile,
        faulted: (1..=n).map(|k| faulted.contains(&k)).collect(),
        not_sane: None,
    }
}

#[test]
fn no_fault_and_a_sane_end_is_held() {
    assert_eq!(classify(&record(120, 60, &[])).0, Outcome::Held);
    assert_eq!(classify(&record(0, 0, &[])).0, Outcome::Held);
}

#[test]
fn an_end_state_that_is_not_sane_is_failed_even_without_a_fault() {
    let mut r = record(120, 60, &[]);
    r.not_sane = Some("node 3 ends 9 mm from rest".into());
    let (o, why) = classify(&r);
    assert_eq!(o, Outcome::Failed);
    assert!(why.contains("9 mm"), "{why}");
}

#[test]
fn a_few_early_faults_then_a_clean_quarter_is_recovered() {
    assert_eq!(classify(&record(120, 60, &[1, 2, 3])).0, Outcome::Recovered);
    // 100 frames: the last quarter is frames 76..=100, so a last fault at frame 75
    // recovers and one at frame 76 does not.
    assert_eq!(classify(&record(100, 100, &[75])).0, Outcome::Recovered);
    assert_eq!(classify(&record(100, 100, &[76])).0, Outcome::Failed);
    // A run of 3 frames needs its last one (⌈0.75⌉) clean.
    assert_eq!(classify(&record(3, 3, &[2])).0, Outcome::Recovered);
    assert_eq!(classify(&record(3, 3, &[3])).0, Outcome::Failed);
}

#[test]
fn a_run_rolled_back_in_most_frames_is_failed() {
    // The old `stiffness_1e9pa`: every one of its 60 load frames rolled back, the 60
    // release frames clean. Half of all frames, but every hostile one.
    let every_load_frame: Vec<usize> = (1..=60).collect();
    let (o, why) = classify(&record(120, 60, &every_load_frame));
    assert_eq!(o, Outcome::Failed, "{why}");
    assert!(
        why.contains("60 of 120") && why.contains("60 of the 60"),
        "{why}"
    );
    // Most of all frames, the last quarter clean.
    let most: Vec<usize> = (1..=61).collect();
    assert_eq!(classify(&record(100, 0, &most)).0, Outcome::Failed);
    // Exactly half of the hostile phase and of all frames is not most.
    let half: Vec<usize> = (1..=30).collect();
    assert_eq!(classify(&record(120, 60, &half)).0, Outcome::Recovered);
    // A hostile phase faulted in most frames but a small part of the run.
    assert_eq!(
        classify(&record(130, 10, &[1, 2, 3, 4, 5, 6])).0,
        Outcome::Failed
    );
}

/// The rules, checked against what the run itself recorded.
fn check_rules(r: &CaseResult) {
    println!(
        "{:<18} {:<17} {:<9} {}",
        r.name,
        r.model.name(),
        r.outcome.name(),
        r.detail
    );
    assert!(!r.detail.contains("panicked"), "{}: {}", r.name, r.detail);
    if r.outcome == Outcome::Refused {
        assert!(r.record.faulted.is_empty());
        assert!(
            r.detail.starts_with("the builder refused it"),
            "{}",
            r.detail
        );
        return;
    }
    assert_eq!(classify(&r.record).0, r.outcome, "{}: {}", r.name, r.detail);
    let n = r.record.faulted.len();
    let faulted = r.record.faulted.iter().filter(|&&f| f).count();
    if matches!(r.outcome, Outcome::Held | Outcome::Recovered) {
        // Every frame stepped, the end state within 2 % of its reference.
        assert!(r.record.not_sane.is_none());
        let d = r.end_distance.expect("a sane end has a distance");
        assert!(d <= r.tolerance, "{}: {d} > {}", r.name, r.tolerance);
        assert!(2 * faulted <= n, "{}: {}", r.name, r.detail);
        let tail = n.div_ceil(4);
        assert!(
            r.record.faulted[n - tail..].iter().all(|&f| !f),
            "{}: {}",
            r.name,
            r.detail
        );
    }
    if r.outcome == Outcome::Held {
        assert_eq!(faulted, 0, "{}: {}", r.name, r.detail);
    }
}

#[test]
fn every_case_of_every_model_follows_the_rules() {
    // The cases side by side on the rayon pool (each case's numbers do not depend on
    // what runs beside it), checked in order after.
    use rayon::prelude::*;
    let pairs: Vec<(&str, Model)> = CASES
        .iter()
        .flat_map(|&name| MODELS.map(|model| (name, model)))
        .collect();
    let results: Vec<_> = pairs
        .par_iter()
        .map(|&(name, model)| run_case(name, model))
        .collect();
    for r in &results {
        check_rules(r);
    }
}

/// Every model of the matrix.
const MODELS: [Model; 5] = [
    Model::Method,
    Model::MethodConstraint,
    Model::MethodVbd,
    Model::MethodNewton,
    Model::Msd,
];

#[test]
fn the_tolerance_is_two_percent_of_the_rest_diagonal() {
    // The box is 6 × 4 × 4 cm: a diagonal of √(36 + 16 + 16) cm.
    let r = run_case("ordinary", Model::Method);
    let diagonal = (0.06f32 * 0.06 + 0.04 * 0.04 + 0.04 * 0.04).sqrt();
    assert_eq!(RETURN_TOLERANCE, 0.02);
    assert!(
        (r.tolerance - 0.02 * diagonal).abs() < 1e-6,
        "{}",
        r.tolerance
    );
}

#[test]
fn the_mass_spring_model_gets_the_same_adaptive_substeps() {
    // 0.1 s frames with one substep are far past the explicit springs' bound: the
    // world splits them for the method and for the mass-spring model alike (before,
    // the mass-spring model was held at its one substep).
    for model in [Model::Method, Model::Msd] {
        let r = run_case("dt_0.1s", model);
        println!("{} {} {}", model.name(), r.outcome.name(), r.detail);
        assert!(r.most_substeps > 1, "{}: {}", model.name(), r.detail);
    }
}

#[test]
fn a_stiffness_the_guard_rolls_back_every_load_frame_is_failed() {
    // At 1 GPa the explicit springs need more than the 512 substeps adaptive
    // substepping allows: the guard rolls back the frames of the pull, which is a
    // failure to step the case, not a success.
    for model in [Model::Method, Model::Msd] {
        let r = run_case("stiffness_1e9pa", model);
        println!("{} {} {}", model.name(), r.outcome.name(), r.detail);
        let hostile = &r.record.faulted[..r.record.hostile_frames];
        if 2 * hostile.iter().filter(|&&f| f).count() > hostile.len() {
            assert_eq!(r.outcome, Outcome::Failed, "{}", r.detail);
        }
    }
}

#[test]
fn coincident_nodes_are_refused_with_the_nodes_named() {
    for model in MODELS {
        let r = run_case("coincident_nodes", model);
        assert_eq!(r.outcome, Outcome::Refused, "{}", r.detail);
        assert!(r.detail.contains("zero length"), "{}", r.detail);
    }
}

#[test]
fn the_mass_spring_model_cannot_undo_an_inversion() {
    // With no volume constraints the inverted body stays inverted (volume ratio
    // below 0.5, negative in practice), under the same substep policy as the method.
    for name in ["inverted", "one_tet"] {
        let r = run_case(name, Model::Msd);
        println!("{name}: {} {}", r.outcome.name(), r.detail);
        assert_eq!(r.outcome, Outcome::Failed, "{}", r.detail);
        assert!(r.detail.contains("volume ratio -"), "{}", r.detail);
    }
}

#[test]
fn the_converged_reference_is_converged() {
    // The box cases are judged against the same case stepped at its reference substep;
    // halving that substep again must move the end state by well under the
    // tolerance, or the reference would not be one.
    use rayon::prelude::*;
    let r = run_case("ordinary", Model::Method);
    let spreads: Vec<f32> = MODELS
        .par_iter()
        .map(|&model| reference_spread("ordinary", model, REFERENCE_SUBSTEP).expect("no fault"))
        .collect();
    for (&model, &d) in MODELS.iter().zip(&spreads) {
        println!(
            "{}: the reference moves {:.3} mm from 64 to 128 substeps (tolerance {:.3} mm)",
            model.name(),
            d * 1e3,
            r.tolerance * 1e3
        );
        let share = reference_share(model);
        assert!(
            d < share * r.tolerance,
            "{}: {d} (share {share})",
            model.name()
        );
    }
}

/// The ordinary box of the cases (6 × 4 × 4 cm, pinned at `x = 0`, 0.02 N down on the
/// far corner for 2 s, then released), its largest node distance from rest `seconds`
/// after the release.
fn released_box_distance(material: Material, seconds: f32) -> f32 {
    let w = pulled_and_released(material, SolverSettings::default(), seconds).expect("valid");
    let rest = &w.nodes().rest_positions;
    w.positions()
        .iter()
        .zip(rest)
        .map(|(p, r)| (*p - *r).length())
        .fold(0.0, f32::max)
}

#[test]
fn the_cubic_box_creeps_back_where_the_linear_one_returns() {
    // Why the box cases are judged against a converged run and not against rest: the
    // paper's cubic law has no stiffness at rest, so the released box creeps back
    // over tens of seconds, while the same box with linear springs (k1 = 0) is back
    // within the 2 % rule a second after release.
    let r = run_case("ordinary", Model::Method);
    let soft = Material::soft_tissue();
    let cubic = released_box_distance(soft, 1.0);
    let later = released_box_distance(soft, 30.0);
    let linear = released_box_distance(Material { k1: 0.0, ..soft }, 1.0);
    println!(
        "after release: cubic {:.2} mm (1 s), {:.2} mm (30 s); linear {:.4} mm (1 s) from rest (2 % rule: {:.2} mm)",
        cubic * 1e3,
        later * 1e3,
        linear * 1e3,
        r.tolerance * 1e3
    );
    assert!(linear < r.tolerance, "{linear}");
    assert!(later > 2.0 * r.tolerance, "{later}");
    assert!(cubic > 5.0 * r.tolerance, "{cubic}");
}
