//! Tissue materials in physical units, mapped onto each mesh by the builder.
//!
//! A [`Material`] gives per-spring constants (N/m, N·s/m): the same
//! material on a finer mesh is a different, stiffer organ. A [`Tissue`] instead gives
//! what tissue papers report — moduli in Pa, a Prony series, a density in kg/m³ — and
//! the builder turns it into per-edge spring constants and per-tet volume compliances
//! for the mesh at hand ([`map_solid`], [`map_surface`]), so that the body has the same
//! small-strain moduli at every resolution.
//!
//! # Units
//!
//! Moduli and Mooney–Rivlin constants in Pa, times in s, density in kg/m³, thickness in
//! m, the mass-proportional damping rate in 1/s, strains dimensionless.
//!
//! # The mapping (solids)
//!
//! **What springs can carry.** Under an affine deformation with small strain `ε`, a
//! spring of rest length `l` along the unit vector `n` stretches by `e = l nᵀεn` and
//! stores `½ k e²`. A network of springs in a volume `V` therefore has the elasticity
//! tensor
//!
//! ```text
//! C_ijkl = (1/V) Σ_e k_e l_e² n_i n_j n_k n_l,
//! ```
//!
//! which is fully symmetric: a spring network can only be a Cauchy solid, `λ = μ`
//! (Poisson's ratio 1/4). With the edge directions spread evenly over the sphere,
//! `⟨n_x⁴⟩ = 1/5` and `⟨n_x² n_y²⟩ = 1/15`, so `C = S/(15V) (δ_ij δ_kl + δ_ik δ_jl +
//! δ_il δ_jk)` with `S = Σ k_e l_e²`: shear modulus `μ_s = S/(15V)`, bulk modulus
//! `κ_s = λ_s + 2μ_s/3 = 5μ_s/3`, and `κ_s = S/(9V)` for any edge directions (a uniform
//! dilation `ε = s I` stretches every spring by `s l`).
//!
//! So the springs carry the shear modulus `μ` of the tissue, and the tet volume
//! constraints carry the rest of the bulk modulus: per tet, `κ_v = κ − κ_s,t` with
//! `κ_s,t = Σ_{e∈t} k_{e,t} l_e² / (9 V_t)` the bulk modulus of that tet's own share of
//! the spring constants, and the tet's volume compliance is `α = 36 V_t / κ_v` on
//! `C = 6V − 6V_t` (energy `½ κ_v ΔV² / V_t`), as for a [`Material`].
//! A tissue whose `κ` is below `5μ/3` (Poisson's ratio below 1/4) cannot be built this
//! way and is refused by [`Tissue::check`]; a tet whose own spring share is stiffer in
//! bulk than `κ` (possible only with [`SpringMapping::Lloyd`]) gets no volume
//! constraint.
//!
//! **Per-edge constants** ([`SpringMapping`]), each a sum over the tets `t` around the
//! edge of that tet's share `k_{e,t}`:
//!
//! - [`SpringMapping::VolumeWeighted`]: `k_{e,t} = c μ V_t / l_e²`. Each tet has six
//!   edges, so `S = 6 c μ V` and an isotropic network has `μ_s = 6cμ/15`: `c = 5/2`.
//!   Every tet's share then has `κ_s,t = 6cμ/9 = 5μ/3` exactly, so `κ_v = κ − 5μ/3`.
//! - [`SpringMapping::Lloyd`] (after Lloyd, Székely & Harders, IEEE TVCG 2007): per
//!   tet, the six non-negative constants whose stiffness matrix is closest, in the
//!   Frobenius norm, to the tet's linear finite-element stiffness matrix for the
//!   Cauchy solid `λ = μ` (non-negative least squares, Lawson–Hanson). Six springs on a
//!   linear tet are an affine model, so the fit is exact in the tet's six strain modes
//!   only where a Cauchy tensor of the tet's edge directions can match; on a regular
//!   tet it gives `k = 2.4 μ V / l²` (against 2.5 for the volume-weighted rule).
//!
//! Measured (`docs/tissue.md`): the volume-weighted rule is the closer of the two in
//! uniaxial stress and on the liver, and is the default. On Kuhn lattices (the
//! procedural meshes) every local rule is anisotropic: all tets share one body
//! diagonal.
//!
//! Van Gelder's (1998) rule `k = E Σ V_t / l²` is known to be inexact (Baudet et al.,
//! LIRIS 2007–2009); both rules here are derived for the shear modulus and leave the
//! bulk to the volume constraints.
//!
//! # Hollow bodies (membranes)
//!
//! For a triangle surface of wall thickness `h`, the in-plane network of an even
//! spread of directions has `⟨n_x⁴⟩ = 3/8`, `⟨n_x² n_y²⟩ = 1/8`: a 2-D Cauchy solid with
//! `λ₂ = μ₂ = S/(8A)` and plane Young's modulus `E₂ = 8μ₂/3 = S/(3A)`. With
//! `k_{e,T} = c₂ E h A_T / l_e²` (three edges per triangle, `S = 3 c₂ E h A`), matching
//! `E₂ = E h` gives `c₂ = 1`; on an equilateral triangle that is `k = √3 E h / 4`,
//! Lloyd et al.'s value. `E` is the tissue's small-strain Young's modulus. The enclosed
//! volume keeps the global constraint of a hollow [`Material`], with
//! volume compliance `1/κ`.
//!
//! # Viscoelasticity (Prony series)
//!
//! The elastic constants are the *instantaneous* ones (ABAQUS's convention): the shear
//! relaxation modulus is `G(t) = μ (1 − Σ g_i (1 − e^(−t/τ_i)))`. Each spring of
//! constant `k_e` becomes an elastic spring `(1 − Σ g_i) k_e` plus, per term, a Maxwell
//! branch of stiffness `g_i k_e` and viscosity `g_i k_e τ_i` (relaxation time `τ_i`):
//! its slope is `k_e` at `t = 0+` and `(1 − Σ g_i) k_e` at `t = ∞`. A spring of the
//! arena holds one Maxwell branch, so the first term rides on the elastic spring and
//! every further term gets an extra spring on the same edge that has no elastic law
//! and no dashpot (`k1 = k2 = b1 = 0`), only its branch. The bulk stays elastic: the
//! tet volumes do not relax (the springs' own bulk share `5μ/3` does, a 1.7 % part of
//! the liver's `κ`). The branches are explicit forces in both spring modes (their
//! stiffness counts in [`crate::World::stability`]).
//!
//! # The cubic toe
//!
//! With a toe strain `ε* > 0` every spring gets the cubic-then-linear law with
//! `e*_e = ε* l_e` and `k1_e = k2_e / (3 e*_e²)` (the slope is continuous at `e*`);
//! `ε* = 0` gives linear springs (`k1 = 0`). The small-strain moduli above are then the
//! slopes past the toe.
//!
//! ```
//! use viscera::geometry::procedural::box_tets;
//! use viscera::glam::Vec3;
//! use viscera::{SceneBuilder, SolverSettings, SpringMode, Tissue};
//!
//! let liver = Tissue::liver();
//! assert!((liver.elasticity.shear_modulus() - 377.8).abs() < 0.1);
//! let mesh = box_tets(Vec3::ZERO, Vec3::new(0.06, 0.03, 0.03), [4, 2, 2]);
//! let mut scene = SceneBuilder::new();
//! let block = scene.solid("block", &mesh, &liver);
//! scene.pin_where(block, |p| p.x < 1e-6);
//! scene.settings(SolverSettings { spring_mode: SpringMode::Constraint, ..SolverSettings::default() });
//! let (mut world, _) = scene.build().unwrap();
//! world.step();
//! assert!(world.faults().is_empty());
//! assert!(world.bodies()[0].tissue.is_some());
//! ```

use crate::geometry::measure::unique_edges;
use crate::material::{Material, StrainLimit};
use glam::{DVec3, Vec3};

/// The elastic constants of a tissue (all Pa), small-strain or hyperelastic.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Elasticity {
    /// Small-strain Young's modulus `E` (Pa, > 0) and Poisson's ratio `ν`, in
    /// `[1/4, 1/2)` (springs cannot carry a solid below 1/4).
    Young {
        /// Young's modulus (Pa).
        young: f32,
        /// Poisson's ratio.
        poisson: f32,
    },
    /// Shear modulus `μ` and bulk modulus `κ` (Pa), `κ ≥ 5μ/3`.
    ShearBulk {
        /// Shear modulus (Pa), > 0.
        shear: f32,
        /// Bulk modulus (Pa).
        bulk: f32,
    },
    /// Five-constant Mooney–Rivlin (Pa) with a bulk modulus; the small-strain shear
    /// modulus is `μ0 = 2 (c10 + c01)`, which must be > 0. Only the small-strain
    /// moduli enter the springs (the higher constants are not represented).
    MooneyRivlin {
        /// `c10` (Pa).
        c10: f32,
        /// `c01` (Pa).
        c01: f32,
        /// `c20` (Pa).
        c20: f32,
        /// `c11` (Pa).
        c11: f32,
        /// `c02` (Pa).
        c02: f32,
        /// Bulk modulus `κ` (Pa), `≥ 5μ0/3`.
        bulk: f32,
    },
}

impl Elasticity {
    /// Small-strain shear modulus `μ` (Pa).
    #[must_use]
    pub fn shear_modulus(&self) -> f64 {
        match *self {
            Self::Young { young, poisson } => f64::from(young) / (2.0 * (1.0 + f64::from(poisson))),
            Self::ShearBulk { shear, .. } => f64::from(shear),
            Self::MooneyRivlin { c10, c01, .. } => 2.0 * (f64::from(c10) + f64::from(c01)),
        }
    }

    /// Small-strain bulk modulus `κ` (Pa).
    #[must_use]
    pub fn bulk_modulus(&self) -> f64 {
        match *self {
            Self::Young { young, poisson } => {
                f64::from(young) / (3.0 * (1.0 - 2.0 * f64::from(poisson)))
            }
            Self::ShearBulk { bulk, .. } | Self::MooneyRivlin { bulk, .. } => f64::from(bulk),
        }
    }

    /// Small-strain Young's modulus `E = 9κμ / (3κ + μ)` (Pa).
    #[must_use]
    pub fn young_modulus(&self) -> f64 {
        match *self {
            Self::Young { young, .. } => f64::from(young),
            _ => {
                let (mu, k) = (self.shear_modulus(), self.bulk_modulus());
                9.0 * k * mu / (3.0 * k + mu)
            }
        }
    }

    /// Small-strain Poisson's ratio `ν = (3κ − 2μ) / (2 (3κ + μ))`.
    #[must_use]
    pub fn poisson_ratio(&self) -> f64 {
        match *self {
            Self::Young { poisson, .. } => f64::from(poisson),
            _ => {
                let (mu, k) = (self.shear_modulus(), self.bulk_modulus());
                (3.0 * k - 2.0 * mu) / (2.0 * (3.0 * k + mu))
            }
        }
    }
}

/// One term of a Prony series: the fraction `g` of the instantaneous shear modulus that
/// relaxes with time constant `tau`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PronyTerm {
    /// Relaxation fraction `g_i`, in `(0, 1)`; the terms' sum must stay below 1.
    pub g: f32,
    /// Relaxation time `τ_i` (s), > 0.
    pub tau: f32,
}

/// How the per-edge spring constants of a solid are made from its tets (see the
/// [module docs](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum SpringMapping {
    /// `k_e = Σ_{t∋e} (5/2) μ V_t / l_e²`: exact shear modulus for an isotropic spread
    /// of edge directions.
    #[default]
    VolumeWeighted,
    /// Per tet, the non-negative constants that best fit the tet's linear FEM
    /// stiffness matrix of the Cauchy solid `λ = μ` (least squares), summed per edge.
    Lloyd,
}

/// A tissue in physical units; the builder maps it onto each mesh (module docs).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Tissue {
    /// Elastic constants (instantaneous, if there is a Prony series).
    pub elasticity: Elasticity,
    /// Prony series of the shear modulus; empty for an elastic tissue.
    pub prony: Vec<PronyTerm>,
    /// Density (kg/m³), > 0.
    pub density: f32,
    /// Wall thickness (m) of a hollow body (its mass and membrane stiffness), > 0.
    /// Ignored for solids.
    pub thickness: f32,
    /// Mass-proportional damping rate (1/s), ≥ 0: node `i` gets `b0_i = rate × m_i`.
    pub mass_damping: f32,
    /// Stiffness-proportional damping time (s), ≥ 0: each spring's dashpot is
    /// `b1_e = time × k2_e`, `k2_e` its elastic (long-time) linear constant.
    pub stiffness_damping: f32,
    /// Strain limits on the edges, if any.
    pub strain_limit: Option<StrainLimit>,
    /// Toe strain `ε*` of the cubic-then-linear law, ≥ 0 (0: linear springs).
    pub toe_strain: f32,
    /// Pressure factor of a hollow body's global volume (its target is `p` times the
    /// rest volume), > 0.
    pub pressure: f32,
    /// XPBD constraint damping β of the volume and strain constraints, ≥ 0.
    pub constraint_damping: f32,
    /// How a solid's spring constants are made from its tets.
    pub mapping: SpringMapping,
}

impl Default for Tissue {
    fn default() -> Self {
        Self::soft_tissue()
    }
}

/// The seed paper's liver Prony series: `g = (0.235, 0.333)`, `τ = (0.27, 0.03) s`.
pub const LIVER_PRONY: [PronyTerm; 2] = [
    PronyTerm {
        g: 0.235,
        tau: 0.27,
    },
    PronyTerm {
        g: 0.333,
        tau: 0.03,
    },
];

impl Tissue {
    /// The seed paper's liver: five-constant Mooney–Rivlin `c10 = 242.3`,
    /// `c01 = −53.4`, `c20 = 4140.1`, `c11 = −8583.5`, `c02 = 4419.6` Pa
    /// (`μ0 = 377.8 Pa`), bulk modulus `κ = 100 μ0 = 37.78 kPa` (as the FEM reference,
    /// `viscera_fem::MooneyRivlin::liver_default`), the seed's Prony series
    /// ([`LIVER_PRONY`]), density 1000 kg/m³, linear springs, no strain limits, a
    /// mass-proportional damping of 1/s and no spring dashpot (the Prony branches
    /// carry the viscosity).
    #[must_use]
    pub fn liver() -> Self {
        let mu0: f32 = 2.0 * (242.3 - 53.4);
        Self {
            elasticity: Elasticity::MooneyRivlin {
                c10: 242.3,
                c01: -53.4,
                c20: 4140.1,
                c11: -8583.5,
                c02: 4419.6,
                bulk: 100.0 * mu0,
            },
            prony: LIVER_PRONY.to_vec(),
            density: 1000.0,
            thickness: 0.002,
            mass_damping: 1.0,
            stiffness_damping: 0.0,
            strain_limit: None,
            toe_strain: 0.0,
            pressure: 1.0,
            constraint_damping: 0.0,
            mapping: SpringMapping::VolumeWeighted,
        }
    }

    /// The liver with physical constants fitted to the finite-element reference
    /// (`viscera calibrate --tissue`, docs/tissue.md, "Physical constants fitted"):
    /// [`Tissue::liver`] with its small-strain moduli replaced by
    /// `μ = 828.67 Pa`, `κ = 10 196 Pa` (`E = 2.42 kPa`, `ν = 0.460`; factors 2.19 and
    /// 0.270 on the seed's `μ0 = 377.8 Pa`, `κ = 37.78 kPa`), fitted so that the
    /// elastic part (its Prony series removed) mapped onto the procedural liver of 663
    /// nodes (mean edge 16 mm) settles onto the Mooney–Rivlin FEM solution of the same
    /// mesh under three loads (largest FEM displacements 5, 10 and 15 % of the organ's
    /// 0.201 m), in [`crate::SpringMode::Constraint`] at 8 substeps × 4 sweeps.
    ///
    /// Fit error: the settled surface is on average 0.306 % of the organ's size from
    /// the FEM's (0.16, 0.31 and 0.44 % at the three loads; [`Tissue::liver`]: 1.26 %;
    /// the per-spring [`Material::liver_calibrated`]: 0.665 %). Held out, on the
    /// 1968-node mesh (mean edge 10.7 mm) under a 10 % load: 0.368 % (largest
    /// displacement 0.86 of the FEM's), against 0.595 % for
    /// [`Material::liver_calibrated`] (1.16 of the FEM's) and 0.927 % for
    /// [`Tissue::liver`]. The FEM itself is not converged on these meshes (its linear
    /// tets lock at `κ = 100 μ0`), so the fitted moduli are the ones that match *that*
    /// reference at this resolution, not measured tissue constants: the low `κ` takes
    /// up the locking. The Prony series, density and damping are [`Tissue::liver`]'s
    /// (the elastic constants are the instantaneous ones).
    #[must_use]
    pub fn liver_calibrated() -> Self {
        Self {
            elasticity: Elasticity::ShearBulk {
                shear: 828.67,
                bulk: 10_196.0,
            },
            ..Self::liver()
        }
    }

    /// A gallbladder wall, a membrane: Young's modulus 1 MPa at small strain,
    /// Poisson's ratio 0.45, wall 1.5 mm, density 1050 kg/m³, the liver's Prony
    /// series. Uniaxial tests of human gallbladder wall report moduli of the order of
    /// 0.5–2 MPa in the stiffer linear range (Karimi et al., "Measurement of the
    /// uniaxial mechanical properties of rat and human gallbladder", J. Med. Eng.
    /// Technol. 2017), with walls 1–3 mm thick; 1 MPa is a mid value, not a fit. The
    /// enclosed volume is held at bulk modulus `κ = E / (3 (1 − 2ν)) ≈ 3.3 MPa`.
    #[must_use]
    pub fn gallbladder() -> Self {
        Self {
            elasticity: Elasticity::Young {
                young: 1.0e6,
                poisson: 0.45,
            },
            prony: LIVER_PRONY.to_vec(),
            density: 1050.0,
            thickness: 0.0015,
            mass_damping: 1.0,
            stiffness_damping: 0.0,
            strain_limit: None,
            toe_strain: 0.0,
            pressure: 1.0,
            constraint_damping: 0.0,
            mapping: SpringMapping::VolumeWeighted,
        }
    }

    /// A generic soft solid: `E = 3 kPa`, `ν = 0.45`, density 1000 kg/m³, elastic,
    /// mass-proportional damping 1/s, linear springs.
    #[must_use]
    pub fn soft_tissue() -> Self {
        Self {
            elasticity: Elasticity::Young {
                young: 3.0e3,
                poisson: 0.45,
            },
            prony: Vec::new(),
            ..Self::liver()
        }
    }

    /// The body-level fields as a [`Material`]: density, thickness, strain limits,
    /// volume compliance `1/κ`, pressure and constraint damping; its spring fields
    /// (`k1`, `k2`, `b1`, `b0`, the Maxwell branch) are 0, since a tissue body's
    /// springs and node damping come from the mapping, per edge and per node. What a
    /// tissue body's [`crate::world::Body::material`] holds.
    #[must_use]
    pub fn as_material(&self) -> Material {
        Material {
            density: self.density,
            thickness: self.thickness,
            springs: true,
            k1: 0.0,
            k2: 0.0,
            b1: 0.0,
            b0: 0.0,
            maxwell_stiffness: 0.0,
            maxwell_viscosity: 1.0,
            strain_limit: self.strain_limit,
            volume_compliance: Some((1.0 / self.elasticity.bulk_modulus()) as f32),
            pressure: self.pressure,
            constraint_damping: self.constraint_damping,
        }
    }

    /// Long-time over instantaneous shear modulus, `1 − Σ g_i`.
    #[must_use]
    pub fn long_time_ratio(&self) -> f64 {
        1.0 - self.prony.iter().map(|p| f64::from(p.g)).sum::<f64>()
    }

    /// The normalised shear relaxation modulus `G(t)/G(0) = 1 − Σ g_i (1 − e^(−t/τ_i))`.
    #[must_use]
    pub fn relaxation(&self, t: f64) -> f64 {
        1.0 - self
            .prony
            .iter()
            .map(|p| f64::from(p.g) * (1.0 - (-t / f64::from(p.tau)).exp()))
            .sum::<f64>()
    }

    /// Check every field; on failure the name, value and requirement of the first bad
    /// field.
    ///
    /// # Errors
    /// `(field, value, requirement)` of the first field out of range.
    pub fn check(&self) -> Result<(), (&'static str, f32, &'static str)> {
        use crate::material::{nonneg, positive as pos};
        let finite = |name, v: f32| {
            if v.is_finite() {
                Ok(())
            } else {
                Err((name, v, "must be finite"))
            }
        };
        const BELOW: &str = "is below 5/3 of the shear modulus (Poisson's ratio < 1/4): springs alone are that stiff in bulk";
        match self.elasticity {
            Elasticity::Young { young, poisson } => {
                pos("elasticity.young", young)?;
                if !(poisson.is_finite() && (-1.0..0.5).contains(&poisson) && poisson > -1.0) {
                    return Err(("elasticity.poisson", poisson, "must be in (-1, 0.5)"));
                }
                if poisson < 0.25 {
                    return Err((
                        "elasticity.poisson",
                        poisson,
                        "is below 1/4: springs cannot carry such a solid (their network is at 1/4, the volumes only add bulk)",
                    ));
                }
            }
            Elasticity::ShearBulk { shear, bulk } => {
                pos("elasticity.shear", shear)?;
                pos("elasticity.bulk", bulk)?;
                if f64::from(bulk) < 5.0 / 3.0 * f64::from(shear) * (1.0 - 1e-6) {
                    return Err(("elasticity.bulk", bulk, BELOW));
                }
            }
            Elasticity::MooneyRivlin {
                c10,
                c01,
                c20,
                c11,
                c02,
                bulk,
            } => {
                finite("elasticity.c10", c10)?;
                finite("elasticity.c01", c01)?;
                finite("elasticity.c20", c20)?;
                finite("elasticity.c11", c11)?;
                finite("elasticity.c02", c02)?;
                let mu0 = 2.0 * (c10 + c01);
                if !(mu0.is_finite() && mu0 > 0.0) {
                    return Err((
                        "elasticity.c10 + c01",
                        c10 + c01,
                        "must be > 0 (the small-strain shear modulus is 2 (c10 + c01))",
                    ));
                }
                pos("elasticity.bulk", bulk)?;
                if f64::from(bulk) < 5.0 / 3.0 * f64::from(mu0) * (1.0 - 1e-6) {
                    return Err(("elasticity.bulk", bulk, BELOW));
                }
            }
        }
        let mut sum = 0.0_f64;
        for p in &self.prony {
            if !(p.g.is_finite() && p.g > 0.0 && p.g < 1.0) {
                return Err(("prony.g", p.g, "must be in (0, 1)"));
            }
            pos("prony.tau", p.tau)?;
            sum += f64::from(p.g);
        }
        if sum >= 1.0 {
            return Err((
                "prony.g",
                sum as f32,
                "sums to 1 or more: nothing would be left at long times",
            ));
        }
        pos("density", self.density)?;
        pos("thickness", self.thickness)?;
        nonneg("mass_damping", self.mass_damping)?;
        nonneg("stiffness_damping", self.stiffness_damping)?;
        if let Some(s) = self.strain_limit {
            s.check()?;
        }
        nonneg("toe_strain", self.toe_strain)?;
        pos("pressure", self.pressure)?;
        nonneg("constraint_damping", self.constraint_damping)?;
        Ok(())
    }

    /// The springs of one edge of instantaneous linear constant `k` (N/m) and rest
    /// length `rest` (m): the elastic spring (with the first Prony term's branch) and
    /// one Maxwell-only spring per further term (module docs).
    #[must_use]
    pub fn edge_springs(&self, k: f32, rest: f32) -> EdgeSprings {
        let k = f64::from(k);
        let k2 = k * self.long_time_ratio();
        let k1 = if self.toe_strain > 0.0 {
            let e = f64::from(self.toe_strain) * f64::from(rest);
            k2 / (3.0 * e * e)
        } else {
            0.0
        };
        let branch = |p: &PronyTerm| {
            let km = f64::from(p.g) * k;
            ((km) as f32, (km * f64::from(p.tau)) as f32)
        };
        let mut terms = self.prony.iter();
        let first = terms.next().map_or((0.0, 1.0), branch);
        EdgeSprings {
            k1: k1 as f32,
            k2: k2 as f32,
            b1: (f64::from(self.stiffness_damping) * k2) as f32,
            maxwell: first,
            extra: terms.map(branch).collect(),
        }
    }
}

/// The springs the builder puts on one edge of a tissue body.
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeSprings {
    /// Cubic coefficient (N/m³).
    pub k1: f32,
    /// Linear (long-time) stiffness (N/m).
    pub k2: f32,
    /// Dashpot (N·s/m).
    pub b1: f32,
    /// The first Prony term's Maxwell branch (stiffness N/m, viscosity N·s/m); stiffness
    /// 0 when there is none.
    pub maxwell: (f32, f32),
    /// The further terms' branches, each on a spring of its own on the same edge.
    pub extra: Vec<(f32, f32)>,
}

/// A tissue mapped onto one mesh: the per-edge spring constants and, for solids, the
/// per-tet bulk modulus the volume constraints carry.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshConstants {
    /// The mesh's unique edges `[i, j]`, `i < j`, sorted.
    pub edges: Vec<[u32; 2]>,
    /// Instantaneous linear constant `k_e` (N/m) of each edge.
    pub stiffness: Vec<f32>,
    /// Bulk modulus `κ_v` (Pa) left to each tet's volume constraint (solids; empty for
    /// surfaces); 0 where the tet gets none.
    pub tet_bulk: Vec<f32>,
}

/// The six edges of a tet as corner pairs, in the order the fit uses.
const TET_EDGES: [[usize; 2]; 6] = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];

fn wide(p: Vec3) -> DVec3 {
    p.as_dvec3()
}

/// The tissue mapped onto a tet mesh (module docs). Indices must be in range and tets
/// non-degenerate (the builder checks both first); a degenerate tet contributes
/// nothing.
#[must_use]
pub fn map_solid(tissue: &Tissue, positions: &[Vec3], tets: &[[u32; 4]]) -> MeshConstants {
    let mu = tissue.elasticity.shear_modulus();
    let kappa = tissue.elasticity.bulk_modulus();
    let edges = unique_edges(tets);
    let mut k = vec![0.0_f64; edges.len()];
    let mut tet_bulk = Vec::with_capacity(tets.len());
    for t in tets {
        let p = t.map(|i| wide(positions[i as usize]));
        let v = (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]).abs() / 6.0;
        if !(v.is_finite() && v > 0.0) {
            tet_bulk.push(0.0);
            continue;
        }
        let share = match tissue.mapping {
            SpringMapping::VolumeWeighted => {
                TET_EDGES.map(|[a, b]| 2.5 * mu * v / (p[b] - p[a]).length_squared())
            }
            SpringMapping::Lloyd => lloyd_tet(p, mu),
        };
        let mut s = 0.0;
        for (n, &[a, b]) in TET_EDGES.iter().enumerate() {
            let (i, j) = (t[a].min(t[b]), t[a].max(t[b]));
            if let Ok(e) = edges.binary_search(&[i, j]) {
                k[e] += share[n];
            }
            s += share[n] * (p[b] - p[a]).length_squared();
        }
        let kappa_s = s / (9.0 * v);
        tet_bulk.push((kappa - kappa_s).max(0.0) as f32);
    }
    MeshConstants {
        edges,
        stiffness: k.into_iter().map(|k| k as f32).collect(),
        tet_bulk,
    }
}

/// The tissue mapped onto a triangle surface of wall thickness `tissue.thickness`
/// (module docs): `k_e = Σ_{T∋e} E h A_T / l_e²`.
#[must_use]
pub fn map_surface(tissue: &Tissue, positions: &[Vec3], triangles: &[[u32; 3]]) -> MeshConstants {
    let eh = tissue.elasticity.young_modulus() * f64::from(tissue.thickness);
    let edges = unique_edges(triangles);
    let mut k = vec![0.0_f64; edges.len()];
    for t in triangles {
        let p = t.map(|i| wide(positions[i as usize]));
        let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
        if !(area.is_finite() && area > 0.0) {
            continue;
        }
        for (a, b) in [(0, 1), (0, 2), (1, 2)] {
            let (i, j) = (t[a].min(t[b]), t[a].max(t[b]));
            if let Ok(e) = edges.binary_search(&[i, j]) {
                k[e] += eh * area / (p[b] - p[a]).length_squared();
            }
        }
    }
    MeshConstants {
        edges,
        stiffness: k.into_iter().map(|k| k as f32).collect(),
        tet_bulk: Vec::new(),
    }
}

/// Lloyd et al.'s fit on one tet: the six non-negative spring constants whose
/// stiffness matrix is nearest (Frobenius) the linear tet's for `λ = μ`.
fn lloyd_tet(p: [DVec3; 4], mu: f64) -> [f64; 6] {
    // Shape-function gradients: g_a = ∇N_a.
    let d = [p[1] - p[0], p[2] - p[0], p[3] - p[0]];
    let six_v = d[0].cross(d[1]).dot(d[2]);
    let v = six_v.abs() / 6.0;
    let g1 = d[1].cross(d[2]) / six_v;
    let g2 = d[2].cross(d[0]) / six_v;
    let g3 = d[0].cross(d[1]) / six_v;
    let g = [-(g1 + g2 + g3), g1, g2, g3];
    let lambda = mu;
    // FEM stiffness, 12 × 12: K_ab,ij = V (λ g_a,i g_b,j + μ g_a,j g_b,i + μ δ_ij g_a·g_b).
    let mut kf = [[0.0_f64; 12]; 12];
    for a in 0..4 {
        for b in 0..4 {
            let ga = g[a].to_array();
            let gb = g[b].to_array();
            let dot = g[a].dot(g[b]);
            for i in 0..3 {
                for j in 0..3 {
                    let mut s = lambda * ga[i] * gb[j] + mu * ga[j] * gb[i];
                    if i == j {
                        s += mu * dot;
                    }
                    kf[3 * a + i][3 * b + j] = v * s;
                }
            }
        }
    }
    // Unit springs' matrices: blocks ±n nᵀ.
    let unit = |e: usize| -> [[f64; 12]; 12] {
        let [a, b] = TET_EDGES[e];
        let n = (p[b] - p[a]).normalize().to_array();
        let mut m = [[0.0; 12]; 12];
        for i in 0..3 {
            for j in 0..3 {
                let s = n[i] * n[j];
                m[3 * a + i][3 * a + j] = s;
                m[3 * b + i][3 * b + j] = s;
                m[3 * a + i][3 * b + j] = -s;
                m[3 * b + i][3 * a + j] = -s;
            }
        }
        m
    };
    let mats: Vec<[[f64; 12]; 12]> = (0..6).map(unit).collect();
    let inner = |x: &[[f64; 12]; 12], y: &[[f64; 12]; 12]| -> f64 {
        x.iter()
            .zip(y)
            .map(|(r, s)| r.iter().zip(s).map(|(a, b)| a * b).sum::<f64>())
            .sum()
    };
    let mut gram = [[0.0; 6]; 6];
    let mut rhs = [0.0; 6];
    for e in 0..6 {
        rhs[e] = inner(&mats[e], &kf);
        for f in 0..6 {
            gram[e][f] = inner(&mats[e], &mats[f]);
        }
    }
    nnls(&gram, &rhs)
}

/// Solve `G x = b` for `x` on the index set `set` (others 0); `None` if singular.
fn solve_subset(gram: &[[f64; 6]; 6], rhs: &[f64; 6], set: &[bool; 6]) -> Option<[f64; 6]> {
    let idx: Vec<usize> = (0..6).filter(|&i| set[i]).collect();
    let n = idx.len();
    let mut a = vec![vec![0.0; n + 1]; n];
    for (r, &i) in idx.iter().enumerate() {
        for (c, &j) in idx.iter().enumerate() {
            a[r][c] = gram[i][j];
        }
        a[r][n] = rhs[i];
    }
    for c in 0..n {
        let piv = (c..n).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))?;
        if a[piv][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, piv);
        let pivot_row = a[c].clone();
        for (r, row) in a.iter_mut().enumerate() {
            if r != c {
                let f = row[c] / pivot_row[c];
                for (v, p) in row.iter_mut().zip(&pivot_row).skip(c) {
                    *v -= f * p;
                }
            }
        }
    }
    let mut x = [0.0; 6];
    for (r, &i) in idx.iter().enumerate() {
        x[i] = a[r][n] / a[r][r];
    }
    Some(x)
}

/// Non-negative least squares on the normal equations `G x = b` (Lawson–Hanson).
fn nnls(gram: &[[f64; 6]; 6], rhs: &[f64; 6]) -> [f64; 6] {
    let scale = (0..6).map(|i| gram[i][i]).fold(0.0, f64::max).max(1e-300);
    let tol = 1e-12 * scale * rhs.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-300);
    let mut x = [0.0_f64; 6];
    let mut passive = [false; 6];
    for _ in 0..30 {
        let w: [f64; 6] =
            std::array::from_fn(|i| rhs[i] - (0..6).map(|j| gram[i][j] * x[j]).sum::<f64>());
        let Some(j) = (0..6)
            .filter(|&i| !passive[i] && w[i] > tol)
            .max_by(|&a, &b| w[a].total_cmp(&w[b]))
        else {
            break;
        };
        passive[j] = true;
        for _ in 0..30 {
            let Some(z) = solve_subset(gram, rhs, &passive) else {
                return x;
            };
            if (0..6).all(|i| !passive[i] || z[i] > 0.0) {
                x = z;
                break;
            }
            let mut alpha = 1.0_f64;
            for i in 0..6 {
                if passive[i] && z[i] <= 0.0 {
                    alpha = alpha.min(x[i] / (x[i] - z[i]));
                }
            }
            for i in 0..6 {
                x[i] += alpha * (z[i] - x[i]);
                if passive[i] && x[i] <= 1e-15 * scale {
                    passive[i] = false;
                    x[i] = 0.0;
                }
            }
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A regular tet of edge `l`: the corners (1,1,1), (1,−1,−1), (−1,1,−1),
    /// (−1,−1,1) scaled, edge `2√2 s`.
    fn regular(l: f32) -> Vec<Vec3> {
        let s = l / (2.0 * 2.0_f32.sqrt());
        vec![
            Vec3::new(1.0, 1.0, 1.0) * s,
            Vec3::new(1.0, -1.0, -1.0) * s,
            Vec3::new(-1.0, 1.0, -1.0) * s,
            Vec3::new(-1.0, -1.0, 1.0) * s,
        ]
    }

    fn shear_bulk(mu: f32, kappa: f32, mapping: SpringMapping) -> Tissue {
        Tissue {
            elasticity: Elasticity::ShearBulk {
                shear: mu,
                bulk: kappa,
            },
            mapping,
            ..Tissue::soft_tissue()
        }
    }

    /// Hand derivation (module docs): a regular tet of edge `l`, volume
    /// `l³ / (6√2)`; volume-weighted `k = (5/2) μ V / l²` on each edge, `κ_v = κ − 5μ/3`.
    #[test]
    fn regular_tet_volume_weighted() {
        let l = 0.01_f32;
        let (mu, kappa) = (1000.0_f32, 50_000.0_f32);
        let c = map_solid(
            &shear_bulk(mu, kappa, SpringMapping::VolumeWeighted),
            &regular(l),
            &[[0, 1, 2, 3]],
        );
        let v = f64::from(l).powi(3) / (6.0 * 2.0_f64.sqrt());
        let want = 2.5 * f64::from(mu) * v / f64::from(l).powi(2);
        assert_eq!(c.edges.len(), 6);
        for k in &c.stiffness {
            assert!((f64::from(*k) / want - 1.0).abs() < 1e-5, "{k} vs {want}");
        }
        let kv = f64::from(kappa) - 5.0 / 3.0 * f64::from(mu);
        assert!((f64::from(c.tet_bulk[0]) / kv - 1.0).abs() < 1e-5);
    }

    /// Hand derivation: on a regular tet the strain-to-nodal-force map has
    /// `B Bᵀ ∝ I` (the four gradients are symmetric), so the least-squares fit of the
    /// stiffness matrix is a fit of the elasticity tensor's eigenvalues weighted by
    /// their multiplicities. Six equal springs, `a = k l² / V`, have the cubic tensor
    /// `C11 = a`, `C12 = C44 = a/2`: eigenvalues `2a` (dilation, ×1), `a/2` (×2), `a`
    /// (×3); the Cauchy solid `λ = μ` has `5μ`, `2μ`, `2μ`. Least squares:
    /// `a = (1·2·5 + 2·½·2 + 3·1·2) μ / (1·4 + 2·¼ + 3·1) = 2.4 μ`.
    #[test]
    fn regular_tet_lloyd() {
        let l = 0.02_f32;
        let mu = 500.0_f32;
        let c = map_solid(
            &shear_bulk(mu, 30_000.0, SpringMapping::Lloyd),
            &regular(l),
            &[[0, 1, 2, 3]],
        );
        let v = f64::from(l).powi(3) / (6.0 * 2.0_f64.sqrt());
        let want = 2.4 * f64::from(mu) * v / f64::from(l).powi(2);
        for k in &c.stiffness {
            assert!((f64::from(*k) / want - 1.0).abs() < 1e-4, "{k} vs {want}");
        }
        // The springs' own bulk share: 6 k l² / (9 V) = 1.6 μ.
        let kv = 30_000.0 - 1.6 * f64::from(mu);
        assert!((f64::from(c.tet_bulk[0]) / kv - 1.0).abs() < 1e-4);
    }

    /// Hand derivation: an equilateral triangle of edge `l`, `k = √3 E h / 4` on each
    /// edge (Lloyd et al.'s value).
    #[test]
    fn equilateral_membrane() {
        let l = 0.01_f32;
        let t = Tissue {
            elasticity: Elasticity::Young {
                young: 2.0e5,
                poisson: 0.3,
            },
            thickness: 0.002,
            ..Tissue::soft_tissue()
        };
        let p = vec![
            Vec3::ZERO,
            Vec3::new(l, 0.0, 0.0),
            Vec3::new(0.5 * l, 0.5 * 3.0_f32.sqrt() * l, 0.0),
        ];
        let c = map_surface(&t, &p, &[[0, 1, 2]]);
        let want = 3.0_f64.sqrt() * 2.0e5 * 0.002 / 4.0;
        for k in &c.stiffness {
            assert!((f64::from(*k) / want - 1.0).abs() < 1e-5, "{k} vs {want}");
        }
    }

    /// The Prony split: instantaneous slope `k` (elastic part plus every branch), long
    /// time `(1 − Σg) k`, branch times `τ_i`.
    #[test]
    fn prony_split() {
        let t = Tissue::liver();
        let s = t.edge_springs(10.0, 0.01);
        let inst = s.k2 + s.maxwell.0 + s.extra.iter().map(|b| b.0).sum::<f32>();
        assert!((inst - 10.0).abs() < 1e-5);
        assert!((s.k2 - 10.0 * (1.0 - 0.235 - 0.333)).abs() < 1e-5);
        assert!((s.maxwell.1 / s.maxwell.0 - 0.27).abs() < 1e-6);
        assert_eq!(s.extra.len(), 1);
        assert!((s.extra[0].1 / s.extra[0].0 - 0.03).abs() < 1e-6);
        assert_eq!(s.k1, 0.0);
        let toe = Tissue {
            toe_strain: 0.1,
            prony: Vec::new(),
            ..Tissue::liver()
        }
        .edge_springs(10.0, 0.01);
        // Slope at e* = ε* l: 3 k1 e*² = k2.
        assert!((3.0 * toe.k1 * 0.001 * 0.001 / toe.k2 - 1.0).abs() < 1e-5);
    }

    #[test]
    fn check_names_the_field() {
        let bad = |t: Tissue| t.check().unwrap_err().0;
        assert!(Tissue::liver().check().is_ok());
        assert!(Tissue::liver_calibrated().check().is_ok());
        assert!(Tissue::gallbladder().check().is_ok());
        assert!(Tissue::soft_tissue().check().is_ok());
        let young = |young, poisson| Tissue {
            elasticity: Elasticity::Young { young, poisson },
            ..Tissue::soft_tissue()
        };
        assert_eq!(bad(young(f32::NAN, 0.3)), "elasticity.young");
        assert_eq!(bad(young(-1.0, 0.3)), "elasticity.young");
        assert_eq!(bad(young(1.0, 0.5)), "elasticity.poisson");
        assert_eq!(bad(young(1.0, 0.2)), "elasticity.poisson");
        assert_eq!(
            bad(shear_bulk(100.0, 100.0, SpringMapping::VolumeWeighted)),
            "elasticity.bulk"
        );
        let prony = |g, tau| Tissue {
            prony: vec![PronyTerm { g, tau }, PronyTerm { g: 0.5, tau: 1.0 }],
            ..Tissue::soft_tissue()
        };
        assert_eq!(bad(prony(0.6, 1.0)), "prony.g");
        assert_eq!(bad(prony(0.2, 0.0)), "prony.tau");
        assert_eq!(
            bad(Tissue {
                density: 0.0,
                ..Tissue::liver()
            }),
            "density"
        );
    }
}
