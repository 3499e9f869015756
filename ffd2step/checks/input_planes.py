"""The planes of the input polygons as read: the reference the input area invariant
compares the file's faces with (docs/design.md, "Verification").

Input polygons are clustered by plane, not by the pipeline's regions: a plane is its
unit normal n and offset d = n . (c - c0) (c the polygon's centroid, c0 the centre
of the input's bounding box), made unique in sign by a fixed direction g (n . g > 0).
(n, d / diagonal) is cut into cells of :data:`.tolerances.PLANE_CLUSTER_REL` along
each of its four coordinates; the polygons of a cell and of the 80 cells around it
are joined (a union-find over cells, :func:`.polygons.connected_components`), so
planes closer than about that tolerance are one. A polygon whose normal is nearly
perpendicular to g is entered with both signs.

A non-planar polygon's area depends on how it is triangulated: its cluster is not
checked. Its pieces may lie in the plane of any three of its corners, so each such
plane is entered too (up to :data:`MAX_UNPLANAR_CORNERS` corners), and the clusters
those join are not checked either.

A face is assigned to the cluster of a cell near its plane whose largest polygon's
plane passes within :func:`plane_distance` of the face's three pre-image points
(:meth:`InputPlanes.locate`); clusters a face lies within that distance of are
joined (:meth:`InputPlanes.joined`): the face cannot tell them apart.

Owns: :class:`InputPlanes`, :func:`input_planes`. Layer ``checks``: may import base,
``geometry``, ``io``, ``mesh``, ``core``, ``cad``, ``occ_impl`` and ``checks``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import combinations, product

import numpy as np

from .. import tolerances as tol
from ..geometry import polygons as pg

#: The direction that fixes a plane's sign (n . g > 0): no common normal is
#: perpendicular to it. Normals with |n . g| below :data:`_AMBIGUOUS` get both signs.
_SIGN = np.array([0.5773502691896258 + 0.123456789, 0.5773502691896258 - 0.0987654321, 0.5773502691896258])
_SIGN = _SIGN / np.linalg.norm(_SIGN)
_AMBIGUOUS = 1e-3
#: A non-planar polygon of more corners than this gets no planes of its corners
#: entered (C(k, 3) of them); faces in no plane are then left unchecked, not failed.
MAX_UNPLANAR_CORNERS = 16
#: The 81 cell offsets of a cell's neighbourhood in (n, d).
_AROUND = np.array(list(product((-1, 0, 1), repeat=4)), dtype=np.int64)
#: Bits per normal coordinate's cell index: 3 of them packed into one int64 key.
_BITS = 21


def plane_distance(diagonal: float) -> float:
    """How far a face's pre-image points may lie from an input polygon's plane and
    still be on it: :data:`.tolerances.PLANE_MATCH_FACTOR` cells (a plane of the cell
    next to the face's, over the diagonal), not less than the snap distance's floor
    (a weld or a C^0 knot plane moves points by up to a confusion or so)."""
    return max(tol.PLANE_MATCH_FACTOR * tol.PLANE_CLUSTER_REL * diagonal, tol.SNAP_ABS_FACTOR * tol.OCC_CONFUSION)


class _Cells:
    """The occupied cells of (n, d / diagonal), to find a cell's neighbours.

    A cell's key is the rank of its packed normal coordinates among the occupied
    ones times ``width`` plus its offset coordinate: exact, no hash collisions.
    """

    def __init__(self, idx: np.ndarray):
        nkey = _pack(idx[:, :3])
        self.normal_keys = np.unique(nkey)
        rank = np.searchsorted(self.normal_keys, nkey)
        self.offset_low = int(idx[:, 3].min()) - 1 if len(idx) else 0
        self.width = int(idx[:, 3].max()) - self.offset_low + 2 if len(idx) else 1
        self.keys, cell_of = np.unique(rank * self.width + (idx[:, 3] - self.offset_low), return_inverse=True)
        self.of_entry = cell_of.ravel()
        self.index = np.empty((len(self.keys), 4), dtype=np.int64)
        self.index[self.of_entry] = idx

    @property
    def count(self) -> int:
        return len(self.keys)

    def around(self, base: np.ndarray) -> np.ndarray:
        """(e, 81) int: the occupied cells around each cell coordinate (e, 4), -1 where empty."""
        out = np.full((len(base), len(_AROUND)), -1, dtype=np.int64)
        if not self.count:
            return out
        for j, delta in enumerate(_AROUND):
            idx = base + delta
            nk = _pack(idx[:, :3])
            rank = np.minimum(np.searchsorted(self.normal_keys, nk), len(self.normal_keys) - 1)
            w = idx[:, 3] - self.offset_low
            hit = (self.normal_keys[rank] == nk) & (w >= 0) & (w < self.width)
            key = rank * self.width + w
            at = np.minimum(np.searchsorted(self.keys, key), self.count - 1)
            hit &= self.keys[at] == key
            out[hit, j] = at[hit]
        return out


@dataclass(frozen=True, kw_only=True)
class InputPlanes:
    """Clusters of the input's polygons by plane.

    cluster : (s,) int, the cluster of each input polygon (-1: no area, non-planar,
        or a copy of an earlier one with the same corners)
    area, perimeter : (c,) float, the Newell areas and perimeters of each cluster's
        planar polygons (a set of corners once, whichever its winding); polygons :
        (c,) int their number
    reversed_area : (c,) float, the part of ``area`` of corner sets written in both
        windings: there the faces may cover it 0, 1 or 2 times (a fin of no thickness,
        a sheet written twice, two bodies touching)
    unplanar : (c,) bool, a non-planar polygon's plane is in the cluster (not checked)
    complete : False where a non-planar polygon had too many corners for its planes
        to be entered (faces in no plane are then not failures)
    """

    cluster: np.ndarray
    area: np.ndarray
    reversed_area: np.ndarray
    perimeter: np.ndarray
    polygons: np.ndarray
    unplanar: np.ndarray
    complete: bool
    cells: _Cells
    #: per cell: its cluster, and the plane (unit normal, point) of its largest entry
    cell_cluster: np.ndarray
    cell_normal: np.ndarray
    cell_point: np.ndarray
    centre: np.ndarray
    diagonal: float

    @property
    def count(self) -> int:
        return len(self.area)

    def locate(self, normal: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(where (f,) int: the cluster each face lies in, -1 for none; also (m, 2) int:
        pairs (its cluster, another cluster whose plane passes within
        :func:`plane_distance` of its points too), for :meth:`joined`).

        normal : (f, 3) float unit normals of the faces' pre-image planes;
        points : (f, k, 3) float, points of each face's pre-image (world).

        First among the cells around the face's (n, d): the one whose plane is nearest
        its points. A face found in none of them (a sliver, whose normal its points
        fix only roughly; a polygon a weld tilted) is then looked for among all
        cells: the one of least angle among those whose plane passes within
        :func:`plane_distance` of its points.
        """
        normal = np.asarray(normal, dtype=float).reshape(-1, 3)
        points = np.asarray(points, dtype=float).reshape(len(normal), -1, 3)
        near = plane_distance(self.diagonal)
        d = np.einsum("fi,fi->f", normal, points.mean(axis=1) - self.centre)
        entry, n, dd = _signed(normal, d)
        cells = self.cells.around(_cell_index(n, dd / self.diagonal))
        face = np.repeat(entry, cells.shape[1])
        cell = cells.ravel()
        keep = cell >= 0
        face, cell = face[keep], cell[keep]
        dist = self._distance(points[face], cell)
        ok = dist <= near
        out = np.full(len(normal), -1, dtype=np.int64)
        _assign(out, face[ok], cell[ok], dist[ok], self.cell_cluster)
        near_face, near_cell = [face[ok]], [cell[ok]]
        lost = np.nonzero(out < 0)[0]
        per = max(1, _BRUTE_CHUNK // max(self.cells.count, 1))
        for lo in range(0, len(lost), per):
            f = np.repeat(lost[lo : lo + per], self.cells.count)
            c = np.tile(np.arange(self.cells.count), min(per, len(lost) - lo))
            ok = self._distance(points[f], c) <= near
            f, c = f[ok], c[ok]
            angle = np.linalg.norm(np.cross(normal[f], self.cell_normal[c]), axis=1)
            _assign(out, f, c, angle, self.cell_cluster)
            near_face.append(f)
            near_cell.append(c)
        f, c = np.concatenate(near_face), np.concatenate(near_cell)
        also = np.stack([out[f], self.cell_cluster[c]], axis=1)
        return out, also[also[:, 0] != also[:, 1]]

    def joined(self, pairs: np.ndarray) -> tuple[InputPlanes, np.ndarray]:
        """The clusters joined where ``pairs`` (m, 2) int says a face lies within
        :func:`plane_distance` of both: planes no face can tell apart (polygons of
        one face of the part whose float32 corners tilt their normals by more than
        the cells, say) are one plane to the area invariant. Returns (the joined
        planes, (c,) int the joined cluster of each cluster)."""
        label = pg.connected_components(self.count, pairs)
        _, label = np.unique(label, return_inverse=True)
        label = label.ravel()
        n = int(label.max()) + 1 if len(label) else 0

        def total(values):
            return np.bincount(label, weights=values, minlength=n)

        unplanar = np.zeros(n, dtype=bool)
        unplanar[label[self.unplanar]] = True
        cluster = np.where(self.cluster >= 0, label[np.maximum(self.cluster, 0)], -1)
        merged = replace(
            self,
            cluster=cluster,
            area=total(self.area),
            reversed_area=total(self.reversed_area),
            perimeter=total(self.perimeter),
            polygons=total(self.polygons).astype(np.int64),
            unplanar=unplanar,
            cell_cluster=label[self.cell_cluster],
        )
        return merged, label

    def _distance(self, points: np.ndarray, cell: np.ndarray) -> np.ndarray:
        """(m,) float: the largest distance of each row of points (m, k, 3) from its cell's plane."""
        if not len(cell):
            return np.zeros(0)
        off = np.einsum("fki,fi->fk", points - self.cell_point[cell][:, None], self.cell_normal[cell])
        return np.abs(off).max(axis=1)


#: Face-cell pairs compared at once where a face is looked for among all cells.
_BRUTE_CHUNK = 2_000_000


def _assign(out: np.ndarray, face: np.ndarray, cell: np.ndarray, score: np.ndarray, cell_cluster) -> None:
    """out[face] = the cluster of the face's cell of least score."""
    if not len(face):
        return
    order = np.lexsort((score, face))
    first = order[np.r_[True, face[order][1:] != face[order][:-1]]]
    out[face[first]] = cell_cluster[cell[first]]


def _signed(normal: np.ndarray, d: np.ndarray):
    """The entries of planes (n, d), sign fixed by :data:`_SIGN`; those with
    |n . g| < :data:`_AMBIGUOUS` twice, once with each sign.
    Returns (entry (e,) int: the plane of each, n (e, 3), d (e,))."""
    s = normal @ _SIGN
    flip = np.where(s < 0, -1.0, 1.0)
    n, dd = normal * flip[:, None], d * flip
    both = np.nonzero(np.abs(s) < _AMBIGUOUS)[0]
    entry = np.r_[np.arange(len(normal)), both]
    return entry, np.concatenate([n, -n[both]]), np.r_[dd, -dd[both]]


def _cell_index(n: np.ndarray, d_rel: np.ndarray) -> np.ndarray:
    """(e, 4) int cell coordinates of (n, d / diagonal)."""
    h = tol.PLANE_CLUSTER_REL
    return np.floor(np.concatenate([n, d_rel[:, None]], axis=1) / h).astype(np.int64)


def _pack(idx: np.ndarray) -> np.ndarray:
    """(e,) int64: three normal cell coordinates (each within +-1/h + 1) in one key."""
    half = np.int64(1 << (_BITS - 1))
    u = idx + half
    return (u[:, 0] << (2 * _BITS)) | (u[:, 1] << _BITS) | u[:, 2]


def _winding(vid: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(s,) bool: which of its two windings each polygon's corners run in, from its
    smallest vertex id: True where the corner after it has the smaller id than the one
    before it. A polygon and its reverse get opposite values."""
    count = len(offsets) - 1
    if not count:
        return np.zeros(0, dtype=bool)
    poly = pg.polygon_of_corner(offsets)
    nxt = pg.next_corner(offsets)
    prev = np.empty_like(nxt)
    prev[nxt] = np.arange(len(nxt))
    order = np.lexsort((vid, poly))
    least = order[offsets[:-1]]  # the corner of the smallest id of each polygon
    return vid[nxt[least]] < vid[prev[least]]


def _in_sliver(
    v: np.ndarray, vid: np.ndarray, indices: np.ndarray, offsets: np.ndarray, coincident: float
) -> np.ndarray:
    """(s,) bool: the polygons of closed components thinner than the coincident
    distance (twice their volume over their area), where some component is not: a
    sliver of no volume beside a body bounds nothing and is no part of the solid
    (``docs/design.md``, "Shells, voids and touching bodies").

    v : (n, 3) float vertices about the centre; vid : (k,) int the merged vertex of each
    corner; coincident : the distance below which coordinates are one (their rounding).
    Components are joined across edges used by exactly two polygons in opposite
    directions (a sliver touching the skin along an edge stays apart); a component is
    closed where each of its edges runs as often one way as the other within it.
    """
    count = len(offsets) - 1
    if not count:
        return np.zeros(0, dtype=bool)
    poly = pg.polygon_of_corner(offsets)
    edges = np.stack([vid, vid[pg.next_corner(offsets)]], axis=1)
    run = np.where(edges[:, 0] < edges[:, 1], 1, -1)
    _, edge, uses = np.unique(pg.edge_keys(edges, int(vid.max()) + 1), return_inverse=True, return_counts=True)
    edge = edge.ravel()
    net = np.bincount(edge, weights=run)
    two = np.nonzero((uses[edge] == 2) & (net[edge] == 0))[0]
    order = two[np.argsort(edge[two], kind="stable")]
    label = pg.connected_components(count, poly[order].reshape(-1, 2))
    ncomp = int(label.max()) + 1
    _, group = np.unique(pg.row_keys(np.stack([label[poly], edge], axis=1)), return_inverse=True)
    group = group.ravel()
    balanced = np.bincount(group, weights=run) == 0
    closed = np.ones(ncomp, dtype=bool)
    closed[label[poly[~balanced[group]]]] = False
    tri, of = pg.fan_triangles(indices, offsets)
    p = v[tri]
    comp = label[of]
    area = 0.5 * np.bincount(
        comp, weights=np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1), minlength=ncomp
    )
    volume = (
        np.bincount(comp, weights=np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])), minlength=ncomp) / 6.0
    )
    thin = closed & (2.0 * np.abs(volume) < coincident * area)
    if np.all(thin):
        return np.zeros(count, dtype=bool)
    return thin[label]


def _copies(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray):
    """Copies: the same corners (after merging identical vertices), either winding,
    count once. Returns (vid (c,) int: each corner's merged vertex, original (s,) bool:
    the first polygon of its corner set, reversed (s,) bool: an original whose corner
    set is written in both windings)."""
    count = len(offsets) - 1
    size = pg.sizes(offsets)
    poly = pg.polygon_of_corner(offsets)
    _, vid = np.unique(vertices, axis=0, return_inverse=True)
    vid = vid.ravel()[indices]
    width = int(size.max()) if count else 3
    key = np.full((count, width), -1, dtype=np.int64)
    key[poly, np.arange(len(indices)) - np.repeat(offsets[:-1], size)] = vid
    key.sort(axis=1)
    _, first, group = np.unique(key, axis=0, return_index=True, return_inverse=True)
    group = group.ravel()
    original = np.zeros(count, dtype=bool)
    original[first] = True
    # a corner set written in both windings: two bodies touching there (two faces), a
    # fin of no thickness (none) or a sheet written twice (one side): 0 to 2 copies
    wind = _winding(vid, offsets)
    windings = np.zeros((len(first), 2), dtype=bool)
    windings[group, wind.astype(np.int64)] = True
    return vid, original, original & windings.all(axis=1)[group]


def _bent_planes(v, indices, offsets, bent, diag: float, plane_poly, plane_n, plane_d, plane_area, plane_point) -> bool:
    """The planes of every three corners of each non-planar polygon ``bent`` (b,) int,
    appended to the lists (polygon, normal, offset, area, point per plane), by corner
    count: False where a polygon has more than ``MAX_UNPLANAR_CORNERS`` (not searched)."""
    size = pg.sizes(offsets)
    complete = True
    for k in np.unique(size[bent]).tolist():
        if k > MAX_UNPLANAR_CORNERS:
            complete = False
            continue
        which = bent[size[bent] == k]
        trip = np.array(list(combinations(range(k), 3)), dtype=np.int64)
        c = v[indices[offsets[which][:, None, None] + trip[None]]]  # (m, t, 3, 3)
        cr = np.cross(c[:, :, 1] - c[:, :, 0], c[:, :, 2] - c[:, :, 0])
        tri_area = 0.5 * np.linalg.norm(cr, axis=2)
        ok = tri_area > tol.AREA_REL * diag * diag
        m, t = np.nonzero(ok)
        n = cr[m, t] / (2.0 * tri_area[m, t, None])
        mid = c[m, t].mean(axis=1)
        plane_poly.append(which[m])
        plane_n.append(n)
        plane_d.append(np.einsum("ij,ij->i", n, mid))
        plane_area.append(tri_area[m, t])
        plane_point.append(mid)
    return complete


def _cell_clusters(cells: _Cells, owner: np.ndarray) -> np.ndarray:
    """(cells,) int, each cell's cluster: the union of every cell with its occupied
    neighbours, and of the cells of one polygon's planes (``owner`` (e,) int, the
    polygon of each entry)."""
    cell_of = cells.of_entry
    around = cells.around(cells.index)
    near = np.stack([np.repeat(np.arange(cells.count), around.shape[1]), around.ravel()], axis=1)
    order = np.argsort(owner, kind="stable")
    same = np.nonzero(owner[order][1:] == owner[order][:-1])[0]
    mine = np.stack([cell_of[order[same]], cell_of[order[same + 1]]], axis=1)
    label = pg.connected_components(cells.count, np.concatenate([near[near[:, 1] >= 0], mine]))
    _, cell_cluster = np.unique(label, return_inverse=True)
    return cell_cluster.ravel()


def _cell_planes(cells: _Cells, normal: np.ndarray, area: np.ndarray, point: np.ndarray):
    """One plane per cell, that of its largest entry: (normal (cells, 3), point (cells,
    3)) from the entries' normal, area and point ((e, 3), (e,), (e, 3))."""
    cell_of = cells.of_entry
    best = np.lexsort((-area, cell_of))
    first_of_cell = best[np.r_[True, cell_of[best][1:] != cell_of[best][:-1]]] if len(best) else best
    cell_normal = np.empty((cells.count, 3))
    cell_point = np.empty((cells.count, 3))
    cell_normal[cell_of[first_of_cell]] = normal[first_of_cell]
    cell_point[cell_of[first_of_cell]] = point[first_of_cell]
    return cell_normal, cell_point


def input_planes(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray, planar: np.ndarray) -> InputPlanes:
    """Cluster the input polygons as read by plane (see the module docstring).

    vertices : (n, 3) float; indices, offsets : the polygons as read; planar : (s,)
    bool, each polygon within ``PLANAR_REL`` of its plane (``mesh.InputPolygons``)
    """
    assert 2.0 / tol.PLANE_CLUSTER_REL + 4 < 1 << _BITS, "normal cells do not fit the key"
    count = len(offsets) - 1
    used = vertices[indices]
    lo, hi = used.min(axis=0), used.max(axis=0)
    centre, diag = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
    v = vertices - centre  # about the centre: the numbers below do not grow with the distance from the origin
    size = pg.sizes(offsets)
    poly = pg.polygon_of_corner(offsets)
    p, q = v[indices], v[indices[pg.next_corner(offsets)]]
    twice = np.stack([np.bincount(poly, weights=c, minlength=count) for c in np.cross(p, q).T], axis=1)
    twice_area = np.linalg.norm(twice, axis=1)
    area = 0.5 * twice_area
    perimeter = np.bincount(poly, weights=np.linalg.norm(q - p, axis=1), minlength=count)
    centroid = (
        np.stack([np.bincount(poly, weights=c, minlength=count) for c in p.T], axis=1) / np.maximum(size, 1)[:, None]
    )
    vid, original, reversed_copy = _copies(vertices, indices, offsets)
    has_plane = (
        original
        & (area > tol.AREA_REL * diag * diag)
        & ~_in_sliver(v, vid, indices, offsets, tol.coincident_distance(float(np.abs(used).max())))
    )

    flat = np.nonzero(has_plane & planar)[0]
    normal = twice[flat] / twice_area[flat, None]
    plane_poly = [flat]
    plane_n = [normal]
    plane_d = [np.einsum("ij,ij->i", normal, centroid[flat])]
    plane_area = [area[flat]]
    plane_point = [centroid[flat]]
    bent = np.nonzero(has_plane & ~planar)[0]
    complete = _bent_planes(v, indices, offsets, bent, diag, plane_poly, plane_n, plane_d, plane_area, plane_point)
    plane_poly_a = np.concatenate(plane_poly)
    plane_bent = np.r_[np.zeros(len(flat), dtype=bool), np.ones(len(plane_poly_a) - len(flat), dtype=bool)]
    entry, n_e, d_e = _signed(np.concatenate(plane_n), np.concatenate(plane_d))
    cells = _Cells(_cell_index(n_e, d_e / diag))
    cell_of = cells.of_entry
    cell_cluster = _cell_clusters(cells, plane_poly_a[entry])
    nclu = int(cell_cluster.max()) + 1 if cells.count else 0

    entry_cluster = cell_cluster[cell_of]
    cluster = np.full(count, -1, dtype=np.int64)
    flat_entries = np.nonzero(~plane_bent[entry])[0]
    cluster[plane_poly_a[entry[flat_entries]]] = entry_cluster[flat_entries]
    unplanar = np.zeros(nclu, dtype=bool)
    unplanar[entry_cluster[plane_bent[entry]]] = True
    counted = np.nonzero(cluster >= 0)[0]
    cell_normal, cell_point = _cell_planes(
        cells, n_e, np.concatenate(plane_area)[entry], np.concatenate(plane_point)[entry] + centre
    )
    return InputPlanes(
        cluster=cluster,
        area=np.bincount(cluster[counted], weights=area[counted], minlength=nclu),
        reversed_area=np.bincount(
            cluster[counted], weights=np.where(reversed_copy[counted], area[counted], 0.0), minlength=nclu
        ),
        perimeter=np.bincount(cluster[counted], weights=perimeter[counted], minlength=nclu),
        polygons=np.bincount(cluster[counted], minlength=nclu),
        unplanar=unplanar,
        complete=complete,
        cells=cells,
        cell_cluster=cell_cluster,
        cell_normal=cell_normal,
        cell_point=cell_point,
        centre=centre,
        diagonal=diag,
    )
