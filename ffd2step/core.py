"""The exact FFD core: the paper's Fig. 1 pipeline up to Bézier patches and edges.

mesh -> cutting by knot planes (:mod:`.cutting`, Sect. 3.2) -> coplanar groups per
knot box and their loops (:mod:`.grouping`, Sect. 3.3.2) -> frames and bidegrees
(:mod:`.frames`, Sect. 3.3.3) -> control points by interpolation and exact edge
curves (:mod:`.interpolation`, Sect. 3.4). Pure numpy; the B-rep is built from a
:class:`CoreResult` by :mod:`ffd2step.occ_impl`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import grouping, interpolation
from . import polygons as pg
from . import tolerances as tol
from .cutting import CutMesh, cut
from .errors import GeometryError, InputError
from .frames import FrameKind, make_frames
from .lattice import Lattice
from .mesh import PolygonMesh


@dataclass
class Groups:
    """Coplanar groups: one surface each. ``g`` groups.

    box : (g, 3) int knot box; region : (g,) int; component : (g,) int
    normal : (g, 3) unit outward normal; origin : (g, 3) a point of the plane
    a, b : (g, 3) frame vectors; to_param : (g, 2, 3) point -> (σ, τ)
    rect : (g, 4) float (σmin, σmax, τmin, τmax); bidegree : (g, 2) int
    poles : PoleSets, ``poles[g]`` (p+1, q+1, 3) float, the Bézier control points, u along a, v along b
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

    @property
    def count(self) -> int:
        return len(self.box)

    def uv(self, group: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Surface parameters (u, v) in [0, 1]^2 of pre-image points. (n,), (n, 3) -> (n, 2)"""
        st = np.einsum("nij,nj->ni", self.to_param[group], points - self.origin[group])
        r = self.rect[group]
        return np.stack(
            [(st[:, 0] - r[:, 0]) / (r[:, 1] - r[:, 0]), (st[:, 1] - r[:, 2]) / (r[:, 3] - r[:, 2])], axis=1
        )

    def control_point_count(self) -> int:
        return int(np.prod(self.bidegree + 1, axis=1).sum())


@dataclass
class Edges:
    """Boundary segments, one per pair of adjacent faces. ``e`` edges.

    ends : (e, 2) int vertex ids, canonical direction (curve parameter 0 -> 1)
    component : (e,) int; degree : (e,) int; poles : PoleSets, ``poles[e]`` (d+1, 3) float
    """

    ends: np.ndarray
    component: np.ndarray
    degree: np.ndarray
    poles: interpolation.PoleSets

    @property
    def count(self) -> int:
        return len(self.ends)


@dataclass
class CoreResult:
    """All the core computes. ``loop_edge``/``loop_forward`` follow ``loops.vertices``:
    corner c of a loop runs along edge ``loop_edge[c]``, forward if ``loop_forward[c]``;
    ``loop_uv`` (m, 2) are the corners' surface parameters in their group."""

    mesh: PolygonMesh
    lattice: Lattice
    frames: FrameKind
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

    @property
    def face_count(self) -> int:
        return len(self.face_group)

    def shape_face_order(self) -> np.ndarray:
        """(f,) int: core face ids in the order the B-rep holds them: component by
        component (one shell each), core order within a component."""
        return np.argsort(self.groups.component[self.face_group], kind="stable")

    def statistics(self) -> dict:
        """Counts as the report JSON names them (issue 4)."""
        big = np.sort(self.groups.bidegree, axis=1)[:, ::-1]  # larger degree first
        hist = {f"{p}x{q}": int(n) for (p, q), n in zip(*np.unique(big, axis=0, return_counts=True))}
        mx = tuple(int(x) for x in big[np.lexsort((big[:, 1], big[:, 0]))[-1]]) if len(big) else (0, 0)
        return {
            "input": {"vertices": int(len(np.unique(self.mesh.indices))), "polygons": self.mesh.polygon_count},
            "sub_polygons": self.cut.count,
            "patches": self.groups.count,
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


def deform(mesh: PolygonMesh, lattice: Lattice, frames: FrameKind | str = FrameKind.SKEW) -> CoreResult:
    """Run the core on a cleaned mesh: every stage of the paper's Fig. 1 before the B-rep."""
    frames = FrameKind(frames)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    diag = mesh.diagonal
    vertices = check_inside(mesh, lattice)
    cm = cut(vertices, mesh.indices, mesh.offsets, lattice, tol.snap_distance(diag))
    t1 = time.perf_counter()
    timings["cutting"] = t1 - t0

    regions = grouping.coplanar_regions(cm.vertices, mesh.indices, mesh.offsets, mesh.component, diag)
    sub_region = regions.region[cm.source]
    sub_group, group_region, group_box = grouping.group_sub_polygons(sub_region, cm.box)
    normal = regions.normal[group_region]
    fr = make_frames(normal, lattice.degree, frames)
    origin = regions.point[group_region]
    component = mesh.component[_first_of_region(regions.region)][group_region]

    bnd = grouping.boundary_edges(cm.indices, cm.offsets, sub_group, len(cm.vertices))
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
        raise GeometryError("a coplanar group has an empty parameter rectangle")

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
    poles = interpolation.PoleSets(ngroups)
    for bd in np.unique(fr.bidegree, axis=0):
        sel = np.nonzero(np.all(fr.bidegree == bd, axis=1))[0]
        poles.put(
            sel, interpolation.interpolate_surfaces(lattice, corner[sel], du[sel], dv[sel], group_box[sel], tuple(bd))
        )
    groups = Groups(
        group_box, group_region, component, normal, origin, fr.a, fr.b, fr.to_param, rect, fr.bidegree, poles
    )

    vertex_images = lattice.evaluate(cm.vertices)
    edges, loop_edge, loop_forward = _edges(cm, bnd, ob, groups, lattice, vertex_images)
    t3 = time.perf_counter()
    timings["interpolation"] = t3 - t2
    return CoreResult(
        mesh,
        lattice,
        frames,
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
    )


def _first_of_region(region: np.ndarray) -> np.ndarray:
    """(r,) int: one input polygon of each region."""
    first = np.empty(int(region.max()) + 1, dtype=np.int64)
    first[region[::-1]] = np.arange(len(region))[::-1]
    return first


def _edges(cm: CutMesh, bnd, order, groups: Groups, lattice: Lattice, vertex_images):
    """One exact curve per undirected boundary segment (note 6), shared by both faces."""
    lo = np.minimum(bnd[:, 0], bnd[:, 1])
    hi = np.maximum(bnd[:, 0], bnd[:, 1])
    comp = groups.component[bnd[:, 2]]
    key = np.stack([comp, lo, hi], axis=1)
    ukey, first, inv = pg.unique_rows(key)
    ends = ukey[:, 1:]
    box = groups.box[bnd[first, 2]]
    a, b = cm.vertices[ends[:, 0]], cm.vertices[ends[:, 1]]
    degree = ((a != b) * np.asarray(lattice.degree)).sum(axis=1)
    poles = interpolation.PoleSets(len(ends))
    for d in np.unique(degree):
        sel = np.nonzero(degree == d)[0]
        ia, ib = vertex_images[ends[sel, 0]], vertex_images[ends[sel, 1]]
        poles.put(sel, interpolation.interpolate_segments(lattice, a[sel], b[sel], box[sel], int(d), ia, ib))
    edges = Edges(ends, ukey[:, 0], degree, poles)
    loop_edge = inv[order]
    loop_forward = bnd[order, 0] == lo[order]
    return edges, loop_edge, loop_forward


def sub_polygon_uv(result: CoreResult) -> np.ndarray:
    """(m, 2) float: surface parameters of every sub-polygon corner in its group."""
    grp = result.sub_group[pg.polygon_of_corner(result.cut.offsets)]
    return result.groups.uv(grp, result.cut.vertices[result.cut.indices])
