"""The library API: mesh and lattice in, an exact B-rep and a checked STEP file out.

>>> from ffd2step import convert
>>> result = convert("part.stl", degree=(2, 2, 2), points=(4, 4, 4))   # doctest: +SKIP
>>> report = result.write_step("part.step")                            # doctest: +SKIP
>>> solid = result.to_build123d()                                      # doctest: +SKIP

The library never prints; progress goes to an optional callback.

Owns: :func:`convert`, :func:`verify_file`, :class:`Conversion`, the stage weights of
progress. Layer ``app``: may import every layer but ``cli``.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .. import __version__
from .. import tolerances as tol
from ..checks import measure, sampling
from ..checks.folds import ImageHealth, image_health
from ..checks.verify import CheckReport, check_shape, failure_text, input_facts, invalid_path
from ..core import pipeline
from ..core.baselines import vertex_deform
from ..core.local import OverMesh, clamp_to_box, lattice_over, run_tolerances
from ..core.result import CoreResult
from ..errors import GeometryError, InputError, VerificationError
from ..geometry.intersections import self_intersections
from ..geometry.lattice import Lattice, identity_lattice
from ..io.atomic import atomic_write, publish, temporary_beside
from ..io.provenance import (
    PartProvenance,
    Provenance,
    Record,
    lattice_digest,
    made_from_lines,
    mesh_digest,
    read_provenance,
)
from ..mesh.clean import load
from ..mesh.polygon_mesh import PolygonMesh
from ..settings import DEFAULTS, SIDE_CHECKS_FROM, FrameKind, Method, PatchMode, Unit
from ..sizes import check_conversion
from ..step import text as step_text
from ..step.topology import part_counts
from .workers import SideJob, SideJobError

#: progress(stage, fraction): called as each stage starts, and again within a stage
#: as parts of it end (the STEP text's geometry, each Open CASCADE step of reading
#: STEP), with the share (0 to 1) of the whole job done by then (:func:`fraction_at`:
#: the stages weighted by :data:`STAGE_WEIGHTS`).
Progress = Callable[[str, float], None]

#: The stages of a conversion and its STEP write, in order. No stage builds the
#: B-rep: the file is written from the core's arrays, and the B-rep is built when
#: first asked for (docs/design.md, "The STEP writer"; with verification, by the
#: checks' comparison with the shape in memory).
STAGES = (
    "reading mesh",
    "checking the input",
    "exact deformation",
    "writing STEP",
    "reading back",
    "checking",
)


#: Each stage's typical share of a conversion's time: ms per output face, the
#: median over cow, fandisk and rocker-arm in ``docs/benchmarks.md`` ("Conversion
#: cost per face"; reading the mesh and its check: the rest of the total), and for
#: the STEP text a quarter of what Open CASCADE's B-rep and writer took (0.50: ``python
#: scripts/step_writer_cost.py``), the B-rep's building now among the checks. Only
#: the ratios matter: they make the progress percentage and its estimate of the
#: time left track the clock.
STAGE_WEIGHTS = {
    "reading mesh": 0.02,
    "checking the input": 0.02,
    "exact deformation": 0.03,
    "writing STEP": 0.12,
    "reading back": 1.01,
    "checking": 0.38,
}


def fraction_at(stage: str, within: float = 0.0) -> float:
    """The share of the whole job done once ``within`` (0 to 1) of ``stage`` is."""
    before = sum(STAGE_WEIGHTS[s] for s in STAGES[: STAGES.index(stage)])
    return (before + within * STAGE_WEIGHTS[stage]) / sum(STAGE_WEIGHTS.values())


def _stage(progress: Progress, stage: str, within: float = 0.0) -> None:
    progress(stage, fraction_at(stage, within))


def _within(progress: Progress, stage: str) -> Callable[[float], None]:
    """The callback for the share done within ``stage`` (:mod:`.occ_impl.step`)."""
    return lambda share: _stage(progress, stage, share)


def _quiet(stage: str, fraction: float) -> None:
    """The default progress callback: says nothing."""


@dataclass
class Conversion:
    """An exact conversion: the core's patches and edges, and the B-rep built from them
    when first asked for (:attr:`built`, :attr:`shape`): its STEP file is written from
    the core's arrays (docs/design.md, "The STEP writer"), so a conversion that is
    only written needs no Open CASCADE."""

    core: CoreResult
    name: str
    timings: dict = field(default_factory=dict)
    #: det J and the area element of the lattice on the mesh (:mod:`.folds`)
    health: ImageHealth | None = None
    #: pairs of input triangles that cross each other (the result then does too)
    input_self_intersections: int = 0
    #: the report of the last read-back check (:meth:`write_step` with verify)
    check: CheckReport | None = None
    #: {box face: r} for each face of the lattice's box the mesh crosses: C^r there
    continuity: dict = field(default_factory=dict)
    #: the lattice as the user gave it (``core.lattice`` is extended over the whole
    #: mesh where it reaches outside the box)
    user_lattice: Lattice | None = None
    #: the baselines: pairs of the result's flat triangles that cross each other
    #: (None for the exact method, whose image crosses itself only where the input
    #: does or the lattice folds it)
    output_self_intersections: int | None = None
    #: the uniform baseline's subdivisions (0 for the other methods)
    levels: int = 0
    _area_volume: tuple[float, float] | None = field(default=None, repr=False)
    _built: object | None = field(default=None, repr=False)  # occ_impl.BuiltShape

    @property
    def built(self):
        """The Open CASCADE B-rep (:class:`~ffd2step.occ_impl.BuiltShape`), built on
        first access; its time is ``timings["brep"]`` (0 until then)."""
        if self._built is None:
            from ..occ_impl import build

            t0 = time.perf_counter()
            self._built = build(self.core)
            self.timings["brep"] = time.perf_counter() - t0
        return self._built

    @property
    def shape(self):
        """The OCCT shape (TopoDS_Solid, TopoDS_Shell or TopoDS_Compound), built on first access."""
        return self.built.shape

    @property
    def mesh(self) -> PolygonMesh:
        return self.core.mesh

    @property
    def lattice(self) -> Lattice:
        return self.core.lattice

    @property
    def folded(self) -> bool:
        """True when the lattice folds the mesh over (det J < 0 at a point of it):
        the result then intersects itself."""
        return self.health is not None and self.health.folded

    @property
    def fold_min_jacobian(self) -> float:
        return 1.0 if self.health is None else self.health.min_jacobian

    def statistics(self) -> dict:
        st = self.core.statistics()
        st["shells"], st["solids"], _ = part_counts(self.core)
        st["timings_s"] = dict(self.timings)
        st["mesh_repairs"] = {k: v for k, v in asdict(self.mesh.report).items() if k != "notes"}
        st["notes"] = list(self.mesh.report.notes)
        st["input_self_intersections"] = self.input_self_intersections
        st["output_self_intersections"] = self.output_self_intersections
        if self.continuity:
            st["box_faces_crossed"] = {face: f"C^{r}" for face, r in self.continuity.items()}
        return st

    def deviation(self, samples: int = DEFAULTS.samples, seed: int = 0) -> float:
        """The largest distance, over points sampled on the mesh, between this
        result's image of a point and the lattice evaluated there directly (the one
        procedure behind every method's deviation in the benchmarks)."""
        smp = sampling.sample_mesh(self.core, samples, seed=seed)
        return float(sampling.patch_deviation(self.core, smp).max())

    def area_volume(self) -> tuple[float, float]:
        """(area, volume) of the B-rep by Open CASCADE's default integration, as
        FreeCAD, CadQuery and build123d measure it (see :mod:`.measure` for why that
        is approximate on B-spline faces with interior knots)."""
        from ..occ_impl.inspection import area_volume

        if self._area_volume is None:
            self._area_volume = area_volume(self.shape)
        return self._area_volume

    def exact_area_volume(self) -> tuple[float, float]:
        """(area, volume) of the exact deformation, integrated from the lattice
        directly (:func:`measure.area_volume`)."""
        return measure.area_volume(self.mesh, self.lattice)

    def provenance(self, unit: str = DEFAULTS.unit) -> Provenance | None:
        """What the file is made from, for its header (:mod:`.provenance`), written in
        ``unit``; None for a mesh that does not hold its arrays as read."""
        raw = self.mesh.raw
        if raw is None:
            return None
        method = Method(self.core.method)
        return Provenance(
            version=__version__,
            method=method.value,
            levels=self.levels if method is Method.UNIFORM else None,
            patches=str(self.core.patches),
            frames="none" if self.core.frames is None else str(self.core.frames),
            mesh=mesh_digest(raw.vertices, raw.indices, raw.offsets),
            lattice=lattice_digest(self.user_lattice or self.lattice),
            unit=Unit(unit).value,
        )

    def to_build123d(self):
        from ..occ_impl import to_build123d

        return to_build123d(self.shape)

    def to_cadquery(self):
        from ..occ_impl import to_cadquery

        return to_cadquery(self.shape)

    def write_step(
        self,
        path: str | os.PathLike,
        *,
        name: str | None = None,
        schema: str = DEFAULTS.schema,
        unit: str = DEFAULTS.unit,
        verify: bool = DEFAULTS.verify,
        samples: int = DEFAULTS.samples,
        allow_folded: bool = DEFAULTS.allow_folded,
        progress: Progress = _quiet,
    ) -> CheckReport | None:
        """Write the STEP file (from the core's arrays: :mod:`ffd2step.step.text`);
        with ``verify`` read it back through Open CASCADE and check it first.

        The file is written under a temporary name beside ``path`` and renamed
        only when complete (and verified): ``path`` is never left partial. A
        failed check (a fold counts as one unless ``allow_folded``) keeps the file
        as ``NAME.invalid.step`` and raises :class:`VerificationError`. Returns the
        check report (None without verify). From :data:`SIDE_CHECKS_FROM` polygons the
        input's side of the checks runs in a second process meanwhile.
        """
        path = Path(path)
        made_from = self.provenance(unit)
        side_job = _input_side(self.mesh, self.lattice, self.core.method) if verify else nullcontext()
        with temporary_beside(path, ".tmp.step") as tmp, side_job as side:
            t0 = time.perf_counter()
            _stage(progress, "writing STEP")
            step_text.write_step(
                self.core,
                tmp,
                name or self.name,
                schema,
                unit,
                file_name=path.name,
                descriptions=None if made_from is None else made_from.descriptions(),
                progress=_within(progress, "writing STEP"),
            )
            t1 = time.perf_counter()
            self.timings["step_write"] = t1 - t0
            report = None
            if verify:
                from ..occ_impl import read_step

                _stage(progress, "reading back")
                shape = read_step(tmp, unit, _within(progress, "reading back"))
                t2 = time.perf_counter()
                self.timings["reload"] = t2 - t1
                _stage(progress, "checking")
                report = check_shape(
                    shape,
                    self.mesh,
                    self.lattice,
                    method=self.core.method,
                    core=self.core,
                    samples=samples,
                    expected=self,
                    health=self.health,
                    allow_folded=allow_folded,
                    given=_side_result(side),
                )
                report.provenance = None if made_from is None else made_from.as_dict()
                if self.core.method != Method.EXACT:
                    report.max_deviation = self.deviation(samples)
                self.timings["checks"] = time.perf_counter() - t2
                self.check = report
                if not report.passed:
                    bad = invalid_path(path)
                    publish(tmp, bad)
                    raise VerificationError(failure_text(path, report.failures) + f"; kept as {bad}", report.failures)
            publish(tmp, path)
            return report


def _input_side(mesh: PolygonMesh, lattice: Lattice, method: Method | str):
    """A context holding the input's side of the exact checks
    (:func:`.verify.input_facts`) started in a second process (a :class:`SideJob`,
    stopped on exit), for an exact check of a mesh large enough to gain by it; else None."""
    if mesh.raw is not None and mesh.polygon_count >= SIDE_CHECKS_FROM and Method(method) is Method.EXACT:
        return SideJob(input_facts, mesh, lattice)
    return nullcontext()


def _side_result(side: SideJob | None):
    """The side job's :class:`.verify.InputFacts`, or None (then computed in this
    process) where there is none or its process failed."""
    try:
        return None if side is None else side.result()
    except SideJobError:
        return None


def write_control_net(lattice: Lattice, path: str | os.PathLike, *, unit: str = DEFAULTS.unit) -> int:
    """Write the lattice's control net as a STEP wireframe (one straight edge between
    every two adjacent control points), to open next to the result; whole or not at
    all. Returns the number of edges."""
    from ..occ_impl import wireframe, write_step
    from .control_net import control_net_segments

    segments = control_net_segments(lattice)
    shape = wireframe(segments)
    path = Path(path)
    atomic_write(path, lambda tmp: write_step(shape, tmp, "control net", unit=unit, file_name=path.name), ".tmp.step")
    return len(segments)


def default_lattice(
    mesh: PolygonMesh, degree=DEFAULTS.degree, points=DEFAULTS.points, margin: float = DEFAULTS.margin
) -> Lattice:
    """The identity lattice over the mesh's bounding box."""
    return identity_lattice(mesh.bounds, degree, points, margin)


def lattice_on_mesh(
    mesh: PolygonMesh, lattice: Lattice, lengths: tol.RunTolerances | None = None
) -> tuple[OverMesh, ImageHealth]:
    """The lattice as it acts on the mesh, before the core runs: extended by the
    identity where the mesh leaves its box (:func:`.local.lattice_over`, which refuses a
    tear), and the health of its image on the mesh (:func:`.folds.image_health`).

    Raises :class:`GeometryError` naming the polygon where the lattice collapses the
    mesh (its image has no area there: no face can carry it). ``lengths``: the run's
    tolerances (by default :func:`.local.run_tolerances`; the extended lattice keeps
    the frame, so they hold for it too)."""
    lengths = lengths or run_tolerances(mesh, lattice)
    over = lattice_over(mesh, lattice, lengths)
    health = image_health(mesh, over.lattice, clamp_to_box(mesh, over.lattice, lengths))
    if health.collapsed:
        x, y, z = health.collapse_point.tolist()
        raise GeometryError(
            f"the lattice collapses input polygon {health.collapse_polygon} near ({x:.6g}, {y:.6g}, {z:.6g}): "
            f"its image has no area there (area ratio {health.min_stretch:.1e}); move the control points apart"
        )
    return over, health


def _check_made_from(step: Path, made_from: Record, mesh: PolygonMesh | None, lattice: Lattice) -> None:
    """Raise :class:`VerificationError` where the mesh (as read) or the lattice is not
    the one the file's header records it was made from, or the file was made from a
    CAD part, saying which (:func:`.provenance.made_from_lines`; ``mesh`` None: not
    read yet)."""
    source = mesh_digest(mesh.raw.vertices, mesh.raw.indices, mesh.raw.offsets) if mesh is not None else None
    lines = made_from_lines(step.name, made_from, "mesh", source, lattice_digest(lattice))
    if lines:
        raise VerificationError(f"{step}: {'; '.join(lines)}", lines)


def verify_file(
    step: str | os.PathLike,
    mesh,
    lattice: Lattice,
    *,
    unit: str | None = None,
    samples: int = DEFAULTS.samples,
    tolerance: float = tol.CHECK_POINT_REL,
    allow_folded: bool = DEFAULTS.allow_folded,
    progress: Progress = _quiet,
    frames: FrameKind | str | None = None,
    patches: PatchMode | str | None = None,
) -> tuple[CheckReport, Unit]:
    """Check an existing STEP file against the exact deformation of ``mesh`` by
    ``lattice`` (what ``ffd2step verify`` does), from the input and the file alone:
    the checks of :meth:`Conversion.write_step` but those against the in-memory shape.

    The file's header says what it was made from (:mod:`.provenance`): a mesh or a
    lattice other than the one it records raises :class:`VerificationError` saying
    which, before the file is read, and so does a file made from a CAD part (before
    the mesh is read: :func:`.cad_conversion.verify_part_file` checks those); its
    method decides what is checked (a baseline is checked for validity and
    closedness, and its deviation measured). A file without
    that header (older-style) is checked as exact. ``frames`` and ``patches`` are no
    longer used (the checks need neither) and warn where given.

    mesh : a :class:`PolygonMesh`, or what :func:`load` takes (then read in ``unit``,
    or else the unit the file records it was written in, or else millimetres);
    unit : the file's length unit, by default the one it declares; tolerance : the
    point check's bound, relative to the diagonal. Returns (the report, the unit the file was read in)."""
    from ..occ_impl.step import read_step_as

    if frames is not None or patches is not None:
        warnings.warn(
            "verify_file: frames and patches are no longer used (the checks start from the mesh, the lattice and "
            "the file's geometry)",
            DeprecationWarning,
            stacklevel=2,
        )
    progress("reading mesh", 0.0)  # four stages, a quarter each
    step = Path(step)
    made_from = read_provenance(step) if step.is_file() else None
    if isinstance(made_from, PartProvenance):  # said before the mesh is read (the lattice compared too)
        _check_made_from(step, made_from, None, lattice)
    # a mesh read here is read in the unit the file was written in (a glTF file's
    # metres are converted to it, as convert did)
    recorded = None if made_from is None else made_from.unit
    pm = mesh if isinstance(mesh, PolygonMesh) else load(mesh, unit=unit or recorded or DEFAULTS.unit)
    if made_from is not None and pm.raw is not None:
        _check_made_from(step, made_from, pm, lattice)
    method = Method(made_from.method) if made_from is not None and made_from.method in set(Method) else Method.EXACT
    progress("exact deformation", 1 / 4)
    over, health = lattice_on_mesh(pm, lattice)
    progress("reading the file", 2 / 4)
    with _input_side(pm, over.lattice, method) as side:
        shape, unit = read_step_as(step, unit, lambda share: progress("reading the file", (2 + share) / 4))
        progress("checking", 3 / 4)
        report = check_shape(
            shape,
            pm,
            over.lattice,
            method=method,
            samples=samples,
            tolerance=tolerance,
            health=health,
            allow_folded=allow_folded,
            given=_side_result(side),
        )
    if made_from is None:
        report.notes.insert(
            0, f"{step.name} does not say what it was made from (an older-style file): checked as exact"
        )
    else:
        report.provenance = made_from.as_dict()
    if method is not Method.EXACT:
        levels = (made_from.levels or 0) if made_from is not None else 0
        base = vertex_deform(pm, over.lattice, levels if method is Method.UNIFORM else 0)
        smp = sampling.sample_mesh(base, samples, seed=0)
        report.max_deviation = float(sampling.patch_deviation(base, smp).max())
    return report, unit


def convert(
    mesh,
    lattice: Lattice | None = None,
    *,
    faces=None,
    degree=DEFAULTS.degree,
    points=DEFAULTS.points,
    frames: FrameKind | str = DEFAULTS.frames,
    patches: PatchMode | str = DEFAULTS.patches,
    method: Method | str = DEFAULTS.method,
    levels: int = DEFAULTS.levels,
    name: str | None = None,
    progress: Progress = _quiet,
) -> Conversion:
    """Deform a mesh exactly (the B-rep is built when first asked for: :attr:`Conversion.shape`).

    mesh : path, trimesh.Trimesh, :class:`PolygonMesh`, or (n, 3) vertices with ``faces``
    lattice : the deformed lattice; by default the identity over the mesh's box
        with ``degree`` and ``points``
    frames : "skew" (default) or "paper" (Table 1)
    patches : "region" (default: one B-spline face per planar region and slab) or
        "box" (the paper's Bézier patch per knot box)
    method : "exact" (default), or a baseline for comparison (:mod:`.baselines`):
        "vertex" (vertices moved, one flat face per triangle) or "uniform"
        (``levels`` midpoint subdivisions, then "vertex")
    name : the STEP product name; by default the input file's stem
    """
    t0 = time.perf_counter()
    _stage(progress, "reading mesh")
    pm = mesh if isinstance(mesh, PolygonMesh) else load(mesh, faces)
    if name is None:
        name = Path(mesh).stem if isinstance(mesh, (str, os.PathLike)) else "ffd2step"
    if lattice is None:
        lattice = default_lattice(pm, degree, points)
    method = Method(method)
    levels = levels if method is Method.UNIFORM else 0
    if levels < 0:
        raise InputError(f"the number of subdivisions must not be negative, got {levels}")
    # the memory it needs, before any allocation of its size (refused if it cannot fit)
    region = PatchMode(patches) is PatchMode.REGION and FrameKind(frames) is FrameKind.SKEW
    check_conversion(pm, lattice, method=method, levels=levels, region=region)
    lengths = run_tolerances(pm, lattice)  # every stage below reads its tolerances here
    over, health = lattice_on_mesh(pm, lattice, lengths)  # a tear or a collapse is refused before any long work
    lattice = over.lattice
    _stage(progress, "checking the input")
    crossing = len(self_intersections(pm.vertices, pm.triangles()))
    t1 = time.perf_counter()
    _stage(progress, "exact deformation")
    output_crossing = None
    if method is Method.EXACT:
        result = pipeline.run(pm, lattice, frames, patches, lengths)
    else:
        result = vertex_deform(pm, lattice, levels, lengths)
        # the flat faces can cross where the exact image does not: checked as the input is
        output_crossing = len(self_intersections(result.vertex_images, result.cut.indices.reshape(-1, 3)))
    t2 = time.perf_counter()  # the B-rep: built when first asked for (Conversion.built)
    timings = {"read_and_input_check": t1 - t0, **result.timings, "core": t2 - t1, "brep": 0.0}
    return Conversion(
        result,
        name,
        timings,
        health,
        crossing,
        continuity=over.continuity,
        user_lattice=over.given,
        output_self_intersections=output_crossing,
        levels=levels if method is Method.UNIFORM else 0,
    )
