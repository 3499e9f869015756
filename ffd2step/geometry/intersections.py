"""Self-intersections of a triangle mesh: an input diagnostic.

A mesh whose triangles pass through each other gives a B-rep that is valid face by
face but intersects itself, and FreeCAD's ``check(True)`` (BOPAlgo) says so. The
exact deformation of a self-intersecting mesh is self-intersecting too, so this
tells a user (and the tests) whether such a report comes from the input.

Broad phase: a uniform grid of bounding boxes. Narrow phase:
every edge of one triangle against the other triangle (Möller-Trumbore), both
ways; pairs sharing a vertex are neighbours and are skipped. Vectorized over pairs.

Owns: :func:`self_intersections` of a triangle mesh. Layer ``geometry``: may import the
base modules (errors, tolerances, settings, sizes, facts) and ``geometry``.
"""

from __future__ import annotations

import numpy as np

from . import polygons as pg

#: Pairs tested per chunk in the narrow phase.
_CHUNK = 200_000


def candidate_pairs(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Pairs (i < j) of boxes that overlap: lo, hi (t, 3) -> (k, 2) int.

    Uniform grid hashing: each box is entered in the cells it touches (cell size
    about the boxes' mean extent, so a few cells each); pairs sharing a cell are
    deduplicated and kept where the boxes overlap."""
    t = len(lo)
    if t < 2:
        return np.zeros((0, 2), dtype=np.int64)
    h = max(float(np.mean(np.max(hi - lo, axis=1))), 1e-300)
    c0 = np.floor((lo - lo.min(axis=0)) / h).astype(np.int64)
    c1 = np.floor((hi - lo.min(axis=0)) / h).astype(np.int64)
    n = c1 - c0 + 1
    cells = np.prod(n, axis=1)
    box = np.repeat(np.arange(t), cells)
    r = pg.rank_in_runs(cells)
    nb = n[box]
    cx = c0[box, 0] + r % nb[:, 0]
    cy = c0[box, 1] + (r // nb[:, 0]) % nb[:, 1]
    cz = c0[box, 2] + r // (nb[:, 0] * nb[:, 1])
    key = pg.row_keys(np.stack([cx, cy, cz], axis=1))
    order = np.argsort(key, kind="stable")
    key, box = key[order], box[order]
    start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    size = np.diff(np.r_[start, len(key)])
    pos = np.arange(len(key)) - np.repeat(start, size)
    after = np.repeat(size, size) - pos - 1  # later members of the same cell
    a = np.repeat(np.arange(len(key)), after)
    b = a + 1 + pg.rank_in_runs(after)
    i, j = np.minimum(box[a], box[b]), np.maximum(box[a], box[b])
    pair = np.unique(i * np.int64(t) + j)
    i, j = pair // t, pair % t
    ok = np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=1)
    return np.stack([i[ok], j[ok]], axis=1)


def _segments_hit_triangles(p: np.ndarray, q: np.ndarray, tri: np.ndarray, eps: float) -> np.ndarray:
    """Does segment p-q cross triangle tri (strictly inside both)? (n, 3), (n, 3), (n, 3, 3) -> (n,) bool"""
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    d = q - p
    h = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > eps * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1) * np.linalg.norm(d, axis=1)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = p - tri[:, 0]
    u = np.einsum("ij,ij->i", s, h) * inv
    qv = np.cross(s, e1)
    v = np.einsum("ij,ij->i", d, qv) * inv
    t = np.einsum("ij,ij->i", e2, qv) * inv
    tol = 1e-9
    return ok & (u > tol) & (v > tol) & (u + v < 1 - tol) & (t > tol) & (t < 1 - tol)


def self_intersections(vertices: np.ndarray, triangles: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Pairs of triangles that cross each other, neighbours (a shared vertex) skipped.

    vertices : (n, 3) float; triangles : (t, 3) int. Returns (k, 2) int triangle ids.
    """
    tri = vertices[triangles]
    pairs = candidate_pairs(tri.min(axis=1), tri.max(axis=1))
    share = np.zeros(len(pairs), dtype=bool)
    for a in range(3):
        for b in range(3):
            share |= triangles[pairs[:, 0], a] == triangles[pairs[:, 1], b]
    pairs = pairs[~share]
    hit = np.zeros(len(pairs), dtype=bool)
    for lo in range(0, len(pairs), _CHUNK):
        i, j = pairs[lo : lo + _CHUNK, 0], pairs[lo : lo + _CHUNK, 1]
        h = np.zeros(len(i), dtype=bool)
        for x, y in ((i, j), (j, i)):
            for k in range(3):
                h |= _segments_hit_triangles(tri[x, k], tri[x, (k + 1) % 3], tri[y], eps)
        hit[lo : lo + _CHUNK] = h
    return pairs[hit]
