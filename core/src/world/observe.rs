//! What a caller reads after a frame (see the parent module's "Observables").

use super::*;

/// Contact statistics of the last frame (see [`World::contact_stats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactStats {
    /// Candidate pairs from the broad phase.
    pub candidates: usize,
    /// Contacts that carried load in the last substep.
    pub active: usize,
    /// Deepest penetration among the candidates (m).
    pub max_penetration: f32,
    /// Wall-clock time of collision handling in the last frame: broad phase plus the
    /// contact projections (s).
    pub collision_seconds: f64,
}

/// Constraint violation per kind at the current state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Violations {
    /// Largest strain-limit violation (m).
    pub strain_limit: f32,
    /// Largest relative tet-volume error.
    pub tet_volume: f32,
    /// Largest relative surface-volume error.
    pub surface_volume: f32,
    /// Largest attachment distance (m).
    pub attachment: f32,
    /// Deepest plane penetration (m).
    pub plane: f32,
}

impl World {
    /// Contact statistics of the last frame: candidate pairs, contacts carrying load,
    /// deepest penetration (m) at the current positions, and the wall-clock time of
    /// collision handling (s).
    #[must_use]
    pub fn contact_stats(&self) -> ContactStats {
        let c = &self.sys.contacts;
        ContactStats {
            candidates: c.len(),
            active: c.active(),
            max_penetration: c.max_penetration(&self.sys.colliders, &self.sys.nodes.positions),
            collision_seconds: self.sys.collision_seconds,
        }
    }

    /// Internal force on every node (N): springs plus constraint forces of the last
    /// substep. `out` is resized to the node count.
    pub fn internal_forces(&self, out: &mut Vec<Vec3>) {
        out.resize(self.sys.nodes.len(), Vec3::ZERO);
        let recorded = SolverSettings {
            substeps: self.recorded_substeps,
            frame_dt: self.recorded_frame_dt,
            ..self.settings
        };
        self.sys.internal_forces(&recorded, out);
    }

    /// The substep length of the last frame stepped (s): the recorded impulses are
    /// that substep's, whatever adaptive substepping made of `settings().substeps`.
    pub(super) fn recorded_dt(&self) -> f32 {
        self.recorded_frame_dt / self.recorded_substeps.max(1) as f32
    }

    /// Reaction force (N) the supports apply to hold `nodes` (see the module docs).
    /// Unknown node ids are ignored.
    #[must_use]
    pub fn reaction_force(&self, nodes: &[NodeId]) -> Vec3 {
        let mut f = Vec::new();
        self.internal_forces(&mut f);
        let n = &self.sys.nodes;
        let mut total = Vec3::ZERO;
        for id in nodes {
            let i = id.0 as usize;
            if i < n.len() {
                total -= f[i] + self.settings.gravity * n.masses[i] + n.external_forces[i];
            }
        }
        total
    }

    /// Force (N) the tissue exerts on the holder of attachment `id`; zero when inactive
    /// or unknown.
    #[must_use]
    pub fn attachment_force(&self, id: AttachmentId) -> Vec3 {
        let k = id.0 as usize;
        if k >= self.sys.attachments.len() {
            return Vec3::ZERO;
        }
        let dt = self.recorded_dt();
        -self.sys.attachments.force(k, 1.0 / (dt * dt))
    }

    /// Current volume (m³) of body `b`: tet sum for solids, enclosed volume for hollow
    /// bodies, 0 for custom bodies or an unknown index.
    #[must_use]
    pub fn body_volume(&self, b: usize) -> f64 {
        let Some(body) = self.bodies.get(b) else {
            return 0.0;
        };
        let x = &self.sys.nodes.positions;
        match body.kind {
            BodyKind::Solid => crate::geometry::measure::tets_volume(x, &body.tets),
            BodyKind::Hollow => crate::geometry::measure::enclosed_volume(x, &body.surface),
            BodyKind::Custom => 0.0,
        }
    }

    /// Current volume over rest volume of body `b` (1 at rest; NaN for custom bodies).
    #[must_use]
    pub fn volume_ratio(&self, b: usize) -> f64 {
        self.body_volume(b) / self.bodies.get(b).map_or(f64::NAN, |x| x.rest_volume)
    }

    /// Kinetic energy `Σ ½ m v²` of the dynamic nodes (J).
    #[must_use]
    pub fn kinetic_energy(&self) -> f64 {
        let n = &self.sys.nodes;
        (0..n.len())
            .filter(|&i| n.kinds[i] == NodeKind::Dynamic)
            .map(|i| 0.5 * f64::from(n.masses[i]) * f64::from(n.velocities[i].length_squared()))
            .sum()
    }

    /// Constraint violation per kind at the current state.
    #[must_use]
    pub fn violations(&self) -> Violations {
        let x = &self.sys.nodes.positions;
        let worst = |f: &dyn Fn(&Island, &[Vec3]) -> f32| {
            self.sys
                .islands
                .iter()
                .map(|i| f(i, &x[i.nodes()]))
                .fold(0.0_f32, f32::max)
        };
        Violations {
            strain_limit: worst(&|i, x| i.strain_limits.max_violation(x)),
            tet_volume: worst(&|i, x| i.tet_volumes.max_violation(x)),
            surface_volume: worst(&|i, x| i.surface_volumes.max_violation(x)),
            attachment: self.sys.attachments.max_violation(x),
            plane: self.sys.planes.max_violation(x, &self.sys.nodes.inv_masses),
        }
    }

    /// Where the spring pass stands against its explicit stability bound at the
    /// current settings and state, with damping as the step applies it (see
    /// [`crate::solver::bound`]; in [`crate::SpringMode::Constraint`] only the
    /// Maxwell branches are explicit forces, so only they count).
    #[must_use]
    pub fn stability(&self) -> Stability {
        self.sys.stability(&self.settings)
    }
}
