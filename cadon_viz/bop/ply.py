"""PLY model files: the vertices of BOP's object models, and box models for export.

BOP models are PLY meshes in millimetres (ascii or binary). Only vertex positions are
read: that is all the keypoints need, and it keeps open3d out of the import.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cadon_viz.data.errors import DatasetError

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}


def _ply_header(data: bytes, path: Path) -> tuple[str, list[tuple[str, int, list]], int]:
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise DatasetError(path, "not a PLY file (no 'ply' ... 'end_header' header)")
    body = data.index(b"\n", end) + 1
    fmt, elements = "", []
    for line in data[:end].decode("ascii", "replace").splitlines():
        words = line.split()
        if not words:
            continue
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            elements[-1][2].append(words[1:])
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise DatasetError(path, f"unknown PLY format {fmt!r}")
    return fmt, elements, body


def read_ply_vertices(path: Path) -> np.ndarray:
    """The ``(N, 3)`` vertex positions of a PLY file (ascii or binary), in file units.

    Raises:
        DatasetError: missing, not a PLY, no x/y/z vertices, or truncated.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(path, "model file is missing")
    data = path.read_bytes()
    fmt, elements, body = _ply_header(data, path)
    names = [e[0] for e in elements]
    if "vertex" not in names:
        raise DatasetError(path, "PLY file has no vertex element")
    before = elements[:names.index("vertex")]
    _, count, props = elements[names.index("vertex")]
    if any(p[0] == "list" for p in props) or any(p[0] == "list" for e in before for p in e[2]):
        raise DatasetError(path, "PLY vertex layout not supported (list properties before "
                                 "or in the vertex element)")
    prop_names = [p[1] for p in props]
    if not {"x", "y", "z"} <= set(prop_names):
        raise DatasetError(path, "PLY vertices have no x, y, z properties")
    try:
        if fmt == "ascii":
            lines = data[body:].decode("ascii").splitlines()
            skip = sum(e[1] for e in before)
            rows = np.array([line.split() for line in lines[skip:skip + count]], dtype=np.float64)
            table = {n: rows[:, i] for i, n in enumerate(prop_names)}
        else:
            order = "<" if fmt == "binary_little_endian" else ">"

            def dtype_of(ps: list) -> np.dtype:
                return np.dtype([(p[1], order + _PLY_TYPES[p[0]]) for p in ps])

            offset = body + sum(dtype_of(e[2]).itemsize * e[1] for e in before)
            table = np.frombuffer(data, dtype=dtype_of(props), count=count, offset=offset)
        vertices = np.stack([np.asarray(table[k], dtype=np.float64) for k in "xyz"], axis=1)
    except (ValueError, KeyError, IndexError, UnicodeDecodeError) as e:
        raise DatasetError(path, f"PLY vertices unreadable (truncated or malformed: {e})") from None
    if vertices.shape[0] != count or not np.all(np.isfinite(vertices)):
        raise DatasetError(path, "PLY vertices truncated or not finite")
    return vertices


def box_mesh(half_size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (8, 3), triangles (12, 3))`` of a box centred on the origin."""
    h = np.asarray(half_size, dtype=np.float64)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return signs * h, faces


def ply_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    """An ascii PLY of a triangle mesh."""
    lines = ["ply", "format ascii 1.0", f"element vertex {len(vertices)}",
             "property float x", "property float y", "property float z",
             f"element face {len(faces)}", "property list uchar int vertex_indices",
             "end_header"]
    lines += [" ".join(f"{x:.6f}" for x in v) for v in vertices]
    lines += ["3 " + " ".join(str(int(i)) for i in f) for f in faces]
    return "\n".join(lines) + "\n"
