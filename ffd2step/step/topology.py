"""The B-rep of a core result as arrays: which edges a boundary segment becomes, the
Bézier pieces of its curve, the faces' loops in order.

A segment that crosses knot planes (region mode) is several edges, split at its
curve's knots and where its line crosses an interior knot line of either face on it
(docs/design.md, "Open CASCADE facts": Open CASCADE integrates each edge with one
Gauss rule, so no edge may cross a knot line); each edge is then one Bézier piece,
polynomial on both faces. Both B-reps of a core result, Open CASCADE's
(:mod:`ffd2step.occ_impl.brep`) and the STEP text written directly
(:mod:`.text`), take their edges' pieces and vertices from here
(:func:`edge_pieces`), so the two have the same topology and the same doubles.

Owns: :func:`face_loops`, :func:`segment_splits`, :func:`bezier_pieces`,
:class:`Pieces` and :func:`edge_pieces` (the edges and vertices as arrays),
:func:`part_counts`. Layer
``step``: may import base, ``geometry``, ``io``, ``mesh``, ``core`` and ``cad`` (numpy
only, no Open CASCADE).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..cad.extraction import evaluate_bspline, insert_knot
from ..core.result import CoreResult
from ..errors import InternalError
from ..geometry import polygons as pg
from ..geometry.spline_images import Knots
from ..tolerances import KNOT_MERGE, OCC_CONFUSION, SNAP_ABS_FACTOR


def face_loops(result: CoreResult) -> list[list[int]]:
    """The loop ids of each face, by face: the outer one first, then its holes."""
    loops = result.faces.loops
    out: list[list[int]] = [[] for _ in range(result.face_count)]
    for lid in np.lexsort((~loops.outer, loops.face)).tolist():
        out[int(loops.face[lid])].append(lid)
    return out


def part_counts(result: CoreResult) -> tuple[int, int, int]:
    """(shells, solids, voids) of the B-rep: one shell per component with faces; a
    solid per outward closed one, holding the voids (inward closed ones) inside it."""
    comps = np.unique(result.faces.groups.component[result.faces.face_group])
    closed, void = result.mesh.closed[comps], result.mesh.void[comps]
    return len(comps), int(np.sum(closed & ~void)), int(np.sum(closed & void))


def knot_line_crossings(p0, p1, u_knots: np.ndarray, v_knots: np.ndarray) -> np.ndarray:
    """Parameters t in (0, 1) where the segment p0 -> p1 (in a face's (u, v)) crosses
    the face's interior knot lines u = u_knots or v = v_knots (unsorted)."""
    out = []
    for c, ks in ((0, u_knots), (1, v_knots)):
        d = p1[c] - p0[c]
        if len(ks) and d != 0:
            out.append((ks - p0[c]) / d)
    return np.concatenate(out) if out else np.zeros(0)


def knot_line_crossings_of_segments(result: CoreResult, loops_of_face: list[list[int]]) -> list[list[np.ndarray]]:
    """Per boundary segment, where its line crosses an interior knot line of a face on
    it: one array of curve parameters per loop corner on it (faces without interior
    knots add none)."""
    edges, faces, surfaces = result.edges, result.faces, result.surfaces
    uv = faces.loop_uv.tolist()
    loop_edge = edges.loop_edge.tolist()
    loop_fwd = edges.loop_forward.tolist()
    offs = faces.loops.offsets.tolist()
    crossings: list[list[np.ndarray]] = [[] for _ in range(edges.count)]
    for f, lids in enumerate(loops_of_face):
        g = int(faces.face_group[f])
        uk, vk = surfaces.u_knots.of(g)[0], surfaces.v_knots.of(g)[0]
        if len(uk) == 0 and len(vk) == 0:
            continue
        for lid in lids:
            lo, hi = offs[lid], offs[lid + 1]
            for c in range(lo, hi):
                nxt = c + 1 if c + 1 < hi else lo
                a, b = (uv[c], uv[nxt]) if loop_fwd[c] else (uv[nxt], uv[c])  # curve direction
                crossings[loop_edge[c]].append(knot_line_crossings(a, b, uk, vk))
    return crossings


def split_parameters(knots: np.ndarray, extra: np.ndarray, points, min_length: float) -> list[float]:
    """One segment's split parameters: its curve's interior ``knots`` (k,) float, then
    the ``extra`` crossings (m,) float at least KNOT_MERGE (parameter) and
    ``min_length`` (chord) from every split and end. ``points(t)``: the curve at the
    parameters t (s,) -> (s, 3)."""
    ts = [0.0, *knots.tolist(), 1.0]
    for t in np.sort(extra).tolist():
        i = bisect.bisect(ts, t)
        if i == 0 or i == len(ts) or t - ts[i - 1] <= KNOT_MERGE or ts[i] - t <= KNOT_MERGE:
            continue
        p, a, b = points(np.array([t, ts[i - 1], ts[i]]))
        if np.linalg.norm(p - a) < min_length or np.linalg.norm(p - b) < min_length:
            continue
        ts.insert(i, t)
    return ts


def segment_splits(result: CoreResult, loops_of_face: list[list[int]], tolerance: float = OCC_CONFUSION) -> list:
    """Per boundary segment, its split parameters in curve direction (a list of floats
    from 0.0 to 1.0, its curve's knots among them), or None where it is one edge (no
    knots, no knot line of a face crossed). A crossing closer than ``SNAP_ABS_FACTOR
    tolerance`` (chord) to a split is not one: no edge shorter than that."""
    edges = result.edges
    crossings = knot_line_crossings_of_segments(result, loops_of_face)
    min_length = SNAP_ABS_FACTOR * tolerance
    out: list = [None] * edges.count
    knotted = edges.knots.extra() > 0
    for eid in np.nonzero(knotted | np.array([bool(c) for c in crossings], dtype=bool))[0].tolist():
        knots = edges.knots.of(eid)[0]
        extra = np.concatenate(crossings[eid]) if crossings[eid] else np.zeros(0)
        degree = int(edges.degree[eid])
        points = partial(evaluate_bspline, clamped(edges.knots, eid, degree), degree, edges.poles[eid])
        out[eid] = split_parameters(knots, extra, points, min_length)
    return out


def clamped(knots: Knots, i: int, degree: int) -> np.ndarray:
    """Item ``i``'s clamped knot vector, (2 degree + 2 + extra,) float: what
    :meth:`.Knots.full` gives, without its pass over every item's knots."""
    values, mults = knots.of(i)
    return np.concatenate([np.zeros(degree + 1), np.repeat(values, mults), np.ones(degree + 1)])


def bezier_pieces(poles: np.ndarray, knots: np.ndarray, degree: int, ts: list[float]) -> np.ndarray:
    """The curve (clamped knot vector ``knots``, (n + degree + 1,) float; ``poles``
    (n, 3) float) on each [ts[k], ts[k+1]] as a Bézier curve on [0, 1]: (len(ts) - 1,
    degree + 1, 3) float. ``ts`` holds the curve's interior knots, so every piece is
    one polynomial (knot insertion, Boehm's algorithm: :func:`.extraction.insert_knot`)."""
    for x in ts[1:-1]:
        knots, poles = insert_knot(knots, degree, poles, x, degree - int(np.sum(knots == x)))
    pieces = len(ts) - 1
    if len(poles) != pieces * degree + 1:
        raise InternalError("a segment's split parameters do not hold its curve's knots")
    return poles[np.arange(pieces)[:, None] * degree + np.arange(degree + 1)]


@dataclass(frozen=True)
class Pieces:
    """The B-rep's edges: each boundary segment's Bézier pieces, in curve direction.

    first : (e + 1,) int, segment s is pieces ``first[s]:first[s+1]``
    t : (k, 2) float, a piece's parameter range on its segment's curve
    degree : (k,) int; pole_first : (k + 1,) int, piece k's poles are
        ``poles[pole_first[k]:pole_first[k+1]]``; poles : (n, 3) float
    start, end : (k,) int, the B-rep vertex at each end (into ``vertices``)
    vertices : (v, 3) float
    """

    first: np.ndarray
    t: np.ndarray
    degree: np.ndarray
    pole_first: np.ndarray
    poles: np.ndarray
    start: np.ndarray
    end: np.ndarray
    vertices: np.ndarray


def edge_pieces(result: CoreResult, loops_of_face: list[list[int]], tolerance: float = OCC_CONFUSION) -> Pieces:
    """The pieces of every boundary segment (:func:`segment_splits`) and
    their vertices: one per mesh vertex of a component at the segments' ends, one at
    every split (the end of the piece before it)."""
    edges = result.edges
    splits = segment_splits(result, loops_of_face, tolerance)
    split = np.array([ts is not None for ts in splits], dtype=bool)
    count = np.array([1 if ts is None else len(ts) - 1 for ts in splits], dtype=np.int64)
    first = pg.offsets_from_sizes(count)
    degree = np.repeat(edges.degree, count)
    pole_first = pg.offsets_from_sizes(degree + 1)
    poles = np.empty((int(pole_first[-1]), 3))
    t = np.tile([0.0, 1.0], (int(first[-1]), 1))
    whole = np.nonzero(~split)[0]
    for pos, stacked in edges.poles.classes(whole):
        d1 = stacked.shape[1]
        rows = pole_first[first[whole[pos]]][:, None] + np.arange(d1)
        poles[rows] = stacked
    for s in np.nonzero(split)[0].tolist():
        ts, d = splits[s], int(edges.degree[s])
        pieces = bezier_pieces(edges.poles[s], clamped(edges.knots, s, d), d, ts)
        lo = first[s]
        poles[pole_first[lo] : pole_first[lo + len(pieces)]] = pieces.reshape(-1, 3)
        t[lo : lo + len(pieces), 0], t[lo : lo + len(pieces), 1] = ts[:-1], ts[1:]
    # the vertices: a segment's ends per (component, mesh vertex), then its splits
    keys, inverse = np.unique(
        np.stack([np.repeat(edges.component, 2), edges.ends.ravel()], axis=1), axis=0, return_inverse=True
    )
    ends = inverse.reshape(-1, 2)
    start = np.empty(len(degree), dtype=np.int64)
    end = np.empty(len(degree), dtype=np.int64)
    start[first[:-1]], end[first[1:] - 1] = ends[:, 0], ends[:, 1]
    inner = np.ones(len(degree), dtype=bool)
    inner[first[1:] - 1] = False  # a piece that ends at a split
    split_ids = len(keys) + np.arange(int(inner.sum()))
    end[inner] = split_ids
    start[np.nonzero(inner)[0] + 1] = split_ids
    vertices = np.concatenate([result.vertex_images[keys[:, 1]], poles[pole_first[1:][inner] - 1]])
    return Pieces(first, t, degree, pole_first, poles, start, end, vertices)
