//! The world: the handle and its guards (a world poisoned by a panic refuses every
//! call), where it came from (the builder, or a scripted scene), stepping, settings.
//! By concern:
//!
//! - [`scripted`]: the default scene and scene files, their scripts played frame by
//!   frame, the default scene's grasper pose, a file's node drives;
//! - [`state`]: reading positions, velocities, bodies, volumes, time and energy, and
//!   setting every position;
//! - [`drive`]: kinematic targets and external forces;
//! - [`tools`]: tools by name, their poses, grasping and force feedback;
//! - [`faults`]: faults and the build's notes.

mod drive;
mod faults;
mod scripted;
mod state;
mod tools;

pub use drive::*;
pub use faults::*;
pub use scripted::*;
pub use state::*;
pub use tools::*;

use crate::error::{guard, Error, Result, ViscStatus};
use crate::ffi::{self, Out};
use crate::types::ViscSettings;
use std::ffi::CString;
use viscera::scripted::ScriptedScene;
use viscera::{BuildReport, ToolId, World, WorldError};

/// A built scene (opaque). Made by `viscera_builder_build`,
/// `viscera_world_default_scene` or `viscera_world_from_scene_file`, freed by
/// `viscera_world_free`. One thread at a time may use a world; different worlds may
/// be stepped on different threads at once.
pub struct ViscWorld {
    scene: WorldSource,
    /// The build report as lines of text.
    warnings: Vec<CString>,
    /// Set while a change is in progress: still set after a panic, when the state may
    /// be half-changed.
    poisoned: bool,
}

/// Where a world came from, and the script that drives it, if any.
pub(crate) enum WorldSource {
    /// From the builder: no script.
    Built(World),
    /// The default scene or a scene file, with its script (the default scene's
    /// grasper path; a file's tool paths, plane offsets, loads and drives).
    Scripted(ScriptedScene),
}

fn c_line(s: String) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

impl ViscWorld {
    pub(crate) fn boxed(scene: WorldSource, report: &BuildReport) -> *mut ViscWorld {
        let lines = report.lines();
        Box::into_raw(Box::new(ViscWorld {
            scene,
            warnings: lines.into_iter().map(c_line).collect(),
            poisoned: false,
        }))
    }

    fn world(&self) -> &World {
        match &self.scene {
            WorldSource::Built(world) => world,
            WorldSource::Scripted(s) => s.world(),
        }
    }

    fn check(&self) -> Result<()> {
        if self.poisoned {
            return Err(Error::new(
                ViscStatus::VISC_PANIC,
                "the world was left unusable by an earlier panic: free it",
            ));
        }
        Ok(())
    }

    /// Change the world: refused after a panic, and marked as such if `f` panics.
    fn change<R>(&mut self, f: impl FnOnce(&mut World) -> R) -> Result<R> {
        self.change_scene(|scene| {
            f(match scene {
                WorldSource::Built(world) => world,
                WorldSource::Scripted(s) => s.world_mut(),
            })
        })
    }

    /// Change the world and its script, as `change` does.
    fn change_scene<R>(&mut self, f: impl FnOnce(&mut WorldSource) -> R) -> Result<R> {
        self.check()?;
        self.poisoned = true;
        let r = f(&mut self.scene);
        self.poisoned = false;
        Ok(r)
    }

    fn tool(&self, tool: u32) -> Result<ToolId> {
        let count = self.world().tools().len();
        if (tool as usize) < count {
            Ok(ToolId(tool))
        } else {
            Err(Error::range(format!(
                "tool {tool} does not exist (the world has {count} tools)"
            )))
        }
    }

    fn body(&self, body: u32) -> Result<&viscera::world::Body> {
        let bodies = self.world().bodies();
        bodies.get(body as usize).ok_or_else(|| {
            Error::range(format!(
                "body {body} does not exist (the world has {} bodies)",
                bodies.len()
            ))
        })
    }
}

fn world_error(e: WorldError) -> Error {
    let status = match e {
        WorldError::NoSuchNode { .. }
        | WorldError::NoSuchTool { .. }
        | WorldError::NoSuchAttachment { .. }
        | WorldError::NoSuchPlane { .. } => ViscStatus::VISC_OUT_OF_RANGE,
        WorldError::NotKinematic { .. } => ViscStatus::VISC_WRONG_STATE,
        _ => ViscStatus::VISC_INVALID_ARGUMENT,
    };
    Error::new(status, e.to_string())
}

/// A world handle for reading.
///
/// # Safety
/// `w` is NULL or a live world that no other thread changes during `'a`.
unsafe fn read_world<'a>(w: *const ViscWorld) -> Result<&'a ViscWorld> {
    // SAFETY: forwarded contract.
    let w = unsafe { ffi::get(w, "world") }?;
    w.check()?;
    Ok(w)
}

/// Free a world (NULL is ignored). Views from it (`viscera_world_positions` and
/// the like) become invalid.
///
/// # Safety
/// `world` is NULL or a world from this library not yet freed; it must not be used
/// afterwards.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_free(world: *mut ViscWorld) {
    if world.is_null() {
        return;
    }
    // SAFETY: the caller's contract: a live world from `Box::into_raw`, given up
    // here.
    let w = unsafe { Box::from_raw(world) };
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || drop(w)));
}

/// Advance one frame of `settings.frame_dt` seconds. An island that blows up (a
/// non-finite or runaway node) is put back to the frame's start and counted
/// (`viscera_world_fault_count`); the call still returns `VISC_OK`.
///
/// # Safety
/// `world` is NULL or a live world used by no other thread during the call.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_step(world: *mut ViscWorld) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract, as documented above.
        let w = unsafe { ffi::get_mut(world, "world") }?;
        w.change(World::step)
    })
}

/// Advance `n` frames (as `n` calls of `viscera_world_step`).
///
/// # Safety
/// As `viscera_world_step`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_step_n(world: *mut ViscWorld, n: u32) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract, as documented above.
        let w = unsafe { ffi::get_mut(world, "world") }?;
        w.change(|w| {
            for _ in 0..n {
                w.step();
            }
        })
    })
}

fn name_list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = names.map(|n| format!("'{n}'")).collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// Write the world's solver settings to `*out`.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or points to a writable `ViscSettings`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_settings(
    world: *const ViscWorld,
    out: *mut ViscSettings,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(ViscSettings::from(w.world().settings()));
        Ok(())
    })
}

/// Replace the world's solver settings from the next step on (every field checked;
/// the old ones are kept on failure).
///
/// # Safety
/// `world` is NULL or a live world used by no other thread during the call;
/// `settings` is NULL or points to a `ViscSettings`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_set_settings(
    world: *mut ViscWorld,
    settings: *const ViscSettings,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let s = unsafe { ffi::read(settings, "settings") }?.to_settings()?;
        // SAFETY: as above.
        let w = unsafe { ffi::get_mut(world, "world") }?;
        w.change(|w| w.set_settings(s))?.map_err(world_error)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use viscera::geometry::procedural;
    use viscera::glam::Vec3;
    use viscera::SceneBuilder;

    fn small() -> ViscWorld {
        let mesh = procedural::box_tets(Vec3::ZERO, Vec3::splat(0.02), [1, 1, 1]);
        let mut s = SceneBuilder::new();
        let b = s.solid("cube", &mesh, &viscera::Material::soft_tissue());
        s.pin(b, &[0]);
        let (world, report) = s.build().unwrap();
        // SAFETY: `boxed` returns a fresh box.
        *unsafe { Box::from_raw(ViscWorld::boxed(WorldSource::Built(world), &report)) }
    }

    #[test]
    fn a_panic_while_changing_poisons_the_world() {
        let mut w = small();
        let s = guard(|| w.change(|_| panic!("half-way through a step")));
        assert_eq!(s, ViscStatus::VISC_PANIC);
        let e = w.change(World::step).unwrap_err();
        assert_eq!(e.status, ViscStatus::VISC_PANIC);
        assert!(e.message.contains("earlier panic"), "{}", e.message);
        // Reads are refused too.
        let p: *const ViscWorld = &w;
        // SAFETY: `p` points to a live world.
        assert!(unsafe { read_world(p) }.is_err());
    }

    #[test]
    fn worlds_can_move_between_threads() {
        fn send<T: Send>() {}
        send::<ViscWorld>();
        send::<crate::ViscBuilder>();
    }
}
