"""The ranges, steps and speeds the controller offers (unit 1: the scene's unit scales the lengths).

Every part of the controller (:mod:`curlsculpt.app.controller`) and the window's panel read
them from here.
"""
from __future__ import annotations

import numpy as np

from curlsculpt.core import constants
from curlsculpt.core.constants import FALLOFFS

#: Names of the held-key directions :meth:`SculptController.key_down` takes.
DIRECTIONS = ("left", "right", "forward", "back", "up", "down", "turn_left", "turn_right",
              "tilt_forward", "tilt_back", "roll_left", "roll_right")

#: The field radius R the window offers (scene units): the R slider's range and step.
R_MIN, R_MAX, R_STEP = 0.02, 0.20, 0.005
#: The band a tool's distance grid is built for (unit 1): the largest R or the
#: lever band's widest, whichever is more (``SculptSession``'s ``band_max``).
TOOL_BAND = max(R_MAX, constants.TOOL_GRID_BAND)
#: The fields the window offers (``SculptSession(field=...)``).
FIELD_NAMES = list(constants.FIELDS)
#: The modes the window offers (``SculptSession(mode=...)``).
MODE_NAMES = list(constants.MODES)
#: The falloffs the window offers (``SculptSession(falloff=...)``).
FALLOFF_NAMES = tuple(FALLOFFS)

#: Keys move the tool in scene units per second of holding (unit 1), and turn it in radians per
#: second: the same distance on a slab drawn at 15 fps and on a 1.3M-triangle target at 2 fps.
KEY_SPEED = 0.25
KEY_TURN_RATE = float(np.radians(50.0))
#: A key pressed by a script (``key_down`` without ``timed``) moves this many seconds' worth a tick:
#: 0.01 units and 2 degrees, as before, so headless drivers (tests, the soak) stay reproducible.
KEY_TICK_S = 0.04
#: At most this much time counts in one tick (a stall of the window does not fling the tool).
KEY_MAX_DT = 0.5

#: The surface brush's defaults (unit 1; ``curlsculpt.app.brush.BrushSettings``): the depth and its
#: key step and range, and the clearance a hovering tool keeps above the surface (times R).
BRUSH_DEPTH = 0.05
BRUSH_DEPTH_STEP = 0.005
BRUSH_DEPTH_MAX = 0.3
HOVER_CLEARANCE_R = 1.05
#: A brush press where the hovering tool would meet the target (beside the walls of an earlier groove)
#: starts it higher: at most this many raises, each by the deepest vertex inside it and the clearance.
BRUSH_CLEAR_RAISES = 8
#: The lazy-mouse radius's range and step in the panel (unit 1).
LAZY_MAX, LAZY_STEP = 0.2, 0.005

#: R is refused below this fraction of the target's median edge length (as loaded).
R_EDGE_FRACTION = 0.25

#: With remeshing off, the window warns (once each time it is passed) when
#: the volume drift exceeds this many percent.
DRIFT_WARNING_PCT = 0.5

#: A held effect key turns the fastest-turning point of the target by this
#: much per tick (radians).
EFFECT_TURN_PER_TICK = float(np.radians(1.5))

#: The effect's axis is drawn this many box diagonals of the target either
#: side of its pivot (through the target, out of both ends).
EFFECT_AXIS_HALF_LENGTH = 0.6

#: At most this many tools in the scene, the one moving included.
MAX_TOOLS = 4
#: Engaging, a brush press or an effect key wait at most this long (seconds) for the last stroke's backstop
#: in the worker, then are refused with a notice (``SculptController.refuse_while_resolving``): a backstop
#: of a few pairs lands well within it, a pleated stroke's ran for up to a minute on the GUI thread.
RESOLVE_WAIT_S = 2.0
