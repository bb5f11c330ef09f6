"""The GUI's controller (no Qt): :class:`SculptController`, composed of one part per job.

See :mod:`curlsculpt.app.controller.sculpt_controller` for the parts and their modules;
the ranges and speeds it offers are in :mod:`curlsculpt.app.controller.limits`.
"""
from .field_choice import FieldSettings, R_refusal
from .history import Snapshot
from .limits import (BRUSH_CLEAR_RAISES, BRUSH_DEPTH, BRUSH_DEPTH_MAX, BRUSH_DEPTH_STEP, DIRECTIONS, DRIFT_WARNING_PCT,
                     EFFECT_AXIS_HALF_LENGTH, EFFECT_TURN_PER_TICK, FALLOFF_NAMES, FIELD_NAMES, HOVER_CLEARANCE_R,
                     KEY_MAX_DT, KEY_SPEED, KEY_TICK_S, KEY_TURN_RATE, LAZY_MAX, LAZY_STEP, MAX_TOOLS, MODE_NAMES,
                     R_EDGE_FRACTION, R_MAX, R_MIN, R_STEP, TOOL_BAND)
from .sculpt_controller import SculptController
from .tick_result import TickResult

__all__ = ["BRUSH_CLEAR_RAISES", "BRUSH_DEPTH", "BRUSH_DEPTH_MAX", "BRUSH_DEPTH_STEP", "DIRECTIONS", "DRIFT_WARNING_PCT",
           "EFFECT_AXIS_HALF_LENGTH", "EFFECT_TURN_PER_TICK", "FALLOFF_NAMES", "FIELD_NAMES", "FieldSettings",
           "HOVER_CLEARANCE_R", "KEY_MAX_DT", "KEY_SPEED", "KEY_TICK_S", "KEY_TURN_RATE", "LAZY_MAX", "LAZY_STEP",
           "MAX_TOOLS", "MODE_NAMES", "R_EDGE_FRACTION", "R_MAX", "R_MIN", "R_STEP", "R_refusal", "SculptController",
           "Snapshot", "TOOL_BAND", "TickResult"]
