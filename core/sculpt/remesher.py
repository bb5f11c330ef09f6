"""Per-frame adaptive remeshing of a sculpt session (paper section 4; docs/remeshing.md).

After every engaged frame, :class:`Remesher` splits the edges that grew too
long around the vertices that moved, places each new vertex exactly on the
deformed surface by replaying its rest position through the recorded motion,
and optionally collapses edges that became too short.

Split length
------------
An edge splits when its current length exceeds

* ``stretch_ratio x base_length``: ``base_length`` is the median edge length
  of the target when the session started (the "rest length" of its
  tessellation; a ratio of each edge's own rest length cannot be used, since
  halving an edge halves both lengths and a stretch above the ratio would
  never stop splitting), or
* ``detail_size`` (absolute, scene units), when set, or
* ``feature_size`` (the tool's SDF spacing by default) for edges whose
  midpoint lies inside the tool's band ``d < R`` at the current pose, when
  ``band_detail`` is on: the slab is refined ahead of the contact so that
  a foot's toes print.

Coarsening and budgets
----------------------
Splits only add triangles; a drag leaves a trail of fine triangles behind
the tool (sheared, refined under it) where the result is flat.  With
``coarsen_ratio`` set, each frame ends by collapsing, in a ring clear of
the tool's reach and behind it (:meth:`Remesher.trail`: where the tool just
passed and nothing moves any more), the edges shorter than
``coarsen_ratio x base_length`` whose surroundings
are flat (every triangle around both ends within ``coarsen_flat_deg`` of
the edge's own, and none turning more than ``coarsen_turn_deg`` under the
collapse) and
whose new edges stay below ``coarsen_new_edge`` times the split length (so
splits and collapses never undo each other), leaving no triangle with an
angle under ``coarsen_min_angle_deg``.  Merged vertices are placed by
replay, on the exact surface.  Two triangle budgets end a stroke cleanly
when reached (:attr:`Remesher.stop_reason`): ``max_triangles`` for the
target (the session) and ``stroke_triangles`` for what one stroke may add.

Placement
---------
``placement="replay"`` (default): a new vertex's rest position is the
midpoint of its edge's rest positions, and its current position that rest
point carried through every recorded frame (frames whose swept band the
point never reached are skipped inside the kernel).  It lies on the exact
deformed surface, which has exactly the rest volume.
``placement="midpoint"``: the midpoint of the current positions; the
polyhedron, hence its volume, is unchanged by the split, but the surface
drifts away from the exact deformed one.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from curlsculpt.core.constants import (
    FLIP_EVERY,
    FOLD_STOP_FRACTION,
    FOLD_STOP_MIN,
    INSIDE_MARGIN_R,
    REPLAY_CHUNK,
    REPLAY_CHUNK_MAX,
    REPLAY_MIN_ANGLE_DEG,
    REPLAY_MIN_NORMAL_COS,
    TRAIL_MARGIN_SPLITS,
)
from curlsculpt.core.geometry.crossings import find_crossings
from curlsculpt.core.geometry.mesh import as_faces, as_vertices, median_edge_length
from curlsculpt.core.sculpt.editable import EditableMesh
from curlsculpt.core.sculpt import _culling_kernels
from curlsculpt.core.tool import distance_kernels as _tool_kernels
from curlsculpt.core.tool.sdf import SphereSDF, tool_at_pose

PLACEMENTS = ("replay", "midpoint")

#: The session's triangle budget (``Remesher.max_triangles``, ``run --max-triangles``).
DEFAULT_MAX_TRIANGLES = 2_000_000
#: What one stroke may add (``Remesher.stroke_triangles``, ``run --stroke-triangles``).
DEFAULT_STROKE_TRIANGLES = 1_000_000
#: Trail coarsening's collapse length, a fraction of the base length (``run --coarsen``).
DEFAULT_COARSEN_RATIO = 0.7

#: The stand-in tool of a split with no band: ``split_around`` evaluates a
#: tool's distance only between its ``fine`` and ``outside`` lengths, and
#: :func:`split_longer_than` passes them equal.
_NO_TOOL = tool_at_pose(SphereSDF(1.0), np.zeros(3), np.eye(3))


def split_longer_than(vertices: np.ndarray, faces: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Split every edge longer than ``length`` by longest-edge bisection (the remesher's split).

    The split of :meth:`EditableMesh.split_around` seeded at every vertex,
    with one split length everywhere (no tool band): a long edge is split
    once it is the longest edge of both its faces (Rivara's longest-edge
    propagation path), so no T-junction is made, and every new vertex is an
    edge midpoint, so the surface (and its volume) is unchanged.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64, closed, manifold and outward oriented (not checked)
    length : float, positive

    Returns
    -------
    vertices : (n', 3) float64, the input vertices first (same indices), then the new ones
    faces : (m', 3) int64
    """
    vertices, faces = as_vertices(vertices), as_faces(faces, len(vertices))
    if not (isinstance(length, (int, float, np.integer, np.floating)) and np.isfinite(length) and length > 0):
        raise ValueError(f"length must be a positive number, got {length!r}")
    mesh = EditableMesh(vertices, faces)
    mesh.split_around(np.arange(len(vertices), dtype=np.int64), _NO_TOOL, 0.0, float(length), float(length),
                      np.iinfo(np.int64).max // 4)
    return mesh.vertices.copy(), mesh.faces.copy()


def _number(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating))


@dataclass(frozen=True)
class RemeshSettings:
    """What :class:`Remesher` is asked to do; validated once, on construction.

    Attributes
    ----------
    feature_size : float
        Finest edge length inside the tool's band (scene units).
    stretch_ratio : float
        Split edges longer than this many times the base length (> 1).
    detail_size : float, optional
        Absolute split length (scene units); the smaller limit wins.
    band_detail : bool
        Refine inside the tool's band down to ``feature_size``.
    collapse_ratio : float or None
        Collapse edges shorter than this fraction of the base length in
        moved regions (None: never collapse, and no coarsening either).
    placement : ``"replay"`` or ``"midpoint"``
    max_triangles : int
        The session's budget: no splits once the target has this many
        triangles (a guard that keeps the window responsive; ``capped``
        turns True when it bites, and the stroke stops).
    stroke_triangles : int or None
        The stroke's budget: one stroke may add at most this many triangles
        (net of its collapses) before it stops with a reason; None: only
        ``max_triangles`` limits it.
    coarsen_ratio : float or None
        Coarsen the tool's trail (module docstring): collapse flat edges
        shorter than this fraction of the base length (0 < ratio < 1;
        None: no coarsening).
    coarsen_turn_deg : float
        A coarsening collapse may turn no triangle's normal by more than
        this (degrees, 0 < angle < 90): the shape the fine edges carry stays.
    coarsen_flat_deg : float
        ... and needs a flat patch: every triangle around both ends within
        this many degrees of the edge's first triangle.
    coarsen_new_edge : float
        A coarsening collapse's new edges must stay below this fraction of
        the outside split length (0 < fraction <= 1).
    coarsen_min_angle_deg : float
        ... and every triangle it leaves must keep its smallest angle above
        this (degrees): coarse triangles that the tool reaches again are
        advected before they are split, and slivers fold first.
    base_length : float, optional
        The base length (scene units).  By default the median edge length of
        the session's rest mesh when it starts; a session that continues from
        an already refined shape should pass the target's original one, or
        the split length shrinks to the refined region's edges and every
        edge elsewhere is split at once (see
        ``test_new_session_on_a_refined_print_keeps_the_split_length``).
    flips : bool
        After splitting and collapsing, flip edges of badly shaped
        triangles around the moved vertices (see
        :func:`curlsculpt.core.sculpt._flip_kernels.flip_edges`).  Without flips, a deep drag shears
        triangles into needles that splits and collapses only multiply.
    replay_budget : int or None
        The most point-substeps of RK4 the placements by replay of one session frame may integrate
        (its new vertices, its merged ones, its coarsening's).  The vertices are replayed in the
        order they were made, in chunks (``constants.REPLAY_CHUNK`` points first), until the
        frame's budget is spent; the rest stay at their edges' midpoints, on the piecewise-linear surface, as a replay fallback does
        (``Remesher.deferred`` counts them).  A new vertex is replayed through every recorded frame
        that reaches it, so where the surface folds faster than splitting resolves it (thousands
        of new vertices a frame, each through the stroke's frames) replay alone took 150-300 ms of a
        frame.  It applies in the frames of a step with a work budget only
        (``SculptSession.step(..., work_budget=...)``, :meth:`Remesher.new_frame`): the window's
        live strokes, not its scene files and demos, nor headless runs.  None (the default): no
        budget, every new vertex is replayed; the window sets ``constants.WINDOW_REPLAY_BUDGET``.
    split_budget : int or None
        The most edges one session frame may split (all its parts together).  Past it the frame's
        remaining long edges wait for the next frame, whose split pass finds them again (the
        bisection is conforming after every split, so the mesh is whole wherever it stops), and
        the stroke goes on (``Remesher.split_deferred`` counts the frames).  The splits' own work
        (bisection, collapses, flips around them) follows their count.  None (the default): no
        budget; the window sets ``constants.WINDOW_SPLIT_BUDGET``.  Like ``replay_budget``, in the
        frames of a step with a work budget only.

    Raises
    ------
    ValueError
        A value out of its range, quoting what was received.
    """

    feature_size: float
    stretch_ratio: float = 1.5
    detail_size: float | None = None
    band_detail: bool = False
    collapse_ratio: float | None = 0.25
    placement: str = "replay"
    flips: bool = True
    max_triangles: int = DEFAULT_MAX_TRIANGLES
    base_length: float | None = None
    stroke_triangles: int | None = DEFAULT_STROKE_TRIANGLES
    coarsen_ratio: float | None = DEFAULT_COARSEN_RATIO
    coarsen_turn_deg: float = 5.0
    coarsen_new_edge: float = 0.7
    coarsen_flat_deg: float = 15.0
    coarsen_min_angle_deg: float = 20.0
    replay_budget: int | None = None
    split_budget: int | None = None

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        feature_size, stretch_ratio, detail_size = self.feature_size, self.stretch_ratio, self.detail_size
        if not (np.isfinite(feature_size) and feature_size > 0):
            raise ValueError(f"feature_size must be a positive length, got {feature_size!r}")
        if not (np.isfinite(stretch_ratio) and stretch_ratio > 1):
            raise ValueError(f"stretch_ratio must be a number > 1, got {stretch_ratio!r}")
        if detail_size is not None and not (np.isfinite(detail_size) and detail_size > 0):
            raise ValueError(f"detail_size must be a positive length or None, got {detail_size!r}")
        collapse_ratio = self.collapse_ratio
        if collapse_ratio is not None and not (0 < collapse_ratio < 0.5):
            raise ValueError(f"collapse_ratio must be in (0, 0.5) or None, got {collapse_ratio!r}")
        if self.placement not in PLACEMENTS:
            raise ValueError(f"placement must be one of {PLACEMENTS}, got {self.placement!r}")
        put("feature_size", float(feature_size))
        put("stretch_ratio", float(stretch_ratio))
        put("band_detail", bool(self.band_detail))
        put("flips", bool(self.flips))
        max_triangles, stroke_triangles = self.max_triangles, self.stroke_triangles
        if int(max_triangles) != max_triangles or max_triangles < 1:
            raise ValueError(f"max_triangles must be a positive integer, got {max_triangles!r}")
        put("max_triangles", int(max_triangles))
        if stroke_triangles is not None and (int(stroke_triangles) != stroke_triangles or stroke_triangles < 1):
            raise ValueError(f"stroke_triangles must be a positive integer or None, got {stroke_triangles!r}")
        put("stroke_triangles", None if stroke_triangles is None else int(stroke_triangles))
        coarsen_ratio, turn, new_edge = self.coarsen_ratio, self.coarsen_turn_deg, self.coarsen_new_edge
        if coarsen_ratio is not None and not (_number(coarsen_ratio) and 0 < coarsen_ratio < 1):
            raise ValueError(f"coarsen_ratio must be in (0, 1) or None, got {coarsen_ratio!r}")
        if not (_number(turn) and 0 < turn < 90):
            raise ValueError(f"coarsen_turn_deg must be an angle in (0, 90) degrees, got {turn!r}")
        if not (_number(new_edge) and 0 < new_edge <= 1):
            raise ValueError(f"coarsen_new_edge must be in (0, 1], got {new_edge!r}")
        put("coarsen_ratio", None if coarsen_ratio is None else float(coarsen_ratio))
        put("coarsen_turn_deg", float(turn))
        flat, min_angle = self.coarsen_flat_deg, self.coarsen_min_angle_deg
        if not (_number(flat) and 0 < flat < 90):
            raise ValueError(f"coarsen_flat_deg must be an angle in (0, 90) degrees, got {flat!r}")
        put("coarsen_flat_deg", float(flat))
        if not (_number(min_angle) and 0 <= min_angle < 60):
            raise ValueError(f"coarsen_min_angle_deg must be an angle in [0, 60) degrees, got {min_angle!r}")
        put("coarsen_min_angle_deg", float(min_angle))
        put("coarsen_new_edge", float(new_edge))
        budget = self.replay_budget
        if budget is not None and not (_number(budget) and int(budget) == budget and budget > 0):
            raise ValueError(f"replay_budget must be a positive integer (point-substeps) or None, got {budget!r}")
        put("replay_budget", None if budget is None else int(budget))
        budget = self.split_budget
        if budget is not None and not (_number(budget) and int(budget) == budget and budget > 0):
            raise ValueError(f"split_budget must be a positive integer (splits a frame) or None, got {budget!r}")
        put("split_budget", None if budget is None else int(budget))
        base_length = self.base_length
        if base_length is not None and not (_number(base_length) and np.isfinite(base_length) and base_length > 0):
            raise ValueError(f"base_length must be a positive length or None, got {base_length!r}")
        put("base_length", None if base_length is None else float(base_length))


def flip_seeds_after_renumbering(vertices: np.ndarray, seeds: np.ndarray, seeds_at: np.ndarray,
                                 merged: np.ndarray) -> np.ndarray:
    """The flip seeds that still name the vertices chosen, after a collapse renumbered the mesh.

    A collapse fills the rows of the vertices it removes with the last live
    rows (``EditableMesh.collapse_around``), so an index chosen before it may
    name another vertex after it: after a stroke-end backstop the last rows
    are the vertices it made, wherever its region was, and flips there made
    crossings far from the tool, outside every region the checks look at
    (soak seed 11, stroke 83: 4 pairs 1.48 from the fist).  A seed is kept
    where its row still holds the position it had when it was chosen (a
    vertex that moved in collapsed or was placed again has another); the
    collapse's ``merged`` vertices, already renumbered, are added.

    Parameters
    ----------
    vertices : (n, 3) float64, after the collapse
    seeds : (k,) int64, indices chosen before it
    seeds_at : (k, 3) float64, their positions then
    merged : (t,) int64, the collapse's merged vertices (indices after it)

    Returns
    -------
    (j,) int64, seeds that name the same vertex as before, then ``merged``
    """
    live = seeds < len(vertices)
    same = np.zeros(len(seeds), dtype=bool)
    same[live] = np.all(vertices[seeds[live]] == seeds_at[live], axis=1)
    return np.concatenate([seeds[same], np.asarray(merged, dtype=np.int64)])


class Remesher:
    """Split/collapse glue called by :class:`curlsculpt.core.sculpt.session.SculptSession` each frame.

    Parameters
    ----------
    feature_size : float or RemeshSettings
        Finest edge length inside the tool's band (scene units), or the
        whole settings.
    **overrides
        Fields of :class:`RemeshSettings` (all but ``feature_size``), which
        lists them and their defaults; with a ``RemeshSettings`` they
        replace its own.

    Attributes
    ----------
    settings : RemeshSettings
        As given.  Each of its fields is also an attribute of the remesher,
        which it may change as it runs (``base_length`` is fixed by
        :meth:`attach` when None).
    """

    def __init__(self, feature_size: float | RemeshSettings, **overrides):
        if isinstance(feature_size, RemeshSettings):
            settings = dataclasses.replace(feature_size, **overrides) if overrides else feature_size
        else:
            settings = RemeshSettings(feature_size, **overrides)
        self.settings = settings
        for field in dataclasses.fields(settings):     # the remesher's own copies (base_length: see attach)
            setattr(self, field.name, getattr(settings, field.name))
        self.n_flips = 0
        self._flip_phase = 0
        #: Milliseconds spent in each of the remesher's own stages (``split``, ``collapse``, ``flip``,
        #: ``coarsen``), all frames together: a caller times one frame's stages by the difference
        #: (the soak does so for its slow ticks).  The replay's placements are in none of them.
        self.stage_ms: dict[str, float] = {"split": 0.0, "collapse": 0.0, "flip": 0.0, "coarsen": 0.0}
        #: The trail starts this many outside split lengths beyond the tool's reach.
        self.trail_margin = TRAIL_MARGIN_SPLITS
        #: Collapses made by coarsening, all strokes together.
        self.coarsened = 0
        #: Coarsening's merged vertices left at their midpoints, their exact
        #: position making triangles cross (:meth:`_undo_crossing_placements`).
        self.coarsen_kept = 0
        self._stroke_start: int | None = None
        self._last_centres: dict[int, np.ndarray] = {}    # each tool's centre at its last coarsening
        self.capped = False
        #: Set (with a reason for the user) in the frame that reaches the
        #: triangle cap or in which replayed vertices fold faster than
        #: splitting resolves them (``constants.FOLD_STOP_FRACTION``): the
        #: session then ends the stroke (:attr:`SculptSession.stroke_stopped`).
        #: Remeshing itself never switches off; :meth:`new_stroke` clears it.
        self.stop_reason: str | None = None
        self.fallbacks = 0
        #: New or merged vertices left at their midpoints because the placement's
        #: ``replay_budget`` was spent, all strokes together.
        self.deferred = 0
        self._replay_left: int | None = None        # what the frame's replay budget has left (None: no budget)
        self._splits_left: int | None = None        # the same for the split budget (:meth:`new_frame`)
        #: Frames whose split budget left long edges for the next, all strokes together.
        self.split_deferred = 0
        #: A replayed vertex may turn an incident triangle's normal at most
        #: this far (cosine) and leave its smallest angle at least this many
        #: degrees; otherwise it stays at its edge's midpoint.
        self.min_normal_cos = REPLAY_MIN_NORMAL_COS
        self.min_angle_deg = REPLAY_MIN_ANGLE_DEG
        #: New or merged vertices inside the tool are put back outside at
        #: this many R from its surface (see :meth:`_push_out_of_tool`).
        self.inside_margin = INSIDE_MARGIN_R
        self.pushed_out = 0

    def new_stroke(self) -> None:
        """Forget the last stroke's stop (called by the session when a stroke begins)."""
        self.stop_reason = None
        self._stroke_start = None
        self._last_centres.clear()

    def split_length(self) -> float:
        """Split length outside the band (scene units)."""
        limit = self.stretch_ratio * self.base_length
        return min(limit, self.detail_size) if self.detail_size is not None else limit

    def collapse_length(self) -> float:
        """Edges shorter than this collapse (scene units; 0 when collapsing is off).

        ``collapse_ratio x base_length``, scaled down by the ratio of the
        finest split length to the outside one when ``band_detail`` is on:
        bisection leaves edges down to about half the split length, and a
        collapse threshold above that would undo the band's refinement
        every frame (split/collapse ping-pong).
        """
        if self.collapse_ratio is None:
            return 0.0
        short = self.collapse_ratio * self.base_length
        if self.band_detail:
            short *= min(1.0, self.feature_size / self.split_length())
        return short

    def _place_by_replay(self, session, new) -> tuple[float, int]:
        """Move the vertices ``new`` (k,) int64 from their midpoints to their replayed positions.

        Does nothing with ``placement="midpoint"``; returns the milliseconds
        spent and how many vertices were tested (all of ``new``, or those the
        ``replay_budget`` reached).  A replayed vertex lies on the exact deformed surface, but
        the neighbouring triangles are chords of it: where the surface bends
        sharply within one edge, the exact point can fold a triangle over.
        Each vertex whose replay would turn an incident triangle's normal by
        more than 60 degrees (against the midpoint placement) or leave it an
        angle under ``min_angle_deg`` stays at its midpoint;
        ``self.fallbacks`` counts them.  Past the budget the rest stay at their
        midpoints untested (``self.deferred``).  The session's volume is updated.
        """
        if self.placement != "replay" or len(new) == 0:
            return 0.0, 0
        t0 = time.perf_counter()
        if self._replay_left is None:
            placed, exact = new, session.replay(session.rest[new])
        else:
            # Chunked, each chunk one replay call: per point the same kernel and frames, so the
            # positions are those of one call, and under the budget the placement is the same.  The
            # first chunk is small; each next one as many points as the budget left pays for at the
            # work per point so far.
            parts, done, size, work = [np.empty((0, 3))], 0, REPLAY_CHUNK, 0
            while done < len(new) and self._replay_left > 0:
                chunk = new[done:done + size]
                before = session.replay_work
                parts.append(session.replay(session.rest[chunk]))
                spent = session.replay_work - before
                self._replay_left -= spent
                work += spent
                done += len(chunk)
                size = int(min(max(1.0, self._replay_left * done / max(work, 1)), REPLAY_CHUNK_MAX))
            placed, exact = new[:done], np.concatenate(parts)
            self.deferred += len(new) - done
        self.fallbacks += session.mesh.place_unless_folding(placed, exact, self.min_normal_cos,
                                                            float(np.cos(np.radians(self.min_angle_deg))))
        self._push_out_of_tool(session, session.vertices, new)
        session.mesh.refresh_volume(new)
        return 1e3 * (time.perf_counter() - t0), len(placed)

    def _push_out_of_tool(self, session, vertices, index):
        """Move vertices ``index`` that ended inside the tool onto its surface.

        A vertex kept at its edge's midpoint (above), or merged at a midpoint
        by a collapse, lies on a chord; where the target wraps the tool the
        chord passes inside it.  Inside the tool the field carries a point
        rigidly with it or not at all, so such a vertex would stay inside for
        good and drag the surface through the tool.  It is put back at
        ``d = inside_margin`` along the distance gradient.
        """
        if len(index) == 0:
            return
        pose = session.pose
        inside = _tool_kernels.points_inside_tool(vertices, np.ascontiguousarray(index, dtype=np.int64),
                                                  session.tool_at_pose())
        if len(inside) == 0:
            return
        local = (vertices[inside] - pose.position) @ pose.rotation
        d, grad = session.tool.evaluate(local)
        bad = d < 0.0
        if bad.any():
            g = grad[bad] @ pose.rotation.T
            g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-300)
            vertices[inside[bad]] += (self.inside_margin * session.R - d[bad])[:, None] * g
            self.pushed_out += int(bad.sum())

    def _split_lengths(self):
        """(fine, outside): the split lengths inside and outside the tool's band.

        Without band detail they are the same, so the split kernel never
        evaluates the tool's distance.
        """
        outside = self.split_length()
        fine = min(self.feature_size, outside) if self.band_detail else outside
        return fine, outside

    def coarsen_length(self) -> float:
        """Flat edges shorter than this are collapsed in the tool's trail (scene units; 0: off)."""
        if self.coarsen_ratio is None or self.collapse_ratio is None:
            return 0.0
        return self.coarsen_ratio * self.base_length

    def trail(self, session, heading: np.ndarray) -> np.ndarray:
        """Indices (k,) int64 of the vertices coarsening looks at: the ring just outside the tool's reach.

        Between ``bounding_radius + R`` plus ``trail_margin`` (2) outside
        split lengths and two split lengths more from the tool's centre (the
        field no longer moves them, nor the neighbours a collapse joins them
        to, nor the triangles between them and the band: it acts only within
        ``R`` of the tool), and behind it: ``heading`` (3,) is the
        way the centre moves (a press's rim, a drag's trail lie behind), so
        they come no nearer while the tool goes on that way and the coarse
        triangles are not dragged into the band again.  Empty for a zero
        heading (the tool turning in place).  Only vertices the sculpting moved are listed (current
        position not the rest one): the target's own tessellation, where
        nothing moved it, is never coarsened.
        """
        reach = session.tool.bounding_radius + session.band_max
        c = np.ascontiguousarray(session.pose.position, dtype=np.float64)
        heading = np.asarray(heading, dtype=np.float64)
        if heading.shape != (3,) or not np.all(np.isfinite(heading)):
            raise ValueError(f"heading must be a finite 3-vector, got {heading!r}")
        if not np.any(heading):
            return np.empty(0, dtype=np.int64)
        inner = reach + self.trail_margin * self.split_length()
        # A split length clear of the reach (so are the neighbours a collapse
        # joins them to), and behind the tool: it moves away from them, so
        # they get no nearer while it goes on this way.  Only what the
        # sculpting moved (or made where it moved): the target's own
        # tessellation elsewhere is the user's and stays.  (One pass: at a
        # press the ball holds most of the mesh and the ring none of it.)
        return _culling_kernels.trail_ring(session.vertices, session.rest, c[0], c[1], c[2], inner,
                                           inner + 2.0 * self.split_length(), heading[0], heading[1], heading[2])

    def _coarsen(self, session) -> tuple[int, float]:
        """Collapse the flat short edges of :meth:`trail`; returns (collapses, ms of the replay placement)."""
        short = self.coarsen_length()
        if short <= 0:
            return 0, 0.0
        centre = np.array(session.pose.position, dtype=np.float64)
        tool = session.active                         # several tools: each its own heading
        last = self._last_centres.get(tool)
        self._last_centres[tool] = centre
        if last is None:                      # the stroke's first frame: no heading yet
            return 0, 0.0
        seeds = self._clear_of_other_tools(session, self.trail(session, centre - last))
        if len(seeds) < 2:
            return 0, 0.0
        longest = self.coarsen_new_edge * self.split_length()
        t_coarsen = time.perf_counter()
        merged, count = session.mesh.collapse_around(seeds, short, session.tool_at_pose(), session.R, longest,
                                                     longest, max_normal_turn_deg=self.coarsen_turn_deg,
                                                     flat_deg=self.coarsen_flat_deg,
                                                     min_angle_deg=self.coarsen_min_angle_deg)
        self.stage_ms["coarsen"] += 1e3 * (time.perf_counter() - t_coarsen)
        self.coarsened += count
        if len(merged) == 0:
            return count, 0.0
        at_midpoint = session.vertices[merged].copy()
        ms = self._place_by_replay(session, merged)[0]
        t0 = time.perf_counter()
        self._undo_crossing_placements(session, merged, at_midpoint)
        return count, ms + 1e3 * (time.perf_counter() - t0)

    def _clear_of_other_tools(self, session, seeds: np.ndarray) -> np.ndarray:
        """``seeds`` without those within ``trail_margin`` split lengths of another tool's reach.

        With several tools (``SculptSession.add_tool``) the trail of the one
        acting may lie in another's band, where the field still moves it.
        """
        tools, poses = session.tools, session.poses
        if len(tools) < 2 or len(seeds) == 0:
            return seeds
        keep = np.ones(len(seeds), dtype=bool)
        active = session.active
        for t, (other, pose) in enumerate(zip(tools, poses)):
            if t == active:
                continue
            clear = other.bounding_radius + session.band_max + self.trail_margin * self.split_length()
            d = session.vertices[seeds] - pose.position
            keep &= np.einsum("ij,ij->i", d, d) >= clear * clear
        return seeds[keep]

    def _undo_crossing_placements(self, session, merged, at_midpoint) -> None:
        """Put back at their midpoints the merged vertices whose replayed position makes triangles cross.

        The collapse's own tests are local (normals, degeneracy); the exact
        position can lie a little off the chord, enough where the trail's
        triangles are thin to make a neighbouring pair cross.  Only the
        faces around the merged vertices are checked, against the faces
        within two rings of them (where a collapse's chords can reach in
        the flat trail), so the cost follows the collapses, not the mesh.
        """
        query = session.mesh.faces_around(merged)
        ring = session.mesh.faces_around(np.unique(session.faces[query]))
        pairs = find_crossings(session.vertices, session.faces, query,
                               session.mesh.faces_around(np.unique(session.faces[ring])))
        if len(pairs) == 0:
            return
        crossing = np.unique(session.faces[np.unique(pairs)])
        back = np.isin(merged, crossing)
        session.vertices[merged[back]] = at_midpoint[back]
        session.mesh.refresh_volume(merged[back])
        self.coarsen_kept += int(back.sum())

    def new_frame(self, budgeted: bool) -> None:
        """Start a session frame's budgets (called by the session before the frame's parts): one budget
        for all its parts' splits, collapses and coarsening; ``budgeted`` False (the frame's step has no
        work budget: headless, a scene file, a demo) turns the replay and split budgets off."""
        self._replay_left = self.replay_budget if budgeted else None
        self._splits_left = self.split_budget if budgeted else None

    def attach(self, session) -> None:
        """Fix the base length, unless given, from the session's rest mesh (called when the session starts)."""
        if self.base_length is None:
            self.base_length = median_edge_length(session.rest, session.faces)

    # ------------------------------------------------------------------
    def __call__(self, session, moved: np.ndarray):
        """Remesh around ``moved`` vertex indices; returns (splits, collapses, ms_remesh, ms_replay).

        Splits are made in place in the session's buffers by one kernel
        (:meth:`EditableMesh.split_around`: longest-edge bisection on the
        corner lists), so a frame costs in proportion to the faces around
        ``moved``.  Collapses are made in place too
        (:meth:`EditableMesh.collapse_after_split`, which then fills the
        holes they leave with the last rows).
        """
        if self.base_length is None:
            self.attach(session)
        if self.stop_reason is not None:
            return 0, 0, 0.0, 0.0
        t0 = time.perf_counter()
        fine, outside = self._split_lengths()
        if self._stroke_start is None:
            self._stroke_start = len(session.faces)
        room = self.max_triangles - len(session.faces)
        stroke_room = (np.inf if self.stroke_triangles is None
                       else self._stroke_start + self.stroke_triangles - len(session.faces))
        budget = int(max(0, min(room, stroke_room) // 2))
        frame_cap = budget if self._splits_left is None else min(budget, max(self._splits_left, 0))
        tool = session.tool_at_pose()
        # The split's pass over the moved vertices also notes their short
        # edges, for the collapse after it (collapse_after_split).
        t_split = time.perf_counter()
        new, any_long, shortest, stopped = session.mesh.split_around(moved, tool, session.R, fine, outside,
                                                                     frame_cap, short=self.collapse_length())
        self.stage_ms["split"] += 1e3 * (time.perf_counter() - t_split)
        if self._splits_left is not None:
            self._splits_left -= len(new)
        if stopped and frame_cap < budget:
            self.split_deferred += 1                # the frame's budget, not the triangles': the next frame goes on
        elif stopped:
            self.capped = True
            if room <= stroke_room:
                self.stop_reason = (f"stroke stopped: {self.max_triangles:,} triangles reached, the most this "
                                    "session refines to (Undo, or Reset, to go on)")
            else:
                self.stop_reason = (f"stroke stopped: it added {self.stroke_triangles:,} triangles, the most one "
                                    "stroke may add (lift the tool and stroke again to go on)")
        need_collapse = shortest < self.collapse_length()
        if not (any_long or need_collapse):
            n_coarse, coarse_ms = self._coarsen(session)
            return 0, n_coarse, 1e3 * (time.perf_counter() - t0) - coarse_ms, coarse_ms
        n_splits = len(new)
        kept = self.fallbacks
        replay_ms, tested = self._place_by_replay(session, new)
        kept = self.fallbacks - kept
        # The fold stop: the surface folds around the tool faster than splitting resolves it.  With
        # the lever band only a mesh tool turned in place deep still does so (docs/remeshing.md,
        # "Fold stop"); without the stop its refinement runs to the stroke's triangle budget.  Of
        # the vertices tested: those past a replay budget were not.
        if tested >= FOLD_STOP_MIN and kept > FOLD_STOP_FRACTION * tested and self.stop_reason is None:
            self.stop_reason = (f"stroke stopped: the surface folds around the tool faster than it can be "
                                f"refined ({kept:,} of {n_splits:,} new vertices would fold a triangle); "
                                "lift the tool or press less deep")
        n_collapses = 0
        if self.flips:
            # Advection shears triangles slowly: each frame looks at a
            # quarter of the moved vertices in turn (and every new one).
            self._flip_phase = (self._flip_phase + 1) % FLIP_EVERY
            seeds = np.concatenate([moved[self._flip_phase::FLIP_EVERY], new])
            seeds_at = session.vertices[seeds] if need_collapse else None    # a collapse may renumber them
        if need_collapse:
            # The seeds are the moved vertices and then the new ones; only the
            # new ones moved since the split (placed by replay).
            t_collapse = time.perf_counter()
            numbering = session.mesh.renumbered
            merged, n_collapses = session.mesh.collapse_after_split(self.collapse_length(), tool, session.R,
                                                                    fine, outside)
            self.stage_ms["collapse"] += 1e3 * (time.perf_counter() - t_collapse)
            if len(merged):
                replay_ms += self._place_by_replay(session, merged)[0]
            if self.flips and session.mesh.renumbered != numbering:
                seeds = flip_seeds_after_renumbering(session.vertices, seeds, seeds_at, merged)
        if self.flips:
            seeds = seeds[seeds < len(session.vertices)]
            t_flip = time.perf_counter()
            self.n_flips += session.mesh.flip_edges(seeds)
            self.stage_ms["flip"] += 1e3 * (time.perf_counter() - t_flip)
        # Coarsening last: its collapses renumber vertices, and the flips'
        # seeds (this frame's new vertices, appended last, are the first to
        # be moved into the holes) must be looked at before that.
        n_coarse, coarse_ms = self._coarsen(session)
        n_collapses += n_coarse
        replay_ms += coarse_ms
        remesh_ms = 1e3 * (time.perf_counter() - t0) - replay_ms
        return n_splits, n_collapses, remesh_ms, replay_ms
