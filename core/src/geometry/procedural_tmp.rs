//! Temporary procedural meshes (replaced by the full module).
use super::TetMesh;
use glam::Vec3;

/// Node index of lattice point (i, j, k) in a box of `cells`.
#[must_use]
pub fn box_node_index(cells: [u32; 3], i: u32, j: u32, k: u32) -> u32 {
    i + (cells[0] + 1) * (j + (cells[1] + 1) * k)
}

/// Box tet mesh.
#[must_use]
pub fn box_tets(origin: Vec3, size: Vec3, cells: [u32; 3]) -> TetMesh {
    let c = cells.map(|n| n.max(1));
    let h = size / Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
    let mut positions = Vec::new();
    for k in 0..=c[2] {
        for j in 0..=c[1] {
            for i in 0..=c[0] {
                positions.push(origin + h * Vec3::new(i as f32, j as f32, k as f32));
            }
        }
    }
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut tets = Vec::new();
    for k in 0..c[2] {
        for j in 0..c[1] {
            for i in 0..c[0] {
                for p in perms {
                    let mut at = [i, j, k];
                    let mut t = [box_node_index(c, i, j, k); 4];
                    for (s, &ax) in p.iter().enumerate() {
                        at[ax] += 1;
                        t[s + 1] = box_node_index(c, at[0], at[1], at[2]);
                    }
                    let [a, b, cc, d] = t.map(|n| positions[n as usize]);
                    if (b - a).cross(cc - a).dot(d - a) < 0.0 {
                        t.swap(2, 3);
                    }
                    tets.push(t);
                }
            }
        }
    }
    TetMesh { positions, tets }
}
