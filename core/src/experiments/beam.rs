//! Cantilever beam sagging under gravity, with local tet volume constraints.
//!
//! A 0.10 × 0.02 × 0.02 m beam of 10 × 2 × 2 cells, the x = 0 face pinned, released
//! from rest under gravity for 1 s. The check: the total volume stays within 1 % of
//! rest throughout.

use super::{Experiment, Param, Series};
use crate::geometry::procedural::box_tets;
use crate::material::{Material, StrainLimit};
use crate::solver::SolverSettings;
use crate::SceneBuilder;
use glam::Vec3;

/// The beam's material: 1000 kg/m³, `k2 = 400 N/m` (10 mm edges, an effective
/// modulus near 40 kPa), `e* = 2 mm`, `b1 = 0.5 N·s/m`, `b0 = 0.01 N·s/m`, strain
/// limits ±30 %, tet volumes with bulk modulus 1 MPa.
#[must_use]
pub fn beam_material() -> Material {
    let k2 = 400.0;
    let e_star: f32 = 0.002;
    Material {
        k1: k2 / (3.0 * e_star * e_star),
        k2,
        b1: 0.5,
        b0: 0.01,
        strain_limit: Some(StrainLimit {
            max_stretch: 0.3,
            max_compression: 0.3,
            compliance: 0.0,
        }),
        volume_compliance: Some(1.0e-6),
        ..Material::soft_tissue()
    }
}

/// Run the beam for `seconds` with `settings`; returns (time, volume ratio, tip sag).
#[must_use]
pub fn run_beam(
    settings: SolverSettings,
    seconds: f64,
    volume: bool,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mesh = box_tets(
        Vec3::new(0.0, -0.01, -0.01),
        Vec3::new(0.1, 0.02, 0.02),
        [10, 2, 2],
    );
    let mut material = beam_material();
    if !volume {
        material.volume_compliance = None;
    }
    let mut scene = SceneBuilder::new();
    let beam = scene.solid("beam", &mesh, &material);
    scene.pin_where(beam, |p| p.x < 1e-6);
    scene.settings(settings);
    let (mut world, _) = scene.build().expect("the beam scene is valid");
    let tip = mesh
        .positions
        .iter()
        .enumerate()
        .filter(|(_, p)| p.x > 0.1 - 1e-6)
        .map(|(i, _)| i)
        .collect::<Vec<_>>();
    let tip_z = |w: &crate::World| {
        tip.iter()
            .map(|&i| f64::from(w.positions()[i].z))
            .sum::<f64>()
            / tip.len() as f64
    };
    let (mut t, mut r, mut s) = (vec![0.0], vec![1.0], vec![0.0]);
    let z0 = tip_z(&world);
    let frames = (seconds / f64::from(settings.frame_dt)).round() as usize;
    for _ in 0..frames {
        world.step();
        t.push(world.time());
        r.push(world.volume_ratio(0));
        s.push(z0 - tip_z(&world));
    }
    (t, r, s)
}

/// The beam-volume experiment.
#[must_use]
pub fn beam_volume() -> Experiment {
    let settings = SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps: 20,
        iterations: 4,
        ..SolverSettings::default()
    };
    let mut ex = Experiment {
        name: "beam-volume",
        ..Experiment::default()
    };
    let (t, r, s) = run_beam(settings, 1.0, true);
    let worst = r.iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max);
    let sag = *s.last().unwrap_or(&0.0);
    ex.check(
        "volume within 1% of rest",
        worst < 0.01,
        format!(
            "max |V/V0 - 1| = {:.3}% over 1 s (tip sag {:.1} mm)",
            100.0 * worst,
            sag * 1e3
        ),
    );
    ex.check(
        "the beam sags",
        sag > 0.002,
        format!("tip sag {:.1} mm", sag * 1e3),
    );
    ex.summary = vec![
        ("max_volume_error".into(), worst),
        ("final_volume_ratio".into(), *r.last().unwrap_or(&1.0)),
        ("tip_sag".into(), sag),
    ];
    ex.series.push(Series {
        params: vec![("volume_constraints", Param::Bool(true))],
        columns: vec![("time", t), ("volume_ratio", r)],
    });
    ex
}
