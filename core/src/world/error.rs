//! The world's errors.

use crate::solver::SettingsError;

/// A reference to something that does not exist in the world.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// No such node.
    #[error("node {node} does not exist (the world has {count} nodes)")]
    NoSuchNode {
        /// The node.
        node: u32,
        /// Node count.
        count: usize,
    },
    /// The node is not kinematic.
    #[error("node {node} is not kinematic")]
    NotKinematic {
        /// The node.
        node: u32,
    },
    /// No such attachment.
    #[error("attachment {id} does not exist (the world has {count})")]
    NoSuchAttachment {
        /// The attachment.
        id: u32,
        /// Attachment count.
        count: usize,
    },
    /// A slice of the wrong length.
    #[error("{what}: expected {expected} entries, got {got}")]
    WrongLength {
        /// What was given.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// No such tool.
    #[error("tool {tool} does not exist (the world has {count})")]
    NoSuchTool {
        /// The tool.
        tool: u32,
        /// Tool count.
        count: usize,
    },
    /// No such plane.
    #[error("plane {plane} does not exist (the world has {count})")]
    NoSuchPlane {
        /// The plane.
        plane: usize,
        /// Plane count.
        count: usize,
    },
    /// A non-finite vector was given.
    #[error("{what} must be finite")]
    NonFinite {
        /// What was given.
        what: &'static str,
    },
    /// Bad settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
}
