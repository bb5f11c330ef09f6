"""core never imports Qt or pyvista (napari-style import contract)."""
import subprocess
import sys

FORBIDDEN = ("PySide6", "pyvista", "pyvistaqt", "vtk", "qtpy", "PyQt5", "PyQt6")


def test_core_imports_no_gui_toolkit():
    code = (
        "import importlib, pkgutil, sys, core\n"
        "for m in pkgutil.iter_modules(core.__path__):\n"
        "    importlib.import_module('core.' + m.name)\n"
        "import curlsculpt.app.cli\n"
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"core/cli imported {out.stdout.strip()}"
