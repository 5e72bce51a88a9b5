//! The plain parameter structs (`ViscMaterial`, `ViscTissue`, `ViscSettings`,
//! `ViscPose`), their defaults and presets, and their conversion to and from
//! viscera's types.

use crate::error::{guard, Error, Result, ViscStatus};
use crate::ffi::{self, Out};
use std::ffi::c_char;
use viscera::glam::{Quat, Vec3};
use viscera::{
    Dashpot, Elasticity, Kernels, Material, PronyTerm, Solver, SolverSettings, SpringMapping,
    SpringMode, StrainLimit, Tissue, ToolPose,
};

/// `ViscSettings::dashpot`: explicit where stable, implicit elsewhere (the default).
pub const VISC_DASHPOT_AUTO: u32 = 0;
/// `ViscSettings::dashpot`: backward Euler on every spring dashpot.
pub const VISC_DASHPOT_IMPLICIT: u32 = 1;
/// `ViscSettings::dashpot`: every dashpot inside the explicit spring force.
pub const VISC_DASHPOT_EXPLICIT: u32 = 2;

/// `ViscSettings::kernels`: one element at a time (the reference path).
pub const VISC_KERNELS_SCALAR: u32 = 0;
/// `ViscSettings::kernels`: eight elements per instruction (the default; results
/// are bit-identical to the scalar path).
pub const VISC_KERNELS_SIMD: u32 = 1;

/// `ViscSettings::spring_mode`: springs as explicit forces (the default).
pub const VISC_SPRING_MODE_EXPLICIT: u32 = 0;
/// `ViscSettings::spring_mode`: springs as compliant distance constraints.
pub const VISC_SPRING_MODE_CONSTRAINT: u32 = 1;
/// `ViscSettings::spring_mode`: vertex block descent, implicit Euler on the springs
/// and tet volumes (unconditionally stable).
pub const VISC_SPRING_MODE_VBD: u32 = 2;
/// `ViscSettings::spring_mode`: implicit Euler by Newton's method with conjugate
/// gradients on the same energy as block descent (unconditionally stable).
pub const VISC_SPRING_MODE_NEWTON: u32 = 3;

/// `ViscSettings::solver`: coloured Gauss–Seidel sweeps (the default).
pub const VISC_SOLVER_GAUSS_SEIDEL: u32 = 0;
/// `ViscSettings::solver`: Jacobi sweeps with averaging.
pub const VISC_SOLVER_JACOBI: u32 = 1;
/// `ViscSettings::solver`: Gauss–Seidel over long colours, one Jacobi pass over the
/// rest.
pub const VISC_SOLVER_HYBRID: u32 = 2;

/// The parameters of one body (mirrors viscera's `Material`). Flags are `uint32_t`
/// 0 or 1; the numbers are checked when the scene is built.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViscMaterial {
    /// Density (kg/m³), > 0.
    pub density: f32,
    /// Wall thickness (m) of a hollow body, used for its mass; > 0, ignored for
    /// solids.
    pub thickness: f32,
    /// 1: the body gets a spring on each edge; 0: no springs.
    pub springs: u32,
    /// Cubic spring coefficient `k1` (N/m³), ≥ 0.
    pub k1: f32,
    /// Linear spring stiffness `k2` (N/m), ≥ 0.
    pub k2: f32,
    /// Spring dashpot `b1` (N·s/m), ≥ 0.
    pub b1: f32,
    /// Node damping `b0` (N·s/m), ≥ 0: a force `−b0 v` on every node.
    pub b0: f32,
    /// Maxwell branch stiffness (N/m), ≥ 0; 0 switches the branch off.
    pub maxwell_stiffness: f32,
    /// Maxwell branch viscosity (N·s/m), > 0 where the branch is on.
    pub maxwell_viscosity: f32,
    /// 1: strain limits on the spring edges (the three fields below); 0: none.
    pub has_strain_limit: u32,
    /// Largest stretch, a fraction of rest length (0.3 = 130 %), ≥ 0.
    pub strain_max_stretch: f32,
    /// Largest compression, a fraction of rest length (0.3 = 70 %), in [0, 1).
    pub strain_max_compression: f32,
    /// Strain-limit compliance (m/N), ≥ 0; 0 is a hard limit.
    pub strain_compliance: f32,
    /// 1: volume constraints (per tet for solids, one global for hollow bodies)
    /// with `volume_compliance`; 0: none.
    pub has_volume_compliance: u32,
    /// Volume compliance as an inverse bulk modulus (1/Pa), ≥ 0.
    pub volume_compliance: f32,
    /// A hollow body's target volume over its rest volume, > 0.
    pub pressure: f32,
    /// XPBD damping β of the volume and strain constraints, ≥ 0.
    pub constraint_damping: f32,
}

impl From<&Material> for ViscMaterial {
    fn from(m: &Material) -> Self {
        let limit = m.strain_limit;
        Self {
            density: m.density,
            thickness: m.thickness,
            springs: u32::from(m.springs),
            k1: m.k1,
            k2: m.k2,
            b1: m.b1,
            b0: m.b0,
            maxwell_stiffness: m.maxwell_stiffness,
            maxwell_viscosity: m.maxwell_viscosity,
            has_strain_limit: u32::from(limit.is_some()),
            strain_max_stretch: limit.map_or(0.0, |l| l.max_stretch),
            strain_max_compression: limit.map_or(0.0, |l| l.max_compression),
            strain_compliance: limit.map_or(0.0, |l| l.compliance),
            has_volume_compliance: u32::from(m.volume_compliance.is_some()),
            volume_compliance: m.volume_compliance.unwrap_or(0.0),
            pressure: m.pressure,
            constraint_damping: m.constraint_damping,
        }
    }
}

fn flag(what: &str, v: u32) -> Result<bool> {
    match v {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(Error::invalid(format!("{what} = {v} must be 0 or 1"))),
    }
}

impl ViscMaterial {
    /// The viscera material; the flags must be 0 or 1 (the numbers are checked by
    /// the build, which names the body and field).
    pub(crate) fn to_material(self) -> Result<Material> {
        let springs = flag("material.springs", self.springs)?;
        let limit = flag("material.has_strain_limit", self.has_strain_limit)?;
        let volume = flag("material.has_volume_compliance", self.has_volume_compliance)?;
        Ok(Material {
            density: self.density,
            thickness: self.thickness,
            springs,
            k1: self.k1,
            k2: self.k2,
            b1: self.b1,
            b0: self.b0,
            maxwell_stiffness: self.maxwell_stiffness,
            maxwell_viscosity: self.maxwell_viscosity,
            strain_limit: limit.then_some(StrainLimit {
                max_stretch: self.strain_max_stretch,
                max_compression: self.strain_max_compression,
                compliance: self.strain_compliance,
            }),
            volume_compliance: volume.then_some(self.volume_compliance),
            pressure: self.pressure,
            constraint_damping: self.constraint_damping,
        })
    }
}

/// `ViscTissue::elasticity`: small-strain Young's modulus and Poisson's ratio
/// (`young`, `poisson`).
pub const VISC_ELASTICITY_YOUNG: u32 = 0;
/// `ViscTissue::elasticity`: shear and bulk moduli (`shear`, `bulk`).
pub const VISC_ELASTICITY_SHEAR_BULK: u32 = 1;
/// `ViscTissue::elasticity`: five-constant Mooney–Rivlin and a bulk modulus (`c10`,
/// `c01`, `c20`, `c11`, `c02`, `bulk`).
pub const VISC_ELASTICITY_MOONEY_RIVLIN: u32 = 2;

/// `ViscTissue::mapping`: `k_e = Σ (5/2) μ V_t / l_e²` over the tets at the edge (the
/// default).
pub const VISC_MAPPING_VOLUME_WEIGHTED: u32 = 0;
/// `ViscTissue::mapping`: per tet, the non-negative spring constants that best fit the
/// tet's linear finite-element stiffness (Lloyd et al.).
pub const VISC_MAPPING_LLOYD: u32 = 1;

/// Most Prony terms a `ViscTissue` holds.
pub const VISC_MAX_PRONY: u32 = 4;

/// A tissue in physical units (mirrors viscera's `Tissue`, docs/tissue.md): the
/// builder maps it onto each body's mesh. Only the elasticity fields of the form
/// `elasticity` names are read (the library writes 0 in the others); only the first
/// `n_prony` Prony terms are. Every field is checked when the body is added
/// (`VISC_INVALID_ARGUMENT`, the message naming the field).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViscTissue {
    /// `VISC_ELASTICITY_YOUNG`, `VISC_ELASTICITY_SHEAR_BULK` or
    /// `VISC_ELASTICITY_MOONEY_RIVLIN`.
    pub elasticity: u32,
    /// Young's modulus (Pa), > 0 (`VISC_ELASTICITY_YOUNG`).
    pub young: f32,
    /// Poisson's ratio, in [1/4, 1/2) (`VISC_ELASTICITY_YOUNG`).
    pub poisson: f32,
    /// Shear modulus (Pa), > 0 (`VISC_ELASTICITY_SHEAR_BULK`).
    pub shear: f32,
    /// Bulk modulus (Pa), at least 5/3 of the shear modulus
    /// (`VISC_ELASTICITY_SHEAR_BULK`, `VISC_ELASTICITY_MOONEY_RIVLIN`).
    pub bulk: f32,
    /// Mooney–Rivlin `c10` (Pa); `2 (c10 + c01)` is the shear modulus, > 0.
    pub c10: f32,
    /// Mooney–Rivlin `c01` (Pa).
    pub c01: f32,
    /// Mooney–Rivlin `c20` (Pa).
    pub c20: f32,
    /// Mooney–Rivlin `c11` (Pa).
    pub c11: f32,
    /// Mooney–Rivlin `c02` (Pa).
    pub c02: f32,
    /// Prony terms in use, 0 to `VISC_MAX_PRONY`.
    pub n_prony: u32,
    /// Each term's relaxation fraction, in (0, 1); their sum below 1.
    pub prony_g: [f32; 4],
    /// Each term's relaxation time (s), > 0.
    pub prony_tau: [f32; 4],
    /// Density (kg/m³), > 0.
    pub density: f32,
    /// Wall thickness (m) of a hollow body, > 0; ignored for solids.
    pub thickness: f32,
    /// Mass-proportional damping rate (1/s), ≥ 0.
    pub mass_damping: f32,
    /// Stiffness-proportional damping time (s), ≥ 0.
    pub stiffness_damping: f32,
    /// 1: strain limits on the edges (the three fields below); 0: none.
    pub has_strain_limit: u32,
    /// Largest stretch, a fraction of rest length, ≥ 0.
    pub strain_max_stretch: f32,
    /// Largest compression, a fraction of rest length, in [0, 1).
    pub strain_max_compression: f32,
    /// Strain-limit compliance (m/N), ≥ 0.
    pub strain_compliance: f32,
    /// Toe strain of the cubic-then-linear law, ≥ 0 (0: linear springs).
    pub toe_strain: f32,
    /// A hollow body's target volume over its rest volume, > 0.
    pub pressure: f32,
    /// XPBD damping β of the volume and strain constraints, ≥ 0.
    pub constraint_damping: f32,
    /// `VISC_MAPPING_VOLUME_WEIGHTED` or `VISC_MAPPING_LLOYD`.
    pub mapping: u32,
}

impl From<&Tissue> for ViscTissue {
    /// The tissue as the C struct; a series longer than `VISC_MAX_PRONY` is cut (no
    /// preset has one).
    fn from(t: &Tissue) -> Self {
        let mut c = Self::default();
        match t.elasticity {
            Elasticity::Young { young, poisson } => {
                c.elasticity = VISC_ELASTICITY_YOUNG;
                c.young = young;
                c.poisson = poisson;
            }
            Elasticity::ShearBulk { shear, bulk } => {
                c.elasticity = VISC_ELASTICITY_SHEAR_BULK;
                c.shear = shear;
                c.bulk = bulk;
            }
            Elasticity::MooneyRivlin {
                c10,
                c01,
                c20,
                c11,
                c02,
                bulk,
            } => {
                c.elasticity = VISC_ELASTICITY_MOONEY_RIVLIN;
                (c.c10, c.c01, c.c20, c.c11, c.c02, c.bulk) = (c10, c01, c20, c11, c02, bulk);
            }
        }
        for (k, p) in t.prony.iter().take(VISC_MAX_PRONY as usize).enumerate() {
            c.prony_g[k] = p.g;
            c.prony_tau[k] = p.tau;
            c.n_prony += 1;
        }
        let limit = t.strain_limit;
        c.density = t.density;
        c.thickness = t.thickness;
        c.mass_damping = t.mass_damping;
        c.stiffness_damping = t.stiffness_damping;
        c.has_strain_limit = u32::from(limit.is_some());
        c.strain_max_stretch = limit.map_or(0.0, |l| l.max_stretch);
        c.strain_max_compression = limit.map_or(0.0, |l| l.max_compression);
        c.strain_compliance = limit.map_or(0.0, |l| l.compliance);
        c.toe_strain = t.toe_strain;
        c.pressure = t.pressure;
        c.constraint_damping = t.constraint_damping;
        c.mapping = match t.mapping {
            SpringMapping::VolumeWeighted => VISC_MAPPING_VOLUME_WEIGHTED,
            SpringMapping::Lloyd => VISC_MAPPING_LLOYD,
        };
        c
    }
}

/// The `ViscTissue` field a `Tissue::check` field name stands for (`k`: the Prony
/// term, where the field is one).
fn tissue_field(field: &str, k: usize) -> String {
    if let Some(f) = field.strip_prefix("elasticity.") {
        return f.to_owned();
    }
    if let Some(f) = field.strip_prefix("prony.") {
        return format!("prony_{f}[{k}]");
    }
    if let Some(f) = field.strip_prefix("strain_limit.") {
        return format!("strain_{f}");
    }
    field.to_owned()
}

impl ViscTissue {
    /// The viscera tissue, every field checked: the enumerations, `n_prony`, the
    /// flag, then the values ([`Tissue::check`]), the message naming the field as
    /// `tissue.FIELD`.
    pub(crate) fn to_tissue(self) -> Result<Tissue> {
        let elasticity = match self.elasticity {
            VISC_ELASTICITY_YOUNG => Elasticity::Young {
                young: self.young,
                poisson: self.poisson,
            },
            VISC_ELASTICITY_SHEAR_BULK => Elasticity::ShearBulk {
                shear: self.shear,
                bulk: self.bulk,
            },
            VISC_ELASTICITY_MOONEY_RIVLIN => Elasticity::MooneyRivlin {
                c10: self.c10,
                c01: self.c01,
                c20: self.c20,
                c11: self.c11,
                c02: self.c02,
                bulk: self.bulk,
            },
            v => {
                return Err(Error::invalid(format!(
                    "tissue.elasticity = {v} is not one of 0 (YOUNG), 1 (SHEAR_BULK), 2 (MOONEY_RIVLIN)"
                )))
            }
        };
        let mapping = match self.mapping {
            VISC_MAPPING_VOLUME_WEIGHTED => SpringMapping::VolumeWeighted,
            VISC_MAPPING_LLOYD => SpringMapping::Lloyd,
            v => {
                return Err(Error::invalid(format!(
                    "tissue.mapping = {v} is not one of 0 (VOLUME_WEIGHTED), 1 (LLOYD)"
                )))
            }
        };
        if self.n_prony > VISC_MAX_PRONY {
            return Err(Error::invalid(format!(
                "tissue.n_prony = {} is more than VISC_MAX_PRONY ({VISC_MAX_PRONY})",
                self.n_prony
            )));
        }
        let limit = flag("tissue.has_strain_limit", self.has_strain_limit)?;
        let n = self.n_prony as usize;
        let t = Tissue {
            elasticity,
            prony: (0..n)
                .map(|k| PronyTerm {
                    g: self.prony_g[k],
                    tau: self.prony_tau[k],
                })
                .collect(),
            density: self.density,
            thickness: self.thickness,
            mass_damping: self.mass_damping,
            stiffness_damping: self.stiffness_damping,
            strain_limit: limit.then_some(StrainLimit {
                max_stretch: self.strain_max_stretch,
                max_compression: self.strain_max_compression,
                compliance: self.strain_compliance,
            }),
            toe_strain: self.toe_strain,
            pressure: self.pressure,
            constraint_damping: self.constraint_damping,
            mapping,
        };
        if let Err((field, value, reason)) = t.check() {
            // A Prony field: the first term whose prefix of the series fails.
            let k = (1..=n)
                .find(|&m| {
                    Tissue {
                        prony: t.prony[..m].to_vec(),
                        ..t.clone()
                    }
                    .check()
                    .is_err_and(|(f, ..)| f.starts_with("prony."))
                })
                .map_or(0, |m| m - 1);
            return Err(Error::invalid(format!(
                "tissue.{} = {value} {reason}",
                tissue_field(field, k)
            )));
        }
        Ok(t)
    }
}

/// A tissue preset's constructor.
type TissuePreset = fn() -> Tissue;

/// The names `viscera_tissue_preset` knows, with their tissues.
const TISSUE_PRESETS: [(&str, TissuePreset); 3] = [
    ("soft_tissue", Tissue::soft_tissue),
    ("liver", Tissue::liver),
    ("gallbladder", Tissue::gallbladder),
];

/// Write the tissue preset `name` to `out`: `"soft_tissue"` (E = 3 kPa, ν = 0.45,
/// elastic), `"liver"` (the seed paper's Mooney–Rivlin liver with its Prony series)
/// or `"gallbladder"` (a 1 MPa, 1.5 mm membrane), as viscera's `Tissue::soft_tissue`,
/// `liver` and `gallbladder` give them. An unknown name is `VISC_INVALID_ARGUMENT`,
/// with the known names in the message.
///
/// # Safety
/// `name` is NULL or a NUL-terminated string; `out` is NULL or points to a writable
/// `ViscTissue`.
#[no_mangle]
pub unsafe extern "C" fn viscera_tissue_preset(
    name: *const c_char,
    out: *mut ViscTissue,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract: NULL or a NUL-terminated string.
        let name = unsafe { ffi::string(name, "name") }?;
        // SAFETY: the caller's contract: NULL or a writable ViscTissue.
        let out = unsafe { Out::new(out, "out") }?;
        let Some((_, make)) = TISSUE_PRESETS.iter().find(|(n, _)| *n == name) else {
            let known: Vec<&str> = TISSUE_PRESETS.iter().map(|(n, _)| *n).collect();
            return Err(Error::invalid(format!(
                "unknown tissue preset '{name}'; known: {}",
                known.join(", ")
            )));
        };
        out.write(ViscTissue::from(&make()));
        Ok(())
    })
}

/// How a frame is advanced (mirrors viscera's `SolverSettings`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViscSettings {
    /// Frame length (s), > 0.
    pub frame_dt: f32,
    /// Substeps per frame, in 1..=100000.
    pub substeps: u32,
    /// Projection sweeps per substep, in 1..=100000.
    pub iterations: u32,
    /// Gravity (m/s²) on every dynamic node.
    pub gravity: [f32; 3],
    /// `VISC_DASHPOT_AUTO`, `VISC_DASHPOT_IMPLICIT` or `VISC_DASHPOT_EXPLICIT`.
    pub dashpot: u32,
    /// `VISC_KERNELS_SCALAR` or `VISC_KERNELS_SIMD`.
    pub kernels: u32,
    /// `VISC_SPRING_MODE_EXPLICIT`, `VISC_SPRING_MODE_CONSTRAINT`,
    /// `VISC_SPRING_MODE_VBD` or `VISC_SPRING_MODE_NEWTON`.
    pub spring_mode: u32,
    /// `VISC_SOLVER_GAUSS_SEIDEL`, `VISC_SOLVER_JACOBI` or `VISC_SOLVER_HYBRID`.
    pub solver: u32,
}

impl From<&SolverSettings> for ViscSettings {
    fn from(s: &SolverSettings) -> Self {
        Self {
            frame_dt: s.frame_dt,
            substeps: s.substeps,
            iterations: s.iterations,
            gravity: s.gravity.to_array(),
            dashpot: match s.dashpot {
                Dashpot::Auto => VISC_DASHPOT_AUTO,
                Dashpot::Implicit => VISC_DASHPOT_IMPLICIT,
                Dashpot::Explicit => VISC_DASHPOT_EXPLICIT,
            },
            kernels: match s.kernels {
                Kernels::Scalar => VISC_KERNELS_SCALAR,
                Kernels::Simd => VISC_KERNELS_SIMD,
            },
            spring_mode: match s.spring_mode {
                SpringMode::Explicit => VISC_SPRING_MODE_EXPLICIT,
                SpringMode::Constraint => VISC_SPRING_MODE_CONSTRAINT,
                SpringMode::Vbd => VISC_SPRING_MODE_VBD,
                SpringMode::Newton => VISC_SPRING_MODE_NEWTON,
            },
            solver: match s.solver {
                Solver::GaussSeidel => VISC_SOLVER_GAUSS_SEIDEL,
                Solver::Jacobi => VISC_SOLVER_JACOBI,
                Solver::Hybrid => VISC_SOLVER_HYBRID,
            },
        }
    }
}

fn unknown(field: &str, v: u32, known: &str) -> Error {
    Error::invalid(format!("settings.{field} = {v} is not one of {known}"))
}

impl ViscSettings {
    /// The viscera settings, every field checked.
    pub(crate) fn to_settings(self) -> Result<SolverSettings> {
        let s = SolverSettings {
            frame_dt: self.frame_dt,
            substeps: self.substeps,
            iterations: self.iterations,
            gravity: Vec3::from_array(self.gravity),
            dashpot: match self.dashpot {
                VISC_DASHPOT_AUTO => Dashpot::Auto,
                VISC_DASHPOT_IMPLICIT => Dashpot::Implicit,
                VISC_DASHPOT_EXPLICIT => Dashpot::Explicit,
                v => {
                    return Err(unknown(
                        "dashpot",
                        v,
                        "0 (AUTO), 1 (IMPLICIT), 2 (EXPLICIT)",
                    ))
                }
            },
            kernels: match self.kernels {
                VISC_KERNELS_SCALAR => Kernels::Scalar,
                VISC_KERNELS_SIMD => Kernels::Simd,
                v => return Err(unknown("kernels", v, "0 (SCALAR), 1 (SIMD)")),
            },
            spring_mode: match self.spring_mode {
                VISC_SPRING_MODE_EXPLICIT => SpringMode::Explicit,
                VISC_SPRING_MODE_CONSTRAINT => SpringMode::Constraint,
                VISC_SPRING_MODE_VBD => SpringMode::Vbd,
                VISC_SPRING_MODE_NEWTON => SpringMode::Newton,
                v => {
                    return Err(unknown(
                        "spring_mode",
                        v,
                        "0 (EXPLICIT), 1 (CONSTRAINT), 2 (VBD), 3 (NEWTON)",
                    ))
                }
            },
            solver: match self.solver {
                VISC_SOLVER_GAUSS_SEIDEL => Solver::GaussSeidel,
                VISC_SOLVER_JACOBI => Solver::Jacobi,
                VISC_SOLVER_HYBRID => Solver::Hybrid,
                v => {
                    return Err(unknown(
                        "solver",
                        v,
                        "0 (GAUSS_SEIDEL), 1 (JACOBI), 2 (HYBRID)",
                    ))
                }
            },
            // Not in the C struct (ABI 1): adaptive substepping at its default limit.
            max_substeps: viscera::solver::DEFAULT_MAX_SUBSTEPS,
        };
        s.validate().map_err(|e| Error::invalid(e.to_string()))?;
        Ok(s)
    }
}

/// Where a tool is (mirrors viscera's `ToolPose`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViscPose {
    /// Origin of the tool frame in the world (m): the jaws' hinge for a grasper.
    pub position: [f32; 3],
    /// Rotation of the tool frame, a unit quaternion `x, y, z, w` (length within
    /// 1e-3 of 1; it is used as given, not normalised).
    pub rotation: [f32; 4],
    /// Jaw opening (rad), the angle between the jaws. A grasper grasps when it
    /// closes below 0.15 and lets go when it opens past 0.3.
    pub opening: f32,
}

impl From<&ToolPose> for ViscPose {
    fn from(p: &ToolPose) -> Self {
        Self {
            position: p.position.to_array(),
            rotation: p.rotation.to_array(),
            opening: p.opening,
        }
    }
}

impl ViscPose {
    /// The viscera pose: finite, with a unit quaternion.
    pub(crate) fn to_pose(self, what: &str) -> Result<ToolPose> {
        let p = ToolPose {
            position: Vec3::from_array(self.position),
            rotation: Quat::from_array(self.rotation),
            opening: self.opening,
        };
        if !p.is_finite() {
            return Err(Error::invalid(format!(
                "{what} is not finite (position {:?}, rotation {:?}, opening {})",
                self.position, self.rotation, self.opening
            )));
        }
        let len = p.rotation.length();
        if (len - 1.0).abs() > 1e-3 {
            return Err(Error::invalid(format!(
                "{what}: rotation {:?} is not a unit quaternion (length {len})",
                self.rotation
            )));
        }
        Ok(p)
    }
}

/// A preset's constructor.
type Preset = fn() -> Material;

/// The names `viscera_material_preset` knows, with their materials.
const PRESETS: [(&str, Preset); 5] = [
    ("soft_tissue", Material::soft_tissue),
    ("liver", Material::liver),
    ("gallbladder", Material::gallbladder),
    ("liver_calibrated", Material::liver_calibrated),
    ("gallbladder_calibrated", Material::gallbladder_calibrated),
];

/// Write the default material (generic soft tissue, `"soft_tissue"`) to `out`.
///
/// # Safety
/// `out` is NULL or points to a writable `ViscMaterial`.
#[no_mangle]
pub unsafe extern "C" fn viscera_material_default(out: *mut ViscMaterial) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract: NULL or a writable ViscMaterial.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(ViscMaterial::from(&Material::default()));
        Ok(())
    })
}

/// Write the material preset `name` to `out`: `"soft_tissue"`, `"liver"`,
/// `"gallbladder"`, `"liver_calibrated"` (fitted to a finite-element reference,
/// docs/accuracy.md) or `"gallbladder_calibrated"`. An unknown name is
/// `VISC_INVALID_ARGUMENT`, with the known names in the message.
///
/// # Safety
/// `name` is NULL or a NUL-terminated string; `out` is NULL or points to a writable
/// `ViscMaterial`.
#[no_mangle]
pub unsafe extern "C" fn viscera_material_preset(
    name: *const c_char,
    out: *mut ViscMaterial,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract: NULL or a NUL-terminated string.
        let name = unsafe { ffi::string(name, "name") }?;
        // SAFETY: the caller's contract: NULL or a writable ViscMaterial.
        let out = unsafe { Out::new(out, "out") }?;
        let Some((_, make)) = PRESETS.iter().find(|(n, _)| *n == name) else {
            let known: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
            return Err(Error::invalid(format!(
                "unknown material preset '{name}'; known: {}",
                known.join(", ")
            )));
        };
        out.write(ViscMaterial::from(&make()));
        Ok(())
    })
}

/// Write the default solver settings to `out`: 1/60 s frames, 8 substeps, 4 sweeps,
/// gravity (0, 0, −9.81) m/s², automatic dashpots, SIMD kernels, explicit springs,
/// Gauss–Seidel sweeps.
///
/// # Safety
/// `out` is NULL or points to a writable `ViscSettings`.
#[no_mangle]
pub unsafe extern "C" fn viscera_settings_default(out: *mut ViscSettings) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract: NULL or a writable ViscSettings.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(ViscSettings::from(&SolverSettings::default()));
        Ok(())
    })
}

/// Write the default tool pose to `out`: at the origin, unrotated, jaws open 0.6 rad.
///
/// # Safety
/// `out` is NULL or points to a writable `ViscPose`.
#[no_mangle]
pub unsafe extern "C" fn viscera_pose_default(out: *mut ViscPose) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract: NULL or a writable ViscPose.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(ViscPose::from(&ToolPose::default()));
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn layouts_are_what_the_docs_say() {
        // docs/c-api.md gives these sizes for the C# declarations.
        assert_eq!(size_of::<ViscMaterial>(), 17 * 4);
        assert_eq!(align_of::<ViscMaterial>(), 4);
        assert_eq!(offset_of!(ViscMaterial, constraint_damping), 16 * 4);
        assert_eq!(size_of::<ViscSettings>(), 10 * 4);
        assert_eq!(offset_of!(ViscSettings, gravity), 12);
        assert_eq!(offset_of!(ViscSettings, solver), 36);
        assert_eq!(size_of::<ViscPose>(), 8 * 4);
        assert_eq!(offset_of!(ViscPose, rotation), 12);
        assert_eq!(offset_of!(ViscPose, opening), 28);
    }

    #[test]
    fn every_preset_round_trips() {
        for (name, make) in PRESETS {
            let m = make();
            assert_eq!(ViscMaterial::from(&m).to_material().unwrap(), m, "{name}");
        }
        let no_options = Material {
            strain_limit: None,
            volume_compliance: None,
            springs: false,
            ..Material::liver()
        };
        assert_eq!(
            ViscMaterial::from(&no_options).to_material().unwrap(),
            no_options
        );
    }

    #[test]
    fn tissue_layout_and_presets_round_trip() {
        assert_eq!(size_of::<ViscTissue>(), 31 * 4);
        assert_eq!(align_of::<ViscTissue>(), 4);
        assert_eq!(offset_of!(ViscTissue, prony_g), 11 * 4);
        assert_eq!(offset_of!(ViscTissue, mapping), 30 * 4);
        for (name, make) in TISSUE_PRESETS {
            let t = make();
            assert_eq!(ViscTissue::from(&t).to_tissue().unwrap(), t, "{name}");
        }
        let t = Tissue {
            elasticity: Elasticity::ShearBulk {
                shear: 100.0,
                bulk: 1e4,
            },
            strain_limit: Some(StrainLimit {
                max_stretch: 0.3,
                max_compression: 0.2,
                compliance: 1e-3,
            }),
            mapping: SpringMapping::Lloyd,
            ..Tissue::liver()
        };
        assert_eq!(ViscTissue::from(&t).to_tissue().unwrap(), t);
    }

    #[test]
    fn bad_tissue_fields_are_named() {
        let msg = |c: ViscTissue| c.to_tissue().unwrap_err().message;
        let liver = ViscTissue::from(&Tissue::liver());
        assert_eq!(
            msg(ViscTissue {
                elasticity: 3,
                ..liver
            }),
            "tissue.elasticity = 3 is not one of 0 (YOUNG), 1 (SHEAR_BULK), 2 (MOONEY_RIVLIN)"
        );
        assert_eq!(
            msg(ViscTissue {
                mapping: 7,
                ..liver
            }),
            "tissue.mapping = 7 is not one of 0 (VOLUME_WEIGHTED), 1 (LLOYD)"
        );
        assert_eq!(
            msg(ViscTissue {
                n_prony: 5,
                ..liver
            }),
            "tissue.n_prony = 5 is more than VISC_MAX_PRONY (4)"
        );
        assert_eq!(
            msg(ViscTissue {
                has_strain_limit: 2,
                ..liver
            }),
            "tissue.has_strain_limit = 2 must be 0 or 1"
        );
        let mut c = liver;
        c.prony_tau[1] = 0.0;
        assert_eq!(msg(c), "tissue.prony_tau[1] = 0 must be finite and > 0");
        let mut c = liver;
        c.has_strain_limit = 1;
        c.strain_max_compression = 1.0;
        assert_eq!(
            msg(c),
            "tissue.strain_max_compression = 1 must be in [0, 1)"
        );
        assert!(msg(ViscTissue {
            bulk: 10.0,
            ..liver
        })
        .starts_with("tissue.bulk = 10 is below 5/3"));
        let young = ViscTissue::from(&Tissue::soft_tissue());
        assert!(msg(ViscTissue {
            poisson: 0.1,
            ..young
        })
        .starts_with("tissue.poisson = 0.1 is below 1/4"));
        assert_eq!(
            msg(ViscTissue {
                density: -1.0,
                ..young
            }),
            "tissue.density = -1 must be finite and > 0"
        );
    }

    #[test]
    fn bad_flags_are_named() {
        let mut m = ViscMaterial::from(&Material::liver());
        m.has_volume_compliance = 2;
        let e = m.to_material().unwrap_err();
        assert_eq!(e.status, ViscStatus::VISC_INVALID_ARGUMENT);
        assert_eq!(
            e.message,
            "material.has_volume_compliance = 2 must be 0 or 1"
        );
    }

    #[test]
    fn settings_round_trip_and_are_checked() {
        for dashpot in [Dashpot::Auto, Dashpot::Implicit, Dashpot::Explicit] {
            for solver in [Solver::GaussSeidel, Solver::Jacobi, Solver::Hybrid] {
                let s = SolverSettings {
                    dashpot,
                    solver,
                    kernels: Kernels::Scalar,
                    spring_mode: SpringMode::Constraint,
                    substeps: 3,
                    ..SolverSettings::default()
                };
                assert_eq!(ViscSettings::from(&s).to_settings().unwrap(), s);
            }
        }
        let mut c = ViscSettings::from(&SolverSettings::default());
        c.solver = 9;
        assert_eq!(
            c.to_settings().unwrap_err().message,
            "settings.solver = 9 is not one of 0 (GAUSS_SEIDEL), 1 (JACOBI), 2 (HYBRID)"
        );
        let mut c = ViscSettings::from(&SolverSettings::default());
        c.substeps = 0;
        let e = c.to_settings().unwrap_err();
        assert_eq!(e.status, ViscStatus::VISC_INVALID_ARGUMENT);
        assert!(e.message.contains("`substeps` = 0"), "{}", e.message);
    }

    #[test]
    fn poses_must_be_finite_with_unit_rotations() {
        let p = ToolPose {
            position: Vec3::new(0.1, -0.2, 0.3),
            rotation: Quat::from_rotation_x(1.0),
            opening: 0.2,
        };
        assert_eq!(ViscPose::from(&p).to_pose("pose").unwrap(), p);
        let mut c = ViscPose::from(&p);
        c.rotation = [0.0, 0.0, 0.0, 2.0];
        let e = c.to_pose("pose").unwrap_err();
        assert!(
            e.message.contains("not a unit quaternion (length 2)"),
            "{}",
            e.message
        );
        c.rotation = [0.0, 0.0, 0.0, 1.0];
        c.opening = f32::NAN;
        assert!(c
            .to_pose("pose")
            .unwrap_err()
            .message
            .contains("not finite"));
    }
}
