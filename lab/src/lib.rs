//! # viscera-lab
//!
//! Calibration against the FEM reference and the project's charts, shared by the
//! `viscera` command (`viscera calibrate`, `viscera experiment --png`) and the bench
//! crate (`viscera-bench`, which re-exports these modules under their old paths).
//!
//! - [`liver_fem`]: the seed paper's liver comparison against a finite-element
//!   (Mooney–Rivlin) reference, the set-up the calibration and the bench crate's sweep
//!   are built on;
//! - [`calibrate`]: each model's parameters fitted to that reference
//!   (`docs/calibration.md`), or a tissue's physical constants (`docs/tissue.md`);
//! - [`held_out`]: the fit scored on loads and a mesh outside it;
//! - [`resolution`]: the liver at several mesh sizes, FEM against a [`viscera::Tissue`]
//!   and a per-spring material;
//! - [`plot`]: line plots of an experiment's series or a run's observables, as PNG;
//! - [`font`]: the embedded typeface every chart sets its text in.
//!
//! It depends on the engine (`viscera`, with its `experiments` feature) and the FEM
//! reference (`viscera-fem`), never on the test crate.

pub mod calibrate;
pub mod font;
pub mod held_out;
pub mod liver_fem;
pub mod plot;
pub mod resolution;
