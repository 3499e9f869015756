"""One mesh file converted, as ``ffd2step convert MESH -o OUT.step`` does
(:func:`convert_file`): read the mesh, make the lattice, run the core and build the
B-rep (:func:`.api.convert`), write the STEP file, read it back and verify it, and
report, a named step each in the order they run.

The library never prints: notes and warnings go to a callback. The file and its
report are renamed into place together, or neither is.

Owns: :func:`convert_file`, :class:`MeshOutcome` and its
codes, the notes on a mesh's topology and unit, the report's strict JSON. Layer
``app``: may import every layer but ``cli``.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import ExitCode, InputError, VerificationError
from ..lines import Line, Setting
from ..settings import Settings, Unit
from .lattice_setup import make_lattice

#: At most this many open components are named one by one in the notes.
LISTED_OPEN_COMPONENTS = 5
#: A mesh's outcome in words, by its exit code.
STATUS = {
    ExitCode.OK: "ok",
    ExitCode.FAILED: "failed",
    ExitCode.BAD_INPUT: "bad input",
    ExitCode.INTERNAL: "internal error",
}

#: notify(kind, text): a note or warning about a mesh ("note" or "warning", one line).
Notify = Callable[[str, str], None]


def _quiet_progress(stage: str, fraction: float) -> None:
    """The default progress callback: says nothing."""


def _quiet_notify(kind: str, text: str) -> None:
    """The default notes callback: says nothing."""


@dataclass(frozen=True, kw_only=True)
class MeshOutcome:
    """What became of one mesh.

    code : 0 written and checked, 1 a check failed (the file kept as
        ``NAME.invalid.step`` where it was written), 2 bad input, 3 internal error
    output : the file written (the ``.invalid.step`` one on a failed check), or None
    error : the one-line reason when ``code`` is not 0
    report : the ``--report`` contents, None where the conversion did not get so far
    notes, warnings : what was said about the mesh (open components, non-manifold
        edges, units; crossing triangles, folds), one line each
    """

    mesh: str
    output: str | None
    code: int
    faces: int | None = None
    solids: int | None = None
    seconds: float = 0.0
    error: str | None = None
    report: dict | None = None
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def status(self) -> str:
        return STATUS[self.code]

    def as_dict(self) -> dict:
        """The JSON line of ``convert --json``."""
        return {
            "mesh": self.mesh,
            "output": self.output,
            "status": self.status,
            "faces": self.faces,
            "solids": self.solids,
            "seconds": round(self.seconds, 3),
            "error": self.error,
            "notes": list(self.notes),
            "warnings": list(self.warnings),
        }


def strict_json(data, indent: int | None = None) -> str:
    """JSON that any parser takes (RFC 8259 has no Infinity or NaN): a float that is
    not finite (an infinity where a measure means "none", such as the distance to a
    nearest fault where there is none) becomes null."""
    return json.dumps(_finite(data), indent=indent, allow_nan=False)


def _finite(data):
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    if hasattr(data, "dtype") and hasattr(data, "tolist"):  # numpy scalars and arrays
        return _finite(data.tolist())
    return data


#: A part whose bounding-box diagonal is outside this range in millimetres gets a
#: note that its unit may be wrong: 0.1 mm to 100 m.
PLAUSIBLE_SIZE_MM = (0.1, 1e5)


def unit_note(diagonal: float, unit: str) -> Line | None:
    """A note where a part of ``diagonal`` (in ``unit``) is implausibly small or large
    for that unit, suggesting the ``unit`` setting its numbers more likely mean."""
    u = Unit(unit)
    size_mm = diagonal * u.millimetres
    lo, hi = PLAUSIBLE_SIZE_MM
    if lo <= size_mm <= hi:
        return None
    others = [v for v in Unit if v is not u and lo <= diagonal * v.millimetres <= hi]
    if others:
        better = Line.joined(" or ", [Line(Setting("unit", v.value), f" ({diagonal:.3g} {v.value})") for v in others])
        hint = Line(f"if its numbers are not {u.value}, give ", better)
    else:
        hint = Line("check the mesh's scale")
    size = "small" if size_mm < lo else "large"
    return Line(f"the part is {diagonal:.3g} {u.value} across (its bounding box's diagonal), unusually {size}: ", hint)


def topology_notes(mesh) -> tuple[list[str], list[str]]:
    """What the mesh's open components and its edges of more than two polygons become:
    (notes on open components, notes on edges shared by bodies touching there and on
    edges where polygons stay unpaired, :func:`.shells.radial_pairs`)."""
    import numpy as np

    from ..geometry import polygons as pg

    edges = pg.directed_edges(mesh.indices, mesh.offsets)
    _, inverse, count = np.unique(pg.edge_keys(edges, len(mesh.vertices)), return_inverse=True, return_counts=True)
    uses = count[inverse.ravel()]  # per corner: how many polygons its edge has
    component = mesh.component[pg.polygon_of_corner(mesh.offsets)]
    boundary = np.bincount(component[uses == 1], minlength=mesh.closed.size)
    notes: list[str] = []
    open_components = np.nonzero(~mesh.closed)[0].tolist()
    for c in open_components[:LISTED_OPEN_COMPONENTS]:
        b = int(boundary[c])
        if b:
            why = f"{b} boundary edge{'s' if b != 1 else ''}"
        else:
            why = "no boundary edge, but not every edge joins two of its polygons in opposite directions"
        notes.append(f"component {c} is open: {why}, it becomes a shell, not a solid")
    rest = open_components[LISTED_OPEN_COMPONENTS:]
    if rest:
        notes.append(
            f"{len(rest)} more components are open ({int(boundary[rest].sum())} boundary edges): "
            "each becomes a shell, not a solid"
        )
    shared = []
    touching = mesh.report.touching_edges
    if touching:
        shared.append(
            f"{touching} edge{'s have' if touching != 1 else ' has'} more than two polygons, paired about "
            "the edge (bodies, or shells of one body, touching there): each stays a shell of its own"
        )
    loose = mesh.report.unpaired_edges
    if loose:
        shared.append(
            f"{loose} edge{'s are' if loose != 1 else ' is'} shared by more than two polygons (non-manifold): "
            "the components meeting there stay separate"
        )
    return notes, shared


def convert_file(
    mesh_path: str | os.PathLike,
    output: str | os.PathLike,
    settings: Settings,
    *,
    report_path: str | os.PathLike | None = None,
    progress: Callable[[str, float], None] = _quiet_progress,
    notify: Notify = _quiet_notify,
) -> MeshOutcome:
    """Convert one mesh file to ``output`` (and its report to ``report_path``, both
    or neither), as ``ffd2step convert`` does; a CAD part (STEP, IGES, BREP) goes to
    :func:`.cad_conversion.convert_part_file`. A failed check or ``require_solid``
    returns code 1 (the file kept as ``NAME.invalid.step``); bad input raises.
    The caller has checked the paths (:func:`.atomic.check_writable`)."""
    from ..checks.verify import invalid_path
    from ..io.atomic import OutputSet
    from .cad_conversion import convert_part_file, is_part

    if is_part(mesh_path):  # a CAD part: its own branch (docs/design.md, "CAD parts")
        return convert_part_file(mesh_path, output, settings, report_path=report_path, progress=progress, notify=notify)
    t0 = time.perf_counter()
    progress("reading mesh", 0.0)  # before the library's own first stage
    mesh, open_notes = _read_mesh(mesh_path, settings.unit)
    lattice = _lattice(mesh, settings)
    result = _convert(mesh, lattice, settings, Path(mesh_path).stem, progress)  # the core, then the B-rep
    notes, warnings = list(mesh.report.notes), _warnings(result, settings)
    for note in notes:  # once the input is known to convert: a refused input gets its error only
        notify("note", note)
    for warning in warnings:
        notify("warning", warning)
    out = Path(output)
    invalid = invalid_path(out)
    with OutputSet() as outputs:
        step, check, failure = _write_and_verify(result, out, outputs, settings, progress)
        stats = result.statistics()
        solid_each = bool(mesh.closed.all()) and not mesh.overlap.any() and stats["solids"] == mesh.solid_count
        if failure is None and settings.require_solid and not solid_each:
            failure = _not_solid(mesh, stats, open_notes, out)
        total = time.perf_counter() - t0
        stats["timings_s"]["total"] = total
        report = _report(result, stats, check, failure, step, warnings, solid_each, settings)
        written = _publish(outputs, step, out if failure is None else invalid, report, report_path, out)
    return outcome(mesh_path, written, failure, invalid, report, total, notes, warnings)


def outcome(
    source: str | os.PathLike,
    written: Path | None,
    failure: str | None,
    invalid: Path,
    report: dict,
    seconds: float,
    notes: Sequence[str],
    warnings: Sequence[str] = (),
) -> MeshOutcome:
    """A converted file's outcome (a mesh's or a CAD part's): code 1 with a failure,
    whose line then says where the file was kept (``invalid``) if it was written."""
    if failure is not None and written is not None:
        failure += f"; kept as {invalid}"
    return MeshOutcome(
        mesh=str(source),
        output=None if written is None else str(written),
        code=ExitCode.OK if failure is None else ExitCode.FAILED,
        faces=report["faces"],
        solids=report["solids"],
        seconds=seconds,
        error=failure,
        report=report,
        notes=tuple(notes),
        warnings=tuple(warnings),
    )


def _read_mesh(mesh_path: str | os.PathLike, unit: str):
    """The mesh, with the notes on its topology and size in its report (so that the
    report's notes hold them too); and the notes on its open components."""
    from ..mesh.clean import load

    mesh = load(mesh_path, unit=unit)
    open_notes, shared_notes = topology_notes(mesh)
    size_note = unit_note(mesh.diagonal, unit)
    mesh.report.notes.extend(open_notes + shared_notes + ([size_note] if size_note else []))
    return mesh, open_notes


def _lattice(mesh, settings: Settings):
    """The lattice the settings describe (:func:`.lattice_setup.make_lattice`)."""
    return make_lattice(mesh, settings)


def _convert(mesh, lattice, settings: Settings, stem: str, progress):
    """The core and the B-rep (:func:`.api.convert`)."""
    from . import api

    return api.convert(
        mesh,
        lattice,
        frames=settings.frames,
        patches=settings.patches,
        method=settings.method,
        levels=settings.levels,
        name=settings.name or stem,
        progress=progress,
    )


def _warnings(result, settings: Settings) -> list[str]:
    """What the conversion says about its result: self-intersections of the input or
    the output, folds let through."""
    warnings = []
    if result.input_self_intersections:
        warnings.append(
            f"the input mesh intersects itself ({result.input_self_intersections} pairs of "
            "triangles cross); so does the result, and CAD checks (FreeCAD's check(True)) will say so"
        )
    crossing = result.output_self_intersections
    if crossing and crossing > result.input_self_intersections:
        warnings.append(
            Line(
                f"the result intersects itself ({crossing} pairs of its flat triangles cross"
                + (f", {result.input_self_intersections} pairs in the input" if result.input_self_intersections else "")
                + "): ",
                Setting("method", f"{settings.method}"),
                " moves the vertices only, and CAD checks (FreeCAD's check(True)) will say so; ",
                Setting("method", "exact"),
                " follows the deformation",
            )
        )
    if result.folded and (settings.allow_folded or not settings.verify):
        warnings.append(
            f"the lattice folds the mesh over (Jacobian determinant down to "
            f"{result.fold_min_jacobian:.3g}); the result intersects itself"
        )
    return warnings


def _write_and_verify(result, out: Path, outputs, settings: Settings, progress):
    """Write the STEP file, read it back and verify it, inside a temporary directory
    beside ``out`` (the library names the file there): (the file written, the check
    report or None, the failure's line or None)."""
    from ..checks.verify import failure_text, invalid_path

    step = outputs.directory(out, ".tmp.step") / out.name
    try:
        check = result.write_step(
            step,
            schema=settings.schema,
            unit=settings.unit,
            verify=settings.verify,
            samples=settings.samples,
            allow_folded=settings.allow_folded,
            progress=progress,
        )
    except VerificationError as exc:
        return invalid_path(step), result.check, "verification failed: " + failure_text(out, exc.failures)
    return step, check, None


def _not_solid(mesh, stats: dict, open_notes: list[str], out: Path) -> Line:
    """The failure of ``require_solid``: why not every component is one closed solid."""
    overlapping = mesh.overlap.nonzero()[0].tolist()
    why = "; ".join(open_notes) or (
        f"components {', '.join(map(str, overlapping))} are bodies that overlap"
        if overlapping
        else f"{stats['solids']} solids for {mesh.solid_count} closed bodies"
    )
    return Line(Setting("require_solid"), f": {out}: not one closed solid per component ({why})")


def _report(result, stats: dict, check, failure, step: Path, warnings, solid_each: bool, settings) -> dict:
    """The ``--report`` contents."""
    step_bytes = step.stat().st_size if step.exists() else None
    return {
        **stats,
        "valid": None if check is None else check.valid,
        "max_deviation": None if check is None else check.max_deviation,
        "bbox_diagonal": result.core.image_diagonal,
        "step_bytes": step_bytes,
        "checks": None if check is None else check.as_dict(),
        "warnings": warnings,
        "verified": failure is None and check is not None,
        "solid_per_component": solid_each,
        "frames": settings.frames,
        "schema": settings.schema,
        "unit": settings.unit,
        "lattice": {
            "degree": list((result.user_lattice or result.lattice).degree),
            "points": list((result.user_lattice or result.lattice).counts),
            "folded": result.folded,
            "on_the_mesh": None if result.health is None else result.health.as_dict(),
        },
    }


def _publish(outputs, step: Path, target: Path, report: dict, report_path, out: Path) -> Path | None:
    """Rename the file (if one was written) to ``target`` and write the report, both
    at once: the file written, or None."""
    written = None
    if step.exists():
        written = target
        outputs.move(step, written)
    if report_path:
        try:
            outputs.file(report_path).write_text(strict_json(report, indent=1) + "\n")
        except OSError as exc:
            raise InputError(
                f"{report_path}: cannot write the report ({exc.strerror}); {out} is not written either"
            ) from None
    outputs.commit()
    return written
