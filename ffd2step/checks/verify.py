"""Verification of a (reloaded) shape against the exact deformation of the input.

Each claim a report makes has a check here that starts from the input (the mesh as
read and the lattice) and from the shape's geometry, never from the converter's
data: not its face order, its face count or its planar regions (``docs/design.md``,
"Verification"):

- *valid*: Open CASCADE's BRepCheck plus shell orientation, on the shape read back;
- *closed*: no free edge; one solid per outer shell of the input mesh;
- *exact*: points sampled on the mesh, mapped through the lattice directly, lie on
  the shape's faces;
- *all of the input, once*: each face's pre-image plane is recovered through the
  lattice's inverse (:mod:`.preimage`); its area there is the (u, v) area of its
  trimming loops, read from the pcurves, times the plane's area factor. Per plane of
  the input polygons as read (:mod:`.input_planes`), the faces' areas must sum to the
  polygons' Newell area: a wrong triangulation, a lost or a doubled piece changes one;
- *the input's volume*: where the input polygons as read are closed and consistently
  wound, the shape's volume equals the exact volume of their image, integrated from
  the lattice directly (:func:`.measure.triangles_volume`): a void made a solid, a
  solid lost or doubled changes it;
- *not folded*: det J of the lattice is positive on the mesh (:mod:`.folds`);
- and, for a file just written, its counts of faces, shells and solids as the core
  made them.

Owns: :class:`CheckReport`, :func:`check_shape`. Layer ``checks``: may import base,
``geometry``, ``io``, ``mesh``, ``core``, ``cad``, ``occ_impl`` and ``checks``.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import tolerances as tol
from ..core.local import clamp_to_box, run_tolerances
from ..core.result import CoreResult
from ..facts import ShapeFacts
from ..geometry import polygons as pg
from ..geometry.lattice import Lattice
from ..lines import Line, Setting
from ..mesh.polygon_mesh import PolygonMesh
from ..settings import CHECK_SAMPLES, Method
from . import sampling
from .folds import ImageHealth, PointsFold
from .input_planes import InputPlanes, input_planes
from .measure import triangles_volume
from .preimage import PreimagePlanes, preimage_planes

#: Faces named at most in one failure line.
NAMED = 5


def invalid_path(path: str | os.PathLike) -> Path:
    """Where a file that failed its checks is kept: ``NAME.invalid.step`` beside
    ``NAME.step``, so that no file under the asked name is ever a wrong one."""
    path = Path(path)
    return path.with_name(path.stem + ".invalid.step")


def failure_text(path: str | os.PathLike, failures: list[str]) -> Line:
    """The one line that says why ``path`` failed its read-back check."""
    return Line(f"{path}: the read-back check failed (", Line.joined("; ", failures), ")")


def _strict(value):
    """``value`` with every float that is not finite made None (strict JSON)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    return value


@dataclass
class CheckReport(ShapeFacts):
    """The outcome of reading a STEP file back and checking it: the reloaded shape's
    facts and how they compare."""

    passed: bool
    failures: list[str]
    #: the largest distance of a sampled point from the faces; None where a point
    #: found no face within the search distance (a failure says so)
    max_deviation: float | None
    bbox_diagonal: float
    samples: int
    #: what the shape was checked as: "exact", or a baseline (not exact: valid and closed only)
    method: str = Method.EXACT.value
    #: largest relative difference, over the checked planes of the input, between the
    #: faces' pre-image areas in the plane and the input polygons' Newell area
    input_area_rel_error: float | None = None
    #: planes of the input checked that way, and those not (a non-planar polygon's)
    input_planes_checked: int = 0
    input_planes_unchecked: int = 0
    #: the exact volume of the input's image (None where the input is not closed and
    #: consistently wound), and the shape's volume's relative difference from it
    input_volume: float | None = None
    input_volume_rel_error: float | None = None
    #: the lattice on the mesh (:mod:`.folds`); None when not checked
    image: dict | None = None
    #: what the file's header says it was made from (:mod:`.provenance`); None for an
    #: older-style file or a check in memory
    provenance: dict | None = None
    #: what was not checked, and why
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        """The report as strict JSON data: a number that is not finite is None."""
        return _strict(asdict(self))


def solids_expected(mesh: PolygonMesh) -> int:
    """One solid per outer shell of the mesh, its voids inside it (:mod:`.shells`)."""
    return mesh.solid_count


def image_diagonal(mesh: PolygonMesh, lattice: Lattice) -> float:
    """The diagonal of the images of the mesh's vertices: the scale of every relative
    tolerance and deviation of the output."""
    img = lattice.evaluate(clamp_to_box(mesh, lattice)[np.unique(mesh.indices)])
    return float(np.linalg.norm(img.max(axis=0) - img.min(axis=0)))


def _names(ids: np.ndarray) -> str:
    shown = ", ".join(map(str, ids[:NAMED].tolist()))
    return shown + (", ..." if len(ids) > NAMED else "")


def three_points(points: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Three well-spread (u, v) points inside each face, from points of its boundary.

    points : (m, 2) float, offsets : (f + 1,) int: face f's boundary points are
    ``points[offsets[f]:offsets[f + 1]]`` (:func:`.occ_impl.checks.face_uv_outlines`).
    Of a face's points, A is its first, B the farthest from A, C the farthest from
    the line AB; each is then taken halfway towards the centroid of ABC, inside the
    convex hull of the face's boundary and away from its edges. Returns (uv (f, 3, 2)
    float, spread (f,) bool: ABC has an area, the three are not on one line).
    """
    nf = len(offsets) - 1
    face = pg.polygon_of_corner(offsets)
    count = np.diff(offsets)
    has = count > 0
    a = np.zeros((nf, 2))
    a[has] = points[offsets[:-1][has]]

    def farthest(score: np.ndarray) -> np.ndarray:
        best = np.full(nf, -np.inf)
        np.maximum.at(best, face, score)
        hit = np.nonzero(score == best[face])[0]
        out = np.zeros(nf, dtype=np.int64)
        out[face[hit[::-1]]] = hit[::-1]  # the first point of the best score
        return out

    b = points[farthest(np.sum((points - a[face]) ** 2, axis=1))] if len(points) else a
    ab = b - a
    rel = points - a[face]
    c = points[farthest(np.abs(rel[:, 0] * ab[face, 1] - rel[:, 1] * ab[face, 0]))] if len(points) else a
    tri = np.stack([a, b, c], axis=1)
    centre = tri.mean(axis=1, keepdims=True)
    uv = centre + 0.5 * (tri - centre)
    cross = np.abs(ab[:, 0] * (c - a)[:, 1] - ab[:, 1] * (c - a)[:, 0])
    spread = has & (cross > tol.FACE_POINTS_COLLINEAR * np.sum(ab * ab, axis=1))
    return uv, spread


@dataclass(frozen=True, kw_only=True)
class FacePlanes:
    """The file's faces against the planes of the input polygons as read.

    planes : the input's planes (:func:`.input_planes.input_planes`)
    pre : each face's pre-image plane P (:func:`.preimage.preimage_planes`)
    spread : (f,) bool, the face's three points are not on one line
    where : (f,) int, the cluster of input polygons each face lies in (-1: none, or
        its pre-image not found)
    uv_box : (f, 2, 2) float, [min, max] of (u, v) over each face's boundary points
    """

    planes: InputPlanes
    pre: PreimagePlanes
    spread: np.ndarray
    where: np.ndarray
    uv_box: np.ndarray


def face_planes(
    planes: InputPlanes,
    lattice: Lattice,
    points: np.ndarray,
    offsets: np.ndarray,
    images: np.ndarray,
    uv: np.ndarray,
    spread: np.ndarray,
) -> FacePlanes:
    """Recover each face's pre-image plane and find the input plane it lies in.

    planes : the planes of the input polygons as read (:func:`.input_planes.input_planes`)
    points, offsets : the faces' boundary points in (u, v) (:func:`.occ_impl.checks.face_uv_outlines`)
    uv : (f, 3, 2) float, three points of each face (:func:`three_points`), with
    spread : (f,) bool, not on one line; images : (f, 3, 3) float, the face's surface there
    lattice : the lattice over the mesh
    """
    pre = preimage_planes(lattice, uv, images)
    found = pre.converged & spread
    where = np.full(len(uv), -1, dtype=np.int64)
    where[found], also = planes.locate(pre.normal[found], pre.points[found])
    if len(also):
        planes, label = planes.joined(also)
        where[where >= 0] = label[where[where >= 0]]
    face = pg.polygon_of_corner(offsets)
    uv_box = np.zeros((len(uv), 2, 2))
    uv_box[:, 0], uv_box[:, 1] = np.inf, -np.inf
    np.minimum.at(uv_box[:, 0], face, points)
    np.maximum.at(uv_box[:, 1], face, points)
    return FacePlanes(planes=planes, pre=pre, spread=spread, where=where, uv_box=uv_box)


#: Candidate faces tried at most per sampled point (:func:`plane_hints`).
HINT_ROUNDS = 4


def plane_hints(
    mesh: PolygonMesh, lattice: Lattice, fp: FacePlanes, local: np.ndarray, polygon: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Where each sampled point should be, found from the faces' pre-image planes: a
    point x of input plane c is on a face of c at (u, v) = P^-1(x), if on any.

    local : (s, 3) float pre-images (the lattice's local coordinates), on mesh
    polygons ``polygon`` (s,) int. Returns up to :data:`HINT_ROUNDS` (face (s,) int,
    -1 for none; uv (s, 2) float) pairs: per point, the faces of its plane whose
    boundary's (u, v) box holds P^-1(x), in turn. Hints only: the point search
    settles a point by evaluating the face's surface there and classifying (u, v)."""
    x = lattice.frame.to_world(local)
    cluster = fp.planes.cluster[mesh.source[polygon]]
    order = np.argsort(fp.where, kind="stable")
    sorted_where = fp.where[order]
    lo = np.searchsorted(sorted_where, cluster, side="left")
    hi = np.searchsorted(sorted_where, cluster, side="right")
    count = np.where(cluster >= 0, hi - lo, 0)
    point = np.repeat(np.arange(len(x)), count)
    face = order[np.repeat(lo, count) + pg.rank_in_runs(count)]
    pre = fp.pre
    a, b = pre.du[face], pre.dv[face]
    rel = x[point] - pre.origin[face]
    aa, ab, bb = np.einsum("ij,ij->i", a, a), np.einsum("ij,ij->i", a, b), np.einsum("ij,ij->i", b, b)
    ra, rb = np.einsum("ij,ij->i", rel, a), np.einsum("ij,ij->i", rel, b)
    det = aa * bb - ab * ab
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.stack([(bb * ra - ab * rb) / det, (aa * rb - ab * ra) / det], axis=1)
    box = fp.uv_box[face]
    slack = tol.HINT_UV_SLACK * np.maximum(np.abs(box).max(axis=(1, 2)), 1.0)
    inside = np.all((uv >= box[:, 0] - slack[:, None]) & (uv <= box[:, 1] + slack[:, None]), axis=1)
    point, face, uv = point[inside], face[inside], uv[inside]
    rank = pg.rank_in_runs(np.bincount(point, minlength=len(x)))
    rounds = []
    for r in range(HINT_ROUNDS):
        sel = rank == r
        if not sel.any():
            break
        f = np.full(len(x), -1, dtype=np.int64)
        w = np.zeros((len(x), 2))
        f[point[sel]], w[point[sel]] = face[sel], uv[sel]
        rounds.append((f, w))
    return rounds


@dataclass(frozen=True, kw_only=True)
class InputAreaCheck:
    """Per plane of the input polygons as read: the faces' pre-image areas against the
    polygons' Newell areas."""

    worst_rel: float
    checked: int
    unchecked: int
    failures: list[str]
    notes: list[str]


def input_area_check(mesh: PolygonMesh, fp: FacePlanes, uv_area: np.ndarray, snap: float) -> InputAreaCheck:
    """Compare, per plane of the input, the input polygons' Newell area with the areas
    of the faces that lie in it (``docs/design.md``, "Verification").

    fp : the faces' pre-image planes and the input planes they lie in (:func:`face_planes`)
    uv_area : (f,) float, the signed (u, v) area of each face's wires (read from the file)
    snap : the run's snap distance (world, ``RunTolerances.snap``)

    Each face's pre-image P (S = R o P) gives its area in the plane, ``uv_area *
    |P_u x P_v|``. Neither cleaning nor the cut moves a point but where they join the
    ends of edges shorter than Open CASCADE holds apart (:func:`polygons.join_short_edges`),
    so a plane's area may change by its perimeter times the snap distance; beyond it
    (and rounding) is a failure. A face whose pre-image is not found or lies in no
    input plane is a failure naming it (faces are numbered from 0 in the file's order).
    """
    planes, pre, where = fp.planes, fp.pre, fp.where
    failures, notes = [], []
    flat = ~fp.spread
    if np.any(flat):
        ids = np.nonzero(flat)[0]
        failures.append(f"{len(ids)} face(s) have no area in their parameter plane (faces {_names(ids)})")
    lost = ~pre.converged & fp.spread
    if np.any(lost):
        ids = np.nonzero(lost)[0]
        failures.append(
            f"the lattice's inverse is not found at {len(ids)} face(s) (faces {_names(ids)}): no point of the "
            "lattice's box maps onto them"
        )
    stray = pre.converged & fp.spread & (where < 0)
    if np.any(stray):
        ids = np.nonzero(stray)[0]
        what = f"{len(ids)} face(s) lie in no plane of the input polygons (faces {_names(ids)})"
        if planes.complete:
            failures.append(what)
        else:
            notes.append(f"{what}; a non-planar input polygon has more corners than are searched: not checked")
    face_area = uv_area * pre.area_factor
    at = where >= 0
    got = np.bincount(where[at], weights=face_area[at], minlength=planes.count)
    expected = planes.area
    diag = mesh.diagonal
    allowed = planes.perimeter * snap + tol.INPUT_AREA_REL * expected + planes.polygons * tol.AREA_REL * diag * diag
    # a corner set written in both windings may be covered 0, 1 or 2 times
    low, high = expected - planes.reversed_area, expected + planes.reversed_area
    diff = np.maximum(np.maximum(low - got, got - high), 0.0)
    rel = diff / np.maximum(expected, tol.AREA_REL * diag * diag)
    checked = ~planes.unplanar
    bad = np.nonzero((diff > allowed) & checked)[0]
    if len(bad):
        worst = bad[np.argmax(rel[bad])]
        member = np.nonzero(planes.cluster == worst)[0]
        both = f" ({planes.reversed_area[worst]:.9g} of it in both windings)" if planes.reversed_area[worst] else ""
        failures.append(
            f"{len(bad)} plane(s) of the input are not covered once: the faces in the worst enclose "
            f"{got[worst]:.9g} in it, its input polygons ({_names(member)}) have area {expected[worst]:.9g}{both}"
        )
    return InputAreaCheck(
        worst_rel=float(rel[checked].max()) if checked.any() else 0.0,
        checked=int(checked.sum()),
        unchecked=int((~checked).sum()),
        failures=failures,
        notes=notes,
    )


def input_volume(mesh: PolygonMesh, lattice: Lattice) -> tuple[float | None, str | None]:
    """The exact volume of the image of the input polygons as read, each in its own
    winding (fan triangles of each polygon: signed, so exact for a non-convex one
    too), or None and why not.

    It is the volume the input encloses only where every undirected edge (between
    identical vertices merged) is used equally often in each direction (closed and
    consistently wound, touching bodies and voids included) and the total is
    positive, and where no closed component faces inward where it bounds material (the
    mesh's report counts those it turned outward: a body inward inside a void, say,
    whose own winding subtracts what the solid adds); a non-planar polygon of more
    than three corners has no volume of its own (its triangulation decides it).
    """
    raw = mesh.raw
    size = pg.sizes(raw.offsets)
    if np.any((size > 3) & ~mesh.input.planar):
        return None, (
            "the input has non-planar polygons of more than three corners, whose triangulation decides the volume"
        )
    _, vid = np.unique(raw.vertices, axis=0, return_inverse=True)
    vid = vid.ravel()[raw.indices]
    edges = pg.directed_edges(vid, raw.offsets)
    edges = edges[edges[:, 0] != edges[:, 1]]
    n = int(vid.max()) + 1
    key = pg.edge_keys(edges, n)
    forward = edges[:, 0] < edges[:, 1]
    uniq, inv = np.unique(key, return_inverse=True)
    balance = np.bincount(inv.ravel(), weights=np.where(forward, 1.0, -1.0), minlength=len(uniq))
    if np.any(balance != 0):
        return None, (
            "the input is not closed and consistently wound (an edge is used more often one way than the other)"
        )
    local = np.clip(lattice.frame.to_local(raw.vertices), lattice.box[0], lattice.box[1])
    tri = pg.fan_triangles(raw.indices, raw.offsets)[0]
    volume = triangles_volume(local[tri], lattice)
    if not volume > 0:
        return None, f"the input's polygons enclose a volume of {volume:.6g}, not a positive one (they face inward)"
    if mesh.report.flipped_components:
        return None, (
            f"{mesh.report.flipped_components} closed components of the input face inward where they bound "
            "material and were turned outward, so the input's own winding does not give the solids' volume"
        )
    return volume, None


@dataclass(frozen=True, kw_only=True)
class InputFacts:
    """What the exact checks take from the input alone, the polygons as read and the
    lattice: known before the file is read, so computable in another process while it
    is written and read back (:func:`input_facts`).

    planes : the input polygons' planes (:func:`.input_planes.input_planes`)
    volume : the exact volume of the input's image (:func:`input_volume`), or None and
    volume_note : why it is not checked
    """

    planes: InputPlanes
    volume: float | None
    volume_note: str | None


def input_facts(mesh: PolygonMesh, lattice: Lattice) -> InputFacts | None:
    """The input's side of the exact checks; None for a mesh that holds no polygons as read."""
    raw = mesh.raw
    if raw is None:
        return None
    volume, why = input_volume(mesh, lattice)
    planes = input_planes(raw.vertices, raw.indices, raw.offsets, mesh.input.planar)
    return InputFacts(planes=planes, volume=volume, volume_note=why)


def fold_failures(health: ImageHealth | PointsFold | None, allow_folded: bool, what: str = "mesh") -> list[Line]:
    """A fold is a failure unless the user allowed it (``allow_folded``); ``health``
    of a mesh, or of a CAD part's sampled points (``what``: "part")."""
    if health is None or not health.folded or allow_folded:
        return []
    x, y, z = health.fold_point.tolist()
    return [
        Line(
            f"the lattice folds the {what} over (Jacobian determinant {health.min_jacobian:.3g} at "
            f"({x:.6g}, {y:.6g}, {z:.6g})): the result intersects itself (",
            Setting("allow_folded"),
            " accepts it)",
        )
    ]


def check_shape(
    shape,
    source: PolygonMesh | CoreResult,
    lattice: Lattice | None = None,
    *,
    method: Method | str | None = None,
    samples: int = CHECK_SAMPLES,
    expected=None,
    tolerance: float = tol.CHECK_POINT_REL,
    seed: int = 0,
    health: ImageHealth | None = None,
    allow_folded: bool = False,
    core: CoreResult | None = None,
    given: InputFacts | None = None,
) -> CheckReport:
    """Check a (reloaded) shape against the exact deformation of the mesh.

    source : the mesh (with ``lattice``, the lattice over it: :func:`.local.lattice_over`),
        or a :class:`CoreResult` (its mesh, lattice and method, and its faces as hints)
    method : what the shape claims to be, by default exact; a baseline ("vertex",
        "uniform") is not exact and is checked for validity and closedness only (its
        deviation is the caller's to measure: :meth:`.api.Conversion.deviation`)
    core : the core that made the shape, if at hand: its face and (u, v) of each
        sampled point are tried first by the point search (a speed-up only: a wrong
        hint falls back to the full search)
    given : the input's side of the checks (:func:`input_facts` of the mesh and
        lattice), where it was computed beforehand (in another process)
    expected : the :class:`~ffd2step.app.api.Conversion` that wrote the file: the
        counts of faces, shells and solids its core made must be those read back

    Validity, closedness, one solid per outer shell, sampled mesh points mapped through
    the lattice directly lying on the shape's faces within ``tolerance`` times the
    diagonal, the input area invariant per plane, the input's volume, and no fold
    (``health``, unless ``allow_folded``).
    """
    from ..occ_impl import area_volume, faces_of, facts, is_valid

    core, mesh, lattice, method = _what_is_checked(source, lattice, method, core)
    exact = method is Method.EXACT
    diag = image_diagonal(mesh, lattice)
    lengths = run_tolerances(mesh, lattice)
    pad = tolerance * diag
    faces = faces_of(shape)
    f = facts(shape, faces, area_volume(shape), is_valid(shape))
    failures = _shape_failures(f, mesh)
    notes: list[str] = []
    ex = _ExactChecks()
    if exact:
        given = input_facts(mesh, lattice) if given is None else given
        ex = _exact_checks(shape, faces, f, given, mesh, lattice, core, health, samples, seed, pad, lengths.snap)
        failures += ex.failures
        notes += ex.notes
    else:
        notes.append(
            f"a {method.value} file is not exact: its points, areas and volume are not checked against the input"
        )
    failures += fold_failures(health, allow_folded)
    if expected is not None:
        failures += _expected_checks(f, expected.core)
    dist, area_check = ex.dist, ex.area_check
    max_dev, far = _deviation(dist, pad, exact)
    failures += far
    volume, vol_rel = ex.volume, ex.volume_rel
    return CheckReport(
        **f.as_dict(),
        passed=not failures,
        failures=failures,
        max_deviation=max_dev,
        bbox_diagonal=diag,
        samples=len(dist),
        method=method.value,
        input_area_rel_error=None if area_check is None else area_check.worst_rel,
        input_planes_checked=0 if area_check is None else area_check.checked,
        input_planes_unchecked=0 if area_check is None else area_check.unchecked,
        input_volume=volume,
        input_volume_rel_error=vol_rel,
        image=None if health is None else health.as_dict(),
        notes=notes,
    )


def _what_is_checked(source, lattice, method, core):
    """(core or None, mesh, lattice, method) of :func:`check_shape`'s arguments."""
    if isinstance(source, CoreResult):
        core = source
        mesh, lattice = core.mesh, core.lattice
        method = core.method if method is None else method
    else:
        mesh = source
        if lattice is None:
            raise TypeError("check_shape needs the lattice with a mesh")
    return core, mesh, lattice, Method(method or Method.EXACT)


def _shape_failures(f: ShapeFacts, mesh: PolygonMesh) -> list[str]:
    """Validity, closedness, and one solid per outer shell of the mesh."""
    failures: list[str] = []
    if not f.valid:
        failures.append("the shape is not valid (BRepCheck)")
    closed = mesh.closed
    if np.all(closed) and f.free_edges:
        failures.append(f"{f.free_edges} free edges in a closed model")
    want = solids_expected(mesh)
    if f.solids != want:
        failures.append(f"{f.solids} solids for {want} outer shells of the mesh")
    return failures


@dataclass
class _ExactChecks:
    """What :func:`_exact_checks` found: the sampled points' distances (s,) float, the
    input area invariant, the input's volume and the shape's relative difference."""

    dist: np.ndarray = field(default_factory=lambda: np.zeros(0))
    area_check: InputAreaCheck | None = None
    volume: float | None = None
    volume_rel: float | None = None
    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _exact_checks(
    shape, faces, f: ShapeFacts, given: InputFacts | None, mesh, lattice, core, health, samples, seed, pad, snap
) -> _ExactChecks:
    """The checks of an exact shape: the input area invariant, sampled points on the
    faces, the input's volume (``given``: the input's side of them, None for a mesh
    that holds no polygons as read; ``snap``: the run's snap distance, world)."""
    from ..occ_impl import FaceLocator

    out = _ExactChecks()
    locator = FaceLocator(shape, faces)
    fp = None
    if given is None:
        out.notes.append("the mesh holds no polygons as read: the input area and volume are not checked")
    else:
        fp = _area_invariant(out, faces, given.planes, mesh, lattice, health, snap)
    out.dist = _sampled_distances(locator, mesh, lattice, core, fp, samples, seed, pad)
    if given is not None:
        _volume_check(out, f, given, snap)
    return out


def _area_invariant(out: _ExactChecks, faces, planes: InputPlanes, mesh, lattice, health, snap: float):
    """The faces' pre-image planes (:func:`face_planes`), and the input area invariant
    into ``out`` unless the lattice folds the mesh over."""
    from ..occ_impl.inspection import face_uv_outlines, surface_values

    uv_area, points, offsets = face_uv_outlines(faces)
    uv, spread = three_points(points, offsets)
    fp = face_planes(planes, lattice, points, offsets, surface_values(faces, uv), uv, spread)
    if health is not None and health.folded:
        out.notes.append(
            "the lattice folds the mesh over, so its inverse is not unique there: the input area "
            "invariant is not checked"
        )
    else:
        out.area_check = input_area_check(mesh, fp, uv_area, snap)
        out.failures += out.area_check.failures
        out.notes += out.area_check.notes
    return fp


def _sampled_distances(locator, mesh, lattice, core, fp, samples: int, seed: int, pad: float) -> np.ndarray:
    """(s,) float: the distances of sampled mesh points' images from the faces, the
    core's faces tried first where the core is at hand, else the pre-image planes'."""
    if core is not None and core.method == Method.EXACT:
        smp = sampling.sample_mesh(core, samples, seed=seed)
        position = np.empty(core.face_count, dtype=np.int64)
        position[core.shape_face_order()] = np.arange(core.face_count)  # core face -> explorer index
        return locator.distances(smp.images, pad, hint_face=position[smp.face], hint_uv=smp.uv)
    local, images, polygon = sampling.sample_polygons(mesh, lattice, samples, seed=seed)
    hints = None if fp is None else plane_hints(mesh, lattice, fp, local, polygon)
    return locator.distances(images, pad, hints=hints)


def _volume_check(out: _ExactChecks, f: ShapeFacts, given: InputFacts, snap: float) -> None:
    """The shape's volume against the input's (:func:`input_volume`), into ``out``."""
    volume = out.volume = given.volume
    if volume is None:
        out.notes.append(f"the input's volume is not checked: {given.volume_note}")
        return
    # the cut and cleaning may move a surface by up to the snap distance (a
    # weld; a face a hair across a C^0 knot plane): the volume by that times the area
    vol_rel = abs(f.volume - volume) / volume
    out.volume_rel = vol_rel
    allowed = tol.CHECK_MEASURE_REL * volume + snap * abs(f.area)
    if not abs(f.volume - volume) <= allowed:
        out.failures.append(
            f"the volume of the file's solids, {f.volume:.12g}, is not the input's, {volume:.12g} "
            f"(relative difference {vol_rel:.2e}, more than the {allowed / volume:.1e} allowed)"
        )


def _expected_checks(f: ShapeFacts, core: CoreResult) -> list[str]:
    """The counts read back against those the core made. Area and volume are not
    compared with the shape in memory: the reals are written to be read back bit for
    bit, and the file's own faces are checked against the input above (points, the
    input area per plane, the input's volume)."""
    failures: list[str] = []
    if f.faces != core.face_count:
        failures.append(f"{f.faces} faces read back, {core.face_count} written")
    shells, solids, _ = core.shell_counts()
    if f.shells != shells or f.solids != solids:
        failures.append(f"{f.shells} shells / {f.solids} solids read back, {shells} / {solids} written")
    if solids and f.volume <= 0:
        failures.append("the solid has a negative volume (inside out)")
    return failures


def _deviation(dist: np.ndarray, pad: float, exact: bool):
    """(the largest deviation or None where not known, failures): an exact shape's
    sampled points must all lie within ``pad`` of its faces."""
    max_dev = float(dist.max()) if len(dist) else (0.0 if exact else None)
    failures: list[str] = []
    if exact and not (max_dev is not None and max_dev <= pad):
        far = int(np.sum(~(dist <= pad)))
        lost = int(np.sum(~np.isfinite(dist)))
        if lost:
            failures.append(
                f"{far} of {len(dist)} sampled points lie off the faces ({lost} found no face within "
                f"{pad:.3g}, so the largest deviation is not known)"
            )
            max_dev = None
        else:
            failures.append(f"{far} of {len(dist)} sampled points lie off the faces (max {max_dev:.3g} > {pad:.3g})")
    return max_dev, failures
