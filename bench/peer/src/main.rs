//! Peer comparison, side by side in one run: rapier3d 0.36 tet soft bodies against
//! viscera on the same cantilever beam.
//!
//! The beam: 0.10 × 0.02 × 0.02 m, 1000 kg/m³, the x = 0 face pinned, gravity
//! −9.81 m/s² along z, released from rest. Both engines get the very same tet mesh
//! (`box_tets`, 6 tets per cell), the same lumped node masses and the same frame
//! time step (1/60 s); each is stepped for `--seconds` and the mean z sag of the
//! x = 0.1 face is read at the end ("settled": the largest node speed is printed
//! too).
//!
//! The two models are not the same material law (viscera: cubic-then-linear springs
//! plus tet volumes; rapier: corotational linear elasticity), so each engine's
//! error is taken against its own converged reference on the same mesh (viscera:
//! `--ref-substeps` substeps; rapier: `--ref-iterations` solver substeps), and the
//! rapier Young modulus is calibrated once, on the coarsest mesh, so that its
//! converged sag equals viscera's converged sag there (`--young` skips that). The
//! rapier sag is printed against the viscera reference too.
//!
//! viscera's springs are per-edge constants: to keep the same beam at every
//! resolution they are scaled from the 10 mm-edge beam material
//! (`beam_material`) with the cell size `h`: `k2`, `b1` and `e*` ∝ h, `b0` ∝ h³
//! (node mass).
//!
//! Every run prints its largest node speed at the end (`vmax`) and, for viscera, the
//! substeps it took per frame (adaptive substepping raises them past the explicit
//! springs' bound) and the faults `World::faults()` reported. A viscera run is
//! *settled* when its largest node speed at the end is below `SETTLED_SPEED` (1 mm/s)
//! and its sag within `SETTLED_ERROR` (5 %) of viscera's reference; a run that is
//! neither settled nor reported by a fault is flagged (`FLAG` in the last column, a
//! summary at the end, exit status 2): the engine would have handed back a wrong,
//! moving beam without saying so. The reference itself is checked the same way
//! against its own sag (its speed only).
//!
//!     cargo run --release --manifest-path bench/peer/Cargo.toml -- [--sizes 650,3k,10k,100k]
//!         [--seconds 3] [--ref-substeps 320] [--ref-iterations 64]
//!         [--viscera-substeps 5,10,20] [--vbd 1x2,2x2,4x4] [--newton 1x2] [--ref-newton 4x3] [--rapier-iterations 4,8,16] [--young E]
//!         [--no-fem] [--no-rapier]
//!
//! `--vbd` adds viscera rows in block descent (`SpringMode::Vbd`, substeps × sweeps),
//! judged against the same (explicit) reference: a settled beam is the static
//! equilibrium whichever integrator reached it. `--newton` adds rows in Newton's
//! method (`SpringMode::Newton`, substeps × Newton iterations) the same way;
//! `--ref-newton SxI` makes the reference a Newton run instead of the explicit one
//! (for sizes where the explicit reference takes too long, and to judge the Newton
//! rows against their own converged run).
//!
//! Defaults: `--sizes 650`, the rest as shown. `--no-rapier` runs viscera alone.

use std::time::Instant;

use glam::Vec3;
use rapier3d::prelude as rp;
use viscera::geometry::procedural::box_tets;
use viscera::geometry::TetMesh;
use viscera::{Material, SceneBuilder, SolverSettings, SpringMode, StrainLimit};

const LENGTH: f32 = 0.1;
const SIDE: f32 = 0.02;
const FRAME_DT: f32 = 1.0 / 60.0;
const GRAVITY: f32 = -9.81;
/// rapier runs in centimetres: it drops every cell whose rest volume is below
/// `Real::EPSILON` (soft_body_build.rs: `inv_rest_matrix = ZERO`), which in metres is
/// every cell of this beam (1.7e-8 m³ at 650 nodes). Lengths and gravity ×100, Young
/// modulus ×0.01 (kg/(cm s²)), masses and time unchanged: the same physics.
const RAPIER_UNIT: f32 = 100.0;
/// A run is settled when its largest node speed at the end is below this (m/s)...
const SETTLED_SPEED: f64 = 1e-3;
/// ... and its sag within this fraction of viscera's converged sag.
const SETTLED_ERROR: f64 = 0.05;

/// The beam-volume experiment's material (core/src/experiments/beam.rs,
/// `beam_material`, not exported), for 10 mm edges: 1000 kg/m³, `k2 = 400 N/m`,
/// `e* = 2 mm`, `b1 = 0.5 N·s/m`, `b0 = 0.01 N·s/m`, strain limits ±30 %, tet volumes
/// with bulk modulus 1 MPa.
fn beam_material() -> Material {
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

/// A beam resolution: its name and the cells of `box_tets`.
#[derive(Clone, Copy)]
struct Size {
    name: &'static str,
    cells: [u32; 3],
}

const SIZES: [Size; 4] = [
    Size {
        name: "650",
        cells: [25, 4, 4],
    },
    Size {
        name: "3k",
        cells: [40, 8, 8],
    },
    Size {
        name: "10k",
        cells: [60, 12, 12],
    },
    Size {
        name: "100k",
        cells: [130, 26, 26],
    },
];

/// The beam mesh, its pinned and tip node indices, its cell size (m).
struct Beam {
    mesh: TetMesh,
    pinned: Vec<u32>,
    tip: Vec<usize>,
    h: f32,
}

fn beam(size: Size) -> Beam {
    let mesh = box_tets(
        Vec3::new(0.0, -0.5 * SIDE, -0.5 * SIDE),
        Vec3::new(LENGTH, SIDE, SIDE),
        size.cells,
    );
    let [nx, ny, nz] = size.cells;
    let cell = LENGTH * SIDE * SIDE / (nx * ny * nz) as f32;
    let pinned = (0..mesh.positions.len() as u32)
        .filter(|&i| mesh.positions[i as usize].x < 1e-6)
        .collect();
    let tip = (0..mesh.positions.len())
        .filter(|&i| mesh.positions[i].x > LENGTH - 1e-6)
        .collect();
    Beam {
        mesh,
        pinned,
        tip,
        h: cell.cbrt(),
    }
}

/// One run's result.
#[derive(Clone, Copy)]
struct Run {
    /// Mean wall time per frame step (ms).
    ms: f64,
    /// Final mean tip sag (m, positive down).
    sag: f64,
    /// Largest node speed at the end (m/s).
    vmax: f64,
    /// viscera: substeps per frame taken, on average (adaptive substepping may raise
    /// them above the setting); rapier: 0.
    taken: f64,
    /// viscera: the most substeps one frame took; rapier: 0.
    taken_max: u32,
    /// viscera: the faults reported over the run (`World::fault_count`); rapier: none.
    faults: Option<u64>,
}

fn tip_sag(tip: &[usize], z0: &[f32], z: impl Fn(usize) -> f32) -> f64 {
    tip.iter().map(|&i| f64::from(z0[i] - z(i))).sum::<f64>() / tip.len() as f64
}

/// Step a closure `frames` times; mean ms per step over the steps after the first
/// tenth.
fn time_steps(frames: usize, mut step: impl FnMut()) -> f64 {
    let skip = frames / 10;
    let mut start = Instant::now();
    for f in 0..frames {
        if f == skip {
            start = Instant::now();
        }
        step();
    }
    start.elapsed().as_secs_f64() * 1e3 / (frames - skip).max(1) as f64
}

/// viscera on the beam with `substeps` substeps (4 iterations each) per frame, the
/// explicit springs.
fn run_viscera(b: &Beam, substeps: u32, seconds: f64) -> (Run, Vec<f32>) {
    run_viscera_in(b, SpringMode::Explicit, substeps, 4, seconds)
}

/// viscera on the beam in `mode` with `substeps` substeps of `sweeps` sweeps.
fn run_viscera_in(
    b: &Beam,
    mode: SpringMode,
    substeps: u32,
    sweeps: u32,
    seconds: f64,
) -> (Run, Vec<f32>) {
    let s = b.h / 0.01;
    let mut material = beam_material();
    let e_star = 0.002 * s;
    material.k2 *= s;
    material.k1 = material.k2 / (3.0 * e_star * e_star);
    material.b1 *= s;
    material.b0 *= s * s * s;
    let mut scene = SceneBuilder::new();
    let body = scene.solid("beam", &b.mesh, &material);
    scene.pin_where(body, |p| p.x < 1e-6);
    scene.settings(SolverSettings {
        frame_dt: FRAME_DT,
        substeps,
        iterations: sweeps,
        spring_mode: mode,
        gravity: Vec3::new(0.0, 0.0, GRAVITY),
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("the beam scene is valid");
    let masses = world.nodes().masses.clone();
    let z0: Vec<f32> = b.mesh.positions.iter().map(|p| p.z).collect();
    let frames = (seconds / f64::from(FRAME_DT)).round() as usize;
    let mut taken = 0_u64;
    let mut taken_max = 0_u32;
    let ms = time_steps(frames, || {
        world.step();
        taken += u64::from(world.last_substeps());
        taken_max = taken_max.max(world.last_substeps());
    });
    let taken = taken as f64 / frames.max(1) as f64;
    let sag = tip_sag(&b.tip, &z0, |i| world.positions()[i].z);
    let vmax = world
        .nodes()
        .velocities
        .iter()
        .map(|v| f64::from(v.length()))
        .fold(0.0, f64::max);
    (
        Run {
            ms,
            sag,
            vmax,
            taken,
            taken_max,
            faults: Some(world.fault_count()),
        },
        masses,
    )
}

/// rapier on the same mesh and masses: corotational tets, no collider, Young
/// modulus `young`, `iterations` solver substeps per frame, `fem` for the implicit
/// FEM solver instead of the constraint rows.
fn run_rapier(
    b: &Beam,
    masses: &[f32],
    young: f32,
    iterations: usize,
    fem: bool,
    seconds: f64,
) -> Run {
    let mut world = rp::PhysicsWorld::new();
    world.gravity = rp::Vector::new(0.0, 0.0, GRAVITY * RAPIER_UNIT);
    world.integration_parameters.dt = FRAME_DT;
    world.integration_parameters.num_solver_iterations = iterations;
    let positions: Vec<rp::Vector> = b
        .mesh
        .positions
        .iter()
        .map(|p| rp::Vector::new(p.x, p.y, p.z) * RAPIER_UNIT)
        .collect();
    let builder = rp::SoftBodyBuilder::new(positions)
        .cells(b.mesh.tets.clone())
        .cell_model(rp::SoftBodyCellModel::Corotational)
        .material(rp::SoftBodyMaterial {
            young_modulus: young / RAPIER_UNIT,
            poisson_ratio: 0.45,
            elastic_damping_ratio: 1.0,
            ..Default::default()
        })
        .solver(if fem {
            rp::SoftBodySolver::Fem
        } else {
            rp::SoftBodySolver::Constraints
        })
        .masses(masses.to_vec())
        // viscera's node drag b0 / m (0.01 N·s/m on a 1 g node = 10 /s at every
        // resolution, b0 being scaled with the node mass): both beams settle alike.
        .linear_damping(10.0)
        .pinned_particles(b.pinned.clone())
        .no_surface_collider()
        .can_sleep(false);
    let handle = world.insert_soft_body(builder);
    let z0: Vec<f32> = b.mesh.positions.iter().map(|p| p.z).collect();
    let frames = (seconds / f64::from(FRAME_DT)).round() as usize;
    let ms = time_steps(frames, || world.step());
    let body = &world.soft_bodies[handle];
    let sag = tip_sag(&b.tip, &z0, |i| body.particle_position(i).z / RAPIER_UNIT);
    let vmax = body
        .particles()
        .iter()
        .map(|p| f64::from(p.velocity().length() / RAPIER_UNIT))
        .fold(0.0, f64::max);
    Run {
        ms,
        sag,
        vmax,
        taken: 0.0,
        taken_max: 0,
        faults: None,
    }
}

/// The options this tool takes: those followed by a value, then the flags.
const VALUED: [&str; 10] = [
    "--vbd",
    "--ref-newton",
    "--newton",
    "--sizes",
    "--seconds",
    "--ref-substeps",
    "--ref-iterations",
    "--viscera-substeps",
    "--rapier-iterations",
    "--young",
];
const FLAGS: [&str; 3] = ["--no-fem", "--no-rapier", "--help"];

/// Reject an unknown option or an option without its value.
fn check_args(args: &[String]) -> Result<(), String> {
    let mut i = 1;
    while i < args.len() {
        let a = args[i].as_str();
        if VALUED.contains(&a) {
            if args.get(i + 1).is_none() {
                return Err(format!("{a} needs a value"));
            }
            i += 2;
        } else if FLAGS.contains(&a) {
            i += 1;
        } else {
            return Err(format!("unknown argument `{a}` (see --help)"));
        }
    }
    Ok(())
}

/// The value after `name`, if the option is given; an error names an unparsable one.
fn arg<T: std::str::FromStr>(args: &[String], name: &str) -> Result<Option<T>, String> {
    match args.iter().position(|a| a == name) {
        None => Ok(None),
        Some(i) => {
            let v = args.get(i + 1).map_or("", String::as_str);
            v.parse()
                .map(Some)
                .map_err(|_| format!("{name}: cannot read `{v}`"))
        }
    }
}

/// A comma-separated list after `name` (or `default`); an error names a bad entry.
fn list<T: std::str::FromStr>(
    args: &[String],
    name: &str,
    default: &str,
) -> Result<Vec<T>, String> {
    let raw: String = arg(args, name)?.unwrap_or_else(|| default.to_string());
    raw.split(',')
        .filter(|v| !v.trim().is_empty())
        .map(|v| {
            v.trim()
                .parse()
                .map_err(|_| format!("{name}: cannot read `{}` in `{raw}`", v.trim()))
        })
        .collect()
}

/// Whether a viscera run is settled (see the module docs) against `reference` (m).
fn settled(r: &Run, reference: f64) -> bool {
    r.vmax < SETTLED_SPEED && (r.sag - reference).abs() <= SETTLED_ERROR * reference.abs()
}

/// The last column: viscera's faults and whether the run is settled, flagged when it
/// is neither settled nor faulted; rapier's whether it is settled (never flagged).
fn verdict(r: &Run, reference: f64) -> (String, bool) {
    let ok = settled(r, reference);
    match r.faults {
        Some(f) if ok => (format!("{f:>6}  settled"), false),
        Some(f) if f > 0 => (format!("{f:>6}  faulted"), false),
        Some(f) => (format!("{f:>6}  FLAG: not settled, no fault"), true),
        None => (
            format!("{:>6}  {}", "-", if ok { "settled" } else { "not settled" }),
            false,
        ),
    }
}

/// Print one row; returns whether it is flagged. `reference` is the engine's own
/// converged sag, `viscera_ref` viscera's (the one settling is judged against).
fn row(engine: &str, config: &str, nodes: usize, r: Run, reference: f64, viscera_ref: f64) -> bool {
    let taken = if r.faults.is_some() {
        format!("{:.1}/{}", r.taken, r.taken_max)
    } else {
        "-".to_string()
    };
    let (verdict, flagged) = verdict(&r, viscera_ref);
    println!(
        "{engine:<8} {config:<14} {nodes:>7} {taken:>11} {:>10.3} {:>10.3} {:>9.2}% {:>9.2}% {:>9.2e} {verdict}",
        r.ms,
        r.sag * 1e3,
        100.0 * (r.sag - reference).abs() / reference.abs(),
        100.0 * (r.sag - viscera_ref).abs() / viscera_ref.abs(),
        r.vmax
    );
    flagged
}

const USAGE: &str = "viscera-peer [--sizes 650,3k,10k,100k] [--seconds 3] [--ref-substeps 320] \
[--ref-iterations 64] [--viscera-substeps 5,10,20] [--vbd 1x2,2x2,4x4] [--newton 1x2] [--ref-newton 4x3] [--rapier-iterations 4,8,16] \
[--young E] [--no-fem] [--no-rapier]";

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--help") {
        println!("{USAGE}");
        return;
    }
    match run(&args) {
        Ok(0) => {}
        Ok(flagged) => {
            println!(
                "{flagged} viscera run(s) FLAGGED: neither settled (vmax < {SETTLED_SPEED} m/s, \
                 sag within {:.0} % of the reference) nor reported as faults",
                SETTLED_ERROR * 100.0
            );
            std::process::exit(2);
        }
        Err(e) => {
            eprintln!("viscera-peer: {e}\nusage: {USAGE}");
            std::process::exit(1);
        }
    }
}

/// Run the comparison; the number of flagged viscera runs.
fn run(args: &[String]) -> Result<usize, String> {
    check_args(args)?;
    let names: Vec<String> = list(args, "--sizes", "650")?;
    let seconds: f64 = arg(args, "--seconds")?.unwrap_or(3.0);
    let ref_substeps: u32 = arg(args, "--ref-substeps")?.unwrap_or(320);
    let ref_iterations: usize = arg(args, "--ref-iterations")?.unwrap_or(64);
    let vsub: Vec<u32> = list(args, "--viscera-substeps", "5,10,20")?;
    let rit: Vec<usize> = list(args, "--rapier-iterations", "4,8,16")?;
    let settings_list = |flag: &str, default: &str| -> Result<Vec<(u32, u32)>, String> {
        list::<String>(args, flag, default)?
            .iter()
            .filter(|v| !v.is_empty())
            .map(|v| {
                let bad = || format!("{flag}: cannot read `{v}` (SUBSTEPSxSWEEPS, e.g. 2x2)");
                let (a, c) = v.split_once('x').ok_or_else(bad)?;
                let (a, c): (u32, u32) =
                    (a.parse().map_err(|_| bad())?, c.parse().map_err(|_| bad())?);
                if !(1..=100_000).contains(&a) || !(1..=1000).contains(&c) {
                    return Err(format!(
                        "{flag} {v}: substeps in 1..=100000, sweeps in 1..=1000"
                    ));
                }
                Ok((a, c))
            })
            .collect()
    };
    let vbd = settings_list("--vbd", "1x2,2x2,4x4")?;
    let newton = settings_list("--newton", "")?;
    let ref_newton = settings_list("--ref-newton", "")?.first().copied();
    let with_fem = !args.iter().any(|a| a == "--no-fem");
    let with_rapier = !args.iter().any(|a| a == "--no-rapier");
    let mut young: Option<f32> = arg(args, "--young")?;
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
        return Err(format!("--seconds {seconds}: must be in (0, 3600]"));
    }
    if let Some(e) = young {
        if !(e.is_finite() && e > 0.0) {
            return Err(format!("--young {e}: must be a positive modulus (Pa)"));
        }
    }
    for &s in vsub.iter().chain([&ref_substeps]) {
        if !(1..=100_000).contains(&s) {
            return Err(format!("substeps {s}: must be in 1..=100000"));
        }
    }
    for &it in rit.iter().chain([&ref_iterations]) {
        if !(1..=10_000).contains(&it) {
            return Err(format!("rapier iterations {it}: must be in 1..=10000"));
        }
    }
    let sizes: Vec<Size> = names
        .iter()
        .map(|n| {
            SIZES
                .iter()
                .find(|s| s.name == n.as_str())
                .copied()
                .ok_or_else(|| format!("unknown size {n}: 650, 3k, 10k or 100k"))
        })
        .collect::<Result<_, _>>()?;
    println!(
        "beam {LENGTH} x {SIDE} x {SIDE} m, frame dt 1/60 s, g = {GRAVITY} z, x=0 pinned, \
         {seconds} s simulated; cores {}",
        std::thread::available_parallelism().map_or(1, usize::from)
    );
    println!(
        "{:<8} {:<14} {:>7} {:>11} {:>10} {:>10} {:>10} {:>10} {:>9} {:>6}  verdict",
        "engine",
        "config",
        "nodes",
        "sub mean/max",
        "ms/step",
        "sag mm",
        "err(own)",
        "err(visc)",
        "vmax m/s",
        "faults"
    );
    let mut flagged = 0;
    for size in sizes {
        let b = beam(size);
        let n = b.mesh.positions.len();
        let ((vref, masses), label) = match ref_newton {
            Some((s, it)) => (
                run_viscera_in(&b, SpringMode::Newton, s, it, seconds),
                format!("ref newton {s}x{it}"),
            ),
            None => (
                run_viscera(&b, ref_substeps, seconds),
                format!("ref {ref_substeps}x4"),
            ),
        };
        // The reference is judged by its own speed (its sag is the yardstick).
        flagged += usize::from(row(
            "viscera",
            &label,
            n,
            vref,
            vref.sag,
            vref.sag,
        ));
        for &s in &vsub {
            let (r, _) = run_viscera(&b, s, seconds);
            flagged += usize::from(row(
                "viscera",
                &format!("{s} sub x4"),
                n,
                r,
                vref.sag,
                vref.sag,
            ));
        }
        for (mode, name, list) in [
            (SpringMode::Vbd, "vbd", &vbd),
            (SpringMode::Newton, "newton", &newton),
        ] {
            for &(s, it) in list {
                let (r, _) = run_viscera_in(&b, mode, s, it, seconds);
                flagged += usize::from(row(
                    "viscera",
                    &format!("{name} {s}x{it}"),
                    n,
                    r,
                    vref.sag,
                    vref.sag,
                ));
            }
        }
        if !with_rapier {
            continue;
        }
        // Calibrate rapier's modulus once, on the first size: its converged sag
        // matches viscera's there (secant in log-log, sag ≈ c / E).
        let e = *young.get_or_insert_with(|| {
            let mut e = 4.0e4_f32;
            for _ in 0..4 {
                let r = run_rapier(&b, &masses, e, ref_iterations, false, seconds);
                e *= (r.sag / vref.sag) as f32;
            }
            println!("rapier young_modulus calibrated to {e:.4e} Pa (poisson 0.45)");
            e
        });
        let rref = run_rapier(&b, &masses, e, ref_iterations, false, seconds);
        row(
            "rapier",
            &format!("ref {ref_iterations} it"),
            n,
            rref,
            rref.sag,
            vref.sag,
        );
        for &it in &rit {
            let r = run_rapier(&b, &masses, e, it, false, seconds);
            row("rapier", &format!("{it} it"), n, r, rref.sag, vref.sag);
        }
        if with_fem {
            let r = run_rapier(&b, &masses, e, 4, true, seconds);
            row("rapier", "fem 4 it", n, r, rref.sag, vref.sag);
        }
    }
    Ok(flagged)
}
