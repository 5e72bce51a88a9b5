#!/usr/bin/env python3
"""Writes the VTK XML fixtures of tests/tests/vtk_xml.rs.

The .vtu files are written by meshio (an implementation independent of viscera's):
    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install meshio numpy
    /tmp/venv/bin/python tests/data/vtk_xml/make_fixtures.py

meshio writes no .vtp, so the polydata files (and the appended-data .vtu, a layout
meshio does not write) come from the small writer at the end of this script, which
follows the VTK file-format document, not viscera's code.

Meshes (all in metres, all analytic):
- hex_cube: the unit cube as 2 x 2 x 2 hexahedra (27 points; volume 1).
- tets: the unit cube as 5 tets (8 points; volume 1); also big-endian with UInt64
  headers and base64 appended data (tets_big_endian_base64_appended.vtu).
- mixed: a unit-cube hexahedron, a wedge (VTK order) beside it and a tet beside
  that, sharing nodes (volume 1 + 1/2 + 1/6 = 5/3).
- octahedron: a closed surface, corners at distance 1 (volume 4/3), wound outward,
  and octahedron_inside_out with every triangle reversed (volume -4/3).
"""
import base64
import os
import zlib

import meshio
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def hex_cube():
    n = 3
    pts = np.array(
        [[i / 2, j / 2, k / 2] for k in range(n) for j in range(n) for i in range(n)]
    )

    def idx(i, j, k):
        return i + n * (j + n * k)

    hexes = []
    for k in range(2):
        for j in range(2):
            for i in range(2):
                hexes.append(
                    [
                        idx(i, j, k), idx(i + 1, j, k), idx(i + 1, j + 1, k), idx(i, j + 1, k),
                        idx(i, j, k + 1), idx(i + 1, j, k + 1), idx(i + 1, j + 1, k + 1),
                        idx(i, j + 1, k + 1),
                    ]
                )
    return meshio.Mesh(pts, [("hexahedron", np.array(hexes))])


CUBE = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
    dtype=float,
)


def positive(pts, t):
    a, b, c, d = (pts[i] for i in t)
    if np.dot(np.cross(b - a, c - a), d - a) < 0:
        t = [t[0], t[2], t[1], t[3]]
    return t


def tets():
    t = [[0, 1, 3, 4], [1, 2, 3, 6], [1, 4, 5, 6], [3, 4, 6, 7], [1, 3, 4, 6]]
    return meshio.Mesh(
        CUBE.astype(np.float32), [("tetra", np.array([positive(CUBE, x) for x in t]))]
    )


def mixed():
    pts = np.vstack([CUBE, [[2, 0, 0], [2, 0, 1], [2, 1, 0]]])
    # 8 = (2,0,0), 9 = (2,0,1), 10 = (2,1,0)
    hexa = [[0, 1, 2, 3, 4, 5, 6, 7]]
    # meshio's wedge is in Gmsh's order (base (0,1,2) with its normal towards
    # (3,4,5)); meshio writes it in VTK's order (0 2 1 3 5 4: the base's normal
    # pointing away from the top), which is what the file holds.
    wedge = [[1, 8, 2, 5, 9, 6]]
    tet = [positive(pts, [8, 10, 2, 9])]
    return meshio.Mesh(
        pts,
        [("hexahedron", np.array(hexa)), ("wedge", np.array(wedge)), ("tetra", np.array(tet))],
    )


OCTA_PTS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float32
)
OCTA_TRIS = np.array(
    [[0, 2, 4], [0, 5, 2], [0, 4, 3], [0, 3, 5], [1, 4, 2], [1, 2, 5], [1, 3, 4], [1, 5, 3]]
)


def octahedron(flip=False):
    tris = OCTA_TRIS[:, ::-1] if flip else OCTA_TRIS
    return meshio.Mesh(OCTA_PTS, [("triangle", tris.copy())])


def meshio_forms(name, mesh):
    for suffix, binary, compression in [
        ("ascii", False, None),
        ("binary", True, None),
        ("zlib", True, "zlib"),
    ]:
        path = os.path.join(HERE, f"{name}_{suffix}.vtu")
        meshio.write(path, mesh, file_format="vtu", binary=binary, compression=compression)


# --- a small polydata / appended writer, after the VTK file-format document ----------


def encode(data, mode):
    """The text or bytes of one array: header (UInt32 byte count) and data."""
    raw = data.tobytes()
    if mode == "zlib":
        comp = zlib.compress(raw)
        header = np.array([1, len(raw), len(raw), len(comp)], dtype="<u4").tobytes()
        return base64.b64encode(header).decode() + base64.b64encode(comp).decode()
    return base64.b64encode(np.array([len(raw)], dtype="<u4").tobytes() + raw).decode()


def write_vtp(path, pts, tris, mode):
    conn = tris.reshape(-1).astype("<i4")
    offs = (np.arange(len(tris), dtype="<i4") + 1) * 3
    comp = ' compressor="vtkZLibDataCompressor"' if mode == "zlib" else ""
    fmt = "ascii" if mode == "ascii" else "binary"

    def arr(name, data, ncomp=1):
        t = {"f": "Float32", "i": "Int32"}[data.dtype.kind]
        body = " ".join(str(x) for x in data.reshape(-1)) if mode == "ascii" else encode(data, mode)
        return (
            f'<DataArray type="{t}" Name="{name}" NumberOfComponents="{ncomp}" '
            f'format="{fmt}">{body}</DataArray>'
        )

    with open(path, "w") as f:
        f.write(
            f'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" '
            f'byte_order="LittleEndian" header_type="UInt32"{comp}>\n<PolyData>\n'
            f'<Piece NumberOfPoints="{len(pts)}" NumberOfPolys="{len(tris)}">\n'
            f'<Points>{arr("Points", pts.astype("<f4"), 3)}</Points>\n'
            f'<Polys>{arr("connectivity", conn)}\n{arr("offsets", offs)}</Polys>\n'
            "</Piece>\n</PolyData>\n</VTKFile>\n"
        )


def write_appended_vtu(path, mesh):
    """The hexahedra of `mesh` as a .vtu with raw appended data, in two pieces."""
    pts = mesh.points.astype("<f8")
    hexes = mesh.cells[0].data
    half = len(hexes) // 2
    pieces = []
    blob = b""
    for cells in (hexes[:half], hexes[half:]):
        used = np.unique(cells)
        remap = {int(g): i for i, g in enumerate(used)}
        local = np.array([[remap[int(g)] for g in c] for c in cells], dtype="<i8")
        arrays = []
        for section, name, data, ncomp in [
            ("Points", "Points", pts[used], 3),
            ("Cells", "connectivity", local.reshape(-1), 1),
            ("Cells", "offsets", (np.arange(len(cells), dtype="<i8") + 1) * 8, 1),
            ("Cells", "types", np.full(len(cells), 12, dtype="u1"), 1),
        ]:
            t = {"f": "Float64", "i": "Int64", "u": "UInt8"}[data.dtype.kind]
            arrays.append((section, f'<DataArray type="{t}" Name="{name}" '
                           f'NumberOfComponents="{ncomp}" format="appended" offset="{len(blob)}"/>'))
            raw = data.tobytes()
            blob += np.array([len(raw)], dtype="<u8").tobytes() + raw
        body = f'<Piece NumberOfPoints="{len(used)}" NumberOfCells="{len(cells)}">\n'
        body += "<Points>" + arrays[0][1] + "</Points>\n<Cells>\n"
        body += "\n".join(a for _, a in arrays[1:]) + "\n</Cells>\n</Piece>\n"
        pieces.append(body)
    with open(path, "wb") as f:
        f.write(
            (
                '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" '
                'byte_order="LittleEndian" header_type="UInt64">\n<UnstructuredGrid>\n'
                + "".join(pieces)
                + '</UnstructuredGrid>\n<AppendedData encoding="raw">\n   _'
            ).encode()
        )
        f.write(blob)
        f.write(b"\n</AppendedData>\n</VTKFile>\n")


def write_big_endian_base64_appended_vtu(path, mesh):
    """The tets of `mesh`, big-endian, UInt64 headers, base64 appended data."""
    pts = mesh.points.astype(">f4")
    tets = mesh.cells[0].data
    text = ""
    tags = []
    for section, name, data, ncomp in [
        ("Points", "Points", pts, 3),
        ("Cells", "connectivity", tets.reshape(-1).astype(">i4"), 1),
        ("Cells", "offsets", ((np.arange(len(tets)) + 1) * 4).astype(">u2"), 1),
        ("Cells", "types", np.full(len(tets), 10, dtype=">i1"), 1),
    ]:
        t = {"f": "Float32", "i": f"Int{8 * data.dtype.itemsize}", "u": f"UInt{8 * data.dtype.itemsize}"}
        t = t[data.dtype.kind]
        tags.append(f'<DataArray type="{t}" Name="{name}" NumberOfComponents="{ncomp}" '
                    f'format="appended" offset="{len(text)}"/>')
        raw = data.tobytes()
        text += base64.b64encode(np.array([len(raw)], dtype=">u8").tobytes()).decode()
        text += base64.b64encode(raw).decode()
    with open(path, "w") as f:
        f.write(
            '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" '
            'byte_order="BigEndian" header_type="UInt64">\n<UnstructuredGrid>\n'
            f'<Piece NumberOfPoints="{len(pts)}" NumberOfCells="{len(tets)}">\n'
            f"<Points>{tags[0]}</Points>\n<Cells>{''.join(tags[1:])}</Cells>\n"
            "</Piece>\n</UnstructuredGrid>\n"
            f'<AppendedData encoding="base64">\n_{text}\n</AppendedData>\n</VTKFile>\n'
        )


if __name__ == "__main__":
    cube = hex_cube()
    meshio_forms("hex_cube", cube)
    meshio_forms("tets", tets())
    meshio_forms("mixed", mixed())
    meshio_forms("octahedron", octahedron())
    meshio_forms("octahedron_inside_out", octahedron(flip=True))
    for mode in ("ascii", "binary", "zlib"):
        write_vtp(os.path.join(HERE, f"octahedron_{mode}.vtp"), OCTA_PTS, OCTA_TRIS, mode)
    write_vtp(
        os.path.join(HERE, "octahedron_inside_out_binary.vtp"), OCTA_PTS, OCTA_TRIS[:, ::-1], "binary"
    )
    write_appended_vtu(os.path.join(HERE, "hex_cube_appended_2pieces.vtu"), cube)
    write_big_endian_base64_appended_vtu(os.path.join(HERE, "tets_big_endian_base64_appended.vtu"), tets())
