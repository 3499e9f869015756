"""Frames and bidegrees (paper Sect. 3.3.3, Table 1; docs/design.md, Skew frames)."""

import numpy as np
import pytest

from ffd2step.core.surface_frames import make_frames


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


GENERAL = unit([0.3, -0.5, 0.8])


@pytest.mark.parametrize(
    "normal, skew, paper",
    [
        (GENERAL, (4, 4), (4, 6)),
        ([1, 0, 0], (2, 2), (2, 2)),
        ([0, -1, 0], (2, 2), (2, 2)),
        ([0, 0, 1], (2, 2), (2, 2)),
        (unit([0, 0.6, 0.8]), (4, 2), (2, 4)),
        (unit([0.6, 0, -0.8]), (4, 2), (2, 4)),
        (unit([0.6, 0.8, 0]), (4, 2), (2, 4)),
    ],
)
def test_degrees_2x2x2(normal, skew, paper):
    n = np.array([normal], float)
    s = make_frames(n, (2, 2, 2), "skew").bidegree[0]
    p = make_frames(n, (2, 2, 2), "paper").bidegree[0]
    assert sorted(s) == sorted(skew)
    assert tuple(p) == paper


@pytest.mark.parametrize(
    "normal, expect",
    [
        ([1, 0, 0], lambda ku, kv, kw: (kv, kw)),
        ([0, 1, 0], lambda ku, kv, kw: (kw, ku)),
        ([0, 0, 1], lambda ku, kv, kw: (ku, kv)),
        (unit([0, 1, 2]), lambda ku, kv, kw: (ku, kv + kw)),
        (unit([1, 0, 2]), lambda ku, kv, kw: (kv, ku + kw)),
        (unit([1, 2, 0]), lambda ku, kv, kw: (kw, ku + kv)),
        (unit([1, 2, 3]), lambda ku, kv, kw: (kv + kw, ku + kv + kw)),  # ku largest
    ],
)
def test_table1_rows(normal, expect):
    deg = (4, 2, 3)
    f = make_frames(np.array([normal], float), deg, "paper")
    assert tuple(f.bidegree[0]) == expect(*deg)


@pytest.mark.parametrize("kind", ["skew", "paper"])
def test_frames_orientation_and_inverse(kind):
    rng = np.random.default_rng(7)
    n = rng.normal(size=(500, 3))
    n[:50, 0] = 0
    n[50:80, 1:] = 0
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    f = make_frames(n, (2, 3, 1), kind)
    # a x b along the outward normal (so outer loops run counter-clockwise); a, b in the plane
    assert np.all(np.einsum("ij,ij->i", np.cross(f.a, f.b), n) > 0)
    assert np.abs(np.einsum("ij,ij->i", f.a, n)).max() < 1e-15
    assert np.abs(np.einsum("ij,ij->i", f.b, n)).max() < 1e-15
    # to_param inverts (a, b): M [a b] = I
    m = np.einsum("gij,gjk->gik", f.to_param, np.stack([f.a, f.b], axis=2))
    assert np.allclose(m, np.eye(2), atol=1e-12)


def test_skew_beats_paper_on_general_planes():
    rng = np.random.default_rng(8)
    n = rng.normal(size=(1000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for deg in [(2, 2, 2), (3, 3, 3), (1, 2, 3)]:
        s = np.prod(make_frames(n, deg, "skew").bidegree + 1, axis=1).sum()
        p = np.prod(make_frames(n, deg, "paper").bidegree + 1, axis=1).sum()
        assert s < 0.8 * p
