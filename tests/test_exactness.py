"""Exactness: every patch and every edge curve equals the lattice evaluated
directly at the pre-image, on seeded random lattices."""

import numpy as np
import pytest
from conftest import SAMPLES, random_lattice, shared_mesh, unit_cube
from invariants import edge_deviation

from ffd2step import load
from ffd2step.checks import sampling
from ffd2step.core import pipeline

TOL = 1e-10

CASES = [
    ("cube", (2, 2, 2), (4, 4, 4)),
    ("cube", (1, 3, 2), (5, 4, 6)),
    ("sphere", (3, 3, 3), (5, 5, 5)),
    ("bracket", (2, 2, 2), (6, 5, 4)),
    ("bracket", (4, 4, 4), (6, 6, 6)),
    ("fandisk", (2, 2, 2), (6, 6, 6)),
    ("rocker-arm", (2, 2, 2), (6, 8, 6)),
    ("suzanne", (2, 3, 1), (5, 6, 4)),
]


def mesh_for(name):
    if name == "cube":
        return load(unit_cube())
    if name in ("sphere", "bracket"):
        return load(next(SAMPLES.glob(f"{name}.*")))
    return load(shared_mesh(name))


@pytest.mark.parametrize("patches", ["region", "box"])
@pytest.mark.parametrize("frames", ["skew", "paper"])
@pytest.mark.parametrize("name, degree, counts", CASES)
def test_patches_and_edges_are_exact(name, degree, counts, frames, patches):
    mesh = mesh_for(name)
    for seed in (0, 1):
        lat = random_lattice(mesh, degree, counts, amplitude=0.04, seed=seed, twist_deg=20 * seed)
        r = pipeline.run(mesh, lat, frames, patches)
        diag = mesh.diagonal
        smp = sampling.sample_mesh(r, 3000, seed=seed, per_polygon=1)
        assert smp.uv.min() >= -1e-12 and smp.uv.max() <= 1 + 1e-12
        assert sampling.patch_deviation(r, smp).max() <= TOL * diag
        assert edge_deviation(r, per_edge=3, seed=seed).max() <= TOL * diag


@pytest.mark.parametrize("patches", ["region", "box"])
def test_edge_ends_are_the_vertex_images(cube_mesh, patches):
    lat = random_lattice(cube_mesh, amplitude=0.05, seed=4)
    r = pipeline.run(cube_mesh, lat, patches=patches)
    for eid in range(r.edges.count):
        a, b = r.edges.ends[eid]
        assert np.array_equal(r.edges.poles[eid][0], r.vertex_images[a])
        assert np.array_equal(r.edges.poles[eid][-1], r.vertex_images[b])


def test_identity_lattice_leaves_the_mesh_in_place(cube_mesh):
    from ffd2step.geometry.lattice import identity_lattice

    r = pipeline.run(cube_mesh, identity_lattice(cube_mesh.bounds, (3, 2, 4), (5, 5, 6)))
    assert np.abs(r.vertex_images - r.cut.vertices).max() < 1e-14
    smp = sampling.sample_mesh(r, 500)
    assert np.abs(smp.images - smp.points).max() < 1e-14


def test_a_point_counted_on_a_c0_plane_goes_between_the_two_sides():
    """A vertex 1e-7 off a C^0 knot plane (x = 0.5 of a degree-1 axis whose gradient
    jumps by 2 there), inside the plane's band, so counted as on it: the two knot
    boxes' polynomials differ there by d x 2. Its B-rep vertex goes halfway, so that
    the faces of both sides pass within d x 1 of it (Open CASCADE's reader
    re-projects a face from about its confusion), and the edges on both sides of the
    plane are the mean of the two faces' curves. Where the faces on it are all on
    one side, its vertex is theirs."""
    from ffd2step import tolerances as tol
    from ffd2step.geometry.knot_planes import plane_bands
    from ffd2step.geometry.lattice import Lattice, identity_lattice

    lat = identity_lattice(np.array([[0.0, 0, 0], [1, 1, 1]]), (1, 2, 2), (3, 4, 4))
    cp = np.array(lat.control_points)
    cp[2, :, :, 1] += 1.0  # y rises by 1 over the second half of x: dF/dx jumps by 2 at x = 0.5
    bent = Lattice(lat.degree, lat.knots, cp)
    d = 1e-7
    assert d < plane_bands(bent, tol.RunTolerances.of(1.0, 1.0))[0][1]
    v = np.array([[0.5 - d, 0.3, 0.2], [0.9, 0.2, 0.2], [0.9, 0.6, 0.2], [0.1, 0.5, 0.2], [0.1, 0.1, 0.2]])
    mesh = load(v, [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    r = pipeline.run(mesh, bent, patches="box")
    left = bent.evaluate(v[:1], bent.find_spans(np.array([[0.25, 0.3, 0.2]])))[0]
    right = bent.evaluate(v[:1], bent.find_spans(np.array([[0.75, 0.3, 0.2]])))[0]
    assert np.linalg.norm(right - left) == pytest.approx(2 * d, rel=1e-6)
    i = int(np.nonzero(np.all(r.cut.vertices == v[0], axis=1))[0][0])
    np.testing.assert_allclose(r.vertex_images[i], 0.5 * (left + right), rtol=0, atol=1e-15)
    assert tol.IMAGE_SPREAD_REL * mesh.diagonal < d
    # the same point 1e-7 right of the plane with every face on it left of it: its
    # vertex is the faces' value (the left box's), not the lattice's at the point
    w = v.copy()
    w[0, 0] = 0.5 + d
    w[1:3, 0] = 0.2
    r = pipeline.run(load(w, [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]]), bent, patches="box")
    i = int(np.nonzero(np.all(r.cut.vertices == w[0], axis=1))[0][0])
    faces_value = bent.evaluate(w[:1], bent.find_spans(np.array([[0.25, 0.3, 0.2]])))[0]
    np.testing.assert_allclose(r.vertex_images[i], faces_value, rtol=0, atol=1e-15)
    assert np.linalg.norm(bent.evaluate(w[:1])[0] - faces_value) == pytest.approx(2 * d, rel=1e-6)
