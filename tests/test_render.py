"""``curlsculpt render``: a scene's result drawn off screen (app/render.py)."""
import numpy as np
import pytest
from PIL import Image

from curlsculpt.app.cli import main
from curlsculpt.app.render import render_mesh
from curlsculpt.core.geometry.shapes import earth_slab, icosphere_target


def earth_fraction(path):
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return ((r > g + 25) & (g > b + 15)).mean(), rgb.shape


def test_a_rendered_ball_fills_the_middle_of_the_image_with_earth(tmp_path):
    out = render_mesh(*icosphere_target(), tmp_path / "ball.png", size=(320, 240))
    frac, shape = earth_fraction(out)
    assert shape == (240, 320, 3)
    assert 0.1 < frac < 0.9, frac                             # the ball, fitted, not the whole frame
    rgb = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert ((rgb[120, 160, 0] > rgb[120, 160, 1] + 25))       # earth at the centre
    assert list(tmp_path.iterdir()) == [out]                 # no temporary file left


@pytest.mark.parametrize("name, why", [("ball.jpg", "written as PNG"), ("missing/ball.png", "does not exist")])
def test_a_bad_output_path_is_refused_by_name_and_nothing_is_written(tmp_path, name, why):
    with pytest.raises(ValueError, match=why) as err:
        render_mesh(*earth_slab(4), tmp_path / name, size=(64, 64))
    assert name.split("/")[-1] in str(err.value)
    assert list(tmp_path.iterdir()) == []


def test_render_command_draws_a_scene_and_refuses_an_unknown_one(tmp_path, capsys):
    out = tmp_path / "clap.png"
    assert main(["render", "clap", "--out", str(out), "--width", "320", "--height", "240"]) == 0
    assert earth_fraction(out)[0] > 0.1
    assert main(["render", "nosuch", "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "unknown scene 'nosuch'" in err and "walk" in err and "fig12" in err
    assert not (tmp_path / "x.png").exists()


def test_render_command_draws_a_scene_file_as_run_plays_it(tmp_path, capsys):
    """``curlsculpt render resources/scenes/press.toml --out F.png``: a scene file, as ``run`` takes one."""
    from curlsculpt.app.render import scene_mesh
    from curlsculpt.core.scene_file import builtin_scene_path, load_scene, play_scene

    path = builtin_scene_path("press")
    out = tmp_path / "press.png"
    assert main(["render", str(path), "--out", str(out), "--width", "320", "--height", "240"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert earth_fraction(out)[0] > 0.1
    v, f = scene_mesh(str(path))
    played = play_scene(load_scene(path))
    assert np.array_equal(v, played["vertices"]) and np.array_equal(f, played["faces"])
    assert main(["render", str(tmp_path / "nosuch.toml"), "--out", str(tmp_path / "x.png")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()
