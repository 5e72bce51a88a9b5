//! The solver: settings, the step plan and the step itself.
//!
//! The state the solver advances is a [`System`]: the node and spring arenas and one
//! arena per constraint kind. A [`StepPlan`] records which stages the system needs, so a
//! stage a scene does not use is never entered.

pub mod dashpot;
mod settings;
mod step;

pub use settings::{Dashpot, Kernels, SettingsError, SolverSettings};
pub use step::{StepPlan, System};
