"""Bad input raises a viscera exception (or TypeError for a wrong type) whose
message names what is wrong; nothing crashes the interpreter or lets a panic
through."""

import numpy as np
import pytest

import viscera

from conftest import box_tets

PTS, TETS = box_tets((0, 0, 0), (0.02, 0.02, 0.02), (1, 1, 1))


def build(pts=PTS, tets=TETS, pins=(0,)):
    b = viscera.SceneBuilder()
    body = b.add_solid(pts, tets)
    b.pin(body, list(pins))
    return b.build()


def test_the_exceptions_are_value_errors():
    for e in (
        viscera.BuildError,
        viscera.MeshError,
        viscera.SceneFileError,
        viscera.OutOfRangeError,
        viscera.WrongStateError,
        viscera.InternalError,
    ):
        assert issubclass(e, viscera.VisceraError)
    assert issubclass(viscera.VisceraError, ValueError)


def test_a_tet_past_the_nodes_is_named():
    tets = TETS.copy()
    tets[3, 2] = 99
    with pytest.raises(viscera.BuildError, match=r"body 0 'solid': tet 3 refers to node 99, but the body has 8 nodes"):
        build(tets=tets)


def test_bad_shapes_and_dtypes():
    b = viscera.SceneBuilder()
    with pytest.raises(viscera.VisceraError, match=r"nodes: shape \(8, 2\) is not \(n, 3\)"):
        b.add_solid(PTS[:, :2], TETS)
    with pytest.raises(viscera.VisceraError, match=r"tets: shape \(6, 3\) is not \(m, 4\)"):
        b.add_solid(PTS, TETS[:, :3])
    with pytest.raises(TypeError, match="tets: dtype float64 is not an integer type"):
        b.add_solid(PTS, TETS.astype(float))
    with pytest.raises(TypeError, match="nodes: dtype <U1 is not a number type"):
        b.add_solid([["a", "b", "c"]], TETS)
    with pytest.raises(TypeError, match="nodes: dtype bool is not a number type"):
        b.add_solid(np.ones((8, 3), bool), TETS)
    with pytest.raises(viscera.VisceraError, match=r"tets: entry 5 \(flat\) = -1 is not a node index"):
        bad = TETS.copy()
        bad[1, 1] = -1
        b.add_solid(PTS, bad)
    with pytest.raises(viscera.VisceraError, match=r"is not a node index"):
        b.add_solid(PTS, np.array([[0, 1, 2, 2**40]], dtype=np.uint64))
    with pytest.raises(viscera.OutOfRangeError, match="pin: body 3 does not exist"):
        b.pin(3, [0])
    with pytest.raises(viscera.OutOfRangeError, match="body -1 does not exist"):
        b.pin(-1, [0])
    # Nothing was added by the failed calls.
    assert b.body_count == 0


def test_empty_arrays():
    b = viscera.SceneBuilder()
    b.add_solid(np.zeros((0, 3)), np.zeros((0, 4), int))
    with pytest.raises(viscera.BuildError, match="body 0"):
        b.build()
    b = viscera.SceneBuilder()
    b.add_solid([], [])
    with pytest.raises(viscera.BuildError):
        b.build()
    # A scene with no bodies is valid: an empty world.
    assert viscera.SceneBuilder().build().node_count == 0


@pytest.mark.filterwarnings("ignore:overflow encountered in cast")
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf, 1e300])
def test_non_finite_and_huge_positions_are_refused(value):
    pts = PTS.copy()
    pts[2, 1] = value
    with pytest.raises(viscera.BuildError, match="node 2"):
        build(pts=pts)


@pytest.mark.parametrize("scale", [1e30, 1e15, 1e-15, 1e-30])
def test_huge_and_tiny_but_finite_scenes_do_not_crash(scale):
    # Either the build refuses the scene (the tets' volumes overflow or vanish in
    # f32) or the world steps; nothing else.
    try:
        w = build(pts=PTS * scale)
    except viscera.BuildError as e:
        assert str(e).startswith("body 0 'solid': ")
        return
    w.step_n(3)
    w.positions()


def test_world_inputs_are_checked():
    w = build()
    with pytest.raises(viscera.OutOfRangeError, match="node 8 does not exist"):
        w.set_external_force(8, (0, 0, 1))
    with pytest.raises(viscera.OutOfRangeError, match="node -2 does not exist"):
        w.set_external_force(-2, (0, 0, 1))
    with pytest.raises(viscera.WrongStateError, match="not kinematic"):
        w.set_kinematic_target(3, (0, 0, 0))
    with pytest.raises(viscera.VisceraError, match=r"force: shape \(2,\) is not \(3,\)"):
        w.set_external_force(1, (0, 0))
    with pytest.raises(viscera.VisceraError, match="finite"):
        w.set_external_force(1, (np.nan, 0, 0))
    with pytest.raises(viscera.OutOfRangeError, match="tool 0 does not exist"):
        w.tool_wrench(0)
    with pytest.raises(viscera.OutOfRangeError, match=r"no tool is called 'x' \(the tools: none\)"):
        w.find_tool("x")
    with pytest.raises(viscera.OutOfRangeError, match="body 5 does not exist"):
        w.volume_ratio(5)
    with pytest.raises(viscera.VisceraError, match="positions: 3 rows, but the world has 8 nodes"):
        w.set_positions(np.zeros((3, 3)))
    with pytest.raises(viscera.VisceraError, match="finite"):
        w.set_positions(np.full((8, 3), np.nan))
    with pytest.raises(viscera.WrongStateError, match="no script"):
        w.advance()
    with pytest.raises(viscera.WrongStateError, match="no drives"):
        w.drive_force(0)
    with pytest.raises(OverflowError):
        w.step_n(-1)
    # The world still works after every refusal.
    w.step()
    assert w.frame == 1


def test_tools_and_poses_are_checked():
    b = viscera.SceneBuilder()
    with pytest.raises(viscera.VisceraError, match="not a unit quaternion"):
        b.add_grasper(viscera.Pose(rotation=(0, 0, 0, 2)))
    with pytest.raises(viscera.VisceraError, match="not finite"):
        b.add_grasper(viscera.Pose(position=(np.nan, 0, 0)))
    body = b.add_solid(PTS, TETS)
    b.pin(body, [0])
    tool = b.add_grasper()
    w = b.build()
    with pytest.raises(viscera.VisceraError, match="not finite"):
        w.set_jaw(tool, np.inf)
    with pytest.raises(TypeError, match="Pose"):
        w.set_tool_pose(tool, "up")


def test_names_are_checked():
    with pytest.raises(viscera.VisceraError, match="unknown material preset 'steel'; known: soft_tissue, liver"):
        viscera.Material("steel")
    with pytest.raises(viscera.VisceraError, match="Material has no field 'k3'"):
        viscera.Material(k3=1.0)
    with pytest.raises(viscera.VisceraError, match="unknown tissue preset"):
        viscera.Tissue("bone")
    with pytest.raises(viscera.VisceraError, match=r"tissue.poisson = 0.1 is below 1/4"):
        viscera.Tissue(young=3000.0, poisson=0.1)
    with pytest.raises(viscera.VisceraError, match=r"tissue.density = -1 must be finite and > 0"):
        viscera.Tissue(density=-1.0)
    with pytest.raises(viscera.VisceraError, match="unknown spring mode `springy` \\(expected explicit, constraint, vbd"):
        viscera.Settings(spring_mode="springy")
    with pytest.raises(viscera.VisceraError, match="Settings has no field 'substep'"):
        viscera.Settings(substep=3)
    with pytest.raises(viscera.VisceraError, match="`frame_dt`"):
        viscera.Settings(frame_dt=-1.0).validate()
    with pytest.raises(viscera.BuildError, match="body 0 'solid'.*density"):
        b = viscera.SceneBuilder()
        b.add_solid(PTS, TETS, viscera.Material(density=-5.0))
        b.build()


def test_bad_files_name_the_file(tmp_path):
    missing = tmp_path / "nope.msh"
    with pytest.raises(viscera.MeshError, match="nope.msh"):
        viscera.load_mesh(missing)
    bad = tmp_path / "bad.msh"
    bad.write_text("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0 zero\n$EndNodes\n")
    with pytest.raises(viscera.MeshError, match=r"bad.msh:6: expected the z coordinate"):
        viscera.load_mesh(bad)
    with pytest.raises(viscera.MeshError, match="unknown|extension"):
        viscera.load_mesh(tmp_path / "mesh.xyz")
    with pytest.raises(viscera.VisceraError, match="unknown mesh format 'ply'"):
        viscera.parse_mesh(b"", "ply")
    scene = tmp_path / "s.toml"
    scene.write_text('version = 1\nname = "x"\n[[body]]\nname = "b"\nkind = "hollow"\nshape = { type = "icosphere", radius = 0.01, subdivisions = 1 }\nmaterial = "adamantium"\n')
    with pytest.raises(viscera.SceneFileError, match="s.toml.*adamantium"):
        viscera.World.from_scene_file(scene)
    with pytest.raises(viscera.SceneFileError, match="nothere.toml"):
        viscera.World.from_scene_file(tmp_path / "nothere.toml")


def test_hostile_mesh_bytes_do_not_crash():
    rng = np.random.default_rng(7)
    for fmt in ("msh", "vtk", "vtu", "vtp", "obj", "stl", "node"):
        for n in (0, 1, 50, 400):
            data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
            try:
                viscera.parse_mesh(data, fmt)
            except viscera.MeshError:
                pass


def test_scene_sizes_and_numbers_out_of_range():
    with pytest.raises(viscera.BuildError, match=r"liver_nodes = 1000000000000 is not in 100..=1000000"):
        viscera.World.default_scene(liver_nodes=10**12)
    with pytest.raises(viscera.BuildError, match="nodes"):
        viscera.World.embedded("beam", 10**9)
    with pytest.raises(OverflowError):
        viscera.Settings(substeps=2**40)
    with pytest.raises(OverflowError):
        viscera.World.default_scene(liver_nodes=-5)
    b = viscera.SceneBuilder()
    body = b.add_solid(PTS, TETS)
    b.set_node_mass(body, 2, -1.0)
    with pytest.raises(viscera.BuildError, match="mass"):
        b.build()
    # An empty batch steps nothing.
    viscera.Batch([]).step(3)


def test_a_panic_becomes_internal_error_and_poisons_the_world():
    w = build()
    other = build()
    with pytest.raises(viscera.InternalError, match="a panic the tests asked for"):
        w._panic_for_tests()
    with pytest.raises(viscera.InternalError, match="left unusable by an earlier panic"):
        w.step()
    with pytest.raises(viscera.InternalError, match="left unusable"):
        w.positions()
    with pytest.raises(viscera.InternalError, match="world 0 of the batch was left unusable"):
        viscera.Batch([w, other]).step()
    # Other worlds are untouched.
    other.step()
    assert other.frame == 1


def test_a_blow_up_is_contained_and_reported_as_a_fault():
    w = build()
    before = w.positions()
    w.set_external_force(7, (0.0, 0.0, 1e12))
    w.step()
    faults = w.faults()
    assert w.fault_count == len(faults) >= 1
    f = faults[0]
    assert f["kind"] in ("runaway", "non_finite_position", "non_finite_velocity", "energy_growth")
    assert f["frame"] == 1 and f["island"] == 0 and 0 <= f["node"] < 8
    assert isinstance(f["message"], str) and f["message"]
    # The island was put back to the frame's start.
    np.testing.assert_array_equal(w.positions(), before)
    w.set_external_force(7, (0.0, 0.0, 0.0))
    w.step()
    assert w.faults() == [] and w.fault_count == len(faults)
