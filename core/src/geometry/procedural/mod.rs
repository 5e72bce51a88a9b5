//! Procedural meshes: boxes, spheres, implicit solids and organ-like shapes.
//!
//! All generators are pure functions of their parameters (deterministic output, same
//! node order on every run) and return plain [`TetMesh`](super::TetMesh) /
//! [`TriMesh`](super::TriMesh) data in metres.
//!
//! * [`box_tets`]: a structured lattice of cuboid cells, each cut into six tets
//!   (Kuhn split).
//! * [`icosphere`] / [`ellipsoid`]: subdivided icosahedra projected onto the sphere.
//! * [`implicit_tets`]: a tet mesh of any solid given by a signed distance-like
//!   function, built from the same Kuhn cells with the boundary snapped to the surface.
//! * [`sdf_ellipsoid`], [`smooth_min`], [`smooth_max`]: signed-distance pieces for
//!   building such functions.
//! * [`liver`] / [`gallbladder`]: organ-like shapes with a requested node count.
//!
//! # Out-of-range parameters
//!
//! The generators never fail. Parameters that make no sense are replaced by the
//! nearest sensible value, as documented on each function: lengths that are not
//! finite or below [`MIN_LENGTH`] become [`MIN_LENGTH`], non-finite coordinates of a
//! position become 0, and counts are clamped into their documented ranges.
//!
//! Each submodule explains its own construction in its source-level module docs.

mod boxes;
mod implicit;
mod organs;
mod sdf;
mod spheres;
mod voxels;

pub use boxes::{box_face_nodes, box_node_index, box_tets};
pub use implicit::{implicit_tets, MAX_BOUNDARY_MOVE, MIN_TET_QUALITY};
pub use organs::{
    gallbladder, gallbladder_default, liver, liver_default, GALLBLADDER_DEFAULT_NODES,
    LIVER_DEFAULT_NODES,
};
pub use sdf::{sdf_ellipsoid, smooth_max, smooth_min};
pub use spheres::{ellipsoid, icosphere, MAX_SUBDIVISIONS};

use glam::Vec3;

/// Smallest length (m) a generator accepts; smaller or non-finite lengths are raised
/// to this value (one micrometre).
pub const MIN_LENGTH: f32 = 1.0e-6;

/// `x` if it is finite and at least [`MIN_LENGTH`], otherwise [`MIN_LENGTH`].
pub(crate) fn sane_length(x: f32) -> f32 {
    if x.is_finite() && x >= MIN_LENGTH {
        x
    } else {
        MIN_LENGTH
    }
}

/// `v` with its non-finite components replaced by zero.
pub(crate) fn sane_point(v: Vec3) -> Vec3 {
    let f = |x: f32| if x.is_finite() { x } else { 0.0 };
    Vec3::new(f(v.x), f(v.y), f(v.z))
}

/// Independent mesh checks shared by the tests of this module.
#[cfg(test)]
pub(crate) mod check {
    use glam::Vec3;
    use std::collections::HashMap;

    /// Counts of each undirected edge over the triangles.
    fn undirected(tris: &[[u32; 3]]) -> HashMap<(u32, u32), u32> {
        let mut m = HashMap::new();
        for t in tris {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                *m.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        m
    }

    /// Every undirected edge lies in exactly two triangles.
    pub fn closed_manifold_edges(tris: &[[u32; 3]]) -> bool {
        undirected(tris).values().all(|&n| n == 2)
    }

    /// Every directed edge occurs at most once (neighbours are wound alike).
    pub fn consistently_wound(tris: &[[u32; 3]]) -> bool {
        let mut m: HashMap<(u32, u32), u32> = HashMap::new();
        for t in tris {
            for e in 0..3 {
                *m.entry((t[e], t[(e + 1) % 3])).or_insert(0) += 1;
            }
        }
        m.values().all(|&n| n == 1)
    }

    /// Euler characteristic V − E + F over the vertices the triangles use.
    pub fn euler(tris: &[[u32; 3]]) -> i64 {
        let mut v: Vec<u32> = tris.iter().flatten().copied().collect();
        v.sort_unstable();
        v.dedup();
        v.len() as i64 - undirected(tris).len() as i64 + tris.len() as i64
    }

    /// Every vertex link is a single cycle (no pinched vertices).
    pub fn manifold_vertices(tris: &[[u32; 3]]) -> bool {
        // For each vertex, the opposite edges of its triangles must form one cycle.
        let mut link: HashMap<u32, Vec<(u32, u32)>> = HashMap::new();
        for t in tris {
            for e in 0..3 {
                link.entry(t[e])
                    .or_default()
                    .push((t[(e + 1) % 3], t[(e + 2) % 3]));
            }
        }
        link.values().all(|edges| {
            let next: HashMap<u32, u32> = edges.iter().copied().collect();
            if next.len() != edges.len() {
                return false;
            }
            let start = edges[0].0;
            let (mut cur, mut steps) = (start, 0);
            loop {
                match next.get(&cur) {
                    Some(&n) => cur = n,
                    None => return false,
                }
                steps += 1;
                if cur == start {
                    return steps == edges.len();
                }
                if steps > edges.len() {
                    return false;
                }
            }
        })
    }

    /// Number of connected components of the graph whose vertices are `0..n` and whose
    /// edges join consecutive members of each group.
    pub fn components(n: usize, groups: impl Iterator<Item = Vec<u32>>) -> usize {
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        for g in groups {
            for w in g.windows(2) {
                let (a, b) = (
                    find(&mut parent, w[0] as usize),
                    find(&mut parent, w[1] as usize),
                );
                parent[a] = b;
            }
        }
        (0..n).filter(|&i| find(&mut parent, i) == i).count()
    }

    /// Smallest distance between two distinct positions (sweep over x-sorted points).
    pub fn min_vertex_distance(p: &[Vec3]) -> f32 {
        let mut idx: Vec<usize> = (0..p.len()).collect();
        idx.sort_by(|&a, &b| p[a].x.total_cmp(&p[b].x));
        let mut best = f32::INFINITY;
        for (n, &i) in idx.iter().enumerate() {
            for &j in &idx[n + 1..] {
                if p[j].x - p[i].x >= best {
                    break;
                }
                best = best.min(p[i].distance(p[j]));
            }
        }
        best
    }

    /// Axis-aligned bounding box (min, max).
    pub fn bbox(p: &[Vec3]) -> (Vec3, Vec3) {
        p.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &q| (lo.min(q), hi.max(q)),
        )
    }

    /// Smallest interior angle (degrees) over all triangles.
    pub fn min_angle_deg(p: &[Vec3], tris: &[[u32; 3]]) -> f32 {
        let mut m = 180.0f32;
        for t in tris {
            for e in 0..3 {
                let a = p[t[e] as usize];
                let u = p[t[(e + 1) % 3] as usize] - a;
                let v = p[t[(e + 2) % 3] as usize] - a;
                m = m.min(u.angle_between(v).to_degrees());
            }
        }
        m
    }
}
