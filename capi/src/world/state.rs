//! Reading the world's state (zero-copy views and copies of positions and
//! velocities, bodies, volumes, time, energy) and setting every position.

use super::{name_list, read_world, world_error, ViscWorld};
use crate::error::{guard, Error, Result, ViscStatus};
use crate::ffi::{self, Out};
use std::ffi::c_char;
use viscera::glam::Vec3;

/// Write the number of nodes (every body's, tools' spheres included) to `*out`.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_node_count(
    world: *const ViscWorld,
    out: *mut usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(w.world().nodes().len());
        Ok(())
    })
}

/// Borrow `floats` (3 per node, `x, y, z`, in world node order) without copying.
///
/// # Safety
/// `out_ptr` and `out_len` are NULL or writable.
unsafe fn view(floats: &[f32], out_ptr: *mut *const f32, out_len: *mut usize) -> Result<()> {
    // SAFETY: forwarded contract.
    let p = unsafe { Out::new(out_ptr, "out_ptr") }?;
    // SAFETY: forwarded contract.
    let n = unsafe { Out::new(out_len, "out_len") }?;
    p.write(floats.as_ptr());
    n.write(floats.len());
    Ok(())
}

/// Copy `floats` into the caller's buffer of `dst_len` floats.
///
/// # Safety
/// `dst` is NULL or points to `dst_len` writable floats.
unsafe fn copy(floats: &[f32], dst: *mut f32, dst_len: usize) -> Result<()> {
    if dst_len < floats.len() {
        return Err(Error::range(format!(
            "dst_len = {dst_len} floats is too small: {} nodes need {}",
            floats.len() / 3,
            floats.len()
        )));
    }
    // SAFETY: forwarded contract.
    let dst = unsafe { ffi::slice_mut(dst, dst_len, "dst") }?;
    dst[..floats.len()].copy_from_slice(floats);
    Ok(())
}

/// Borrow the node positions (m) without copying: `*out_ptr` gets a pointer to
/// `*out_len` floats, `x, y, z` per node in world node order (`*out_len` is 3 ×
/// the node count). The floats are the world's own storage, read-only. The pointer
/// is valid until the next call that changes the world (a step, a set of positions,
/// its free): fetch it again after each.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out_ptr` and `out_len` are NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_positions(
    world: *const ViscWorld,
    out_ptr: *mut *const f32,
    out_len: *mut usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        unsafe { view(w.world().nodes().positions_flat(), out_ptr, out_len) }
    })
}

/// Copy the node positions (m, `x, y, z` per node in world node order) into `dst`,
/// which holds `dst_len` floats, at least 3 × the node count (`VISC_OUT_OF_RANGE`
/// otherwise; floats past the positions are left alone).
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `dst` is NULL or points to `dst_len` writable floats.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_copy_positions(
    world: *const ViscWorld,
    dst: *mut f32,
    dst_len: usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        unsafe { copy(w.world().nodes().positions_flat(), dst, dst_len) }
    })
}

/// Borrow the node velocities (m/s), as `viscera_world_positions` does the
/// positions.
///
/// # Safety
/// As `viscera_world_positions`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_velocities(
    world: *const ViscWorld,
    out_ptr: *mut *const f32,
    out_len: *mut usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        unsafe { view(w.world().nodes().velocities_flat(), out_ptr, out_len) }
    })
}

/// Copy the node velocities (m/s), as `viscera_world_copy_positions` does the
/// positions.
///
/// # Safety
/// As `viscera_world_copy_positions`.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_copy_velocities(
    world: *const ViscWorld,
    dst: *mut f32,
    dst_len: usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        unsafe { copy(w.world().nodes().velocities_flat(), dst, dst_len) }
    })
}

/// Place every node at `src` (m, `len` floats = exactly 3 × the node count, world
/// node order) with zero velocity: a restored state or a prescribed displacement.
/// Pinned nodes move too; kinematic targets are set to the new positions.
///
/// # Safety
/// `world` is NULL or a live world used by no other thread during the call; `src`
/// is NULL or points to `len` floats (the world's own positions view is allowed).
#[no_mangle]
pub unsafe extern "C" fn viscera_world_set_positions(
    world: *mut ViscWorld,
    src: *const f32,
    len: usize,
) -> ViscStatus {
    guard(|| {
        // The positions are copied before the world is borrowed mutably: `src` may
        // be the world's own positions view.
        // SAFETY: the caller's contract for each pointer, as documented above.
        let src = unsafe { ffi::slice(src, len, "src") }?;
        let p: Vec<Vec3> = src.chunks_exact(3).map(Vec3::from_slice).collect();
        // SAFETY: as above.
        let w = unsafe { ffi::get_mut(world, "world") }?;
        let n = w.world().nodes().len();
        if len != 3 * n {
            return Err(Error::invalid(format!(
                "len = {len} floats, but {n} nodes need {}",
                3 * n
            )));
        }
        w.change(|w| w.set_positions(&p))?.map_err(world_error)
    })
}

/// Write the number of bodies (tools' bodies included) to `*out`.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_body_count(
    world: *const ViscWorld,
    out: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(w.world().bodies().len() as u32);
        Ok(())
    })
}

/// Write the world node range of `body`: its nodes are `*out_first ..
/// *out_first + *out_count` (contiguous, in the order of the mesh it was built from
/// unless the builder renumbered them; see `viscera_world_body_node`).
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out_first` and `out_count` are NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_body_nodes(
    world: *const ViscWorld,
    body: u32,
    out_first: *mut u32,
    out_count: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let first = unsafe { Out::new(out_first, "out_first") }?;
        // SAFETY: as above.
        let count = unsafe { Out::new(out_count, "out_count") }?;
        let b = w.body(body)?;
        first.write(b.nodes.start);
        count.write(b.nodes.end - b.nodes.start);
        Ok(())
    })
}

/// Write the world node id of mesh node `local` of `body` to `*out_node`: the
/// index into the position arrays and what
/// `viscera_world_set_kinematic_target` takes. It is `first + local` unless the
/// builder renumbered the nodes.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out_node` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_body_node(
    world: *const ViscWorld,
    body: u32,
    local: u32,
    out_node: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out_node, "out_node") }?;
        let b = w.body(body)?;
        let node = b.node(local).ok_or_else(|| {
            Error::range(format!(
                "body {body} '{}' has no node {local} (it has {})",
                b.name,
                b.node_count()
            ))
        })?;
        out.write(node.0);
        Ok(())
    })
}

/// Borrow the outer surface of `body` without copying, for drawing it: `*out_ptr`
/// gets `*out_len` integers, 3 per triangle, world node ids (index the position
/// arrays with them), wound counter-clockwise seen from outside. Solids: the
/// boundary of their tets; hollow bodies: their surface; tools: none (`*out_len`
/// 0). Valid until the world is freed.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out_ptr` and `out_len` are NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_body_surface(
    world: *const ViscWorld,
    body: u32,
    out_ptr: *mut *const u32,
    out_len: *mut usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let p = unsafe { Out::new(out_ptr, "out_ptr") }?;
        // SAFETY: as above.
        let n = unsafe { Out::new(out_len, "out_len") }?;
        let tris = w.body(body)?.surface.as_flattened();
        p.write(tris.as_ptr());
        n.write(tris.len());
        Ok(())
    })
}

/// Write the current volume of `body` over its rest volume to `*out` (1 at rest;
/// NaN for a tool's body, which has no volume).
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_volume_ratio(
    world: *const ViscWorld,
    body: u32,
    out: *mut f64,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        w.body(body)?;
        out.write(w.world().volume_ratio(body as usize));
        Ok(())
    })
}

/// Write the index of the body called `name` (NUL-terminated UTF-8) to `*out_body`:
/// a scene file's `[[body]]` name, the name given to the builder, or a tool's name
/// for the tool's own body. `VISC_OUT_OF_RANGE` (the message lists the names) if no
/// body has that name.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `name` is NULL or a NUL-terminated string; `out_body` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_find_body(
    world: *const ViscWorld,
    name: *const c_char,
    out_body: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let name = unsafe { ffi::string(name, "name") }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out_body, "out_body") }?;
        let bodies = w.world().bodies();
        let k = bodies.iter().position(|b| b.name == name).ok_or_else(|| {
            Error::range(format!(
                "no body is called '{name}' (the bodies: {})",
                name_list(bodies.iter().map(|b| b.name.as_str()))
            ))
        })?;
        out.write(k as u32);
        Ok(())
    })
}

/// Write the simulated time (s) to `*out`.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_time(world: *const ViscWorld, out: *mut f64) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(w.world().time());
        Ok(())
    })
}

/// Write the kinetic energy `Σ ½ m v²` of the dynamic nodes (J) to `*out`.
///
/// # Safety
/// `world` is NULL or a live world that no other thread changes during the call;
/// `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_world_kinetic_energy(
    world: *const ViscWorld,
    out: *mut f64,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let w = unsafe { read_world(world) }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        out.write(w.world().kinetic_energy());
        Ok(())
    })
}
