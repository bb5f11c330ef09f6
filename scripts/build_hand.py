"""Build ``resources/hand_open.ply``: the open hand tool, from its implicit function.

Run from the repository root::

    .venv/bin/python scripts/build_hand.py [--spacing 0.01] [--faces 16000] [--check]

The mesh is :func:`curlsculpt.core.geometry.shapes.open_hand_mesh` (marching cubes of
:func:`curlsculpt.core.geometry.shapes.open_hand_sdf`, decimated, projected back onto the
surface), in the implicit function's build units;
:func:`curlsculpt.core.tool.library.load_tool` rescales it.  ``--check`` rebuilds and compares
with the shipped file instead of writing.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from curlsculpt.core.geometry.io import load_mesh, save_mesh
from curlsculpt.core.geometry.mesh import closed_manifold_problems, min_angles_deg, signed_volume
from curlsculpt.core.geometry.shapes import open_hand_mesh, open_hand_sdf

#: The checkout's resources folder (beside this script), which the shipped tool is built into.
ROOT = Path(__file__).resolve().parent.parent

OUT = ROOT / "resources" / "hand_open.ply"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacing", type=float, default=0.01, help="marching-cubes grid spacing (build units)")
    ap.add_argument("--faces", type=int, default=16000, help="triangle count after decimation")
    ap.add_argument("--check", action="store_true", help="compare with the shipped file, write nothing")
    args = ap.parse_args(argv)
    v, f = open_hand_mesh(args.spacing, args.faces)
    problems = closed_manifold_problems(v, f)
    import igl
    import igl.predicates  # noqa: F401
    found, pairs, _ = igl.predicates.find_self_intersections(v, f, True)
    if problems or found:
        print("open hand mesh is unusable:", problems, "self-intersecting" if found else "")
        return 1
    print(f"{v.shape[0]} vertices, {f.shape[0]} triangles, volume {signed_volume(v, f):.6f}, "
          f"min angle {min_angles_deg(v, f).min():.1f} deg, max |sdf| on vertices "
          f"{np.abs(open_hand_sdf(v)).max():.2e}")
    if args.check:
        v0, f0 = load_mesh(OUT)
        same = v0.shape == v.shape and f0.shape == f.shape and np.array_equal(f0, f) and np.allclose(v0, v, atol=1e-9)
        print("matches" if same else "differs from", OUT)
        return 0 if same else 1
    save_mesh(OUT, v, f, binary=True)
    print("wrote", OUT)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
