//! Tools: finding them by name, their poses, grasping and force feedback.

use super::{name_list, read_world, world_error, ViscWorld};
use crate::error::{guard, Error, ViscStatus};
use crate::ffi::{self, Out};
use crate::types::ViscPose;
use std::ffi::c_char;

/// Write the index of the tool called `name` (NUL-terminated UTF-8) to `*out_tool`:
/// a scene file's `[[tool]]` name, the name given to
/// `viscera_builder_add_grasper`, or `grasper` in the default scene.
/// `VISC_OUT_OF_RANGE` (the message lists the names) if no tool has that name.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `name` is NULL or a NUL-terminated string; `out_tool` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_find_tool(
    world: *const ViscWorld,
    name: *const c_char,
    out_tool: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let name = unsafe { ffi::string(name, "name") }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out_tool, "out_tool") }?;
        let names = w.world().tool_names();
        let k = names.iter().position(|n| *n == name).ok_or_else(|| {
            Error::range(format!(
                "no tool is called '{name}' (the tools: {})",
                name_list(names.iter().copied())
            ))
        })?;
        out.write(k as u32);
        Ok(())
    })
}

/// Write the number of tools to `*out`.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_tool_count(
    world: *const ViscWorld,
    out: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(w.world().tools().len() as u32);
        Ok(())
    })
}

/// Set where `tool` must be at the end of the next frame: its spheres move there
/// over the frame's substeps. Closing a grasper's jaws below 0.15 rad grasps the
/// tissue between them; opening them past 0.3 rad lets go.
///
/// # Safety
/// `world` is NULL or a live world used by no other thread during the call; `pose`
/// is NULL or points to a `ViscPose`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_set_tool_pose(
    world: *mut ViscWorld,
    tool: u32,
    pose: *const ViscPose,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let pose = unsafe { ffi::read(pose, "pose") }?.to_pose("pose")?;
        // SAFETY: as above.
        let w = unsafe { ffi::get_mut(world, "world") }?;
        let id = w.tool(tool)?;
        w.change(|w| w.set_tool_pose(id, pose))?
            .map_err(world_error)
    })
}

/// Write the pose `tool` is moving to (the last one set) to `*out`.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or points to a writable `ViscPose`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_tool_pose(
    world: *const ViscWorld,
    tool: u32,
    out: *mut ViscPose,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        let id = w.tool(tool)?;
        out.write(ViscPose::from(&w.world().tools()[id.0 as usize].pose));
        Ok(())
    })
}

/// Force feedback: write the force (N) and the torque (N·m, about the tool's
/// origin) that the tissue exerted on `tool` over the last substep — contact on its
/// spheres plus the pull of what it grasps — to `force[3]` and `torque[3]`.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `force` and `torque` are NULL or point to 3 writable floats each.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_tool_force(
    world: *const ViscWorld,
    tool: u32,
    force: *mut f32,
    torque: *mut f32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let f = unsafe { ffi::slice_mut(force, 3, "force") }?;
        // SAFETY: as above.
        let t = unsafe { ffi::slice_mut(torque, 3, "torque") }?;
        let id = w.tool(tool)?;
        let (force, torque) = w.world().tool_wrench(id);
        f.copy_from_slice(&force.to_array());
        t.copy_from_slice(&torque.to_array());
        Ok(())
    })
}

/// Write 1 to `*out` if `tool`'s jaws hold tissue, 0 if not.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_tool_grasping(
    world: *const ViscWorld,
    tool: u32,
    out: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        let id = w.tool(tool)?;
        out.write(u32::from(w.world().tools()[id.0 as usize].grasping));
        Ok(())
    })
}
