"""Points sampled on the mesh, with what they should map to: the one sampling
procedure behind the exactness tests, the round-trip checks and the benchmarks.

Samples are drawn on the sub-polygons (which tile the input mesh), area-weighted,
so each carries its pre-image point, its group and its surface parameters; the
expected image is the lattice evaluated directly at the pre-image (not the patches).
Patches are evaluated about the lattice's centre (docs/design.md,
"Placement"), so that far from the origin a deviation is not the rounding of their
sums.

:func:`sample_polygons` draws them on the mesh's own polygons instead, for a check
that has no core at hand (``ffd2step verify``).

Owns: the sampling of the mesh and the expected images. Layer ``checks``: may import
base, ``geometry``, ``io``, ``mesh``, ``core``, ``cad``, ``occ_impl`` and ``checks``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.local import clamp_to_box
from ..core.result import CoreResult
from ..geometry import polygons as pg
from ..geometry.lattice import Lattice
from ..mesh.polygon_mesh import PolygonMesh


@dataclass
class Samples:
    """points : (s, 3) pre-images; images : (s, 3) lattice values; group : (s,) int;
    face : (s,) int; uv : (s, 2) surface parameters."""

    points: np.ndarray
    images: np.ndarray
    group: np.ndarray
    face: np.ndarray
    uv: np.ndarray


def sample_mesh(result: CoreResult, count: int, seed: int = 0, per_polygon: int = 0) -> Samples:
    """Sample ``count`` points area-weighted, plus ``per_polygon`` in every sub-polygon."""
    rng = np.random.default_rng(seed)
    cm = result.cut
    size = pg.sizes(cm.offsets)
    tri, tri_poly = pg.fan_triangles(cm.indices, cm.offsets)  # sub-polygons are convex
    v = cm.vertices
    area = 0.5 * np.linalg.norm(np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]]), axis=1)
    picks = [rng.choice(len(tri), size=count, p=area / area.sum())] if count else []
    if per_polygon:
        # one fan triangle per sub-polygon, chosen by area within the polygon
        cum = np.cumsum(area)
        base = np.concatenate([[0.0], cum])[pg.offsets_from_sizes(size - 2)[:-1]]
        poly_area = np.add.reduceat(area, pg.offsets_from_sizes(size - 2)[:-1])
        for _ in range(per_polygon):
            target = base + rng.random(cm.count) * poly_area
            picks.append(np.minimum(np.searchsorted(cum, target), len(tri) - 1))
    t = np.concatenate(picks) if picks else np.zeros(0, dtype=np.int64)
    r1, r2 = rng.random(len(t)), rng.random(len(t))
    flip = r1 + r2 > 1
    r1, r2 = np.where(flip, 1 - r1, r1), np.where(flip, 1 - r2, r2)
    p = v[tri[t, 0]] + r1[:, None] * (v[tri[t, 1]] - v[tri[t, 0]]) + r2[:, None] * (v[tri[t, 2]] - v[tri[t, 0]])
    sub = tri_poly[t]
    group = result.faces.sub_group[sub]
    face = result.faces.sub_face[sub]
    return Samples(p, result.lattice.evaluate(p), group, face, result.faces.groups.uv(group, p))


def sample_polygons(
    mesh: PolygonMesh, lattice: Lattice, count: int, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``count`` points on the mesh's polygons (convex: fan triangles), area-weighted
    in the world, and the lattice at them: (pre-images (count, 3) float in the
    lattice's local coordinates, images (count, 3) float world, polygon (count,) int
    of the mesh each lies on)."""
    rng = np.random.default_rng(seed)
    tri, tri_poly = pg.fan_triangles(mesh.indices, mesh.offsets)
    w = mesh.vertices
    area = 0.5 * np.linalg.norm(np.cross(w[tri[:, 1]] - w[tri[:, 0]], w[tri[:, 2]] - w[tri[:, 0]]), axis=1)
    t = rng.choice(len(tri), size=count, p=area / area.sum()) if count else np.zeros(0, dtype=np.int64)
    r1, r2 = rng.random(len(t)), rng.random(len(t))
    flip = r1 + r2 > 1
    r1, r2 = np.where(flip, 1 - r1, r1), np.where(flip, 1 - r2, r2)
    v = clamp_to_box(mesh, lattice)
    a, b, c = v[tri[t, 0]], v[tri[t, 1]], v[tri[t, 2]]
    p = a + r1[:, None] * (b - a) + r2[:, None] * (c - a)
    return p, lattice.evaluate(p), tri_poly[t]


def patch_deviation(result: CoreResult, samples: Samples) -> np.ndarray:
    """(s,) float: |surface(u, v) - R(x)| for every sample, through the patches."""
    got = result.surfaces.evaluate_at(samples.group, samples.uv)
    return np.linalg.norm(got - samples.images, axis=1)
