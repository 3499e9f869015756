"""The lattice's box: the mesh in the lattice's local coordinates.

The core works in the lattice's local coordinates (paper Sect. 3.1), where the
knot planes are coordinate planes, whatever the lattice's frame (a rotated or
sheared box); control points, and so every image, stay in world coordinates.
A mesh that reaches outside the box is first given a lattice extended over it,
the identity outside (:func:`lattice_over`); then every vertex is inside.

Owns: the mesh in local coordinates (stage 1: clamp), the run's tolerances
(:func:`run_tolerances`), :func:`lattice_over`, box texts. Layer ``core``: may
import base, ``geometry``, ``io``, ``mesh`` and the core stages that run before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from ..errors import GeometryError, InputError
from ..geometry.lattice import Lattice, greville
from ..mesh.polygon_mesh import PolygonMesh


def run_tolerances(mesh: PolygonMesh, lattice: Lattice) -> tol.RunTolerances:
    """The tolerances of a run on ``mesh`` in ``lattice`` (:class:`.tolerances.RunTolerances`):
    the mesh's diagonal, and the frame's smallest scale that turns world lengths into
    local ones (``Frame.min_scale``)."""
    return tol.RunTolerances.of(mesh.diagonal, lattice.frame.min_scale)


def clamp_to_box(mesh: PolygonMesh, lattice: Lattice, lengths: tol.RunTolerances | None = None) -> np.ndarray:
    """(n, 3) float: the mesh's vertices in the lattice's local coordinates, the used
    ones clamped onto the lattice's box where they stick out by at most
    ``BOX_SLACK_REL`` of the diagonal (``lengths.local_box_slack``; by default the
    run's, :func:`run_tolerances`).

    Raises :class:`InputError` naming the first vertex farther out.
    """
    box = lattice.box
    slack = (lengths or run_tolerances(mesh, lattice)).local_box_slack
    used = np.unique(mesh.indices)
    local = lattice.frame.to_local(mesh.vertices)
    v = local[used]
    low, high = v < box[0] - slack, v > box[1] + slack
    if np.any(low | high):
        i, a = np.argwhere(low | high)[0]
        raise InputError(
            f"the mesh lies outside the lattice's box: vertex {used[i]} has "
            f"{_axis_name(lattice, a)} = {v[i, a]:.9g}, the box spans [{box[0, a]:.9g}, {box[1, a]:.9g}] "
            "(this lattice must hold the whole mesh)"
        )
    out = local.copy()
    out[used] = np.clip(v, box[0], box[1])
    return out


def _axis_name(lattice: Lattice, axis: int) -> str:
    """x, y, z for an axis-aligned lattice; the local u, v, w for an oriented one."""
    return ("xyz" if lattice.frame.is_identity else "uvw")[axis]


def area_factor(lattice: Lattice, normal: np.ndarray) -> np.ndarray:
    """(g,) float: world area per local area of planes with local unit normals
    ``normal`` (g, 3): |cof(L) n| for the frame's linear map L (1 for a rotation)."""
    lin = lattice.frame.axes.T  # column a: the world vector of local axis a
    cof = np.linalg.det(lin) * np.linalg.inv(lin).T
    return np.linalg.norm(normal @ cof.T, axis=1)


#: The box faces, named by local axis and side.
FACE_NAMES = ("u-", "u+", "v-", "v+", "w-", "w+")


@dataclass(frozen=True, kw_only=True)
class OverMesh:
    """A lattice extended over the whole mesh (:func:`lattice_over`).

    lattice : the extended lattice (the given one where the mesh lies inside its box)
    given : the lattice as given
    continuity : {face name: r} for each box face the mesh crosses: the deformation
        is C^r across it (r + 1 layers of control points at their identity place)
    """

    lattice: Lattice
    given: Lattice
    continuity: dict


def lattice_over(mesh: PolygonMesh, lattice: Lattice, lengths: tol.RunTolerances | None = None) -> OverMesh:
    """The lattice over a mesh that may reach outside its box, where points stay
    where they are (PyGeM's rule): each crossed side of the box gets one more knot
    span reaching the mesh, its knot at the box face repeated k times (C^0 there at
    least), with control points at their identity place, so the volume is the
    identity outside the box and the given one inside (docs/design.md, "Lattices
    over part of a model").

    Raises :class:`GeometryError` where the mesh crosses a box face whose layer of
    control points is not at its identity place (the model would tear there), and
    :class:`InputError` where the box does not touch the mesh (nothing would move).
    ``lengths`` : the run's tolerances (by default :func:`run_tolerances`).
    """
    local = lattice.frame.to_local(mesh.vertices[np.unique(mesh.indices)])
    box = lattice.box
    slack = (lengths or run_tolerances(mesh, lattice)).local_box_slack
    if not np.any(
        triangles_meet_box(lattice.frame.to_local(mesh.vertices)[mesh.triangles()], box + [[-slack], [slack]])
    ):
        raise InputError(
            f"the lattice's box {world_box_text(lattice)} does not touch the mesh, which spans "
            f"{_span_text(mesh.bounds)}: the lattice would deform none of it; put the box over the part to deform"
        )
    below, above = local.min(axis=0) < box[0] - slack, local.max(axis=0) > box[1] + slack
    if not np.any(below | above):
        return OverMesh(lattice=lattice, given=lattice, continuity={})
    at_home = ~moved_control_points(lattice)
    continuity = {}
    for a in range(3):
        for side, crossed in ((0, below[a]), (1, above[a])):
            if not crossed:
                continue
            layers = np.moveaxis(at_home, a, 0)
            if side:
                layers = layers[::-1]
            home = np.all(layers.reshape(len(layers), -1), axis=1)
            name = FACE_NAMES[2 * a + side]
            if not home[0]:
                moved = np.argwhere(~layers[0])[:3]
                ids = [_index(a, side, lattice.counts[a], m) for m in moved.tolist()]
                raise GeometryError(
                    f"the mesh crosses the lattice's box face {name} but control points {', '.join(ids)} on it "
                    "are moved: the model would tear there (keep that face's control points in place)"
                )
            continuity[name] = int(np.argmin(home)) - 1 if not np.all(home) else len(home) - 1
    degree, knots, cp = lattice.degree, list(lattice.knots), lattice.control_points
    ext_lo, ext_hi = local.min(axis=0), local.max(axis=0)
    for a in range(3):
        k, t = degree[a], knots[a]
        if below[a]:
            t = np.concatenate([np.full(k + 1, ext_lo[a]), t[1:]])
        if above[a]:
            t = np.concatenate([t[:-1], np.full(k + 1, ext_hi[a])])
        knots[a] = t
    extended = identity_net(
        Lattice(
            degree, tuple(knots), np.zeros((*[len(t) - k - 1 for t, k in zip(knots, degree)], 3)), frame=lattice.frame
        )
    )
    start = [degree[a] if below[a] else 0 for a in range(3)]
    inner = tuple(slice(s, s + n) for s, n in zip(start, lattice.counts))
    extended[inner] = cp
    return OverMesh(
        lattice=Lattice(degree, tuple(knots), extended, frame=lattice.frame), given=lattice, continuity=continuity
    )


def triangles_meet_box(triangles: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Which triangles meet a closed axis-aligned box (touching counts): the
    separating-axis test of Akenine-Möller (2001, "Fast 3D triangle-box overlap
    testing"): the box's three axes, the triangle's normal and the nine cross
    products of box axes and triangle edges.

    triangles : (t, 3, 3) float; box : (2, 3) float [min, max] -> (t,) bool
    """
    centre, half = 0.5 * (box[0] + box[1]), 0.5 * (box[1] - box[0])
    v = np.asarray(triangles, dtype=float) - centre  # the box centred at the origin
    meet = np.all((v.min(axis=1) <= half) & (v.max(axis=1) >= -half), axis=1)  # the box's axes
    edges = np.roll(v, -1, axis=1) - v  # (t, 3, 3): edge k from corner k
    axes = [np.cross(edges[:, 0], edges[:, 1])]  # the normal
    axes += [np.cross(np.eye(3)[a], edges[:, k]) for a in range(3) for k in range(3)]
    for axis in axes:  # (t, 3)
        p = np.einsum("tkc,tc->tk", v, axis)
        r = np.abs(axis) @ half
        meet &= (p.min(axis=1) <= r) & (p.max(axis=1) >= -r)
    return meet


def world_box_text(lattice: Lattice) -> str:
    """The lattice's box in world coordinates, for a message: its span per world axis
    where it is axis-aligned, else its origin corner and the opposite one."""
    lo, hi = lattice.frame.to_world(lattice.box)
    if np.array_equal(lattice.frame.axes, np.eye(3)):
        return _span_text(np.array([lo, hi]))
    return "from corner ({}) to corner ({}) (rotated)".format(
        ", ".join(f"{x:.6g}" for x in lo), ", ".join(f"{x:.6g}" for x in hi)
    )


def _span_text(bounds: np.ndarray) -> str:
    """x 0..1, y 0..2, z -1..1 of a (2, 3) [min, max]."""
    return ", ".join(f"{name} {lo:.6g}..{hi:.6g}" for name, lo, hi in zip("xyz", bounds[0], bounds[1]))


def box_diagonal(lattice: Lattice) -> float:
    """The diagonal of the lattice's box, in world coordinates."""
    box = lattice.box
    return float(np.linalg.norm(lattice.frame.to_world(box[1]) - lattice.frame.to_world(box[0])))


def moved_control_points(lattice: Lattice) -> np.ndarray:
    """(nu, nv, nw) bool: the control points away from their identity place (by more
    than ``BOX_FACE_IDENTITY_REL`` of the box diagonal and than the rounding of their
    coordinates, ``tolerances.rounding``)."""
    home = identity_net(lattice)
    distance = np.linalg.norm(lattice.control_points - home, axis=3)
    return distance > max(tol.BOX_FACE_IDENTITY_REL * box_diagonal(lattice), tol.rounding(home))


def identity_net(lattice: Lattice) -> np.ndarray:
    """(nu, nv, nw, 3) float: where each control point sits in the identity
    lattice of the same knots and frame (Greville abscissae, mapped to world)."""
    g = [greville(t, k) for t, k in zip(lattice.knots, lattice.degree)]
    return lattice.frame.to_world(np.stack(np.meshgrid(*g, indexing="ij"), axis=-1))


def _index(axis: int, side: int, count: int, rest: list[int]) -> str:
    """[i][j][k] of a control point on a box face, from its indices on the face."""
    idx = list(rest)
    idx.insert(axis, count - 1 if side else 0)
    return "[{}][{}][{}]".format(*idx)
