"""The library API: mesh and lattice in, an exact B-rep and a checked STEP file out.

>>> from ffd2step import convert
>>> result = convert("part.stl", degree=(2, 2, 2), points=(4, 4, 4))   # doctest: +SKIP
>>> report = result.write_step("part.step")                            # doctest: +SKIP
>>> solid = result.to_build123d()                                      # doctest: +SKIP

The library never prints; progress goes to an optional callback.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import core as core_mod
from . import measure, sampling
from . import tolerances as tol
from .atomic import match_umask, temporary_beside
from .baselines import Method, vertex_deform
from .errors import VerificationError
from .facts import ShapeFacts
from .frames import FrameKind
from .intersections import self_intersections
from .lattice import Lattice, fold_check, identity_lattice
from .mesh import PolygonMesh, load

#: progress(stage, fraction): called as each stage starts, with the share (0 to 1)
#: of the whole job's stages done by then.
Progress = Callable[[str, float], None]

#: The stages of a conversion and its STEP write, in order.
STAGES = (
    "reading mesh",
    "checking the input",
    "exact deformation",
    "building B-rep",
    "writing STEP",
    "reading back",
    "checking",
)


def _stage(progress: Progress, stage: str) -> None:
    progress(stage, STAGES.index(stage) / len(STAGES))


def _quiet(stage: str, fraction: float) -> None:
    """The default progress callback: says nothing."""


@dataclass
class CheckReport(ShapeFacts):
    """The outcome of reading a STEP file back and checking it (issue 3, item 4):
    the reloaded shape's facts and how they compare."""

    passed: bool
    failures: list[str]
    area_rel_error: float | None
    volume_rel_error: float | None
    max_deviation: float
    bbox_diagonal: float
    samples: int


@dataclass
class Conversion:
    """An exact conversion: the core's patches and edges and the B-rep built from them."""

    core: core_mod.CoreResult
    built: object  # occ_impl.BuiltShape
    name: str
    timings: dict = field(default_factory=dict)
    fold_min_jacobian: float = 1.0
    #: pairs of input triangles that cross each other (the result then does too)
    input_self_intersections: int = 0
    #: the report of the last read-back check (:meth:`write_step` with verify)
    check: CheckReport | None = None
    _area_volume: tuple[float, float] | None = field(default=None, repr=False)

    @property
    def shape(self):
        """The OCCT shape (TopoDS_Solid, TopoDS_Shell or TopoDS_Compound)."""
        return self.built.shape

    @property
    def mesh(self) -> PolygonMesh:
        return self.core.mesh

    @property
    def lattice(self) -> Lattice:
        return self.core.lattice

    @property
    def folded(self) -> bool:
        """True when the lattice folds over somewhere (negative Jacobian): the result
        then intersects itself (DESIGN note 9)."""
        return self.fold_min_jacobian <= 0

    def statistics(self) -> dict:
        st = self.core.statistics()
        st["shells"] = self.built.shells
        st["solids"] = self.built.solids
        st["timings_s"] = dict(self.timings)
        st["mesh_repairs"] = {k: v for k, v in asdict(self.mesh.report).items() if k != "notes"}
        st["notes"] = list(self.mesh.report.notes)
        st["input_self_intersections"] = self.input_self_intersections
        return st

    def deviation(self, samples: int = 2000, seed: int = 0) -> float:
        """The largest distance, over points sampled on the mesh, between this
        result's image of a point and the lattice evaluated there directly (the one
        procedure behind every method's deviation in the benchmarks, issue 6)."""
        smp = sampling.sample_mesh(self.core, samples, seed=seed)
        return float(sampling.patch_deviation(self.core, smp).max())

    def area_volume(self) -> tuple[float, float]:
        """(area, volume) of the B-rep by Open CASCADE's default integration, as
        FreeCAD, CadQuery and build123d measure it (see :mod:`.measure` for why that
        is approximate on B-spline faces with interior knots)."""
        from .occ_impl.checks import area_volume

        if self._area_volume is None:
            self._area_volume = area_volume(self.shape)
        return self._area_volume

    def exact_area_volume(self) -> tuple[float, float]:
        """(area, volume) of the exact deformation, integrated from the lattice
        directly (:func:`measure.area_volume`)."""
        return measure.area_volume(self.mesh, self.lattice)

    def to_build123d(self):
        from .occ_impl import to_build123d

        return to_build123d(self.shape)

    def to_cadquery(self):
        from .occ_impl import to_cadquery

        return to_cadquery(self.shape)

    def write_step(
        self,
        path: str | os.PathLike,
        *,
        name: str | None = None,
        schema: str = "AP214",
        unit: str = "mm",
        verify: bool = True,
        samples: int = 2000,
        progress: Progress = _quiet,
    ) -> CheckReport | None:
        """Write the STEP file; with ``verify`` read it back and check it first.

        The file is written under a temporary name beside ``path`` and renamed
        only when complete (and verified): ``path`` is never left partial. A
        failed check keeps the file as ``NAME.invalid.step`` and raises
        :class:`VerificationError`. Returns the check report (None without verify).
        """
        from .occ_impl.checks import area_volume
        from .occ_impl.parallel import Background

        path = Path(path)
        # the check's reference measures of the in-memory shape, on another core meanwhile
        reference = Background(lambda: area_volume(self.shape)) if verify and self._area_volume is None else None
        try:
            return self._write_step(path, name, schema, unit, verify, samples, progress, reference)
        finally:
            if reference is not None:
                reference.cancel()

    def _write_step(self, path: Path, name, schema, unit, verify, samples, progress, reference) -> CheckReport | None:
        from .occ_impl import read_step, write_step

        with temporary_beside(path, ".tmp.step") as tmp:
            t0 = time.perf_counter()
            _stage(progress, "writing STEP")
            write_step(self.shape, tmp, name or self.name, schema, unit, file_name=path.name)
            t1 = time.perf_counter()
            self.timings["step_write"] = t1 - t0
            report = None
            if verify:
                _stage(progress, "reading back")
                shape = read_step(tmp, unit)
                t2 = time.perf_counter()
                self.timings["reload"] = t2 - t1
                _stage(progress, "checking")
                if reference is not None:
                    self._area_volume = reference.result()
                report = check_shape(shape, self.core, samples=samples, expected=self)
                if self.core.method != Method.EXACT:
                    report.max_deviation = self.deviation(samples)
                self.timings["checks"] = time.perf_counter() - t2
                self.check = report
                if not report.passed:
                    bad = path.with_name(path.stem + ".invalid.step")
                    match_umask(tmp)
                    os.replace(tmp, bad)
                    raise VerificationError(
                        f"{path}: the read-back check failed ({'; '.join(report.failures)}); kept as {bad}",
                        report.failures,
                    )
            match_umask(tmp)
            os.replace(tmp, path)
            return report


def check_shape(
    shape,
    core: core_mod.CoreResult,
    samples: int = 2000,
    expected: Conversion | None = None,
    tolerance: float = tol.CHECK_POINT_REL,
    seed: int = 0,
) -> CheckReport:
    """Check a (reloaded) shape against the exact deformation of the mesh.

    Validity, closedness where the mesh is closed, and sampled mesh points mapped
    through the lattice directly lying on the shape's faces within ``tolerance``
    times the diagonal; with ``expected`` also the counts, area and volume of the
    in-memory shape. For a baseline (``core.method`` not "exact") everything but
    the points: it is not meant to lie on the exact deformation.
    """
    from .occ_impl import FaceLocator, area_volume, faces_of, facts, is_valid
    from .occ_impl.parallel import Background

    diag = core.image_diagonal
    pad = tolerance * diag
    smp = sampling.sample_mesh(core, samples if core.method == Method.EXACT else 0, seed=seed)
    position = np.empty(core.face_count, dtype=np.int64)
    position[core.shape_face_order()] = np.arange(core.face_count)  # core face -> explorer index
    faces = faces_of(shape)

    def measure():  # Open CASCADE's integration and the point projections
        locator = FaceLocator(shape, faces)
        return area_volume(shape), locator.distances(smp.images, pad, hint_face=position[smp.face], hint_uv=smp.uv)

    beside = Background(measure)  # on the other core, while BRepCheck runs here
    try:
        valid = is_valid(shape)
        measures, dist = beside.result()
    finally:
        beside.cancel()
    f = facts(shape, faces, measures, valid)
    failures: list[str] = []
    if not f.valid:
        failures.append("the shape is not valid (BRepCheck)")
    closed = core.mesh.closed
    if np.all(closed) and f.free_edges:
        failures.append(f"{f.free_edges} free edges in a closed model")
    if f.solids < int(closed.sum()):
        failures.append(f"{f.solids} solids for {int(closed.sum())} closed components")
    area_err = vol_err = None
    if expected is not None:
        built = expected.built
        if f.faces != core.face_count:
            failures.append(f"{f.faces} faces read back, {core.face_count} written")
        if f.shells != built.shells or f.solids != built.solids:
            failures.append(f"{f.shells} shells / {f.solids} solids read back, {built.shells} / {built.solids} written")
        area0, vol0 = expected.area_volume()
        area_err = abs(f.area - area0) / abs(area0)
        if area_err > tol.CHECK_MEASURE_REL:
            failures.append(f"area differs by {area_err:.2e} (relative)")
        if built.solids:
            vol_err = abs(f.volume - vol0) / abs(vol0)
            if vol_err > tol.CHECK_MEASURE_REL:
                failures.append(f"volume differs by {vol_err:.2e} (relative)")
            if f.volume <= 0:
                failures.append("the solid has a negative volume (inside out)")
    max_dev = float(dist.max()) if len(dist) else 0.0
    if not max_dev <= pad:
        far = int(np.sum(~(dist <= pad)))
        failures.append(f"{far} of {len(dist)} sampled points lie off the faces (max {max_dev:.3g} > {pad:.3g})")
    return CheckReport(
        **f.as_dict(),
        passed=not failures,
        failures=failures,
        area_rel_error=area_err,
        volume_rel_error=vol_err,
        max_deviation=max_dev,
        bbox_diagonal=diag,
        samples=len(dist),
    )


def default_lattice(mesh: PolygonMesh, degree=(2, 2, 2), points=(4, 4, 4), margin: float = 0.0) -> Lattice:
    """The identity lattice over the mesh's bounding box."""
    return identity_lattice(mesh.bounds, degree, points, margin)


def convert(
    mesh,
    lattice: Lattice | None = None,
    *,
    faces=None,
    degree=(2, 2, 2),
    points=(4, 4, 4),
    frames: FrameKind | str = FrameKind.SKEW,
    patches: core_mod.PatchMode | str = core_mod.PatchMode.REGION,
    method: Method | str = Method.EXACT,
    levels: int = 2,
    name: str | None = None,
    progress: Progress = _quiet,
) -> Conversion:
    """Deform a mesh exactly and build the B-rep.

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
    from .occ_impl import build

    t0 = time.perf_counter()
    _stage(progress, "reading mesh")
    pm = mesh if isinstance(mesh, PolygonMesh) else load(mesh, faces)
    if name is None:
        name = Path(mesh).stem if isinstance(mesh, (str, os.PathLike)) else "ffd2step"
    if lattice is None:
        lattice = default_lattice(pm, degree, points)
    _stage(progress, "checking the input")
    crossing = len(self_intersections(pm.vertices, pm.triangles()))
    t1 = time.perf_counter()
    _stage(progress, "exact deformation")
    fold = fold_check(lattice)
    method = Method(method)
    if method is Method.EXACT:
        result = core_mod.deform(pm, lattice, frames, patches)
    else:
        result = vertex_deform(pm, lattice, levels if method is Method.UNIFORM else 0)
    t2 = time.perf_counter()
    _stage(progress, "building B-rep")
    built = build(result)
    t3 = time.perf_counter()
    timings = {"read_and_input_check": t1 - t0, **result.timings, "core": t2 - t1, "brep": t3 - t2}
    return Conversion(result, built, name, timings, fold, crossing)
