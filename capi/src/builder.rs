//! The scene builder: bodies from C arrays, marks, planes, collisions, a grasper and
//! settings, then `viscera_builder_build`.

use crate::error::{guard, Error, ViscStatus};
use crate::ffi::{self, Out};
use crate::types::{ViscMaterial, ViscPose, ViscSettings, ViscTissue};
use crate::world::{ViscWorld, WorldSource};
use std::ffi::c_char;
use viscera::geometry::{TetMesh, TriMesh};
use viscera::glam::Vec3;
use viscera::{BodyId, BodyMaterial, Collision, ContactParams, SceneBuilder, ToolDesc};

/// A scene being recorded (opaque). Made by `viscera_builder_new`, freed by
/// `viscera_builder_free`; building does not consume it.
pub struct ViscBuilder {
    scene: SceneBuilder,
    /// Bodies added so far (tools included: each is a body of its own).
    bodies: u32,
}

impl ViscBuilder {
    fn check_body(&self, body: u32, what: &str) -> crate::error::Result<BodyId> {
        if body < self.bodies {
            Ok(BodyId(body))
        } else {
            Err(Error::range(format!(
                "{what}: body {body} does not exist (the builder has {} bodies)",
                self.bodies
            )))
        }
    }

    fn push_body(&mut self, id: BodyId) -> u32 {
        self.bodies += 1;
        debug_assert_eq!(id.0 + 1, self.bodies);
        id.0
    }
}

/// Positions from `n_nodes * 3` floats.
///
/// # Safety
/// `positions` is NULL or points to `n_nodes * 3` readable floats.
unsafe fn read_positions(positions: *const f32, n_nodes: usize) -> crate::error::Result<Vec<Vec3>> {
    let len = n_nodes
        .checked_mul(3)
        .ok_or_else(|| Error::invalid(format!("n_nodes = {n_nodes} is too large")))?;
    // SAFETY: forwarded contract: `n_nodes * 3` readable floats.
    let flat = unsafe { ffi::slice(positions, len, "positions") }?;
    Ok(flat.chunks_exact(3).map(Vec3::from_slice).collect())
}

/// Index tuples of `N` from `n * N` integers.
///
/// # Safety
/// `ptr` is NULL or points to `n * N` readable `uint32_t`s.
unsafe fn read_indices<const N: usize>(
    ptr: *const u32,
    n: usize,
    what: &str,
) -> crate::error::Result<Vec<[u32; N]>> {
    let len = n
        .checked_mul(N)
        .ok_or_else(|| Error::invalid(format!("{what}: count {n} is too large")))?;
    // SAFETY: forwarded contract: `n * N` readable integers.
    let flat = unsafe { ffi::slice(ptr, len, what) }?;
    Ok(flat
        .chunks_exact(N)
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect())
}

/// Make an empty builder (default settings: those of `viscera_settings_default`)
/// and write it to `*out`.
///
/// # Safety
/// `out` is NULL or points to a writable `ViscBuilder*`.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_new(out: *mut *mut ViscBuilder) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract: NULL or a writable pointer slot.
        let out = unsafe { Out::new(out, "out") }?;
        let b = Box::new(ViscBuilder {
            scene: SceneBuilder::new(),
            bodies: 0,
        });
        out.write(Box::into_raw(b));
        Ok(())
    })
}

/// Free a builder (NULL is ignored). Worlds built from it stay valid.
///
/// # Safety
/// `builder` is NULL or a builder from `viscera_builder_new` not yet freed; it must
/// not be used afterwards.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_free(builder: *mut ViscBuilder) {
    if builder.is_null() {
        return;
    }
    // SAFETY: the caller's contract: a live builder from `Box::into_raw`, given up
    // here.
    let b = unsafe { Box::from_raw(builder) };
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || drop(b)));
}

/// Add a solid body from a tet mesh: `positions` holds `n_nodes` nodes as `x, y, z`
/// (m), `tets` holds `n_tets` tets as 4 node indices each (0-based, into this body's
/// nodes; either orientation, negative ones are turned). Writes the body's index to
/// `*out_body` (bodies and tools are numbered in the order they are added). The mesh
/// is copied. Indices and values are checked by `viscera_builder_build`, whose
/// message names the tet or node at fault.
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call;
/// `name` is NULL or NUL-terminated; `positions` and `tets` are NULL or point to
/// `n_nodes * 3` floats and `n_tets * 4` integers; `material` is NULL or points to a
/// `ViscMaterial`; `out_body` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_add_solid(
    builder: *mut ViscBuilder,
    name: *const c_char,
    positions: *const f32,
    n_nodes: usize,
    tets: *const u32,
    n_tets: usize,
    material: *const ViscMaterial,
    out_body: *mut u32,
) -> ViscStatus {
    guard(|| {
        let material = || {
            // SAFETY: the caller's contract: NULL or a readable ViscMaterial.
            let m = unsafe { ffi::read(material, "material") }?.to_material()?;
            Ok(BodyMaterial::Springs(m))
        };
        // SAFETY: the caller's contract, forwarded.
        unsafe {
            add_solid(
                builder, name, positions, n_nodes, tets, n_tets, out_body, material,
            )
        }
    })
}

/// Add a hollow body from a closed triangle surface: `positions` holds `n_nodes`
/// nodes as `x, y, z` (m), `triangles` holds `n_triangles` triangles as 3 node
/// indices each, wound counter-clockwise seen from outside (a surface wound inward
/// throughout is flipped). The body's mass is its area times
/// `material->thickness` times the density. Writes the body's index to `*out_body`.
///
/// # Safety
/// As `viscera_builder_add_solid`, with `triangles` pointing to `n_triangles * 3`
/// integers.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_add_hollow(
    builder: *mut ViscBuilder,
    name: *const c_char,
    positions: *const f32,
    n_nodes: usize,
    triangles: *const u32,
    n_triangles: usize,
    material: *const ViscMaterial,
    out_body: *mut u32,
) -> ViscStatus {
    guard(|| {
        let material = || {
            // SAFETY: the caller's contract: NULL or a readable ViscMaterial.
            let m = unsafe { ffi::read(material, "material") }?.to_material()?;
            Ok(BodyMaterial::Springs(m))
        };
        // SAFETY: the caller's contract, forwarded.
        unsafe {
            add_hollow(
                builder,
                name,
                positions,
                n_nodes,
                triangles,
                n_triangles,
                out_body,
                material,
            )
        }
    })
}

/// Add a solid body of a tissue in physical units: as `viscera_builder_add_solid`,
/// with the tissue's moduli mapped onto the tets (docs/tissue.md). The tissue is
/// checked here: a bad enumeration, `n_prony` past `VISC_MAX_PRONY` or a value out of
/// range is `VISC_INVALID_ARGUMENT`, the message naming the field
/// (`tissue.poisson = 0.1 is below 1/4 ...`), and no body is added.
///
/// # Safety
/// As `viscera_builder_add_solid`, with `tissue` NULL or pointing to a `ViscTissue`.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_add_solid_tissue(
    builder: *mut ViscBuilder,
    name: *const c_char,
    positions: *const f32,
    n_nodes: usize,
    tets: *const u32,
    n_tets: usize,
    tissue: *const ViscTissue,
    out_body: *mut u32,
) -> ViscStatus {
    guard(|| {
        let material = || {
            // SAFETY: the caller's contract: NULL or a readable ViscTissue.
            let m = unsafe { ffi::read(tissue, "tissue") }?.to_tissue()?;
            Ok(BodyMaterial::Tissue(m))
        };
        // SAFETY: the caller's contract, forwarded.
        unsafe {
            add_solid(
                builder, name, positions, n_nodes, tets, n_tets, out_body, material,
            )
        }
    })
}

/// Add a hollow body of a tissue in physical units: as `viscera_builder_add_hollow`,
/// a membrane of the tissue's wall thickness (`tissue->thickness`, which also sets
/// the mass). The tissue is checked as by `viscera_builder_add_solid_tissue`.
///
/// # Safety
/// As `viscera_builder_add_hollow`, with `tissue` NULL or pointing to a
/// `ViscTissue`.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_add_hollow_tissue(
    builder: *mut ViscBuilder,
    name: *const c_char,
    positions: *const f32,
    n_nodes: usize,
    triangles: *const u32,
    n_triangles: usize,
    tissue: *const ViscTissue,
    out_body: *mut u32,
) -> ViscStatus {
    guard(|| {
        let material = || {
            // SAFETY: the caller's contract: NULL or a readable ViscTissue.
            let m = unsafe { ffi::read(tissue, "tissue") }?.to_tissue()?;
            Ok(BodyMaterial::Tissue(m))
        };
        // SAFETY: the caller's contract, forwarded.
        unsafe {
            add_hollow(
                builder,
                name,
                positions,
                n_nodes,
                triangles,
                n_triangles,
                out_body,
                material,
            )
        }
    })
}

/// What `viscera_builder_add_solid` and `_add_solid_tissue` share; `material` reads
/// the body's material (after the mesh, before `out_body`, in the order the
/// arguments are checked).
///
/// # Safety
/// As `viscera_builder_add_solid`.
#[allow(clippy::too_many_arguments)]
unsafe fn add_solid(
    builder: *mut ViscBuilder,
    name: *const c_char,
    positions: *const f32,
    n_nodes: usize,
    tets: *const u32,
    n_tets: usize,
    out_body: *mut u32,
    material: impl FnOnce() -> crate::error::Result<BodyMaterial>,
) -> crate::error::Result<()> {
    // SAFETY: the caller's contract for each pointer.
    let b = unsafe { ffi::get_mut(builder, "builder") }?;
    // SAFETY: as above.
    let name = unsafe { ffi::string(name, "name") }?;
    // SAFETY: as above.
    let positions = unsafe { read_positions(positions, n_nodes) }?;
    // SAFETY: as above.
    let tets = unsafe { read_indices::<4>(tets, n_tets, "tets") }?;
    let material = material()?;
    // SAFETY: as above.
    let out = unsafe { Out::new(out_body, "out_body") }?;
    let mesh = TetMesh { positions, tets };
    let id = b.scene.solid(name, &mesh, material);
    out.write(b.push_body(id));
    Ok(())
}

/// What `viscera_builder_add_hollow` and `_add_hollow_tissue` share.
///
/// # Safety
/// As `viscera_builder_add_hollow`.
#[allow(clippy::too_many_arguments)]
unsafe fn add_hollow(
    builder: *mut ViscBuilder,
    name: *const c_char,
    positions: *const f32,
    n_nodes: usize,
    triangles: *const u32,
    n_triangles: usize,
    out_body: *mut u32,
    material: impl FnOnce() -> crate::error::Result<BodyMaterial>,
) -> crate::error::Result<()> {
    // SAFETY: the caller's contract for each pointer.
    let b = unsafe { ffi::get_mut(builder, "builder") }?;
    // SAFETY: as above.
    let name = unsafe { ffi::string(name, "name") }?;
    // SAFETY: as above.
    let positions = unsafe { read_positions(positions, n_nodes) }?;
    // SAFETY: as above.
    let triangles = unsafe { read_indices::<3>(triangles, n_triangles, "triangles") }?;
    let material = material()?;
    // SAFETY: as above.
    let out = unsafe { Out::new(out_body, "out_body") }?;
    let mesh = TriMesh {
        positions,
        triangles,
    };
    let id = b.scene.hollow(name, &mesh, material);
    out.write(b.push_body(id));
    Ok(())
}

/// Pin `n` nodes of `body` (body-local indices): they never move.
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call;
/// `nodes` is NULL or points to `n` integers.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_pin(
    builder: *mut ViscBuilder,
    body: u32,
    nodes: *const u32,
    n: usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let b = unsafe { ffi::get_mut(builder, "builder") }?;
        // SAFETY: as above.
        let nodes = unsafe { ffi::slice(nodes, n, "nodes") }?;
        let id = b.check_body(body, "pin")?;
        b.scene.pin(id, nodes);
        Ok(())
    })
}

/// Mark `n` nodes of `body` (body-local indices) kinematic: the caller moves them
/// with `viscera_world_set_kinematic_target` (which takes world node ids:
/// see `viscera_world_body_node`).
///
/// # Safety
/// As `viscera_builder_pin`.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_set_kinematic(
    builder: *mut ViscBuilder,
    body: u32,
    nodes: *const u32,
    n: usize,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let b = unsafe { ffi::get_mut(builder, "builder") }?;
        // SAFETY: as above.
        let nodes = unsafe { ffi::slice(nodes, n, "nodes") }?;
        let id = b.check_body(body, "kinematic")?;
        b.scene.kinematic(id, nodes);
        Ok(())
    })
}

/// A constant external force `force` (N, `x, y, z`) on node `node` (body-local) of
/// `body`; change it later with `viscera_world_set_external_force`.
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call;
/// `force` is NULL or points to 3 floats.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_add_load(
    builder: *mut ViscBuilder,
    body: u32,
    node: u32,
    force: *const f32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let b = unsafe { ffi::get_mut(builder, "builder") }?;
        // SAFETY: as above.
        let f = unsafe { ffi::vec3(force, "force") }?;
        let id = b.check_body(body, "load")?;
        b.scene.load(id, node, f);
        Ok(())
    })
}

/// A plane `normal · x = offset` (`normal` any non-zero length, normalised; `offset`
/// in m) that every dynamic node stays above, with compliance `compliance` (m/N,
/// 0 hard).
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call;
/// `normal` is NULL or points to 3 floats.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_add_plane(
    builder: *mut ViscBuilder,
    normal: *const f32,
    offset: f32,
    compliance: f32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let b = unsafe { ffi::get_mut(builder, "builder") }?;
        // SAFETY: as above.
        let n = unsafe { ffi::vec3(normal, "normal") }?;
        b.scene.plane(n, offset, compliance);
        Ok(())
    })
}

/// Make `body` collide through its outer surface (triangles, and the vertices as
/// spheres of radius `thickness`, m, ≥ 0) with every other colliding body and with
/// the tools.
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_collide_surface(
    builder: *mut ViscBuilder,
    body: u32,
    thickness: f32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract, as documented above.
        let b = unsafe { ffi::get_mut(builder, "builder") }?;
        let id = b.check_body(body, "collide_surface")?;
        b.scene.collide(id, Collision::surface(thickness));
        Ok(())
    })
}

/// Contact compliance (m/N, 0 hard) and Coulomb friction coefficients (static ≥
/// dynamic ≥ 0) shared by every contact of the scene (default: hard, frictionless).
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_set_contact(
    builder: *mut ViscBuilder,
    compliance: f32,
    static_friction: f32,
    dynamic_friction: f32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract, as documented above.
        let b = unsafe { ffi::get_mut(builder, "builder") }?;
        b.scene.contact_params(ContactParams {
            compliance,
            static_friction,
            dynamic_friction,
        });
        Ok(())
    })
}

/// Add a laparoscopic grasper at `pose`: a 5 mm shaft along the tool's +z from the
/// hinge at the tool origin, two 20 mm jaws along −z hinged about the tool's x axis,
/// all made of kinematic spheres that collide with every colliding body. Closing
/// the jaws (`opening` below 0.15 rad) grasps the tissue between them. Writes the
/// tool's index to `*out_tool` (its spheres also form a body, which takes the next
/// body index). Move it with `viscera_world_set_tool_pose`.
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call;
/// `name` is NULL or NUL-terminated; `pose` is NULL or points to a `ViscPose`;
/// `out_tool` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_add_grasper(
    builder: *mut ViscBuilder,
    name: *const c_char,
    pose: *const ViscPose,
    out_tool: *mut u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let b = unsafe { ffi::get_mut(builder, "builder") }?;
        // SAFETY: as above.
        let name = unsafe { ffi::string(name, "name") }?;
        // SAFETY: as above.
        let pose = unsafe { ffi::read(pose, "pose") }?.to_pose("pose")?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out_tool, "out_tool") }?;
        let tool = b.scene.tool(name, &ToolDesc::grasper(), pose);
        b.bodies += 1;
        out.write(tool.0);
        Ok(())
    })
}

/// Replace the solver settings (every field is checked now).
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call;
/// `settings` is NULL or points to a `ViscSettings`.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_set_settings(
    builder: *mut ViscBuilder,
    settings: *const ViscSettings,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let b = unsafe { ffi::get_mut(builder, "builder") }?;
        // SAFETY: as above.
        let s = unsafe { ffi::read(settings, "settings") }?.to_settings()?;
        b.scene.settings(s);
        Ok(())
    })
}

/// Renumber each body's nodes in a spatial order when building (`on` = 1; default
/// 0): faster stepping of large meshes whose node order is scattered. A body keeps
/// its range of world node ids, but its mesh node `k` is no longer world node
/// `first + k`: look it up with `viscera_world_body_node`.
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_renumber_nodes(
    builder: *mut ViscBuilder,
    on: u32,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract, as documented above.
        let b = unsafe { ffi::get_mut(builder, "builder") }?;
        let on = match on {
            0 => false,
            1 => true,
            v => return Err(Error::invalid(format!("on = {v} must be 0 or 1"))),
        };
        b.scene.renumber_nodes(on);
        Ok(())
    })
}

/// Validate and build the scene, and write the new world to `*out` (free it with
/// `viscera_world_free`). The builder is left as it was: it can build again
/// or be freed. On `VISC_BUILD_FAILED` the message names the body (index and name)
/// and the element or node at fault, e.g.
/// `body 0 'box': tet 5 refers to node 99, but the body has 27 nodes`.
///
/// # Safety
/// `builder` is NULL or a live builder used by no other thread during the call;
/// `out` is NULL or points to a writable `ViscWorld*`.
#[no_mangle]
pub unsafe extern "C" fn viscera_builder_build(
    builder: *const ViscBuilder,
    out: *mut *mut ViscWorld,
) -> ViscStatus {
    guard(|| {
        // SAFETY: the caller's contract for each pointer, as documented above.
        let b = unsafe { ffi::get(builder, "builder") }?;
        // SAFETY: as above.
        let out = unsafe { Out::new(out, "out") }?;
        let (world, report) = b
            .scene
            .build()
            .map_err(|e| Error::new(ViscStatus::VISC_BUILD_FAILED, e.to_string()))?;
        out.write(ViscWorld::boxed(WorldSource::Built(world), &report));
        Ok(())
    })
}
