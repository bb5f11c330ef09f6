"""CurlSculpt's engine: curl-field, volume-preserving deformation of closed meshes.

The public API, importable from here (each name is loaded on first use, so
``import curlsculpt.core`` stays cheap)::

    from curlsculpt.core import SculptSession, Remesher, Pose, make_tool, load_target

Layers, each importing only those below it (import-linter contracts in
``pyproject.toml``; see ``docs/layout.md``):

- ``geometry``: mesh measures, validation, file io, shapes;
- ``tool``: the tool's signed distance, tool specs and the mesh library;
- ``flow``: the curl field, tool motion, path-line integration, global effects;
- ``sculpt``: the editable mesh, band culling, the session, the remesher, stats;
- ``scenes`` and ``scene_file``: headless strokes and scene files;
- ``studies``, beside the engine (geometry, tool, flow, sculpt and the scenes never import it):
  benchmarks and the paper's evidence;
- ``scene_registry``: every named scene (``curlsculpt run NAME``).

This package never imports Qt or pyvista: everything here runs headless on
numpy arrays.
"""
from __future__ import annotations

import importlib

#: Public name -> the module that defines it.
_API = {
    "SculptSession": "curlsculpt.core.sculpt.session",
    "ToolInsideTargetError": "curlsculpt.core.sculpt.session",
    "StepStats": "curlsculpt.core.sculpt.stats",
    "Remesher": "curlsculpt.core.sculpt.remesher",
    "EditableMesh": "curlsculpt.core.sculpt.editable",
    "Pose": "curlsculpt.core.flow.motion",
    "Effect": "curlsculpt.core.flow.effects",
    "EffectStroke": "curlsculpt.core.sculpt.effect_stroke",
    "effect_for": "curlsculpt.core.flow.effects",
    "EFFECTS": "curlsculpt.core.flow.effects",
    "ToolSpec": "curlsculpt.core.tool.spec",
    "make_tool": "curlsculpt.core.tool.spec",
    "SphereSDF": "curlsculpt.core.tool.sdf",
    "SignedDistanceGrid": "curlsculpt.core.tool.sdf",
    "load_tool": "curlsculpt.core.tool.library",
    "load_target": "curlsculpt.core.tool.library",
    "tool_names": "curlsculpt.core.tool.library",
    "target_names": "curlsculpt.core.tool.library",
    "load_mesh": "curlsculpt.core.geometry.io",
    "save_mesh": "curlsculpt.core.geometry.io",
    "MeshError": "curlsculpt.core.geometry.mesh",
    "signed_volume": "curlsculpt.core.geometry.mesh",
    "self_intersections": "curlsculpt.core.geometry.mesh",
}

__all__ = sorted(_API)


def __getattr__(name: str):
    try:
        module = _API[name]
    except KeyError:
        raise AttributeError(f"module 'curlsculpt.core' has no attribute {name!r}") from None
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
