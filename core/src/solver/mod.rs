//! The solver: settings, the state it advances, and one frame stage by stage.
//!
//! The state the solver advances is a [`System`]: the node arena, split into
//! [`Island`]s that each hold their springs and internal constraints, and the arenas
//! of what couples islands (attachments, planes, contacts). A [`StepPlan`] records
//! which stages the system needs, so a stage a scene does not use is never entered.
//!
//! Each concept has its own file:
//!
//! | file | what it holds |
//! |---|---|
//! | [`system`] | [`System`], [`StepPlan`] (whose flags are set only there) |
//! | [`step`] | the frame ([`System::advance`]: plan, step, check, sleep) and its stages ([`System::step`]) |
//! | [`integrator`] | how the springs enter a substep, one seam over [`SpringMode`] |
//! | [`collision`] | the broad phase, the coupling of islands, the contacts' preparation |
//! | [`bound`] | the explicit stability bound: adaptive substepping and [`Stability`], one row-sum routine for both |
//! | [`guard`] | fault containment and the energy check |
//! | [`sleep`] | islands at rest falling asleep and waking |
//! | [`observe`] | what the step leaves to be read (internal forces, counts) |
//! | [`dashpot`] | the implicit dashpot solve |
//! | [`island`] | partitioning into islands, their colourings and scratch |
//!
//! # Solver variants
//! [`SolverSettings::solver`] picks how each projection sweep solves an island's own
//! constraints, kind by kind in the sweep's order: spring constraints (in
//! [`SpringMode::Constraint`]), strain limits, tet volumes. In every variant the
//! constraints that couple islands (attachments, contacts, planes) are then projected
//! by Gauss–Seidel, and a hollow organ's surface volume (one constraint over all its
//! surface nodes, every node moved at once from one gradient evaluation) is the same
//! simultaneous update.
//!
//! - [`Solver::GaussSeidel`]: colour by colour; no two constraints of a colour share a
//!   node, so a colour is solved in lanes from the positions at its start and each
//!   colour sees the corrections of those before it. The overflow colour goes one
//!   constraint at a time.
//! - [`Solver::Jacobi`]: one pass per kind over all of its constraints `P`. With `x`
//!   the positions at the pass's start and `n_k` the number of constraints of `P`
//!   acting on node `k` (every tet or spring constraint touching it; the strain limits
//!   at it that are active at the pass's start), every `c ∈ P` is solved with the
//!   nodes' masses split among those constraints, and every node then takes the mean
//!   of the corrections computed for it:
//!
//!   ```text
//!   Δλ_c = (−C_c(x) − α̃ λ_c − γ ∇C_c·(x − x_prev)) / ((1 + γ) Σ_k n_k w_k |∇_k C_c|² + α̃)
//!   λ_c ← λ_c + Δλ_c                                (a strain limit's clamped to its sign)
//!   x_k ← x_k + (1 / n_k) Σ_{c ∋ k} n_k w_k ∇_k C_c Δλ_c = x_k + w_k Σ_{c ∋ k} ∇_k C_c Δλ_c
//!   ```
//!
//!   No constraint sees another's correction of the same pass. Splitting the masses
//!   (rather than averaging corrections computed with the whole masses) keeps each
//!   `λ` equal to the push that actually moved its nodes, so the pass converges to
//!   Gauss–Seidel's fixed point `C + α̃ λ = 0`; the denominator bounds the coupling
//!   between the constraints at a node, so a pass never overshoots, at the price of
//!   a step of about `1 / n_k` (see [`viscera_simd::jacobi`]). The impulses recorded
//!   for the force read-outs are `Σ_c ∇_k C_c Δλ_c`, what moved node `k` (the reaction
//!   at a node that cannot move).
//! - [`Solver::Hybrid`]: per kind, Gauss–Seidel over the colours of at least
//!   [`HYBRID_MIN_COLOUR`] constraints, then one Jacobi pass (as above, with the
//!   counts taken over that pass) over the shorter colours and the overflow colour.
//!
//! The colouring, the passes' pieces and their per-node sums are fixed by the
//! constraints alone, so every variant gives the same bits for either kernel set and
//! any thread count.

pub mod bound;
pub mod collision;
pub mod dashpot;
pub mod guard;
pub mod integrator;
pub mod island;
pub mod observe;
mod settings;
pub mod sleep;
pub mod step;
pub mod system;
mod views;

pub use bound::Stability;
pub use guard::{Fault, FaultKind};
pub use island::{Elements, Island, IslandPlan};
pub use settings::{
    Dashpot, Kernels, SettingsError, Solver, SolverSettings, SpringMode, DEFAULT_MAX_SUBSTEPS,
    HYBRID_MIN_COLOUR,
};
pub use sleep::SleepParams;
pub use step::{FrameGuards, FrameReport};
pub use system::{NodeFactors, StepPlan, System, PARALLEL_ISLAND};
