"""numba kernels of :mod:`curlsculpt.app.viewport`: the render mesh's crease split, kept up frame by frame.

:func:`curlsculpt.core.geometry.mesh.crease_split_normals` computes every
face's normal and corner angles (three arctangents a face), sorts all the
corners by vertex and groups each vertex's fan.  From one frame to the next
only the faces that remeshing rewrote or whose vertices moved change, and
most fans are one group, so the viewport's split does less, into buffers it
keeps (nothing is allocated per frame):

* :func:`frames_and_fans` redoes the normals of the changed faces (and
  keeps what their angles come from), and in the same pass over the faces
  finds the vertices whose fan is one group (every face within the half
  feature angle of the vertex's first face, as ``crease_split`` tests);
  only the other vertices' corners are sorted, for the pairing.
* :func:`corner_angles` computes every corner angle from what was kept, in
  a branch-free loop that vectorises: two arctangents a face (the third
  angle is pi less the other two), each Cephes' rational approximation
  (:func:`_atan2_up`), within two ulps of ``atan2``.
* :func:`render_mesh` numbers the render vertices as ``crease_split`` does
  (in vertex order, a split vertex's groups in the order of their first
  corners) and writes the render faces, normals and points into the arrays
  VTK draws from, saying whether a face changed.

The grouping reads only the face normals, which are the same bits as
``crease_split``'s, so the render vertices and faces are the same; the
normals agree to rounding (1e-16).  :func:`tint` colours the contact region
in place.  Private: they check nothing.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from curlsculpt.core.constants import NUMBA_FLAGS, NUMBA_VECTOR_FLAGS
from curlsculpt.core.geometry.kernel_primitives import face_edges as _face_edges
from curlsculpt.core.geometry.kernel_primitives import group_fan as _group_fan
from curlsculpt.core.geometry.kernel_primitives import root as _root

# Cephes' atan (S. L. Moshier, atan.c): atan(t) = t + t^3 P(t^2) / Q(t^2) on [-0.42, 0.66] after
# reducing t > tan(3 pi / 8) by pi/2 - atan(1 / t) and t > 0.66 by pi/4 + atan((t - 1) / (t + 1));
# relative error below 2e-16.
_P0, _P1, _P2, _P3, _P4 = (-8.750608600031904122785e-01, -1.615753718733365076637e+01,
                           -7.500855792314704667340e+01, -1.228866684490136173410e+02,
                           -6.485021904942025371773e+01)
_Q0, _Q1, _Q2, _Q3, _Q4 = (2.485846490142306297962e+01, 1.650270098316988542046e+02,
                           4.328810604912902668951e+02, 4.853903996359136964868e+02,
                           1.945506571482613964425e+02)
_T3P8 = 2.41421356237309504880            # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17   # pi/2 less the double nearest it


@nb.njit(inline="always", **NUMBA_VECTOR_FLAGS)
def _atan2_up(y, x):
    """atan2(y, x) in [0, pi] for y > 0 (a corner's angle from |e x g| and e . g), without branches:
    the reduced argument is one quotient whose terms are picked by selects."""
    u = abs(x)
    big = y > _T3P8 * u
    small = y <= 0.66 * u
    num = -u if big else (y if small else y - u)
    den = y if big else (u if small else y + u)
    base = 0.5 * np.pi if big else (0.0 if small else 0.25 * np.pi)
    extra = _MOREBITS if big else (0.0 if small else 0.5 * _MOREBITS)
    t = num / den
    z = t * t
    p = (((_P0 * z + _P1) * z + _P2) * z + _P3) * z + _P4
    q = ((((z + _Q0) * z + _Q1) * z + _Q2) * z + _Q3) * z + _Q4
    a = base + (t * (z * p / q) + t + extra)
    return a if x >= 0.0 else np.pi - a


@nb.njit(**NUMBA_VECTOR_FLAGS)
def face_frames(vertices, faces, seen, frames, moved):
    """Bring the unit normals ``fn`` (>= m, 3) and the corner angles ``ang0``, ``ang1``, ``ang2`` (>= m,) of
    ``frames`` (a :class:`~curlsculpt.app.render_arrays.FaceFrames`) up to date; returns the faces redone.

    ``seen`` (a :class:`~curlsculpt.app.render_arrays.SeenMesh`) holds the
    vertices ``seen_v`` and faces ``seen_f`` the frames were last computed
    for (their first ``n_seen`` and ``m_seen`` rows); they are updated.  A face is redone when its row is
    new or changed, or a vertex of it moved or is new: its normal (zero
    without area, bit for bit ``crease_split``'s), and twice its area
    ``area2`` and the dot products ``dot0``, ``dot1`` (>= m,) whose
    arctangents with it are its angles at corners 0 and 1.  The angles of
    every face are then computed from those in a loop without branches,
    which vectorises (the third angle is pi less the other two; zero
    without area).  ``moved`` (uint8, >= n) is scratch.
    """
    seen_v, seen_f, n_seen, m_seen = seen
    fn, area2, dot0, dot1, ang0, ang1, ang2 = frames
    n = vertices.shape[0]
    m = faces.shape[0]
    for v in range(n):
        if v >= n_seen or (vertices[v, 0] != seen_v[v, 0] or vertices[v, 1] != seen_v[v, 1]
                           or vertices[v, 2] != seen_v[v, 2]):
            moved[v] = 1
            seen_v[v, 0] = vertices[v, 0]
            seen_v[v, 1] = vertices[v, 1]
            seen_v[v, 2] = vertices[v, 2]
        else:
            moved[v] = 0
    redone = 0
    for f in range(m):
        a = faces[f, 0]
        b = faces[f, 1]
        c = faces[f, 2]
        if f < m_seen and a == seen_f[f, 0] and b == seen_f[f, 1] and c == seen_f[f, 2] \
                and (moved[a] | moved[b] | moved[c]) == 0:
            continue
        seen_f[f, 0] = a
        seen_f[f, 1] = b
        seen_f[f, 2] = c
        redone += 1
        e0x, e0y, e0z, e1x, e1y, e1z, e2x, e2y, e2z, nx, ny, nz, s = _face_edges(vertices, faces, f)
        area2[f] = s
        dot0[f] = -(e2x * e0x + e2y * e0y + e2z * e0z)
        dot1[f] = -(e0x * e1x + e0y * e1y + e0z * e1z)
        if s == 0.0:
            fn[f, 0] = 0.0
            fn[f, 1] = 0.0
            fn[f, 2] = 0.0
        else:
            fn[f, 0] = nx / s
            fn[f, 1] = ny / s
            fn[f, 2] = nz / s
    for f in range(m):
        s = area2[f]
        p = _atan2_up(s, dot0[f])
        q = _atan2_up(s, dot1[f])
        flat = s == 0.0
        ang0[f] = 0.0 if flat else p
        ang1[f] = 0.0 if flat else q
        ang2[f] = 0.0 if flat else max(np.pi - p - q, 0.0)
    return redone


@nb.njit(**NUMBA_FLAGS)
def vertex_fans(faces, n, frames, rec, cos_half, fans):
    """One pass over the corners: which vertices' fans are one group, and those groups' normals;
    returns the number of corners of the other vertices, which are sorted for the pairing.

    ``rec`` (>= n, 8) is a record per vertex, one cache line: its first
    face's normal (0:3); its state (3): -1 without faces, 0 when every
    face of its fan is within the half feature angle of the first
    (``cos_half``, as ``crease_split`` tests) so that the fan is one
    group, 1 when it must be paired; the angle-weighted sum of its faces'
    normals (4:7), summed in face order as ``crease_split`` does; and its
    number of corners (7).  The corners of the vertices to pair,
    ascending, are ``order[start[v]:start[v] + rec[v, 7]]`` (``fans``, a
    :class:`~curlsculpt.app.render_arrays.VertexFans`: ``start``, ``fill``
    and ``pair``, a bool, >= n; ``fill`` and ``pair`` are scratch).
    ``frames`` is a ``FaceFrames``.
    """
    fn = frames.normals
    ang0 = frames.ang0
    ang1 = frames.ang1
    ang2 = frames.ang2
    start, fill, pair, order = fans
    m = faces.shape[0]
    for v in range(n):
        rec[v, 3] = -1.0
        rec[v, 4] = 0.0
        rec[v, 5] = 0.0
        rec[v, 6] = 0.0
        rec[v, 7] = 0.0
    for f in range(m):
        fx = fn[f, 0]
        fy = fn[f, 1]
        fz = fn[f, 2]
        for j in range(3):
            v = faces[f, j]
            state = rec[v, 3]
            if state < 0.0:
                rec[v, 0] = fx
                rec[v, 1] = fy
                rec[v, 2] = fz
                state = 0.0
            if state == 0.0 and fx * rec[v, 0] + fy * rec[v, 1] + fz * rec[v, 2] < cos_half:
                state = 1.0
            rec[v, 3] = state
            w = ang0[f] if j == 0 else (ang1[f] if j == 1 else ang2[f])
            rec[v, 4] += w * fx
            rec[v, 5] += w * fy
            rec[v, 6] += w * fz
            rec[v, 7] += 1.0
    total = 0
    for v in range(n):
        start[v] = total
        fill[v] = total
        pair[v] = rec[v, 3] > 0.0      # a small copy of the states for the pass below
        if pair[v]:
            total += int(rec[v, 7])
    if total:
        for f in range(m):
            for j in range(3):
                v = faces[f, j]
                if pair[v]:
                    order[fill[v]] = 3 * f + j
                    fill[v] += 1
    return total


@nb.njit(inline="always", **NUMBA_FLAGS)
def _put_normal(normals, i, x, y, z):
    """Row i of ``normals`` = (x, y, z) made unit as ``crease_split`` does (left zero when it is zero)."""
    s = np.sqrt(x ** 2 + y ** 2 + z ** 2)
    if s > 0.0:
        x /= s
        y /= s
        z /= s
    normals[i, 0] = x
    normals[i, 1] = y
    normals[i, 2] = z


@nb.njit(**NUMBA_FLAGS)
def render_mesh(vertices, faces, frames, rec, fans, groups, cos_feature, out, compare):
    """Number the render vertices and write the render mesh; returns (r, whether its faces changed).

    From :func:`vertex_fans`' records: a vertex whose fan is one group is
    one render vertex ``vid[v]`` (>= n,), with the record's normal; a
    split vertex's corners are paired as ``crease_split`` does (faces
    sharing an edge through it within the feature angle, ``cos_feature``,
    join; a face without area joins one neighbour), each group one render
    vertex, the corners' in ``crid`` (>= 3 m,), its normal summed over
    its corners in face order.  ``parent`` and ``gid`` (>= the split
    vertices' corners) are scratch.  Writes ``src`` (>= r,), the source
    vertex of each render vertex, ``points`` (>= r, 3) their positions,
    ``normals`` (>= r, 3) their unit normals and ``conn`` (>= 3 m,) the
    render faces flattened.  With ``compare``, ``conn`` holds the
    previous frame's faces (the same m) and the answer says whether any
    corner differs; without, it is True.  ``frames``, ``fans``, ``groups``
    and ``out`` are the :mod:`curlsculpt.app.render_arrays` bundles
    ``FaceFrames``, ``VertexFans``, ``FanGroups`` (``parent``, ``gid``,
    ``vid``, ``crid``) and ``RenderBuffers`` (``src``, ``points``,
    ``conn``, ``normals``).
    """
    fn = frames.normals
    ang0 = frames.ang0
    ang1 = frames.ang1
    ang2 = frames.ang2
    start = fans.start
    order = fans.order
    parent, gid, vid, crid = groups
    src, points, conn, normals = out
    n = vertices.shape[0]
    m = faces.shape[0]
    r = 0
    for v in range(n):
        state = rec[v, 3]
        if state < 0.0:
            continue
        if state == 0.0:
            vid[v] = r
            src[r] = v
            points[r, 0] = vertices[v, 0]
            points[r, 1] = vertices[v, 1]
            points[r, 2] = vertices[v, 2]
            _put_normal(normals, r, rec[v, 4], rec[v, 5], rec[v, 6])
            r += 1
            continue
        vid[v] = -1
        lo = start[v]
        hi = lo + int(rec[v, 7])
        _group_fan(faces, fn, order, lo, hi, parent, cos_feature)
        r0 = r
        for p in range(lo, hi):
            x = _root(parent, p)
            if x == p:
                gid[p] = r
                src[r] = v
                points[r, 0] = vertices[v, 0]
                points[r, 1] = vertices[v, 1]
                points[r, 2] = vertices[v, 2]
                normals[r, 0] = 0.0
                normals[r, 1] = 0.0
                normals[r, 2] = 0.0
                r += 1
            c = order[p]
            i = gid[x]
            crid[c] = i
            f = c // 3
            j = c - 3 * f
            w = ang0[f] if j == 0 else (ang1[f] if j == 1 else ang2[f])
            normals[i, 0] += w * fn[f, 0]
            normals[i, 1] += w * fn[f, 1]
            normals[i, 2] += w * fn[f, 2]
        for i in range(r0, r):
            _put_normal(normals, i, normals[i, 0], normals[i, 1], normals[i, 2])
    changed = not compare
    for f in range(m):
        for j in range(3):
            k = 3 * f + j
            i = vid[faces[f, j]]
            if i < 0:
                i = crid[k]
            if conn[k] != i:
                changed = True
                conn[k] = i
    return r, changed


@nb.njit(**NUMBA_FLAGS)
def tint(src, r, index, mark, colours, plain, touched):
    """Colour the ``r`` render vertices ``colours`` (>= r, 3) uint8: ``touched`` (3,) where their source
    vertex ``src[i]`` is in ``index`` (k,), ``plain`` (3,) elsewhere; returns how many are touched.

    ``mark`` (uint8, > every source vertex and index) is all zero and left so.
    """
    for i in range(index.shape[0]):
        mark[index[i]] = 1
    count = 0
    for i in range(r):
        if mark[src[i]]:
            colours[i, 0] = touched[0]
            colours[i, 1] = touched[1]
            colours[i, 2] = touched[2]
            count += 1
        else:
            colours[i, 0] = plain[0]
            colours[i, 1] = plain[1]
            colours[i, 2] = plain[2]
    for i in range(index.shape[0]):
        mark[index[i]] = 0
    return count
