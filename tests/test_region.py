"""Few faces per planar region: B-spline surfaces across knot planes (docs/design.md,
"Region mode").

The region mode cuts a planar region by the knot planes of the axes read off σ (the
oblique one and the σ-only one); the planes of the τ-only axis cross it along
v-iso-parameter lines and become interior v-knots of multiplicity q - k + 1
(C^(k-1), the lattice's continuity there). No face has interior u-knots, and every
edge is split where it crosses a knot line, so Open CASCADE's default integration
(what FreeCAD, CadQuery and build123d report) is exact on the faces.
"""

import numpy as np
import pytest
from conftest import random_lattice, shared_mesh, unit_cube
from invariants import edge_deviation

from ffd2step import convert, load
from ffd2step.checks import measure, sampling
from ffd2step.core import pipeline
from ffd2step.geometry import bspline_basis as spline
from ffd2step.geometry.bspline_basis import basis_functions
from ffd2step.geometry.lattice import identity_lattice

TOL = 1e-10


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cube_gives_one_exact_solid_that_consumers_measure_exactly(tmp_path, seed):
    cube = load(unit_cube())
    lat = random_lattice(cube, (2, 2, 2), (4, 4, 4), amplitude=0.05, seed=seed, twist_deg=25 * seed)
    res = convert(cube, lat, patches="region")
    st = res.statistics()
    # each cube face is cut once, by the one knot plane of its σ axis
    assert (st["faces"], st["solids"], st["shells"]) == (12, 1, 1)
    assert len(res.core.surfaces.u_knots.values) == 0 and len(res.core.surfaces.v_knots.values) == 12
    smp = sampling.sample_mesh(res.core, 2000, seed=seed, per_polygon=2)
    assert sampling.patch_deviation(res.core, smp).max() <= TOL * cube.diagonal
    assert edge_deviation(res.core, per_edge=5, seed=seed).max() <= TOL * cube.diagonal
    rep = res.write_step(tmp_path / "cube.step")
    assert rep.passed and rep.valid and rep.faces == 12 and rep.free_edges == 0
    # the same solid as the paper's 24 Bézier patches, whose OCCT volume is exact
    box = convert(cube, lat, patches="box")
    assert box.statistics()["faces"] == 24
    exact = measure.area_volume(cube, lat)
    assert box.area_volume()[1] == pytest.approx(exact[1], rel=1e-12)
    assert res.exact_area_volume() == pytest.approx(exact, rel=1e-12)
    # and Open CASCADE's default integration of the region-mode file is exact too for the
    # volume (a polynomial integrand); the area's |R_s x R_t| is not a polynomial, and a
    # Gauss rule over a cube face twisted by 50 degrees gets it to 2.6e-9
    assert rep.volume == pytest.approx(exact[1], rel=1e-12)
    assert rep.area == pytest.approx(exact[0], rel=1e-8)


def _one_sided(poles, knots, degree, u0, side, v_basis):
    """Value of a surface's polynomial piece left or right of knot u0 at u0, along
    v given by its basis row v_basis (nv,). poles (nu, nv, 3)."""
    span = np.searchsorted(knots, u0, side="left" if side < 0 else "right") - 1
    b = basis_functions(knots, degree, np.array([span]), np.array([u0]))[0]
    rows = poles[span - degree : span + 1]
    return np.einsum("r,rvx,v->x", b, rows, v_basis)


@pytest.mark.parametrize("degree, counts", [((2, 2, 2), (6, 6, 6)), ((3, 2, 3), (6, 7, 6)), ((1, 2, 3), (5, 6, 7))])
def test_surfaces_are_smooth_to_the_lattice_order_across_interior_knots(degree, counts):
    """A tilted square crossing many knot planes: at each interior knot the surface is
    C^(k-1) (derivative jumps vanish) and not C^k (the next one does not): the knots
    carry exactly the lattice's continuity, none left to remove."""
    v = np.array([[0.05, 0.1, 0.0], [1.0, 0.0, 0.3], [0.95, 0.9, 1.0], [0.0, 1.0, 0.7]])
    v[2] = v[1] + v[3] - v[0]  # a planar parallelogram
    mesh = load(v, [[0, 1, 2, 3]])
    lat0 = identity_lattice(np.array([[0, 0, 0], [1, 1, 1]]), degree, counts)
    rng = np.random.default_rng(3)
    cp = lat0.control_points + rng.normal(scale=0.03, size=lat0.control_points.shape)
    lat = type(lat0)(lat0.degree, lat0.knots, cp)
    r = pipeline.run(mesh, lat, patches="region")
    g, fg = r.surfaces, r.faces.groups
    checked = 0
    for gid in range(g.count):
        for direction in (0, 1):
            knots_set = g.u_knots if direction == 0 else g.v_knots
            values, mults = knots_set.of(gid)
            if not len(values):
                continue
            poles = g.poles[gid] if direction == 0 else np.swapaxes(g.poles[gid], 0, 1)
            ku, kv = g.knot_vectors(gid)
            if direction == 1:
                ku, kv = kv, ku
            p, q = (int(x) for x in (g.bidegree[gid] if direction == 0 else g.bidegree[gid][::-1]))
            # the coordinate read along this parameter: the axis whose knot planes these are
            vec = fg.a[gid] if direction == 0 else fg.b[gid]
            other = fg.b[gid] if direction == 0 else fg.a[gid]
            axes = np.nonzero((vec != 0) & (other == 0))[0]
            scale = np.abs(poles).max()
            for u0, m in zip(values.tolist(), mults.tolist()):
                k = min(lat.degree[a] for a in axes)
                assert m == p - k + 1, "the knot's multiplicity is not the lattice's continuity"
                cont = p - m  # = k - 1
                for s in np.linspace(0.1, 0.9, 4):
                    span_v = np.clip(np.searchsorted(kv, s, side="right") - 1, q, len(kv) - q - 2)
                    bv = np.zeros(len(kv) - q - 1)
                    bv[span_v - q : span_v + 1] = basis_functions(kv, q, np.array([span_v]), np.array([s]))[0]
                    pp, kk, dd = poles, ku, p
                    jumps = []
                    for order in range(cont + 2):
                        if order:
                            pp, kk = spline.derivative(pp, kk, dd, axis=0)
                            dd -= 1
                        left = _one_sided(pp, kk, dd, u0, -1, bv)
                        right = _one_sided(pp, kk, dd, u0, +1, bv)
                        jumps.append(np.linalg.norm(left - right))
                    assert max(jumps[: cont + 1]) <= 1e-9 * scale, f"not C^{cont}: {jumps}"
                    if len(jumps) > cont + 1:
                        assert jumps[cont + 1] > 1e-6 * scale, f"C^{cont + 1}: a knot could be removed"
                checked += 1
    assert checked >= 6


def test_edges_split_only_at_cutting_planes_and_carry_knots_at_the_others():
    """Each boundary segment is cut where a plane cutting a face on it (an axis read
    off σ) crosses it, and only there; the planes of other axes crossing it are knots
    of its curve."""
    mesh = load(shared_mesh("fandisk"))
    lat = random_lattice(mesh, (2, 2, 2), (6, 6, 6), amplitude=0.03, seed=5)
    r = pipeline.run(mesh, lat, patches="region")
    cm, g = r.cut, r.faces.groups
    obl = g.a != 0  # the axes whose planes cut each group
    # the groups on each edge: its loop corners
    pair_obl = np.zeros((r.edges.count, 3), dtype=bool)
    corner_loop = np.repeat(np.arange(r.faces.loops.count), np.diff(r.faces.loops.offsets))
    np.logical_or.at(pair_obl, r.edges.loop_edge, obl[r.faces.loops.group[corner_loop]])
    a, b = cm.vertices[r.edges.ends[:, 0]], cm.vertices[r.edges.ends[:, 1]]
    knots_found = np.diff(r.edges.knots.offsets)
    expected = np.zeros(r.edges.count, dtype=np.int64)
    crossing_t = [[] for _ in range(r.edges.count)]
    for axis in range(3):
        br = lat.breakpoints(axis)
        lo, hi = np.minimum(a[:, axis], b[:, axis]), np.maximum(a[:, axis], b[:, axis])
        inside = (br[None, :] > lo[:, None]) & (br[None, :] < hi[:, None])
        n = inside.sum(axis=1)
        assert not np.any(n[pair_obl[:, axis]]), "a cutting plane crosses an edge's interior"
        for e in np.nonzero(n)[0].tolist():
            crossing_t[e].extend(((br[inside[e]] - a[e, axis]) / (b[e, axis] - a[e, axis])).tolist())
    for e, ts in enumerate(crossing_t):
        expected[e] = len(np.unique(np.round(np.array(ts), 9))) if ts else 0
    assert np.array_equal(knots_found, expected)
    assert knots_found.sum() > 0  # the case is not empty
    assert edge_deviation(r, per_edge=4).max() <= TOL * mesh.diagonal


@pytest.mark.slow
def test_region_mode_has_fewer_faces_and_the_same_solid(tmp_path):
    mesh = load(shared_mesh("fandisk"))
    lat = random_lattice(mesh, (2, 2, 2), (6, 8, 6), amplitude=0.02, seed=2, twist_deg=20)
    reg = convert(mesh, lat, patches="region")
    box = convert(mesh, lat, patches="box")
    # never more faces than per box, and no fewer than the planar regions
    nreg = len(np.unique(reg.core.faces.groups.region))
    assert nreg <= reg.core.face_count < box.core.face_count
    assert box.area_volume()[1] == pytest.approx(reg.exact_area_volume()[1], rel=1e-12)
    assert reg.statistics()["patch_mode"] == "region" and box.statistics()["patch_mode"] == "box"


def test_planes_with_a_zero_normal_component_are_slabs_of_one_axis():
    """A region whose normal has a zero component has no oblique planes: its faces are
    the slabs of its σ axis (5 spans of 7 degree-2 points), each with the other
    axis's 4 planes as interior v-knots."""
    v = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.8], [0.0, 1.0, 0.8]])
    mesh = load(v, [[0, 1, 2], [0, 2, 3]])
    lat = random_lattice(mesh, (2, 2, 2), (7, 7, 7), amplitude=0.03, seed=1)
    r = pipeline.run(mesh, lat, patches="region")
    assert r.surfaces.count == 5 and r.face_count == 5
    assert len(r.surfaces.u_knots.values) == 0 and len(r.surfaces.v_knots.values) == 5 * 4
    smp = sampling.sample_mesh(r, 1000, per_polygon=2)
    assert sampling.patch_deviation(r, smp).max() <= TOL * mesh.diagonal
