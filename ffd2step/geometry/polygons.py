"""Ragged polygon arrays: the one representation of polygons used by every stage.

A set of ``p`` polygons with ``m`` corners in total is two arrays:

- ``indices`` : (m,) int, vertex index of each corner, polygon after polygon,
  each polygon's corners in counter-clockwise order about its outward normal;
- ``offsets`` : (p + 1,) int, polygon ``f`` has corners ``offsets[f]:offsets[f+1]``.

Free functions on these arrays stand in for per-polygon Python loops.

Owns: ragged polygon arrays and the free functions on them. Layer ``geometry``: may
import the base modules (errors, tolerances, settings, sizes, facts) and ``geometry``.
"""

from __future__ import annotations

import numpy as np


def sizes(offsets: np.ndarray) -> np.ndarray:
    """(p,) int corner count of each polygon."""
    return np.diff(offsets)


def polygon_of_corner(offsets: np.ndarray) -> np.ndarray:
    """(m,) int: the polygon each corner belongs to."""
    return np.repeat(np.arange(len(offsets) - 1), sizes(offsets))


def next_corner(offsets: np.ndarray) -> np.ndarray:
    """(m,) int: the following corner of the same polygon (cyclically)."""
    m = offsets[-1]
    nxt = np.arange(1, m + 1)
    ends = offsets[1:] - 1
    nxt[ends] = offsets[:-1]
    return nxt


def offsets_from_sizes(counts: np.ndarray) -> np.ndarray:
    """(p + 1,) int offsets for polygons of the given corner counts."""
    out = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=out[1:])
    return out


def rank_in_runs(counts: np.ndarray) -> np.ndarray:
    """(sum(counts),) int: 0, 1, ..., counts[i] - 1 for each i in turn (each item's
    place in its run, for rows made with ``np.repeat(..., counts)``)."""
    counts = np.asarray(counts, dtype=np.int64)
    return np.arange(int(counts.sum())) - np.repeat(offsets_from_sizes(counts)[:-1], counts)


def from_triangles(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p, 3) int triangles -> (indices, offsets)."""
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    return faces.ravel().copy(), np.arange(0, 3 * len(faces) + 1, 3, dtype=np.int64)


def from_lists(faces) -> tuple[np.ndarray, np.ndarray]:
    """A sequence of vertex-index sequences -> (indices, offsets)."""
    if isinstance(faces, np.ndarray) and faces.ndim == 2:
        counts = np.full(len(faces), faces.shape[1], dtype=np.int64)
        return faces.astype(np.int64).ravel(), offsets_from_sizes(counts)
    counts = np.array([len(f) for f in faces], dtype=np.int64)
    flat = np.fromiter((i for f in faces for i in f), dtype=np.int64, count=int(counts.sum()))
    return flat, offsets_from_sizes(counts)


def fan_triangles(indices: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangulation of convex polygons about each first corner.

    Returns (triangles (t, 3) int vertex ids, polygon (t,) int: the polygon of each)."""
    size = sizes(offsets)
    first = np.repeat(offsets[:-1], size - 2)
    k = rank_in_runs(size - 2)
    tri = np.stack([indices[first], indices[first + k + 1], indices[first + k + 2]], axis=1)
    return tri, np.repeat(np.arange(len(size)), size - 2)


def select(indices: np.ndarray, offsets: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keep the polygons where ``keep`` (p,) bool is true."""
    corner_keep = np.repeat(keep, sizes(offsets))
    return indices[corner_keep], offsets_from_sizes(sizes(offsets)[keep])


def newell_normals(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Area vectors (twice the area times the unit normal) by Newell's method.

    Exact for planar polygons and well conditioned for convex ones: the sum of
    cross products of consecutive corners about the polygon's first corner.
    Returns (p, 3) float.
    """
    first = np.repeat(indices[offsets[:-1]], sizes(offsets))
    nxt = next_corner(offsets)
    a = vertices[indices] - vertices[first]
    b = vertices[indices[nxt]] - vertices[first]
    cross = np.cross(a, b)
    return np.add.reduceat(cross, offsets[:-1], axis=0) if len(offsets) > 1 else np.zeros((0, 3))


def plane_frames(normals: np.ndarray) -> np.ndarray:
    """Right-handed frames of planes: (n, 3) unit normals -> (n, 2, 3) orthonormal
    (e1, e2) with e1 x e2 = normal, so counter-clockwise about the normal stays
    counter-clockwise in (x . e1, x . e2)."""
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    helper = np.eye(3)[np.argmin(np.abs(normals), axis=1)]
    e1 = np.cross(helper, normals)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return np.stack([e1, np.cross(normals, e1)], axis=1)


def directed_edges(indices: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(m, 2) int: the edge leaving each corner, (this vertex, next vertex)."""
    return np.stack([indices, indices[next_corner(offsets)]], axis=1)


def edge_keys(edges: np.ndarray, nvert: int) -> np.ndarray:
    """(m,) int64 key of each undirected edge (order of its two vertices ignored)."""
    lo = np.minimum(edges[:, 0], edges[:, 1]).astype(np.int64)
    hi = np.maximum(edges[:, 0], edges[:, 1]).astype(np.int64)
    return lo * np.int64(nvert) + hi


def connected_components(count: int, pairs: np.ndarray) -> np.ndarray:
    """Label the connected components of a graph on ``count`` nodes.

    pairs : (e, 2) int edges. Returns (count,) int labels 0..c-1, in order of each
    component's smallest node. Min-label propagation with pointer jumping: a few
    dozen vectorized passes even for long chains.
    """
    label = np.arange(count)
    if len(pairs) == 0:
        return label
    a, b = pairs[:, 0], pairs[:, 1]
    while True:
        m = np.minimum(label[a], label[b])
        new = label.copy()
        np.minimum.at(new, a, m)
        np.minimum.at(new, b, m)
        # pointer jumping: follow labels to their root
        while True:
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, label):
            break
        label = new
    _, compact = np.unique(label, return_inverse=True)
    return compact


def join_short_edges(
    vertices: np.ndarray,
    indices: np.ndarray,
    offsets: np.ndarray,
    distance: float,
    fixed: int = 0,
    metric: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Join the two ends of every edge shorter than ``distance`` into one vertex.

    Each cluster so joined (edges chain) becomes its lowest-numbered vertex: left
    where it is if it is one of the first ``fixed`` vertices, else moved to the
    cluster's centroid, keeping exactly the coordinates its vertices all share (the
    planes they lie on); a vertex moves by up to the cluster's extent. Repeated
    until no edge is that short (a centroid can come that close to a neighbour).
    vertices : (n, 3) float; metric : (3, 3) float, optional: edges are measured
    as ``(b - a) @ metric`` (a frame's axes: local coordinates, world lengths).
    Returns (vertices, with the moved ones, indices renumbered, the number of
    vertices joined into another); the caller drops the repeated corners.
    """
    joined = 0
    edges = directed_edges(indices, offsets)
    for _ in range(_JOIN_PASSES):
        d = vertices[edges[:, 1]] - vertices[edges[:, 0]]
        short = (edges[:, 0] != edges[:, 1]) & (np.linalg.norm(d if metric is None else d @ metric, axis=1) < distance)
        if not np.any(short):
            break
        label = connected_components(len(vertices), edges[short])
        clusters = int(label.max()) + 1
        rep = np.full(clusters, len(vertices))
        np.minimum.at(rep, label, np.arange(len(vertices)))
        size = np.bincount(label, minlength=clusters)
        lo, hi, total = np.full((clusters, 3), np.inf), np.full((clusters, 3), -np.inf), np.zeros((clusters, 3))
        np.minimum.at(lo, label, vertices)
        np.maximum.at(hi, label, vertices)
        np.add.at(total, label, vertices)
        moved = (rep >= fixed) & (size > 1)
        vertices = vertices.copy()
        vertices[rep[moved]] = np.where(lo == hi, lo, total / size[:, None])[moved]
        indices, edges = rep[label[indices]], rep[label[edges]]
        joined += int(len(vertices) - clusters)
    return vertices, indices, joined


def drop_repeated_corners(indices: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drop corners equal to the next one (after a join), then the polygons left
    with fewer than three. Returns (indices, offsets, kept (p,) bool per polygon)."""
    keep = indices != indices[next_corner(offsets)]
    poly = polygon_of_corner(offsets)
    offsets = offsets_from_sizes(np.bincount(poly[keep], minlength=len(offsets) - 1))
    kept = sizes(offsets) >= 3
    indices, offsets = select(indices[keep], offsets, kept)
    return indices, offsets, kept


#: Passes of :func:`join_short_edges`: each joins the clusters the last one's
#: centroids brought too close; a few suffice (a bound, so no input loops).
_JOIN_PASSES = 8


def row_keys(rows: np.ndarray) -> np.ndarray:
    """(n, c) non-negative int rows -> (n,) int64 keys, one per distinct row, ordered
    like the rows lexicographically (mixed radix). Sorting 1-D keys is far faster
    than ``np.unique(axis=0)``."""
    rows = np.asarray(rows, dtype=np.int64)
    if rows.shape[1] == 0:
        return np.zeros(len(rows), dtype=np.int64)
    span = rows.max(axis=0) + 1 if len(rows) else np.ones(rows.shape[1], dtype=np.int64)
    if float(np.prod(span.astype(float))) >= 2.0**62:
        raise OverflowError("row keys do not fit in 64 bits")
    key = rows[:, 0].copy()
    for c in range(1, rows.shape[1]):
        key = key * span[c] + rows[:, c]
    return key


def directed_edge_keys(edges: np.ndarray, label: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Keys of the directed edges (label, from, to) and of their reverses (label, to,
    from), on one radix so the two compare. edges : (m, 2) int; label : (m,) int ->
    ((m,) int64, (m,) int64)."""
    label = np.asarray(label, dtype=np.int64)
    fwd = np.stack([label, edges[:, 0], edges[:, 1]], axis=1)
    rev = np.stack([label, edges[:, 1], edges[:, 0]], axis=1)
    keys = row_keys(np.concatenate([fwd, rev]))
    return keys[: len(edges)], keys[len(edges) :]


def unique_rows(rows: np.ndarray):
    """``np.unique(rows, axis=0, return_index=True, return_inverse=True)`` through 1-D keys.

    Returns (unique rows (u, c), first index (u,), inverse (n,))."""
    _, first, inverse = np.unique(row_keys(rows), return_index=True, return_inverse=True)
    return np.asarray(rows)[first], first, inverse.ravel()
