"""``bench --soak``'s random strokes, each stroke's row written to a JSON-lines file as it ends.

    .venv/bin/python scripts/soak_rows.py STROKES SEED OUT.jsonl [--save-crossed DIR]

``curlsculpt bench --soak`` prints its summary only at the end, and a
200-stroke soak runs for hours on this machine; this writes one line a
stroke (seconds since the start, the stroke's kind, tool, R, depth,
crossing pairs left on the mesh, drift, slowest tick and its engine parts, backstop seconds),
so a run that is stopped still leaves what it did, then a last line with
the summary (``{"summary": {...}}``) when it ends.
"""
from __future__ import annotations

import argparse
import json
import time

from curlsculpt.app.studies.soak import soak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("strokes", type=int)
    parser.add_argument("seed", type=int)
    parser.add_argument("out", help="the JSON-lines file written (one line a stroke)")
    parser.add_argument("--save-crossed", metavar="DIR",
                        help="write each stroke that crossed to DIR/strokeN.npz (its mesh before and after, its poses)")
    args = parser.parse_args()
    start = time.time()
    with open(args.out, "w") as fh:
        def progress(i, row):
            scalars = {k: v for k, v in row.items() if isinstance(v, (int, float, str, bool, type(None), dict, list))}
            fh.write(json.dumps({"t": round(time.time() - start, 1), **scalars}) + "\n")
            fh.flush()
        result = soak(args.strokes, args.seed, progress=progress, save_crossed=args.save_crossed)
        result.pop("rows")
        fh.write(json.dumps({"summary": {k: v for k, v in result.items() if k != "exception_samples"}}) + "\n")


if __name__ == "__main__":     # the backstop worker's processes import this file again: run only here
    main()
