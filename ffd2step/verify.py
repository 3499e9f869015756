"""Verification of a (reloaded) shape against the exact deformation of the input.

Each claim a report makes has a check here that does not start from the data of
the step it checks (``docs/design.md``, "Verification"):

- *valid*: Open CASCADE's BRepCheck plus shell orientation, on the shape read back;
- *closed*: no free edge and one solid per closed component of the input mesh;
- *exact*: points sampled on the mesh, mapped through the lattice directly, lie on
  the reloaded faces;
- *all of the input, once*: per planar region of the input, the area the reloaded
  faces' trimming loops enclose (read from the file's pcurves, mapped into the
  region's plane by the faces' affine parameterization) equals the Newell area of
  the input polygons, taken before any triangulation or cutting. A wrong
  triangulation, a lost or a doubled piece changes one of them;
- *not folded*: det J of the lattice is positive on the mesh (:mod:`.folds`);
- and, for a file just written, counts, area and volume as in memory.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import polygons as pg
from . import sampling
from . import tolerances as tol
from .baselines import Method
from .box import area_factor
from .core import CoreResult
from .facts import ShapeFacts
from .folds import ImageHealth
from .options import CHECK_SAMPLES


def invalid_path(path: str | os.PathLike) -> Path:
    """Where a file that failed its checks is kept: ``NAME.invalid.step`` beside
    ``NAME.step``, so that no file under the asked name is ever a wrong one."""
    path = Path(path)
    return path.with_name(path.stem + ".invalid.step")


def failure_text(path: str | os.PathLike, failures: list[str]) -> str:
    """The one line that says why ``path`` failed its read-back check."""
    return f"{path}: the read-back check failed ({'; '.join(failures)})"


@dataclass
class CheckReport(ShapeFacts):
    """The outcome of reading a STEP file back and checking it: the reloaded shape's
    facts and how they compare."""

    passed: bool
    failures: list[str]
    area_rel_error: float | None
    volume_rel_error: float | None
    max_deviation: float
    bbox_diagonal: float
    samples: int
    #: largest relative difference, over the checked planar regions, between the
    #: area the faces enclose in their plane and the input polygons' Newell area
    input_area_rel_error: float | None = None
    #: planar regions checked that way, and those skipped (a non-planar input polygon)
    input_regions_checked: int = 0
    input_regions_unchecked: int = 0
    #: the lattice on the mesh (:mod:`.folds`); None when not checked
    image: dict | None = None


@dataclass(frozen=True, kw_only=True)
class InputAreaCheck:
    """Per cluster of planar regions (regions that share an input polygon form one)."""

    worst_rel: float
    checked: int
    unchecked: int
    failures: list[str]


def input_area_check(core: CoreResult, face_uv_area: np.ndarray) -> InputAreaCheck:
    """Compare, per planar region, the input polygons' Newell area with the area the
    faces enclose in the region's plane.

    face_uv_area : (f,) float, the signed (u, v) area of each face's wires, in the
    core's face order (read from the file: :func:`occ_impl.checks.face_uv_areas`).
    Neither cleaning nor the cut moves a point but where they join the ends of
    edges shorter than Open CASCADE holds apart (:func:`polygons.join_short_edges`,
    a move of up to the cluster's extent: a few of those lengths, far under the snap
    distance but for long chains of them), so a region's area may change by its
    perimeter times the snap distance; beyond it (and rounding) is a failure, and a
    chain long enough to move a point farther is refused by this check.
    """
    mesh = core.mesh
    region = core.polygon_region
    nreg = int(region.max()) + 1
    # an input polygon split into several regions (a non-planar one) joins them
    src_reg = np.unique(np.stack([mesh.source, region], axis=1), axis=0)
    same_src = np.nonzero(src_reg[1:, 0] == src_reg[:-1, 0])[0]
    cluster = pg.connected_components(nreg, np.stack([src_reg[same_src, 1], src_reg[same_src + 1, 1]], axis=1))
    ncl = int(cluster.max()) + 1
    src, first = np.unique(src_reg[:, 0], return_index=True)
    src_cluster = cluster[src_reg[first, 1]]
    inp = mesh.input
    expected = np.bincount(src_cluster, weights=inp.area[src], minlength=ncl)
    perimeter = np.bincount(src_cluster, weights=inp.perimeter[src], minlength=ncl)
    polygons = np.bincount(src_cluster, minlength=ncl)
    unplanar = np.bincount(src_cluster, weights=~inp.planar[src], minlength=ncl) > 0

    groups, face_group = core.faces.groups, core.faces.face_group
    # the faces' pre-image areas are in the lattice's local coordinates; the input's in world ones
    face_area = face_uv_area * (groups.parameter_area() * area_factor(core.lattice, groups.normal))[face_group]
    got = np.bincount(cluster[groups.region[face_group]], weights=face_area, minlength=ncl)
    diag = mesh.diagonal
    allowed = (
        perimeter * tol.snap_distance(diag) + tol.INPUT_AREA_REL * expected + polygons * tol.AREA_REL * diag * diag
    )
    diff = np.abs(got - expected)
    rel = diff / np.maximum(expected, tol.AREA_REL * diag * diag)
    bad = np.nonzero((diff > allowed) & ~unplanar)[0]
    failures = []
    if len(bad):
        worst = bad[np.argmax(rel[bad])]
        member = np.nonzero(src_cluster == worst)[0][:5]
        failures.append(
            f"{len(bad)} planar region(s) of the input are not covered once: the faces of the worst enclose "
            f"{got[worst]:.9g} in its plane, its input polygons ({', '.join(map(str, src[member].tolist()))}"
            f"{', ...' if polygons[worst] > len(member) else ''}) have area {expected[worst]:.9g}"
        )
    checked = ~unplanar
    return InputAreaCheck(
        worst_rel=float(rel[checked].max()) if checked.any() else 0.0,
        checked=int(checked.sum()),
        unchecked=int(unplanar.sum()),
        failures=failures,
    )


def fold_failures(health: ImageHealth | None, allow_folded: bool) -> list[str]:
    """A fold is a failure unless the user allowed it."""
    if health is None or not health.folded or allow_folded:
        return []
    x, y, z = health.fold_point.tolist()
    return [
        f"the lattice folds the mesh over (Jacobian determinant {health.min_jacobian:.3g} at "
        f"({x:.6g}, {y:.6g}, {z:.6g})): the result intersects itself (--allow-folded accepts it)"
    ]


def check_shape(
    shape,
    core: CoreResult,
    samples: int = CHECK_SAMPLES,
    expected=None,
    tolerance: float = tol.CHECK_POINT_REL,
    seed: int = 0,
    health: ImageHealth | None = None,
    allow_folded: bool = False,
) -> CheckReport:
    """Check a (reloaded) shape against the exact deformation of the mesh.

    Validity, closedness where the mesh is closed, sampled mesh points mapped
    through the lattice directly lying on the shape's faces within ``tolerance``
    times the diagonal, the input area invariant per planar region, and no fold
    (``health``, unless ``allow_folded``); with ``expected`` (the
    :class:`~ffd2step.api.Conversion` that wrote the file) also the counts, area and
    volume of the in-memory shape. For a baseline (``core.method`` not "exact")
    neither the points nor the input areas: it is not meant to be exact.
    """
    from .occ_impl import FaceLocator, area_volume, face_uv_areas, faces_of, facts, is_valid

    exact = core.method == Method.EXACT
    diag = core.image_diagonal
    pad = tolerance * diag
    smp = sampling.sample_mesh(core, samples if exact else 0, seed=seed)
    position = np.empty(core.face_count, dtype=np.int64)
    position[core.shape_face_order()] = np.arange(core.face_count)  # core face -> explorer index
    faces = faces_of(shape)
    f = facts(shape, faces, area_volume(shape), is_valid(shape))
    locator = FaceLocator(shape, faces)
    dist = locator.distances(smp.images, pad, hint_face=position[smp.face], hint_uv=smp.uv)

    failures: list[str] = []
    if not f.valid:
        failures.append("the shape is not valid (BRepCheck)")
    closed = core.mesh.closed
    if np.all(closed) and f.free_edges:
        failures.append(f"{f.free_edges} free edges in a closed model")
    if f.solids < core.mesh.solid_count:
        failures.append(f"{f.solids} solids for {core.mesh.solid_count} closed bodies")
    if f.faces != core.face_count:
        failures.append(f"{f.faces} faces read back, {core.face_count} written")
    area_check = None
    if exact and f.faces == core.face_count:
        area_check = input_area_check(core, face_uv_areas(faces)[position])
        failures += area_check.failures
    failures += fold_failures(health, allow_folded)
    area_err = vol_err = None
    if expected is not None:
        built = expected.built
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
        input_area_rel_error=None if area_check is None else area_check.worst_rel,
        input_regions_checked=0 if area_check is None else area_check.checked,
        input_regions_unchecked=0 if area_check is None else area_check.unchecked,
        image=None if health is None else health.as_dict(),
    )
