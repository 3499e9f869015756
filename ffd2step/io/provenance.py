"""What a STEP file was made from, recorded in its header (docs/design.md, "Verification").

Every file ``convert`` writes carries, in the header's FILE_DESCRIPTION list, one
``ffd2step key=value`` string per setting: the ffd2step version, the method (and the
levels of the uniform baseline), the patch mode, the frames, a digest of the
mesh and of the lattice it was made from, and the length unit. ``verify`` reads them back
(:func:`read_provenance`), so that it needs no options and can say which input does
not match; a file without them (written before they existed) is "older-style"
and is checked all the same.

The digests are SHA-256 (the first :data:`DIGEST_HEX` hex digits) of canonical
bytes: for the mesh, the arrays as read, before any cleaning (vertices as float64,
polygon indices and offsets as int64); for the lattice, its degrees, knot vectors,
control points and frame as float64. The same inputs give the same strings, so
output stays byte-identical from run to run.

Pure Python: reading a header needs no Open CASCADE. The header is read as text
(ISO 10303-21: line breaks are not part of the file's tokens); the strings written
are short and plain ASCII, so no line of the header splits one.

Owns: :class:`Provenance`, the digests and the STEP header record. Layer ``io``: may
import base, ``geometry`` and ``io``.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geometry.lattice import Lattice

#: The prefix of every description string ffd2step writes (``ffd2step key=value``).
PREFIX = "ffd2step "
#: Hex digits kept of a SHA-256 digest: 64 bits, no accidental match among inputs.
DIGEST_HEX = 16
#: How a digest is named in the header; another scheme (a later release) is not compared.
DIGEST_SCHEME = "sha256"
#: The header ends before this many bytes in every file ffd2step writes (a few hundred).
HEADER_BYTES = 1 << 16


def _digest(parts: list[bytes]) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(len(p).to_bytes(8, "little"))  # each part's length: no two inputs give one stream
        h.update(p)
    return f"{DIGEST_SCHEME}:{h.hexdigest()[:DIGEST_HEX]}"


def _floats(a) -> bytes:
    # + 0.0 makes -0.0 the same number as 0.0
    return (np.ascontiguousarray(a, dtype="<f8") + 0.0).tobytes()


def _ints(a) -> bytes:
    return np.ascontiguousarray(a, dtype="<i8").tobytes()


def mesh_digest(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray) -> str:
    """The digest of a mesh as read: vertices (n, 3) float, ragged polygons (indices, offsets)."""
    v = np.asarray(vertices, dtype=float)
    return _digest([b"ffd2step-mesh/1", _ints(v.shape), _floats(v), _ints(indices), _ints(offsets)])


def lattice_digest(lattice: Lattice) -> str:
    """The digest of a lattice: degrees, knots, control points and frame."""
    parts = [b"ffd2step-lattice/1", _ints(lattice.degree)]
    parts += [_floats(t) for t in lattice.knots]
    parts += [_ints(lattice.control_points.shape), _floats(lattice.control_points)]
    parts += [_floats(lattice.frame.origin), _floats(lattice.frame.axes)]
    return _digest(parts)


@dataclass(frozen=True, kw_only=True)
class Provenance:
    """The settings and inputs a file was made with.

    version : the ffd2step that wrote it; method : "exact", "vertex" or "uniform";
    levels : the uniform baseline's subdivisions (None otherwise); patches :
    "region", "box" ("none" for a baseline); frames : "skew", "paper" ("none" for a
    baseline); mesh, lattice : ``sha256:<hex>`` digests (:func:`mesh_digest`,
    :func:`lattice_digest`); unit : the length unit the mesh was read in and the file
    written in (a glTF file's metres are converted to it, so the mesh's digest
    depends on it; None in files written before it was recorded). Keys a later
    release adds are kept in ``extra``.
    """

    version: str
    method: str
    patches: str
    frames: str
    mesh: str
    lattice: str
    levels: int | None = None
    unit: str | None = None
    extra: tuple[tuple[str, str], ...] = ()

    def descriptions(self) -> list[str]:
        """The header's description strings, in a fixed order."""
        items = [("version", self.version), ("method", self.method)]
        if self.levels is not None:
            items.append(("levels", str(self.levels)))
        items += [("patches", self.patches), ("frames", self.frames), ("mesh", self.mesh), ("lattice", self.lattice)]
        if self.unit is not None:
            items.append(("unit", self.unit))
        items += list(self.extra)
        return [f"{PREFIX}{k}={v}" for k, v in items]

    def as_dict(self) -> dict:
        out = {"version": self.version, "method": self.method, "levels": self.levels, "patches": self.patches}
        out.update({"frames": self.frames, "mesh": self.mesh, "lattice": self.lattice, "unit": self.unit})
        out.update(dict(self.extra))
        return out

    def mismatches(self, mesh_sha: str, lattice_sha: str) -> list[str]:
        """Which of "mesh" and "lattice" differ from the digests given (a digest of
        another scheme is not compared)."""
        return [
            name
            for name, mine, given in (("mesh", self.mesh, mesh_sha), ("lattice", self.lattice, lattice_sha))
            if mine.split(":")[0] == given.split(":")[0] and mine != given
        ]


_REQUIRED = ("version", "method", "patches", "frames", "mesh", "lattice")


def from_descriptions(strings: list[str]) -> Provenance | None:
    """The provenance in a header's description strings; None where they hold none
    (an older-style file) or not all of :data:`_REQUIRED`."""
    items: dict[str, str] = {}
    for s in strings:
        if s.startswith(PREFIX) and "=" in s:
            key, _, value = s[len(PREFIX) :].partition("=")
            items.setdefault(key.strip(), value.strip())
    if not all(k in items for k in _REQUIRED):
        return None
    known = {*_REQUIRED, "levels", "unit"}
    levels = items.get("levels")
    return Provenance(
        **{k: items[k] for k in _REQUIRED},
        levels=int(levels) if levels is not None and levels.isdigit() else None,
        unit=items.get("unit"),
        extra=tuple((k, v) for k, v in items.items() if k not in known),
    )


#: A STEP string: quotes doubled inside.
_STRING = re.compile(r"'((?:[^']|'')*)'")


def header_descriptions(text: str) -> list[str] | None:
    """The FILE_DESCRIPTION strings of a STEP file's text (its start is enough), or
    None where it has no readable header."""
    end = text.find("ENDSEC;")
    head = text[: end if end >= 0 else len(text)].replace("\r", "").replace("\n", "")
    at = head.find("FILE_DESCRIPTION")
    if at < 0:
        return None
    start = head.find("((", at)
    if start < 0:
        return None
    out, pos = [], start + 2
    while True:
        while pos < len(head) and head[pos] in " ,":
            pos += 1
        if pos >= len(head) or head[pos] == ")":
            return out
        m = _STRING.match(head, pos)
        if m is None:
            return None
        out.append(m.group(1).replace("''", "'"))
        pos = m.end()


def read_provenance(path: str | os.PathLike) -> Provenance | None:
    """The provenance a STEP file's header records, or None for a file without it
    (older-style) or a file whose header cannot be read as text (the STEP reader
    then says what is wrong with it)."""
    with Path(path).open("rb") as fh:
        text = fh.read(HEADER_BYTES).decode("latin-1")
    strings = header_descriptions(text)
    return None if strings is None else from_descriptions(strings)
