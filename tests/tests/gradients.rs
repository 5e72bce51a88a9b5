//! Tet-volume and surface-volume constraint gradients agree with central finite
//! differences of the constraint functions.

use viscera::constraints::{six_volume_and_gradients, SurfaceVolumes};
use viscera::geometry::procedural::{ellipsoid, icosphere};
use viscera::glam::Vec3;

/// A small deterministic generator, so the test needs no seed handling.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
    fn vec(&mut self) -> Vec3 {
        Vec3::new(self.next(), self.next(), self.next())
    }
}

#[test]
fn tet_gradients_match_finite_differences() {
    let mut rng = Lcg(7);
    let h = 1e-3_f32;
    for _ in 0..200 {
        let p = [rng.vec(), rng.vec(), rng.vec(), rng.vec()];
        let (v6, g) = six_volume_and_gradients(p);
        // 6V against the determinant written independently.
        let m = [p[1] - p[0], p[2] - p[0], p[3] - p[0]];
        let det = m[0].x * (m[1].y * m[2].z - m[1].z * m[2].y)
            - m[0].y * (m[1].x * m[2].z - m[1].z * m[2].x)
            + m[0].z * (m[1].x * m[2].y - m[1].y * m[2].x);
        assert!((v6 - det).abs() < 1e-5, "{v6} vs {det}");
        let scale = g.iter().map(|v| v.length()).fold(0.0, f32::max).max(1e-3);
        for k in 0..4 {
            for c in 0..3 {
                let mut a = p;
                let mut b = p;
                a[k][c] += h;
                b[k][c] -= h;
                let fd =
                    (six_volume_and_gradients(a).0 - six_volume_and_gradients(b).0) / (2.0 * h);
                assert!(
                    (fd - g[k][c]).abs() < 2e-3 * scale,
                    "corner {k} comp {c}: fd {fd} vs {}",
                    g[k][c]
                );
            }
        }
        // Translation invariance: the gradients sum to zero.
        let sum = g[0] + g[1] + g[2] + g[3];
        assert!(sum.length() < 1e-5 * scale);
    }
}

fn check_surface(mesh: &viscera::geometry::TriMesh) {
    let n = mesh.positions.len();
    let nodes: Vec<u32> = (0..n as u32).collect();
    let mut sv = SurfaceVolumes::default();
    let s0 = (6.0 * mesh.volume()) as f32;
    sv.push(&nodes, &mesh.triangles, s0, 1.0, 0.0, 0.0);
    let mut grad = vec![Vec3::ZERO; n];
    sv.gradient(0, &mesh.positions, &mut grad);
    assert!(
        (sv.sum_6v(0, &mesh.positions) - 6.0 * mesh.volume()).abs() < 1e-9 * mesh.volume().abs()
    );
    let h = 1e-3_f32;
    let scale = grad.iter().map(|v| v.length()).fold(0.0, f32::max);
    let mut x = mesh.positions.clone();
    for i in (0..n).step_by(7) {
        for c in 0..3 {
            let orig = x[i][c];
            x[i][c] = orig + h;
            let up = sv.sum_6v(0, &x);
            x[i][c] = orig - h;
            let down = sv.sum_6v(0, &x);
            x[i][c] = orig;
            let fd = ((up - down) / (2.0 * f64::from(h))) as f32;
            assert!(
                (fd - grad[i][c]).abs() < 1e-3 * scale,
                "node {i} comp {c}: fd {fd} vs {}",
                grad[i][c]
            );
        }
    }
    // The gradient of the enclosed volume points outward: Σ ∇_i · x_i = 3 S.
    let dot: f64 = grad
        .iter()
        .zip(&mesh.positions)
        .map(|(g, p)| f64::from(g.dot(*p)))
        .sum();
    assert!(
        (dot - 3.0 * 6.0 * mesh.volume()).abs() < 1e-4 * 18.0 * mesh.volume(),
        "Euler identity {dot}"
    );
}

#[test]
fn surface_volume_gradient_matches_finite_differences() {
    check_surface(&icosphere(Vec3::new(0.2, -0.1, 0.3), 1.0, 3));
    check_surface(&ellipsoid(Vec3::ZERO, Vec3::new(1.5, 0.7, 1.0), 2));
}
