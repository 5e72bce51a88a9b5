//! One type for every scene that comes with a script: the embedded scenes
//! ([`EmbeddedScene`]) and the scene files ([`LoadedScene`]), so that the `viscera`
//! command, the C API and [`batch::step_scenes`](crate::batch::step_scenes) play them
//! through one path.
//!
//! A *script* is what sets a scene's inputs frame by frame: before the frame that ends
//! at time `t` (s), [`ScriptedScene::drive`] sets the tool poses, the loads, the plane
//! offsets and the kinematic targets the script gives for `t`, and
//! [`ScriptedScene::advance`] drives the scene to the end of its next frame
//! (`t = time + frame_dt`) and steps that frame. A run lasts
//! [`ScriptedScene::frames`] frames. How each kind plays:
//!
//! | kind | its script |
//! |---|---|
//! | the cholecystectomy ([`DefaultScene`]) | the grasper's pose along the three phases rest, drag and clamp ([`DefaultScene::pose_at`], its fundus and body points); 300 frames |
//! | the liver ([`LiverScene`](crate::scenes::LiverScene)) | the pull on its left lobe, ramped in; 120 frames |
//! | the beam ([`BeamScene`](crate::scenes::BeamScene)) | nothing (gravity alone); 120 frames |
//! | a scene file ([`LoadedScene`]) | each tool's keyframed path, the scripted plane offsets, the ramped loads and the node drives; `settings.frames` frames |
//!
//! Playing a scene through this type is bit for bit what playing the wrapped scene
//! itself does: every method forwards to it.
//!
//! Needs the `scenes` and `scene-file` features (both in `tooling`).
//!
//! ```
//! use viscera::scenes::{build_scene, SceneName};
//! use viscera::scripted::ScriptedScene;
//!
//! let mut scene = ScriptedScene::from(build_scene(SceneName::Cholecystectomy, None).unwrap());
//! assert_eq!(scene.name(), "cholecystectomy");
//! assert_eq!(scene.frames(), 300);
//! // The grasper's pose at the end of the first frame, as the script sets it.
//! let pose = scene.scripted_pose(1.0 / 60.0).expect("the cholecystectomy has a script pose");
//! scene.advance();
//! let tool = scene.tool().unwrap();
//! assert_eq!(scene.world().tools()[tool.0 as usize].pose, pose);
//! ```

use crate::builder::BuildReport;
use crate::scene_file::spec::OutputSpec;
use crate::scene_file::{Drive, LoadedScene};
use crate::scenes::{DefaultScene, EmbeddedScene, PHASES};
use crate::tool::{ToolId, ToolPose};
use crate::world::World;
use glam::Vec3;

/// A scene with its script: an embedded scene or a built scene file (see the module
/// docs).
// An embedded scene holds its world inline, a file's is boxed (it is the larger): a
// scripted scene is built once and stepped in place, never moved in a loop.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum ScriptedScene {
    /// An embedded scene (the cholecystectomy, the liver, the beam).
    Embedded(EmbeddedScene),
    /// A built scene file.
    File(Box<LoadedScene>),
}

/// A reporting phase of a scripted run: the cholecystectomy's rest, drag and clamp, or
/// a scene file's `[[phase]]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScriptPhase<'a> {
    /// Name.
    pub name: &'a str,
    /// Start time (s).
    pub start: f64,
    /// End time (s).
    pub end: f64,
}

impl ScriptedScene {
    /// The scene's name: the embedded scene's ([`SceneName::as_str`](crate::scenes::SceneName::as_str)),
    /// or the file's ([`LoadedScene::name`]).
    #[must_use]
    pub fn name(&self) -> &str {
        match self {
            Self::Embedded(s) => s.name().as_str(),
            Self::File(s) => &s.name,
        }
    }

    /// The world.
    #[must_use]
    pub fn world(&self) -> &World {
        match self {
            Self::Embedded(s) => s.world(),
            Self::File(s) => &s.world,
        }
    }

    /// The world, mutably (to change settings, loads, …).
    pub fn world_mut(&mut self) -> &mut World {
        match self {
            Self::Embedded(s) => s.world_mut(),
            Self::File(s) => &mut s.world,
        }
    }

    /// What the builder reported (warnings included).
    #[must_use]
    pub fn report(&self) -> &BuildReport {
        match self {
            Self::Embedded(s) => s.report(),
            Self::File(s) => &s.report,
        }
    }

    /// Frames the scripted run lasts.
    #[must_use]
    pub fn frames(&self) -> usize {
        match self {
            Self::Embedded(s) => s.frames(),
            Self::File(s) => s.frames,
        }
    }

    /// How many of the world's bodies, counted from the first, are tissue (the
    /// others are tools).
    #[must_use]
    pub fn tissue_bodies(&self) -> usize {
        match self {
            Self::Embedded(s) => s.tissue_bodies(),
            Self::File(s) => s.tissue_bodies(),
        }
    }

    /// Number of tissue nodes (the tools' nodes left out).
    #[must_use]
    pub fn tissue_nodes(&self) -> usize {
        match self {
            Self::Embedded(s) => s.tissue_nodes(),
            Self::File(s) => s.tissue_nodes(),
        }
    }

    /// The scene's tools: the cholecystectomy's grasper, a file's tools in file order;
    /// none for the other embedded scenes.
    #[must_use]
    pub fn tools(&self) -> Vec<ToolId> {
        match self {
            Self::Embedded(s) => s.tool().into_iter().collect(),
            Self::File(s) => s.tools.iter().map(|&(_, id)| id).collect(),
        }
    }

    /// The scene's first tool (the cholecystectomy's grasper), if it has one.
    #[must_use]
    pub fn tool(&self) -> Option<ToolId> {
        match self {
            Self::Embedded(s) => s.tool(),
            Self::File(s) => s.tools.first().map(|&(_, id)| id),
        }
    }

    /// The default scene's grasper pose at time `t` (s) of its script
    /// ([`DefaultScene::scripted_pose`]); `None` for the other scenes and for scene
    /// files, whose scripts [`drive`](Self::drive) plays but which have no one pose.
    #[must_use]
    pub fn scripted_pose(&self, t: f64) -> Option<ToolPose> {
        self.default_scene().map(|s| s.scripted_pose(t))
    }

    /// The reporting phases: the cholecystectomy's [`PHASES`], a file's `[[phase]]`
    /// tables; empty (one phase over the whole run) for the others.
    #[must_use]
    pub fn phases(&self) -> Vec<ScriptPhase<'_>> {
        match self {
            Self::Embedded(EmbeddedScene::Cholecystectomy(_)) => PHASES
                .iter()
                .map(|p| ScriptPhase {
                    name: p.name,
                    start: p.start,
                    end: p.end,
                })
                .collect(),
            Self::Embedded(_) => Vec::new(),
            Self::File(s) => s
                .phases
                .iter()
                .map(|p| ScriptPhase {
                    name: &p.name,
                    start: p.start,
                    end: p.end,
                })
                .collect(),
        }
    }

    /// A scene file's node drives ([`LoadedScene::drives`]); none for an embedded
    /// scene.
    #[must_use]
    pub fn drives(&self) -> &[Drive] {
        match self {
            Self::Embedded(_) => &[],
            Self::File(s) => &s.drives,
        }
    }

    /// Drive `k`'s offset (m) at time `t` (s) ([`LoadedScene::drive_offset`]); `None`
    /// for an unknown drive.
    #[must_use]
    pub fn drive_offset(&self, k: usize, t: f64) -> Option<Vec3> {
        self.file().and_then(|s| s.drive_offset(k, t))
    }

    /// The force (N) drive `k` applies to its nodes ([`LoadedScene::drive_force`]);
    /// `None` for an unknown drive.
    #[must_use]
    pub fn drive_force(&self, k: usize) -> Option<Vec3> {
        self.file().and_then(|s| s.drive_force(k))
    }

    /// The worker threads a scene file asks for (`settings.threads`); `None` for an
    /// embedded scene or a file that does not say.
    #[must_use]
    pub fn threads(&self) -> Option<usize> {
        self.file().and_then(|s| s.threads)
    }

    /// The outputs a scene file asks for (`[output]`); `None` for an embedded scene.
    #[must_use]
    pub fn output(&self) -> Option<&OutputSpec> {
        self.file().map(|s| &s.output)
    }

    /// The embedded scene, if it is one.
    #[must_use]
    pub fn embedded(&self) -> Option<&EmbeddedScene> {
        match self {
            Self::Embedded(s) => Some(s),
            Self::File(_) => None,
        }
    }

    /// The cholecystectomy, if it is that scene.
    #[must_use]
    pub fn default_scene(&self) -> Option<&DefaultScene> {
        match self {
            Self::Embedded(EmbeddedScene::Cholecystectomy(s)) => Some(s),
            _ => None,
        }
    }

    /// The built scene file, if it is one.
    #[must_use]
    pub fn file(&self) -> Option<&LoadedScene> {
        match self {
            Self::File(s) => Some(s),
            Self::Embedded(_) => None,
        }
    }

    /// Set the script's inputs for the frame that ends at time `t` (s)
    /// ([`EmbeddedScene::drive`], [`LoadedScene::drive`]).
    pub fn drive(&mut self, t: f64) {
        match self {
            Self::Embedded(s) => s.drive(t),
            Self::File(s) => s.drive(t),
        }
    }

    /// Drive the scene to the end of the next frame (`t = time + frame_dt`) and step
    /// that frame ([`EmbeddedScene::advance`], [`LoadedScene::advance`]).
    pub fn advance(&mut self) {
        match self {
            Self::Embedded(s) => s.advance(),
            Self::File(s) => s.advance(),
        }
    }
}

impl From<EmbeddedScene> for ScriptedScene {
    fn from(s: EmbeddedScene) -> Self {
        Self::Embedded(s)
    }
}

impl From<DefaultScene> for ScriptedScene {
    fn from(s: DefaultScene) -> Self {
        Self::Embedded(EmbeddedScene::Cholecystectomy(s))
    }
}

impl From<LoadedScene> for ScriptedScene {
    fn from(s: LoadedScene) -> Self {
        Self::File(Box::new(s))
    }
}

impl From<Box<LoadedScene>> for ScriptedScene {
    fn from(s: Box<LoadedScene>) -> Self {
        Self::File(s)
    }
}
