"""A large target drawn as spatial chunks, of which a frame prepares and uploads only those it touched.

As Blender's PBVH keeps nodes, :class:`ChunkedRenderMesh` splits the
target's faces into at most :data:`~curlsculpt.app._chunk_kernels.MAX_CHUNKS`
chunks of about :data:`CHUNK_FACES` faces: runs of the Morton order of
their centroids, compact in space (:func:`chunk_grid`).  Each chunk is
its own VTK polydata, mapper and actor, all sharing the target's property,
drawing from buffers written in place.  A frame (:meth:`update`) finds the
chunks whose drawing changed (:func:`~curlsculpt.app._chunk_kernels.diff_mesh`,
one pass over the mesh's arrays in memory order), and only those are split
again and marked modified, so VTK uploads only them.  A chunk's crease split
(:class:`curlsculpt.app.viewport._RenderSplit`) is made over its faces and
the faces around their vertices (the halo), in the whole mesh's face order,
so the normals of the vertices on a chunk's border are the whole mesh's,
bit for bit: shading is continuous across the borders and nothing shows a
seam.  Only the chunk's own faces are drawn.

The contact tint (:meth:`tint`) is written only in the chunks where a
vertex's state changed.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pyvista as pv
from vtkmodules.vtkCommonCore import vtkDoubleArray, vtkPoints, vtkTypeInt32Array, vtkUnsignedCharArray
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

from curlsculpt.app import _chunk_kernels, _viewport_kernels
from curlsculpt.app.render_arrays import RowChanges, SeenMesh

#: Faces a chunk is aimed at (at most 64 chunks).
CHUNK_FACES = 24_000


class ChunkGrid(NamedTuple):
    """How faces are put in chunks: the Morton code of a face's centroid on a 1024^3 lattice from ``lo``
    (3,) float64 at ``scale`` (lattice steps per scene unit), against ``cuts`` (k - 1,) int64, the sorted
    codes where chunks 1 .. k - 1 begin."""

    lo: np.ndarray
    scale: float
    cuts: np.ndarray


def chunk_grid(vertices: np.ndarray, faces: np.ndarray, chunk_faces: int = CHUNK_FACES) -> ChunkGrid:
    """Chunks of about ``chunk_faces`` of ``faces`` (m, 3) each (at most 64): runs of the Morton order of
    their centroids over the box of ``vertices`` (n, 3), cut at equal counts.

    New faces past the box go to the nearest lattice cell; a face whose
    code no face had is in the chunk whose run holds it.
    """
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    extent = float(max((hi - lo).max(), 1e-300))
    scale = 1024.0 / (extent * (1.0 + 1e-9))
    want = int(np.clip(round(len(faces) / max(int(chunk_faces), 1)), 1, _chunk_kernels.MAX_CHUNKS))
    codes = np.sort(_chunk_kernels.morton_reference(vertices, faces, lo, scale))
    cuts = np.unique(codes[(np.arange(1, want) * len(codes)) // want]) if want > 1 and len(codes) else \
        np.empty(0, np.int64)
    return ChunkGrid(np.ascontiguousarray(lo, dtype=np.float64), scale, np.ascontiguousarray(cuts, np.int64))


class _Chunk:
    """One chunk's crease split and the VTK objects drawing it."""

    def __init__(self, split, prop, name: str):
        from curlsculpt.app.viewport import _VtkView
        self.split = split
        self.name = name
        self.polydata = vtkPolyData()
        self.vtk_points = vtkPoints()
        self.cells = vtkCellArray()
        self.polydata.SetPoints(self.vtk_points)
        self.polydata.SetPolys(self.cells)
        self.points_view = _VtkView(vtkDoubleArray, 3)
        self.normals_view = _VtkView(vtkDoubleArray, 3, "Normals")
        self.conn_view = _VtkView(vtkTypeInt32Array, 1)
        self.offsets_view = _VtkView(vtkTypeInt32Array, 1)
        self.colours_view = _VtkView(vtkUnsignedCharArray, 3, "Contact")
        self.conn = np.empty(0, np.int32)
        self.offsets = np.empty(0, np.int32)
        self.colours = np.empty((0, 3), np.uint8)
        self.gsrc = np.empty(0, np.int64)     # the whole mesh's vertex of each render vertex
        self.faces = 0                        # own faces drawn
        self.mapper = vtkPolyDataMapper()
        self.mapper.ScalarVisibilityOff()
        self.mapper.SetInputData(self.polydata)
        self.actor = vtkActor()
        self.actor.SetMapper(self.mapper)
        self.actor.SetProperty(prop)
        self.tinted = False
        self.contact = 0
        #: (members (t,) int64, core (t,) uint8): the faces split for this chunk, its own marked
        #: (:func:`curlsculpt.app._chunk_kernels.gather_faces`).
        self.lists = (np.empty(0, np.int64), np.empty(0, np.uint8))
        self.local = (0, 0)                   # the local mesh's vertices, and its core faces' vertices


class ChunkedRenderMesh:
    """The target's render mesh in chunks (see the module docstring).

    Parameters
    ----------
    plotter : pyvista Plotter (the viewport's QtInteractor)
    prop : vtkProperty shared by every chunk's actor (the target's)
    feature_deg : float, the crease angle (degrees)
    chunk_faces : int, faces a chunk is aimed at
    """

    def __init__(self, plotter, prop, feature_deg: float, chunk_faces: int = CHUNK_FACES):
        self.plotter, self.prop, self.feature_deg = plotter, prop, float(feature_deg)
        self.chunk_faces = int(chunk_faces)
        self.chunks: dict[int, _Chunk] = {}
        self._seen_v = np.empty((0, 3))
        self._seen_f = np.empty((0, 3), np.int64)
        self._fchunk = np.empty(0, np.int16)
        self._vmask = np.empty(0, np.uint64)
        self._moved = np.empty(0, np.uint8)
        self._gmap = np.empty(0, np.int64)
        self._mark = np.zeros(0, np.uint8)
        self._contact = np.empty(0, np.int64)      # the vertices tinted now
        self._rows = np.empty(0, np.int64)         # diff_mesh's changed rows and their chunks' masks
        self._old_bits = self._new_bits = np.empty(0, np.uint64)
        self._gainers = np.empty(0, np.int64)
        self.n = self.m = 0
        self.grid: ChunkGrid | None = None
        #: Chunks split again by the last :meth:`set` or :meth:`update` (for tests and the bench).
        self.last_redone: list[int] = []

    # ------------------------------------------------------------------ buffers
    def _reserve(self, n: int, m: int) -> None:
        if len(self._seen_v) < n:
            cap = n + n // 4 + 64
            for name, shape, dtype, fill in (("_seen_v", (cap, 3), np.float64, None), ("_vmask", cap, np.uint64, 0),
                                             ("_moved", cap, np.uint8, None), ("_gmap", cap, np.int64, -1),
                                             ("_mark", cap, np.uint8, 0)):
                old = getattr(self, name)
                new = np.empty(shape, dtype) if fill is None else np.full(shape, fill, dtype)
                if name not in ("_gmap", "_mark"):
                    new[:len(old)] = old
                setattr(self, name, new)
        if len(self._seen_f) < m:
            cap = m + m // 4 + 128
            for name, shape, dtype in (("_seen_f", (cap, 3), np.int64), ("_fchunk", cap, np.int16)):
                old = getattr(self, name)
                new = np.empty(shape, dtype)
                new[:len(old)] = old
                setattr(self, name, new)

    # ------------------------------------------------------------------ frames
    def set(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        """A new target: ``vertices`` (n, 3) float64 and ``faces`` (m, 3) int64, C-contiguous; every chunk made."""
        self.clear()
        n, m = len(vertices), len(faces)
        self.grid = chunk_grid(vertices, faces, self.chunk_faces)
        self._reserve(n, m)
        used = _chunk_kernels.assign_faces(vertices, faces, self.grid.lo, self.grid.scale, self.grid.cuts,
                                           self._fchunk, self._vmask)
        self._seen_v[:n] = vertices
        self._seen_f[:m] = faces
        self.n, self.m = n, m
        self._redo(vertices, faces, used, used)

    def update(self, vertices: np.ndarray, faces: np.ndarray) -> list[int]:
        """Follow the mesh (same C-contiguous types as :meth:`set`); returns the chunks split again.

        The face lists of the chunks are kept up by the rows that changed,
        were added or dropped, and the faces around a vertex that joined a
        chunk join its list (found in one pass over the faces' rows).
        """
        n, m = len(vertices), len(faces)
        self._reserve(n, m)
        g = self.grid
        cap = max(m, self.m)
        if len(self._rows) < cap:
            self._rows = np.empty(cap + cap // 4, np.int64)
            self._old_bits = np.empty(len(self._rows), np.uint64)
            self._new_bits = np.empty(len(self._rows), np.uint64)
        if len(self._gainers) < n:
            self._gainers = np.empty(n + n // 4, np.int64)
        dirty, relocal, gained, k, n_gain = _chunk_kernels.diff_mesh(
            vertices, faces, SeenMesh(self._seen_v, self._seen_f, self.n, self.m), self._fchunk, self._vmask, g,
            self._moved, RowChanges(self._rows, self._old_bits, self._new_bits, self._gainers))
        self.n, self.m = n, m
        regather = 0
        if k:
            rows, old, new = self._rows[:k], self._old_bits[:k], self._new_bits[:k]
            around = bits_around = None
            if n_gain:            # the faces around the vertices that joined chunks join those chunks' lists
                around = _chunk_kernels.faces_touching(faces, self._gainers[:n_gain], self._mark)
                bits_around = self._vmask[faces[around]]
                bits_around = bits_around[:, 0] | bits_around[:, 1] | bits_around[:, 2]
            for c in self._ids(int(relocal) | int(gained)):
                chunk = self.chunks.get(c)
                if chunk is None:
                    regather |= 1 << c
                    continue
                bit = np.uint64(1) << np.uint64(c)
                leave = rows[((old & bit) != 0) & ((new & bit) == 0)]
                join = rows[(new & bit) != 0]
                if around is not None and (int(gained) >> c) & 1:
                    join = np.union1d(join, around[(bits_around & bit) != 0])
                    leave = leave[~np.isin(leave, join)]
                members = chunk.lists[0]
                out = np.empty(len(members) + len(join), np.int64)
                members = out[:_chunk_kernels.update_list(members, leave, join, out)]
                chunk.lists = (members, (self._fchunk[members] == c).astype(np.uint8))
        return self._redo(vertices, faces, dirty | gained, regather, relocal | gained)

    @staticmethod
    def _ids(mask: int) -> list[int]:
        return [k for k in range(_chunk_kernels.MAX_CHUNKS) if (mask >> k) & 1]

    def _redo(self, vertices, faces, mask, regather=None, relocal=None) -> list[int]:
        """Split again the chunks of ``mask``: those of ``regather`` (all, by default) gather their faces
        again, those of ``relocal`` (all, by default) make their local mesh again, the others only take
        their vertices' new positions and are split incrementally."""
        mask = int(mask)
        regather = mask if regather is None else int(regather)
        relocal = mask if relocal is None else int(relocal)
        ids = self._ids(mask)
        self.last_redone = ids
        if not ids:
            return []
        fresh = np.array([k for k in ids if (regather >> k) & 1 or k not in self.chunks], np.int64)
        if len(fresh):
            start = np.empty(len(fresh) + 1, np.int64)
            _chunk_kernels.count_faces(faces, self._vmask, fresh, start)
            members = np.empty(int(start[-1]), np.int64)
            core = np.empty(int(start[-1]), np.uint8)
            _chunk_kernels.gather_faces(faces, self._fchunk, self._vmask, fresh, start, members, core)
            for i, k in enumerate(fresh):
                self._chunk(int(k)).lists = (members[start[i]:start[i + 1]], core[start[i]:start[i + 1]])
        for k in ids:
            self._redo_chunk(self.chunks[k], vertices, faces, bool((relocal >> k) & 1) or k in fresh)
        if len(self._contact):
            self._tint_chunks(ids, self._contact)
        return self.last_redone

    def _chunk(self, k: int) -> _Chunk:
        from curlsculpt.app.viewport import _RenderSplit
        chunk = self.chunks.get(k)
        if chunk is None:
            chunk = self.chunks[k] = _Chunk(_RenderSplit(self.feature_deg), self.prop, f"target_chunk{k}")
            self.plotter.add_actor(chunk.actor, reset_camera=False, name=chunk.name, render=False)
        return chunk

    def _redo_chunk(self, chunk: _Chunk, vertices, faces, new_lists: bool) -> None:
        """Split ``chunk`` again: from scratch after its lists changed, else only what moved."""
        members, core = chunk.lists
        s = chunk.split
        t = len(members)
        if new_lists:
            lv, lf = s.buffer("local_v", 3 * t + 3, 3), s.buffer("local_f", t, 3, np.int64)
            lsrc = s.buffer("local_src", 3 * t + 3, dtype=np.int64)
            chunk.local = _chunk_kernels.local_mesh(vertices, faces, members, core, self._gmap, lv, lf, lsrc)
            s.forget()
        else:                      # the same faces on the same vertices: their positions only
            lv, lf, lsrc = s.buffer("local_v", 0, 3), s.buffer("local_f", 0, 3, np.int64), s.buffer("local_src", 0)
            _chunk_kernels.take_rows(vertices, lsrc, chunk.local[0], lv)
        nl, n_core = chunk.local
        s.update(lv[:nl], lf[:t])
        own = int(core.sum())
        if len(chunk.conn) < 3 * own:
            chunk.conn = np.empty(3 * (own + own // 4 + 16), np.int32)
            chunk.offsets = np.arange(0, len(chunk.conn) + 1, 3, dtype=np.int32)
        _chunk_kernels.core_cells(s.render_faces.reshape(-1), core, chunk.conn)
        chunk.faces = own
        # The render vertices of the core faces' vertices come first (the split numbers them in
        # vertex order): only those are drawn; the halo's own are left out of VTK's arrays.
        r = int(np.searchsorted(s.src, n_core))
        chunk.gsrc = lsrc[s.src[:r]]
        if chunk.points_view.wrap(s.buffer("points", r, 3), r):
            chunk.vtk_points.SetData(chunk.points_view.vtk)
        chunk.vtk_points.Modified()
        if chunk.normals_view.wrap(s.buffer("normals", r, 3), r):
            chunk.polydata.GetPointData().SetNormals(chunk.normals_view.vtk)
        new_conn = chunk.conn_view.wrap(chunk.conn, 3 * own)
        if chunk.offsets_view.wrap(chunk.offsets, own + 1) or new_conn:
            chunk.cells.SetData(chunk.offsets_view.vtk, chunk.conn_view.vtk)
        chunk.cells.Modified()
        if chunk.tinted and len(chunk.colours) < r:
            self._untint(chunk)
        chunk.actor.SetVisibility(own > 0)
        chunk.polydata.Modified()

    def clear(self) -> None:
        """Remove every chunk's actor."""
        for chunk in self.chunks.values():
            self.plotter.remove_actor(chunk.actor, render=False)
        self.chunks = {}
        self._contact = np.empty(0, np.int64)
        self.n = self.m = 0

    # ------------------------------------------------------------------ contact
    @property
    def contact_count(self) -> int:
        """Render vertices tinted as the contact region."""
        return sum(c.contact for c in self.chunks.values())

    def tint(self, index: np.ndarray) -> None:
        """Tint the vertices ``index`` (k,) int64 (>= 0, < n), untint the others; only the chunks where a
        vertex's state changed are written."""
        old = self._contact[self._contact < self.n]
        self._contact = index
        bits = int(_chunk_kernels.contact_bits(old, index, self._mark, self._vmask))
        if bits:
            self._tint_chunks([k for k in self.chunks if (bits >> k) & 1], index)

    def _tint_chunks(self, ids, index) -> None:
        from curlsculpt.app.viewport import _CONTACT_RGB, _EARTH_RGB, _show_colours
        for k in ids:
            chunk = self.chunks.get(int(k))
            if chunk is None:
                continue
            if len(index) == 0:
                if chunk.tinted:
                    self._untint(chunk)
                continue
            r = len(chunk.gsrc)
            if len(chunk.colours) < r:
                chunk.colours = np.empty((r + r // 4 + 16, 3), np.uint8)
            chunk.contact = int(_viewport_kernels.tint(chunk.gsrc, r, index, self._mark, chunk.colours,
                                                       _EARTH_RGB, _CONTACT_RGB))
            chunk.tinted = _show_colours(chunk.polydata, chunk.mapper, chunk.colours_view, chunk.colours, r,
                                         chunk.tinted)

    @staticmethod
    def _untint(chunk: _Chunk) -> None:
        chunk.polydata.GetPointData().RemoveArray("Contact")
        chunk.mapper.ScalarVisibilityOff()
        chunk.contact = 0
        chunk.tinted = False
        chunk.polydata.Modified()

    # ------------------------------------------------------------------ the whole
    def bounds(self) -> tuple:
        """(xmin, xmax, ymin, ymax, zmin, zmax) of the vertices last seen."""
        v = self._seen_v[:self.n]
        lo, hi = v.min(axis=0), v.max(axis=0)
        return (lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])

    def assembled(self) -> pv.PolyData:
        """Every chunk's drawn faces as one polydata (points, ``Normals``, ``Contact`` when tinted): a copy,
        in chunk order (tests, pictures of the whole)."""
        pts, nrm, cells, cols, src, base = [], [], [], [], [], 0
        tinted = any(c.tinted for c in self.chunks.values())
        from curlsculpt.app.viewport import _EARTH_RGB
        for k in sorted(self.chunks):
            c = self.chunks[k]
            r = len(c.gsrc)
            if c.faces == 0:
                continue
            pts.append(c.split.points[:r].copy())
            nrm.append(c.split.normals[:r].copy())
            cells.append(c.conn[:3 * c.faces].reshape(-1, 3).astype(np.int64) + base)
            cols.append(c.colours[:r].copy() if c.tinted else np.tile(_EARTH_RGB, (r, 1)))
            src.append(c.gsrc.copy())
            base += r
        faces = np.concatenate(cells) if cells else np.empty((0, 3), np.int64)
        mesh = pv.PolyData(np.concatenate(pts) if pts else np.empty((0, 3)),
                           np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
        mesh.point_data["Normals"] = np.concatenate(nrm) if nrm else np.empty((0, 3))
        if tinted:
            mesh.point_data["Contact"] = np.concatenate(cols)
        mesh.field_data["render_source"] = np.concatenate(src) if src else np.empty(0, np.int64)
        return mesh

    @property
    def render_source(self) -> np.ndarray:
        """(r,) int64: the target vertex of each render vertex of :meth:`assembled`, in its order."""
        parts = [self.chunks[k].gsrc for k in sorted(self.chunks) if self.chunks[k].faces]
        return np.concatenate(parts) if parts else np.empty(0, np.int64)
