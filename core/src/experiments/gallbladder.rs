//! Placeholder.
use super::Experiment;
/// Gallbladder volume.
#[must_use]
pub fn gallbladder_volume() -> Experiment { Experiment::default() }
