//! The seed paper's experiments, reproduced (docs/experiments.md).
//!
//! Each experiment builds its scene, runs it and returns an [`Experiment`]: one
//! [`Series`] per parameter value (time series in SI units), summary figures, and the
//! acceptance checks the project holds the model to, each with the numbers it was
//! decided on. The command line (`viscera experiment NAME`) prints these; the
//! integration tests assert the checks.

mod beam;
mod cube;
mod gallbladder;
mod recovery;
pub mod stress;

pub use beam::beam_volume;
pub use cube::{
    creep, cube_material, cube_scene, cube_settings, cubic_start, half_decay, linear_middle,
    nonlinearity, nonlinearity_slopes, relaxation, CUBE_CELLS, CUBE_EDGE, NONLINEARITY_STROKE,
};
pub use gallbladder::gallbladder_volume;
pub use gallbladder::{PRESS_FROM, PRESS_TO};
pub use recovery::{
    max_error, recovery, recovery_material, recovery_scene, RecoveryBody, RecoveryScene,
    RecoveryStart, RECOVERY_SECONDS, RECOVERY_SEEDS,
};

/// A scalar parameter of a series.
#[derive(Clone, Debug, PartialEq)]
pub enum Param {
    /// A number (SI units).
    Num(f64),
    /// A flag.
    Bool(bool),
    /// A label.
    Text(String),
}

/// One run of an experiment: its parameters and its sampled columns.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Parameters, in output order.
    pub params: Vec<(&'static str, Param)>,
    /// Columns of equal length, in output order.
    pub columns: Vec<(&'static str, Vec<f64>)>,
}

impl Series {
    /// The column called `name`.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, c)| c.as_slice())
    }
}

/// One acceptance check.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// What is checked.
    pub name: String,
    /// Whether it holds.
    pub passed: bool,
    /// The numbers it was decided on.
    pub detail: String,
}

/// The result of an experiment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Experiment {
    /// Experiment name (as on the command line).
    pub name: &'static str,
    /// One series per parameter value.
    pub series: Vec<Series>,
    /// Summary figures (name, value), SI units.
    pub summary: Vec<(String, f64)>,
    /// Acceptance checks.
    pub checks: Vec<Check>,
}

impl Experiment {
    /// Whether every check passed.
    #[must_use]
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }

    /// The summary figure called `name`.
    #[must_use]
    pub fn figure(&self, name: &str) -> Option<f64> {
        self.summary
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
    }

    fn check(&mut self, name: impl Into<String>, passed: bool, detail: impl Into<String>) {
        self.checks.push(Check {
            name: name.into(),
            passed,
            detail: detail.into(),
        });
    }
}

/// Names of all experiments, in the order `run` knows them.
pub const NAMES: [&str; 6] = [
    "nonlinearity",
    "creep",
    "relaxation",
    "beam-volume",
    "gallbladder-volume",
    "recovery",
];

/// Run the experiment called `name`, or `None` if there is no such experiment.
#[must_use]
pub fn run(name: &str) -> Option<Experiment> {
    Some(match name {
        "nonlinearity" => nonlinearity(),
        "creep" => creep(),
        "relaxation" => relaxation(),
        "beam-volume" => beam_volume(),
        "gallbladder-volume" => gallbladder_volume(),
        "recovery" => recovery(),
        _ => return None,
    })
}

/// Linear interpolation of `ys` over increasing `xs` at `x` (clamped at the ends).
#[must_use]
pub fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    if x <= xs[0] {
        return ys[0];
    }
    for k in 1..xs.len() {
        if x <= xs[k] {
            let t = (x - xs[k - 1]) / (xs[k] - xs[k - 1]).max(f64::MIN_POSITIVE);
            return ys[k - 1] + t * (ys[k] - ys[k - 1]);
        }
    }
    ys[ys.len() - 1]
}
