//! The speed-against-error sweep on a small grid: every scene's error falls towards its
//! converged reference as the settings refine, the liver's error against the FEM
//! tends to the reference's own, and the reports (CSV, JSON, PNG) have their shape.

use viscera::SpringMode;
use viscera_bench::chart;
use viscera_bench::sweep::{
    apply_solver, csv, fastest_within, json, pareto, sweep, LiverCase, Point, Reference, Solver,
    Sweep, SweepConfig, SweepScene, BUDGETS,
};

fn small() -> SweepConfig {
    SweepConfig {
        beam_nodes: 100,
        beam_seconds: 1.0,
        creep_seconds: 0.5,
        liver_seconds: 1.5,
        substeps: vec![2, 16],
        iterations: vec![1, 4],
        reference: Reference {
            substeps: 48,
            iterations: 12,
        },
        solvers: vec![Solver::GaussSeidel],
        ..SweepConfig::default()
    }
}

fn find<'a>(s: &'a Sweep, scene: &str, mode: &str, sub: u32, it: u32) -> &'a Point {
    s.points
        .iter()
        .find(|p| {
            p.scene == scene && p.spring_mode == mode && p.substeps == sub && p.iterations == it
        })
        .expect("the point was swept")
}

#[test]
fn small_sweep_converges_to_its_references() {
    let cfg = small();
    let case = LiverCase::new(100).expect("the liver and its FEM solve");
    let s = sweep(&cfg, Some(&case)).expect("the sweep runs");
    print!("{}", viscera_bench::sweep::table(&s));
    assert_eq!(s.points.len(), 3 * 2 * 2 * 2);
    assert_eq!(s.references.len(), 3);
    for p in &s.points {
        assert_eq!(p.solver, "gauss_seidel");
        assert!(p.ms_per_frame.is_finite() && p.ms_per_frame > 0.0, "{p:?}");
        assert_eq!(p.fem_error.is_some(), p.scene == "liver", "{p:?}");
    }
    for scene in ["beam", "cube_creep", "liver"] {
        for mode in ["explicit", "constraint"] {
            let coarse = find(&s, scene, mode, 2, 1);
            let fine = find(&s, scene, mode, 16, 4);
            assert!(fine.finite, "{scene} {mode} 16 x 4 stays finite");
            assert!(
                fine.error < coarse.error,
                "{scene} {mode}: 16 x 4 ({:.2e}) is closer to the reference than 2 x 1 ({:.2e})",
                fine.error,
                coarse.error
            );
            // (The creep curve converges slowly: its error is reported, not bounded.)
            if scene != "cube_creep" {
                assert!(
                    fine.error < 0.02,
                    "{scene} {mode} 16 x 4: {:.2e}",
                    fine.error
                );
            }
        }
        // The front is sorted by time and strictly improving in error.
        let front = pareto(&s.points, scene);
        assert!(!front.is_empty());
        for w in front.windows(2) {
            assert!(w[0].ms_per_frame <= w[1].ms_per_frame && w[1].error < w[0].error);
        }
        for b in BUDGETS {
            if let Some(p) = fastest_within(&s.points, scene, b) {
                assert!(p.error <= b);
                // Nothing within the budget is faster.
                assert!(s
                    .points
                    .iter()
                    .filter(|q| q.scene == scene && q.error <= b)
                    .all(|q| q.ms_per_frame >= p.ms_per_frame));
            }
        }
    }
    // The liver: the finest point's error against the FEM tends to the reference's own
    // (the model's error, which no solver setting removes).
    let r = s
        .references
        .iter()
        .find(|r| r.scene == "liver")
        .and_then(|r| r.fem_error)
        .expect("the liver reference's FEM error");
    let fine = find(&s, "liver", "explicit", 16, 4);
    let fe = fine.fem_error.expect("liver points carry fem_error");
    println!("liver: reference FEM error {r:.4}, 16 x 4 explicit {fe:.4}");
    assert!(
        (fe - r).abs() <= fine.error + 1e-9,
        "triangle inequality: |{fe} - {r}| <= {}",
        fine.error
    );
    assert!(r > 0.0 && r < 0.2, "the preset's model error {r}");

    // CSV: a header and one line per point.
    let c = csv(&s);
    assert_eq!(c.lines().count(), 1 + s.points.len());
    assert!(c.starts_with("scene,substeps,iterations,solver,spring_mode,ms_per_frame,error"));

    // JSON: the quoted shape.
    let j = json(&s, &[], None, Some(&case));
    for p in j["points"].as_array().expect("points") {
        for k in [
            "scene",
            "substeps",
            "iterations",
            "solver",
            "spring_mode",
            "ms_per_frame",
            "error",
        ] {
            assert!(p.get(k).is_some(), "a point lacks {k}");
        }
    }
    for k in ["0.01", "0.05", "0.1"] {
        assert!(j["fastest"].get(k).is_some(), "fastest lacks {k}");
    }

    // PNG: the signature and the size.
    let png = chart::png(&s).expect("the chart draws");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let w = u32::from_be_bytes(png[16..20].try_into().expect("4 bytes"));
    let h = u32::from_be_bytes(png[20..24].try_into().expect("4 bytes"));
    assert_eq!((w, h), (chart::WIDTH, chart::HEIGHT));
}

#[test]
fn chart_survives_zero_and_infinite_errors() {
    let p = |error: f64, ms: f64, finite: bool| Point {
        scene: "beam",
        substeps: 2,
        iterations: 1,
        solver: "gauss_seidel",
        spring_mode: "explicit",
        ms_per_frame: ms,
        error,
        fem_error: None,
        value: 0.0,
        finite,
    };
    let s = Sweep {
        points: vec![
            p(0.0, 1.0, true),
            p(f64::INFINITY, 1.0, false),
            p(0.02, f64::NAN, true),
            p(0.03, 0.0, true),
        ],
        references: vec![viscera_bench::sweep::ReferenceRun {
            scene: "beam",
            value: 0.3,
            ms_per_frame: 2.0,
            fem_error: None,
        }],
        reference: Reference::default(),
    };
    chart::png(&s).expect("a chart of odd points");
    let empty = Sweep {
        points: Vec::new(),
        references: Vec::new(),
        reference: Reference::default(),
    };
    chart::png(&empty).expect("an empty chart");
}

#[test]
fn configuration_errors_are_named() {
    let mut st = viscera::SolverSettings::default();
    for (s, want) in [
        (Solver::Jacobi, viscera::Solver::Jacobi),
        (Solver::Hybrid, viscera::Solver::Hybrid),
        (Solver::GaussSeidel, viscera::Solver::GaussSeidel),
    ] {
        apply_solver(&mut st, s).expect("every variant is in the engine");
        assert_eq!(st.solver, want);
    }
    let bad = [
        SweepConfig {
            solvers: Vec::new(),
            ..small()
        },
        SweepConfig {
            substeps: vec![0],
            ..small()
        },
        SweepConfig {
            iterations: Vec::new(),
            ..small()
        },
        SweepConfig {
            liver_seconds: f64::NAN,
            ..small()
        },
        SweepConfig {
            scenes: Vec::new(),
            ..small()
        },
        SweepConfig {
            spring_modes: Vec::new(),
            ..small()
        },
    ];
    for cfg in bad {
        assert!(cfg.validate().is_err(), "{cfg:?}");
        assert!(sweep(&cfg, None).is_err());
    }
    // The liver scene without its case.
    let cfg = SweepConfig {
        scenes: vec![SweepScene::Liver],
        spring_modes: vec![SpringMode::Constraint],
        ..small()
    };
    assert!(sweep(&cfg, None).is_err());
    assert!("jacobi".parse::<Solver>().is_ok());
    assert!("newton".parse::<Solver>().is_err());
    assert!("kidney".parse::<SweepScene>().is_err());
}
