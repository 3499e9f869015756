"""Mesh files read as polygons: STL, OBJ (its quads and n-gons kept), PLY, OFF and glTF,
into a vertex table and ragged polygons, in the unit asked for.

Owns: :func:`read_mesh`, the suffixes read. Layer ``io``: may import the base modules
(errors, options, ...) and :mod:`ffd2step.geometry`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import polygons as pg
from ..settings import Unit
from .suffixes import CAD_SUFFIXES, MESH_SUFFIXES, METRE_SUFFIXES


def read_mesh(path: str | os.PathLike, unit: Unit | str = Unit.MM) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a mesh file -> (vertices (n, 3) float, indices, offsets), in ``unit``.

    OBJ is parsed here so that its quads and n-gons stay polygons, and STL (binary,
    or ASCII of one solid) so that reading a part does not import trimesh (half a
    second with its scipy); the other formats go through trimesh (which gives
    triangles), and the STL read here gives the arrays trimesh gives. A glTF file's metres
    (:data:`METRE_SUFFIXES`) are converted to ``unit``; the other formats have no
    unit and their numbers are taken to be in ``unit``.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if not path.is_file():
        raise InputError(f"{path}: not a file")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(
            f"{path}: unknown mesh format '{suffix}' (use one of {', '.join(MESH_SUFFIXES)}; a CAD part one of"
            f" {', '.join(CAD_SUFFIXES)})"
        )
    size = path.stat().st_size
    if size == 0:
        raise InputError(f"{path}: the file is empty")
    if suffix == ".obj":
        return _read_obj(path)

    def looks_like(head: bytes) -> str:
        """What the start of a file that is not what its name says looks like."""
        try:
            text = head.decode("utf-8")
        except UnicodeDecodeError as exc:  # a character cut at the end of the head is still text
            text = head[: exc.start].decode("utf-8") if exc.start >= len(head) - 3 and b"\0" not in head else None
        if text is None or "\0" in text:
            if head.startswith(b"glTF"):
                return "looks like a binary glTF (GLB)"
            return "binary data that is not an STL"
        lines = [ln.split() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        first = {ln[0] for ln in lines}
        if first & {"v", "f"}:  # vertex or face lines (faces may start past the first 4 kB)
            return "looks like OBJ text"
        start = text.lstrip()[:12].lower()
        for magic, name in (("ply", "PLY"), ("off", "OFF"), ("iso-10303-21", "STEP"), ("{", "JSON (glTF?)")):
            if start.startswith(magic):
                return f"looks like {name} text"
        return "text that is not an STL"

    if suffix == ".stl":
        with path.open("rb") as fh:
            head = fh.read(4096)
        promised = int.from_bytes(head[80:84], "little") if len(head) >= 84 else -1
        binary = size == 84 + 50 * promised
        if not binary and not head.lstrip().lower().startswith(b"solid"):
            raise InputError(f"{path}: not an STL file ({looks_like(head)})")
        read = _read_binary_stl(path, promised) if binary else _read_ascii_stl(path)
        if read is not None:
            return read
    import trimesh

    try:
        mesh = trimesh.load(str(path), process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise InputError(f"{path}: cannot read the mesh ({type(exc).__name__}: {exc})") from None
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    verts = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=float)
    if faces.size == 0:
        raise InputError(f"{path}: the mesh has no faces")
    if suffix in METRE_SUFFIXES:
        verts = verts * (Unit.M.millimetres / Unit(unit).millimetres)
    return (verts, *pg.from_triangles(faces))


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    verts: list[list[float]] = []
    faces: list[list[int]] = []
    try:
        text = path.read_text(errors="strict")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text OBJ file") from None
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        try:
            if parts[0] == "v":
                verts.append([float(x) for x in parts[1:4]])
                if len(verts[-1]) != 3:
                    raise ValueError("a vertex needs three coordinates")
            elif parts[0] == "f":
                idx = [int(p.split("/")[0]) for p in parts[1:]]
                faces.append([i - 1 if i > 0 else len(verts) + i for i in idx])
        except ValueError as exc:
            raise InputError(f"{path}:{lineno}: cannot parse '{line.strip()[:40]}' ({exc})") from None
    if not faces:
        raise InputError(f"{path}: the mesh has no faces")
    v = np.array(verts, dtype=float).reshape(-1, 3)
    indices, offsets = pg.from_lists(faces)
    if indices.min() < 0 or indices.max() >= len(v):
        raise InputError(f"{path}: a face refers to a vertex that does not exist")
    return v, indices, offsets


#: A binary STL triangle: normal, three corners, attribute bytes.
_STL_RECORD = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attributes", "<u2")])


def _triangle_soup(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices (3t, 3) float, indices, offsets) of t triangles given by their corners
    (t, 3, 3): a vertex per corner, as trimesh reads STL without processing (the
    cleaning merges them)."""
    verts = np.asarray(corners, dtype=np.float64).reshape(-1, 3)
    return (verts, *pg.from_triangles(np.arange(len(verts), dtype=np.int64).reshape(-1, 3)))


def _read_binary_stl(path: Path, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A binary STL of ``count`` triangles (its size already checked)."""
    if count == 0:
        raise InputError(f"{path}: the mesh has no faces")
    records = np.fromfile(path, dtype=_STL_RECORD, count=count, offset=84)
    return _triangle_soup(records["corners"])


def _read_ascii_stl(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """An ASCII STL of one solid: the numbers after each ``vertex`` (as trimesh parses
    them); None for a file of several solids (trimesh joins those)."""
    text = path.read_bytes().decode("utf-8", errors="replace").strip().lower()
    start, end = text.find("solid"), text.find("endsolid")
    if start < 0 or end < 0 or text.find("endsolid", end + len("endsolid")) >= 0:
        return None
    solid = text[start:end]
    numbers = " ".join(line[: line.find("\n")] for line in solid.split("vertex")[1:])
    values = np.array(numbers.split(), dtype=str)
    try:
        corners = values.astype(np.float64)
    except ValueError as exc:
        raise InputError(f"{path}: cannot read the mesh ({exc})") from None
    if len(corners) == 0:
        raise InputError(f"{path}: the mesh has no faces")
    if len(corners) % 9:
        raise InputError(f"{path}: cannot read the mesh (incorrect number of vertices)")
    return _triangle_soup(corners.reshape(-1, 3, 3))
