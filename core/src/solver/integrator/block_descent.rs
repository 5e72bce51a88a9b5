//! Vertex block descent ([`crate::SpringMode::Vbd`]): implicit Euler on the springs,
//! their dashpots, the Maxwell branches and the tet volumes, solved node by node.
//!
//! # The problem each substep solves
//! Backward Euler over a substep of length `h` makes the end positions `x` the
//! minimiser of
//!
//! ```text
//! G(x) = Σ_i m_i/(2h²) |x_i − y_i|²  +  Σ_springs E_s(x)  +  Σ_tets E_t(x)  +  D(x)
//! y_i  = x_i⁰ + h v_i⁰/(1 + h w_i b0_i) + h² (g + w_i f_ext,i)     (the prediction)
//! ```
//!
//! with `E_s = ψ(l − l0)` the spring law's energy (`ψ' = f_el`, cubic then linear,
//! see docs/model.md), a Maxwell branch as the spring `½ k̂ (l − l0 − q)²` that
//! backward Euler makes of it (`k̂ = k_m η / (η + h k_m)`, the internal extension `q`
//! relaxed once per substep from its start, as in
//! [`crate::constraints::spring_constraint::relax_maxwell`]), `E_t = C²/(2α)` with
//! `C = 6V − 6V0` and `α = 36 V0 / κ` the tet's volume energy (a hard tet, `α = 0`,
//! gets `α` at 10⁻⁴ of the stiffness its corners' inertia sets, see
//! [`HARD_TET_SHARE`]), and `D` the dissipation of the dashpots: a spring dashpot
//! adds the force `b1 (n · (Δx_j − Δx_i))/h` along the spring's direction `n`, a tet's
//! XPBD damping `β` the force `−β (∇C · Δx)/h ∇C` (`Δx = x − x⁰`, the motion over the
//! substep). The node damping `b0` is in the prediction, as in every mode.
//!
//! # How it is solved (Chen, Liu, Yang & Yuksel, SIGGRAPH 2024)
//! The nodes are coloured so that no two nodes of a colour share a spring or a tet.
//! A sweep visits the colours in order; every node of a colour takes one Newton step
//! on `G` as a function of its own position, the others held:
//!
//! ```text
//! H_i Δ = −∇_i G,     x_i ← x_i + Δ
//! ∇_i G = m_i/h² (x_i − y_i) − Σ_s f_s n_s + Σ_t (C/α + β Ċ) ∇_i C
//! H_i   = m_i/h² I + Σ_s [ k_s n nᵀ + max(f_s / l, 0) (I − n nᵀ) ] + Σ_t (1/α + β/h) ∇_i C ∇_i Cᵀ
//! ```
//!
//! where `f_s` is the spring's tension (law, Maxwell branch and dashpot), `k_s` its
//! slope (the law's `f_el'`, `k̂`, `b1/h`) and `Ċ h = Σ_k ∇_k C · Δx_k`. The volume
//! `C` is linear in each corner on its own, so its block is exact; a spring's
//! transverse term is dropped under compression (it would make `H_i` indefinite), so
//! every `H_i` is positive definite (the inertia term alone is) and each step lowers
//! `G` along its own block to second order. The nodes of a colour touch no common
//! element, so they are computed side by side (on the rayon pool for colours of at
//! least [`PARALLEL_COLOUR`] nodes) from the same positions and written after: the
//! result is the same on any number of threads.
//!
//! The starting guess is the motion without the substep's accelerations,
//! `x⁰ + h v⁰/(1 + h w b0)`: at rest it is the rest state itself, so a body at
//! equilibrium is a fixed point of the sweeps whatever their number (a prediction
//! with gravity in it would leave a sag the sweeps never finish removing).
//!
//! # Contacts and attachments
//! The frame's contact candidates whose nodes all lie in the island, and its active
//! attachments, are also energies of the node steps: a penetrating pair with gap
//! `g < 0` (the projection's geometry: the nearest point of the triangle, a centre
//! that passed through the face counted on its starting side) adds `½ k g²` with
//! `k = s / (h² Σ_j w_j |∇_j g|²)`, an attachment `½ k |x − t|²` with `k = s m/h²`
//! (both capped by `1/α` of a compliant contact or attachment), `s` =
//! [`CONTACT_SHARE`]. Without them the node steps, which then do not see the
//! contacts, pull the nodes the projection pushed out back in at every sweep, and
//! a grasped gallbladder crumples (STABILITY.md, finding 11). Pairs across islands
//! stay projections only. Friction stays in the projection.
//!
//! Everything else stays a projection after each sweep, as in the other modes: the
//! strain limits, the surface volumes, planes, contacts and attachments again (so
//! they are held exactly, not only to the penalty's share), and the repair of
//! inverted tets ([`crate::constraints::TetVolumes::repair`]). The tets' own XPBD
//! projection is skipped (their energy is here).

use crate::constraints::{six_volume_and_gradients, TetVolumes};
use crate::solver::island::Island;
use crate::solver::step::Frame;
use crate::solver::system::System;
use crate::solver::views::Views;
use glam::{Mat3, Vec3};

/// Colours with at least this many nodes are computed on the rayon pool.
pub const PARALLEL_COLOUR: usize = 1024;

/// A hard tet (`α = 0`) is given the compliance at which its stiffness along its
/// volume gradient is `1 / HARD_TET_SHARE` times the inertia `m/h²` of its lightest
/// movable corner (gradients taken at the first substep of each new `h`): stiff
/// enough to hold the volume to about that share of what the inertia
/// alone would let it move, soft enough for the node steps to stay well conditioned.
pub const HARD_TET_SHARE: f32 = 1e-4;

/// The stiffness of the contact and attachment energies in units of the inertia they
/// act against: a contact's penalty is `CONTACT_SHARE / (h² Σ w_j |∇_j g|²)` (a joint
/// step of the pair's nodes alone would close `CONTACT_SHARE / (1 + CONTACT_SHARE)`
/// of the gap), a hard attachment's `CONTACT_SHARE m/h²`; the projections after the
/// sweep close the rest. How the default scene fares with it, against projections
/// only, over fourteen settings: STABILITY.md, finding 11.
pub const CONTACT_SHARE: f32 = 4.0;

/// One spring as one of its nodes sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NodeSpring {
    /// The other node.
    pub other: u32,
    /// The spring's index.
    pub spring: u32,
    /// Rest length (m).
    pub rest: f32,
    /// Cubic coefficient `k1` (N/m³).
    pub k1: f32,
    /// Linear stiffness `k2` (N/m).
    pub k2: f32,
    /// Where the law turns linear, `e* = √(k2 / 3 k1)` (m; 0 for a linear law,
    /// infinite for a purely cubic one).
    pub e_star: f32,
    /// Dashpot `b1` (N·s/m).
    pub b1: f32,
}

impl NodeSpring {
    /// Spring `s` of `springs` as the node at its other end from `other` sees it.
    #[must_use]
    pub fn of(springs: &crate::data::Springs, s: usize, other: u32) -> Self {
        let (k1, k2) = (springs.k1[s], springs.k2[s]);
        let e_star = if k1 <= 0.0 {
            0.0
        } else if k2 <= 0.0 {
            f32::INFINITY
        } else {
            (k2 / (3.0 * k1)).sqrt()
        };
        NodeSpring {
            other,
            spring: s as u32,
            rest: springs.rest_lengths[s],
            k1,
            k2,
            e_star,
            b1: springs.b1[s],
        }
    }
}

/// One tet as one of its corners sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NodeTet {
    /// The tet's index.
    pub tet: u32,
    /// Its other three corners, in the order that makes `(node, p1, p2, p3)` an even
    /// permutation of the tet's own: then `6V = ((x3 − x1) × (x2 − x1)) · (x − x1)`
    /// and the node's gradient of `6V` is `(x3 − x1) × (x2 − x1)`.
    pub others: [u32; 3],
    /// Rest value `6 V0` (m³).
    pub rest_6v: f32,
    /// `1/α` of the energy (J/m⁶; see [`BlockDescent::alpha`]), 0 until set.
    pub inv_alpha: f32,
    /// XPBD damping `β` (J·s/m⁶).
    pub beta: f32,
}

/// One island's block-descent structures (made on the first step in the mode).
#[derive(Clone, Debug, Default)]
pub struct BlockDescent {
    /// Whether the structures below are made.
    pub built: bool,
    /// The island's nodes, colour by colour, by index within a colour.
    pub order: Vec<u32>,
    /// Colour `c` is `order[colours[c] .. colours[c + 1]]`.
    pub colours: Vec<u32>,
    /// Each node's springs, by the node's slot `k` in [`Self::order`] (so that a
    /// colour's nodes read their elements in one forward stream): those of node
    /// `order[k]` are `node_springs[spring_start[k] .. spring_start[k + 1]]`.
    pub spring_start: Vec<u32>,
    /// The springs of each node, grouped by node, with the spring's constants copied
    /// in (so that a node's springs are read in one stream).
    pub node_springs: Vec<NodeSpring>,
    /// Each node's tets, as `spring_start`.
    pub tet_start: Vec<u32>,
    /// The tets of each node, grouped by slot, with the tet's constants copied in.
    pub node_tets: Vec<NodeTet>,
    /// Per spring, the Maxwell branch's stiffness under backward Euler this substep,
    /// `k̂ = k_m η / (η + h k_m)` (N/m; 0 without a branch).
    pub maxwell_k: Vec<f32>,
    /// Per tet, the compliance the energy uses (m⁶/J; the tet's own, or for a hard tet
    /// the one [`HARD_TET_SHARE`] gives).
    pub alpha: Vec<f32>,
    /// The substep length `alpha` was made for (hard tets depend on it).
    pub alpha_for: f32,
    /// Scratch: the steps of one colour's nodes.
    pub steps: Vec<Vec3>,
    /// Each node's slot in [`Self::order`].
    pub slot_of: Vec<u32>,
    /// Each slot's contacts this frame, as `spring_start`: those of slot `k` are
    /// `node_contacts[contact_start[k] .. contact_start[k + 1]]` (empty until a frame
    /// has contact candidates inside the island).
    pub contact_start: Vec<u32>,
    /// The contacts of each node, grouped by slot (see [`NodeContact`]).
    pub node_contacts: Vec<NodeContact>,
    /// The contacts' stiffness limit `1/compliance` (N/m; infinite for hard
    /// contacts).
    pub contact_cap: f32,
    /// Each slot's active attachments this frame, as `spring_start` (empty when the
    /// island has none).
    pub attach_start: Vec<u32>,
    /// The attachments of each node, grouped by slot (see [`NodeAttachment`]).
    pub node_attachments: Vec<NodeAttachment>,
}

/// An active attachment of a node to a target point, as its node sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NodeAttachment {
    /// The attachment's index in the world's attachments.
    pub attachment: u32,
    /// Its target this substep (m).
    pub target: Vec3,
    /// Its stiffness limit `1/α` (N/m; infinite for a hard attachment).
    pub cap: f32,
}

/// One contact candidate as one of its nodes sees it (local node indices): the gap
/// `g = n · (x_p − q) − r` between a sphere's centre `x_p` and the nearest point `q`
/// of the other sphere's centre (`tri` false: `q = x_{o[0]}`) or of the triangle
/// `o` (`q = Σ b_j x_{o[j]}`), `r` the two radii (or radius and thickness).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NodeContact {
    /// The sphere's node.
    pub p: u32,
    /// The other sphere's node (three times), or the triangle's corners.
    pub o: [u32; 3],
    /// Against a triangle.
    pub tri: bool,
    /// Which of the pair's nodes this entry is for: 0 the sphere `p`, `1 + j` the
    /// other's node `o[j]`.
    pub role: u8,
    /// Reach `r` (m).
    pub reach: f32,
}

impl BlockDescent {
    /// Forget the structures (the island's elements changed).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Make the colouring and the adjacency for an island of `n` nodes.
    pub fn build(&mut self, springs: &crate::data::Springs, tv: &TetVolumes, n: usize) {
        let tets = &tv.tets;
        let (a, b) = (&springs.a, &springs.b);
        // Per-node adjacency (CSR), springs and tets.
        let mut count = vec![0u32; n + 1];
        for (&i, &j) in a.iter().zip(b) {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        prefix(&mut count);
        let mut fill = count.clone();
        let mut node_springs = vec![NodeSpring::default(); count[n] as usize];
        for (s, (&i, &j)) in a.iter().zip(b).enumerate() {
            for (k, other) in [(i, j), (j, i)] {
                let at = &mut fill[k as usize];
                node_springs[*at as usize] = NodeSpring::of(springs, s, other);
                *at += 1;
            }
        }
        let mut tcount = vec![0u32; n + 1];
        for t in tets {
            for &k in t {
                tcount[k as usize + 1] += 1;
            }
        }
        prefix(&mut tcount);
        let mut tfill = tcount.clone();
        let mut node_tets = vec![NodeTet::default(); tcount[n] as usize];
        // Even permutations of (0, 1, 2, 3) that put corner c first.
        const EVEN: [[usize; 4]; 4] = [[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]];
        for (t, tet) in tets.iter().enumerate() {
            for (c, &k) in tet.iter().enumerate() {
                let at = &mut tfill[k as usize];
                let o = EVEN[c];
                node_tets[*at as usize] = NodeTet {
                    tet: t as u32,
                    others: [tet[o[1]], tet[o[2]], tet[o[3]]],
                    rest_6v: tv.rest_6v[t],
                    inv_alpha: 0.0,
                    beta: tv.dampings[t],
                };
                *at += 1;
            }
        }
        // Greedy colouring in node order: each node the lowest colour none of its
        // earlier neighbours took.
        let mut colour = vec![u32::MAX; n];
        let mut seen = Vec::<u32>::new(); // seen[c] == i + 1: colour c taken near i
        let mut colours_used = 0u32;
        for i in 0..n {
            seen.resize(colours_used as usize + 1, 0);
            let mut mark = |k: u32| {
                let c = colour[k as usize];
                if c != u32::MAX {
                    seen[c as usize] = i as u32 + 1;
                }
            };
            for s in &node_springs[count[i] as usize..count[i + 1] as usize] {
                mark(s.other);
            }
            for r in &node_tets[tcount[i] as usize..tcount[i + 1] as usize] {
                for &k in &r.others {
                    mark(k);
                }
            }
            let c = (0..)
                .find(|&c| seen[c as usize] != i as u32 + 1)
                .unwrap_or(0);
            colour[i] = c;
            colours_used = colours_used.max(c + 1);
        }
        let mut starts = vec![0u32; colours_used as usize + 1];
        for &c in &colour {
            starts[c as usize + 1] += 1;
        }
        prefix(&mut starts);
        let mut at = starts.clone();
        let mut order = vec![0u32; n];
        for (i, &c) in colour.iter().enumerate() {
            order[at[c as usize] as usize] = i as u32;
            at[c as usize] += 1;
        }
        // The adjacency again, in slot order.
        let regroup = |start: &[u32]| {
            let mut by_slot = vec![0u32; n + 1];
            for (k, &i) in order.iter().enumerate() {
                let i = i as usize;
                by_slot[k + 1] = by_slot[k] + start[i + 1] - start[i];
            }
            by_slot
        };
        let (spring_start, tet_start) = (regroup(&count), regroup(&tcount));
        let mut springs_by_slot = Vec::with_capacity(node_springs.len());
        let mut tets_by_slot = Vec::with_capacity(node_tets.len());
        for &i in &order {
            let i = i as usize;
            springs_by_slot
                .extend_from_slice(&node_springs[count[i] as usize..count[i + 1] as usize]);
            tets_by_slot.extend_from_slice(&node_tets[tcount[i] as usize..tcount[i + 1] as usize]);
        }
        let mut slot_of = vec![0u32; n];
        for (k, &i) in order.iter().enumerate() {
            slot_of[i as usize] = k as u32;
        }
        *self = Self {
            built: true,
            slot_of,
            contact_start: Vec::new(),
            node_contacts: Vec::new(),
            contact_cap: f32::INFINITY,
            attach_start: Vec::new(),
            node_attachments: Vec::new(),
            order,
            colours: starts,
            spring_start,
            node_springs: springs_by_slot,
            tet_start,
            node_tets: tets_by_slot,
            maxwell_k: vec![0.0; a.len()],
            alpha: Vec::new(),
            alpha_for: 0.0,
            steps: Vec::new(),
        };
    }

    /// Number of colours.
    #[must_use]
    pub fn colour_count(&self) -> usize {
        self.colours.len().saturating_sub(1)
    }
}

fn prefix(v: &mut [u32]) {
    for k in 1..v.len() {
        v[k] += v[k - 1];
    }
}

/// Build each island's structures the first time they are needed; hand each island
/// the frame's contact candidates that lie inside it (see [`NodeContact`]).
pub(super) fn prepare(sys: &mut System) {
    for isl in &mut sys.islands {
        if !isl.block_descent.built {
            let n = isl.len as usize;
            isl.block_descent.build(&isl.springs, &isl.tet_volumes, n);
        }
    }
    gather_contacts(sys);
    gather_attachments(sys);
}

/// Per slot of each island, the active attachments of its nodes.
fn gather_attachments(sys: &mut System) {
    for isl in &mut sys.islands {
        isl.block_descent.attach_start.clear();
        isl.block_descent.node_attachments.clear();
    }
    let a = &sys.attachments;
    if a.is_empty() {
        return;
    }
    let islands = &mut sys.islands;
    let mut by_island: Vec<Vec<(u32, NodeAttachment)>> = vec![Vec::new(); islands.len()];
    for k in 0..a.len() {
        if !a.active[k] {
            continue;
        }
        let g = a.nodes[k];
        let q = islands.partition_point(|i| i.first + i.len <= g);
        if q >= islands.len() {
            continue;
        }
        let alpha = a.compliances[k];
        by_island[q].push((
            g - islands[q].first,
            NodeAttachment {
                attachment: k as u32,
                target: a.substep_targets[k],
                cap: if alpha > 0.0 {
                    1.0 / alpha
                } else {
                    f32::INFINITY
                },
            },
        ));
    }
    for (isl, list) in islands.iter_mut().zip(by_island) {
        let bd = &mut isl.block_descent;
        if list.is_empty() || !bd.built {
            continue;
        }
        let (start, items) = by_slot(&bd.slot_of, list);
        bd.attach_start = start;
        bd.node_attachments = items;
    }
}

/// `(node, item)` pairs grouped by the node's slot: the CSR starts and the items.
fn by_slot<T: Copy + Default>(slot_of: &[u32], list: Vec<(u32, T)>) -> (Vec<u32>, Vec<T>) {
    let n = slot_of.len();
    let mut start = vec![0u32; n + 1];
    for (i, _) in &list {
        start[slot_of[*i as usize] as usize + 1] += 1;
    }
    prefix(&mut start);
    let mut fill = start.clone();
    let mut items = vec![T::default(); list.len()];
    for (i, e) in list {
        let at = &mut fill[slot_of[i as usize] as usize];
        items[*at as usize] = e;
        *at += 1;
    }
    (start, items)
}

/// After the targets moved to substep's: the attachments' targets copied in.
pub(super) fn targets(sys: &mut System) {
    let a = &sys.attachments;
    for isl in &mut sys.islands {
        for e in &mut isl.block_descent.node_attachments {
            e.target = a.substep_targets[e.attachment as usize];
        }
    }
}

/// The contact candidates whose nodes all lie in one island, per node slot of that
/// island. Pairs across islands stay projections only (their nodes are on other
/// threads' slices during the sweep).
fn gather_contacts(sys: &mut System) {
    for isl in &mut sys.islands {
        let bd = &mut isl.block_descent;
        bd.contact_start.clear();
        bd.node_contacts.clear();
    }
    let c = &mut sys.contacts;
    if c.is_empty() {
        return;
    }
    if !c.prepared.valid {
        c.prepare(&sys.colliders, sys.nodes.len());
    }
    let cap = if c.compliance > 0.0 {
        1.0 / c.compliance
    } else {
        f32::INFINITY
    };
    let pp = &c.prepared;
    let islands = &mut sys.islands;
    // Island of a world node: the islands are sorted, contiguous ranges.
    let island_of = |g: u32| islands.partition_point(|i| i.first + i.len <= g);
    let mut by_island: Vec<Vec<(u32, NodeContact)>> = vec![Vec::new(); islands.len()];
    for (k, (&p, o)) in pp.p.iter().zip(&pp.other).enumerate() {
        let tri = k >= pp.sphere_pairs;
        let q = island_of(p);
        if q >= islands.len() || o.iter().any(|&g| island_of(g) != q) {
            continue;
        }
        let first = islands[q].first;
        let e = NodeContact {
            p: p - first,
            o: o.map(|g| g - first),
            tri,
            role: 0,
            reach: pp.reach[k],
        };
        let list = &mut by_island[q];
        list.push((e.p, e));
        let corners = if tri { 3 } else { 1 };
        for j in 0..corners {
            list.push((
                e.o[j],
                NodeContact {
                    role: 1 + j as u8,
                    ..e
                },
            ));
        }
    }
    for (isl, list) in islands.iter_mut().zip(by_island) {
        let bd = &mut isl.block_descent;
        if list.is_empty() || !bd.built {
            continue;
        }
        bd.contact_cap = cap;
        let (start, items) = by_slot(&bd.slot_of, list);
        bd.node_contacts = items;
        bd.contact_start = start;
    }
}

/// The substep's forces: the external ones only (the prediction is the inertial
/// target `y`); the Maxwell branches relaxed to the starting extensions and their
/// backward-Euler stiffnesses set; the hard tets' compliances for this `h`.
pub(super) fn forces(fr: &Frame, isl: &mut Island, vw: &mut Views<'_>) {
    let dt = fr.dt;
    let f = bytemuck::cast_slice_mut::<Vec3, f32>(vw.f);
    if fr.plan.external_forces && !vw.ext.is_empty() {
        f.copy_from_slice(bytemuck::cast_slice(vw.ext));
    } else {
        f.fill(0.0);
    }
    let bd = &mut isl.block_descent;
    if isl.plan.maxwell {
        let sp = &mut isl.springs;
        crate::constraints::spring_constraint::relax_maxwell(sp, vw.x, dt);
        for (k, (&km, &eta)) in bd
            .maxwell_k
            .iter_mut()
            .zip(sp.maxwell_stiffness.iter().zip(&sp.maxwell_viscosity))
        {
            *k = if km > 0.0 && eta > 0.0 {
                km * eta / (eta + dt * km)
            } else {
                0.0
            };
        }
    }
    let tv = &isl.tet_volumes;
    if bd.alpha.len() != tv.len() || bd.alpha_for != dt {
        bd.alpha.clear();
        for (t, tet) in tv.tets.iter().enumerate() {
            let a = tv.compliances[t];
            if a > 0.0 {
                bd.alpha.push(a);
                continue;
            }
            // Hard: stiffness (1/α)|∇C|² = (m/h²) / share, at the shape it has when
            // this is made (the first substep at this `h`).
            let p = tet.map(|k| vw.x[k as usize]);
            let (_, g) = six_volume_and_gradients(p);
            let mut soft = f32::INFINITY;
            for (c, &k) in tet.iter().enumerate() {
                let m = vw.m[k as usize];
                let g2 = g[c].length_squared();
                if vw.w[k as usize] > 0.0 && g2 > 0.0 {
                    soft = soft.min(HARD_TET_SHARE * dt * dt * g2 / m);
                }
            }
            bd.alpha.push(if soft.is_finite() { soft } else { 0.0 });
        }
        bd.alpha_for = dt;
        for r in &mut bd.node_tets {
            let a = bd.alpha[r.tet as usize];
            r.inv_alpha = if a > 0.0 { 1.0 / a } else { 0.0 };
        }
    }
}

/// At the first sweep: the starting guess (see the module docs),
/// `x = y − h² (g + w f_ext)` on movable nodes.
pub(super) fn reset(fr: &Frame, vw: &mut Views<'_>) {
    let h2 = fr.dt * fr.dt;
    let f = bytemuck::cast_slice::<Vec3, f32>(vw.f);
    let x = bytemuck::cast_slice_mut::<Vec3, f32>(vw.x);
    for (k, xk) in x.iter_mut().enumerate() {
        *xk -= h2 * (vw.g3[k] + vw.w3[k] * f[k]);
    }
}

/// What one node's step reads (and [`super::newton`]'s iterations).
pub(super) struct Ctx<'a> {
    pub(super) isl: &'a Island,
    pub(super) x0: &'a [Vec3],
    pub(super) y: &'a [Vec3],
    pub(super) m: &'a [f32],
    pub(super) w: &'a [f32],
    pub(super) inv_h: f32,
    pub(super) inv_h2: f32,
}

impl<'a> Ctx<'a> {
    /// The island's context for substeps of length `dt`: the substep's start
    /// positions and prediction, the node masses and inverse masses.
    pub(super) fn new(
        isl: &'a Island,
        [x0, y]: [&'a [Vec3]; 2],
        [m, w]: [&'a [f32]; 2],
        dt: f32,
    ) -> Self {
        Ctx {
            isl,
            x0,
            y,
            m,
            w,
            inv_h: 1.0 / dt,
            inv_h2: 1.0 / (dt * dt),
        }
    }
}

/// The law's tension and slope at extension `e` (see [`NodeSpring::e_star`]).
#[inline]
pub(super) fn law(e: f32, s: &NodeSpring) -> (f32, f32) {
    if s.k1 <= 0.0 {
        return (s.k2 * e, s.k2);
    }
    let a = e.abs();
    if a <= s.e_star {
        (s.k1 * e * e * e, 3.0 * s.k1 * e * e)
    } else {
        let es = s.e_star;
        ((s.k1 * es * es * es + s.k2 * (a - es)).copysign(e), s.k2)
    }
}

#[inline]
fn outer(a: Vec3, b: Vec3) -> Mat3 {
    Mat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// The Newton step of node `i`, in slot `slot` of the colouring's order (see the
/// module docs), from positions `x`, and whether one of its tets is inverted or
/// flat (`6V ≤ 0`).
#[inline]
fn node_step(c: &Ctx<'_>, x: &[Vec3], i: usize, slot: usize) -> (Vec3, bool) {
    let isl = c.isl;
    let bd = &isl.block_descent;
    let sp = &isl.springs;
    let xi = x[i];
    let dxi = xi - c.x0[i];
    let inertia = c.m[i] * c.inv_h2;
    let mut grad = inertia * (xi - c.y[i]);
    let mut hess = Mat3::from_diagonal(Vec3::splat(inertia));
    let damped = isl.plan.dashpots;
    let maxwell = isl.plan.maxwell;
    let springs = bd.spring_start[slot] as usize..bd.spring_start[slot + 1] as usize;
    for s in &bd.node_springs[springs] {
        let j = s.other as usize;
        let d = x[j] - xi;
        let l = d.length();
        if l <= f32::MIN_POSITIVE {
            continue;
        }
        let n = d / l;
        let e = l - s.rest;
        let (mut f, mut k) = law(e, s);
        if maxwell {
            let q = s.spring as usize;
            let km = bd.maxwell_k[q];
            f += km * (e - sp.maxwell_state[q]);
            k += km;
        }
        let transverse = (f / l).max(0.0);
        if damped {
            let b1 = s.b1 * c.inv_h;
            f += b1 * n.dot((x[j] - c.x0[j]) - dxi);
            k += b1;
        }
        grad -= f * n;
        hess += outer(n, n * (k - transverse)) + Mat3::from_diagonal(Vec3::splat(transverse));
    }
    let tv = &isl.tet_volumes;
    let mut inverted = false;
    for r in &bd.node_tets[bd.tet_start[slot] as usize..bd.tet_start[slot + 1] as usize] {
        let inv_a = r.inv_alpha;
        if inv_a <= 0.0 {
            continue;
        }
        let [p1, p2, p3] = r.others;
        let (x1, x2, x3) = (x[p1 as usize], x[p2 as usize], x[p3 as usize]);
        let gc = (x3 - x1).cross(x2 - x1);
        let v6 = gc.dot(xi - x1);
        inverted |= v6 <= 0.0;
        let mut force = (v6 - r.rest_6v) * inv_a;
        let mut stiff = inv_a;
        if r.beta > 0.0 {
            // Ċ h = Σ_k ∇_k C · Δx_k over the four corners.
            let ids = tv.tets[r.tet as usize];
            let (_, g) = six_volume_and_gradients(ids.map(|k| x[k as usize]));
            let mut rate = 0.0;
            for k in 0..4 {
                let q = ids[k] as usize;
                rate += g[k].dot(x[q] - c.x0[q]);
            }
            force += r.beta * c.inv_h * rate;
            stiff += r.beta * c.inv_h;
        }
        grad += force * gc;
        hess += outer(gc, gc * stiff);
    }
    let contacts = bd.contact_start.get(slot..slot + 2);
    if let Some(&[lo, hi]) = contacts {
        for e in &bd.node_contacts[lo as usize..hi as usize] {
            if let Some((g, gi, k)) = contact_term(c, bd.contact_cap, x, e) {
                grad += (k * g) * gi;
                hess += outer(gi, gi * k);
            }
        }
    }
    if let Some(&[lo, hi]) = bd.attach_start.get(slot..slot + 2) {
        for e in &bd.node_attachments[lo as usize..hi as usize] {
            let k = (CONTACT_SHARE * inertia).min(e.cap);
            grad += k * (xi - e.target);
            hess += Mat3::from_diagonal(Vec3::splat(k));
        }
    }
    let det = hess.determinant();
    if !(det.is_finite() && det > 0.0) {
        return (Vec3::ZERO, inverted);
    }
    let step = -(hess.inverse() * grad);
    if step.is_finite() {
        (step, inverted)
    } else {
        (Vec3::ZERO, inverted)
    }
}

/// A penetrating contact's gap `g < 0`, its gradient for the entry's node and the
/// penalty stiffness `k` of its energy `½ k g²`, at positions `x`; `None` where
/// the pair does not touch. The geometry is the projection's (the nearest point of
/// the triangle, a centre that passed through the face counted on the side it came
/// from at the substep's start); `k = CONTACT_SHARE / (h² Σ w_j |∇_j g|²)`, the
/// stiffness at which a step of all the pair's nodes together would close
/// [`CONTACT_SHARE`] of the gap with no other force, capped by the contacts'
/// `1/compliance`.
#[inline]
pub(super) fn contact_term(
    c: &Ctx<'_>,
    cap: f32,
    x: &[Vec3],
    e: &NodeContact,
) -> Option<(f32, Vec3, f32)> {
    let (p, w) = (e.p as usize, c.w);
    let xp = x[p];
    // `n` the unit direction the gap grows along, `s` the signed distance.
    let (bw, n, s, wsum) = if e.tri {
        let [a, b, cc] = e.o.map(|k| x[k as usize]);
        let bw = viscera_simd::contacts::closest_weights_scalar(
            xp.to_array(),
            a.to_array(),
            b.to_array(),
            cc.to_array(),
        );
        let d = xp - (a * bw[0] + b * bw[1] + cc * bw[2]);
        let face = (b - a).cross(cc - a);
        let [a0, b0, c0] = e.o.map(|k| c.x0[k as usize]);
        let start = if (c.x0[p] - a0).dot((b0 - a0).cross(c0 - a0)) >= 0.0 {
            1.0
        } else {
            -1.0
        };
        let now = if d.dot(face) >= 0.0 { 1.0 } else { -1.0 };
        let inside = bw.iter().all(|&v| v > 0.0);
        let sign = if inside && now * start < 0.0 {
            -1.0
        } else {
            1.0
        };
        let l = d.length();
        let (n, s) = if l <= 1e-9 {
            let fl = face.length();
            if fl <= 0.0 {
                return None;
            }
            (face * (start / fl), sign * l)
        } else {
            (d * (sign / l), sign * l)
        };
        let wsum = w[p]
            + (0..3)
                .map(|j| bw[j] * bw[j] * w[e.o[j] as usize])
                .sum::<f32>();
        (bw, n, s, wsum)
    } else {
        let o = e.o[0] as usize;
        let d = xp - x[o];
        let l = d.length();
        if l <= f32::MIN_POSITIVE {
            return None;
        }
        ([1.0, 0.0, 0.0], d / l, l, w[p] + w[o])
    };
    let g = s - e.reach;
    if g >= 0.0 || wsum <= 0.0 {
        return None;
    }
    let gi = if e.role == 0 {
        n
    } else {
        -bw[e.role as usize - 1] * n
    };
    let k = (CONTACT_SHARE * c.inv_h2 / wsum).min(cap);
    Some((g, gi, k))
}

/// One sweep over the island's colours, then the repair of inverted tets (where a
/// tet was seen inverted or flat in the sweep, or some tet is under repair).
pub(super) fn project(fr: &Frame, isl: &mut Island, vw: &mut Views<'_>) {
    let mut steps = std::mem::take(&mut isl.block_descent.steps);
    let mut inverted = false;
    {
        let c = Ctx::new(isl, [vw.xp, vw.pred], [vw.m, vw.w], fr.dt);
        let bd = &isl.block_descent;
        let w = vw.w;
        for col in bd.colours.windows(2) {
            let nodes = &bd.order[col[0] as usize..col[1] as usize];
            steps.clear();
            steps.resize(nodes.len(), Vec3::ZERO);
            let x: &[Vec3] = vw.x;
            let first = col[0] as usize;
            let chunk = |d: &mut [Vec3], n: &[u32], from: usize| {
                let mut inv = false;
                for (k, (d, &i)) in d.iter_mut().zip(n).enumerate() {
                    let i = i as usize;
                    if w[i] > 0.0 {
                        let (step, bad) = node_step(&c, x, i, from + k);
                        *d = step;
                        inv |= bad;
                    }
                }
                inv
            };
            const CHUNK: usize = 256;
            inverted |= if nodes.len() >= PARALLEL_COLOUR {
                use rayon::prelude::*;
                steps
                    .par_chunks_mut(CHUNK)
                    .zip(nodes.par_chunks(CHUNK))
                    .enumerate()
                    .map(|(q, (d, n))| chunk(d, n, first + q * CHUNK))
                    .reduce(|| false, |a, b| a || b)
            } else {
                chunk(&mut steps, nodes, first)
            };
            for (d, &i) in steps.iter().zip(nodes) {
                vw.x[i as usize] += *d;
            }
        }
    }
    isl.block_descent.steps = steps;
    let tv = &isl.tet_volumes;
    if isl.plan.tet_volumes && (inverted || tv.repairing.iter().any(|&r| r)) {
        isl.tet_volumes.repair(vw.x, vw.xp, vw.w);
    }
}

/// The internal forces the energies hold, at positions `x` (the island's slice):
/// the springs' law, dashpots and Maxwell branches as in the explicit mode, and the
/// tets' volume forces `−(C/α) ∇C`.
pub(super) fn internal_forces(isl: &Island, x: &[Vec3], v: &[Vec3], o: &mut [Vec3]) {
    super::explicit::internal_forces(isl, x, v, o);
    let tv = &isl.tet_volumes;
    let alpha = &isl.block_descent.alpha;
    for (t, ids) in tv.tets.iter().enumerate() {
        let a = alpha.get(t).copied().unwrap_or(tv.compliances[t]);
        if a <= 0.0 {
            continue;
        }
        let (v6, g) = six_volume_and_gradients(ids.map(|k| x[k as usize]));
        let s = (v6 - tv.rest_6v[t]) / a;
        for k in 0..4 {
            o[ids[k] as usize] -= s * g[k];
        }
    }
}
