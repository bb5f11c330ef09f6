"""curlsculpt.core.geometry.io: formats, round trips, atomic saves."""
from __future__ import annotations

import os

import numpy as np
import pytest

from curlsculpt.core.geometry import io
from curlsculpt.core.geometry.mesh import MeshError
from curlsculpt.core.geometry.shapes import pawn


@pytest.fixture(scope="module")
def mesh():
    v, f = pawn(n_theta=24, n_profile=12)
    # Awkward coordinates (not exactly representable in decimal or float32).
    return v * np.pi + np.array([1e3 / 7, -2 / 3, 0.1]), f


@pytest.mark.parametrize("name,binary", [("m.obj", True), ("m.ply", True), ("m.ply", False)])
def test_round_trip_exact(tmp_path, mesh, name, binary):
    v, f = mesh
    out = io.save_mesh(tmp_path / name, v, f, binary=binary)
    v2, f2 = io.load_mesh(out)
    assert v2.dtype == np.float64 and f2.dtype == np.int64
    np.testing.assert_array_equal(v2, v)          # bit-identical (%.17g / float64)
    np.testing.assert_array_equal(f2, f)          # same order and winding


@pytest.mark.parametrize("binary", [True, False])
def test_round_trip_stl_float32(tmp_path, mesh, binary):
    v, f = mesh
    io.save_mesh(tmp_path / "m.stl", v, f, binary=binary)
    v2, f2 = io.load_mesh(tmp_path / "m.stl")
    assert v2.shape == v.shape and f2.shape == f.shape     # corners merged back
    # Triangle by triangle: same corners in the same order, to float32 rounding.
    np.testing.assert_allclose(v2[f2], v[f], rtol=2.0 ** -23, atol=0)
    assert np.abs(v2[f2] - v[f]).max() <= np.abs(v).max() * 2.0 ** -24 * 1.01


def test_scale_and_orientation_preserved(tmp_path, mesh):
    from curlsculpt.core.geometry.mesh import signed_volume
    v, f = mesh
    for name in ("a.obj", "a.ply", "a.stl"):
        io.save_mesh(tmp_path / name, v, f)
        v2, f2 = io.load_mesh(tmp_path / name)
        assert signed_volume(v2, f2) == pytest.approx(signed_volume(v, f), rel=1e-6)
        np.testing.assert_allclose(v2.min(axis=0), v.min(axis=0), rtol=1e-7)


def test_off_and_quads(tmp_path):
    (tmp_path / "t.off").write_text("OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
                                    "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")
    v, f = io.load_mesh(tmp_path / "t.off")
    assert v.shape == (4, 3) and f.tolist() == [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    (tmp_path / "q.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    v, f = io.load_mesh(tmp_path / "q.obj")
    assert f.shape == (2, 3)


def test_atomic_save_failure_keeps_old_file(tmp_path, mesh, monkeypatch):
    v, f = mesh
    target = tmp_path / "keep.ply"
    io.save_mesh(target, v, f)
    before = target.read_bytes()

    def failing_writer(fh, vertices, faces, binary):
        fh.write(b"ply\nformat binary_little_endian 1.0\n" + b"\0" * 1000)   # half a file
        raise OSError("disk full (simulated)")

    monkeypatch.setitem(io.WRITERS, ".ply", failing_writer)
    with pytest.raises(OSError, match="disk full"):
        io.save_mesh(target, v[:10] * 2, f[:5])
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.ply"]     # no temp file left
    # A new file that fails is not created at all.
    with pytest.raises(OSError):
        io.save_mesh(tmp_path / "new.ply", v, f)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.ply"]


def test_save_replaces_and_keeps_permissions(tmp_path, mesh):
    v, f = mesh
    p = tmp_path / "m.obj"
    io.save_mesh(p, v, f)
    p.chmod(0o640)
    io.save_mesh(p, v * 2, f)
    assert (p.stat().st_mode & 0o777) == 0o640
    np.testing.assert_array_equal(io.load_mesh(p)[0], v * 2)


def test_save_rejects_bad_input_and_writes_nothing(tmp_path, mesh):
    v, f = mesh
    with pytest.raises(MeshError, match=r"cannot write a mesh with '\.off'"):
        io.save_mesh(tmp_path / "m.off", v, f)
    bad = v.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        io.save_mesh(tmp_path / "m.ply", bad, f)
    with pytest.raises(ValueError, match=r"shape \(n, 3\), got \(4, 2\)"):
        io.save_mesh(tmp_path / "m.ply", np.zeros((4, 2)), f)
    with pytest.raises(ValueError, match="index vertices"):
        io.save_mesh(tmp_path / "m.ply", v, f + len(v))
    with pytest.raises(TypeError, match="got int"):
        io.save_mesh(3, v, f)
    with pytest.raises(MeshError, match="does not exist"):
        io.save_mesh(tmp_path / "nowhere" / "m.ply", v, f)
    assert list(tmp_path.iterdir()) == []


def test_load_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        io.load_mesh(tmp_path / "missing.obj")
    with pytest.raises(MeshError, match=r"cannot read a mesh with '\.3ds'"):
        io.load_mesh(tmp_path / "x.3ds")
    (tmp_path / "e.stl").write_bytes(b"")
    with pytest.raises(MeshError, match="empty"):
        io.load_mesh(tmp_path / "e.stl")
    (tmp_path / "g.off").write_text("OFF\nhello world\n")
    with pytest.raises(MeshError, match="g.off: the OFF content cannot be read"):
        io.load_mesh(tmp_path / "g.off")


def test_merge_identical_vertices_order():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [-0.0, 1, 0], [0, 1, 0]], float)
    f = np.array([[0, 1, 3], [2, 1, 4]])
    v2, f2 = io.merge_identical_vertices(v, f)
    assert v2.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    assert f2.tolist() == [[0, 1, 2], [0, 1, 2]]


def test_an_unreadable_file_says_permission_not_corrupt(tmp_path, mesh, monkeypatch):
    """Regression: a permission error was reported as "the file is corrupt or not PLY"."""
    path = tmp_path / "m.ply"
    io.save_mesh(path, *mesh)

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr(io, "open", refuse, raising=False)
    with pytest.raises(MeshError, match="permission denied") as info:
        io.load_mesh(path)
    assert str(path) in str(info.value) and "corrupt" not in str(info.value)


@pytest.mark.parametrize("code, words", [(28, "the disk is full"), (27, "larger than this file system allows"),
                                         (30, "read-only")])
def test_a_failed_save_names_the_file_and_the_cause_and_keeps_the_old_one(tmp_path, mesh, monkeypatch, code,
                                                                         words):
    """Regression: out-of-space and too-large errors did not name the file; read-only named the temporary one."""
    path = tmp_path / "m.ply"
    io.save_mesh(path, *mesh)
    before = path.read_bytes()

    def fail(fd):
        raise OSError(code, os.strerror(code))
    monkeypatch.setattr(io.os, "fsync", fail)
    with pytest.raises(OSError) as info:
        io.save_mesh(path, mesh[0] * 2.0, mesh[1])
    text = str(info.value)
    assert str(path) in text and words in text and ".tmp" not in text
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["m.ply"]


_TETRA_OBJ = "# caf\u00e9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n"
_TETRA_PLY = ("ply\nformat ascii 1.0\ncomment caf\u00e9\nelement vertex 4\nproperty float x\nproperty float y\n"
              "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
              "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n")
#: Text mesh files that are not ASCII or UTF-8 text: (name, bytes, what the message must say).
_BAD_TEXT = [
    ("latin1.ply", _TETRA_PLY.encode("latin-1"), ["not UTF-8 text", "byte 0xE9 on line 3", "Latin-1"]),
    ("utf16.ply", _TETRA_PLY.encode("utf-16"), ["UTF-16 text", "byte-order mark"]),
    ("latin1.obj", _TETRA_OBJ.replace("v 1 0 0", "v 1\u00b0 0 0").encode("latin-1"),
     ["not UTF-8 text", "byte 0xE9 on line 1", "Latin-1"]),
    ("nul.ply", _TETRA_PLY.encode("utf-16-le"), ["NUL bytes", "UTF-16"]),
]


@pytest.mark.parametrize("name, data, words", _BAD_TEXT, ids=[c[0] for c in _BAD_TEXT])
def test_a_text_file_in_another_encoding_says_so_and_names_the_file(tmp_path, name, data, words):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(MeshError) as info:
        io.load_mesh(path)
    text = str(info.value)
    assert str(path) in text and "save the file as UTF-8" in text and "corrupt" not in text
    for w in words:
        assert w in text


@pytest.mark.parametrize("name, data, words", _BAD_TEXT, ids=[c[0] for c in _BAD_TEXT])
def test_the_command_line_refuses_a_badly_encoded_target_and_writes_nothing(tmp_path, capsys, name, data, words):
    from curlsculpt.app.cli import main
    path = tmp_path / name
    path.write_bytes(data)
    out = tmp_path / "out.ply"
    assert main(["run", "press", "--target", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and all(w in err for w in words) and "Traceback" not in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == [name]


@pytest.mark.parametrize("encoding", ["utf-16", "utf-32"])
def test_an_obj_in_utf16_or_utf32_with_its_byte_order_mark_is_read_like_the_utf8_one(tmp_path, encoding):
    """Decision: the parser reads these (and Latin-1 in a comment) right, so they load rather than being refused."""
    (tmp_path / "a.obj").write_bytes(_TETRA_OBJ.encode("utf-8"))
    (tmp_path / "b.obj").write_bytes(_TETRA_OBJ.encode(encoding))
    (tmp_path / "c.obj").write_bytes(_TETRA_OBJ.encode("latin-1"))
    v, f = io.load_mesh(tmp_path / "a.obj")
    for other in ("b.obj", "c.obj"):
        v2, f2 = io.load_mesh(tmp_path / other)
        np.testing.assert_array_equal(v2, v)
        np.testing.assert_array_equal(f2, f)


_RANDOM_SIZES = (37, 84, 5000, 70_001)


@pytest.mark.parametrize("ext", [".obj", ".ply", ".stl", ".off"])
@pytest.mark.parametrize("start", [b"", b"\xff\xfe", b"\xfe\xff", b"\xff\xfe\x00\x00", b"ply\n"],
                         ids=["plain", "utf16-le-mark", "utf16-be-mark", "utf32-mark", "ply-line"])
def test_a_file_of_random_bytes_is_described_as_not_a_mesh_file_never_as_utf16_text(tmp_path, ext, start):
    """Regression: a file of random bytes was described as UTF-16/32 text (its NUL bytes, or two
    bytes that look like a byte-order mark): a wrong guess, and advice to save it as UTF-8."""
    rng = np.random.default_rng(23)
    for n in _RANDOM_SIZES:
        path = tmp_path / f"noise{n}{ext}"
        path.write_bytes(start + rng.integers(0, 256, n, dtype=np.uint8).tobytes())
        with pytest.raises(MeshError) as info:
            io.load_mesh(path)
        text = str(info.value)
        assert text.startswith(f"{path}: not a mesh file this app can read: "), text
        for wrong in ("UTF", "encoding", "save the file as"):
            assert wrong not in text, text


def test_a_binary_stl_whose_size_does_not_match_its_count_says_so(tmp_path, mesh):
    path = tmp_path / "m.stl"
    io.save_mesh(path, *mesh)
    data = path.read_bytes()
    path.write_bytes(data[:-10])                          # cut short
    with pytest.raises(MeshError, match="not a mesh file this app can read") as info:
        io.load_mesh(path)
    count = len(mesh[1])
    assert f"counts {count:,} triangles, which take {84 + 50 * count:,} bytes, and the file has " \
           f"{len(data) - 10:,}" in str(info.value)


def test_a_ply_that_does_not_start_with_ply_says_so(tmp_path):
    path = tmp_path / "m.ply"
    path.write_text(_TETRA_PLY.replace("ply\n", "plx\n", 1))
    with pytest.raises(MeshError, match="not a mesh file this app can read: a PLY file starts with the line "
                                        "'ply', and this one starts with 'plx'"):
        io.load_mesh(path)
