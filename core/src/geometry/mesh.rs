//! Tetrahedral and triangle mesh containers.

use glam::Vec3;

/// A tetrahedral mesh: node positions (m) and tets as four node indices.
///
/// Positive orientation: `(x1 - x0) × (x2 - x0) · (x3 - x0) > 0`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TetMesh {
    /// Node positions, metres.
    pub positions: Vec<Vec3>,
    /// Tetrahedra, each four indices into `positions`.
    pub tets: Vec<[u32; 4]>,
}

/// A triangle surface mesh: node positions (m) and triangles as three node indices.
///
/// For a closed surface the winding is counter-clockwise seen from outside, so the
/// signed volume `Σ (a × b) · c / 6` is positive.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Node positions, metres.
    pub positions: Vec<Vec3>,
    /// Triangles, each three indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
}

impl TetMesh {
    /// Signed volume of tet `t` (m³); positive for a positively oriented tet.
    ///
    /// # Panics
    /// If `t` or one of its indices is out of range.
    #[must_use]
    pub fn tet_volume(&self, t: usize) -> f32 {
        super::measure::tet_volume(self.tets[t].map(|i| self.positions[i as usize]))
    }

    /// Sum of the signed volumes of all tets (m³).
    #[must_use]
    pub fn volume(&self) -> f64 {
        (0..self.tets.len())
            .map(|t| f64::from(self.tet_volume(t)))
            .sum()
    }

    /// The boundary triangles: faces that belong to exactly one tet, wound so that
    /// their normal points out of that tet.
    #[must_use]
    pub fn boundary_triangles(&self) -> Vec<[u32; 3]> {
        use std::collections::HashMap;
        let mut faces: HashMap<[u32; 3], ([u32; 3], u32)> = HashMap::new();
        for tet in &self.tets {
            let [a, b, c, d] = *tet;
            // Outward faces of a positively oriented tet (a, b, c, d).
            for f in [[a, c, b], [a, b, d], [a, d, c], [b, c, d]] {
                let mut key = f;
                key.sort_unstable();
                let e = faces.entry(key).or_insert((f, 0));
                e.1 += 1;
            }
        }
        let mut out: Vec<[u32; 3]> = faces
            .into_values()
            .filter(|&(_, n)| n == 1)
            .map(|(f, _)| f)
            .collect();
        out.sort_unstable();
        out
    }
}

impl TriMesh {
    /// Signed enclosed volume (m³) by the divergence theorem; positive for an outward
    /// wound closed surface.
    #[must_use]
    pub fn volume(&self) -> f64 {
        super::measure::enclosed_volume(&self.positions, &self.triangles)
    }

    /// Total surface area (m²).
    #[must_use]
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}
