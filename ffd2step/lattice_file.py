"""The lattice file: JSON, ``{"format": "ffd2step-lattice/1", "degree": [ku, kv, kw],
"knots": [U, V, W], "control_points": [...]}`` with U, V, W the full clamped knot
vectors in world coordinates and control points nested (nu, nv, nw, 3), [i][j][k].

Floats are written with ``repr`` precision, so write-then-read gives back the
identical lattice. Reading validates and names each fault.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .errors import LatticeError
from .lattice import Lattice, validate

FORMAT = "ffd2step-lattice/1"


def to_dict(lattice: Lattice) -> dict:
    return {
        "format": FORMAT,
        "degree": [int(k) for k in lattice.degree],
        "knots": [t.tolist() for t in lattice.knots],
        "control_points": lattice.control_points.tolist(),
    }


def from_dict(data, where: str = "lattice") -> Lattice:
    """Build a lattice from parsed JSON, with one clear message per fault."""
    if not isinstance(data, dict):
        raise LatticeError(f"{where}: expected a JSON object")
    if data.get("format") != FORMAT:
        raise LatticeError(f"{where}: 'format' must be \"{FORMAT}\", got {data.get('format')!r}")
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
    try:
        validate(tuple(deg), kv, cp)
    except LatticeError as exc:
        raise LatticeError(f"{where}: {exc}") from None
    return Lattice(tuple(deg), kv, cp)  # type: ignore[arg-type]


def read_lattice(path: str | os.PathLike) -> Lattice:
    path = Path(path)
    if not path.exists():
        raise LatticeError(f"{path}: no such file")
    if path.is_dir():
        raise LatticeError(f"{path}: a directory, not a lattice file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise LatticeError(f"{path}: cannot read the lattice file ({exc.strerror})") from None
    if not raw.strip():
        raise LatticeError(f"{path}: not a lattice file (empty)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise LatticeError(f"{path}: not a lattice file (binary data, not JSON text)") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise LatticeError(f"{path}:{exc.lineno}:{exc.colno}: malformed JSON ({exc.msg})") from None
    return from_dict(data, str(path))


def write_lattice(lattice: Lattice, path: str | os.PathLike) -> None:
    """Write atomically (temporary file, then rename)."""
    from .atomic import atomic_write_text

    atomic_write_text(path, json.dumps(to_dict(lattice), indent=1) + "\n")
