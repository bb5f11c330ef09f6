"""Tolerances, defaults and numba flags: the one place they live."""

#: numba options for every kernel (the ``_kernels`` modules of each layer).  ``fastmath`` stays
#: off so that the kernels match the numpy references to rounding level.
NUMBA_FLAGS = dict(cache=True, fastmath=False, nogil=True)
NUMBA_PARALLEL_FLAGS = dict(NUMBA_FLAGS, parallel=True)
#: For kernels whose loops should vectorise: numpy's error model, where a float division by
#: zero gives inf or nan instead of raising, so that a division is not a branch.
NUMBA_VECTOR_FLAGS = dict(NUMBA_FLAGS, error_model="numpy")

#: Field falloff profiles for d < R: ``paper`` is w = (1 - d/R)^2, ``smooth``
#: is w = (1 - s)^3 (1 + 3 s) with s = d/R (inside the tool, d < 0, the
#: paper polynomial goes on and the smooth one is mirrored; see
#: ``flow.fields.falloff_weight``).  Integer codes go to the kernels.
FALLOFFS = {"paper": 0, "smooth": 1}
DEFAULT_FALLOFF = "paper"

#: The fields a session can run (``SculptSession(field=...)``, ``field =`` in
#: scene files, ``--field`` on ``run``): ``paper`` is Zeng et al.'s band of
#: one thickness R; ``lever`` widens the band where the motion's lever is
#: long (``flow.fields.LeverBand``), so that what a tool displaces has room
#: to pass.  Table 1 and the paper's figures run ``paper``.
FIELDS = ("paper", "lever")
DEFAULT_FIELD = "lever"
#: The modes a session can sculpt in (``SculptSession(mode=...)``, ``mode =``
#: in scene files, ``--mode`` on ``run drag`` and ``run brush``): ``paper``
#: is the paper's field, which carries what the tool displaces round to its
#: back (a drag leaves no groove); ``carve`` windows the field to the tool's
#: leading side (``flow.fields.CarveWindow``): it pushes but does not pull,
#: so a drag leaves a groove and a lift engaged leaves the print.  The
#: default of the headless drag and brush and the scene files' ``mode``.
MODES = ("paper", "carve")
DEFAULT_MODE = "carve"
#: Carve mode's window falls from 1 to 0 over ``CARVE_RAMP_RATIO * R`` behind
#: the pivot; ahead of the tool ``CARVE_SIDE_SHARE`` of the slip goes aside
#: (1: all of it); the window's return flow runs down towards a line
#: ``CARVE_DROP_BAND * R`` below the tool's lowest point
#: (``flow.fields.CarveWindow``; docs/method.md, "Carve mode").
CARVE_RAMP_RATIO = 3.0
CARVE_BLEND_RATIO = 2.5
CARVE_SIDE_SHARE = 0.5
CARVE_DROP_BAND = 0.0
#: The window's return flow runs towards a floor shaped like a groove: the drop line under the tool,
#: rising to ``CARVE_FLOOR_RATIO`` of the tool's bounding radius at the side (``floor``), with the
#: bottom's width ``sqrt(2 rho floor)`` (a sphere's, for a groove that deep); docs/method.md, "The
#: floor of the return flow".
CARVE_FLOOR_RATIO = 1.0 / 6.0
#: The edge gauge's line lies ``drop`` from the pivot across the motion, towards the tool's underside, faded
#: out (C2) where the sine of the angle between the motion and the tool's up falls below ``CARVE_TILT``
#: (a press: the line of motion itself).
CARVE_TILT = 0.5
#: A motion into the tool's underside (a press) is the paper's field, not carve's: the window becomes
#: ``a + (1 - a) chi``, ``a`` the C2 step of the sine of the motion's angle below the tool's horizontal from
#: ``CARVE_PRESS_FROM`` (0 below it: carve) to ``CARVE_PRESS_FULL`` (1 from it: the paper's field), where
#: the edge gauge's line has faded into the line of motion (``CARVE_TILT``) and the window's edge would push
#: the rim that the press raises up the tool's sides into the tool (docs/method.md, "A press is the paper's
#: field").
CARVE_PRESS_FROM = 0.5
CARVE_PRESS_FULL = 0.866
#: The lever band: ``R(x)^2 = R^2 + D sig(k^2 l^2 / D)``, ``D = R_max^2 - R^2``, ``sig(t) = t / sqrt(1 + t^2)``,
#: ``l = 2 |B| / U`` (the distance from the line of motion, for a drag or a
#: press), slope ``k = LEVER_SLOPE``, and by default ``R_max =
#: LEVER_BAND_RATIO * R`` (at most the tool grid's ``max_band``).  Chosen by
#: ``bench --integrity`` (docs/benchmarks.md, "The lever band").
LEVER_SLOPE = 1.5
LEVER_BAND_RATIO = 3.0
#: The lever band's sole gauge (``fields.sole_gauge``): ``phi = (w . e) (c^2 (r . e) / 2 - R(x) |r_perp|^2 / 4)``,
#: its ring ``c = SOLE_RING * rho`` (rho the tool's bounding radius), where the slip of a turn across the
#: tool's side walls changes sign.  Chosen by the foot turned in place (docs/method.md, "The sole gauge").
SOLE_RING = 0.78
#: The band the library tools' distance grids are built for, in the unit
#: scene (``make_tool(max_band=...)`` in the headless scenes and the app):
#: the lever band's widest at the default R (0.1).
TOOL_GRID_BAND = 0.3

#: A substep may move the tool (or sweep a tool surface point) by at most
#: ``SUBSTEP_FRACTION * R``.
SUBSTEP_FRACTION = 0.25
#: With the lever field an engaged frame whose motion needs more substeps than this (a tool point
#: sweeping more than R / 2) is played as several frames, each remeshed before the next
#: (``SculptSession.most_frame_substeps``): a fast tool stretches the surface beyond what its
#: triangles follow before the remesher sees it (docs/method.md, "Fast strokes").
MOST_FRAME_SUBSTEPS = 2

#: An engaged stroke may not begin with target vertices deeper inside the
#: tool than this fraction of R (``SculptSession.vertices_inside_tool``):
#: inside the tool the field carries material with the tool or not at all,
#: so such a start drags the surface through the tool.
INSIDE_TOLERANCE = 0.01

#: A vertex counts as off the exact deformed surface
#: (``SculptSession.off_surface``) farther than this fraction of the
#: target's size from where replaying its rest position puts it.
OFF_SURFACE_TOLERANCE = 1e-9

#: Tool kinds understood by the kernels.
TOOL_SPHERE = 0
TOOL_GRID = 1

#: Cells of padding a signed-distance grid keeps beyond ``R_max`` so the
#: cubic B-spline support never reaches the grid border inside the band.
SDF_GRID_EXTRA_CELLS = 4
#: Default number of grid cells along the longest side of a tool's box.
SDF_DEFAULT_RESOLUTION = 64
#: Sampling a mesh's distance onto the grid (``tool.sdf._sample_band_distance``):
#: triangles per BVH leaf; exact (to rounding) below ``SDF_EXACT_CELLS``
#: cells of |d|, within ``SDF_TOL_CELLS`` cells above; far nodes searched
#: ``SDF_FAR_SKIP_CELLS`` cells beyond the cap; a grid component's sign is
#: propagated above ``SDF_SIGN_SAFE_CELLS`` cells (must exceed 1/2).
SDF_BVH_LEAF_SIZE = 8
SDF_EXACT_CELLS = 3.0
SDF_TOL_CELLS = 0.015
SDF_FAR_SKIP_CELLS = 6.0
SDF_SIGN_SAFE_CELLS = 0.51

#: Relative area below which a triangle counts as degenerate.
DEGENERATE_AREA_REL = 1e-14

#: Below this many point-substeps (points x substeps of the frames they
#: may reach) the advect kernels run on one thread.  Waking the second
#: thread costs about 0.08 ms when it has slept since the last frame (the
#: GUI's case: the frame is rendered in between), which 2 cores win back
#: from about 3,000 point-substeps on (measured on the sphere tool).
PARALLEL_MIN_WORK = 4_000

#: The engine's cull to the swept band uses a cell index of the vertices on
#: meshes of at least this many vertices, once their topology has stayed the
#: same for this many frames (remeshing renumbers vertices; each rebuild is
#: one O(n) pass).
CULL_INDEX_MIN_VERTICES = 50_000
CULL_INDEX_AFTER_FRAMES = 4

#: A frame in which more than ``FOLD_STOP_FRACTION`` of at least
#: ``FOLD_STOP_MIN`` new vertices stay at their midpoints, because their
#: replayed positions would fold a triangle, ends the stroke (the surface
#: is folding around the tool faster than splitting resolves it, and each
#: further split only feeds the next: a bunny drag 0.1 deep went from 96k
#: to 700k triangles in four frames, 12 s a frame).  Remeshing stays on:
#: the next stroke remeshes.  Healthy strokes keep under 6 % (footprint:
#: 11 of 22,831 in all).  With the lever band (``field = "lever"``) the paper
#: mode's deep bunny and hand drags that used to stop no longer do; a mesh
#: tool turned in place deep still folds so (``bench --integrity``'s
#: spin-foot-270-thin), and so do carve mode's drags deeper than about half
#: the tool's radius at R 0.1 and less (docs/limits.md).
FOLD_STOP_FRACTION = 0.5
FOLD_STOP_MIN = 200

#: Edge flips after remeshing (``sculpt._flip_kernels.flip_edges``): a triangle
#: whose smallest angle is under ``FLIP_TRIGGER_DEG`` gets its edges
#: flipped when the two triangles on the edge are within
#: ``FLIP_PLANAR_DEG`` of coplanar and the flip raises their smallest angle
#: (its cosine drops by at least ``FLIP_GAIN_COS``).
FLIP_TRIGGER_DEG = 30.0
FLIP_PLANAR_DEG = 10.0
FLIP_GAIN_COS = 1e-3
#: A flip's crossing test passes over a pair of triangles sharing one vertex
#: when the other two corners of one lie on the same side of the other's
#: plane, each at least this sine of an angle off it (far from where the
#: pair test's tolerances act), and over a pair sharing none whose boxes
#: are apart (``sculpt._flip_kernels._pair_apart``).
FLIP_APART_SIN = 1e-3
#: Each remeshed frame looks for flips around every ``FLIP_EVERY``-th moved
#: vertex (a different share each frame) and around every new vertex.
FLIP_EVERY = 4

#: The remesher's replay placement (``Remesher._place_by_replay``): a
#: replayed vertex may turn an incident triangle's normal at most this far
#: (cosine) and leave its smallest angle at least this many degrees;
#: otherwise it stays at its edge's midpoint.
REPLAY_MIN_NORMAL_COS = 0.5
REPLAY_MIN_ANGLE_DEG = 2.0
#: The window's frame budget (``RemeshSettings.replay_budget`` and ``split_budget``): the
#: point-substeps of RK4 one frame's placements by replay may integrate (past it the frame's
#: remaining new vertices stay at their edges' midpoints), and the edges it may split (past it
#: long edges wait for the next frame).  The replay's is some 35-65 ms of a grid tool's replay in
#: the soak on this 2-core machine (docs/remeshing.md, "The window's frame budget").
WINDOW_REPLAY_BUDGET = 20_000
WINDOW_SPLIT_BUDGET = 1_500
#: What one stroke in the window may add (``Remesher.stroke_triangles``; headless runs keep the remesher's
#: 1,000,000): a deep drag that pleats faster than it is refined but not fast enough for the fold stop
#: otherwise refines at the split budget every tick without end (soak seed 11, stroke 21: the left foot
#: 0.37 deep at R 0.044 went from 68,816 to 344,468 triangles in 62 ticks of 255-429 ms, then its backstop
#: was given up and the stroke undone).  The soaks' strokes otherwise add under 100,000.
WINDOW_STROKE_TRIANGLES = 150_000
#: What one tick's engaged frame in the window may advect, in point-substeps
#: (``SculptController.step_work_budget``, ``SculptSession.step``'s ``work_budget``): a fast deep
#: stroke's motion is played in parts (``MOST_FRAME_SUBSTEPS``), and the frame stops before the part
#: that would overspend this, going on in the next tick.
WINDOW_STEP_BUDGET = 40_000
#: Vertices of the first replay call under a budget (the budget is checked between calls; each
#: later call takes what the budget left pays for at the work per point so far, at most
#: ``REPLAY_CHUNK_MAX``).
REPLAY_CHUNK = 32
REPLAY_CHUNK_MAX = 4096
#: New or merged vertices inside the tool are put back outside at this many
#: R from its surface (``Remesher._push_out_of_tool``).
INSIDE_MARGIN_R = 1e-3
#: The coarsened trail starts this many outside split lengths beyond the
#: tool's reach (``Remesher.trail``).
TRAIL_MARGIN_SPLITS = 2.0

#: Crossing triangles (``geometry.crossings``), libigl's rules: two faces on
#: one edge cross when their normals are within ``CROSSING_SHARED_EDGE_EPS``
#: rad of opposite (folded flat); two faces on one vertex when an opposite
#: edge meets the other face (ray test with ``CROSSING_SHARED_VERTEX_EPS``).
#: The search grid's cells are ``CROSSING_CELL_FACTOR`` times the query
#: faces' median edge; queries of ``CROSSING_PARALLEL_MIN_QUERY`` faces or
#: more run on numba's threads.  A check that pauses
#: (``find_crossings(..., pause=...)``) runs in steps: parts of
#: ``CROSSING_STEP_QUERY`` query faces, each part's passes over the faces
#: near it in blocks of ``CROSSING_STEP_FACES`` faces; a step takes under
#: a millisecond at the footprint's peak, so a paused check gives the CPU
#: back within about that.
CROSSING_STEP_QUERY = 2048
CROSSING_STEP_FACES = 256
CROSSING_SHARED_EDGE_EPS = 1e-8
CROSSING_SHARED_VERTEX_EPS = 1e-14
CROSSING_CELL_FACTOR = 2.0
CROSSING_PARALLEL_MIN_QUERY = 8192
#: A deferred stroke-end backstop whose region holds this many faces or more
#: is checked on a thread beside the lifted frames (the window's
#: ``StrokeBackstop``), a smaller one in the tick (some 10-50 ms).
BACKSTOP_THREAD_CHECK_MIN_FACES = 4096
#: A stroke-end backstop that changed the mesh has its region checked again
#: and, where pairs are left (a pass whose clean-up or volume step made new
#: ones, or pairs beside its region: soak seed 11, stroke 44, 11 pairs), run
#: again on its result, this many times at most.
BACKSTOP_RECHECKS = 2
#: The window rebases a session's rest shape on the current one (a fresh
#: session on the shape, as a change of R or an effect starts) once a stroke
#: has ended with this many tool-frames recorded: every new vertex is
#: replayed through every recorded frame whose band reaches it, so a long
#: session's replay grows with its history (30 presses at one spot: a stroke's
#: replay from 18 ms to 700 ms, docs/remeshing.md).  Replay stays exact within
#: the last session.
REPLAY_HISTORY_FRAMES = 600
#: A stroke-end backstop still running in the window's worker this many
#: seconds after its stroke ended is given up: the worker is stopped and the
#: stroke undone, with a notice (the tool was held all the while, and an undo
#: waited for it: soak seed 1, stroke 42, still running after 26 minutes).
BACKSTOP_GIVE_UP_S = 60.0
#: A stroke-end check that finds more crossing pairs than this gives its backstop up at once: the stroke is
#: undone with a notice instead of after ``BACKSTOP_GIVE_UP_S``.  The backstop resolves about 110 pairs a
#: second on this machine (soak seed 11: 6,599 pairs in 58 s, 1,328 in 19 s), so a job this large could not
#: land in time; the check stops counting once past it, before writing its pairs (a pleated region's
#: millions took 8 GB and minutes).
BACKSTOP_MAX_PAIRS = 20_000

#: Ray casts (``geometry.raycast.first_hit(..., parallel=True)``): the faces
#: are scanned in ``RAYCAST_BLOCKS_PER_THREAD`` blocks per numba thread.
RAYCAST_BLOCKS_PER_THREAD = 4

#: ``SignedDistanceGrid.reach_down`` skips the layers of grid nodes whose filtered values all lie above
#: this fraction of a cell (clearly outside the tool) and tests the rest through ``evaluate``.
SDF_REACH_SKIP_CELLS = 1e-6
