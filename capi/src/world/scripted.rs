//! Scripted worlds: the default scene and scene files built into a world with their
//! script (`viscera::scripted::ScriptedScene`), one frame of the script played, the
//! run's length, the default scene's grasper pose, a scene file's node drives.

use super::{name_list, read_world, ViscWorld, WorldSource};
use crate::error::{guard, Error, Result, ViscStatus};
use crate::ffi::{self, Out};
use crate::types::ViscPose;
use std::ffi::c_char;
use viscera::scene_file;
use viscera::scenes::{DefaultScene, GALLBLADDER_NODES, LIVER_NODES};
use viscera::scripted::ScriptedScene;

/// Build the embedded laparoscopic cholecystectomy (viscera's default scene: a
/// liver of about 450 nodes, a gallbladder of about 200 joined to it by a
/// membrane, both colliding, and a grasper, tool 0, below the gallbladder's fundus)
/// and write it to `*out`. Bodies: 0 liver, 1 gallbladder, 2 the grasper's spheres.
/// `viscera_world_scripted_pose` gives the grasper's pose along viscera's
/// scripted 5 s run.
///
/// # Safety
/// `out` is NULL or points to a writable `ViscWorld*`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_default_scene(out: *mut *mut ViscWorld) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract: NULL or a writable pointer slot.
        let out = unsafe { Out::new(out, "out") }?;
        let s = DefaultScene::try_with_resolution(LIVER_NODES, GALLBLADDER_NODES)
            .map_err(|e| Error::new(ViscStatus::VISC_BUILD_FAILED, e.to_string()))?;
        let report = s.report.clone();
        out.write(ViscWorld::boxed(WorldSource::Scripted(s.into()), &report));
        Ok(())
    })
}

/// The grasper's pose at time `t` (s) of the default scene's script (rest 0–1 s,
/// grasp and drag the fundus 1–3 s, release and clamp the body 3–5 s): set it with
/// `viscera_world_set_tool_pose` before stepping the frame that ends at `t` to
/// replay `viscera run`. `VISC_WRONG_STATE` for a world that is not the default
/// scene.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or points to a writable `ViscPose`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_scripted_pose(
    world: *const ViscWorld,
    t: f64,
    out: *mut ViscPose,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        let not_default = || {
            Error::new(
                ViscStatus::VISC_WRONG_STATE,
                "the world is not the default scene: it has no scripted poses (a scene \
                 file's are played by viscera_world_advance)",
            )
        };
        let WorldSource::Scripted(scene) = &w.scene else {
            return Err(not_default());
        };
        if scene.default_scene().is_none() {
            return Err(not_default());
        }
        if !t.is_finite() {
            return Err(Error::invalid(format!("t = {t} is not finite")));
        }
        let pose = scene.scripted_pose(t).ok_or_else(not_default)?;
        out.write(ViscPose::from(&pose));
        Ok(())
    })
}

/// Load the TOML scene file at `path` (NUL-terminated UTF-8; mesh paths inside it
/// are relative to its folder), build it and write the world to `*out`. Bodies are
/// numbered in file order, the tools' bodies after them; tools in file order.
///
/// The world keeps the file's script: each tool's keyframed path, the scripted
/// plane offsets and the ramped loads. `viscera_world_advance` plays one frame of
/// it (as `viscera run` does); `viscera_world_step` ignores it and steps with the
/// inputs last set, for a caller that drives the tools itself with
/// `viscera_world_set_tool_pose`. `viscera_world_scene_frames` gives the
/// run's length (`settings.frames`). The file's `settings.threads` and `[output]`
/// are not applied: the library steps on the process's thread pool and writes no
/// files.
///
/// `VISC_FILE_ERROR` for a file that cannot be read, parsed or built, with the
/// loader's located message as the last error, `path:line:column: field:
/// message` (e.g. `scene.toml:6:1: body[0].material: unknown material 'livr' (...)`);
/// `VISC_INVALID_ARGUMENT` for a `path` that is not UTF-8.
///
/// # Safety
/// `path` is NULL or a NUL-terminated string; `out` is NULL or points to a writable
/// `ViscWorld*`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_from_scene_file(
    path: *const c_char,
    out: *mut *mut ViscWorld,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let path = unsafe { ffi::string(path, "path") }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        let file_error =
            |e: scene_file::SceneFileError| Error::new(ViscStatus::VISC_FILE_ERROR, e.to_string());
        let scene = scene_file::load(path)
            .and_then(|f| f.build())
            .map_err(file_error)?;
        let report = scene.report.clone();
        out.write(ViscWorld::boxed(
            WorldSource::Scripted(scene.into()),
            &report,
        ));
        Ok(())
    })
}

/// Play one frame of the world's script and step it: set the scripted inputs for
/// the frame that ends at `time + settings.frame_dt` — a scene file's tool paths,
/// plane offsets and ramped loads, or the default scene's grasper pose
/// (`viscera_world_scripted_pose`) — then step as `viscera_world_step` does. This
/// replaces tool poses set with `viscera_world_set_tool_pose` for the scripted
/// tools. `VISC_WRONG_STATE` for a world from the builder, which has no script.
///
/// # Safety
/// `world` is NULL or a live world used by no other thread during the call.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_advance(world: *mut ViscWorld) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract, as documented above.
        let w = unsafe { ffi::get_mut(world, "world") }?;
        if let WorldSource::Built(_) = w.scene {
            return Err(no_script());
        }
        w.change_scene(|scene| match scene {
            WorldSource::Scripted(s) => {
                s.advance();
                Ok(())
            }
            WorldSource::Built(_) => Err(no_script()),
        })?
    })
}

fn no_script() -> Error {
    Error::new(
        ViscStatus::VISC_WRONG_STATE,
        "the world was made by the builder: it has no script (step it with \
         viscera_world_step)",
    )
}

/// Write the number of frames the world's scripted run lasts to `*out`: a scene
/// file's `settings.frames` (120 when the file leaves it out), 300 (5 s) for the
/// default scene. `VISC_WRONG_STATE` for a world from the builder.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_scene_frames(
    world: *const ViscWorld,
    out: *mut usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(match &w.scene {
            WorldSource::Scripted(s) => s.frames(),
            WorldSource::Built(_) => return Err(no_script()),
        });
        Ok(())
    })
}

/// The scene file a world was loaded from, or `VISC_WRONG_STATE`.
fn scene_file_of(w: &ViscWorld) -> Result<&scene_file::LoadedScene> {
    match &w.scene {
        WorldSource::Scripted(ScriptedScene::File(s)) => Ok(s),
        _ => Err(Error::new(
            ViscStatus::VISC_WRONG_STATE,
            "the world was not loaded from a scene file: it has no drives",
        )),
    }
}

/// Write the number of node drives (`[[body.drive]]`) of a world loaded from a
/// scene file to `*out`; 0 for any other world.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_drive_count(
    world: *const ViscWorld,
    out: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(match &w.scene {
            WorldSource::Scripted(s) => s.drives().len() as u32,
            WorldSource::Built(_) => 0,
        });
        Ok(())
    })
}

/// Write the index of the drive called `name` (NUL-terminated UTF-8; a drive's
/// `name`, or `BODY_drive_K` by default) to `*out_drive`. `VISC_OUT_OF_RANGE` (the
/// message lists the names) if none has that name, `VISC_WRONG_STATE` for a world not
/// loaded from a scene file.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `name` is NULL or a NUL-terminated string; `out_drive` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_find_drive(
    world: *const ViscWorld,
    name: *const c_char,
    out_drive: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let name = unsafe { ffi::string(name, "name") }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out_drive, "out_drive") }?;
        let s = scene_file_of(w)?;
        let k = s.drive_index(name).ok_or_else(|| {
            Error::range(format!(
                "no drive is called '{name}' (the drives: {})",
                name_list(s.drives.iter().map(|d| d.name.as_str()))
            ))
        })?;
        out.write(k as u32);
        Ok(())
    })
}

/// The force (N) drive `drive` applies to its nodes to keep them on its scripted
/// path, summed over them, after the last step: for a drive pressing into tissue it
/// points into the tissue (what a displacement-controlled test rig's load cell
/// reads). Written to `force[3]`. `VISC_OUT_OF_RANGE` for an unknown drive,
/// `VISC_WRONG_STATE` for a world not loaded from a scene file.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `force` is NULL or points to 3 writable floats.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_drive_force(
    world: *const ViscWorld,
    drive: u32,
    force: *mut f32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let f = unsafe { ffi::slice_mut(force, 3, "force") }?;
        let s = scene_file_of(w)?;
        let v = s.drive_force(drive as usize).ok_or_else(|| {
            Error::range(format!(
                "drive {drive} does not exist (the scene has {} drives)",
                s.drives.len()
            ))
        })?;
        f.copy_from_slice(&v.to_array());
        Ok(())
    })
}
