"""Benchmark SignedDistanceGrid.from_mesh (fast band sampler) against full libigl sampling.

    .venv/bin/python scripts/bench_sdf.py [--repeat 3] [--cases bunny64,fist]

Columns: cold build seconds of ``from_mesh`` (``new s``: the band sampler,
median of --repeat; numba kernels already compiled, no SDF cache), the same
for the all-libigl reference sampler (``old s``: one run; it is also the
accuracy reference), exact queries (numba exact-to-rounding + libigl) of the
band sampler and libigl queries of the reference, max |error| / h on nodes
with |d| < 3h and on 3h <= |d| < cap, and the number of nodes whose sign
differs.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import trimesh

from curlsculpt.core import constants
from curlsculpt.core.tool.library import RESOURCES
from curlsculpt.core.tool.sdf import SignedDistanceGrid, _sample_band_distance, _sample_band_distance_libigl

#: The meshes come from the installed package (curlsculpt.resources), wherever the script runs.
ASSETS = RESOURCES
CASES = {
    "bunny48": ("bunny.off", 0.6, 48),
    "bunny64": ("bunny.off", 0.6, 64),
    "bunny96": ("bunny.off", 0.6, 96),
    "fist64": ("hand_fist.off", 0.6, 64),
    "foot64": ("foot_left.obj", 0.8, 64),
}
MAX_BAND = 0.2


def load(name, size):
    m = trimesh.load(ASSETS / name, process=False, force="mesh")
    v = np.asarray(m.vertices, dtype=np.float64)
    v = v - 0.5 * (v.min(axis=0) + v.max(axis=0))
    v *= size / (v.max(axis=0) - v.min(axis=0)).max()
    return v, np.asarray(m.faces, dtype=np.int64)


def grid_params(v, max_band, resolution):
    lo, hi = v.min(axis=0), v.max(axis=0)
    h = float((hi - lo).max()) / resolution
    extra = constants.SDF_GRID_EXTRA_CELLS
    pad, cap = max_band + extra * h, max_band + (extra - 1) * h
    return lo - pad, h, np.ceil((hi - lo + 2 * pad) / h).astype(int) + 1, cap


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cases", default=",".join(CASES))
    args = ap.parse_args()
    # Compile (or load from the numba cache) outside the timings.
    ico = trimesh.creation.icosphere(2, 0.3)
    SignedDistanceGrid.from_mesh(ico.vertices, ico.faces, 0.1, 8)

    head = (f"{'mesh':<9} {'tris':>6} {'grid':>13} {'new s':>6} {'old s':>6} {'exact new':>9} "
            f"{'igl new':>8} {'igl old':>8} {'err<3h/h':>9} {'err band/h':>10} {'sign':>5}")
    print(head)
    print("-" * len(head))
    for case in args.cases.split(","):
        fname, size, res = CASES[case]
        v, f = load(fname, size)
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            SignedDistanceGrid.from_mesh(v, f, max_band=MAX_BAND, resolution=res)
            times.append(time.perf_counter() - t)
        origin, h, shape, cap = grid_params(v, MAX_BAND, res)
        st_new, st_old = {}, {}
        fast = _sample_band_distance(v, f, origin, h, shape, cap, stats=st_new)
        t = time.perf_counter()
        ref = _sample_band_distance_libigl(v, f, origin, h, shape, cap, stats=st_old)
        t_old = time.perf_counter() - t
        a = np.abs(ref)
        near, band = a < 3 * h, (a >= 3 * h) & (a < cap)
        err = np.abs(fast - ref) / h
        print(f"{case:<9} {len(f):>6} {'x'.join(map(str, shape)):>13} {statistics.median(times):>6.2f} "
              f"{t_old:>6.2f} {st_new['exact_queries']:>9} {st_new['libigl_queries']:>8} "
              f"{st_old['libigl_queries']:>8} {err[near].max():>9.1e} {err[band].max():>10.4f} "
              f"{int(np.count_nonzero(np.sign(fast) != np.sign(ref))):>5}", flush=True)


if __name__ == "__main__":
    main()
