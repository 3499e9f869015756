"""Cutting polygons by knot planes (paper Sect. 3.2; snapping: docs/design.md, Tolerances).

Every convex polygon is cut by the knot planes of u, then v, then w, so that each
sub-polygon lies in one knot box. The paper walks a cycle-linked list per polygon
(Sect. 3.2.2); here the same result comes from arrays:

1. Every vertex gets a *level* along the axis: ``2s`` on breakpoint ``s``, ``2s+1``
   strictly between breakpoints ``s`` and ``s+1``. A vertex within the plane band
   (``PLANE_BAND_FACTOR`` snap distances, along the axis) of a plane counts as on
   it (the singular cases of Fig. 4b and Fig. 5) but is not moved: moving it along
   the axis would take it off its polygon's plane. The pieces beside it take it as
   a corner, and the polynomial of their knot box is evaluated a hair outside the
   box there (generalized de Boor-Cox, Sect. 3.4.2): off the true image by O(d^k)
   for a distance d and degree k, where moving the point was O(d).
2. Each undirected mesh edge is intersected with the planes strictly between its
   end levels *once*, from its lower-indexed end, so both polygons that share the
   edge get bit-identical points (one shared vertex): the cut mesh stays conforming.
3. The piece of a convex polygon in slab ``o`` (odd level) is its corners with level
   in ``[o-1, o+1]``, in cyclic order. A polygon lying in a plane goes to one side.
   Where a crossing runs through several corners on the plane (a vertex counted
   as on it, then a cut point a hair from it), the edges between them go to the
   piece above: the piece below keeps only the corners next to one below the
   plane, so that the two split the polygon along one chord.

Per polygon, ``axes`` may exempt an axis from cutting (region mode, docs/design.md:
a planar region is cut only by the planes that cross its surface obliquely). An edge is still split
where it crosses a plane of an axis that cuts either polygon on it, so both keep
the same boundary points; an exempt polygon just gains collinear corners there.
An exempt axis still cuts a piece, by all its planes as if it were not exempt
there, where one of its planes crosses the piece along a chord shorter than the
weld's floor (:func:`_short_chords`): uncut, that plane would split the piece's
B-rep edges at two points closer than Open CASCADE holds apart.

No piece has an edge shorter than Open CASCADE's reader keeps: points within a
plane's band count as on it, so every new edge is longer than the band along the
cut axis, and the weld joins the ends of the shorter ones a polygon thinner than
that still makes (:func:`weld_short_edges`: into the vertex whose edges they are
all on where that is close, else into their centroid). The cut checks as it runs
that no directed edge is in two pieces.

Owns: :class:`CutMesh` and :func:`cut` (stage 4), the weld of short edges, vertex
levels. Layer ``core``: may import base, ``geometry``, ``io``, ``mesh`` and the core
stages that run before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import tolerances as tol
from ..errors import InternalError
from ..geometry import polygons as pg
from ..geometry.knot_planes import gradient_jumps, plane_bands
from ..geometry.lattice import Lattice


@dataclass(frozen=True, kw_only=True)
class CutMesh:
    """The sub-polygons, each inside one knot box.

    vertices : (n, 3) float
        Pre-image points: the input vertices followed by the intersection points.
    indices, offsets : ragged sub-polygons, winding of their source polygon
    box : (q, 3) int, knot-span indices (i, j, k) of each sub-polygon's box;
        -1 on the axes that did not cut it
    source : (q,) int, the input polygon each sub-polygon came from
    input_vertex_count : int, vertices [0, input_vertex_count) are input vertices
    """

    vertices: np.ndarray
    indices: np.ndarray
    offsets: np.ndarray
    box: np.ndarray
    source: np.ndarray
    input_vertex_count: int

    @classmethod
    def uncut(cls, vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray) -> CutMesh:
        """Polygons no knot plane cut (the baselines): each its own source, no box."""
        n = len(offsets) - 1
        return cls(
            vertices=vertices,
            indices=indices,
            offsets=offsets,
            box=np.full((n, 3), -1),
            source=np.arange(n),
            input_vertex_count=len(vertices),
        )

    @property
    def count(self) -> int:
        return len(self.offsets) - 1


def cut(
    vertices: np.ndarray,
    indices: np.ndarray,
    offsets: np.ndarray,
    lattice: Lattice,
    lengths: tol.RunTolerances,
    axes: np.ndarray | None = None,
) -> CutMesh:
    """Cut convex polygons by the knot planes of ``lattice``.

    vertices : (n, 3) float, inside the lattice's box
    lengths : the run's tolerances (:func:`.local.run_tolerances`): the plane bands
        from its local snap distance and weld length, the weld from its world one
    axes : (p, 3) bool, optional: the axes whose planes cut each polygon (all by default)
    """
    verts = np.array(vertices, dtype=float, copy=True)
    input_indices, input_offsets = indices, offsets
    npoly = len(offsets) - 1
    source = np.arange(npoly)
    slabs = np.full((npoly, 3), -1, dtype=np.int64)
    axes = np.ones((npoly, 3), dtype=bool) if axes is None else np.asarray(axes, dtype=bool)
    bands = plane_bands(lattice, lengths)
    on_edge = np.full((len(verts), 2), -1)  # the ends of the edge each cut point was made on
    # each axis cuts the polygons ``axes`` gives it; then, where an axis did not cut a
    # piece, its planes still cut it where they cross it along a chord the weld joins
    for axis, chords in [(a, False) for a in range(3)] + [(a, True) for a in range(3)]:
        breaks = lattice.breakpoints(axis)
        if not chords:
            cuts = axes[source, axis]
        else:
            uncut = (slabs[:, axis] < 0) & axes[source].any(axis=1)
            metric = lattice.frame.axes
            cuts = _short_chords(verts, indices, offsets, axis, breaks, bands[axis], uncut, metric, lengths.weld)
            if not np.any(cuts):
                continue
        verts, indices, offsets, piece_slab, parent, ends = _cut_axis(
            verts, indices, offsets, axis, breaks, bands[axis], cuts
        )
        on_edge = np.concatenate([on_edge, ends])
        source, slabs = source[parent], slabs[parent]
        slabs[:, axis] = np.where(piece_slab >= 0, piece_slab, slabs[:, axis])
    if _directed_edges_unique(vertices, input_indices, input_offsets) and not _directed_edges_unique(
        verts, indices, offsets
    ):
        raise InternalError("the cut gave two pieces the same directed edge (the cut mesh is not conforming)")
    verts, indices, offsets, kept = weld_short_edges(verts, indices, offsets, lattice, len(vertices), on_edge, lengths)
    source, slabs = source[kept], slabs[kept]
    box = np.stack(
        [np.where(slabs[:, a] >= 0, lattice.span_of_interval(a)[np.maximum(slabs[:, a], 0)], -1) for a in range(3)],
        axis=1,
    )
    return CutMesh(
        vertices=verts, indices=indices, offsets=offsets, box=box, source=source, input_vertex_count=len(vertices)
    )


def _short_chords(verts, indices, offsets, axis, breaks, band, candidates, metric, distance) -> np.ndarray:
    """(p,) bool: the ``candidates`` (p,) bool that a knot plane of ``axis`` crosses
    along a chord shorter than the weld's floor (``distance``, world), all of whose
    ends that are not corners on the plane lie farther than that from every other
    corner, in the world (``metric`` (3, 3): local to world lengths).

    Uncut, such a plane is a knot line of the piece's surface and the piece's B-rep
    edges are split where they cross it (region mode, :mod:`.occ_impl.brep`): at
    the ends of that chord, B-rep vertices closer than Open CASCADE holds apart
    (found: a sliver 0.36 long, 6.5e-8 wide there; a split 5.5e-8 from a corner on
    the plane). A split beside a corner off the plane is beside that corner's
    vertex, and cutting there only makes more points for the weld to join off
    their planes (found: a piece near a vertex a hair off two C^0 planes turned
    over)."""
    level = vertex_levels(verts[:, axis], breaks, band)
    poly = pg.polygon_of_corner(offsets)
    lev = level[indices]
    l0, l1 = np.minimum.reduceat(lev, offsets[:-1]), np.maximum.reduceat(lev, offsets[:-1])
    inner = np.where(l0 % 2 == 1, l0 + 1, l0 + 2)  # the first plane level above l0
    crossed = candidates & (inner < l1)
    out = np.zeros(len(offsets) - 1, dtype=bool)
    c = np.nonzero(crossed[poly])[0]
    if len(c) == 0:
        return out
    a, b = indices[c], indices[pg.next_corner(offsets)[c]]
    _, _, e_of, plane, points = _edge_crossings(verts, a, b, level, axis, breaks, np.ones(len(c), dtype=bool))
    piece = poly[c[e_of]]
    world = points @ metric
    # each crossing's distance from the nearest corner of its piece not on its plane
    size = pg.sizes(offsets)[piece]
    row = np.repeat(np.arange(len(piece)), size)
    corner = np.repeat(offsets[piece], size) + pg.rank_in_runs(size)
    gap = np.linalg.norm(world[row] - verts[indices[corner]] @ metric, axis=1)
    gap[lev[corner] == 2 * plane[row]] = np.inf
    clear = np.full(len(piece), np.inf)
    np.minimum.at(clear, row, gap)
    # the chord's ends: the crossings and the corners on the plane (inside the piece's levels)
    on = c[(lev[c] % 2 == 0) & (lev[c] > l0[poly[c]]) & (lev[c] < l1[poly[c]])]
    ends = np.concatenate([piece, poly[on]])
    key, inv = np.unique(ends * len(breaks) + np.concatenate([plane, lev[on] // 2]), return_inverse=True)
    inv = inv.ravel()
    at = np.concatenate([world, verts[indices[on]] @ metric])
    lo, hi = np.full((len(key), 3), np.inf), np.full((len(key), 3), -np.inf)
    np.minimum.at(lo, inv, at)
    np.maximum.at(hi, inv, at)
    far = np.full(len(key), np.inf)
    np.minimum.at(far, inv[: len(piece)], clear)
    splits = np.bincount(inv[: len(piece)], minlength=len(key))
    short = (splits > 0) & (np.linalg.norm(hi - lo, axis=1) < distance) & (far > distance)
    out[key[short] // len(breaks)] = True
    return out


def _directed_edges_unique(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray) -> bool:
    """Whether no directed edge is in two polygons (a conforming, consistently wound mesh)."""
    e = pg.directed_edges(indices, offsets).astype(np.int64)
    keys = e[:, 0] * np.int64(len(vertices)) + e[:, 1]
    return len(np.unique(keys)) == len(keys)


def weld_short_edges(
    verts: np.ndarray,
    indices: np.ndarray,
    offsets: np.ndarray,
    lattice: Lattice,
    inputs: int,
    on_edge: np.ndarray,
    lengths: tol.RunTolerances,
):
    """Merge the two ends of every edge shorter than the weld's length
    (``lengths.weld``, ``WELD_FLOOR_FACTOR`` confusions) in the world (the lattice
    frame's axes map local lengths to world).

    A safety net: with points near a plane counted as on it, cutting makes no edge
    shorter than the snap distance along its cut axis, but two cut points of one
    plane, on different edges, can still come closer than that where a polygon is
    thinner there (a vertex just outside a C^0 plane's narrow band, a needle), and
    Open CASCADE's reader collapses an edge shorter than about its confusion. Each
    cluster of points so joined becomes one point
    (:func:`.polygons.join_short_edges`): its lowest-numbered input vertex if it has
    one (points ``[0, inputs)`` are input vertices, which stay where they are); else
    the point whose edges they were all cut on (``on_edge`` (n, 2): the ends of each
    cut point's edge, -1 for input vertices), where that is close and folds no
    piece (:func:`_apex_of_clusters`); else the centroid of its cut points, on the
    planes they all lie on. Repeated corners are dropped, and pieces left with
    fewer than three. Returns (vertices, indices, offsets, kept (q,) int)."""
    distance = lengths.weld
    axes = lattice.frame.axes
    verts = _apex_of_clusters(verts, indices, offsets, lattice, inputs, on_edge, distance, lengths.local_snap)
    verts, indices, joined = pg.join_short_edges(verts, indices, offsets, distance, fixed=inputs, metric=axes)
    if not joined:
        return verts, indices, offsets, np.arange(len(offsets) - 1)
    indices, offsets, kept = pg.drop_repeated_corners(indices, offsets)
    return verts, indices, offsets, np.nonzero(kept)[0]


def _apex_of_clusters(verts, indices, offsets, lattice, inputs, on_edge, distance, snap) -> np.ndarray:
    """The vertices with each cluster of cut points (joined by edges shorter than
    ``distance`` in the world) moved onto its apex, where one exists and is close
    enough: a point (an end of the edge each was cut on) on every one of their edges.
    The apex is a corner of every polygon the cluster's points are on, so joining
    into it keeps each corner on its polygon's plane; the centroid does not, and
    where a polygon is a sliver narrower than the move it turns its piece over. The
    cost: the apex lies off the knot planes the cluster's points share, by d on an
    axis, and the pieces beyond them take it as a corner, off their true image by
    up to d times the gradient's jump there (half at the vertex, which goes between
    its faces): allowed while that half is at most a confusion, the tolerance of
    the vertex, and the apex is no farther from any point of the cluster, along
    each axis, than ``PLANE_BAND_FACTOR`` snap distances (local), as far as the cut
    counts a point off a plane as on it; and not where a piece would fold onto a
    line and keep three corners (:func:`_folded_flat`). The kink is the largest
    over the cluster's points, each counting the planes it lies on (a cluster can
    hold cut points of two planes) (docs/design.md, "Tolerances")."""
    edges = pg.directed_edges(indices, offsets)
    d = (verts[edges[:, 1]] - verts[edges[:, 0]]) @ lattice.frame.axes
    short = np.linalg.norm(d, axis=1) < distance
    if not np.any(short):
        return verts
    label = pg.connected_components(len(verts), edges[short])
    count = np.bincount(label)
    member = np.nonzero(count[label] > 1)[0]
    has_input = np.zeros(len(count), dtype=bool)
    has_input[label[member[member < inputs]]] = True
    member = member[~has_input[label[member]]]
    if len(member) == 0:
        return verts
    # an apex candidate: an end of a member's edge that every member of its cluster has
    cand = on_edge[member].ravel()
    cl = np.repeat(label[member], 2)
    key, hits = np.unique(np.stack([cl, cand], axis=1), axis=0, return_counts=True)
    common = key[(hits == count[key[:, 0]]) & (key[:, 1] >= 0)]
    if len(common) == 0:
        return verts
    # where a cluster has two (all on one edge), the nearer one
    lo, hi = np.full((len(count), 3), np.inf), np.full((len(count), 3), -np.inf)
    np.minimum.at(lo, label[member], verts[member])
    np.maximum.at(hi, label[member], verts[member])
    # how far the apex is from the farthest point of its cluster, along each axis
    reach = np.maximum(np.abs(verts[common[:, 1]] - lo[common[:, 0]]), np.abs(hi[common[:, 0]] - verts[common[:, 1]]))
    reach = reach.max(axis=1)
    order = np.lexsort((reach, common[:, 0]))
    common, reach = common[order], reach[order]
    first = np.r_[True, common[1:, 0] != common[:-1, 0]]
    cluster, apex, reach = common[first, 0], common[first, 1], reach[first]
    kink = _kink_errors(verts, lattice, member, label, len(count), cluster, apex)
    ok = (reach <= tol.PLANE_BAND_FACTOR * snap) & (0.5 * kink <= tol.OCC_CONFUSION)
    target = np.full(len(count), -1)
    target[cluster[ok]] = apex[ok]
    moved = member[target[label[member]] >= 0]
    out = verts.copy()
    out[moved] = verts[target[label[moved]]]
    # no piece may fold onto a line and stay: one that had a corner on the edge to
    # the apex (a point where an uncut plane crossed it) would keep three corners
    # there, and its neighbour across the edge would keep that corner alone
    flat = _folded_flat(verts, out, indices, offsets)
    if np.any(flat):
        poly = pg.polygon_of_corner(offsets)
        corner = np.isin(indices, moved) & flat[poly]
        target[label[indices[corner]]] = -1
        moved = member[target[label[member]] >= 0]
        out = verts.copy()
        out[moved] = verts[target[label[moved]]]
    return out


def _kink_errors(verts, lattice: Lattice, member, label, clusters: int, cluster, apex) -> np.ndarray:
    """(k,) float, per candidate ``cluster`` (k,) int with its ``apex`` (k,) int: the
    kink error of moving its points onto the apex, for each point of the cluster
    (``member`` (m,) int, ``label`` its cluster among ``clusters``) the apex's
    distance off each knot plane the point lies on times the gradient's jump there;
    the largest."""
    jumps = gradient_jumps(lattice)
    slot = np.full(clusters, -1)
    slot[cluster] = np.arange(len(cluster))
    pts = member[slot[label[member]] >= 0]
    at_apex = verts[apex[slot[label[pts]]]]
    error = np.zeros(len(pts))
    for a in range(3):
        b = lattice.breakpoints(a)
        x = verts[pts, a]
        at = np.clip(np.searchsorted(b, x), 0, len(b) - 1)
        error += np.where(b[at] == x, np.abs(at_apex[:, a] - x) * jumps[a][at], 0.0)
    kink = np.zeros(len(cluster))
    np.maximum.at(kink, slot[label[pts]], error)
    return kink


def _folded_flat(before: np.ndarray, after: np.ndarray, indices: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(p,) bool: the polygons that still have three distinct corners in ``after`` but
    enclose next to nothing there (under ``FOLDED_AREA_SHARE`` of their area in
    ``before``)."""
    moved = np.any(after != before, axis=1)
    poly = pg.polygon_of_corner(offsets)
    touched = np.zeros(len(offsets) - 1, dtype=bool)
    touched[poly[moved[indices]]] = True
    sel = np.nonzero(touched)[0]
    if len(sel) == 0:
        return touched
    idx, off = pg.select(indices, offsets, touched)
    area0 = np.linalg.norm(pg.newell_normals(before, idx, off), axis=1)
    area1 = np.linalg.norm(pg.newell_normals(after, idx, off), axis=1)
    rows = np.unique(np.column_stack([pg.polygon_of_corner(off), after[idx]]), axis=0)
    distinct = np.bincount(rows[:, 0].astype(np.int64), minlength=len(sel))
    out = np.zeros(len(offsets) - 1, dtype=bool)
    out[sel] = (distinct >= 3) & (area1 < tol.FOLDED_AREA_SHARE * area0)
    return out


def vertex_levels(coord: np.ndarray, breaks: np.ndarray, band: float | np.ndarray = 0.0) -> np.ndarray:
    """Level of each coordinate: 2s on breakpoint s (within ``snap`` of it), 2s+1
    strictly between s and s+1 (farther than ``snap`` from both).

    coord : (n,) float; breaks : (m,) float sorted, gaps wider than 2 snap  ->  (n,) int
    """
    idx = np.clip(np.searchsorted(breaks, coord), 1, len(breaks) - 1)
    lo, hi = breaks[idx - 1], breaks[idx]
    near_lo = coord - lo <= hi - coord
    nearest = np.where(near_lo, idx - 1, idx)
    on = np.abs(coord - breaks[nearest]) <= np.broadcast_to(band, breaks.shape)[nearest]
    between = np.where(coord < lo, 2 * idx - 3, np.where(coord > hi, 2 * idx + 1, 2 * idx - 1))
    return np.where(on, 2 * nearest, between)


def _edge_crossings(verts, a, b, level, axis, breaks, split):
    """Where the undirected edges (a, b) cross the planes strictly between their end
    levels, for the edges ``split`` marks: (count per edge (e,), offsets (e+1,),
    edge of each crossing (c,), plane index (c,), points (c, 3)), ordered from a to b."""
    la, lb = level[a], level[b]
    lo_l, hi_l = np.minimum(la, lb), np.maximum(la, lb)
    s_first, s_last = lo_l // 2 + 1, (hi_l - 1) // 2
    ncross = np.where(split, np.maximum(s_last - s_first + 1, 0), 0)
    start = pg.offsets_from_sizes(ncross)
    e_of = np.repeat(np.arange(len(a)), ncross)
    r = np.arange(int(start[-1])) - start[e_of]
    ascending = la[e_of] < lb[e_of]
    s = np.where(ascending, s_first[e_of] + r, s_last[e_of] - r)
    ca, cb = verts[a[e_of], axis], verts[b[e_of], axis]
    t = (breaks[s] - ca) / (cb - ca)
    pa, pb = verts[a[e_of]], verts[b[e_of]]
    new_pts = pa + t[:, None] * (pb - pa)
    new_pts[:, axis] = breaks[s]
    return ncross, start, e_of, s, new_pts


def _cut_axis(verts, indices, offsets, axis, breaks, band, cuts):
    """One pass: returns (vertices, indices, offsets, slab of each piece (-1: not cut),
    parent polygon, the ends (c, 2) of the edge each new point is on). cuts : (p,)
    bool, the polygons this axis cuts."""
    # the band is wider than the snap distance, so that the points an edge fan has
    # where it crosses a plane (a ring around a vertex a hair off it) are not closer
    # to the vertex, nor to each other, than Open CASCADE holds apart; one threshold
    # on the axis distance keeps the levels monotone in the coordinate
    level = vertex_levels(verts[:, axis], breaks, band)
    nv = len(verts)
    poly = pg.polygon_of_corner(offsets)

    # --- 2. intersections, once per undirected edge ----------------------------
    edges = pg.directed_edges(indices, offsets)
    keys = pg.edge_keys(edges, nv)
    ukeys, first, inv = np.unique(keys, return_index=True, return_inverse=True)
    inv = inv.ravel()
    a = np.minimum(edges[first, 0], edges[first, 1])
    b = np.maximum(edges[first, 0], edges[first, 1])
    split = np.zeros(len(ukeys), dtype=bool)  # a polygon on the edge is cut by this axis
    split[inv[cuts[poly]]] = True
    ncross, start, e_of, s, new_pts = _edge_crossings(verts, a, b, level, axis, breaks, split)
    verts = np.concatenate([verts, new_pts])
    level = np.concatenate([level, 2 * s])
    new_indices, new_offsets = _insert_crossings(indices, offsets, edges, inv, a, ncross, start, nv, poly)
    piece_indices, piece_offsets, slab, parent = _pieces(new_indices, new_offsets, level, breaks, cuts)
    return verts, piece_indices, piece_offsets, slab, parent, np.stack([a[e_of], b[e_of]], axis=1)


def _insert_crossings(indices, offsets, edges, inv, a, ncross, start, nv, poly):
    """The polygons (indices, offsets) with each edge's crossing points inserted into
    their corner cycles, in the edge's direction: ``edges`` (c, 2) the directed edge
    at each corner, ``inv`` (c,) its undirected edge, ``a`` that edge's lower end,
    ``ncross``/``start`` its crossings' count and first index among the new points
    (numbered from ``nv``), ``poly`` (c,) each corner's polygon."""
    e_c = inv
    cnt = ncross[e_c]
    forward = edges[:, 0] == a[e_c]
    new_size = 1 + cnt
    out_start = pg.offsets_from_sizes(new_size)
    corner_of = np.repeat(np.arange(len(indices)), new_size)
    rr = np.arange(out_start[-1]) - out_start[corner_of]  # 0 = the corner itself
    ins = rr - 1
    e_r = e_c[corner_of]
    inserted = nv + start[e_r] + np.where(forward[corner_of], ins, cnt[corner_of] - 1 - ins)
    new_indices = np.where(rr == 0, indices[corner_of], inserted)
    new_offsets = pg.offsets_from_sizes(np.bincount(poly[corner_of], minlength=len(offsets) - 1))
    return new_indices, new_offsets


def _pieces(new_indices, new_offsets, level, breaks, cuts):
    """Step 3: each polygon's pieces, its corners with level in [o-1, o+1] for each
    slab o it spans (one piece with every corner where ``cuts`` (p,) bool is False or
    it lies in a plane). Returns (indices, offsets, slab of each piece (-1: not cut),
    parent polygon of each piece)."""
    lev_c = level[new_indices]
    npoly = len(new_offsets) - 1
    l0 = np.minimum.reduceat(lev_c, new_offsets[:-1])
    l1 = np.maximum.reduceat(lev_c, new_offsets[:-1])
    top = 2 * (len(breaks) - 1)
    o_first = np.where(l0 % 2 == 1, l0, l0 + 1)
    o_last = np.where(l1 % 2 == 1, l1, l1 - 1)
    flat = l0 == l1
    in_plane = flat & (l0 % 2 == 0)
    # a polygon lying in a knot plane goes to the box above it (below at the top end)
    o_plane = np.where(l0 + 1 < top, l0 + 1, l0 - 1)
    whole = in_plane | ~cuts  # one piece with every corner
    o_first = np.where(whole, np.where(in_plane, o_plane, 1), o_first)
    o_last = np.where(whole, o_first, o_last)
    npieces = (o_last - o_first) // 2 + 1

    piece_poly = np.repeat(np.arange(npoly), npieces)
    piece_o = o_first[piece_poly] + 2 * pg.rank_in_runs(npieces)
    psize = pg.sizes(new_offsets)[piece_poly]
    row_piece = np.repeat(np.arange(len(piece_poly)), psize)
    row_corner = np.repeat(new_offsets[piece_poly], psize) + pg.rank_in_runs(psize)
    lv = lev_c[row_corner]
    o_r = piece_o[row_piece]
    keep = (lv >= o_r - 1) & (lv <= o_r + 1)
    # Where a polygon crosses a plane, the corners on it are the ends of the chord
    # that splits it; but with points a hair off the plane counted as on it, one
    # crossing may run through several corners on the plane (a vertex, then a cut
    # point a hair from it). The edges between them go to the piece above only: the
    # piece below keeps, of the corners on its top plane, those next to a corner
    # below it, so the two pieces split the polygon along one chord and no edge is
    # in both.
    nxt = pg.next_corner(new_offsets)
    prv = np.empty_like(nxt)
    prv[nxt] = np.arange(len(nxt))
    lowest_neighbour = np.minimum(lev_c[prv], lev_c[nxt])[row_corner]
    above_top = l1[piece_poly][row_piece] > o_r + 1
    keep &= ~((lv == o_r + 1) & above_top & (lowest_neighbour >= lv))
    keep |= whole[piece_poly][row_piece]
    piece_indices = new_indices[row_corner[keep]]
    piece_sizes = np.bincount(row_piece[keep], minlength=len(piece_poly))
    ok = piece_sizes >= 3
    piece_offsets = pg.offsets_from_sizes(piece_sizes)
    if not np.all(ok):
        piece_indices, piece_offsets = pg.select(piece_indices, piece_offsets, ok)
    slab = np.where(cuts[piece_poly[ok]], (piece_o[ok] - 1) // 2, -1)
    return piece_indices, piece_offsets, slab, piece_poly[ok]
