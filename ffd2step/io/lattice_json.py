"""The lattice file: JSON, ``{"format": "ffd2step-lattice/1", "degree": [ku, kv, kw],
"knots": [U, V, W], "control_points": [...]}`` with U, V, W the full clamped knot
vectors in the lattice's local coordinates and control points (world coordinates)
nested (nu, nv, nw, 3), [i][j][k].

An oriented lattice (a frame other than the identity) is written as
``"format": "ffd2step-lattice/2"`` with ``"frame": {"origin": [x, y, z], "axes":
[[...], [...], [...]]}`` (row a: the world vector of local axis a,
:mod:`ffd2step.geometry.box_frame`). The version is bumped for those files only: readers of
``/1`` (ffd2step before frames) do not look at unknown keys and would read such a
file as an axis-aligned lattice with its knots taken as world coordinates, a wrong
deformation, where a new version makes them refuse it. A lattice without a frame is
still written as ``/1``, byte for byte as before, and a ``/1`` file with a
``"frame"`` is refused for the same reason.

Floats are written with ``repr`` precision, so write-then-read gives back the
identical lattice, frame included. Reading validates and names each fault.

:func:`read_lattice` and :func:`write_lattice` take a PyGeM parameter file instead
when the path ends in ``.prm`` (:mod:`ffd2step.io.pygem_prm`).

Owns: the lattice JSON format (read, write, to and from dicts). Layer ``io``: may import
base, ``geometry`` and ``io``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..errors import LatticeError
from ..geometry.box_frame import IDENTITY, Frame
from ..geometry.lattice import Lattice

FORMAT = "ffd2step-lattice/1"
#: The format of a lattice with a frame.
FORMAT_FRAME = "ffd2step-lattice/2"
FORMATS = (FORMAT, FORMAT_FRAME)
#: Lattice paths with this suffix (any case) are PyGeM parameter files.
PRM_SUFFIX = ".prm"


def to_dict(lattice: Lattice) -> dict:
    data = {
        "format": FORMAT if lattice.frame.is_identity else FORMAT_FRAME,
        "degree": [int(k) for k in lattice.degree],
        "knots": [t.tolist() for t in lattice.knots],
        "control_points": lattice.control_points.tolist(),
    }
    if not lattice.frame.is_identity:
        data["frame"] = {"origin": lattice.frame.origin.tolist(), "axes": lattice.frame.axes.tolist()}
    return data


def _frame_from(data, where: str) -> Frame:
    """The ``"frame"`` object of a lattice file."""
    if not isinstance(data, dict):
        raise LatticeError(f"{where}: 'frame' must be an object with 'origin' and 'axes'")
    for key in ("origin", "axes"):
        if key not in data:
            raise LatticeError(f"{where}: 'frame' is missing '{key}'")
    unknown = sorted(set(data) - {"origin", "axes"})
    if unknown:
        raise LatticeError(f"{where}: 'frame' has an unknown key '{unknown[0]}' (it takes 'origin' and 'axes')")
    values = {}
    for key, shape, what in (("origin", (3,), "three numbers"), ("axes", (3, 3), "three lists of three numbers")):
        try:
            values[key] = np.array(data[key], dtype=float)
        except (TypeError, ValueError):
            values[key] = None
        if values[key] is None or values[key].shape != shape:
            raise LatticeError(f"{where}: frame '{key}' must be {what}")
    try:
        return Frame(origin=values["origin"], axes=values["axes"])
    except LatticeError as exc:
        raise LatticeError(f"{where}: {exc}") from None


def from_dict(data, where: str = "lattice") -> Lattice:
    """Build a lattice from parsed JSON, with one clear message per fault."""
    if not isinstance(data, dict):
        raise LatticeError(f"{where}: expected a JSON object")
    if data.get("format") not in FORMATS:
        raise LatticeError(
            f'{where}: \'format\' must be "{FORMAT}" (or "{FORMAT_FRAME}" with a frame), got {data.get("format")!r}'
        )
    if "frame" in data and data["format"] == FORMAT:
        raise LatticeError(
            f'{where}: a lattice with a \'frame\' must say "format": "{FORMAT_FRAME}" (ffd2step before '
            f'frames reads "{FORMAT}" files without one)'
        )
    for key in ("degree", "knots", "control_points"):
        if key not in data:
            raise LatticeError(f"{where}: missing '{key}'")
    deg = data["degree"]
    if not (
        isinstance(deg, list) and len(deg) == 3 and all(isinstance(k, int) and not isinstance(k, bool) for k in deg)
    ):
        raise LatticeError(f"{where}: 'degree' must be three whole numbers")
    knots = data["knots"]
    if not (isinstance(knots, list) and len(knots) == 3):
        raise LatticeError(f"{where}: 'knots' must be three lists of numbers")
    try:
        kv = tuple(np.array(t, dtype=float) for t in knots)
    except (TypeError, ValueError):
        raise LatticeError(f"{where}: 'knots' must hold numbers only") from None
    if any(t.ndim != 1 for t in kv):
        raise LatticeError(f"{where}: each knot vector must be a flat list of numbers")
    try:
        cp = np.array(data["control_points"], dtype=float)
    except (TypeError, ValueError):
        raise LatticeError(
            f"{where}: 'control_points' must be nested lists of numbers, shape (nu, nv, nw, 3)"
        ) from None
    if cp.ndim != 4 or cp.shape[3] != 3:
        raise LatticeError(f"{where}: 'control_points' must have shape (nu, nv, nw, 3), got {cp.shape}")
    frame = _frame_from(data["frame"], where) if "frame" in data else IDENTITY
    try:
        return Lattice(tuple(deg), kv, cp, frame=frame)  # type: ignore[arg-type]
    except LatticeError as exc:
        raise LatticeError(f"{where}: {exc}") from None


def is_prm(path: str | os.PathLike) -> bool:
    """Whether a lattice path names a PyGeM parameter file (by its suffix)."""
    return Path(path).suffix.lower() == PRM_SUFFIX


def read_text(path: Path, what: str, expected: str) -> str:
    """The UTF-8 text of a file a user named as ``what``; a :class:`LatticeError`
    saying what is wrong if it is missing, a directory, unreadable, empty or binary."""
    if not path.exists():
        raise LatticeError(f"{path}: no such file")
    if path.is_dir():
        raise LatticeError(f"{path}: a directory, not a {what}")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise LatticeError(f"{path}: cannot read the {what} ({exc.strerror})") from None
    if not raw.strip():
        raise LatticeError(f"{path}: not a {what} (empty)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise LatticeError(f"{path}: not a {what} (binary data, not {expected})") from None


def read_lattice(path: str | os.PathLike) -> Lattice:
    """Read a lattice file: JSON, or a PyGeM parameter file if ``path`` ends in ``.prm``."""
    if is_prm(path):
        from .pygem_prm import read_prm

        return read_prm(path)
    path = Path(path)
    text = read_text(path, "lattice file", "JSON text")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise LatticeError(f"{path}:{exc.lineno}:{exc.colno}: malformed JSON ({exc.msg})") from None
    return from_dict(data, str(path))


def write_lattice(lattice: Lattice, path: str | os.PathLike) -> None:
    """Write atomically (temporary file, then rename): JSON, or a PyGeM parameter
    file if ``path`` ends in ``.prm`` (Bézier lattices only, :func:`.pygem_prm.write_prm`)."""
    from .atomic import atomic_write_text

    if is_prm(path):
        from .pygem_prm import write_prm

        write_prm(lattice, path)
        return

    atomic_write_text(path, json.dumps(to_dict(lattice), indent=1) + "\n")
