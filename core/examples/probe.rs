//! Probe: long creep runs to find the static equilibrium.
use viscera::experiments::{cube_material, cube_scene};
use viscera::glam::Vec3;
use viscera::{Dashpot, SolverSettings};
fn main() {
    let e = |n: &str, d: f32| std::env::var(n).ok().and_then(|s| s.parse().ok()).unwrap_or(d);
    let b1 = e("B1", 5.0);
    let mut m = cube_material(b1);
    m.b0 = e("B0", m.b0);
    let settings = SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps: e("SUB", 16.0) as u32,
        iterations: e("IT", 4.0) as u32,
        gravity: Vec3::ZERO,
        dashpot: if e("EXPL", 0.0) > 0.0 { Dashpot::Explicit } else { Dashpot::Implicit },
    };
    let (mut w, test) = cube_scene(&m, settings, false);
    let z0 = w.positions()[test.0 as usize].z;
    w.set_external_force(test, Vec3::new(0.0, 0.0, -e("LOAD", 0.15))).unwrap();
    println!("stability {:?}", w.stability());
    for f in 0..(e("DUR", 10.0) * 60.0) as usize {
        w.step();
        if [2usize, 5, 11, 23, 47, 95, 191, 359].contains(&f) {
            println!("t={:.2} d={:.3} mm ke={:.3e} vol={:.4}", w.time(), (z0 - w.positions()[test.0 as usize].z) * 1e3, w.kinetic_energy(), w.volume_ratio(0));
        }
    }
}
