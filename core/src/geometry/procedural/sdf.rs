//! Signed distance building blocks for [`implicit_tets`](super::implicit_tets).
//!
//! [`sdf_ellipsoid`] starts from the implicit function `g(p) = |q| − 1` with
//! `q = (p − c) / r` (componentwise), which is zero on the ellipsoid but is not a
//! distance. Dividing it by its gradient length `|∇g| = |q / r| / |q|` gives the
//! first-order distance estimate `g / |∇g|`: exact for a sphere, correct to first
//! order near the surface of any ellipsoid, and of the right sign everywhere.
//!
//! [`smooth_min`] / [`smooth_max`] blend two fields with a quadratic fillet of width
//! `k`: where `|a − b| ≥ k` they equal `min` / `max`; closer than that they subtract
//! (add) `(k − |a − b|)² / 4k`. The correction and its derivative vanish at
//! `|a − b| = k`, so the blend is C¹, and it never changes the value by more than
//! `k / 4`.

use super::sane_length;
use glam::Vec3;

/// First-order signed distance to the ellipsoid with centre `center` and semi-axes
/// `radii` (m): negative inside, exact for a sphere, and accurate near the surface.
///
/// Radii that are non-finite or below [`MIN_LENGTH`](super::MIN_LENGTH) are raised to
/// `MIN_LENGTH`.
#[must_use]
pub fn sdf_ellipsoid(p: Vec3, center: Vec3, radii: Vec3) -> f32 {
    let r = Vec3::new(
        sane_length(radii.x),
        sane_length(radii.y),
        sane_length(radii.z),
    );
    let q = (p - center) / r;
    let k0 = q.length();
    let k1 = (q / r).length();
    if k1 > 0.0 {
        k0 * (k0 - 1.0) / k1
    } else {
        -r.min_element()
    }
}

/// Smooth minimum (union) of two distance fields with a blend width `k` (m); equals
/// `a.min(b)` when `|a − b| ≥ k`. A `k` that is not positive and finite gives the
/// plain minimum.
#[must_use]
pub fn smooth_min(a: f32, b: f32, k: f32) -> f32 {
    if !(k > 0.0 && k.is_finite()) {
        return a.min(b);
    }
    let h = (k - (a - b).abs()).max(0.0);
    a.min(b) - h * h / (4.0 * k)
}

/// Smooth maximum (intersection) of two distance fields with a blend width `k` (m);
/// equals `a.max(b)` when `|a − b| ≥ k`.
#[must_use]
pub fn smooth_max(a: f32, b: f32, k: f32) -> f32 {
    -smooth_min(-a, -b, k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn building_blocks() {
        let c = Vec3::new(0.1, 0.2, 0.3);
        let d = sdf_ellipsoid(
            c + Vec3::new(0.0, 0.0, 0.03),
            c,
            Vec3::new(0.05, 0.04, 0.02),
        );
        assert!((d - 0.01).abs() < 1e-6);
        assert!(sdf_ellipsoid(c, c, Vec3::splat(0.02)) < 0.0);
        assert_eq!(smooth_min(1.0, 3.0, 1.0), 1.0);
        assert!((smooth_min(1.0, 1.0, 1.0) - 0.75).abs() < 1e-6);
        assert_eq!(smooth_max(1.0, 3.0, 0.0), 3.0);
    }
}
