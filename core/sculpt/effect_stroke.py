"""An effect (twist, bend, rotate) applied over time to a closed mesh, refined where it stretches.

:class:`EffectStroke` keeps the mesh in an :class:`curlsculpt.core.sculpt.editable.EditableMesh`
and does a step's work in numba kernels: the exact flow of every vertex
(:mod:`curlsculpt.core.flow.effect_flow_kernels`), the longest-edge bisection of the edges the effect
stretched (:mod:`curlsculpt.core.sculpt._effect_split_kernels`) and the coarsening of what the stroke made
(:meth:`EditableMesh.collapse_around`), all in place.  A step therefore costs one pass over the
vertices and one over the faces, plus work in proportion to the edits.
"""
from __future__ import annotations

import numpy as np

from curlsculpt.core.flow import effect_flow_kernels
from curlsculpt.core.flow.effects import Effect
from curlsculpt.core.geometry.mesh import as_faces, as_vertices, require_closed_manifold
from curlsculpt.core.sculpt import _effect_split_kernels
from curlsculpt.core.sculpt._remesh_kernels import NO_BAND, SplitStretch
from curlsculpt.core.sculpt.editable import EditableMesh
from curlsculpt.core.tool.sdf import SphereSDF, tool_at_pose

#: The stand-in tool of the coarsening and the split: ``collapse_around``
#: evaluates a tool's band only between its ``fine`` and ``outside``
#: lengths, and an effect stroke passes them equal, and the split's loop
#: reads it only for the session's rule; so its distance is never evaluated.
_NO_TOOL = tool_at_pose(SphereSDF(1.0), np.zeros(3), np.eye(3))


class EffectStroke:
    """An effect applied over time to a closed mesh, refined where edges stretch.

    The shape at time ``t`` is the exact flow of the stroke's rest shape
    (the mesh when the stroke began): every vertex, old or new, sits at
    ``effect.flow(rest, t)``.  A vertex made by splitting an edge gets the
    midpoint of its edge's rest positions and that point's flow, so it lies
    on the exact deformed surface, like a replayed vertex of a tool stroke.

    Parameters
    ----------
    vertices : (n, 3) float64, faces : (m, 3) int64
        Closed, manifold, outward-oriented target.
    effect : Effect
    split_length : float or None
        Edges longer than this (scene units) with an end the effect turns
        are split after every step, by longest-edge bisection; None: never
        split.
    max_triangles : int
        The stroke's triangle budget: no split makes the mesh more than this
        many triangles (``capped`` says when it bit; the splits it stopped
        leave the mesh conforming, with those edges still long).
    stretch_ratio : float or None
        Split only edges the effect stretched: longer than ``split_length``
        *and* than this many times their own rest length (default 1.02:
        lengthened at all, beyond a margin).  A statue's own long edges,
        which a bend carries along unstretched, stay whole (a bend of the
        75k-triangle bunny split every edge over the limit: 250k
        triangles).  Splitting still stops, since a half edge halves both
        lengths while the split length stays.  None: every edge over
        ``split_length``.
    coarsen_ratio : float or None
        After each step's splits, collapse the edges between vertices this
        stroke made that are shorter than this fraction of
        ``split_length`` (where the effect compresses what it refined),
        when no triangle turns more than ``coarsen_turn_deg`` and no new
        edge exceeds ``0.8 x split_length``; merged vertices go to the
        exact flow of their rest positions.  None: no coarsening.
    coarsen_turn_deg : float
    coarsen_every : int
        Coarsen after every this many steps that split (default 4).  Each
        look costs a pass over every short edge the stroke made, most of
        which stay too long to merge or too curved from one step to the
        next: every 4th step does the same work as every step for a quarter
        of the time (a twist of the 36k-triangle man: 60,390 triangles
        coarsening every step, see the tests for every 4th).

    Attributes
    ----------
    vertices, rest : (n, 3) float64, faces : (m, 3) int64
        Views of the stroke's buffers: the next :meth:`advance` rewrites
        them in place (copy what must outlive it).
    t : float, the time the effect has acted
    splits, collapses : int, the edges split and collapsed so far
    capped : bool, whether ``max_triangles`` stopped the splitting
    """

    def __init__(self, vertices, faces, effect: Effect, split_length: float | None = None,
                 max_triangles: int = 2_000_000, stretch_ratio: float | None = 1.02,
                 coarsen_ratio: float | None = 0.45, coarsen_turn_deg: float = 5.0, coarsen_every: int = 4):
        if not isinstance(effect, Effect):
            raise TypeError(f"effect must be a curlsculpt.core.flow.effects.Effect, got {type(effect).__name__}")
        if split_length is not None and not (np.isfinite(split_length) and split_length > 0):
            raise ValueError(f"split_length must be a positive length or None, got {split_length!r}")
        rest = as_vertices(vertices)
        faces = as_faces(faces, len(rest))
        require_closed_manifold(rest, faces, "target")
        if int(max_triangles) != max_triangles or max_triangles < 1:
            raise ValueError(f"max_triangles must be a positive integer, got {max_triangles!r}")
        if stretch_ratio is not None and not (np.isfinite(stretch_ratio) and stretch_ratio >= 1):
            raise ValueError(f"stretch_ratio must be a number >= 1 or None, got {stretch_ratio!r}")
        if coarsen_ratio is not None and not (np.isfinite(coarsen_ratio) and 0 < coarsen_ratio < 0.8):
            raise ValueError(f"coarsen_ratio must be in (0, 0.8) or None, got {coarsen_ratio!r}")
        if not (np.isfinite(coarsen_turn_deg) and 0 < coarsen_turn_deg < 90):
            raise ValueError(f"coarsen_turn_deg must be an angle in (0, 90) degrees, got {coarsen_turn_deg!r}")
        self.effect = effect
        self.split_length = split_length
        self.max_triangles = int(max_triangles)
        self.stretch_ratio = stretch_ratio
        self.coarsen_ratio = coarsen_ratio
        self.coarsen_turn_deg = float(coarsen_turn_deg)
        if int(coarsen_every) != coarsen_every or coarsen_every < 1:
            raise ValueError(f"coarsen_every must be a positive integer, got {coarsen_every!r}")
        self.coarsen_every = int(coarsen_every)
        self._mesh = EditableMesh(rest, faces)
        #: The stroke's own vertices are the rows from here on: splits
        #: append, and a collapse (only ever between two of them) fills its
        #: hole with the last row, which is one of them too.
        self._first_made = len(rest)
        self._moving = np.zeros(self._mesh._V.shape[0], np.uint8)
        self.t = 0.0
        self.splits = 0
        self.collapses = 0
        self.capped = False
        self._split_steps = 0

    @property
    def vertices(self) -> np.ndarray:
        return self._mesh.vertices

    @property
    def rest(self) -> np.ndarray:
        return self._mesh.rest

    @property
    def faces(self) -> np.ndarray:
        return self._mesh.faces

    def advance(self, dt: float) -> int:
        """Move on by ``dt`` (either sign); returns the number of edges split."""
        if not np.isfinite(dt):
            raise ValueError(f"dt must be a finite time, got {dt!r}")
        self.t += float(dt)
        mesh = self._mesh
        args = self.effect.kernel_args(self.t)
        moving = effect_flow_kernels.flow_rows(mesh._R, mesh._V, len(mesh.vertices), self._moving, args)
        if self.split_length is None or dt == 0 or moving == 0:
            return 0
        if len(mesh.faces) >= self.max_triangles:
            self.capped = True
            return 0
        split = float(self.split_length)
        ratio2 = 0.0 if self.stretch_ratio is None else float(self.stretch_ratio) ** 2
        total = 0
        budget = (self.max_triangles - len(mesh.faces)) // 2     # a split adds two triangles
        while True:
            room = max(256, len(mesh.vertices) // 16)
            mesh.reserve(room, 2 * room)
            if self._moving.shape[0] < mesh._V.shape[0]:
                grown = np.zeros(mesh._V.shape[0], np.uint8)
                grown[:self._moving.shape[0]] = self._moving
                self._moving = grown
            nv, nf, k, full = _effect_split_kernels.split_stretched(
                mesh._buffers(), len(mesh.vertices), len(mesh.faces),
                SplitStretch(split * split, ratio2, self._moving, *args), _NO_TOOL, NO_BAND, budget - total)
            mesh._set_counts(nv, nf)
            total += k
            if not full:
                break
            if total >= budget:               # the budget stopped it, not a buffer
                self.capped = True
                break
        if total:
            self.splits += total
            self._split_steps += 1
            if self._split_steps % self.coarsen_every == 0:
                self._coarsen(args)
        return int(total)

    def _coarsen(self, args) -> None:
        """Collapse the short edges between vertices this stroke made (``coarsen_ratio``)."""
        mesh = self._mesh
        if self.coarsen_ratio is None or len(mesh.vertices) - self._first_made < 2:
            return
        split = float(self.split_length)
        short = self.coarsen_ratio * split
        # The collapse looks at the edges between its seeds: seed it with the
        # ends of the short edges between made vertices (a pass over the face
        # rows), not with every made vertex (a corner-list walk of each).
        seeds = _effect_split_kernels.short_edge_ends(mesh.vertices, mesh.faces, self._first_made, short * short,
                                                mesh._vmark)
        if len(seeds) < 2:
            return
        fine = 0.8 * split
        merged, count = mesh.collapse_around(seeds, short, _NO_TOOL, 0.0, fine, fine,
                                             max_normal_turn_deg=self.coarsen_turn_deg)
        if count:
            effect_flow_kernels.flow_index(mesh._R, mesh._V, merged, args)
            self.collapses += count
