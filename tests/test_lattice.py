"""Lattice (paper Sect. 3.1): identity, box polynomials, Jacobian, folds, validation."""

import numpy as np
import pytest
from invariants import fold_check

from ffd2step.errors import LatticeError
from ffd2step.geometry.lattice import Lattice, identity_lattice

BOX = np.array([[-1.5, 2.0, 0.25], [3.0, 5.5, 0.75]])


@pytest.mark.parametrize("k", [1, 2, 3, 4])
@pytest.mark.parametrize("extra", [0, 1, 3, 6])
def test_identity_reproduces_points(k, extra):
    lat = identity_lattice(BOX, (k, k, k), (k + 1 + extra, k + 2 + extra, k + 1))
    rng = np.random.default_rng(k * 10 + extra)
    pts = rng.uniform(BOX[0], BOX[1], size=(5000, 3))
    pts[:100, 0] = lat.breakpoints(0)[rng.integers(0, len(lat.breakpoints(0)), 100)]  # on knot planes
    scale = np.abs(BOX).max()
    assert np.abs(lat.evaluate(pts) - pts).max() <= 1e-12 * scale


@pytest.mark.parametrize("degree", [(1, 2, 3), (4, 1, 2), (3, 3, 1)])
def test_identity_mixed_degrees_and_jacobian(degree):
    lat = identity_lattice(BOX, degree, (6, 5, 7))
    pts = np.random.default_rng(1).uniform(BOX[0], BOX[1], size=(2000, 3))
    assert np.abs(lat.evaluate(pts) - pts).max() <= 1e-12 * 5.5
    assert np.allclose(lat.jacobian_determinant(pts), 1.0, atol=1e-12)
    assert fold_check(lat) == pytest.approx(1.0, abs=1e-12)


def test_box_polynomial_extends_outside_its_box():
    """Generalized de Boor-Cox (Sect. 3.4.2): a box's polynomial, evaluated outside it,
    is the analytic continuation: it matches the volume inside and differs outside."""
    lat = identity_lattice(BOX, (2, 2, 2), (5, 5, 5))
    rng = np.random.default_rng(3)
    lat = Lattice(lat.degree, lat.knots, lat.control_points + rng.normal(scale=0.2, size=lat.control_points.shape))
    inside = rng.uniform(BOX[0], BOX[1], size=(400, 3))
    spans = lat.find_spans(inside)
    assert np.array_equal(lat.evaluate(inside, spans), lat.evaluate(inside))
    # fix the box of the first point and evaluate along a line out of the box: polynomial in t
    box = spans[0]
    t = np.linspace(-1, 2, 7)
    line = inside[0] + t[:, None] * np.array([0.7, 0.3, 0.05])
    vals = lat.evaluate(line, box)
    # degree check: 7 samples of a degree-6 polynomial interpolate it exactly, so an 8th agrees
    t8 = 0.37
    p8 = lat.evaluate((inside[0] + t8 * np.array([0.7, 0.3, 0.05]))[None], box)[0]
    lag = np.array([np.polyval(np.polyfit(t, vals[:, a], 6), t8) for a in range(3)])
    assert np.abs(lag - p8).max() < 1e-9
    # and outside its box it is not what the volume itself gives there
    outside = line[np.any(lat.find_spans(line) != box, axis=1)]
    assert len(outside) and np.abs(lat.evaluate(outside, box) - lat.evaluate(outside)).max() > 1e-6


def test_fold_detected():
    lat = identity_lattice(BOX, (2, 2, 2), (4, 4, 4))
    cp = lat.control_points.copy()
    cp[1, :, :, 0], cp[2, :, :, 0] = cp[2, :, :, 0].copy(), cp[1, :, :, 0].copy()  # swap two slabs: folds
    assert fold_check(Lattice(lat.degree, lat.knots, cp)) < 0


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d, t, c: (d, (t[0][::-1], t[1], t[2]), c), "decrease"),
        (lambda d, t, c: (d, t, c[:, :, :, :2]), "shape"),
        (lambda d, t, c: ((0, 2, 2), t, c), "at least 1"),
        (lambda d, t, c: (d, t, np.where(np.isfinite(c), np.nan, c)), "NaN"),
        (lambda d, t, c: (d, (t[0][1:], t[1], t[2]), c), "expected"),
    ],
)
def test_validation_messages(mutate, message):
    from ffd2step.geometry.lattice import validate

    lat = identity_lattice(BOX, (2, 2, 2), (4, 4, 4))
    d, t, c = mutate(lat.degree, lat.knots, lat.control_points)
    with pytest.raises(LatticeError, match=message):
        validate(d, t, c)


def test_points_must_exceed_degree():
    with pytest.raises(LatticeError, match="exceed"):
        identity_lattice(BOX, (3, 2, 2), (3, 4, 4))


@pytest.mark.parametrize("seed", range(4))
def test_box_monomials_agree_with_cox_de_boor(seed):
    """The per-box monomial evaluation equals the textbook Cox-de Boor sum, on random
    non-uniform knots with repeated interior knots, inside and outside the boxes."""
    from ffd2step.geometry.bspline_basis import basis_functions

    rng = np.random.default_rng(seed)
    degree = tuple(int(k) for k in rng.integers(1, 5, 3))
    knots = []
    for k in degree:
        inner = np.sort(rng.uniform(0, 1, rng.integers(1, 5)))
        if k > 1:
            inner = np.sort(np.r_[inner, inner[:1]])  # a double knot
        knots.append(np.r_[np.zeros(k + 1), inner, np.ones(k + 1)])
    counts = [len(t) - k - 1 for t, k in zip(knots, degree)]
    cp = rng.normal(size=(*counts, 3))
    lat = Lattice(degree, tuple(knots), cp)
    pts = rng.uniform(-0.2, 1.2, size=(3000, 3))
    spans = lat.find_spans(np.clip(pts, 0, 1))
    got = lat.evaluate(pts, spans)
    nb = [basis_functions(knots[a], degree[a], spans[:, a], pts[:, a]) for a in range(3)]
    want = np.zeros_like(got)
    for i in range(degree[0] + 1):
        for j in range(degree[1] + 1):
            for k in range(degree[2] + 1):
                w = nb[0][:, i] * nb[1][:, j] * nb[2][:, k]
                idx = (spans[:, 0] - degree[0] + i, spans[:, 1] - degree[1] + j, spans[:, 2] - degree[2] + k)
                want += w[:, None] * cp[idx]
    assert np.abs(got - want).max() < 1e-10 * np.abs(want).max()


def test_constructor_applies_the_user_checks():
    lat = identity_lattice(BOX, (2, 2, 2), (4, 4, 4))
    with pytest.raises(LatticeError, match="at least 1"):
        Lattice((0, 2, 2), (lat.knots[0][1:-1], lat.knots[1], lat.knots[2]), lat.control_points)
    t = np.array([0, 0, 0, 0.5, 0.5, 0.5, 1, 1, 1.0])  # interior knot 3 times at degree 2
    with pytest.raises(LatticeError, match="repeats more than degree 2"):
        Lattice((2, 2, 2), (t, lat.knots[1], lat.knots[2]), np.zeros((6, 4, 4, 3)))
    with pytest.raises(LatticeError, match="Frame"):
        Lattice(lat.degree, lat.knots, lat.control_points, frame="not a frame")


def test_arrays_are_read_only_copies():
    lat = identity_lattice(BOX, (2, 2, 2), (4, 4, 4))
    cp = lat.control_points.copy()
    knots = tuple(t.copy() for t in lat.knots)
    mine = Lattice(lat.degree, knots, cp)
    before = mine.evaluate(BOX.mean(axis=0)[None])
    cp[...] = 0.0  # the caller's arrays are not the lattice's
    knots[0][:] = 0.0
    assert np.array_equal(mine.evaluate(BOX.mean(axis=0)[None]), before)
    for a in (mine.control_points, *mine.knots):
        assert not a.flags.writeable
        with pytest.raises(ValueError):
            a[...] = 1.0
    assert isinstance(mine.degree, tuple) and all(type(k) is int for k in mine.degree)


def test_derivatives_of_degree_1_and_double_knots_skip_the_user_checks():
    """dR/du of a degree-1 axis has degree 0; of a double knot at degree 2, a knot of
    multiplicity 2 at degree 1: neither is a user lattice, both are built internally."""
    t = np.array([0, 0, 0, 0.4, 0.4, 1, 1, 1.0])
    u = np.array([0, 0, 0.5, 1, 1.0])
    rng = np.random.default_rng(2)
    lat = Lattice((2, 1, 2), (t, u, t), rng.normal(size=(5, 3, 5, 3)))
    assert lat.derivative(1).degree == (2, 0, 2) and lat.derivative(0).degree == (1, 1, 2)
    pts = rng.uniform(0, 1, size=(200, 3))
    h = 1e-6
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        lo, hi = np.clip(pts - e, 0, 1), np.clip(pts + e, 0, 1)
        spans = lat.find_spans(pts)
        fd = (lat.evaluate(hi, spans) - lat.evaluate(lo, spans)) / (hi - lo)[:, a : a + 1]
        assert np.abs(lat.jacobian(pts)[:, :, a] - fd).max() < 1e-5
