//! The plain parameter structs (`ViscMaterial`, `ViscSettings`, `ViscPose`), their
//! defaults and presets, and their conversion to and from viscera's types.

use crate::error::{guard, Error, Result, ViscStatus};
use crate::ffi::{self, Out};
use std::ffi::c_char;
use viscera::glam::{Quat, Vec3};
use viscera::{
    Dashpot, Kernels, Material, Solver, SolverSettings, SpringMode, StrainLimit, ToolPose,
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
    /// `VISC_SPRING_MODE_EXPLICIT`, `VISC_SPRING_MODE_CONSTRAINT` or
    /// `VISC_SPRING_MODE_VBD`.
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
                v => {
                    return Err(unknown(
                        "spring_mode",
                        v,
                        "0 (EXPLICIT), 1 (CONSTRAINT), 2 (VBD)",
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
