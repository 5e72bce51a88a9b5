"""Scenes from the embedded default scene, embedded scenes by name and scene files;
tools: poses, contact force feedback, grasping."""

import numpy as np
import pytest

import viscera

from conftest import REPO, box_tets


def test_default_scene_steps_and_reads_state():
    w = viscera.World.default_scene()
    assert w.body_names() == ["liver", "gallbladder", "grasper"]
    assert w.tool_names() == ["grasper"]
    assert w.scripted and w.scene_frames == 300
    n = w.node_count
    p0 = w.positions()
    assert p0.shape == (n, 3) and p0.dtype == np.float32
    w.advance(30)
    assert w.frame == 30
    assert w.time == pytest.approx(30 / 60.0, rel=1e-6)
    p = w.positions()
    assert np.all(np.isfinite(p)) and not np.array_equal(p, p0)
    v = w.velocities()
    # Kinetic energy from the velocities and the masses it implies agrees with the
    # world's own sum: at least it is non-negative and zero only for zero velocity.
    assert w.kinetic_energy() >= 0.0
    assert (w.kinetic_energy() > 0) == bool(np.any(v != 0))
    r = w.volume_ratio(0)
    ratios = w.tet_volume_ratios(0)
    assert ratios.shape == (w.body_tets(0).shape[0],)
    # The body's volume ratio is the rest-volume-weighted mean of its tets'.
    rest = w.rest_positions().astype(np.float64)
    t = w.body_tets(0)
    a, b, c, d = (rest[t[:, k]] for k in range(4))
    v0 = np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0
    assert np.sum(ratios * v0) / np.sum(v0) == pytest.approx(r, rel=1e-5)
    assert w.fault_count == 0 and w.faults() == []
    # The scripted pose at t = 0 is where the grasper started.
    assert w.scripted_pose(0.0).position == pytest.approx(viscera.World.default_scene().tool_pose(0).position)


def test_step_without_script_keeps_the_tool_where_it_was():
    w = viscera.World.default_scene()
    pose = w.tool_pose(0)
    w.step_n(5)
    assert w.tool_pose(0) == pose


def test_embedded_scene_by_name_and_scene_file_agree():
    """The embedded beam and scenes/beam.toml are the same scene (the file says
    so): stepping both gives the same positions."""
    a = viscera.World.embedded("beam")
    b = viscera.World.from_scene_file(REPO / "scenes" / "beam.toml")
    a.advance(10)
    b.advance(10)
    np.testing.assert_array_equal(a.positions(), b.positions())
    with pytest.raises(viscera.VisceraError, match="unknown scene"):
        viscera.World.embedded("spleen")


def test_scene_file_drives_report_forces():
    files = sorted((REPO / "scenes").glob("*.toml"))
    with_drives = []
    for f in files:
        w = viscera.World.from_scene_file(f)
        if w.drive_count:
            with_drives.append(w)
    assert with_drives, "a scene file with [[body.drive]]"
    w = with_drives[0]
    w.advance(20)
    forces = w.drive_forces()
    assert forces.shape == (w.drive_count, 3)
    k = w.find_drive(w.drive_names()[0])
    np.testing.assert_array_equal(w.drive_force(k), forces[k])
    assert np.all(np.isfinite(forces))


def block_with_grasper(z0, size=0.04, cells=4, thickness=0.001):
    """A soft block pinned at its base, colliding, with a grasper above it."""
    pts, tets = box_tets((-size / 2, -size / 2, 0.0), (size, size, size), (cells, cells, cells))
    b = viscera.SceneBuilder()
    body = b.add_solid(pts, tets, "soft_tissue", name="block")
    b.pin(body, np.flatnonzero(pts[:, 2] < 1e-6))
    b.collide_surface(body, thickness)
    tool = b.add_grasper(viscera.Pose(position=(0.0, 0.0, z0), opening=0.6))
    return b.build(), tool


def test_tool_pose_pressing_into_tissue_gives_an_upward_force():
    world, tool = block_with_grasper(0.08)
    world.step_n(5)
    f, t = world.tool_wrench(tool)
    assert np.all(f == 0) and np.all(t == 0)
    # Lower the jaws (20 mm long, hanging below the hinge) into the block's top.
    z = 0.08
    for _ in range(60):
        z = max(z - 0.001, 0.045)
        world.set_tool_pose(tool, viscera.Pose(position=(0.0, 0.0, z), opening=0.6))
        world.step()
    assert world.tool_pose(tool).position == pytest.approx((0.0, 0.0, 0.045))
    f, t = world.tool_wrench(tool)
    assert f.dtype == np.float32 and f.shape == (3,)
    # The tissue pushes the tool back up, and much more than sideways.
    assert f[2] > 1e-3, f
    assert abs(f[0]) < f[2] and abs(f[1]) < f[2]


def test_grasp_and_release():
    # A 2 cm cube; the open jaws' tips 2 mm above its top face.
    above = 0.02 + 0.022
    world, tool = block_with_grasper(above, size=0.02, cells=2, thickness=0.0005)
    low = above - 0.005
    for f in range(1, 11):
        world.set_tool_pose(tool, ((0.0, 0.0, above - 0.005 * f / 10), (0.0, 0.0, 0.0, 1.0), 0.6))
        world.step()
    assert not world.tool_grasping(tool)
    # Close the jaws over ten frames: they take hold of the tissue between them.
    for f in range(1, 11):
        world.set_jaw(tool, 0.6 * (1 - f / 10))
        world.step()
    assert world.tool_pose(tool).opening == 0.0
    assert world.tool_grasping(tool)
    # Pull up 1 cm: the held tissue, pinned below, pulls the tool down.
    for f in range(1, 21):
        world.set_tool_pose(tool, viscera.Pose(position=(0.0, 0.0, low + 0.01 * f / 20), opening=0.0))
        world.step()
    force, _ = world.tool_wrench(tool)
    assert force[2] < 0.0, force
    world.release(tool)
    world.step_n(5)
    assert not world.tool_grasping(tool)
    world.grasp(tool)
    assert world.tool_pose(tool).opening == 0.0


def test_kinematic_targets_and_loads_move_nodes():
    pts, tets = box_tets((0, 0, 0), (0.02, 0.02, 0.02), (2, 2, 2))
    b = viscera.SceneBuilder()
    body = b.add_solid(pts, tets)
    top = np.flatnonzero(pts[:, 2] > 0.02 - 1e-6)
    b.kinematic(body, top)
    b.pin(body, np.flatnonzero(pts[:, 2] < 1e-6))
    b.add_load(body, 13, (0.0, 0.0, 0.0))
    b.add_plane((0.0, 0.0, 1.0), -1.0)
    settings = viscera.Settings(gravity=(0.0, 0.0, 0.0))
    b.set_settings(settings)
    w = b.build()
    nodes = np.array([w.body_node(body, k) for k in top])
    targets = w.positions()[nodes] + np.array([0.0, 0.0, 0.005], dtype=np.float32)
    w.set_kinematic_targets(nodes, targets)
    w.step()
    np.testing.assert_allclose(w.positions()[nodes], targets, atol=1e-7)
    w.set_kinematic_target(int(nodes[0]), targets[0] + 0.001)
    w.step()
    assert w.positions()[nodes[0], 2] == pytest.approx(targets[0, 2] + 0.001, abs=1e-6)
    # A load on an interior node moves it along the load.
    centre = w.body_node(body, 13)
    before = w.positions()[centre].copy()
    w.set_external_force(centre, (0.0, 0.05, 0.0))
    np.testing.assert_array_equal(w.external_forces()[centre], np.float32([0.0, 0.05, 0.0]))
    w.step_n(5)
    assert w.positions()[centre, 1] > before[1]
    w.set_plane_offset(0, -0.5)
    with pytest.raises(viscera.OutOfRangeError, match="plane"):
        w.set_plane_offset(3, 0.0)


def test_spring_modes_by_name_and_settings():
    names = viscera.Settings.names("spring_mode")
    assert "explicit" in names and len(names) >= 3
    for name in names:
        w = viscera.World.embedded("beam", 200)
        w.set_spring_mode(name)
        assert w.settings.spring_mode == name
        w.step_n(3)
        assert np.all(np.isfinite(w.positions()))
    w = viscera.World.embedded("beam", 200)
    s = w.settings
    s.substeps = 4
    s.iterations = 2
    s.solver = "jacobi"
    w.settings = s
    assert w.settings == s and w.settings.substeps == 4
    s.substeps = 0
    with pytest.raises(viscera.VisceraError, match="substeps"):
        w.settings = s
    assert w.settings.substeps == 4


def test_materials_and_tissues():
    m = viscera.Material("liver", k2=55.0)
    assert m.k2 == 55.0
    m.strain_limit = None
    assert m.to_dict()["strain_limit"] is None
    t = viscera.Tissue("soft_tissue", young=5000.0, poisson=0.45)
    # The small-strain shear modulus of (E, nu) is E / (2 (1 + nu)).
    assert t.shear_modulus == pytest.approx(5000.0 / (2 * 1.45), rel=1e-6)
    assert t.elasticity == {"kind": "young", "young": 5000.0, "poisson": pytest.approx(0.45)}
    liver = viscera.Tissue("liver")
    assert liver.elasticity["kind"] == "mooney_rivlin" and len(liver.prony) == 2
    pts, tets = box_tets((0, 0, 0), (0.02, 0.02, 0.02), (2, 2, 2))
    for material in (m, t, liver, "gallbladder", "tissue:liver", None):
        b = viscera.SceneBuilder()
        body = b.add_solid(pts, tets, material)
        b.pin(body, [0, 1, 2])
        w = b.build()
        w.step_n(2)
        assert np.all(np.isfinite(w.positions()))


def test_hollow_body_and_copy():
    # An octahedron surface, wound outward.
    pts = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float) * 0.02
    tris = np.array(
        [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]
    )
    b = viscera.SceneBuilder()
    body = b.add_hollow(pts, tris, viscera.Material("gallbladder"), name="sac")
    b.pin(body, [5])
    w = b.build()
    assert w.volume_ratio(body) == pytest.approx(1.0)
    c = w.copy()
    w.step_n(5)
    c.step_n(5)
    np.testing.assert_array_equal(w.positions(), c.positions())
    c.step()
    assert c.frame == 6 and w.frame == 5
    np.testing.assert_array_equal(w.body_surface(body).shape, (8, 3))


def test_poses_and_gravity_take_any_sequence():
    p = viscera.Pose(position=np.array([0.1, 0.2, 0.3]), rotation=[0, 0, 0, 1], opening=0.2)
    assert p.position == pytest.approx((0.1, 0.2, 0.3)) and p.rotation == (0.0, 0.0, 0.0, 1.0)
    p.position = [1, 2, 3]
    assert p.position == (1.0, 2.0, 3.0)
    with pytest.raises(viscera.VisceraError, match=r"pose.rotation: shape \(3,\) is not \(4,\)"):
        p.rotation = (0, 0, 1)
    s = viscera.Settings(gravity=np.array([0.0, 0.0, -1.0]))
    assert s.gravity == (0.0, 0.0, -1.0)
