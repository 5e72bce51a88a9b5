//! What a caller changes between frames: kinematic targets, external forces,
//! attachments, positions and planes. Each input is checked first (an unknown id or a
//! non-finite value is refused and nothing changes) and wakes the islands it concerns.

use super::*;

impl World {
    pub(super) fn check_node(&self, node: NodeId) -> Result<usize, WorldError> {
        let n = self.sys.nodes.len();
        if (node.0 as usize) < n {
            Ok(node.0 as usize)
        } else {
            Err(WorldError::NoSuchNode {
                node: node.0,
                count: n,
            })
        }
    }

    /// Set where a kinematic node must be at the end of the next frame (m); it moves
    /// there linearly over the frame's substeps.
    ///
    /// Kinematic nodes are marked with [`crate::SceneBuilder::kinematic`] (a tool's
    /// spheres are kinematic too, but move them with [`World::set_tool_pose`]). A
    /// target stays until it is changed, so a node set once stays there.
    ///
    /// ```
    /// use viscera::geometry::procedural::box_tets;
    /// use viscera::glam::Vec3;
    /// use viscera::{Material, NodeId, SceneBuilder, WorldError};
    ///
    /// // A 1 cm cube: bottom face (nodes 0..4) pinned, top face (4..8) kinematic.
    /// let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.01), [1, 1, 1]);
    /// let mut scene = SceneBuilder::new();
    /// let cube = scene.solid("cube", &mesh, &Material::soft_tissue());
    /// scene.pin(cube, &[0, 1, 2, 3]).kinematic(cube, &[4, 5, 6, 7]);
    /// let (mut world, _) = scene.build().unwrap();
    ///
    /// // Lift the top face by 2 mm over one frame: a prescribed stretch.
    /// let top: Vec<NodeId> = (4..8).map(|k| world.bodies()[0].node(k).unwrap()).collect();
    /// for &n in &top {
    ///     let p = world.positions()[n.0 as usize];
    ///     world.set_kinematic_target(n, p + Vec3::new(0.0, 0.0, 0.002)).unwrap();
    /// }
    /// world.step();
    /// for &n in &top {
    ///     assert!((world.positions()[n.0 as usize].z - 0.012).abs() < 1e-6);
    /// }
    /// // The supports hold the stretched cube: the top face is pulled back down.
    /// assert!(world.reaction_force(&top).z > 0.0);
    /// // A dynamic node cannot be driven.
    /// let err = world.set_kinematic_target(NodeId(0), Vec3::ZERO).unwrap_err();
    /// assert!(matches!(err, WorldError::NotKinematic { node: 0 }));
    /// ```
    ///
    /// # Errors
    /// Unknown or non-kinematic node, or a non-finite target.
    pub fn set_kinematic_target(&mut self, node: NodeId, target: Vec3) -> Result<(), WorldError> {
        self.check_node(node)?;
        if !target.is_finite() {
            return Err(WorldError::NonFinite {
                what: "kinematic target",
            });
        }
        let k = self.sys.kinematic_slot[node.0 as usize];
        if k == u32::MAX {
            return Err(WorldError::NotKinematic { node: node.0 });
        }
        if self.sys.kinematic_targets[k as usize] != target {
            self.wake_node(node.0 as usize);
        }
        self.sys.kinematic_targets[k as usize] = target;
        Ok(())
    }

    /// Set the external force (N) on a node, replacing the previous one.
    ///
    /// The force stays until it is replaced (set `Vec3::ZERO` to remove it); it acts on
    /// dynamic nodes only. [`crate::SceneBuilder::load`] sets one at build time.
    ///
    /// ```
    /// use viscera::geometry::procedural::box_tets;
    /// use viscera::glam::Vec3;
    /// use viscera::{Material, NodeId, SceneBuilder, SolverSettings, WorldError};
    ///
    /// let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.01), [1, 1, 1]);
    /// let mut scene = SceneBuilder::new();
    /// let cube = scene.solid("cube", &mesh, &Material::soft_tissue());
    /// scene.pin(cube, &[0, 1, 2, 3]); // the bottom face
    /// scene.settings(SolverSettings { gravity: Vec3::ZERO, ..SolverSettings::default() });
    /// let (mut world, _) = scene.build().unwrap();
    ///
    /// let corner = world.bodies()[0].node(7).unwrap(); // the top corner (1, 1, 1) cm
    /// world.set_external_force(corner, Vec3::new(0.0, 0.0, 0.05)).unwrap(); // 50 mN up
    /// for _ in 0..30 {
    ///     world.step();
    /// }
    /// let z = world.positions()[corner.0 as usize].z;
    /// assert!(z > 0.0105, "the corner is pulled up: {z} m");
    /// assert!(matches!(
    ///     world.set_external_force(NodeId(8), Vec3::X),
    ///     Err(WorldError::NoSuchNode { node: 8, count: 8 })
    /// ));
    /// ```
    ///
    /// # Errors
    /// Unknown node or non-finite force.
    pub fn set_external_force(&mut self, node: NodeId, force: Vec3) -> Result<(), WorldError> {
        let i = self.check_node(node)?;
        if !force.is_finite() {
            return Err(WorldError::NonFinite {
                what: "external force",
            });
        }
        if self.sys.nodes.external_forces[i] != force {
            self.wake_node(i);
        }
        self.sys.set_external_force(i, force);
        Ok(())
    }

    pub(super) fn check_attachment(&self, id: AttachmentId) -> Result<usize, WorldError> {
        let n = self.sys.attachments.len();
        if (id.0 as usize) < n {
            Ok(id.0 as usize)
        } else {
            Err(WorldError::NoSuchAttachment { id: id.0, count: n })
        }
    }

    /// Set where an attachment's target must be at the end of the next frame (m).
    ///
    /// # Errors
    /// Unknown attachment or non-finite target.
    pub fn set_attachment_target(
        &mut self,
        id: AttachmentId,
        target: Vec3,
    ) -> Result<(), WorldError> {
        let k = self.check_attachment(id)?;
        if !target.is_finite() {
            return Err(WorldError::NonFinite {
                what: "attachment target",
            });
        }
        if self.sys.attachments.targets[k] != target {
            self.wake_node(self.sys.attachments.nodes[k] as usize);
        }
        self.sys.attachments.targets[k] = target;
        Ok(())
    }

    /// Switch an attachment on or off.
    ///
    /// # Errors
    /// Unknown attachment.
    pub fn set_attachment_active(
        &mut self,
        id: AttachmentId,
        active: bool,
    ) -> Result<(), WorldError> {
        let k = self.check_attachment(id)?;
        if self.sys.attachments.active[k] != active {
            self.wake_node(self.sys.attachments.nodes[k] as usize);
        }
        self.sys.set_attachment_active(k, active);
        Ok(())
    }

    /// Place every node at `positions` (m) with zero velocity: a prescribed
    /// displacement of the whole scene (or a restored state). Pinned nodes move too.
    ///
    /// # Errors
    /// Wrong length or a non-finite position; nothing is changed then.
    pub fn set_positions(&mut self, positions: &[Vec3]) -> Result<(), WorldError> {
        let n = self.sys.nodes.len();
        if positions.len() != n {
            return Err(WorldError::WrongLength {
                what: "positions",
                expected: n,
                got: positions.len(),
            });
        }
        if !positions.iter().all(|p| p.is_finite()) {
            return Err(WorldError::NonFinite { what: "positions" });
        }
        self.wake();
        let nodes = &mut self.sys.nodes;
        nodes.positions.copy_from_slice(positions);
        nodes.prev_positions.copy_from_slice(positions);
        nodes.velocities.fill(Vec3::ZERO);
        for (k, &i) in self.sys.kinematic_nodes.iter().enumerate() {
            self.sys.kinematic_targets[k] = positions[i as usize];
        }
        Ok(())
    }

    /// Move plane `p` to `normal · x = offset` (m); it takes effect from the next
    /// step (a moving press).
    ///
    /// # Errors
    /// Unknown plane or non-finite offset.
    pub fn set_plane_offset(&mut self, p: usize, offset: f32) -> Result<(), WorldError> {
        if !offset.is_finite() {
            return Err(WorldError::NonFinite {
                what: "plane offset",
            });
        }
        let planes = &mut self.sys.planes;
        let count = planes.len();
        let slot = planes
            .offsets
            .get_mut(p)
            .ok_or(WorldError::NoSuchPlane { plane: p, count })?;
        if *slot != offset {
            *slot = offset;
            self.wake();
        }
        Ok(())
    }
}
