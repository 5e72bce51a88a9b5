//! What the step leaves to be read: counts, buffer sizes and the internal forces
//! (the springs' share at the current state plus the constraint forces the last
//! substep recorded). The world's observables ([`crate::World`]) are built on these.

use super::integrator;
use super::system::System;
use super::SolverSettings;
use glam::Vec3;

impl System {
    /// Number of springs over all islands.
    #[must_use]
    pub fn spring_count(&self) -> usize {
        self.islands.iter().map(|i| i.springs.len()).sum()
    }

    /// The elements the broad phase's and the contacts' buffers have room for, all
    /// together. These are the step's only buffers sized by what a frame meets
    /// rather than by the scene: they grow (and keep their size) in a frame whose
    /// contact candidates outnumber any frame's before, and that is the only way a
    /// step allocates after its first frame (`tests/tests/no_alloc.rs`).
    #[must_use]
    pub fn contact_capacity(&self) -> usize {
        self.hash.capacity()
            + self.contacts.capacity()
            + self.sphere_boxes.capacity()
            + self.triangle_boxes.capacity()
    }

    /// Number of (strain-limit, tet-volume, surface-volume) constraints over all
    /// islands.
    #[must_use]
    pub fn internal_constraint_counts(&self) -> (usize, usize, usize) {
        self.islands.iter().fold((0, 0, 0), |(a, b, c), i| {
            (
                a + i.strain_limits.len(),
                b + i.tet_volumes.len(),
                c + i.surface_volumes.len(),
            )
        })
    }

    /// Most conjugate-gradient iterations any island's dashpot solve took in the last
    /// substep.
    #[must_use]
    pub fn dashpot_iterations(&self) -> usize {
        self.islands
            .iter()
            .map(|i| i.dashpot.last_iterations)
            .max()
            .unwrap_or(0)
    }

    /// Internal force on every node (N) at the current state: springs (and Maxwell
    /// branches, at their current internal state) plus the constraint forces of the
    /// last substep (the recorded impulses over Δt²). `out` is overwritten; it must
    /// have one entry per node.
    ///
    /// In [`super::SpringMode::Constraint`] the springs' law, dashpot and Maxwell
    /// branch are constraints, so their forces are in the recorded impulses and are
    /// not added again.
    pub fn internal_forces(&self, settings: &SolverSettings, out: &mut [Vec3]) {
        out.fill(Vec3::ZERO);
        for isl in &self.islands {
            let r = isl.nodes();
            integrator::internal_forces(
                settings.spring_mode,
                isl,
                &self.nodes.positions[r.clone()],
                &self.nodes.velocities[r.clone()],
                &mut out[r],
            );
        }
        let dt = settings.substep_dt();
        let inv_dt2 = 1.0 / (dt * dt);
        for (o, i) in out.iter_mut().zip(&self.impulses) {
            *o += *i * inv_dt2;
        }
    }
}
