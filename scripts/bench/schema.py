"""The rows of docs/benchmarks.json, written down: one dataclass per section's row.

``docs/benchmarks.json`` is an object: the run's :class:`Header` fields, and one list
of rows per section name (``core``, ``conversion``, ...; see ``bench.registry``).
A row is read with :meth:`Row.from_json` and written with :meth:`Row.to_json`, under
each field's name (or the JSON key in its metadata, where the key is no identifier).

Older JSON: a field with a default is one that older files may lack (the comment
says since when it is recorded); reading fills in the default, so ``--render`` works
on every JSON the benchmarks wrote. Fields no longer written are ignored on reading.
Nested rows (a conversion's stage times, the methods' per-method results) are rows too.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import cache
from types import UnionType
from typing import Any, Self, get_args, get_type_hints

#: The stages of a conversion, in order (``Conversion.timings``).
STAGES = ("core", "brep", "step_write", "reload", "checks")


def key(name: str) -> Any:
    """A required field stored under the JSON key ``name``."""
    return field(metadata={"key": name})


def optional() -> Any:
    """A field that is None (and left out of the JSON) where it does not apply."""
    return field(default=None, metadata={"omit_none": True})


@cache
def _nested(cls: type) -> dict[str, type[Row]]:
    """The fields of ``cls`` whose type is a row (or a row or None)."""
    out = {}
    for name, hint in get_type_hints(cls).items():
        for t in get_args(hint) if isinstance(hint, UnionType) else (hint,):
            if isinstance(t, type) and issubclass(t, Row):
                out[name] = t
    return out


class Row:
    """Base of the rows: JSON in and out."""

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Self:
        """The row of a JSON object; absent keys take the field's default (older JSON)."""
        nested = _nested(cls)
        kw = {}
        for f in fields(cls):  # type: ignore[arg-type]
            k = f.metadata.get("key", f.name)
            if k in data:
                v = data[k]
                kw[f.name] = nested[f.name].from_json(v) if f.name in nested and v is not None else v
        try:
            return cls(**kw)
        except TypeError as exc:
            raise ValueError(f"a {cls.__name__} row lacks a field every benchmark JSON has: {exc}") from None

    def to_json(self) -> dict[str, Any]:
        """The JSON object of the row, keys in field order."""
        out = {}
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if v is None and f.metadata.get("omit_none"):
                continue
            out[f.metadata.get("key", f.name)] = v.to_json() if isinstance(v, Row) else v
        return out


row = dataclass(frozen=True, kw_only=True)


@row
class Header(Row):
    """The run that wrote the file: the most recent one (``measured`` dates each section)."""

    quick: bool = False
    repeat: int = 0
    machine: str = "an unrecorded machine"
    date: str = "an unrecorded date"
    #: section name -> date of its measurement (and notes); in the JSON since 724dc5f
    measured: dict[str, str] = field(default_factory=dict)


@row
class StageTimes(Row):
    """Milliseconds per output face of each stage of a conversion, and of all of it."""

    core: float
    brep: float
    step_write: float
    reload: float
    checks: float
    total: float

    def cells(self) -> list[str]:
        """The table cells, stages in order then the total."""
        return [f"{getattr(self, k):.3f}" for k in (*STAGES, "total")]


@row
class CoreRow(Row):
    """Core throughput on one mesh: the paper's per-box mode (times: medians, seconds),
    and the region mode's core on the same lattice."""

    mesh: str
    polygons: int
    sub_polygons: int
    patches: int
    core_s: float
    cutting_s: float
    grouping_s: float
    interpolation_s: float
    sub_polygons_per_s: float
    #: the region mode beside the per-box one; in the JSON since 724dc5f
    region_core_s: float = math.nan
    region_faces: int | None = None


@row
class ConversionRow(Row):
    """The cost per face of one conversion against Open CASCADE's own write + read."""

    mesh: str
    triangles: int
    faces: int
    ms_per_face: StageTimes
    occ_write_read_ms_per_face: float
    ratio_total_to_occ: float
    step_bytes: int
    max_deviation_rel: float


@row
class LargeRow(Row):
    """One large mesh end to end through the command line, in its own process."""

    mesh: str
    triangles: int
    faces: int
    rc: int
    wall_s: float
    ms_per_face: float
    peak_rss_mb: float
    step_mb: float
    verified: bool


@row
class PartRow(Row):
    """One real part through ``ffd2step convert`` under one lattice (since 2026-12-20)."""

    part: str
    lattice: str
    triangles: int
    rc: int
    #: what the mesh holds, counted apart from ffd2step (bench/truth.py)
    outer: int
    voids: int
    open_bodies: int
    #: read back from the file with Open CASCADE
    solids: int | None
    file_voids: int | None
    shells: int | None
    volume_rel: float | None
    faces: int | None
    step_mb: float
    seconds: float | None
    peak_rss_mb: float | None
    notes: int
    freecad_check: str | None = None
    error: str | None = None


@row
class CadRow(Row):
    """One STEP part (``path`` "STEP") or its STL export (``path`` "STL") through
    ``ffd2step convert`` under the CAD section's lattice (since 2026-12-21). Counts per
    surface type are read from the files by the benchmark (bench/cad.py)."""

    part: str
    path: str
    rc: int | None
    seconds: float | None
    peak_rss_mb: float | None
    #: the input's faces by type (an STL: its triangles), and the file's read back
    faces_in: dict[str, int]
    input_solids: int
    faces_out: dict[str, int] | None = None
    #: the input faces whose image is exact (read back), by the input face's type
    exact: dict[str, int] | None = optional()
    split: int | None = optional()
    fitted: int = 0
    #: the converter's report: per type {"exact", "split", "fitted"}
    reported: dict | None = optional()
    reported_deviation_rel: float | None = optional()
    max_degree: list[int] | None = None
    step_mb: float | None = None
    deviation_rel: float | None = None
    valid: bool | None = None
    closed: bool | None = None
    solids: int | None = None
    freecad_valid: bool | None = None
    freecad_solids: int | None = None
    freecad_check: str | None = None
    #: check(True)'s fault lines counted ("Error in Edge: BOPAlgo GeomAbs_C0" -> n), of
    #: the file and of the input part itself
    freecad_check_kinds: dict[str, int] | None = optional()
    input_check: str | None = optional()
    input_check_kinds: dict[str, int] | None = optional()
    #: an STL: its file stem, its triangles, the median distance of the part's points
    #: from it once placed, over the diagonal
    source: str | None = optional()
    triangles: int | None = optional()
    placed_rel: float | None = optional()
    #: how far (over the diagonal) its vertices outside the lattice's box were moved onto it
    clamped_rel: float | None = optional()
    error: str | None = None


@row
class FreeCADRow(Row):
    """FreeCAD's ``Part.read`` of one converted file."""

    mesh: str
    faces: int
    read_s: float
    ms_per_face: float
    valid: bool
    solids: int
    #: ``check(True)`` (BOPAlgo): "ok" or FreeCAD's message, and its seconds
    check: str | None = None
    check_s: float | None = None
    #: FreeCAD's volume against ffd2step's read-back check, relative
    volume_rel: float | None = None
    #: pairs of the input mesh's triangles that cross (ffd2step's input check)
    input_crossings: int | None = None


@row
class MeasureRow(Row):
    """Area and volume of one file as consumers measure them: ``[area, volume]`` each;
    FreeCAD's are None where it is absent."""

    mesh: str
    deformation: str
    faces: int
    folded: bool
    exact: list[float]
    occt: list[float]
    freecad: list[float | None]
    #: the largest relative error of any consumer's area or volume
    worst_rel: float


@row
class ConvertRow(Row):
    """One verified conversion (``bench.common.convert_case``): counts, size, time per
    face by stage, and the deviation from the exact deformation."""

    faces: int
    sub_polygons: int
    patches: int
    control_points: int
    edges: int
    step_bytes: int
    ms_per_face: StageTimes
    total_s: float
    deviation_rel: float


@row
class PatchModeRow(ConvertRow):
    """A conversion in one patch mode."""

    planar_regions: int
    #: None where FreeCAD is absent or printed no result
    freecad_read_s: float | None = None


@row
class PatchRow(Row):
    """One mesh and lattice through both patch modes."""

    mesh: str
    points: list[int]
    triangles: int
    region: PatchModeRow
    box: PatchModeRow
    face_ratio: float
    bytes_ratio: float


@row
class UniformRow(Row):
    """The uniform-subdivision baseline: converted at level 1 where the mesh is small
    (then the conversion's fields are set; else None and ``step_bytes`` None), its
    deviation measured at each level, and the level and size it would need to match the
    exact method's deviation, or 1e-7 of the diagonal, extrapolated."""

    faces: int
    sub_polygons: int | None = optional()
    patches: int | None = optional()
    control_points: int | None = optional()
    edges: int | None = optional()
    step_bytes: int | None = None
    ms_per_face: StageTimes | None = optional()
    total_s: float | None = optional()
    deviation_rel: float
    #: level (as a string: a JSON key) -> deviation relative to the diagonal
    deviation_by_level: dict[str, float]
    rate_per_level: float
    levels_to_match_exact: float
    bytes_to_match_exact: float
    levels_to_1e7: float = key("levels_to_1e-7")
    bytes_to_1e7: float = key("bytes_to_1e-7")


@row
class MethodRow(Row):
    """One mesh on one Table 2 lattice: the exact method, vertex FFD and uniform
    subdivision, and the per-box counts with skew and with the paper's frames."""

    mesh: str
    degree: list[int]
    points: list[int]
    triangles: int
    exact: ConvertRow
    box_sub_polygons: int
    box_patches: int
    cp_skew: int
    cp_paper: int
    vertex: ConvertRow
    uniform: UniformRow
    uniform_size_ratio: float
    uniform_size_ratio_1e7: float = key("uniform_size_ratio_1e-7")
    #: the share of planar regions whose normal is general (not axis-parallel);
    #: in the JSON since aed1302; None before (the row then counts as not curved)
    general_plane_share: float | None = None
