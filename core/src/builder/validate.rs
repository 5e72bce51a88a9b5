//! Per-body validation and layout into the arenas.

use super::{BodyDesc, BodyMaterial, BuildError, BuildReport, ElementKind, Shape};
use crate::constraints::six_volume_and_gradients;
use crate::data::NodeKind;
use crate::geometry::measure::unique_edges;
use crate::material::Material;
use crate::solver::{Elements, System};
use crate::tissue::{self, Tissue};
use crate::world::{Body, BodyKind};
use glam::Vec3;

/// Relative tolerance of the degeneracy checks (`|6V| < TOL ℓ³`, `2A < TOL ℓ²`).
const DEGENERATE_TOL: f32 = 1e-6;

struct Ctx<'a> {
    body: u32,
    name: &'a str,
}

impl Ctx<'_> {
    fn name(&self) -> String {
        self.name.to_owned()
    }
}

fn check_indices<const N: usize>(
    ctx: &Ctx<'_>,
    kind: ElementKind,
    elems: &[[u32; N]],
    node_count: usize,
) -> Result<(), BuildError> {
    for (e, el) in elems.iter().enumerate() {
        for (k, &i) in el.iter().enumerate() {
            if i as usize >= node_count {
                return Err(BuildError::IndexOutOfRange {
                    body: ctx.body,
                    name: ctx.name(),
                    kind,
                    element: e,
                    node: i,
                    node_count,
                });
            }
            if el[..k].contains(&i) {
                return Err(BuildError::DuplicateNode {
                    body: ctx.body,
                    name: ctx.name(),
                    kind,
                    element: e,
                    node: i,
                });
            }
        }
    }
    Ok(())
}

fn mean_edge(p: &[Vec3]) -> f32 {
    let mut s = 0.0;
    let mut n = 0.0;
    for a in 0..p.len() {
        for b in a + 1..p.len() {
            s += (p[b] - p[a]).length();
            n += 1.0;
        }
    }
    s / n
}

/// Check a closed surface: every edge in exactly two triangles traversed in opposite
/// directions ([`crate::geometry::measure::check_closed`]), as the body's error.
fn check_closed(ctx: &Ctx<'_>, tris: &[[u32; 3]]) -> Result<(), BuildError> {
    use crate::geometry::measure::SurfaceDefect;
    match crate::geometry::measure::check_closed(tris) {
        Ok(()) => Ok(()),
        Err(SurfaceDefect::EdgeCount { edge, triangles: 1 }) => Err(BuildError::OpenSurface {
            body: ctx.body,
            name: ctx.name(),
            edge,
        }),
        Err(SurfaceDefect::EdgeCount { edge, triangles }) => Err(BuildError::NonManifoldSurface {
            body: ctx.body,
            name: ctx.name(),
            edge,
            triangles,
        }),
        Err(SurfaceDefect::SameDirection {
            edge,
            triangles: [first, second],
            forward,
        }) => Err(BuildError::InconsistentWinding {
            body: ctx.body,
            name: ctx.name(),
            triangle: second,
            other: first,
            edge: if forward { edge } else { [edge[1], edge[0]] },
        }),
    }
}

/// The connected piece (by shared nodes) of every triangle, as a small integer.
fn surface_pieces(node_count: usize, tris: &[[u32; 3]]) -> Vec<usize> {
    // Union-find over nodes.
    let mut parent: Vec<usize> = (0..node_count).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for t in tris {
        let r0 = find(&mut parent, t[0] as usize);
        for &k in &t[1..] {
            let r = find(&mut parent, k as usize);
            if r != r0 {
                parent[r] = r0;
            }
        }
    }
    tris.iter()
        .map(|t| find(&mut parent, t[0] as usize))
        .collect()
}

fn check_material(ctx: &Ctx<'_>, m: &Material) -> Result<(), BuildError> {
    m.check()
        .map_err(|(field, value, reason)| BuildError::InvalidMaterial {
            body: ctx.body,
            name: ctx.name(),
            field,
            value,
            reason,
        })
}

fn check_node_refs(
    ctx: &Ctx<'_>,
    what: &'static str,
    nodes: impl Iterator<Item = u32>,
    n: usize,
) -> Result<(), BuildError> {
    for node in nodes {
        if node as usize >= n {
            return Err(BuildError::NodeOutOfRange {
                body: ctx.body,
                name: ctx.name(),
                what,
                node,
                node_count: n,
            });
        }
    }
    Ok(())
}

/// Validate one body and append it to the arenas.
pub(super) fn add_body(
    sys: &mut System,
    el: &mut Elements,
    b: u32,
    desc: &BodyDesc,
    report: &mut BuildReport,
) -> Result<Body, BuildError> {
    let ctx = Ctx {
        body: b,
        name: &desc.name,
    };
    let tissue: Option<&Tissue> = match &desc.material {
        BodyMaterial::Springs(_) => None,
        BodyMaterial::Tissue(t) => Some(t),
    };
    let tissue_material;
    let m = match &desc.material {
        BodyMaterial::Springs(m) => m,
        BodyMaterial::Tissue(t) => {
            t.check()
                .map_err(|(field, value, reason)| BuildError::InvalidMaterial {
                    body: ctx.body,
                    name: ctx.name(),
                    field,
                    value,
                    reason,
                })?;
            if matches!(desc.shape, Shape::Custom { .. }) {
                return Err(BuildError::InvalidMaterial {
                    body: ctx.body,
                    name: ctx.name(),
                    field: "tissue",
                    value: 0.0,
                    reason: "needs tets or triangles to map its moduli onto: a custom body takes a Material",
                });
            }
            tissue_material = t.as_material();
            &tissue_material
        }
    };
    check_material(&ctx, m)?;
    let (positions, kind): (&[Vec3], BodyKind) = match &desc.shape {
        Shape::Solid(t) => (&t.positions, BodyKind::Solid),
        Shape::Hollow(t) => (&t.positions, BodyKind::Hollow),
        Shape::Custom { positions, .. } => (positions, BodyKind::Custom),
    };
    let n = positions.len();
    if n == 0 {
        return Err(BuildError::EmptyBody {
            body: b,
            name: ctx.name(),
            what: "nodes",
        });
    }
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(BuildError::NonFinitePosition {
            body: b,
            name: ctx.name(),
            node: i as u32,
        });
    }
    let mut tets: Vec<[u32; 4]> = Vec::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let edges = match &desc.shape {
        Shape::Solid(t) => {
            if t.tets.is_empty() {
                return Err(BuildError::EmptyBody {
                    body: b,
                    name: ctx.name(),
                    what: "tets",
                });
            }
            check_indices(&ctx, ElementKind::Tet, &t.tets, n)?;
            tets.clone_from(&t.tets);
            unique_edges(&tets)
        }
        Shape::Hollow(t) => {
            if t.triangles.is_empty() {
                return Err(BuildError::EmptyBody {
                    body: b,
                    name: ctx.name(),
                    what: "triangles",
                });
            }
            check_indices(&ctx, ElementKind::Triangle, &t.triangles, n)?;
            tris.clone_from(&t.triangles);
            unique_edges(&tris)
        }
        Shape::Custom { edges, masses, .. } => {
            check_indices(&ctx, ElementKind::Edge, edges, n)?;
            if masses.len() != n {
                return Err(BuildError::InvalidValue {
                    what: format!("body {b} '{}'", desc.name),
                    reason: "a custom body needs exactly one mass per node",
                });
            }
            let mut e: Vec<[u32; 2]> = edges.iter().map(|&[i, j]| [i.min(j), i.max(j)]).collect();
            e.sort_unstable();
            e.dedup();
            e
        }
    };
    for &[i, j] in &edges {
        if (positions[j as usize] - positions[i as usize]).length() <= f32::MIN_POSITIVE {
            return Err(BuildError::ZeroLengthSpring {
                body: b,
                name: ctx.name(),
                a: i,
                b: j,
            });
        }
    }
    // Orientation and degeneracy.
    for (t, tet) in tets.iter_mut().enumerate() {
        let p = tet.map(|i| positions[i as usize]);
        let (v6, _) = six_volume_and_gradients(p);
        let l = mean_edge(&p);
        if v6.abs() <= DEGENERATE_TOL * l * l * l || !v6.is_finite() {
            return Err(BuildError::DegenerateTet {
                body: b,
                name: ctx.name(),
                tet: t,
                volume: v6 / 6.0,
            });
        }
        if v6 < 0.0 {
            tet.swap(2, 3);
            report.reoriented_tets.push((b, t));
        }
    }
    for (t, tri) in tris.iter().enumerate() {
        let p = tri.map(|i| positions[i as usize]);
        let a2 = (p[1] - p[0]).cross(p[2] - p[0]).length();
        let l = mean_edge(&p);
        if a2 <= DEGENERATE_TOL * l * l || !a2.is_finite() {
            return Err(BuildError::DegenerateTriangle {
                body: b,
                name: ctx.name(),
                triangle: t,
                area: a2 / 2.0,
            });
        }
    }
    if kind == BodyKind::Hollow && m.volume_compliance.is_some() {
        check_closed(&ctx, &tris)?;
        // Orientation is judged per connected piece: a piece wound inward is flipped.
        let pieces = surface_pieces(n, &tris);
        let mut signed = vec![0.0_f64; n];
        for (t, tri) in tris.iter().enumerate() {
            let [a, bb, c] = tri.map(|i| positions[i as usize].as_dvec3());
            signed[pieces[t]] += a.cross(bb).dot(c);
        }
        let mut flipped = false;
        for (t, tri) in tris.iter_mut().enumerate() {
            if signed[pieces[t]] < 0.0 {
                tri.swap(1, 2);
                flipped = true;
            }
        }
        if flipped {
            report.flipped_surfaces.push(b);
        }
    }
    // Masses.
    let mut masses = vec![0.0_f32; n];
    match &desc.shape {
        Shape::Solid(_) => {
            for tet in &tets {
                let (v6, _) = six_volume_and_gradients(tet.map(|i| positions[i as usize]));
                let share = m.density * v6 / 24.0;
                for &i in tet {
                    masses[i as usize] += share;
                }
            }
        }
        Shape::Hollow(_) => {
            for tri in &tris {
                let p = tri.map(|i| positions[i as usize]);
                let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
                let share = m.density * m.thickness * area / 3.0;
                for &i in tri {
                    masses[i as usize] += share;
                }
            }
        }
        Shape::Custom { masses: given, .. } => masses.copy_from_slice(given),
    }
    for &(node, mass) in &desc.masses {
        check_node_refs(&ctx, "mass override", std::iter::once(node), n)?;
        if !(mass.is_finite() && mass > 0.0) {
            return Err(BuildError::InvalidMass {
                body: b,
                name: ctx.name(),
                node,
                mass,
            });
        }
        masses[node as usize] = mass;
    }
    // A node no element uses has no mass of its own; report that before any mass
    // problem (a mass override does not turn it into a body part).
    if !matches!(desc.shape, Shape::Custom { .. }) {
        let mut used = vec![false; n];
        for &i in tets.iter().flatten().chain(tris.iter().flatten()) {
            used[i as usize] = true;
        }
        if let Some(i) = used.iter().position(|u| !u) {
            return Err(BuildError::UnusedNode {
                body: b,
                name: ctx.name(),
                node: i as u32,
            });
        }
    }
    if let Some(i) = masses.iter().position(|&w| !(w.is_finite() && w > 0.0)) {
        return Err(BuildError::InvalidMass {
            body: b,
            name: ctx.name(),
            node: i as u32,
            mass: masses[i],
        });
    }
    check_node_refs(&ctx, "pin", desc.pins.iter().copied(), n)?;
    check_node_refs(&ctx, "kinematic mark", desc.kinematic.iter().copied(), n)?;
    check_node_refs(&ctx, "load", desc.loads.iter().map(|l| l.0), n)?;
    if let Some(&(node, _)) = desc.loads.iter().find(|l| !l.1.is_finite()) {
        return Err(BuildError::InvalidValue {
            what: format!("load on body {b} '{}' node {node}", desc.name),
            reason: "force must be finite",
        });
    }

    // Layout.
    let off = sys.nodes.len() as u32;
    for (i, p) in positions.iter().enumerate() {
        let b0 = tissue.map_or(m.b0, |t| t.mass_damping * masses[i]);
        sys.nodes.push(*p, masses[i], b0, b);
    }
    for &i in &desc.pins {
        sys.nodes.set_kind((off + i) as usize, NodeKind::Pinned);
    }
    for &i in &desc.kinematic {
        let g = (off + i) as usize;
        if sys.nodes.kinds[g] == NodeKind::Dynamic {
            sys.nodes.set_kind(g, NodeKind::Kinematic);
            sys.kinematic_nodes.push(off + i);
            sys.kinematic_start.push(positions[i as usize]);
            sys.kinematic_targets.push(positions[i as usize]);
        }
    }
    for &(i, f) in &desc.loads {
        sys.nodes.external_forces[(off + i) as usize] += f;
    }
    let mapped = tissue.map(|t| match kind {
        BodyKind::Solid => tissue::map_solid(t, positions, &tets),
        _ => tissue::map_surface(t, positions, &tris),
    });
    if let (Some(t), Some(c)) = (tissue, &mapped) {
        // Per-edge springs from the mapping (the same sorted unique edges), then the
        // Maxwell-only springs of the further Prony terms.
        debug_assert_eq!(c.edges, edges);
        let mut extra = Vec::new();
        for (e, &[i, j]) in c.edges.iter().enumerate() {
            let l0 = (positions[j as usize] - positions[i as usize]).length();
            let s = t.edge_springs(c.stiffness[e], l0);
            el.springs
                .push(off + i, off + j, l0, s.k1, s.k2, s.b1, s.maxwell);
            for branch in s.extra {
                extra.push((off + i, off + j, l0, branch));
            }
        }
        for (i, j, l0, branch) in extra {
            el.springs.push(i, j, l0, 0.0, 0.0, 0.0, branch);
        }
    }
    for &[i, j] in &edges {
        let l0 = (positions[j as usize] - positions[i as usize]).length();
        if m.springs && tissue.is_none() {
            el.springs.push(
                off + i,
                off + j,
                l0,
                m.k1,
                m.k2,
                m.b1,
                (m.maxwell_stiffness, m.maxwell_viscosity),
            );
        }
        if let Some(sl) = m.strain_limit {
            el.strain_limits.push(
                off + i,
                off + j,
                l0,
                sl.max_stretch,
                sl.max_compression,
                sl.compliance,
                m.constraint_damping,
            );
        }
    }
    let global_tets: Vec<[u32; 4]> = tets.iter().map(|t| t.map(|i| i + off)).collect();
    if let Some(c) = mapped.as_ref().filter(|_| kind == BodyKind::Solid) {
        for (t, tet) in tets.iter().enumerate() {
            let kv = c.tet_bulk[t];
            if kv > 0.0 {
                let rest = tet.map(|i| positions[i as usize]);
                let (v6, _) = six_volume_and_gradients(rest);
                el.tet_volumes.push(
                    global_tets[t],
                    rest,
                    v6,
                    6.0 * v6 / kv,
                    m.constraint_damping,
                );
            }
        }
    } else if let Some(c) = m.volume_compliance {
        if kind == BodyKind::Solid {
            for (t, tet) in tets.iter().enumerate() {
                let (v6, _) = six_volume_and_gradients(tet.map(|i| positions[i as usize]));
                let rest = tet.map(|i| positions[i as usize]);
                el.tet_volumes
                    .push(global_tets[t], rest, v6, 6.0 * v6 * c, m.constraint_damping);
            }
        }
    }
    let surface: Vec<[u32; 3]> = if kind == BodyKind::Solid {
        crate::geometry::TetMesh {
            positions: positions.to_vec(),
            tets: tets.clone(),
        }
        .boundary_triangles()
        .into_iter()
        .map(|t| t.map(|i| i + off))
        .collect()
    } else {
        tris.iter().map(|t| t.map(|i| i + off)).collect()
    };
    let rest_volume = match kind {
        BodyKind::Solid => tets
            .iter()
            .map(|t| f64::from(six_volume_and_gradients(t.map(|i| positions[i as usize])).0) / 6.0)
            .sum(),
        BodyKind::Hollow => crate::geometry::measure::enclosed_volume(positions, &tris),
        BodyKind::Custom => 0.0,
    };
    if let (BodyKind::Hollow, Some(c)) = (kind, m.volume_compliance) {
        let mut used: Vec<u32> = tris.iter().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();
        let mut local = vec![u32::MAX; n];
        for (k, &i) in used.iter().enumerate() {
            local[i as usize] = k as u32;
        }
        let ltris: Vec<[u32; 3]> = tris.iter().map(|t| t.map(|i| local[i as usize])).collect();
        let gnodes: Vec<u32> = used.iter().map(|&i| i + off).collect();
        let s = 6.0 * rest_volume as f32;
        el.surface_volumes.push(
            &gnodes,
            &ltris,
            s,
            m.pressure,
            6.0 * s * c,
            m.constraint_damping,
        );
    }
    Ok(Body {
        name: desc.name.clone(),
        kind,
        nodes: off..off + n as u32,
        local_to_world: Vec::new(),
        tets: global_tets,
        surface,
        rest_volume,
        material: *m,
        tissue: tissue.cloned(),
    })
}
