"""File ▸ Record and File ▸ Play: the window's strokes to a scene file, and a scene file played in the window.

:class:`RecordingActions` is a mixin of :class:`curlsculpt.app.window.MainWindow`
(it uses the window's controller, status helpers, error dialog and tool
jobs).  The format is ``curlsculpt.core.scene_file``'s (docs/scene_files.md).

Recording
---------
Record asks for a file, then keeps every engine step of each tool the
session moves (the moving tool; in mirror mode its mirror image too): its
pose and engaged flag each frame (``curlsculpt.core.scene_file.Key``, one
a frame, world coordinates), with the tools, the target as the recording
began and the field settings.  Recording again stops it and
writes the file.  The recording starts a fresh session on the current
shape (as a change of R does; nothing moves), so that the file, played
headless from that shape, repeats every step: the same mesh to rounding.
The shape is the library target by name when it is that target untouched,
else a PLY beside the scene file (``NAME.target.ply``, exact doubles); a
tool that is not a library tool at its library size is written the same
way (``NAME.tool.ply``).  In mirror mode the file has the tool twice:
the tool, and its mirror image keyed at the reflected poses.  The sphere
is its own mirror image; a mesh tool's is written as the same tool with
``mirror = "x"`` (scene file version 2), which ``scene_tool`` builds with
the window's ``mirrored_tool``: the distance grid reflected exactly, so
the replay is the window's mesh.  A recording of no frames writes no file
(a file needs two keys a tool); the status bar says so.

A scene file holds one field and uninterrupted strokes, so the recording
ends, and the file is written with what was recorded, when any of them
changes: R, falloff, remeshing or fine detail changed, another tool (or
the next parked one) taken, mirror mode turned on or off, an undo, redo,
reset, effect or load.  The status bar says why.

Playing
-------
Play loads a scene file (a refused file is a dialog naming each problem;
the scene is kept), takes its target, builds its tool (on the tool thread),
sets R, falloff, remeshing and fine detail, and plays the tool's frames one
a tick (``SculptController.play_stroke``: the tool first travels lifted to
the first key).  The window stays live; Esc stops it.  A scene of effects
plays each as its key held, at the window's effect rate (1.5 degrees of
the fastest point a tick, so ``angle_deg / 1.5`` ticks rather than its
``frames``; the flow is exact, so the shape is the same); the window's
triangle budgets stay its own.  A scene of several tools builds them all
(on the tool thread) and plays one ``step_tools`` frame of all of them a
tick (``SculptController.play_tool_frames``), from their first keys, with
the remesher ``play_scene`` gives them: the mesh of ``curlsculpt run
FILE``.  The other tools are drawn moving and parked where they end; Esc
stops it, one undo takes the whole play back.  Mirror mode goes off while
a file plays: its tools are all that act.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from curlsculpt.core.constants import REPLAY_HISTORY_FRAMES, WINDOW_STEP_BUDGET
from curlsculpt.core.geometry.io import save_mesh
from curlsculpt.core.scene_file import (
    FieldSettings,
    Key,
    Scene,
    SceneFileError,
    TargetEntry,
    ToolEntry,
    load_scene,
    save_scene,
    scene_strokes,
    scene_target,
    scene_tool,
)
from curlsculpt.core.scenes import make_target
from curlsculpt.core.sculpt.remesher import Remesher
from curlsculpt.core.tool.library import TARGETS, TOOL_ALIASES, TOOLS

from . import keymap, settings
from .controller import EFFECT_TURN_PER_TICK
from .jobs import Job
from .window_core import JobWindow, SceneWindow

SCENE_FILTER = "Scene files (*.toml);;All files (*)"


def pose_key(frame: int, pose, engaged: bool) -> Key:
    """A keyframe of ``pose`` (rotation as axis and degrees; none for the identity)."""
    if np.array_equal(pose.rotation, np.eye(3)):
        return Key(frame, tuple(pose.position.tolist()), bool(engaged))
    from scipy.spatial.transform import Rotation
    rotvec = Rotation.from_matrix(pose.rotation).as_rotvec()
    angle = float(np.linalg.norm(rotvec))
    if angle == 0.0:
        return Key(frame, tuple(pose.position.tolist()), bool(engaged))
    return Key(frame, tuple(pose.position.tolist()), bool(engaged), tuple((rotvec / angle).tolist()),
               float(np.degrees(angle)))


def _build_scene_tools(scene: Scene, built: list):
    """Build every tool of ``scene`` into ``built`` (tools the file states alike are one ToolSpec);
    returns tool 0, which the window's tool job takes as its tool."""
    made = {}
    for i, t in enumerate(scene.tools):
        key = (t.name, t.file, t.size, t.max_band, t.mirror)
        if key not in made:
            made[key] = scene_tool(scene, i)
        built.append(made[key])
    return built[0]


@dataclass
class Recording:
    """A recording in progress: where it goes, what it started from and the keys so far."""

    path: Path
    session: object
    remesher: object
    tool: object
    undo_len: int
    vertices: np.ndarray
    faces: np.ndarray
    target_name: str | None
    field: FieldSettings
    #: One list of keys per tool of the session: the moving tool's, then (mirror mode) its mirror image's.
    keys: list

    @property
    def frames(self) -> int:
        return len(self.keys[0]) - 1


class RecordingWindow(JobWindow, SceneWindow, Protocol):
    """What :class:`RecordingActions` needs of the window it is mixed into."""

    settings: QtCore.QSettings
    #: The menu entries by action name (``curlsculpt.app.menus.build_menus``).
    menu_actions: dict[str, QtGui.QAction]
    #: The name of the scene playing (or played last).
    _demo_scene: str

    @property
    def busy(self) -> bool:
        """Whether a tool build or file load is running."""

    def start_effect(self, direction: int) -> None:
        """Hold the effect key (+1 or -1)."""

    def stop_effect(self) -> None:
        """Release the effect key."""


class RecordingActions:
    """Record the session's strokes to a scene file, play a scene file (a mixin of the main window;
    what it needs of the window: :class:`RecordingWindow`)."""

    recording: Recording | None = None
    #: The effects of a scene file being played: [ticks left of this one, (effect, ticks) still to come].
    _effects_playing: list | None = None

    # ------------------------------------------------------------ record
    def record_dialog(self) -> None:
        """Start recording (asks for the scene file) or, while recording, stop and write it."""
        if self.recording is not None:
            self.stop_recording()
            return
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Record strokes to a scene file", settings.last_folder(self.settings), SCENE_FILTER)
        if path:
            self.start_recording(path if path.lower().endswith(".toml") else path + ".toml")

    def start_recording(self, path) -> bool:
        """Record from now on into ``path``; False (and a status message) when it cannot start now."""
        c = self.controller
        if self.busy or c.playing or c.applying_effect:
            self._status("Wait for the tool build, the playing stroke or the effect to end before recording")
            return False
        if not Path(path).parent.is_dir():
            self._error("Record", f"Cannot record to {path}: its folder does not exist")
            return False
        session = c.session
        if session.recorded_frames or not np.array_equal(session.rest, session.vertices):
            c.restart_session()             # the recording replays from this shape as its rest shape
            session = c.session
        target_name = None
        if c.target_name in TARGETS:
            v, f, _ = make_target(c.target_name)
            if np.array_equal(v, session.vertices) and np.array_equal(f, session.faces):
                target_name = c.target_name
        remesher = session.remesher
        field = FieldSettings(R=float(session.R), falloff=session.falloff, field=session.field,
                              mode=session.mode, remesh=remesher is not None,
                              band_detail=bool(c.band_detail), base_length=c.base_length)
        if remesher is not None:
            field.max_triangles = remesher.max_triangles
            if remesher.stroke_triangles is not None:
                field.stroke_triangles = remesher.stroke_triangles
        self.recording = Recording(Path(path), session, remesher, c.tool, len(c.undo_stack),
                                   session.vertices.copy(), session.faces.copy(), target_name, field,
                                   [[pose_key(0, pose, False)] for pose in session.poses])
        c.replay_history_frames = None      # the recording plays this session's frames: keep it
        # The file plays headless with no frame budget: the session records as it will play (without a
        # step's work budget the remesher's replay and split budgets are off too).
        c.step_work_budget = None
        self._set_record_text("Stop recording and write the scene file")
        self._status(f"Recording to {os.path.basename(str(path))}: File ▸ Stop recording writes it", 8000)
        return True

    def _recording_broken(self) -> str | None:
        """Why the session can no longer be recorded into this scene file, or None."""
        rec, c = self.recording, self.controller
        if c.applying_effect:
            return "an effect was applied"
        if c.tool is not rec.tool:
            return "the tool changed"
        if c.session_now is not rec.session:
            return "the session started again (R, falloff, the tool, mirror, undo, redo, reset or a load)"
        if c.session_now.remesher is not rec.remesher:
            return "remeshing or fine detail changed"
        if len(c.undo_stack) < rec.undo_len:
            return "a stroke was undone"
        return None

    def scene_before_tick(self) -> None:
        """Before the engine steps: end the recording if what it records has changed."""
        if self.recording is not None:
            why = self._recording_broken()
            if why is not None:
                self.stop_recording(why)

    def scene_after_tick(self, result) -> None:
        """After the engine stepped: keep the recording's frame (the tool's pose and engaged flag);
        count a played effect's ticks."""
        if self._effects_playing is not None:
            self._effect_tick_done()
        rec = self.recording
        if rec is None or result is None or result.stats is None:
            return
        why = self._recording_broken()
        if why is not None:                # the step went to another session: not part of this recording
            self.stop_recording(why)
            return
        session = self.controller.session_now          # the poses: no need to wait for the backstop
        frame = rec.frames + 1
        for keys, pose in zip(rec.keys, session.poses):     # mirror mode: the tool and its mirror image
            keys.append(pose_key(frame, pose, result.stats.engaged))
        rec.undo_len = len(self.controller.undo_stack)

    def recorded_scene(self, rec: Recording) -> tuple[Scene, dict]:
        """``rec`` as a Scene, and the meshes to write beside it ({file name: (vertices, faces)})."""
        stem = rec.path.stem
        meshes = {}
        if rec.target_name is not None:
            target = TargetEntry(name=rec.target_name)
        else:
            meshes[f"{stem}.target.ply"] = (rec.vertices, rec.faces)
            target = TargetEntry(file=f"{stem}.target.ply")
        tool = rec.tool
        name = TOOL_ALIASES.get(tool.name, tool.name)
        band = float(tool.sdf.max_band) if np.isfinite(tool.sdf.max_band) else None
        if name == "sphere":
            entry = ToolEntry(rec.keys[0], name="sphere", size=float(tool.sdf.radius))
        elif name in TOOLS and np.isclose(float(np.ptp(tool.vertices, axis=0).max()),
                                          self.controller.library_size(name) or -1.0, rtol=1e-12):
            entry = ToolEntry(rec.keys[0], name=name, size=self.controller.library_size(name), max_band=band)
        else:
            meshes[f"{stem}.tool.ply"] = (tool.vertices, tool.faces)
            entry = ToolEntry(rec.keys[0], file=f"{stem}.tool.ply", max_band=band)
        # Mirror mode: the mirror image.  The sphere is its own; a mesh tool's is the same entry with
        # mirror = "x": scene_tool builds it with mirrored_tool, the grid the window reflected (a grid
        # built again from the reflected mesh would sit elsewhere and differ beyond rounding).
        entries = [entry] + [ToolEntry(keys, entry.name, entry.file, entry.size, entry.max_band,
                                       None if name == "sphere" else "x") for keys in rec.keys[1:]]
        mirrored = " and its mirror image" if len(entries) > 1 else ""
        scene = Scene(target, entries, field=rec.field, name=stem,
                      description=f"recorded in the CurlSculpt window: {rec.frames} frames of "
                                  f"{tool.name}{mirrored} on {self.controller.target_name}",
                      base=str(rec.path.parent))
        return scene, meshes

    def stop_recording(self, why: str | None = None) -> Path | None:
        """Stop recording and write the scene file (``why``: the reason it stopped by itself)."""
        rec = self.recording
        if rec is None:
            return None
        self.recording = None
        self.controller.replay_history_frames = REPLAY_HISTORY_FRAMES
        self.controller.step_work_budget = WINDOW_STEP_BUDGET
        self._set_record_text(None)
        ended = f"Recording ended ({why}): " if why else ""
        if rec.frames < 1:
            # A scene file's tool needs two keys (its start and a frame): nothing to write.
            self._status(f"{ended}no frames were recorded, so {rec.path.name} was not written", 12000)
            return None
        scene, meshes = self.recorded_scene(rec)
        try:
            for name, (v, f) in meshes.items():
                save_mesh(rec.path.parent / name, v, f)
            save_scene(scene, rec.path)
        except (OSError, ValueError) as exc:
            self._error("Record", f"The recording could not be written:\n{exc}")
            return None
        frames = rec.frames
        self._status(f"{ended}{frames} frames written to {rec.path.name}", 12000)
        return rec.path

    def _set_record_text(self, text: str | None) -> None:
        from .menus import entry_text
        act = self.menu_actions.get("record_dialog")
        if act is not None:
            act.setText(text or entry_text("record_dialog"))

    # ------------------------------------------------------------ play
    def play_scene_dialog(self) -> None:
        """Ask for a scene file and play it."""
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            self, "Play a scene file", settings.last_folder(self.settings), SCENE_FILTER)
        if path:
            self.play_scene_file(path)

    def play_scene_file(self, path) -> bool:
        """Load ``path`` and play it in the window; False (a dialog, the scene kept) if it cannot be played."""
        c = self.controller
        if self.busy or c.playing or c.applying_effect or self.recording is not None:
            self._status("Wait for the tool build, the playing stroke or the effect to end, or stop recording")
            return False
        try:
            scene = load_scene(path)
            vertices, faces = scene_target(scene)
        except (SceneFileError, ValueError, OSError) as exc:
            self._error("Play scene", f"Could not play {path}:\n{exc}")
            return False
        name = scene.name or Path(path).stem
        mirror = c.mirror
        if mirror:
            c.set_mirror(False)             # the file's tools are all that act, as headless
        try:
            c.set_target((vertices, faces), name=name)
        except (ValueError, OSError) as exc:
            if mirror:
                c.set_mirror(True)
            self._error("Play scene", f"Could not play {path}: its target cannot be used:\n{exc}")
            return False
        self._saved_shape = self._shape_version + 1
        self._scene_replaced(reset_camera=True)
        if mirror:
            self._status("Mirror mode is off while the scene file plays: its tools are the scene's")
        if scene.effects:
            self._play_effects(scene, name)
            return True
        file = os.path.basename(str(path))
        if len(scene.tools) > 1:
            built: list = []
            self._start_job(Job(_build_scene_tools, scene, built), name,
                            lambda: self._play_scene_tools(scene, name, built),
                            f"Building the {len(scene.tools)} tools of {file}...")
            return True
        self._start_job(Job(scene_tool, scene, 0), name, lambda: self._play_scene(scene, name),
                        f"Building the tool of {file}...")
        return True

    def _play_scene(self, scene: Scene, name: str) -> None:
        c = self.controller
        fs = scene.field
        try:
            self._set_scene_field(fs)
            stroke = scene_strokes(scene, c.session.vertices, [c.tool])[0]
            c.play_stroke(stroke)
        except ValueError as exc:
            self._error("Play scene", f"Could not play {name}:\n{exc}")
            return
        self._demo_scene = name
        self._sync_widgets()
        self._status(f"Playing {name}: {scene.frames} frames ({len(scene.tools[0].keys)} keys)", 8000)

    def _play_scene_tools(self, scene: Scene, name: str, specs: list) -> None:
        """Play a scene of several tools: all of them from their first keys, one ``step_tools`` frame a
        tick (``SculptController.play_tool_frames``), with the scene's remesher, as headless."""
        c = self.controller
        fs = scene.field
        try:
            self._set_scene_field(fs)
            strokes = scene_strokes(scene, c.session.vertices, specs)
            frames = [[stroke[f] for stroke in strokes] for f in range(scene.frames + 1)]
            # The remesher play_scene gives them: the finest tool's grid spacing, the file's budgets.
            remesher = (Remesher(min(s.sdf.spacing for s in specs), band_detail=fs.band_detail,
                                 max_triangles=fs.max_triangles, stroke_triangles=fs.stroke_triangles,
                                 base_length=fs.base_length) if fs.remesh else None)
            c.play_tool_frames(specs, frames, remesher)
        except (TypeError, ValueError) as exc:
            self._error("Play scene", f"Could not play {name}:\n{exc}")
            return
        self._demo_scene = name
        self.viewport.set_tool(c.tool, c.pose, c.engaged)
        self._show_band()
        self._sync_widgets()
        self._dirty = True
        self._status(f"Playing {name}: {len(specs)} tools, {scene.frames} frames "
                     f"({keymap.key('stop_stroke')} stops it)", 8000)

    def _set_scene_field(self, fs: FieldSettings) -> None:
        """The scene file's remeshing, fine detail, base length, R and falloff (ValueError: R refused)."""
        c = self.controller
        c.set_remesh(fs.remesh)
        c.set_band_detail(fs.band_detail)
        if fs.base_length is not None:
            c.base_length = fs.base_length
            c.set_remesh(fs.remesh)          # its remesher takes the scene's base length
        c.set_field(fs.R, fs.falloff)
        c.set_field_kind(fs.field)
        c.set_mode(fs.mode)

    # ------------------------------------------------------------ play effects
    def _play_effects(self, scene: Scene, name: str) -> None:
        """The scene's effects one after the other, each as its key held for as many ticks as its angle needs.

        The window applies an effect at its own rate (``EFFECT_TURN_PER_TICK``, 1.5 degrees of the
        fastest point a tick), so an effect takes ``angle_deg / 1.5`` ticks (rounded, at least 1)
        rather than its ``frames``: the same effect, reached in the window's steps.
        """
        turn = float(np.degrees(EFFECT_TURN_PER_TICK))
        self._effects_playing = [0, [(e, max(1, round(abs(e.angle_deg) / turn))) for e in scene.effects]]
        self._demo_scene = name
        self._next_effect()

    def _next_effect(self) -> None:
        c = self.controller
        queue = self._effects_playing[1]
        if not queue:
            self._effects_playing = None
            self._status(f"{self._demo_scene} done (Undo undoes each effect)", 8000)
            return
        effect, ticks = queue.pop(0)
        c.set_remesh(effect.remesh)
        c.set_effect(effect.kind, effect.axis, effect.region)
        self._effects_playing[0] = ticks
        self.start_effect(1 if effect.angle_deg >= 0 else -1)
        if not c.applying_effect:            # refused (shown by start_effect)
            self._effects_playing = None

    def _effect_tick_done(self) -> None:
        if not self.controller.applying_effect:    # stopped by hand (Esc, undo, an error)
            self._effects_playing = None
            return
        self._effects_playing[0] -= 1
        if self._effects_playing[0] <= 0:
            self.stop_effect()
            self._next_effect()
