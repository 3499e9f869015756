"""Stage 2: coplanar regions of the input polygons (paper Sect. 3.3.2).

Input polygons are joined across shared edges when coplanar, judged by angle
(``|n1 × n2|``) and offset relative to the diagonal instead of the paper's
``|n1·n2 - 1| < 2.2e-8``, which admits normals 2e-4 rad apart (docs/design.md,
Tolerances). Each region gets one frame (:mod:`.surface_frames`) and, in region mode, one
surface per slab.

Owns: :class:`Regions` (stage 2), plane crossings, identity regions. Layer ``core``: may
import base, ``geometry``, ``io``, ``mesh`` and the core stages that run before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from ..geometry import polygons as pg
from ..geometry.knot_planes import plane_bands
from ..geometry.lattice import Lattice
from ..geometry.spline_images import crossings_outside_band
from .local import moved_control_points


@dataclass(frozen=True, kw_only=True)
class Regions:
    """``r`` regions of ``p`` input polygons.

    region : (p,) int, the region of each input polygon
    normal : (r, 3) float unit normal; point : (r, 3) float, a point of the plane
    component : (r,) int, the mesh component each region belongs to
    """

    region: np.ndarray
    normal: np.ndarray
    point: np.ndarray
    component: np.ndarray

    @property
    def count(self) -> int:
        return len(self.normal)


def coplanar_regions(vertices, indices, offsets, component, diagonal) -> Regions:
    """Connected coplanar regions of ragged polygons.

    vertices : (n, 3) float; indices, offsets : ragged polygons; component : (p,) int
    """
    area_vec = pg.newell_normals(vertices, indices, offsets)
    unit = area_vec / np.linalg.norm(area_vec, axis=1, keepdims=True)
    size = pg.sizes(offsets)
    centroid = np.add.reduceat(vertices[indices], offsets[:-1], axis=0) / size[:, None]

    edges = pg.directed_edges(indices, offsets)
    key = pg.edge_keys(edges, len(vertices))
    poly = pg.polygon_of_corner(offsets)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    # adjacent pairs: consecutive equal keys (manifold edges give exactly one pair)
    same = np.nonzero(ks[1:] == ks[:-1])[0]
    p, q = poly[order[same]], poly[order[same + 1]]
    cross = np.linalg.norm(np.cross(unit[p], unit[q]), axis=1)
    dot = np.einsum("ij,ij->i", unit[p], unit[q])
    off_pq = np.abs(np.einsum("ij,ij->i", unit[p], centroid[q] - centroid[p]))
    off_qp = np.abs(np.einsum("ij,ij->i", unit[q], centroid[p] - centroid[q]))
    lim = tol.COPLANAR_OFFSET_REL * diagonal
    joined = (cross < tol.COPLANAR_ANGLE) & (dot > 0) & (off_pq < lim) & (off_qp < lim) & (component[p] == component[q])
    region = pg.connected_components(len(size), np.stack([p[joined], q[joined]], axis=1))
    nreg = int(region.max()) + 1
    nsum = np.zeros((nreg, 3))
    np.add.at(nsum, region, area_vec)
    area = np.linalg.norm(area_vec, axis=1)
    csum = np.zeros((nreg, 3))
    np.add.at(csum, region, centroid * area[:, None])
    asum = np.bincount(region, weights=area, minlength=nreg)
    normal = nsum / np.linalg.norm(nsum, axis=1, keepdims=True)
    # a region of one polygon keeps that polygon's own unit normal, bit for bit
    # (summing and renormalizing only adds rounding, which matters for slivers)
    single = np.bincount(region, minlength=nreg) == 1
    normal[region[single[region]]] = unit[single[region]]
    first = np.empty(nreg, dtype=np.int64)  # one input polygon of each region
    first[region[::-1]] = np.arange(len(region))[::-1]
    return Regions(region=region, normal=normal, point=csum / asum[:, None], component=component[first])


def region_extents(vertices: np.ndarray, indices, offsets, regions: Regions) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) : (r, 3) float, each region's bounding box (in the coordinates given)."""
    corner_region = regions.region[pg.polygon_of_corner(offsets)]
    p = vertices[indices]
    lo = np.full((regions.count, 3), np.inf)
    hi = np.full((regions.count, 3), -np.inf)
    np.minimum.at(lo, corner_region, p)
    np.maximum.at(hi, corner_region, p)
    return lo, hi


def plane_crossings(
    vertices: np.ndarray, indices, offsets, regions: Regions, lattice: Lattice, lengths: tol.RunTolerances
):
    """(r, 3) int: how many knot planes of each axis pass through each region's
    extent, farther than the plane band inside it (the frames' choice of axes in region
    mode, docs/design.md "Region mode")."""
    lo, hi = region_extents(vertices, indices, offsets, regions)
    out = np.zeros((regions.count, 3), dtype=np.int64)
    bands = plane_bands(lattice, lengths)
    for a in range(3):
        item, _ = crossings_outside_band(lo[:, a], hi[:, a], lattice.breakpoints(a), bands[a])
        out[:, a] = np.bincount(item, minlength=regions.count)
    return out


def identity_regions(
    vertices: np.ndarray, indices, offsets, regions: Regions, lattice: Lattice, lengths: tol.RunTolerances
):
    """(r,) bool: the regions over which the lattice is the identity (every control
    point acting on the knot boxes their extent enters at its identity place: the
    added spans of a lattice over part of a model, docs/design.md "Lattices over part
    of a model"). Their image is themselves: one planar face each, no cut.

    vertices : (n, 3) float, in the lattice's local coordinates
    """
    lo, hi = region_extents(vertices, indices, offsets, regions)
    moved = moved_control_points(lattice)
    if not np.any(moved):
        return np.ones(regions.count, dtype=bool)
    if np.all(moved):
        return np.zeros(regions.count, dtype=bool)
    bands = plane_bands(lattice, lengths)
    first, last, spans = [], [], []
    for a in range(3):
        b, band = lattice.breakpoints(a), bands[a]
        # the intervals [b_s, b_s+1] the extent enters farther than the bands; a band
        # can be wider than the interval below it (the thin span a lattice over part of
        # a model adds past a box face), so the shifted breakpoints are made monotone
        # without changing the first (last) interval found
        f = np.searchsorted(np.maximum.accumulate(b[1:] - band[1:]), lo[:, a], side="right")
        e = np.searchsorted(np.minimum.accumulate((b[:-1] + band[:-1])[::-1])[::-1], hi[:, a], side="left") - 1
        first.append(np.clip(f, 0, len(b) - 2))
        last.append(np.clip(np.maximum(e, f), 0, len(b) - 2))
        spans.append(lattice.span_of_interval(a))
    # a box is the identity where no control point acting on it moved: control points
    # span - k .. span per axis; summed-area tables answer each region's range of boxes
    k = lattice.degree
    table = np.pad(np.cumsum(np.cumsum(np.cumsum(moved, 0), 1), 2), ((1, 0), (1, 0), (1, 0)))

    def moved_in(lo3, hi3):  # control points [lo3, hi3) per axis, (r, 3) int each
        x0, y0, z0 = lo3.T
        x1, y1, z1 = hi3.T
        return (
            table[x1, y1, z1]
            - table[x0, y1, z1]
            - table[x1, y0, z1]
            - table[x1, y1, z0]
            + table[x0, y0, z1]
            + table[x0, y1, z0]
            + table[x1, y0, z0]
            - table[x0, y0, z0]
        )

    lo_cp = np.stack([spans[a][first[a]] - k[a] for a in range(3)], axis=1)
    hi_cp = np.stack([spans[a][last[a]] + 1 for a in range(3)], axis=1)
    return moved_in(lo_cp, hi_cp) == 0
