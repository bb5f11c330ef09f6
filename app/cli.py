"""Command line of CurlSculpt.  Imports no Qt unless the GUI is asked for.

    curlsculpt                      start the GUI on the default scene
    curlsculpt run press [...]      headless press stroke, writes a mesh
    curlsculpt bench [--json]       benchmark table
    curlsculpt precompile           compile the kernels once after install
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import warnings

import numpy as np

from curlsculpt.core.studies.bench import format_cell
from curlsculpt.core import constants
from curlsculpt.core.constants import FALLOFFS
from curlsculpt.core.flow.effects import EFFECT_AXES, EFFECT_REGIONS
from curlsculpt.core.geometry.io import check_writable, load_mesh, save_mesh
from curlsculpt.core.geometry.mesh import MeshError, self_intersections, signed_volume, unit_frame
from curlsculpt.core.geometry.validate import REPAIR_ADVICE, diagnose, load_checked, repair_mesh
from curlsculpt.core.scene_registry import SCENES, names, named_scene, play
from curlsculpt.core.scenes import make_target, scene_unit
from curlsculpt.core.tool.scale import KEPT, fit_tool_file, is_tool_file, target_extent


def _finite(value):
    """``value`` with every non-finite float as None (JSON has no NaN or Infinity)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def to_json(value) -> str:
    """Strict JSON of ``value``: non-finite numbers become ``null``."""
    return json.dumps(_finite(value), allow_nan=False)


def _print_table(rows: list[dict], columns: list[str]) -> None:
    def fmt(v):     # the docs tables' cells, with booleans as Python prints them
        return str(v) if isinstance(v, bool) else format_cell(v)
    cells = [[fmt(r.get(c, "")) for c in columns] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    print(" | ".join(c.ljust(w) for c, w in zip(columns, widths)))
    print("-|-".join("-" * w for w in widths))
    for row in cells:
        print(" | ".join(v.ljust(w) for v, w in zip(row, widths)))


def _keep_mesh(args, result: dict, vertices, faces) -> None:
    """With ``--out``: write the scene's result mesh and name the file in its figures."""
    if args.out:
        save_mesh(args.out, vertices, faces)
        result["out"] = str(args.out)


def _keep_session_result(args, result: dict) -> None:
    """A tool scene's figures take its session's crossing pairs (exact predicates); ``--out`` writes its mesh."""
    session = result.pop("session")
    result["crossings"] = int(len(self_intersections(session.vertices, session.faces)))
    _keep_mesh(args, result, session.vertices, session.faces)


def _report(args, result: dict, head: list[str], lines: list[str], after_triangles: str = "") -> int:
    """A played scene's figures: one JSON object with ``--json``; else the ``head`` lines, the triangles and
    volume (the two lines every scene's report starts its figures with), the ``lines`` and the file written."""
    if args.json:
        print(to_json(result))
        return 0
    print("\n".join(head))
    print(f"  triangles      {result['tris_before']} -> {result['tris_after']}{after_triangles}")
    print(f"  volume         {result['volume_before']:.6f} -> {result['volume_after']:.6f}"
          f"  (drift {result['drift_pct']:+.4f} %)")
    for line in lines:
        print(line)
    if args.out:
        print(f"  wrote          {args.out}")
    return 0


def _refused(args, flags: list[str], scene: str, why: str) -> bool:
    """True, having said so, when any of the options ``flags`` was given (they do not apply to ``scene``:
    ``why``); else False, ``--out`` checked first (before the scene runs, not after)."""
    if flags:
        verb = "does" if len(flags) == 1 else "do"
        print(f"curlsculpt: {', '.join(flags)} {verb} not apply to {scene}{why}", file=sys.stderr)
        return True
    if args.out:
        check_writable(args.out)
    return False


def cmd_effect(args) -> int:
    press_only = {"--tool": args.tool, "--tool-size": args.tool_size, "--depth": args.depth,
                  "-R": args.radius, "--falloff": args.falloff, "--field": args.field,
                  "--band-detail": args.band_detail,
                  "--stroke-triangles": args.stroke_triangles, "--at": args.at}
    given = [name for name, value in press_only.items() if value is not None]
    if _refused(args, given, args.scene, " (a global effect, no tool)"):
        return 2
    try:
        result = play(args.scene, target=args.target, axis=args.axis, region=args.region, angle_deg=args.angle,
                      frames=args.frames, remesh=args.remesh, max_triangles=args.max_triangles)
    except ValueError as exc:
        print(f"curlsculpt: {exc}", file=sys.stderr)
        return 2
    vertices, faces = result.pop("vertices"), result.pop("faces")
    result["crossings"] = result["self_intersections"]       # the name every scene reports it under
    _keep_mesh(args, result, vertices, faces)
    head = [f"{result['scene']}: {result['target']} about {result['axis']} ({result['region']}), "
            f"{result['angle_deg']:g} degrees in {result['frames']} frames"]
    return _report(args, result, head, [f"  crossings      {result['self_intersections']}",
                                        f"  time           {result['ms_per_frame']:.2f} ms per frame (median)"],
                   f" ({result['splits']} splits)")


def cmd_run(args) -> int:
    if args.scene not in SCENES:
        return cmd_scene_file(args, names())
    if getattr(args, "export_scene", None):
        return cmd_export_scene(args)
    kind = SCENES[args.scene].kind
    handler = {"effect": cmd_effect, "tools": cmd_several_tools, "figure": cmd_paper_scene}.get(kind)
    return handler(args) if handler is not None else cmd_stroke(args, kind)


def cmd_stroke(args, kind: str) -> int:
    """``run press``, ``drag``, ``brush``, ``footprint`` and ``handprint``: one tool, its options apply."""
    effect_only = [name for name, value in (("--angle", args.angle), ("--axis", args.axis),
                                            ("--region", args.region)) if value is not None]
    if effect_only:
        verb = "applies" if len(effect_only) == 1 else "apply"
        print(f"curlsculpt: {', '.join(effect_only)} {verb} only to twist, bend and rotate", file=sys.stderr)
        return 2

    given = {k: v for k, v in dict(tool=args.tool, target=args.target, frames=args.frames,
                                   depth=args.depth, R=args.radius, falloff=args.falloff, field=args.field,
                                   remesh=args.remesh, tool_size=args.tool_size,
                                   band_detail=args.band_detail, max_triangles=args.max_triangles,
                                   stroke_triangles=args.stroke_triangles, at=args.at).items()
             if v is not None}
    drag_only = [name for name, value in (("--distance", args.distance), ("--spin", args.spin))
                 if value is not None]
    if drag_only and kind != "drag":
        print(f"curlsculpt: {', '.join(drag_only)} applies only to drag", file=sys.stderr)
        return 2
    stroke_only = [name for name, value, kinds in (("--mode", args.mode, ("drag", "brush")),
                                                   ("--path", args.path, ("brush",)),
                                                   ("--at", args.at if kind == "brush" else None, ()))
                   if value is not None and kind not in kinds]
    if stroke_only:
        where = {"--mode": "drag and brush", "--path": "brush", "--at": "press, drag and the prints (brush: --path)"}
        print(f"curlsculpt: {stroke_only[0]} applies only to {where[stroke_only[0]]}", file=sys.stderr)
        return 2
    if kind == "brush" and args.path is None:
        print("curlsculpt: run brush needs --path X0 Y0 X1 Y1 (the stroke's line on the target, seen from above)",
              file=sys.stderr)
        return 2
    if args.out:
        check_writable(args.out)             # before the scene runs, not after
    if args.repair and args.target and os.path.isfile(args.target):
        v, f, report = load_checked(args.target, repair=True, role="target")
        given["target"] = (v, f)
        if report.repairs and not args.json:
            print(f"repaired {args.target}: " + "; ".join(report.repairs))
    scaled = _fit_tool_file(args.scene, given)
    try:        # the options of other kinds are refused above: those left are None (the scene's default)
        result = play(args.scene, **given, distance=args.distance, spin_deg=args.spin, path=args.path, mode=args.mode)
    except ValueError as exc:
        if kind != "brush":
            raise
        print(f"curlsculpt: {exc}", file=sys.stderr)
        return 2
    _keep_session_result(args, result)
    if scaled.message is not None:
        result["tool_scaled"], result["tool_scale"] = scaled.message, scaled.factor
    head = [f"{result['scene']}: tool {result['tool']} into {result['target']}, {result['frames']} frames"]
    if scaled.message is not None:
        head.append(f"  tool scaled    {scaled.message} (--tool-size sets its size)")
    lines = []
    if "print_depth" in result:
        lines.append(f"  print depth    {result['print_depth']:.4f} of {result['press_depth']:.4f} pressed")
    elif result["scene"] == "brush":
        x0, y0, x1, y1 = result["path"]
        lines.append(f"  brush          ({x0:g}, {y0:g}) to ({x1:g}, {y1:g}), {result['distance']:.4f} long, "
                     f"{result['depth']:.4f} below the surface; mode {result['mode']}")
    else:
        lines.append(f"  drag           {result['distance']:.4f} long, {result['depth']:.4f} deep, "
                     f"turning {result['spin_deg']:g} degrees; mode {result['mode']}")
    if "trail_depth" in result:
        lines.append(f"  trail depth    {result['trail_depth']:.4f} (the surface at the trail's middle below where it "
                     "was; negative: raised)")
    lines += [f"  crossings      {result['crossings']} triangle pairs (exact predicates), "
              f"{result.get('crossings_resolved', 0)} resolved by the backstop; field {result['field']}",
              f"  off surface    {result['off_surface']} vertices not where replaying their rest "
              "position puts them (kept at a chord midpoint or pushed out of the tool)"]
    if result.get("stopped"):
        lines.append(f"  stopped        {result['stopped']}")
    lines += [f"  engine         {result['engine_ms_per_frame']:.2f} ms per engaged frame (median)",
              f"  remeshing      {result['splits']} splits, {result['collapses']} collapses, "
              f"{result['remesh_share_pct']:.0f} % of the engine time"]
    return _report(args, result, head, lines)


def _fit_tool_file(scene: str, given: dict):
    """A tool file far from its target's scale is brought to it (``curlsculpt.core.tool.scale``).

    Only a file given with ``--tool`` and no ``--tool-size``: ``given["tool_size"]``
    becomes the scene's tool size.  Returns the check's :class:`ToolScale`.
    """
    tool = given.get("tool")
    if tool is None or given.get("tool_size") is not None or not is_tool_file(tool):
        return KEPT
    target = given.get("target", named_scene(scene).settings.get("target", "slab"))
    vertices = make_target(target)[0]
    scaled = fit_tool_file(tool, scene_unit(vertices), target_extent(vertices))
    if scaled.size is not None:
        given["tool_size"] = scaled.size
    return scaled


#: ``run`` options and the attributes they set; a scene file or an export takes none of them.
_SCENE_OPTIONS = (("--tool", "tool"), ("--target", "target"), ("--tool-size", "tool_size"), ("--frames", "frames"),
                  ("--depth", "depth"), ("--radius", "radius"), ("--falloff", "falloff"), ("--field", "field"),
                  ("--band-detail", "band_detail"), ("--distance", "distance"), ("--spin", "spin"),
                  ("--angle", "angle"), ("--axis", "axis"), ("--region", "region"),
                  ("--max-triangles", "max_triangles"), ("--stroke-triangles", "stroke_triangles"), ("--at", "at"),
                  ("--mode", "mode"), ("--path", "path"))


def _options_given(args) -> list[str]:
    given = [flag for flag, attr in _SCENE_OPTIONS if getattr(args, attr, None) is not None]
    return given + (["--no-remesh"] if not args.remesh else []) + (["--repair"] if args.repair else [])


def cmd_export_scene(args) -> int:
    """``run NAME --export-scene FILE``: the built-in scene as a scene file, to copy and edit."""
    from curlsculpt.core.scene_file import save_scene
    from curlsculpt.core.scene_registry import FILE_SCENES, builtin_scene
    if args.scene not in FILE_SCENES:
        print(f"curlsculpt: --export-scene writes {', '.join(FILE_SCENES)}; {args.scene} has no scene file "
              "form yet", file=sys.stderr)
        return 2
    given = _options_given(args) + [flag for flag, value in (("--out", args.out), ("--json", args.json)) if value]
    if given:
        verb = "is" if len(given) == 1 else "are"
        print(f"curlsculpt: --export-scene writes {args.scene} with its defaults; {', '.join(given)} {verb} not "
              "written into it (edit the file instead)", file=sys.stderr)
        return 2
    path = save_scene(builtin_scene(args.scene), args.export_scene)
    print(f"wrote {path} (curlsculpt run {path} plays it)")
    return 0


def cmd_scene_file(args, names) -> int:
    """``run FILE``: play a scene file (docs/scene_files.md)."""
    from curlsculpt.core.scene_file import is_scene_file, load_scene, play_scene
    if not os.path.isfile(args.scene):
        why = "no such file" if is_scene_file(args.scene) else "not a file"
        print(f"curlsculpt: {args.scene!r} is neither a scene name ({', '.join(names)}) nor a scene file "
              f"({why})", file=sys.stderr)
        return 2
    given = _options_given(args) + (["--export-scene"] if args.export_scene else [])
    if _refused(args, given, "a scene file", ": it sets its own tools, target, field and motion (edit the file; "
                "--out and --json do apply)"):
        return 2
    result = play_scene(load_scene(args.scene))
    result.pop("session", None)
    vertices, faces = result.pop("vertices"), result.pop("faces")
    result["crossings"] = int(len(self_intersections(vertices, faces)))
    result["file"] = str(args.scene)
    _keep_mesh(args, result, vertices, faces)
    lines = [f"  crossings      {result['crossings']} triangle pairs (exact predicates)"]
    if result.get("stopped"):
        lines.append(f"  stopped        {result['stopped']}")
    return _report(args, result, [f"{result['scene'] or args.scene}: {args.scene}, {result['frames']} frames on "
                                  f"{result['target']}"], lines)


def cmd_several_tools(args) -> int:
    """``run walk`` and ``run clap``: their tools, target and motion are the scene's own."""
    fixed = [flag for flag in _options_given(args) if flag not in ("--depth", "--radius", "--falloff", "--field")]
    if _refused(args, fixed, args.scene, ": its tools, target and motion are the scene's own (--depth, --radius, "
                "--falloff and --field do)"):
        return 2
    result = play(args.scene, depth=args.depth, R=args.radius, falloff=args.falloff, field=args.field)
    _keep_session_result(args, result)
    depths = result.get("print_depths", result.get("dents", []))
    return _report(args, result, [f"{result['scene']}: tools {' and '.join(result['tools'])} into "
                                  f"{result['target']}, {result['frames']} frames"],
                   [f"  prints         {', '.join(f'{d:.4f}' for d in depths)} deep",
                    f"  crossings      {result['crossings']} triangle pairs (exact predicates)",
                    f"  engine         {result['engine_ms_per_frame']:.2f} ms per engaged frame (median)"])


def cmd_paper_scene(args) -> int:
    """``run fig5_sphere`` ... ``run fig14``: the paper's figures (curlsculpt.core.studies.paper); each fixes its own
    tool, target, field and motion."""
    if _refused(args, _options_given(args), args.scene, f": it is the paper's {named_scene(args.scene).figure} "
                "as it stands (--out and --json do apply)"):
        return 2
    result = play(args.scene)
    vertices, faces = result.pop("vertices"), result.pop("faces")
    _keep_mesh(args, result, vertices, faces)
    scene = named_scene(args.scene)
    return _report(args, result, [f"{args.scene} ({scene.figure}): {scene.what}, {result['frames']} frames"],
                   [f"  crossings      {result['crossings']} triangle pairs (exact predicates), "
                    f"{result['crossings_made']} made by the scene ({result['crossings_input']} in the target as "
                    "loaded)",
                    f"  closed         {'yes' if result['closed_manifold'] else 'NO'} (closed and manifold)"])


def cmd_table1(args) -> int:
    """``bench --table1``: the paper's Table 1 regenerated (curlsculpt.core.studies.paper); with
    ``--write-docs FILE`` written to FILE whole (docs/table1.md is that file), atomically.  A quick run
    plays fewer frames (not the table): it writes nothing."""
    from curlsculpt.core.studies.paper import TABLE1_COLUMNS, table1, write_table1

    if args.write_docs and args.quick:
        raise ValueError("--write-docs with --table1 writes the table, which a --quick run (fewer frames, one "
                         "timed run) is not: leave out one of them")
    if args.write_docs:
        _check_doc_file(args.write_docs, whole=True)

    def progress(row):
        if args.json:
            print(to_json(row), flush=True)
        else:
            print(f"  {row['row']}: done", file=sys.stderr, flush=True)
    rows = table1(quick=args.quick, progress=progress)
    if not args.json:
        _print_table(rows, TABLE1_COLUMNS)
    if args.write_docs:
        write_table1(args.write_docs, rows)
        if not args.json:
            print(f"wrote {args.write_docs}")
    return 0


def _check_doc_file(path, whole: bool = False) -> None:
    """Before a bench runs: ``--write-docs`` can write ``path`` (its folder exists; unless ``whole``, the file
    exists, as its table goes between markers in it).  ValueError naming the file otherwise."""
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path) or not os.path.isdir(folder):
        raise ValueError(f"--write-docs {path}: {'is a folder' if os.path.isdir(path) else f'no folder {folder}'}")
    if not whole and not os.path.isfile(path):
        raise ValueError(f"--write-docs {path}: no such file (the table is written between its markers in "
                         "a file that has them, docs/benchmarks.md or README.md)")


def cmd_bench(args) -> int:
    # Imported when the command runs: the tests swap curlsculpt.core.studies.bench's tables for small ones.
    from curlsculpt.core.studies.bench import (
        bench_scenarios,
        drag_table,
        footprint_table,
        integrity_table,
        long_stroke,
        markdown_table,
        run_bench_scenario,
        write_docs_table,
    )

    if args.field is not None and not args.integrity:
        raise ValueError("--field goes with --integrity (the field every integrity case plays with)")
    if args.table1:
        return cmd_table1(args)
    if args.write_docs:
        _check_doc_file(args.write_docs)

    def write_docs(table, rows, columns):
        if args.write_docs:
            write_docs_table(args.write_docs, table, markdown_table(rows, columns))
            if not args.json:
                print(f"wrote the {table} table into {args.write_docs}")

    def emit(rows, columns, table):
        if args.json:
            for row in rows:
                print(to_json(row))
        else:
            _print_table(rows, columns)
        write_docs(table, rows, columns)
        return 0

    if args.replay_table:
        return emit(footprint_table(), ["scenario", "split_length", "placement", "tris_before", "tris_after",
                                        "drift_pct", "self_intersections", "fallbacks", "engine_ms_per_frame",
                                        "remesh_share_pct", "replay_per_advect"], "replay-table")
    if args.growth:
        from curlsculpt.core.studies.bench import growth_table
        return emit(growth_table(), ["case", "remesher", "tris_before", "tris_after", "tris_most", "drift_pct",
                                     "crossings", "deviation_p99", "deviation", "mark_height", "stopped",
                                     "max_frame_ms"], "growth")
    if args.scales:
        from curlsculpt.core.studies.bench import scales_table
        return emit(scales_table(), ["scene", "scale", "moved_by", "unit", "tris_after", "tris_vs_unit_pct",
                                     "drift_pct", "crossings", "print_depth_over_scale"], "scales")
    if args.field_kernel:
        from curlsculpt.core.studies.bench import field_kernel_table
        return emit(field_kernel_table(), ["workload", "points", "point_substeps", "serial_ns", "threads1_ns",
                                           "threads2_ns"], "field-kernel")
    if args.window:
        from curlsculpt.app.studies.window_bench import window_table
        rows = window_table()
        return emit(rows, sorted({k for row in rows for k in row}, key=lambda k: (k != "case", k)), "window")
    if args.soak:
        from curlsculpt.app.studies.soak import soak

        def progress(i, row):
            if not args.json and (i + 1) % 50 == 0:
                print(f"  {i + 1} strokes", file=sys.stderr, flush=True)
        result = soak(args.strokes, args.seed, progress=progress)
        result.pop("rows")
        if args.json:
            print(to_json(result))
        else:
            for key, value in result.items():
                print(f"{key:24s} {value if not isinstance(value, float) else f'{value:.4g}'}")
        write_docs("soak", [result], [k for k in result if k != "exception_samples"])
        return 0
    if args.integrity:
        rows = integrity_table(**({} if args.field is None else {"field": args.field}))
        return emit(rows, ["case", "tris_before", "tris_after", "drift_pct", "crossings", "closed_manifold",
                           "off_surface", "stopped", "crossings_resolved", "spike_ratio", "pit_open",
                           "engine_ms_per_frame", "max_frame_ms", "crossing_frames", "unresolved_frames",
                           "first_crossing_frame", "check_ms_per_frame"],
                    "integrity-paper" if args.field == "paper" else "integrity")
    if args.field_cost:
        from curlsculpt.core.studies.bench import field_cost_table
        return emit(field_cost_table(), ["case", "paper_ms", "lever_ms", "ratio", "paper_max_ms", "lever_max_ms",
                                         "paper_tris", "lever_tris", "paper_crossings", "lever_crossings"],
                    "field-cost")
    if args.drag_table:
        return emit(drag_table(), ["scenario", "tris_before", "tris_after", "engine_ms_per_frame", "max_frame_ms",
                                   "drift_pct", "min_angle_deg", "vertices_inside_tool", "self_intersections",
                                   "closed_manifold"], "drag-table")
    if args.long:
        result = long_stroke(circle=args.long == "circle")
        columns = ["frame", "replay_ms", "remesh_ms", "engine_ms", "tris", "remesh_share_pct", "replay_per_advect"]
        if args.json:
            print(to_json(result))
        else:
            print(f"long {result['stroke']} stroke, {result['frames']} frames, slab {result['tris_before']} "
                  f"triangles, drift {result['drift_pct']:+.4f} %")
            _print_table(result["windows"], columns)
        write_docs("long" if args.long == "straight" else "long-circle", result["windows"], columns)
        return 0
    rows = []
    for scenario in bench_scenarios(quick=args.quick, tools=args.tool, target=args.target):
        row = run_bench_scenario(scenario, remesh=args.remesh)
        rows.append(row)
        if args.json:
            print(to_json(row), flush=True)
    columns = ["scenario", "tris", "frames", "engine_ms_per_frame", "fps", "vertices_moved_per_frame",
               "ns_per_vertex_substep", "volume_before", "volume_after", "drift_pct", "remesh_share_pct",
               "replay_per_advect"]
    if not args.json:
        _print_table(rows, columns)
    write_docs("press" if args.remesh else "no-remesh", rows, columns)
    return 0


def cmd_info(args) -> int:
    try:
        vertices, faces = load_mesh(args.file)
    except (MeshError, OSError) as exc:
        msg = str(exc)
        if args.json:
            print(to_json({"file": str(args.file), "usable": False, "error": msg}))
        else:
            print(f"curlsculpt: {msg}", file=sys.stderr)
        return 2
    problems = diagnose(vertices, faces)
    repair = _repair_report(vertices, faces, problems)
    if args.repair and repair is not None:
        if args.out:
            check_writable(args.out)
        vertices, faces = repair.pop("mesh")
        problems = diagnose(vertices, faces)
        if args.out and not [p for p in problems if p.fatal]:
            save_mesh(args.out, vertices, faces)
    elif repair is not None:
        repair.pop("mesh")
    fatal = [p for p in problems if p.fatal]
    closed = not any(p.kind in ("holes", "non_manifold") for p in problems)
    finite = bool(np.isfinite(vertices).all()) and len(vertices) > 0
    info = {
        "file": str(args.file), "usable": not fatal,
        "triangles": int(len(faces)), "vertices": int(len(vertices)), "closed": closed,
        "volume": _volume(vertices, faces) if (closed and finite and len(faces)) else None,
        "bbox_min": vertices.min(axis=0).tolist() if finite else None,
        "bbox_max": vertices.max(axis=0).tolist() if finite else None,
        "problems": [{"kind": p.kind, "fatal": p.fatal, "message": str(p)} for p in problems],
        "repair": repair, "repaired": bool(args.repair and repair is not None),
    }
    if args.json:
        print(to_json(info))
    else:
        print(f"{args.file}: {info['triangles']} triangles, {info['vertices']} vertices, "
              f"{'closed' if closed else 'open'}")
        if info["volume"] is not None:
            print(f"  volume   {info['volume']:.6g}")
        elif closed and finite and len(faces):
            print("  volume   beyond the range of floating point (the mesh is fine; rescale it to work with it)")
        if finite:
            lo, hi = (", ".join(f"{x:.6g}" for x in info[k]) for k in ("bbox_min", "bbox_max"))
            print(f"  bbox     [{lo}] .. [{hi}]")
        for p in problems:
            print(f"  {'problem' if p.fatal else 'warning'}: {p}")
        if repair is not None and not info["repaired"]:
            print("  repair would: " + "; ".join(repair["changes"]) + " -> "
                  + ("usable" if repair["usable_after"] else "still not usable")
                  + (f" (curlsculpt info {args.file} --repair --out FILE writes it)" if repair["usable_after"] else ""))
        elif info["repaired"]:
            print("  repaired: " + "; ".join(repair["changes"])
                  + (f"; wrote {args.out}" if args.out and not fatal else ""))
        if fatal:
            print(f"curlsculpt: {args.file} cannot be used as a target or tool: "
                  + "; ".join(p.message for p in fatal), file=sys.stderr)
    return 0 if not fatal else 2


def _volume(vertices, faces) -> float | None:
    """The enclosed volume, computed on the mesh scaled to unit size (no overflow at 1e200 or
    underflow at 1e-200); None when the volume itself is beyond float range."""
    centre, size = unit_frame(vertices[np.unique(faces)])
    if not size > 0:
        return 0.0
    unit_volume = float(signed_volume((vertices - centre) / size, faces))
    volume = float(np.float64(unit_volume) * np.float64(size) ** 3)      # numpy: inf or 0, never an exception
    return volume if np.isfinite(volume) and (volume != 0 or unit_volume == 0) else None


def _repair_report(vertices, faces, problems) -> dict | None:
    """What the safe repairs would change (None when there is nothing to repair or they cannot run)."""
    if not problems or not np.isfinite(vertices).all() or not len(faces):
        return None
    try:
        v, f, changes = repair_mesh(vertices, faces)
    except (ValueError, MeshError):
        return None
    if not changes:
        return None
    after = diagnose(v, f)
    return {"changes": changes, "usable_after": not [p for p in after if p.fatal], "mesh": (v, f)}


def _no_display() -> str | None:
    """Why no window can open here, or None (Qt would abort without a display)."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                  or os.environ.get("WAYLAND_DISPLAY")):
        return "no display (DISPLAY is not set; try xvfb-run)"
    return None


def cmd_gui(args) -> int:
    scene = getattr(args, "scene", None)
    demos = names("print")
    scene_file = scene is not None and scene not in demos
    if scene_file:
        from curlsculpt.core.scene_file import is_scene_file
        if not is_scene_file(scene):
            print(f"curlsculpt gui: --scene takes a demo ({', '.join(demos)}) or a scene file "
                  f"(NAME.toml), got {scene!r}", file=sys.stderr)
            return 2
        if not os.path.isfile(scene):
            print(f"curlsculpt gui: --scene {scene}: no such file", file=sys.stderr)
            return 2
    reason = _no_display()
    if reason and getattr(args, "command", None) == "gui":
        print(f"curlsculpt gui: {reason}", file=sys.stderr)
        return 2
    try:
        if reason:
            raise ImportError(reason)
        from curlsculpt.app.window import main as gui_main
    except ImportError as exc:  # GUI not available: fall back to the headless stroke
        print(f"GUI unavailable ({exc}); running the headless press stroke instead.")
        return cmd_run(build_parser().parse_args(["run", "press"]))
    return gui_main(args)


def cmd_precompile(args) -> int:
    from curlsculpt.app.precompile import precompile
    print("compiling the numba kernels into their cache (once after install; a few minutes on 2 cores)")
    seconds = precompile(report=lambda line: print(f"  {line}", flush=True))
    print(f"done in {seconds['total']:.0f} s")
    return 0


def cmd_render(args) -> int:
    reason = _no_display()
    if reason:
        print(f"curlsculpt render: {reason}", file=sys.stderr)
        return 2
    from curlsculpt.app.render import render_scene
    from curlsculpt.core.scene_file import is_scene_file
    if args.scene not in SCENES and not (is_scene_file(args.scene) and os.path.isfile(args.scene)):
        why = " (no such file)" if is_scene_file(args.scene) else ""
        print(f"curlsculpt render: unknown scene {args.scene!r}{why}; known are {', '.join(SCENES)}, or a scene "
              "file (NAME.toml)", file=sys.stderr)
        return 2
    out = render_scene(args.scene, args.out, (args.width, args.height))
    print(f"wrote {out}")
    return 0


#: ``bench``'s table flags and what each table is.
BENCH_TABLES = (
    ("--replay-table", "drift against split length, replay on and off (footprint)"),
    ("--drag-table", "sphere drags 0.1 to 0.3 deep: growth, cost, self-intersections"),
    ("--growth", "triangle growth of a long bend and drags, before and with coarsening"),
    ("--scales", "the default press and the footprint at scales 1e-3, 1, 1e3 and moved by 1e3"),
    ("--field-kernel", "ns per point-substep of the path-line kernels on the footprint (live frame, replay)"),
    ("--window", "drive the real window (needs a display or xvfb-run): pointer lag, CPU per frame"),
    ("--soak", "random strokes through the app's controller: exceptions, crossings, drift"),
    ("--field-cost", "engine ms per frame of the default press and the footprint with the paper's field and the "
                     "lever band, in the same run (docs/benchmarks.md, \"The lever band\")"),
    ("--integrity", "the strokes that used to cross: crossings after each (exact), drift, growth, cost, and the "
                    "per-frame check's first crossing frame"),
    ("--table1", "the paper's Table 1, one scene per row, our figures beside the paper's (--write-docs FILE "
                 "writes it to FILE, as docs/table1.md is; not with --quick: fewer frames, one timed run)"),
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="curlsculpt", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command")

    gui = sub.add_parser("gui", help="open the window (scripted runs for docs and checks)")
    gui.add_argument("--scene", default=None, metavar="DEMO_OR_FILE",
                     help=f"a demo scene ({', '.join(names('print'))}), or a scene file (NAME.toml) to play "
                          "in the window (docs/scene_files.md)")
    gui.add_argument("--tool", default=None, help="tool name or closed mesh file")
    gui.add_argument("--target", default=None, help="target name or closed mesh file")
    gui.add_argument("--play", action="store_true", help="play the scene's demo")
    gui.add_argument("--screenshot", default=None, help="write a PNG of the window's viewport after the last frame")
    gui.add_argument("--exit-after-frames", type=int, default=None,
                     help="exit (status 0) after this many frames drawn (or when the played scene ends; "
                          "with a scene file: frames of it played, so a screenshot mid-play)")
    gui.set_defaults(func=cmd_gui)

    run = sub.add_parser("run", help="run a headless scene: a name, or a scene file (docs/scene_files.md)")
    # The scene names `run` knows (the scene registry's); any other argument is a scene file's path.
    run.add_argument("scene", metavar="SCENE",
                     help=f"a scene name ({', '.join(SCENES)}) or a scene file (.toml)")
    run.add_argument("--export-scene", default=None, metavar="FILE",
                     help="write the named scene, with its defaults, as a scene file (.toml) instead of running it")
    run.add_argument("--tool", default=None,
                     help="tool name (sphere, bunny, foot, foot_right, fist, hand, pawn) or closed mesh file "
                          "(default: sphere; foot for footprint, hand for handprint)")
    run.add_argument("--target", default=None, help="target name (slab, sphere, cube, rod, pawn) or closed mesh file (default slab)")
    run.add_argument("--tool-size", type=float, default=None, help="tool size in scene units")
    run.add_argument("--frames", type=int, default=None, help="frames (default 60)")
    run.add_argument("--depth", type=float, default=None, help="press depth (default: a third of the tool's height)")
    run.add_argument("--radius", "-R", type=float, default=None, help="field band radius R")
    run.add_argument("--falloff", choices=list(FALLOFFS), default=None,
                     help="field falloff (default paper; smooth for the prints)")
    run.add_argument("--field", choices=list(constants.FIELDS), default=None,
                     help="the field: lever (default; the band widens where the tool's motion has a long lever, "
                          "docs/method.md) or paper (Zeng et al.'s band of one thickness R)")
    run.add_argument("--remesh", action=argparse.BooleanOptionalAction, default=True)
    run.add_argument("--band-detail", action=argparse.BooleanOptionalAction, default=None,
                     help="refine under the tool down to its SDF spacing (default: on for the prints, off for press)")
    run.add_argument("--at", type=float, nargs=2, metavar=("X", "Y"), default=None,
                     help="press, drag and the prints: go down over (X, Y) instead of the middle of the target's "
                          "box (refused if nothing of the target is within the tool's reach there)")
    run.add_argument("--mode", choices=list(constants.MODES), default=None,
                     help="drag and brush: carve (default: the field pushes but does not pull, so the stroke "
                          "leaves a groove) or paper (Zeng et al.'s field: what the tool displaces flows round to "
                          "its back); docs/method.md")
    run.add_argument("--path", type=float, nargs=4, metavar=("X0", "Y0", "X1", "Y1"), default=None,
                     help="brush: the stroke's line, seen from above; each point is put on the target's surface "
                          "by a ray cast down")
    run.add_argument("--distance", type=float, default=None,
                     help="drag: how far the tool moves sideways (default: twice its height)")
    run.add_argument("--spin", type=float, default=None,
                     help="drag: degrees the tool turns about the vertical while it moves (default 0)")
    run.add_argument("--angle", type=float, default=None,
                     help="twist/bend/rotate: total turn of the fastest point, degrees (default 180)")
    run.add_argument("--axis", choices=EFFECT_AXES, default=None,
                     help="twist/bend/rotate: axis through the target's centre (auto: its longest side)")
    run.add_argument("--region", choices=EFFECT_REGIONS, default=None,
                     help="twist/bend/rotate: the whole target or the half beyond its centre")
    run.add_argument("--out", help="write the result (.ply, .obj or .stl)")
    run.add_argument("--max-triangles", type=int, default=None,
                     help="the target's triangle budget (the session's): a stroke reaching it ends there, with "
                          "the reason in 'stopped' (default 2,000,000; for twist/bend/rotate, no splits past it)")
    run.add_argument("--stroke-triangles", type=int, default=None,
                     help="the stroke's triangle budget: a stroke that adds this many ends there, with the reason "
                          "in 'stopped' (default 1,000,000); the remesher also coarsens the flat fine trail the "
                          "tool leaves (docs/remeshing.md)")
    run.add_argument("--repair", action="store_true",
                     help="apply the safe repairs to a target file before using it (the file is not changed)")
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.set_defaults(func=cmd_run)

    render = sub.add_parser("render", help="play a named scene or a scene file headless and draw its result to a "
                                           "PNG (needs a display or xvfb-run)")
    render.add_argument("scene", help="a scene name or a scene file (.toml), as run takes them (press, footprint, "
                                      "walk, fig5_bunny, resources/scenes/press.toml ...)")
    render.add_argument("--out", required=True, help="the PNG to write")
    render.add_argument("--width", type=int, default=960, help="pixels (default 960)")
    render.add_argument("--height", type=int, default=640, help="pixels (default 640)")
    render.set_defaults(func=cmd_render)

    pre = sub.add_parser("precompile", help="compile the numba kernels into their on-disk cache, so that no first "
                                            "stroke waits for them (.ci/bootstrap runs it)")
    pre.set_defaults(func=cmd_precompile)

    info = sub.add_parser("info", help="describe a mesh file and what is wrong with it")
    info.add_argument("--repair", action="store_true",
                      help="apply the safe repairs and describe the repaired mesh (with --out, write it)")
    info.add_argument("--out", default=None, help="with --repair: write the repaired mesh (.ply, .obj or .stl)")
    info.add_argument("file")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.set_defaults(func=cmd_info)

    bench = sub.add_parser("bench", help="benchmark table")
    bench.add_argument("--json", action="store_true", help="one JSON object a line")
    bench.add_argument("--quick", action="store_true", help="small scenarios only")
    bench.add_argument("--remesh", action=argparse.BooleanOptionalAction, default=True)
    bench.add_argument("--tool", action="append", help="tool name or file (repeatable; default sphere and bunny)")
    bench.add_argument("--target", default=None,
                       help="target name or file instead of the slab series")
    for flag, text in BENCH_TABLES:
        bench.add_argument(flag, action="store_true", help=text)
    bench.add_argument("--strokes", type=int, default=1000, help="--soak: how many strokes (default 1000)")
    bench.add_argument("--seed", type=int, default=0, help="--soak: random seed (default 0)")
    bench.add_argument("--field", choices=["paper", "lever"], default=None,
                       help="--integrity: the field every case plays with (paper: the paper's; lever: its band "
                            "widens with the lever); default: the scenes' own")
    bench.add_argument("--long", nargs="?", const="straight", choices=["straight", "circle"],
                       help="replay cost over a 2,100-frame stroke (straight drag, or circling)")
    bench.add_argument("--write-docs", default=None, metavar="FILE",
                       help="also write the table between its markers in FILE (docs/benchmarks.md, README.md); "
                            "with --table1, FILE is the whole table (docs/table1.md). Nothing is written without it")
    bench.set_defaults(func=cmd_bench)
    return p


def main(argv=None) -> int:
    """The command line.  numpy's floating-point warnings never reach the user: the
    figures they would concern are checked and reported (``null``, a problem) instead."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        return _main(argv)


def _main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        return cmd_gui(args)
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:
        hint = ""
        if REPAIR_ADVICE in str(exc) and args.command in ("run", "info") and not getattr(args, "repair", False):
            hint = " Run it again with --repair to apply the safe repairs (the file is not changed)."
        print(f"curlsculpt: error: {exc}{hint}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
