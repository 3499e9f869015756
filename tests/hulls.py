"""Convex hulls with vertices on and a hair off knot planes, shared by
tests/test_near_planes.py and scripts/near_planes.py (not a test module)."""

from __future__ import annotations

import numpy as np
import trimesh

from ffd2step.app.edits import noise
from ffd2step.geometry.lattice import Lattice, identity_lattice

BOX = np.array([[0.0, 0.0, 0.0], [1.0, 1.3, 0.7]])
DIAG = float(np.linalg.norm(BOX[1] - BOX[0]))


def hull_near_planes(seed: int, exponent: int | None, min_degree: int = 1):
    """A convex hull in a random lattice, about half its coordinates put 10^-exponent
    of the diagonal (times 0.1 to 1) to either side of an interior knot plane
    (``exponent`` None: exactly on it; where that puts every point on one plane, the
    first keeps its place, so that the hull is a solid). Returns (trimesh.Trimesh,
    Lattice)."""
    rng = np.random.default_rng(seed)
    degree = tuple(int(x) for x in rng.integers(min_degree, 4, 3))
    counts = tuple(k + 1 + int(rng.integers(1, 4)) for k in degree)
    lat0 = identity_lattice(BOX, degree, counts)
    pts = rng.uniform(BOX[0], BOX[1], size=(int(rng.integers(8, 30)), 3))
    drawn = pts.copy()
    near = rng.random(pts.shape) < 0.5
    for a in range(3):
        b = lat0.breakpoints(a)[1:-1]  # interior knot planes (the box faces bound the hull)
        if len(b) == 0:
            continue
        k = int(near[:, a].sum())
        offset = (
            0.0 if exponent is None else rng.choice([-1, 1], k) * DIAG * 10.0 ** -rng.uniform(exponent, exponent + 1, k)
        )
        pts[near[:, a], a] = b[rng.integers(0, len(b), k)] + offset
    if np.linalg.matrix_rank(pts - pts.mean(axis=0), tol=1e-12) < 3:
        pts[0] = drawn[0]
    hull = trimesh.convex.convex_hull(pts)
    cp = noise(lat0.control_points, lat0.box, 0.03, int(rng.integers(0, 1000)))
    return hull, Lattice(lat0.degree, lat0.knots, cp)
