//! Embedded scenes: the default scene the `viscera run` command steps.
//!
//! The default scene holds a liver-like solid (procedural tet mesh, about 450 nodes:
//! springs, strain limits and tet volumes) and, under its right lobe, a
//! gallbladder-like hollow organ (closed surface, about 200 nodes: springs, strain
//! limits and a global volume). The liver is pinned along its top back edge, where
//! the coronary ligament holds it to the diaphragm; the gallbladder is pinned at its
//! neck, where the cystic duct holds it. The fundus of the gallbladder is held by
//! compliant attachments whose targets follow a scripted path, as a grasper would
//! move it: one second at rest, two seconds of drag down and away from the liver,
//! then a hold. Collisions are not part of this scene yet.

use crate::constraints::AttachmentId;
use crate::geometry::procedural::{gallbladder_default, liver_default};
use crate::material::Material;
use crate::solver::SolverSettings;
use crate::{SceneBuilder, World};
use glam::Vec3;

/// The default scene with the script that drives it.
#[derive(Clone, Debug)]
pub struct DefaultScene {
    /// The world.
    pub world: World,
    /// The attachments pulling the gallbladder's fundus.
    pub grasp: Vec<AttachmentId>,
    /// Their rest targets (m).
    pub grasp_rest: Vec<Vec3>,
    /// Frames the scripted run lasts (5 s at 60 frames per second).
    pub frames: usize,
    /// What the builder reported (warnings included).
    pub report: crate::BuildReport,
}

/// Offset (m) of the grasp targets from rest at time `t` (s): rest, then a smooth
/// 2 s drag to (−20, +30, −30) mm, then a hold.
#[must_use]
pub fn grasp_offset(t: f64) -> Vec3 {
    let s = ((t - 1.0) / 2.0).clamp(0.0, 1.0) as f32;
    let smooth = s * s * (3.0 - 2.0 * s);
    Vec3::new(-0.02, 0.03, -0.03) * smooth
}

impl DefaultScene {
    /// Build the scene.
    ///
    /// # Panics
    /// Never: the scene is fixed and its build is covered by the tests.
    #[must_use]
    pub fn new() -> Self {
        let liver = liver_default(Vec3::new(0.0, 0.0, 0.12));
        let gb = gallbladder_default(Vec3::new(-0.02, 0.05, 0.085));
        let mut scene = SceneBuilder::new();
        let l = scene.solid("liver", &liver, &Material::liver());
        let g = scene.hollow("gallbladder", &gb, &Material::gallbladder());
        let (lmin, lmax) = bounds(&liver.positions);
        scene.pin_where(l, |p| p.y < lmin.y + 0.025 && p.z > lmax.z - 0.03);
        let (gmin, gmax) = bounds(&gb.positions);
        scene.pin_where(g, |p| p.x > gmax.x - 0.008);
        let mut grasp = Vec::new();
        let mut grasp_rest = Vec::new();
        for (i, p) in gb.positions.iter().enumerate() {
            if p.x < gmin.x + 0.012 {
                grasp.push(scene.attach(g, i as u32, *p, 1.0e-3));
                grasp_rest.push(*p);
            }
        }
        scene.settings(SolverSettings {
            frame_dt: 1.0 / 60.0,
            substeps: 8,
            iterations: 4,
            ..SolverSettings::default()
        });
        let (world, report) = scene.build().expect("the default scene is valid");
        Self {
            world,
            grasp,
            grasp_rest,
            frames: 300,
            report,
        }
    }

    /// Set the grasp targets for the frame that ends at time `t` (s).
    pub fn drive(&mut self, t: f64) {
        let off = grasp_offset(t);
        for (id, rest) in self.grasp.iter().zip(&self.grasp_rest) {
            // Ids and targets come from the build above, so this cannot fail.
            let _ = self.world.set_attachment_target(*id, *rest + off);
        }
    }
}

impl Default for DefaultScene {
    fn default() -> Self {
        Self::new()
    }
}

fn bounds(p: &[Vec3]) -> (Vec3, Vec3) {
    p.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), x| (a.min(*x), b.max(*x)),
    )
}
