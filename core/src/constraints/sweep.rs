//! How a sweep over one constraint kind is run: the solver variant ([`Solver`]), the
//! kernels ([`Kernels`]), and the order of a sweep's parts, in one place for every
//! kind.
//!
//! A sweep of a coloured kind has up to two parts: the Gauss–Seidel part (the colours
//! in order; for [`Solver::Hybrid`] only the colours of at least
//! [`HYBRID_MIN_COLOUR`] constraints) and the Jacobi part (for [`Solver::Jacobi`]
//! every constraint of the kind, for the hybrid the rest, [`jacobi_ranges`]).
//! [`parts`] gives them in the order a sweep runs them: Gauss–Seidel first, and for a
//! backward sweep (the colours last to first, which a symmetric sweep appends to a
//! forward one) Jacobi first, so that a forward sweep and a backward one make a
//! palindrome. Each kind maps a part onto its own kernel, generic over the lane
//! width, and the crate-private macro `with_lanes!` turns the [`Kernels`] setting
//! into that width (`f32` or `viscera_simd::f32x8`), here and nowhere else.

/// How the projection sweeps solve the internal constraints (an island's spring
/// constraints, strain limits and tet volumes; see [`crate::solver`], "Solver
/// variants", for the maths). The coupling constraints (attachments, contacts, planes)
/// are Gauss–Seidel in every variant, and a hollow organ's global surface volume is the
/// same simultaneous update in every variant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Solver {
    /// Coloured Gauss–Seidel: each colour's constraints see the corrections of the
    /// colours before them (the overflow colour one constraint at a time).
    #[default]
    GaussSeidel,
    /// Jacobi with averaging: every constraint of a kind's pass is solved from the
    /// positions at the pass's start (with each node's mass split among the pass's
    /// constraints that touch it), and each node moves by the mean of its corrections.
    Jacobi,
    /// Gauss–Seidel over the colours of at least [`HYBRID_MIN_COLOUR`] constraints, then
    /// one Jacobi pass over the shorter colours and the overflow colour of the kind.
    Hybrid,
}

/// The shortest colour [`Solver::Hybrid`] projects by Gauss–Seidel: 32 constraints,
/// four full chunks of eight lanes. A shorter colour keeps the lanes of at most three
/// chunks busy, costs a loop, a gather and a write-back per chunk for little work,
/// and lies far under the length a colour needs to be spread over threads
/// ([`viscera_simd::PARALLEL_COLOUR`]); greedy colouring leaves such colours, and the
/// overflow colour (projected one constraint at a time by Gauss–Seidel), at the end of
/// the order. Gathered into one Jacobi pass they fill whole chunks, need no ordering
/// and can be split across threads when there are many.
pub const HYBRID_MIN_COLOUR: usize = 32;

/// Which implementation of the hot kernels the step uses.
///
/// Both walk the constraints in the same (coloured) order with the same arithmetic,
/// so they give bit-identical results; the scalar path is the reference the SIMD
/// path is tested against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Kernels {
    /// One element at a time.
    Scalar,
    /// Eight elements per instruction (`wide::f32x8`).
    #[default]
    Simd,
}

crate::names::settings_names!(Solver, "solver", [GaussSeidel => "gauss_seidel", Jacobi => "jacobi", Hybrid => "hybrid"]);
crate::names::settings_names!(Kernels, "kernels", [Scalar => "scalar", Simd => "simd"]);

/// Run `$body` with `$L` the lane type that `$kernels` (a [`Kernels`]) names: `f32` for
/// [`Kernels::Scalar`], `viscera_simd::f32x8` for [`Kernels::Simd`]. The one place
/// where the setting becomes a lane width; a caller writes
/// `with_lanes!(kernels, L => kn::project_tets::<L>(…))`.
macro_rules! with_lanes {
    ($kernels:expr, $L:ident => $body:expr) => {
        match $kernels {
            $crate::constraints::sweep::Kernels::Scalar => {
                type $L = f32;
                $body
            }
            $crate::constraints::sweep::Kernels::Simd => {
                type $L = ::viscera_simd::f32x8;
                $body
            }
        }
    };
}
pub(crate) use with_lanes;

/// One part of a sweep (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Gauss–Seidel over the colours of at least `min_colour` constraints (0: every
    /// colour), in colour order.
    GaussSeidel {
        /// The shortest colour taken.
        min_colour: usize,
    },
    /// One Jacobi pass over the constraints [`jacobi_ranges`] gives.
    Jacobi,
}

/// The parts of one sweep for `solver`, in the order they run (`backward`: the sweep
/// takes its colours last to first, and runs its Jacobi part first).
#[must_use]
pub fn parts(solver: Solver, backward: bool) -> [Option<Part>; 2] {
    let (gs, jacobi) = match solver {
        Solver::GaussSeidel => (Some(Part::GaussSeidel { min_colour: 0 }), None),
        Solver::Jacobi => (None, Some(Part::Jacobi)),
        Solver::Hybrid => (
            Some(Part::GaussSeidel {
                min_colour: HYBRID_MIN_COLOUR,
            }),
            Some(Part::Jacobi),
        ),
    };
    if backward {
        [jacobi, gs]
    } else {
        [gs, jacobi]
    }
}

/// The constraint ranges a Jacobi pass of `solver` takes from a set of `len` constraints
/// coloured as `colours` (colour `c` is `colours[c]..colours[c + 1]`, the colours from
/// `serial_from` on are the overflow colour): all of them for [`Solver::Jacobi`];
/// for [`Solver::Hybrid`] the colours shorter than [`HYBRID_MIN_COLOUR`]
/// and the overflow colour, neighbours merged; none for Gauss–Seidel. An uncoloured
/// set (`colours` empty) counts as one overflow colour.
#[must_use]
pub fn jacobi_ranges(
    solver: Solver,
    colours: &[u32],
    serial_from: usize,
    len: usize,
) -> Vec<std::ops::Range<usize>> {
    match solver {
        Solver::GaussSeidel => Vec::new(),
        Solver::Jacobi => std::iter::once(0..len).collect(),
        Solver::Hybrid => {
            let coloured = colours.last().map(|&c| c as usize) == Some(len);
            if !coloured {
                return std::iter::once(0..len).collect();
            }
            let mut out: Vec<std::ops::Range<usize>> = Vec::new();
            for (ci, c) in colours.windows(2).enumerate() {
                let (lo, hi) = (c[0] as usize, c[1] as usize);
                if lo == hi || (ci < serial_from && hi - lo >= HYBRID_MIN_COLOUR) {
                    continue;
                }
                match out.last_mut() {
                    Some(r) if r.end == lo => r.end = hi,
                    _ => out.push(lo..hi),
                }
            }
            out
        }
    }
}
