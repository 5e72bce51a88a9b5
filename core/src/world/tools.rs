//! Tools: their poses, grasping and release, and the wrench the tissue exerts on them.

use super::*;

impl World {
    /// The tools.
    #[must_use]
    pub fn tools(&self) -> &[Tool] {
        &self.tools
    }

    /// Each tool's name, in tool order: the name of the body its spheres belong to
    /// (empty for a tool without spheres).
    #[must_use]
    pub fn tool_names(&self) -> Vec<&str> {
        self.tools
            .iter()
            .map(|t| {
                t.nodes
                    .first()
                    .and_then(|&n| self.bodies().iter().find(|b| b.nodes.contains(&n)))
                    .map_or("", |b| b.name.as_str())
            })
            .collect()
    }

    /// Set where tool `id` must be at the end of the next frame: its spheres move
    /// there over the frame's substeps. Closing the jaws below the grasp threshold
    /// grasps the tissue between them, opening them past the release threshold lets
    /// go (see [`crate::tool`]). A grasp event scans the nodes and may allocate; moving
    /// a tool does not.
    ///
    /// # Errors
    /// Unknown tool, a non-finite pose, a rotation that is not a unit quaternion (within
    /// 1e-3), or a pose that puts a sphere outside the f32 range (nothing changes then).
    pub fn set_tool_pose(&mut self, id: ToolId, pose: ToolPose) -> Result<(), WorldError> {
        let count = self.tools.len();
        let tool = self
            .tools
            .get_mut(id.0 as usize)
            .ok_or(WorldError::NoSuchTool { tool: id.0, count })?;
        // A rotation that is not a unit quaternion scales the tool by |q|², and a
        // finite but huge one puts its spheres at infinity (found by fuzzing).
        if !pose.is_finite() || (pose.rotation.length() - 1.0).abs() > 1e-3 {
            return Err(WorldError::NonFinite {
                what: "tool pose (finite, its rotation a unit quaternion within 1e-3)",
            });
        }
        if tool
            .desc
            .spheres
            .iter()
            .any(|s| !pose.transform(&tool.desc, s.part, s.local).is_finite())
        {
            return Err(WorldError::NonFinite {
                what: "tool pose (its spheres would lie outside the f32 range)",
            });
        }
        let changed = tool.pose != pose;
        tool.pose = pose;
        let sys = &mut self.sys;
        let found = &mut self.grasp_found;
        // Wake what the tool touches: its own nodes' island and those of the nodes it
        // held before this call and holds after it.
        let wake_held = |sys: &mut System, tool: &Tool| {
            for &slot in tool.slots.iter().take(tool.held.len()) {
                sys.wake_node(sys.attachments.nodes[slot.0 as usize] as usize);
            }
        };
        if changed {
            for &n in &tool.nodes {
                sys.wake_node(n as usize);
            }
            wake_held(sys, tool);
        }
        for (s, &n) in tool.desc.spheres.iter().zip(&tool.nodes) {
            let k = sys.kinematic_slot[n as usize] as usize;
            sys.kinematic_targets[k] = pose.transform(&tool.desc, s.part, s.local);
        }
        let grasped = !tool.grasping && pose.opening < tool.desc.grasp_below;
        if grasped {
            grasp(sys, tool, found);
        } else if tool.grasping && pose.opening > tool.desc.release_above {
            for &slot in &tool.slots {
                let k = slot.0 as usize;
                sys.attachments.active[k] = false;
                sys.attachments.lambdas[k] = 0.0;
            }
            tool.held.clear();
            tool.grasping = false;
        }
        for (k, &(part, local)) in tool.held.iter().enumerate() {
            let slot = tool.slots[k].0 as usize;
            sys.attachments.targets[slot] = pose.transform(&tool.desc, part, local);
        }
        if changed || grasped {
            wake_held(sys, tool);
        }
        sys.refresh_attachment_flag();
        Ok(())
    }

    /// Force (N) and torque (N·m, about the tool's origin) that the tissue exerts on
    /// tool `id` over the last substep: contact impulses on its spheres plus the pull
    /// of its grasp, over Δt². Zero for an unknown tool. Summed in f64 and saturated
    /// at ±`f32::MAX` per component, so it is always finite.
    ///
    /// This is what a haptic device renders (with the sign flipped if it should push
    /// the hand the way the tissue pushes the tool). It is the last substep's value,
    /// not a frame average; `docs/guide.md` discusses smoothing and haptic rates.
    ///
    /// ```
    /// use viscera::geometry::procedural::box_tets;
    /// use viscera::glam::{Quat, Vec3};
    /// use viscera::{Collision, Material, SceneBuilder, ToolDesc, ToolPose};
    ///
    /// // A 2 cm cube standing on its pinned bottom face; a grasper above it, jaws open.
    /// let mesh = box_tets(Vec3::new(-0.01, -0.01, 0.0), Vec3::splat(0.02), [2, 2, 2]);
    /// let mut scene = SceneBuilder::new();
    /// let cube = scene.solid("cube", &mesh, &Material::soft_tissue());
    /// scene.pin_where(cube, |p| p.z < 1e-6);
    /// scene.collide(cube, Collision::surface(0.0005));
    /// let pose = |z: f32, opening: f32| ToolPose {
    ///     position: Vec3::new(0.0, 0.0, z), // the hinge; the jaws point down (−z)
    ///     rotation: Quat::IDENTITY,
    ///     opening, // rad
    /// };
    /// let above = 0.02 + 0.022; // the open jaws' tips 2 mm above the top face
    /// let grasper = scene.tool("grasper", &ToolDesc::grasper(), pose(above, 0.6));
    /// let (mut world, _) = scene.build().unwrap();
    ///
    /// // Press 3 mm into the top face: the tissue pushes the tool up.
    /// for f in 1..=10 {
    ///     world.set_tool_pose(grasper, pose(above - 0.005 * f as f32 / 10.0, 0.6)).unwrap();
    ///     world.step();
    /// }
    /// let (force, _torque) = world.tool_wrench(grasper);
    /// assert!(force.z > 0.0, "pushed up: {force} N");
    ///
    /// // Close the jaws: they grasp the tissue between them.
    /// let low = above - 0.005;
    /// for f in 1..=10 {
    ///     world.set_tool_pose(grasper, pose(low, 0.6 * (1.0 - f as f32 / 10.0))).unwrap();
    ///     world.step();
    /// }
    /// assert!(world.tools()[grasper.0 as usize].grasping);
    ///
    /// // Pull up 1 cm: the held tissue, pinned below, pulls the tool down.
    /// for f in 1..=20 {
    ///     world.set_tool_pose(grasper, pose(low + 0.01 * f as f32 / 20.0, 0.0)).unwrap();
    ///     world.step();
    /// }
    /// let (force, _) = world.tool_wrench(grasper);
    /// assert!(force.z < 0.0, "pulled down: {force} N");
    /// ```
    #[must_use]
    pub fn tool_wrench(&self, id: ToolId) -> (Vec3, Vec3) {
        let Some(tool) = self.tools.get(id.0 as usize) else {
            return (Vec3::ZERO, Vec3::ZERO);
        };
        let dt = f64::from(self.recorded_dt());
        let inv_dt2 = 1.0 / (dt * dt);
        let x = &self.sys.nodes.positions;
        let o = tool.pose.position.as_dvec3();
        let (mut f, mut t) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
        for &n in &tool.nodes {
            let fi = self.sys.impulses[n as usize].as_dvec3() * inv_dt2;
            f += fi;
            t += (x[n as usize].as_dvec3() - o).cross(fi);
        }
        for &slot in tool.slots.iter().take(tool.held.len()) {
            let fi = self.attachment_force(slot).as_dvec3();
            f += fi;
            t += (self.sys.attachments.substep_targets[slot.0 as usize].as_dvec3() - o).cross(fi);
        }
        let sat = |v: glam::DVec3| {
            let m = f64::from(f32::MAX);
            let c = |x: f64| if x.is_nan() { 0.0 } else { x.clamp(-m, m) };
            Vec3::new(c(v.x) as f32, c(v.y) as f32, c(v.z) as f32)
        };
        (sat(f), sat(t))
    }
}

/// Attach the tissue near the jaws of `tool` to its jaws: the movable nodes within
/// `grasp_margin` of a jaw sphere, nearest first (ties by node id), as many as the
/// tool has slots. `found` is the reused candidate list (capacity for the slots plus
/// one, so nothing is allocated): a bounded insertion keeps the nearest, which is
/// what sorting every candidate and keeping the first would give.
fn grasp(sys: &mut System, tool: &mut Tool, found: &mut Vec<(f32, u32, ToolPart)>) {
    let x = &sys.nodes.positions;
    let keep = tool.slots.len();
    found.clear();
    for i in 0..sys.nodes.len() {
        if sys.nodes.inv_masses[i] <= 0.0 {
            continue;
        }
        let mut best: Option<(f32, ToolPart)> = None;
        for (k, sphere) in tool.desc.spheres.iter().enumerate() {
            if sphere.part == ToolPart::Shaft {
                continue;
            }
            let c = x[tool.nodes[k] as usize];
            let gap = (x[i] - c).length() - sphere.radius;
            if gap < tool.desc.grasp_margin && best.is_none_or(|(g, _)| gap < g) {
                best = Some((gap, sphere.part));
            }
        }
        let Some((gap, part)) = best else {
            continue;
        };
        // Nodes come in increasing order, so a tie in the gap goes after the ones
        // already kept, as a sort by (gap, node) would put it.
        let at = found.partition_point(|e| e.0.total_cmp(&gap).is_le());
        if at < keep {
            found.insert(at, (gap, i as u32, part));
            found.truncate(keep);
        }
    }
    tool.held.clear();
    for (k, &(_, node, part)) in found.iter().enumerate() {
        let slot = tool.slots[k].0 as usize;
        let p = x[node as usize];
        let a = &mut sys.attachments;
        a.nodes[slot] = node;
        a.targets[slot] = p;
        a.start_targets[slot] = p;
        a.substep_targets[slot] = p;
        a.lambdas[slot] = 0.0;
        a.active[slot] = true;
        tool.held
            .push((part, tool.pose.inverse_transform(&tool.desc, part, p)));
    }
    tool.grasping = !tool.held.is_empty();
}
