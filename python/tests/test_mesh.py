"""Mesh files through the package, checked against meshio (an independent reader
and writer) and against analytic volumes."""

import meshio
import numpy as np
import pytest

import viscera

from conftest import DATA, box_tets, signed_volumes

ENCODINGS = ["ascii", "binary", "binary_zlib", "appended", "appended_zlib"]


@pytest.mark.parametrize(
    "name",
    # The fixtures meshio itself reads.
    ["cube_legacy.vtk", "cube_mixed_v22.msh", "cube_v51.vtk", "one_inverted.msh"],
)
def test_mesh_files_read_as_meshio_reads_them(name):
    path = DATA / "meshes" / name
    m = viscera.load_mesh(path)
    ref = meshio.read(str(path))
    assert m.positions.dtype == np.float32
    np.testing.assert_array_equal(m.positions, ref.points.astype(np.float32))
    cells = ref.cells_dict
    # Hexahedra are split into tets: the meshio tets come first, or are all.
    tets = cells["tetra"]
    np.testing.assert_array_equal(m.tets[: len(tets)], tets)
    if "hexahedron" in cells:
        # A hexahedron splits into tets of its volume.
        hex_volume = np.abs(signed_volumes(m.positions, m.tets[len(tets) :])).sum()
        h = ref.points[cells["hexahedron"][0]]
        assert hex_volume == pytest.approx(np.prod(h.max(axis=0) - h.min(axis=0)), rel=1e-5)
    if "triangle" in cells:
        np.testing.assert_array_equal(m.triangles, cells["triangle"])


def test_stl_and_obj_surfaces():
    """STL and OBJ (meshio cannot read these fixtures): the closed surfaces read as
    the unit cube and the octahedron by their enclosed volumes."""
    for name, volume in (("cube_ascii.stl", None), ("octahedron.obj", 4.0 / 3.0)):
        m = viscera.load_mesh(DATA / "meshes" / name)
        p, t = m.positions.astype(np.float64), m.triangles
        enclosed = np.einsum("ij,ij->i", p[t[:, 0]], np.cross(p[t[:, 1]], p[t[:, 2]])).sum() / 6.0
        if volume is None:
            volume = np.prod(p.max(axis=0) - p.min(axis=0))
        assert enclosed == pytest.approx(volume, rel=1e-5), name


def test_tetgen_and_scale():
    m = viscera.load_mesh(DATA / "meshes" / "cube_mm.node", scale=1e-3)
    mm = viscera.load_mesh(DATA / "meshes" / "cube_mm.node")
    np.testing.assert_allclose(m.positions, mm.positions * np.float32(1e-3), rtol=1e-6)
    assert m.tets.shape[1] == 4 and m.tets.shape[0] > 0
    assert len(m.node_ids) == len(m.positions)


def test_hexahedra_are_split_into_tets_of_the_same_volume():
    """The meshio-written unit cube of 8 hexahedra reads as tets totalling 1 m^3."""
    m = viscera.load_mesh(DATA / "vtk_xml" / "hex_cube_zlib.vtu")
    v = signed_volumes(m.positions, m.tets)
    assert np.all(v > 0)
    assert v.sum() == pytest.approx(1.0, rel=1e-6)


def test_viscera_reads_what_meshio_writes(tmp_path):
    pts, tets = box_tets((0, 0, 0), (0.03, 0.02, 0.01), (3, 2, 1))
    pts = pts.astype(np.float32)
    for binary in (False, True):
        path = tmp_path / f"box_{binary}.vtu"
        meshio.write(str(path), meshio.Mesh(pts, [("tetra", tets)]), binary=binary)
        m = viscera.load_mesh(path)
        np.testing.assert_array_equal(m.positions, pts)
        np.testing.assert_array_equal(m.tets, tets)


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_meshio_reads_what_viscera_writes(tmp_path, encoding):
    pts, tets = box_tets((0, 0, 0), (0.03, 0.02, 0.01), (3, 2, 1))
    pts = (pts + np.float32(1 / 3)).astype(np.float32)
    path = tmp_path / f"box_{encoding}.vtu"
    viscera.write_vtu(path, pts, tets, encoding=encoding)
    if encoding.startswith("appended"):
        # meshio reads no raw appended data: read it back through viscera.
        m = viscera.load_mesh(path)
        np.testing.assert_array_equal(m.positions, pts)
        np.testing.assert_array_equal(m.tets, tets)
        return
    ref = meshio.read(str(path))
    np.testing.assert_array_equal(ref.points.astype(np.float32), pts)
    np.testing.assert_array_equal(ref.cells_dict["tetra"], tets)


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_vtp_round_trip_and_fixtures(tmp_path, encoding):
    """meshio has no .vtp: viscera's polydata reads back bit for bit, and the
    fixtures' octahedron (written by an independent writer) encloses 4/3."""
    oct_ = viscera.load_mesh(DATA / "vtk_xml" / f"octahedron_{'zlib' if 'zlib' in encoding else 'binary'}.vtp")
    p, t = oct_.positions.astype(np.float64), oct_.triangles
    enclosed = np.einsum("ij,ij->i", p[t[:, 0]], np.cross(p[t[:, 1]], p[t[:, 2]])).sum() / 6.0
    assert enclosed == pytest.approx(4.0 / 3.0, rel=1e-6)
    path = tmp_path / f"oct_{encoding}.vtp"
    viscera.write_vtp(path, oct_.positions, oct_.triangles, encoding=encoding)
    back = viscera.load_mesh(path)
    np.testing.assert_array_equal(back.positions, oct_.positions)
    np.testing.assert_array_equal(back.triangles, oct_.triangles)


def test_save_mesh_formats_meshio_reads(tmp_path):
    pts, tets = box_tets((0, 0, 0), (0.02, 0.02, 0.02), (2, 2, 2))
    pts = pts.astype(np.float32)
    for ext in ("msh", "vtk", "vtu"):
        path = tmp_path / f"box.{ext}"
        viscera.save_mesh(path, pts, tets=tets)
        ref = meshio.read(str(path))
        np.testing.assert_array_equal(ref.points.astype(np.float32), pts)
        np.testing.assert_array_equal(ref.cells_dict["tetra"], tets)
    surf = viscera.load_mesh(tmp_path / "box.vtu").surface()
    viscera.save_mesh(tmp_path / "box.obj", pts, triangles=surf)
    obj = meshio.read(str(tmp_path / "box.obj"))
    assert obj.cells_dict["triangle"].shape == surf.shape
    with pytest.raises(viscera.VisceraError, match="tets: row 0 refers to node 99"):
        viscera.save_mesh(tmp_path / "bad.vtu", pts, tets=np.array([[0, 1, 2, 99]]))


def test_a_loaded_mesh_builds_a_world():
    m = viscera.load_mesh(DATA / "meshes" / "cube_v41.msh", scale=0.02)
    b = viscera.SceneBuilder()
    body = b.add_solid(m.positions, m.tets, viscera.Tissue("soft_tissue"))
    b.pin(body, np.flatnonzero(m.positions[:, 2] <= m.positions[:, 2].min()))
    w = b.build()
    w.step_n(5)
    assert np.all(np.isfinite(w.positions()))
