//! Materials: the parameters a body's springs, masses and constraints are made from.
//!
//! Spring parameters (`k1`, `k2`, `b1`) apply to every spring of the body as given:
//! like the method they come from, they are per-spring quantities, so the same
//! material on a finer mesh is a different (stiffer in total, lighter per node)
//! discretisation. Volume compliances are given as inverse bulk moduli (1/Pa) and
//! converted per element (`α = 36 V0 / κ`, see the constraint docs), which makes them
//! independent of the mesh.
//!
//! # Presets
//!
//! | constructor | for | notes |
//! | --- | --- | --- |
//! | [`Material::soft_tissue`] | generic soft solids (the default) | the cube experiments' range |
//! | [`Material::liver`] | liver-like solids | firmer springs, nearly incompressible tets |
//! | [`Material::gallbladder`] | hollow, fluid-filled organs | 1.5 mm wall, global volume |
//! | [`Material::liver_calibrated`] | the liver fitted to a finite-element reference | needs [`SpringMode::Constraint`](crate::SpringMode::Constraint) |
//! | [`Material::gallbladder_calibrated`] | the gallbladder with a fitted dashpot | |
//!
//! A preset is a plain struct: change what you need with struct update syntax.
//!
//! ```
//! use viscera::geometry::procedural::box_tets;
//! use viscera::glam::Vec3;
//! use viscera::{Material, SceneBuilder, SolverSettings, SpringMode, StrainLimit};
//!
//! let liver = Material::liver();
//! assert!(liver.k2 > Material::soft_tissue().k2);
//! // Where the cubic law turns linear: e* = √(k2 / 3 k1), about 4.1 mm here.
//! let e_star = (liver.k2 / (3.0 * liver.k1)).sqrt();
//! assert!((e_star - 0.0041).abs() < 1e-4);
//!
//! // A linear, tightly limited variant (no cubic part, ±10 % strain).
//! let firm = Material {
//!     k1: 0.0,
//!     k2: 20.0,
//!     strain_limit: Some(StrainLimit { max_stretch: 0.1, max_compression: 0.1, compliance: 0.0 }),
//!     ..Material::soft_tissue()
//! };
//! assert_eq!(firm.density, 1000.0);
//!
//! // The calibrated liver, run as it was fitted: springs inside the projection.
//! let mesh = box_tets(Vec3::ZERO, Vec3::new(0.06, 0.03, 0.03), [4, 2, 2]);
//! let mut scene = SceneBuilder::new();
//! let block = scene.solid("block", &mesh, &Material::liver_calibrated());
//! scene.pin_where(block, |p| p.x < 1e-6);
//! scene.settings(SolverSettings { spring_mode: SpringMode::Constraint, ..SolverSettings::default() });
//! let (mut world, _) = scene.build().unwrap();
//! for _ in 0..30 {
//!     world.step();
//! }
//! assert!(world.faults().is_empty());
//! assert!((world.volume_ratio(0) - 1.0).abs() < 0.02);
//! ```

/// Unilateral strain limits on every spring edge of a body.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StrainLimit {
    /// Largest allowed stretch, a fraction of rest length (0.3 = 130 %), ≥ 0.
    pub max_stretch: f32,
    /// Largest allowed compression, a fraction of rest length (0.3 = 70 %), in [0, 1).
    pub max_compression: f32,
    /// Compliance α (m/N), ≥ 0; 0 is a hard limit.
    pub compliance: f32,
}

/// A field's check: its name, value and requirement where it fails.
pub(crate) type FieldError = (&'static str, f32, &'static str);

/// `v` finite and `>= 0`.
pub(crate) fn nonneg(name: &'static str, v: f32) -> Result<(), FieldError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err((name, v, "must be finite and >= 0"))
    }
}

/// `v` finite and `> 0`.
pub(crate) fn positive(name: &'static str, v: f32) -> Result<(), FieldError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err((name, v, "must be finite and > 0"))
    }
}

impl StrainLimit {
    /// Check every field (named `strain_limit.*`).
    pub(crate) fn check(&self) -> Result<(), FieldError> {
        nonneg("strain_limit.max_stretch", self.max_stretch)?;
        nonneg("strain_limit.compliance", self.compliance)?;
        if !(self.max_compression.is_finite() && (0.0..1.0).contains(&self.max_compression)) {
            return Err((
                "strain_limit.max_compression",
                self.max_compression,
                "must be in [0, 1)",
            ));
        }
        Ok(())
    }
}

/// The parameters of one body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Density (kg/m³), > 0.
    pub density: f32,
    /// Wall thickness (m) of a hollow body, used for its mass (area × thickness ×
    /// density), > 0. Ignored for solids.
    pub thickness: f32,
    /// Whether the body gets springs on its edges.
    pub springs: bool,
    /// Cubic spring coefficient `k1` (N/m³), ≥ 0.
    pub k1: f32,
    /// Linear spring stiffness `k2` (N/m), ≥ 0.
    pub k2: f32,
    /// Spring dashpot `b1` (N·s/m), ≥ 0.
    pub b1: f32,
    /// Node damping `b0` (N·s/m), ≥ 0: force `−b0 v` on every node.
    pub b0: f32,
    /// Maxwell branch stiffness (N/m), ≥ 0; 0 disables the branch.
    pub maxwell_stiffness: f32,
    /// Maxwell branch viscosity (N·s/m), > 0 where the branch is on.
    pub maxwell_viscosity: f32,
    /// Strain limits on the spring edges, if any.
    pub strain_limit: Option<StrainLimit>,
    /// Volume constraint compliance as an inverse bulk modulus (1/Pa), ≥ 0; `None`
    /// disables it. Solids get one constraint per tet, hollow bodies one global
    /// constraint over their surface.
    pub volume_compliance: Option<f32>,
    /// Pressure factor of a hollow body's global volume: its target is `p` times the
    /// rest volume, > 0.
    pub pressure: f32,
    /// XPBD constraint damping β applied to the volume and strain constraints, ≥ 0
    /// (units make `α β` a time).
    pub constraint_damping: f32,
}

impl Default for Material {
    fn default() -> Self {
        Self::soft_tissue()
    }
}

impl Material {
    /// A generic soft-tissue material, in the range of the cube experiments
    /// (docs/experiments.md): 1000 kg/m³, `k1 = 2e5 N/m³`, `k2 = 10 N/m`
    /// (`e* ≈ 4.1 mm`), `b1 = 0.05 N·s/m`, `b0 = 0.01 N·s/m`, strain limits ±50 %, tet
    /// volumes with bulk modulus 20 kPa.
    #[must_use]
    pub fn soft_tissue() -> Self {
        Self {
            density: 1000.0,
            thickness: 0.002,
            springs: true,
            k1: 2.0e5,
            k2: 10.0,
            b1: 0.05,
            b0: 0.01,
            maxwell_stiffness: 0.0,
            maxwell_viscosity: 1.0,
            strain_limit: Some(StrainLimit {
                max_stretch: 0.5,
                max_compression: 0.5,
                compliance: 0.0,
            }),
            volume_compliance: Some(1.0 / 20.0e3),
            pressure: 1.0,
            constraint_damping: 0.0,
        }
    }

    /// A liver-like solid: the soft-tissue material with firmer springs and nearly
    /// incompressible tets (bulk modulus 100 kPa).
    #[must_use]
    pub fn liver() -> Self {
        Self {
            k1: 4.0e5,
            k2: 20.0,
            b1: 0.1,
            b0: 0.005,
            volume_compliance: Some(1.0 / 100.0e3),
            ..Self::soft_tissue()
        }
    }

    /// A gallbladder-like hollow organ: 1.5 mm wall, softer springs, a global volume
    /// constraint with bulk modulus 50 kPa (a fluid-filled sac).
    #[must_use]
    pub fn gallbladder() -> Self {
        Self {
            density: 1050.0,
            thickness: 0.0015,
            k1: 1.0e5,
            k2: 5.0,
            b1: 0.02,
            b0: 0.002,
            volume_compliance: Some(1.0 / 50.0e3),
            ..Self::soft_tissue()
        }
    }

    /// The liver calibrated against a finite-element reference (`viscera calibrate`,
    /// docs/accuracy.md): the [`Material::liver`] preset with the spring law and the
    /// tet-volume compliance fitted to the settled shapes of a Mooney–Rivlin FEM
    /// solution (the seed's liver constants, `κ = 37.78 kPa`) of the procedural liver
    /// of about 650 nodes (mean edge 16 mm) under three loads (largest FEM
    /// displacements 5, 10 and 15 % of the organ's 0.201 m), and the dashpot `b1` fitted
    /// to the creep of the seed's Prony series (`g = 0.235, 0.333`, `τ = 0.27, 0.03 s`).
    ///
    /// Fit errors: the settled surface is on average 0.665 % of the organ's size from
    /// the FEM's (0.64, 0.44 and 0.92 % at the three loads; largest node 4.5 %); one
    /// spring's normalised creep curve is 11 % (root mean square) from the series', 40 %
    /// at worst just after loading (a dashpot in parallel cannot give the series'
    /// instantaneous compliance).
    ///
    /// `k1 = 1.023e8 N/m³`, `k2 = 671.4 N/m` (`e* ≈ 1.5 mm`), tet volumes at an
    /// effective bulk modulus of 8.76 kPa, `b1 = 39.3 N·s/m`. The springs are per-edge
    /// quantities, so these hold for meshes of about that edge length. With every spring
    /// at its linear slope, the 650-node liver at the default 8 substeps is 115 times
    /// past the explicit stability bound (the uncalibrated preset: 3.4 times), so the
    /// explicit spring force needs up to about 11 times the substeps;
    /// [`crate::SpringMode::Constraint`] (what the fit ran) runs it at the default 8.
    #[must_use]
    pub fn liver_calibrated() -> Self {
        Self {
            k1: 1.022_98e8,
            k2: 671.359_1,
            b1: 39.312_76,
            volume_compliance: Some(1.141_626e-4),
            ..Self::liver()
        }
    }

    /// The gallbladder with its dashpot `b1` fitted to the creep of the seed's Prony
    /// series on one spring of the default gallbladder mesh (mean edge 6.5 mm):
    /// `b1 = 0.00644 N·s/m`, 11 % root-mean-square from the series (the preset's
    /// `b1 = 0.02`: 18 %). Its elastic part is [`Material::gallbladder`]'s, not fitted:
    /// the finite-element reference has no shell elements to fit a membrane to.
    #[must_use]
    pub fn gallbladder_calibrated() -> Self {
        Self {
            b1: 0.006_444_028,
            ..Self::gallbladder()
        }
    }

    /// Check every field; on failure the name, value and requirement of the first bad
    /// field.
    pub(crate) fn check(&self) -> Result<(), (&'static str, f32, &'static str)> {
        let pos = positive;
        pos("density", self.density)?;
        pos("thickness", self.thickness)?;
        nonneg("k1", self.k1)?;
        nonneg("k2", self.k2)?;
        nonneg("b1", self.b1)?;
        nonneg("b0", self.b0)?;
        nonneg("maxwell_stiffness", self.maxwell_stiffness)?;
        if self.maxwell_stiffness > 0.0 {
            pos("maxwell_viscosity", self.maxwell_viscosity)?;
        }
        if let Some(s) = self.strain_limit {
            s.check()?;
        }
        if let Some(c) = self.volume_compliance {
            nonneg("volume_compliance", c)?;
        }
        pos("pressure", self.pressure)?;
        nonneg("constraint_damping", self.constraint_damping)?;
        Ok(())
    }
}
