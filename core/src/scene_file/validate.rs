//! The checks that need no mesh: names, references, which fields go together,
//! ranges. [`super::parse_str`] runs them, and [`super::SceneFile::build`] again (a
//! scene may have been changed in code in between).

use super::error::{FieldPath, SceneFileError, Source};
use super::spec::{
    BodyKindSpec, BoundSpec, MaterialSpec, OrOff, Preset, RelativeTo, RotationSpec, SceneFile,
    Selection, SettingsSpec, ShapeSpec, ShapeType, StrainLimitSpec, TissuePreset, TissueSpec,
    ToolSpec,
};
use crate::builder::BodyMaterial;
use crate::geometry::procedural::MAX_SUBDIVISIONS;
use crate::material::{Material, StrainLimit};
use crate::solver::SolverSettings;
use crate::tissue::{Elasticity, PronyTerm, Tissue};
use crate::tool::ToolDesc;
use glam::{Quat, Vec3};
use std::collections::BTreeSet;

/// Shorthand for the error type.
pub(crate) type R<T> = Result<T, SceneFileError>;

/// Largest node count of a box shape.
pub(crate) const MAX_BOX_NODES: u64 = 2_000_000;
/// Most nodes one grasp may hold (the builder reserves a slot for each).
pub(crate) const MAX_GRASP: usize = 100_000;
/// Node counts the organ shapes take.
pub(crate) const ORGAN_NODES: (usize, usize) = (100, 1_000_000);

pub(crate) fn nonneg(src: &Source, path: &FieldPath, v: f32) -> R<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(src.error(path, format!("must be finite and >= 0, got {v}")))
    }
}

pub(crate) fn positive(src: &Source, path: &FieldPath, v: f32) -> R<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(src.error(path, format!("must be finite and > 0, got {v}")))
    }
}

fn positive64(src: &Source, path: &FieldPath, v: f64) -> R<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(src.error(path, format!("must be finite and > 0, got {v}")))
    }
}

fn finite3(src: &Source, path: &FieldPath, v: [f32; 3]) -> R<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(src.error(path, "must be finite"))
    }
}

/// The solver settings a `[settings]` table gives.
pub(crate) fn solver_settings(src: &Source, spec: Option<&SettingsSpec>) -> R<SolverSettings> {
    let d = SolverSettings::default();
    let Some(s) = spec else { return Ok(d) };
    let here = FieldPath::root().key("settings");
    let settings = SolverSettings {
        frame_dt: s.frame_dt.unwrap_or(d.frame_dt),
        substeps: s.substeps.unwrap_or(d.substeps),
        iterations: s.iterations.unwrap_or(d.iterations),
        gravity: s.gravity.map_or(d.gravity, Vec3::from),
        dashpot: s.dashpot.unwrap_or(d.dashpot),
        kernels: s.kernels.unwrap_or(d.kernels),
        spring_mode: s.spring_mode.unwrap_or(d.spring_mode),
        solver: s.solver.unwrap_or(d.solver),
        max_substeps: s.max_substeps.unwrap_or(d.max_substeps),
    };
    if let Err(e) = settings.validate() {
        return Err(src.error(&here.key(e.field), e.reason));
    }
    if s.threads == Some(0) {
        return Err(src.error(&here.key("threads"), "must be at least 1"));
    }
    Ok(settings)
}

/// The material `spec` describes.
pub(crate) fn material(spec: &MaterialSpec) -> Material {
    let mut m = spec.preset.unwrap_or(Preset::SoftTissue).material();
    let set = |dst: &mut f32, v: Option<f32>| {
        if let Some(v) = v {
            *dst = v;
        }
    };
    set(&mut m.density, spec.density);
    set(&mut m.thickness, spec.thickness);
    if let Some(v) = spec.springs {
        m.springs = v;
    }
    set(&mut m.k1, spec.k1);
    set(&mut m.k2, spec.k2);
    set(&mut m.b1, spec.b1);
    set(&mut m.b0, spec.b0);
    set(&mut m.maxwell_stiffness, spec.maxwell_stiffness);
    set(&mut m.maxwell_viscosity, spec.maxwell_viscosity);
    m.strain_limit = strain_limit(m.strain_limit, spec.strain_limit.as_ref());
    match spec.volume_compliance {
        None => {}
        Some(OrOff::Off) => m.volume_compliance = None,
        Some(OrOff::On(c)) => m.volume_compliance = Some(c),
    }
    set(&mut m.pressure, spec.pressure);
    set(&mut m.constraint_damping, spec.constraint_damping);
    m
}

/// A preset's strain limit with a file's `strain_limit` applied: `false` removes it,
/// a table overrides its fields (or, where there is none, those of
/// `max_stretch = 0.5, max_compression = 0.5, compliance = 0`).
fn strain_limit(
    base: Option<StrainLimit>,
    spec: Option<&OrOff<StrainLimitSpec>>,
) -> Option<StrainLimit> {
    match spec {
        None => base,
        Some(OrOff::Off) => None,
        Some(OrOff::On(l)) => {
            let base = base.unwrap_or(StrainLimit {
                max_stretch: 0.5,
                max_compression: 0.5,
                compliance: 0.0,
            });
            Some(StrainLimit {
                max_stretch: l.max_stretch.unwrap_or(base.max_stretch),
                max_compression: l.max_compression.unwrap_or(base.max_compression),
                compliance: l.compliance.unwrap_or(base.compliance),
            })
        }
    }
}

/// The elasticity forms of a `[tissues]` table: name and keys (`bulk` last, as it
/// belongs to two forms).
const ELASTICITY_FORMS: [(&str, &[&str]); 3] = [
    ("young + poisson", &["young", "poisson"]),
    ("shear + bulk", &["shear", "bulk"]),
    (
        "c10, c01, c20, c11, c02 + bulk (Mooney–Rivlin)",
        &["c10", "c01", "c20", "c11", "c02", "bulk"],
    ),
];

const ONE_FORM: &str =
    "give exactly one of young + poisson, shear + bulk, or c10, c01, c20, c11, c02 + bulk";

/// The elasticity a `[tissues]` table gives, if it gives one; `here` is the table.
fn tissue_elasticity(src: &Source, here: &FieldPath, t: &TissueSpec) -> R<Option<Elasticity>> {
    let keys: [(&str, Option<f32>); 9] = [
        ("young", t.young),
        ("poisson", t.poisson),
        ("shear", t.shear),
        ("c10", t.c10),
        ("c01", t.c01),
        ("c20", t.c20),
        ("c11", t.c11),
        ("c02", t.c02),
        ("bulk", t.bulk),
    ];
    let given: Vec<&str> = keys
        .iter()
        .filter(|(_, v)| v.is_some())
        .map(|(k, _)| *k)
        .collect();
    let Some(&first) = given.first() else {
        return Ok(None);
    };
    if given == ["bulk"] {
        return Err(src.error(
            &here.key("bulk"),
            format!("`bulk` alone is not an elasticity: {ONE_FORM}"),
        ));
    }
    // `first` is not `bulk` here, so it names one form.
    let (form, form_keys) = ELASTICITY_FORMS
        .into_iter()
        .find(|(_, k)| k.contains(&first))
        .unwrap_or(ELASTICITY_FORMS[0]);
    if let Some(other) = given.iter().find(|k| !form_keys.contains(k)) {
        return Err(src.error(
            &here.key(other),
            format!("`{other}` and `{first}` belong to different elasticity forms: {ONE_FORM}"),
        ));
    }
    if let Some(missing) = form_keys.iter().find(|k| !given.contains(k)) {
        return Err(src.error(
            here,
            format!(
                "the elasticity {form} needs `{missing}` too (a tissue's elasticity replaces the preset's as a whole)"
            ),
        ));
    }
    let v = |x: Option<f32>| x.unwrap_or(0.0);
    Ok(Some(match form_keys[0] {
        "young" => Elasticity::Young {
            young: v(t.young),
            poisson: v(t.poisson),
        },
        "shear" => Elasticity::ShearBulk {
            shear: v(t.shear),
            bulk: v(t.bulk),
        },
        _ => Elasticity::MooneyRivlin {
            c10: v(t.c10),
            c01: v(t.c01),
            c20: v(t.c20),
            c11: v(t.c11),
            c02: v(t.c02),
            bulk: v(t.bulk),
        },
    }))
}

/// The tissue a `[tissues]` table (at `here`) describes; the elasticity forms are
/// checked, the values are not (see [`check_tissue`]).
pub(crate) fn tissue(src: &Source, here: &FieldPath, spec: &TissueSpec) -> R<Tissue> {
    let mut t = spec.preset.unwrap_or(TissuePreset::SoftTissue).tissue();
    if let Some(e) = tissue_elasticity(src, here, spec)? {
        t.elasticity = e;
    }
    if let Some(p) = &spec.prony {
        t.prony = p.iter().map(|p| PronyTerm { g: p.g, tau: p.tau }).collect();
    }
    let set = |dst: &mut f32, v: Option<f32>| {
        if let Some(v) = v {
            *dst = v;
        }
    };
    set(&mut t.density, spec.density);
    set(&mut t.thickness, spec.thickness);
    set(&mut t.mass_damping, spec.mass_damping);
    set(&mut t.stiffness_damping, spec.stiffness_damping);
    t.strain_limit = strain_limit(t.strain_limit, spec.strain_limit.as_ref());
    set(&mut t.toe_strain, spec.toe_strain);
    set(&mut t.pressure, spec.pressure);
    set(&mut t.constraint_damping, spec.constraint_damping);
    if let Some(m) = spec.mapping {
        t.mapping = m;
    }
    Ok(t)
}

/// Check a `[tissues]` table's values with [`Tissue::check`], the error located at
/// the key it comes from (a Prony term's by its index).
fn check_tissue(src: &Source, here: &FieldPath, spec: &TissueSpec) -> R<()> {
    let t = tissue(src, here, spec)?;
    let Err((field, value, reason)) = t.check() else {
        return Ok(());
    };
    let mut p = here.clone();
    if let Some(key) = field.strip_prefix("prony.") {
        // The first term whose prefix of the series fails.
        let n = (1..=t.prony.len())
            .find(|&n| {
                Tissue {
                    prony: t.prony[..n].to_vec(),
                    ..t.clone()
                }
                .check()
                .is_err_and(|(f, ..)| f.starts_with("prony."))
            })
            .unwrap_or(1);
        p = p.key("prony").index(n - 1).key(key);
    } else {
        let field = field.strip_prefix("elasticity.").unwrap_or(field);
        // `c10 + c01`: the sum of two keys; point at the first.
        let field = field.split(' ').next().unwrap_or(field);
        for part in field.split('.') {
            p = p.key(part);
        }
    }
    Err(src.error(&p, format!("{reason}, got {value}")))
}

fn unknown_material(scene: &SceneFile, path: &FieldPath, name: &str) -> SceneFileError {
    let defined: Vec<&str> = scene
        .materials
        .keys()
        .chain(scene.tissues.keys())
        .map(String::as_str)
        .collect();
    let presets: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
    let tissues: Vec<String> = TissuePreset::ALL
        .iter()
        .map(|p| format!("{}{}", TissuePreset::PREFIX, p.name()))
        .collect();
    scene.source.error(
        path,
        format!(
            "unknown material '{name}' (defined: {}; presets: {}; tissue presets: {})",
            if defined.is_empty() {
                "none".to_owned()
            } else {
                defined.join(", ")
            },
            presets.join(", "),
            tissues.join(", ")
        ),
    )
}

/// Whether `name` names a tissue: a `[tissues]` entry or `tissue:` and anything.
fn names_tissue(scene: &SceneFile, name: &str) -> bool {
    scene.tissues.contains_key(name) || name.starts_with(TissuePreset::PREFIX)
}

/// The per-spring material called `name` (a `[materials]` entry or a preset), or an
/// error at `path` (a tissue's name is one: what takes this has no mesh to map it
/// onto).
pub(crate) fn find_material(scene: &SceneFile, path: &FieldPath, name: &str) -> R<Material> {
    if names_tissue(scene, name) && !scene.materials.contains_key(name) {
        return Err(scene.source.error(
            path,
            format!(
                "'{name}' is a tissue; this takes per-spring constants: a [materials] entry or a material preset"
            ),
        ));
    }
    if let Some(spec) = scene.materials.get(name) {
        return Ok(material(spec));
    }
    if let Some(p) = Preset::from_name(name) {
        return Ok(p.material());
    }
    Err(unknown_material(scene, path, name))
}

/// What a body's `material = "NAME"` names: a `[tissues]` entry, a `[materials]`
/// entry, `tissue:` and a tissue preset, or a material preset, in that order; or an
/// error at `path`.
pub(crate) fn find_body_material(
    scene: &SceneFile,
    path: &FieldPath,
    name: &str,
) -> R<BodyMaterial> {
    if let Some(spec) = scene.tissues.get(name) {
        let here = FieldPath::root().key("tissues").key(name);
        return Ok(BodyMaterial::Tissue(tissue(&scene.source, &here, spec)?));
    }
    if let Some(spec) = scene.materials.get(name) {
        return Ok(BodyMaterial::Springs(material(spec)));
    }
    if let Some(preset) = name.strip_prefix(TissuePreset::PREFIX) {
        return match TissuePreset::from_name(preset) {
            Some(p) => Ok(BodyMaterial::Tissue(p.tissue())),
            None => {
                let known: Vec<&str> = TissuePreset::ALL.iter().map(|p| p.name()).collect();
                Err(scene.source.error(
                    path,
                    format!(
                        "unknown tissue preset '{preset}' (tissue presets: {})",
                        known
                            .iter()
                            .map(|k| format!("{}{k}", TissuePreset::PREFIX))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ))
            }
        };
    }
    if let Some(p) = Preset::from_name(name) {
        return Ok(BodyMaterial::Springs(p.material()));
    }
    Err(unknown_material(scene, path, name))
}

/// The unit quaternion a rotation gives.
pub(crate) fn rotation(src: &Source, path: &FieldPath, r: &RotationSpec) -> R<Quat> {
    match *r {
        RotationSpec::Quaternion(q) => {
            let q = Quat::from_array(q);
            let len = q.length();
            if q.is_finite() && len.is_finite() && len > 1e-6 {
                Ok(q / len)
            } else {
                Err(src.error(path, "the quaternion must be finite and non-zero"))
            }
        }
        RotationSpec::AxisAngle { axis, angle } => {
            let a = Vec3::from(axis);
            let len = a.length();
            if !(a.is_finite() && len.is_finite() && len > 1e-6 && angle.is_finite()) {
                return Err(src.error(
                    path,
                    "the axis must be finite and non-zero and the angle finite",
                ));
            }
            Ok(Quat::from_axis_angle(a / len, angle))
        }
    }
}

fn check_bound(src: &Source, path: &FieldPath, b: &BoundSpec) -> R<()> {
    if !b.value.is_finite() {
        return Err(src.error(&path.key("value"), "must be finite"));
    }
    match (b.relative_to, b.node) {
        (Some(RelativeTo::Node), None) => Err(src.error(
            &path.key("relative_to"),
            "relative_to = \"node\" needs `node`, the node the value is measured from",
        )),
        (Some(RelativeTo::Node), Some(_)) => Ok(()),
        (_, Some(_)) => Err(src.error(
            &path.key("node"),
            "`node` applies only with relative_to = \"node\"",
        )),
        (_, None) => Ok(()),
    }
}

/// Check a selection's structure (its node indices are checked against the mesh at
/// build time).
pub(crate) fn check_selection(src: &Source, path: &FieldPath, s: &Selection) -> R<()> {
    let any = s.nodes.is_some()
        || s.below.is_some()
        || s.above.is_some()
        || s.inside.is_some()
        || s.surface == Some(true)
        || s.all == Some(true);
    if !any {
        return Err(src.error(
            path,
            "a node selection needs at least one of nodes, below, above, box, surface = true, all = true",
        ));
    }
    for (key, bounds) in [("below", &s.below), ("above", &s.above)] {
        if let Some(b) = bounds {
            for (i, b) in b.entries() {
                check_bound(src, &path.key(key).maybe_index(i), b)?;
            }
        }
    }
    if let Some(b) = &s.inside {
        let p = path.key("box");
        finite3(src, &p.key("min"), b.min)?;
        finite3(src, &p.key("max"), b.max)?;
        if (0..3).any(|k| b.min[k] > b.max[k]) {
            return Err(src.error(&p, "min must not exceed max on any axis"));
        }
    }
    Ok(())
}

fn check_shape(src: &Source, path: &FieldPath, kind: BodyKindSpec, s: &ShapeSpec) -> R<()> {
    let fits = match s.kind {
        ShapeType::Box | ShapeType::Liver => kind == BodyKindSpec::Solid,
        ShapeType::Gallbladder | ShapeType::Icosphere | ShapeType::Ellipsoid => {
            kind == BodyKindSpec::Hollow
        }
        ShapeType::Points => kind == BodyKindSpec::Custom,
    };
    if !fits {
        let wants = match s.kind {
            ShapeType::Box | ShapeType::Liver => "solid",
            ShapeType::Points => "custom",
            _ => "hollow",
        };
        return Err(src.error(
            &path.key("type"),
            format!(
                "a {} shape makes a {wants} body, but the body's kind is {}",
                s.kind.name(),
                kind.name()
            ),
        ));
    }
    let given: [(&str, bool); 11] = [
        ("min", s.min.is_some()),
        ("size", s.size.is_some()),
        ("cells", s.cells.is_some()),
        ("center", s.center.is_some()),
        ("nodes", s.nodes.is_some()),
        ("radius", s.radius.is_some()),
        ("radii", s.radii.is_some()),
        ("subdivisions", s.subdivisions.is_some()),
        ("positions", s.positions.is_some()),
        ("masses", s.masses.is_some()),
        ("edges", s.edges.is_some()),
    ];
    let (required, optional): (&[&str], &[&str]) = match s.kind {
        ShapeType::Box => (&["min", "size", "cells"], &[]),
        ShapeType::Liver | ShapeType::Gallbladder => (&["nodes"], &["center"]),
        ShapeType::Icosphere => (&["radius", "subdivisions"], &["center"]),
        ShapeType::Ellipsoid => (&["radii", "subdivisions"], &["center"]),
        ShapeType::Points => (&["positions", "masses"], &["edges"]),
    };
    for (name, present) in given {
        let wanted = required.contains(&name) || optional.contains(&name);
        if present && !wanted {
            return Err(src.error(
                &path.key(name),
                format!("`{name}` does not apply to a {} shape", s.kind.name()),
            ));
        }
        if !present && required.contains(&name) {
            return Err(src.error(path, format!("a {} shape needs `{name}`", s.kind.name())));
        }
    }
    if let Some(v) = s.min {
        finite3(src, &path.key("min"), v)?;
    }
    if let Some(v) = s.center {
        finite3(src, &path.key("center"), v)?;
    }
    for (name, v) in [("size", s.size), ("radii", s.radii)] {
        if let Some(v) = v {
            for (k, x) in v.into_iter().enumerate() {
                positive(src, &path.key(name).index(k), x)?;
            }
        }
    }
    if let Some(r) = s.radius {
        positive(src, &path.key("radius"), r)?;
    }
    if let Some(c) = s.cells {
        for (k, n) in c.into_iter().enumerate() {
            if !(1..=1024).contains(&n) {
                return Err(src.error(
                    &path.key("cells").index(k),
                    format!("cells per axis must be in 1..=1024, got {n}"),
                ));
            }
        }
        let nodes: u64 = c.iter().map(|&n| u64::from(n) + 1).product();
        if nodes > MAX_BOX_NODES {
            return Err(src.error(
                &path.key("cells"),
                format!("{nodes} nodes; a box shape has at most {MAX_BOX_NODES}"),
            ));
        }
    }
    if let Some(n) = s.nodes {
        if !(ORGAN_NODES.0..=ORGAN_NODES.1).contains(&n) {
            return Err(src.error(
                &path.key("nodes"),
                format!(
                    "an organ shape takes {} to {} nodes, got {n}",
                    ORGAN_NODES.0, ORGAN_NODES.1
                ),
            ));
        }
    }
    if let Some(d) = s.subdivisions {
        if d > MAX_SUBDIVISIONS {
            return Err(src.error(
                &path.key("subdivisions"),
                format!("at most {MAX_SUBDIVISIONS}, got {d}"),
            ));
        }
    }
    if let Some(p) = &s.positions {
        if p.is_empty() {
            return Err(src.error(&path.key("positions"), "a custom body needs nodes"));
        }
        let masses = s.masses.as_deref().unwrap_or(&[]);
        if masses.len() != p.len() {
            return Err(src.error(
                &path.key("masses"),
                format!("{} masses for {} positions", masses.len(), p.len()),
            ));
        }
        for (i, m) in masses.iter().enumerate() {
            positive(src, &path.key("masses").index(i), *m)?;
        }
        for (i, e) in s.edges.iter().flatten().enumerate() {
            for (k, &n) in e.iter().enumerate() {
                if n as usize >= p.len() {
                    return Err(src.error(
                        &path.key("edges").index(i).index(k),
                        format!("node {n} is out of range: the body has {} nodes", p.len()),
                    ));
                }
            }
        }
    }
    Ok(())
}

fn check_increasing(src: &Source, path: &FieldPath, times: &[f64]) -> R<()> {
    for (i, w) in times.windows(2).enumerate() {
        if w[1] <= w[0] {
            return Err(src.error(
                &path.index(i + 1).key("t"),
                format!(
                    "keyframe times must increase strictly: {} follows {}",
                    w[1], w[0]
                ),
            ));
        }
    }
    Ok(())
}

/// The tool description a `[[tool]]` table gives.
pub(crate) fn tool_desc(t: &ToolSpec) -> ToolDesc {
    let mut d = ToolDesc::grasper();
    if let Some(v) = t.grasp_margin {
        d.grasp_margin = v;
    }
    if let Some(v) = t.grasp_compliance {
        d.grasp_compliance = v;
    }
    if let Some(v) = t.max_grasp {
        d.max_grasp = v;
    }
    if let Some(v) = t.grasp_below {
        d.grasp_below = v;
    }
    if let Some(v) = t.release_above {
        d.release_above = v;
    }
    d
}

/// Each drive's name (given or defaulted) with the field it comes from.
pub(crate) fn drive_names(scene: &SceneFile) -> Vec<(FieldPath, String)> {
    let root = FieldPath::root();
    let mut v = Vec::new();
    for (i, b) in scene.bodies.iter().enumerate() {
        for (k, d) in b.drive.iter().enumerate() {
            let p = root.key("body").index(i).key("drive").index(k);
            match &d.name {
                Some(n) => v.push((p.key("name"), n.clone())),
                None => v.push((p, format!("{}_drive_{k}", b.name))),
            }
        }
    }
    v
}

fn unique<'a>(
    src: &Source,
    what: &str,
    names: impl Iterator<Item = (FieldPath, &'a str)>,
) -> R<()> {
    let mut seen = BTreeSet::new();
    for (path, name) in names {
        if name.is_empty() {
            return Err(src.error(&path, format!("a {what} needs a non-empty name")));
        }
        if !seen.insert(name) {
            return Err(src.error(&path, format!("a second {what} is called '{name}'")));
        }
    }
    Ok(())
}

/// Every check that needs no mesh.
pub(crate) fn check(scene: &SceneFile) -> R<()> {
    let src = &scene.source;
    let root = FieldPath::root();
    if scene.version != super::VERSION {
        return Err(src.error(
            &root.key("version"),
            format!(
                "unsupported scene file version {}; this viscera reads version {}",
                scene.version,
                super::VERSION
            ),
        ));
    }
    solver_settings(src, scene.settings.as_ref())?;
    for (name, spec) in &scene.materials {
        let here = root.key("materials").key(name);
        if let Err((field, value, reason)) = material(spec).check() {
            let mut p = here.clone();
            for part in field.split('.') {
                p = p.key(part);
            }
            return Err(src.error(&p, format!("{reason}, got {value}")));
        }
    }
    for (table, names) in [
        ("materials", scene.materials.keys().collect::<Vec<_>>()),
        ("tissues", scene.tissues.keys().collect()),
    ] {
        for name in names {
            if name.starts_with(TissuePreset::PREFIX) {
                return Err(src.error(
                    &root.key(table).key(name),
                    format!(
                        "a name starting with `{}` is kept for the tissue presets",
                        TissuePreset::PREFIX
                    ),
                ));
            }
        }
    }
    for (name, spec) in &scene.tissues {
        let here = root.key("tissues").key(name);
        if scene.materials.contains_key(name) {
            return Err(src.error(
                &here,
                format!(
                    "'{name}' is defined in both [materials] and [tissues]: a body's `material` could not tell them apart"
                ),
            ));
        }
        check_tissue(src, &here, spec)?;
    }
    unique(
        src,
        "body",
        scene
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| (root.key("body").index(i).key("name"), b.name.as_str())),
    )?;
    unique(
        src,
        "tool",
        scene
            .tools
            .iter()
            .enumerate()
            .map(|(i, t)| (root.key("tool").index(i).key("name"), t.name.as_str())),
    )?;
    let drive_names = drive_names(scene);
    unique(
        src,
        "drive",
        drive_names.iter().map(|(p, n)| (p.clone(), n.as_str())),
    )?;
    for (p, name) in &drive_names {
        if !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        {
            return Err(src.error(
                p,
                format!(
                    "a drive's name may hold only letters, digits, `_`, `-` and `.` (it names CSV columns), got '{name}'"
                ),
            ));
        }
    }
    for (i, b) in scene.bodies.iter().enumerate() {
        let here = root.key("body").index(i);
        match (&b.shape, &b.mesh) {
            (Some(_), Some(_)) => {
                return Err(src.error(&here.key("mesh"), "give either `shape` or `mesh`, not both"))
            }
            (None, None) => {
                return Err(src.error(&here, "a body needs a `shape` or a `mesh`"));
            }
            (Some(s), None) => check_shape(src, &here.key("shape"), b.kind, s)?,
            (None, Some(_)) => {
                if b.kind == BodyKindSpec::Custom {
                    return Err(src.error(
                        &here.key("mesh"),
                        "a custom body takes a points shape, not a mesh",
                    ));
                }
            }
        }
        if let Some(s) = b.scale {
            if b.mesh.is_none() {
                return Err(src.error(&here.key("scale"), "`scale` applies to a mesh file only"));
            }
            positive(src, &here.key("scale"), s)?;
        }
        if let Some(r) = &b.rotate {
            rotation(src, &here.key("rotate"), r)?;
        }
        if let Some(t) = b.translate {
            finite3(src, &here.key("translate"), t)?;
        }
        if let Some(name) = &b.material {
            let m = find_body_material(scene, &here.key("material"), name)?;
            if b.kind == BodyKindSpec::Custom && matches!(m, BodyMaterial::Tissue(_)) {
                return Err(src.error(
                    &here.key("material"),
                    format!(
                        "'{name}' is a tissue, and a custom body has no tets or triangles to map it onto: give it a [materials] entry or a material preset"
                    ),
                ));
            }
        }
        for (key, sel) in [("pin", &b.pin), ("kinematic", &b.kinematic)] {
            if let Some(sel) = sel {
                for (k, s) in sel.entries() {
                    check_selection(src, &here.key(key).maybe_index(k), s)?;
                }
            }
        }
        for (k, l) in b.load.iter().enumerate() {
            let p = here.key("load").index(k);
            match (&l.node, &l.select) {
                (Some(_), Some(_)) => {
                    return Err(
                        src.error(&p.key("select"), "give either `node` or `select`, not both")
                    )
                }
                (None, None) => return Err(src.error(&p, "a load needs `node` or `select`")),
                (None, Some(s)) => check_selection(src, &p.key("select"), s)?,
                (Some(_), None) => {}
            }
            match (&l.force, &l.total) {
                (Some(_), Some(_)) => {
                    return Err(
                        src.error(&p.key("total"), "give either `force` or `total`, not both")
                    )
                }
                (None, None) => return Err(src.error(&p, "a load needs `force` or `total`")),
                (Some(f), None) => finite3(src, &p.key("force"), *f)?,
                (None, Some(f)) => finite3(src, &p.key("total"), *f)?,
            }
            if let Some(r) = l.ramp {
                positive64(src, &p.key("ramp"), r)?;
            }
        }
        for (k, m) in b.mass.iter().enumerate() {
            positive(src, &here.key("mass").index(k).key("mass"), m.mass)?;
        }
        for (k, a) in b.attach.iter().enumerate() {
            let p = here.key("attach").index(k);
            finite3(src, &p.key("target"), a.target)?;
            if let Some(c) = a.compliance {
                nonneg(src, &p.key("compliance"), c)?;
            }
        }
        for (k, d) in b.drive.iter().enumerate() {
            let p = here.key("drive").index(k);
            match (&d.node, &d.select) {
                (Some(_), Some(_)) => {
                    return Err(
                        src.error(&p.key("select"), "give either `node` or `select`, not both")
                    )
                }
                (None, None) => return Err(src.error(&p, "a drive needs `node` or `select`")),
                (None, Some(s)) => check_selection(src, &p.key("select"), s)?,
                (Some(_), None) => {}
            }
            if d.path.is_empty() {
                return Err(src.error(&p.key("path"), "a drive needs at least one keyframe"));
            }
            for (j, key) in d.path.iter().enumerate() {
                let kp = p.key("path").index(j);
                if !key.t.is_finite() {
                    return Err(src.error(&kp.key("t"), "must be finite"));
                }
                finite3(src, &kp.key("offset"), key.offset)?;
            }
            let times: Vec<f64> = d.path.iter().map(|k| k.t).collect();
            check_increasing(src, &p.key("path"), &times)?;
        }
        if let Some(c) = &b.collision {
            let p = here.key("collision");
            if c.surface.is_none() && c.spheres.is_none() {
                return Err(src.error(&p, "a collision needs `surface` (a thickness) or `spheres`"));
            }
            if let Some(t) = c.surface {
                nonneg(src, &p.key("surface"), t)?;
            }
            for (k, s) in c.spheres.iter().flatten().enumerate() {
                nonneg(src, &p.key("spheres").index(k).key("radius"), s.radius)?;
            }
        }
        if let Some(init) = &b.initial {
            let p = here.key("initial");
            if let Some(s) = init.scale {
                finite3(src, &p.key("scale"), s)?;
            }
            if let Some(t) = init.translate {
                finite3(src, &p.key("translate"), t)?;
            }
        }
    }
    for (i, p) in scene.planes.iter().enumerate() {
        let here = root.key("plane").index(i);
        let n = Vec3::from(p.normal);
        if !(n.is_finite() && n.abs().max_element() > 0.0) {
            return Err(src.error(&here.key("normal"), "must be finite and non-zero"));
        }
        if let Some(o) = p.offset {
            if !o.is_finite() {
                return Err(src.error(&here.key("offset"), "must be finite"));
            }
        }
        if let Some(c) = p.compliance {
            nonneg(src, &here.key("compliance"), c)?;
        }
        let times: Vec<f64> = p.path.iter().map(|k| k.t).collect();
        check_increasing(src, &here.key("path"), &times)?;
    }
    if let Some(c) = &scene.contact {
        let here = root.key("contact");
        for (key, v) in [
            ("compliance", c.compliance),
            ("static_friction", c.static_friction),
            ("dynamic_friction", c.dynamic_friction),
        ] {
            if let Some(v) = v {
                nonneg(src, &here.key(key), v)?;
            }
        }
        if c.dynamic_friction.unwrap_or(0.0) > c.static_friction.unwrap_or(0.0) {
            return Err(src.error(
                &here.key("dynamic_friction"),
                "must not exceed static_friction",
            ));
        }
    }
    for (i, c) in scene.connections.iter().enumerate() {
        let here = root.key("connect").index(i);
        for (key, name) in [("a", &c.a), ("b", &c.b)] {
            if !scene.bodies.iter().any(|b| &b.name == name) {
                return Err(src.error(&here.key(key), format!("no body is called '{name}'")));
            }
        }
        find_material(scene, &here.key("material"), &c.material)?;
        match (&c.pairs, &c.nearest) {
            (Some(_), Some(_)) => {
                return Err(src.error(
                    &here.key("nearest"),
                    "give either `pairs` or `nearest`, not both",
                ))
            }
            (None, None) => return Err(src.error(&here, "a connection needs `pairs` or `nearest`")),
            (Some(_), None) => {
                for key in ["a_nodes", "b_nodes"] {
                    let given = if key == "a_nodes" {
                        c.a_nodes.is_some()
                    } else {
                        c.b_nodes.is_some()
                    };
                    if given {
                        return Err(src.error(
                            &here.key(key),
                            format!("`{key}` applies only with `nearest`"),
                        ));
                    }
                }
            }
            (None, Some(n)) => {
                positive(
                    src,
                    &here.key("nearest").key("max_distance"),
                    n.max_distance,
                )?;
                if let Some(s) = &c.a_nodes {
                    check_selection(src, &here.key("a_nodes"), s)?;
                }
                if let Some(s) = &c.b_nodes {
                    check_selection(src, &here.key("b_nodes"), s)?;
                }
            }
        }
    }
    for (i, t) in scene.tools.iter().enumerate() {
        let here = root.key("tool").index(i);
        if t.path.is_empty() {
            return Err(src.error(&here.key("path"), "a tool needs at least one keyframe"));
        }
        let times: Vec<f64> = t.path.iter().map(|k| k.t).collect();
        check_increasing(src, &here.key("path"), &times)?;
        for (k, key) in t.path.iter().enumerate() {
            let p = here.key("path").index(k);
            if !key.t.is_finite() {
                return Err(src.error(&p.key("t"), "must be finite"));
            }
            finite3(src, &p.key("position"), key.position)?;
            if let Some(r) = &key.rotation {
                rotation(src, &p.key("rotation"), r)?;
            }
            if let Some(j) = key.jaw {
                nonneg(src, &p.key("jaw"), j)?;
            }
        }
        if let Some(n) = t.max_grasp {
            if n > MAX_GRASP {
                return Err(src.error(
                    &here.key("max_grasp"),
                    format!("at most {MAX_GRASP}, got {n}"),
                ));
            }
        }
        if let Err(reason) = tool_desc(t).check() {
            return Err(src.error(&here, reason));
        }
    }
    for (i, p) in scene.phases.iter().enumerate() {
        let here = root.key("phase").index(i);
        if p.name.is_empty() {
            return Err(src.error(&here.key("name"), "a phase needs a non-empty name"));
        }
        if !(p.start.is_finite() && p.end.is_finite() && p.end > p.start) {
            return Err(src.error(&here.key("end"), "a phase must end after it starts"));
        }
    }
    if let Some(o) = &scene.output {
        if o.every == Some(0) {
            return Err(src.error(&root.key("output").key("every"), "must be at least 1"));
        }
    }
    Ok(())
}
