//! Fault containment: a cheap check of every island after each frame, and the
//! restoring of an island that failed it.
//!
//! A scene built from valid parameters can still be driven into a state the explicit
//! parts of the step cannot follow: a load of 1e30 N, a tool yanked across an organ
//! far faster than its substeps resolve, springs far past their stability bound. Such
//! a state grows without bound within a few frames and turns into `inf` and `NaN`.
//! Because islands share nothing but the coupling phase, the damage can be held to
//! the island where it starts.
//!
//! # The check
//! After a frame, every awake island's movable nodes are scanned once: a position or
//! velocity that is not finite, or a speed above the world's bound, fails the island.
//! The bound is derived from the scene when it is built: [`SCENE_SIZES_PER_FRAME`]
//! times the diagonal of the rest positions' bounding box per frame (for the default
//! scene, 0.3 m at 60 frames per second: about 1800 m/s), or what
//! [`crate::World::set_fault_speed`] sets. A node that crosses the whole scene a
//! hundred times in one frame is not tissue being handled. The bound is that loose
//! because a node's velocity is its last substep's displacement over the substep: hard
//! constraints (classic PBD) can kick a light node at well over ten scene sizes per
//! frame for one substep while the frame's positions stay sane; a runaway grows
//! geometrically and passes any such bound within a few frames anyway. The scan reads each node's
//! position and velocity once, and the copy kept for the restore is three arrays
//! of node vectors: both linear in the node count and small beside a frame's
//! substeps.
//!
//! # The restore
//! Before each frame the world keeps a copy of the state a frame starts from: node
//! positions, previous positions and velocities, and the Maxwell branches' internal
//! extensions. An island that fails the check gets all of that back for its own
//! nodes and springs, and its multipliers are cleared: the recorded impulses (so the
//! forces it reports are zero for that frame, not garbage), the dashpot solve's warm
//! start, its constraints' multipliers. The other islands keep the frame they
//! computed. The event is reported ([`Fault`]): which island, which frame, which
//! node and what was seen. An island driven the same way keeps failing and being
//! restored: it holds its last good state and the caller is told every frame,
//! which is what lets a simulator recover (remove the load, slow the tool) rather
//! than crash.
//!
//! # Volumes that run away
//! A body can go wrong without speed or energy showing it: a hollow organ crumpled
//! or blown up by contacts the solve does not resolve keeps its nodes slow and its
//! energy fed by the tool. So the check also takes each closed surface's enclosed
//! volume over its target (pressure times rest volume) and the island's summed tet
//! volume over its rest volume (of the volumes stiffer than
//! [`VOLUME_GUARD_MIN_BULK`]); a ratio outside `1 ± VOLUME_BAND` (half to one and a
//! half) that is farther from 1 than at the frame's start fails the island
//! ([`FaultKind::VolumeRunaway`]). A body that starts outside the band (an inverted
//! one, say) is not held there as long as each frame brings it closer. The sums are
//! one pass over the triangles and the tets, taken again at the frame's start
//! positions only for a ratio outside the band.
//!
//! This check runs in block descent ([`crate::SpringMode::Vbd`]) only, the mode in
//! which grasped organs have been seen to crumple (STABILITY.md, finding 11). A body
//! can also leave the band by plain physics: a 2 cm box of 1 N/m springs pulled by
//! 100 N stretches to many times its volume, and the property tests draw such cases
//! in the explicit and constraint modes, where no crumpling has been seen and a
//! volume band would report loads, not faults. (The one collapse seen there, a
//! loaded liver that the tet repair pushed to 0.27 of its volume, was fixed at its
//! cause: the repair is suspended under loads, see
//! [`crate::constraints::TetVolumes::repair`].)
//!
//! Contacts couple islands; an island that exploded can have pushed a neighbour's
//! nodes within the same frame, and the neighbour then fails the check too and is
//! restored with it.
//!
//! # Runaways that stay finite
//! An instability need not reach the speed bound: a node ringing ever wider about
//! its anchor at a few m/s is as wrong as one at infinity. So an island that nothing
//! does work on is also watched for energy it makes itself. Its mechanical energy
//!
//! ```text
//! E = ½ Σ m v² + Σ U_law(e) + ½ Σ k_m (e − q)² + Σ C² / 2α  −  Σ (m g + F) · x
//! ```
//!
//! (kinetic; the springs' law integrated, `k1 e⁴/4` up to the knee `e*` and the
//! linear branch past it; the Maxwell branches; the compliant constraints, tet and
//! surface volumes, strain limits past their band and attachments, each `C²/2α`;
//! gravity and the constant loads as potentials) is taken in `f64` when its quiet
//! stretch begins, `E_ref`, and after every frame of it. With the springs in the
//! projection ([`crate::SpringMode::Constraint`]) each spring counts the smaller of its
//! law's (and Maxwell branch's) energy and its constraint's `α F_c² / 2`, with
//! `F_c = λ/Δt²` the force its multiplier exerted in the last substep. A converged
//! constraint has `C = −α F_c`, and the two agree; unconverged sweeps make them differ
//! either way. A chain of stiff spring constraints at one sweep hangs 23 times lower
//! than its static sag, and counted by its stretch alone the check rolled it back in
//! 598 of 600 frames; a multiplier caught mid-oscillation between sweeps can exert a
//! force its spring's stretch does not hold (counted by the force alone, a beam of
//! cubic spring constraints at four sweeps was rolled back in 53 of 60 frames). The
//! other constraints keep `C²/2α`: counted the same way, the smaller of the two let a
//! solid's tet volumes at one sweep drift 5 % unreported (property 4a on fresh seeds),
//! which their stretch catches. The island fails when
//!
//! ```text
//! E − E_ref > (G − 1) S + ½ Σ m v_f²,    S = max(E_ref − Φ_ref, max |Φ − Φ_ref|)
//! ```
//!
//! with `Φ` the potential of gravity and the loads, `S` the energy the island has had
//! to spend (what it held at the start, or what gravity and the loads have given it
//! since), `G` the growth factor ([`ENERGY_GROWTH`], or what
//! [`crate::World::set_energy_guard`] sets) and `v_f` = [`ENERGY_FLOOR_SPEED`] the
//! speed below which motion is `f32` noise, not a runaway. A stable island with
//! damping loses energy; undamped, symplectic Euler keeps a modified energy within a
//! factor `(1 + θ/2) / (1 − θ/2)` of `E` (`θ = ωΔt`), which the default `G = 10`
//! leaves room for up to `θ ≈ 1.6`; PBD's projections dissipate. A runaway multiplies
//! its energy frame after frame and passes any `G` within a few frames.
//!
//! An island's quiet stretch ends, and its `E_ref` is taken anew at the next frame,
//! whenever something may do work on it: a call that moves one of its kinematic
//! nodes or attachment targets, changes a load on it, sets positions, settings or a
//! plane, or moves a tool; a contact candidate pair of the frame (with another
//! island, a tool, or within the island); waking up;
//! tets under repair after an inversion (their repair moves nodes onto the rest
//! shape, work the energy above does not account for).
//! Islands that are driven are covered by the speed bound alone.

use super::System;
use crate::data::NodeId;
use glam::Vec3;

/// The default speed bound in scene diagonals per frame (see the module docs).
pub const SCENE_SIZES_PER_FRAME: f32 = 100.0;

/// The default energy-growth factor `G` of an island nothing does work on (see the
/// module docs).
pub const ENERGY_GROWTH: f32 = 10.0;

/// Speed (m/s) below which an island's motion is taken for rounding noise by the
/// energy check: its energy at this speed is added to the allowance.
pub const ENERGY_FLOOR_SPEED: f32 = 1e-3;

/// How far (as a share of the target) a closed surface's volume or an island's
/// summed tet volume may move before a move farther away counts as a runaway (see
/// [`FaultKind::VolumeRunaway`]). Tissue is nearly incompressible: no load a
/// simulator applies halves or doubles an organ's volume, while a crumpled or
/// ballooning body passes either within a few frames.
pub const VOLUME_BAND: f32 = 0.5;

/// The least bulk modulus (Pa) a volume must hold for [`FaultKind::VolumeRunaway`] to
/// watch it: a closed surface or tet of compliance `α` and rest volume `V0` holds
/// `κ = 36 V0 / α` (infinite for a hard one). Organ tissue is of 10 kPa and more; a
/// body far softer (the stress matrix's 1 Pa tissue) may lose or gain half its
/// volume under its own weight.
pub const VOLUME_GUARD_MIN_BULK: f32 = 1.0e3;

/// What the check saw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    /// A position that is not finite.
    NonFinitePosition,
    /// A velocity that is not finite.
    NonFiniteVelocity,
    /// A speed above the bound (m/s), with the bound.
    Runaway {
        /// The node's speed (m/s).
        speed: f32,
        /// The bound it passed (m/s).
        bound: f32,
    },
    /// A volume run away: the enclosed volume of a closed surface, or the summed
    /// volume of the island's tets, outside [`VOLUME_BAND`] of its target and farther
    /// from it than at the frame's start.
    VolumeRunaway {
        /// The volume over its target (the surface's pressure times its rest
        /// volume, or the tets' rest volume).
        ratio: f32,
        /// The ratio at the frame's start.
        before: f32,
    },
    /// Energy gained with nothing doing work on the island (J): what it gained since
    /// its quiet stretch began and what it was allowed.
    EnergyGrowth {
        /// `E − E_ref` (J).
        gained: f64,
        /// The allowance `(G − 1) S + ½ Σ m v_f²` it passed (J).
        allowed: f64,
    },
}

/// One contained fault: an island that failed the check after a frame and was
/// restored to the state the frame started from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// The island (index into [`crate::World::islands`]).
    pub island: usize,
    /// The frame that produced it (1 for the first frame stepped).
    pub frame: u64,
    /// The first node of the island that failed (world node id).
    pub node: NodeId,
    /// What was seen there.
    pub kind: FaultKind,
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.kind {
            FaultKind::NonFinitePosition => "a non-finite position".to_string(),
            FaultKind::NonFiniteVelocity => "a non-finite velocity".to_string(),
            FaultKind::Runaway { speed, bound } => {
                format!("a speed of {speed:.3e} m/s, above the bound of {bound:.3e} m/s")
            }
            FaultKind::VolumeRunaway { ratio, before } => format!(
                "a volume at {ratio:.3} times its target (from {before:.3} at the frame's start; \
                 allowed {:.2} to {:.2}, or any change toward 1)",
                1.0 - VOLUME_BAND,
                1.0 + VOLUME_BAND
            ),
            FaultKind::EnergyGrowth { gained, allowed } => format!(
                "gained {gained:.3e} J with nothing doing work on it, above the allowance of {allowed:.3e} J,"
            ),
        };
        write!(
            f,
            "frame {}: island {} had {what} at node {}; the island was restored to the frame's start",
            self.frame, self.island, self.node.0
        )
    }
}

/// The state a frame starts from, kept to restore an island that fails the check.
#[derive(Clone, Debug, Default)]
pub struct Snapshot {
    positions: Vec<Vec3>,
    prev_positions: Vec<Vec3>,
    velocities: Vec<Vec3>,
    /// Per island, its springs' Maxwell extensions (empty without a Maxwell branch).
    maxwell: Vec<Vec<f32>>,
    /// Per island, its tets' repair flags and rotations (empty while none is under
    /// repair, see [`crate::constraints::TetVolumes`]).
    repair: Vec<(Vec<bool>, Vec<glam::Quat>)>,
}

impl System {
    /// Keep the state the coming frame starts from in `s` (no allocation once the
    /// sizes are reached).
    pub fn snapshot(&self, s: &mut Snapshot) {
        let n = &self.nodes;
        s.positions.clone_from(&n.positions);
        s.prev_positions.clone_from(&n.prev_positions);
        s.velocities.clone_from(&n.velocities);
        s.maxwell.resize_with(self.islands.len(), Vec::new);
        for (m, isl) in s.maxwell.iter_mut().zip(&self.islands) {
            if isl.plan.maxwell {
                m.clone_from(&isl.springs.maxwell_state);
            }
        }
        s.repair.resize_with(self.islands.len(), Default::default);
        for ((flags, rotations), isl) in s.repair.iter_mut().zip(&self.islands) {
            let tv = &isl.tet_volumes;
            if tv.repairing.iter().any(|&r| r) {
                flags.clone_from(&tv.repairing);
                rotations.clone_from(&tv.rotations);
            } else {
                flags.clear();
            }
        }
    }

    /// Check every awake island (see the module docs) after frame `frame`; restore
    /// the ones that fail from `s` and push one [`Fault`] for each onto `out`.
    /// Returns the number of islands restored.
    ///
    /// `energy` holds, per island, an energy-growth verdict of this frame
    /// ([`EnergyWatch::check`]; empty for none): an island whose state is finite and
    /// under the speed bound but that has one fails with it. With `volumes` (block
    /// descent) the volumes are checked too.
    #[allow(clippy::too_many_arguments)]
    pub fn contain(
        &mut self,
        s: &Snapshot,
        speed_bound: f32,
        frame: u64,
        energy: &[Option<FaultKind>],
        volumes: bool,
        out: &mut Vec<Fault>,
    ) -> usize {
        if s.positions.len() != self.nodes.len() {
            return 0;
        }
        let bound2 = speed_bound * speed_bound;
        let mut restored = 0;
        for k in 0..self.islands.len() {
            if self.islands[k].asleep {
                continue;
            }
            let range = self.islands[k].nodes();
            let n = &self.nodes;
            let mut seen = None;
            for i in range.clone() {
                if n.inv_masses[i] <= 0.0 {
                    // Pinned and kinematic nodes are set from outside (checked there).
                    continue;
                }
                let (x, v) = (n.positions[i], n.velocities[i]);
                let kind = if !x.is_finite() {
                    Some(FaultKind::NonFinitePosition)
                } else if !v.is_finite() {
                    Some(FaultKind::NonFiniteVelocity)
                } else if v.length_squared() > bound2 {
                    Some(FaultKind::Runaway {
                        speed: v.length(),
                        bound: speed_bound,
                    })
                } else {
                    None
                };
                if let Some(kind) = kind {
                    seen = Some((i, kind));
                    break;
                }
            }
            if seen.is_none() {
                if let Some(Some(kind)) = energy.get(k) {
                    // Name the island's fastest movable node.
                    let fastest = range
                        .clone()
                        .filter(|&i| n.inv_masses[i] > 0.0)
                        .max_by(|&a, &b| {
                            let (va, vb) = (n.velocities[a], n.velocities[b]);
                            va.length_squared().total_cmp(&vb.length_squared())
                        })
                        .unwrap_or(range.start);
                    seen = Some((fastest, *kind));
                }
            }
            if seen.is_none() && volumes {
                seen = self.volume_runaway(k, &s.positions);
            }
            let Some((node, kind)) = seen else {
                continue;
            };
            self.restore_island(k, s);
            restored += 1;
            out.push(Fault {
                island: k,
                frame,
                node: NodeId(node as u32),
                kind,
            });
        }
        restored
    }

    /// Island `k`'s volumes (each closed surface, and its tets summed) against
    /// [`VOLUME_BAND`], now and at `start` (the frame's start positions): the first
    /// node of a volume outside the band and moving away from its target.
    fn volume_runaway(&self, k: usize, start: &[Vec3]) -> Option<(usize, FaultKind)> {
        let isl = &self.islands[k];
        let range = isl.nodes();
        let (now, then) = (&self.nodes.positions[range.clone()], &start[range.clone()]);
        let band = f64::from(VOLUME_BAND);
        let away = |r: f64, r0: f64| (r - 1.0).abs() > band && (r - 1.0).abs() > (r0 - 1.0).abs();
        // κ = 36 V0 / α = 6 (6 V0) / α.
        let stiff = |rest_6v: f32, alpha: f32| {
            alpha <= 0.0 || 6.0 * rest_6v / alpha >= VOLUME_GUARD_MIN_BULK
        };
        let sv = &isl.surface_volumes;
        for c in 0..sv.len() {
            let target = f64::from(sv.pressures[c]) * f64::from(sv.rest_6v[c]);
            if target <= 0.0 || !stiff(sv.rest_6v[c], sv.compliances[c]) {
                continue;
            }
            let r = sv.sum_6v(c, now) / target;
            if (r - 1.0).abs() <= band {
                continue;
            }
            let r0 = sv.sum_6v(c, then) / target;
            if away(r, r0) {
                let node = sv.nodes[sv.node_ranges[c].start] as usize;
                return Some((
                    range.start + node,
                    FaultKind::VolumeRunaway {
                        ratio: r as f32,
                        before: r0 as f32,
                    },
                ));
            }
        }
        let tv = &isl.tet_volumes;
        if tv.is_empty() {
            return None;
        }
        let held = |t: usize| stiff(tv.rest_6v[t], tv.compliances[t]);
        let rest: f64 = (0..tv.len())
            .filter(|&t| held(t))
            .map(|t| f64::from(tv.rest_6v[t]))
            .sum();
        if rest <= 0.0 {
            return None;
        }
        let total = |x: &[Vec3]| -> f64 {
            tv.tets
                .iter()
                .enumerate()
                .filter(|&(t, _)| held(t))
                .map(|(_, t)| {
                    let [a, b, c, d] = t.map(|q| x[q as usize].as_dvec3());
                    (b - a).cross(c - a).dot(d - a)
                })
                .sum::<f64>()
        };
        let r = total(now) / rest;
        if (r - 1.0).abs() <= band {
            return None;
        }
        let r0 = total(then) / rest;
        away(r, r0).then(|| {
            (
                range.start + tv.tets[0][0] as usize,
                FaultKind::VolumeRunaway {
                    ratio: r as f32,
                    before: r0 as f32,
                },
            )
        })
    }

    /// Put island `k` back to the snapshot and clear its multipliers.
    fn restore_island(&mut self, k: usize, s: &Snapshot) {
        let range = self.islands[k].nodes();
        let n = &mut self.nodes;
        n.positions[range.clone()].copy_from_slice(&s.positions[range.clone()]);
        n.prev_positions[range.clone()].copy_from_slice(&s.prev_positions[range.clone()]);
        n.velocities[range.clone()].copy_from_slice(&s.velocities[range.clone()]);
        self.impulses[range.clone()].fill(Vec3::ZERO);
        self.predicted[range.clone()].copy_from_slice(&s.positions[range.clone()]);
        self.forces[range].fill(Vec3::ZERO);
        let isl = &mut self.islands[k];
        if isl.plan.maxwell {
            if let Some(m) = s.maxwell.get(k) {
                if m.len() == isl.springs.maxwell_state.len() {
                    isl.springs.maxwell_state.copy_from_slice(m);
                }
            }
        }
        // The tets under repair are those of the frame's start (a blown-up frame may
        // have inverted tets that the restored state does not have).
        let tv = &mut isl.tet_volumes;
        match s.repair.get(k) {
            Some((flags, rotations)) if flags.len() == tv.repairing.len() => {
                tv.repairing.copy_from_slice(flags);
                tv.rotations.copy_from_slice(rotations);
            }
            _ => tv.repairing.fill(false),
        }
        isl.dashpot.clear_warm_start();
        isl.strain_limits.lambdas.fill(0.0);
        isl.tet_volumes.lambdas.fill(0.0);
        isl.surface_volumes.lambdas.fill(0.0);
        isl.spring_constraints.limits.lambdas.fill(0.0);
        isl.still_frames = 0;
    }
}

/// An island's mechanical energy, split as the energy check uses it (J).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IslandEnergy {
    /// Kinetic plus stored elastic energy (springs, Maxwell branches, compliant
    /// constraints).
    pub free: f64,
    /// Potential of gravity and the constant loads, `−Σ (m g + F) · x`.
    pub field: f64,
    /// `½ Σ m v_f²` over the movable nodes (the noise allowance).
    pub floor: f64,
}

/// Where an island's quiet stretch began.
#[derive(Clone, Copy, Debug, PartialEq)]
struct QuietRef {
    free: f64,
    field: f64,
    /// Largest `|Φ − Φ_ref|` seen since.
    field_spent: f64,
}

/// The energy check's bookkeeping (see the module docs): per island, whether
/// something may have done work on it since the last frame, and where its quiet
/// stretch began.
#[derive(Clone, Debug, Default)]
pub struct EnergyWatch {
    /// Set by the world's calls that may do work on an island (cleared by each step).
    pub driven: Vec<bool>,
    refs: Vec<Option<QuietRef>>,
    /// This frame's verdicts, one per island.
    pub verdicts: Vec<Option<FaultKind>>,
}

impl EnergyWatch {
    /// Mark every island driven.
    pub fn drive_all(&mut self) {
        self.driven.fill(true);
    }

    /// Mark island `k` driven.
    pub fn drive(&mut self, k: usize) {
        if let Some(d) = self.driven.get_mut(k) {
            *d = true;
        }
    }

    /// Before a frame: end the quiet stretch of the islands driven since the last
    /// frame (or asleep, or with a moving kinematic node), and take `E_ref` for those
    /// whose quiet stretch begins now.
    pub fn before_frame(&mut self, sys: &System, gravity: Vec3) {
        let n = sys.islands.len();
        self.driven.resize(n, true);
        self.refs.resize(n, None);
        for k in 0..n {
            let isl = &sys.islands[k];
            // Before the first step no multiplier holds a force yet.
            if self.driven[k] || isl.asleep || sys.kinematic_moves(k) || sys.lambda_dt <= 0.0 {
                self.refs[k] = None;
                continue;
            }
            if self.refs[k].is_none() {
                let e = sys.island_energy(k, gravity);
                self.refs[k] = Some(QuietRef {
                    free: e.free,
                    field: e.field,
                    field_spent: 0.0,
                });
            }
        }
        self.driven.fill(false);
    }

    /// After a frame (before [`System::contain`]): this frame's verdict for every
    /// island in a quiet stretch with growth factor `growth`; islands that touched
    /// another island or a tool in the frame end their stretch instead.
    pub fn check(&mut self, sys: &System, gravity: Vec3, growth: f64) {
        let n = sys.islands.len();
        self.verdicts.clear();
        self.verdicts.resize(n, None);
        // Any contact candidate ends the stretch, within an island too: a tool's
        // spheres may share an island with the tissue they touch, and contact
        // projection can push energy in as it resolves a penetration.
        for (r, &c) in self.refs.iter_mut().zip(&sys.in_contact) {
            if c {
                *r = None;
            }
        }
        for k in 0..n {
            // The repair of inverted tets moves nodes onto their rest shapes: work
            // done on the island from outside its energy (it ends the stretch).
            if sys.islands[k].tet_volumes.repairing.iter().any(|&r| r) {
                self.refs[k] = None;
            }
            let Some(r) = self.refs[k].as_mut() else {
                continue;
            };
            let e = sys.island_energy(k, gravity);
            r.field_spent = r.field_spent.max((e.field - r.field).abs());
            let gained = (e.free + e.field) - (r.free + r.field);
            let scale = r.free.max(r.field_spent);
            let allowed = (growth - 1.0) * scale + e.floor;
            if gained > allowed || !gained.is_finite() {
                self.verdicts[k] = Some(FaultKind::EnergyGrowth { gained, allowed });
            }
        }
    }

    /// Forget every quiet stretch (the islands were rebuilt or the check switched).
    pub fn reset(&mut self) {
        self.refs.clear();
        self.driven.clear();
        self.verdicts.clear();
    }
}

impl System {
    /// Whether island `k` holds a kinematic node whose target differs from where the
    /// coming frame starts it.
    fn kinematic_moves(&self, k: usize) -> bool {
        let r = self.islands[k].nodes();
        self.kinematic_nodes
            .iter()
            .zip(&self.kinematic_targets)
            .any(|(&i, t)| r.contains(&(i as usize)) && *t != self.nodes.positions[i as usize])
    }

    /// Island `k`'s mechanical energy in `f64` (see the module docs) under `gravity`.
    #[must_use]
    pub fn island_energy(&self, k: usize, gravity: Vec3) -> IslandEnergy {
        let isl = &self.islands[k];
        let r = isl.nodes();
        let n = &self.nodes;
        let x = &n.positions[r.clone()];
        let g = gravity.as_dvec3();
        let vf2 = f64::from(ENERGY_FLOOR_SPEED).powi(2);
        let mut e = IslandEnergy::default();
        for i in r.clone() {
            if n.inv_masses[i] <= 0.0 {
                continue;
            }
            let m = f64::from(n.masses[i]);
            let (xi, vi) = (n.positions[i].as_dvec3(), n.velocities[i].as_dvec3());
            e.free += 0.5 * m * vi.length_squared();
            e.field -= (m * g + n.external_forces[i].as_dvec3()).dot(xi);
            e.floor += 0.5 * m * vf2;
        }
        let len = |a: u32, b: u32| (x[b as usize].as_dvec3() - x[a as usize].as_dvec3()).length();
        // A spring constraint holds the smaller of its spring's energy and the energy
        // of the force it last exerted, `F = λ / Δt²` (see the module docs).
        let h2 = f64::from(self.lambda_dt).powi(2);
        let stored = |stretch: f64, alpha: f32, lambda: f32| {
            if h2 > 0.0 {
                let f = f64::from(lambda) / h2;
                stretch.min(0.5 * f64::from(alpha) * f * f)
            } else {
                stretch
            }
        };
        let sp = &isl.springs;
        let spring_energy = |s: usize| {
            let ext = len(sp.a[s], sp.b[s]) - f64::from(sp.rest_lengths[s]);
            let mut u = law_energy(ext, f64::from(sp.k1[s]), f64::from(sp.k2[s]));
            let km = f64::from(sp.maxwell_stiffness[s]);
            if km > 0.0 {
                let d = ext - f64::from(sp.maxwell_state[s]);
                u += 0.5 * km * d * d;
            }
            u
        };
        if self.lambda_spring_constraints {
            // Each spring through its constraint (the springs with neither law nor
            // dashpot have none, and hold nothing).
            let sc = &isl.spring_constraints;
            for (c, &s) in sc.spring.iter().enumerate() {
                let (a, l) = (sc.limits.compliances[c], sc.limits.lambdas[c]);
                e.free += stored(spring_energy(s as usize), a, l);
            }
        } else {
            for s in 0..sp.len() {
                e.free += spring_energy(s);
            }
        }
        let sl = &isl.strain_limits;
        for s in 0..sl.a.len() {
            let alpha = f64::from(sl.compliances[s]);
            if alpha <= 0.0 {
                continue;
            }
            let l = len(sl.a[s], sl.b[s]);
            let l0 = f64::from(sl.rest_lengths[s]);
            let over = l - (1.0 + f64::from(sl.max_stretch[s])) * l0;
            let under = (1.0 - f64::from(sl.max_compression[s])) * l0 - l;
            let c = over.max(under).max(0.0);
            e.free += c * c / (2.0 * alpha);
        }
        let tv = &isl.tet_volumes;
        for t in 0..tv.tets.len() {
            let alpha = f64::from(tv.compliances[t]);
            if alpha <= 0.0 {
                continue;
            }
            let [a, b, c, d] = tv.tets[t].map(|i| x[i as usize].as_dvec3());
            let v6 = (b - a).cross(c - a).dot(d - a);
            let cv = v6 - f64::from(tv.rest_6v[t]);
            e.free += cv * cv / (2.0 * alpha);
        }
        let sv = &isl.surface_volumes;
        for c in 0..sv.len() {
            let alpha = f64::from(sv.compliances[c]);
            if alpha <= 0.0 {
                continue;
            }
            let cv = sv.sum_6v(c, x) - f64::from(sv.pressures[c]) * f64::from(sv.rest_6v[c]);
            e.free += cv * cv / (2.0 * alpha);
        }
        let at = &self.attachments;
        for a in 0..at.nodes.len() {
            let i = at.nodes[a] as usize;
            let alpha = f64::from(at.compliances[a]);
            if !at.active[a] || alpha <= 0.0 || !r.contains(&i) {
                continue;
            }
            let c = (n.positions[i].as_dvec3() - at.targets[a].as_dvec3()).length();
            e.free += c * c / (2.0 * alpha);
        }
        e
    }
}

/// The integral of the cubic-then-linear law from rest to extension `e` (J): `k1 e⁴/4`
/// up to the knee `e* = √(k2 / 3k1)`, then `k1 e*⁴/4 + f* (|e| − e*) + k2 (|e| − e*)²/2`
/// with `f* = k1 e*³`; `k2 e²/2` for a linear spring (`k1 = 0`), `k1 e⁴/4` for a
/// purely cubic one (`k2 = 0`).
#[must_use]
pub fn law_energy(e: f64, k1: f64, k2: f64) -> f64 {
    if k1 <= 0.0 {
        return 0.5 * k2 * e * e;
    }
    if k2 <= 0.0 {
        return 0.25 * k1 * e.powi(4);
    }
    let es = (k2 / (3.0 * k1)).sqrt();
    let a = e.abs();
    if a <= es {
        0.25 * k1 * a.powi(4)
    } else {
        let d = a - es;
        0.25 * k1 * es.powi(4) + k1 * es.powi(3) * d + 0.5 * k2 * d * d
    }
}
