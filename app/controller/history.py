"""Undo and redo: the shape at each stroke's or effect's start, kept as the region the edit changed."""
from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from curlsculpt.core.sculpt.region import MeshEdit, apply_rows, mesh_edit
from curlsculpt.core.sculpt.session import SculptSession, StepStats

from .stage import Stage

if TYPE_CHECKING:
    from .live_crossings import LiveCrossings
    from .mirror import Mirror


@dataclass
class Snapshot:
    """What undo needs to put the target back as it was at an engage start.

    Taken as copies of the mesh (``vertices``, ``faces``, ``rest``) when a
    stroke or effect starts; once the edit is over (the next one starts, or
    undo is asked for) only the region it changed is kept, ``edit``
    (:class:`curlsculpt.core.sculpt.region.MeshEdit`: the rows that differ,
    both sides), and the copies are dropped.  Undo and redo put those rows
    back in place, bit for bit, in proportion to the region.

    ``session`` is a weak reference: undo only asks whether the snapshot
    belongs to the current session, so an old session (each effect stroke
    or field change starts one) is not kept alive by the undo stack.
    ``frames`` holds the recording's frames an undo cut (redo records them
    again in the same session); ``fresh`` marks an edit kept for a session
    started on its shape, whose rest positions are its vertices.
    """

    session: weakref.ref
    vertices: np.ndarray | None
    faces: np.ndarray | None
    rest: np.ndarray | None
    n_frames: int
    edit: MeshEdit | None = None
    frames: list | None = None
    fresh: bool = False

    def finish(self, vertices: np.ndarray, faces: np.ndarray, rest: np.ndarray) -> None:
        """The edit is over and the mesh is now (``vertices``, ``faces``, ``rest``): keep only its region."""
        if self.edit is None:
            self.edit = mesh_edit((self.vertices, self.faces, self.rest), (vertices, faces, rest))
            self.vertices = self.faces = self.rest = None

    def side(self, which: str):
        """The edit's ``"before"`` or ``"after"`` rows (a fresh session's rest positions are its vertices)."""
        if which not in ("before", "after"):
            raise ValueError(f"which must be 'before' or 'after', got {which!r}")
        rows = self.edit.before if which == "before" else self.edit.after
        return rows._replace(rest=rows.vertices) if self.fresh else rows


class HistoryHost(Stage, Protocol):
    """What :class:`UndoHistory` needs of the controller."""

    reflection: Mirror
    crossings: LiveCrossings

    def stop_input(self) -> None: ...


class UndoHistory:
    """The :attr:`undo_stack` and :attr:`redo_stack` (at most :attr:`depth` each)."""

    def __init__(self, host: HistoryHost, depth: int):
        self._c = host
        self.depth = int(depth)
        self.undo_stack: list[Snapshot] = []
        #: Shapes undone, for :meth:`redo`; a new stroke or effect clears it.
        self.redo_stack: list[Snapshot] = []
        #: An engage started: the shape is copied at its first engaged frame (:meth:`take_pending`).
        self.snapshot_pending = False

    def clear(self) -> None:
        """Forget every step (a target was loaded)."""
        self.undo_stack.clear()
        self.redo_stack.clear()

    def snapshot(self) -> Snapshot:
        """The current shape, copied (a stroke or effect starts from it)."""
        s = self._c.session
        return Snapshot(weakref.ref(s), s.vertices.copy(), s.faces.copy(), s.rest.copy(), s.recorded_frames)

    def take_pending(self, engaged: bool) -> Snapshot | None:
        """The shape before an engaged frame, copied when an engage started and this is its first engaged frame."""
        return self.snapshot() if engaged and self.snapshot_pending else None

    def after_frame(self, snapshot: Snapshot | None, stats: StepStats, engaged: bool, faces_before) -> bool:
        """Whether the frame just stepped (``stats``) changed the mesh; an undo step from ``snapshot``
        (:meth:`take_pending`) once it did: moving engaged in the air is no edit.

        Counts the crossings the backstop resolved in it (a stroke's end, lifted).
        """
        c = self._c
        mesh_changed = engaged and (stats.vertices_moved > 0 or c.session_now.faces is not faces_before)
        mesh_changed |= stats.crossings_resolved > 0         # the backstop at a stroke's end (lifted)
        c.crossings.stroke_resolved += stats.crossings_resolved
        if snapshot is not None and mesh_changed:
            self.push(snapshot)
            self.snapshot_pending = False
        return mesh_changed

    def push(self, snapshot: Snapshot, new_edit: bool = True) -> None:
        """Keep ``snapshot`` for undo; a ``new_edit`` (a stroke or effect starting) drops the redo history.

        The edit before it is over: it keeps only its region from now on
        (what changed between its copies and ``snapshot``'s).
        """
        self._c.crossings.clear()
        if self.undo_stack and snapshot.edit is None:
            self.undo_stack[-1].finish(snapshot.vertices, snapshot.faces, snapshot.rest)
        self.undo_stack.append(snapshot)
        del self.undo_stack[:-self.depth]
        if new_edit:
            self.redo_stack.clear()

    def undo(self) -> bool:
        """Put the target back as it was when the last engaged stroke began.

        Within the same session the recording is cut back (its frames kept
        for redo) and the rows the stroke changed are put back in place
        (``SculptSession.apply_rows``): the cost follows the stroke's region,
        not the mesh.  A snapshot from an earlier session (R, falloff or tool
        changed since) becomes a fresh session on the snapshot's shape.
        Returns False if there is nothing to undo.
        """
        if not self.undo_stack:
            return False
        c = self._c
        snap, s = self._take(self.undo_stack)
        snap.finish(s.vertices, s.faces, s.rest)
        if snap.session() is s:
            snap.frames = s.cut_recording(snap.n_frames)
            s.apply_rows(snap.side("before"))
            self._session_restored(s)
        else:
            vertices, faces, _ = apply_rows(snap.edit.before, s.vertices, s.faces, s.rest)
            c.session = c.new_session(vertices, faces, c.pose)
            snap.frames = None
        self.redo_stack.append(snap)
        del self.redo_stack[:-self.depth]
        c.goal = c.pose
        c.last_stats = None
        c.crossings.clear()
        return True

    def _take(self, stack: list[Snapshot]) -> tuple[Snapshot, SculptSession]:
        """The last step of ``stack``, taken off it, and the session once every input is stopped."""
        snap = stack.pop()
        self._c.stop_input()
        return snap, self._c.session

    def _session_restored(self, s: SculptSession) -> None:
        """After undo or redo in place: the tools where they are now, no stroke open."""
        c = self._c
        s.pose = c.pose
        if len(s.tools) > 1:
            s.poses[1] = c.reflection.pose(c.pose)
        s.stroke_stopped = None
        if s.remesher is not None:
            s.remesher.new_stroke()

    def redo(self) -> bool:
        """Put back the shape the last :meth:`undo` took away; False if there is none.

        In the session it was undone in, the stroke's rows are put back and
        its recording's frames recorded again, so the session goes on as if
        it had never been undone; otherwise the shape continues in a fresh
        session.  Undo can take it away again.
        """
        if not self.redo_stack:
            return False
        c = self._c
        snap, s = self._take(self.redo_stack)
        if snap.session() is s and snap.frames is not None and s.recorded_frames == snap.n_frames:
            s.apply_rows(snap.side("after"))
            s.extend_recording(snap.frames)
            snap.frames = None
            self._session_restored(s)
        else:
            vertices, faces, _ = apply_rows(snap.edit.after, s.vertices, s.faces, s.rest)
            c.session = c.new_session(vertices, faces, c.pose)
            snap = Snapshot(weakref.ref(c.session), None, None, None, 0, snap.edit, fresh=True)
        self.push(snap, new_edit=False)
        c.goal = c.pose
        c.last_stats = None
        return True
