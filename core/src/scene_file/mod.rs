//! Scene files: a whole scene (settings, materials, tissues, bodies, pins, loads, planes,
//! contacts, connective springs, tools with scripted paths, outputs) described in a
//! versioned TOML file, and built into a [`World`](crate::World) by the
//! [`SceneBuilder`](crate::SceneBuilder).
//!
//! The format is documented key by key in `docs/scene-format.md`; the types of
//! [`spec`] mirror it field for field. In brief:
//!
//! ```toml
//! version = 1                      # required; this crate reads version 1
//! name = "beam"
//!
//! [settings]                       # all optional
//! frame_dt = 0.016666668           # s
//! substeps = 8
//! frames = 120
//!
//! [materials.soft]
//! preset = "soft_tissue"           # a Material constructor ...
//! k2 = 12.0                        # ... with field overrides (SI units)
//!
//! [tissues.firm]                   # or a Tissue (moduli in Pa), mapped onto each mesh
//! preset = "liver"
//! shear = 500.0
//! bulk = 50000.0
//!
//! [[body]]
//! name = "beam"
//! kind = "solid"
//! shape = { type = "box", min = [0, -0.02, -0.02], size = [0.2, 0.04, 0.04], cells = [25, 4, 4] }
//! material = "soft"
//! pin = { below = { axis = "x", value = 1e-6 } }
//! ```
//!
//! [`parse_str`] and [`load`] read a file into a [`SceneFile`]; [`SceneFile::build`]
//! makes a [`LoadedScene`]: the world, its bodies and tools by name, and the scripted
//! inputs (tool paths, moving planes, ramped loads, node drives) that
//! [`LoadedScene::advance`] applies frame by frame.
//!
//! ```
//! use viscera::scene_file;
//!
//! let text = r#"
//! version = 1
//! name = "pressed cube"
//!
//! [settings]
//! substeps = 8
//! frames = 30
//!
//! [[body]]
//! name = "cube"
//! kind = "solid"
//! shape = { type = "box", min = [0, 0, 0], size = [0.03, 0.03, 0.03], cells = [2, 2, 2] }
//! material = "liver"
//! pin = { below = { axis = "z", value = 1e-6 } }
//!
//! [[body.load]]                    # 0.1 N down, shared by the top face, ramped in
//! select = { above = { axis = "z", value = -1e-6, relative_to = "max" } }
//! total = [0, 0, -0.1]
//! ramp = 0.2
//! "#;
//! // The path names the scene in messages and anchors relative mesh paths.
//! let file = scene_file::parse_str(text, "pressed_cube.toml").expect("a valid scene");
//! assert_eq!(file.scene_name(), "pressed cube");
//! let mut scene = file.build().expect("it builds");
//! let cube = scene.body("cube").unwrap();
//! for _ in 0..scene.frames {
//!     scene.advance(); // loads at their ramped value for the frame's end, then a step
//! }
//! assert_eq!(scene.world.frame(), 30);
//! let top = scene.world.bodies()[cube.0 as usize].node(26).unwrap(); // (2, 2, 2)
//! assert!(scene.world.positions()[top.0 as usize].z < 0.03, "pressed down");
//! ```
//!
//! # Errors
//!
//! Every problem is a [`SceneFileError`] naming the file, the line and column, and the
//! field path (`body[1].pin.below`): syntax and type errors from the TOML parser (its
//! spans give the position, the parsed document the field), and the scene's own
//! checks (unknown material, a node index past the mesh's end, a pin selecting no
//! node, a builder error), located by looking the field up in the document. Nothing
//! in here panics on any input.

mod build;
mod error;
mod path;
pub mod spec;
mod validate;

pub use build::{Drive, LoadedScene, DEFAULT_FRAMES};
pub use error::SceneFileError;
pub use path::{DrivePath, Keyframe, OffsetPath, ToolPath};
pub use spec::SceneFile;

use error::{field_at, FieldPath, Source};
use std::path::Path;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// The format version this crate reads and writes.
pub const VERSION: i64 = 1;

/// Parse scene-file text; `origin` is the file's path (for messages and for the mesh
/// paths, which are relative to its folder).
///
/// ```
/// let text = "version = 1\n[settings]\nsubstep = 8\n";
/// let err = viscera::scene_file::parse_str(text, "typo.toml").unwrap_err();
/// // file:line:column: field: message
/// assert!(err.to_string().starts_with("typo.toml:3:1: settings"), "{err}");
/// assert!(err.to_string().contains("substep"));
/// ```
///
/// # Errors
/// The first problem found, located (see the module docs).
pub fn parse_str(text: &str, origin: impl AsRef<Path>) -> Result<SceneFile, SceneFileError> {
    let source = Source::new(origin.as_ref(), text);
    let doc = match DeTable::parse(text) {
        Ok(d) => d,
        Err(e) => {
            let pos = e.span().map_or(0, |s| s.start);
            return Err(source.error_at(pos, &field_at(text, pos), e.message().trim()));
        }
    };
    check_version(&source, &doc)?;
    check_numbers(&source, doc.get_ref(), &FieldPath::root())?;
    let mut scene: SceneFile = match toml::from_str(text) {
        Ok(s) => s,
        Err(e) => return Err(serde_error(&source, text, &e)),
    };
    scene.source = source;
    validate::check(&scene)?;
    Ok(scene)
}

/// Read and parse the scene file at `path`.
///
/// # Errors
/// The file cannot be read (no position), or what [`parse_str`] reports.
pub fn load(path: impl AsRef<Path>) -> Result<SceneFile, SceneFileError> {
    let path = path.as_ref();
    match std::fs::read_to_string(path) {
        Ok(text) => parse_str(&text, path),
        Err(e) => Err(SceneFileError {
            path: path.to_path_buf(),
            line: 0,
            column: 0,
            field: String::new(),
            message: format!("cannot read the scene file: {e}"),
        }),
    }
}

impl SceneFile {
    /// The file's path (empty for a scene made in code).
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.source.path
    }

    /// The scene's name: its `name`, or else the file's stem, or else `"scene"`.
    #[must_use]
    pub fn scene_name(&self) -> String {
        self.name.clone().unwrap_or_else(|| {
            self.source
                .path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("scene")
                .to_owned()
        })
    }

    /// The scene written back as TOML (the fields it gives, in the format's order);
    /// [`parse_str`] reads it back to an equal [`SceneFile`].
    ///
    /// # Errors
    /// Only if the serializer refuses a value (not for a parsed file).
    pub fn to_toml_string(&self) -> Result<String, SceneFileError> {
        toml::to_string(self).map_err(|e| SceneFileError {
            path: self.source.path.clone(),
            line: 0,
            column: 0,
            field: String::new(),
            message: format!("cannot write the scene as TOML: {e}"),
        })
    }
}

fn check_version(source: &Source, doc: &Spanned<DeTable<'_>>) -> Result<(), SceneFileError> {
    let here = FieldPath::root().key("version");
    let Some((_, v)) = doc.get_ref().iter().find(|(k, _)| k.get_ref() == "version") else {
        return Err(source.error_at(
            0,
            &here,
            format!("missing `version`: a scene file starts with `version = {VERSION}`"),
        ));
    };
    let found = match v.get_ref() {
        DeValue::Integer(i) => i64::from_str_radix(&i.as_str().replace('_', ""), i.radix()).ok(),
        _ => None,
    };
    match found {
        Some(VERSION) => Ok(()),
        Some(n) => Err(source.error(
            &here,
            format!("unsupported scene file version {n}; this viscera reads version {VERSION}"),
        )),
        None => Err(source.error(&here, format!("`version` must be the integer {VERSION}"))),
    }
}

/// Refuse infinite and NaN numbers, and numbers no `f32` holds, wherever they are.
fn check_numbers(
    source: &Source,
    table: &DeTable<'_>,
    path: &FieldPath,
) -> Result<(), SceneFileError> {
    for (k, v) in table.iter() {
        check_value(source, v, &path.key(k.get_ref()))?;
    }
    Ok(())
}

fn check_value(
    source: &Source,
    v: &Spanned<DeValue<'_>>,
    path: &FieldPath,
) -> Result<(), SceneFileError> {
    match v.get_ref() {
        DeValue::Float(f) => {
            let text = f.as_str().replace('_', "");
            let x: f64 = text.parse().unwrap_or(f64::NAN);
            if !x.is_finite() || text.contains("inf") || text.contains("nan") {
                return Err(source.error_at(
                    v.span().start,
                    path,
                    format!("{text} is not a finite number"),
                ));
            }
            if x.abs() > f64::from(f32::MAX) {
                return Err(source.error_at(
                    v.span().start,
                    path,
                    format!(
                        "{text} is too large (the largest allowed magnitude is {:e})",
                        f32::MAX
                    ),
                ));
            }
            Ok(())
        }
        DeValue::Table(t) => check_numbers(source, t, path),
        DeValue::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                check_value(source, e, &path.index(i))?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// A deserialization error, located by its span and named by the field there.
fn serde_error(source: &Source, text: &str, e: &toml::de::Error) -> SceneFileError {
    let pos = e.span().map_or(0, |s| s.start);
    let mut field = field_at(text, pos);
    let message = e.message().trim().to_owned();
    // A missing field is reported at its table: name the field itself.
    if let Some(rest) = message.strip_prefix("missing field `") {
        if let Some(name) = rest.split('`').next() {
            field = field.key(name);
        }
    }
    source.error_at(pos, &field, message)
}
