"""The lattice's knot planes: how far from each breakpoint a point counts as on its plane
(the plane bands, docs/design.md "Tolerances"), and how much the lattice's gradient jumps
across a plane where it is only C^0.

Owns: :func:`plane_bands`, :func:`gradient_jumps`. Layer ``geometry``: may import the
base modules and the other ``geometry`` modules.
"""

from __future__ import annotations

import numpy as np

from .. import tolerances as tol
from .lattice import Lattice


def gradient_jumps(lattice: Lattice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per axis, (m,) float: how much the lattice's derivative along the axis jumps
    across each breakpoint's knot plane (world length per local length, the largest
    over the plane), at the knots where the lattice is only C^0 (multiplicity =
    degree); 0 elsewhere and at the ends. A tensor-product derivative on either side
    of the plane is a combination of its control points with the same weights (the
    other axes' basis), so the largest difference of those bounds the jump."""
    out = []
    for a in range(3):
        b = lattice.breakpoints(a)
        jump = np.zeros(len(b))
        t, k = lattice.knots[a], lattice.degree[a]
        mult = np.searchsorted(t, b, "right") - np.searchsorted(t, b, "left")
        kinks = np.nonzero(mult[1:-1] >= k)[0] + 1
        if len(kinks):
            d = np.moveaxis(lattice.derivative(a).control_points, a, 0)
            left = np.searchsorted(t[1:-1], b[kinks], "left") - 1  # Q[left] at tau-, Q[left + 1] at tau+
            jump[kinks] = np.linalg.norm(d[left + 1] - d[left], axis=-1).reshape(len(kinks), -1).max(axis=1)
        out.append(jump)
    return tuple(out)  # type: ignore[return-value]


def plane_bands(lattice: Lattice, lengths: tol.RunTolerances) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per axis, (m,) float: how far from each breakpoint a point counts as on its
    knot plane (docs/design.md, "Tolerances").

    ``PLANE_BAND_FACTOR`` snap distances (``lengths.local_snap``), except at a knot
    where the lattice is only C^0 (every knot of a degree-1 axis, the box faces of a
    lattice over part of a model): there the polynomials on the two sides differ in
    their gradient, by ``jump`` (:func:`gradient_jumps`), and a point d off the plane taken as on it is
    off its true image by up to d * jump. The band there is ``KINK_ERROR / jump``
    when that is narrower, but not narrower than the weld's length
    (``lengths.local_weld``); points farther off are cut as slivers.
    """
    snap, floor = lengths.local_snap, lengths.local_weld
    out = []
    for jump in gradient_jumps(lattice):
        with np.errstate(divide="ignore"):
            narrow = np.maximum(tol.KINK_ERROR / jump, floor)
        out.append(np.minimum(tol.PLANE_BAND_FACTOR * snap, narrow))
    return tuple(out)  # type: ignore[return-value]
