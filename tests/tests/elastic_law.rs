//! The cubic-then-linear elastic law: value and slope continuous at e*, odd, and the
//! k1 = 0 limit is the linear spring; the spring kernel applies it along the spring.

use viscera_simd::{elastic_force, elastic_slope, spring_forces, SpringParams};

const K1: f32 = 1.0e6;
const K2: f32 = 50.0;

fn e_star() -> f32 {
    (K2 / (3.0 * K1)).sqrt()
}

#[test]
fn value_and_slope_continuous_at_threshold() {
    let es = e_star();
    for sign in [1.0_f32, -1.0] {
        let e = sign * es;
        let h = es * 1e-4;
        let below = elastic_force(e - sign * h, K1, K2);
        let above = elastic_force(e + sign * h, K1, K2);
        let jump = (above - below).abs();
        // Over 2h the change is ~ k2 * 2h; a discontinuity would be far larger.
        assert!(jump <= 1.01 * K2 * 2.0 * h, "value jump {jump} at e* = {e}");
        let s_in = elastic_slope(e - sign * h, K1, K2);
        let s_out = elastic_slope(e + sign * h, K1, K2);
        assert!(
            (s_in - K2).abs() < 1e-3 * K2,
            "inner slope {s_in} vs k2 {K2}"
        );
        assert!((s_out - K2).abs() < 1e-6 * K2, "outer slope {s_out}");
        // Finite-difference slope of the value matches the analytic slope.
        let fd = (elastic_force(e + h, K1, K2) - elastic_force(e - h, K1, K2)) / (2.0 * h);
        assert!((fd - K2).abs() < 0.01 * K2, "fd slope {fd}");
    }
    // The value at e* is k1 e*³, and beyond it grows with slope k2.
    let es = e_star();
    let at = elastic_force(es, K1, K2);
    assert!((at - K1 * es.powi(3)).abs() <= 1e-6 * at);
    let far = elastic_force(3.0 * es, K1, K2);
    assert!((far - (at + K2 * 2.0 * es)).abs() < 1e-5 * far);
}

#[test]
fn law_is_odd_and_cubic_below_threshold() {
    let es = e_star();
    for k in 1..=40 {
        let e = es * (k as f32) * 0.1;
        assert_eq!(elastic_force(-e, K1, K2), -elastic_force(e, K1, K2));
        if e <= es {
            let want = K1 * e * e * e;
            assert!((elastic_force(e, K1, K2) - want).abs() <= 1e-6 * want.abs().max(1e-12));
        }
    }
    assert_eq!(elastic_force(0.0, K1, K2), 0.0);
    assert_eq!(elastic_slope(0.0, K1, K2), 0.0);
}

#[test]
fn k1_zero_is_linear() {
    for e in [-0.02_f32, -0.001, 0.0, 0.0005, 0.03] {
        assert_eq!(elastic_force(e, 0.0, K2), K2 * e);
        assert_eq!(elastic_slope(e, 0.0, K2), K2);
    }
}

#[test]
fn kernel_pushes_along_the_spring_with_the_dashpot() {
    // Spring from (0,0,0) to (0.03, 0.04, 0) (length 0.05), rest 0.04: extension 0.01.
    let x = [0.0, 0.0, 0.0, 0.03, 0.04, 0.0];
    let v = [0.0, 0.0, 0.0, 0.3, 0.4, 0.0]; // rate 0.5 m/s along n
    let (k1, k2, b1) = (K1, K2, 2.0_f32);
    let p = SpringParams {
        a: &[0],
        b: &[1],
        rest: &[0.04],
        k1: &[k1],
        k2: &[k2],
        b1: &[b1],
    };
    let mut f = [0.0_f32; 6];
    spring_forces(&x, &v, &p, true, &mut f);
    let mag = elastic_force(0.01, k1, k2) + b1 * 0.5;
    let n = [0.6_f32, 0.8, 0.0];
    for c in 0..3 {
        assert!(
            (f[c] - mag * n[c]).abs() < 1e-5 * mag,
            "node a, comp {c}: {}",
            f[c]
        );
        assert!(
            (f[3 + c] + mag * n[c]).abs() < 1e-5 * mag,
            "node b, comp {c}"
        );
    }
}
