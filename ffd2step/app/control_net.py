"""The lattice's control net as line segments: what a user opens next to the result
to see the box and what moved (``ffd2step lattice ... --control-net NET.step``).

Owns: :func:`control_net_segments`. Layer ``app``: may import every layer but ``cli``.
"""

from __future__ import annotations

import numpy as np

from ..geometry.lattice import Lattice


def control_net_segments(lattice: Lattice) -> np.ndarray:
    """(s, 2, 3) float: a segment between every two control points adjacent along
    an axis, in world coordinates: (nu-1) nv nw + nu (nv-1) nw + nu nv (nw-1) of them."""
    cp = lattice.control_points
    parts = []
    for a in range(3):
        lo = np.moveaxis(cp, a, 0)[:-1].reshape(-1, 3)
        hi = np.moveaxis(cp, a, 0)[1:].reshape(-1, 3)
        parts.append(np.stack([lo, hi], axis=1))
    return np.concatenate(parts)
