"""Where the lattice folds or collapses the mesh: checked on the mesh, not in the box.

The image of a surface point x with unit normal n under the lattice R has the area
element ``|cof(J) n|`` (J = dR/dx, cof(J) n = (J a) x (J b) for an orthonormal a, b
with a x b = n), and ``det J`` says whether R keeps the orientation of space there
(``docs/design.md``, "Folds and collapses"):

- ``det J < 0`` at a point of the mesh: the lattice turns the solid inside out
  there, so its image of the surface folds over and intersects itself (a fold);
- ``|cof(J) n|`` near 0: the face's image has no area there (a collapse: a taper
  to 0, coincident control points); no valid B-rep face can carry it.

Both are evaluated at every corner of every mesh polygon and at random points
inside the polygons, from the cleaned mesh and the lattice alone; on a CAD part at
random points of its faces, through their own surfaces.

Owns: :class:`ImageHealth`, :func:`image_health`, :class:`PointsFold`,
:func:`fold_on_points`, :class:`PointsCollapse`, :func:`collapse_on_points`. Layer
``checks``: may import base, ``geometry``, ``io``, ``mesh``, ``core``, ``cad``,
``occ_impl`` and ``checks``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from ..geometry import polygons as pg
from ..geometry.lattice import Lattice
from ..mesh.polygon_mesh import PolygonMesh


@dataclass(frozen=True, kw_only=True)
class ImageHealth:
    """What the lattice does to the mesh's neighbourhood.

    min_jacobian : smallest det J over the points (the identity gives 1)
    fold_point : (3,) float, the mesh point where det J is smallest
    min_stretch : smallest area element |cof(J) n| relative to the median one
    collapse_point : (3,) float, the mesh point of the smallest area element
    collapse_polygon : the input polygon (file order) holding that point
    points : how many points were evaluated
    """

    min_jacobian: float
    fold_point: np.ndarray
    min_stretch: float
    collapse_point: np.ndarray
    collapse_polygon: int
    points: int

    @property
    def folded(self) -> bool:
        return self.min_jacobian < 0

    @property
    def collapsed(self) -> bool:
        return self.min_stretch <= tol.COLLAPSE_REL

    def as_dict(self) -> dict:
        return {
            "folded": self.folded,
            "min_jacobian": self.min_jacobian,
            "fold_point": self.fold_point.tolist(),
            "collapsed": self.collapsed,
            "min_stretch": self.min_stretch,
            "collapse_point": self.collapse_point.tolist(),
            "points": self.points,
        }


def oriented_determinants(lattice: Lattice, jac: np.ndarray) -> np.ndarray:
    """(n,) float: det J of the lattice's Jacobians ``jac`` (n, 3, 3) (local points),
    as world orientation sees it: d(image)/d(local) times d(local)/d(world), so a
    left-handed frame is no fold."""
    return np.linalg.det(jac) / np.linalg.det(lattice.frame.axes)


@dataclass(frozen=True, kw_only=True)
class PointsFold:
    """The lattice's det J over a set of surface points (a CAD part's sampled ones):
    the fold half of :class:`ImageHealth`, under the same names."""

    min_jacobian: float
    fold_point: np.ndarray
    points: int

    @property
    def folded(self) -> bool:
        return self.min_jacobian < 0


def fold_on_points(lattice: Lattice, points: np.ndarray) -> PointsFold:
    """The smallest det J over ``points`` (n, 3) float world, and where; points
    outside the lattice's box count as det J = 1 (the deformation leaves them as
    they are)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    local = lattice.frame.to_local(points)
    inside = np.all((local >= lattice.box[0]) & (local <= lattice.box[1]), axis=1)
    det = np.ones(len(local))
    if inside.any():
        det[inside] = oriented_determinants(lattice, lattice.jacobian(local[inside]))
    f = int(np.argmin(det)) if len(det) else -1  # no point: no fold
    return PointsFold(
        min_jacobian=float(det[f]) if len(det) else 1.0,
        fold_point=points[f] if len(det) else np.zeros(3),
        points=len(points),
    )


@dataclass(frozen=True, kw_only=True)
class PointsCollapse:
    """The area element the lattice gives a set of surface points (a CAD part's
    sampled ones), relative to their median: the collapse half of
    :class:`ImageHealth`, under the same names; ``collapse_index`` the point's row."""

    min_stretch: float
    collapse_point: np.ndarray
    collapse_index: int
    points: int

    @property
    def collapsed(self) -> bool:
        return self.min_stretch <= tol.COLLAPSE_REL


def collapse_on_points(lattice: Lattice, points: np.ndarray, tangents: np.ndarray) -> PointsCollapse:
    """``|J a x J b| / |a x b|`` at surface points (n, 3) world with tangents
    (n, 2, 3) world (a, b: the surface's own S_u, S_v), over its median; points
    outside the lattice's box and points where the surface itself has no area
    element (a pole) are left out."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    tangents = np.asarray(tangents, dtype=float).reshape(-1, 2, 3)
    local = lattice.frame.to_local(points)
    area = np.linalg.norm(np.cross(tangents[:, 0], tangents[:, 1]), axis=1)
    inside = np.all((local >= lattice.box[0]) & (local <= lattice.box[1]), axis=1)
    keep = np.nonzero(inside & (area > 0))[0]
    if not len(keep):
        return PointsCollapse(min_stretch=1.0, collapse_point=np.zeros(3), collapse_index=-1, points=0)
    jac = lattice.jacobian(local[keep])  # d(image)/d(local)
    image = np.einsum("nij,nkj->nki", jac, tangents[keep] @ lattice.frame.inverse)  # (m, 2, 3)
    stretch = np.linalg.norm(np.cross(image[:, 0], image[:, 1]), axis=1) / area[keep]
    s = int(np.argmin(stretch))
    return PointsCollapse(
        min_stretch=float(stretch[s] / (float(np.median(stretch)) or 1.0)),
        collapse_point=points[keep[s]],
        collapse_index=int(keep[s]),
        points=len(keep),
    )


def image_health(mesh: PolygonMesh, lattice: Lattice, vertices: np.ndarray, per_polygon: int = 2, seed: int = 0):
    """det J and the area element at every polygon corner and ``per_polygon`` random
    points in each polygon of ``mesh`` (its vertices replaced by ``vertices`` (n, 3),
    the ones the core deforms: clamped into the box).
    Returns :class:`ImageHealth`."""
    normal = pg.newell_normals(vertices, mesh.indices, mesh.offsets)
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    tri, tri_poly = pg.fan_triangles(mesh.indices, mesh.offsets)  # cleaned polygons are convex
    rng = np.random.default_rng(seed)
    pick = np.repeat(np.arange(len(tri)), per_polygon)
    r = rng.random((len(pick), 2))
    r = np.where(r.sum(axis=1, keepdims=True) > 1, 1 - r, r)
    a, b, c = (vertices[tri[pick, k]] for k in range(3))
    inside = a + r[:, :1] * (b - a) + r[:, 1:] * (c - a)
    points = np.concatenate([vertices[mesh.indices], inside])
    poly = np.concatenate([pg.polygon_of_corner(mesh.offsets), tri_poly[pick]])
    n = normal[poly]

    jac = lattice.jacobian(points)
    det = oriented_determinants(lattice, jac)
    e1, e2 = pg.plane_frames(n).transpose(1, 0, 2)
    stretch = np.linalg.norm(np.cross(np.einsum("nij,nj->ni", jac, e1), np.einsum("nij,nj->ni", jac, e2)), axis=1)
    scale = float(np.median(stretch)) or 1.0
    f, s = int(np.argmin(det)), int(np.argmin(stretch))
    return ImageHealth(
        min_jacobian=float(det[f]),
        fold_point=lattice.frame.to_world(points[f]),
        min_stretch=float(stretch[s] / scale),
        collapse_point=lattice.frame.to_world(points[s]),
        collapse_polygon=int(mesh.source[poly[s]]),
        points=len(points),
    )
