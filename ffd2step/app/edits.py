"""Deformations of a lattice's control points (``--twist``, ``--taper``,
``--bend``, ``--move``, ``--noise``), applied in the order given.

Each is a free function ``(control_points (nu, nv, nw, 3), box (2, 3)) -> control
points`` where ``box`` is the lattice's parameter box; positions along an axis are
measured as the fraction ``s`` in [0, 1] of that box.

They act in the lattice's local coordinates (:func:`apply_all` maps the control
points there through the lattice's frame and back): the axes x, y, z are the
lattice's own u, v, w axes, centres are its box's centre, and ``--move`` offsets
are along its axes in local units (model units for a rotated box). For an
axis-aligned lattice (the identity frame) local coordinates are world coordinates.

Owns: the control-point edits and their text syntax (:func:`parse`, :func:`apply_all`).
Layer ``app``: may import every layer but ``cli``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DeformationError
from ..geometry.lattice import Lattice

AXES = {"x": 0, "y": 1, "z": 2}
#: ``--bend AXIS:DEG`` curls the axis towards this second axis.
BEND_TOWARDS = {0: 2, 1: 2, 2: 0}


def _fraction(cp: np.ndarray, box: np.ndarray, axis: int) -> np.ndarray:
    return (cp[..., axis] - box[0, axis]) / (box[1, axis] - box[0, axis])


def twist(cp: np.ndarray, box: np.ndarray, axis: int, degrees: float) -> np.ndarray:
    """Rotate about the axis through the box centre, from 0 at its minimum to ``degrees`` at its maximum."""
    angle = np.radians(degrees) * _fraction(cp, box, axis)
    i, j = [a for a in range(3) if a != axis]
    c = 0.5 * (box[0] + box[1])
    di, dj = cp[..., i] - c[i], cp[..., j] - c[j]
    out = cp.copy()
    out[..., i] = c[i] + np.cos(angle) * di - np.sin(angle) * dj
    out[..., j] = c[j] + np.sin(angle) * di + np.cos(angle) * dj
    return out


def taper(cp: np.ndarray, box: np.ndarray, axis: int, factor: float) -> np.ndarray:
    """Scale the other two coordinates about the axis, from 1 at its minimum to ``factor`` at its maximum."""
    scale = 1.0 + (factor - 1.0) * _fraction(cp, box, axis)
    c = 0.5 * (box[0] + box[1])
    out = cp.copy()
    for a in range(3):
        if a != axis:
            out[..., a] = c[a] + scale * (cp[..., a] - c[a])
    return out


def bend(cp: np.ndarray, box: np.ndarray, axis: int, degrees: float) -> np.ndarray:
    """Curl the axis into a circular arc of ``degrees`` towards :data:`BEND_TOWARDS`,
    keeping lengths along the box's centre line."""
    if degrees == 0:
        return cp.copy()
    b = BEND_TOWARDS[axis]
    length = box[1, axis] - box[0, axis]
    theta = np.radians(degrees)
    radius = length / theta
    centre = 0.5 * (box[0, b] + box[1, b])
    phi = theta * _fraction(cp, box, axis)
    d = cp[..., b] - centre
    out = cp.copy()
    out[..., axis] = box[0, axis] + (radius - d) * np.sin(phi)
    out[..., b] = centre + radius - (radius - d) * np.cos(phi)
    return out


def move(cp: np.ndarray, box: np.ndarray, index: tuple[int, int, int], delta) -> np.ndarray:
    """Displace one control point by ``delta`` (model units)."""
    shape = cp.shape[:3]
    if any(not 0 <= i < n for i, n in zip(index, shape)):
        raise DeformationError(
            "move", None, f"control point {index} does not exist in a {shape[0]}x{shape[1]}x{shape[2]} lattice"
        )
    out = cp.copy()
    out[index] += np.asarray(delta, dtype=float)
    return out


def noise(cp: np.ndarray, box: np.ndarray, amplitude: float, seed: int = 0) -> np.ndarray:
    """Move every control point by a uniform random offset in ``[-A, A] * diagonal`` per coordinate."""
    diag = float(np.linalg.norm(box[1] - box[0]))
    rng = np.random.default_rng(seed)
    return cp + rng.uniform(-1.0, 1.0, size=cp.shape) * amplitude * diag


@dataclass(frozen=True)
class Deformation:
    """One deformation as parsed from the command line: ``kind`` and its arguments."""

    kind: str
    args: tuple

    def apply(self, cp: np.ndarray, box: np.ndarray) -> np.ndarray:
        return _KINDS[self.kind](cp, box, *self.args)


_KINDS = {"twist": twist, "taper": taper, "bend": bend, "move": move, "noise": noise}


def apply_all(lattice: Lattice, deformations) -> Lattice:
    """A new lattice with the deformations applied to its control points in order,
    in the lattice's local coordinates (its frame kept)."""
    frame = lattice.frame
    deformations = list(deformations)
    if not deformations:  # as it is, bit for bit (no round trip through local coordinates)
        return Lattice(lattice.degree, lattice.knots, lattice.control_points, frame=frame)
    cp = frame.to_local(lattice.control_points)
    box = lattice.box
    for d in deformations:
        cp = d.apply(cp, box)
    return Lattice(lattice.degree, lattice.knots, frame.to_world(cp), frame=frame)


def parse(kind: str, text: str) -> Deformation:
    """Parse one command-line deformation, e.g. ``parse("twist", "z:30")``."""

    def fail(why: str) -> DeformationError:
        return DeformationError(kind, text, why)

    def axis(s: str) -> int:
        if s.lower() not in AXES:
            raise fail(f"axis must be x, y or z, not '{s}'")
        return AXES[s.lower()]

    def number(s: str) -> float:
        try:
            v = float(s)
        except ValueError:
            raise fail(f"'{s}' is not a number") from None
        if not np.isfinite(v):
            raise fail("the value must be finite")
        return v

    parts = text.split(":")
    if kind in ("twist", "taper", "bend"):
        if len(parts) != 2:
            raise fail(f"expected AXIS:{'FACTOR' if kind == 'taper' else 'DEGREES'}")
        return Deformation(kind, (axis(parts[0]), number(parts[1])))
    if kind == "move":
        if len(parts) != 2:
            raise fail("expected I,J,K:DX,DY,DZ")
        try:
            idx = tuple(int(s) for s in parts[0].split(","))
        except ValueError:
            raise fail("I,J,K must be whole numbers") from None
        delta = tuple(number(s) for s in parts[1].split(","))
        if len(idx) != 3 or len(delta) != 3:
            raise fail("expected three indices and three offsets")
        return Deformation(kind, (idx, delta))
    if kind == "noise":
        if len(parts) not in (1, 2):
            raise fail("expected AMPLITUDE or AMPLITUDE:SEED")
        seed = 0
        if len(parts) == 2:
            try:
                seed = int(parts[1])
            except ValueError:
                raise fail(f"seed '{parts[1]}' is not a whole number") from None
        return Deformation(kind, (number(parts[0]), seed))
    raise fail("unknown deformation")
