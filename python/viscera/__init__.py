"""viscera: real-time soft-tissue deformation (viscoelastic mass-spring-dampers
inside XPBD), from Python.

Build a scene from numpy arrays with :class:`SceneBuilder`, or load one
(:meth:`World.default_scene`, :meth:`World.embedded`, :meth:`World.from_scene_file`),
step it (:meth:`World.step`, :meth:`World.advance`), read its state as numpy
arrays, drive kinematic nodes, loads and tools, and step many worlds in parallel
with :class:`Batch`. Mesh files are read by :func:`load_mesh` and written by
:func:`save_mesh`, :func:`write_vtu` and :func:`write_vtp`. Units are SI.

Every array a call returns is a new copy owned by the caller (see docs/python.md,
"Copies and views"). Every engine error is raised as a subclass of
:class:`VisceraError` (a ``ValueError``) carrying the engine's message.
"""

from ._viscera import (
    Batch,
    BuildError,
    InternalError,
    Material,
    Mesh,
    MeshError,
    OutOfRangeError,
    Pose,
    SceneBuilder,
    SceneFileError,
    Settings,
    Tissue,
    VisceraError,
    World,
    WrongStateError,
    __version__,
    load_mesh,
    parse_mesh,
    save_mesh,
    write_vtp,
    write_vtu,
)

__all__ = [
    "Batch",
    "BuildError",
    "InternalError",
    "Material",
    "Mesh",
    "MeshError",
    "OutOfRangeError",
    "Pose",
    "SceneBuilder",
    "SceneFileError",
    "Settings",
    "Tissue",
    "VisceraError",
    "World",
    "WrongStateError",
    "__version__",
    "load_mesh",
    "parse_mesh",
    "save_mesh",
    "write_vtp",
    "write_vtu",
]
