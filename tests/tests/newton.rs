//! Newton's method on implicit Euler (`SpringMode::Newton`,
//! core/src/solver/integrator/newton.rs) against independent references: backward
//! Euler written out for one node, a dense f64 Newton solve of the same substep
//! energy for a small stiff spring lattice; the default scene. The static sag of a
//! hanging chain at one iteration per frame, the stiff cases the explicit springs cannot take (1 MPa at 0.1 s
//! frames and at a 1 ms haptic step) and bit identity on one and two threads are in
//! tests/tests/block_descent.rs, run there for both backward-Euler modes.

// The dense reference solve below is index arithmetic over dofs; ranges read clearer.
#![allow(clippy::needless_range_loop)]

use viscera::glam::Vec3;
use viscera::{Material, SceneBuilder, SolverSettings, SpringMode, World};

fn spring_material(k1: f32, k2: f32, b1: f32) -> Material {
    Material {
        k1,
        k2,
        b1,
        b0: 0.0,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    }
}

fn newton(substeps: u32, iterations: u32, gravity: Vec3) -> SolverSettings {
    SolverSettings {
        substeps,
        iterations,
        gravity,
        spring_mode: SpringMode::Newton,
        ..SolverSettings::default()
    }
}

/// A linear spring with a dashpot along x, released from 1 cm: the substep energy
/// is quadratic along the spring, so one Newton iteration is backward Euler exactly
/// (`(m/h² + k + b1/h) x' = (m/h²)(x + h v) + (b1/h) x`), to f32 rounding, at a
/// substep 15 times past the explicit bound.
#[test]
fn one_iteration_is_backward_euler_for_a_linear_spring() {
    let (m, k, b1) = (0.001_f64, 2000.0_f64, 0.01_f64);
    let settings = newton(1, 1, Vec3::ZERO);
    let mut scene = SceneBuilder::new();
    let l0 = 0.05_f32;
    let b = scene.custom(
        "spring",
        &[Vec3::ZERO, Vec3::new(l0, 0.0, 0.0)],
        &[1.0, m as f32],
        &[[0, 1]],
        &spring_material(0.0, k as f32, b1 as f32),
    );
    scene.pin(b, &[0]);
    scene.settings(settings);
    let (mut w, _) = scene.build().expect("valid");
    let h = f64::from(settings.substep_dt());
    assert!(
        h * (k / m).sqrt() / 2.0 > 10.0,
        "set-up: past the explicit bound"
    );
    w.set_positions(&[Vec3::ZERO, Vec3::new(l0 + 0.01, 0.0, 0.0)])
        .expect("two nodes");
    let (mut x, mut v) = (0.01_f64, 0.0_f64);
    let mut worst = 0.0_f64;
    for _ in 0..120 {
        let a = m / (h * h);
        let xn = (a * (x + h * v) + (b1 / h) * x) / (a + k + b1 / h);
        v = (xn - x) / h;
        x = xn;
        w.step();
        let got = f64::from(w.positions()[1].x) - f64::from(l0);
        worst = worst.max((got - x).abs());
    }
    println!("largest distance from backward Euler over 2 s: {worst:.2e} m");
    assert!(worst < 1e-7, "one iteration is backward Euler: {worst}");
    assert!(w.faults().is_empty());
}

/// The substep energy of a spring network with gravity, no damping:
/// `G(x) = Σ m/(2h²)|x − y|² + Σ ψ(|x_b − x_a| − l0)`, minimised by a dense Newton
/// solve in f64 with the exact Hessian (transverse terms included) and a halving line
/// search: an implementation that shares nothing with the engine's.
struct DenseNewton {
    x: Vec<[f64; 3]>,
    v: Vec<[f64; 3]>,
    m: Vec<f64>,
    fixed: Vec<bool>,
    edges: Vec<(usize, usize, f64)>,
    k1: f64,
    k2: f64,
}

impl DenseNewton {
    fn e_star(&self) -> f64 {
        (self.k2 / (3.0 * self.k1)).sqrt()
    }

    /// Energy, tension and slope of the law at extension `e`.
    fn law(&self, e: f64) -> (f64, f64, f64) {
        let (k1, k2, es) = (self.k1, self.k2, self.e_star());
        let a = e.abs();
        if a <= es {
            (k1 * e.powi(4) / 4.0, k1 * e.powi(3), 3.0 * k1 * e * e)
        } else {
            let d = a - es;
            (
                k1 * es.powi(4) / 4.0 + k1 * es.powi(3) * d + k2 * d * d / 2.0,
                (k1 * es.powi(3) + k2 * d).copysign(e),
                k2,
            )
        }
    }

    fn energy(&self, x: &[[f64; 3]], y: &[[f64; 3]], h: f64) -> f64 {
        let mut g = 0.0;
        for i in 0..x.len() {
            if !self.fixed[i] {
                let d2: f64 = (0..3).map(|c| (x[i][c] - y[i][c]).powi(2)).sum();
                g += self.m[i] / (2.0 * h * h) * d2;
            }
        }
        for &(a, b, l0) in &self.edges {
            let l = (0..3)
                .map(|c| (x[b][c] - x[a][c]).powi(2))
                .sum::<f64>()
                .sqrt();
            g += self.law(l - l0).0;
        }
        g
    }

    fn step(&mut self, h: f64, gravity: f64) {
        let n = self.x.len();
        let y: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let mut p = self.x[i];
                if !self.fixed[i] {
                    for c in 0..3 {
                        p[c] += h * self.v[i][c];
                    }
                    p[2] += h * h * gravity;
                }
                p
            })
            .collect();
        let mut x = self.x.clone();
        for _ in 0..60 {
            let dof = 3 * n;
            let mut grad = vec![0.0; dof];
            let mut hess = vec![vec![0.0; dof]; dof];
            for i in 0..n {
                let a = self.m[i] / (h * h);
                for c in 0..3 {
                    grad[3 * i + c] += a * (x[i][c] - y[i][c]);
                    hess[3 * i + c][3 * i + c] += a;
                }
            }
            for &(a, b, l0) in &self.edges {
                let d: Vec<f64> = (0..3).map(|c| x[b][c] - x[a][c]).collect();
                let l = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                let nn: Vec<f64> = d.iter().map(|v| v / l).collect();
                let (_, f, k) = self.law(l - l0);
                for r in 0..3 {
                    grad[3 * b + r] += f * nn[r];
                    grad[3 * a + r] -= f * nn[r];
                    for s in 0..3 {
                        let id = if r == s { 1.0 } else { 0.0 };
                        let kk = k * nn[r] * nn[s] + f / l * (id - nn[r] * nn[s]);
                        hess[3 * a + r][3 * a + s] += kk;
                        hess[3 * b + r][3 * b + s] += kk;
                        hess[3 * a + r][3 * b + s] -= kk;
                        hess[3 * b + r][3 * a + s] -= kk;
                    }
                }
            }
            // Fixed nodes: identity rows, zero gradient.
            for i in (0..n).filter(|&i| self.fixed[i]) {
                for c in 0..3 {
                    let q = 3 * i + c;
                    grad[q] = 0.0;
                    for k in 0..dof {
                        hess[q][k] = 0.0;
                        hess[k][q] = 0.0;
                    }
                    hess[q][q] = 1.0;
                }
            }
            let step = solve_dense(hess, grad.iter().map(|g| -g).collect());
            let g0 = self.energy(&x, &y, h);
            let mut s = 1.0;
            let mut next = x.clone();
            for _ in 0..30 {
                for i in 0..n {
                    for c in 0..3 {
                        next[i][c] = x[i][c] + s * step[3 * i + c];
                    }
                }
                if self.energy(&next, &y, h) <= g0 {
                    break;
                }
                s *= 0.5;
            }
            x = next;
            if step.iter().map(|v| v.abs()).fold(0.0, f64::max) < 1e-13 {
                break;
            }
        }
        for i in 0..n {
            for c in 0..3 {
                self.v[i][c] = (x[i][c] - self.x[i][c]) / h;
            }
        }
        self.x = x;
    }
}

/// Gaussian elimination with partial pivoting.
fn solve_dense(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let p = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .expect("rows");
        a.swap(col, p);
        b.swap(col, p);
        for r in col + 1..n {
            let f = a[r][col] / a[col][col];
            if f != 0.0 {
                for c in col..n {
                    a[r][c] -= f * a[col][c];
                }
                b[r] -= f * b[col];
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// A 3 × 3 × 3 lattice of 2 g nodes, 2 cm apart, joined along its edges and face
/// diagonals by cubic-then-linear springs 20 times past the explicit bound, one face
/// pinned, released from a 20 % stretch under gravity, one substep per frame: at 12
/// Newton iterations per substep the engine follows the dense f64 Newton solve of
/// the same energy frame by frame (to a micron over 30 frames, the motion is
/// centimetres). Block descent at 12 sweeps, printed beside it, does not.
#[test]
fn iterations_converge_to_the_dense_backward_euler_solve() {
    let (k1, k2, mass, step) = (2.0e6_f32, 400.0_f32, 0.002_f32, 0.02_f32);
    let idx = |i: usize, j: usize, k: usize| i * 9 + j * 3 + k;
    let mut positions = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                positions.push(Vec3::new(i as f32, j as f32, k as f32) * step);
            }
        }
    }
    let mut edges: Vec<[u32; 2]> = Vec::new();
    for a in 0..27usize {
        for b in a + 1..27 {
            let d = positions[b] - positions[a];
            let l2 = (d / step).length_squared().round() as i32;
            if l2 == 1 || l2 == 2 {
                edges.push([a as u32, b as u32]);
            }
        }
    }
    let pinned: Vec<u32> = (0..3)
        .flat_map(|j| (0..3).map(move |k| idx(0, j, k) as u32))
        .collect();
    let g = Vec3::new(0.0, 0.0, -9.81);
    let build = |mode: SpringMode, iterations: u32| -> World {
        let mut scene = SceneBuilder::new();
        let b = scene.custom(
            "lattice",
            &positions,
            &[mass; 27],
            &edges,
            &spring_material(k1, k2, 0.0),
        );
        scene.pin(b, &pinned);
        scene.settings(SolverSettings {
            spring_mode: mode,
            max_substeps: 1,
            ..newton(1, iterations, g)
        });
        scene.build().expect("valid").0
    };
    let stretched: Vec<Vec3> = positions
        .iter()
        .map(|p| Vec3::new(1.2 * p.x, p.y, p.z))
        .collect();
    let h = 1.0 / 60.0;
    let kmax = f64::from(k2);
    let past = h * (2.0 * 8.0 * kmax / f64::from(mass)).sqrt() / 2.0;
    println!("h ω / 2 at the linear slope, 8 springs a node: {past:.0}");
    assert!(past > 10.0, "set-up: far past the explicit bound");
    let mut dense = DenseNewton {
        x: stretched
            .iter()
            .map(|p| p.to_array().map(f64::from))
            .collect(),
        v: vec![[0.0; 3]; 27],
        m: vec![f64::from(mass); 27],
        fixed: (0..27).map(|i| pinned.contains(&(i as u32))).collect(),
        edges: edges
            .iter()
            .map(|e| {
                let (a, b) = (e[0] as usize, e[1] as usize);
                (a, b, f64::from((positions[b] - positions[a]).length()))
            })
            .collect(),
        k1: f64::from(k1),
        k2: f64::from(k2),
    };
    let mut worlds = [build(SpringMode::Newton, 12), build(SpringMode::Vbd, 12)];
    for w in &mut worlds {
        w.set_positions(&stretched).expect("27 nodes");
    }
    let (mut worst, mut moved) = ([0.0_f64; 2], 0.0_f64);
    for _ in 0..30 {
        dense.step(h, -9.81);
        for (k, w) in worlds.iter_mut().enumerate() {
            w.step();
            for (p, q) in w.positions().iter().zip(&dense.x) {
                let d = (0..3)
                    .map(|c| (f64::from(p.to_array()[c]) - q[c]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                worst[k] = worst[k].max(d);
            }
        }
        for (p, q) in stretched.iter().zip(&dense.x) {
            let d = (0..3)
                .map(|c| (f64::from(p.to_array()[c]) - q[c]).powi(2))
                .sum::<f64>()
                .sqrt();
            moved = moved.max(d);
        }
    }
    println!(
        "over 30 frames: the dense solve moves nodes up to {:.2} mm; the engine's largest \
         distance from it: newton {:.2e} m, block descent {:.2e} m",
        1e3 * moved,
        worst[0],
        worst[1]
    );
    assert!(moved > 5e-3, "set-up: it moves centimetres");
    assert!(
        worst[0] < 1e-6,
        "newton follows the dense solve: {}",
        worst[0]
    );
    assert!(worlds[0].faults().is_empty());
}

/// The default scene in Newton's method over its 300 frames at one substep of two
/// iterations: no fault, the gallbladder keeps its volume to 1 %, the grasper holds
/// it (a tool force through the drag).
#[test]
fn the_default_scene_runs_without_faults() {
    use viscera::scenes::DefaultScene;
    let mut sc = DefaultScene::new();
    let s = SolverSettings {
        spring_mode: SpringMode::Newton,
        substeps: 1,
        iterations: 2,
        ..*sc.world.settings()
    };
    sc.world.set_settings(s).expect("valid");
    let (mut worst, mut force) = (0.0_f64, 0.0_f32);
    for f in 0..sc.frames {
        sc.drive((f + 1) as f64 / 60.0);
        sc.world.step();
        worst = worst.max((sc.world.volume_ratio(1) - 1.0).abs());
        force = force.max(sc.world.tool_wrench(sc.tool).0.length());
    }
    println!(
        "gallbladder volume off by up to {:.3} %, largest tool force {force:.3} N, faults {}",
        100.0 * worst,
        sc.world.fault_count()
    );
    assert_eq!(sc.world.fault_count(), 0);
    assert!(worst < 0.01, "gallbladder volume: {worst}");
    assert!(force > 0.01, "the grasper pulls: {force} N");
}
