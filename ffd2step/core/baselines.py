"""What users would do instead: traditional FFD and uniform subdivision.

- ``vertex``: move only the vertices (Blender's lattice, PyGeM, every mesh
  converter). A moved n-gon is no longer planar, so every polygon is
  fan-triangulated; each moved triangle is one planar face.
- ``uniform``: midpoint subdivision ``levels`` times (4^L triangles per triangle),
  then ``vertex``. Its error falls about 4x per level while its size grows 4x.

Both come out as a :class:`~ffd2step.core.result.CoreResult` of one flat bilinear (1, 1)
patch per triangle, the parallelogram spanned by the moved triangle with (u, v)
its barycentric coordinates, trimmed by the triangle, and straight edges shared
by both neighbours. So the same B-rep builder and STEP writer make them watertight
solids, and the same sampling (:func:`ffd2step.checks.sampling.patch_deviation`) measures
how far each lies from the exact deformation.

Owns: the two baselines (vertex FFD, uniform subdivision) as
:class:`CoreResult`. Layer ``core``: may import base, ``geometry``, ``io``, ``mesh`` and
the core stages that run before it.
"""

from __future__ import annotations

import numpy as np

from .. import tolerances as tol
from ..errors import InputError
from ..geometry import polygons as pg
from ..geometry.lattice import Lattice
from ..mesh.polygon_mesh import PolygonMesh
from ..settings import Method, PatchMode
from .cutting import CutMesh
from .edges import Edges
from .faces import Faces, Groups
from .local import clamp_to_box
from .result import CoreResult
from .surfaces import Surfaces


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


def vertex_deform(
    mesh: PolygonMesh, lattice: Lattice, levels: int = 0, lengths: tol.RunTolerances | None = None
) -> CoreResult:
    """The vertex-only FFD of the mesh, after ``levels`` midpoint subdivisions: no
    cut, no regions, no frames; one flat bilinear patch per moved triangle, trimmed
    by it, and straight edges. ``lengths``: the run's tolerances (by default
    :func:`.local.run_tolerances`)."""
    if levels < 0:
        raise InputError(f"levels must not be negative, got {levels}")
    tri, tri_poly = pg.fan_triangles(mesh.indices, mesh.offsets)
    verts, tri = subdivide(clamp_to_box(mesh, lattice, lengths), tri, levels)
    tri_poly = np.tile(tri_poly, 4**levels)
    n = len(tri)
    indices, offsets = pg.from_triangles(tri)
    component = mesh.component[tri_poly]
    images = lattice.evaluate(verts)

    p0 = verts[tri[:, 0]]
    e1, e2 = verts[tri[:, 1]] - p0, verts[tri[:, 2]] - p0
    normal = np.cross(e1, e2)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    groups = Groups(
        box=np.full((n, 3), -1),
        region=np.arange(n),
        component=component,
        normal=normal,
        origin=p0,
        a=e1,
        b=e2,
        to_param=np.linalg.pinv(np.stack([e1, e2], axis=2)),  # barycentric (λ1, λ2) of a point of the plane
        rect=np.tile([0.0, 1.0, 0.0, 1.0], (n, 1)),
        bidegree=np.ones((n, 2), dtype=np.int64),
    )
    w0, w1, w2 = images[tri[:, 0]], images[tri[:, 1]], images[tri[:, 2]]
    surfaces = Surfaces.bilinear(np.stack([np.stack([w0, w2], axis=1), np.stack([w1, w1 + w2 - w0], axis=1)], axis=1))
    loop_uv = np.tile([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], (n, 1))
    faces = Faces.one_per_polygon(groups, indices, offsets, loop_uv)

    directed = pg.directed_edges(indices, offsets)
    lo, hi = np.minimum(directed[:, 0], directed[:, 1]), np.maximum(directed[:, 0], directed[:, 1])
    ukey, _, inv = pg.unique_rows(np.stack([component[pg.polygon_of_corner(offsets)], lo, hi], axis=1))
    edges = Edges.straight(ukey[:, 1:], ukey[:, 0], images, inv, directed[:, 0] == lo)
    return CoreResult(
        mesh=mesh,
        lattice=lattice,
        frames=None,
        patches=PatchMode.NONE,
        method=Method.UNIFORM if levels else Method.VERTEX,
        polygon_region=None,
        cut=CutMesh.uncut(verts, indices, offsets),
        faces=faces,
        surfaces=surfaces,
        edges=edges,
        vertex_images=images,
    )
