//! Errors and notes of scene building.

use crate::solver::SettingsError;

/// Kind of mesh element an error refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElementKind {
    /// A tetrahedron of a solid body.
    Tet,
    /// A triangle of a hollow body.
    Triangle,
    /// An edge given to a custom body.
    Edge,
}

impl std::fmt::Display for ElementKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Tet => "tet",
            Self::Triangle => "triangle",
            Self::Edge => "edge",
        })
    }
}

/// Why a scene could not be built. Every variant names the body (index and name) and
/// the element or node at fault; node and element numbers are the body's own (the
/// indices of the mesh the caller passed in).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// A material parameter out of range.
    #[error("body {body} '{name}': material field `{field}` = {value} {reason}")]
    InvalidMaterial {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// Field name.
        field: &'static str,
        /// Its value.
        value: f32,
        /// The requirement.
        reason: &'static str,
    },
    /// A body with no nodes or no elements.
    #[error("body {body} '{name}': it has no {what}")]
    EmptyBody {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// What is missing.
        what: &'static str,
    },
    /// A node position with a NaN or infinite coordinate.
    #[error("body {body} '{name}': node {node} has a non-finite position")]
    NonFinitePosition {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// Node (body-local).
        node: u32,
    },
    /// An element refers to a node that does not exist.
    #[error("body {body} '{name}': {kind} {element} refers to node {node}, but the body has {node_count} nodes")]
    IndexOutOfRange {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// Element kind.
        kind: ElementKind,
        /// Element index.
        element: usize,
        /// The bad node index.
        node: u32,
        /// Number of nodes of the body.
        node_count: usize,
    },
    /// An element lists the same node twice.
    #[error("body {body} '{name}': {kind} {element} lists node {node} more than once")]
    DuplicateNode {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// Element kind.
        kind: ElementKind,
        /// Element index.
        element: usize,
        /// The repeated node.
        node: u32,
    },
    /// Two nodes joined by a spring edge sit at the same point.
    #[error("body {body} '{name}': the spring between nodes {a} and {b} has zero length (the nodes coincide)")]
    ZeroLengthSpring {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// First node.
        a: u32,
        /// Second node.
        b: u32,
    },
    /// A tet whose volume is below the tolerance (`|6V| < 1e-6 ℓ³`, ℓ its mean edge).
    #[error("body {body} '{name}': tet {tet} is degenerate (volume {volume:e} m³)")]
    DegenerateTet {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// Tet index.
        tet: usize,
        /// Its signed volume (m³).
        volume: f32,
    },
    /// A triangle whose area is below the tolerance (`2A < 1e-6 ℓ²`).
    #[error("body {body} '{name}': triangle {triangle} is degenerate (area {area:e} m²)")]
    DegenerateTriangle {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// Triangle index.
        triangle: usize,
        /// Its area (m²).
        area: f32,
    },
    /// A node that no element uses (it would have no mass).
    #[error("body {body} '{name}': node {node} belongs to no element")]
    UnusedNode {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// The node.
        node: u32,
    },
    /// A global-volume body whose surface has a boundary edge.
    #[error("body {body} '{name}': surface is open: edge ({}, {}) belongs to one triangle only", edge[0], edge[1])]
    OpenSurface {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// The boundary edge.
        edge: [u32; 2],
    },
    /// A global-volume body whose surface has an edge shared by more than two triangles.
    #[error("body {body} '{name}': surface is non-manifold: edge ({}, {}) belongs to {triangles} triangles", edge[0], edge[1])]
    NonManifoldSurface {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// The edge.
        edge: [u32; 2],
        /// How many triangles share it.
        triangles: usize,
    },
    /// A triangle wound against its neighbour (they traverse a shared edge the same way).
    #[error("body {body} '{name}': triangle {triangle} is wound against triangle {other} across edge ({}, {})", edge[0], edge[1])]
    InconsistentWinding {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// The triangle found second.
        triangle: usize,
        /// The triangle it disagrees with.
        other: usize,
        /// The shared edge, as both traverse it.
        edge: [u32; 2],
    },
    /// A node mass override that is not finite and positive.
    #[error(
        "body {body} '{name}': node {node} was given mass {mass} kg; masses must be finite and > 0"
    )]
    InvalidMass {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// The node.
        node: u32,
        /// The mass given (kg).
        mass: f32,
    },
    /// A node named by a pin, load, attachment or kinematic mark does not exist.
    #[error("body {body} '{name}': {what} names node {node}, but the body has {node_count} nodes")]
    NodeOutOfRange {
        /// Body index.
        body: u32,
        /// Body name.
        name: String,
        /// What named it ("pin", "load", ...).
        what: &'static str,
        /// The bad node.
        node: u32,
        /// Number of nodes of the body.
        node_count: usize,
    },
    /// A body index that does not exist.
    #[error("{what} names body {body}, but the scene has {body_count} bodies")]
    BodyOutOfRange {
        /// What named it.
        what: &'static str,
        /// The bad body index.
        body: u32,
        /// Number of bodies.
        body_count: usize,
    },
    /// A non-finite or negative value given to a load, attachment or plane.
    #[error("{what}: {reason}")]
    InvalidValue {
        /// The item ("load on body 0 node 3", ...).
        what: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// Bad solver settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
}

/// Things the builder changed or noticed while building, that did not stop it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BuildReport {
    /// Tets given with negative orientation and re-oriented: (body, tet).
    pub reoriented_tets: Vec<(u32, usize)>,
    /// Closed surfaces given wound inward and flipped: body.
    pub flipped_surfaces: Vec<u32>,
    /// Human-readable warnings (e.g. a spring pass past its explicit stability bound).
    pub warnings: Vec<String>,
}

impl BuildReport {
    /// Everything in the report as lines of text: one per body with re-oriented tets,
    /// one per flipped surface, then the warnings.
    #[must_use]
    pub fn lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        let mut bodies: Vec<u32> = self.reoriented_tets.iter().map(|&(b, _)| b).collect();
        bodies.dedup();
        for b in bodies {
            let n = self.reoriented_tets.iter().filter(|t| t.0 == b).count();
            lines.push(format!(
                "body {b}: {n} tets were given with negative orientation and turned"
            ));
        }
        for b in &self.flipped_surfaces {
            lines.push(format!(
                "body {b}: the surface was wound inward and has been flipped"
            ));
        }
        lines.extend(self.warnings.iter().cloned());
        lines
    }
}
