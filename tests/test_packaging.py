"""The distribution installs curlsculpt.core, curlsculpt.app and the shipped
meshes as package data, and nothing named core or app at the top level."""
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                    "-w", str(out), str(ROOT)], check=True, capture_output=True, cwd=out)
    (path,) = out.glob("curlsculpt-*.whl")
    return path


def test_wheel_has_only_the_curlsculpt_package_and_ships_the_meshes(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"curlsculpt"}
    assert "curlsculpt/__init__.py" not in names          # a namespace package
    shipped = {Path(n).name for n in names if n.startswith("curlsculpt/resources/")}
    assert {"bunny.off", "foot_left.obj", "hand_open.ply", "NOTICE.md"} <= shipped
    assert "curlsculpt/core/sculpt/session.py" in names and "curlsculpt/app/cli.py" in names
    # The studies beside the engine, and the scene registry, ship too.
    assert {"curlsculpt/core/studies/bench.py", "curlsculpt/core/studies/paper.py", "curlsculpt/app/studies/soak.py",
            "curlsculpt/app/studies/window_bench.py", "curlsculpt/core/scene_registry.py"} <= set(names)
    assert "curlsculpt/resources/scenes/press.toml" in names


def test_installed_copy_finds_its_meshes_from_another_folder(wheel, tmp_path):
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    code = ("import curlsculpt.core.tool.library as lib; print(lib.RESOURCES); "
            "t = lib.load_tool('foot'); print(len(t.faces))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(site)), check=True)
    resources, faces = out.stdout.split()
    assert Path(resources) == site / "curlsculpt" / "resources"
    assert int(faces) > 1000
