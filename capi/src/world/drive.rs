//! Driving nodes: kinematic targets and external forces.

use super::{world_error, ViscWorld};
use crate::error::{guard, ViscStatus};
use crate::ffi;
use viscera::NodeId;

/// Set where kinematic world node `node` must be at the end of the next frame
/// (`target`, m); it moves there linearly over the frame's substeps.
/// `VISC_OUT_OF_RANGE` for an unknown node, `VISC_WRONG_STATE` for one that is not
/// kinematic.
///
/// # Safety
/// `world` is NULL or a live world used by no other thread during the call;
/// `target` is NULL or points to 3 floats.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_set_kinematic_target(
    world: *mut ViscWorld,
    node: u32,
    target: *const f32,
) -> ViscStatus {
    guard(|| {
        // The target is read before the world is borrowed mutably (it may point into
        // the positions view).
        // SAFETY: the caller's contract for each pointer, as documented above.
        let target = unsafe { ffi::vec3(target, "target") }?;
        // SAFETY: as above.
        let w = unsafe { ffi::get_mut(world, "world") }?;
        w.change(|w| w.set_kinematic_target(NodeId(node), target))?
            .map_err(world_error)
    })
}

/// Set the external force (N) on world node `node`, replacing the one before.
///
/// # Safety
/// `world` is NULL or a live world used by no other thread during the call;
/// `force` is NULL or points to 3 floats.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_set_external_force(
    world: *mut ViscWorld,
    node: u32,
    force: *const f32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let force = unsafe { ffi::vec3(force, "force") }?;
        // SAFETY: as above.
        let w = unsafe { ffi::get_mut(world, "world") }?;
        w.change(|w| w.set_external_force(NodeId(node), force))?
            .map_err(world_error)
    })
}
