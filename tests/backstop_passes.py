"""Helpers of the backstop's tests (tests/test_backstop*.py): a first backstop pass that misses a spike.
Not a test module (no ``test_`` prefix)."""
import numpy as np

from curlsculpt.core.geometry.crossings import find_crossings


def two_spikes(s, apart=0.6):
    """Push two top vertices of session ``s``'s slab, ``apart`` across, down through its bottom.

    Returns (a, b, b_before): the print's lowest top vertex, the other one and where it was.
    """
    top = np.flatnonzero(s.rest[:, 2] == s.rest[:, 2].max())
    a = int(top[np.argmin(s.vertices[top, 2])])
    b = int(top[np.argmin(np.abs(np.linalg.norm(s.vertices[top, :2] - s.vertices[a, :2], axis=1) - apart))])
    b_before = s.vertices[b].copy()
    for i in (a, b):
        s.mesh.vertices[i, 2] = s.rest[:, 2].min() - 0.08
    s.mesh.refresh_volume(np.array([a, b]))
    return a, b, b_before


def first_pass_misses(real, b, b_before, calls):
    """A ``resolve_crossings`` whose first call resolves the mesh with vertex ``b`` back at ``b_before`` and
    then puts ``b`` where it was given (as if the pass had not reached it); later calls are ``real``'s.
    Each call's pair count is appended to ``calls``."""
    def resolve(V, F, P, **kw):
        calls.append(len(P))
        if len(calls) > 1:
            return real(V, F, P, **kw)
        W = V.copy()
        W[b] = b_before
        result = real(W, F, find_crossings(W, F), **kw)
        (k,) = np.flatnonzero(result.source == b)
        result.vertices[k] = V[b]
        return result
    return resolve
