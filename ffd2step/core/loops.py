"""Grouping the cut pieces and chaining their boundary loops (paper Sect. 3.3.2),
the algorithms behind the faces stage (:mod:`.faces`).

1. *Groups*: the pieces of one region in one knot box: one surface each.
2. *Loops*: directed piece edges whose reverse is not in the same group are the
   group's boundary; they chain into cycles. Counter-clockwise cycles in (σ, τ)
   are outer loops, clockwise ones holes; each outer loop with its holes is one
   face (a connected region of the group).

Owns: grouping of pieces and chaining of boundary loops (:class:`Loops`), used by stage
5. Layer ``core``: may import base, ``geometry``, ``io``, ``mesh`` and the core stages
that run before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InternalError
from ..geometry import polygons as pg


@dataclass(frozen=True)
class Loops:
    """Boundary loops of all groups.

    vertices, offsets : ragged, vertex ids of each loop in traversal order
        (the edge from corner c goes to corner c+1, cyclically)
    group : (L,) int; face : (L,) int; outer : (L,) bool
    """

    vertices: np.ndarray
    offsets: np.ndarray
    group: np.ndarray
    face: np.ndarray
    outer: np.ndarray

    @property
    def count(self) -> int:
        return len(self.offsets) - 1


def group_sub_polygons(region_of_sub: np.ndarray, box: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 1: group id of each sub-polygon -> (group (q,), group_region (g,), group_box (g, 3)).

    Groups are numbered knot box first, so their samples reach the lattice sorted by
    box. ``box`` is -1 on axes that did not cut a sub-polygon (region mode)."""
    key = np.concatenate([box + 1, region_of_sub[:, None]], axis=1)
    ukey, _, group = pg.unique_rows(key)
    return group, ukey[:, 3], ukey[:, :3] - 1


def boundary_edges(indices, offsets, group) -> np.ndarray:
    """Step 2a: (e, 3) int rows (from, to, group) of edges on group boundaries."""
    edges = pg.directed_edges(indices, offsets)
    g = group[pg.polygon_of_corner(offsets)]
    fwd, rev = pg.directed_edge_keys(edges, g)
    srt = np.sort(fwd)
    pos = np.clip(np.searchsorted(srt, rev), 0, len(srt) - 1)
    interior = srt[pos] == rev
    return np.stack([edges[~interior, 0], edges[~interior, 1], g[~interior]], axis=1)


def chain_loops(bnd: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 2b: chain boundary edges into cycles.

    bnd : (e, 3) int (from, to, group); uv : (e, 2, 2) float, (σ, τ) of both ends
    in the group's frame (for the rare pinch vertex where a region touches itself).
    Returns (order (e,) edge ids loop after loop, loop_offsets, loop_group).
    """
    e = len(bnd)
    if e == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    start_key = np.stack([bnd[:, 2], bnd[:, 0]], axis=1)
    end_key = np.stack([bnd[:, 2], bnd[:, 1]], axis=1)
    ukey, _, inv = pg.unique_rows(start_key)
    cnt = np.bincount(inv, minlength=len(ukey))
    # the edge leaving each (group, vertex); at a pinch several leave
    first_out = np.full(len(ukey), -1)
    order_by_key = np.argsort(inv, kind="stable")
    first_out[inv[order_by_key[::-1]]] = order_by_key[::-1]
    # where does each edge end: find (group, to) among start keys
    end_idx = _lookup_rows(ukey, end_key)
    if np.any(end_idx < 0):
        raise InternalError("a group boundary does not close (the cut mesh is not conforming)")
    succ = first_out[end_idx]
    pinched = cnt[end_idx] > 1
    if np.any(pinched):
        succ = succ.copy()
        _resolve_pinches(bnd, uv, inv, cnt, end_idx, succ, np.nonzero(pinched)[0])
    if not np.array_equal(np.sort(succ), np.arange(e)):
        raise InternalError("group boundary edges do not form simple cycles")
    label, dist = _cycles(succ)
    order = np.lexsort((-dist, label))
    lab_sorted = label[order]
    brk = np.nonzero(np.r_[True, lab_sorted[1:] != lab_sorted[:-1], True])[0]
    return order, brk.astype(np.int64), bnd[order[brk[:-1]], 2]


def _lookup_rows(table: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Index of each row of ``rows`` in the lexicographically sorted unique ``table`` (-1 if absent)."""
    keys = pg.row_keys(np.concatenate([table, rows]))  # one radix for both: order kept
    tk, rk = keys[: len(table)], keys[len(table) :]
    pos = np.clip(np.searchsorted(tk, rk), 0, len(tk) - 1)
    return np.where(tk[pos] == rk, pos, -1)


def _resolve_pinches(bnd, uv, inv, cnt, end_idx, succ, edges_in):
    """At a vertex where a region touches itself, continue along the outgoing edge
    with the smallest clockwise turn from the reversed incoming edge (keeps each
    wedge of the region on the left). A loop per pinch vertex: pinches are rare."""
    by_key: dict[int, list[int]] = {}
    for eid in np.nonzero(cnt[inv] > 1)[0]:
        by_key.setdefault(int(inv[eid]), []).append(int(eid))
    for eid in edges_in:
        outs = by_key[int(end_idx[eid])]
        back = uv[eid, 0] - uv[eid, 1]
        best, best_ang = -1, np.inf
        for o in outs:
            d = uv[o, 1] - uv[o, 0]
            ang = (np.arctan2(back[1], back[0]) - np.arctan2(d[1], d[0])) % (2 * np.pi)
            if 0 < ang < best_ang:
                best, best_ang = o, ang
        succ[eid] = best


def _cycles(succ: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For a permutation: (cycle label = smallest member, rank in the cycle).

    Pointer doubling: O(log n) vectorized passes.
    """
    e = len(succ)
    label = np.arange(e)
    p = succ.copy()
    for _ in range(int(np.ceil(np.log2(max(e, 2)))) + 1):
        label = np.minimum(label, label[p])
        p = p[p]
    return label, _rank_from_start(succ, label)


def _rank_from_start(succ: np.ndarray, label: np.ndarray) -> np.ndarray:
    """Negative position of each edge in its cycle counted from the cycle's smallest member.

    List ranking by pointer jumping on the cycle cut before its smallest member.
    """
    e = len(succ)
    ar = np.arange(e)
    nxt = np.where(succ == label, ar, succ)  # the closing edge becomes the list's end
    rank = (nxt != ar).astype(np.int64)  # steps to the end
    for _ in range(int(np.ceil(np.log2(max(e, 2)))) + 1):
        rank = rank + rank[nxt] * (nxt != ar)
        nxt = nxt[nxt]
    return rank  # larger rank = earlier in the cycle


def assign_faces(
    loop_uv_area: np.ndarray, loop_group: np.ndarray, uv: np.ndarray, loop_offsets: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Step 2c: outer loops (positive area) are faces; each hole joins the outer loop
    of its group that contains it.

    loop_uv_area : (L,) signed areas; loop_group : (L,); uv, loop_offsets : ragged
    loop corners in (u, v). Returns (face (L,), outer (L,) bool).
    """

    def loop_uv(i: int) -> np.ndarray:
        return uv[loop_offsets[i] : loop_offsets[i + 1]]

    outer = loop_uv_area > 0
    nl = len(loop_group)
    face = np.full(nl, -1)
    face[outer] = np.arange(int(outer.sum()))
    holes = np.nonzero(~outer)[0]
    if len(holes):
        outer_ids = np.nonzero(outer)[0]
        per_group: dict[int, list[int]] = {}
        for lid in outer_ids:
            per_group.setdefault(int(loop_group[lid]), []).append(int(lid))
        for h in holes:  # a loop per hole; holes are few next to faces
            cands = per_group.get(int(loop_group[h]), [])
            if not cands:
                raise InternalError("a hole without an outer loop in its group")
            if len(cands) == 1:
                face[h] = face[cands[0]]
                continue
            probe = loop_uv(h)[0]
            inside = [c for c in cands if point_in_polygon(probe, loop_uv(c))]
            # the smallest containing outer loop
            best = min(inside or cands, key=lambda c: abs(loop_uv_area[c]))
            face[h] = face[best]
    return face, outer


def point_in_polygon(q: np.ndarray, poly: np.ndarray) -> bool:
    """Even-odd test of a 2D point against one polygon. q : (2,); poly : (m, 2)."""
    x, y = poly[:, 0], poly[:, 1]
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    crosses = ((y > q[1]) != (y2 > q[1])) & (q[0] < (x2 - x) * (q[1] - y) / np.where(y2 == y, 1, y2 - y) + x)
    return bool(np.count_nonzero(crosses) % 2)


def polygon_areas(uv: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Signed shoelace areas of ragged 2D polygons. uv : (m, 2) -> (p,)"""
    nxt = pg.next_corner(offsets)
    cross = uv[:, 0] * uv[nxt, 1] - uv[nxt, 0] * uv[:, 1]
    return 0.5 * np.add.reduceat(cross, offsets[:-1]) if len(offsets) > 1 else np.zeros(0)
