"""curlsculpt.core.scene_registry: the one registry of named scenes."""
import pytest

from curlsculpt.core import scene_registry, scenes


def test_the_registry_names_each_scene_once_with_its_kind():
    """One registry (curlsculpt.core.scene_registry) names every scene run, render, the files and the window use."""
    reg = scene_registry
    assert reg.names() == tuple(reg.SCENES) and len(set(reg.names())) == len(reg.SCENES)
    assert reg.names("press", "drag", "brush") == ("press", "drag", "brush")
    assert reg.names("print") == ("footprint", "handprint") and reg.names("tools") == ("walk", "clap")
    assert reg.names("effect") == ("twist", "bend", "rotate")
    assert set(reg.names(*reg.KINDS)) == set(reg.SCENES)
    assert dict(reg.named_scene("footprint").settings) == scenes.FOOTPRINT
    assert reg.FILE_SCENES == tuple(n for n in reg.SCENES if n != "brush" and reg.SCENES[n].kind != "figure")
    with pytest.raises(ValueError, match="unknown scene 'nosuch': known are press, drag, brush, footprint"):
        reg.named_scene("nosuch")
    with pytest.raises(ValueError, match="kinds must be among press, drag"):
        reg.scenes_of("stroke")
    with pytest.raises(ValueError, match="built-in scene files exist for press, drag, footprint"):
        reg.builtin_scene("brush")
