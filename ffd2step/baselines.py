"""What users would do instead (issue 6): traditional FFD and uniform subdivision.

- ``vertex``: move only the vertices (Blender's lattice, PyGeM, every mesh
  converter). A moved n-gon is no longer planar, so every polygon is
  fan-triangulated; each moved triangle is one planar face.
- ``uniform``: midpoint subdivision ``levels`` times (4^L triangles per triangle),
  then ``vertex``. Its error falls about 4x per level while its size grows 4x.

Both come out as a :class:`~ffd2step.core.CoreResult` of one flat bilinear (1, 1)
patch per triangle, the parallelogram spanned by the moved triangle with (u, v)
its barycentric coordinates, trimmed by the triangle, and straight edges shared
by both neighbours. So the same B-rep builder and STEP writer make them watertight
solids, and the same sampling (:func:`ffd2step.sampling.patch_deviation`) measures
how far each lies from the exact deformation.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np

from . import polygons as pg
from .bspline import Knots
from .core import CoreResult, Edges, Groups, PatchMode, check_inside
from .cutting import CutMesh
from .errors import InputError
from .frames import FrameKind
from .grouping import Loops
from .interpolation import PoleSets
from .lattice import Lattice
from .mesh import PolygonMesh


class Method(StrEnum):
    EXACT = "exact"
    VERTEX = "vertex"
    UNIFORM = "uniform"


def subdivide(vertices: np.ndarray, triangles: np.ndarray, levels: int) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint subdivision, ``levels`` times; midpoints shared between neighbours.

    vertices : (n, 3) float; triangles : (t, 3) int -> ((n', 3), (4^L t, 3))
    """
    v, f = np.asarray(vertices, dtype=float), np.asarray(triangles, dtype=np.int64)
    for _ in range(levels):
        e = np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1).reshape(-1, 2)
        key = pg.edge_keys(e, len(v))
        uniq, first, inv = np.unique(key, return_index=True, return_inverse=True)
        mid = 0.5 * (v[e[first, 0]] + v[e[first, 1]])
        m = (len(v) + inv.ravel()).reshape(-1, 3)  # midpoints of edges 01, 12, 20
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
        f = np.concatenate(
            [
                np.stack([a, m01, m20], axis=1),
                np.stack([m01, b, m12], axis=1),
                np.stack([m20, m12, c], axis=1),
                np.stack([m01, m12, m20], axis=1),
            ]
        )
        v = np.concatenate([v, mid])
    return v, f


def vertex_deform(mesh: PolygonMesh, lattice: Lattice, levels: int = 0) -> CoreResult:
    """The vertex-only FFD of the mesh, after ``levels`` midpoint subdivisions."""
    if levels < 0:
        raise InputError(f"levels must not be negative, got {levels}")
    tri, tri_poly = pg.fan_triangles(mesh.indices, mesh.offsets)
    verts, tri = subdivide(check_inside(mesh, lattice), tri, levels)
    tri_poly = np.tile(tri_poly, 4**levels)
    n = len(tri)
    indices, offsets = pg.from_triangles(tri)
    component = mesh.component[tri_poly]
    images = lattice.evaluate(verts)

    w0, w1, w2 = images[tri[:, 0]], images[tri[:, 1]], images[tri[:, 2]]
    poles = PoleSets(n)
    poles.put(np.arange(n), np.stack([np.stack([w0, w2], axis=1), np.stack([w1, w1 + w2 - w0], axis=1)], axis=1))
    p0 = verts[tri[:, 0]]
    e1, e2 = verts[tri[:, 1]] - p0, verts[tri[:, 2]] - p0
    frame = np.stack([e1, e2], axis=2)  # (n, 3, 2)
    to_param = np.linalg.pinv(frame)  # barycentric (λ1, λ2) of a point of the plane
    normal = np.cross(e1, e2)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    rect = np.tile([0.0, 1.0, 0.0, 1.0], (n, 1))
    groups = Groups(
        np.full((n, 3), -1),
        np.arange(n),
        component,
        normal,
        p0,
        e1,
        e2,
        to_param,
        rect,
        np.ones((n, 2), dtype=np.int64),
        poles,
        Knots.empty(n),
        Knots.empty(n),
    )

    directed = pg.directed_edges(indices, offsets)
    lo, hi = np.minimum(directed[:, 0], directed[:, 1]), np.maximum(directed[:, 0], directed[:, 1])
    ukey, _, inv = pg.unique_rows(np.stack([component[pg.polygon_of_corner(offsets)], lo, hi], axis=1))
    ends = ukey[:, 1:]
    edge_poles = PoleSets(len(ends))
    edge_poles.put(np.arange(len(ends)), np.stack([images[ends[:, 0]], images[ends[:, 1]]], axis=1))
    edges = Edges(ends, ukey[:, 0], np.ones(len(ends), dtype=np.int64), edge_poles, Knots.empty(len(ends)))

    cm = CutMesh(verts, indices, offsets, np.full((n, 3), -1), np.arange(n), len(verts))
    loops = Loops(indices, offsets, np.arange(n), np.arange(n), np.ones(n, dtype=bool))
    loop_uv = np.tile([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], (n, 1))
    return CoreResult(
        mesh,
        lattice,
        FrameKind.SKEW,
        PatchMode.BOX,
        cm,
        np.arange(n),
        groups,
        loops,
        inv,
        directed[:, 0] == lo,
        loop_uv,
        np.arange(n),
        edges,
        images,
        method=Method.UNIFORM if levels else Method.VERTEX,
    )
