"""Property-based tests: random meshes with coordinates snapped onto knot
planes, random lattices and deformations; the core's invariants must hold."""

import numpy as np
import trimesh
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from invariants import assert_cut_invariants, edge_deviation

import ffd2step
from ffd2step.app.edits import bend, noise, taper, twist
from ffd2step.checks import sampling
from ffd2step.core import pipeline
from ffd2step.geometry.lattice import Lattice, identity_lattice

SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def cases(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    degree = tuple(draw(st.integers(1, 4)) for _ in range(3))
    counts = tuple(k + 1 + draw(st.integers(0, 4)) for k in degree)
    npts = draw(st.integers(5, 40))
    box = np.array([[0.0, 0.0, 0.0], [1.0, 1.3, 0.7]])
    lat0 = identity_lattice(box, degree, counts)
    pts = rng.uniform(box[0], box[1], size=(npts, 3))
    # about half the coordinates snapped onto knot planes (breakpoints, ends included)
    snap = rng.random(pts.shape) < 0.5
    for a in range(3):
        b = lat0.breakpoints(a)
        pts[snap[:, a], a] = b[rng.integers(0, len(b), snap[:, a].sum())]
    # snapped points can all lie in one plane (or on a line): no solid, nothing to test
    # (and qhull fails on them). Such draws are rejected here, before the hull, so no
    # example of either test passes vacuously.
    assume(np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)[-1] > 1e-6)
    hull = trimesh.convex.convex_hull(pts)
    assume(hull.is_volume)
    kinds = draw(st.lists(st.sampled_from(["twist", "taper", "bend", "noise"]), min_size=0, max_size=3))
    cp = lat0.control_points
    for kind in kinds:
        axis = int(rng.integers(0, 3))
        if kind == "twist":
            cp = twist(cp, lat0.box, axis, float(rng.uniform(-90, 90)))
        elif kind == "taper":
            cp = taper(cp, lat0.box, axis, float(rng.uniform(0.5, 1.5)))
        elif kind == "bend":
            cp = bend(cp, lat0.box, axis, float(rng.uniform(-60, 60)))
        else:
            cp = noise(cp, lat0.box, float(rng.uniform(0, 0.05)), int(rng.integers(0, 1000)))
    return hull, Lattice(lat0.degree, lat0.knots, cp), seed


def prepared(hull, lattice):
    mesh = ffd2step.load(hull)
    lo, hi = lattice.box
    # points are drawn inside the box: a hull outside it is a broken strategy, not a skip
    assert np.all(mesh.bounds[0] >= lo) and np.all(mesh.bounds[1] <= hi), "hull outside the box"
    assert mesh.polygon_count >= 4 and mesh.closed.all()
    return mesh


@settings(max_examples=150, **SETTINGS)
@given(cases())
def test_core_invariants(case):
    hull, lattice, seed = case
    mesh = prepared(hull, lattice)
    r = pipeline.run(mesh, lattice, "skew" if seed % 2 else "paper", "region" if seed // 2 % 2 else "box")
    diag = mesh.diagonal
    assert_cut_invariants(r.cut, lattice, closed=bool(mesh.closed.all()), diag=diag, mesh=mesh)
    smp = sampling.sample_mesh(r, 200, seed=seed, per_polygon=1)
    assert sampling.patch_deviation(r, smp).max() <= 1e-10 * diag
    assert edge_deviation(r, per_edge=2, seed=seed).max() <= 1e-10 * diag


@settings(max_examples=15, **SETTINGS)
@given(cases())
def test_step_round_trip(tmp_path_factory, case):
    hull, lattice, seed = case
    mesh = prepared(hull, lattice)
    c = ffd2step.convert(mesh, lattice)
    rep = c.write_step(tmp_path_factory.mktemp("prop") / "hull.step", samples=300)
    assert rep.passed, rep.failures
    assert rep.solids == 1 and rep.valid and rep.free_edges == 0
