"""The layers of the code hold: import-linter contracts in pyproject.toml,
and core never loads a GUI toolkit at run time."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command as c; sys.exit(c())"]

FORBIDDEN = ("PySide6", "pyvista", "pyvistaqt", "vtk", "vtkmodules", "qtpy", "PyQt5", "PyQt6")


def _lint(cwd: Path, pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    env = None if pythonpath is None else dict(os.environ, PYTHONPATH=str(pythonpath))
    return subprocess.run(LINT + [str(ROOT / "pyproject.toml"), "--no-cache"],
                          cwd=cwd, env=env, capture_output=True, text=True)


def test_import_contracts_are_kept(tmp_path):
    out = _lint(tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "2 kept, 0 broken" in out.stdout


@pytest.mark.parametrize("module, line, contract", [
    ("core/geometry/mesh.py", "import PySide6", "core imports no GUI toolkit"),
    ("core/flow/fields.py", "from curlsculpt.core.sculpt import session", "Layers"),
    ("core/scenes.py", "from curlsculpt.core.studies import bench", "Layers"),
    ("core/sculpt/session.py", "from curlsculpt.core.studies import paper", "Layers"),
    ("core/scene_file.py", "from curlsculpt.core import scene_registry", "Layers"),
])
def test_import_contracts_catch_a_violation(tmp_path, module, line, contract):
    """A copy of the code with one forbidden import breaks the contract that forbids it."""
    pkg = tmp_path / "src" / "curlsculpt"
    for folder in ("core", "app"):
        shutil.copytree(ROOT / folder, pkg / folder, ignore=shutil.ignore_patterns("__pycache__"))
    # No curlsculpt/__init__.py: like the installed one, a namespace package.
    target = pkg / module
    target.write_text(target.read_text() + f"\n{line}  # deliberate violation\n")
    out = _lint(tmp_path, pythonpath=tmp_path / "src")
    assert out.returncode != 0
    broken = [ln for ln in out.stdout.splitlines() if ln.endswith("BROKEN")]
    assert any(ln.startswith(contract) for ln in broken), out.stdout


def test_core_loads_no_gui_toolkit():
    code = (
        "import importlib, pkgutil, sys, curlsculpt.core as core\n"
        "for m in pkgutil.walk_packages(core.__path__, 'curlsculpt.core.'):\n"
        "    importlib.import_module(m.name)\n"
        "import curlsculpt.app.cli\n"
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"core/cli imported {out.stdout.strip()}"


def test_public_api_names_resolve():
    import curlsculpt.core as core
    for name in core.__all__:
        assert getattr(core, name) is not None, name
    assert core.SculptSession.__module__ == "curlsculpt.core.sculpt.session"
