"""Reading and writing triangle meshes: OBJ, PLY, STL (read and write), OFF (read).

Conventions
-----------
vertices : (n, 3) float64; faces : (m, 3) int64.  Nothing is rescaled,
re-centred or re-oriented: what is in the file is what you get.

Loading goes through trimesh with ``process=False`` (no merging, no
reordering, no dropped faces), except that STL, which stores every triangle
with its own three corners, has its *bit-identical* corners merged so that
the mesh is connected again.  Polygons with more than three corners are
fan-triangulated by trimesh.

Saving is done by the writers below and is atomic: the data goes to a
temporary file in the destination's directory, is flushed to disk, then
``os.replace`` puts it in place.  If anything fails midway the old file (if
any) is untouched and the temporary file is removed.

Round-trip tolerance
--------------------
* OBJ and ASCII PLY write ``%.17g``: positions come back bit-identical.
* Binary PLY stores float64 (``property double``): bit-identical.
* STL stores float32 by definition: each coordinate comes back to within
  ``2**-24`` relative (about 6e-8 of its magnitude).  Two distinct vertices
  that round to the same float32 point are merged on reload.
Faces come back identical (same order, same winding) for OBJ and PLY; for
STL the triangles keep their order and winding, and vertex indices are
renumbered in first-use order.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from curlsculpt.core.geometry.mesh import MeshError, as_faces, as_vertices

#: Extensions :func:`load_mesh` reads.
LOAD_FORMATS = (".obj", ".ply", ".stl", ".off")
#: Extensions :func:`save_mesh` writes.
SAVE_FORMATS = (".obj", ".ply", ".stl")


def _extension(path: Path, allowed: tuple[str, ...], verb: str) -> str:
    ext = path.suffix.lower()
    if ext not in allowed:
        shown = f"'{path.suffix}'" if path.suffix else "no extension"
        raise MeshError(f"{path}: cannot {verb} a mesh with {shown}; "
                        f"use one of {', '.join(allowed)}.")
    return ext


def merge_identical_vertices(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices whose coordinates are bit-identical.

    Vertices are renumbered in the order the merged points first appear in
    ``vertices``; faces keep their order and winding.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64

    Returns
    -------
    vertices : (k <= n, 3) float64
    faces : (m, 3) int64
    """
    if vertices.shape[0] == 0:
        return vertices, faces
    # -0.0 and 0.0 are the same point: normalise before comparing bits.
    key = vertices + 0.0
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    new_index = rank[inverse.ravel()]
    return (np.ascontiguousarray(vertices[first[order]], dtype=np.float64),
            np.ascontiguousarray(new_index[faces], dtype=np.int64))


def load_mesh(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a triangle mesh from an OBJ, PLY, STL or OFF file.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    vertices : (n, 3) float64, as stored (NaN and inf are passed through;
        :func:`curlsculpt.core.geometry.validate.load_checked` reports them)
    faces : (m, 3) int64, as stored (``m`` may be 0)

    Raises
    ------
    TypeError
        If ``path`` is not a path.
    FileNotFoundError
        If there is no such file.
    MeshError
        For an unsupported extension, an empty file, a directory, or
        content that cannot be parsed; the message names the file, and
        says when the cause is the text's encoding (UTF-16, or bytes that
        are not UTF-8: :func:`_text_encoding_problem`) or that the file is
        not a mesh file of its kind at all ("not a mesh file this app can
        read: ...", :func:`_form_problem`: binary bytes where the format is
        text, a PLY that does not start with ``ply``, an STL that is
        neither ASCII nor binary STL).
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    path = Path(path)
    ext = _extension(path, LOAD_FORMATS, "read")
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file.")
    if path.is_dir():
        raise MeshError(f"{path}: is a directory, not a mesh file.")
    if path.stat().st_size == 0:
        raise MeshError(f"{path}: the file is empty (0 bytes).")
    import trimesh
    try:
        fh = open(path, "rb")
    except PermissionError as exc:
        raise MeshError(f"{path}: permission denied: this user may not read the file.") from exc
    except OSError as exc:
        raise MeshError(f"{path}: cannot be opened: {exc.strerror or exc}.") from exc
    try:
        with fh:
            loaded = trimesh.load(fh, file_type=ext[1:], process=False, maintain_order=True)
    except Exception as exc:  # trimesh raises many types on bad content
        raise _unreadable(path, ext, exc) from exc
    if isinstance(loaded, trimesh.Scene):
        meshes = [g for g in loaded.dump() if hasattr(g, "faces")] if loaded.geometry else []
        loaded = trimesh.util.concatenate(meshes) if meshes else None
    if loaded is None:
        raise _unreadable(path, ext, None)
    vertices = np.ascontiguousarray(np.asarray(loaded.vertices, dtype=np.float64).reshape(-1, 3))
    faces = getattr(loaded, "faces", None)
    if faces is None:           # a point cloud
        faces = np.zeros((0, 3), dtype=np.int64)
    faces = np.asarray(faces)
    if faces.size == 0:
        faces = np.zeros((0, 3), dtype=np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError(f"{path}: faces have shape {faces.shape}, expected (m, 3).")
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if faces.size and (faces.min() < 0 or faces.max() >= vertices.shape[0]):
        raise MeshError(f"{path}: faces refer to vertices {int(faces.min())}..{int(faces.max())} "
                        f"but the file has {vertices.shape[0]} vertices.")
    if ext == ".stl":
        vertices, faces = merge_identical_vertices(vertices, faces)
    return vertices, faces


#: Byte-order marks of the wide Unicode encodings (longest first): (mark, name, codec of the text after it).
_WIDE_BOMS = ((b"\xff\xfe\x00\x00", "UTF-32", "utf-32-le"), (b"\x00\x00\xfe\xff", "UTF-32", "utf-32-be"),
              (b"\xff\xfe", "UTF-16", "utf-16-le"), (b"\xfe\xff", "UTF-16", "utf-16-be"))
#: Wide encodings tried on text without a byte-order mark: (codec, name, bytes a code unit).
_WIDE_CODECS = (("utf-32-le", "UTF-32", 4), ("utf-32-be", "UTF-32", 4),
                ("utf-16-le", "UTF-16", 2), ("utf-16-be", "UTF-16", 2))
#: The most of a text mesh file :func:`_text_encoding_problem` reads (bytes).
_TEXT_CHECK_BYTES = 64 * 2 ** 20
#: How much of a file's start the text checks look at (bytes).
_SAMPLE_BYTES = 4096
#: Decoded text counts as text when at least this share of its characters are printable or
#: white space (a mesh file in UTF-16 is all text; random bytes decoded as UTF-16 are not).
_TEXT_SHARE = 0.95
#: Bytes no text file holds: the C0 controls but tab, line feed, vertical tab, form feed and
#: carriage return, and DEL.
_CONTROL_BYTES = bytes(sorted(set(range(32)) - set(range(9, 14)) | {127}))
#: A sample with more than this share of control bytes is binary data, not text.
_CONTROL_SHARE = 0.01


def _unreadable(path: Path, ext: str, exc: Exception | None) -> MeshError:
    """The refusal of a mesh file the parser failed on (``exc``) or read nothing from (None).

    The file's form is looked at only after the parser failed: not a mesh
    file of its kind at all (:func:`_form_problem`), else text in another
    encoding (:func:`_text_encoding_problem`), else the parser's own reason.
    """
    kind = ext[1:].upper()
    data = _read_start(path, _TEXT_CHECK_BYTES)
    if data is not None:
        form = _form_problem(data, ext, path.stat().st_size)
        if form is not None:
            return MeshError(f"{path}: not a mesh file this app can read: {form}.")
        cause = _text_encoding_problem(data, ext)
        if cause is not None:
            return MeshError(f"{path}: {cause}; {kind} text is read as ASCII or UTF-8: save the file "
                             "as UTF-8 (without a byte-order mark) and load it again.")
    if exc is None:
        return MeshError(f"{path}: no vertices or triangles could be read; the file is corrupt, "
                         f"truncated or not {kind}.")
    return MeshError(f"{path}: the {kind} content cannot be read "
                     f"({type(exc).__name__}: {exc}); the file is corrupt or not {kind}.")


def _read_start(path: Path, limit: int) -> bytes | None:
    try:
        with open(path, "rb") as fh:
            return fh.read(limit)
    except OSError:
        return None


def _text_sample(data: bytes, ext: str) -> bytes:
    """The part of a text mesh file the text checks look at: a PLY's header (a binary PLY's body
    is not text), else the first ``_SAMPLE_BYTES``."""
    if ext == ".ply":
        end = data.find(b"end_header")
        if end >= 0:
            return data[:end]
    return data[:_SAMPLE_BYTES]


def _is_text(text: str) -> bool:
    """Whether decoded ``text`` reads as text: at least ``_TEXT_SHARE`` of it printable or white space."""
    if not text:
        return False
    good = sum(ch.isprintable() or ch in "\t\n\r\f\v" for ch in text)
    return good >= _TEXT_SHARE * len(text)


def _wide_text(data: bytes) -> str | None:
    """The wide encoding ``data`` is text in (UTF-16 or UTF-32, with or without a byte-order mark),
    in words, or None.  Only text that decodes to readable characters counts: random bytes
    that happen to start with a byte-order mark, or to hold NUL bytes, are not text."""
    for bom, name, codec in _WIDE_BOMS:
        if data.startswith(bom):
            unit = 4 if name == "UTF-32" else 2
            body = data[len(bom):len(bom) + _SAMPLE_BYTES]
            try:
                text = body[:len(body) - len(body) % unit].decode(codec)
            except UnicodeDecodeError:
                continue
            if _is_text(text):
                return f"it is {name} text (it starts with a {name} byte-order mark)"
    sample = data[:_SAMPLE_BYTES]
    if b"\x00" not in sample:
        return None
    for codec, name, unit in _WIDE_CODECS:
        try:
            text = sample[:len(sample) - len(sample) % unit].decode(codec)
        except UnicodeDecodeError:
            continue
        if _is_text(text):
            return f"it holds NUL bytes among its text, as {name} text without a byte-order mark does"
    return None


def _form_problem(data: bytes, ext: str, size: int) -> str | None:
    """Why ``data``, the start of a file of ``size`` bytes named ``ext``, is not a mesh file of
    that kind at all, in words, or None when it may be one.

    * STL: neither ASCII STL (it starts with ``solid``) nor binary STL (an
      80-byte header, a triangle count, 50 bytes a triangle: the size must
      match the count).
    * OBJ, OFF, PLY: text formats (a PLY up to its ``end_header``): binary
      data (NUL or control bytes, ``_CONTROL_SHARE`` of the first
      ``_SAMPLE_BYTES`` or more) that is not UTF-16 or UTF-32 text.  A PLY
      must start with the line ``ply``.
    """
    if ext == ".stl":
        if data[:5].lower() == b"solid":
            return None
        if size < 84:
            return (f"it is neither ASCII STL (which starts with 'solid') nor binary STL (at least 84 bytes: "
                    f"a header and a triangle count; this file has {size})")
        count = int(np.frombuffer(data[80:84], dtype="<u4")[0])
        expected = 84 + 50 * count
        if expected != size:
            return (f"it is neither ASCII STL (which starts with 'solid') nor binary STL: its header counts "
                    f"{count:,} triangles, which take {expected:,} bytes, and the file has {size:,}")
        return None
    if _wide_text(data) is not None:
        return None                         # text, in an encoding _text_encoding_problem names
    sample = _text_sample(data, ext)
    controls = sum(sample.count(bytes([b])) for b in _CONTROL_BYTES)
    if sample and (b"\x00" in sample or controls > _CONTROL_SHARE * len(sample)):
        return (f"it holds binary data, not {ext[1:].upper()} text ({controls:,} of its first {len(sample):,} "
                "bytes are control bytes, which text does not hold)")
    if ext == ".ply" and not data.startswith(b"ply"):
        first = data[:_SAMPLE_BYTES].split(b"\n", 1)[0][:40].decode("utf-8", "replace").strip()
        return f"a PLY file starts with the line 'ply', and this one starts with {first!r}"
    return None


def _text_encoding_problem(data: bytes, ext: str) -> str | None:
    """Why the text of a mesh file that failed to parse is not ASCII or UTF-8, or None if it is.

    Looked at only after the parser failed (an OBJ or OFF in UTF-16 with a
    byte-order mark, or with Latin-1 bytes in a comment, parses, and is
    loaded), and after :func:`_form_problem` found it to be text: a wide
    encoding (:func:`_wide_text`: a UTF-16/32 byte-order mark, or NUL bytes
    in text that reads as UTF-16 or UTF-32), else the first byte that is
    not UTF-8, with its line (an 8-bit encoding such as Latin-1 or
    Windows-1252).  A PLY is checked up to the end of its header only: a
    binary PLY's body is not text.

    Parameters
    ----------
    data : bytes
        The file's start (at most ``_TEXT_CHECK_BYTES``).
    ext : str
        Its extension, lower case with the dot.
    """
    wide = _wide_text(data)
    if wide is not None:
        return wide
    if ext == ".ply":
        end = data.find(b"end_header")
        data = data[:end] if end >= 0 else data[:_SAMPLE_BYTES]
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start >= len(data) - 3 and exc.reason == "unexpected end of data":
            return None                   # a character cut by the read limit
        line = data.count(b"\n", 0, exc.start) + 1
        return (f"it is not UTF-8 text: byte 0x{data[exc.start]:02X} on line {line} is not valid UTF-8 "
                "(Latin-1, Windows-1252 or another 8-bit encoding?)")
    return None


# ---------------------------------------------------------------------------
# Writers: each takes a binary file object and validated arrays.
# ---------------------------------------------------------------------------

def _write_obj(fh, vertices: np.ndarray, faces: np.ndarray, binary: bool) -> None:
    fh.write(b"# CurlSculpt\n")
    lines = [b"v %.17g %.17g %.17g" % tuple(p) for p in vertices.tolist()]
    fh.write(b"\n".join(lines) + b"\n")
    f1 = faces + 1
    lines = [b"f %d %d %d" % tuple(f) for f in f1.tolist()]
    fh.write(b"\n".join(lines) + b"\n")


def _write_ply(fh, vertices: np.ndarray, faces: np.ndarray, binary: bool) -> None:
    fmt = "binary_little_endian" if binary else "ascii"
    header = (f"ply\nformat {fmt} 1.0\ncomment CurlSculpt\n"
              f"element vertex {vertices.shape[0]}\n"
              "property double x\nproperty double y\nproperty double z\n"
              f"element face {faces.shape[0]}\n"
              "property list uchar int vertex_indices\nend_header\n")
    fh.write(header.encode("ascii"))
    if binary:
        fh.write(vertices.astype("<f8").tobytes())
        rec = np.empty(faces.shape[0], dtype=[("n", "u1"), ("v", "<i4", (3,))])
        rec["n"] = 3
        rec["v"] = faces
        fh.write(rec.tobytes())
    else:
        fh.write(b"".join(b"%.17g %.17g %.17g\n" % tuple(p) for p in vertices.tolist()))
        fh.write(b"".join(b"3 %d %d %d\n" % tuple(f) for f in faces.tolist()))


def _write_stl(fh, vertices: np.ndarray, faces: np.ndarray, binary: bool) -> None:
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)
    if binary:
        fh.write(b"CurlSculpt binary STL".ljust(80, b" "))
        fh.write(np.uint32(faces.shape[0]).tobytes())
        rec = np.zeros(faces.shape[0], dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
        rec["n"] = n
        rec["v"] = tri
        fh.write(rec.tobytes())
    else:
        out = [b"solid curlsculpt\n"]
        t32 = tri.astype(np.float32).astype(np.float64)
        for nn, t in zip(n.tolist(), t32.tolist()):
            out.append(b"facet normal %.9g %.9g %.9g\n outer loop\n" % tuple(nn))
            for p in t:
                out.append(b"  vertex %.9g %.9g %.9g\n" % tuple(p))
            out.append(b" endloop\nendfacet\n")
        out.append(b"endsolid curlsculpt\n")
        fh.write(b"".join(out))


#: Extension -> writer ``(file, vertices, faces, binary) -> None``.  Looked up
#: at call time (tests replace an entry to simulate a failure midway).
WRITERS = {".obj": _write_obj, ".ply": _write_ply, ".stl": _write_stl}


def check_writable(path) -> Path:
    """Check, before any work, that :func:`save_mesh` could write ``path``; returns it as a Path.

    The extension must be one :func:`save_mesh` writes, the folder must
    exist and be writable, and the path must not be a folder.  Raises
    :class:`MeshError` (a ValueError) naming the file and the cause.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    path = Path(path)
    if path.is_dir():
        raise MeshError(f"{path}: is a folder; give a file name ending in one of {', '.join(SAVE_FORMATS)}")
    _extension(path, SAVE_FORMATS, "write")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise MeshError(f"{path}: the folder {folder} does not exist; create it first or choose another")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise MeshError(f"{path}: the folder {folder} is not writable (permission denied)")
    if path.exists() and not os.access(path, os.W_OK):
        raise MeshError(f"{path}: the file exists and is not writable (permission denied)")
    return path


def save_mesh(path, vertices, faces, binary: bool = True) -> Path:
    """Write a triangle mesh to OBJ, PLY or STL, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; the extension picks the format.  Its directory must exist.
    vertices : (n, 3) array_like of float
    faces : (m, 3) array_like of int, ``m >= 1``
    binary : bool
        Binary PLY (float64 coordinates) or STL (float32, as the format
        defines) when True, ASCII when False.  OBJ is always text.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    TypeError, ValueError
        For bad arrays (shape, NaN/inf, out-of-range indices) or a path of
        the wrong type; :class:`MeshError` for an unsupported extension or a
        missing directory.  Nothing is written in those cases.
    OSError
        If writing fails; the old file, if any, is left as it was.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    path = Path(path)
    ext = _extension(path, SAVE_FORMATS, "write")
    v = as_vertices(vertices)
    f = as_faces(faces, v.shape[0])
    if ext == ".ply" and v.shape[0] > np.iinfo(np.int32).max:
        raise ValueError(f"PLY stores int32 indices: {v.shape[0]} vertices is too many")
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise MeshError(f"{path}: the directory {directory} does not exist.")
    writer = WRITERS[ext]
    write_atomically(path, lambda fh: writer(fh, v, f, bool(binary)))
    return path


def write_atomically(path, write, mode: str = "wb") -> None:
    """Write a file through ``write(fh)`` into a temporary file beside ``path``, then rename it.

    The temporary file is flushed to disk and given the permissions the
    file has (or a new file would get) before ``os.replace`` puts it in
    place.  If anything fails, the temporary file is removed and the old
    file, if any, is left as it was.

    Parameters
    ----------
    path : str or os.PathLike, whose directory must exist
    write : callable taking the open file
    mode : ``"wb"`` or ``"w"`` (text, UTF-8)
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise _write_error(path, exc) from exc
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        try:   # mkstemp makes 0600 files: give the usual permissions instead
            perm = path.stat().st_mode & 0o777 if path.exists() else 0o666 & ~_umask()
            os.chmod(tmp_name, perm)
        except OSError:
            pass
        os.replace(tmp_name, path)
    except BaseException as exc:
        try:
            os.unlink(tmp_name)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):
            raise _write_error(path, exc) from exc
        raise


def _write_error(path: Path, exc: OSError) -> OSError:
    """The OSError of a failed write, in words naming the file the user chose (not the temporary one)."""
    import errno
    why = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is exceeded",
           errno.EFBIG: "the file would be larger than this file system allows",
           errno.EACCES: "permission denied", errno.EPERM: "permission denied",
           errno.EROFS: "the file system is read-only"}.get(exc.errno, exc.strerror or str(exc))
    return type(exc)(exc.errno, f"{path}: could not be written: {why}; the old file, if any, is unchanged")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
