"""Stage 5: faces. The cut pieces of each region in each knot box form a group (one
surface); its boundary chains into loops; each outer loop with its holes is a face
(paper Sect. 3.3.2-3.3.3).

A group's plane is parametrized by its region's frame (:mod:`.surface_frames`):
``x = origin + σ a + τ b``, and its surface by (u, v) in [0, 1]^2 over the group's
parameter rectangle ``[σmin, σmax] × [τmin, τmax]``. This stage fixes those
rectangles, the loops' corners in (u, v), and which face each piece lies in.

Owns: :class:`Faces`, :class:`Groups`, :func:`make_faces` (stage 5). Layer ``core``: may
import base, ``geometry``, ``io``, ``mesh`` and the core stages that run before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InternalError
from ..geometry import placement
from ..geometry import polygons as pg
from ..geometry.lattice import Lattice
from . import loops as grouping
from .cutting import CutMesh
from .loops import Loops
from .regions import Regions
from .surface_frames import Frames


@dataclass(frozen=True, kw_only=True)
class Groups:
    """``g`` coplanar groups, one surface each.

    box : (g, 3) int knot box, -1 on the axes that did not cut the group (region mode)
    region, component : (g,) int
    normal : (g, 3) unit outward normal; origin : (g, 3) a point of the plane
    a, b : (g, 3) frame vectors; to_param : (g, 2, 3) point -> (σ, τ)
    rect : (g, 4) float (σmin, σmax, τmin, τmax); bidegree : (g, 2) int, u along a, v along b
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

    @property
    def count(self) -> int:
        return len(self.box)

    def sides(self, about: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The parameter rectangles in space: (corner, du, dv), each (g, 3), with
        surface point (u, v) at ``corner + u du + v dv``; ``corner`` as an offset from
        the point ``about`` (3,) if given (docs/design.md, "Placement")."""
        r = self.rect
        origin = self.origin if about is None else placement.shift(self.origin, -about)
        corner = origin + r[:, [0]] * self.a + r[:, [2]] * self.b
        return corner, (r[:, 1] - r[:, 0])[:, None] * self.a, (r[:, 3] - r[:, 2])[:, None] * self.b

    def uv(self, group: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Surface parameters (u, v) of pre-image points: group (n,), points (n, 3) -> (n, 2)."""
        st = np.einsum("nij,nj->ni", self.to_param[group], points - self.origin[group])
        r = self.rect[group]
        return np.stack(
            [(st[:, 0] - r[:, 0]) / (r[:, 1] - r[:, 0]), (st[:, 1] - r[:, 2]) / (r[:, 3] - r[:, 2])], axis=1
        )

    def parameter_area(self) -> np.ndarray:
        """(g,) float: the pre-image area of the unit (u, v) square of each group,
        |du x dv|. The map from (u, v) to the group's plane is affine, so a trimming
        loop enclosing area A in (u, v) encloses A times this in the plane."""
        r = self.rect
        return (r[:, 1] - r[:, 0]) * (r[:, 3] - r[:, 2]) * np.linalg.norm(np.cross(self.a, self.b), axis=1)


@dataclass(frozen=True, kw_only=True)
class Faces:
    """The groups, their loops and faces. ``q`` pieces, ``b`` boundary segments.

    sub_group : (q,) int, the group of each cut piece; sub_face : (q,) int, its face
    boundary : (b, 3) int rows (from, to, group): piece edges on a group's boundary
    loop_order : (b,) int, ``boundary[loop_order]`` runs along the loops, corner by corner
    loops : the loops (:class:`loops.Loops`, corners in ``loop_order``)
    loop_uv : (b, 2) float, each loop corner's surface parameters in its group
    face_group : (f,) int, the group of each face
    off_plane : (b,) bool, the loop corners off their group's plane (a point the weld
        moved, or an input vertex of a region merged by its polygons' mean offset),
        whose parameters are those of the nearest point of the plane
    flat : how far a point may be off a group's plane and count as on it
    """

    groups: Groups
    sub_group: np.ndarray
    sub_face: np.ndarray
    boundary: np.ndarray
    loop_order: np.ndarray
    loops: Loops
    loop_uv: np.ndarray
    face_group: np.ndarray
    off_plane: np.ndarray | None = None
    flat: float = np.inf

    def onto_planes(self, points: np.ndarray, group: np.ndarray) -> np.ndarray:
        """points (n, 3) moved onto the planes of their groups (n,) (:func:`onto_planes`)."""
        return onto_planes(points, self.groups.origin[group], self.groups.normal[group], self.flat)[0]

    @classmethod
    def one_per_polygon(cls, groups: Groups, indices: np.ndarray, offsets: np.ndarray, loop_uv) -> Faces:
        """Each polygon its own group, outer loop and face (the baselines): no
        holes, every polygon edge on a boundary. loop_uv : (m, 2) per corner."""
        n = len(offsets) - 1
        ids = np.arange(n)
        edges = pg.directed_edges(indices, offsets)
        return cls(
            groups=groups,
            sub_group=ids,
            sub_face=ids,
            boundary=np.stack([edges[:, 0], edges[:, 1], pg.polygon_of_corner(offsets)], axis=1),
            loop_order=np.arange(len(indices)),
            loops=Loops(indices, offsets, ids, ids, np.ones(n, dtype=bool)),
            loop_uv=loop_uv,
            face_group=ids,
        )

    @property
    def count(self) -> int:
        return len(self.face_group)


def make_faces(
    cut: CutMesh,
    regions: Regions,
    frames: Frames,
    min_side: float = 0.0,
    lattice: Lattice | None = None,
    flat: float = np.inf,
    knotted: bool = False,
) -> Faces:
    """Group the cut pieces, fix each group's parameter rectangle, chain the loops
    and assign them to faces. ``frames`` : one per region; ``min_side`` : the
    shortest side a rectangle may have in space, within ``lattice``'s box and, for
    ``knotted`` surfaces (region mode), along u within its knot box on the axes that
    cut it (:func:`widen_thin_rectangles`); ``flat`` : how far a corner may be off
    its group's plane and still count as on it."""
    sub_group, group_region, group_box = grouping.group_sub_polygons(regions.region[cut.source], cut.box)
    origin = regions.point[group_region]
    to_param = frames.to_param[group_region]

    bnd = grouping.boundary_edges(cut.indices, cut.offsets, sub_group)
    g = bnd[:, 2]
    # a corner off its group's plane (by more than ``flat``) takes the parameters of
    # its nearest point there: the frame's own projection runs along a lattice axis,
    # and for a sliver narrower than the offset it can turn the loop over
    normal = regions.normal[group_region]
    p_from, off_from = onto_planes(cut.vertices[bnd[:, 0]], origin[g], normal[g], flat)
    p_to = onto_planes(cut.vertices[bnd[:, 1]], origin[g], normal[g], flat)[0]
    st_from = np.einsum("nij,nj->ni", to_param[g], p_from - origin[g])
    st_to = np.einsum("nij,nj->ni", to_param[g], p_to - origin[g])
    order, loop_offsets, loop_group = grouping.chain_loops(bnd, np.stack([st_from, st_to], axis=1))

    rect = _parameter_rectangles(g, st_from, len(group_box))
    growth = _growth_bounds(group_box, lattice, knotted)
    rect = widen_thin_rectangles(rect, origin, frames.a[group_region], frames.b[group_region], min_side, growth)
    groups = Groups(
        box=group_box,
        region=group_region,
        component=regions.component[group_region],
        normal=regions.normal[group_region],
        origin=origin,
        a=frames.a[group_region],
        b=frames.b[group_region],
        to_param=to_param,
        rect=rect,
        bidegree=frames.bidegree[group_region],
    )

    lg, st = g[order], st_from[order]
    loop_uv = np.stack(
        [
            (st[:, 0] - rect[lg, 0]) / (rect[lg, 1] - rect[lg, 0]),
            (st[:, 1] - rect[lg, 2]) / (rect[lg, 3] - rect[lg, 2]),
        ],
        axis=1,
    )
    area = grouping.polygon_areas(loop_uv, loop_offsets)
    face, outer = grouping.assign_faces(area, loop_group, loop_uv, loop_offsets)
    loops = Loops(bnd[order, 0], loop_offsets, loop_group, face, outer)
    return Faces(
        groups=groups,
        sub_group=sub_group,
        sub_face=face_of_pieces(cut, groups, sub_group, loops, loop_uv),
        boundary=bnd,
        loop_order=order,
        loops=loops,
        loop_uv=loop_uv,
        face_group=loop_group[outer],
        off_plane=off_from[order],
        flat=flat,
    )


def _parameter_rectangles(group: np.ndarray, st: np.ndarray, count: int) -> np.ndarray:
    """(count, 4) float [s_min, s_max, t_min, t_max]: each group's box of the (s, t)
    (b, 2) of its boundary corners (``group`` (b,) int). Raises :class:`InternalError`
    where one is empty."""
    rect = np.empty((count, 4))
    rect[:, 0] = rect[:, 2] = np.inf
    rect[:, 1] = rect[:, 3] = -np.inf
    np.minimum.at(rect[:, 0], group, st[:, 0])
    np.maximum.at(rect[:, 1], group, st[:, 0])
    np.minimum.at(rect[:, 2], group, st[:, 1])
    np.maximum.at(rect[:, 3], group, st[:, 1])
    if np.any(rect[:, 1] <= rect[:, 0]) or np.any(rect[:, 3] <= rect[:, 2]):
        raise InternalError("a coplanar group has an empty parameter rectangle")
    return rect


def _growth_bounds(group_box: np.ndarray, lattice: Lattice | None, knotted: bool) -> tuple[np.ndarray, np.ndarray]:
    """(u_bounds, bounds), each (g, 2, 3) float: where a group's rectangle may grow
    (:func:`widen_thin_rectangles`): the lattice's box, and along u for ``knotted``
    surfaces also the knot box of the axes that cut the group (``group_box`` (g, 3))."""
    bounds = np.tile(np.array([[-np.inf] * 3, [np.inf] * 3]), (len(group_box), 1, 1))
    if lattice is not None:
        bounds[:] = lattice.box
    u_bounds = bounds.copy()
    if lattice is not None and knotted:
        for a in range(3):
            cut_here = group_box[:, a] >= 0
            t = lattice.knots[a]
            u_bounds[cut_here, 0, a] = t[group_box[cut_here, a]]
            u_bounds[cut_here, 1, a] = t[group_box[cut_here, a] + 1]
    return u_bounds, bounds


def onto_planes(points: np.ndarray, origin: np.ndarray, normal: np.ndarray, flat: float):
    """points (n, 3) moved onto the planes through ``origin`` (n, 3) with unit
    ``normal`` (n, 3) where farther off than ``flat``: the nearest point there, the
    others bit for bit. Returns (points (n, 3), off (n,) bool)."""
    d = np.einsum("ij,ij->i", points - origin, normal)
    off = np.abs(d) > flat
    out = points.copy()
    out[off] -= d[off, None] * normal[off]
    return out, off


def widen_thin_rectangles(
    rect: np.ndarray,
    origin: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    min_side: float,
    bounds: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """Parameter rectangles widened where a side is shorter than ``min_side`` in
    space: the same surface over a larger domain, its face unchanged. Open CASCADE's
    STEP reader takes a surface whose opposite boundaries lie within its precision
    of each other as closed and makes it periodic, which moves it by up to that much
    (a sliver 1.7e-7 wide, its face's area changed by a quarter; docs/design.md,
    "Open CASCADE facts"). A rectangle grows about its centre, but not out of its
    ``bounds`` along u and along v (the lattice's box, where a B-spline surface's
    knots end; along u in region mode also the knot box of the axes that cut it,
    whose planes would be u-knots, which region mode keeps out of faces): where
    one side has no room the other takes the rest.

    rect : (g, 4) float (σmin, σmax, τmin, τmax) of points ``origin + σ a + τ b``;
    origin, a, b : (g, 3) float, local; bounds : two (g, 2, 3) float, low and high
    corners for widening along u and along v
    """
    rect = rect.copy()
    for lo, along, across, box in ((0, a, b, bounds[0]), (2, b, a, bounds[1])):
        need = min_side / np.linalg.norm(along, axis=1) - (rect[:, lo + 1] - rect[:, lo])
        short = np.nonzero(need > 0)[0]
        if len(short) == 0:
            continue
        t = rect[short][:, [2, 3] if lo == 0 else [0, 1]]  # the other coordinate's ends
        base = origin[short, None, :] + t[:, :, None] * across[short, None, :]  # (s, 2, 3)
        step = along[short, None, :]
        room = []
        for end, sign in ((lo, -1.0), (lo + 1, 1.0)):
            ends = base + rect[short, end, None, None] * step  # the side's two corners
            move = sign * step  # where a unit of widening takes them
            with np.errstate(divide="ignore", invalid="ignore"):
                limit = np.where(
                    move > 0,
                    (box[short, None, 1] - ends) / move,
                    np.where(move < 0, (box[short, None, 0] - ends) / move, np.inf),
                )
            room.append(np.maximum(limit.min(axis=(1, 2)), 0.0))
        below = np.minimum(0.5 * need[short], room[0])
        above = np.minimum(need[short] - below, room[1])
        below = np.minimum(need[short] - above, room[0])
        rect[short, lo] -= below
        rect[short, lo + 1] += above
    return rect


def face_of_pieces(cut: CutMesh, groups: Groups, sub_group: np.ndarray, loops: Loops, loop_uv) -> np.ndarray:
    """(q,) int: the face each cut piece lies in: its group's face where the group
    has one, else the face whose outer loop holds the piece's centroid (a loop per
    piece of such groups, which are few)."""
    face = np.full(cut.count, -1)
    group_faces = np.bincount(loops.group[loops.outer], minlength=groups.count)
    single = group_faces[sub_group] == 1
    face_of_group = np.full(groups.count, -1)
    face_of_group[loops.group[loops.outer]] = loops.face[loops.outer]
    face[single] = face_of_group[sub_group[single]]
    if np.any(~single):
        size = pg.sizes(cut.offsets)
        centroid = np.add.reduceat(cut.vertices[cut.indices], cut.offsets[:-1], axis=0) / size[:, None]
        uv_c = groups.uv(sub_group, centroid)
        outer_ids = np.nonzero(loops.outer)[0]
        for s in np.nonzero(~single)[0]:
            for lid in outer_ids[loops.group[outer_ids] == sub_group[s]]:
                if grouping.point_in_polygon(uv_c[s], loop_uv[loops.offsets[lid] : loops.offsets[lid + 1]]):
                    face[s] = loops.face[lid]
                    break
    return face
