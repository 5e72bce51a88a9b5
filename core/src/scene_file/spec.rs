//! The parsed form of a scene file: one Rust type per TOML table, field for field.
//!
//! Every field that the file may leave out is an `Option` (or an empty list), so a
//! parsed file serializes back to what it said and nothing more. The meaning of each
//! field, its unit and its default are documented here and in `docs/scene-format.md`;
//! the defaults are applied by [`SceneFile::build`](super::SceneFile::build).

use serde::de::value::{F64Deserializer, I64Deserializer, MapAccessDeserializer};
use serde::de::value::{SeqAccessDeserializer, U64Deserializer};
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};
use std::collections::BTreeMap;
use std::fmt;
use std::marker::PhantomData;
use std::path::PathBuf;

/// A point or vector (m, N, m/s² as the field says): `[x, y, z]`.
pub type Vec3Spec = [f32; 3];

/// `[settings]`: how the scene is stepped and for how long.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingsSpec {
    /// Frame length (s), > 0; default 1/60.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_dt: Option<f32>,
    /// Substeps per frame, 1 to 100 000; default 8.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub substeps: Option<u32>,
    /// Projection sweeps per substep, 1 to 100 000; default 4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u32>,
    /// Most substeps adaptive substepping may split a frame into, 1 to 100 000; at
    /// or below `substeps` it is off; default 512.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_substeps: Option<u32>,
    /// Gravity (m/s²); default `[0, 0, -9.81]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<Vec3Spec>,
    /// Dashpot integration; default `auto`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dashpot: Option<crate::Dashpot>,
    /// Kernels; default `simd`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernels: Option<crate::Kernels>,
    /// Spring mode; default `explicit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spring_mode: Option<crate::SpringMode>,
    /// Constraint solver; default `gauss_seidel`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<crate::Solver>,
    /// Renumber each body's nodes in a spatial order at build time; default false.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub renumber_nodes: Option<bool>,
    /// Frames a run lasts; default 120.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<usize>,
    /// Worker threads a run asks for; default: one per core.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
}

/// A [`crate::Material`] preset constructor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// [`crate::Material::soft_tissue`].
    SoftTissue,
    /// [`crate::Material::liver`].
    Liver,
    /// [`crate::Material::gallbladder`].
    Gallbladder,
    /// [`crate::Material::liver_calibrated`].
    LiverCalibrated,
    /// [`crate::Material::gallbladder_calibrated`].
    GallbladderCalibrated,
}

impl Preset {
    /// Every preset, in declaration order.
    pub const ALL: [Self; 5] = [
        Self::SoftTissue,
        Self::Liver,
        Self::Gallbladder,
        Self::LiverCalibrated,
        Self::GallbladderCalibrated,
    ];

    /// The name the file uses.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::SoftTissue => "soft_tissue",
            Self::Liver => "liver",
            Self::Gallbladder => "gallbladder",
            Self::LiverCalibrated => "liver_calibrated",
            Self::GallbladderCalibrated => "gallbladder_calibrated",
        }
    }

    /// The preset by its file name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The material.
    #[must_use]
    pub fn material(self) -> crate::Material {
        use crate::Material;
        match self {
            Self::SoftTissue => Material::soft_tissue(),
            Self::Liver => Material::liver(),
            Self::Gallbladder => Material::gallbladder(),
            Self::LiverCalibrated => Material::liver_calibrated(),
            Self::GallbladderCalibrated => Material::gallbladder_calibrated(),
        }
    }
}

/// A value that can also be switched off with `false`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OrOff<T> {
    /// `false`: the feature is off.
    Off,
    /// The feature is on with this value.
    On(T),
}

impl<T: Serialize> Serialize for OrOff<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Off => s.serialize_bool(false),
            Self::On(v) => v.serialize(s),
        }
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for OrOff<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = OrOff<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("`false` or a value")
            }
            fn visit_bool<E: de::Error>(self, b: bool) -> Result<Self::Value, E> {
                if b {
                    Err(E::invalid_value(de::Unexpected::Bool(true), &self))
                } else {
                    Ok(OrOff::Off)
                }
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
                T::deserialize(F64Deserializer::<E>::new(v)).map(OrOff::On)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
                T::deserialize(I64Deserializer::<E>::new(v)).map(OrOff::On)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
                T::deserialize(U64Deserializer::<E>::new(v)).map(OrOff::On)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                T::deserialize(MapAccessDeserializer::new(map)).map(OrOff::On)
            }
        }
        d.deserialize_any(V(PhantomData))
    }
}

/// One table or a list of tables.
#[derive(Clone, Debug, PartialEq)]
pub enum OneOrList<T> {
    /// A single table.
    One(T),
    /// A list of tables.
    List(Vec<T>),
}

impl<T> OneOrList<T> {
    /// The entries, with their index in the list (`None` for a single table).
    pub fn entries(&self) -> Vec<(Option<usize>, &T)> {
        match self {
            Self::One(t) => vec![(None, t)],
            Self::List(v) => v.iter().enumerate().map(|(i, t)| (Some(i), t)).collect(),
        }
    }
}

impl<T: Serialize> Serialize for OneOrList<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::One(v) => v.serialize(s),
            Self::List(v) => v.serialize(s),
        }
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for OneOrList<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = OneOrList<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a table or an array of tables")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                T::deserialize(MapAccessDeserializer::new(map)).map(OneOrList::One)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
                Vec::<T>::deserialize(SeqAccessDeserializer::new(seq)).map(OneOrList::List)
            }
        }
        d.deserialize_any(V(PhantomData))
    }
}

/// `[materials.NAME]`: a preset with field overrides. Absent fields keep the preset's
/// value; units as in [`crate::Material`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// The preset the overrides apply to; default `soft_tissue`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// Density (kg/m³).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<f32>,
    /// Wall thickness of a hollow body (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thickness: Option<f32>,
    /// Whether the body's edges get springs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub springs: Option<bool>,
    /// Cubic spring coefficient (N/m³).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k1: Option<f32>,
    /// Linear spring stiffness (N/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2: Option<f32>,
    /// Spring dashpot (N·s/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b1: Option<f32>,
    /// Node damping (N·s/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b0: Option<f32>,
    /// Maxwell branch stiffness (N/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub maxwell_stiffness: Option<f32>,
    /// Maxwell branch viscosity (N·s/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub maxwell_viscosity: Option<f32>,
    /// Strain limits, or `false` for none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_limit: Option<OrOff<StrainLimitSpec>>,
    /// Volume compliance as an inverse bulk modulus (1/Pa), or `false` for no volume
    /// constraint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volume_compliance: Option<OrOff<f32>>,
    /// Pressure factor of a hollow body's volume target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure: Option<f32>,
    /// XPBD constraint damping.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constraint_damping: Option<f32>,
}

/// `strain_limit = { ... }`: overrides of the preset's strain limit (or, where the
/// preset has none, of `max_stretch = 0.5, max_compression = 0.5, compliance = 0`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrainLimitSpec {
    /// Largest stretch, a fraction of rest length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_stretch: Option<f32>,
    /// Largest compression, a fraction of rest length, in `[0, 1)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_compression: Option<f32>,
    /// Compliance (m/N).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compliance: Option<f32>,
}

/// A [`crate::Tissue`] preset constructor: what `[tissues.NAME] preset = ...` takes,
/// and, as `tissue:NAME`, a body's `material`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TissuePreset {
    /// [`crate::Tissue::soft_tissue`].
    SoftTissue,
    /// [`crate::Tissue::liver`].
    Liver,
    /// [`crate::Tissue::gallbladder`].
    Gallbladder,
}

impl TissuePreset {
    /// Every tissue preset, in declaration order.
    pub const ALL: [Self; 3] = [Self::SoftTissue, Self::Liver, Self::Gallbladder];

    /// The prefix that names a tissue preset in a body's `material`
    /// (`material = "tissue:liver"`).
    pub const PREFIX: &'static str = "tissue:";

    /// The name the file uses in `preset = ...` (without the `tissue:` prefix).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::SoftTissue => "soft_tissue",
            Self::Liver => "liver",
            Self::Gallbladder => "gallbladder",
        }
    }

    /// The preset by its name (without the prefix).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The tissue.
    #[must_use]
    pub fn tissue(self) -> crate::Tissue {
        use crate::Tissue;
        match self {
            Self::SoftTissue => Tissue::soft_tissue(),
            Self::Liver => Tissue::liver(),
            Self::Gallbladder => Tissue::gallbladder(),
        }
    }
}

/// One term of a tissue's Prony series, `{ g = 0.235, tau = 0.27 }`
/// ([`crate::tissue::PronyTerm`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PronySpec {
    /// Relaxation fraction, in `(0, 1)`; the terms' sum below 1.
    pub g: f32,
    /// Relaxation time (s), > 0.
    pub tau: f32,
}

/// `[tissues.NAME]`: a tissue preset with field overrides. Absent fields keep the
/// preset's value; units as in [`crate::Tissue`]. The elasticity, if given, is one
/// whole form: `young` + `poisson`, `shear` + `bulk`, or `c10`, `c01`, `c20`, `c11`,
/// `c02` + `bulk` (Mooney–Rivlin); it replaces the preset's.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TissueSpec {
    /// The preset the overrides apply to; default `soft_tissue`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<TissuePreset>,
    /// Small-strain Young's modulus (Pa), with `poisson`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub young: Option<f32>,
    /// Poisson's ratio, in `[1/4, 1/2)`, with `young`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poisson: Option<f32>,
    /// Shear modulus (Pa), with `bulk`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear: Option<f32>,
    /// Bulk modulus (Pa), with `shear` or with the Mooney–Rivlin constants.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bulk: Option<f32>,
    /// Mooney–Rivlin `c10` (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c10: Option<f32>,
    /// Mooney–Rivlin `c01` (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c01: Option<f32>,
    /// Mooney–Rivlin `c20` (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c20: Option<f32>,
    /// Mooney–Rivlin `c11` (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c11: Option<f32>,
    /// Mooney–Rivlin `c02` (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c02: Option<f32>,
    /// Prony series of the shear modulus (replaces the preset's; `[]`: elastic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prony: Option<Vec<PronySpec>>,
    /// Density (kg/m³).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<f32>,
    /// Wall thickness of a hollow body (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thickness: Option<f32>,
    /// Mass-proportional damping rate (1/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_damping: Option<f32>,
    /// Stiffness-proportional damping time (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness_damping: Option<f32>,
    /// Strain limits, or `false` for none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_limit: Option<OrOff<StrainLimitSpec>>,
    /// Toe strain of the cubic-then-linear law (0: linear springs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub toe_strain: Option<f32>,
    /// Pressure factor of a hollow body's volume target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure: Option<f32>,
    /// XPBD constraint damping.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constraint_damping: Option<f32>,
    /// How a solid's spring constants are made from its tets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mapping: Option<crate::tissue::SpringMapping>,
}

/// `body.kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyKindSpec {
    /// A tet mesh ([`crate::SceneBuilder::solid`]).
    Solid,
    /// A closed surface ([`crate::SceneBuilder::hollow`]).
    Hollow,
    /// Point masses and edges ([`crate::SceneBuilder::custom`]).
    Custom,
}

impl BodyKindSpec {
    /// The name the file uses.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Solid => "solid",
            Self::Hollow => "hollow",
            Self::Custom => "custom",
        }
    }
}

/// `shape.type`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeType {
    /// [`crate::geometry::procedural::box_tets`]: `min`, `size`, `cells`.
    Box,
    /// [`crate::geometry::procedural::liver`]: `center`, `nodes`.
    Liver,
    /// [`crate::geometry::procedural::gallbladder`]: `center`, `nodes`.
    Gallbladder,
    /// [`crate::geometry::procedural::icosphere`]: `center`, `radius`, `subdivisions`.
    Icosphere,
    /// [`crate::geometry::procedural::ellipsoid`]: `center`, `radii`, `subdivisions`.
    Ellipsoid,
    /// Point masses of a custom body: `positions`, `masses`, `edges`.
    Points,
}

impl ShapeType {
    /// The name the file uses.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Box => "box",
            Self::Liver => "liver",
            Self::Gallbladder => "gallbladder",
            Self::Icosphere => "icosphere",
            Self::Ellipsoid => "ellipsoid",
            Self::Points => "points",
        }
    }
}

/// `shape = { type = ..., ... }`: a procedural shape. Which fields a type takes is
/// listed on [`ShapeType`]; the others must be absent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec {
    /// The generator.
    #[serde(rename = "type")]
    pub kind: ShapeType,
    /// Lowest corner of a box (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<Vec3Spec>,
    /// Edge lengths of a box (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<Vec3Spec>,
    /// Cells of a box along x, y, z (each 1 to 1024).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cells: Option<[u32; 3]>,
    /// Centre of an organ or sphere (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<Vec3Spec>,
    /// Requested node count of an organ (100 to 1 000 000).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nodes: Option<usize>,
    /// Radius of an icosphere (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
    /// Semi-axes of an ellipsoid (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radii: Option<Vec3Spec>,
    /// Subdivisions of an icosphere or ellipsoid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub subdivisions: Option<u32>,
    /// Node positions of a custom body (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positions: Option<Vec<Vec3Spec>>,
    /// Node masses of a custom body (kg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub masses: Option<Vec<f32>>,
    /// Edges of a custom body (node pairs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edges: Option<Vec<[u32; 2]>>,
}

/// A rotation: a quaternion `[x, y, z, w]` (normalised when used) or
/// `{ axis = [x, y, z], angle = radians }`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RotationSpec {
    /// `[x, y, z, w]`.
    Quaternion([f32; 4]),
    /// `{ axis, angle }`: `angle` radians about `axis` (normalised when used).
    AxisAngle {
        /// The axis.
        axis: Vec3Spec,
        /// The angle (rad).
        angle: f32,
    },
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisAngle {
    axis: Vec3Spec,
    angle: f32,
}

impl Serialize for RotationSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            Self::Quaternion(q) => q.serialize(s),
            Self::AxisAngle { axis, angle } => AxisAngle { axis, angle }.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for RotationSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RotationSpec;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a quaternion [x, y, z, w] or { axis = [x, y, z], angle = radians }")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Value, A::Error> {
                <[f32; 4]>::deserialize(SeqAccessDeserializer::new(seq))
                    .map(RotationSpec::Quaternion)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                AxisAngle::deserialize(MapAccessDeserializer::new(map)).map(|a| {
                    RotationSpec::AxisAngle {
                        axis: a.axis,
                        angle: a.angle,
                    }
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// `x`.
    X,
    /// `y`.
    Y,
    /// `z`.
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    #[must_use]
    pub fn index(self) -> usize {
        match self {
            Self::X => 0,
            Self::Y => 1,
            Self::Z => 2,
        }
    }
}

/// What a [`BoundSpec`]'s `value` is measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RelativeTo {
    /// The smallest rest coordinate of the body along the axis.
    Min,
    /// The largest.
    Max,
    /// Midway between them.
    Center,
    /// The rest coordinate of the body's node `node`.
    Node,
}

/// `below = { axis, value }` / `above = { ... }`: the nodes whose rest coordinate
/// along `axis` is strictly below (above) `value`, measured from the origin or, with
/// `relative_to`, from the body's bounds or one of its nodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundSpec {
    /// The axis.
    pub axis: Axis,
    /// The threshold (m).
    pub value: f32,
    /// What `value` is measured from; default the origin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative_to: Option<RelativeTo>,
    /// The node `relative_to = "node"` refers to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<u32>,
}

/// `box = { min, max }`: the nodes whose rest position lies in the box (inclusive).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Lowest corner (m).
    pub min: Vec3Spec,
    /// Highest corner (m).
    pub max: Vec3Spec,
}

/// A set of a body's nodes: every given criterion must hold (they are intersected);
/// at least one is required.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Selection {
    /// Explicit body-local node indices.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nodes: Option<Vec<u32>>,
    /// Rest coordinate below a threshold (one condition or a list, all must hold).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub below: Option<OneOrList<BoundSpec>>,
    /// Rest coordinate above a threshold (one condition or a list, all must hold).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub above: Option<OneOrList<BoundSpec>>,
    /// Rest position inside a box.
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub inside: Option<BoxSpec>,
    /// `true`: only nodes on the body's outer surface.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface: Option<bool>,
    /// `true`: every node.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub all: Option<bool>,
}

/// `[[body.load]]`: a constant (or ramped) external force.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadSpec {
    /// The loaded node (or give `select`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<u32>,
    /// The loaded nodes (or give `node`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub select: Option<Selection>,
    /// Force on each loaded node (N) (or give `total`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<Vec3Spec>,
    /// Total force (N) shared equally by the loaded nodes that are neither pinned
    /// nor kinematic (or give `force`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub total: Option<Vec3Spec>,
    /// Ramp-in time (s), > 0: the force grows by the smooth step `3u² − 2u³`,
    /// `u = t / ramp`, from 0 at `t = 0` to full at `t = ramp`. Default: full from the
    /// start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ramp: Option<f64>,
}

/// `[[body.mass]]`: a node's lumped mass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassSpec {
    /// The node.
    pub node: u32,
    /// Its mass (kg), > 0.
    pub mass: f32,
}

/// `[[body.attach]]`: a node held to a fixed point by a compliant attachment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttachSpec {
    /// The node.
    pub node: u32,
    /// The point (m).
    pub target: Vec3Spec,
    /// Compliance (m/N), ≥ 0; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compliance: Option<f32>,
}

/// One keyframe of a [`DriveSpec`]'s path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveKeySpec {
    /// Time (s).
    pub t: f64,
    /// Displacement of every driven node from where it starts (m).
    pub offset: Vec3Spec,
    /// How this keyframe is approached from the previous one; default `linear`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ease: Option<Ease>,
}

/// `[[body.drive]]`: nodes moved along a scripted path (displacement control), as a
/// test rig's indenter or a clamp does. The driven nodes become kinematic; each
/// frame each is placed at its starting position plus the path's offset at the end
/// of the frame. The force the drive applies to hold them on the path is reported
/// ([`crate::scene_file::LoadedScene::drive_force`], the `drive_NAME_force_*` CSV
/// columns).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSpec {
    /// Name in outputs, unique in the scene; default `BODY_drive_K` (`K` counting
    /// the body's drives from 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The driven node (or give `select`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<u32>,
    /// The driven nodes (or give `node`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub select: Option<Selection>,
    /// The offset's keyframes, in strictly increasing time; at least one. Before the
    /// first the offset is the first's, after the last the last's.
    pub path: Vec<DriveKeySpec>,
}

/// One collision sphere on a node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    /// The node.
    pub node: u32,
    /// Radius (m), ≥ 0.
    pub radius: f32,
}

/// `collision = { ... }`: how the body collides ([`crate::Collision`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionSpec {
    /// Collide through the surface, triangles and vertex spheres, with this margin
    /// and radius (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface: Option<f32>,
    /// Extra spheres on nodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spheres: Option<Vec<SphereSpec>>,
    /// Override: use the surface triangles (default: whether `surface` is given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub triangles: Option<bool>,
    /// Override: use the surface vertices as spheres (default: whether `surface` is
    /// given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertex_spheres: Option<bool>,
    /// Whether the body collides with itself; default false.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_collision: Option<bool>,
}

/// `initial = { scale, translate }`: where the nodes start, if not at rest:
/// `x = scale * p + translate` for each rest position `p` (componentwise scale),
/// with zero velocity.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Componentwise scale; default `[1, 1, 1]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<Vec3Spec>,
    /// Offset (m); default `[0, 0, 0]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translate: Option<Vec3Spec>,
}

/// `[[body]]`: one body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Unique name.
    pub name: String,
    /// Solid, hollow or custom.
    pub kind: BodyKindSpec,
    /// A procedural shape (or give `mesh`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<ShapeSpec>,
    /// A mesh file, relative to the scene file (or give `shape`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    /// Factor from the mesh file's unit to metres; default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f32>,
    /// Rotation applied to the shape (about the origin, before `translate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotate: Option<RotationSpec>,
    /// Offset applied to the shape (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translate: Option<Vec3Spec>,
    /// A name from `[materials]` or `[tissues]`, a material preset's name, or
    /// `tissue:` and a tissue preset's name (`tissue:liver`); default `soft_tissue`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// Pinned nodes: a selection or a list of selections (their union).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pin: Option<OneOrList<Selection>>,
    /// Kinematic nodes: a selection or a list of selections (their union).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kinematic: Option<OneOrList<Selection>>,
    /// External forces.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub load: Vec<LoadSpec>,
    /// Node mass overrides.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mass: Vec<MassSpec>,
    /// Attachments to fixed points.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub attach: Vec<AttachSpec>,
    /// Scripted displacements of kinematic nodes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub drive: Vec<DriveSpec>,
    /// Collision; default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collision: Option<CollisionSpec>,
    /// Starting positions, if not the rest positions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialSpec>,
}

/// One keyframe of a scripted offset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OffsetKey {
    /// Time (s).
    pub t: f64,
    /// Offset (m).
    pub offset: f32,
}

/// `[[plane]]`: a plane `normal · x = offset` every dynamic node stays above.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// Normal (normalised by the builder), non-zero.
    pub normal: Vec3Spec,
    /// Offset along the normal (m); default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f32>,
    /// Compliance (m/N), ≥ 0; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compliance: Option<f32>,
    /// A scripted offset: keyframes in increasing time, linearly interpolated, held
    /// outside their range (a moving press). Overrides `offset` while stepping.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub path: Vec<OffsetKey>,
}

/// `[contact]`: contact compliance and friction ([`crate::ContactParams`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Compliance (m/N); default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compliance: Option<f32>,
    /// Static friction coefficient; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub static_friction: Option<f32>,
    /// Dynamic friction coefficient; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic_friction: Option<f32>,
}

/// `nearest = { max_distance }`: join each selected node of `a` to the nearest
/// selected node of `b` closer than `max_distance`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NearestSpec {
    /// Largest rest distance (m) of a joined pair, exclusive.
    pub max_distance: f32,
}

/// `[[connect]]`: springs between two bodies ([`crate::SceneBuilder::connect`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConnectSpec {
    /// First body's name.
    pub a: String,
    /// Second body's name.
    pub b: String,
    /// Material whose `k1`, `k2`, `b1` (and Maxwell branch) the springs take.
    pub material: String,
    /// Explicit pairs `[node of a, node of b]` (or give `nearest`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pairs: Option<Vec<[u32; 2]>>,
    /// Pairs by proximity (or give `pairs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nearest: Option<NearestSpec>,
    /// With `nearest`: which nodes of `a` are joined; default all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_nodes: Option<Selection>,
    /// With `nearest`: which nodes of `b` they may join; default all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_nodes: Option<Selection>,
}

/// How a keyframe is approached from the one before it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ease {
    /// At constant rate.
    #[default]
    Linear,
    /// By the smooth step `3u² − 2u³` (starting and arriving at rest).
    Smooth,
}

/// One keyframe of a tool's path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeSpec {
    /// Time (s).
    pub t: f64,
    /// Position of the tool frame's origin (m).
    pub position: Vec3Spec,
    /// Rotation of the tool frame; default identity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<RotationSpec>,
    /// Jaw opening (rad); default 0.6.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jaw: Option<f32>,
    /// How this keyframe is approached from the previous one; default `linear`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ease: Option<Ease>,
}

/// `tool.kind`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ToolKindSpec {
    /// [`crate::ToolDesc::grasper`].
    #[default]
    Grasper,
}

/// `[[tool]]`: a tool with a scripted path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolSpec {
    /// Unique name.
    pub name: String,
    /// The tool; default `grasper`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<ToolKindSpec>,
    /// Override of [`crate::ToolDesc::grasp_margin`] (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_margin: Option<f32>,
    /// Override of [`crate::ToolDesc::grasp_compliance`] (m/N).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_compliance: Option<f32>,
    /// Override of [`crate::ToolDesc::max_grasp`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_grasp: Option<usize>,
    /// Override of [`crate::ToolDesc::grasp_below`] (rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_below: Option<f32>,
    /// Override of [`crate::ToolDesc::release_above`] (rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release_above: Option<f32>,
    /// Keyframes in strictly increasing time, at least one.
    pub path: Vec<KeyframeSpec>,
}

/// `[[phase]]`: a named time interval the run reports on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseSpec {
    /// Name.
    pub name: String,
    /// Start (s).
    pub start: f64,
    /// End (s), > start.
    pub end: f64,
}

/// `[output]`: what a run writes. Relative paths are relative to the working
/// directory, as on the command line.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Directory for VTK surface files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vtk: Option<PathBuf>,
    /// Write the VTK files every this many frames (≥ 1); default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub every: Option<u32>,
    /// PNG picture of four moments of the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub png: Option<PathBuf>,
    /// CSV file of per-frame figures.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csv: Option<PathBuf>,
}

/// The whole file, as written. Build it with [`SceneFile::build`](super::SceneFile::build).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Format version; this crate reads [`VERSION`](super::VERSION).
    pub version: i64,
    /// Scene name (reports use it); default: the file's stem.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// One line saying what the scene is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Solver settings and run length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<SettingsSpec>,
    /// Named materials.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub materials: BTreeMap<String, MaterialSpec>,
    /// Named tissues (materials in physical units).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub tissues: BTreeMap<String, TissueSpec>,
    /// Bodies, in world order.
    #[serde(default, rename = "body", skip_serializing_if = "Vec::is_empty")]
    pub bodies: Vec<BodySpec>,
    /// Planes.
    #[serde(default, rename = "plane", skip_serializing_if = "Vec::is_empty")]
    pub planes: Vec<PlaneSpec>,
    /// Contact parameters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactSpec>,
    /// Springs between bodies.
    #[serde(default, rename = "connect", skip_serializing_if = "Vec::is_empty")]
    pub connections: Vec<ConnectSpec>,
    /// Tools.
    #[serde(default, rename = "tool", skip_serializing_if = "Vec::is_empty")]
    pub tools: Vec<ToolSpec>,
    /// Reporting phases.
    #[serde(default, rename = "phase", skip_serializing_if = "Vec::is_empty")]
    pub phases: Vec<PhaseSpec>,
    /// Outputs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output: Option<OutputSpec>,
    /// Where the file came from (not part of its value).
    #[serde(skip)]
    pub(super) source: super::Source,
}

impl PartialEq for SceneFile {
    fn eq(&self, o: &Self) -> bool {
        self.version == o.version
            && self.name == o.name
            && self.description == o.description
            && self.settings == o.settings
            && self.materials == o.materials
            && self.tissues == o.tissues
            && self.bodies == o.bodies
            && self.planes == o.planes
            && self.contact == o.contact
            && self.connections == o.connections
            && self.tools == o.tools
            && self.phases == o.phases
            && self.output == o.output
    }
}

impl Default for SceneFile {
    fn default() -> Self {
        Self {
            version: super::VERSION,
            name: None,
            description: None,
            settings: None,
            materials: BTreeMap::new(),
            tissues: BTreeMap::new(),
            bodies: Vec::new(),
            planes: Vec::new(),
            contact: None,
            connections: Vec::new(),
            tools: Vec::new(),
            phases: Vec::new(),
            output: None,
            source: super::Source::default(),
        }
    }
}
