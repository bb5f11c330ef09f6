"""The scale check of a tool file: a tool in other units than its target is brought to the target's scale.

A mesh file carries no units.  A closed scan 127 units across (a hand tool
scanned in millimetres) pressed into the unit slab (2 across, a tool there
is 0.6) is two hundred times too large: its print depth, a third of its
height capped at 0.15, is less than its distance grid's spacing, so it
printed nothing and said nothing (``print depth 0.0000 of 0.1500
pressed``).

Decision: a tool file whose longest side differs from the size of a tool
in the target's scene (:func:`scene_tool_size`: the library's 0.6 times
the target's unit, ``curlsculpt.core.scenes.scene_unit``) by more than
:data:`SCALE_MISMATCH` times either way is scaled, about its centre, to
that size, and a message says so and by how much.  It is not refused: the
shape is what the user chose, only its units are unknown.  A size given
explicitly (``--tool-size``) is used as given, and the library tools are
always built at their library size times the unit already.
"""
from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np

from curlsculpt.core.tool.library import TOOL_ALIASES, TOOLS, load_tool

#: A tool file whose size differs from :func:`scene_tool_size` by more than this factor
#: (larger or smaller) is brought to that size.
SCALE_MISMATCH = 10.0


class ToolScale(NamedTuple):
    """What the scale check decided for a tool.

    Attributes
    ----------
    size : float or None
        The longest side to build the tool at, scene units; None: as it is
        (a library tool, or a file within :data:`SCALE_MISMATCH` of the scene).
    factor : float
        ``size`` over the file's own longest side (1.0 when kept).
    message : str or None
        What was done, in words for the user (None when nothing was).
    """

    size: float | None
    factor: float
    message: str | None


#: The check's answer when the tool keeps its size.
KEPT = ToolScale(None, 1.0, None)


def scene_tool_size(unit: float) -> float:
    """The longest side of a tool in a scene of ``unit`` (the library's default size, 0.6, times it)."""
    if isinstance(unit, bool) or not isinstance(unit, (int, float, np.integer, np.floating)):
        raise TypeError(f"unit must be a positive number, got {type(unit).__name__}")
    if not (np.isfinite(unit) and unit > 0):
        raise ValueError(f"unit must be a positive number, got {unit!r}")
    return TOOLS["sphere"].default_size * float(unit)


def is_tool_file(name) -> bool:
    """Whether ``name`` is a mesh file rather than a library tool's name."""
    if not isinstance(name, (str, os.PathLike)):
        return False
    key = os.fspath(name)
    return TOOL_ALIASES.get(key, key) not in TOOLS


def check_tool_scale(name: str, longest: float, unit: float, target_extent: float) -> ToolScale:
    """The size to build a tool file at so that it suits its target.

    Parameters
    ----------
    name : str
        The tool's name, for the message.
    longest : float
        The file's longest bounding-box side, in its own units (> 0).
    unit : float
        The target's unit (``curlsculpt.core.scenes.scene_unit``, a power of ten).
    target_extent : float
        The target's longest bounding-box side, scene units, for the message.

    Returns
    -------
    ToolScale
        :data:`KEPT` when ``longest`` is within :data:`SCALE_MISMATCH` of
        :func:`scene_tool_size`; else that size, the factor and the message.
    """
    reference = scene_tool_size(unit)
    for label, value in (("longest", longest), ("target_extent", target_extent)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise TypeError(f"{label} must be a positive number, got {type(value).__name__}")
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{label} must be a positive number, got {value!r}")
    ratio = float(longest) / reference
    if 1.0 / SCALE_MISMATCH <= ratio <= SCALE_MISMATCH:
        return KEPT
    factor = reference / float(longest)
    times = f"{ratio:.3g} times larger" if ratio > 1 else f"{1.0 / ratio:.3g} times smaller"
    message = (f"tool {name} scaled by {factor:.4g} to {reference:.4g} across: its file is {longest:.4g} "
               f"across, {times} than a tool for this target ({reference:.4g}; the target is "
               f"{target_extent:.4g} across), in other units?")
    return ToolScale(reference, factor, message)


def fit_tool_file(name, unit: float, target_extent: float) -> ToolScale:
    """:func:`check_tool_scale` for tool ``name`` read from its file; :data:`KEPT` for a library tool.

    Raises what :func:`curlsculpt.core.tool.library.load_tool` raises for a
    file that cannot be used as a tool.
    """
    if not is_tool_file(name):
        return KEPT
    mesh = load_tool(name)
    return check_tool_scale(mesh.name, mesh.size, unit, target_extent)


def target_extent(vertices) -> float:
    """The longest bounding-box side of a target, ``vertices : (n, 3) float64``."""
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] == 0:
        raise ValueError(f"vertices must be an (n, 3) array with n > 0, got shape {v.shape}")
    return float(np.ptp(v, axis=0).max())
