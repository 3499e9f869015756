"""Invariants of the cut mesh, and measures of the core's curves and the lattice's
folds, shared by the example and property-based tests."""

from __future__ import annotations

import numpy as np

from ffd2step import tolerances as tol
from ffd2step.geometry import placement
from ffd2step.geometry import polygons as pg
from ffd2step.geometry.bezier_images import bernstein_basis
from ffd2step.geometry.bspline_basis import collocation


def edge_deviation(result, per_edge: int = 3, seed: int = 0) -> np.ndarray:
    """(e * per_edge,) float: |curve(t) - R((1-t) A + t B)| at random t on every edge
    of a core result, the sums about the lattice's centre (docs/design.md, "Placement")."""
    rng = np.random.default_rng(seed)
    e, lattice = result.edges, result.lattice
    t = rng.random((e.count, per_edge))
    a = result.cut.vertices[e.ends[:, 0]]
    b = result.cut.vertices[e.ends[:, 1]]
    about, centre = lattice.local_centre, lattice.centre
    pre = placement.shift(a, -about)[:, None, :] + t[..., None] * (b - a)[:, None, :]
    expect = lattice.evaluate(pre.reshape(-1, 3), about=about, relative=True).reshape(pre.shape)
    got = np.empty_like(expect)
    extra = e.knots.extra()
    for d in np.unique(e.degree):
        sel = np.nonzero((e.degree == d) & (extra == 0))[0]  # Bézier curves, batched
        if len(sel):
            poles = placement.shift(np.stack([e.poles[i] for i in sel]), -centre)
            basis = bernstein_basis(int(d), t[sel])  # (n, s, d+1)
            got[sel] = np.einsum("nsr,nrx->nsx", basis, poles)
    for i in np.nonzero(extra)[0].tolist():  # B-spline curves (region mode)
        d = int(e.degree[i])
        basis = collocation(e.knots.full(i, d)[None], d, t[i][None])[0]  # (s, n)
        got[i] = basis @ placement.shift(e.poles[i], -centre)
    return np.linalg.norm(got - expect, axis=2).ravel()


def fold_check(lattice, samples_per_box: int = 3) -> float:
    """The smallest Jacobian determinant over a grid in every knot box, relative to the
    identity's (1). Negative means the lattice folds over (docs/design.md, "Folds
    and collapses"): the deformed mesh intersects itself there."""
    axes = []
    for a in range(3):
        b = lattice.breakpoints(a)
        f = (np.arange(samples_per_box) + 0.5) / samples_per_box
        axes.append((b[:-1, None] + (b[1:] - b[:-1])[:, None] * f).ravel())
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return float(lattice.jacobian_determinant(pts).min())


def assert_cut_invariants(cm, lattice, closed: bool, diag: float, mesh=None) -> None:
    """The cut's guarantees; with ``mesh`` (the cleaned input that was cut) also that
    it moved nothing: input vertices where they were, every corner of a piece in its
    input polygon's plane."""
    v = cm.vertices
    poly = pg.polygon_of_corner(cm.offsets)
    if mesh is not None:
        used = np.unique(mesh.indices)
        assert np.array_equal(v[used], mesh.vertices[used]), "the cut moved an input vertex"
        n = pg.newell_normals(mesh.vertices, mesh.indices, mesh.offsets)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        src = cm.source[poly]
        origin = mesh.vertices[mesh.indices[mesh.offsets[:-1]]]
        off = np.abs(np.einsum("ij,ij->i", v[cm.indices] - origin[src], n[src]))
        assert off.max() <= (tol.PLANAR_REL + 1e-12) * diag, f"a corner {off.max():.3g} off its polygon's plane"
    # every sub-polygon lies in its knot box, on the axes that cut it (box -1: not cut),
    # but for corners that count as on a knot plane a hair away (cutting, step 1)
    band = tol.PLANE_BAND_FACTOR * tol.snap_distance(diag) + 1e-12 * diag
    cutting = cm.box >= 0
    span = np.maximum(cm.box, 0)
    lo = np.stack([np.where(cutting[:, a], lattice.knots[a][span[:, a]], -np.inf) for a in range(3)], 1)
    hi = np.stack([np.where(cutting[:, a], lattice.knots[a][span[:, a] + 1], np.inf) for a in range(3)], 1)
    p = v[cm.indices]
    assert np.all(p >= lo[poly] - band) and np.all(p <= hi[poly] + band), "a sub-polygon leaves its box"
    # no degenerate sub-polygon: >= 3 corners, no repeated vertex, no 0-length edge, positive area
    assert np.all(pg.sizes(cm.offsets) >= 3)
    e = pg.directed_edges(cm.indices, cm.offsets)
    assert np.all(e[:, 0] != e[:, 1]), "repeated vertex in a sub-polygon"
    length = np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1)
    assert length.min() > 1e-12 * diag, f"0-length edge ({length.min():.3g})"
    area = 0.5 * np.linalg.norm(pg.newell_normals(v, cm.indices, cm.offsets), axis=1)
    assert area.min() > 1e-14 * diag * diag, "0-area sub-polygon"
    # convex: every turn agrees with the polygon's normal
    n = pg.newell_normals(v, cm.indices, cm.offsets)[poly]
    nxt = pg.next_corner(cm.offsets)
    turn = np.einsum("ij,ij->i", np.cross(v[e[:, 1]] - v[e[:, 0]], v[e[nxt, 1]] - v[e[nxt, 0]]), n)
    assert turn.min() >= -1e-12 * diag**4, "a non-convex sub-polygon"
    # each directed edge once; closed input stays closed: every edge also in reverse
    nv = np.int64(len(v))
    fwd = e[:, 0] * nv + e[:, 1]
    assert len(np.unique(fwd)) == len(fwd), "a directed edge used twice"
    if closed:
        rev = e[:, 1] * nv + e[:, 0]
        assert np.all(np.isin(rev, fwd)), "the cut mesh is not closed"
