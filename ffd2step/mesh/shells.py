"""Shells and solids: which polygons bound one body, and which bodies lie in which.

Three steps (``docs/design.md``, "Shells, voids and touching bodies"):

1. :func:`pair_polygons`: every edge use is paired with the use of the polygon across
   it. An edge of two uses pairs them; at an edge of more than two (bodies touching
   along a face or an edge) the uses are sorted by the angle of their wing about the
   edge and a use running backward along it, which bounds the material sector after
   it, pairs with the next use, which must run forward. Components are the polygons
   so connected; one is closed when every use in it is paired with an opposite one.
2. :func:`nest`: which closed components enclose which, by the generalized winding
   number of a few test points of each with respect to the others (Jacobson, Kavan
   and Sorkine-Hornung 2013; the solid angle of a triangle by Van Oosterom and
   Strackee 1983), a bounding-box test first.
3. :func:`solids`: an outward shell is a solid, the inward shells directly inside it
   are its voids; an inward shell nothing encloses is turned outward; a shell whose
   orientation does not fit where it lies is a body overlapping another, kept a
   solid of its own and said.

Owns: polygon pairing, shells, solids, voids and touching bodies. Layer ``mesh``: may
import base, ``geometry``, ``io`` and ``mesh``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import placement
from ..geometry import polygons as pg

#: Test points per closed component for the winding-number vote (the centroids of
#: its largest polygons that have no coincident twin in another body).
TEST_POINTS = 5
#: A winding number this far from an integer is a point on the other surface: no vote.
_ON_SURFACE = 0.25
#: A point in a triangle's plane counts as on it where the winding number's denominator
#: is below this share of ``|a||b||c|`` (0 on its boundary, negative inside): the
#: point is inside, or outside within about this share of its distance to the corners
#: from an edge, where rounding decides the solid angle.
_EDGE_SLACK = 1e-6
#: Up to this many point-triangle pairs a component's winding numbers are summed
#: over every triangle, above by :class:`WindingTree`.
_EXACT_PAIRS = 1 << 20
#: Point-triangle pairs per vectorized block of the winding-number sum.
_BLOCK = 1 << 17


@dataclass(frozen=True, kw_only=True)
class Pairing:
    """How the polygons join into shells.

    pairs : (k, 2) int polygon pairs across edges (manifold and radial)
    same_dir : (k,) bool, the two uses run the same way (inconsistent winding)
    component : (p,) int, the component of each polygon
    closed : (c,) bool, every edge use of the component is paired with an opposite one
    touching_edges : edges of more than two uses, all paired (bodies touching there)
    unpaired_edges : edges of more than two uses where some use stays unpaired
    """

    pairs: np.ndarray
    same_dir: np.ndarray
    component: np.ndarray
    closed: np.ndarray
    touching_edges: int
    unpaired_edges: int


def manifold_pairs(nvert: int, indices: np.ndarray, offsets: np.ndarray):
    """Edges of exactly two uses as polygon pairs: (pairs (k, 2) int, same direction
    (k,) bool, corner rows (k, 2) int of the two uses, non-manifold corners (m,) bool:
    corners on an edge of more than two uses)."""
    edges = pg.directed_edges(indices, offsets)
    key = pg.edge_keys(edges, nvert)
    poly = pg.polygon_of_corner(offsets)
    _, inv, count = np.unique(key, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind="stable")
    manifold = count[inv] == 2
    srt = order[manifold[order]]
    rows = np.stack([srt[0::2], srt[1::2]], axis=1)
    pairs = poly[rows]
    same_dir = edges[rows[:, 0], 0] == edges[rows[:, 1], 0]
    return pairs, same_dir, rows, count[inv] > 2


def radial_pairs(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray, coincident: float):
    """Pair the uses of every edge of more than two uses by their order about the edge.

    Each use's wing is the direction from the edge into its polygon (towards the
    polygon's centroid, perpendicular to the edge); with outward normals a use running
    against the edge's canonical direction (low to high vertex id) has the material
    sector after its wing (counter-clockwise about the edge), a use running along it
    the sector before. Wings within ``coincident`` of each other (their angle
    difference times the shorter wing's length: faces that coincide, as two bodies'
    copies of a face they share) count as one angle, forward first, so that the
    zero-width sector between two touching bodies is outside both. Sorted so, the uses
    of an edge where bodies meet alternate backward, forward, ..., and three pairings
    are made (:class:`RadialPairs`): the body pairing (a backward use with the next
    use, which must run forward: the two faces of each material wedge), the shell
    pairing (a forward use with the next, backward one: the two faces of each wedge
    of the outside) and, for a body turned inside out, its body pairing (ties
    backward first). A pairing is complete at an edge when it pairs all its uses.
    """
    edges = pg.directed_edges(indices, offsets)
    key = pg.edge_keys(edges, len(vertices))
    _, inv, count = np.unique(key, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    corners = np.nonzero(count[inv] > 2)[0]
    if len(corners) == 0:
        none = np.zeros(0, dtype=np.int64)
        return RadialPairs(
            edges=none,
            corners=none,
            start=none,
            pairs=[np.zeros((0, 2), dtype=np.int64)] * 3,
            group=[none] * 3,
            complete=[np.zeros(0, dtype=bool)] * 3,
        )
    forward, theta, reach = _wings(vertices, indices, offsets, edges[corners], corners)
    group = inv[corners]
    order = np.lexsort((theta, group))
    gr, cluster, rot, size_g = _radial_order(group[order], theta[order], reach[order], coincident)
    fwd = forward[order][rot]
    uses = corners[order][rot]
    edge_ids = np.unique(gr)
    found = [
        _pairing(gr, fwd, cluster, uses, size_g, lead_forward=True, ties_forward_first=True),
        _pairing(gr, fwd, cluster, uses, size_g, lead_forward=False, ties_forward_first=True),
        _pairing(gr, fwd, cluster, uses, size_g, lead_forward=False, ties_forward_first=False),
    ]
    return RadialPairs(
        edges=edge_ids,
        corners=uses[np.argsort(gr, kind="stable")],
        start=np.searchsorted(np.sort(gr), edge_ids),
        pairs=[f[0] for f in found],
        group=[f[1] for f in found],
        complete=[f[2] for f in found],
    )


def _wings(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray, e: np.ndarray, corners: np.ndarray):
    """Each use's wing about its edge (see :func:`radial_pairs`).

    e : (k, 2) int, the directed edges of the uses ``corners`` (k,) int.
    Returns (forward (k,) bool: the use runs from the edge's lower vertex id, theta
    (k,) float: the wing's angle counter-clockwise about the edge, reach (k,) float:
    the wing's length)."""
    poly = pg.polygon_of_corner(offsets)
    centroid = _centroids(vertices, indices, offsets)
    lo, hi = np.minimum(e[:, 0], e[:, 1]), np.maximum(e[:, 0], e[:, 1])
    forward = e[:, 0] == lo
    d = vertices[hi] - vertices[lo]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    wing = centroid[poly[corners]] - vertices[lo]
    wing -= np.einsum("ij,ij->i", wing, d)[:, None] * d
    reach = np.linalg.norm(wing, axis=1)
    frame = pg.plane_frames(d)  # e1 x e2 = d: angles grow counter-clockwise about the edge
    theta = np.arctan2(np.einsum("ij,ij->i", wing, frame[:, 1]), np.einsum("ij,ij->i", wing, frame[:, 0]))
    return forward, theta, reach


def _centroids(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(p, 3) float: the mean of each polygon's corners."""
    poly = pg.polygon_of_corner(offsets)
    size = pg.sizes(offsets)
    return (
        np.stack([np.bincount(poly, weights=vertices[indices, a], minlength=len(size)) for a in range(3)], axis=1)
        / size[:, None]
    )


def _radial_order(g: np.ndarray, th: np.ndarray, ln: np.ndarray, coincident: float):
    """The uses' cyclic order about each edge, started after its widest gap.

    g, th, ln : (k,) the uses' edge group, angle and wing length, sorted by group then
    angle. Returns (group (k,) int in the rotated order, cluster (k,) int: uses of one
    angle within ``coincident`` share one, rot (k,) int: the rotated order as
    positions in the sorted one, size (edges,) int: the uses of each group)."""
    n = len(g)
    first = np.r_[True, g[1:] != g[:-1]]
    start = np.maximum.accumulate(np.where(first, np.arange(n), 0))
    last = np.r_[g[1:] != g[:-1], True]
    nxt = np.where(last, start, np.arange(n) + 1)
    gap = th[nxt] - th + np.where(last, 2 * np.pi, 0.0)
    # start each edge's cycle after its largest gap, so that no run of equal angles wraps
    by_gap = np.lexsort((gap, g))
    widest = by_gap[np.r_[g[by_gap][1:] != g[by_gap][:-1], True]]
    begin = np.empty(int(g.max()) + 1, dtype=np.int64)
    begin[g[widest]] = nxt[widest]
    size_g = np.bincount(g, minlength=len(begin))
    rank = (np.arange(n) - begin[g]) % size_g[g]
    rot = np.lexsort((rank, g))  # rotated order
    gr, thr, lnr = g[rot], th[rot], ln[rot]
    unwrapped = thr + np.where(np.arange(n)[rot] < begin[gr], 2 * np.pi, 0.0)
    new = np.r_[True, gr[1:] != gr[:-1]]
    step = np.r_[np.inf, np.diff(unwrapped)] * np.minimum(lnr, np.r_[np.inf, lnr[:-1]])
    cluster = np.cumsum(new | (step > coincident))
    return gr, cluster, rot, size_g


def _pairing(gr, fwd, cluster, uses, size_g, *, lead_forward: bool, ties_forward_first: bool):
    """Pairs where a use of the leading kind is followed by one of the other: (pairs
    (m, 2) int corners, their edge groups (m,) int, complete (edges,) bool)."""
    n = len(gr)
    o = np.lexsort((fwd != ties_forward_first, cluster, gr))
    gg, ff, uu = gr[o], fwd[o], uses[o]
    head = np.r_[True, gg[1:] != gg[:-1]]
    tail = np.r_[gg[1:] != gg[:-1], True]
    beg = np.maximum.accumulate(np.where(head, np.arange(n), 0))
    after = np.where(tail, beg, np.arange(n) + 1)
    take = (ff == (not lead_forward)) & (ff[after] == lead_forward)
    done = np.zeros(len(size_g), dtype=np.int64)
    np.add.at(done, gg[take], 2)
    return np.stack([uu[take], uu[after[take]]], axis=1), gg[take], done == size_g


@dataclass(frozen=True, kw_only=True)
class RadialPairs:
    """The ways of pairing the uses of the edges of more than two uses.

    edges : (e,) int, ids of those edges (into the sorted unique edge keys)
    corners, start : (u,) int, their uses (corners) edge by edge; (e,) int, where each
        edge's run starts
    pairs, group, complete : per way, corner pairs (k, 2) int, their edge ids (k,) int,
        and per edge id whether the way pairs all its uses; the ways are BODY (a
        backward use with the next, forward, one: bodies touching stay apart), SHELL
        (a forward use with the next, backward, one: the shells of one body touching
        itself stay apart) and INSIDE_OUT (the body pairing of a body turned inside out)
    """

    edges: np.ndarray
    corners: np.ndarray
    start: np.ndarray
    pairs: list
    group: list
    complete: list


BODY, SHELL, INSIDE_OUT = 0, 1, 2


def pair_polygons(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray, coincident: float) -> Pairing:
    """Components and closedness from manifold and radial pairs (:func:`radial_pairs`).

    At an edge of more than two uses the body pairing is taken where it pairs all, else
    the inside-out one; where that puts every use of the edge in one component (one
    body touching itself, as a void meeting the outside along an edge) the shell
    pairing instead, so that each shell (the boundary of one region of the body's
    outside: the outer one, a void) stays a 2-manifold of its own."""
    npoly = len(offsets) - 1
    pairs, same_dir, rows, _ = manifold_pairs(len(vertices), indices, offsets)
    poly = pg.polygon_of_corner(offsets)
    radial = radial_pairs(vertices, indices, offsets, coincident)
    nedge = len(radial.complete[BODY])
    way = np.full(nedge, -1)
    way[radial.complete[INSIDE_OUT]] = INSIDE_OUT
    way[radial.complete[BODY]] = BODY

    def components(way):
        chosen = [radial.pairs[k][way[radial.group[k]] == k] for k in (BODY, SHELL, INSIDE_OUT)]
        across = np.concatenate(chosen) if chosen else np.zeros((0, 2), dtype=np.int64)
        every = np.concatenate([pairs, poly[across]])
        return across, every, pg.connected_components(npoly, every)

    across, every, component = components(way)
    if len(radial.edges):
        comp = component[poly[radial.corners]]
        itself = np.zeros(nedge, dtype=bool)
        itself[radial.edges] = np.minimum.reduceat(comp, radial.start) == np.maximum.reduceat(comp, radial.start)
        switch = itself & (way == BODY) & radial.complete[SHELL]
        if np.any(switch):
            way[switch] = SHELL
            across, every, component = components(way)
    ncomp = int(component.max()) + 1 if npoly else 0
    # a use is closed when it is paired with an opposite one, or (at an edge left
    # unpaired) its edge runs once each way within its component: a cube with a fin on
    # one edge is closed, the fin open
    ok = _balanced_in_component(indices, offsets, component[poly])
    ok[rows[~same_dir].ravel()] = True
    ok[across.ravel()] = True
    bad = np.zeros(ncomp, dtype=bool)
    np.logical_or.at(bad, component[poly[~ok]], True)
    paired = way[radial.edges] >= 0
    return Pairing(
        pairs=every,
        same_dir=np.r_[same_dir, np.zeros(len(across), dtype=bool)],
        component=component,
        closed=~bad,
        touching_edges=int(paired.sum()),
        unpaired_edges=int((~paired).sum()),
    )


def _balanced_in_component(indices: np.ndarray, offsets: np.ndarray, label: np.ndarray) -> np.ndarray:
    """(m,) bool per corner: its directed edge is the only one so in its component
    (``label`` (m,) int per corner) and its reverse is there exactly once too."""
    fwd, rev = pg.directed_edge_keys(pg.directed_edges(indices, offsets), label)
    keys, counts = np.unique(fwd, return_counts=True)

    def count(k):
        at = np.clip(np.searchsorted(keys, k), 0, len(keys) - 1)
        return np.where(keys[at] == k, counts[at], 0)

    return (count(fwd) == 1) & (count(rev) == 1)


def twins(indices: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(p,) int: for each polygon another one with the same vertex set (its reverse:
    true duplicates are gone by now), or -1."""
    size = pg.sizes(offsets)
    width = int(size.max()) if len(size) else 3
    key = np.full((len(size), width), -1, dtype=np.int64)
    key[pg.polygon_of_corner(offsets), pg.rank_in_runs(size)] = indices
    key.sort(axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    out = np.full(len(size), -1, dtype=np.int64)
    count = np.bincount(inverse, minlength=len(first))
    # the first of each set points at the last, every other one at the first
    lastof = np.zeros(len(first), dtype=np.int64)
    np.maximum.at(lastof, inverse, np.arange(len(size)))
    many = count[inverse] > 1
    is_first = np.arange(len(size)) == first[inverse]
    out[many & is_first] = lastof[inverse[many & is_first]]
    out[many & ~is_first] = first[inverse[many & ~is_first]]
    return out


def signed_volumes(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray, component: np.ndarray) -> np.ndarray:
    """(c,) float: the signed volume each component's polygons enclose (divergence
    theorem over a fan of each polygon, about a point of the mesh: about the origin
    the sum cancels far from it, docs/design.md "Placement"; positive for an outward
    closed surface)."""
    tri, tri_poly = pg.fan_triangles(indices, offsets)
    p = placement.shift(vertices, -placement.centre(vertices[indices]))[tri]
    vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])) / 6.0
    return np.bincount(component[tri_poly], weights=vol, minlength=int(component.max()) + 1)


def _solid_angles(p: np.ndarray, tri: np.ndarray, twice: np.ndarray, on: float) -> tuple[np.ndarray, np.ndarray]:
    """Per pair of a point p (k, 3) and a triangle tri (k, 3, 3) of doubled area twice
    (k,): its signed solid angle over 4π, and whether the point lies on it (see
    :func:`winding_numbers`)."""
    a, b, c = tri[:, 0] - p, tri[:, 1] - p, tri[:, 2] - p
    la, lb, lc = (np.sqrt(np.einsum("ij,ij->i", x, x)) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb
    den += np.einsum("ij,ij->i", b, c) * la
    touch = (np.abs(num) <= on * twice) & (den <= _EDGE_SLACK * la * lb * lc)
    return np.arctan2(num, den) / (2 * np.pi), touch


def _pairwise(points, triangles, twice, q, t, on, out, touch) -> None:
    """Add the solid angles of the pairs (points[q], triangles[t]) to out[q], in blocks."""
    for lo in range(0, len(q), _BLOCK):
        qq, tt = q[lo : lo + _BLOCK], t[lo : lo + _BLOCK]
        w, hit = _solid_angles(points[qq], triangles[tt], twice[tt], on)
        out += np.bincount(qq, weights=w, minlength=len(out))
        touch |= np.bincount(qq, weights=hit, minlength=len(out)) > 0


def winding_numbers(points: np.ndarray, triangles: np.ndarray, on: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The generalized winding number of each point with respect to a triangle soup,
    every triangle summed (:class:`WindingTree` is the fast one).

    points : (q, 3) float; triangles : (t, 3, 3) float corners. Returns (q,) float:
    the sum of the triangles' signed solid angles seen from the point over 4π (1 inside
    a closed outward surface, 0 outside), and (q,) bool: the point lies on a triangle,
    within ``on`` of its plane and inside it or on its boundary. There the triangle's
    solid angle is ±2π with the sign of the rounding, so the sum is 0 or 1 by chance,
    not the 1/2 of a point on the surface: such a point says nothing. The solid angle
    is Van Oosterom and Strackee's ``2 atan2(a·(b×c), |a||b||c| + (a·b)|c| + (a·c)|b|
    + (b·c)|a|)``; its numerator is the triangle's doubled area times the point's
    distance from its plane, and the denominator is not positive where the point is
    in the plane inside the triangle (``|a||b||c|`` times a product of the half-angle
    cosines of the corners about the point).
    """
    out = np.zeros(len(points))
    touch = np.zeros(len(points), dtype=bool)
    if len(points) == 0 or len(triangles) == 0:
        return out, touch
    twice = np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1)
    per = max(1, _BLOCK // len(triangles))
    for lo in range(0, len(points), per):
        q = np.repeat(np.arange(lo, min(lo + per, len(points))), len(triangles))
        t = np.tile(np.arange(len(triangles)), len(q) // len(triangles))
        _pairwise(points, triangles, twice, q, t, on, out, touch)
    return out, touch


class WindingTree:
    """Generalized winding numbers by a tree over the triangles (Barill, Dickson,
    Schmidt, Levin and Jacobson, *Fast winding numbers for soups and clouds*, 2018):
    a cluster of triangles whose bounding sphere (radius r about its area-weighted
    centre c) is farther than ``FAR`` r from the point counts by its expansion
    about c, ``a·y/|y|³ + M : (I/|y|³ - 3 y yᵀ/|y|⁵)`` with y = c - p, a = Σ A_t n_t
    (the area vectors) and M = Σ (x_t - c) (A_t n_t)ᵀ (x_t the triangles' centroids),
    over 4π; a nearer leaf adds its triangles exactly (Van Oosterom and Strackee).
    Each far term is off by O((r/|y|)²) of its own; the vote needs the sum to a
    quarter (measured with ``FAR`` 2: within 0.022 of the exact sum at random points
    in the boxes of an icosphere, fandisk and a Voron part of 79,142 triangles). Points
    on a triangle are found, as in :func:`winding_numbers`, among the exact ones: a
    triangle within reach of the point is never in a far cluster.

    triangles : (t, 3, 3) float. Leaves hold ``LEAF`` triangles in Morton order of
    their centroids; the tree is complete and binary, node k's children 2k+1, 2k+2.
    """

    LEAF = 8
    FAR = 2.0

    def __init__(self, triangles: np.ndarray):
        self.origin = triangles.reshape(-1, 3).mean(axis=0) if len(triangles) else np.zeros(3)
        tri = triangles - self.origin
        centroid = tri.mean(axis=1)
        lo, hi = centroid.min(axis=0), centroid.max(axis=0)
        cell = np.clip(((centroid - lo) / np.maximum(hi - lo, 1e-300) * 1023).astype(np.int64), 0, 1023)
        code = np.zeros(len(tri), dtype=np.int64)
        for bit in range(10):
            for axis in range(3):
                code |= ((cell[:, axis] >> bit) & 1) << (3 * bit + axis)
        order = np.argsort(code, kind="stable")
        self.tri = tri[order]
        self.twice = np.linalg.norm(np.cross(self.tri[:, 1] - self.tri[:, 0], self.tri[:, 2] - self.tri[:, 0]), axis=1)
        vec = 0.5 * np.cross(self.tri[:, 1] - self.tri[:, 0], self.tri[:, 2] - self.tri[:, 0])
        x = centroid[order]
        leaves = max(1, -(-len(tri) // self.LEAF))
        self.depth = int(np.ceil(np.log2(leaves))) if leaves > 1 else 0
        nleaf = 1 << self.depth
        first_leaf = nleaf - 1
        total = 2 * nleaf - 1
        # leaf ranges, then each inner node's range is its leaves'
        bounds = np.minimum(np.arange(nleaf + 1) * self.LEAF, len(tri))
        start = np.zeros(total, dtype=np.int64)
        stop = np.zeros(total, dtype=np.int64)
        start[first_leaf:] = bounds[:-1]
        stop[first_leaf:] = bounds[1:]
        for level in range(self.depth - 1, -1, -1):
            k = np.arange((1 << level) - 1, (1 << (level + 1)) - 1)
            start[k], stop[k] = start[2 * k + 1], stop[2 * k + 2]
        cum = np.zeros((len(tri) + 1, 3))
        np.cumsum(vec, axis=0, out=cum[1:])
        weight = np.linalg.norm(vec, axis=1)
        cw = np.r_[0.0, np.cumsum(weight)]
        cx = np.zeros((len(tri) + 1, 3))
        np.cumsum(x * weight[:, None], axis=0, out=cx[1:])
        cxa = np.zeros((len(tri) + 1, 3, 3))
        np.cumsum(x[:, :, None] * vec[:, None, :], axis=0, out=cxa[1:])
        self.a = cum[stop] - cum[start]
        mass = cw[stop] - cw[start]
        self.empty = stop == start
        safe = np.where(mass > 0, mass, 1.0)
        mean = (cx[stop] - cx[start]) / safe[:, None]
        self.c = np.where((mass > 0)[:, None], mean, 0.0)
        self.m = (cxa[stop] - cxa[start]) - self.c[:, :, None] * self.a[:, None, :]
        # bounding spheres: the leaves' from their corners, the others' from their children's
        r = np.zeros(total)
        corner = np.linalg.norm(self.tri - np.repeat(self.c[first_leaf:], np.diff(bounds), axis=0)[:, None], axis=2)
        has = ~self.empty[first_leaf:]
        r[first_leaf:][has] = np.maximum.reduceat(corner.max(axis=1), bounds[:-1][has])
        for level in range(self.depth - 1, -1, -1):
            k = np.arange((1 << level) - 1, (1 << (level + 1)) - 1)
            kids = np.stack([2 * k + 1, 2 * k + 2], axis=1)
            reach = r[kids] + np.linalg.norm(self.c[kids] - self.c[k][:, None], axis=2)
            r[k] = np.where(self.empty[kids], 0.0, reach).max(axis=1)
        self.r = r
        self.first_leaf = first_leaf

    def __call__(self, points: np.ndarray, on: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(q,) winding numbers and (q,) on-surface flags, as :func:`winding_numbers`."""
        p = points - self.origin
        out = np.zeros(len(p))
        touch = np.zeros(len(p), dtype=bool)
        if len(p) == 0 or len(self.tri) == 0:
            return out, touch
        q = np.arange(len(p))
        node = np.zeros(len(p), dtype=np.int64)
        while len(q):
            keep = ~self.empty[node]
            q, node = q[keep], node[keep]
            y = self.c[node] - p[q]
            d2 = np.einsum("ij,ij->i", y, y)
            far = d2 > (self.FAR * self.r[node]) ** 2
            if np.any(far):
                fq, fn, fy, fd2 = q[far], node[far], y[far], d2[far]
                inv3 = fd2**-1.5
                term = np.einsum("ij,ij->i", self.a[fn], fy) * inv3
                m = self.m[fn]
                term += np.trace(m, axis1=1, axis2=2) * inv3 - 3 * np.einsum("ij,ijk,ik->i", fy, m, fy) * inv3 / fd2
                out += np.bincount(fq, weights=term, minlength=len(p)) / (4 * np.pi)
            q, node = q[~far], node[~far]
            leaf = node >= self.first_leaf
            if np.any(leaf):
                lq, ln = q[leaf], node[leaf] - self.first_leaf
                lo = ln * self.LEAF
                n = np.minimum(lo + self.LEAF, len(self.tri)) - lo
                tq = np.repeat(lq, n)
                tt = np.repeat(lo, n) + pg.rank_in_runs(n)
                _pairwise(p, self.tri, self.twice, tq, tt, on, out, touch)
            q, node = q[~leaf], node[~leaf]
            q, node = np.repeat(q, 2), (2 * node[:, None] + np.array([1, 2])).ravel()
        return out, touch


@dataclass(frozen=True, kw_only=True)
class Nesting:
    """Which closed components lie inside which.

    volume : (c,) float, signed volume (meaningful for closed components)
    depth : (c,) int, closed components enclosing each (-1 for an open one)
    parent : (c,) int, the innermost of them (-1: none)
    straddles : (s, 2) int rows (c, d): test points of c lie both inside and outside d,
        or c and d each inside the other
    unnested : (c,) bool, the components enclosing c are not nested in one another
    """

    volume: np.ndarray
    depth: np.ndarray
    parent: np.ndarray
    straddles: np.ndarray
    unnested: np.ndarray


def nest(
    vertices: np.ndarray,
    indices: np.ndarray,
    offsets: np.ndarray,
    component: np.ndarray,
    closed: np.ndarray,
    twin: np.ndarray,
    slack: float,
) -> Nesting:
    """Classify test points of every closed component against every other by the
    generalized winding number. ``slack`` (the distance under which points coincide)
    widens the bounding boxes (a point outside a component's box has winding number 0
    with respect to it) and says when a point lies on the other's surface (then it
    does not vote). A component encloses another when a test point of that one is
    inside it and none outside; points inside and outside is a straddle."""
    ncomp = len(closed)
    volume = signed_volumes(vertices, indices, offsets, component)
    depth = np.where(closed, 0, -1)
    parent = np.full(ncomp, -1, dtype=np.int64)
    none = Nesting(
        volume=volume,
        depth=depth,
        parent=parent,
        straddles=np.zeros((0, 2), dtype=np.int64),
        unnested=np.zeros(ncomp, dtype=bool),
    )
    if np.count_nonzero(closed) < 2:
        return none
    points, owner = _test_points(vertices, indices, offsets, component, closed, twin)
    table = _votes(vertices, indices, offsets, component, closed, points, owner, slack)
    if table is None:
        return none
    pair = np.stack([owner[table[:, 0]], table[:, 1]], axis=1)
    ukey, _, inv = pg.unique_rows(pair)
    inside = np.bincount(inv, weights=table[:, 2] == 1, minlength=len(ukey)) > 0
    outside = np.bincount(inv, weights=table[:, 2] == 0, minlength=len(ukey)) > 0
    enclosed = ukey[inside & ~outside]
    straddles = ukey[inside & outside]
    # two bodies each inside the other overlap (nested shells cannot)
    fwd, rev = pg.directed_edge_keys(enclosed, np.zeros(len(enclosed), dtype=np.int64))
    mutual = np.isin(fwd, rev)
    straddles = np.concatenate([straddles, enclosed[mutual]])
    enclosed = enclosed[~mutual]
    depth = depth + np.bincount(enclosed[:, 0], minlength=ncomp)
    # the innermost encloser: the one enclosed by the most others
    if len(enclosed):
        o = np.lexsort((depth[enclosed[:, 1]], enclosed[:, 0]))
        tail = np.r_[enclosed[o[1:], 0] != enclosed[o[:-1], 0], True]
        parent[enclosed[o[tail], 0]] = enclosed[o[tail], 1]
    has = parent >= 0
    unnested = np.zeros(ncomp, dtype=bool)
    unnested[has] = depth[parent[has]] != depth[has] - 1
    return Nesting(volume=volume, depth=depth, parent=parent, straddles=straddles, unnested=unnested)


def _test_points(vertices, indices, offsets, component: np.ndarray, closed: np.ndarray, twin: np.ndarray):
    """The test points of the closed components: the centroids of each one's
    ``TEST_POINTS`` largest polygons, those with a twin in another body last (a point
    on a face two bodies share is on both). Returns (points (t, 3) float, owner (t,)
    int: the component of each)."""
    ncomp = len(closed)
    centroid = _centroids(vertices, indices, offsets)
    area = 0.5 * np.linalg.norm(pg.newell_normals(vertices, indices, offsets), axis=1)
    shared = (twin >= 0) & (component[np.maximum(twin, 0)] != component)
    cand = np.nonzero(closed[component])[0]
    cand = cand[np.lexsort((-area[cand], shared[cand], component[cand]))]
    rank = pg.rank_in_runs(np.bincount(component[cand], minlength=ncomp)[np.unique(component[cand])])
    cand = cand[rank < TEST_POINTS]
    return centroid[cand], component[cand]


def _votes(vertices, indices, offsets, component, closed, points, owner, slack: float) -> np.ndarray | None:
    """Each test point against each closed component whose box (widened by
    ``slack``) holds it: (r, 3) int rows (point, component, vote), vote 1 inside, 0
    outside, -1 on its surface; None where no point is in another's box."""
    ncomp = len(closed)
    poly = pg.polygon_of_corner(offsets)
    lo = np.full((ncomp, 3), np.inf)
    hi = np.full((ncomp, 3), -np.inf)
    np.minimum.at(lo, component[poly], vertices[indices])
    np.maximum.at(hi, component[poly], vertices[indices])
    tri, tri_poly = pg.fan_triangles(indices, offsets)
    tri_comp = component[tri_poly]
    by_comp = np.argsort(tri_comp, kind="stable")
    bounds = np.searchsorted(tri_comp[by_comp], np.arange(ncomp + 1))

    rows: list[np.ndarray] = []
    for d in np.nonzero(closed)[0].tolist():
        inbox = np.all((points >= lo[d] - slack) & (points <= hi[d] + slack), axis=1) & (owner != d)
        q = np.nonzero(inbox)[0]
        if len(q) == 0:
            continue
        own = vertices[tri[by_comp[bounds[d] : bounds[d + 1]]]]
        if len(q) * len(own) <= _EXACT_PAIRS:
            w, touch = winding_numbers(points[q], own, slack)
        else:
            w, touch = WindingTree(own)(points[q], slack)
        r = np.rint(w)
        vote = np.where(touch | (np.abs(w - r) > _ON_SURFACE), -1, (r != 0).astype(np.int64))
        rows.append(np.stack([q, np.full(len(q), d), vote], axis=1))
    return np.concatenate(rows) if rows else None


def inside_out(nesting: Nesting, closed: np.ndarray) -> bool:
    """Whether every closed shell is reversed (outward where it should face inward and
    the other way round) and there are at least two: the mesh is inside out as a whole."""
    shut = np.nonzero(closed)[0]
    if len(shut) < 2:
        return False
    outward = nesting.volume[shut] > 0
    return bool(np.all(outward == (nesting.depth[shut] % 2 == 1)))


@dataclass(frozen=True, kw_only=True)
class Solids:
    """One solid per outward shell, with its voids.

    solid : (c,) int, the solid of each component (-1: open)
    void : (c,) bool, the component is an inner shell (a void) of its solid
    flip : (c,) bool, components to turn outward (inward shells nothing encloses,
        and inward shells of an overlap, kept as solids of their own)
    overlap : (c,) bool, components of bodies that overlap another
    notes : what was found, one line each
    """

    solid: np.ndarray
    void: np.ndarray
    flip: np.ndarray
    overlap: np.ndarray
    notes: list


#: At most this many overlaps are named one by one in the notes.
LISTED_OVERLAPS = 10


def solids(nesting: Nesting, closed: np.ndarray) -> Solids:
    """Solids from the nesting: going from the outermost shells in, a shell nothing
    encloses is a solid's outer shell (turned outward if it faces inward); inside a
    solid's outer shell an inward shell is a void of that solid, inside a void an
    outward shell is a solid again. A shell whose orientation is the same as its
    innermost encloser's (a body inside another's material, an inward shell inside a
    void) overlaps it and is a solid of its own, and so is every body whose test
    points straddle another's surface or whose enclosers are not nested: said in a
    note naming the components."""
    ncomp = len(closed)
    vol, depth, parent = nesting.volume, nesting.depth, nesting.parent
    outward = vol > 0
    flip = np.zeros(ncomp, dtype=bool)
    overlap = np.zeros(ncomp, dtype=bool)
    role = np.zeros(ncomp, dtype=np.int8)  # +1 outer shell of a solid, -1 a void
    notes: list[str] = []
    reasons: list[str] = []
    for c in np.nonzero(closed)[0][np.argsort(depth[closed], kind="stable")].tolist():
        p = int(parent[c])
        if p < 0:
            role[c] = 1
            flip[c] = not outward[c]
            continue
        expected = -role[p]
        if (1 if outward[c] else -1) == expected and not nesting.unnested[c]:
            role[c] = expected
            continue
        role[c] = 1
        flip[c] = not outward[c]
        overlap[[c, p]] = True
        if nesting.unnested[c]:
            reasons.append(
                f"component {c} lies inside components that do not lie inside one another (the innermost {p})"
            )
        elif role[p] > 0:
            reasons.append(f"component {c} lies inside the material of component {p}")
        else:
            reasons.append(f"component {c} faces inward inside the void of component {p}")
    for c, d in nesting.straddles.tolist():
        overlap[[c, d]] = True
        reasons.append(f"component {c} crosses the surface of component {d}")
    if reasons:
        shown = "; ".join(reasons[:LISTED_OVERLAPS])
        more = f"; and {len(reasons) - LISTED_OVERLAPS} more" if len(reasons) > LISTED_OVERLAPS else ""
        notes.append(f"bodies overlap: {shown}{more}: each stays a solid of its own")
    lead = np.nonzero(closed & (role > 0))[0]
    solid = np.full(ncomp, -1, dtype=np.int64)
    solid[lead] = np.arange(len(lead))
    void = closed & (role < 0)
    solid[void] = solid[parent[void]]
    return Solids(solid=solid, void=void, flip=flip, overlap=overlap, notes=notes)
