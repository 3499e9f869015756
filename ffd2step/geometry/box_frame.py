"""The frame of an oriented lattice: its box's local coordinates and world coordinates.

(Not :mod:`ffd2step.core.surface_frames`, the surface frames of coplanar groups.)

A :class:`Frame` is an origin and three axis vectors, row ``a`` of ``axes`` the world
vector of local axis ``a``: ``world = origin + local @ axes``. The axes span a
parallelepiped: orthonormal for a rotated box (:func:`rotation_frame`), any
non-singular matrix for a sheared one. The default, :data:`IDENTITY`, makes local
coordinates world coordinates: the axis-aligned lattices of ffd2step before frames,
unchanged (its maps return the points as they are, bit for bit).

Rotations follow PyGeM (``pygem/utils.py`` ``angles2matrix`` and ``pygem/ffd.py``
``FFD.rotation_matrix``): angles in degrees about x, y and z, counter-clockwise
(right-hand rule), ``R = Rx(x) @ Ry(y) @ Rz(z)`` applied to column vectors, so
local axis ``a`` is column ``a`` of ``R`` and ``axes = R.T``.

Owns: :class:`Frame`, local <-> world coordinates of the lattice's box, and the box
syntax parsed from text. Layer ``geometry``: may import the base modules (errors,
tolerances, settings, sizes, facts) and ``geometry``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import tolerances as tol
from ..errors import LatticeError


@dataclass(frozen=True, kw_only=True, eq=False)
class Frame:
    """An affine frame.

    origin : (3,) float
        The world point of local (0, 0, 0).
    axes : (3, 3) float
        Row a: the world vector of local axis a (non-singular).
    """

    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    axes: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        origin, axes = _checked(self.origin, self.axes)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "axes", axes)
        inverse = np.linalg.inv(axes)
        inverse.setflags(write=False)
        object.__setattr__(self, "_inverse", inverse)
        object.__setattr__(self, "_identity", bool(np.all(origin == 0.0) and np.array_equal(axes, np.eye(3))))

    @property
    def min_scale(self) -> float:
        """The shortest world length of a unit local vector (the axes' smallest
        singular value; 1 for a rotated box): a world tolerance t is t / min_scale in
        local coordinates, so that no local length above it is shorter in the world."""
        if self.is_orthonormal:
            return 1.0
        return float(np.linalg.svd(self.axes, compute_uv=False)[-1])

    @property
    def inverse(self) -> np.ndarray:
        """(3, 3) float, read-only: ``inv(axes)``; column a is the world gradient of
        local coordinate a."""
        return self._inverse  # type: ignore[attr-defined]

    @property
    def is_identity(self) -> bool:
        """Local coordinates are world coordinates (origin 0, axes the identity, exactly)."""
        return self._identity  # type: ignore[attr-defined]

    @property
    def is_orthonormal(self) -> bool:
        """The axes are orthonormal (a rotated or reflected box), to :data:`.tolerances.FRAME_ORTHONORMAL`."""
        return orthonormal_error(self.axes) <= tol.FRAME_ORTHONORMAL

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """World points to local coordinates: ``(points - origin) @ inv(axes)``.

        points : (..., 3) float  ->  (..., 3) float (a new array)
        """
        points = np.array(points, dtype=float)
        if self._identity:  # type: ignore[attr-defined]
            return points
        return (points - self.origin) @ self._inverse  # type: ignore[attr-defined]

    def to_world(self, local: np.ndarray) -> np.ndarray:
        """Local coordinates to world points: ``origin + local @ axes``.

        local : (..., 3) float  ->  (..., 3) float (a new array)
        """
        local = np.array(local, dtype=float)
        if self._identity:  # type: ignore[attr-defined]
            return local
        return self.origin + local @ self.axes

    def rotation_angles(self) -> np.ndarray:
        """(3,) float: PyGeM's rotation angles in degrees about x, y, z (see the module
        docstring) of an orthonormal right-handed frame; a :class:`LatticeError` otherwise."""
        err = orthonormal_error(self.axes)
        if err > tol.FRAME_ORTHONORMAL:
            raise LatticeError(
                f"the frame's axes are not orthonormal (|A A^T - I| = {err:.2g}): a sheared or scaled box, "
                "not a rotation"
            )
        if np.linalg.det(self.axes) < 0:
            raise LatticeError("the frame's axes are left-handed (a reflection), not a rotation")
        return rotation_angles(self.axes.T)


def _checked(origin, axes) -> tuple[np.ndarray, np.ndarray]:
    """Read-only float copies of a frame's origin (3,) and axes (3, 3), or a one-line
    :class:`LatticeError` naming the fault."""
    try:
        o = np.array(origin, dtype=float)
        a = np.array(axes, dtype=float)
    except (TypeError, ValueError):
        raise LatticeError("frame: 'origin' and 'axes' must hold numbers only") from None
    if o.shape != (3,):
        raise LatticeError(f"frame: 'origin' must be three numbers, got shape {o.shape}")
    if a.shape != (3, 3):
        raise LatticeError(f"frame: 'axes' must be three vectors of three numbers, got shape {a.shape}")
    if not np.all(np.isfinite(o)):
        raise LatticeError("frame: 'origin' contains NaN or infinite values")
    if not np.all(np.isfinite(a)):
        raise LatticeError("frame: 'axes' contain NaN or infinite values")
    s = np.linalg.svd(a, compute_uv=False)
    if not s[-1] > tol.FRAME_SINGULAR_REL * s[0]:
        raise LatticeError(
            f"frame: 'axes' are singular (they do not span space: singular values {s[0]:.3g} to {s[-1]:.3g})"
        )
    o.setflags(write=False)
    a.setflags(write=False)
    return o, a


def orthonormal_error(axes: np.ndarray) -> float:
    """max |A A^T - I| of a (3, 3) matrix."""
    axes = np.asarray(axes, dtype=float)
    return float(np.abs(axes @ axes.T - np.eye(3)).max())


def _axis_rotations(degrees) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Rx, Ry, Rz) of PyGeM's ``angles2matrix``, each (3, 3), angles in degrees."""
    x, y, z = np.radians(np.asarray(degrees, dtype=float).reshape(3))
    cx, sx, cy, sy, cz, sz = np.cos(x), np.sin(x), np.cos(y), np.sin(y), np.cos(z), np.sin(z)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    return rx, ry, rz


def rotation_matrix(degrees) -> np.ndarray:
    """PyGeM's rotation (``angles2matrix(rz, ry, rx)``): ``Rx @ Ry @ Rz``, angles in
    degrees about x, y, z, counter-clockwise.

    degrees : (3,) float  ->  (3, 3) float, applied to column vectors
    """
    rx, ry, rz = _axis_rotations(degrees)
    return rx @ ry @ rz


def rotation_angles(rotation: np.ndarray) -> np.ndarray:
    """The inverse of :func:`rotation_matrix` for a rotation matrix: (3, 3) -> (3,)
    degrees about x, y, z, y in [-90, 90].

    With ``R = Rx Ry Rz`` the first row is ``(cy cz, -cy sz, sy)``: y and z come from
    it, and x from ``R Rz^T Ry^T = Rx``, which stays accurate where z is not defined
    (y = ±90 degrees, gimbal lock: x absorbs the rotation).
    """
    r = np.asarray(rotation, dtype=float)
    y = np.degrees(np.arctan2(r[0, 2], np.hypot(r[0, 0], r[0, 1])))
    z = np.degrees(np.arctan2(-r[0, 1], r[0, 0]))
    _, ry, rz = _axis_rotations((0.0, y, z))
    rx = r @ rz.T @ ry.T
    x = np.degrees(np.arctan2(rx[2, 1] - rx[1, 2], rx[1, 1] + rx[2, 2]))
    return np.array([x, y, z]) + 0.0  # no -0.0


def rotation_frame(origin, degrees) -> Frame:
    """The frame of a box rotated by PyGeM's angles (degrees about x, y, z) about ``origin`` (3,)."""
    return Frame(origin=np.asarray(origin, dtype=float), axes=rotation_matrix(degrees).T)


#: The frame of an axis-aligned lattice: local coordinates are world coordinates.
IDENTITY = Frame()


def rotated_box(degrees, *, points: np.ndarray | None = None, box=None) -> tuple[Frame, np.ndarray]:
    """The frame and local bounds of a box rotated by PyGeM's angles (degrees about
    x, y, z) about its origin, the corner [0][0][0]: ``box = (origin (3,), lengths
    (3,))`` given, or else the bounding box of ``points`` (n, 3) in the rotated axes.

    Returns (frame, bounds (2, 3) in local coordinates: [0, lengths]; for ``points``
    the extremes of ``frame.to_local(points)``, so every point is inside by the test
    :meth:`.Lattice.deform` makes, to the last bit). Without a rotation (all angles 0)
    the frame is :data:`IDENTITY` and the bounds are world coordinates, an
    axis-aligned lattice as before frames.
    """
    degrees = np.asarray(degrees, dtype=float).reshape(3)
    rotation = rotation_matrix(degrees)
    if box is None:
        if points is None:
            raise LatticeError("a rotated box needs the points it encloses or its origin and lengths")
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if np.all(degrees == 0.0):
            return IDENTITY, np.array([points.min(axis=0), points.max(axis=0)])
        frame = Frame(origin=rotation @ (points @ rotation).min(axis=0), axes=rotation.T)
        local = frame.to_local(points)
        return frame, np.array([local.min(axis=0), local.max(axis=0)])
    origin, lengths = (np.asarray(v, dtype=float).reshape(3) for v in box)
    if not np.all(np.isfinite(origin)) or not np.all(np.isfinite(lengths)):
        raise LatticeError("the box's origin and lengths must be finite")
    if not np.all(lengths > 0):
        raise LatticeError(f"the box's lengths must be positive, got {', '.join(f'{v:g}' for v in lengths)}")
    if np.all(degrees == 0.0):
        return IDENTITY, np.array([origin, origin + lengths])
    return Frame(origin=origin, axes=rotation.T), np.array([np.zeros(3), lengths])
