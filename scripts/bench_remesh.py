"""Per-call cost of split_long_edges / collapse_short_edges in the footprint stroke.

    cd /work/main && PYTHONPATH=. .venv/bin/python scripts/bench_remesh.py [runs]

Runs the foot press stroke ``runs`` times (default 4; the first one compiles
or loads the numba caches and is discarded) with the remesh entry points
wrapped by a timer, and prints the median ms per call and per frame.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from curlsculpt.core import scenes
from curlsculpt.core.geometry import remesh, shapes
from curlsculpt.core.sculpt import remesher as refine
from curlsculpt.core.sculpt import session as engine
from curlsculpt.core.tool import spec as tools

TIMES = {"split": [], "collapse": []}
COUNTS = {"split": [], "collapse": []}


def _wrap(name, fn, count):
    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        TIMES[name].append(1e3 * (time.perf_counter() - t0))
        COUNTS[name].append(count(out))
        return out
    return timed


remesh.split_long_edges = _wrap("split", remesh.split_long_edges, lambda r: r.n_splits)
remesh.collapse_short_edges = _wrap("collapse", remesh.collapse_short_edges, lambda r: r.n_collapses)


def main(runs=4):
    tool = tools.make_tool('foot')
    v, f = shapes.earth_slab(76)
    st = scenes.press_stroke(tool, 0.1, 0.1, 60)
    per_run = []
    for run in range(runs):
        for k in TIMES:
            TIMES[k].clear()
            COUNTS[k].clear()
        S = engine.SculptSession(v, f, tool.sdf, st[0][0], R=0.1,
                                 remesher=refine.Remesher(tool.sdf.spacing))
        stats = scenes.run_stroke(S, st)
        live = [s for s in stats if s.engaged and s.vertices_advected]
        row = {k: np.median([s.ms.get(k, 0) for s in live]) for k in ['advect', 'remesh', 'replay']}
        for k in TIMES:
            row[k] = np.median(TIMES[k]) if TIMES[k] else float('nan')
            row[k + "_calls"] = len(TIMES[k])
            row[k + "_n"] = int(np.sum(COUNTS[k]))
        row["faces"] = len(S.faces)
        per_run.append(row)
        print(f"run {run}: " + "  ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                                         for k, v in row.items()), flush=True)
    keep = per_run[1:] if len(per_run) > 1 else per_run
    print("\nmedian over runs (first discarded):")
    print(f"{'quantity':<16}{'median ms':>12}")
    for k in ['split', 'collapse', 'advect', 'remesh', 'replay']:
        print(f"{k:<16}{np.median([r[k] for r in keep]):>12.3f}")
    tot = np.median([r['remesh'] + r['replay'] for r in keep])
    print(f"{'remesh+replay':<16}{tot:>12.3f}")
    print(f"{'split+collapse':<16}{np.median([r['split'] + r['collapse'] for r in keep]):>12.3f}")
    r = keep[-1]
    print(f"calls: split {r['split_calls']} ({r['split_n']} splits), "
          f"collapse {r['collapse_calls']} ({r['collapse_n']} collapses), final faces {r['faces']}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4)
