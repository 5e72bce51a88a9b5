"""Shared helpers of the viscera Python tests."""

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"


def box_tets(lo, size, cells):
    """A box of cells[0] x cells[1] x cells[2] cubes, six tets each (the cube cut
    along its main diagonal, Kuhn's split): node (i, j, k) is
    i + (nx+1) (j + (ny+1) k). Written here, not taken from viscera."""
    nx, ny, nz = cells
    xs = [np.linspace(lo[a], lo[a] + size[a], cells[a] + 1) for a in range(3)]
    k, j, i = np.meshgrid(np.arange(nz + 1), np.arange(ny + 1), np.arange(nx + 1), indexing="ij")
    pts = np.stack([xs[0][i.ravel()], xs[1][j.ravel()], xs[2][k.ravel()]], axis=1)

    def idx(a, b, c):
        return a + (nx + 1) * (b + (ny + 1) * c)

    tets = []
    # The six paths from corner 000 to corner 111 along the axes.
    paths = [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]
    for c in range(nz):
        for b in range(ny):
            for a in range(nx):
                for p in paths:
                    corner = [a, b, c]
                    t = [idx(*corner)]
                    for axis in p:
                        corner[axis] += 1
                        t.append(idx(*corner))
                    tets.append(t)
    return pts.astype(np.float64), np.array(tets, dtype=np.int64)


def signed_volumes(pts, tets):
    """Signed volume of each tet (m^3)."""
    p = np.asarray(pts, dtype=np.float64)
    a, b, c, d = (p[tets[:, k]] for k in range(4))
    return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0


def find_cli():
    """The viscera command: $VISCERA_CLI, target/release/viscera, or on PATH."""
    env = os.environ.get("VISCERA_CLI")
    if env:
        return env
    built = REPO / "target" / "release" / "viscera"
    if built.exists():
        return str(built)
    return shutil.which("viscera")


@pytest.fixture
def cli():
    path = find_cli()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("the viscera command is needed (cargo build --release -p viscera-cli)")
        pytest.skip("the viscera command is not built (cargo build --release -p viscera-cli)")
    return path
