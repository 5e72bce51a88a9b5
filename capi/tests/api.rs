//! Every C function called from Rust, against viscera driven directly: the same
//! scene built both ways must give the same bits, and every misuse a status and a
//! message that names what was wrong.

// The tests call the C functions, which are `unsafe extern "C" fn`s.
#![allow(unsafe_code)]

mod common;

use common::*;
use std::ffi::{c_char, CStr, CString};
use std::ptr::{null, null_mut};

use viscera::geometry::procedural;
use viscera::glam::{Quat, Vec3};
use viscera::scenes::DefaultScene;
use viscera::{
    Collision, ContactParams, Dashpot, Elasticity, Kernels, Material, NodeId, PronyTerm,
    SceneBuilder, Solver, SolverSettings, SpringMapping, Tissue, ToolDesc, ToolId, ToolPose, World,
};
use viscera_capi::*;

/// A builder that frees itself.
struct B(*mut ViscBuilder);

impl B {
    fn new() -> Self {
        let mut b = null_mut();
        // SAFETY: a writable pointer slot.
        ok(unsafe { viscera_builder_new(&mut b) });
        Self(b)
    }

    fn solid(&self, name: &str, mesh: &viscera::geometry::TetMesh, m: &ViscMaterial) -> u32 {
        let name = CString::new(name).unwrap();
        let flat: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
        let tets = mesh.tets.as_flattened();
        let mut body = u32::MAX;
        // SAFETY: the arrays hold the stated counts; the rest are live values.
        ok(unsafe {
            viscera_builder_add_solid(
                self.0,
                name.as_ptr(),
                flat.as_ptr(),
                mesh.positions.len(),
                tets.as_ptr(),
                mesh.tets.len(),
                m,
                &mut body,
            )
        });
        body
    }

    fn build(&self) -> Result<W, (ViscStatus, String)> {
        let mut w = null_mut();
        // SAFETY: a live builder and a writable slot.
        let s = unsafe { viscera_builder_build(self.0, &mut w) };
        if s == ViscStatus::VISC_OK {
            Ok(W(w))
        } else {
            assert!(w.is_null(), "no world on failure");
            Err((s, last_error()))
        }
    }
}

impl Drop for B {
    fn drop(&mut self) {
        // SAFETY: built by `viscera_builder_new`, freed once.
        unsafe { viscera_builder_free(self.0) };
    }
}

/// A world that frees itself.
struct W(*mut ViscWorld);

impl W {
    fn step(&self, n: u32) {
        // SAFETY: a live world.
        ok(unsafe { viscera_world_step_n(self.0, n) });
    }

    fn view(&self) -> &[f32] {
        let (mut p, mut n) = (null(), 0);
        // SAFETY: a live world, writable slots.
        ok(unsafe { viscera_world_positions(self.0, &mut p, &mut n) });
        // SAFETY: the library hands out `n` floats that live until the next change,
        // and `&self` keeps this test from changing the world meanwhile.
        unsafe { std::slice::from_raw_parts(p, n) }
    }

    fn velocities(&self) -> Vec<f32> {
        let (mut p, mut n) = (null(), 0);
        // SAFETY: as in `view`.
        ok(unsafe { viscera_world_velocities(self.0, &mut p, &mut n) });
        // SAFETY: as in `view`.
        let view = unsafe { std::slice::from_raw_parts(p, n) }.to_vec();
        let mut copy = vec![f32::NAN; n];
        // SAFETY: `copy` holds `n` floats.
        ok(unsafe { viscera_world_copy_velocities(self.0, copy.as_mut_ptr(), n) });
        assert_eq!(bits(&view), bits(&copy));
        view
    }

    fn tool_force(&self, tool: u32) -> ([f32; 3], [f32; 3]) {
        let (mut f, mut t) = ([f32::NAN; 3], [f32::NAN; 3]);
        // SAFETY: 3 writable floats each.
        ok(unsafe { viscera_world_tool_force(self.0, tool, f.as_mut_ptr(), t.as_mut_ptr()) });
        (f, t)
    }
}

impl Drop for W {
    fn drop(&mut self) {
        // SAFETY: made by the library, freed once.
        unsafe { viscera_world_free(self.0) };
    }
}

fn flat(v: &[Vec3]) -> Vec<f32> {
    v.iter().flat_map(|p| p.to_array()).collect()
}

fn cstr(p: *const c_char) -> String {
    // SAFETY: the library's strings are NUL-terminated and live long enough here.
    unsafe { CStr::from_ptr(p) }.to_str().unwrap().to_owned()
}

#[track_caller]
fn fails(status: ViscStatus, want: ViscStatus, message: &str) {
    assert_eq!(status, want, "{}", last_error());
    assert!(
        last_error().contains(message),
        "message '{}' lacks '{message}'",
        last_error()
    );
}

/// The beam of drive.c built directly.
fn direct_beam(material: &Material) -> World {
    let mut s = SceneBuilder::new();
    let b = s.solid("beam", &beam_mesh(), material);
    s.pin(b, &pinned());
    s.build().unwrap().0
}

#[test]
fn version_strings() {
    assert_eq!(cstr(viscera_version()), env!("CARGO_PKG_VERSION"));
    assert_eq!(viscera_abi_version(), VISCERA_ABI_VERSION);
}

#[test]
fn defaults_and_presets_mirror_viscera() {
    let mut m = ViscMaterial::default();
    // SAFETY: a writable struct.
    ok(unsafe { viscera_material_default(&mut m) });
    assert_eq!(m.density, 1000.0);
    assert_eq!(m.k2, 10.0);
    assert_eq!(m.has_volume_compliance, 1);
    assert_eq!(m.volume_compliance, 1.0 / 20.0e3);
    let cal = preset("liver_calibrated");
    assert_eq!(cal.k2, Material::liver_calibrated().k2);
    assert_eq!(cal.b1, 39.312_76);
    assert_eq!(preset("gallbladder").thickness, 0.0015);
    let mut s = ViscSettings::default();
    // SAFETY: a writable struct.
    ok(unsafe { viscera_settings_default(&mut s) });
    assert_eq!(s.frame_dt, 1.0 / 60.0);
    assert_eq!((s.substeps, s.iterations), (8, 4));
    assert_eq!(s.gravity, [0.0, 0.0, -9.81]);
    assert_eq!(
        [s.dashpot, s.kernels, s.spring_mode, s.solver],
        [
            VISC_DASHPOT_AUTO,
            VISC_KERNELS_SIMD,
            VISC_SPRING_MODE_EXPLICIT,
            VISC_SOLVER_GAUSS_SEIDEL
        ]
    );
    let mut p = ViscPose::default();
    // SAFETY: a writable struct.
    ok(unsafe { viscera_pose_default(&mut p) });
    assert_eq!(p.position, [0.0; 3]);
    assert_eq!(p.rotation, [0.0, 0.0, 0.0, 1.0]);
    assert_eq!(p.opening, 0.6);
    let name = CString::new("kidney").unwrap();
    // SAFETY: a NUL-terminated name, a writable struct.
    let s = unsafe { viscera_material_preset(name.as_ptr(), &mut m) };
    fails(
        s,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "unknown material preset 'kidney'; known: soft_tissue, liver, gallbladder",
    );
}

#[test]
fn beam_matches_viscera_bit_for_bit() {
    let b = B::new();
    let body = b.solid("beam", &beam_mesh(), &preset("liver"));
    assert_eq!(body, 0);
    let pins = pinned();
    // SAFETY: 4 node indices.
    ok(unsafe { viscera_builder_pin(b.0, body, pins.as_ptr(), 4) });
    let w = b.build().unwrap();
    drop(b); // the world outlives its builder
    let mut direct = direct_beam(&Material::liver());
    assert_eq!(bits(w.view()), bits(direct.nodes().positions_flat()));
    for _ in 0..3 {
        w.step(10);
        for _ in 0..10 {
            direct.step();
        }
        assert_eq!(bits(w.view()), bits(direct.nodes().positions_flat()));
        assert_eq!(bits(&positions(w.0)), bits(direct.nodes().positions_flat()));
        assert_eq!(
            bits(&w.velocities()),
            bits(direct.nodes().velocities_flat())
        );
    }
    let (mut t, mut e) = (0.0, 0.0);
    // SAFETY: a live world, writable values.
    ok(unsafe { viscera_world_time(w.0, &mut t) });
    // SAFETY: as above.
    ok(unsafe { viscera_world_kinetic_energy(w.0, &mut e) });
    assert_eq!(t, direct.time());
    assert_eq!(e, direct.kinetic_energy());
    let mut r = 0.0;
    // SAFETY: as above.
    ok(unsafe { viscera_world_volume_ratio(w.0, 0, &mut r) });
    assert_eq!(r, direct.volume_ratio(0));
    // SAFETY: as above.
    let s = unsafe { viscera_world_volume_ratio(w.0, 1, &mut r) };
    fails(
        s,
        ViscStatus::VISC_OUT_OF_RANGE,
        "body 1 does not exist (the world has 1 bodies)",
    );
}

#[test]
fn the_surface_view_is_the_bodys_surface() {
    let b = B::new();
    b.solid("beam", &beam_mesh(), &preset("liver"));
    let w = b.build().unwrap();
    let direct = direct_beam(&Material::liver());
    let (mut p, mut n) = (null(), 0);
    // SAFETY: a live world, writable slots.
    ok(unsafe { viscera_world_body_surface(w.0, 0, &mut p, &mut n) });
    // SAFETY: `n` integers valid while the world lives.
    let tris = unsafe { std::slice::from_raw_parts(p, n) };
    assert_eq!(tris, direct.bodies()[0].surface.as_flattened());
    // A 5 x 1 x 1 box has 2 (5 + 5 + 1) unit squares on its surface, 2 triangles each.
    assert_eq!(n, 3 * 2 * 2 * (5 + 5 + 1));
}

#[test]
fn hollow_plane_load_contact_and_settings_match_viscera() {
    let sphere = procedural::icosphere(Vec3::new(0.0, 0.0, 0.03), 0.02, 2);
    let block = procedural::box_tets(
        Vec3::new(-0.03, -0.03, -0.01),
        Vec3::new(0.06, 0.06, 0.01),
        [4, 4, 1],
    );
    let settings = SolverSettings {
        substeps: 5,
        iterations: 3,
        gravity: Vec3::new(0.5, 0.0, -9.0),
        dashpot: Dashpot::Implicit,
        kernels: Kernels::Scalar,
        solver: Solver::Jacobi,
        ..SolverSettings::default()
    };
    let contact = ContactParams {
        compliance: 1e-6,
        static_friction: 0.5,
        dynamic_friction: 0.4,
    };
    let gall = Material::gallbladder();
    let soft = Material::soft_tissue();

    // Directly.
    let mut s = SceneBuilder::new();
    let g = s.hollow("sac", &sphere, &gall);
    let k = s.solid("block", &block, &soft);
    s.load(g, 3, Vec3::new(0.0, 0.01, 0.0));
    s.pin_where(k, |p| p.z < -0.0099);
    s.plane(Vec3::new(0.0, 0.0, 2.0), -0.005, 0.0);
    s.collide(g, Collision::surface(0.001));
    s.collide(k, Collision::surface(0.001));
    s.contact_params(contact);
    s.settings(settings);
    let (mut direct, _) = s.build().unwrap();

    // Through the C API.
    let b = B::new();
    let name = CString::new("sac").unwrap();
    let pos = flat(&sphere.positions);
    let tris = sphere.triangles.as_flattened();
    let gm = ViscMaterial::from(&gall);
    let mut gb = 9;
    // SAFETY: arrays of the stated counts, live values.
    ok(unsafe {
        viscera_builder_add_hollow(
            b.0,
            name.as_ptr(),
            pos.as_ptr(),
            sphere.positions.len(),
            tris.as_ptr(),
            sphere.triangles.len(),
            &gm,
            &mut gb,
        )
    });
    let kb = b.solid("block", &block, &ViscMaterial::from(&soft));
    assert_eq!((gb, kb), (0, 1));
    let bottom: Vec<u32> = (0..block.positions.len() as u32)
        .filter(|&i| block.positions[i as usize].z < -0.0099)
        .collect();
    // SAFETY: every pointer below points to what its count says.
    unsafe {
        ok(viscera_builder_add_load(
            b.0,
            gb,
            3,
            [0.0, 0.01, 0.0].as_ptr(),
        ));
        ok(viscera_builder_pin(b.0, kb, bottom.as_ptr(), bottom.len()));
        ok(viscera_builder_add_plane(
            b.0,
            [0.0, 0.0, 2.0].as_ptr(),
            -0.005,
            0.0,
        ));
        ok(viscera_builder_collide_surface(b.0, gb, 0.001));
        ok(viscera_builder_collide_surface(b.0, kb, 0.001));
        ok(viscera_builder_set_contact(b.0, 1e-6, 0.5, 0.4));
        ok(viscera_builder_set_settings(
            b.0,
            &ViscSettings::from(&settings),
        ));
    }
    let w = b.build().unwrap();
    let mut got = ViscSettings::default();
    // SAFETY: a live world, a writable struct.
    ok(unsafe { viscera_world_settings(w.0, &mut got) });
    assert_eq!(got, ViscSettings::from(&settings));
    for _ in 0..4 {
        w.step(5);
        for _ in 0..5 {
            direct.step();
        }
        assert_eq!(bits(w.view()), bits(direct.nodes().positions_flat()));
    }
    let mut r = 0.0;
    // SAFETY: a live world, a writable value.
    ok(unsafe { viscera_world_volume_ratio(w.0, 0, &mut r) });
    assert_eq!(r, direct.volume_ratio(0));
    assert!((r - 1.0).abs() < 0.05, "the sac keeps its volume: {r}");
}

#[test]
fn kinematic_nodes_follow_their_targets() {
    let mesh = beam_mesh();
    let b = B::new();
    let body = b.solid("beam", &mesh, &preset("liver"));
    let pins = pinned();
    let tip: Vec<u32> = (0..4).map(|p| node_index(NX, p & 1, p >> 1)).collect();
    // SAFETY: arrays of 4 node indices.
    unsafe {
        ok(viscera_builder_pin(b.0, body, pins.as_ptr(), 4));
        ok(viscera_builder_set_kinematic(b.0, body, tip.as_ptr(), 4));
    }
    let w = b.build().unwrap();
    let lift = Vec3::new(0.0, 0.0, 0.01);
    for &local in &tip {
        let mut node = u32::MAX;
        // SAFETY: a live world, a writable id.
        ok(unsafe { viscera_world_body_node(w.0, body, local, &mut node) });
        assert_eq!(node, local, "no renumbering: world id = local id");
        let target = (mesh.positions[local as usize] + lift).to_array();
        // SAFETY: 3 floats.
        ok(unsafe { viscera_world_set_kinematic_target(w.0, node, target.as_ptr()) });
    }
    w.step(1);
    let p = w.view();
    for &n in &tip {
        let want = mesh.positions[n as usize] + lift;
        let got = Vec3::from_slice(&p[3 * n as usize..]);
        assert!(got.distance(want) < 1e-7, "node {n}: {got} vs {want}");
    }
    // Unknown, non-kinematic and non-finite.
    // SAFETY: 3 floats each.
    unsafe {
        let s = viscera_world_set_kinematic_target(w.0, 24, [0.0; 3].as_ptr());
        fails(
            s,
            ViscStatus::VISC_OUT_OF_RANGE,
            "node 24 does not exist (the world has 24 nodes)",
        );
        let s = viscera_world_set_kinematic_target(w.0, 1, [0.0; 3].as_ptr());
        fails(s, ViscStatus::VISC_WRONG_STATE, "node 1 is not kinematic");
        let s = viscera_world_set_kinematic_target(w.0, tip[0], [f32::NAN, 0.0, 0.0].as_ptr());
        fails(
            s,
            ViscStatus::VISC_INVALID_ARGUMENT,
            "target = (NaN, 0, 0) is not finite",
        );
    }
}

#[test]
fn renumbered_nodes_are_found_by_their_mesh_index() {
    // A mesh whose node order is scattered, so that the spatial renumbering moves
    // nodes: the box's nodes reversed.
    let mut mesh = procedural::box_tets(Vec3::ZERO, Vec3::new(0.06, 0.02, 0.02), [6, 2, 2]);
    let n = mesh.positions.len() as u32;
    mesh.positions.reverse();
    for t in &mut mesh.tets {
        *t = t.map(|i| n - 1 - i);
    }
    let b = B::new();
    let body = b.solid("box", &mesh, &preset("soft_tissue"));
    // SAFETY: a live builder.
    ok(unsafe { viscera_builder_renumber_nodes(b.0, 1) });
    // SAFETY: as above.
    let s = unsafe { viscera_builder_renumber_nodes(b.0, 2) };
    fails(
        s,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "on = 2 must be 0 or 1",
    );
    let w = b.build().unwrap();
    let mut s = SceneBuilder::new();
    let d = s.solid("box", &mesh, &Material::soft_tissue());
    s.renumber_nodes(true);
    let direct = s.build().unwrap().0;
    let p = w.view();
    let mut moved = 0;
    for local in 0..n {
        let mut node = u32::MAX;
        // SAFETY: a live world, a writable id.
        ok(unsafe { viscera_world_body_node(w.0, body, local, &mut node) });
        assert_eq!(
            NodeId(node),
            direct.bodies()[d.0 as usize].node(local).unwrap()
        );
        // Before any step, a node sits at its mesh position.
        assert_eq!(
            Vec3::from_slice(&p[3 * node as usize..]),
            mesh.positions[local as usize]
        );
        moved += usize::from(node != local);
    }
    assert!(moved > 0, "the renumbering moved nodes");
    let mut node = 0;
    // SAFETY: a live world, a writable id.
    let s = unsafe { viscera_world_body_node(w.0, body, n, &mut node) };
    fails(
        s,
        ViscStatus::VISC_OUT_OF_RANGE,
        &format!("body 0 'box' has no node {n} (it has {n})"),
    );
}

#[test]
fn a_grasper_in_a_built_scene() {
    let mesh = beam_mesh();
    let b = B::new();
    let body = b.solid("beam", &mesh, &preset("liver"));
    // Held at both ends: a bridge.
    let ends: Vec<u32> = pinned()
        .into_iter()
        .chain((0..4).map(|p| node_index(NX, p & 1, p >> 1)))
        .collect();
    // SAFETY: 8 node indices.
    ok(unsafe { viscera_builder_pin(b.0, body, ends.as_ptr(), 8) });
    // SAFETY: a live builder.
    ok(unsafe { viscera_builder_collide_surface(b.0, body, 0.001) });
    // Without gravity, so that the soft bridge stays straight under the jaws.
    let still = SolverSettings {
        gravity: Vec3::ZERO,
        ..SolverSettings::default()
    };
    // SAFETY: a live builder, a struct.
    ok(unsafe { viscera_builder_set_settings(b.0, &ViscSettings::from(&still)) });
    // Above the beam's middle, pointing down (jaws toward −z in the world).
    let start = ToolPose {
        position: Vec3::new(0.05, 0.01, 0.06),
        rotation: Quat::IDENTITY,
        opening: 0.6,
    };
    let name = CString::new("grasper").unwrap();
    let mut tool = u32::MAX;
    // SAFETY: a live builder, a name, a pose, a writable id.
    ok(unsafe {
        viscera_builder_add_grasper(b.0, name.as_ptr(), &ViscPose::from(&start), &mut tool)
    });
    assert_eq!(tool, 0);
    let w = b.build().unwrap();
    let (mut tools, mut bodies) = (0, 0);
    // SAFETY: a live world, writable counts.
    unsafe {
        ok(viscera_world_tool_count(w.0, &mut tools));
        ok(viscera_world_body_count(w.0, &mut bodies));
    }
    assert_eq!((tools, bodies), (1, 2), "the grasper is a tool and a body");
    let (mut first, mut count) = (0, 0);
    // SAFETY: a live world, writable values.
    ok(unsafe { viscera_world_body_nodes(w.0, 1, &mut first, &mut count) });
    assert_eq!(
        (first, count),
        (24, ToolDesc::grasper().spheres.len() as u32)
    );

    // The same scene directly.
    let mut s = SceneBuilder::new();
    let d = s.solid("beam", &mesh, &Material::liver());
    s.pin(d, &ends);
    s.collide(d, Collision::surface(0.001));
    s.settings(still);
    let t = s.tool("grasper", &ToolDesc::grasper(), start);
    let mut direct = s.build().unwrap().0;

    // The jaws' tips start 19 mm above the beam's top: lower them 24 mm over 20
    // frames, pressing into it.
    for k in 1..=20 {
        let pose = ToolPose {
            position: start.position - Vec3::new(0.0, 0.0, 0.0012 * k as f32),
            ..start
        };
        // SAFETY: a live world, a pose.
        ok(unsafe { viscera_world_set_tool_pose(w.0, tool, &ViscPose::from(&pose)) });
        direct.set_tool_pose(t, pose).unwrap();
        w.step(1);
        direct.step();
    }
    let mut got = ViscPose::default();
    // SAFETY: a live world, a writable pose.
    ok(unsafe { viscera_world_tool_pose(w.0, tool, &mut got) });
    assert_eq!(got, ViscPose::from(&direct.tools()[0].pose));
    assert_eq!(bits(w.view()), bits(direct.nodes().positions_flat()));
    let (f, tq) = w.tool_force(tool);
    let (df, dt) = direct.tool_wrench(ToolId(0));
    assert_eq!(bits(&f), bits(&df.to_array()));
    assert_eq!(bits(&tq), bits(&dt.to_array()));
    assert!(
        f[2] > 0.0 && f[2] > 10.0 * f[0].abs().max(f[1].abs()),
        "the beam pushes the jaws back up: {f:?}"
    );
    let mut grasping = 9;
    // SAFETY: a live world, a writable flag.
    ok(unsafe { viscera_world_tool_grasping(w.0, tool, &mut grasping) });
    assert_eq!(grasping, 0, "open jaws hold nothing");

    // A pose that is not a unit quaternion, and an unknown tool.
    let mut bad = ViscPose::from(&start);
    bad.rotation = [0.0, 0.0, 0.0, 0.5];
    // SAFETY: a live world, a pose.
    let s = unsafe { viscera_world_set_tool_pose(w.0, tool, &bad) };
    fails(
        s,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "pose: rotation [0.0, 0.0, 0.0, 0.5] is not a unit quaternion (length 0.5)",
    );
    // SAFETY: as above.
    let s = unsafe { viscera_world_set_tool_pose(w.0, 1, &ViscPose::from(&start)) };
    fails(
        s,
        ViscStatus::VISC_OUT_OF_RANGE,
        "tool 1 does not exist (the world has 1 tools)",
    );
    // A tool's body has no surface.
    let (mut p, mut n) = (null(), 7);
    // SAFETY: a live world, writable slots.
    ok(unsafe { viscera_world_body_surface(w.0, 1, &mut p, &mut n) });
    assert_eq!(n, 0);
}

#[test]
fn the_default_scene_matches_viscera() {
    let mut w = null_mut();
    // SAFETY: a writable slot.
    ok(unsafe { viscera_world_default_scene(&mut w) });
    let w = W(w);
    let mut direct = DefaultScene::new();
    let mut warnings = 0;
    // SAFETY: a live world, a writable count.
    ok(unsafe { viscera_world_warning_count(w.0, &mut warnings) });
    assert_eq!(warnings, direct.report.warnings.len());
    for k in 0..warnings {
        let mut line = null();
        // SAFETY: a live world, a writable slot.
        ok(unsafe { viscera_world_warning(w.0, k, &mut line) });
        assert_eq!(cstr(line), direct.report.warnings[k]);
    }
    for frame in 1..=110 {
        let t = f64::from(frame) / 60.0;
        let mut pose = ViscPose::default();
        // SAFETY: a live world, a writable pose.
        ok(unsafe { viscera_world_scripted_pose(w.0, t, &mut pose) });
        let want = DefaultScene::pose_at(t, direct.fundus, direct.body_point);
        assert_eq!(pose, ViscPose::from(&want));
        // SAFETY: a live world, a pose.
        ok(unsafe { viscera_world_set_tool_pose(w.0, 0, &pose) });
        w.step(1);
        direct.drive(t);
        direct.world.step();
    }
    assert_eq!(bits(w.view()), bits(direct.world.nodes().positions_flat()));
    assert_eq!(
        bits(&w.velocities()),
        bits(direct.world.nodes().velocities_flat())
    );
    let (f, t) = w.tool_force(0);
    let (df, dt) = direct.world.tool_wrench(direct.tool);
    assert_eq!(bits(&f), bits(&df.to_array()));
    assert_eq!(bits(&t), bits(&dt.to_array()));
    let (mut grasping, mut faults) = (9, 9);
    // SAFETY: a live world, writable values.
    unsafe {
        ok(viscera_world_tool_grasping(w.0, 0, &mut grasping));
        ok(viscera_world_fault_count(w.0, &mut faults));
    }
    assert_eq!(grasping, u32::from(direct.world.tools()[0].grasping));
    assert_eq!(grasping, 1, "the script grasps the fundus at 1.7 s");
    assert_eq!(faults, 0);
}

#[test]
fn scripted_poses_need_the_default_scene() {
    let b = B::new();
    b.solid("beam", &beam_mesh(), &preset("liver"));
    let w = b.build().unwrap();
    let mut pose = ViscPose::default();
    // SAFETY: a live world, a writable pose.
    let s = unsafe { viscera_world_scripted_pose(w.0, 1.0, &mut pose) };
    fails(s, ViscStatus::VISC_WRONG_STATE, "not the default scene");
}

#[test]
fn faults_are_contained_and_counted_as_viscera_counts_them() {
    let b = B::new();
    b.solid("beam", &beam_mesh(), &preset("liver"));
    let pins = pinned();
    // SAFETY: 4 node indices.
    ok(unsafe { viscera_builder_pin(b.0, 0, pins.as_ptr(), 4) });
    let w = b.build().unwrap();
    let mut direct = direct_beam(&Material::liver());
    let huge = [0.0, 0.0, 1e30_f32];
    // SAFETY: 3 floats.
    ok(unsafe { viscera_world_set_external_force(w.0, 23, huge.as_ptr()) });
    direct
        .set_external_force(NodeId(23), Vec3::from_array(huge))
        .unwrap();
    w.step(3);
    for _ in 0..3 {
        direct.step();
    }
    let mut faults = 0;
    // SAFETY: a live world, a writable count.
    ok(unsafe { viscera_world_fault_count(w.0, &mut faults) });
    assert_eq!(faults, direct.fault_count());
    assert_eq!(faults, 3, "one contained fault per frame");
    assert!(w.view().iter().all(|x| x.is_finite()));
    // SAFETY: 3 floats.
    let s = unsafe { viscera_world_set_external_force(w.0, 99, huge.as_ptr()) };
    fails(s, ViscStatus::VISC_OUT_OF_RANGE, "node 99 does not exist");
}

#[test]
fn positions_can_be_set_and_settings_changed() {
    let mesh = beam_mesh();
    let b = B::new();
    b.solid("beam", &mesh, &preset("liver"));
    let w = b.build().unwrap();
    w.step(5);
    let moved: Vec<f32> = flat(&mesh.positions).iter().map(|x| x + 0.01).collect();
    // SAFETY: `moved` holds 72 floats.
    ok(unsafe { viscera_world_set_positions(w.0, moved.as_ptr(), moved.len()) });
    assert_eq!(bits(w.view()), bits(&moved));
    assert!(w.velocities().iter().all(|&v| v == 0.0));
    // The world's own view as the source: a freeze in place.
    w.step(2);
    let (mut p, mut n) = (null(), 0);
    // SAFETY: a live world, writable slots.
    ok(unsafe { viscera_world_positions(w.0, &mut p, &mut n) });
    let here = w.view().to_vec();
    // SAFETY: `p` holds `n` floats; the library copies them before changing the world.
    ok(unsafe { viscera_world_set_positions(w.0, p, n) });
    assert_eq!(bits(w.view()), bits(&here));
    assert!(w.velocities().iter().all(|&v| v == 0.0));
    // SAFETY: as above.
    ok(unsafe { viscera_world_set_positions(w.0, moved.as_ptr(), moved.len()) });
    // SAFETY: 71 of the 72 floats.
    let s = unsafe { viscera_world_set_positions(w.0, moved.as_ptr(), 71) };
    fails(
        s,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "len = 71 floats, but 24 nodes need 72",
    );

    let mut s = ViscSettings::from(&SolverSettings::default());
    s.gravity = [0.0, 0.0, 0.0];
    // SAFETY: a live world, a struct.
    ok(unsafe { viscera_world_set_settings(w.0, &s) });
    w.step(10);
    // Without gravity and at rest (translated as a whole), nothing moves but for
    // rounding: the rest lengths were taken at the old place.
    for (a, b) in w.view().iter().zip(&moved) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    s.frame_dt = -1.0;
    // SAFETY: as above.
    let st = unsafe { viscera_world_set_settings(w.0, &s) };
    fails(st, ViscStatus::VISC_INVALID_ARGUMENT, "`frame_dt` = -1");
    let mut got = ViscSettings::default();
    // SAFETY: a writable struct.
    ok(unsafe { viscera_world_settings(w.0, &mut got) });
    assert_eq!(got.frame_dt, 1.0 / 60.0, "the old settings are kept");
    s.frame_dt = 0.01;
    s.kernels = 2;
    // SAFETY: as above.
    let st = unsafe { viscera_world_set_settings(w.0, &s) };
    fails(
        st,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "settings.kernels = 2 is not one of 0 (SCALAR), 1 (SIMD)",
    );
}

#[test]
fn build_errors_name_the_element() {
    let base = beam_mesh();
    let m = preset("liver");
    let try_build = |mesh: &viscera::geometry::TetMesh, m: &ViscMaterial| {
        let b = B::new();
        b.solid("beam", mesh, m);
        b.build().map(|_| ()).unwrap_err()
    };
    let mut mesh = base.clone();
    mesh.tets[3][2] = 99;
    assert_eq!(
        try_build(&mesh, &m),
        (
            ViscStatus::VISC_BUILD_FAILED,
            "body 0 'beam': tet 3 refers to node 99, but the body has 24 nodes".to_owned()
        )
    );
    let mut mesh = base.clone();
    mesh.tets[7][1] = mesh.tets[7][0];
    assert_eq!(
        try_build(&mesh, &m).1,
        format!(
            "body 0 'beam': tet 7 lists node {} more than once",
            mesh.tets[7][0]
        )
    );
    let mut bad = m;
    bad.density = -1.0;
    assert_eq!(
        try_build(&base, &bad).1,
        "body 0 'beam': material field `density` = -1 must be finite and > 0"
    );
    let mut mesh = base.clone();
    mesh.positions[5].y = f32::INFINITY;
    assert_eq!(
        try_build(&mesh, &m).1,
        "body 0 'beam': node 5 has a non-finite position"
    );
    let mut flags = m;
    flags.springs = 3;
    let b = B::new();
    let name = CString::new("beam").unwrap();
    let pos = flat(&base.positions);
    let mut body = 0;
    // SAFETY: arrays of the stated counts.
    let s = unsafe {
        viscera_builder_add_solid(
            b.0,
            name.as_ptr(),
            pos.as_ptr(),
            24,
            base.tets.as_flattened().as_ptr(),
            base.tets.len(),
            &flags,
            &mut body,
        )
    };
    fails(
        s,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "material.springs = 3 must be 0 or 1",
    );

    // A pin of a node that does not exist, and of a body that does not.
    let b = B::new();
    b.solid("beam", &base, &m);
    // SAFETY: one node index.
    ok(unsafe { viscera_builder_pin(b.0, 0, [50].as_ptr(), 1) });
    assert_eq!(
        b.build().map(|_| ()).unwrap_err().1,
        "body 0 'beam': pin names node 50, but the body has 24 nodes"
    );
    // SAFETY: as above.
    let s = unsafe { viscera_builder_pin(b.0, 1, [0].as_ptr(), 1) };
    fails(
        s,
        ViscStatus::VISC_OUT_OF_RANGE,
        "pin: body 1 does not exist (the builder has 1 bodies)",
    );
    // An empty scene builds (nothing to step), an empty body does not.
    let e = B::new();
    assert!(e.build().is_ok());
    // SAFETY: zero-length arrays may be NULL.
    let s = unsafe {
        viscera_builder_add_solid(e.0, name.as_ptr(), null(), 0, null(), 0, &m, &mut body)
    };
    ok(s);
    assert_eq!(
        e.build().map(|_| ()).unwrap_err(),
        (
            ViscStatus::VISC_BUILD_FAILED,
            "body 0 'beam': it has no nodes".to_owned()
        )
    );
}

#[test]
fn turned_tets_are_noted() {
    let mut mesh = beam_mesh();
    mesh.tets[0].swap(0, 1);
    mesh.tets[4].swap(2, 3);
    let b = B::new();
    b.solid("beam", &mesh, &preset("liver"));
    let w = b.build().unwrap();
    let mut n = 0;
    // SAFETY: a live world, a writable count.
    ok(unsafe { viscera_world_warning_count(w.0, &mut n) });
    assert_eq!(n, 1);
    let mut line = null();
    // SAFETY: a live world, a writable slot.
    ok(unsafe { viscera_world_warning(w.0, 0, &mut line) });
    assert_eq!(
        cstr(line),
        "body 0: 2 tets were given with negative orientation and turned"
    );
    // SAFETY: as above.
    let s = unsafe { viscera_world_warning(w.0, 1, &mut line) };
    fails(
        s,
        ViscStatus::VISC_OUT_OF_RANGE,
        "warning 1 does not exist (the world has 1)",
    );
}

/// Check a call that was given a NULL pointer, right after it returned.
#[track_caller]
fn null_error(status: ViscStatus, message: &str) {
    fails(status, ViscStatus::VISC_NULL_POINTER, message);
}

#[test]
fn null_pointers_are_named() {
    let b = B::new();
    let body = b.solid("beam", &beam_mesh(), &preset("liver"));
    let w = B::new().build().unwrap();
    let m = preset("liver");
    let name = CString::new("x").unwrap();
    let n = name.as_ptr();
    let (mut u, mut z, mut d, mut p) = (0_u32, 0_usize, 0.0_f64, null());
    let mut f3 = [0.0_f32; 3];
    let f = f3.as_mut_ptr();
    // SAFETY: every pointer is NULL or valid for what the function reads or writes;
    // each status is checked before the next call replaces the message.
    unsafe {
        null_error(viscera_builder_new(null_mut()), "out is NULL");
        null_error(viscera_material_default(null_mut()), "out is NULL");
        null_error(viscera_material_preset(null(), null_mut()), "name is NULL");
        null_error(viscera_settings_default(null_mut()), "out is NULL");
        null_error(viscera_pose_default(null_mut()), "out is NULL");
        null_error(
            viscera_builder_add_solid(null_mut(), n, null(), 0, null(), 0, &m, &mut u),
            "builder is NULL",
        );
        null_error(
            viscera_builder_add_solid(b.0, null(), null(), 0, null(), 0, &m, &mut u),
            "name is NULL",
        );
        null_error(
            viscera_builder_add_solid(b.0, n, null(), 2, null(), 0, &m, &mut u),
            "positions is NULL",
        );
        null_error(
            viscera_builder_add_solid(b.0, n, null(), 0, null(), 1, &m, &mut u),
            "tets is NULL",
        );
        null_error(
            viscera_builder_add_solid(b.0, n, null(), 0, null(), 0, null(), &mut u),
            "material is NULL",
        );
        null_error(
            viscera_builder_add_solid(b.0, n, null(), 0, null(), 0, &m, null_mut()),
            "out_body is NULL",
        );
        null_error(
            viscera_builder_add_hollow(b.0, n, null(), 0, null(), 1, &m, &mut u),
            "triangles is NULL",
        );
        null_error(viscera_builder_pin(b.0, body, null(), 1), "nodes is NULL");
        null_error(
            viscera_builder_set_kinematic(b.0, body, null(), 1),
            "nodes is NULL",
        );
        null_error(
            viscera_builder_add_load(b.0, body, 0, null()),
            "force is NULL",
        );
        null_error(
            viscera_builder_add_plane(b.0, null(), 0.0, 0.0),
            "normal is NULL",
        );
        null_error(
            viscera_builder_collide_surface(null_mut(), 0, 0.0),
            "builder is NULL",
        );
        null_error(
            viscera_builder_set_contact(null_mut(), 0.0, 0.0, 0.0),
            "builder is NULL",
        );
        null_error(
            viscera_builder_add_grasper(b.0, n, null(), &mut u),
            "pose is NULL",
        );
        null_error(
            viscera_builder_add_grasper(b.0, null(), null(), &mut u),
            "name is NULL",
        );
        null_error(
            viscera_builder_set_settings(b.0, null()),
            "settings is NULL",
        );
        null_error(
            viscera_builder_renumber_nodes(null_mut(), 0),
            "builder is NULL",
        );
        null_error(viscera_builder_build(null(), null_mut()), "builder is NULL");
        null_error(viscera_builder_build(b.0, null_mut()), "out is NULL");
        null_error(viscera_world_default_scene(null_mut()), "out is NULL");
        null_error(
            viscera_world_scripted_pose(w.0, 0.0, null_mut()),
            "out is NULL",
        );
        null_error(viscera_world_step(null_mut()), "world is NULL");
        null_error(viscera_world_step_n(null_mut(), 1), "world is NULL");
        null_error(viscera_world_node_count(null(), &mut z), "world is NULL");
        null_error(viscera_world_node_count(w.0, null_mut()), "out is NULL");
        null_error(
            viscera_world_positions(w.0, null_mut(), &mut z),
            "out_ptr is NULL",
        );
        null_error(
            viscera_world_positions(w.0, &mut p, null_mut()),
            "out_len is NULL",
        );
        null_error(
            viscera_world_copy_positions(w.0, null_mut(), 3),
            "dst is NULL",
        );
        null_error(
            viscera_world_velocities(w.0, null_mut(), &mut z),
            "out_ptr is NULL",
        );
        null_error(
            viscera_world_copy_velocities(w.0, null_mut(), 3),
            "dst is NULL",
        );
        null_error(viscera_world_set_positions(w.0, null(), 3), "src is NULL");
        null_error(viscera_world_body_count(w.0, null_mut()), "out is NULL");
        null_error(
            viscera_world_body_nodes(w.0, 0, null_mut(), &mut u),
            "out_first is NULL",
        );
        null_error(
            viscera_world_body_nodes(w.0, 0, &mut u, null_mut()),
            "out_count is NULL",
        );
        null_error(
            viscera_world_body_node(w.0, 0, 0, null_mut()),
            "out_node is NULL",
        );
        null_error(
            viscera_world_body_surface(w.0, 0, null_mut(), &mut z),
            "out_ptr is NULL",
        );
        null_error(
            viscera_world_volume_ratio(w.0, 0, null_mut()),
            "out is NULL",
        );
        null_error(viscera_world_tool_count(w.0, null_mut()), "out is NULL");
        null_error(viscera_world_set_tool_pose(w.0, 0, null()), "pose is NULL");
        null_error(viscera_world_tool_pose(w.0, 0, null_mut()), "out is NULL");
        null_error(
            viscera_world_tool_force(w.0, 0, null_mut(), f),
            "force is NULL",
        );
        null_error(
            viscera_world_tool_force(w.0, 0, f, null_mut()),
            "torque is NULL",
        );
        null_error(
            viscera_world_tool_grasping(w.0, 0, null_mut()),
            "out is NULL",
        );
        null_error(
            viscera_world_set_kinematic_target(w.0, 0, null()),
            "target is NULL",
        );
        null_error(
            viscera_world_set_external_force(w.0, 0, null()),
            "force is NULL",
        );
        null_error(viscera_world_fault_count(w.0, null_mut()), "out is NULL");
        null_error(viscera_world_time(w.0, null_mut()), "out is NULL");
        null_error(viscera_world_time(null(), &mut d), "world is NULL");
        null_error(viscera_world_kinetic_energy(w.0, null_mut()), "out is NULL");
        null_error(viscera_world_settings(w.0, null_mut()), "out is NULL");
        null_error(viscera_world_set_settings(w.0, null()), "settings is NULL");
        null_error(viscera_world_warning_count(w.0, null_mut()), "out is NULL");
        null_error(viscera_world_warning(w.0, 0, null_mut()), "out is NULL");
        // Freeing NULL is a no-op.
        viscera_world_free(null_mut());
        viscera_builder_free(null_mut());
    }
    // Nothing was added by the failed calls: the builder still has its one body.
    let built = b.build().unwrap();
    let mut bodies = 0;
    // SAFETY: a live world, a writable count.
    ok(unsafe { viscera_world_body_count(built.0, &mut bodies) });
    assert_eq!(bodies, 1);
}

#[test]
fn lengths_and_alignment_are_checked() {
    let b = B::new();
    let m = preset("liver");
    let name = CString::new("beam").unwrap();
    let mesh = beam_mesh();
    let pos = flat(&mesh.positions);
    let tets = mesh.tets.as_flattened();
    let mut body = 0;
    // A float array one byte off its alignment.
    let bytes: Vec<u8> = vec![0; 4 * pos.len() + 8];
    let odd = bytes
        .as_ptr()
        .wrapping_add(1 + (4 - bytes.as_ptr() as usize % 4) % 4);
    // SAFETY: the library checks the alignment before reading.
    let s = unsafe {
        viscera_builder_add_solid(
            b.0,
            name.as_ptr(),
            odd.cast(),
            24,
            tets.as_ptr(),
            30,
            &m,
            &mut body,
        )
    };
    fails(
        s,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "positions is not aligned to 4 bytes",
    );
    // A node count whose float count overflows.
    // SAFETY: the library checks the length before reading.
    let s = unsafe {
        viscera_builder_add_solid(
            b.0,
            name.as_ptr(),
            pos.as_ptr(),
            usize::MAX / 2,
            tets.as_ptr(),
            30,
            &m,
            &mut body,
        )
    };
    fails(s, ViscStatus::VISC_INVALID_ARGUMENT, "too large");
    // A name that is not UTF-8.
    let latin1 = CString::new(vec![b'f', 0xe9, b'e']).unwrap();
    // SAFETY: a NUL-terminated string.
    let s = unsafe {
        viscera_builder_add_solid(b.0, latin1.as_ptr(), null(), 0, null(), 0, &m, &mut body)
    };
    fails(
        s,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "name is not valid UTF-8",
    );
    // A non-finite load and plane normal.
    b.solid("beam", &mesh, &m);
    // SAFETY: 3 floats each.
    unsafe {
        let s = viscera_builder_add_load(b.0, 0, 0, [0.0, f32::INFINITY, 0.0].as_ptr());
        fails(
            s,
            ViscStatus::VISC_INVALID_ARGUMENT,
            "force = (0, inf, 0) is not finite",
        );
        ok(viscera_builder_add_plane(b.0, [0.0; 3].as_ptr(), 0.0, 0.0));
    }
    assert_eq!(
        b.build().map(|_| ()).unwrap_err().1,
        "plane 0: normal must be finite and non-zero, offset finite"
    );
}

#[test]
fn the_positions_view_is_the_copy_and_follows_steps() {
    let b = B::new();
    b.solid("beam", &beam_mesh(), &preset("liver"));
    let pins = pinned();
    // SAFETY: 4 node indices.
    ok(unsafe { viscera_builder_pin(b.0, 0, pins.as_ptr(), 4) });
    let w = b.build().unwrap();
    let before = w.view().to_vec();
    w.step(3);
    let after = w.view().to_vec();
    assert_ne!(bits(&before), bits(&after));
    assert_eq!(bits(&after), bits(&positions(w.0)));
    // A buffer larger than needed keeps its tail.
    let mut big = vec![-7.0_f32; 80];
    // SAFETY: 80 writable floats.
    ok(unsafe { viscera_world_copy_positions(w.0, big.as_mut_ptr(), 80) });
    assert_eq!(bits(&big[..72]), bits(&after));
    assert!(big[72..].iter().all(|&x| x == -7.0));
}

#[test]
fn worlds_step_on_several_threads_at_once() {
    let worlds: Vec<W> = (0..2)
        .map(|_| {
            let b = B::new();
            b.solid("beam", &beam_mesh(), &preset("liver"));
            let pins = pinned();
            // SAFETY: 4 node indices.
            ok(unsafe { viscera_builder_pin(b.0, 0, pins.as_ptr(), 4) });
            b.build().unwrap()
        })
        .collect();
    struct Handle(*mut ViscWorld);
    // SAFETY: a world may move to another thread (it holds no thread-bound state);
    // each is used by one thread at a time here.
    unsafe impl Send for Handle {}
    let handles: Vec<_> = worlds
        .iter()
        .map(|w| {
            let h = Handle(w.0);
            std::thread::spawn(move || {
                let h = h;
                // SAFETY: this thread is the only user of the world during the call.
                ok(unsafe { viscera_world_step_n(h.0, 20) });
            })
        })
        .collect();
    for h in handles {
        h.join().unwrap();
    }
    let mut direct = direct_beam(&Material::liver());
    for _ in 0..20 {
        direct.step();
    }
    for w in &worlds {
        assert_eq!(bits(w.view()), bits(direct.nodes().positions_flat()));
    }
}

/// The repository's example scene file `name`.
fn example_scene(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes")
        .join(name)
}

/// Write `text` to a scene file in the test's scratch folder.
fn scratch_scene(file: &str, text: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("capi-scenes");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    path
}

/// `viscera_world_from_scene_file`: the world, or the status and message.
fn from_scene_file(path: &std::path::Path) -> Result<W, (ViscStatus, String)> {
    let c = CString::new(path.to_str().unwrap()).unwrap();
    let mut w = null_mut();
    // SAFETY: a NUL-terminated path, a writable slot.
    let s = unsafe { viscera_world_from_scene_file(c.as_ptr(), &mut w) };
    if s == ViscStatus::VISC_OK {
        assert!(!w.is_null());
        Ok(W(w))
    } else {
        assert!(w.is_null(), "no world on failure");
        Err((s, last_error()))
    }
}

fn load_direct(path: &std::path::Path) -> viscera::scene_file::LoadedScene {
    viscera::scene_file::load(path).unwrap().build().unwrap()
}

#[test]
fn the_beam_scene_file_matches_viscera_bit_for_bit() {
    let path = example_scene("beam.toml");
    let stepped = from_scene_file(&path).unwrap();
    let advanced = from_scene_file(&path).unwrap();
    let mut direct_step = load_direct(&path);
    let mut direct_advance = load_direct(&path);

    let (mut frames, mut bodies, mut notes) = (0, 0, 9);
    // SAFETY: a live world, writable values.
    unsafe {
        ok(viscera_world_scene_frames(stepped.0, &mut frames));
        ok(viscera_world_body_count(stepped.0, &mut bodies));
        ok(viscera_world_warning_count(stepped.0, &mut notes));
    }
    assert_eq!(frames, 120);
    assert_eq!(frames, direct_step.frames);
    assert_eq!(bodies as usize, direct_step.world.bodies().len());
    assert_eq!(notes, direct_step.report.warnings.len());
    assert_eq!(
        bits(stepped.view()),
        bits(direct_step.world.nodes().positions_flat())
    );
    assert_eq!(stepped.view().len(), 3 * 650);

    for _ in 0..30 {
        stepped.step(1);
        direct_step.world.step();
        // SAFETY: a live world.
        ok(unsafe { viscera_world_advance(advanced.0) });
        direct_advance.advance();
    }
    assert_eq!(
        bits(stepped.view()),
        bits(direct_step.world.nodes().positions_flat())
    );
    assert_eq!(
        bits(advanced.view()),
        bits(direct_advance.world.nodes().positions_flat())
    );
    assert_eq!(
        bits(&advanced.velocities()),
        bits(direct_advance.world.nodes().velocities_flat())
    );
    let mut t = 0.0;
    // SAFETY: a live world, a writable value.
    ok(unsafe { viscera_world_time(advanced.0, &mut t) });
    assert_eq!(t, direct_advance.world.time());
    // It sagged.
    assert_ne!(
        bits(advanced.view()),
        bits(&positions(from_scene_file(&path).unwrap().0))
    );
}

/// A coarser beam.toml without gravity, and a grasper keyframed down onto its free
/// end.
const PRESSED_BEAM: &str = r#"version = 1
name = "pressed"

[settings]
frames = 40
gravity = [0.0, 0.0, 0.0]

[[body]]
name = "beam"
kind = "solid"
shape = { type = "box", min = [0.0, -0.02, -0.02], size = [0.2, 0.04, 0.04], cells = [10, 2, 2] }
material = "soft_tissue"
pin = { below = { axis = "x", value = 1e-6 } }
collision = { surface = 0.0015 }

[[tool]]
name = "grasper"
kind = "grasper"

[[tool.path]]
t = 0.0
position = [0.18, 0.0, 0.06]
jaw = 0.6

[[tool.path]]
t = 0.5
position = [0.18, 0.0, 0.015]
jaw = 0.6
ease = "smooth"
"#;

#[test]
fn advancing_plays_the_scene_files_tool_paths() {
    let path = scratch_scene("pressed.toml", PRESSED_BEAM);
    let w = from_scene_file(&path).unwrap();
    let mut direct = load_direct(&path);
    assert_eq!(direct.tools.len(), 1);
    let (mut tools, mut frames) = (0, 0);
    // SAFETY: a live world, writable values.
    unsafe {
        ok(viscera_world_tool_count(w.0, &mut tools));
        ok(viscera_world_scene_frames(w.0, &mut frames));
    }
    assert_eq!((tools, frames), (1, 40));
    for _ in 0..frames {
        // SAFETY: a live world.
        ok(unsafe { viscera_world_advance(w.0) });
        direct.advance();
    }
    let mut pose = ViscPose::default();
    // SAFETY: a live world, a writable pose.
    ok(unsafe { viscera_world_tool_pose(w.0, 0, &mut pose) });
    let want = direct.tool_paths[0].pose_at(direct.world.time());
    assert_eq!(pose, ViscPose::from(&want));
    assert_eq!(pose, ViscPose::from(&direct.world.tools()[0].pose));
    assert!((pose.position[2] - 0.015).abs() < 1e-6, "{pose:?}");
    assert_eq!(bits(w.view()), bits(direct.world.nodes().positions_flat()));
    let (f, t) = w.tool_force(0);
    let (df, dt) = direct.world.tool_wrench(direct.tools[0].1);
    assert_eq!(bits(&f), bits(&df.to_array()));
    assert_eq!(bits(&t), bits(&dt.to_array()));
    // Without gravity only the grasper moved the beam: its free end is pressed down
    // from z = 0.02 m.
    let top = w.view()[..3 * 99]
        .chunks_exact(3)
        .filter(|p| p[0] > 0.19)
        .map(|p| p[2])
        .fold(f32::MIN, f32::max);
    assert!(top < 0.0, "the free end's top is at z = {top}");

    // Stepping leaves the tool where it was set, and the beam alone.
    let plain = from_scene_file(&path).unwrap();
    let mut before = ViscPose::default();
    // SAFETY: a live world, a writable pose.
    ok(unsafe { viscera_world_tool_pose(plain.0, 0, &mut before) });
    plain.step(10);
    let mut after = ViscPose::default();
    // SAFETY: as above.
    ok(unsafe { viscera_world_tool_pose(plain.0, 0, &mut after) });
    assert_eq!(before, after);
    let direct = load_direct(&path);
    assert_eq!(
        bits(&plain.view()[..3 * 99]),
        bits(&direct.world.nodes().positions_flat()[..3 * 99])
    );
}

#[test]
fn bodies_tools_and_drives_are_found_by_name() {
    let find =
        |f: unsafe extern "C" fn(*const ViscWorld, *const c_char, *mut u32) -> ViscStatus,
         w: &W,
         name: &str| {
            let c = CString::new(name).unwrap();
            let mut k = u32::MAX;
            // SAFETY: a live world, a NUL-terminated name, a writable value.
            let s = unsafe { f(w.0, c.as_ptr(), &mut k) };
            (s, k)
        };
    // A scene file with a tool: the beam is body 0, the grasper tool 0 and body 1.
    let pressed = from_scene_file(&scratch_scene("pressed.toml", PRESSED_BEAM)).unwrap();
    assert_eq!(
        find(viscera_world_find_body, &pressed, "beam"),
        (ViscStatus::VISC_OK, 0)
    );
    assert_eq!(
        find(viscera_world_find_body, &pressed, "grasper"),
        (ViscStatus::VISC_OK, 1)
    );
    assert_eq!(
        find(viscera_world_find_tool, &pressed, "grasper"),
        (ViscStatus::VISC_OK, 0)
    );
    assert_eq!(
        find(viscera_world_find_tool, &pressed, "beam").0,
        ViscStatus::VISC_OUT_OF_RANGE
    );
    assert_eq!(
        last_error(),
        "no tool is called 'beam' (the tools: 'grasper')"
    );
    assert_eq!(
        find(viscera_world_find_body, &pressed, "liver").0,
        ViscStatus::VISC_OUT_OF_RANGE
    );
    assert_eq!(
        last_error(),
        "no body is called 'liver' (the bodies: 'beam', 'grasper')"
    );
    // The default scene names its organs and its grasper.
    let mut d = null_mut();
    // SAFETY: a writable slot.
    ok(unsafe { viscera_world_default_scene(&mut d) });
    let d = W(d);
    let liver = find(viscera_world_find_body, &d, "liver");
    let gallbladder = find(viscera_world_find_body, &d, "gallbladder");
    assert_eq!(
        (liver.0, gallbladder.0),
        (ViscStatus::VISC_OK, ViscStatus::VISC_OK)
    );
    assert_ne!(liver.1, gallbladder.1);
    assert_eq!(
        find(viscera_world_find_tool, &d, "grasper"),
        (ViscStatus::VISC_OK, 0)
    );
    // Drives exist only in scene files.
    let mut n = 9;
    // SAFETY: a live world, a writable value.
    ok(unsafe { viscera_world_drive_count(d.0, &mut n) });
    assert_eq!(n, 0);
    assert_eq!(
        find(viscera_world_find_drive, &d, "probe").0,
        ViscStatus::VISC_WRONG_STATE
    );
    // NULL name.
    let mut k = 0;
    // SAFETY: a live world, a NULL name, a writable value.
    let s = unsafe { viscera_world_find_body(d.0, null(), &mut k) };
    assert_eq!(s, ViscStatus::VISC_NULL_POINTER);
    assert_eq!(last_error(), "name is NULL");
}

#[test]
fn drive_forces_match_the_scene_file_run() {
    let path = example_scene("relaxation.toml");
    let w = from_scene_file(&path).unwrap();
    let mut direct = load_direct(&path);
    let mut n = 0;
    // SAFETY: a live world, a writable value.
    ok(unsafe { viscera_world_drive_count(w.0, &mut n) });
    assert_eq!(n, 1);
    let probe = CString::new("probe").unwrap();
    let mut k = 9;
    // SAFETY: a live world, a NUL-terminated name, a writable value.
    ok(unsafe { viscera_world_find_drive(w.0, probe.as_ptr(), &mut k) });
    assert_eq!(k, 0);
    let mut peak = 0.0_f32;
    for _ in 0..40 {
        // SAFETY: a live world.
        ok(unsafe { viscera_world_advance(w.0) });
        direct.advance();
        let mut f = [0.0_f32; 3];
        // SAFETY: a live world, 3 writable floats.
        ok(unsafe { viscera_world_drive_force(w.0, 0, f.as_mut_ptr()) });
        let want = direct.drive_force(0).unwrap().to_array();
        assert_eq!(bits(&f), bits(&want));
        peak = peak.max(-f[2]);
    }
    // Pressing down: the drive pushes down on the tissue, by about a newton.
    assert!(peak > 0.5 && peak < 5.0, "peak {peak} N");
    let mut f = [0.0_f32; 3];
    // SAFETY: as above.
    let s = unsafe { viscera_world_drive_force(w.0, 1, f.as_mut_ptr()) };
    assert_eq!(s, ViscStatus::VISC_OUT_OF_RANGE);
    assert_eq!(
        last_error(),
        "drive 1 does not exist (the scene has 1 drives)"
    );
}

#[test]
fn advancing_the_default_scene_replays_its_script() {
    let mut w = null_mut();
    // SAFETY: a writable slot.
    ok(unsafe { viscera_world_default_scene(&mut w) });
    let w = W(w);
    let mut direct = DefaultScene::new();
    let mut frames = 0;
    // SAFETY: a live world, a writable value.
    ok(unsafe { viscera_world_scene_frames(w.0, &mut frames) });
    assert_eq!(frames, direct.frames);
    for _ in 0..5 {
        // SAFETY: a live world.
        ok(unsafe { viscera_world_advance(w.0) });
        let t = direct.world.time() + f64::from(direct.world.settings().frame_dt);
        direct.drive(t);
        direct.world.step();
    }
    assert_eq!(bits(w.view()), bits(direct.world.nodes().positions_flat()));
}

#[test]
fn builder_worlds_have_no_script() {
    let b = B::new();
    b.solid("beam", &beam_mesh(), &preset("liver"));
    let w = b.build().unwrap();
    // SAFETY: a live world.
    let s = unsafe { viscera_world_advance(w.0) };
    fails(s, ViscStatus::VISC_WRONG_STATE, "no script");
    let mut frames = 7;
    // SAFETY: a live world, a writable value.
    let s = unsafe { viscera_world_scene_frames(w.0, &mut frames) };
    fails(s, ViscStatus::VISC_WRONG_STATE, "no script");
    assert_eq!(frames, 7, "nothing written on failure");
    // SAFETY: NULL world.
    let s = unsafe { viscera_world_advance(null_mut()) };
    fails(s, ViscStatus::VISC_NULL_POINTER, "world is NULL");
    // SAFETY: NULL out.
    let s = unsafe { viscera_world_scene_frames(w.0, null_mut()) };
    fails(s, ViscStatus::VISC_NULL_POINTER, "out is NULL");
}

#[test]
fn scene_file_errors_are_located() {
    // An unknown material on line 9.
    let text = "version = 1\nname = \"bad\"\n\n[[body]]\nname = \"b\"\nkind = \"solid\"\n\
                shape = { type = \"box\", min = [0.0, 0.0, 0.0], size = [0.1, 0.1, 0.1], \
                cells = [1, 1, 1] }\n\nmaterial = \"livr\"\n";
    let path = scratch_scene("bad_material.toml", text);
    let (s, message) = from_scene_file(&path).err().expect("a file error");
    assert_eq!(s, ViscStatus::VISC_FILE_ERROR, "{message}");
    let direct = viscera::scene_file::load(&path)
        .and_then(|f| f.build().map(|_| ()))
        .unwrap_err();
    assert_eq!(direct.line, 9);
    assert_eq!(message, direct.to_string());
    assert!(
        message.starts_with(&format!("{}:9:", path.display())),
        "{message}"
    );
    assert!(message.contains("livr"), "{message}");

    // A TOML syntax error on line 3.
    let path = scratch_scene(
        "bad_syntax.toml",
        "version = 1\nname = \"x\"\nframes = = 3\n",
    );
    let (s, message) = from_scene_file(&path).err().expect("a file error");
    assert_eq!(s, ViscStatus::VISC_FILE_ERROR, "{message}");
    assert!(
        message.starts_with(&format!("{}:3:", path.display())),
        "{message}"
    );

    // A file that is not there.
    let path = example_scene("no_such_scene.toml");
    let (s, message) = from_scene_file(&path).err().expect("a file error");
    assert_eq!(s, ViscStatus::VISC_FILE_ERROR, "{message}");
    assert!(message.contains("cannot read the scene file"), "{message}");
    assert!(message.contains("no_such_scene.toml"), "{message}");
}

#[test]
fn scene_file_paths_are_checked() {
    let mut w = null_mut();
    // SAFETY: NULL path, a writable slot.
    let s = unsafe { viscera_world_from_scene_file(null(), &mut w) };
    fails(s, ViscStatus::VISC_NULL_POINTER, "path is NULL");
    assert!(w.is_null());
    let bytes = CString::new(b"scenes/\xffbeam.toml".to_vec()).unwrap();
    // SAFETY: a NUL-terminated string, a writable slot.
    let s = unsafe { viscera_world_from_scene_file(bytes.as_ptr(), &mut w) };
    fails(
        s,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "path is not valid UTF-8",
    );
    assert!(w.is_null());
    let path = CString::new(example_scene("beam.toml").to_str().unwrap()).unwrap();
    // SAFETY: a NUL-terminated path, NULL out.
    let s = unsafe { viscera_world_from_scene_file(path.as_ptr(), null_mut()) };
    fails(s, ViscStatus::VISC_NULL_POINTER, "out is NULL");
}

/// A tissue preset through the C API.
fn tissue_preset(name: &str) -> ViscTissue {
    let c = CString::new(name).unwrap();
    let mut t = ViscTissue::default();
    // SAFETY: a NUL-terminated name and a writable struct.
    ok(unsafe { viscera_tissue_preset(c.as_ptr(), &mut t) });
    t
}

/// `viscera_builder_add_solid_tissue` on the beam; the status.
fn add_tissue_beam(b: &B, t: *const ViscTissue, body: *mut u32) -> ViscStatus {
    let mesh = beam_mesh();
    let name = CString::new("beam").unwrap();
    let pos = flat(&mesh.positions);
    // SAFETY: the arrays hold the stated counts; `t` is NULL or a live struct.
    unsafe {
        viscera_builder_add_solid_tissue(
            b.0,
            name.as_ptr(),
            pos.as_ptr(),
            mesh.positions.len(),
            mesh.tets.as_flattened().as_ptr(),
            mesh.tets.len(),
            t,
            body,
        )
    }
}

#[test]
fn tissue_presets_mirror_viscera() {
    for (name, want) in [
        ("soft_tissue", Tissue::soft_tissue()),
        ("liver", Tissue::liver()),
        ("gallbladder", Tissue::gallbladder()),
    ] {
        let t = tissue_preset(name);
        assert_eq!(t, ViscTissue::from(&want), "{name}");
    }
    let liver = tissue_preset("liver");
    assert_eq!(liver.elasticity, VISC_ELASTICITY_MOONEY_RIVLIN);
    assert_eq!((liver.c10, liver.c01), (242.3, -53.4));
    assert_eq!(liver.n_prony, 2);
    assert_eq!((liver.prony_g[0], liver.prony_tau[0]), (0.235, 0.27));
    assert_eq!(liver.mapping, VISC_MAPPING_VOLUME_WEIGHTED);
    assert_eq!(
        tissue_preset("soft_tissue").elasticity,
        VISC_ELASTICITY_YOUNG
    );
    let mut t = ViscTissue::default();
    let name = CString::new("kidney").unwrap();
    // SAFETY: a NUL-terminated name, a writable struct.
    let s = unsafe { viscera_tissue_preset(name.as_ptr(), &mut t) };
    fails(
        s,
        ViscStatus::VISC_INVALID_ARGUMENT,
        "unknown tissue preset 'kidney'; known: soft_tissue, liver, gallbladder",
    );
    // SAFETY: NULL pointers are refused.
    unsafe {
        null_error(viscera_tissue_preset(null(), &mut t), "name is NULL");
        null_error(
            viscera_tissue_preset(name.as_ptr(), null_mut()),
            "out is NULL",
        );
    }
}

/// A solid and a hollow body of tissues through the C API step as the same scene
/// built in Rust with the same `Tissue`s, bit for bit.
#[test]
fn tissue_bodies_match_viscera_bit_for_bit() {
    let sphere = procedural::icosphere(Vec3::new(0.05, 0.01, 0.1), 0.01, 1);
    let mut firm = Tissue {
        elasticity: Elasticity::ShearBulk {
            shear: 800.0,
            bulk: 50_000.0,
        },
        prony: vec![
            PronyTerm { g: 0.2, tau: 0.1 },
            PronyTerm { g: 0.1, tau: 0.5 },
            PronyTerm { g: 0.05, tau: 2.0 },
        ],
        toe_strain: 0.04,
        mapping: SpringMapping::Lloyd,
        ..Tissue::liver()
    };
    let wall = Tissue {
        elasticity: Elasticity::Young {
            young: 2e4,
            poisson: 0.4,
        },
        ..Tissue::gallbladder()
    };
    for pass in 0..2 {
        if pass == 1 {
            firm = Tissue::liver();
        }
        let mut s = SceneBuilder::new();
        let k = s.solid("beam", &beam_mesh(), &firm);
        s.pin(k, &pinned());
        s.hollow("sac", &sphere, &wall);
        let (mut direct, _) = s.build().unwrap();

        let b = B::new();
        let c_firm = if pass == 1 {
            tissue_preset("liver")
        } else {
            ViscTissue::from(&firm)
        };
        let mut body = u32::MAX;
        ok(add_tissue_beam(&b, &c_firm, &mut body));
        assert_eq!(body, 0);
        let pins = pinned();
        // SAFETY: 4 node indices.
        ok(unsafe { viscera_builder_pin(b.0, body, pins.as_ptr(), 4) });
        let name = CString::new("sac").unwrap();
        let pos = flat(&sphere.positions);
        let tris = sphere.triangles.as_flattened();
        let c_wall = ViscTissue::from(&wall);
        // SAFETY: the arrays hold the stated counts; the rest are live values.
        ok(unsafe {
            viscera_builder_add_hollow_tissue(
                b.0,
                name.as_ptr(),
                pos.as_ptr(),
                sphere.positions.len(),
                tris.as_ptr(),
                sphere.triangles.len(),
                &c_wall,
                &mut body,
            )
        });
        assert_eq!(body, 1);
        let w = b.build().unwrap();
        assert_eq!(bits(w.view()), bits(direct.nodes().positions_flat()));
        for _ in 0..3 {
            w.step(10);
            for _ in 0..10 {
                direct.step();
            }
            assert_eq!(bits(w.view()), bits(direct.nodes().positions_flat()));
        }
        // Not a trivially equal state: the beam sagged.
        let tip = node_index(NX, 1, 1) as usize;
        assert!(w.view()[3 * tip + 2] < CELL - 1e-4, "pass {pass}");
        // And a tissue body is not the per-spring liver.
        let mut springs = direct_beam(&Material::liver());
        for _ in 0..30 {
            springs.step();
        }
        assert_ne!(
            bits(&w.view()[..3 * beam_mesh().positions.len()]),
            bits(springs.nodes().positions_flat())
        );
    }
}

#[test]
fn bad_tissues_are_refused_when_added() {
    let liver = tissue_preset("liver");
    let b = B::new();
    let mut body = u32::MAX;
    let cases: [(ViscTissue, &str); 6] = [
        (
            ViscTissue {
                elasticity: 9,
                ..liver
            },
            "tissue.elasticity = 9 is not one of 0 (YOUNG), 1 (SHEAR_BULK), 2 (MOONEY_RIVLIN)",
        ),
        (
            ViscTissue {
                mapping: 2,
                ..liver
            },
            "tissue.mapping = 2 is not one of",
        ),
        (
            ViscTissue {
                n_prony: 5,
                ..liver
            },
            "tissue.n_prony = 5 is more than VISC_MAX_PRONY (4)",
        ),
        (
            ViscTissue {
                n_prony: 4,
                prony_g: [0.3, 0.3, 0.3, 0.3],
                prony_tau: [1.0; 4],
                ..liver
            },
            "tissue.prony_g[3] = 1.2 sums to 1 or more",
        ),
        (
            ViscTissue {
                c01: -300.0,
                ..liver
            },
            "tissue.c10 + c01 = -57.69",
        ),
        (
            ViscTissue {
                thickness: f32::NAN,
                ..liver
            },
            "tissue.thickness = NaN must be finite and > 0",
        ),
    ];
    for (t, message) in cases {
        fails(
            add_tissue_beam(&b, &t, &mut body),
            ViscStatus::VISC_INVALID_ARGUMENT,
            message,
        );
        assert_eq!(body, u32::MAX, "nothing written on failure");
    }
    // SAFETY: NULL pointers are refused before anything is read.
    unsafe {
        null_error(
            viscera_builder_add_solid_tissue(
                null_mut(),
                null(),
                null(),
                0,
                null(),
                0,
                &liver,
                &mut body,
            ),
            "builder is NULL",
        );
        null_error(
            viscera_builder_add_hollow_tissue(
                null_mut(),
                null(),
                null(),
                0,
                null(),
                0,
                &liver,
                &mut body,
            ),
            "builder is NULL",
        );
    }
    null_error(add_tissue_beam(&b, null(), &mut body), "tissue is NULL");
    null_error(add_tissue_beam(&b, &liver, null_mut()), "out_body is NULL");
    // No body was added by any of the failed calls: the builder is still empty.
    ok(add_tissue_beam(&b, &liver, &mut body));
    assert_eq!(body, 0);
    b.build().expect("the liver tissue beam builds");
}
