//! Faults (islands put back after blowing up) and the build's notes.

use super::{read_world, ViscWorld};
use crate::error::{guard, Error, ViscStatus};
use crate::ffi::Out;
use std::ffi::c_char;

/// Write the number of faults contained since the world was built to `*out`: each
/// an island that blew up in a frame and was put back to the frame's start. A
/// count that keeps rising means the scene is driven past what its substeps
/// resolve (a tool moved too fast, a load too large).
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_fault_count(
    world: *const ViscWorld,
    out: *mut u64,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(w.world().fault_count());
        Ok(())
    })
}

/// Write the number of notes the build left to `*out`: tets it turned, surfaces it
/// flipped, springs past their explicit stability bound (read each with
/// `viscera_world_warning`).
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_warning_count(
    world: *const ViscWorld,
    out: *mut usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(w.warnings.len());
        Ok(())
    })
}

/// Write build note `index` to `*out`: a NUL-terminated UTF-8 string owned by the
/// world, valid until it is freed.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or points to a writable `const char*`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_warning(
    world: *const ViscWorld,
    index: usize,
    out: *mut *const c_char,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        let line = w.warnings.get(index).ok_or_else(|| {
            Error::range(format!(
                "warning {index} does not exist (the world has {})",
                w.warnings.len()
            ))
        })?;
        out.write(line.as_ptr());
        Ok(())
    })
}
