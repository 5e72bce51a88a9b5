//! A summary of a mesh file: counts, extent, volume, and whether its surface is
//! closed and its tets the right way round.

use super::MeshFile;
use glam::{DVec3, Vec3};
use std::collections::HashMap;
use std::fmt;

/// What [`MeshInfo::of`] finds in a [`MeshFile`].
///
/// Geometry is computed in `f64` from the `f32` positions. An element with an index
/// out of range (which no reader produces) is left out of the volume, the inverted
/// count and the surface, and makes `closed` false.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshInfo {
    /// Nodes.
    pub nodes: usize,
    /// Tets.
    pub tets: usize,
    /// Triangles the file holds.
    pub triangles: usize,
    /// Elements the reader skipped: (type name, count), as in
    /// [`MeshFile::skipped`].
    pub skipped: Vec<(String, usize)>,
    /// The bounding box of all nodes (min, max, m), or `None` if there are none.
    pub bounds: Option<(Vec3, Vec3)>,
    /// Volume (m³): the sum of the tets' signed volumes if there are tets, otherwise
    /// the signed volume the triangles enclose (by the divergence theorem; meaningful
    /// for a closed surface, positive when it is wound outward).
    pub volume: f64,
    /// Area of the surface (m²): the file's triangles, or the tets' boundary if it
    /// holds none ([`MeshFile::surface`]).
    pub surface_area: f64,
    /// Whether that surface is closed and consistently oriented: it has triangles,
    /// and every edge `a→b` of a triangle is matched by exactly one `b→a` of another
    /// (and by no second `a→b`).
    pub closed: bool,
    /// Whether the surface is inside out: the file holds no tets, its triangles are
    /// `closed`, and the volume they enclose is negative (they are wound inward). A
    /// hollow body needs it wound outward: read the file again with
    /// [`ImportOptions::flip_inside_out`](super::ImportOptions::flip_inside_out).
    pub inside_out: bool,
    /// Tets whose signed volume `(x1 − x0) × (x2 − x0) · (x3 − x0)` is not positive
    /// (inverted or flat).
    pub inverted: usize,
    /// Nodes that no tet or triangle uses.
    pub unused_nodes: usize,
}

fn signed_tet(p: &[Vec3], t: &[u32; 4]) -> Option<f64> {
    let [a, b, c, d] = t.map(|i| p.get(i as usize).map(|v| v.as_dvec3()));
    let (a, b, c, d) = (a?, b?, c?, d?);
    Some((b - a).cross(c - a).dot(d - a))
}

fn corners(p: &[Vec3], t: &[u32; 3]) -> Option<[DVec3; 3]> {
    let [a, b, c] = t.map(|i| p.get(i as usize).map(|v| v.as_dvec3()));
    Some([a?, b?, c?])
}

impl MeshInfo {
    /// Summarises `mesh`.
    #[must_use]
    pub fn of(mesh: &MeshFile) -> Self {
        let p = &mesh.positions;
        let n = p.len();
        let bounds = p.iter().skip(1).fold(p.first().map(|&q| (q, q)), |b, &q| {
            b.map(|(lo, hi)| (lo.min(q), hi.max(q)))
        });

        let mut inverted = 0;
        let mut tet_volume = 0.0;
        for t in &mesh.tets {
            if let Some(v) = signed_tet(p, t) {
                tet_volume += v / 6.0;
                if v <= 0.0 || v.is_nan() {
                    inverted += 1;
                }
            }
        }

        let mut used = vec![false; n];
        let mut bad_index = false;
        for &i in mesh
            .tets
            .iter()
            .flatten()
            .chain(mesh.triangles.iter().flatten())
        {
            match used.get_mut(i as usize) {
                Some(u) => *u = true,
                None => bad_index = true,
            }
        }
        let unused_nodes = used.iter().filter(|&&u| !u).count();

        // The surface: the file's triangles or the tets' boundary. Boundary faces are
        // taken only from tets whose indices are in range.
        let surface = if mesh.triangles.is_empty() {
            let valid: Vec<[u32; 4]> = mesh
                .tets
                .iter()
                .copied()
                .filter(|t| t.iter().all(|&i| (i as usize) < n))
                .collect();
            crate::geometry::TetMesh {
                positions: Vec::new(),
                tets: valid,
            }
            .boundary_triangles()
        } else {
            mesh.triangles.clone()
        };
        let mut enclosed = 0.0;
        let mut area = 0.0;
        // Per undirected edge (low, high): how often it runs low→high and high→low.
        let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::with_capacity(3 * surface.len());
        let mut closed = !surface.is_empty() && !bad_index;
        for t in &surface {
            let Some([a, b, c]) = corners(p, t) else {
                closed = false;
                continue;
            };
            enclosed += a.cross(b).dot(c) / 6.0;
            area += 0.5 * (b - a).cross(c - a).length();
            let [i, j, k] = *t;
            if i == j || j == k || i == k {
                closed = false;
            }
            for (u, v) in [(i, j), (j, k), (k, i)] {
                let e = edges.entry((u.min(v), u.max(v))).or_insert((0, 0));
                if u < v {
                    e.0 = e.0.saturating_add(1);
                } else {
                    e.1 = e.1.saturating_add(1);
                }
            }
        }
        if edges.values().any(|&e| e != (1, 1)) {
            closed = false;
        }

        Self {
            nodes: n,
            tets: mesh.tets.len(),
            triangles: mesh.triangles.len(),
            skipped: mesh.skipped.clone(),
            bounds,
            volume: if mesh.tets.is_empty() {
                enclosed
            } else {
                tet_volume
            },
            surface_area: area,
            closed,
            inside_out: closed && mesh.tets.is_empty() && enclosed < 0.0,
            inverted,
            unused_nodes,
        }
    }
}

impl fmt::Display for MeshInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "nodes:      {} ({} unused)",
            self.nodes, self.unused_nodes
        )?;
        writeln!(f, "tets:       {} ({} inverted)", self.tets, self.inverted)?;
        writeln!(f, "triangles:  {}", self.triangles)?;
        if !self.skipped.is_empty() {
            let list: Vec<String> = self
                .skipped
                .iter()
                .map(|(name, n)| format!("{n} {name}"))
                .collect();
            writeln!(f, "skipped:    {}", list.join(", "))?;
        }
        match self.bounds {
            Some((lo, hi)) => {
                let s = hi - lo;
                writeln!(
                    f,
                    "bounds:     [{}, {}, {}] to [{}, {}, {}] m (size {} x {} x {} m)",
                    lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, s.x, s.y, s.z
                )?;
            }
            None => writeln!(f, "bounds:     none (no nodes)")?,
        }
        writeln!(
            f,
            "volume:     {:.6e} m³ ({})",
            self.volume,
            if self.tets > 0 {
                "sum of tets"
            } else {
                "enclosed by the surface"
            }
        )?;
        write!(
            f,
            "surface:    {}, area {:.6e} m²",
            if self.inside_out {
                "closed but INSIDE OUT (wound inward, negative volume; \
                 read it with --flip-inside-out)"
            } else if self.closed {
                "closed"
            } else {
                "not closed"
            },
            self.surface_area
        )
    }
}
