"""Print demos: the press of a print scene (``curlsculpt.core.scene_registry``, kind ``print``) played at the tool.

A demo takes the scene's R, falloff and fine detail while it plays and puts the user's back
at its end (or on Esc).
"""
from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Protocol

import numpy as np

from curlsculpt.core.flow.motion import Pose
from curlsculpt.core.scene_registry import named_scene
from curlsculpt.core.scenes import highest_under, press_stroke, surface_height
from curlsculpt.core.tool.library import TOOL_ALIASES

from .stage import Stage

if TYPE_CHECKING:
    from .field_choice import FieldChoice
    from .loaded_target import LoadedTarget
    from .playback import Playback


class DemoHost(Stage, Protocol):
    """What :class:`PrintDemos` needs of the controller."""

    target: LoadedTarget
    field_choice: FieldChoice
    playback: Playback


class PrintDemos:
    """Starts a print demo, and puts back what it changed when it ends."""

    def __init__(self, host: DemoHost):
        self._c = host
        #: (R, falloff, band_detail) before the demo playing now, put back after it.
        self._saved: tuple | None = None

    def print_tool(self, scene: str) -> str:
        """The tool a print scene (``curlsculpt.core.scene_registry``, kind ``print``) presses: the current
        one when it is of the scene's kind (either foot for ``foot``), else the scene's."""
        kind = named_scene(scene).settings["tool"]
        name = self._c.tool.name
        if name == kind or name.startswith(kind + "_"):
            return name
        return TOOL_ALIASES.get(kind, kind)

    def press_site(self) -> tuple[float, float, float]:
        """(x, y, top): where a press goes down and the height of the surface there.

        Under the tool; where the tool is not over the target, the middle
        of the target's box; where no face lies over that either, ``top``
        is the target's highest vertex.
        """
        c = self._c
        v, f = c.session.vertices, c.session.faces
        x, y = c.pose.position[:2]
        top = surface_height(v, f, x, y)
        if not np.isfinite(top):
            x, y = 0.5 * (v.min(axis=0)[:2] + v.max(axis=0)[:2])
            top = surface_height(v, f, x, y)
            if not np.isfinite(top):
                top = float(v[:, 2].max())
        return x, y, top

    def start_print(self, scene: str) -> float:
        """Play the press of a print scene (``curlsculpt.core.scene_registry``, kind ``print``) at :meth:`press_site`
        with the current tool, lifting it after; returns the press depth.

        Fine detail under the tool goes on where the scene asks for it and
        remeshing is on, so the toes print, and the field takes the scene's
        R, falloff and mode: with R = 0.1, the paper falloff and a third of
        the foot's height, the toe tips fold the slab, and a straight press
        has no leading side for carve mode's window (docs/app.md, "The
        footprint demo").  The press starts clear of whatever rises under the
        tool (an earlier print's rim).
        """
        c = self._c
        fc = c.field_choice
        settings = dict(named_scene(scene).settings)
        settings["R"] *= c.target.unit          # the scene's lengths are stated for unit 1
        settings["depth"] *= c.target.unit
        if self._saved is None:
            self._saved = (fc.R, fc.falloff, fc.band_detail, fc.mode)
        if settings.get("band_detail") and fc.remesh and not fc.band_detail:
            fc.set_band_detail(True)
        x, y, top = self.press_site()
        fc.set_field(settings["R"], settings["falloff"], check=False, mode=settings.get("mode"))
        rim = max(0.0, highest_under(c.session.vertices, x, y, c.tool.sdf.bounding_radius) - top)
        # The tool keeps the orientation the user gave it (a heel-first step,
        # a rolled hand): the press starts clear of its lowest point as turned.
        rotation = c.pose.rotation
        turned = c.tool if c.tool.vertices is None else replace(
            c.tool, lowest=float((c.tool.vertices @ rotation.T)[:, 2].min()))
        stroke = press_stroke(turned, fc.R, settings["depth"], settings["frames"], xy=(x, y), rim=rim)
        stroke = [(Pose(p.position + (0.0, 0.0, top), rotation), e) for p, e in stroke]
        # Then rise, lifted, two bounding radii and R more: seen from above at
        # an angle, the tool no longer hides its print.
        last = stroke[-1][0]
        rise = 2.0 * c.tool.sdf.bounding_radius + fc.R
        stroke.append((Pose(last.position + (0.0, 0.0, rise), rotation), False))
        c.playback.play_stroke(stroke)
        return settings["depth"]

    def end(self) -> None:
        """Put back the R, falloff, mode and fine-detail settings a demo changed (at its end or on Esc)."""
        if self._saved is None:
            return
        fc = self._c.field_choice
        (R, falloff, detail, mode), self._saved = self._saved, None
        if detail != fc.band_detail:
            fc.set_band_detail(detail)
        fc.set_field(R, falloff, check=False, mode=mode)
