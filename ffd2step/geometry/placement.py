"""A point of the part, about which sums and solves run (docs/design.md, "Placement").

A part placed in an assembly's coordinates sits far from the origin compared with
its size: at 1e6 model units every coordinate carries a rounding of up to half its
spacing, ``np.spacing(1e6) / 2`` (about 5.8e-11), whatever the part's size. A sum
whose terms are products of such coordinates (a Newell area or a divergence-theorem
volume about the origin) or a solve whose right-hand side is coordinates (the
Bernstein and B-spline collocations of Eq. 3-4) then loses digits in proportion to
the distance, not the size: these run on coordinates minus a centre, and the centre
is added back to the result once.

The centre is the middle of the points' bounding box rounded to a multiple of
``2^ceil(log2(extent))`` (extent: the box's longest side), so that it lies within
the extent of every point, a part whose box reaches the origin (within about half
its size) gets the centre 0 and the sums of before, bit for bit, and a part far
away one from a grid on which the subtraction is exact (a grid point and a
coordinate within a factor two of each other: Sterbenz).

Owns: the placement point about which sums and solves run. Layer ``geometry``: may
import the base modules (errors, tolerances, settings, sizes, facts) and ``geometry``.
"""

from __future__ import annotations

import numpy as np


def centre(points: np.ndarray) -> np.ndarray:
    """The centre of ``points`` (..., 3) float: (3,) float, the middle of their
    bounding box rounded to a multiple of the power of two at or above the box's
    longest side (0 for points spanning the origin)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = points.min(axis=0), points.max(axis=0)
    middle = 0.5 * lo + 0.5 * hi
    extent = float(np.max(hi - lo))
    if not extent > 0:
        return middle + 0.0
    step = 2.0 ** np.ceil(np.log2(extent))
    return np.round(middle / step) * step + 0.0  # + 0.0: no negative zero


def shift(values: np.ndarray, by: np.ndarray) -> np.ndarray:
    """``values`` (..., 3) plus ``by`` (3,) on the axes where ``by`` is not 0: the
    others unchanged, bit for bit (a -0.0 stays -0.0). Returns a new array."""
    out = np.array(values, dtype=float)
    for a in np.flatnonzero(by).tolist():
        out[..., a] += by[a]
    return out
