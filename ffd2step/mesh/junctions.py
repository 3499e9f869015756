"""Closing T-junctions: a vertex on the inside of another polygon's edge.

A watertight mesh stays watertight through cleaning only if no dropped polygon leaves
a hole: a zero-area triangle (three collinear corners, a cap, a needle) that cleaning
drops leaves its long edge in the neighbour across it and its two short edges in the
neighbours across them, and a mesh written with T-junctions (a vertex of one polygon
on the inside of another's edge) has such edges from the start. Either way the uses
of those edges do not balance (an edge a -> b without its b -> a), and the vertices
at the ends of the other unbalanced edges lie on the long one. Inserting them there,
in order along it, splits the polygon; its pieces are triangles fanned from the
corner across the edge, so none has zero area (``docs/design.md``, "Shells, voids and
touching bodies").

Owns: :func:`repair_t_junctions`. Layer ``mesh``: may import base, ``geometry``, ``io``
and ``mesh``.
"""

from __future__ import annotations

import numpy as np

from ..geometry import polygons as pg

#: Point-segment pairs tested per block (memory bound of the candidate search).
_BLOCK = 1 << 22
#: Passes at most: each closes what the last one's insertions opened on the far side
#: (an edge split on one side only), a few suffice; a bound, so no input loops.
_PASSES = 8


def points_on_segments(
    vertices: np.ndarray, a: np.ndarray, b: np.ndarray, points: np.ndarray, distance: float, min_length: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which of the vertices ``points`` (q,) int lie on which segments a-b ((s,) int each).

    A point is on a segment when it is within ``distance`` of it and farther than
    ``min_length`` from both ends along it (strictly inside). Candidates come from a
    sorted coordinate: per segment the axis on which the fewest points fall within its
    extent (widened by ``distance``), so that no segment is tested against all points.
    Returns (segment (h,) int, point (h,) int vertex id, t (h,) float along a -> b).
    """
    empty = np.zeros(0, dtype=np.int64)
    if len(a) == 0 or len(points) == 0:
        return empty, empty, np.zeros(0)
    p = vertices[points]
    pa, pb = vertices[a], vertices[b]
    lo = np.minimum(pa, pb) - distance
    hi = np.maximum(pa, pb) + distance
    sort = [np.argsort(p[:, k], kind="stable") for k in range(3)]
    coord = [p[sort[k], k] for k in range(3)]
    left = np.stack([np.searchsorted(coord[k], lo[:, k], "left") for k in range(3)], axis=1)
    right = np.stack([np.searchsorted(coord[k], hi[:, k], "right") for k in range(3)], axis=1)
    count = right - left
    axis = np.argmin(count, axis=1)
    n = count[np.arange(len(a)), axis]
    first = left[np.arange(len(a)), axis]
    sorts = np.stack(sort)
    out_s, out_p, out_t = [], [], []
    segs = np.nonzero(n)[0]
    block = np.cumsum(n[segs]) // _BLOCK  # blocks of about _BLOCK pairs (a longer run alone)
    for chunk in np.split(segs, np.flatnonzero(np.diff(block)) + 1):
        seg = np.repeat(chunk, n[chunk])
        cand = sorts[axis[seg], first[seg] + pg.rank_in_runs(n[chunk])]
        vid = points[cand]
        keep = (vid != a[seg]) & (vid != b[seg])
        seg, vid = seg[keep], vid[keep]
        d = vertices[b[seg]] - vertices[a[seg]]
        length = np.linalg.norm(d, axis=1)
        rel = vertices[vid] - vertices[a[seg]]
        along = np.einsum("ij,ij->i", rel, d) / length
        off = np.linalg.norm(rel - (along / length)[:, None] * d, axis=1)
        hit = (off <= distance) & (along > min_length) & (length - along > min_length)
        out_s.append(seg[hit])
        out_p.append(vid[hit])
        out_t.append(along[hit] / length[hit])
    if not out_s:
        return empty, empty, np.zeros(0)
    return np.concatenate(out_s), np.concatenate(out_p), np.concatenate(out_t)


def repair_t_junctions(
    vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray, distance: float, min_length: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Insert every vertex that lies on an unbalanced edge (see the module docstring)
    into the polygons on that edge, until nothing changes.

    distance : how far off an edge a vertex may lie and count as on it;
    min_length : how far from either end it must be.
    Returns (indices, offsets, origin (p',) int: the polygon in each came from,
    the number of vertices inserted into edges).
    """
    origin = np.arange(len(offsets) - 1)
    total = 0
    for _ in range(_PASSES):
        indices, offsets, source, inserted = _one_pass(vertices, indices, offsets, distance, min_length)
        if not inserted:
            break
        origin = origin[source]
        total += inserted
    return indices, offsets, origin, total


def _one_pass(vertices, indices, offsets, distance, min_length):
    nv = len(vertices)
    npoly = len(offsets) - 1
    unchanged = (indices, offsets, np.arange(npoly), 0)
    edges = pg.directed_edges(indices, offsets)
    forward = edges[:, 0] < edges[:, 1]
    key = pg.edge_keys(edges, nv)
    uniq, inv = np.unique(key, return_inverse=True)
    inv = inv.ravel()
    balance = np.bincount(inv, weights=np.where(forward, 1.0, -1.0), minlength=len(uniq))
    loose = np.nonzero(balance != 0)[0]
    if len(loose) == 0:
        return unchanged
    corners = np.nonzero(balance[inv] != 0)[0]
    ends = np.unique(edges[corners].ravel())
    seg, vid, t = points_on_segments(vertices, uniq[loose] // nv, uniq[loose] % nv, ends, distance, min_length)
    if len(seg) == 0:
        return unchanged
    # the uses in the excess direction get the points (the long edge of a T)
    split = corners[forward[corners] == (balance[inv[corners]] > 0)]
    row_of_edge = np.full(len(uniq), -1, dtype=np.int64)
    row_of_edge[loose] = np.arange(len(loose))
    hits_order = np.lexsort((t, seg))
    seg, vid, t = seg[hits_order], vid[hits_order], t[hits_order]
    # a point closes something only where the far side runs along the edge through it:
    # an edge of the mesh from it to its neighbour on the edge (an end, or the next
    # point); a vertex that merely touches the edge (another part's corner) stays off
    ends_a, ends_b = uniq[loose] // nv, uniq[loose] % nv
    first = np.r_[True, seg[1:] != seg[:-1]]
    last = np.r_[seg[1:] != seg[:-1], True]
    before = np.where(first, ends_a[seg], np.r_[0, vid[:-1]])
    after = np.where(last, ends_b[seg], np.r_[vid[1:], 0])
    known = np.sort(uniq)
    joined = _has_edge(known, before, vid, nv) | _has_edge(known, vid, after, nv)
    seg, vid, t = seg[joined], vid[joined], t[joined]
    if len(seg) == 0:
        return unchanged
    seg_start = np.searchsorted(seg, np.arange(len(loose) + 1))
    poly = pg.polygon_of_corner(offsets)
    inserts: dict[int, dict[int, list[int]]] = {}  # polygon -> corner -> vertices after it
    count = 0
    for c in split.tolist():
        r = int(row_of_edge[inv[c]])
        lo_, hi_ = int(seg_start[r]), int(seg_start[r + 1])
        if lo_ == hi_:
            continue
        pts = vid[lo_:hi_].tolist()
        if not forward[c]:
            pts = pts[::-1]  # t runs from the low vertex id to the high one
        f = int(poly[c])
        own = set(indices[offsets[f] : offsets[f + 1]].tolist())
        pts = [m for m in pts if m not in own]
        if pts:
            inserts.setdefault(f, {})[c] = pts
            count += len(pts)
    if not count:
        return unchanged
    return (*_retriangulated(vertices, indices, offsets, edges, inserts), count)


def _retriangulated(vertices, indices, offsets, edges, inserts: dict[int, dict[int, list[int]]]):
    """The polygons with the points ``inserts`` gives (polygon -> corner -> vertices
    after it, ``edges`` (c, 2) the directed edge at each corner) put on their sides:
    each such polygon triangulated (in its own plane) and its triangles split there,
    after the polygons kept as they were. Returns (indices, offsets, source polygon
    of each)."""
    from .clean import triangulate

    new_tris: list[list[int]] = []
    origin: list[int] = []
    normals = pg.newell_normals(vertices, indices, offsets)
    for f, at in inserts.items():
        ring = indices[offsets[f] : offsets[f + 1]]
        if len(ring) == 3:
            tris = [ring.tolist()]
        else:
            n = normals[f] / np.linalg.norm(normals[f])
            tris = ring[triangulate(vertices[ring], n)].tolist()
        for c, pts in at.items():
            u, w = int(indices[c]), int(edges[c, 1])
            tris = _split_side(tris, u, w, pts)
        new_tris.extend(tris)
        origin.extend([f] * len(tris))
    keep = np.ones(len(offsets) - 1, dtype=bool)
    keep[list(inserts)] = False
    keep_i, keep_o = pg.select(indices, offsets, keep)
    tri_i, tri_o = pg.from_triangles(np.array(new_tris, dtype=np.int64))
    return (
        np.concatenate([keep_i, tri_i]),
        np.concatenate([keep_o, tri_o[1:] + keep_o[-1]]),
        np.concatenate([np.nonzero(keep)[0], np.array(origin, dtype=np.int64)]),
    )


def _has_edge(keys: np.ndarray, a: np.ndarray, b: np.ndarray, nvert: int) -> np.ndarray:
    """(k,) bool: whether the undirected edges a-b are among the sorted edge keys."""
    key = pg.edge_keys(np.stack([a, b], axis=1), nvert)
    at = np.clip(np.searchsorted(keys, key), 0, len(keys) - 1)
    return keys[at] == key


def _split_side(tris: list[list[int]], u: int, w: int, points: list[int]) -> list[list[int]]:
    """Split the triangle with the directed edge u -> w at ``points`` (in order from u
    to w): the fan from its third corner, which is off the edge's line (a triangle of
    non-zero area), so no piece has zero area."""
    for k, tri in enumerate(tris):
        for r in range(3):
            if tri[r] == u and tri[(r + 1) % 3] == w:
                x = tri[(r + 2) % 3]
                chain = [u, *points, w]
                tris[k : k + 1] = [[chain[i], chain[i + 1], x] for i in range(len(chain) - 1)]
                return tris
    return tris  # the side is not an edge of the triangulation (cannot happen for a polygon side)
