//! The parameter classes: `Material` (per-spring constants), `Tissue` (physical
//! units), `Settings` (the solver) and `Pose` (a tool's pose). Their names and
//! presets come from the engine: the material and tissue presets are those a scene
//! file's `material = ...` accepts, the settings enumerations are parsed by the
//! engine's own `FromStr` (`viscera::names`), so a mode the engine gains is accepted
//! here without a change.

use crate::errors::invalid;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::str::FromStr;
use viscera::glam::{Quat, Vec3};
use viscera::scene_file::spec::{Preset, TissuePreset};
use viscera::{
    Dashpot, Elasticity, Kernels, Material, PronyTerm, Solver, SolverSettings, SpringMapping,
    SpringMode, StrainLimit, Tissue, ToolPose,
};

/// A strain limit as Python sees it: `(max_stretch, max_compression, compliance)`.
type Limit = (f32, f32, f32);

fn limit_in(l: Option<Limit>) -> Option<StrainLimit> {
    l.map(|(max_stretch, max_compression, compliance)| StrainLimit {
        max_stretch,
        max_compression,
        compliance,
    })
}

fn limit_out(l: Option<StrainLimit>) -> Option<Limit> {
    l.map(|l| (l.max_stretch, l.max_compression, l.compliance))
}

/// The material preset called `name`, or an error listing the names.
fn material_preset(name: &str) -> PyResult<Material> {
    Preset::from_name(name)
        .map(Preset::material)
        .ok_or_else(|| {
            let known: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
            invalid(format!(
                "unknown material preset '{name}'; known: {}",
                known.join(", ")
            ))
        })
}

/// The tissue preset called `name`, or an error listing the names.
fn tissue_preset(name: &str) -> PyResult<Tissue> {
    TissuePreset::from_name(name)
        .map(TissuePreset::tissue)
        .ok_or_else(|| {
            let known: Vec<&str> = TissuePreset::ALL.iter().map(|p| p.name()).collect();
            invalid(format!(
                "unknown tissue preset '{name}'; known: {}",
                known.join(", ")
            ))
        })
}

/// The parameters of a body as per-spring constants (viscera's `Material`): density
/// (kg/m³), wall thickness of hollow bodies (m), the cubic and linear spring
/// coefficients `k1` (N/m³) and `k2` (N/m), the spring dashpot `b1` and node damping
/// `b0` (N·s/m), a Maxwell branch (N/m, N·s/m), strain limits, volume compliance
/// (1/Pa), a hollow body's pressure ratio and the XPBD constraint damping.
///
/// `Material(preset="soft_tissue", **fields)`: the preset (`Material.presets()`),
/// with any field given by keyword replaced. Every attribute can be set; the values
/// are checked when the scene is built (the error names the body and field).
/// `strain_limit` is `(max_stretch, max_compression, compliance)` or `None` (off);
/// `volume_compliance` is a float or `None` (no volume constraints).
#[pyclass(module = "viscera", name = "Material", from_py_object)]
#[derive(Clone, Debug)]
pub struct PyMaterial {
    /// Density (kg/m³), > 0.
    #[pyo3(get, set)]
    density: f32,
    /// Wall thickness of a hollow body (m), > 0; ignored for solids.
    #[pyo3(get, set)]
    thickness: f32,
    /// Whether the body has a spring on each edge.
    #[pyo3(get, set)]
    springs: bool,
    /// Cubic spring coefficient `k1` (N/m³), ≥ 0.
    #[pyo3(get, set)]
    k1: f32,
    /// Linear spring stiffness `k2` (N/m), ≥ 0.
    #[pyo3(get, set)]
    k2: f32,
    /// Spring dashpot `b1` (N·s/m), ≥ 0.
    #[pyo3(get, set)]
    b1: f32,
    /// Node damping `b0` (N·s/m), ≥ 0.
    #[pyo3(get, set)]
    b0: f32,
    /// Maxwell branch stiffness (N/m), ≥ 0; 0 switches it off.
    #[pyo3(get, set)]
    maxwell_stiffness: f32,
    /// Maxwell branch viscosity (N·s/m), > 0 where the branch is on.
    #[pyo3(get, set)]
    maxwell_viscosity: f32,
    /// `(max_stretch, max_compression, compliance)` or None.
    #[pyo3(get, set)]
    strain_limit: Option<Limit>,
    /// Volume compliance as an inverse bulk modulus (1/Pa), or None.
    #[pyo3(get, set)]
    volume_compliance: Option<f32>,
    /// A hollow body's target volume over its rest volume, > 0.
    #[pyo3(get, set)]
    pressure: f32,
    /// XPBD damping of the volume and strain constraints, ≥ 0.
    #[pyo3(get, set)]
    constraint_damping: f32,
}

impl From<&Material> for PyMaterial {
    fn from(m: &Material) -> Self {
        Self {
            density: m.density,
            thickness: m.thickness,
            springs: m.springs,
            k1: m.k1,
            k2: m.k2,
            b1: m.b1,
            b0: m.b0,
            maxwell_stiffness: m.maxwell_stiffness,
            maxwell_viscosity: m.maxwell_viscosity,
            strain_limit: limit_out(m.strain_limit),
            volume_compliance: m.volume_compliance,
            pressure: m.pressure,
            constraint_damping: m.constraint_damping,
        }
    }
}

impl PyMaterial {
    /// The engine's material.
    pub(crate) fn to_material(&self) -> Material {
        Material {
            density: self.density,
            thickness: self.thickness,
            springs: self.springs,
            k1: self.k1,
            k2: self.k2,
            b1: self.b1,
            b0: self.b0,
            maxwell_stiffness: self.maxwell_stiffness,
            maxwell_viscosity: self.maxwell_viscosity,
            strain_limit: limit_in(self.strain_limit),
            volume_compliance: self.volume_compliance,
            pressure: self.pressure,
            constraint_damping: self.constraint_damping,
        }
    }

    fn set_field(&mut self, name: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
        match name {
            "density" => self.density = v.extract()?,
            "thickness" => self.thickness = v.extract()?,
            "springs" => self.springs = v.extract()?,
            "k1" => self.k1 = v.extract()?,
            "k2" => self.k2 = v.extract()?,
            "b1" => self.b1 = v.extract()?,
            "b0" => self.b0 = v.extract()?,
            "maxwell_stiffness" => self.maxwell_stiffness = v.extract()?,
            "maxwell_viscosity" => self.maxwell_viscosity = v.extract()?,
            "strain_limit" => self.strain_limit = v.extract()?,
            "volume_compliance" => self.volume_compliance = v.extract()?,
            "pressure" => self.pressure = v.extract()?,
            "constraint_damping" => self.constraint_damping = v.extract()?,
            _ => return Err(invalid(format!("Material has no field '{name}'"))),
        }
        Ok(())
    }
}

#[pymethods]
impl PyMaterial {
    #[new]
    #[pyo3(signature = (preset = "soft_tissue", **fields))]
    fn new(preset: &str, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut m = PyMaterial::from(&material_preset(preset)?);
        if let Some(f) = fields {
            for (k, v) in f.iter() {
                let k: String = k.extract()?;
                m.set_field(&k, &v)?;
            }
        }
        Ok(m)
    }

    /// The names `Material(preset)` accepts, in the engine's order.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        Preset::ALL.iter().map(|p| p.name()).collect()
    }

    /// Every field as a dict (a copy).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("density", self.density)?;
        d.set_item("thickness", self.thickness)?;
        d.set_item("springs", self.springs)?;
        d.set_item("k1", self.k1)?;
        d.set_item("k2", self.k2)?;
        d.set_item("b1", self.b1)?;
        d.set_item("b0", self.b0)?;
        d.set_item("maxwell_stiffness", self.maxwell_stiffness)?;
        d.set_item("maxwell_viscosity", self.maxwell_viscosity)?;
        d.set_item("strain_limit", self.strain_limit)?;
        d.set_item("volume_compliance", self.volume_compliance)?;
        d.set_item("pressure", self.pressure)?;
        d.set_item("constraint_damping", self.constraint_damping)?;
        Ok(d)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.to_material() == other.to_material()
    }

    fn __repr__(&self) -> String {
        format!("viscera.{:?}", self.to_material())
    }
}

/// The `Tissue` field name as this class spells it (`young`, `prony[1].tau`,
/// `strain_limit.max_stretch`) for the engine's check's field name.
fn tissue_field(field: &str) -> String {
    field
        .strip_prefix("elasticity.")
        .unwrap_or(field)
        .to_owned()
}

/// The spring mapping's name.
fn mapping_name(m: SpringMapping) -> &'static str {
    match m {
        SpringMapping::VolumeWeighted => "volume_weighted",
        SpringMapping::Lloyd => "lloyd",
    }
}

/// A tissue in physical units (viscera's `Tissue`, docs/tissue.md): an elasticity
/// (Young's modulus and Poisson's ratio, shear and bulk moduli, or five-constant
/// Mooney–Rivlin with a bulk modulus, all Pa), a Prony series of `(g, tau)` terms
/// (fraction, s), density (kg/m³), wall thickness (m), mass- and
/// stiffness-proportional damping (1/s, s), strain limits, the toe strain of the
/// cubic-then-linear law, pressure, constraint damping, and the mapping onto springs
/// (`"volume_weighted"` or `"lloyd"`). The builder maps it onto each body's mesh.
///
/// `Tissue(preset="soft_tissue", *, young=, poisson=, shear=, bulk=, mooney_rivlin=,
/// prony=, density=, ...)`: the preset (`Tissue.presets()`) with the given fields
/// replaced. Elasticity: give `young` and `poisson`, or `shear` and `bulk`, or
/// `mooney_rivlin=(c10, c01, c20, c11, c02)` and `bulk`. `strain_limit=False`
/// switches the limits off. Every field is checked here: a value out of range raises
/// `VisceraError` naming it (`tissue.poisson = 0.1 is below 1/4 ...`). Read-only
/// once made (make a new one to change it).
#[pyclass(module = "viscera", name = "Tissue", frozen, from_py_object)]
#[derive(Clone, Debug)]
pub struct PyTissue {
    pub(crate) inner: Tissue,
}

#[pymethods]
impl PyTissue {
    #[new]
    #[pyo3(signature = (preset = "soft_tissue", *, young = None, poisson = None, shear = None,
        bulk = None, mooney_rivlin = None, prony = None, density = None, thickness = None,
        mass_damping = None, stiffness_damping = None, strain_limit = None, toe_strain = None,
        pressure = None, constraint_damping = None, mapping = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        preset: &str,
        young: Option<f32>,
        poisson: Option<f32>,
        shear: Option<f32>,
        bulk: Option<f32>,
        mooney_rivlin: Option<(f32, f32, f32, f32, f32)>,
        prony: Option<Vec<(f32, f32)>>,
        density: Option<f32>,
        thickness: Option<f32>,
        mass_damping: Option<f32>,
        stiffness_damping: Option<f32>,
        strain_limit: Option<&Bound<'_, PyAny>>,
        toe_strain: Option<f32>,
        pressure: Option<f32>,
        constraint_damping: Option<f32>,
        mapping: Option<&str>,
    ) -> PyResult<Self> {
        let mut t = tissue_preset(preset)?;
        let given = |names: &[(&str, bool)]| -> Vec<String> {
            names
                .iter()
                .filter(|(_, g)| *g)
                .map(|(n, _)| (*n).to_owned())
                .collect()
        };
        if let Some((c10, c01, c20, c11, c02)) = mooney_rivlin {
            let extra = given(&[
                ("young", young.is_some()),
                ("poisson", poisson.is_some()),
                ("shear", shear.is_some()),
            ]);
            if !extra.is_empty() {
                return Err(invalid(format!(
                    "tissue: mooney_rivlin cannot be given with {}",
                    extra.join(", ")
                )));
            }
            let bulk = match (bulk, &t.elasticity) {
                (Some(b), _) => b,
                (None, Elasticity::MooneyRivlin { bulk, .. }) => *bulk,
                _ => return Err(invalid("tissue: mooney_rivlin needs bulk")),
            };
            t.elasticity = Elasticity::MooneyRivlin {
                c10,
                c01,
                c20,
                c11,
                c02,
                bulk,
            };
        } else if young.is_some() || poisson.is_some() {
            if shear.is_some() || bulk.is_some() {
                return Err(invalid(
                    "tissue: give young and poisson, or shear and bulk, not both",
                ));
            }
            let (y0, p0) = match t.elasticity {
                Elasticity::Young { young, poisson } => (Some(young), Some(poisson)),
                _ => (None, None),
            };
            let (Some(young), Some(poisson)) = (young.or(y0), poisson.or(p0)) else {
                return Err(invalid("tissue: young and poisson go together (give both)"));
            };
            t.elasticity = Elasticity::Young { young, poisson };
        } else if shear.is_some() || bulk.is_some() {
            match (&mut t.elasticity, shear, bulk) {
                (Elasticity::MooneyRivlin { bulk: b, .. }, None, Some(v)) => *b = v,
                (Elasticity::ShearBulk { shear: s, bulk: b }, sh, bu) => {
                    *s = sh.unwrap_or(*s);
                    *b = bu.unwrap_or(*b);
                }
                (_, Some(shear), Some(bulk)) => {
                    t.elasticity = Elasticity::ShearBulk { shear, bulk }
                }
                _ => return Err(invalid("tissue: shear and bulk go together (give both)")),
            }
        }
        if let Some(p) = prony {
            t.prony = p.into_iter().map(|(g, tau)| PronyTerm { g, tau }).collect();
        }
        if let Some(v) = density {
            t.density = v;
        }
        if let Some(v) = thickness {
            t.thickness = v;
        }
        if let Some(v) = mass_damping {
            t.mass_damping = v;
        }
        if let Some(v) = stiffness_damping {
            t.stiffness_damping = v;
        }
        if let Some(s) = strain_limit {
            if s.extract::<bool>().is_ok_and(|b| !b) {
                t.strain_limit = None;
            } else {
                t.strain_limit = limit_in(Some(s.extract::<Limit>().map_err(|_| {
                    invalid("tissue: strain_limit is (max_stretch, max_compression, compliance) or False")
                })?));
            }
        }
        if let Some(v) = toe_strain {
            t.toe_strain = v;
        }
        if let Some(v) = pressure {
            t.pressure = v;
        }
        if let Some(v) = constraint_damping {
            t.constraint_damping = v;
        }
        if let Some(m) = mapping {
            t.mapping = match m {
                "volume_weighted" => SpringMapping::VolumeWeighted,
                "lloyd" => SpringMapping::Lloyd,
                _ => {
                    return Err(invalid(format!(
                        "tissue: mapping '{m}' is not one of volume_weighted, lloyd"
                    )))
                }
            };
        }
        if let Err((field, value, reason)) = t.check() {
            return Err(invalid(format!(
                "tissue.{} = {value} {reason}",
                tissue_field(field)
            )));
        }
        Ok(Self { inner: t })
    }

    /// The names `Tissue(preset)` accepts, in the engine's order.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        TissuePreset::ALL.iter().map(|p| p.name()).collect()
    }

    /// The elasticity as a dict: `{"kind": "young", "young": E, "poisson": nu}`,
    /// `{"kind": "shear_bulk", "shear": mu, "bulk": K}` or `{"kind": "mooney_rivlin",
    /// "c10": ..., "c01": ..., "c20": ..., "c11": ..., "c02": ..., "bulk": K}` (Pa).
    #[getter]
    fn elasticity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        match self.inner.elasticity {
            Elasticity::Young { young, poisson } => {
                d.set_item("kind", "young")?;
                d.set_item("young", young)?;
                d.set_item("poisson", poisson)?;
            }
            Elasticity::ShearBulk { shear, bulk } => {
                d.set_item("kind", "shear_bulk")?;
                d.set_item("shear", shear)?;
                d.set_item("bulk", bulk)?;
            }
            Elasticity::MooneyRivlin {
                c10,
                c01,
                c20,
                c11,
                c02,
                bulk,
            } => {
                d.set_item("kind", "mooney_rivlin")?;
                for (k, v) in [
                    ("c10", c10),
                    ("c01", c01),
                    ("c20", c20),
                    ("c11", c11),
                    ("c02", c02),
                    ("bulk", bulk),
                ] {
                    d.set_item(k, v)?;
                }
            }
        }
        Ok(d)
    }

    /// Small-strain shear modulus (Pa) of the elasticity.
    #[getter]
    fn shear_modulus(&self) -> f64 {
        self.inner.elasticity.shear_modulus()
    }

    /// The Prony series as a list of `(g, tau)` (fraction, s).
    #[getter]
    fn prony(&self) -> Vec<(f32, f32)> {
        self.inner.prony.iter().map(|p| (p.g, p.tau)).collect()
    }

    /// Density (kg/m³).
    #[getter]
    fn density(&self) -> f32 {
        self.inner.density
    }

    /// Wall thickness of a hollow body (m).
    #[getter]
    fn thickness(&self) -> f32 {
        self.inner.thickness
    }

    /// Mass-proportional damping rate (1/s).
    #[getter]
    fn mass_damping(&self) -> f32 {
        self.inner.mass_damping
    }

    /// Stiffness-proportional damping time (s).
    #[getter]
    fn stiffness_damping(&self) -> f32 {
        self.inner.stiffness_damping
    }

    /// `(max_stretch, max_compression, compliance)` or None.
    #[getter]
    fn strain_limit(&self) -> Option<Limit> {
        limit_out(self.inner.strain_limit)
    }

    /// Toe strain of the cubic-then-linear law (0: linear springs).
    #[getter]
    fn toe_strain(&self) -> f32 {
        self.inner.toe_strain
    }

    /// A hollow body's target volume over its rest volume.
    #[getter]
    fn pressure(&self) -> f32 {
        self.inner.pressure
    }

    /// XPBD damping of the volume and strain constraints.
    #[getter]
    fn constraint_damping(&self) -> f32 {
        self.inner.constraint_damping
    }

    /// `"volume_weighted"` or `"lloyd"`.
    #[getter]
    fn mapping(&self) -> &'static str {
        mapping_name(self.inner.mapping)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!("viscera.{:?}", self.inner)
    }
}

/// An enumeration setting parsed by the engine's `FromStr`.
fn parse<T: FromStr>(field: &str, v: &str) -> PyResult<T>
where
    T::Err: std::fmt::Display,
{
    T::from_str(v).map_err(|e| invalid(format!("settings.{field}: {e}")))
}

/// How a frame is advanced (viscera's `SolverSettings`): frame length `frame_dt` (s),
/// `substeps` per frame, projection sweeps `iterations` per substep, `gravity`
/// (m/s²), `max_substeps` of adaptive substepping, and four modes by name:
/// `dashpot`, `kernels`, `spring_mode`, `solver` (the names the engine parses,
/// listed by `Settings.names("spring_mode")` and so on).
///
/// `Settings(**fields)`: the defaults (1/60 s, 8 substeps, 4 sweeps, gravity
/// (0, 0, -9.81), auto dashpots, SIMD kernels, explicit springs, Gauss–Seidel, 512)
/// with the given fields replaced. An unknown mode name raises at once; the numbers
/// are checked by `validate()` and wherever the settings are used.
#[pyclass(module = "viscera", name = "Settings", from_py_object)]
#[derive(Clone, Debug)]
pub struct PySettings {
    pub(crate) inner: SolverSettings,
}

#[pymethods]
impl PySettings {
    #[new]
    #[pyo3(signature = (**fields))]
    fn new(fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut s = Self {
            inner: SolverSettings::default(),
        };
        if let Some(f) = fields {
            for (k, v) in f.iter() {
                let k: String = k.extract()?;
                let obj = Bound::new(f.py(), s.clone())?;
                obj.setattr(k.as_str(), &v).map_err(|e| {
                    if e.is_instance_of::<pyo3::exceptions::PyAttributeError>(f.py()) {
                        invalid(format!("Settings has no field '{k}'"))
                    } else {
                        e
                    }
                })?;
                s = obj.borrow().clone();
            }
        }
        Ok(s)
    }

    /// The names a mode setting accepts: `what` is `"dashpot"`, `"kernels"`,
    /// `"spring_mode"` or `"solver"`.
    #[staticmethod]
    fn names(what: &str) -> PyResult<Vec<&'static str>> {
        Ok(match what {
            "dashpot" => Dashpot::NAMES.to_vec(),
            "kernels" => Kernels::NAMES.to_vec(),
            "spring_mode" => SpringMode::NAMES.to_vec(),
            "solver" => Solver::NAMES.to_vec(),
            _ => {
                return Err(invalid(format!(
                    "'{what}' is not a mode setting (dashpot, kernels, spring_mode, solver)"
                )))
            }
        })
    }

    /// Check every field; raises `VisceraError` naming the first bad one.
    fn validate(&self) -> PyResult<()> {
        self.inner.validate().map_err(|e| invalid(e.to_string()))
    }

    /// Frame length (s).
    #[getter]
    fn frame_dt(&self) -> f32 {
        self.inner.frame_dt
    }
    #[setter]
    fn set_frame_dt(&mut self, v: f32) {
        self.inner.frame_dt = v;
    }
    /// Substeps per frame.
    #[getter]
    fn substeps(&self) -> u32 {
        self.inner.substeps
    }
    #[setter]
    fn set_substeps(&mut self, v: u32) {
        self.inner.substeps = v;
    }
    /// Projection sweeps per substep.
    #[getter]
    fn iterations(&self) -> u32 {
        self.inner.iterations
    }
    #[setter]
    fn set_iterations(&mut self, v: u32) {
        self.inner.iterations = v;
    }
    /// Most substeps adaptive substepping may split a frame into.
    #[getter]
    fn max_substeps(&self) -> u32 {
        self.inner.max_substeps
    }
    #[setter]
    fn set_max_substeps(&mut self, v: u32) {
        self.inner.max_substeps = v;
    }
    /// Gravity (m/s²) as `(x, y, z)`.
    #[getter]
    fn gravity(&self) -> (f32, f32, f32) {
        let g = self.inner.gravity;
        (g.x, g.y, g.z)
    }
    #[setter]
    fn set_gravity(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.gravity = crate::arrays::vec3(v, "settings.gravity")?;
        Ok(())
    }
    /// How spring dashpots are integrated (`Settings.names("dashpot")`).
    #[getter]
    fn dashpot(&self) -> &'static str {
        self.inner.dashpot.name()
    }
    #[setter]
    fn set_dashpot(&mut self, v: &str) -> PyResult<()> {
        self.inner.dashpot = parse("dashpot", v)?;
        Ok(())
    }
    /// Scalar or SIMD kernels (`Settings.names("kernels")`).
    #[getter]
    fn kernels(&self) -> &'static str {
        self.inner.kernels.name()
    }
    #[setter]
    fn set_kernels(&mut self, v: &str) -> PyResult<()> {
        self.inner.kernels = parse("kernels", v)?;
        Ok(())
    }
    /// How springs enter the step (`Settings.names("spring_mode")`).
    #[getter]
    fn spring_mode(&self) -> &'static str {
        self.inner.spring_mode.name()
    }
    #[setter]
    fn set_spring_mode(&mut self, v: &str) -> PyResult<()> {
        self.inner.spring_mode = parse("spring_mode", v)?;
        Ok(())
    }
    /// The sweeps over internal constraints (`Settings.names("solver")`).
    #[getter]
    fn solver(&self) -> &'static str {
        self.inner.solver.name()
    }
    #[setter]
    fn set_solver(&mut self, v: &str) -> PyResult<()> {
        self.inner.solver = parse("solver", v)?;
        Ok(())
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!("viscera.{:?}", self.inner)
    }
}

/// Where a tool is (viscera's `ToolPose`): `position` of the tool frame's origin (m;
/// a grasper's jaw hinge), `rotation` a unit quaternion `(x, y, z, w)` (used as
/// given, its length within 1e-3 of 1), `opening` the jaw angle (rad; a grasper
/// grasps when it closes below 0.15 and lets go when it opens past 0.3).
///
/// `Pose(position=(0, 0, 0), rotation=(0, 0, 0, 1), opening=0.6)`; position and
/// rotation may be any sequence or array of 3 and 4 numbers.
#[pyclass(module = "viscera", name = "Pose", from_py_object)]
#[derive(Clone, Debug)]
pub struct PyPose {
    position: (f32, f32, f32),
    rotation: (f32, f32, f32, f32),
    /// Jaw opening (rad).
    #[pyo3(get, set)]
    opening: f32,
}

impl From<&ToolPose> for PyPose {
    fn from(p: &ToolPose) -> Self {
        let q = p.rotation;
        Self {
            position: (p.position.x, p.position.y, p.position.z),
            rotation: (q.x, q.y, q.z, q.w),
            opening: p.opening,
        }
    }
}

impl PyPose {
    /// The engine's pose: finite, with a unit quaternion.
    pub(crate) fn to_pose(&self, what: &str) -> PyResult<ToolPose> {
        let (x, y, z) = self.position;
        let (qx, qy, qz, qw) = self.rotation;
        let p = ToolPose {
            position: Vec3::new(x, y, z),
            rotation: Quat::from_xyzw(qx, qy, qz, qw),
            opening: self.opening,
        };
        if !p.is_finite() {
            return Err(invalid(format!(
                "{what} is not finite (position {:?}, rotation {:?}, opening {})",
                self.position, self.rotation, self.opening
            )));
        }
        let len = p.rotation.length();
        if (len - 1.0).abs() > 1e-3 {
            return Err(invalid(format!(
                "{what}: rotation {:?} is not a unit quaternion (length {len})",
                self.rotation
            )));
        }
        Ok(p)
    }
}

#[pymethods]
impl PyPose {
    #[new]
    #[pyo3(signature = (position = None, rotation = None, opening = 0.6))]
    fn new(
        position: Option<&Bound<'_, PyAny>>,
        rotation: Option<&Bound<'_, PyAny>>,
        opening: f32,
    ) -> PyResult<Self> {
        let mut p = Self {
            position: (0.0, 0.0, 0.0),
            rotation: (0.0, 0.0, 0.0, 1.0),
            opening,
        };
        if let Some(v) = position {
            p.set_position(v)?;
        }
        if let Some(v) = rotation {
            p.set_rotation(v)?;
        }
        Ok(p)
    }

    /// Origin of the tool frame (m), `(x, y, z)`; set from any 3 numbers.
    #[getter]
    fn position(&self) -> (f32, f32, f32) {
        self.position
    }
    #[setter]
    fn set_position(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = crate::arrays::vec3(v, "pose.position")?;
        self.position = (p.x, p.y, p.z);
        Ok(())
    }

    /// Rotation, a unit quaternion `(x, y, z, w)`; set from any 4 numbers.
    #[getter]
    fn rotation(&self) -> (f32, f32, f32, f32) {
        self.rotation
    }
    #[setter]
    fn set_rotation(&mut self, v: &Bound<'_, PyAny>) -> PyResult<()> {
        let [x, y, z, w] = crate::arrays::fixed::<4>(v, "pose.rotation")?;
        self.rotation = (x, y, z, w);
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!(
            "viscera.Pose(position={:?}, rotation={:?}, opening={})",
            self.position, self.rotation, self.opening
        )
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.position == other.position
            && self.rotation == other.rotation
            && self.opening == other.opening
    }
}

/// A body's material argument: a `Material`, a `Tissue`, a preset name
/// (`"liver"`, or `"tissue:liver"` for the tissue preset), or None (soft tissue).
pub(crate) fn body_material(obj: Option<&Bound<'_, PyAny>>) -> PyResult<viscera::BodyMaterial> {
    use viscera::BodyMaterial;
    let Some(obj) = obj else {
        return Ok(BodyMaterial::Springs(Material::default()));
    };
    if obj.is_none() {
        return Ok(BodyMaterial::Springs(Material::default()));
    }
    if let Ok(m) = obj.cast::<PyMaterial>() {
        return Ok(BodyMaterial::Springs(m.borrow().to_material()));
    }
    if let Ok(t) = obj.cast::<PyTissue>() {
        return Ok(BodyMaterial::Tissue(t.get().inner.clone()));
    }
    if let Ok(name) = obj.extract::<String>() {
        if let Some(t) = name.strip_prefix(TissuePreset::PREFIX) {
            return Ok(BodyMaterial::Tissue(tissue_preset(t)?));
        }
        return Ok(BodyMaterial::Springs(material_preset(&name)?));
    }
    Err(pyo3::exceptions::PyTypeError::new_err(format!(
        "material: {} is not a Material, a Tissue or a preset name",
        obj.get_type().name()?
    )))
}

/// A pose argument: a `Pose`, or a `(position, rotation, opening)` tuple.
pub(crate) fn pose_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<ToolPose> {
    if let Ok(p) = obj.cast::<PyPose>() {
        return p.borrow().to_pose(what);
    }
    if let Ok(t) = obj.cast::<PyTuple>() {
        if t.len() == 3 {
            let position = crate::arrays::vec3(&t.get_item(0)?, "pose.position")?;
            let r = crate::arrays::fixed::<4>(&t.get_item(1)?, "pose.rotation")?;
            let opening: f32 = t.get_item(2)?.extract()?;
            return PyPose {
                position: (position.x, position.y, position.z),
                rotation: (r[0], r[1], r[2], r[3]),
                opening,
            }
            .to_pose(what);
        }
    }
    Err(pyo3::exceptions::PyTypeError::new_err(format!(
        "{what}: give a viscera.Pose or (position, rotation, opening)"
    )))
}

/// Register the classes.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMaterial>()?;
    m.add_class::<PyTissue>()?;
    m.add_class::<PySettings>()?;
    m.add_class::<PyPose>()?;
    Ok(())
}
