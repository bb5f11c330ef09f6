"""Demos ▸ The paper's figures: a figure scene played off the GUI thread, its result shown as the target.

:class:`FigureDemos` is a mixin of :class:`curlsculpt.app.window.MainWindow`.
Each figure scene of :mod:`curlsculpt.core.scene_registry` (kind ``figure``) plays headless on
a worker thread (progress bar and Cancel, as a large load), then its
result replaces the scene as a loaded file would: the figure's target as
the scene left it, ready to sculpt on, save or compare.  The figures
(triangles, drift, crossings) go to the status bar.

Decision: the figure is not animated in the window.  Its scene moves its
own tools (a rod, a small sphere drawn along the Tai Chi line, effects on
a statue) with its own settings; the footprint and handprint demos (F, H)
are the animated ones.
"""
from __future__ import annotations

from curlsculpt.core.scene_registry import named_scene, play, scenes_of

from .jobs import Job


class FigureResult:
    """What to do when a figure scene played on a worker thread is done."""

    def __init__(self, name: str):
        self.name = name

    def __call__(self, main, job) -> None:
        try:
            result = job.result()
            scene = named_scene(self.name)
            main.controller.set_target((result["vertices"], result["faces"]), name=f"{self.name}")
        except (ValueError, OSError, TypeError) as exc:
            main._error("Demo", f"Could not play {self.name}:\n{exc}")
            return
        main._saved_shape = main._shape_version + 1     # as a loaded file: made again by the menu entry
        main._scene_replaced(reset_camera=True)
        main._follow_unit()
        main._status(f"{scene.figure}: {scene.what}. {result['tris_before']:,} -> {result['tris_after']:,} "
                     f"triangles, drift {result['drift_pct']:+.4f} %, {result['crossings']} crossing pairs", 15000)


class FigureDemos:
    """The paper's figures in the Demos menu (a mixin of the main window)."""

    def figure_demo(self, name: str) -> bool:
        """Play figure scene ``name`` off the GUI thread; False (with a message) if busy or unknown."""
        figures = scenes_of("figure")
        if name not in figures:
            self._status(f"No figure scene {name!r}")
            return False
        if self._job is not None:
            self._status("Still busy with the previous build or load...")
            return False
        self.controller.stop_stroke()
        scene = figures[name]
        self._start_job(Job(play, name), name, FigureResult(name),
                        f"Playing {scene.figure} ({scene.what})...")
        return True
