"""A cantilever built from numpy arrays sags under gravity exactly as the viscera
command steps the same scene from a scene file.

The reference is independent of the bindings: the mesh goes through a file
written by meshio, the scene through a TOML file read by the engine's scene-file
loader, the stepping through the `viscera run` command, and the positions come back
through the VTK files it writes, read by meshio."""

import subprocess

import meshio
import numpy as np
import pytest

import viscera

from conftest import box_tets

FRAMES = 30
CELLS = (10, 2, 2)
LO = (0.0, -0.02, -0.02)
SIZE = (0.2, 0.04, 0.04)


def beam_arrays():
    pts, tets = box_tets(LO, SIZE, CELLS)
    return pts.astype(np.float32), tets


def python_beam(frames=FRAMES):
    pts, tets = beam_arrays()
    b = viscera.SceneBuilder()
    body = b.add_solid(pts, tets, viscera.Material("soft_tissue"), name="beam")
    b.pin(body, np.flatnonzero(pts[:, 0] < 1e-6))
    world = b.build()
    world.step_n(frames)
    return world


SCENE = """version = 1
name = "beam_from_python"

[settings]
frame_dt = 0.016666668
substeps = 8
iterations = 4
frames = {frames}

[[body]]
name = "beam"
kind = "solid"
mesh = "beam.vtu"
material = "soft_tissue"
pin = {{ below = {{ axis = "x", value = 1e-6 }} }}
"""


def cli_beam(cli, tmp_path, frames=FRAMES):
    pts, tets = beam_arrays()
    meshio.write(str(tmp_path / "beam.vtu"), meshio.Mesh(pts, [("tetra", tets)]))
    scene = tmp_path / "beam.toml"
    scene.write_text(SCENE.format(frames=frames))
    out = tmp_path / "vtk"
    subprocess.run(
        [cli, "run", str(scene), "--frames", str(frames), "--vtk", str(out)],
        check=True,
        capture_output=True,
    )
    return out


def last_volume_file(out, frames):
    """The solid's tets and fields at the last frame (output::volume's file)."""
    path = out / f"beam_volume_{frames:05d}.vtk"
    assert path.exists(), sorted(p.name for p in out.iterdir())
    return meshio.read(str(path))


def test_beam_from_arrays_matches_the_command_bit_for_bit(cli, tmp_path):
    world = python_beam()
    out = cli_beam(cli, tmp_path)
    ref = last_volume_file(out, FRAMES)
    got = world.positions()
    assert ref.points.shape == got.shape
    # The command writes each float32 as its shortest decimal: read back exactly.
    np.testing.assert_array_equal(ref.points.astype(np.float32), got)
    np.testing.assert_array_equal(ref.point_data["velocity"].astype(np.float32), world.velocities())
    # The per-tet volume ratios: the command's (its VTK writer's own f32 sums) and
    # the bindings' (f64), in the same tet order, agree to f32 rounding.
    np.testing.assert_array_equal(ref.cells_dict["tetra"], world.body_tets(0))
    np.testing.assert_allclose(world.tet_volume_ratios(0), ref.cell_data["volume_ratio"][0].ravel(), rtol=2e-5)


def test_beam_sags_under_gravity():
    pts, _ = beam_arrays()
    world = python_beam()
    p = world.positions()
    free = pts[:, 0] > 0.2 - 1e-6
    pinned = pts[:, 0] < 1e-6
    # The pinned face has not moved; the free end has gone down, not up or sideways.
    np.testing.assert_array_equal(p[pinned], pts[pinned])
    drop = pts[free, 2] - p[free, 2]
    assert np.all(drop > 0.005), drop
    # The mesh's diagonal split is not symmetric, so the end twists a little
    # sideways, but far less than it falls.
    assert abs(p[free, 1].mean()) < 0.25 * drop.mean()
    # In the first frame nothing falls faster than free fall: n symplectic Euler
    # substeps of h = t / n drop a free node by g h^2 n (n + 1) / 2.
    one = python_beam(frames=1).positions()
    t, n = 1.0 / 60.0, 8
    free_fall = 9.81 * (t / n) ** 2 * n * (n + 1) / 2
    first = pts[free, 2] - one[free, 2]
    assert np.all(first > 0) and np.all(first <= free_fall * (1 + 1e-4)), (first, free_fall)
    assert world.time == pytest.approx(FRAMES / 60.0, rel=1e-6)
    assert world.frame == FRAMES
