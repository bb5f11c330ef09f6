"""``curlsculpt precompile`` (app/precompile.py): the strokes it plays are valid commands, and it fills
the kernels' cache, so that a fresh install's first stroke does not wait for the compiler."""
import subprocess
import sys
import textwrap

from curlsculpt.app.cli import build_parser
from curlsculpt.app.precompile import SCENES
from curlsculpt.core.scene_registry import SCENES as REGISTERED


def test_each_precompile_stroke_is_a_run_command_of_a_registered_scene():
    parser = build_parser()
    for scene, extra in SCENES:
        assert scene in REGISTERED, scene
        args = parser.parse_args(["run", scene, "--json", *extra])
        assert args.command == "run" and args.scene == scene


def test_precompile_reaches_the_kernels_of_a_first_press_a_carve_drag_and_the_window(tmp_path):
    """In a fresh process (no kernel called yet), after ``precompile``: every public kernel of the
    flow, the remesher and its flips, the cull, the ray cast, the window's chunks and viewport and the region undo has a
    compiled signature, but for those only ever inlined into other kernels or reached by rarer paths,
    listed here."""
    script = tmp_path / "probe.py"
    script.write_text(textwrap.dedent('''
        from numba.core.registry import CPUDispatcher

        if __name__ == "__main__":       # the backstop worker's processes import this file again
            from curlsculpt.app import _chunk_kernels, _viewport_kernels
            from curlsculpt.app.precompile import precompile
            from curlsculpt.core.flow import _advect_kernels, _field_kernels
            from curlsculpt.core.geometry import _raycast_kernels
            from curlsculpt.core.sculpt import _culling_kernels, _flip_kernels, _region_kernels, _remesh_kernels
            modules = (_advect_kernels, _field_kernels, _remesh_kernels, _flip_kernels, _region_kernels,
                       _culling_kernels, _raycast_kernels, _chunk_kernels, _viewport_kernels)
            kernels = [(m.__name__, n, k) for m in modules for n, k in vars(m).items()
                       if isinstance(k, CPUDispatcher) and k.__module__ == m.__name__ and not n.startswith("_")]
            assert not any(k.signatures for _, _, k in kernels), "a kernel ran before precompile"
            precompile(report=None)
            print(sorted(f"{m}.{n}" for m, n, k in kernels if not k.signatures))
    '''))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600, check=True)
    unreached = eval(out.stdout.strip().splitlines()[-1])
    inlined_or_rare = {
        "curlsculpt.core.flow._field_kernels.field_many",            # the field at points: figures, checks
        "curlsculpt.core.sculpt._remesh_kernels.split_listed",       # inlined
        "curlsculpt.core.sculpt._remesh_kernels.too_long_stretched",  # inlined
    }
    assert set(unreached) <= inlined_or_rare, sorted(set(unreached) - inlined_or_rare)
