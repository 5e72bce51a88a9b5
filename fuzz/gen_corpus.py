#!/usr/bin/env python3
"""Write the seed corpus of the `build_and_step` fuzz target.

Each seed is a real-looking scene in the byte format documented at the top of
fuzz_targets/build_and_step.rs. Run from anywhere:

    python3 fuzz/gen_corpus.py
"""
import os
import struct

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "build_and_step")


def b(*xs):
    return bytes(xs)


def num(x, lo, hi):
    """A bounded value (quantised to 1/0xEFFF of the range)."""
    v = round((x - lo) / (hi - lo) * 0xEFFF)
    assert 0 <= v <= 0xEFFF, (x, lo, hi)
    return struct.pack("<H", v)


def raw(f):
    """A raw f32 (NaN, inf, 1e30...)."""
    return struct.pack("<H", 0xFFFF) + struct.pack("<f", f)


def vec3(v, lo, hi):
    return b"".join(num(x, lo, hi) for x in v)


def material(density=1000.0, thickness=0.002, springs=1, k1=2e5, k2=10.0, b1=0.05,
             b0=0.01, maxwell=(0.0, 1.0), strain=(0.5, 0.5, 0.0), volume=5e-5,
             pressure=1.0, damping=0.0):
    out = num(density, 100, 2000) + num(thickness, 5e-4, 5e-3) + b(springs)
    out += num(k1, 0, 2e5) + num(k2, 0, 20) + num(b1, 0, 0.2) + num(b0, 0, 0.05)
    out += num(maxwell[0], 0, 20) + num(maxwell[1], 0.01, 10)
    if strain is None:
        out += b(0)
    else:
        out += b(1) + num(strain[0], 0, 1) + num(strain[1], 0, 0.99) + num(strain[2], 0, 1e-3)
    out += b(0) if volume is None else b(1) + num(volume, 1e-6, 1e-4)
    return out + num(pressure, 0.5, 2) + num(damping, 0, 1e-3)


SOFT = material()
SAC = material(density=1050, thickness=0.0015, k1=1e5, k2=5, b1=0.02, b0=0.002, volume=2e-5)


def box(origin, size, cells, mutations=b(0), mat=SOFT):
    return b(3) + vec3(origin, -0.05, 0.05) + vec3(size, 0.005, 0.08) + b(*[c - 1 for c in cells]) + mutations + mat


def sphere(center, r, sub, inward=0, mutations=b(0), mat=SAC):
    return b(4) + vec3(center, -0.05, 0.05) + num(r, 0.005, 0.05) + b(sub, inward) + mutations + mat


def chain(origin, n, mutations=b(0), mat=SOFT):
    return b(5) + vec3(origin, -0.05, 0.05) + b(n - 2) + mutations + mat


def soup(kind, positions, elements, mat=SOFT, coords=None, masses=None):
    out = b(kind, len(positions))
    for p in positions:
        out += coords(p) if coords else vec3(p, -0.05, 0.05)
    out += b(len(elements))
    for e in elements:
        out += b(*e)
    if kind == 2:  # custom: one mass per node, then the drop-last-mass byte
        out += b"".join(num(m, 1e-4, 1e-2) for m in masses) + b(0)
    return out + mat


def settings(frame_dt=1 / 60, substeps=8, iterations=4, gravity=(0, 0, -9.81), explicit=0):
    return b(1) + num(frame_dt, 1e-3, 0.02) + b(substeps - 1, iterations - 1) + vec3(gravity, -20, 20) + b(explicit)


def tail(pins=(), kinematic=(), loads=(), masses=(), attachments=(), planes=(), st=b(0), frames=5):
    # The decoder reads each count modulo its limit.
    assert len(pins) < 4 and len(kinematic) < 3 and len(loads) < 4 and len(masses) < 3
    assert len(attachments) < 4 and len(planes) < 3 and frames < 6
    assert all(len(nodes) < 4 for _, nodes in list(pins) + list(kinematic))
    out = b(len(pins))
    for body, nodes in pins:
        out += b(body, len(nodes), *nodes)
    out += b(len(kinematic))
    for body, nodes in kinematic:
        out += b(body, len(nodes), *nodes)
    out += b(len(loads))
    for body, node, f in loads:
        out += b(body, node) + (f if isinstance(f, bytes) else vec3(f, -1, 1))
    out += b(len(masses))
    for body, node, m in masses:
        out += b(body, node) + num(m, 1e-4, 1e-2)
    out += b(len(attachments))
    for body, node, target, alpha in attachments:
        out += b(body, node) + vec3(target, -0.1, 0.1) + num(alpha, 0, 1e-3)
    out += b(len(planes))
    for normal, offset, alpha in planes:
        out += vec3(normal, -1, 1) + num(offset, -0.1, 0.1) + num(alpha, 0, 1e-3)
    return out + st + b(frames)


FLOOR = ((0, 0, 1), -0.01, 0.0)
TET = [(0, 0, 0), (0.01, 0, 0), (0, 0.01, 0), (0, 0, 0.01), (0.01, 0.01, 0.01)]

SEEDS = {
    # A 2x2x2 box pinned at three bottom nodes above a floor.
    "box_pinned": b(0) + box((0, 0, 0), (0.04, 0.04, 0.04), (2, 2, 2))
    + tail(pins=[(0, [0, 1, 2])], planes=[FLOOR]),
    # A gallbladder-like sac held by an attachment, custom settings.
    "sac_attached": b(0) + sphere((0, 0, 0.03), 0.02, 1)
    + tail(attachments=[(0, 0, (0, 0, 0.06), 1e-6)], planes=[FLOOR],
           st=settings(frame_dt=0.005, substeps=16)),
    # A box and a chain: loads, a kinematic node, a mass override, explicit dashpots.
    "box_and_chain": b(1) + box((-0.03, 0, 0), (0.02, 0.02, 0.04), (1, 1, 2))
    + chain((0.01, 0, 0.02), 4, mat=material(k1=0, strain=None, volume=None))
    + tail(pins=[(0, [0, 1, 2]), (0, [3])], kinematic=[(1, [0])], loads=[(0, 9, (0.01, 0, 0))],
           masses=[(1, 3, 0.002)], st=settings(substeps=16, explicit=1)),
    # Repairs: a box with one tet inverted (mutation 3 on tet 5) and an inward sphere.
    "repairs": b(1) + box((0, 0, 0), (0.03, 0.02, 0.02), (2, 1, 1), mutations=b(1, 3, 5))
    + sphere((0, 0, 0.04), 0.01, 0, inward=1) + tail(pins=[(0, [0])], st=settings(substeps=16)),
    # Two disjoint tets by hand; the second lists node 0xF2 - 5 past the end.
    "soup_index_out_of_range": b(0) + soup(0, TET, [(0, 1, 2, 3), (1, 2, 4, 0xF2)]) + tail(),
    # A NaN coordinate.
    "soup_nan_position": b(0)
    + soup(0, TET, [(0, 1, 2, 3)], coords=lambda p: raw(float("nan")) if p == TET[2] else vec3(p, -0.05, 0.05))
    + tail(),
    # A custom body with edges and a load; three frames.
    "custom_loaded": b(0) + soup(2, TET[:4], [(0, 1), (1, 2), (2, 3)], masses=[0.001] * 4)
    + tail(loads=[(0, 3, (0, 0, 0.5))], frames=3),
    # A huge load (finite, outside its range): exercises the unchecked path.
    "huge_load": b(0) + box((0, 0, 0), (0.02, 0.02, 0.02), (1, 1, 1))
    + tail(loads=[(0, 7, raw(1e30) + num(0, -1, 1) + num(0, -1, 1))]),
}


def main():
    os.makedirs(OUT, exist_ok=True)
    for name, data in SEEDS.items():
        with open(os.path.join(OUT, name), "wb") as f:
            f.write(data)
        print(f"{name}: {len(data)} bytes")


if __name__ == "__main__":
    main()
