//! Property tests (proptest) of the engine's stability and robustness over random
//! materials, meshes (boxes at several resolutions, the procedural liver and
//! gallbladder at 100 to 200 nodes, icosphere sacs) and settings (frame 1/240 to 1/30 s,
//! 1 to 16 substeps and sweeps, every dashpot mode, both kernel sets, both spring
//! modes):
//!
//! 1. a box pushed through itself (its height scaled by a factor down to −1) recovers
//!    its rest shape once released — in the family its doc states; outside it the
//!    method can settle folded;
//! 2. no non-finite value appears in positions, velocities or any force the API
//!    reports, in any accepted scene inside a stability bound;
//! 3. without driving, the mechanical energy does not grow beyond the symplectic
//!    integrator's own oscillation, and a body at rest stays at rest;
//! 4. the volume constraints keep a loaded solid's and a loaded sac's volume in a band;
//! 5. a free body's springs and internal constraints conserve linear momentum.
//!
//! (That the builder never panics is `builder_never_panics.rs`.) Each property's doc
//! says what it covers, its bound and why; `STABILITY.md` ("Property tests") sums them
//! up. Every property runs 256 cases, or `VISCERA_PROPTEST_CASES` of them.
//!
//! Scenes whose explicit spring pass would be past its stability bound are softened
//! (their spring stiffnesses scaled down) before they are stepped. The bound used is
//! [`Bound`], an a-priori bound over the run (the cubic slope at the strain limit),
//! where `World::stability` reports the current state. Each property counts the cases
//! it ran and fails unless at least 90 % of the drawn ones did ([`check`]). The tests
//! at the end reproduce what the properties found; those still failing are ignored.

use proptest::prelude::*;
use proptest::test_runner::{RngSeed, TestRunner};
use std::cell::Cell;
use std::collections::HashMap;
use viscera::geometry::procedural::{box_tets, gallbladder, icosphere, liver};
use viscera::glam::{DVec3, Quat, Vec3};
use viscera::{
    BodyId, Collision, Dashpot, Kernels, Material, NodeId, NodeKind, SceneBuilder, SolverSettings,
    SpringMode, StrainLimit, ToolDesc, ToolPose, World,
};

/// Cases per property: `VISCERA_PROPTEST_CASES` when it holds a positive integer,
/// otherwise 256.
fn cases() -> u32 {
    std::env::var("VISCERA_PROPTEST_CASES")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .filter(|&n: &u32| n > 0)
        .unwrap_or(256)
}

/// Seed of the case generator when `PROPTEST_RNG_SEED` does not name one: the suite
/// draws the same cases on every run and machine, so CI is reproducible; a longer or
/// different search sets `PROPTEST_RNG_SEED` (and `VISCERA_PROPTEST_CASES`).
const CASE_SEED: u64 = 0x5eed_0f71_550e;

/// The proptest configuration of every property here.
fn config() -> ProptestConfig {
    let base = ProptestConfig::default();
    let rng_seed = match base.rng_seed {
        RngSeed::Random => RngSeed::Fixed(CASE_SEED),
        fixed => fixed,
    };
    ProptestConfig {
        cases: cases(),
        max_shrink_iters: 256,
        rng_seed,
        // Failures found before are replayed from properties.proptest-regressions.
        source_file: Some(file!()),
        ..base
    }
}

/// Least share of the drawn cases a property must actually run (not refused by the
/// builder or skipped): a property that skips most of what it draws tests little.
const MIN_RAN: f64 = 0.9;

/// Run property `name`: draw [`config`]'s cases from `strategy` and check each with
/// `test`, which returns `Ok(true)` when it ran the case, `Ok(false)` when it did not
/// (the builder refused the scene), `Err` on a failure (proptest then shrinks it and
/// this panics with the minimal case). Prints how many of the drawn cases ran and the
/// seed, and fails unless at least [`MIN_RAN`] of them ran.
fn check<S: Strategy>(
    name: &str,
    strategy: S,
    test: impl Fn(S::Value) -> Result<bool, TestCaseError>,
) {
    let config = config();
    let seed = config.rng_seed;
    let (drawn, ran) = (Cell::new(0u32), Cell::new(0u32));
    let mut runner = TestRunner::new(config);
    let result = runner.run(&strategy, |v| {
        drawn.set(drawn.get() + 1);
        if test(v)? {
            ran.set(ran.get() + 1);
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{name} (seed {seed:?}): {e}");
    }
    let (drawn, ran) = (drawn.get(), ran.get());
    println!("{name}: {ran} of {drawn} drawn cases ran (seed {seed:?})");
    assert!(
        f64::from(ran) >= MIN_RAN * f64::from(drawn),
        "{name}: only {ran} of {drawn} drawn cases ran (the builder refused the rest); at least {:.0} % must",
        100.0 * MIN_RAN
    );
}

// ---------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------

/// A body's mesh, kept as parameters so that a failing case prints short.
#[derive(Clone, Debug)]
enum Shape {
    /// `box_tets` from the origin.
    Box {
        /// Edge lengths (m).
        size: Vec3,
        /// Cells per axis.
        cells: [u32; 3],
    },
    /// The procedural liver with about `nodes` nodes, centred at the origin.
    Liver {
        /// Requested node count.
        nodes: usize,
    },
    /// An icosphere sac at the origin.
    Sac {
        /// Radius (m).
        radius: f32,
        /// Subdivisions (1: 42 nodes, 2: 162 nodes).
        subdivisions: u32,
    },
    /// The procedural gallbladder with about `nodes` nodes, centred at the origin.
    Gallbladder {
        /// Requested node count.
        nodes: usize,
    },
}

/// Building.
impl Shape {
    /// Add the body to `scene`.
    fn add(&self, scene: &mut SceneBuilder, m: &Material) -> BodyId {
        match *self {
            Self::Box { size, cells } => scene.solid("box", &box_tets(Vec3::ZERO, size, cells), m),
            Self::Liver { nodes } => scene.solid("liver", &liver(Vec3::ZERO, nodes), m),
            Self::Sac {
                radius,
                subdivisions,
            } => scene.hollow("sac", &icosphere(Vec3::ZERO, radius, subdivisions), m),
            Self::Gallbladder { nodes } => {
                scene.hollow("gallbladder", &gallbladder(Vec3::ZERO, nodes), m)
            }
        }
    }
}

/// Boxes of `cells` cells a side and 20 to 80 mm edges.
fn box_shape(cells: std::ops::RangeInclusive<u32>) -> impl Strategy<Value = Shape> {
    (
        (0.02f32..0.08, 0.02f32..0.08, 0.02f32..0.08),
        [cells.clone(), cells.clone(), cells],
    )
        .prop_map(|((x, y, z), cells)| Shape::Box {
            size: Vec3::new(x, y, z),
            cells,
        })
}

/// Solids: boxes of 1 to 4 cells a side (8 to 125 nodes), or the liver at 100 to 200
/// nodes.
fn solid_shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        4 => box_shape(1..=4),
        1 => (100usize..=200).prop_map(|nodes| Shape::Liver { nodes }),
    ]
}

/// Hollow bodies: icosphere sacs (42 or 162 nodes, 10 to 40 mm radius), or the
/// gallbladder at 100 to 200 nodes.
fn hollow_shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        2 => (0.01f32..0.04, 1u32..=2).prop_map(|(radius, subdivisions)| Shape::Sac {
            radius,
            subdivisions
        }),
        1 => (100usize..=200).prop_map(|nodes| Shape::Gallbladder { nodes }),
    ]
}

/// Any of the above.
fn any_shape() -> impl Strategy<Value = Shape> {
    prop_oneof![3 => solid_shape(), 2 => hollow_shape()]
}

/// Log-uniform in `lo..hi` (both > 0).
fn log_uniform(lo: f32, hi: f32) -> impl Strategy<Value = f32> {
    (lo.ln()..hi.ln()).prop_map(move |x: f32| x.exp().clamp(lo, hi))
}

/// 0 with probability `p_zero`, otherwise log-uniform in `lo..hi`.
fn zero_or(p_zero: f64, lo: f32, hi: f32) -> impl Strategy<Value = f32> {
    (prop::bool::weighted(p_zero), log_uniform(lo, hi)).prop_map(|(z, v)| if z { 0.0 } else { v })
}

/// Materials over the ranges the presets and the calibration span (`Material::
/// soft_tissue` to `liver_calibrated`) and beyond, every field inside the range
/// `Material` documents as valid: density 500 to 1500 kg/m³, wall 0.5 to 5 mm, `k1` 0
/// or 1e3 to 1e8 N/m³, `k2` 0 or 0.1 to 1000 N/m, `b1` 0 or 1e-3 to 50 N·s/m, `b0` 0 or
/// 1e-4 to 0.05 N·s/m, a Maxwell branch (0.1 to 100 N/m, 0.01 to 10 N·s/m) in 30 % of
/// draws, strain limits (5 to 100 % stretch, 5 to 90 % compression, hard or 1e-6 to
/// 1e-2 m/N) in 70 %, volume constraints (hard, or an inverse bulk modulus of 1e-7 to
/// 1e-3 1/Pa) in 80 %, pressure 1 or 0.8 to 1.25, constraint damping 0 or 1e-2 to 1e7.
fn material() -> impl Strategy<Value = Material> {
    let strain = prop::option::weighted(
        0.7,
        (0.05f32..1.0, 0.05f32..0.9, zero_or(0.5, 1e-6, 1e-2)).prop_map(
            |(max_stretch, max_compression, compliance)| StrainLimit {
                max_stretch,
                max_compression,
                compliance,
            },
        ),
    );
    (
        (500.0f32..1500.0, 5e-4f32..5e-3),
        (
            zero_or(0.3, 1e3, 1e8),
            zero_or(0.1, 0.1, 1000.0),
            zero_or(0.2, 1e-3, 50.0),
            zero_or(0.2, 1e-4, 0.05),
        ),
        (zero_or(0.7, 0.1, 100.0), log_uniform(0.01, 10.0)),
        strain,
        prop::option::weighted(0.8, zero_or(0.1, 1e-7, 1e-3)),
        (
            prop_oneof![2 => Just(1.0f32), 1 => 0.8f32..1.25],
            zero_or(0.7, 1e-2, 1e7),
        ),
    )
        .prop_map(
            |(
                (density, thickness),
                (k1, k2, b1, b0),
                (maxwell_stiffness, maxwell_viscosity),
                strain_limit,
                volume_compliance,
                (pressure, constraint_damping),
            )| Material {
                density,
                thickness,
                springs: true,
                k1,
                k2,
                b1,
                b0,
                maxwell_stiffness,
                maxwell_viscosity,
                strain_limit,
                volume_compliance,
                pressure,
                constraint_damping,
            },
        )
}

/// Frame 1/240 to 1/30 s, 1 to 16 substeps and sweeps, every dashpot mode and kernel
/// set, springs as forces (3 in 4) or as constraints; gravity off (the properties set
/// it where they want it).
fn settings() -> impl Strategy<Value = SolverSettings> {
    (
        (1.0f32 / 240.0)..(1.0 / 30.0),
        1u32..=16,
        1u32..=16,
        prop::sample::select(vec![Dashpot::Auto, Dashpot::Implicit, Dashpot::Explicit]),
        prop::sample::select(vec![Kernels::Scalar, Kernels::Simd]),
        prop::bool::weighted(0.25),
    )
        .prop_map(
            |(frame_dt, substeps, iterations, dashpot, kernels, constraint)| SolverSettings {
                frame_dt,
                substeps,
                iterations,
                gravity: Vec3::ZERO,
                dashpot,
                kernels,
                spring_mode: if constraint {
                    SpringMode::Constraint
                } else {
                    SpringMode::Explicit
                },
                solver: viscera::Solver::GaussSeidel,
                max_substeps: viscera::DEFAULT_MAX_SUBSTEPS,
            },
        )
}

/// A scene maker: the builder of one body of the given material (everything else —
/// mesh, pins, loads, settings — fixed by the case).
type Build<'a> = &'a dyn Fn(&Material) -> SceneBuilder;

// ---------------------------------------------------------------------------------
// Stability
// ---------------------------------------------------------------------------------

/// Where the explicit part of a world's step stands, from a scalar model of one
/// mode of it, with Gershgorin bounds over the nodes.
///
/// One substep of the engine is, per mode of angular frequency `ω` (`θ = ω Δt`), with
/// `q` the factor the implicit damping (node damping `b0`, implicit dashpots) leaves
/// of the velocity and `c_e Δt` the explicit dashpot's share:
/// `v' = p v − Δt ω² x`, `x' = x + Δt v'`, `p = q − c_e Δt`. Its matrix has determinant
/// `p` and trace `1 − θ² + p`, so it is stable for `θ² < 2 (1 + p)`: 4 without damping,
/// but only 2 under heavy implicit damping (`q → 0`) and less with explicit dashpots.
/// `World::stability` and `sufficient_stability_ratio` test `θ² < 4` alone. The ratio
/// used here ([`Bound::ratio`]) takes the worst `q`, so it asks `θ² < 2 (1 − c_e Δt)`.
#[derive(Clone, Copy, Debug)]
struct Bound {
    /// `Δt² λ / 4` with `λ = max_i Σ_{springs at i} k (w_i + w_j)` and `k` the largest
    /// explicit slope (`k2 + k_m`, plus `3 k1 e²` at the largest extension the strain
    /// limits or attachments allow; infinite for a cubic law without strain limit), as
    /// in `sufficient_stability_ratio`.
    elastic: f64,
    /// `c_e Δt = Δt max_i Σ b1 (w_i + w_j)` over the explicit dashpots.
    explicit_dashpot: f64,
    /// The same over the implicit dashpots, `c_i Δt`.
    implicit_dashpot: f64,
}

/// The combined ratio.
impl Bound {
    /// `elastic / ((1 − c_e Δt) / 2)`: the scene is stable below 1 whatever the
    /// implicit damping (`q` anywhere in (0, 1]). `q` is not taken from [`Bound::p`]:
    /// XPBD damps too (constraint damping, and in constraint mode every spring's `b1`
    /// as XPBD damping), and a Maxwell branch at 0.99 of the bound with `q` from the
    /// node damping alone went unstable from rest in constraint mode.
    fn ratio(&self) -> f64 {
        if self.explicit_dashpot >= 1.0 {
            f64::INFINITY
        } else {
            2.0 * self.elastic / (1.0 - self.explicit_dashpot)
        }
    }
}

/// The [`Bound`] of `world`. With `all_springs` the spring law counts in constraint
/// mode too (where it is not explicit, but where the projection resolves it only for
/// such stiffnesses; see [`prop_energy_does_not_grow`]).
fn bound(world: &World, all_springs: bool) -> Bound {
    let s = world.settings();
    let dt = f64::from(s.substep_dt());
    let constraint = s.spring_mode == SpringMode::Constraint;
    let sys = world.system();
    let n = world.nodes();
    let w: Vec<f64> = n.inv_masses.iter().map(|&w| f64::from(w)).collect();
    let x = &n.positions;
    let att = &sys.attachments;
    let pull = (0..att.len())
        .map(|k| f64::from((att.targets[k] - x[att.nodes[k] as usize]).length()))
        .fold(0.0, f64::max);
    let mut elastic = vec![0.0f64; w.len()];
    let mut explicit = vec![0.0f64; w.len()];
    let mut implicit = vec![0.0f64; w.len()];
    for isl in world.islands() {
        let (sp, sl, f) = (&isl.springs, &isl.strain_limits, isl.first as usize);
        let bands: HashMap<(u32, u32), f32> = (0..sl.len())
            .map(|j| {
                (
                    (sl.a[j], sl.b[j]),
                    sl.max_stretch[j].max(sl.max_compression[j]),
                )
            })
            .collect();
        // The engine's Auto split (docs/model.md, section 4): a dashpot is implicit
        // where either end's `Δt Σ b1 (w_i + √(w_i w_j)) / 2` exceeds 0.5.
        let mut row = vec![0.0f64; isl.len as usize];
        for k in 0..sp.len() {
            let (a, b) = (sp.a[k] as usize, sp.b[k] as usize);
            let off = (w[f + a] * w[f + b]).sqrt();
            row[a] += (w[f + a] + off) * f64::from(sp.b1[k]);
            row[b] += (w[f + b] + off) * f64::from(sp.b1[k]);
        }
        for k in 0..sp.len() {
            let (la, lb) = (sp.a[k] as usize, sp.b[k] as usize);
            let (a, b) = (f + la, f + lb);
            let law = !constraint || all_springs;
            let cubic = if !law || sp.k1[k] == 0.0 {
                0.0
            } else {
                match bands.get(&(sp.a[k], sp.b[k])) {
                    Some(&l) => {
                        let e = (f64::from(sp.rest_lengths[k]) * f64::from(l)).max(pull);
                        3.0 * f64::from(sp.k1[k]) * e * e
                    }
                    None => f64::INFINITY,
                }
            };
            let k2 = if law { f64::from(sp.k2[k]) } else { 0.0 };
            let ws = w[a] + w[b];
            let c = (k2 + f64::from(sp.maxwell_stiffness[k]) + cubic) * ws;
            elastic[a] += c;
            elastic[b] += c;
            if !constraint {
                let b1 = f64::from(sp.b1[k]) * ws;
                let is_implicit = match s.dashpot {
                    Dashpot::Explicit => false,
                    Dashpot::Implicit => true,
                    Dashpot::Auto => dt * row[la].max(row[lb]) / 2.0 > 0.5,
                };
                let to = if is_implicit {
                    &mut implicit
                } else {
                    &mut explicit
                };
                to[a] += b1;
                to[b] += b1;
            }
        }
    }
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, &c| m.max(c));
    let ce = dt * max(&explicit);
    Bound {
        elastic: max(&elastic) * dt * dt / 4.0,
        explicit_dashpot: ce,
        implicit_dashpot: dt * max(&implicit),
    }
}

/// Largest `c_i Δt` of the implicit dashpots the properties step: past about 5e3 the
/// implicit dashpot solve runs away or returns NaN (`implicit_dashpot_solve_stays_finite`).
const MAX_IMPLICIT_DASHPOT: f64 = 1e4;

/// Build the scene `build` makes of `m`, softened if needed so that its [`Bound`]
/// ratio is at most `target`: explicit dashpots with `c_e Δt > 0.5` get a smaller `b1`
/// (so `c_e Δt ≤ 0.5`), and implicit ones with `c_i Δt` past [`MAX_IMPLICIT_DASHPOT`]
/// too; in constraint mode with spring damping (`b1 > 0`) the Maxwell branch is
/// dropped; an explicit cubic law without strain limit (which has no bound)
/// loses its cubic term; then every explicit stiffness (`k1`, `k2` and `k_m`; in
/// constraint mode only `k_m`, unless `all_springs`) is scaled by one factor. `None`
/// if the builder refuses the scene. Returns the world, the material it was built
/// with and its bound.
fn stable_world(
    build: Build<'_>,
    m: &Material,
    target: f64,
    all_springs: bool,
) -> Option<(World, Material, Bound)> {
    let mut m = *m;
    let (world, _) = build(&m).build().ok()?;
    let law = all_springs || world.settings().spring_mode == SpringMode::Explicit;
    if world.settings().spring_mode == SpringMode::Constraint && m.b1 > 0.0 {
        // An explicit Maxwell branch next to damped spring constraints has no bound
        // found here (`constraint_mode_maxwell_stays_at_rest`).
        m.maxwell_stiffness = 0.0;
    }
    if law && m.k1 > 0.0 && m.strain_limit.is_none() {
        m.k1 = 0.0;
    }
    let b = bound(&world, all_springs);
    if b.explicit_dashpot > 0.5 {
        m.b1 *= (0.5 / b.explicit_dashpot) as f32;
    }
    if b.implicit_dashpot > MAX_IMPLICIT_DASHPOT {
        m.b1 *= (MAX_IMPLICIT_DASHPOT / b.implicit_dashpot) as f32;
    }
    let (mut world, _) = build(&m).build().ok()?;
    let mut b = bound(&world, all_springs);
    // The scaling is linear in the stiffnesses; f32 rounding may need a second go.
    for _ in 0..3 {
        if b.ratio() <= target {
            return Some((world, m, b));
        }
        let s = (0.99 * target / b.ratio()) as f32;
        m.maxwell_stiffness *= s;
        if law {
            m.k1 *= s;
            m.k2 *= s;
        }
        (world, _) = build(&m).build().ok()?;
        b = bound(&world, all_springs);
    }
    panic!("could not soften {m:?} below {target}: {b:?}");
}

// ---------------------------------------------------------------------------------
// Observables computed here, in f64
// ---------------------------------------------------------------------------------

/// Linear momentum `Σ m v` of the dynamic nodes (f64).
fn momentum(world: &World) -> DVec3 {
    let n = world.nodes();
    (0..n.len())
        .filter(|&i| n.inv_masses[i] > 0.0)
        .map(|i| f64::from(n.masses[i]) * n.velocities[i].as_dvec3())
        .sum()
}

/// `Σ m |v|` of the dynamic nodes: the momentum scale of a velocity field.
fn momentum_scale(world: &World) -> f64 {
    let n = world.nodes();
    (0..n.len())
        .filter(|&i| n.inv_masses[i] > 0.0)
        .map(|i| f64::from(n.masses[i]) * f64::from(n.velocities[i].length()))
        .sum()
}

/// Elastic energy (J) of the spring law `f_el` (docs/model.md, section 2) at extension
/// `e`, its integral in f64: `k1 e⁴ / 4` up to `e* = √(k2 / 3 k1)`, then
/// `k1 e*⁴ / 4 + k1 e*³ (|e| − e*) + k2 (|e| − e*)² / 2`; `k2 e² / 2` for `k1 = 0`,
/// `k1 e⁴ / 4` for `k2 = 0`.
fn spring_energy(e: f64, k1: f64, k2: f64) -> f64 {
    if k1 <= 0.0 {
        return 0.5 * k2 * e * e;
    }
    if k2 <= 0.0 {
        return 0.25 * k1 * e.powi(4);
    }
    let es = (k2 / (3.0 * k1)).sqrt();
    let a = e.abs();
    if a <= es {
        0.25 * k1 * a.powi(4)
    } else {
        let d = a - es;
        0.25 * k1 * es.powi(4) + k1 * es.powi(3) * d + 0.5 * k2 * d * d
    }
}

/// What [`energy`] measures, term by term (J).
#[derive(Clone, Copy, Debug, Default)]
struct Energy {
    /// `Σ ½ m v²` over the dynamic nodes.
    kinetic: f64,
    /// The spring law's energy plus the Maxwell branches' `½ k_m (e − q)²`.
    springs: f64,
    /// `κ (V − V0)² / (2 V0)` per tet (or `(V − p V0)² / (2 V0 c)` of a sac), for a
    /// compliance `c = 1/κ > 0`.
    volume: f64,
    /// `C² / (2 α)` of each compliant strain limit past its band.
    strain: f64,
}

/// The sum.
impl Energy {
    /// The sum of the terms.
    fn total(&self) -> f64 {
        self.kinetic + self.springs + self.volume + self.strain
    }
}

/// Signed volume of tet `t` times 6.
fn six_volume(x: &[DVec3], t: &[u32; 4]) -> f64 {
    let [a, b, c, d] = t.map(|i| x[i as usize]);
    (b - a).cross(c - a).dot(d - a)
}

/// Volume enclosed by the outward triangles `surface` (m³).
fn enclosed_volume(x: &[DVec3], surface: &[[u32; 3]]) -> f64 {
    surface
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| x[i as usize]);
            a.cross(b).dot(c)
        })
        .sum::<f64>()
        / 6.0
}

/// Node positions in f64.
fn f64_positions(x: &[Vec3]) -> Vec<DVec3> {
    x.iter().map(|p| p.as_dvec3()).collect()
}

/// The mechanical energy of a world of one body without gravity, loads or
/// attachments, in f64 from the positions, the velocities, the rest positions, the
/// Maxwell states and the body's material: what the model's forces and compliant
/// constraints derive from (docs/model.md, sections 2 and 3). Hard constraints
/// (compliance 0) hold no energy while they are satisfied and are left out.
fn energy(world: &World) -> Energy {
    let n = world.nodes();
    let x = f64_positions(&n.positions);
    let x0 = f64_positions(&n.rest_positions);
    let body = &world.bodies()[0];
    let m = &body.material;
    let mut out = Energy {
        kinetic: (0..n.len())
            .filter(|&i| n.inv_masses[i] > 0.0)
            .map(|i| 0.5 * f64::from(n.masses[i]) * n.velocities[i].as_dvec3().length_squared())
            .sum(),
        ..Energy::default()
    };
    for isl in world.islands() {
        let f = isl.first as usize;
        let sp = &isl.springs;
        for k in 0..sp.len() {
            let (a, b) = (f + sp.a[k] as usize, f + sp.b[k] as usize);
            let e = (x[b] - x[a]).length() - (x0[b] - x0[a]).length();
            out.springs += spring_energy(e, f64::from(sp.k1[k]), f64::from(sp.k2[k]));
            let km = f64::from(sp.maxwell_stiffness[k]);
            if km > 0.0 {
                let d = e - f64::from(sp.maxwell_state[k]);
                out.springs += 0.5 * km * d * d;
            }
        }
        let sl = &isl.strain_limits;
        for k in 0..sl.len() {
            let alpha = f64::from(sl.compliances[k]);
            if alpha > 0.0 {
                let (a, b) = (f + sl.a[k] as usize, f + sl.b[k] as usize);
                let l0 = (x0[b] - x0[a]).length();
                let l = (x[b] - x[a]).length();
                let over = l - (1.0 + f64::from(sl.max_stretch[k])) * l0;
                let under = (1.0 - f64::from(sl.max_compression[k])) * l0 - l;
                let c = over.max(under).max(0.0);
                out.strain += c * c / (2.0 * alpha);
            }
        }
    }
    if let Some(c) = m.volume_compliance.filter(|&c| c > 0.0) {
        let c = f64::from(c);
        for t in &body.tets {
            let v0 = six_volume(&x0, t) / 6.0;
            let dv = six_volume(&x, t) / 6.0 - v0;
            out.volume += dv * dv / (2.0 * v0 * c);
        }
        if body.tets.is_empty() {
            let v0 = enclosed_volume(&x0, &body.surface);
            let d = enclosed_volume(&x, &body.surface) - f64::from(m.pressure) * v0;
            out.volume += d * d / (2.0 * v0 * c);
        }
    }
    out
}

/// A xorshift generator of uniform numbers in [-1, 1) from `seed`.
fn uniform(seed: u64) -> impl FnMut() -> f32 {
    let mut s = seed | 1;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }
}

/// A random vector in the unit cube [-1, 1)³.
fn random_vec(rnd: &mut impl FnMut() -> f32) -> Vec3 {
    Vec3::new(rnd(), rnd(), rnd())
}

/// Shortest edge of body 0's tets or surface triangles at rest (m).
fn shortest_edge(world: &World) -> f32 {
    let x = &world.nodes().rest_positions;
    let body = &world.bodies()[0];
    let tets = body
        .tets
        .iter()
        .flat_map(|t| [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)].map(|(i, j)| (t[i], t[j])));
    let tris = body
        .surface
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]);
    tets.chain(tris)
        .map(|(a, b)| (x[b as usize] - x[a as usize]).length())
        .fold(f32::INFINITY, f32::min)
}

/// Whether `x` puts a spring edge of `world` past its strain limit band or turns a tet
/// inside out.
fn outside_bands(world: &World, x: &[Vec3]) -> bool {
    let x0 = &world.nodes().rest_positions;
    let strain = world.islands().iter().any(|isl| {
        let f = isl.first as usize;
        let sl = &isl.strain_limits;
        (0..sl.len()).any(|k| {
            let (a, b) = (f + sl.a[k] as usize, f + sl.b[k] as usize);
            let (l0, l) = ((x0[b] - x0[a]).length(), (x[b] - x[a]).length());
            l > (1.0 + sl.max_stretch[k]) * l0 || l < (1.0 - sl.max_compression[k]) * l0
        })
    });
    let inverted = world.bodies()[0].tets.iter().any(|t| {
        let [a, b, c, d] = t.map(|i| x[i as usize]);
        (b - a).cross(c - a).dot(d - a) <= 0.0
    });
    strain || inverted
}

/// The rest positions with every movable node displaced by up to `fraction` of the
/// shortest edge in each axis (uniform, from `seed`), the fraction halved until every
/// edge is inside its strain limits and no tet is inverted (a broken hard limit would
/// be projected back within one substep, an impulse from outside the energy
/// [`energy`] measures; past a limit the cubic law's slope has no bound).
fn perturbed(world: &World, fraction: f32, seed: u64) -> Vec<Vec3> {
    let n = world.nodes();
    let h = shortest_edge(world);
    let mut amp = fraction * h;
    loop {
        let mut rnd = uniform(seed);
        let x: Vec<Vec3> = (0..n.len())
            .map(|i| {
                let d = random_vec(&mut rnd) * amp;
                n.rest_positions[i] + if n.inv_masses[i] > 0.0 { d } else { Vec3::ZERO }
            })
            .collect();
        if !outside_bands(world, &x) || amp < 1e-6 * h {
            return x;
        }
        amp *= 0.5;
    }
}

/// The largest constraint stiffness ratios `ρ = Δt² Σ_k w_k |∇_k C|² / α` of body 0's
/// compliant volume constraints (`α = 36 V0 c`) and compliant strain limits at rest
/// (f64), in that order. `ρ` is to a constraint what `Δt² k / m` is to a spring (for
/// a tet, `ρ ≈ (2/3) (Δt c_s / h)²` with `c_s = √(κ/ϱ)` the bulk wave speed and `h` the
/// edge): below about 1 a few Gauss–Seidel sweeps resolve the constraint; far above 1
/// they leave most of its error, and that residual, held by a stiff compliance, is not
/// an energy the projection dissipates (see [`prop_energy_does_not_grow`]).
fn constraint_ratios(world: &World) -> (f64, f64) {
    let n = world.nodes();
    let x = f64_positions(&n.rest_positions);
    let w: Vec<f64> = n.inv_masses.iter().map(|&w| f64::from(w)).collect();
    let dt = f64::from(world.settings().substep_dt());
    let body = &world.bodies()[0];
    let mut vol = 0.0f64;
    if let Some(c) = body.material.volume_compliance {
        let c = f64::from(c);
        for t in &body.tets {
            let [a, b, cc, d] = t.map(|i| x[i as usize]);
            let (e1, e2, e3) = (b - a, cc - a, d - a);
            let g = [e2.cross(e3), e3.cross(e1), e1.cross(e2)];
            let g0 = -(g[0] + g[1] + g[2]);
            let s = w[t[0] as usize] * g0.length_squared()
                + (0..3)
                    .map(|k| w[t[k + 1] as usize] * g[k].length_squared())
                    .sum::<f64>();
            vol = vol.max(dt * dt * s / (6.0 * e1.dot(g[0]) * c));
        }
        if body.tets.is_empty() {
            let mut g = vec![DVec3::ZERO; x.len()];
            for t in &body.surface {
                let [a, b, cc] = t.map(|i| x[i as usize]);
                g[t[0] as usize] += b.cross(cc);
                g[t[1] as usize] += cc.cross(a);
                g[t[2] as usize] += a.cross(b);
            }
            let s: f64 = (0..x.len()).map(|i| w[i] * g[i].length_squared()).sum();
            let s6 = 6.0 * enclosed_volume(&x, &body.surface);
            vol = vol.max(dt * dt * s / (6.0 * s6 * c));
        }
    }
    let mut strain = 0.0f64;
    for isl in world.islands() {
        let f = isl.first as usize;
        let sl = &isl.strain_limits;
        for k in 0..sl.len() {
            let alpha = f64::from(sl.compliances[k]);
            if alpha > 0.0 {
                let (a, b) = (f + sl.a[k] as usize, f + sl.b[k] as usize);
                strain = strain.max(dt * dt * (w[a] + w[b]) / alpha);
            }
        }
    }
    (vol, strain)
}

/// `m` with its compliant volume constraints and strain limits softened so that their
/// stiffness ratios ([`constraint_ratios`]) in `world` (built of `m`) are at most
/// `rho`.
fn soften_constraints(world: &World, m: &Material, rho: f64) -> Material {
    let (vol, strain) = constraint_ratios(world);
    let mut m = *m;
    if let Some(c) = m.volume_compliance.as_mut() {
        if *c > 0.0 && vol > rho {
            *c *= (1.01 * vol / rho) as f32;
        }
    }
    if let Some(s) = m.strain_limit.as_mut() {
        if s.compliance > 0.0 && strain > rho {
            s.compliance *= (1.01 * strain / rho) as f32;
        }
    }
    m
}

// ---------------------------------------------------------------------------------
// 1. Recovery from inverted compression
// ---------------------------------------------------------------------------------

/// A case of property 1: the box, its material's scales, the settings and the
/// compression.
#[derive(Clone, Debug)]
struct Recovery {
    /// The box (bottom face at z = 0, pinned).
    shape: Shape,
    /// Density (kg/m³).
    density: f32,
    /// Node frequency `√(k2 / m)` (rad/s), `m` the mean node mass.
    omega: f32,
    /// Node damping rate `b0 / m` (1/s).
    damping: f32,
    /// Dashpot time `b1 / k2` (s).
    dashpot: f32,
    /// Strain limits (hard).
    strain_limit: StrainLimit,
    /// Settings (springs as forces; the substeps are raised to the stability bound).
    settings: SolverSettings,
    /// The height factor `z → f z`: below 0 the box is pushed through its base.
    factor: f32,
}

/// The cases of property 1 (the family its doc states).
fn recovery_case() -> impl Strategy<Value = Recovery> {
    (
        (0.02f32..0.06, prop::array::uniform3(1.0f32..1.25)).prop_map(|(e, r)| Shape::Box {
            size: Vec3::from(r) * e,
            cells: [2; 3],
        }),
        800.0f32..1200.0,
        log_uniform(100.0, 200.0),
        log_uniform(10.0, 50.0),
        zero_or(0.3, 1e-4, 1e-2),
        (0.3f32..0.5, 0.3f32..0.5).prop_map(|(max_stretch, max_compression)| StrainLimit {
            max_stretch,
            max_compression,
            compliance: 0.0,
        }),
        settings().prop_map(|s| SolverSettings {
            iterations: s.iterations.max(4),
            spring_mode: SpringMode::Explicit,
            solver: viscera::Solver::GaussSeidel,
            ..s
        }),
        -1.0f32..0.5,
    )
        .prop_map(
            |(shape, density, omega, damping, dashpot, strain_limit, settings, factor)| Recovery {
                shape,
                density,
                omega,
                damping,
                dashpot,
                strain_limit,
                settings,
                factor,
            },
        )
}

/// Seconds property 1 runs after the release.
const RECOVERY_TIME: f32 = 1.0;
/// Largest mean node distance from rest after [`RECOVERY_TIME`], over the box's
/// longest edge.
const RECOVERY_BOUND: f64 = 0.05;

/// The box of a [`Recovery`] case, pinned at its base, with hard tet volumes and linear
/// springs, and the substeps raised until its [`Bound`] ratio is at most 1; and the
/// box's rest positions.
fn recovery_world(r: &Recovery) -> Result<(World, Vec<Vec3>), TestCaseError> {
    let Shape::Box { size, cells } = r.shape else {
        return Err(TestCaseError::fail("not a box"));
    };
    let nodes = (cells[0] + 1) * (cells[1] + 1) * (cells[2] + 1);
    let mass = r.density * size.x * size.y * size.z / nodes as f32;
    let k2 = mass * r.omega * r.omega;
    let m = Material {
        density: r.density,
        k1: 0.0,
        k2,
        b1: k2 * r.dashpot,
        b0: mass * r.damping,
        maxwell_stiffness: 0.0,
        strain_limit: Some(r.strain_limit),
        volume_compliance: Some(0.0),
        pressure: 1.0,
        constraint_damping: 0.0,
        ..Material::soft_tissue()
    };
    let mesh = box_tets(Vec3::ZERO, size, cells);
    let make = |s: SolverSettings| {
        let mut scene = SceneBuilder::new();
        let b = scene.solid("box", &mesh, &m);
        scene.pin_where(b, |p| p.z < 1e-6);
        scene.settings(s);
        scene
            .build()
            .map(|(w, _)| w)
            .map_err(|e| TestCaseError::fail(e.to_string()))
    };
    let mut s = r.settings;
    let mut world = make(s)?;
    loop {
        let ratio = bound(&world, false).ratio();
        if ratio <= 1.0 {
            return Ok((world, mesh.positions));
        }
        s.substeps = (f64::from(s.substeps) * ratio.sqrt().clamp(1.01, 2.0)).ceil() as u32;
        world = make(s)?;
    }
}

/// Press, release and step a [`Recovery`] case for [`RECOVERY_TIME`]; returns the
/// mean node distance from rest over the longest edge and the number of tets not
/// positively oriented.
fn recover(r: &Recovery) -> Result<(f64, usize, World), TestCaseError> {
    let (mut world, rest) = recovery_world(r)?;
    let pressed: Vec<Vec3> = rest
        .iter()
        .map(|p| Vec3::new(p.x, p.y, r.factor * p.z))
        .collect();
    world
        .set_positions(&pressed)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let frames = (RECOVERY_TIME / world.settings().frame_dt).ceil() as usize;
    for _ in 0..frames {
        world.step();
    }
    let x = f64_positions(world.positions());
    let x0 = f64_positions(&rest);
    let mean = x
        .iter()
        .zip(&x0)
        .map(|(a, b)| (*a - *b).length())
        .sum::<f64>()
        / x.len() as f64;
    let longest = x0.iter().fold(DVec3::ZERO, |m, p| m.max(*p)).max_element();
    let inverted = world.bodies()[0]
        .tets
        .iter()
        .filter(|t| six_volume(&x, t) <= 0.0)
        .count();
    Ok((mean / longest, inverted, world))
}

/// **Property 1: recovery from inverted compression** (the seed's figure 16). A
/// box pinned at its base (z = 0) is pressed by moving its nodes to `z → f z`, `f`
/// from −1 (mirrored through the base: every tet inverted) to 0.5, then released
/// with zero velocity and stepped for 1 s. Bound: the mean node distance from rest
/// is under 5 % of the longest edge and every tet's signed volume is positive. The
/// springs are at rest in the mirrored state (only the tet volume constraints push
/// it back), so this is a test of the constraints undoing the inversion and of
/// the springs then finding the rest shape. 5 % after 1 s: the node damping's time
/// constant is at most 0.1 s here (rate 10 to 50 /s), so a body that is not stuck
/// is within e^-10 of its rest shape by then; a stuck one stays at 15 to 90 %.
///
/// Covered (the family where it held in every one of the cases measured): boxes of
/// 2 × 2 × 2 cells, 20 to 75 mm a side (aspect ≤ 1.25), density 800 to 1200 kg/m³,
/// linear springs (`k1 = 0`) with a node frequency `√(k2/m)` of 100 to 200 rad/s,
/// node damping `b0/m` 10 to 50 /s, dashpot `b1/k2` 0 or 1e-4 to 1e-2 s, hard tet
/// volumes, hard strain limits of ±30 to 50 %; any frame length, sweeps 4 to 16,
/// any dashpot mode and kernel set, springs as forces with the substeps raised to
/// the stability bound [`Bound`].
///
/// Not covered because it fails (measured on random draws; see STABILITY.md): 3³
/// cells (0.3 % of cases), 4³ cells (about 5 %), compliant tet volumes even at
/// κ ≥ 1 MPa (2 %), springs in constraint mode (1 %), no strain limits (most
/// inverted cases), the figure-16 cube's own material scaled by 0.5 to 2 on 10 mm
/// cells (3 to 7 %), slender boxes. The failed cases end with every tet positive
/// but the mesh folded into another configuration the springs and volumes hold:
/// the method has no unique rest state once inverted. `inverted_box_can_stay_folded`
/// (ignored) keeps one. The cubic law is not covered (docs/experiments.md, the
/// recovery experiment, already reports it ending tangled).
#[test]
fn prop_recovers_from_inverted_compression() {
    check(
        "prop_recovers_from_inverted_compression",
        recovery_case(),
        |r| {
            let (err, inverted, world) = recover(&r)?;
            prop_assert!(
            err <= RECOVERY_BOUND && inverted == 0,
            "after {RECOVERY_TIME} s: mean distance from rest {:.2} % of the longest edge, {inverted} of {} tets not positive ({} substeps)",
            100.0 * err,
            world.bodies()[0].tets.len(),
            world.settings().substeps
        );
            Ok(true)
        },
    );
}

// ---------------------------------------------------------------------------------
// 2. No non-finite value
// ---------------------------------------------------------------------------------

/// A scene of property 2: one body and everything that may act on it.
#[derive(Clone, Debug)]
struct Robust {
    /// The body's mesh.
    shape: Shape,
    /// Its material (softened by [`stable_world`] before use).
    material: Material,
    /// Settings; gravity is set from `gravity`.
    settings: SolverSettings,
    /// Gravity (m/s²).
    gravity: Vec3,
    /// Whether the nodes in the lowest fifth of the body are pinned.
    pin_bottom: bool,
    /// Loads: (node index modulo the node count, acceleration it gives the node's
    /// mass, m/s²).
    loads: Vec<(usize, Vec3)>,
    /// Attachments: (node modulo the node count, target offset from the node (m),
    /// compliance (m/N)).
    attachments: Vec<(usize, Vec3, f32)>,
    /// Whether a floor plane sits 2 mm under the body.
    floor: bool,
    /// Whether a grasper comes down on the body's top, closes and lifts.
    tool: bool,
}

/// The scenes of property 2.
fn robust_scene() -> impl Strategy<Value = Robust> {
    (
        any_shape(),
        material(),
        settings(),
        prop_oneof![
            Just(Vec3::ZERO),
            prop::array::uniform3(-20.0f32..20.0).prop_map(Vec3::from)
        ],
        any::<bool>(),
        prop::collection::vec(
            (
                any::<usize>(),
                prop::array::uniform3(-100.0f32..100.0).prop_map(Vec3::from),
            ),
            0..4,
        ),
        prop::collection::vec(
            (
                any::<usize>(),
                prop::array::uniform3(-0.005f32..0.005).prop_map(Vec3::from),
                zero_or(0.5, 1e-6, 1e-3),
            ),
            0..3,
        ),
        any::<bool>(),
        prop::bool::weighted(0.3),
    )
        .prop_map(
            |(shape, material, settings, gravity, pin_bottom, loads, attachments, floor, tool)| {
                Robust {
                    shape,
                    material,
                    settings,
                    gravity,
                    pin_bottom,
                    loads,
                    attachments,
                    floor,
                    tool,
                }
            },
        )
}

/// Frames each case of property 2 runs.
const ROBUST_FRAMES: usize = 24;

/// The builder of a [`Robust`] scene with material `m`.
fn robust_builder(r: &Robust, m: &Material) -> SceneBuilder {
    let mut s = SceneBuilder::new();
    let b = r.shape.add(&mut s, m);
    // The mesh again, for the node positions (the generators are deterministic).
    let mut probe = SceneBuilder::new();
    r.shape.add(&mut probe, m);
    let x: Vec<Vec3> = probe
        .build()
        .map(|(w, _)| w.positions().to_vec())
        .unwrap_or_default();
    let n = x.len().max(1);
    let (lo, hi) = x.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    if r.pin_bottom {
        let cut = lo.z + 0.2 * (hi.z - lo.z);
        s.pin_where(b, |p| p.z <= cut);
    }
    for &(k, a) in &r.loads {
        let i = k % n;
        let mass = m.density * 1e-6;
        s.load(b, i as u32, a * mass);
    }
    for &(k, offset, alpha) in &r.attachments {
        let i = k % n;
        if let Some(&p) = x.get(i) {
            s.attach(b, i as u32, p + offset, alpha);
        }
    }
    if r.floor {
        s.plane(Vec3::Z, lo.z - 0.002, 0.0);
    }
    if r.tool {
        s.collide(b, Collision::surface(0.0005));
        s.tool(
            "grasper",
            &ToolDesc::grasper(),
            ToolPose {
                position: Vec3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), hi.z + 0.04),
                rotation: Quat::IDENTITY,
                opening: 0.6,
            },
        );
    }
    s.settings(SolverSettings {
        gravity: r.gravity,
        ..r.settings
    });
    s
}

/// Every value the world reports, or `Err` naming the first non-finite one.
fn all_finite(world: &World, scratch: &mut Vec<Vec3>) -> Result<(), String> {
    let n = world.nodes();
    if let Some(i) = n.positions.iter().position(|p| !p.is_finite()) {
        return Err(format!("position of node {i}: {}", n.positions[i]));
    }
    if let Some(i) = n.velocities.iter().position(|v| !v.is_finite()) {
        return Err(format!("velocity of node {i}: {}", n.velocities[i]));
    }
    world.internal_forces(scratch);
    if let Some(i) = scratch.iter().position(|f| !f.is_finite()) {
        return Err(format!("internal force on node {i}: {}", scratch[i]));
    }
    let held: Vec<NodeId> = (0..n.len())
        .filter(|&i| n.kinds[i] != NodeKind::Dynamic)
        .map(|i| NodeId(i as u32))
        .collect();
    let reaction = world.reaction_force(&held);
    if !reaction.is_finite() {
        return Err(format!("reaction force {reaction}"));
    }
    for k in 0..world.system().attachments.len() {
        let f = world.attachment_force(viscera::constraints::AttachmentId(k as u32));
        if !f.is_finite() {
            return Err(format!("attachment {k} force {f}"));
        }
    }
    for t in 0..world.tools().len() {
        let (f, tq) = world.tool_wrench(viscera::ToolId(t as u32));
        if !(f.is_finite() && tq.is_finite()) {
            return Err(format!("tool wrench {f}, {tq}"));
        }
    }
    let e = world.kinetic_energy();
    let v = world.body_volume(0);
    if !(e.is_finite() && v.is_finite()) {
        return Err(format!("kinetic energy {e}, volume {v}"));
    }
    Ok(())
}

/// Step a [`Robust`] scene; `Ok(None)` if the builder refused it.
fn run_robust(r: &Robust) -> Result<Option<Bound>, TestCaseError> {
    // The cubic law is kept as drawn (in explicit mode `stable_world` softens it to
    // its slope at the strain limit, or drops it where there is no strain limit).
    let m = r.material;
    let build = |m: &Material| robust_builder(r, m);
    let Some((mut world, m, b)) = stable_world(&build, &m, 1.0, false) else {
        return Ok(None);
    };
    world
        .set_energy_guard(None)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let mut scratch = Vec::new();
    let (lo, hi) = world.positions().iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let top = Vec3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), hi.z + 0.0195);
    for f in 0..ROBUST_FRAMES {
        if r.tool {
            // Down to 2 mm into the top in 12 frames, close in 6, lift 10 mm in 6.
            let t = f as f32;
            let (pos, opening) = if f < 12 {
                (top + Vec3::Z * (0.02 - 0.022 * t / 11.0), 0.6)
            } else if f < 18 {
                (top - Vec3::Z * 0.002, 0.6 * (17.0 - t) / 5.0)
            } else {
                (top + Vec3::Z * (0.01 * (t - 17.0) / 6.0 - 0.002), 0.0)
            };
            world
                .set_tool_pose(
                    viscera::ToolId(0),
                    ToolPose {
                        position: pos,
                        rotation: Quat::IDENTITY,
                        opening,
                    },
                )
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
        }
        world.step();
        // Fault containment restores a frame that went non-finite or ran away (and
        // counts it): a contained fault is the failure this property looks for. (The
        // energy guard is off: see the property's doc.)
        if world.fault_count() > 0 {
            return Err(TestCaseError::fail(format!(
                "frame {f}: fault contained ({:?}); material as stepped {m:?}, bound {b:?}",
                world.faults()
            )));
        }
        if let Err(what) = all_finite(&world, &mut scratch) {
            return Err(TestCaseError::fail(format!(
                "frame {f}: non-finite {what}; material as stepped {m:?}, bound {b:?}"
            )));
        }
    }
    Ok(Some(b))
}

/// **Property 2: no non-finite value.** Any scene the builder accepts of one solid
/// or hollow body of any material above — pinned at its lowest fifth or free,
/// under gravity (up to 35 m/s² in any direction), up to 3 point loads (up to
/// 170 m/s² on a milligram-scale mass), up to 2 attachments pulling up to 9 mm
/// (hard or compliant), a floor plane, and a grasper that comes down, closes and
/// lifts — stepped for 24 frames inside the stability bound [`Bound`] (ratio ≤ 1),
/// keeps every position, velocity, internal force, reaction force on the held
/// nodes, attachment force, tool wrench, kinetic energy and volume finite.
///
/// Covered: every field of the material strategy, with the spring law in explicit
/// mode linear (`k1 = 0`; the cubic term has no a-priori bound, and the ignored
/// `explicit_cubic_law_stays_finite_within_hard_strain_limits` shows a cubic scene
/// inside the engine's bound going NaN) and in constraint mode as drawn, with
/// [`stable_world`]'s limits: implicit dashpots at `c_i Δt ≤ 1e4` (this property
/// found `implicit_dashpot_solve_stays_finite` in a 2048-case run) and no Maxwell
/// branch next to damped spring constraints. What breaks it: a scene past the
/// bound (at a ratio of 4 it fails within a case or two), the engine's own
/// `θ² < 4` criterion under heavy damping (`stability_bound_accounts_for_damping`),
/// or a NaN from a degenerate projection or solve.
#[test]
fn prop_no_non_finite_state() {
    check("prop_no_non_finite_state", robust_scene(), |r| {
        Ok(run_robust(&r)?.is_some())
    });
}

// ---------------------------------------------------------------------------------
// 3. Bounded energy
// ---------------------------------------------------------------------------------

/// Largest [`Bound`] ratio of the energy property.
const ENERGY_BOUND: f64 = 0.04;
/// Energy growth allowed per frame beyond the symplectic factor, relative to the start
/// energy: backward Euler (XPBD's compliant projection) only diminishes the energy of a
/// convex potential, and a tet volume potential `κ (V − V0)² / 2V0` is not convex in
/// the positions (`V` is cubic in them). With strong implicit dashpots holding the
/// body near rest, what the projection gives back shows: a 3³-cell box with `b1 ≈ 30`
/// (`Δt b1 w ≫ 1`) and only volume constraints gains 2.9e-5 `E_0` in one frame at one
/// sweep and 4.2e-5 `E_0` at 20 (the case the CI found, kept in the regressions file;
/// with `b1 ≤ 3` it loses energy every frame).
const ENERGY_FLOOR: f64 = 1e-4;
/// Frames each case of property 3 runs.
const ENERGY_FRAMES: usize = 30;

/// A case of property 3: a body, a material with damping and soft-enough constraints,
/// settings, whether its bottom is pinned, and a perturbation (fraction of the
/// shortest edge, seed).
fn energy_case() -> impl Strategy<Value = (Shape, Material, SolverSettings, bool, f32, u64)> {
    (
        any_shape(),
        material(),
        settings(),
        any::<bool>(),
        log_uniform(1e-2, 0.3),
        any::<u64>(),
    )
        .prop_map(|(shape, mut m, s, pin, fraction, seed)| {
            // Hard volume constraints hold no energy and a perturbation violates them;
            // the property is about damped bodies.
            if m.volume_compliance == Some(0.0) {
                m.volume_compliance = None;
            }
            if m.b0 == 0.0 && m.b1 == 0.0 {
                m.b0 = 1e-3;
            }
            (shape, m, s, pin, fraction, seed)
        })
}

/// The builder of one body of `shape` with `settings`, its lowest fifth pinned if
/// `pin`.
fn body_builder(shape: &Shape, m: &Material, settings: SolverSettings, pin: bool) -> SceneBuilder {
    let mut s = SceneBuilder::new();
    let b = shape.add(&mut s, m);
    if pin {
        let mut probe = SceneBuilder::new();
        shape.add(&mut probe, m);
        if let Ok((w, _)) = probe.build() {
            let (lo, hi) = w
                .positions()
                .iter()
                .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
                    (lo.min(p.z), hi.max(p.z))
                });
            let cut = lo + 0.2 * (hi - lo);
            s.pin_where(b, |p| p.z <= cut);
        }
    }
    s.settings(settings);
    s
}

/// Property 3b's bound on a body at rest (m/s): `16 u / Δt`, with `u` the f32 spacing
/// at the largest coordinate and `Δt` the world's substep, the velocity resolution of
/// one position difference over a substep, sixteen times over.
fn rest_speed_limit(world: &World) -> f32 {
    let u = world
        .positions()
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0f32, f32::max)
        * f32::EPSILON;
    16.0 * u / world.settings().substep_dt()
}

/// f32 resolution of the kinetic energy (J): `Σ m (u_i / Δt)²` with `u_i` the f32
/// spacing at node `i`'s position. A velocity is a position difference over a
/// substep, so it is known to about `u / Δt`; this is the energy noise one substep can
/// add.
fn kinetic_resolution(world: &World) -> f64 {
    let n = world.nodes();
    let dt = f64::from(world.settings().substep_dt());
    (0..n.len())
        .map(|i| {
            let u = f64::from(n.positions[i].abs().max_element()) * f64::from(f32::EPSILON);
            f64::from(n.masses[i]) * (u / dt).powi(2)
        })
        .sum()
}

/// Frames of a [`prop_energy_does_not_grow`] case: the energy after each frame and
/// what it is checked against. `Err` on the first frame past a bound.
fn run_energy(
    shape: &Shape,
    m: &Material,
    s: SolverSettings,
    pin: bool,
    fraction: f32,
    seed: u64,
) -> Result<bool, TestCaseError> {
    let build = |m: &Material| body_builder(shape, m, s, pin);
    let Some((world, m, b)) = stable_world(&build, m, ENERGY_BOUND, true) else {
        return Ok(false);
    };
    let mut m = soften_constraints(&world, &m, 1.0);
    if s.spring_mode == SpringMode::Constraint {
        // Spring constraints' XPBD damping at most γ = b1 / (k2 Δt) = 1, and no cubic
        // term (whose tangent near rest, floored at 1e-6 k2, makes γ unbounded).
        m.k1 = 0.0;
        m.b1 = m.b1.min(m.k2 * s.substep_dt());
    }
    let Ok((mut world, _)) = build(&m).build() else {
        return Ok(false);
    };
    world
        .set_positions(&perturbed(&world, fraction, seed))
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let sr = b.ratio().sqrt();
    let (per_frame, overall) = ((1.0 + sr) / (1.0 - sr), 1.0 / (1.0 - sr));
    let e0 = energy(&world).total();
    let mut prev = e0;
    for f in 0..ENERGY_FRAMES {
        world.step();
        let e = energy(&world);
        let tol = ENERGY_FLOOR * e0 + 10.0 * f64::from(s.substeps) * kinetic_resolution(&world);
        let t = e.total();
        prop_assert!(
            t <= per_frame * prev + tol && t <= overall * e0 + tol,
            "frame {f}: energy {t:e} J after {prev:e} J (start {e0:e} J; allowed {:e} J per frame, {:e} J overall): {e:?}; material as stepped {m:?}, bound {b:?}",
            per_frame * prev + tol,
            overall * e0 + tol
        );
        prev = t;
    }
    Ok(true)
}

/// **Property 3: bounded energy.** One body (any mesh above, free or with its lowest
/// fifth pinned), no gravity, loads, attachments or kinematic nodes; damping on
/// (`b0 > 0` or `b1 > 0`); released at rest from a random displacement of up to 1
/// to 30 % of its shortest edge per axis (halved until every edge is inside its
/// strain limits and no tet is inverted). Measured, in f64, after every one of 30
/// frames: `E = Σ ½ m v² + Σ_springs U(e) + Σ ½ k_m (e − q)² + Σ_tets κ (V − V0)² /
/// (2 V0) + Σ C² / (2 α)` over the compliant strain limits past their band, with
/// `U` the integral of the spring law (cubic `k1 e⁴ / 4` up to `e*`, then the linear
/// branch; [`spring_energy`]); for a sac `(V − p V0)² / (2 V0 c)` of its global
/// volume. Hard constraints hold no energy while satisfied and the start satisfies
/// them. This is the energy the model's forces derive from; damping, node damping
/// and XPBD's implicit compliant projection can only remove it.
///
/// Bound: `E_{k+1} ≤ E_k (1 + √r) / (1 − √r) + ε` every frame and
/// `E_k ≤ E_0 / (1 − √r) + ε` overall, with `r ≤ 0.04` the [`Bound`] ratio and
/// `ε = 1e-4 E_0 + 10 n Σ m (u / Δt)²` (growth a non-convex volume potential allows
/// under backward Euler, [`ENERGY_FLOOR`]; f32 rounding of the potential terms, and of
/// the velocities, known to a position spacing `u` over a substep, in each of the
/// `n` substeps). Why the factors: symplectic Euler does not conserve `E` but a
/// modified energy `Q` between `(1 − θ/2) 2E` and `(1 + θ/2) 2E`, `θ = ω Δt ≤ 2 √r`,
/// and damping makes `Q` decrease; so `E` may rise by that much and no more.
///
/// Covered: every material above with `b0` or `b1` positive, its spring law (in
/// either mode) softened to `r ≤ 0.04`, compliant volume constraints and strain
/// limits softened to a stiffness ratio `ρ = Δt² Σ w |∇C|² / α ≤ 1`
/// ([`constraint_ratios`]), hard volume constraints dropped; in constraint mode a
/// linear law with XPBD spring damping `γ = b1 / (k2 Δt) ≤ 1`. Past that the
/// damped spring constraints are far from converged at few sweeps and the energy
/// grows (a 1 × 1 × 3-cell box, `b1 = 20.7`, 2 substeps of 6 sweeps: +30 % in 11
/// frames; within the bound at 60 sweeps). Outside `ρ ≤ 1` the
/// property does not hold for XPBD at few sweeps (the engine and an independent f64
/// XPBD alike): a stiff tet volume (κ = 1.9 MPa on the 193-node liver at 10
/// substeps of 1.6 ms and 3 sweeps, `ρ ≈ 100`) leaves most of its error
/// unresolved, and the kinetic energy grows 50-fold from its low after a few
/// frames. What breaks the property: zero allowance (`E_{k+1} ≤ E_k`) fails
/// within a few cases on the symplectic oscillation alone; an unstable scene, a
/// damping term with the wrong sign, or a projection that adds energy.
#[test]
fn prop_energy_does_not_grow() {
    check(
        "prop_energy_does_not_grow",
        energy_case(),
        |(shape, m, s, pin, fraction, seed)| run_energy(&shape, &m, s, pin, fraction, seed),
    );
}

/// **Property 3b: a body at rest stays at rest.** Any body and material above
/// (pressure 1, so the rest shape is the equilibrium; inside the stability bound,
/// in constraint mode the spring law too: stiffer spring constraints next to a
/// stiff sac volume jitter at one sweep, see `constraint_mode_sac_stays_at_rest`),
/// free or pinned at its lowest fifth, no gravity or loads, stepped 30 frames from
/// its rest shape: no node ever moves faster than `16 u / Δt`, with `u` the f32
/// spacing at the largest coordinate and Δt the substep — the velocity resolution of
/// a position difference over one substep (1e-5 to 1e-3 m/s here). The measured
/// worst is under 3 `u / Δt`. What breaks it: any force or projection that is not
/// zero at rest (a spring law with `f(0) ≠ 0`, a volume target off the rest volume,
/// damping that pushes).
#[test]
fn prop_rest_stays_at_rest() {
    check(
        "prop_rest_stays_at_rest",
        (any_shape(), material(), settings(), any::<bool>()),
        |(shape, m, s, pin)| {
            let m = Material { pressure: 1.0, ..m };
            let build = |m: &Material| body_builder(&shape, m, s, pin);
            let Some((mut world, m, _)) = stable_world(&build, &m, 1.0, true) else {
                return Ok(false);
            };
            let limit = rest_speed_limit(&world);
            for f in 0..30 {
                world.step();
                let v = world
                    .nodes()
                    .velocities
                    .iter()
                    .map(|v| v.length())
                    .fold(0.0f32, f32::max);
                prop_assert!(
                v <= limit,
                "frame {f}: a node moves at {v:e} m/s (limit {limit:e}); material as stepped {m:?}"
            );
            }
            Ok(true)
        },
    );
}

// ---------------------------------------------------------------------------------
// 4. Volume bounds
// ---------------------------------------------------------------------------------

/// Largest load displacement per substep, `a Δt²`, as a fraction of the shortest edge
/// in property 4 (larger loads are cut to it).
const LOAD_RESOLUTION: f32 = 0.1;
/// The band of property 4 left to the solver (unresolved sweeps and f32), solids.
const SOLID_VOLUME_BAND: f64 = 0.05;
/// The same for solids at one sweep a substep.
const SOLID_VOLUME_BAND_ONE_SWEEP: f64 = 0.10;
/// The same for sacs (one global constraint, resolved in a sweep or two).
const SAC_VOLUME_BAND: f64 = 0.01;
/// Frames each case of property 4 runs.
const VOLUME_FRAMES: usize = 30;

/// Run a case of property 4: `shape` (solid or hollow) of material `m` with a volume
/// compliance `c`, hard strain limits, the lowest fifth of a solid pinned, and a load
/// `m_i a_i` on every dynamic node, `a_i` uniform in `[−a_max, a_max]³` from `seed`.
/// Checks `|V / V0 − 1| ≤ band + 6 p c` every frame with `p = Σ |F_i| / A` over the
/// surface area `A`.
fn run_volume(
    shape: &Shape,
    m: &Material,
    s: SolverSettings,
    c: f32,
    a_max: f32,
    seed: u64,
    band: f64,
) -> Result<bool, TestCaseError> {
    volume_excess(shape, m, s, c, a_max, seed, Some(band)).map(|e| e.is_some())
}

/// The body of [`run_volume`]: the largest `|V / V0 − 1| − 6 p c` over the frames
/// (`None` when the builder refused the case); with `band`, fails on the first frame
/// past `band + 6 p c`.
fn volume_excess(
    shape: &Shape,
    m: &Material,
    s: SolverSettings,
    c: f32,
    a_max: f32,
    seed: u64,
    band: Option<f64>,
) -> Result<Option<f64>, TestCaseError> {
    let solid = matches!(shape, Shape::Box { .. } | Shape::Liver { .. });
    let limit = m
        .strain_limit
        .map_or(0.3, |l| l.max_stretch.max(l.max_compression));
    let m = Material {
        volume_compliance: Some(c),
        pressure: 1.0,
        constraint_damping: 0.0,
        strain_limit: Some(StrainLimit {
            max_stretch: limit.min(0.5),
            max_compression: limit.min(0.5),
            compliance: 0.0,
        }),
        ..*m
    };
    let build = |m: &Material| body_builder(shape, m, s, solid);
    let Some((mut world, m, _)) = stable_world(&build, &m, 1.0, false) else {
        return Ok(None);
    };
    let a_max = a_max.min(LOAD_RESOLUTION * shortest_edge(&world) / s.substep_dt().powi(2));
    let x = f64_positions(&world.nodes().rest_positions);
    let area: f64 = world.bodies()[0]
        .surface
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| x[i as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    // Loads with no net force: a free sac then stays near the origin (see
    // `sac_away_from_origin_stays_at_rest` for why that matters).
    let mut rnd = uniform(seed);
    let n = world.nodes();
    let dynamic: Vec<usize> = (0..n.len()).filter(|&i| n.inv_masses[i] > 0.0).collect();
    let mut forces: Vec<Vec3> = dynamic
        .iter()
        .map(|&i| random_vec(&mut rnd) * a_max * n.masses[i])
        .collect();
    let mean = forces.iter().copied().sum::<Vec3>() / forces.len().max(1) as f32;
    forces.iter_mut().for_each(|f| *f -= mean);
    let load: f64 = forces.iter().map(|f| f64::from(f.length())).sum();
    for (&i, &f) in dynamic.iter().zip(&forces) {
        world
            .set_external_force(NodeId(i as u32), f)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
    }
    let elastic = 6.0 * load / area * f64::from(c);
    let mut excess = f64::NEG_INFINITY;
    for f in 0..VOLUME_FRAMES {
        world.step();
        let r = world.volume_ratio(0);
        excess = excess.max((r - 1.0).abs() - elastic);
        if let Some(band) = band {
            let allowed = band + elastic;
            prop_assert!(
                (r - 1.0).abs() <= allowed,
                "frame {f}: volume ratio {r} (allowed 1 ± {allowed:.4}: {band} + {elastic:.2e} from the loads); material as stepped {m:?}, a_max {a_max} m/s²"
            );
        }
    }
    Ok(Some(excess))
}

/// **Property 4a: a loaded solid keeps its volume.** A box or liver (lowest fifth
/// pinned) of any material above, with tet volume constraints of compliance
/// `c = 1e-7` to `1e-5` 1/Pa (bulk modulus 0.1 to 10 MPa), no constraint damping,
/// and hard strain limits (its own bands, at most 50 %, or ±30 %), inside the
/// stability bound; every dynamic node loaded with `m_i a_i − F̄`, `a_i` uniform in
/// `[−a, a]³`, `a` up to 50 m/s², cut so that `a Δt² ≤ 0.1` of the shortest edge (a
/// load the substep resolves), `F̄` the mean so that the loads have no net force.
/// For 30 frames `|V / V0 − 1| ≤ 0.05 + 6 p c` (`0.10 + 6 p c` at one sweep a
/// substep), `p = Σ |F_i| / A` over the surface area `A`.
///
/// Why: `6 p c` is the elastic response — a pressure of the loads' scale over the
/// bulk modulus (for a cube `6 Σ|F| / A = ϱ a L`, the hydrostatic pressure of the
/// load at the base, twice its mean), doubled for the overshoot of a suddenly
/// applied load. 0.05 (0.10 at one sweep a substep) is left to the solver: XPBD's
/// Gauss–Seidel sweeps resolve stiff tets only in part; measured over 12 000 cases
/// of the fixed seed ([`volume_excess_by_sweeps`]), the worst excess over `6 p c` was
/// 5.42 % at 1 sweep (718 cases), 2.63 % at 2 to 3 (1516), 2.01 % from 4 on (9766);
/// CI's fresh seed 33 found 5.9 % at 1 sweep. (Before the tet repair was suspended
/// under loads, a fresh seed found a liver the repair collapsed to 0.27 of its
/// volume: [`loaded_liver_is_not_repaired_into_a_collapse`].) What breaks
/// it: without the volume constraints it fails at once (5 % lost in the first
/// frame of the first case); without the hard strain limits soft meshes tangle
/// under such loads and no band holds (up to 165 times the rest volume with
/// `k2 = 0`); heavy constraint damping (`γ = α β / Δt ≫ 1`) lets the volume drift,
/// since each sweep then resolves only `1 / (1 + γ)` of the error.
#[test]
fn prop_solid_keeps_its_volume() {
    check(
        "prop_solid_keeps_its_volume",
        (
            solid_shape(),
            material(),
            settings(),
            log_uniform(1e-7, 1e-5),
            0.0f32..50.0,
            any::<u64>(),
        ),
        |(shape, m, s, c, a, seed)| {
            let band = if s.iterations == 1 {
                SOLID_VOLUME_BAND_ONE_SWEEP
            } else {
                SOLID_VOLUME_BAND
            };
            run_volume(&shape, &m, s, c, a, seed, band)
        },
    );
}

/// **Property 4b: a loaded sac keeps its enclosed volume.** An icosphere sac or the
/// gallbladder, free, with its global volume constraint (pressure 1, compliance
/// `c = 1e-7` to `1e-5` 1/Pa, no constraint damping) and hard strain limits as in
/// 4a, loaded the same way (no net force): `|V / V0 − 1| ≤ 0.01 + 6 p c` for 30
/// frames. The single global constraint is resolved in a sweep or two (measured
/// worst over 12 000 cases: 0.71 % beyond `6 p c` at 1 sweep, 0.06 % from 2 on), so the band left to
/// the solver is smaller than for tets. The loads have no net force because a sac
/// that drifts metres from the origin loses its volume to f32 rounding (the
/// ignored `sac_away_from_origin_stays_at_rest`); without the volume constraint
/// the property fails at once.
#[test]
fn prop_sac_keeps_its_volume() {
    check(
        "prop_sac_keeps_its_volume",
        (
            hollow_shape(),
            material(),
            settings(),
            log_uniform(1e-7, 1e-5),
            0.0f32..50.0,
            any::<u64>(),
        ),
        |(shape, m, s, c, a, seed)| run_volume(&shape, &m, s, c, a, seed, SAC_VOLUME_BAND),
    );
}

/// The measurement behind property 4's bands: the worst excess `|V / V0 − 1| − 6 p c`
/// over `VISCERA_PROPTEST_CASES` (default 3000) cases of each property's family,
/// grouped by sweeps per substep (1, 2–3, 4 and more). Ignored (about two minutes in
/// release): `cargo test --release -p viscera-tests --test properties
/// volume_excess_by_sweeps -- --ignored --nocapture`.
#[test]
#[ignore = "measurement (about two minutes in release)"]
fn volume_excess_by_sweeps() {
    use proptest::strategy::ValueTree;
    let n = std::env::var("VISCERA_PROPTEST_CASES")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(3000usize);
    for (name, solid) in [("4a solids", true), ("4b sacs", false)] {
        let mut runner = TestRunner::new(config());
        let shapes = if solid {
            solid_shape().boxed()
        } else {
            hollow_shape().boxed()
        };
        let strategy = (
            shapes,
            material(),
            settings(),
            log_uniform(1e-7, 1e-5),
            0.0f32..50.0,
            any::<u64>(),
        );
        let mut worst: [(f64, String); 3] =
            std::array::from_fn(|_| (f64::NEG_INFINITY, String::new()));
        let mut ran = [0usize; 3];
        for _ in 0..n {
            let (shape, m, s, c, a, seed) = strategy.new_tree(&mut runner).unwrap().current();
            let bucket = match s.iterations {
                1 => 0,
                2 | 3 => 1,
                _ => 2,
            };
            if let Ok(Some(e)) = volume_excess(&shape, &m, s, c, a, seed, None) {
                ran[bucket] += 1;
                if e > worst[bucket].0 {
                    worst[bucket] = (e, format!("{shape:?}, {} substeps", s.substeps));
                }
            }
        }
        for (b, label) in ["1 sweep", "2-3 sweeps", "4+ sweeps"].iter().enumerate() {
            println!(
                "{name}, {label}: {} cases, worst excess {:.3} % ({})",
                ran[b],
                100.0 * worst[b].0,
                worst[b].1
            );
        }
    }
}

// ---------------------------------------------------------------------------------
// 5. Momentum
// ---------------------------------------------------------------------------------

/// Give every node of `world` the force `m_i a_i` (`a_i` from `accelerations`) for one
/// frame, then none. Returns the impulse `Σ F_i T` it gave.
fn kick(world: &mut World, accelerations: &[Vec3]) -> Result<DVec3, TestCaseError> {
    let n = world.nodes().len();
    let t = f64::from(world.settings().frame_dt);
    let mut impulse = DVec3::ZERO;
    let fail = |e: viscera::WorldError| TestCaseError::fail(e.to_string());
    for (i, a) in accelerations.iter().enumerate().take(n) {
        let f = *a * world.nodes().masses[i];
        impulse += f.as_dvec3() * t;
        world
            .set_external_force(NodeId(i as u32), f)
            .map_err(fail)?;
    }
    world.step();
    for i in 0..n {
        world
            .set_external_force(NodeId(i as u32), Vec3::ZERO)
            .map_err(fail)?;
    }
    Ok(impulse)
}

/// How many position updates each node gets in a substep: 2 (the prediction and the
/// velocity's difference) plus `iterations` times the constraints it is in (strain
/// limits, tets, sac volumes, spring constraints in constraint mode).
fn updates_per_substep(world: &World) -> Vec<f64> {
    let s = world.settings();
    let mut count = vec![0.0f64; world.nodes().len()];
    for isl in world.islands() {
        let f = isl.first as usize;
        let sl = &isl.strain_limits;
        for k in 0..sl.len() {
            count[f + sl.a[k] as usize] += 1.0;
            count[f + sl.b[k] as usize] += 1.0;
        }
        for t in &isl.tet_volumes.tets {
            for &i in t {
                count[f + i as usize] += 1.0;
            }
        }
        for &i in &isl.surface_volumes.nodes {
            count[f + i as usize] += 1.0;
        }
        if s.spring_mode == SpringMode::Constraint {
            let sp = &isl.springs;
            for k in 0..sp.len() {
                count[f + sp.a[k] as usize] += 1.0;
                count[f + sp.b[k] as usize] += 1.0;
            }
        }
    }
    count
        .into_iter()
        .map(|c| 2.0 + c * f64::from(s.iterations))
        .collect()
}

/// The variance (kg² m²/s²) f32 rounding adds to `Σ m v` over one frame, for
/// independent roundings of at most half a spacing `u_i` in each component at each of
/// the node's position updates ([`updates_per_substep`]):
/// `n Σ_i (m_i u_i / Δt)² · updates_i · 3/4`.
fn momentum_variance(world: &World, updates: &[f64]) -> f64 {
    let n = world.nodes();
    let s = world.settings();
    // The substeps the last frame took (adaptive substepping may have raised them).
    let n_sub = match world.last_substeps() {
        0 => s.substeps,
        k => k,
    };
    let dt = f64::from(s.frame_dt) / f64::from(n_sub);
    let sum: f64 = (0..n.len())
        .filter(|&i| n.inv_masses[i] > 0.0)
        .map(|i| {
            let u = f64::from(n.positions[i].abs().max_element()) * f64::from(f32::EPSILON);
            (f64::from(n.masses[i]) * u / dt).powi(2) * updates[i] * 0.75
        })
        .sum();
    f64::from(n_sub) * sum
}

/// Frames each case of property 5 runs after its kick.
const MOMENTUM_FRAMES: usize = 20;
/// The momentum bound of property 5 in standard deviations of its f32 rounding
/// ([`momentum_variance`]).
const MOMENTUM_SIGMAS: f64 = 30.0;
/// Largest acceleration per axis of the kick, common and per node (m/s²).
const KICK: f32 = 5.0;

/// **Property 5: linear momentum.** A free body (any mesh and material above with
/// `b0 = 0`: node damping is a drag to the world), no pins, gravity, planes or
/// attachments, inside the stability bound, centred on the origin. For one frame
/// every node gets the force `m_i a_i`, `a_i` a common acceleration of up to
/// 5 m/s² per axis plus a random one of up to 5 m/s² per axis; then the forces are
/// removed and it runs 20 frames. Checked in f64: after the kick `Σ m v = Σ F_i T`
/// (the impulse), and in every later frame `Σ m v` is what it was after the kick,
/// both to within 30 σ of the f32 rounding of the positions
/// ([`momentum_variance`]; σ is 1e-6 to 1e-3 of `Σ m |v|` here) plus 1e-9 of
/// `Σ m |v|`.
///
/// Why a statistical bound: every position update rounds to the f32 spacing, and
/// velocities are position differences over a substep, so `Σ m v` random-walks by
/// about σ even where the arithmetic conserves it exactly (the drift grows with
/// the distance from the origin and with the substep count as σ does; measured
/// when this test was written). The rounding is not quite independent: over 4000 cases the worst
/// drift was 11 σ, in constraint mode with large XPBD spring damping; a worst-case
/// bound (every rounding the same sign) would be a thousand σ and catch nothing.
///
/// Covered: springs in both modes (their forces are equal and opposite; as
/// constraints, every projection moves `Σ m x` by `Δλ Σ_k ∇_k C = 0`), explicit
/// dashpots (Kelvin–Voigt in explicit mode or where `Auto` keeps them explicit, and
/// XPBD damping in constraint mode), Maxwell branches, strain limits, tet volumes
/// and sac volumes, hard or compliant, constraint damping. Found: all of these
/// conserve momentum to f32 rounding; the implicit dashpot solve does not (its
/// conjugate gradients stop at a residual of 1e-3 of the dashpot impulse, and the
/// residual is not momentum-free): draws with implicit dashpots run with explicit
/// ones here, and the ignored `implicit_dashpot_conserves_momentum` reproduces the
/// drift. What breaks the property: a force or projection that is not equal and
/// opposite, a mass and inverse mass used inconsistently, or an implicit dashpot.
#[test]
fn prop_momentum_is_conserved() {
    check(
        "prop_momentum_is_conserved",
        (
            any_shape(),
            material(),
            settings(),
            prop::array::uniform3(-KICK..KICK),
            any::<u64>(),
        ),
        |(shape, m, s, common, seed)| {
            let m = Material { b0: 0.0, ..m };
            let build = |m: &Material| body_builder(&shape, m, s, false);
            let Some((mut world, m, _)) = stable_world(&build, &m, 1.0, false) else {
                return Ok(false);
            };
            // Centred on the origin, where the f32 spacing of the positions is finest.
            let x = world.positions();
            let centre = x.iter().copied().sum::<Vec3>() / x.len() as f32;
            let x: Vec<Vec3> = x.iter().map(|p| *p - centre).collect();
            world
                .set_positions(&x)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let mut rnd = uniform(seed);
            let a: Vec<Vec3> = (0..world.nodes().len())
                .map(|_| Vec3::from(common) + random_vec(&mut rnd) * KICK)
                .collect();
            let impulse = kick(&mut world, &a)?;
            let updates = updates_per_substep(&world);
            let p1 = momentum(&world);
            let scale = momentum_scale(&world);
            let mut var = momentum_variance(&world, &updates);
            let allowed = |var: f64| MOMENTUM_SIGMAS * var.sqrt() + 1e-9 * scale;
            prop_assert!(
            (p1 - impulse).length() <= allowed(var),
            "after the kick Σ m v = {p1} against the impulse {impulse} (allowed {:e}, Σ m |v| {scale:e}); material as stepped {m:?}",
            allowed(var)
        );
            for f in 0..MOMENTUM_FRAMES {
                world.step();
                var += momentum_variance(&world, &updates);
                let d = (momentum(&world) - p1).length();
                prop_assert!(
                d <= allowed(var),
                "frame {f}: Σ m v moved by {d:e} from {p1} after the kick (allowed {:e} = {MOMENTUM_SIGMAS} σ, Σ m |v| {scale:e}); material as stepped {m:?}",
                allowed(var)
            );
            }
            Ok(true)
        },
    );
}

// ---------------------------------------------------------------------------------
// Reproductions of what the properties found (ignored: they fail)
// ---------------------------------------------------------------------------------

/// One 1 g node on a spring to a pinned node 10 mm away, no gravity, one substep of
/// 1/60 s and one sweep (adaptive substepping up to `max_substeps`; at 1, the energy
/// guard off, so that the integrator runs as it is), released 0.1 mm from rest; returns the stability report, the build warnings, the largest distance
/// from rest over 40 frames and the distance after the last (m), and the most
/// substeps a frame took.
fn single_spring(
    k2: f32,
    b0: f32,
    b1: f32,
    dashpot: Dashpot,
    max_substeps: u32,
) -> (viscera::world::Stability, Vec<String>, f32, f32, u32) {
    let m = Material {
        k1: 0.0,
        k2,
        b0,
        b1,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    let mut s = SceneBuilder::new();
    let b = s.custom(
        "spring",
        &[Vec3::ZERO, Vec3::new(0.01, 0.0, 0.0)],
        &[1.0, 1e-3],
        &[[0, 1]],
        &m,
    );
    s.pin(b, &[0]);
    s.settings(SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps: 1,
        iterations: 1,
        gravity: Vec3::ZERO,
        dashpot,
        max_substeps,
        ..SolverSettings::default()
    });
    let (mut world, report) = s.build().expect("valid");
    if max_substeps == 1 {
        // The raw integrator: the energy check would undo the growth.
        world.set_energy_guard(None).expect("off");
    }
    let stability = world.stability();
    world
        .set_positions(&[Vec3::ZERO, Vec3::new(0.0101, 0.0, 0.0)])
        .expect("two nodes");
    let (mut worst, mut last, mut substeps) = (0.0f32, 0.0f32, 0u32);
    for _ in 0..40 {
        world.step();
        last = (world.positions()[1].x - 0.01).abs();
        worst = worst.max(last);
        substeps = substeps.max(world.last_substeps());
    }
    (stability, report.warnings, worst, last, substeps)
}

/// Spectral radius of one substep of the scalar model `v' = p v − θ² x / Δt`,
/// `x' = x + Δt v'`: the larger root modulus of `z² − (1 − θ² + p) z + p` (f64).
fn substep_radius(theta2: f64, p: f64) -> f64 {
    let t = 1.0 - theta2 + p;
    let disc = t * t - 4.0 * p;
    if disc < 0.0 {
        p.abs().sqrt()
    } else {
        let r = disc.sqrt();
        ((t + r) / 2.0).abs().max(((t - r) / 2.0).abs())
    }
}

/// **Fixed (STABILITY.md finding 1): the stability bound ignored damping.**
/// `World::stability` used to test the explicit spring pass against `Δt² λ < 4`
/// alone; one substep is, per mode, `v' = p v − Δt ω² x`, `x' = x + Δt v'` with `p`
/// what the implicit damping leaves of the velocity less the explicit dashpot's share,
/// and it is stable only for `Δt² ω² < 2 (1 + p)`. Four scenes, each one 1 g node on a
/// spring to a pinned node, 1 substep of 1/60 s, released 0.1 mm from rest, were
/// reported inside the old bounds (elastic 0.7 or 0.9, dashpot at most 0.6, no
/// warning) and diverged:
///
/// - `k2 = 12.96 N/m`, `b0 = 0.6 N·s/m` (`Δt w b0 = 10`);
/// - `k2 = 12.96 N/m`, `b1 = 0.6 N·s/m` with `Dashpot::Implicit`;
/// - `k2 = 12.96 N/m`, `b1 = 0.059 N·s/m` with `Dashpot::Auto` (kept explicit);
/// - `k2 = 10.08 N/m`, `b1 = 0.072 N·s/m` with `Dashpot::Explicit`.
///
/// Checked now, at the raw substep count (`max_substeps = 1`), against the scalar
/// model's spectral radius computed here from `θ² = Δt² k / m` and `p` (the reference,
/// [`substep_radius`]) and against the engine's own stepping: each scene must report
/// `elastic ≥ 1` (with a build warning), have radius above 1 and diverge (past 1 mm);
/// the same scene with `k2` scaled to put the reported ratio at 0.9 must report below
/// 1, have radius below 1 and decay (closer to rest after 40 frames than at release).
/// With adaptive substepping on (the default `max_substeps`), the diverging scenes
/// take more substeps and stay within the release distance.
#[test]
fn stability_bound_accounts_for_damping() {
    let cases = [
        ("heavy node damping", 12.96, 0.6, 0.0, Dashpot::Auto),
        ("heavy implicit dashpot", 12.96, 0.0, 0.6, Dashpot::Implicit),
        (
            "explicit dashpot kept by Auto",
            12.96,
            0.0,
            0.059,
            Dashpot::Auto,
        ),
        ("explicit dashpot", 10.08, 0.0, 0.072, Dashpot::Explicit),
    ];
    let (dt, w) = (1.0f64 / 60.0, 1e3f64);
    let model = |k2: f32, b0: f32, b1: f32, dashpot: Dashpot| {
        let (b0, b1) = (f64::from(b0), f64::from(b1));
        let explicit = match dashpot {
            Dashpot::Explicit => true,
            Dashpot::Implicit => false,
            Dashpot::Auto => dt * w * b1 / 2.0 <= 0.5,
        };
        let q0 = 1.0 / (1.0 + dt * w * b0);
        let p = if explicit {
            q0 - dt * w * b1
        } else {
            q0 / (1.0 + dt * w * b1)
        };
        substep_radius(dt * dt * f64::from(k2) * w, p)
    };
    for (name, k2, b0, b1, dashpot) in cases {
        let (st, warnings, worst, _, _) = single_spring(k2, b0, b1, dashpot, 1);
        let rho = model(k2, b0, b1, dashpot);
        println!(
            "{name}: {st:?}, radius {rho:.3}, warnings {}, largest distance from rest {worst:e} m",
            warnings.len()
        );
        assert!(rho > 1.0, "{name}: the model says it should diverge");
        assert!(
            st.elastic >= 1.0 && !warnings.is_empty(),
            "{name}: diverges (radius {rho:.3}) but reported inside the bound: {st:?}"
        );
        assert!(
            worst.is_nan() || worst > 1e-3,
            "{name}: reported past the bound, expected to diverge, stayed within {worst:e} m"
        );
        let k2s = k2 * 0.9 / st.elastic;
        let (st, _, worst, last, _) = single_spring(k2s, b0, b1, dashpot, 1);
        let rho = model(k2s, b0, b1, dashpot);
        println!(
            "{name}, k2 = {k2s:.3} N/m: {st:?}, radius {rho:.3}, largest distance {worst:e} m, last {last:e} m"
        );
        assert!(
            st.elastic < 1.0 && st.dashpot < 1.0,
            "{name}, k2 = {k2s}: {st:?}"
        );
        assert!(rho < 1.0, "{name}, k2 = {k2s}: model radius {rho}");
        assert!(
            last < 1e-4,
            "{name}, k2 = {k2s}: reported inside the bound but {last:e} m from rest after 40 frames"
        );
        let (_, _, worst, _, substeps) =
            single_spring(k2, b0, b1, dashpot, viscera::DEFAULT_MAX_SUBSTEPS);
        println!("{name}, adaptive: {substeps} substeps, largest distance {worst:e} m");
        assert!(
            substeps > 1 && worst <= 1.0001e-4,
            "{name}, adaptive: {substeps} substeps, largest distance {worst:e} m"
        );
    }
}

/// **Regression (was an engine bug): the implicit dashpot solve did not conserve
/// linear momentum.** A free 40 mm box of 3 × 3 × 3 cells and a free 162-node
/// icosphere sac (radius 25 mm), linear springs `k2 = 1 N/m` with dashpots
/// `b1 = 5 N·s/m`, nothing else (no node damping, no constraints, no gravity), 8
/// substeps of 1/480 s and 4 sweeps, kicked for one frame by forces `m_i a_i` (`a_i`
/// uniform in [−1, 1]³ m/s²), then left alone for 20 frames. Dashpot forces are equal
/// and opposite, so `Σ m v` may move only by f32 rounding: bound 1e-4 of `Σ m |v|`
/// (measured: explicit 6.3e-6, implicit 4.3e-8 on the box and 3.7e-8 on the sac).
/// The solve used to iterate on the velocities and stop at a residual of 1e-3 of
/// `|D v|`, and that residual carried net momentum: `Σ m v` moved by 2.5 % of
/// `Σ m |v|` on the box, 11 % on the sac. It
/// now iterates on the dashpots' impulses, applied equal and opposite, so every
/// iterate conserves momentum. Explicit dashpots (box only: on the light sac nodes
/// they are past their bound) are the control.
#[test]
fn implicit_dashpot_conserves_momentum() {
    let m = Material {
        k1: 0.0,
        k2: 1.0,
        b1: 5.0,
        b0: 0.0,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    for (shape, dashpot) in [
        ("box", Dashpot::Explicit),
        ("box", Dashpot::Implicit),
        ("sac", Dashpot::Implicit),
    ] {
        let mut s = SceneBuilder::new();
        if shape == "box" {
            s.solid(
                "box",
                &box_tets(Vec3::splat(-0.02), Vec3::splat(0.04), [3, 3, 3]),
                &m,
            );
        } else {
            s.hollow("sac", &icosphere(Vec3::ZERO, 0.025, 2), &m);
        }
        s.settings(SolverSettings {
            frame_dt: 1.0 / 60.0,
            substeps: 8,
            iterations: 4,
            gravity: Vec3::ZERO,
            dashpot,
            ..SolverSettings::default()
        });
        let (mut world, _) = s.build().expect("valid");
        let mut rnd = uniform(7);
        let a: Vec<Vec3> = (0..world.nodes().len())
            .map(|_| random_vec(&mut rnd))
            .collect();
        kick(&mut world, &a).expect("nodes exist");
        let (p1, scale) = (momentum(&world), momentum_scale(&world));
        let mut worst = 0.0f64;
        for _ in 0..20 {
            world.step();
            worst = worst.max((momentum(&world) - p1).length() / scale);
        }
        println!("{shape}, {dashpot:?}: Σ m v moved by {worst:.2e} of Σ m |v|");
        assert!(
            worst < 1e-4,
            "{shape}, {dashpot:?}: Σ m v moved by {worst:.2e} of Σ m |v|"
        );
    }
}

/// **Regression (was an engine bug): a sac's volume constraint depended on where the
/// sac is.** A 42-node icosphere sac (radius 25 mm, `k2 = 6.5 N/m`, hard global volume
/// constraint, no damping, strain limits or gravity), built at rest and left alone for
/// 2 s at the default settings. Before the fix, centred at (3, 3, 3) m its nodes
/// reached 0.82 m/s and its volume was off by up to 17 %; at (10, 10, 10) m 28 m/s,
/// its signed volume swinging between −0.13 and 2.4 times the rest volume. The
/// constraint summed `(x_a × x_b) · x_c` in absolute f32 positions: each term of order
/// `|x| r²`, their sum of order `r³`, so rounding swamped the volume once `|x|` was a
/// hundred radii (found as a 42-node sac under random loads with a net force drifting
/// away, collapsing, then exploding). The sums are now taken from a point on the
/// surface (`viscera::constraints::SurfaceVolumes`), so the sac is as still far away
/// as at the origin. Bound: no node faster than 1 mm/s, volume within 0.1 %, at every
/// centre up to 100 m.
#[test]
fn sac_away_from_origin_stays_at_rest() {
    let m = Material {
        k1: 0.0,
        k2: 6.5,
        b0: 0.0,
        b1: 0.0,
        strain_limit: None,
        volume_compliance: Some(0.0),
        ..Material::gallbladder()
    };
    for centre in [0.0f32, 3.0, 10.0, 100.0] {
        let mut s = SceneBuilder::new();
        s.hollow("sac", &icosphere(Vec3::splat(centre), 0.025, 1), &m);
        s.settings(SolverSettings {
            gravity: Vec3::ZERO,
            ..SolverSettings::default()
        });
        let (mut world, _) = s.build().expect("valid");
        let (mut speed, mut volume) = (0.0f32, 0.0f64);
        for _ in 0..120 {
            world.step();
            let v = world.nodes().velocities.iter().map(|v| v.length());
            speed = speed.max(v.fold(0.0, f32::max));
            volume = volume.max((world.volume_ratio(0) - 1.0).abs());
        }
        assert!(
            speed < 1e-3 && volume < 1e-3,
            "a sac at rest at ({centre}, {centre}, {centre}) m: nodes up to {speed} m/s, volume off by up to {:.2} %",
            100.0 * volume
        );
    }
}

/// **Fixed (STABILITY.md finding 4): an inverted box could stay folded.** Property 1's
/// family, but a box of 20 × 20 × 50 mm in 2 × 2 × 4 cells (node frequency 96 rad/s,
/// node damping 20 /s, hard tet volumes and ±50 % strain limits, 16 substeps of 1/960
/// s, 8 sweeps): pressed to `z → −0.1 z` and released. Before inverted tets were
/// repaired (docs/model.md, "Recovery from inversion") it settled folded, every tet
/// positive, its mean node distance from rest 47 % of the longest edge after 5 s; it
/// must now be within 5 %.
#[test]
fn inverted_box_can_stay_folded() {
    let r = Recovery {
        shape: Shape::Box {
            size: Vec3::new(0.02, 0.02, 0.05),
            cells: [2, 2, 4],
        },
        density: 1000.0,
        omega: 96.0,
        damping: 20.0,
        dashpot: 0.002,
        strain_limit: StrainLimit {
            max_stretch: 0.5,
            max_compression: 0.5,
            compliance: 0.0,
        },
        settings: SolverSettings {
            frame_dt: 1.0 / 60.0,
            substeps: 16,
            iterations: 8,
            gravity: Vec3::ZERO,
            ..SolverSettings::default()
        },
        factor: -0.1,
    };
    let (mut world, rest) = recovery_world(&r).expect("valid");
    let pressed: Vec<Vec3> = rest
        .iter()
        .map(|p| Vec3::new(p.x, p.y, -0.1 * p.z))
        .collect();
    world.set_positions(&pressed).expect("same nodes");
    for _ in 0..300 {
        world.step();
    }
    let mean = world
        .positions()
        .iter()
        .zip(&rest)
        .map(|(a, b)| (*a - *b).length())
        .sum::<f32>()
        / rest.len() as f32;
    assert!(
        mean <= 0.05 * 0.05,
        "after 5 s the mean node distance from rest is {:.1} % of the longest edge",
        100.0 * mean / 0.05
    );
}

/// **Fixed (STABILITY.md finding 5): the explicit cubic law went NaN inside the
/// engine's bound when one sweep does not hold a hard strain limit.** A 100-node
/// gallbladder, 500 kg/m³, 0.5 mm wall, pure cubic springs `k1 = 1000 N/m³` (`k2 =
/// 0`), `b1 = 1`, `b0 = 0.05`, hard strain limits ±5 %, constraint damping 1, no
/// volume constraint; one substep of 26.4 ms and one sweep, `Dashpot::Auto`, scalar
/// kernels; a 0.0152 N load along z on node 0. The old bound took the law's slope at
/// rest (0 for `k2 = 0`) and reported the scene inside it; one sweep does not hold the
/// hard limits (edges reach 5.7 times their rest length), the cubic slope there is
/// hundreds of times the assumed one, and the positions were NaN by frame 4.
///
/// Checked, over 60 frames: as users run it (adaptive substepping up to the default
/// `max_substeps`, which takes each spring at its current slope `3 k1 e²`; energy
/// guard on), every position stays finite and no fault is contained (the frames take
/// up to 22 substeps). With adaptive substepping off (`max_substeps = 1`, the raw
/// count of the finding) the scene is past its bound from the first frame and cannot
/// hold: the check is then that fault containment restores those frames and reports
/// them (`fault_count > 0`) rather than letting a NaN out. The first check fails with
/// adaptive substepping off (57 of 60 frames contained, energy guard off).
#[test]
fn explicit_cubic_law_stays_finite_within_hard_strain_limits() {
    let m = Material {
        density: 500.0,
        thickness: 0.0005,
        k1: 1000.0,
        k2: 0.0,
        b1: 1.0,
        b0: 0.05,
        maxwell_stiffness: 0.0,
        strain_limit: Some(StrainLimit {
            max_stretch: 0.05,
            max_compression: 0.05,
            compliance: 0.0,
        }),
        volume_compliance: None,
        constraint_damping: 1.0,
        ..Material::soft_tissue()
    };
    for max_substeps in [viscera::DEFAULT_MAX_SUBSTEPS, 1] {
        let mut s = SceneBuilder::new();
        let b = s.hollow("gallbladder", &gallbladder(Vec3::ZERO, 100), &m);
        s.load(b, 0, Vec3::new(0.0, 0.0, 0.0152));
        s.settings(SolverSettings {
            frame_dt: 0.026_371_453,
            substeps: 1,
            iterations: 1,
            gravity: Vec3::ZERO,
            dashpot: Dashpot::Auto,
            kernels: Kernels::Scalar,
            spring_mode: SpringMode::Explicit,
            solver: viscera::Solver::GaussSeidel,
            max_substeps,
        });
        let (mut world, _) = s.build().expect("valid");
        let (mut most, mut stretch) = (0, 0.0f32);
        for f in 0..60 {
            world.step();
            most = most.max(world.last_substeps());
            let x = world.positions();
            assert!(
                x.iter().all(|p| p.is_finite()),
                "max_substeps {max_substeps}: non-finite positions in frame {f}"
            );
            let x0 = &world.nodes().rest_positions;
            for isl in world.islands() {
                let fi = isl.first as usize;
                let sp = &isl.springs;
                for k in 0..sp.len() {
                    let (i, j) = (fi + sp.a[k] as usize, fi + sp.b[k] as usize);
                    stretch = stretch.max((x[j] - x[i]).length() / (x0[j] - x0[i]).length());
                }
            }
        }
        let faults = world.fault_count();
        println!(
            "max_substeps {max_substeps}: up to {most} substeps a frame, {faults} faults contained, largest edge stretch {stretch:.2}"
        );
        if max_substeps > 1 {
            assert_eq!(faults, 0, "adaptive substepping: {faults} faults contained");
        } else {
            assert!(faults > 0, "past its bound yet no fault reported");
        }
    }
}

/// **Regression (was an engine bug): the implicit dashpot solve returned NaN when the
/// dashpots are very stiff next to the masses.** A 162-node icosphere sac (radius
/// 10 mm, 500 kg/m³, 0.5 mm wall: 1.5 mg nodes) whose springs are dashpots only
/// (`k1 = k2 = 0`), no node damping, constraints or gravity, one substep of 28.2 ms
/// and one sweep, `Dashpot::Implicit`, a constant 7 mN load on node 0, 30 frames, at
/// `b1` = 0.3, 1, 10 and 1000 N·s/m (`Δt b1 / m` up to 2e7 per spring). Found by
/// property 2 (a 2048-case run). Before the fix, at `b1 = 1` every position was NaN
/// in the third frame; at `b1 = 0.3` node 0 was 30 km out after 30 frames (flying
/// free under the load alone would take it 1.6 km). The checks, against what the
/// load alone fixes: the load is the only external force and the dashpots' impulses
/// are equal and opposite, so after `k` frames `Σ m v = k Δt F` (to 1e-4); and the
/// dashpots only dissipate, so nothing flies apart beyond what the step's order
/// allows: the load's impulse enters after the dashpot solve (which acts on each
/// substep's starting velocities), so once a substep node 0 flies free for that
/// substep, `Δt² |F| / m₀` = 3.76 m here, and no further: every node stays within
/// the radius plus 1.01 × 30 such flights of the centre of mass (112.8 m measured at
/// `b1 = 0.3`: the dashpots stop each flight at the next substep, but dashpots alone
/// have no stiffness to undo it). That is an accuracy limit of one 28 ms substep on
/// 1.5 mg nodes (`a Δt² ≈ 370` radii), which adaptive substepping (off here) would
/// split; it is not an instability.
#[test]
fn implicit_dashpot_solve_stays_finite() {
    for b1 in [0.3f32, 1.0, 10.0, 1000.0] {
        let m = Material {
            density: 500.0,
            thickness: 0.0005,
            k1: 0.0,
            k2: 0.0,
            b1,
            b0: 0.0,
            maxwell_stiffness: 0.0,
            strain_limit: None,
            volume_compliance: None,
            constraint_damping: 0.0,
            ..Material::soft_tissue()
        };
        let mut s = SceneBuilder::new();
        let b = s.hollow("sac", &icosphere(Vec3::ZERO, 0.01, 2), &m);
        let load = Vec3::new(-0.00426, -0.00300, -0.00489);
        s.load(b, 0, load);
        let dt = 0.028_159_95f32;
        s.settings(SolverSettings {
            frame_dt: dt,
            substeps: 1,
            iterations: 1,
            gravity: Vec3::ZERO,
            dashpot: Dashpot::Implicit,
            kernels: Kernels::Scalar,
            spring_mode: SpringMode::Explicit,
            solver: viscera::Solver::GaussSeidel,
            // The finding was made at the raw substep count: no adaptive substepping.
            max_substeps: 1,
        });
        let (mut world, _) = s.build().expect("valid");
        let total: f64 = world.nodes().masses.iter().map(|&m| f64::from(m)).sum();
        let (mut p_err, mut spread) = (0.0f64, 0.0f64);
        for f in 0..30 {
            world.step();
            let x = world.positions();
            let bad = x.iter().filter(|p| !p.is_finite()).count();
            assert_eq!(
                bad, 0,
                "b1 = {b1}, frame {f}: {bad} of 162 positions non-finite"
            );
            let impulse = load.as_dvec3() * f64::from(dt) * (f + 1) as f64;
            p_err = p_err.max((momentum(&world) - impulse).length() / impulse.length());
            let m = &world.nodes().masses;
            let com = x
                .iter()
                .zip(m)
                .map(|(x, &m)| x.as_dvec3() * f64::from(m))
                .sum::<DVec3>()
                / total;
            let r = x.iter().map(|x| (x.as_dvec3() - com).length());
            spread = spread.max(r.fold(0.0, f64::max));
        }
        println!(
            "b1 = {b1}: Σ m v off by {p_err:.2e} of k Δt F, farthest node {:.2} radii from the centre of mass",
            spread / 0.01
        );
        assert!(
            p_err < 1e-4,
            "b1 = {b1}: Σ m v off by {p_err:.2e} of k Δt F"
        );
        // Node 0's free flight in one substep, once a frame (see above).
        let kick = f64::from(dt * dt * load.length() / world.nodes().masses[0]);
        let allowed = 0.01 + 1.01 * 30.0 * kick;
        assert!(
            spread < allowed,
            "b1 = {b1}: a node {spread:.3e} m from the centre of mass (allowed {allowed:.3e} m)"
        );
    }
}

/// **Regression (finding 7): a Maxwell branch next to damped spring constraints stays
/// at rest.** A 120-node gallbladder, 500 kg/m³, 4 mm wall, spring law
/// `k1 = 1000 N/m³`, `k2 = 1 N/m` in constraint mode with `b1 = 2.8 N·s/m` (so XPBD
/// spring damping, `γ ≈ 7e8` on the floored cubic tangent), a Maxwell branch
/// `k_m = 0.94 N/m`, `η = 1.13 N·s/m`, `b0 = 0.0076`, global volume compliance 8e-5 1/Pa
/// with constraint damping 1; 4 substeps of 4.1 ms, one sweep, no gravity or loads,
/// built at rest, energy guard off (so the check sees the integrator, not the fault
/// containment). When the branch was an explicit force (the only one in constraint
/// mode) speeds grew from f32 noise to 0.5 m/s in 1 s and 404 m/s in 10 s, with the
/// guard off; with the guard on, restoring every frame, still 4.5e-4 m/s. The branch
/// is now folded into the spring constraint by backward Euler
/// (`viscera::constraints::spring_constraint`): at most 2.6e-7 m/s, the same as with no
/// branch.
#[test]
fn constraint_mode_maxwell_stays_at_rest() {
    let m = Material {
        density: 500.0,
        thickness: 0.003_985_614,
        k1: 1000.0,
        k2: 1.0,
        b1: 2.796_294,
        b0: 0.007_607_816,
        maxwell_stiffness: 0.939_208_6,
        maxwell_viscosity: 1.128_938,
        strain_limit: None,
        volume_compliance: Some(8.022_215_5e-5),
        pressure: 1.0,
        constraint_damping: 1.0,
        ..Material::soft_tissue()
    };
    let mut s = SceneBuilder::new();
    s.hollow("gallbladder", &gallbladder(Vec3::ZERO, 120), &m);
    s.settings(SolverSettings {
        frame_dt: 0.016_230_572,
        substeps: 4,
        iterations: 1,
        gravity: Vec3::ZERO,
        dashpot: Dashpot::Auto,
        kernels: Kernels::Scalar,
        spring_mode: SpringMode::Constraint,
        solver: viscera::Solver::GaussSeidel,
        // The finding was made at the raw substep count: no adaptive substepping.
        max_substeps: 1,
    });
    let (mut world, _) = s.build().expect("valid");
    world.set_energy_guard(None).expect("off");
    println!("bound ratio {:.3}", bound(&world, false).ratio());
    let mut speed = 0.0f32;
    for _ in 0..300 {
        world.step();
        let v = world.nodes().velocities.iter().map(|v| v.length());
        speed = speed.max(v.fold(0.0, f32::max));
    }
    assert!(
        speed < 1e-4 && world.fault_count() == 0,
        "at rest, no load: nodes reach {speed} m/s, volume off by {:.1} %, {} faults",
        100.0 * (world.volume_ratio(0) - 1.0),
        world.fault_count()
    );
}

/// **Fixed (STABILITY.md finding 8): stiff spring constraints jittered from rest at
/// one sweep.** A 162-node icosphere sac (radius 25 mm, 1291 kg/m³, 2.4 mm wall) with
/// linear springs `k2 = 672 N/m` (the calibrated liver's) in constraint mode,
/// `b1 = 0.24`, `b0 = 0.00095`, global volume compliance 6.2e-7 1/Pa with constraint
/// damping 1, its lowest fifth pinned; 6 substeps of 3.4 ms and one sweep, no gravity
/// or loads, built at rest. With one forward Gauss–Seidel sweep over the springs its
/// nodes grew from the f32 noise to 0.013 m/s within 2 s (0.05 m/s in 12 s with the
/// energy guard off) and kept moving; the volume was only what seeded it (the springs
/// alone, kicked by 2 µm, grew the same way, at 1, 2 and 4 forward sweeps). The cause
/// is the one-sided sweep: its iteration matrix has complex eigenvalues near 1, which
/// the velocity update `v = (x − x_prev)/Δt` amplifies (docs/model.md, "Why the
/// springs' sweeps are symmetric"). With the springs' sweeps made symmetric the sac
/// stays within 16 times the f32 velocity resolution.
#[test]
fn constraint_mode_sac_stays_at_rest() {
    let m = Material {
        density: 1_290.626_6,
        thickness: 0.002_370_811_3,
        k1: 0.0,
        k2: 672.297_7,
        b1: 0.244_025_74,
        b0: 0.000_947_130_4,
        maxwell_stiffness: 0.0,
        strain_limit: None,
        volume_compliance: Some(6.166_075e-7),
        pressure: 1.0,
        constraint_damping: 1.0,
        ..Material::soft_tissue()
    };
    let s = SolverSettings {
        frame_dt: 0.020_344_071,
        substeps: 6,
        iterations: 1,
        gravity: Vec3::ZERO,
        dashpot: Dashpot::Auto,
        kernels: Kernels::Scalar,
        spring_mode: SpringMode::Constraint,
        solver: viscera::Solver::GaussSeidel,
        // The finding was made at the raw substep count: no adaptive substepping.
        max_substeps: 1,
    };
    let shape = Shape::Sac {
        radius: 0.025_037_797,
        subdivisions: 2,
    };
    let (mut world, _) = body_builder(&shape, &m, s, true).build().expect("valid");
    world.set_energy_guard(None).expect("off");
    let limit = rest_speed_limit(&world);
    let mut speed = 0.0f32;
    for _ in 0..600 {
        world.step();
        let v = world.nodes().velocities.iter().map(|v| v.length());
        speed = speed.max(v.fold(0.0, f32::max));
    }
    println!("12 s at rest: nodes reach {speed:.2e} m/s, limit {limit:.2e}");
    assert!(
        speed <= limit,
        "at rest, no load: nodes reach {speed} m/s, more than {limit}"
    );
}

/// The ordinary box of the stress matrix (6 × 4 × 4 cm, pinned at `x = 0`, 0.02 N down
/// on the far corner for 2 s, released 1 s) with the soft-tissue material less its
/// strain limits, at `substeps` a frame: its end positions.
fn volume_box_end(substeps: u32) -> Vec<Vec3> {
    let m = Material {
        strain_limit: None,
        ..Material::soft_tissue()
    };
    let s = SolverSettings {
        substeps,
        ..SolverSettings::default()
    };
    let w = viscera::experiments::stress::pulled_and_released(m, s, 1.0).expect("valid");
    assert_eq!(w.fault_count(), 0);
    w.positions().to_vec()
}

/// **Finding 9: compliant tet volumes stop converging in substeps past about 128 a
/// frame.** The stress matrix's ordinary box with tet volumes at the soft-tissue
/// compliance (no strain limits): its end state moves 0.6 mm from 64 to 128 substeps
/// a frame, then drifts: 19.5 mm from rest at 256, 25.1 at 512, 46.9 at 1024 (the
/// springs alone: 49.5). Each substep's volume correction scales with `Δt²/α`; at
/// 1024 substeps it is about `1e-14` m, far below the f32 spacing of the positions
/// (`4e-9` m at 5 cm), so it is rounded away and the volumes stop acting. The springs
/// alone converge (0.03 mm from 128 to 1024). Moved 1 m from the origin (spacing
/// `1.2e-7` m), the same box faults in 49 to 103 of its 180 frames at 128 to 1024
/// substeps. Not fixed: it needs the substep's displacement kept apart from the
/// positions (or wider positions).
#[test]
#[ignore = "engine limit: compliant volume corrections fall below f32 resolution at fine substeps"]
fn compliant_volumes_converge_in_substeps() {
    let a = volume_box_end(128);
    let b = volume_box_end(1024);
    let d = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (*p - *q).length())
        .fold(0.0f32, f32::max);
    assert!(
        d < 1e-3,
        "128 and 1024 substeps end {:.2} mm apart",
        d * 1e3
    );
}

/// Property 4a's case from CI's fresh seed 12764558410533: a 142-node liver of soft
/// springs (softened to `k1` 475 N/m³, `k2` 0.48 N/m) and stiff tets (6.5 MPa) under
/// random loads up to 17.9 m/s², 3 substeps of one sweep. A tet inverted by the loads
/// at frame 4; the tet repair, acting against them, spread to 359 of 378 tets and the
/// liver fell to 0.27 of its volume at 13 m/s, no fault reported. The repair is now
/// suspended under loads (docs/model.md, "Recovery from inversion"): the volume stays
/// in the property's band.
#[test]
fn loaded_liver_is_not_repaired_into_a_collapse() {
    let m = Material {
        density: 500.0,
        thickness: 0.0005,
        springs: true,
        k1: 1000.0001,
        k2: 1.0,
        b1: 0.032864396,
        b0: 0.00845977,
        maxwell_stiffness: 0.0,
        maxwell_viscosity: 1.0,
        strain_limit: Some(StrainLimit {
            max_stretch: 0.72215194,
            max_compression: 0.05,
            compliance: 0.01,
        }),
        volume_compliance: None,
        pressure: 1.0,
        constraint_damping: 1.0,
    };
    let s = SolverSettings {
        frame_dt: 0.017718319,
        substeps: 3,
        iterations: 1,
        gravity: Vec3::ZERO,
        dashpot: Dashpot::Auto,
        kernels: Kernels::Scalar,
        spring_mode: SpringMode::Explicit,
        ..SolverSettings::default()
    };
    let shape = Shape::Liver { nodes: 142 };
    let excess = volume_excess(
        &shape,
        &m,
        s,
        1.5434443e-7,
        46.313477,
        3181632879690396432,
        None,
    )
    .expect("runs")
    .expect("built");
    println!(
        "largest |V/V0 - 1| beyond the loads' 6 p c: {:.3} %",
        100.0 * excess
    );
    assert!(excess <= SOLID_VOLUME_BAND, "excess {excess}");
}
