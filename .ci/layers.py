#!/usr/bin/env python3
"""ARCHITECTURE.md's layering rule, checked: no module of the engine crate (core/src)
names a module of a layer above its own through a `crate::` path.

Layers, lowest first: data, geometry, material, tissue; constraints (and io, which may use
only geometry and data); solver; tool, builder, world; output, experiments, scenes;
scene_file; scripted; batch. A `crate::Name` re-exported at the crate root counts as the module
that core/src/lib.rs re-exports it from. Comment lines are skipped (doc links are not
imports). Exits 1 and lists every violation, file and line, if there is one.
"""
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "core", "src")
RANK = {
    "data": 0, "geometry": 0, "material": 0, "names": 0, "tissue": 0,
    "constraints": 1, "io": 1,
    "solver": 2,
    "tool": 3, "builder": 3, "world": 3,
    "output": 4, "experiments": 4, "scenes": 4,
    "scene_file": 5,
    "scripted": 6,
    "batch": 7,
}
# io may use only these.
IO_ALLOWED = {"io", "geometry", "data"}


def root_reexports():
    """Name -> module for every `pub use module::{...}` / `pub use module::Name` in lib.rs."""
    text = open(os.path.join(ROOT, "lib.rs"), encoding="utf-8").read()
    out = {}
    for m in re.finditer(r"pub use (\w+)::\{([^}]*)\};", text):
        for name in re.findall(r"\w+", m.group(2)):
            out[name] = m.group(1)
    for m in re.finditer(r"pub use (\w+)::(\w+);", text):
        out[m.group(2)] = m.group(1)
    return out


def main():
    reexports = root_reexports()
    bad = []
    for dirpath, _, files in os.walk(ROOT):
        for f in sorted(files):
            if not f.endswith(".rs"):
                continue
            path = os.path.join(dirpath, f)
            rel = os.path.relpath(path, ROOT)
            top = rel.split(os.sep)[0].removesuffix(".rs")
            if top not in RANK:
                continue
            for no, line in enumerate(open(path, encoding="utf-8"), 1):
                if line.lstrip().startswith("//"):
                    continue
                for m in re.finditer(r"crate::(\w+)", line):
                    target = reexports.get(m.group(1), m.group(1))
                    if target not in RANK or target == top:
                        continue
                    up = RANK[target] > RANK[top]
                    if top == "io" and target not in IO_ALLOWED:
                        up = True
                    if up:
                        bad.append(f"core/src/{rel}:{no}: {top} uses {target}: {line.strip()}")
    if bad:
        print("layering violations (ARCHITECTURE.md, 'Layers inside viscera'):")
        print("\n".join(bad))
        sys.exit(1)
    print("layers: no module names a layer above its own")


if __name__ == "__main__":
    main()
