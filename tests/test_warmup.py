"""The first stroke's kernels are loaded by app/warmup.py (off the GUI thread), not by the first stroke."""
from numba.core.registry import CPUDispatcher


def test_warm_up_loads_the_kernels_of_the_viewport_chunks_and_region_undo():
    from curlsculpt.app import _chunk_kernels, _viewport_kernels
    from curlsculpt.app.warmup import warm_up
    from curlsculpt.core.sculpt import _region_kernels
    assert warm_up() > 0
    for module in (_chunk_kernels, _viewport_kernels, _region_kernels):
        kernels = {name: k for name, k in vars(module).items()
                   if isinstance(k, CPUDispatcher) and not name.startswith("_")}
        unloaded = sorted(name for name, k in kernels.items() if not k.signatures)
        if module is _region_kernels:
            unloaded = [n for n in unloaded if n != "unlink_rows"]       # undo of a stroke that only moved rows
        assert unloaded == [], (module.__name__, unloaded)
