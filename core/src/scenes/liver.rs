//! The liver alone: a measurement scene for the solid's cost against its node count.
//!
//! The liver-like solid of [`procedural::liver`] (centred at
//! [`LIVER_CENTER`], [`Material::liver`]: springs, strain limits,
//! tet volumes) with the requested number of nodes, pinned at its ligaments as in the
//! cholecystectomy ([`pin_liver_ligaments`]), under gravity
//! `(0, 0, −9.81) m/s²`, and a steady pull on the free tip of its left lobe (the `+x`
//! end): the patch of dynamic nodes whose rest `x` is within [`PATCH_DEPTH`] of the
//! mesh's largest `x` (at least [`MIN_PATCH`] nodes, the dynamic nodes of largest `x`,
//! when the mesh is too coarse for that). The pull is a total force [`PULL`] shared
//! equally by the patch's nodes, so it does not depend on the resolution, ramped in over
//! the first [`RAMP`] seconds by the smooth step `s = 3u² − 2u³`, `u = clamp(t / RAMP,
//! 0, 1)`: at time `t` each of the patch's `n` nodes carries `s(t) PULL / n`. No
//! collision (there is nothing to collide with). Settings: those of
//! [`scene_settings`] (60 frames/s, 8 substeps, 4 iterations).

use super::{bounds, pin_liver_ligaments, scene_settings, smooth, LIVER_CENTER};
use crate::data::NodeKind;
use crate::geometry::procedural;
use crate::material::Material;
use crate::{BuildError, BuildReport, NodeId, SceneBuilder, World};
use glam::Vec3;

/// Default node count (the cholecystectomy's organ total, 650).
pub const DEFAULT_NODES: usize = 650;

/// Total pull on the left lobe's tip once ramped in (N): 1 N up, as a retractor
/// lifting the lobe.
pub const PULL: Vec3 = Vec3::new(0.0, 0.0, 1.0);

/// Time over which the pull ramps in (s).
pub const RAMP: f64 = 0.5;

/// Depth of the pulled patch from the left lobe's tip, along `x` (m).
pub const PATCH_DEPTH: f32 = 0.02;

/// Fewest nodes in the pulled patch.
pub const MIN_PATCH: usize = 4;

/// The liver scene (see the module docs).
#[derive(Clone, Debug)]
pub struct LiverScene {
    /// The world (one body, the liver).
    pub world: World,
    /// What the builder reported (warnings included).
    pub report: BuildReport,
    /// Frames of the scripted run (120, 2 s).
    pub frames: usize,
    /// The pinned nodes.
    pub pinned: Vec<NodeId>,
    /// The pulled patch of the left lobe.
    pub patch: Vec<NodeId>,
    /// Ramp fraction last applied to the patch (`s` of the module docs).
    applied: f32,
}

impl LiverScene {
    /// The scene with [`DEFAULT_NODES`] nodes.
    ///
    /// # Panics
    /// Never: the default build is covered by the tests.
    #[must_use]
    pub fn new() -> Self {
        Self::with_nodes(DEFAULT_NODES).expect("the liver scene is valid")
    }

    /// The scene with about `nodes` nodes (the procedural liver's fit: within 15 %,
    /// clamped into `100..=1_000_000`).
    ///
    /// # Errors
    /// What [`SceneBuilder::build`] reports.
    pub fn with_nodes(nodes: usize) -> Result<Self, BuildError> {
        let mesh = procedural::liver(LIVER_CENTER, nodes);
        let mut scene = SceneBuilder::new();
        let l = scene.solid("liver", &mesh, &Material::liver());
        pin_liver_ligaments(&mut scene, l, &mesh);
        scene.settings(scene_settings());
        let (world, report) = scene.build()?;
        let kinds = &world.nodes().kinds;
        let pinned = (0..kinds.len() as u32)
            .filter(|&i| kinds[i as usize] == NodeKind::Pinned)
            .map(NodeId)
            .collect();
        // Dynamic nodes by decreasing rest x; the patch is the tip's PATCH_DEPTH, or
        // the MIN_PATCH nodes of largest x.
        let x = &world.nodes().rest_positions;
        let mut order: Vec<u32> = (0..kinds.len() as u32)
            .filter(|&i| kinds[i as usize] == NodeKind::Dynamic)
            .collect();
        order.sort_by(|&a, &b| x[b as usize].x.total_cmp(&x[a as usize].x).then(a.cmp(&b)));
        let tip = bounds(x).1.x;
        let deep = order
            .iter()
            .take_while(|&&i| x[i as usize].x > tip - PATCH_DEPTH)
            .count();
        let mut patch: Vec<NodeId> = order[..deep.max(MIN_PATCH).min(order.len())]
            .iter()
            .map(|&i| NodeId(i))
            .collect();
        patch.sort_unstable();
        Ok(Self {
            world,
            report,
            frames: 120,
            pinned,
            patch,
            applied: 0.0,
        })
    }

    /// Total pull on the patch (N) for the frame that ends at time `t` (s):
    /// `s(t) PULL` (see the module docs).
    #[must_use]
    pub fn pull_at(t: f64) -> Vec3 {
        PULL * smooth(t, 0.0, RAMP)
    }

    /// Set the pull for the frame that ends at time `t` (s). Once the ramp is complete
    /// the forces no longer change and this does nothing.
    pub fn drive(&mut self, t: f64) {
        let s = smooth(t, 0.0, RAMP);
        if s == self.applied || self.patch.is_empty() {
            return;
        }
        self.applied = s;
        let f = PULL * s / self.patch.len() as f32;
        for &n in &self.patch {
            // The patch's nodes exist and the force is finite by construction.
            let _ = self.world.set_external_force(n, f);
        }
    }
}

impl Default for LiverScene {
    fn default() -> Self {
        Self::new()
    }
}
