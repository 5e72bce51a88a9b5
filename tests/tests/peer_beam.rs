//! The peer tool's cantilever (`bench/peer`, 650 nodes), built with viscera alone:
//! whatever substep count is asked, the beam must settle (largest node speed under
//! 1 mm/s after 3 s) within 5 % of its converged tip sag, or the frames that go
//! wrong must be reported as faults (issue 13).
//!
//! The beam: 0.10 × 0.02 × 0.02 m of 4 mm cubic cells (`box_tets`, 25 × 4 × 4 cells,
//! 6 tets each, 650 nodes), 1000 kg/m³, the x = 0 face pinned, gravity −9.81 m/s²
//! along z, released from rest, frames of 1/60 s. Its material is the peer tool's:
//! the beam experiment's 10 mm-edge springs (`k2 = 400 N/m`, `e* = 2 mm`,
//! `b1 = 0.5 N·s/m`, `b0 = 0.01 N·s/m`) scaled to the cell size `h` (`k2`, `e*`,
//! `b1` ∝ h, `b0` ∝ h³), hard strain limits at ±30 %, tet volumes at compliance
//! 1e-6 m/N.
//!
//! The reference sag is the same beam at four times the substeps the run took and
//! the same 4 iterations, started from the run's final shape (so that it does not
//! spend the test's time falling from rest) and stepped for 0.5 s, about one period
//! of the beam's first bending mode and 2.5 time constants of its node damping; its
//! sag is averaged over the last 0.25 s.

use viscera::geometry::procedural::box_tets;
use viscera::glam::Vec3;
use viscera::{Material, SceneBuilder, SolverSettings, StrainLimit, World};

const LENGTH: f32 = 0.1;
const SIDE: f32 = 0.02;
const FRAME_DT: f32 = 1.0 / 60.0;
const GRAVITY: f32 = -9.81;

/// A built beam: its world, its tip (x = 0.1 m) nodes and their rest heights.
struct Beam {
    world: World,
    tip: Vec<usize>,
    z0: Vec<f32>,
}

/// The peer tool's material for cells of edge `h` (m).
fn material(h: f32) -> Material {
    let s = h / 0.01;
    let k2 = 400.0 * s;
    let e_star = 0.002 * s;
    Material {
        k1: k2 / (3.0 * e_star * e_star),
        k2,
        b1: 0.5 * s,
        b0: 0.01 * s * s * s,
        strain_limit: Some(StrainLimit {
            max_stretch: 0.3,
            max_compression: 0.3,
            compliance: 0.0,
        }),
        volume_compliance: Some(1.0e-6),
        ..Material::soft_tissue()
    }
}

/// The beam of `cells` cells, pinned at x = 0.
fn beam(cells: [u32; 3], settings: SolverSettings, m: Material) -> Beam {
    let mesh = box_tets(
        Vec3::new(0.0, -0.5 * SIDE, -0.5 * SIDE),
        Vec3::new(LENGTH, SIDE, SIDE),
        cells,
    );
    let mut scene = SceneBuilder::new();
    let body = scene.solid("beam", &mesh, &m);
    scene.pin_where(body, |p| p.x < 1e-6);
    scene.settings(settings);
    let (world, _) = scene.build().expect("the beam scene is valid");
    let z0 = mesh.positions.iter().map(|p| p.z).collect();
    let tip = (0..mesh.positions.len())
        .filter(|&i| mesh.positions[i].x > LENGTH - 1e-6)
        .collect();
    Beam { world, tip, z0 }
}

/// The cell edge (m).
fn h_of(cells: [u32; 3]) -> f32 {
    (LENGTH * SIDE * SIDE / (cells[0] * cells[1] * cells[2]) as f32).cbrt()
}

/// The mean tip sag (m, positive down).
fn sag(b: &Beam) -> f64 {
    b.tip
        .iter()
        .map(|&i| f64::from(b.z0[i] - b.world.positions()[i].z))
        .sum::<f64>()
        / b.tip.len() as f64
}

/// The largest node speed (m/s).
fn vmax(w: &World) -> f64 {
    w.nodes()
        .velocities
        .iter()
        .map(|v| f64::from(v.length()))
        .fold(0.0, f64::max)
}

/// The beam's settings: `substeps` asked, `iterations` sweeps, adaptive
/// substepping up to the default cap.
fn settings(substeps: u32, iterations: u32) -> SolverSettings {
    SolverSettings {
        frame_dt: FRAME_DT,
        substeps,
        iterations,
        gravity: Vec3::new(0.0, 0.0, GRAVITY),
        ..SolverSettings::default()
    }
}

const CELLS: [u32; 3] = [25, 4, 4];

/// Asked for 5 substeps a frame, the 650-node beam settles within 5 % of its
/// converged sag by 3 s, or reports faults.
#[test]
fn the_peer_beam_settles_near_its_converged_sag_or_reports_faults() {
    let m = material(h_of(CELLS));
    let asked = 5;
    let mut run = beam(CELLS, settings(asked, 4), m);
    assert_eq!(run.world.positions().len(), 650);
    let mut taken_max = 0;
    for _ in 0..180 {
        run.world.step();
        taken_max = taken_max.max(run.world.last_substeps());
    }
    let (sag_run, v_run, faults) = (sag(&run), vmax(&run.world), run.world.fault_count());

    // The reference: 4x the substeps taken, from the run's shape.
    let fine = (4 * taken_max).max(4 * asked);
    let mut reference = beam(CELLS, settings(fine, 4), m);
    reference
        .world
        .set_positions(run.world.positions())
        .expect("same beam");
    let mut sum = 0.0;
    for f in 0..30 {
        reference.world.step();
        if f >= 15 {
            sum += sag(&reference);
        }
    }
    let sag_ref = sum / 15.0;
    let err = (sag_run - sag_ref).abs() / sag_ref;
    println!(
        "asked {asked}, took up to {taken_max}: sag {:.3} mm, largest speed {v_run:.3e} m/s, \
         {faults} faults; reference ({fine} x 4): {:.3} mm (err {:.2} %), its speed {:.3e} m/s, \
         {} faults",
        sag_run * 1e3,
        sag_ref * 1e3,
        err * 100.0,
        vmax(&reference.world),
        reference.world.fault_count()
    );
    assert!(
        faults > 0 || (v_run < 1e-3 && err < 0.05),
        "the beam neither settled within 5 % of its converged sag ({:.3} mm against {:.3} mm, \
         largest speed {v_run:.3e} m/s) nor reported a fault",
        sag_run * 1e3,
        sag_ref * 1e3
    );
    assert_eq!(reference.world.fault_count(), 0, "the reference faulted");
}
