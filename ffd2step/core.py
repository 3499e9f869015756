"""The exact FFD core: the paper's Fig. 1 pipeline up to Bézier patches and edges.

mesh -> coplanar regions and their frames (:mod:`.grouping`, :mod:`.frames`,
Sect. 3.3.2-3.3.3) -> cutting by knot planes (:mod:`.cutting`, Sect. 3.2) -> groups
and their loops (:mod:`.grouping`) -> control points by interpolation and exact edge
curves (:mod:`.interpolation`, Sect. 3.4; :mod:`.bspline`). Pure numpy; the B-rep is
built from a :class:`CoreResult` by :mod:`ffd2step.occ_impl`.

Two ways to make patches (:class:`PatchMode`):

- ``box``, the paper's: every knot plane cuts, one Bézier patch per coplanar
  group per knot box;
- ``region`` (issue 8, the default): a planar region is cut by the planes that
  cross it obliquely (at most one axis with skew frames, none when its normal has
  a zero component) and by those of the axis that crosses it along u-lines (of
  the two iso-line axes, the one with fewer crossings); one B-spline surface per
  region and slab, with interior v-knots where the remaining planes cross it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from . import bspline, grouping, interpolation
from . import polygons as pg
from . import tolerances as tol
from .bspline import Knots
from .cutting import CutMesh, cut
from .errors import InputError, InternalError
from .frames import FrameKind, Frames, make_frames
from .lattice import Lattice
from .mesh import PolygonMesh


class PatchMode(StrEnum):
    """How planar regions become surfaces (issue 8)."""

    REGION = "region"
    BOX = "box"


@dataclass
class Groups:
    """Coplanar groups: one surface each. ``g`` groups.

    box : (g, 3) int knot box; region : (g,) int; component : (g,) int
    normal : (g, 3) unit outward normal; origin : (g, 3) a point of the plane
    a, b : (g, 3) frame vectors; to_param : (g, 2, 3) point -> (σ, τ)
    rect : (g, 4) float (σmin, σmax, τmin, τmax); bidegree : (g, 2) int
    poles : PoleSets, ``poles[g]`` (p+1+extra_u, q+1+extra_v, 3) float, the control
        points, u along a, v along b
    u_knots, v_knots : interior knots in u and v (none: a Bézier patch)
    box : -1 on the axes that did not cut the group (region mode)
    """

    box: np.ndarray
    region: np.ndarray
    component: np.ndarray
    normal: np.ndarray
    origin: np.ndarray
    a: np.ndarray
    b: np.ndarray
    to_param: np.ndarray
    rect: np.ndarray
    bidegree: np.ndarray
    poles: interpolation.PoleSets
    u_knots: Knots
    v_knots: Knots

    @property
    def count(self) -> int:
        return len(self.box)

    def knot_vectors(self, g: int) -> tuple[np.ndarray, np.ndarray]:
        """The clamped knot vectors (u, v) of group ``g``."""
        p, q = (int(x) for x in self.bidegree[g])
        return self.u_knots.full(g, p), self.v_knots.full(g, q)

    def evaluate(self, g: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Group ``g``'s surface at parameters: u, v (s,) -> (s, 3)."""
        ku, kv = self.knot_vectors(g)
        return bspline.surface_eval(self.poles[g], ku, kv, tuple(self.bidegree[g]), u, v)

    def uv(self, group: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Surface parameters (u, v) in [0, 1]^2 of pre-image points. (n,), (n, 3) -> (n, 2)"""
        st = np.einsum("nij,nj->ni", self.to_param[group], points - self.origin[group])
        r = self.rect[group]
        return np.stack(
            [(st[:, 0] - r[:, 0]) / (r[:, 1] - r[:, 0]), (st[:, 1] - r[:, 2]) / (r[:, 3] - r[:, 2])], axis=1
        )

    def parameter_area(self) -> np.ndarray:
        """(g,) float: the pre-image area of the unit (u, v) square of each group,
        |du x dv| with du = (σmax - σmin) a, dv = (τmax - τmin) b. The map from (u, v)
        to the group's plane is affine, so a trimming loop enclosing area A in
        (u, v) encloses A times this in the plane."""
        r = self.rect
        return (r[:, 1] - r[:, 0]) * (r[:, 3] - r[:, 2]) * np.linalg.norm(np.cross(self.a, self.b), axis=1)

    def control_point_count(self) -> int:
        nu = self.bidegree[:, 0] + 1 + self.u_knots.extra()
        nv = self.bidegree[:, 1] + 1 + self.v_knots.extra()
        return int((nu * nv).sum())


@dataclass
class Edges:
    """Boundary segments, one per pair of adjacent faces. ``e`` edges.

    ends : (e, 2) int vertex ids, canonical direction (curve parameter 0 -> 1)
    component : (e,) int; degree : (e,) int; poles : PoleSets, ``poles[e]`` (d+1+extra, 3) float
    knots : interior knots where the segment crosses knot planes (none: a Bézier curve)
    """

    ends: np.ndarray
    component: np.ndarray
    degree: np.ndarray
    poles: interpolation.PoleSets
    knots: Knots

    @property
    def count(self) -> int:
        return len(self.ends)

    def evaluate(self, e: int, t: np.ndarray) -> np.ndarray:
        """Edge ``e``'s curve at parameters t (s,) -> (s, 3)."""
        d = int(self.degree[e])
        return bspline.curve_eval(self.poles[e], self.knots.full(e, d), d, t)


@dataclass
class CoreResult:
    """All the core computes. ``loop_edge``/``loop_forward`` follow ``loops.vertices``:
    corner c of a loop runs along edge ``loop_edge[c]``, forward if ``loop_forward[c]``;
    ``loop_uv`` (m, 2) are the corners' surface parameters in their group."""

    mesh: PolygonMesh
    lattice: Lattice
    frames: FrameKind
    patches: PatchMode
    cut: CutMesh
    sub_group: np.ndarray
    groups: Groups
    loops: grouping.Loops
    loop_edge: np.ndarray
    loop_forward: np.ndarray
    loop_uv: np.ndarray
    face_group: np.ndarray
    edges: Edges
    vertex_images: np.ndarray
    timings: dict = field(default_factory=dict)
    #: "exact", or a baseline of :mod:`.baselines` ("vertex", "uniform")
    method: str = "exact"
    #: (p,) int: the planar region of each mesh polygon (None for the baselines)
    polygon_region: np.ndarray | None = None

    @property
    def face_count(self) -> int:
        return len(self.face_group)

    @property
    def image_diagonal(self) -> float:
        """The diagonal of the deformed vertices' bounding box: the scale of every
        relative tolerance and deviation of the output."""
        return float(np.linalg.norm(self.vertex_images.max(axis=0) - self.vertex_images.min(axis=0)))

    def shape_face_order(self) -> np.ndarray:
        """(f,) int: core face ids in the order the B-rep holds them: component by
        component (one shell each), core order within a component."""
        return np.argsort(self.groups.component[self.face_group], kind="stable")

    def statistics(self) -> dict:
        """Counts as the report JSON names them (issue 4). In box mode
        ``sub_polygons`` and ``patches`` are the paper's (Table 2); in region mode
        the pieces after oblique cutting and the B-spline surfaces."""
        big = np.sort(self.groups.bidegree, axis=1)[:, ::-1]  # larger degree first
        hist = {f"{p}x{q}": int(n) for (p, q), n in zip(*np.unique(big, axis=0, return_counts=True))}
        mx = tuple(int(x) for x in big[np.lexsort((big[:, 1], big[:, 0]))[-1]]) if len(big) else (0, 0)
        return {
            "input": {"vertices": int(len(np.unique(self.mesh.indices))), "polygons": self.mesh.polygon_count},
            "method": str(self.method),
            "patch_mode": str(self.patches),
            "sub_polygons": self.cut.count,
            "patches": self.groups.count,
            "interior_knots": int(len(self.groups.u_knots.values) + len(self.groups.v_knots.values)),
            "faces": self.face_count,
            "edges": self.edges.count,
            "control_points": self.groups.control_point_count(),
            "max_bidegree": list(mx),
            "bidegrees": hist,
            "components": int(self.mesh.closed.size),
            "closed_components": int(self.mesh.closed.sum()),
        }


def check_inside(mesh: PolygonMesh, lattice: Lattice) -> np.ndarray:
    """The used vertices, clamped onto the lattice's box where a hair outside.

    Raises :class:`InputError` when the mesh sticks out of the box.
    """
    box = lattice.box
    slack = tol.BOX_SLACK_REL * mesh.diagonal
    used = np.unique(mesh.indices)
    v = mesh.vertices[used]
    low, high = v < box[0] - slack, v > box[1] + slack
    if np.any(low | high):
        i, a = np.argwhere(low | high)[0]
        raise InputError(
            f"the mesh lies outside the lattice's box: vertex {used[i]} has "
            f"{'xyz'[a]} = {v[i, a]:.9g}, the box spans [{box[0, a]:.9g}, {box[1, a]:.9g}]"
        )
    out = mesh.vertices.copy()
    out[used] = np.clip(v, box[0], box[1])
    return out


def deform(
    mesh: PolygonMesh,
    lattice: Lattice,
    frames: FrameKind | str = FrameKind.SKEW,
    patches: PatchMode | str = PatchMode.REGION,
) -> CoreResult:
    """Run the core on a cleaned mesh: every stage of the paper's Fig. 1 before the B-rep."""
    frames, patches = FrameKind(frames), PatchMode(patches)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    diag = mesh.diagonal
    snap = tol.snap_distance(diag)
    vertices = check_inside(mesh, lattice)
    regions = grouping.coplanar_regions(vertices, mesh.indices, mesh.offsets, mesh.component, diag)
    region_mode = patches is PatchMode.REGION
    crossings = _region_crossings(vertices, mesh, regions.region, lattice, snap) if region_mode else None
    fr_region = make_frames(regions.normal, lattice.degree, frames, crossings)
    # region mode: cut by the planes of every axis read off σ (the oblique ones and the
    # σ-only one), so that no face has interior u-knots: Open CASCADE's default
    # integration runs one Gauss rule over u from the face's u-minimum (see
    # occ_impl.brep); the τ-only planes stay interior v-knots
    axes = (fr_region.a != 0)[regions.region] if region_mode else None
    cm = cut(vertices, mesh.indices, mesh.offsets, lattice, snap, axes)
    t1 = time.perf_counter()
    timings["cutting"] = t1 - t0

    sub_region = regions.region[cm.source]
    sub_group, group_region, group_box = grouping.group_sub_polygons(sub_region, cm.box)
    normal = regions.normal[group_region]
    fr = Frames(*(x[group_region] for x in (fr_region.a, fr_region.b, fr_region.to_param, fr_region.bidegree)))
    origin = regions.point[group_region]
    component = mesh.component[_first_of_region(regions.region)][group_region]

    bnd = grouping.boundary_edges(cm.indices, cm.offsets, sub_group)
    g = bnd[:, 2]
    st_from = np.einsum("nij,nj->ni", fr.to_param[g], cm.vertices[bnd[:, 0]] - origin[g])
    st_to = np.einsum("nij,nj->ni", fr.to_param[g], cm.vertices[bnd[:, 1]] - origin[g])
    order, loop_offsets, loop_group = grouping.chain_loops(bnd, np.stack([st_from, st_to], axis=1))

    ngroups = len(group_box)
    rect = np.empty((ngroups, 4))
    rect[:, 0] = rect[:, 2] = np.inf
    rect[:, 1] = rect[:, 3] = -np.inf
    np.minimum.at(rect[:, 0], g, st_from[:, 0])
    np.maximum.at(rect[:, 1], g, st_from[:, 0])
    np.minimum.at(rect[:, 2], g, st_from[:, 1])
    np.maximum.at(rect[:, 3], g, st_from[:, 1])
    if np.any(rect[:, 1] <= rect[:, 0]) or np.any(rect[:, 3] <= rect[:, 2]):
        raise InternalError("a coplanar group has an empty parameter rectangle")

    ob = order
    lg = g[ob]
    loop_uv = np.stack(
        [
            (st_from[ob, 0] - rect[lg, 0]) / (rect[lg, 1] - rect[lg, 0]),
            (st_from[ob, 1] - rect[lg, 2]) / (rect[lg, 3] - rect[lg, 2]),
        ],
        axis=1,
    )
    area = grouping.polygon_areas(loop_uv, loop_offsets)
    face, outer = grouping.assign_faces(area, loop_group, loop_uv, loop_offsets)
    loops = grouping.Loops(bnd[ob, 0], loop_offsets, loop_group, face, outer)
    face_group = loop_group[outer]
    t2 = time.perf_counter()
    timings["grouping"] = t2 - t1

    corner = origin + rect[:, [0]] * fr.a + rect[:, [2]] * fr.b
    du = (rect[:, 1] - rect[:, 0])[:, None] * fr.a
    dv = (rect[:, 3] - rect[:, 2])[:, None] * fr.b
    if region_mode:
        u_knots, v_knots = _surface_knots(lattice, corner, du, dv, fr.bidegree, snap)
    else:  # every plane cut: Bézier patches
        u_knots, v_knots = Knots.empty(ngroups), Knots.empty(ngroups)
    poles = _surface_poles(lattice, corner, du, dv, group_box, fr.bidegree, u_knots, v_knots)
    groups = Groups(
        group_box,
        group_region,
        component,
        normal,
        origin,
        fr.a,
        fr.b,
        fr.to_param,
        rect,
        fr.bidegree,
        poles,
        u_knots,
        v_knots,
    )

    vertex_images = lattice.evaluate(cm.vertices)
    edges, loop_edge, loop_forward = _edges(cm, bnd, ob, groups, lattice, vertex_images, snap)
    t3 = time.perf_counter()
    timings["interpolation"] = t3 - t2
    return CoreResult(
        mesh,
        lattice,
        frames,
        patches,
        cm,
        sub_group,
        groups,
        loops,
        loop_edge,
        loop_forward,
        loop_uv,
        face_group,
        edges,
        vertex_images,
        timings,
        polygon_region=regions.region,
    )


def _region_crossings(
    vertices: np.ndarray, mesh: PolygonMesh, region: np.ndarray, lattice: Lattice, snap: float
) -> np.ndarray:
    """(r, 3) int: how many knot planes of each axis pass through each region's extent
    (farther than ``snap`` inside it)."""
    nreg = int(region.max()) + 1
    corner_region = region[pg.polygon_of_corner(mesh.offsets)]
    p = vertices[mesh.indices]
    lo = np.full((nreg, 3), np.inf)
    hi = np.full((nreg, 3), -np.inf)
    np.minimum.at(lo, corner_region, p)
    np.maximum.at(hi, corner_region, p)
    out = np.empty((nreg, 3), dtype=np.int64)
    for a in range(3):
        b = lattice.breakpoints(a)
        out[:, a] = np.searchsorted(b, hi[:, a] - snap, side="left") - np.searchsorted(b, lo[:, a] + snap, side="right")
    return np.maximum(out, 0)


def _segment_knots(start, delta, degree_of_item, lattice: Lattice, select, snap: float) -> Knots:
    """Interior knots where the lines ``start + t delta``, t in (0, 1), cross the knot
    planes of the axes ``select`` (n, 3) bool allows, with multiplicity
    ``degree - k_axis + 1`` (C^(k_axis - 1) there; see :mod:`.bspline`). A plane
    within ``snap`` of an end along its axis, or crossed closer than
    ``CROSSING_FACTOR`` snap distances to an end, is not crossed: the cut counts that
    end as on the plane (:mod:`.cutting`)."""
    n = len(start)
    items, ts, mults = [], [], []
    for a in range(3):
        rows = np.nonzero(select[:, a] & (delta[:, a] != 0))[0]
        end = start[rows, a] + delta[rows, a]
        lo, hi = np.minimum(start[rows, a], end), np.maximum(start[rows, a], end)
        item, value = bspline.crossings(lo + snap, hi - snap, lattice.breakpoints(a))
        r = rows[item]
        t = (value - start[r, a]) / delta[r, a]
        keep = np.minimum(t, 1.0 - t) * np.linalg.norm(delta[r], axis=1) >= tol.CROSSING_FACTOR * snap
        items.append(r[keep])
        ts.append(t[keep])
        mults.append(degree_of_item[r[keep]] - lattice.degree[a] + 1)
    return bspline.merge_knots(np.concatenate(items), np.concatenate(ts), np.concatenate(mults), n)


def _surface_knots(lattice: Lattice, corner, du, dv, bidegree, snap: float) -> tuple[Knots, Knots]:
    """Knots in u where the planes of σ-only coordinates cross, in v of τ-only ones
    (none for coordinates of oblique axes: those planes cut the region instead)."""
    u_knots = _segment_knots(corner, du, bidegree[:, 0], lattice, dv == 0, snap)
    v_knots = _segment_knots(corner, dv, bidegree[:, 1], lattice, du == 0, snap)
    return u_knots, v_knots


def _surface_poles(lattice: Lattice, corner, du, dv, group_box, bidegree, u_knots: Knots, v_knots: Knots):
    """Bézier patches by Eq. (3)-(4) where a group has no interior knots, B-spline
    surfaces by collocation (:mod:`.bspline`) where it has; batched per shape."""
    ngroups = len(corner)
    poles = interpolation.PoleSets(ngroups)
    eu, ev = u_knots.extra(), v_knots.extra()
    shape = np.concatenate([bidegree, eu[:, None], ev[:, None]], axis=1)
    # the knot box of a Bézier patch: its own where cut, else the one holding its centre
    box = bspline.spans_where_free(lattice, corner + 0.5 * du + 0.5 * dv, group_box)
    for cls in np.unique(shape, axis=0):
        sel = np.nonzero(np.all(shape == cls, axis=1))[0]
        p, q, xu, xv = (int(x) for x in cls)
        if xu == 0 and xv == 0:
            poles.put(sel, interpolation.interpolate_surfaces(lattice, corner[sel], du[sel], dv[sel], box[sel], (p, q)))
        else:
            ku = np.stack([u_knots.full(i, p) for i in sel.tolist()])
            kv = np.stack([v_knots.full(i, q) for i in sel.tolist()])
            poles.put(
                sel,
                bspline.interpolate_spline_surfaces(
                    lattice, corner[sel], du[sel], dv[sel], group_box[sel], (p, q), ku, kv
                ),
            )
    return poles


def _first_of_region(region: np.ndarray) -> np.ndarray:
    """(r,) int: one input polygon of each region."""
    first = np.empty(int(region.max()) + 1, dtype=np.int64)
    first[region[::-1]] = np.arange(len(region))[::-1]
    return first


def _edges(cm: CutMesh, bnd, order, groups: Groups, lattice: Lattice, vertex_images, snap: float):
    """One exact curve per undirected boundary segment (note 6), shared by both faces:
    a Bézier curve in one knot box, a B-spline curve where the segment crosses knot
    planes that cut neither face (region mode)."""
    lo = np.minimum(bnd[:, 0], bnd[:, 1])
    hi = np.maximum(bnd[:, 0], bnd[:, 1])
    comp = groups.component[bnd[:, 2]]
    key = np.stack([comp, lo, hi], axis=1)
    ukey, first, inv = pg.unique_rows(key)
    ends = ukey[:, 1:]
    a, b = cm.vertices[ends[:, 0]], cm.vertices[ends[:, 1]]
    fixed = groups.box[bnd[first, 2]]
    box = bspline.spans_where_free(lattice, 0.5 * (a + b), fixed)  # uncut axes: the midpoint's box
    degree = ((a != b) * np.asarray(lattice.degree)).sum(axis=1)
    knots = _segment_knots(a, b - a, degree, lattice, fixed < 0, snap)
    extra = knots.extra()
    poles = interpolation.PoleSets(len(ends))
    for d, x in np.unique(np.stack([degree, extra], axis=1), axis=0).tolist():
        sel = np.nonzero((degree == d) & (extra == x))[0]
        ia, ib = vertex_images[ends[sel, 0]], vertex_images[ends[sel, 1]]
        if x == 0:
            poles.put(sel, interpolation.interpolate_segments(lattice, a[sel], b[sel], box[sel], d, ia, ib))
        else:
            kv = np.stack([knots.full(i, d) for i in sel.tolist()])
            poles.put(sel, bspline.interpolate_spline_segments(lattice, a[sel], b[sel], fixed[sel], d, kv, ia, ib))
    edges = Edges(ends, ukey[:, 0], degree, poles, knots)
    loop_edge = inv[order]
    loop_forward = bnd[order, 0] == lo[order]
    return edges, loop_edge, loop_forward


def sub_polygon_uv(result: CoreResult) -> np.ndarray:
    """(m, 2) float: surface parameters of every sub-polygon corner in its group."""
    grp = result.sub_group[pg.polygon_of_corner(result.cut.offsets)]
    return result.groups.uv(grp, result.cut.vertices[result.cut.indices])
