//! The spring arena: nonlinear viscoelastic mass-spring-dampers.
//!
//! See the crate docs ("The model", 1.1) for the law. Each spring optionally carries a
//! Maxwell branch (stiffness `maxwell_stiffness` in series with `maxwell_viscosity`,
//! internal extension `maxwell_state`); a branch with zero stiffness is absent.

use viscera_simd::SpringParams;

/// Index of a spring in a [`Springs`] arena.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct SpringId(pub u32);

/// Structure-of-arrays spring storage. All vectors have the same length.
#[derive(Clone, Debug, Default)]
pub struct Springs {
    /// First endpoint (node index).
    pub a: Vec<u32>,
    /// Second endpoint (node index), never equal to `a`.
    pub b: Vec<u32>,
    /// Rest length (m), > 0.
    pub rest_lengths: Vec<f32>,
    /// Cubic coefficient `k1` (N/m³), ≥ 0.
    pub k1: Vec<f32>,
    /// Linear stiffness `k2` (N/m), ≥ 0.
    pub k2: Vec<f32>,
    /// Kelvin–Voigt dashpot `b1` (N·s/m), ≥ 0.
    pub b1: Vec<f32>,
    /// Maxwell branch stiffness (N/m), 0 when the spring has no branch.
    pub maxwell_stiffness: Vec<f32>,
    /// Maxwell branch dashpot viscosity (N·s/m), > 0 where the branch exists.
    pub maxwell_viscosity: Vec<f32>,
    /// Maxwell branch internal extension `q` (m).
    pub maxwell_state: Vec<f32>,
}

impl Springs {
    /// Number of springs.
    #[must_use]
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// Whether the arena holds no spring.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// Whether any spring has a Maxwell branch.
    #[must_use]
    pub fn has_maxwell(&self) -> bool {
        self.maxwell_stiffness.iter().any(|&k| k > 0.0)
    }

    /// Append a spring.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        a: u32,
        b: u32,
        rest: f32,
        k1: f32,
        k2: f32,
        b1: f32,
        maxwell: (f32, f32),
    ) -> SpringId {
        let id = SpringId(self.a.len() as u32);
        self.a.push(a);
        self.b.push(b);
        self.rest_lengths.push(rest);
        self.k1.push(k1);
        self.k2.push(k2);
        self.b1.push(b1);
        self.maxwell_stiffness.push(maxwell.0);
        self.maxwell_viscosity.push(maxwell.1);
        self.maxwell_state.push(0.0);
        id
    }

    /// The parameter slices in the form the kernels take.
    #[must_use]
    pub fn params(&self) -> SpringParams<'_> {
        SpringParams {
            a: &self.a,
            b: &self.b,
            rest: &self.rest_lengths,
            k1: &self.k1,
            k2: &self.k2,
            b1: &self.b1,
        }
    }
}
