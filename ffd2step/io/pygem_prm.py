"""PyGeM's FFD parameter files (``.prm``) read as lattices and lattices written as them.

PyGeM (github.com/mathLab/PyGeM, ``pygem/ffd.py`` class ``FFD`` and
``pygem/utils.py`` ``angles2matrix``, version 2.0.0) describes a free-form
deformation by an INI file (read with ``configparser.RawConfigParser``, as here):

- ``[Box info]``: ``n control points x|y|z`` (whole numbers), ``box length x|y|z``,
  ``box origin x|y|z`` and ``rotation angle x|y|z`` (degrees);
- ``[Parameters weights]``: ``parameter x|y|z``, one line ``I J K VALUE`` per control
  point (missing ones are 0): the displacement ``mu`` of control point [I][J][K] along
  the box's own axis, as a fraction of that axis' box length.

What PyGeM does with them (``FFD.__call__``, ``psi``, ``T``, ``rotation_matrix``,
``position_vertices``, ``control_points``):

- the rotation is ``angles2matrix(rz, ry, rx) = Rx @ Ry @ Rz`` (``reduce(np.dot,
  [Rz, Ry, Rx][::-1])``), each counter-clockwise by the right-hand rule, applied to
  column vectors about the box origin: the box's axis ``a`` is ``R[:, a] * L[a]``
  (``position_vertices = origin + vstack([0, (R @ diag(L)).T])``);
- a point ``x`` maps to the unit cube by ``s = (R diag(L))^-1 (x - origin)``
  (``psi``, a least-squares fit of the box's corners); points with ``s`` outside
  ``[0, 1]^3`` are left where they are; inside, ``s + sum_ijk B_i(s_x) B_j(s_y)
  B_k(s_z) mu_ijk`` with the Bernstein polynomials of degree ``n - 1`` (``T``) maps
  back by ``origin + R diag(L) (.)`` (``inverse_psi``).

As the Bernstein polynomials reproduce linear functions, ``s = sum B_ijk (i, j,
k) / (n - 1)``, so this is exactly the Bézier volume (a B-spline lattice of degree
``n - 1`` on ``n`` points per axis, clamped, no interior knots) over the box
``[0, L]`` in local coordinates of the frame ``(origin, R^T)``, with world control
points ``origin + R (L * ((i, j, k) / (n - 1) + mu_ijk))`` (PyGeM's own
``FFD.control_points``), and :meth:`Lattice.deform` gives PyGeM's result.

A box without rotation (all angles 0, ``R`` the identity exactly) becomes an
axis-aligned lattice: the identity frame, knots ``origin + [0, L]`` in world
coordinates, the same volume. An axis of one control point (degree 0, a constant
displacement) is raised to degree 1 (two points with that displacement), exactly.

Owns: PyGeM ``.prm`` files read as and written from lattices. Layer ``io``: may import
base, ``geometry`` and ``io``.
"""

from __future__ import annotations

import configparser
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import tolerances as tol
from ..errors import LatticeError
from ..geometry.box_frame import rotation_frame, rotation_matrix
from ..geometry.lattice import Lattice

BOX = "Box info"
WEIGHTS = "Parameters weights"
AXES = "xyz"


@dataclass(frozen=True, kw_only=True, eq=False)
class PygemFfd:
    """The contents of a PyGeM FFD parameter file.

    counts : (3,) int
        Control points per axis, at least 1.
    lengths : (3,) float
        Box lengths along the box's own axes, positive.
    origin : (3,) float
        The box's corner [0][0][0] in world coordinates, its centre of rotation.
    angles : (3,) float
        Rotation angles in degrees about x, y, z (PyGeM's ``Rx @ Ry @ Rz``).
    displacements : (nx, ny, nz, 3) float
        ``mu``: each control point's displacement along the box's axes as fractions
        of the box lengths.
    """

    counts: tuple[int, int, int]
    lengths: np.ndarray
    origin: np.ndarray
    angles: np.ndarray
    displacements: np.ndarray

    def lattice(self) -> Lattice:
        """The Bézier lattice PyGeM's FFD is (module docstring): ``deform`` gives PyGeM's result."""
        mu = np.asarray(self.displacements, dtype=float)
        for a in range(3):
            if self.counts[a] == 1:  # degree 0: the same displacement at both ends of degree 1
                mu = np.repeat(mu, 2, axis=a)
        counts = mu.shape[:3]
        grid = [np.arange(n) / (n - 1) for n in counts]
        unit = np.stack(np.meshgrid(*grid, indexing="ij"), axis=-1) + mu
        local = unit * self.lengths
        degree = tuple(int(n) - 1 for n in counts)
        if np.all(self.angles == 0.0):  # R is the identity exactly: an axis-aligned lattice
            knots = tuple(self.origin[a] + np.repeat([0.0, self.lengths[a]], counts[a]) for a in range(3))
            return Lattice(degree, knots, self.origin + local)  # type: ignore[arg-type]
        frame = rotation_frame(self.origin, self.angles)
        knots = tuple(np.repeat([0.0, self.lengths[a]], counts[a]) for a in range(3))
        return Lattice(degree, knots, frame.to_world(local), frame=frame)  # type: ignore[arg-type]

    @classmethod
    def from_lattice(cls, lattice: Lattice) -> PygemFfd:
        """The parameters of a Bézier lattice (degree = control points - 1 on every
        axis, so no interior knots) with an orthonormal right-handed frame; a one-line
        :class:`LatticeError` saying why for any other."""
        for a, name in enumerate("uvw"):
            k, n = lattice.degree[a], lattice.counts[a]
            if k != n - 1:
                raise LatticeError(
                    f"a PyGeM parameter file holds a Bézier lattice (degree = control points - 1 on every axis, "
                    f"no interior knots): axis {name} has degree {k} on {n} control points"
                )
        frame = lattice.frame
        if frame.is_identity:
            angles = np.zeros(3)
        else:
            try:
                angles = frame.rotation_angles()
            except LatticeError as exc:
                raise LatticeError(f"a PyGeM box can only be rotated: {exc}") from None
        box = lattice.box
        lengths = box[1] - box[0]
        origin = frame.to_world(box[0])
        rotation = rotation_matrix(angles)  # as PyGeM will rebuild it from the angles
        local = (lattice.control_points - origin) @ rotation
        grid = [np.arange(n) / (n - 1) for n in lattice.counts]
        mu = local / lengths - np.stack(np.meshgrid(*grid, indexing="ij"), axis=-1)
        mu[np.abs(mu) < tol.PRM_DISPLACEMENT_ZERO] = 0.0
        return cls(counts=lattice.counts, lengths=lengths, origin=origin, angles=angles, displacements=mu)

    def text(self) -> str:
        """The parameter file, laid out as PyGeM's ``FFD.write_parameters`` writes it."""
        lines = [
            "",
            f"[{BOX}]",
            "# The FFD box: control points per axis, its lengths along its own axes, the",
            "# origin (control point [0][0][0] and centre of rotation) and the rotation",
            "# angles in degrees about x, y and z (R = Rx Ry Rz). Written by ffd2step.",
        ]
        for key, values in (
            ("n control points", [int(n) for n in self.counts]),
            ("box length", self.lengths),
            ("box origin", self.origin),
            ("rotation angle", self.angles),
        ):
            lines += [f"{key} {c}: {_number(v)}" for c, v in zip(AXES, values)]
        lines += [
            "",
            "",
            f"[{WEIGHTS}]",
            "# | x index | y index | z index | displacement / box length, along the box's axis |",
        ]
        nx, ny, nz = self.counts
        index = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), axis=-1)
        index = index.reshape(-1, 3)
        for a, c in enumerate(AXES):
            mu = self.displacements[..., a].reshape(-1)
            rows = [f"{i}   {j}   {k}   {_number(v)}" for (i, j, k), v in zip(index.tolist(), mu.tolist())]
            lines.append(f"parameter {c}: " + ("\n" + " " * 13).join(rows))
        return "\n".join(lines) + "\n"


def _number(v) -> str:
    return str(v) if isinstance(v, int) else repr(float(v))


def parse_prm(text: str, where: str = "parameters") -> PygemFfd:
    """Parse a PyGeM FFD parameter file's text (as PyGeM's ``FFD.read_parameters``
    would, refusing what it would misread or fail on) with one-line errors."""
    config = configparser.RawConfigParser()
    try:
        config.read_string(text, source=where)
    except configparser.MissingSectionHeaderError as exc:
        raise LatticeError(
            f"{where}: not a PyGeM parameter file (line {exc.lineno} comes before any section header such as [{BOX}])"
        ) from None
    except configparser.Error as exc:
        raise LatticeError(f"{where}: not a PyGeM parameter file ({' '.join(str(exc).split())})") from None
    for section in (BOX, WEIGHTS):
        if not config.has_section(section):
            raise LatticeError(f"{where}: not a PyGeM parameter file (no [{section}] section)")

    def box_value(key: str) -> str:
        if not config.has_option(BOX, key):
            raise LatticeError(f"{where}: [{BOX}] is missing '{key}'")
        return config.get(BOX, key)

    def number(key: str) -> float:
        s = box_value(key)
        try:
            v = float(s)
        except ValueError:
            raise LatticeError(f"{where}: '{key}' must be a number, got {s!r}") from None
        if not np.isfinite(v):
            raise LatticeError(f"{where}: '{key}' must be finite, got {s!r}")
        return v

    counts = []
    for c in AXES:
        key = f"n control points {c}"
        s = box_value(key)
        try:
            n = int(s)
        except ValueError:
            raise LatticeError(f"{where}: '{key}' must be a whole number, got {s!r}") from None
        if n < 1:
            raise LatticeError(f"{where}: '{key}' must be at least 1, got {n}")
        counts.append(n)
    lengths = np.array([number(f"box length {c}") for c in AXES])
    for c, v in zip(AXES, lengths):
        if not v > 0:
            raise LatticeError(f"{where}: 'box length {c}' must be positive, got {box_value(f'box length {c}')!r}")
    origin = np.array([number(f"box origin {c}") for c in AXES])
    angles = np.array([number(f"rotation angle {c}") for c in AXES])

    mu = np.zeros((*counts, 3))
    for a, c in enumerate(AXES):
        key = f"parameter {c}"
        if not config.has_option(WEIGHTS, key):
            raise LatticeError(f"{where}: [{WEIGHTS}] is missing '{key}'")
        for n, line in enumerate(config.get(WEIGHTS, key).splitlines(), 1):
            fields = line.split()
            if not fields:
                continue
            bad = f"{where}: line {n} of '{key}'"
            if len(fields) != 4:
                raise LatticeError(f"{bad} must be 'I J K VALUE', got {line.strip()!r}")
            try:
                idx = tuple(int(f) for f in fields[:3])
            except ValueError:
                raise LatticeError(f"{bad}: the indices must be whole numbers, got {line.strip()!r}") from None
            if any(not 0 <= i < m for i, m in zip(idx, counts)):
                raise LatticeError(
                    f"{bad}: control point {idx} does not exist in a {counts[0]}x{counts[1]}x{counts[2]} box"
                )
            try:
                v = float(fields[3])
            except ValueError:
                raise LatticeError(f"{bad}: the displacement must be a number, got {fields[3]!r}") from None
            if not np.isfinite(v):
                raise LatticeError(f"{bad}: the displacement must be finite, got {fields[3]!r}")
            mu[idx + (a,)] = v  # a repeated line wins, as in PyGeM
    return PygemFfd(counts=tuple(counts), lengths=lengths, origin=origin, angles=angles, displacements=mu)  # type: ignore[arg-type]


def read_prm(path: str | os.PathLike) -> Lattice:
    """The lattice of a PyGeM FFD parameter file (:meth:`PygemFfd.lattice`)."""
    from .lattice_json import read_text

    path = Path(path)
    text = read_text(path, "PyGeM parameter file", "text")
    return parse_prm(text, str(path)).lattice()


def write_prm(lattice: Lattice, path: str | os.PathLike) -> None:
    """Write a Bézier lattice with an orthonormal frame as a PyGeM FFD parameter file,
    atomically; other lattices are refused (:meth:`PygemFfd.from_lattice`)."""
    from .atomic import atomic_write_text

    try:
        ffd = PygemFfd.from_lattice(lattice)
    except LatticeError as exc:
        raise LatticeError(f"{path}: cannot write this lattice as a PyGeM parameter file: {exc}") from None
    atomic_write_text(path, ffd.text())
