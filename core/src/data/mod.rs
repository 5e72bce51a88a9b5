//! The data layer: structure-of-arrays arenas for nodes and springs.
//!
//! Each arena is a plural type with one `Vec` per field and `u32` ids. Nothing here
//! knows about constraints or the solver.

mod nodes;
mod springs;

pub use nodes::{NodeId, NodeKind, Nodes};
pub use springs::{SpringId, Springs};
