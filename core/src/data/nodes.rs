//! The node arena.

use glam::Vec3;

/// Index of a node in a [`Nodes`] arena (and in the world that owns it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(pub u32);

/// How a node moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NodeKind {
    /// Moved by forces and constraints.
    Dynamic,
    /// Held in place: infinite mass, never moves.
    Pinned,
    /// Infinite mass, moved to a target position the caller sets each frame.
    Kinematic,
}

/// Structure-of-arrays node storage. All vectors have the same length.
#[derive(Clone, Debug, Default)]
pub struct Nodes {
    /// Current positions (m).
    pub positions: Vec<Vec3>,
    /// Positions at the start of the current substep (m).
    pub prev_positions: Vec<Vec3>,
    /// Rest (build-time) positions (m).
    pub rest_positions: Vec<Vec3>,
    /// Velocities (m/s).
    pub velocities: Vec<Vec3>,
    /// Lumped masses (kg), > 0 for every node (also pinned and kinematic ones, which
    /// keep their mass for energy and momentum bookkeeping).
    pub masses: Vec<f32>,
    /// Inverse masses (1/kg) used by the solver: `1/mass` for dynamic nodes, 0 for
    /// pinned and kinematic nodes.
    pub inv_masses: Vec<f32>,
    /// Absolute-velocity damping `b0` (N·s/m): force `−b0 v` on the node.
    pub damping: Vec<f32>,
    /// Per-node external forces (N), constant until the caller changes them.
    pub external_forces: Vec<Vec3>,
    /// Motion kind of each node.
    pub kinds: Vec<NodeKind>,
    /// Body each node belongs to.
    pub bodies: Vec<u32>,
}

impl Nodes {
    /// Number of nodes.
    #[must_use]
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the arena holds no node.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Append a node at rest at `x` with mass `mass` (kg) and damping `b0` (N·s/m).
    pub fn push(&mut self, x: Vec3, mass: f32, b0: f32, body: u32) -> NodeId {
        let id = NodeId(self.positions.len() as u32);
        self.positions.push(x);
        self.prev_positions.push(x);
        self.rest_positions.push(x);
        self.velocities.push(Vec3::ZERO);
        self.masses.push(mass);
        self.inv_masses
            .push(if mass > 0.0 { 1.0 / mass } else { 0.0 });
        self.damping.push(b0);
        self.external_forces.push(Vec3::ZERO);
        self.kinds.push(NodeKind::Dynamic);
        self.bodies.push(body);
        id
    }

    /// Make node `i` pinned or kinematic (inverse mass 0) or dynamic again.
    pub fn set_kind(&mut self, i: usize, kind: NodeKind) {
        self.kinds[i] = kind;
        self.inv_masses[i] = match kind {
            NodeKind::Dynamic if self.masses[i] > 0.0 => 1.0 / self.masses[i],
            _ => 0.0,
        };
    }

    /// Positions as a packed `x, y, z` slice for the kernels.
    #[must_use]
    pub fn positions_flat(&self) -> &[f32] {
        bytemuck::cast_slice(&self.positions)
    }

    /// Velocities as a packed `x, y, z` slice for the kernels.
    #[must_use]
    pub fn velocities_flat(&self) -> &[f32] {
        bytemuck::cast_slice(&self.velocities)
    }
}
