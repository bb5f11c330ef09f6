"""Stacks of 3 x 3 systems in closed form: the same bits on every CPU and at every address.

``np.linalg.det`` and ``np.linalg.solve`` hand each 3 x 3 matrix to
LAPACK, which copies it into a scratch buffer and runs OpenBLAS's kernels
for the CPU at hand.  Some of OpenBLAS's AVX-512 kernels have rounded
differently with a buffer's address (they peeled leading elements up to a
64-byte boundary; OpenBLAS fixed that for its sum kernels in 2026), so on
such a CPU the same matrix may give a different last bit from one call
to the next.  The engine's replay inversion
(:meth:`curlsculpt.core.sculpt.session.SculptSession.unreplay`) places
vertices with these solves, and the remesher follows the exact
positions, so one bit can change a stroke's topology.  That is the
suspected cause of a CI failure on another machine, where the built-in
drag scene played to two meshes of the same triangle count but different
vertices in one test process (these solves were LAPACK's only work on
that scene's path; on this project's AMD machine the two plays agree and
LAPACK gives the same bits at every offset).  Here each result is a fixed
sequence of numpy's element-wise multiplies and adds, each rounded once,
so it depends only on the numbers.

Conventions
-----------
matrices : (k, 3, 3) float64, row-major: ``matrices[i, r, c]`` is row r, column c
vectors : (k, 3) float64
"""
from __future__ import annotations

import numpy as np


def _as_stack(matrices) -> np.ndarray:
    m = np.asarray(matrices, dtype=np.float64)
    if m.ndim != 3 or m.shape[1:] != (3, 3):
        raise ValueError(f"matrices must have shape (k, 3, 3), got {m.shape}")
    return m


def _cofactors(m: np.ndarray) -> np.ndarray:
    """(k, 3, 3) cofactor matrices C, ``C[i, r, c]`` the signed minor of entry (r, c)."""
    a, b, c = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    d, e, f = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    g, h, i = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    out = np.empty_like(m)
    out[:, 0, 0] = e * i - f * h
    out[:, 0, 1] = f * g - d * i
    out[:, 0, 2] = d * h - e * g
    out[:, 1, 0] = c * h - b * i
    out[:, 1, 1] = a * i - c * g
    out[:, 1, 2] = b * g - a * h
    out[:, 2, 0] = b * f - c * e
    out[:, 2, 1] = c * d - a * f
    out[:, 2, 2] = a * e - b * d
    return out


def _det(m: np.ndarray, cof: np.ndarray) -> np.ndarray:
    return m[:, 0, 0] * cof[:, 0, 0] + m[:, 0, 1] * cof[:, 0, 1] + m[:, 0, 2] * cof[:, 0, 2]


def det3(matrices) -> np.ndarray:
    """Determinants (k,) float64 of a stack of 3 x 3 matrices, by cofactors along the first row.

    Raises
    ------
    ValueError
        If ``matrices`` is not (k, 3, 3).
    """
    m = _as_stack(matrices)
    return _det(m, _cofactors(m))


def solve3(matrices, vectors) -> np.ndarray:
    """x (k, 3) float64 with ``matrices[i] @ x[i] = vectors[i]``, by the adjugate (Cramer's rule).

    The caller keeps the matrices away from singular (the replay's
    Newton steps take only Jacobians with ``|det| > 1e-12``); a singular
    matrix gives inf or nan rows, as a division by zero does.  For the
    well-conditioned Jacobians of a replay the answer agrees with
    ``np.linalg.solve`` to a few ulps (tests check it), and Newton's
    method corrects what rounding is left.

    Raises
    ------
    ValueError
        If ``matrices`` is not (k, 3, 3) or ``vectors`` not (k, 3).
    """
    m = _as_stack(matrices)
    v = np.asarray(vectors, dtype=np.float64)
    if v.shape != (m.shape[0], 3):
        raise ValueError(f"vectors must have shape ({m.shape[0]}, 3) to match the matrices, got {v.shape}")
    cof = _cofactors(m)
    det = _det(m, cof)
    # x = adj(M) v / det, adj(M) = C^T: x[c] = sum_r C[r, c] v[r]
    x = np.empty_like(v)
    for col in range(3):
        x[:, col] = (cof[:, 0, col] * v[:, 0] + cof[:, 1, col] * v[:, 1] + cof[:, 2, col] * v[:, 2]) / det
    return x
