"""What a STEP file was made from, recorded in its header (docs/design.md, "Verification").

Every file ``convert`` writes carries, in the header's FILE_DESCRIPTION list, one
``ffd2step key=value`` string per setting: the ffd2step version, the method (and the
levels of the uniform baseline), the patch mode, the frames, a digest of the
mesh and of the lattice it was made from, and the length unit. ``verify`` reads them back
(:func:`read_provenance`), so that it needs no options and can say which input does
not match; a file without them (written before they existed) is "older-style"
and is checked all the same.

A file made from a CAD part carries a record of its own (:class:`PartProvenance`):
the version, the method (``exact``), the approximation tolerance where faces were
fitted, a digest of the part and of the lattice, and the unit. It has a ``part``
key where a mesh's record has ``mesh`` (and no ``patches`` nor ``frames``), so a
reader tells them apart by that key, and a reader that knows only the mesh's record
finds it incomplete and reads the file as older-style, never as made from a mesh.

The digests are SHA-256 (the first :data:`DIGEST_HEX` hex digits) of canonical
bytes: for the mesh, the arrays as read, before any cleaning (vertices as float64,
polygon indices and offsets as int64); for the lattice, its degrees, knot vectors,
control points and frame as float64; for a CAD part, its file's content, its header
left out (:func:`part_digest`). The same inputs give the same strings, so output stays
byte-identical from run to run.

Pure Python: reading a header needs no Open CASCADE. The header is read as text
(ISO 10303-21: line breaks are not part of the file's tokens); the strings written
are short and plain ASCII, so no line of the header splits one.

Owns: :class:`Provenance`, :class:`PartProvenance`, the digests and the STEP header
record. Layer ``io``: may import base, ``geometry`` and ``io``.
"""

from __future__ import annotations

import hashlib
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from ..geometry.lattice import Lattice

#: The prefix of every description string ffd2step writes (``ffd2step key=value``).
PREFIX = "ffd2step "
#: Hex digits kept of a SHA-256 digest: 64 bits, no accidental match among inputs.
DIGEST_HEX = 16
#: How a digest is named in the header; another scheme (a later release) is not compared.
DIGEST_SCHEME = "sha256"
#: The most faces a ``fitted`` record names (more than any part is read with).
MAX_FACES = 1 << 20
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


def part_digest(path: str | os.PathLike) -> str:
    """The digest of a CAD part (STEP, IGES, BREP): SHA-256 of its file's content as
    bytes, nothing parsed: a STEP file's from its DATA section on, an IGES file's
    directory and parameter lines (column 73 ``D`` or ``P``), a BREP file whole. The
    header of a STEP file and the start and global sections of an IGES file hold its
    name and the time it was written, so the same part exported again (a script run
    twice) has the same digest; another shape, or the same one written otherwise, has
    another. Needs no Open CASCADE, and no reader can change it."""
    data = Path(path).read_bytes()
    suffix = Path(path).suffix.lower()
    if suffix in (".step", ".stp"):
        start = re.search(rb"\bDATA\s*[;(]", data)
        data = data if start is None else data[start.start() :]
    elif suffix in (".iges", ".igs"):
        data = b"\n".join(line for line in data.splitlines() if line[72:73] in (b"D", b"P"))
    return _digest([b"ffd2step-part/1", data])


def _mismatching(*pairs: tuple[str, str, str]) -> list[str]:
    """The names of the (name, recorded digest, given digest) whose digests differ."""
    return [name for name, mine, given in pairs if _differs(mine, given)]


def _differs(mine: str, given: str) -> bool:
    """Whether two digests differ (one of another scheme is not compared)."""
    return mine.split(":")[0] == given.split(":")[0] and mine != given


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

    #: the key of the input's digest: what a file is made from
    INPUT: ClassVar[str] = "mesh"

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
        return _mismatching(("mesh", self.mesh, mesh_sha), ("lattice", self.lattice, lattice_sha))


@dataclass(frozen=True, kw_only=True)
class PartProvenance:
    """The settings and inputs a file made from a CAD part was made with.

    version : the ffd2step that wrote it; method : "exact" (a part is deformed
    exactly only); approximate : the tolerance (a length) faces and edges whose images
    would be above Open CASCADE's degree were fitted to (None where none was given);
    fitted : the input's faces (1-based, ``TopExp::MapShapes`` order) whose images
    were fitted to it, written as ranges ("3-5,9"; none without ``approximate``);
    fitted_edges : how many edges were fitted to it (with ``approximate``; None where
    the file does not say: one written before it was recorded); part, lattice :
    ``sha256:<hex>`` digests (:func:`part_digest`, :func:`lattice_digest`); unit :
    the length unit the part was read in and the file written in. Keys a later
    release adds are kept in ``extra``.
    """

    INPUT: ClassVar[str] = "part"

    version: str
    method: str
    part: str
    lattice: str
    approximate: float | None = None
    fitted: tuple[int, ...] = ()
    fitted_edges: int | None = None
    unit: str | None = None
    extra: tuple[tuple[str, str], ...] = ()

    def descriptions(self) -> list[str]:
        """The header's description strings, in a fixed order."""
        items = [("version", self.version), ("method", self.method)]
        if self.approximate is not None:
            items.append(("approximate", repr(float(self.approximate))))  # read back bit for bit
        if self.fitted:
            items.append(("fitted", _ranges(self.fitted)))
        if self.approximate is not None and self.fitted_edges is not None:
            items.append(("fitted_edges", str(self.fitted_edges)))
        items += [("part", self.part), ("lattice", self.lattice)]
        if self.unit is not None:
            items.append(("unit", self.unit))
        items += list(self.extra)
        return [f"{PREFIX}{k}={v}" for k, v in items]

    def as_dict(self) -> dict:
        out = {"version": self.version, "method": self.method, "approximate": self.approximate}
        out.update({"fitted": list(self.fitted), "fitted_edges": self.fitted_edges, "part": self.part})
        out.update({"lattice": self.lattice, "unit": self.unit})
        out.update(dict(self.extra))
        return out

    def mismatches(self, part_sha: str, lattice_sha: str) -> list[str]:
        """Which of "part" and "lattice" differ from the digests given (a digest of
        another scheme is not compared)."""
        return _mismatching(("part", self.part, part_sha), ("lattice", self.lattice, lattice_sha))


#: What a record made from either input is: :func:`read_provenance`'s answer.
Record = Provenance | PartProvenance

_REQUIRED = ("version", "method", "patches", "frames", "mesh", "lattice")
_PART_REQUIRED = ("version", "method", "part", "lattice")


def from_descriptions(strings: list[str]) -> Record | None:
    """The provenance in a header's description strings: a :class:`PartProvenance`
    where they hold a ``part`` key and all of :data:`_PART_REQUIRED`, a
    :class:`Provenance` where they hold all of :data:`_REQUIRED`; None where they hold
    none (an older-style file), not all of either, or both a ``part`` and a ``mesh``
    (no file is made from both)."""
    items: dict[str, str] = {}
    for s in strings:
        if s.startswith(PREFIX) and "=" in s:
            key, _, value = s[len(PREFIX) :].partition("=")
            items.setdefault(key.strip(), value.strip())
    if "part" in items:
        return None if "mesh" in items else _part_record(items)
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


def _part_record(items: dict[str, str]) -> PartProvenance | None:
    """The :class:`PartProvenance` of a header's keys, or None where one of
    :data:`_PART_REQUIRED` is missing (an approximation tolerance that is not a
    number is kept in ``extra``)."""
    if not all(k in items for k in _PART_REQUIRED):
        return None
    approximate = _number(items.get("approximate"))
    fitted = _faces(items.get("fitted"))
    edges = items.get("fitted_edges")
    fitted_edges = int(edges) if edges is not None and edges.isdigit() else None
    known = {*_PART_REQUIRED, "unit"} | ({"approximate"} if approximate is not None else set())
    known |= {"fitted"} if fitted is not None else set()
    known |= {"fitted_edges"} if fitted_edges is not None else set()
    return PartProvenance(
        **{k: items[k] for k in _PART_REQUIRED},
        approximate=approximate,
        fitted=fitted or (),
        fitted_edges=fitted_edges,
        unit=items.get("unit"),
        extra=tuple((k, v) for k, v in items.items() if k not in known),
    )


def _ranges(faces: tuple[int, ...]) -> str:
    """1-based face numbers as ranges: (3, 4, 5, 9) -> "3-5,9"."""
    out, run = [], []
    for f in sorted(set(faces)):
        if run and f == run[-1] + 1:
            run.append(f)
            continue
        if run:
            out.append(str(run[0]) if len(run) == 1 else f"{run[0]}-{run[-1]}")
        run = [f]
    if run:
        out.append(str(run[0]) if len(run) == 1 else f"{run[0]}-{run[-1]}")
    return ",".join(out)


def _faces(text: str | None) -> tuple[int, ...] | None:
    """:func:`_ranges` read back; None where ``text`` is None or not such ranges (a
    range that runs backwards, or more faces than :data:`MAX_FACES`)."""
    if text is None or not re.fullmatch(r"\d+(-\d+)?(,\d+(-\d+)?)*", text):
        return None
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        first, last = int(lo), int(hi or lo)
        if last < first or len(out) + last - first >= MAX_FACES:
            return None
        out += range(first, last + 1)
    return tuple(out)


def _number(text: str | None) -> float | None:
    try:
        return None if text is None else float(text)
    except ValueError:
        return None


def mismatch_lines(file_name: str, record: Record, source: str, lattice: str) -> list[str]:
    """One line for each input whose digest is not the one ``record`` holds
    (``source`` that of the mesh or part given, as ``record`` is made from one or the
    other; ``lattice`` that of the lattice): which input, both digests, what to give."""
    given = {record.INPUT: source, "lattice": lattice}
    return [
        f"the {what} does not match the one {file_name} was made from (its digest {given[what]}, the file's "
        f"{getattr(record, what)}): give the {what} it was converted with"
        for what in record.mismatches(source, lattice)
    ]


#: How a line names each input a file is made from.
_INPUTS = {"mesh": "a mesh", "part": "a CAD part"}


def made_from_lines(file_name: str, record: Record, given: str, source: str | None, lattice: str) -> list[str]:
    """What a file's ``record`` says against the inputs given: ``given`` the kind of
    input ("mesh" or "part"), ``source`` its digest (None: not known yet, the record's
    own stands in), ``lattice`` the lattice's. Made from the other kind: that line,
    then the lattice's if it does not match; else a line per input that does not
    match (:func:`mismatch_lines`); none where all match."""
    if record.INPUT != given:
        return [
            other_input_line(file_name, record),
            *mismatch_lines(file_name, record, getattr(record, record.INPUT), lattice),
        ]
    return mismatch_lines(file_name, record, getattr(record, given) if source is None else source, lattice)


def other_input_line(file_name: str, record: Record) -> str:
    """The line that says ``file_name`` was made from the other kind of input (a mesh
    where a CAD part is given, or the reverse) and what to give."""
    made = record.INPUT
    given = "part" if made == "mesh" else "mesh"
    return (
        f"{file_name} was made from {_INPUTS[made]}, not {_INPUTS[given]} (its header records the {made}'s digest "
        f"{getattr(record, made)}): give the {made} it was converted with"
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


def read_provenance(path: str | os.PathLike) -> Record | None:
    """The provenance a STEP file's header records (a mesh's :class:`Provenance` or a
    part's :class:`PartProvenance`), or None for a file without it
    (older-style) or a file whose header cannot be read as text (the STEP reader
    then says what is wrong with it)."""
    with Path(path).open("rb") as fh:
        text = fh.read(HEADER_BYTES).decode("latin-1")
    strings = header_descriptions(text)
    return None if strings is None else from_descriptions(strings)
