"""Polygons in: reading a mesh and making it fit for cutting.

The result is a :class:`PolygonMesh`: a shared vertex table and convex planar
polygons with consistent outward winding, grouped into shells and solids.
Triangles and planar convex polygons are kept whole; other polygons are
triangulated. Duplicate vertices are merged, and the ends of edges shorter than
Open CASCADE holds apart; zero-area faces and true duplicates (the same corners in
the same order) are dropped, and the holes a dropped face leaves are closed again
by inserting the vertices on the edges they lie on (:mod:`.junctions`). A face
written twice in opposite orientations is two bodies touching and stays (a fin of
no thickness, a face folded onto its reverse on a body, goes). Which
polygons bound one body, and which bodies are voids of which, is
:mod:`.shells`'s. Every repair is counted in a :class:`MeshReport`.

Owns: :func:`load` and :func:`clean`: merging, dropping, splitting, triangulating,
orienting. Layer ``mesh``: may import base, ``geometry``, ``io`` and ``mesh``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import tolerances as tol
from ..errors import InputError
from ..geometry import polygons as pg
from ..io.meshes import METRE_SUFFIXES, read_mesh
from ..settings import Unit
from . import shells
from .junctions import repair_t_junctions
from .polygon_mesh import InputPolygons, MeshReport, PolygonMesh, RawPolygons


def load(source, faces=None, *, unit: Unit | str = Unit.MM) -> PolygonMesh:
    """Make a :class:`PolygonMesh` from a path, a trimesh object, or arrays.

    source : path, ``trimesh.Trimesh``, or (n, 3) vertices (then ``faces`` is a
    (p, 3) array or a list of index lists).
    unit : the unit of the result; a glTF file's metres are converted to it
        (:func:`read_mesh`, with a note in the report), other inputs taken as they are.
    """
    note = None
    if faces is not None:
        vertices = np.asarray(source, dtype=float)
        indices, offsets = pg.from_lists(faces)
        where = "the input arrays"
    elif isinstance(source, (str, os.PathLike)):
        vertices, indices, offsets = read_mesh(source, unit)
        where = str(source)
        if Path(source).suffix.lower() in METRE_SUFFIXES:
            factor = Unit.M.millimetres / Unit(unit).millimetres
            note = (
                f"{Path(source).name}: glTF lengths are metres (glTF 2.0), read as metres and converted "
                f"to {Unit(unit).value} (x {factor:g})"
            )
    elif hasattr(source, "vertices") and hasattr(source, "faces"):
        vertices = np.asarray(source.vertices, dtype=float)
        indices, offsets = pg.from_triangles(np.asarray(source.faces))
        where = "the trimesh object"
    else:
        raise InputError(f"cannot make a mesh from {type(source).__name__}")
    mesh = clean(vertices, indices, offsets, where=where)
    if note:
        mesh.report.notes.append(note)
    return mesh


def clean(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray, where: str = "mesh") -> PolygonMesh:
    """Merge, drop, split and orient: see the module docstring.

    vertices : (n, 3) float; indices, offsets : the polygons, ragged (:mod:`.polygons`).
    """
    report = MeshReport(input_vertices=len(vertices), input_polygons=len(offsets) - 1)
    _check_arrays(vertices, indices, offsets, where)
    measured = _measure_input(vertices, indices, offsets)
    raw = RawPolygons(vertices=vertices.copy(), indices=indices.astype(np.int64), offsets=offsets.astype(np.int64))
    source = np.arange(len(offsets) - 1)
    vertices, indices, diag = _merge_vertices(vertices, indices, offsets, report, where)
    indices, offsets, source = _drop_degenerate(vertices, indices, offsets, source, diag, report)
    indices, offsets, source = _drop_duplicates(vertices, indices, offsets, source, report, where)

    # close the holes dropped faces left and the T-junctions of the input
    used = vertices[np.unique(indices)]
    coincident = tol.coincident_distance(float(np.abs(used).max()))
    indices, offsets, origin, report.split_at_t_junctions = repair_t_junctions(
        vertices, indices, offsets, coincident, tol.WELD_LENGTH
    )
    source = source[origin]

    indices, offsets, keep, topology = _orient(vertices, indices, offsets, coincident, report)
    source = source[keep]
    return PolygonMesh(
        vertices=vertices,
        indices=indices,
        offsets=offsets,
        component=topology.component,
        closed=topology.closed,
        solid=topology.solid,
        void=topology.void,
        overlap=topology.overlap,
        report=report,
        source=source,
        input=measured,
        raw=raw,
    )


def _check_arrays(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray, where: str) -> None:
    """Raise :class:`InputError` for an empty mesh, vertices not of shape (n, 3), a
    corner of no vertex, or a used vertex with a coordinate that is not finite."""
    if len(offsets) < 2 or len(vertices) == 0:
        raise InputError(f"{where}: the mesh is empty")
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise InputError(f"{where}: vertices must have shape (n, 3), got {vertices.shape}")
    if len(indices) and (indices.min() < 0 or indices.max() >= len(vertices)):
        raise InputError(f"{where}: a face refers to a vertex that does not exist")
    bad = ~np.all(np.isfinite(vertices), axis=1)
    if np.any(bad[indices]):
        v = int(np.nonzero(bad)[0][0])
        raise InputError(f"{where}: vertex {v} has a NaN or infinite coordinate")


def _merge_vertices(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray, report: MeshReport, where: str):
    """Duplicate vertices merged and the ends of edges shorter than ``WELD_LENGTH``
    joined, counted in ``report``: (vertices (n', 3), indices, the used vertices'
    bounding-box diagonal)."""
    # Merge duplicate vertices (exact copies: STL repeats each vertex per triangle).
    uniq, inverse = np.unique(vertices, axis=0, return_inverse=True)
    report.merged_vertices = int(len(np.unique(indices)) - len(np.unique(inverse.ravel()[indices])))
    vertices, indices = uniq, inverse.ravel()[indices]
    diag = float(np.linalg.norm(np.ptp(vertices[indices], axis=0)))
    if diag == 0:
        raise InputError(f"{where}: all vertices coincide")
    # Join the ends of edges shorter than Open CASCADE holds apart (its reader
    # collapses them): each cluster becomes its centroid, a move of up to its extent.
    vertices, indices, joined = pg.join_short_edges(vertices, indices, offsets, tol.WELD_LENGTH)
    report.merged_vertices += joined
    return vertices, indices, diag


def _drop_degenerate(vertices, indices, offsets, source, diag: float, report: MeshReport):
    """Repeated corners and polygons of no area dropped, unfit polygons split:
    (indices, offsets, source), ``source`` (p',) int the input polygon of each."""
    # Drop repeated consecutive corners, then polygons with fewer than 3 corners.
    indices, offsets, ok = pg.drop_repeated_corners(indices, offsets)
    report.dropped_degenerate += int((~ok).sum())
    source = source[ok]

    indices, offsets, report.split_polygons, order = _split_unfit(vertices, indices, offsets, diag)
    source = source[order]

    area = 0.5 * np.linalg.norm(pg.newell_normals(vertices, indices, offsets), axis=1)
    ok = area > tol.AREA_REL * diag * diag
    report.dropped_degenerate += int((~ok).sum())
    indices, offsets = pg.select(indices, offsets, ok)
    return indices, offsets, source[ok]


def _drop_duplicates(vertices, indices, offsets, source, report: MeshReport, where: str):
    """True duplicates and folded twins dropped (:func:`_first_of_duplicates`,
    :func:`_folded_twins`): (indices, offsets, source)."""
    # True duplicates (the same corners in the same cyclic order) count once; a face
    # written twice in opposite orientations is two bodies touching there and stays
    ok = _first_of_duplicates(indices, offsets)
    report.dropped_duplicate = int((~ok).sum())
    indices, offsets = pg.select(indices, offsets, ok)
    source = source[ok]
    if len(offsets) < 2:
        raise InputError(f"{where}: no face with a non-zero area")

    # a face folded onto its own reverse (sharing an edge with it alone) on a body is a
    # fin of no thickness: both go
    ok = _folded_twins(indices, offsets, len(vertices))
    report.dropped_folded = int((~ok).sum())
    indices, offsets = pg.select(indices, offsets, ok)
    return indices, offsets, source[ok]


def _folded_twins(indices: np.ndarray, offsets: np.ndarray, nvert: int) -> np.ndarray:
    """(p,) bool: False for the polygons of zero-thickness fins on a body.

    A polygon and its reverse that are the only two polygons on one of their edges are
    folded onto each other there. Where such twins are attached to the rest of a body
    (their region of twin polygons, connected through edges, has an edge that a
    polygon without a twin uses) they enclose nothing: both are dropped, repeatedly,
    since the next pair of the fin is folded once the last is gone. A region of twins
    alone (a surface written twice, once reversed) keeps one side (see
    :func:`_redundant_twins`)."""
    keep = np.ones(len(offsets) - 1, dtype=bool)
    for _ in range(_FOLD_PASSES):
        ids = np.nonzero(keep)[0]
        sub_i, sub_o = pg.select(indices, offsets, keep)
        twin = shells.twins(sub_i, sub_o)
        pairs, same_dir, _, _ = shells.manifold_pairs(nvert, sub_i, sub_o)
        folded = (twin[pairs[:, 0]] == pairs[:, 1]) & ~same_dir
        if not np.any(folded):
            break
        # twin regions and whether they touch a polygon without a twin
        key = pg.edge_keys(pg.directed_edges(sub_i, sub_o), nvert)
        poly = pg.polygon_of_corner(sub_o)
        order = np.lexsort((poly, key))
        k, f = key[order], poly[order]
        same = k[1:] == k[:-1]
        is_twin = twin[f] >= 0
        link = same & is_twin[1:] & is_twin[:-1]
        region = pg.connected_components(len(twin), np.stack([f[1:][link], f[:-1][link]], axis=1))
        first = np.r_[True, ~same]
        group = np.cumsum(first) - 1
        plain = np.bincount(group, weights=~is_twin, minlength=int(group[-1]) + 1) > 0
        edge_plain = plain[group] & is_twin  # a twin use on an edge a polygon without a twin uses
        attached = np.zeros(int(region.max()) + 1, dtype=bool)
        attached[region[f[edge_plain]]] = True
        drop = pairs[folded][attached[region[pairs[folded, 0]]]].ravel()
        if len(drop) == 0:
            break
        keep[ids[drop]] = False
    return keep


#: Passes of :func:`_folded_twins`: one per triangle of a fin's width; a bound.
_FOLD_PASSES = 64


def _first_of_duplicates(indices: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(p,) bool: False for a polygon that repeats an earlier one corner for corner in
    the same cyclic order (its rotation does not matter, its reverse does)."""
    size = pg.sizes(offsets)
    width = int(size.max()) if len(size) else 3
    poly = pg.polygon_of_corner(offsets)
    rank = pg.rank_in_runs(size)
    lowest = np.minimum.reduceat(indices, offsets[:-1]) if len(size) else np.zeros(0, dtype=np.int64)
    start = np.full(len(size), np.iinfo(np.int64).max)
    np.minimum.at(start, poly[indices == lowest[poly]], rank[indices == lowest[poly]])
    key = np.full((len(size), width), -1, dtype=np.int64)
    key[poly, (rank - start[poly]) % size[poly]] = indices
    _, first = np.unique(key, axis=0, return_index=True)
    ok = np.zeros(len(size), dtype=bool)
    ok[first] = True
    return ok


def _measure_input(vertices: np.ndarray, indices: np.ndarray, offsets: np.ndarray) -> InputPolygons:
    """Newell area, perimeter and planarity of every input polygon, as given.

    The area vector is half the sum of ``p_i x p_(i+1)`` taken about the polygon's
    first corner ``p_0``, as :func:`.polygons.newell_normals` does, not about the
    origin: far from the origin that sum cancels the digits of the coordinates
    (docs/design.md, "Placement")."""
    count = len(offsets) - 1
    poly = pg.polygon_of_corner(offsets)
    p, q = vertices[indices], vertices[indices[pg.next_corner(offsets)]]
    first = vertices[indices[np.repeat(offsets[:-1], pg.sizes(offsets))]]
    cross = np.cross(p - first, q - first)
    normal = np.stack([np.bincount(poly, weights=cross[:, a], minlength=count) for a in range(3)], axis=1)
    twice = np.linalg.norm(normal, axis=1)
    perimeter = np.bincount(poly, weights=np.linalg.norm(q - p, axis=1), minlength=count)
    diag = float(np.linalg.norm(np.ptp(p, axis=0))) if len(p) else 0.0
    unit = normal / np.maximum(twice, 1e-300)[:, None]
    centre = np.stack([np.bincount(poly, weights=p[:, a], minlength=count) for a in range(3)], axis=1)
    centre /= np.maximum(pg.sizes(offsets), 1)[:, None]
    off = np.zeros(count)
    np.maximum.at(off, poly, np.abs(np.einsum("ij,ij->i", p - centre[poly], unit[poly])))
    return InputPolygons(area=0.5 * twice, perimeter=perimeter, planar=off <= tol.PLANAR_REL * diag)


def _split_unfit(vertices, indices, offsets, diag):
    """Triangulate polygons (more than 3 corners) that are not planar or not convex.

    Returns (indices, offsets, split count, order (p',) int): ``order`` is, for each
    polygon out, the polygon in it came from (kept ones first, then the triangles).
    """
    size = pg.sizes(offsets)
    big = np.nonzero(size > 3)[0]
    if len(big) == 0:
        return indices, offsets, 0, np.arange(len(size))
    normals = pg.newell_normals(vertices, indices, offsets)
    unit = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    out: list[np.ndarray] = []
    origin: list[int] = []
    bad = np.zeros(len(size), dtype=bool)
    owners: dict[int, set] = {}  # edge key -> the polygons on it
    for key, poly in zip(
        pg.edge_keys(pg.directed_edges(indices, offsets), len(vertices)).tolist(),
        pg.polygon_of_corner(offsets).tolist(),
    ):
        owners.setdefault(key, set()).add(poly)
    for f in big:  # only n-gons reach this loop (rare in practice, never triangles)
        ids = indices[offsets[f] : offsets[f + 1]]
        p = vertices[ids]
        n = unit[f]
        planar = np.abs((p - p.mean(axis=0)) @ n).max() <= tol.PLANAR_REL * diag
        turn = np.cross(np.roll(p, -1, axis=0) - p, np.roll(p, -2, axis=0) - np.roll(p, -1, axis=0)) @ n
        convex = np.all(turn > -tol.AREA_REL * diag * diag)
        if planar and convex and not np.all(turn <= 0):
            continue
        bad[f] = True
        tri = triangulate(p, n)
        if len(ids) == 4 and not planar:
            tri = _quad_around_shared_path(tri, ids, owners, int(f), len(vertices))
        out.append(ids[tri])
        origin.extend([int(f)] * len(tri))
    if not out:
        return indices, offsets, 0, np.arange(len(size))
    keep_i, keep_o = pg.select(indices, offsets, ~bad)
    tri_i, tri_o = pg.from_triangles(np.concatenate(out).reshape(-1, 3))
    order = np.concatenate([np.nonzero(~bad)[0], np.array(origin, dtype=np.int64)])
    return (
        np.concatenate([keep_i, tri_i]),
        np.concatenate([keep_o, tri_o[1:] + keep_o[-1]]),
        int(bad.sum()),
        order,
    )


def _quad_around_shared_path(tri: np.ndarray, ids: np.ndarray, owners: dict, me: int, nvert: int) -> np.ndarray:
    """A non-planar quad has two triangulations. Where two of its consecutive edges
    a-b-c are both shared with one other polygon (a folded pair, as in suzanne), the
    diagonal a-c would be that polygon's diagonal too and make two coincident
    triangles: the diagonal must leave from b."""
    keys = pg.edge_keys(np.stack([ids, np.roll(ids, -1)], axis=1), nvert).tolist()  # edge k: corner k -> k+1
    for k in range(4):
        before, after = owners.get(keys[k - 1], set()) - {me}, owners.get(keys[k], set()) - {me}
        if before & after:
            return np.array([[k, (k + 1) % 4, (k + 2) % 4], [k, (k + 2) % 4, (k + 3) % 4]])
    return tri


def triangulate(points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Triangulate one simple polygon, convex or not, with mapbox_earcut (the
    triangulator trimesh uses), in the right-handed frame of its own plane.

    points : (k, 3) float corners, counter-clockwise about ``normal`` (3,) unit.
    Returns (k - 2, 3) int corner indices, each triangle counter-clockwise about
    ``normal`` (earcut does not promise an orientation: it is fixed here).
    """
    import mapbox_earcut

    uv = points @ pg.plane_frames(normal)[0].T
    uv = uv - uv.mean(axis=0)
    tri = mapbox_earcut.triangulate_float64(uv, np.array([len(uv)], dtype=np.uint32)).astype(np.int64)
    tri = tri.reshape(-1, 3)
    a, b, c = uv[tri[:, 0]], uv[tri[:, 1]], uv[tri[:, 2]]
    cw = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) < 0
    tri[cw] = tri[cw][:, ::-1]
    tri = _restore_dropped_corners(tri, len(points))
    tri = _split_flat_triangles(tri, uv)
    if len(tri) != len(points) - 2:  # earcut gives up on self-crossing or degenerate rings
        raise InputError(
            f"a polygon with {len(points)} corners cannot be triangulated (it crosses itself or is degenerate)"
        )
    return tri


def _restore_dropped_corners(tri: np.ndarray, k: int) -> np.ndarray:
    """Put back the corners earcut drops because they are collinear with their
    neighbours (a neighbouring polygon may share them: leaving them out would open
    a crack). A run of dropped corners j1..jm between kept corners i and l lies on
    the boundary edge i -> l of exactly one triangle (i, l, x); that triangle is
    fanned into (i, j1, x), (j1, j2, x), ..., (jm, l, x)."""
    used = np.zeros(k, dtype=bool)
    used[tri.ravel()] = True
    if used.all() or not used.any():
        return tri
    kept = np.nonzero(used)[0]
    out = [t for t in tri.tolist()]
    for n, i in enumerate(kept.tolist()):
        nxt = int(kept[(n + 1) % len(kept)])
        run = [(i + s) % k for s in range(1, (nxt - i) % k)]
        if not run:
            continue
        for t, (a, b, c) in enumerate(out):
            rot = [(a, b, c), (b, c, a), (c, a, b)]
            hit = next((r for r in rot if r[0] == i and r[1] == nxt), None)
            if hit is None:
                continue
            chain = [i, *run, nxt]
            out[t : t + 1] = [[chain[m], chain[m + 1], hit[2]] for m in range(len(chain) - 1)]
            break
    return np.array(out, dtype=np.int64).reshape(-1, 3)


def _split_flat_triangles(tri: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Remove the zero-area triangles earcut may give where three corners of a polygon
    are collinear without being consecutive (a comb's tooth bases). Such a triangle
    (a, m, c), m between a and c, lies along the edge a-c of one other triangle
    (a, c, x) (or (c, a, x)); that one is split at m into two, and the flat one
    dropped: the same corners, the same count, no crack."""
    tri = tri.tolist()
    scale = float(np.ptp(uv, axis=0).max()) ** 2
    for _ in range(len(tri)):
        flat = None
        for t, (a, b, c) in enumerate(tri):
            e1, e2 = uv[b] - uv[a], uv[c] - uv[a]
            if abs(e1[0] * e2[1] - e1[1] * e2[0]) <= tol.AREA_REL * scale:
                flat = t
                break
        if flat is None:
            break
        corners = tri.pop(flat)
        # the middle corner: the one farthest from neither end, i.e. not an end of the longest side
        sides = [(corners[i], corners[(i + 1) % 3], corners[(i + 2) % 3]) for i in range(3)]
        a, c, m = max(sides, key=lambda s: float(np.linalg.norm(uv[s[1]] - uv[s[0]])))
        for t, (p, q, x) in enumerate(tri):
            rot = [(p, q, x), (q, x, p), (x, p, q)]
            hit = next((r for r in rot if {r[0], r[1]} == {a, c}), None)
            if hit is not None:
                tri[t : t + 1] = [[hit[0], m, hit[2]], [m, hit[1], hit[2]]]
                break
        else:
            raise InputError("a polygon cannot be triangulated without a zero-area triangle (collinear corners)")
    return np.array(tri, dtype=np.int64).reshape(-1, 3)


def edge_pairs(nvert: int, indices: np.ndarray, offsets: np.ndarray):
    """Manifold edges as polygon pairs: (pairs (k, 2), same direction (k,) bool, non-manifold corners (m,) bool)."""
    pairs, same_dir, _, non_manifold = shells.manifold_pairs(nvert, indices, offsets)
    return pairs, same_dir, non_manifold


@dataclass(frozen=True, kw_only=True)
class _Topology:
    component: np.ndarray
    closed: np.ndarray
    solid: np.ndarray
    void: np.ndarray
    overlap: np.ndarray


def _orient(vertices, indices, offsets, coincident, report):
    """Consistent winding, shells, their nesting, outward solids with their voids
    (:mod:`.shells`; ``docs/design.md``, "Shells, voids and touching bodies").

    Returns (indices, offsets, kept (p,) int: the polygons in that are kept, topology)."""
    nv = len(vertices)
    npoly = len(offsets) - 1
    keep = np.arange(npoly)
    pairs, same_dir, _, _ = shells.manifold_pairs(nv, indices, offsets)
    if np.any(same_dir):
        patch = pg.connected_components(npoly, pairs)
        indices, offsets, flipped = _fix_winding(indices, offsets, pairs, same_dir, patch)
        report.repaired_winding = flipped
        if flipped:
            report.notes.append(f"inconsistent winding repaired: {flipped} polygons flipped")
    pairing = shells.pair_polygons(vertices, indices, offsets, coincident)

    # a body's reversed copy (or a reversed copy of one of its faces) that bounds
    # nothing of its own is a duplicate after all
    twin = shells.twins(indices, offsets)
    drop = _redundant_twins(vertices, indices, offsets, pairing, twin)
    if np.any(drop):
        report.dropped_duplicate += int(drop.sum())
        indices, offsets = pg.select(indices, offsets, ~drop)
        keep = keep[~drop]
        pairing = shells.pair_polygons(vertices, indices, offsets, coincident)
        twin = shells.twins(indices, offsets)

    # a closed component thinner than the coincident distance (four nearly collinear
    # corners closed into a sliver, in a CAD export) encloses nothing beside a body
    flat = _flat_components(vertices, indices, offsets, pairing, coincident)
    if np.any(flat):
        drop = flat[pairing.component]
        report.dropped_folded += int(drop.sum())
        report.notes.append(
            f"{int(flat.sum())} closed components thinner than {coincident:.2g} (they enclose no volume) dropped"
        )
        indices, offsets = pg.select(indices, offsets, ~drop)
        keep = keep[~drop]
        pairing = shells.pair_polygons(vertices, indices, offsets, coincident)
        twin = shells.twins(indices, offsets)

    nesting = shells.nest(vertices, indices, offsets, pairing.component, pairing.closed, twin, coincident)
    if shells.inside_out(nesting, pairing.closed):
        indices, offsets = _reverse(indices, offsets, np.ones(len(offsets) - 1, dtype=bool))
        report.flipped_components = int(pairing.closed.sum())
        report.notes.append(
            f"the mesh is inside out (all {report.flipped_components} closed components face inward "
            "where they bound material): all of it turned outward"
        )
        pairing = shells.pair_polygons(vertices, indices, offsets, coincident)
        nesting = shells.nest(vertices, indices, offsets, pairing.component, pairing.closed, twin, coincident)
    found = shells.solids(nesting, pairing.closed)
    if np.any(found.flip):
        indices, offsets = _reverse(indices, offsets, found.flip[pairing.component])
        alone = found.flip & (nesting.parent < 0)
        report.flipped_components += int(found.flip.sum())
        if np.any(alone):
            report.notes.append(f"{int(alone.sum())} inward-facing closed components turned outward")
    report.notes.extend(found.notes)
    report.touching_edges, report.unpaired_edges = pairing.touching_edges, pairing.unpaired_edges
    topology = _Topology(
        component=pairing.component,
        closed=pairing.closed,
        solid=found.solid,
        void=found.void,
        overlap=found.overlap,
    )
    return indices, offsets, keep, topology


def _flat_components(vertices, indices, offsets, pairing, coincident: float) -> np.ndarray:
    """(c,) bool: the closed components thinner than ``coincident`` (twice their volume
    over their area), where some component is not: slivers of no volume beside a body
    (``docs/design.md``, "Shells, voids and touching bodies"). A mesh of thin bodies
    alone (a hull of nearly planar faces) keeps them."""
    count = len(pairing.closed)
    tri, poly = pg.fan_triangles(indices, offsets)
    comp = pairing.component[poly]
    p = vertices[tri] - vertices[indices].mean(axis=0)  # about a point of the part
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area = 0.5 * np.bincount(comp, weights=np.linalg.norm(cross, axis=1), minlength=count)
    volume = np.bincount(comp, weights=np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])), minlength=count)
    thickness = 2.0 * np.abs(volume / 6.0) / np.maximum(area, np.finfo(float).tiny)
    flat = pairing.closed & (thickness < coincident)
    return flat if not np.all(flat) else np.zeros(count, dtype=bool)


def _redundant_twins(vertices, indices, offsets, pairing, twin) -> np.ndarray:
    """(p,) bool: the polygons of components that are reversed copies: every polygon
    of the component has its reverse in one other component, which ranks before it
    (closed before open, outward before inward, then lower id); and in a component
    made of polygons and their reverses alone, the later of each pair."""
    comp = pairing.component
    ncomp = len(pairing.closed)
    has = twin >= 0
    other = np.where(has, comp[np.maximum(twin, 0)], -1)
    size = np.bincount(comp, minlength=ncomp)
    twinned = np.bincount(comp[has & (other != comp)], minlength=ncomp) == size
    # a surface written twice, once reversed, is one (closed, empty) component: one side stays
    itself = np.bincount(comp[has & (other == comp)], minlength=ncomp) == size
    second = itself[comp] & (twin < np.arange(len(comp)))
    if not np.any(twinned):
        return second
    lo = np.full(ncomp, ncomp)
    hi = np.full(ncomp, -1)
    np.minimum.at(lo, comp[has], other[has])
    np.maximum.at(hi, comp[has], other[has])
    single = twinned & (lo == hi)
    vol = shells.signed_volumes(vertices, indices, offsets, comp)
    closed = pairing.closed
    rank = np.lexsort((np.arange(ncomp), ~(closed & (vol > 0)), ~closed))
    place = np.empty(ncomp, dtype=np.int64)
    place[rank] = np.arange(ncomp)
    drop = single & (place > place[np.minimum(lo, ncomp - 1)])
    return drop[comp] | second


def _reverse(indices, offsets, which):
    """Reverse the corner order of the polygons where ``which`` (p,) bool."""
    size = pg.sizes(offsets)
    pos = np.arange(len(indices)) - np.repeat(offsets[:-1], size)
    rev_pos = np.repeat(size, size) - 1 - pos
    src = np.where(np.repeat(which, size), np.repeat(offsets[:-1], size) + rev_pos, np.arange(len(indices)))
    return indices[src], offsets


def _fix_winding(indices, offsets, pairs, same_dir, component):
    """Flip polygons so that neighbours agree (breadth-first over manifold edges)."""
    npoly = len(offsets) - 1
    flip = np.full(npoly, -1, dtype=np.int8)
    nbr: list[list[tuple[int, bool]]] = [[] for _ in range(npoly)]
    for (a, b), s in zip(pairs.tolist(), same_dir.tolist()):
        nbr[a].append((b, s))
        nbr[b].append((a, s))
    for seed in range(npoly):
        if flip[seed] >= 0:
            continue
        flip[seed] = 0
        stack = [seed]
        while stack:
            f = stack.pop()
            for g, s in nbr[f]:
                want = flip[f] ^ int(s)
                if flip[g] < 0:
                    flip[g] = want
                    stack.append(g)
    which = flip == 1
    # flip the minority in each component
    comp_n = np.bincount(component, minlength=int(component.max()) + 1)
    comp_flip = np.bincount(component, weights=which, minlength=len(comp_n))
    invert = comp_flip > comp_n / 2
    which = which ^ invert[component]
    indices, offsets = _reverse(indices, offsets, which)
    return indices, offsets, int(which.sum())
