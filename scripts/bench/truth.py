"""What a triangle mesh holds, counted with nothing of ffd2step: bodies, their outer
shells and voids, and the signed volume, for the parts section to hold the files to.

The algorithms differ from ffd2step's on purpose (a check that shared its code could
not see its errors):

- triangles are joined across an edge used by two of them in opposite directions; at
  an edge of more uses (bodies touching along a face or a line), going round the
  edge, a use that runs backwards is joined with the next one (across the material
  between them); where that joins one body to itself there (a void touching the outer
  skin along an edge), a use that runs forwards is joined with the next one instead
  (across the empty space), so that every shell bounds one region of empty space;
- a closed body is one whose every edge is used once in each direction within it;
- whether one closed body lies inside another is decided by ray parity (an odd number
  of crossings of a ray from a point just inside the first, voted over three
  directions; ffd2step takes the winding number);
- outer shells are the closed bodies inside an even number of others, voids those
  inside an odd number; the signed volume is the sum over every triangle as read.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


@dataclass(frozen=True)
class MeshTruth:
    """triangles: as read; bodies: connected surfaces; closed: bodies that are closed;
    outer, voids: closed bodies inside an even and an odd number of others;
    signed_volume: of all triangles as read."""

    triangles: int
    bodies: int
    closed: int
    outer: int
    voids: int
    signed_volume: float


def _read(path) -> tuple[np.ndarray, np.ndarray]:
    m = trimesh.load(str(path), process=False, force="mesh")
    v, inv = np.unique(np.asarray(m.vertices, dtype=float), axis=0, return_inverse=True)
    return v, inv.ravel()[np.asarray(m.faces)]


def touching_distance(v: np.ndarray) -> float:
    """How far a face's corner may lie off another face's plane for the two to lie on
    one another (bodies touching): binary STL coordinates are float32, rounded to
    2^-23 of their magnitude (3e-5 at 300 mm), and CAD exports carry a few times that
    (1.7e-4 seen at 280 mm in a Fusion 360 multi-body export); sixteen such steps, or 1e-9 of the
    part's size where that is larger."""
    big = float(np.abs(v).max())
    return max(16 * float(np.spacing(np.float32(big))), 1e-9 * float(np.linalg.norm(np.ptp(v, axis=0))))


def _ring(w: np.ndarray, h: np.ndarray, d: np.ndarray, forward: np.ndarray, eps: float) -> np.ndarray:
    """The uses of one edge in order round it: by the angle of their wings ``w``
    (k, 3) about ``d`` (3,); neighbours whose far corners (at ``h`` (k,) from the
    edge) lie within ``eps`` of each other's plane lie on one another and go forward first."""
    angle = np.arctan2(w @ np.cross(d, w[0]), w @ w[0]) % (2 * np.pi)
    order = np.argsort(angle)
    a = angle[order]
    gaps = np.diff(np.r_[a, a[0] + 2 * np.pi])
    tied = gaps * np.minimum(h[order], np.roll(h[order], -1)) < eps
    if tied.all():
        return order
    # start the ring after a gap that is no tie, so that no group of touching faces wraps
    start = (int(np.nonzero(~tied)[0][0]) + 1) % len(a)
    order, tied = np.roll(order, -start), np.roll(tied, -start)
    group = np.cumsum(np.r_[0, ~tied[:-1]])
    return order[np.lexsort((~forward[order], group))]


def _links(v: np.ndarray, f: np.ndarray, across_material: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """((k, 2) triangle pairs joined across their shared edges (see the module), (k,)
    the edge of each pair): at an edge of more than two uses, going round it, a
    backward use is joined with the next (forward) use across the material between
    them, or (``across_material`` False) a forward use with the next backward one
    across the empty space between them."""
    n = len(f)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    third = np.concatenate([f[:, 2], f[:, 0], f[:, 1]])
    tri = np.tile(np.arange(n), 3)
    fwd = e[:, 0] < e[:, 1]
    lo, hi = np.minimum(e[:, 0], e[:, 1]), np.maximum(e[:, 0], e[:, 1])
    _, key = np.unique(np.stack([lo, hi], axis=1), axis=0, return_inverse=True)
    key = key.ravel()
    order = np.argsort(key, kind="stable")
    starts = np.flatnonzero(np.r_[True, key[order][1:] != key[order][:-1], True])
    pairs, edges = [], []
    eps = touching_distance(v)
    for lo_i, hi_i in zip(starts[:-1], starts[1:]):
        uses = order[lo_i:hi_i]
        if len(uses) == 2:
            a, b = uses
            if fwd[a] != fwd[b]:
                pairs.append((tri[a], tri[b]))
                edges.append(key[a])
            continue
        if len(uses) % 2 or np.count_nonzero(fwd[uses]) * 2 != len(uses):
            continue
        # going round the edge (angle about its direction d), a forward use's normal
        # points to growing angles and a backward one's to falling ones: the material
        # of a body lies between a backward use and the next use, which is forward
        p0, p1 = v[lo[uses[0]]], v[hi[uses[0]]]
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        w = v[third[uses]] - p0
        w -= np.outer(w @ d, d)
        h = np.linalg.norm(w, axis=1)
        ring = uses[_ring(w / h[:, None], h, d, fwd[uses], eps)]
        for k in range(len(ring)):
            a, b = ring[k], ring[(k + 1) % len(ring)]
            if (not fwd[a] and fwd[b]) if across_material else (fwd[a] and not fwd[b]):
                pairs.append((tri[a], tri[b]))
                edges.append(key[a])
    return np.array(pairs, dtype=np.int64).reshape(-1, 2), np.array(edges, dtype=np.int64)


def _shells(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(t,) int: the shell of each triangle. Bodies are joined across their material
    (bodies touching stay apart); where that joins a body to itself round an edge of
    four or more uses (a void touching the outer skin along an edge), the edge's uses
    are joined across the empty space instead, so that each shell bounds one region of
    empty space, as a B-rep shell does."""
    links, edge = _links(v, f)
    n = len(f)
    label = _components(links, n)
    uses = np.bincount(edge, minlength=int(edge.max()) + 1 if len(edge) else 0)
    many = np.nonzero(uses > 1)[0]  # edges of more than two uses link more than one pair
    pinched = [e for e in many.tolist() if len(np.unique(label[links[edge == e].ravel()])) == 1]
    if not pinched:
        return label
    empty, empty_edge = _links(v, f, across_material=False)
    keep = ~np.isin(edge, pinched)
    links = np.concatenate([links[keep], empty[np.isin(empty_edge, pinched)]])
    return _components(links, n)


def _components(links: np.ndarray, n: int) -> np.ndarray:
    g = coo_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)[1]


def _closed(f: np.ndarray, label: np.ndarray, count: int) -> np.ndarray:
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    lab = np.tile(label, 3)
    ok = np.ones(count, dtype=bool)
    d = {}
    for (a, b), c in zip(e.tolist(), lab.tolist()):
        d[(c, a, b)] = d.get((c, a, b), 0) + 1
    for (c, a, b), k in d.items():
        if k != 1 or d.get((c, b, a), 0) != 1:
            ok[c] = False
    return ok


def _crossings(origin: np.ndarray, direction: np.ndarray, tris: np.ndarray) -> int:
    """Möller-Trumbore: how many triangles (t, 3, 3) the ray crosses."""
    v0, v1, v2 = tris[:, 0], tris[:, 1], tris[:, 2]
    e1, e2 = v1 - v0, v2 - v0
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-300
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - v0
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    return int(np.sum(ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)))


def mesh_truth(path, seed: int = 0) -> MeshTruth:
    v, f = _read(path)
    count_in = len(f)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    signed = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    label = _shells(v, f)
    # a shell thinner than the touching distance beside a thicker one encloses nothing
    # (a fin of no thickness on a body's edge, a face written twice, a sliver of four
    # nearly collinear corners): it is no body
    n = int(label.max()) + 1
    area2 = np.bincount(label, weights=np.linalg.norm(np.cross(b - a, c - a), axis=1), minlength=n)
    vol = np.abs(np.bincount(label, weights=np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0, minlength=n))
    diag = float(np.linalg.norm(np.ptp(v, axis=0)))
    solid = 4.0 * vol > touching_distance(v) * area2  # thickness ~ 2 volume / area
    kept = solid[label] if np.any(solid) else np.ones(len(label), dtype=bool)
    f, a, b, c = f[kept], a[kept], b[kept], c[kept]
    _, label = np.unique(label[kept], return_inverse=True)
    label = label.ravel()
    count = int(label.max()) + 1 if len(label) else 0
    closed = _closed(f, label, count)
    ids = np.nonzero(closed)[0]
    rng = np.random.default_rng(seed)
    dirs = rng.normal(size=(3, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    box = {int(i): (v[f[label == i]].reshape(-1, 3).min(0), v[f[label == i]].reshape(-1, 3).max(0)) for i in ids}
    depth = {}
    for i in ids.tolist():
        mine = np.nonzero(label == i)[0]
        t = mine[np.argmax(np.linalg.norm(np.cross(b[mine] - a[mine], c[mine] - a[mine]), axis=1))]
        n = np.cross(b[t] - a[t], c[t] - a[t])
        n /= np.linalg.norm(n)
        vol_i = np.einsum("ij,ij->i", a[mine], np.cross(b[mine], c[mine])).sum()
        inward = -n if vol_i > 0 else n  # into the body's material side of this shell
        point = (a[t] + b[t] + c[t]) / 3 + inward * 1e-7 * diag
        d = 0
        for j in ids.tolist():
            lo, hi = box[j]
            if j == i or np.any(point < lo) or np.any(point > hi):
                continue
            tris = v[f[label == j]]
            votes = sum(_crossings(point, dv, tris) % 2 for dv in dirs)
            d += int(votes >= 2)
        depth[i] = d
    outer = sum(1 for d in depth.values() if d % 2 == 0)
    return MeshTruth(
        triangles=count_in,
        bodies=int(count),
        closed=int(closed.sum()),
        outer=outer,
        voids=len(depth) - outer,
        signed_volume=signed,
    )
