#!/usr/bin/env python3
"""Reads the .vtu files viscera writes with meshio (an independent reader).

    VISCERA_VTK_XML_OUT=/tmp/vx cargo test -p viscera-tests --test vtk_xml -- --ignored
    /tmp/venv/bin/python tests/data/vtk_xml/check_meshio_reads.py /tmp/vx

Each tets_*.vtu (one per encoding) must hold the same points (bit for bit, Float32)
and the same tetra. meshio reads no .vtp, so the surface_*.vtp files are checked by
the small reader below (after the VTK file-format document): the same points and
triangles in every encoding. Exits non-zero on any difference.
"""
import base64
import sys
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import meshio
import numpy as np


def vtp_arrays(path):
    """The named arrays of a viscera .vtp (UInt64 headers, little-endian)."""
    data = path.read_bytes()
    appended = b""
    if b"<AppendedData" in data:
        head, rest = data.split(b"<AppendedData", 1)
        appended = rest[rest.index(b"_") + 1 :]
        xml = head + b"</VTKFile>"
    else:
        xml = data
    root = ET.fromstring(xml)
    zlib_on = root.get("compressor") == "vtkZLibDataCompressor"
    types = {"Float32": "<f4", "Int64": "<i8", "UInt8": "u1"}
    out = {}
    for da in root.iter("DataArray"):
        dt = np.dtype(types[da.get("type")])
        fmt = da.get("format")
        if fmt == "ascii":
            out[da.get("Name")] = np.array(da.text.split(), dtype=dt)
            continue
        if fmt == "binary":
            text = da.text.strip()
            if zlib_on:
                nb = np.frombuffer(base64.b64decode(text[:32]), "<u8")[0]
                hlen = 8 * (3 + int(nb))
                hchars = -(-hlen // 3) * 4
                head = base64.b64decode(text[:hchars])
                body = base64.b64decode(text[hchars:])
            else:
                raw = base64.b64decode(text)
                head, body = raw[:8], raw[8:]
        else:
            raw = appended[int(da.get("offset")) :]
            nb = int(np.frombuffer(raw[:8], "<u8")[0])
            hlen = 8 * (3 + nb) if zlib_on else 8
            head, body = raw[:hlen], raw[hlen:]
        h = np.frombuffer(head, "<u8")
        if zlib_on:
            sizes = h[3 : 3 + int(h[0])]
            blocks, pos = [], 0
            for s in sizes:
                blocks.append(zlib.decompress(body[pos : pos + int(s)]))
                pos += int(s)
            payload = b"".join(blocks)
        else:
            payload = body[: int(h[0])]
        out[da.get("Name")] = np.frombuffer(payload, dt)
    return out


def main():
    d = Path(sys.argv[1])
    ok = True
    ref = None
    for f in sorted(d.glob("tets_*.vtu")):
        m = meshio.read(f)
        tets = m.cells_dict.get("tetra")
        print(f"{f.name}: {len(m.points)} points ({m.points.dtype}), "
              f"{0 if tets is None else len(tets)} tetra")
        if ref is None:
            ref = (m.points.copy(), tets.copy())
        elif not (np.array_equal(ref[0], m.points) and np.array_equal(ref[1], tets)):
            print(f"  DIFFERS from the first file")
            ok = False
    sref = None
    for f in sorted(d.glob("surface_*.vtp")):
        a = vtp_arrays(f)
        pts = a["Points"].reshape(-1, 3)
        tris = a["connectivity"].reshape(-1, 3)
        print(f"{f.name}: {len(pts)} points, {len(tris)} triangles (offsets end {a['offsets'][-1]})")
        if sref is None:
            sref = (pts.copy(), tris.copy())
        elif not (np.array_equal(sref[0], pts) and np.array_equal(sref[1], tris)):
            print("  DIFFERS from the first file")
            ok = False
    if ref is not None and sref is not None and not np.array_equal(ref[0], sref[0]):
        print("the .vtp points differ from the .vtu points")
        ok = False
    print("all agree" if ok else "MISMATCH")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
