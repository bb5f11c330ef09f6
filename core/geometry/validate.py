"""Checking (and safely repairing) meshes that come from files.

:func:`diagnose` lists what is wrong with a pair of arrays;
:func:`load_checked` reads a file, diagnoses it, optionally applies the safe
repairs, and either returns a usable mesh with a report or raises
:class:`curlsculpt.core.geometry.mesh.MeshError` with one line naming the file, the problem and
what to do about it.

A *target* must enclose a volume: closed, manifold, consistently oriented,
outward (positive signed volume).  A *tool* needs the same for its signed
distance (inside and outside must be defined).  Several separate parts are
allowed for both and reported as a warning.

Safe repairs (``repair=True``), in order, each listed in the report:

1. merge vertices with bit-identical coordinates;
2. drop triangles that repeat a vertex, and repeated copies of a triangle;
3. drop vertices no triangle uses;
4. make the winding consistent (flip triangles to agree with their neighbours);
5. fill holes of up to ``max_hole_edges`` boundary edges with a fan around
   the hole's centroid (this adds volume: the report gives the change);
6. reverse every part whose signed volume is negative (inside out), unless
   it lies inside another part (a cavity).

Non-finite coordinates, non-manifold edges, zero-area triangles with three
distinct corners, and larger holes are never "repaired": the mesh is refused.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from curlsculpt.core.constants import DEGENERATE_AREA_REL
from curlsculpt.core.geometry.io import load_mesh, merge_identical_vertices
from curlsculpt.core.geometry.mesh import MeshError, signed_volume, unit_frame

#: Problem kinds that make a mesh unusable (as a target or a tool).
FATAL_KINDS = ("nonfinite", "no_faces", "bad_index", "degenerate", "duplicate_faces", "non_manifold",
               "holes", "inconsistent", "inverted")
#: Problem kinds that are reported but do not stop the mesh being used.
WARNING_KINDS = ("components", "duplicate_vertices", "unreferenced")
#: What a refusal's advice says when the safe repairs can fix a problem; the
#: command line adds "run it again with --repair", the window offers Repair.
REPAIR_ADVICE = "the safe repairs can"

#: Default largest hole (in boundary edges) that ``repair=True`` fills.
MAX_HOLE_EDGES = 64

ROLES = ("target", "tool")


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a mesh.

    Attributes
    ----------
    kind : str
        One of :data:`FATAL_KINDS` or :data:`WARNING_KINDS`.
    message : str
        What is wrong, as a clause ("it has 2 holes (...)").
    count : int
        How many elements (vertices, faces, edges, holes, parts) are involved.
    fatal : bool
        True if the mesh cannot be used until this is fixed.
    advice : str
        What to do about it.
    """
    kind: str
    message: str
    count: int
    fatal: bool
    advice: str

    def __str__(self) -> str:
        return f"{self.message}; {self.advice}"


@dataclass
class CheckReport:
    """What :func:`load_checked` found and changed.

    Attributes
    ----------
    path : pathlib.Path
    role : str
        ``"target"`` or ``"tool"``.
    found : list[Problem]
        Problems in the file as read, before any repair.
    repairs : list[str]
        One sentence per repair applied (empty without ``repair=True``).
    warnings : list[str]
        Non-fatal problems left in the returned mesh.
    n_vertices, n_faces : int
        Size of the returned mesh.
    volume : float
        Signed volume of the returned mesh.
    """
    path: Path
    role: str
    found: list = field(default_factory=list)
    repairs: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    n_vertices: int = 0
    n_faces: int = 0
    volume: float = 0.0

    @property
    def ok(self) -> bool:
        """True if the file needed no repair and has no warnings."""
        return not self.found

    def __str__(self) -> str:
        lines = [f"{self.path.name}: {self.n_vertices} vertices, {self.n_faces} triangles, "
                 f"volume {self.volume:.6g} ({self.role})"]
        lines += [f"  repaired: {r}" for r in self.repairs]
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)


def _edge_key(pairs: np.ndarray, n: int, directed: bool = False) -> np.ndarray:
    """(k,) int64 key per vertex pair; undirected keys ignore the order."""
    a, b = pairs[:, 0], pairs[:, 1]
    if not directed:
        a, b = np.minimum(a, b), np.maximum(a, b)
    return a * np.int64(max(n, 1)) + b


def _count_distinct_points(v: np.ndarray) -> int:
    """Number of distinct (bit-identical, -0.0 == 0.0) rows of an (n, 3) float array."""
    if v.shape[0] == 0:
        return 0
    w = v + 0.0
    order = np.lexsort((w[:, 2], w[:, 1], w[:, 0]))
    s = w[order]
    return int(1 + np.any(s[1:] != s[:-1], axis=1).sum())


# ---------------------------------------------------------------------------
# Diagnosis
# ---------------------------------------------------------------------------

def _components(n_vertices: int, faces: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected parts through shared vertices: (count, (m,) label per face)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    rows = np.concatenate([faces[:, 0], faces[:, 1]])
    cols = np.concatenate([faces[:, 1], faces[:, 2]])
    g = coo_matrix((np.ones(rows.size, np.int8), (rows, cols)), shape=(n_vertices, n_vertices))
    _, labels = connected_components(g, directed=False)
    face_label = labels[faces[:, 0]]
    uniq, face_label = np.unique(face_label, return_inverse=True)
    return int(uniq.size), face_label.ravel()


def _boundary_loops(faces: np.ndarray) -> list[np.ndarray]:
    """Boundary half-edges (u, v) with no twin, grouped into loops.

    Returns a list of (k, 2) arrays of directed half-edges as they appear in
    the faces, one per connected boundary curve.
    """
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    n = int(faces.max()) + 1 if faces.size else 0
    _, inv, counts = np.unique(_edge_key(half, n), return_inverse=True, return_counts=True)
    bnd = half[counts[inv] == 1]
    if bnd.size == 0:
        return []
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    verts, local = np.unique(bnd, return_inverse=True)
    local = local.reshape(-1, 2)
    g = coo_matrix((np.ones(len(local), np.int8), (local[:, 0], local[:, 1])),
                   shape=(verts.size, verts.size))
    _, lab = connected_components(g, directed=False)
    edge_lab = lab[local[:, 0]]
    return [bnd[edge_lab == k] for k in np.unique(edge_lab)]


def diagnose(vertices, faces) -> list[Problem]:
    """Everything that keeps a triangle mesh from being a usable closed solid.

    Parameters
    ----------
    vertices : (n, 3) array_like of float
    faces : (m, 3) array_like of int

    Returns
    -------
    list[Problem]
        Empty for a clean mesh: finite, triangles present, no degenerate
        triangles, every edge shared by exactly two triangles in opposite
        directions, positive volume, one part, no duplicate or unused
        vertices.  Fatal problems first.

    Raises
    ------
    TypeError, ValueError
        If the arrays do not have shapes (n, 3) and (m, 3) or the indices
        are not integers.
    """
    v = np.asarray(vertices)
    if v.ndim != 2 or v.shape[1] != 3 or not np.issubdtype(v.dtype, np.number):
        raise ValueError(f"vertices must be a numeric (n, 3) array, got shape {v.shape} dtype {v.dtype}")
    v = v.astype(np.float64, copy=False)
    f = np.asarray(faces)
    if f.size == 0:
        f = np.zeros((0, 3), np.int64)
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"faces must have shape (m, 3), got {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise TypeError(f"faces must hold integer vertex indices, got dtype {f.dtype}")
    f = f.astype(np.int64, copy=False)
    problems: list[Problem] = []
    n, m = v.shape[0], f.shape[0]

    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        problems.append(Problem("nonfinite", f"{int(bad.sum())} of its {n} vertices have NaN or infinite coordinates",
                                int(bad.sum()), True,
                                "re-export the mesh from its source; coordinates cannot be repaired"))
    if m == 0:
        problems.append(Problem("no_faces", f"it has {n} vertices but no triangles (a point cloud?)", 0, True,
                                "export the surface as a triangle mesh"))
        return problems
    lo, hi = int(f.min()), int(f.max())
    if lo < 0 or hi >= n:
        problems.append(Problem("bad_index", f"its triangles refer to vertices {lo}..{hi} but it has {n} vertices",
                                int(((f < 0) | (f >= n)).any(axis=1).sum()), True,
                                "the file is corrupt; re-export it"))
        return problems

    if not bad.any():
        # Geometry is judged on the mesh moved to the origin and scaled to unit
        # size: at 1e200 products overflow and at 1e-200 they underflow, which
        # made whole meshes look degenerate or inside out.
        centre, size = unit_frame(v[np.unique(f)])
        if np.isfinite(size) and size > 0:
            v = (v - centre) / size

    # Degenerate triangles: a repeated corner, or (numerically) zero area.
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    if not bad.any():
        p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        area2 = np.linalg.norm(np.cross(p1 - p0, p2 - p0), axis=1)
        ext = v[np.unique(f)]
        diag2 = float(np.sum((ext.max(axis=0) - ext.min(axis=0)) ** 2))
        zero = area2 <= 2 * DEGENERATE_AREA_REL * max(diag2, 1e-300)
    else:
        zero = np.zeros(m, bool)
    n_deg = int((repeated | zero).sum())
    if n_deg:
        problems.append(Problem("degenerate", f"{n_deg} of its {m} triangles are degenerate (zero area"
                                f"{', ' + str(int(repeated.sum())) + ' repeat a vertex' if repeated.any() else ''})",
                                n_deg, True,
                                "the safe repairs can drop triangles that repeat a vertex or sit on "
                                "duplicate points; remove the others in a mesh editor"))

    # Edge topology.
    good = f[~repeated]
    # Repeated copies of a triangle make their edges look non-manifold; the
    # safe repairs drop the copies, so they are a problem of their own.
    if len(good):
        _, first = np.unique(np.sort(good, axis=1), axis=0, return_index=True)
        n_copies = len(good) - len(first)
        if n_copies:
            problems.append(Problem("duplicate_faces", f"{n_copies} of its triangles repeat another triangle's "
                                    "three vertices", n_copies, True, "the safe repairs can drop the copies"))
            good = good[np.sort(first)]
    half = np.concatenate([good[:, [0, 1]], good[:, [1, 2]], good[:, [2, 0]]])
    _, counts = np.unique(_edge_key(half, n), return_counts=True)
    n_nonman = int((counts > 2).sum())
    if n_nonman:
        problems.append(Problem("non_manifold", f"{n_nonman} of its edges are shared by more than two triangles "
                                "(non-manifold)", n_nonman, True,
                                "separate or delete the extra sheets in a mesh editor; this cannot be repaired "
                                "automatically"))
    n_open = int((counts == 1).sum())
    if n_open:
        loops = _boundary_loops(good)
        largest = max(len(lp) for lp in loops)
        problems.append(Problem("holes", f"it has {len(loops)} hole(s) ({n_open} boundary edges, the largest "
                                f"hole has {largest})", len(loops), True,
                                f"the safe repairs can fill holes of up to {MAX_HOLE_EDGES} edges, or "
                                "close them in a mesh editor"))
    if not n_nonman:
        _, dcounts = np.unique(_edge_key(half, n, directed=True), return_counts=True)
        n_same = int((dcounts > 1).sum())
        if n_same:
            problems.append(Problem("inconsistent", f"its orientation is inconsistent ({n_same} edges are "
                                    "traversed twice in the same direction)", n_same, True,
                                    "the safe repairs can make the winding consistent"))
    if not any(p.kind in ("nonfinite", "non_manifold", "holes", "inconsistent") for p in problems):
        vol = signed_volume(v, good)
        if vol <= 0:
            problems.append(Problem("inverted", f"it is inside out (signed volume {vol:.6g} <= 0: its triangles "
                                    "face inwards)", 1, True,
                                    "the safe repairs can reverse the triangles"))

    # Non-fatal.
    n_parts, _ = _components(n, good) if good.size else (0, None)
    if n_parts > 1:
        problems.append(Problem("components", f"it has {n_parts} separate parts", n_parts, False,
                                "every part is used; delete stray parts in a mesh editor if they are unwanted"))
    if not bad.any():
        n_dup = n - _count_distinct_points(v)
        if n_dup:
            problems.append(Problem("duplicate_vertices", f"{n_dup} of its vertices repeat another's position "
                                    "exactly", n_dup, False, "the safe repairs can merge them"))
    n_unused = n - np.unique(f).size
    if n_unused:
        problems.append(Problem("unreferenced", f"{n_unused} of its vertices are used by no triangle", n_unused,
                                False, "the safe repairs can drop them"))
    problems.sort(key=lambda p: not p.fatal)
    return problems


# ---------------------------------------------------------------------------
# Repairs
# ---------------------------------------------------------------------------

def _drop_unreferenced(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    used = np.unique(f)
    if used.size == v.shape[0]:
        return v, f, 0
    remap = np.full(v.shape[0], -1, np.int64)
    remap[used] = np.arange(used.size)
    return np.ascontiguousarray(v[used]), remap[f], v.shape[0] - used.size


def _fix_winding(f: np.ndarray) -> tuple[np.ndarray, int]:
    """Flip triangles so each manifold edge is used once in each direction.

    Breadth-first over triangles sharing an edge; each part keeps the
    orientation of its first triangle.  Returns (faces, number flipped).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components
    m = f.shape[0]
    half = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    face_of = np.tile(np.arange(m), 3)
    key = np.sort(half, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    ks = key[order]
    same_as_next = np.all(ks[1:] == ks[:-1], axis=1)
    i = np.nonzero(same_as_next)[0]
    a, b = order[i], order[i + 1]
    fa, fb = face_of[a], face_of[b]
    # Consistent neighbours traverse the shared edge in opposite directions.
    parity = (half[a, 0] == half[b, 0]).astype(np.int8)   # 1: must differ in flip state
    g = coo_matrix((np.ones(fa.size), (fa, fb)), shape=(m, m)).tocsr()
    par = {}
    for x, y, p in zip(fa.tolist(), fb.tolist(), parity.tolist()):
        par[(x, y)] = p
        par[(y, x)] = p
    flip = np.zeros(m, bool)
    seen = np.zeros(m, bool)
    n_comp, labels = connected_components(g, directed=False)
    for c in range(n_comp):
        start = int(np.argmax(labels == c))
        nodes, pred = breadth_first_order(g, start, directed=False, return_predecessors=True)
        seen[nodes] = True
        for node in nodes[1:].tolist():
            p = int(pred[node])
            flip[node] = flip[p] ^ bool(par[(p, node)])
        if 2 * int(flip[nodes].sum()) > nodes.size:      # keep the majority's orientation
            flip[nodes] = ~flip[nodes]
    out = f.copy()
    out[flip] = out[flip][:, ::-1]
    return out, int(flip.sum())


def _fill_holes(v: np.ndarray, f: np.ndarray, max_edges: int) -> tuple[np.ndarray, np.ndarray, list[int], int]:
    """Fan-fill simple boundary loops of at most ``max_edges`` edges.

    Returns (vertices, faces, sizes of filled loops, number of loops left open).
    """
    new_v, new_f, filled, left = [], [], [], 0
    base = v.shape[0]
    for loop in _boundary_loops(f):
        starts = loop[:, 0]
        simple = np.unique(starts).size == len(loop) and np.unique(loop[:, 1]).size == len(loop)
        if len(loop) > max_edges or not simple or len(loop) < 3:
            left += 1
            continue
        if len(loop) == 3:                     # a triangular hole: one triangle
            u = loop[0, 0]
            nxt = dict(zip(loop[:, 0].tolist(), loop[:, 1].tolist()))
            a, b = u, nxt[u]
            c = nxt[b]
            new_f.append(np.array([[b, a, c]], np.int64))
        else:
            c = base + len(new_v)
            new_v.append(v[np.unique(loop)].mean(axis=0))
            # Existing face uses u -> w; the patch must use w -> u.
            new_f.append(np.column_stack([loop[:, 1], loop[:, 0], np.full(len(loop), c)]))
        filled.append(len(loop))
    if new_f:
        v = np.concatenate([v, np.array(new_v).reshape(-1, 3)])
        f = np.concatenate([f] + new_f)
    return v, f, filled, left


def _fix_inversion(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Reverse inside-out parts; a negative part inside another is a cavity and stays."""
    n_parts, label = _components(v.shape[0], f)
    notes = []
    if n_parts == 1:
        if signed_volume(v, f) < 0:
            notes.append(f"reversed all {f.shape[0]} triangles (the mesh was inside out)")
            return np.ascontiguousarray(f[:, ::-1]), notes
        return f, notes
    import igl
    f = f.copy()
    vols = [signed_volume(v, f[label == k]) for k in range(n_parts)]
    for k in range(n_parts):
        if vols[k] >= 0:
            continue
        probe = v[f[label == k][0, 0]][None]
        others = f[label != k]
        wn = float(np.abs(igl.winding_number(v, np.ascontiguousarray(others), probe))[0]) if others.size else 0.0
        if wn > 0.5:
            notes.append(f"kept part {k + 1} as a cavity (negative volume {vols[k]:.4g}, inside another part)")
            continue
        sel = label == k
        f[sel] = f[sel][:, ::-1]
        notes.append(f"reversed the {int(sel.sum())} triangles of part {k + 1} (it was inside out)")
    total = signed_volume(v, f)
    if total < 0:
        f = np.ascontiguousarray(f[:, ::-1])
        notes.append(f"reversed all {f.shape[0]} triangles (the mesh was inside out)")
    return f, notes


def repair_mesh(vertices, faces, max_hole_edges: int = MAX_HOLE_EDGES) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Apply the safe repairs (module docstring) and say what changed.

    Parameters
    ----------
    vertices : (n, 3) float64, finite
    faces : (m, 3) int64, valid indices
    max_hole_edges : int
        Largest hole filled.

    Returns
    -------
    vertices : (n', 3) float64
    faces : (m', 3) int64
    repairs : list[str]
        One sentence per change; empty if nothing changed.
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    notes: list[str] = []
    n0 = v.shape[0]
    v, f = merge_identical_vertices(v, f)
    if v.shape[0] < n0:
        notes.append(f"merged {n0 - v.shape[0]} duplicate vertices")
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    if repeated.any():
        f = f[~repeated]
        notes.append(f"dropped {int(repeated.sum())} triangles that repeat a vertex")
    if f.shape[0]:
        _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
        if first.size < f.shape[0]:
            notes.append(f"dropped {f.shape[0] - first.size} repeated copies of triangles")
            f = f[np.sort(first)]
    v, f, n_unused = _drop_unreferenced(v, f)
    if n_unused:
        notes.append(f"dropped {n_unused} vertices used by no triangle")
    if f.shape[0] == 0:
        return v, f, notes
    _, counts = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1),
                          axis=0, return_counts=True)
    if (counts > 2).any():
        return v, f, notes           # non-manifold: winding and holes are ill-defined
    f, n_flipped = _fix_winding(f)
    if n_flipped:
        notes.append(f"flipped {n_flipped} triangles to make the winding consistent")
    if (counts == 1).any():
        vol_before = signed_volume(v, f)
        v, f, filled, left = _fill_holes(v, f, int(max_hole_edges))
        if filled:
            sizes = f"{min(filled)}" if min(filled) == max(filled) else f"{min(filled)}-{max(filled)}"
            notes.append(f"filled {len(filled)} hole(s) of {sizes} edges, adding "
                         f"{abs(signed_volume(v, f) - vol_before):.3g} to the volume")
    edges_ok = not (np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1),
                              axis=0, return_counts=True)[1] != 2).any()
    if edges_ok:
        f, inv_notes = _fix_inversion(v, f)
        notes += inv_notes
    return v, np.ascontiguousarray(f, dtype=np.int64), notes


# ---------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------

_REASON = {
    "target": "a target must enclose a volume (closed, manifold, consistently oriented outward), "
              "so its volume is undefined",
    "tool": "a tool needs a closed, manifold, outward-oriented surface for its signed distance",
}
_VOLUME_KINDS = ("holes", "non_manifold", "inconsistent")
_INVERTED_REASON = {
    "target": "a target's triangles must face outwards, so that its volume is positive",
    "tool": "a tool's triangles must face outwards, or inside and outside swap",
}


def _refusal(path: Path, role: str, fatal: list[Problem], repaired: bool) -> str:
    what = "; ".join(p.message for p in fatal)
    if any(p.kind in _VOLUME_KINDS for p in fatal):
        reason = _REASON[role]
    elif any(p.kind == "inverted" for p in fatal):
        reason = _INVERTED_REASON[role]
    else:
        reason = ""
    advice = "; ".join(dict.fromkeys(p.advice for p in fatal))
    if repaired:
        advice = advice.replace("the safe repairs can", "the safe repairs could not")
        advice = f"left after the safe repairs; {advice}"
    text = f"{path}: cannot use it as a {role}: {what}"
    if reason:
        text += f" ({reason})"
    return f"{text}. To fix: {advice}."


def load_checked(path, repair: bool = False, role: str = "target",
                 max_hole_edges: int = MAX_HOLE_EDGES) -> tuple[np.ndarray, np.ndarray, CheckReport]:
    """Read a mesh file and make sure it can be used as a target or a tool.

    Parameters
    ----------
    path : str or os.PathLike
        OBJ, PLY, STL or OFF file.
    repair : bool
        Apply the safe repairs listed in the module docstring.
    role : {"target", "tool"}
        Only changes the wording of the reason given when refusing.
    max_hole_edges : int
        Largest hole ``repair=True`` fills.

    Returns
    -------
    vertices : (n, 3) float64
    faces : (m, 3) int64, closed, manifold, outward oriented
    report : CheckReport

    Raises
    ------
    MeshError
        One line: the file, the problem(s), and what to do.  Raised for a
        missing, empty, unreadable or unsupported file, and for any fatal
        problem left (non-finite coordinates, no triangles, degenerate
        triangles, non-manifold edges, holes, inconsistent or inverted
        orientation).  The file is never modified.
    ValueError
        For an unknown ``role``.
    """
    if role not in ROLES:
        raise ValueError(f"role must be one of {ROLES}, got {role!r}")
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    path = Path(path)
    try:
        v, f = load_mesh(path)
    except FileNotFoundError:
        raise MeshError(f"{path}: no such file (looked in {path.resolve().parent}); check the name and "
                        "the working directory.") from None
    report = CheckReport(path=path, role=role)
    found = diagnose(v, f)
    report.found = found
    if repair and not any(p.kind in ("nonfinite", "no_faces", "bad_index") for p in found) and found:
        v, f, report.repairs = repair_mesh(v, f, max_hole_edges)
        left = diagnose(v, f) if f.shape[0] else [Problem("no_faces", "no triangles are left", 0, True,
                                                          "the file holds no usable surface")]
    else:
        left = found
    fatal = [p for p in left if p.fatal]
    if fatal:
        raise MeshError(_refusal(path, role, fatal, bool(report.repairs)))
    report.warnings = [f"{path.name}: {p}" for p in left]
    report.n_vertices, report.n_faces = int(v.shape[0]), int(f.shape[0])
    report.volume = signed_volume(v, f)
    return np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f, dtype=np.int64), report
