"""``python -m curlsculpt.app.crossings_worker FILE.npz``: print how many triangle pairs of a mesh cross.

The worker process of :mod:`curlsculpt.app.checker`.  ``FILE.npz`` holds ``vertices``
(n, 3) float64 and ``faces`` (m, 3) int64; the count goes to stdout (exit
0), a message to stderr otherwise (exit 2).
"""
from __future__ import annotations

import sys


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m curlsculpt.app.crossings_worker FILE.npz", file=sys.stderr)
        return 2
    from curlsculpt.app.background import lower_priority
    lower_priority()       # a check never takes the CPU from the window's frame
    try:
        import numpy as np

        from curlsculpt.core.geometry.mesh import self_intersections
        with np.load(argv[0]) as data:
            pairs = self_intersections(data["vertices"], data["faces"])
    except Exception as exc:  # noqa: BLE001 - reported to the window
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    print(len(pairs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
