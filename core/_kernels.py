"""Every numba kernel of the engine.  Private: they check nothing."""
from __future__ import annotations

import numba as nb
import numpy as np

from .constants import NUMBA_FLAGS, NUMBA_PARALLEL_FLAGS


@nb.njit(**NUMBA_FLAGS)
def signed_volume(vertices, faces, origin):
    total = 0.0
    for f in range(faces.shape[0]):
        a = vertices[faces[f, 0]] - origin
        b = vertices[faces[f, 1]] - origin
        c = vertices[faces[f, 2]] - origin
        total += (a[0] * (b[1] * c[2] - b[2] * c[1])
                  + a[1] * (b[2] * c[0] - b[0] * c[2])
                  + a[2] * (b[0] * c[1] - b[1] * c[0]))
    return total / 6.0
