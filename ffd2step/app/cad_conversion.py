"""One CAD part (STEP, IGES, BREP) converted, as ``ffd2step convert PART -o OUT.step``
does for a part (:func:`convert_part_file`, which :func:`.conversion.convert_file`
hands a part to), in named steps: read the part, make the lattice over its box (the
same :func:`.lattice_setup.make_lattice` as for a mesh), deform it exactly
(:func:`.cad.deform_part`), write the STEP file, read it back and check it, report
(docs/design.md, "CAD parts").

A face that a knot plane of the lattice crosses is split along it first
(:mod:`.occ_impl.knot_split`), each piece composed exactly; a face whose image would
be above Open CASCADE's degree is refused before the work, or, with the setting
``approximate``, fitted to it and named in the report, never silently. A new
lattice over a part without given control point counts is a Bézier one (as many
points as the degree plus one per axis: no face is split).

The file's header records what it was made from (:class:`.provenance.PartProvenance`:
the part's and the lattice's digests), which :func:`verify_part_file` compares
before the work, as for a mesh.

Owns: :func:`is_part`, :func:`convert_part`, :class:`PartConversion`,
:func:`convert_part_file`, :func:`verify_part_file`, :class:`PartVerification` and the
CAD report. Layer ``app``: may import every layer but ``cli``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from .. import __version__
from ..errors import DegreeError, GeometryError, InputError, VerificationError
from ..facts import ShapeFacts
from ..io.suffixes import CAD_SUFFIXES
from ..lines import Line, Setting
from ..settings import DEFAULTS, Method, Settings, Unit
from .lattice_setup import make_lattice

if TYPE_CHECKING:
    from ..checks.folds import PointsFold
    from ..geometry.lattice import Lattice
    from ..io.provenance import PartProvenance, Record
    from ..occ_impl.cad import CadCheck
    from .conversion import MeshOutcome

#: notify(kind, text) and progress(stage, fraction), as for a mesh (:mod:`.conversion`).
Notify = Callable[[str, str], None]
Progress = Callable[[str, float], None]


def _quiet(*_) -> None:
    """The default callbacks: say nothing."""


def is_part(path: str | os.PathLike) -> bool:
    """Whether a file is read as a CAD part (by its suffix: :data:`.suffixes.CAD_SUFFIXES`)."""
    return Path(path).suffix.lower() in CAD_SUFFIXES


@dataclass(frozen=True)
class PartBox:
    """A part as :func:`.lattice_setup.make_lattice` takes a mesh: ``bounds`` (2, 3),
    a box around its geometry (:func:`.cad.part_bounds`); its ``vertices`` (8, 3) the
    box's corners (a rotated lattice's box is then around them, so around the part)."""

    bounds: object

    @property
    def vertices(self):
        import numpy as np

        lo, hi = self.bounds
        return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])

    @property
    def indices(self):
        import numpy as np

        return np.arange(8)

    @property
    def diagonal(self) -> float:
        import numpy as np

        return float(np.linalg.norm(np.subtract(self.bounds[1], self.bounds[0])))


def part_lattice(shape, settings: Settings) -> Lattice:
    """The lattice the settings describe over a part (:func:`.lattice_setup.make_lattice`
    over its :class:`PartBox`); a new one without given point counts is a Bézier
    lattice (degree + 1 points per axis: no knot plane crosses the part)."""
    from ..occ_impl.cad import part_bounds

    if not (settings.lattice or settings.source) and "points" not in settings.shaped:
        settings = replace(settings, points=tuple(k + 1 for k in settings.degree))
    return make_lattice(PartBox(part_bounds(shape)), settings)


def part_file_lattice(path: str | os.PathLike, settings: Settings) -> Lattice:
    """:func:`part_lattice` over the part in a STEP, IGES or BREP file (read in
    ``settings.unit``): the lattice ``convert`` makes for it (``ffd2step lattice PART``)."""
    from ..occ_impl.cad import read_part

    return part_lattice(read_part(path, settings.unit), settings)


@dataclass(kw_only=True)
class PartConversion:
    """A deformed part: ``shape`` the input's B-rep, ``result`` the deformed one
    (:class:`.cad.CadResult`), ``lattice``, ``name`` the STEP product name (None: a
    STEP part's products keep the names in ``names``, :class:`.occ_impl.names.PartNames`),
    ``check`` the read-back check once written (:class:`.cad.CadCheck`),
    ``part_digest`` the part file's digest (:func:`.provenance.part_digest`; None for
    a part given as a shape: its file then records nothing)."""

    shape: object
    result: object
    lattice: object
    name: str | None
    names: object = None
    #: the input's colours (:class:`.occ_impl.styles.Colours`, a STEP part's), in its numbering
    colours: object = None
    approximate: float | None = None
    part_digest: str | None = None
    #: det J of the lattice over points sampled on the part's faces (:func:`.folds.fold_on_points`)
    fold: PointsFold | None = None
    allow_folded: bool = False
    timings: dict = field(default_factory=dict)
    check: object = None

    def statistics(self) -> dict:
        """Faces per surface type (``exact``: the faces written as exact images;
        ``fitted``: those fitted to ``approximate``; ``split``: the input's faces split
        along knot planes or their own arcs, ``pieces``: the faces they became;
        ``along_arcs`` those split along their arcs, a whole torus's), the degrees
        made, the pcurves, the split's new edges per curve type with their largest
        tolerance, the input's solids and faces given a colour (the result's images of
        them get it)."""
        r = self.result
        kinds = {
            k: {
                "exact": n - r.fitted_faces.get(k, 0),
                "split": r.split.get(k, [0, 0])[0],
                "pieces": r.split.get(k, [0, 0])[1],
                "fitted": r.fitted_faces.get(k, 0),
            }
            for k, n in sorted(r.faces.items())
        }
        degrees = {k: list(d) for k, d in sorted(r.degrees.items())}
        top = [max((d[0] for d in r.degrees.values()), default=0), max((d[1] for d in r.degrees.values()), default=0)]
        cut = r.knot_split
        return {
            "input": {"faces": sum(r.input_faces.values()) or sum(r.faces.values())},
            "split": {
                "faces": sum(n for n, _ in r.split.values()),
                "pieces": sum(m for _, m in r.split.values()),
                "section_edges": {}
                if cut is None
                else {k: {"count": n, "max_tolerance": t} for k, (n, t) in sorted(cut.section_edges.items())},
                "along_arcs": 0 if cut is None else cut.arc_split,
                "lowered": 0 if cut is None else cut.lowered,
                "smoothed": 0 if cut is None else len(cut.smoothed),
                "seconds": 0.0 if cut is None else cut.seconds,
            },
            "faces": sum(r.faces.values()),
            "faces_by_type": kinds,
            "degrees": degrees,
            "max_degree": top,
            "curve_degree": r.curve_degree,
            "pcurves": dict(sorted(r.pcurves.items())),
            "fit_error": r.fit_error,
            "fitted": list(r.fitted),
            "quadratic_arcs": r.quadratic_arcs,
            "approximation_error": r.approximation_error,
            "raised_tolerances": {"edges": r.raised.edges, "vertices": r.raised.vertices},
            "colours": {
                "solids": 0 if self.colours is None else len(self.colours.solids),
                "faces": 0 if self.colours is None else len(self.colours.faces),
            },
            "timings_s": dict(self.timings),
        }

    def provenance(self, unit: str = DEFAULTS.unit) -> PartProvenance | None:
        """What the file is made from, for its header (:mod:`.provenance`), written in
        ``unit``; None for a part given as a shape, not a file."""
        from ..io.provenance import PartProvenance, lattice_digest

        if self.part_digest is None:
            return None
        return PartProvenance(
            version=__version__,
            method=Method.EXACT.value,
            approximate=self.approximate,
            fitted=tuple(sorted(self.result.fitted_face_indices)) if self.result.fitted else (),
            fitted_edges=None if self.approximate is None else self.result.fitted_edges,
            part=self.part_digest,
            lattice=lattice_digest(self.lattice),
            unit=Unit(unit).value,
        )

    def write_step(
        self, path: str | os.PathLike, *, schema: str = DEFAULTS.schema, unit: str = DEFAULTS.unit, verify: bool = True
    ) -> CadCheck | None:
        """Write the STEP file beside ``path`` under a temporary name, read it back and
        check it (:func:`.cad.check_part`), then rename it to ``path``; a failed check
        keeps it as ``NAME.invalid.step`` and raises :class:`VerificationError`.
        Returns the check (None without ``verify``)."""
        from ..checks.verify import invalid_path
        from ..io.atomic import publish, temporary_beside

        path = Path(path)
        with temporary_beside(path, ".tmp.step") as tmp:
            failures = self._write(tmp, path.name, schema, unit, verify)
            if failures:
                bad = invalid_path(path)
                publish(tmp, bad)
                raise VerificationError(f"{path}: {'; '.join(failures)}; kept as {bad}", failures)
            publish(tmp, path)
        return self.check

    def _write(self, tmp: Path, file_name: str, schema, unit, verify: bool, progress: Progress = _quiet) -> list[str]:
        """Write to ``tmp`` and, with ``verify``, check it: the failures, one line each.
        ``progress`` hears "checking" (at :data:`CHECK_SHARE` of the whole command)."""
        from ..occ_impl.cad import check_part, write_part

        t0 = time.perf_counter()
        made_from = self.provenance(unit)
        descriptions = None if made_from is None else made_from.descriptions()
        write_part(
            self.result,
            tmp,
            self.name,
            schema=schema,
            unit=unit,
            file_name=file_name,
            names=self.names,
            colours=self.colours,
            descriptions=descriptions,
        )
        self.timings["step_write"] = time.perf_counter() - t0
        if not verify:
            return []
        progress("checking", CHECK_SHARE)
        t1 = time.perf_counter()
        fitted = (self.result.fitted_face_indices, self.approximate) if self.result.fitted else None
        self.check, _ = check_part(
            self.shape,
            tmp,
            self.lattice,
            fitted=fitted,
            quadratic_arcs=self.result.quadratic_arcs,
            fitted_edges=self.result.fitted_edges > 0,
        )
        self.timings["checks"] = time.perf_counter() - t1
        return part_failures(self.check, approximate=self.approximate, fold=self.fold, allow_folded=self.allow_folded)


def part_failures(
    check: CadCheck,
    tolerance: float | None = None,
    approximate: float | None = None,
    fold: PointsFold | None = None,
    allow_folded: bool = False,
) -> list[str]:
    """What the file read back fails of the checks rooted in the input (docs/design.md,
    "CAD parts"): valid, no more free edges (where no face was split: splitting splits
    free edges) nor free boundaries and as many solids as the input, sampled
    points on its faces and on its edges to ``tolerance`` of the diagonal (by default
    :data:`.tolerances.CAD_POINT_REL`), those on fitted faces and their edges to
    ``approximate``; and
    no fold of the lattice on the part (``fold``), unless ``allow_folded``."""
    from ..checks.verify import fold_failures
    from ..tolerances import CAD_POINT_REL

    rel = CAD_POINT_REL if tolerance is None else tolerance
    out = []
    if not check.valid:
        out.append("the shape read back is not valid (BRepCheck)")
    # faces split along knot planes split an open part's free edges too; a closed part has none
    split = check.file.faces != check.input.faces and check.input.free_edges > 0
    if check.file.free_edges > check.input.free_edges and not split:
        out.append(f"{check.file.free_edges} free edges, the input has {check.input.free_edges}")
    if check.file.free_boundaries > check.input.free_boundaries:
        out.append(f"{check.file.free_boundaries} free boundaries, the input has {check.input.free_boundaries}")
    if check.file.solids != check.input.solids:
        out.append(f"{check.file.solids} solids, the input has {check.input.solids}")
    if not math.isfinite(check.max_deviation):  # the locator found no face near a point
        bound = (
            f", at least {check.far_bound:.3g} off ({check.far_bound / check.diagonal:.3g} of the diagonal)"
            if check.far_bound > 0
            else ""
        )
        out.append(
            f"sampled points lie near none of the file's faces{bound}: a file made from another part or with another"
            " lattice?"
        )
    elif not check.max_deviation <= rel * check.diagonal:
        out.append(
            f"a sampled point is {check.max_deviation:.3g} off its face ({check.max_deviation / check.diagonal:.3g}"
            f" of the diagonal, more than {rel:g})"
        )
    if check.edge_points and not check.edge_deviation <= rel * check.diagonal:
        where = (
            "near none of the file's edges"
            if not math.isfinite(check.edge_deviation)
            else f"{check.edge_deviation:.3g} off the file's edges ({check.edge_deviation / check.diagonal:.3g} of the"
            f" diagonal, more than {rel:g})"
        )
        out.append(f"a point sampled on an edge of the part lies {where}")
    if check.fitted_points and not check.fitted_deviation <= (approximate or 0.0):
        out.append(
            f"a point sampled on a fitted face or edge is {check.fitted_deviation:.3g} off the file's, more than the "
            f"approximation's {approximate or 0.0:g}"
        )
    return out + fold_failures(fold, allow_folded, "part")


def convert_part(
    part,
    lattice=None,
    *,
    settings: Settings = DEFAULTS,
    name: str | None = None,
    progress: Progress = _quiet,
) -> PartConversion:
    """Deform a CAD part exactly (docs/design.md, "CAD parts").

    part : a STEP, IGES or BREP file (read in ``settings.unit``), or an Open CASCADE
        shape (``TopoDS_Shape``; a build123d or CadQuery object's ``wrapped``)
    lattice : the lattice; by default the one ``settings`` describe over the part's
        box (:func:`part_lattice`)
    Raises, before the work: :class:`.errors.KnotPlaneError` where a face crossed by
    a knot plane cannot be split along it, :class:`.errors.DegreeError` where a degree would be above 25
    (unless ``settings.approximate``), :class:`.errors.GeometryError` where the
    lattice takes a face's area away, :class:`.errors.InputError` where the part
    reaches outside the lattice's box or the approximation tolerance is not a
    positive length.
    """
    from ..io.provenance import part_digest
    from ..occ_impl.cad import deform_part, read_named_part

    if settings.method is not Method.EXACT:
        raise InputError(f"a CAD part is deformed exactly only (the method {settings.method.value} is for meshes)")
    if settings.approximate is not None and not (math.isfinite(settings.approximate) and settings.approximate > 0):
        raise InputError(f"the approximation tolerance must be a positive length, not {settings.approximate}")
    t0 = time.perf_counter()
    progress("reading the part", 0.0)
    if isinstance(part, (str, os.PathLike)):
        shape, names, colours = read_named_part(part, settings.unit)
        digest = part_digest(part)  # what the file's header records it was made from
        # a STEP part's products keep their names unless one is given
        name = name or settings.name or (None if names is not None else Path(part).stem)
    else:
        shape, names, colours, digest = getattr(part, "wrapped", part), None, None, None
        name = name or settings.name or "ffd2step"
    t1 = time.perf_counter()
    made_here = lattice is None and not (settings.lattice or settings.source)  # of the settings' degree
    if lattice is None:
        lattice = part_lattice(shape, settings)
    samples = part_samples(shape)
    fold = part_fold(shape, lattice, samples)
    _refuse_collapse(shape, lattice, samples)
    progress("exact deformation", DEFORM_SHARE)
    try:
        result = deform_part(shape, lattice, settings.approximate)
    except DegreeError as exc:
        if made_here or not isinstance(exc.args[0], Line):
            raise
        raise DegreeError(_of_a_given_lattice(exc.args[0])) from None
    timings = {"read": t1 - t0, "deform": result.seconds}
    return PartConversion(
        shape=shape,
        result=result,
        lattice=lattice,
        name=name,
        names=names,
        colours=colours,
        approximate=settings.approximate,
        part_digest=digest,
        fold=fold,
        allow_folded=settings.allow_folded,
        timings=timings,
    )


def _of_a_given_lattice(line: Line) -> Line:
    """A degree refusal for a lattice given whole (a file, or an object): the degree it
    suggests is the lattice's to be made with, not a setting of this conversion."""
    return Line(
        *(
            f"a lattice made with degree {p.value}" if isinstance(p, Setting) and p.name == "degree" else p
            for p in line.parts
        )
    )


#: Where each stage of a part's conversion starts, as a share of the whole (the
#: progress bar's estimate of the time left): SKR's CLI run spends 0.4 s reading,
#: 2 s on the lattice checks, 8.4 s deforming, 0.6 s writing and 7 s checking.
DEFORM_SHARE, WRITE_SHARE, CHECK_SHARE = 0.13, 0.6, 0.64

#: Points sampled on each face of a part for the fold check (:func:`part_fold`).
FOLD_POINTS_PER_FACE = 12


def part_samples(shape) -> tuple:
    """:data:`FOLD_POINTS_PER_FACE` points inside each face of the part, through its
    own surface (:func:`.cad.sample_faces`: points (n, 3), face index (n,), (u, v)
    (n, 2)): where :func:`part_fold` and the collapse check look."""
    from ..occ_impl.cad import sample_faces

    return sample_faces(shape, FOLD_POINTS_PER_FACE, seed=1)


def part_fold(shape, lattice: Lattice, samples: tuple | None = None) -> PointsFold:
    """det J of the lattice over the points of :func:`part_samples` (or ``samples``)
    on the faces of the part's solids and at their vertices: below 0 the lattice
    turns a solid inside out there, and its image intersects itself, which BRepCheck
    does not see. Loose faces and open shells bound no material, so no det J says
    they fold (their image's area element is what matters, and the exact
    composition carries it)."""
    import numpy as np

    from ..checks.folds import fold_on_points
    from ..occ_impl.cad import faces_in_solids, part_vertices, solids_of

    points, index, _ = part_samples(shape) if samples is None else samples
    held = faces_in_solids(shape)
    corners = [part_vertices(solid) for solid in solids_of(shape)]
    return fold_on_points(lattice, np.concatenate([points[held[index]], *corners]))


def _refuse_collapse(shape, lattice: Lattice, samples: tuple) -> None:
    """A :class:`.errors.GeometryError` naming the face where the lattice takes the
    area away (a taper to 0, coincident control points): no B-rep face can carry an
    image without area (docs/design.md, "Folds and collapses"). Checked at the
    points of :func:`part_samples` on every face."""
    from ..checks.folds import collapse_on_points
    from ..occ_impl.cad import face_tangents

    points, index, uv = samples
    collapse = collapse_on_points(lattice, points, face_tangents(shape, index, uv))
    if collapse.collapsed:
        x, y, z = collapse.collapse_point.tolist()
        raise GeometryError(
            f"the lattice collapses face {int(index[collapse.collapse_index]) + 1} near ({x:.6g}, {y:.6g}, {z:.6g}): "
            f"its image has no area there (its area element {collapse.min_stretch:.1e} of the median one); move "
            "the control points apart"
        )


def convert_part_file(
    part_path: str | os.PathLike,
    output: str | os.PathLike,
    settings: Settings,
    *,
    report_path: str | os.PathLike | None = None,
    progress: Progress = _quiet,
    notify: Notify = _quiet,
) -> MeshOutcome:
    """Convert one CAD part file to ``output`` (and its report to ``report_path``, both
    or neither), as ``ffd2step convert`` does: a :class:`.conversion.MeshOutcome`,
    code 1 where a check failed (the file kept as ``NAME.invalid.step``); bad input
    (a face that cannot be split along a knot plane, a degree above 25) raises
    before the work."""
    from ..checks.verify import invalid_path
    from ..io.atomic import OutputSet
    from .conversion import _publish, outcome, unit_note

    t0 = time.perf_counter()
    conversion = convert_part(part_path, settings=settings, progress=progress)
    notes = []
    solid_count, shell_count = _solids_and_shells(conversion.shape)
    if solid_count == 0:
        notes.append(
            f"the part holds no solid ({shell_count} shell(s)): its faces and edges are deformed and written as they"
            " are, no solid made of them"
        )
    if conversion.result.quadratic_arcs:
        notes.append(
            "arcs and angles are written as quadratic arcs, joined C0 (FreeCAD's check(True) flags such joins), "
            "because their C1 form would be above Open CASCADE's degree 25 under this lattice"
        )
    fold = conversion.fold
    if fold is not None and fold.folded and (settings.allow_folded or not settings.verify):
        notes.append(
            f"the lattice folds the part over (Jacobian determinant down to {fold.min_jacobian:.3g}); the result "
            "intersects itself"
        )
    # a STEP or IGES file declares its unit (read into the one asked for); a BREP file has none
    note = unit_note(PartBox(_bounds(conversion.shape)).diagonal, settings.unit) if _unitless(part_path) else None
    if note:
        notes.append(note)
    for n in notes:
        notify("note", n)
    out = Path(output)
    with OutputSet() as outputs:
        step = outputs.directory(out, ".tmp.step") / out.name
        progress("writing STEP", WRITE_SHARE)
        failures = conversion._write(step, out.name, settings.schema, settings.unit, settings.verify, progress)
        failure = f"verification failed: {out}: {'; '.join(failures)}" if failures else None
        total = time.perf_counter() - t0
        conversion.timings["total"] = total
        report = part_report(conversion, settings, step, failure, notes)
        written = _publish(outputs, step, out if failure is None else invalid_path(out), report, report_path, out)
    return outcome(part_path, written, failure, invalid_path(out), report, total, notes)


def _unitless(path: str | os.PathLike) -> bool:
    """Whether a part's file carries no unit (BREP): its numbers are taken as the unit asked for."""
    return Path(path).suffix.lower() in (".brep", ".brp")


def _solids_and_shells(shape) -> tuple[int, int]:
    from ..occ_impl.cad import solids_and_shells

    return solids_and_shells(shape)


def _bounds(shape):
    from ..occ_impl.cad import part_bounds

    return part_bounds(shape)


def part_report(conversion: PartConversion, settings: Settings, step: Path, failure, notes) -> dict:
    """The ``--report`` contents of a part: :meth:`PartConversion.statistics`, the
    check, the lattice, what the file's header records it was made from
    (``provenance``: :meth:`PartConversion.provenance`, None for a part given as a shape)."""
    from ..occ_impl.cad import solids_and_shells

    check = conversion.check
    lattice = conversion.lattice
    made_from = conversion.provenance(settings.unit)
    solids, shells = solids_and_shells(conversion.result.shape)
    return {
        **conversion.statistics(),
        "solids": solids,
        "shells": shells,
        "input_solids": None if check is None else check.input.solids,
        "valid": None if check is None else check.valid,
        "max_deviation": None if check is None else check.max_deviation,
        "bbox_diagonal": None if check is None else check.diagonal,
        "step_bytes": step.stat().st_size if step.exists() else None,
        "checks": None if check is None else _check_dict(check),
        "verified": failure is None and check is not None,
        "notes": list(notes),
        "schema": settings.schema,
        "unit": settings.unit,
        "lattice": {"degree": list(lattice.degree), "points": list(lattice.counts)},
        "approximate": conversion.approximate,
        "fitted_deviation": None if check is None or not check.fitted_points else check.fitted_deviation,
        "provenance": None if made_from is None else made_from.as_dict(),
    }


def _check_dict(check) -> dict:
    from dataclasses import asdict

    return {k: v for k, v in asdict(check).items() if v is not None}


@dataclass(frozen=True, kw_only=True)
class PartVerification:
    """What :func:`verify_part_file` finds: ``check`` the file against the part
    (:class:`.cad.CadCheck`), ``failures`` one line each, ``unit`` the unit the file was
    read in, ``provenance`` what its header records it was made from (None for a file
    that does not say), ``notes`` what was not checked, and why."""

    check: CadCheck
    failures: list[str]
    unit: str
    provenance: PartProvenance | None = None
    notes: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        return not self.failures

    def as_dict(self) -> dict:
        """The ``--report`` contents (the check's fields, then the outcome)."""
        from dataclasses import asdict

        return {
            **asdict(self.check),
            "passed": self.passed,
            "failures": list(self.failures),
            "unit": self.unit,
            "provenance": None if self.provenance is None else self.provenance.as_dict(),
            "notes": list(self.notes),
        }


def verify_part_file(
    step: str | os.PathLike,
    part: str | os.PathLike,
    lattice: Lattice,
    *,
    unit: str | None = None,
    tolerance: float | None = None,
    allow_folded: bool = False,
) -> PartVerification:
    """Check an existing STEP file against the exact deformation of a CAD part by a
    lattice (what ``ffd2step verify`` does for a part): the file read in ``unit`` (by
    default the one it declares), the part in the same unit, the checks of
    :func:`part_failures`.

    The file's header says what it was made from (:mod:`.provenance`), read first as
    text: a part or a lattice other than the one it records, or a file made from a
    mesh, raises :class:`VerificationError` saying which, before either is read by Open
    CASCADE. A file that does not say (older-style, or made from a part given as a
    shape) is checked by its geometry all the same, with a note. The faces the header
    records as fitted to an approximation tolerance are held to it, the others to the
    exact bound."""
    from ..io.provenance import lattice_digest, made_from_lines, part_digest, read_provenance
    from ..occ_impl.cad import check_part, read_part
    from ..occ_impl.step import read_step_as

    step = Path(step)
    made_from = read_provenance(step) if step.is_file() else None
    notes = []
    if made_from is None:
        notes.append(
            f"{step.name} does not say what it was made from (an older-style file, or one made from a shape): "
            "checked by its geometry alone"
        )
    else:  # a part that is no file: read_part says what is wrong with it
        source = part_digest(part) if Path(part).is_file() else None
        lines = made_from_lines(step.name, made_from, "part", source, lattice_digest(lattice))
        if lines:
            raise VerificationError(f"{step}: {'; '.join(lines)}", lines)
    fitted, fitted_edges = None, False
    if made_from is not None and made_from.approximate is not None:
        # edges fitted, or a file that does not say how many: every edge held to the tolerance
        fitted_edges = made_from.fitted_edges is None or made_from.fitted_edges > 0
        if made_from.fitted or fitted_edges:
            fitted = (set(made_from.fitted), made_from.approximate)
    back, read_unit = read_step_as(step, unit)
    shape = read_part(part, read_unit)
    check, _ = check_part(shape, step, lattice, back=back, fitted=fitted, fitted_edges=fitted_edges)
    approximate = None if fitted is None else fitted[1]
    fold = part_fold(shape, lattice)
    return PartVerification(
        check=check,
        failures=part_failures(check, tolerance, approximate, fold=fold, allow_folded=allow_folded),
        unit=read_unit.value,
        provenance=made_from,
        notes=tuple(notes),
    )


@dataclass(frozen=True, kw_only=True)
class FileFacts:
    """What ``ffd2step info`` says of a CAD file: its shape's facts, the unit its
    lengths are in, and where that unit came from ("declared", "asked", "IGES default",
    "none": a BREP file's numbers as they are); a STEP file's product names (depth
    first), its coloured solids and faces, and what its header records it was made
    from (None where it does not say; all three None for IGES and BREP files, whose
    names and colours are not read)."""

    facts: ShapeFacts
    unit: str
    unit_source: str
    products: tuple[str, ...] | None = None
    coloured: tuple[int, int] | None = None
    made_from: Record | None = None

    def as_dict(self) -> dict:
        """``info --json``: the shape's facts, then the file's."""
        return {
            **self.facts.as_dict(),
            "unit": self.unit,
            "products": None if self.products is None else list(self.products),
            "colours": None if self.coloured is None else {"solids": self.coloured[0], "faces": self.coloured[1]},
            "made_from": None if self.made_from is None else self.made_from.as_dict(),
        }


def file_facts(
    path: str | os.PathLike, unit: str | None = None, progress: Callable[[str, float], None] = _quiet
) -> FileFacts:
    """Counts, validity, measures and degrees of a STEP, IGES or BREP file, in ``unit``
    (default: the unit a STEP file declares; IGES files in millimetres; a BREP file's
    numbers as they are); a STEP file's products, colours and header record too
    (:class:`FileFacts`). A mesh is refused with a line saying so. ``progress(stage,
    fraction)`` hears "reading the file" (within it, for STEP) and "checking"."""
    from ..io.provenance import read_provenance
    from ..io.suffixes import MESH_SUFFIXES
    from ..occ_impl.cad import read_named_step_file, read_part

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in MESH_SUFFIXES:
        raise InputError(f"{path}: a mesh; info describes CAD files (STEP, IGES, BREP), such as a converted one")
    progress("reading the file", 0.0)
    if suffix in CAD_SUFFIXES and suffix not in (".step", ".stp"):
        shape = read_part(path, unit)
        read_unit, source = Unit(unit or Unit.MM), "asked" if unit else ("none" if _unitless(path) else "IGES default")
        return FileFacts(facts=_checked(shape, progress), unit=read_unit.value, unit_source=source)
    # any other suffix: read as STEP
    shape, names, colours, read_unit = read_named_step_file(
        path, unit, lambda share: progress("reading the file", share / 2)
    )
    return FileFacts(
        facts=_checked(shape, progress),
        unit=read_unit.value,
        unit_source="asked" if unit else "declared",
        products=tuple(names.names()),
        coloured=(len(colours.solids), len(colours.faces)),
        made_from=read_provenance(path),
    )


def _checked(shape, progress: Callable[[str, float], None]) -> ShapeFacts:
    from ..occ_impl import facts

    progress("checking", 1 / 2)
    return facts(shape)
