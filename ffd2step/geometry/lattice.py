"""The trivariate B-spline lattice (paper Sect. 3.1, Eq. 1 and 2).

A :class:`Lattice` is a B-spline volume ``R(u, v, w)`` with per-axis degree and
control-point count and clamped knot vectors in its local (parameter) coordinates,
and a :class:`~ffd2step.geometry.box_frame.Frame` relating those to world coordinates (by default
the identity: local coordinates are world coordinates, an axis-aligned box). The
control points are world points, so :meth:`Lattice.evaluate` maps local coordinates
to world points and :meth:`Lattice.deform` world points to world points. The
identity construction (:func:`identity_lattice`) puts the control points at the
world images of the Greville abscissae of uniform clamped knots, so ``R(u) =
to_world(u)``: ``deform(x) = x`` and, with the identity frame, the Jacobian is the
identity (paper Sect. 3.1.3, Eq. 2).

Inside one knot box the volume is a polynomial (a Bézier volume). Evaluating with
a fixed box (``spans=``) evaluates that polynomial anywhere, inside or outside the
box: the paper's "generalized de Boor-Cox" (Sect. 3.4.2).

Far from the origin (a part in an assembly's coordinates) the polynomials are
those of the control points minus :attr:`Lattice.centre`, a world point of the net
(:mod:`.placement`), which is added back once: a value is then off by the rounding
of its own coordinates, not by that of every monomial term; ``relative=True``
returns the value minus the centre, for the solves and sums that run about it;
``about=`` takes points as offsets from a local point (:attr:`Lattice.local_centre`),
so that points a caller makes (a parallelogram's samples) are rounded to the part's
size, not to its distance; :meth:`Lattice.centred` is the same volume with its
local coordinates taken from that point (docs/design.md, "Placement").

A lattice's arrays are read-only copies, so the cached polynomials cannot go stale:
a deformed lattice is a new :class:`Lattice`.

Owns: :class:`Lattice`, the B-spline volume, and its evaluation. Layer ``geometry``: may
import the base modules (errors, tolerances, settings, sizes, facts) and ``geometry``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import LatticeError
from ..settings import DEFAULTS
from . import bspline_basis as spline
from . import placement
from .box_frame import IDENTITY, Frame
from .bspline_basis import clamped_uniform_knots, greville

#: Points evaluated per chunk, bounding temporary memory (~300 bytes per point at 2x2x2).
_CHUNK = 262144


@dataclass(frozen=True)
class Lattice:
    """A B-spline volume.

    Attributes
    ----------
    degree : (3,) int
        Degrees (ku, kv, kw), at least 1.
    knots : tuple of three (n_a + k_a + 1,) float
        Clamped, non-decreasing knot vectors in local coordinates; an interior knot
        repeats at most k_a times. Read-only copies of the arrays given.
    control_points : (nu, nv, nw, 3) float
        Control points in world coordinates, index order [i][j][k]. A read-only copy.
    frame : Frame, keyword only
        Local coordinates to world coordinates; by default the identity.

    Raises :class:`LatticeError` naming the first fault (:func:`validate`).
    """

    degree: tuple[int, int, int]
    knots: tuple[np.ndarray, np.ndarray, np.ndarray]
    control_points: np.ndarray
    frame: Frame = field(default=IDENTITY, kw_only=True)

    def __post_init__(self) -> None:
        if not isinstance(self.frame, Frame):
            raise LatticeError(f"a lattice's frame must be a Frame, got {type(self.frame).__name__}")
        try:
            knots = tuple(np.asarray(t, dtype=float) for t in self.knots)
            cp = np.asarray(self.control_points, dtype=float)
        except (TypeError, ValueError):
            raise LatticeError("knots and control points must hold numbers only") from None
        validate(self.degree, knots, cp)
        self._store(self.degree, knots, cp)

    def _store(self, degree, knots, cp) -> None:
        object.__setattr__(self, "degree", tuple(int(k) for k in degree))
        object.__setattr__(self, "knots", tuple(_read_only(t) for t in knots))
        object.__setattr__(self, "control_points", _read_only(cp))

    @classmethod
    def _unchecked(cls, degree, knots, control_points, frame: Frame = IDENTITY, centre=None) -> Lattice:
        """A volume built internally (derivatives: degree 0 allowed), without the user
        checks; ``centre`` (3,) given, it replaces :attr:`centre` (vectors: 0)."""
        lat = object.__new__(cls)
        object.__setattr__(lat, "frame", frame)
        lat._store(degree, knots, control_points)
        if centre is not None:
            lat.__dict__["centre"] = np.asarray(centre, dtype=float)
        return lat

    @property
    def counts(self) -> tuple[int, int, int]:
        """Control-point counts (nu, nv, nw)."""
        return tuple(int(n) for n in self.control_points.shape[:3])  # type: ignore[return-value]

    @property
    def box(self) -> np.ndarray:
        """(2, 3) float: the parameter domain, ``[U[k], U[n]]`` per axis."""
        return np.array([[t[k], t[len(t) - k - 1]] for t, k in zip(self.knots, self.degree)]).T

    @cached_property
    def centre(self) -> np.ndarray:
        """(3,) float: the world point the box polynomials are taken about, a point of
        the control net (:func:`.placement.centre`; 0 for a net spanning the origin)."""
        return placement.centre(self.control_points)

    @cached_property
    def local_centre(self) -> np.ndarray:
        """(3,) float: a point of the box in local coordinates (:func:`.placement.centre`;
        0 for a box spanning the local origin)."""
        return placement.centre(self.box)

    def centred(self) -> Lattice:
        """The same volume with local coordinates measured from :attr:`local_centre`:
        its knots minus it and its frame's origin at its world point (the control
        points unchanged). Far from the origin, points made in these coordinates (the
        exact measure's clipped pieces and their Gauss points) are rounded relative to
        the part's size, not to its distance; a lattice whose local centre is 0 is itself."""
        c = self.local_centre
        if not np.any(c):
            return self
        knots = tuple(t - c[a] for a, t in enumerate(self.knots))
        frame = Frame(origin=self.frame.to_world(c), axes=self.frame.axes)
        return Lattice(self.degree, knots, self.control_points, frame=frame)  # type: ignore[arg-type]

    def breakpoints(self, axis: int) -> np.ndarray:
        """(m,) float: the distinct knot values of one axis inside the domain, ends included."""
        t, k = self.knots[axis], self.degree[axis]
        return np.unique(t[k : len(t) - k])

    def span_of_interval(self, axis: int) -> np.ndarray:
        """(m-1,) int: the knot-span index i (t[i] < t[i+1]) of each interval between breakpoints."""
        t, k = self.knots[axis], self.degree[axis]
        idx = np.nonzero(t[1:] > t[:-1])[0]
        return idx[(idx >= k) & (idx < len(t) - k - 1)]

    def find_spans(self, points: np.ndarray, about: np.ndarray | None = None) -> np.ndarray:
        """The knot box containing each point (the last box is closed).

        points : (n, 3) float, or offsets from the local point ``about`` (3,)  ->  (n, 3) int span indices
        """
        points = np.asarray(points, dtype=float)
        out = np.empty(points.shape, dtype=np.int64)
        for a in range(3):
            t = self.knots[a] if about is None else self.knots[a] - about[a]
            out[:, a] = spline.find_spans(t, self.degree[a], points[:, a])
        return out

    def evaluate(
        self,
        points: np.ndarray,
        spans: np.ndarray | None = None,
        *,
        about: np.ndarray | None = None,
        relative: bool = False,
    ) -> np.ndarray:
        """Evaluate R at many points.

        points : (n, 3) float
        spans : (n, 3) or (3,) int, optional
            Evaluate the polynomial of these knot boxes (generalized de Boor-Cox,
            paper Sect. 3.4.2); by default the box containing each point.
        about : (3,) float, optional
            A local point (:attr:`local_centre`): ``points`` are offsets from it, R is
            taken at ``about + points`` without forming that sum.
        relative : return ``R - centre`` (:attr:`centre`), not R.
        Returns (n, 3) float.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if spans is None:
            spans = self.find_spans(points, about)
        spans = np.broadcast_to(np.asarray(spans, dtype=np.int64), points.shape)
        out = np.empty_like(points)
        for lo in range(0, len(points), _CHUNK):
            sl = slice(lo, lo + _CHUNK)
            out[sl] = self._evaluate_chunk(points[sl], spans[sl], about)
        return out if relative else placement.shift(out, self.centre)

    def deform(self, points: np.ndarray) -> np.ndarray:
        """World points to world points: ``R(to_local(x))`` for points inside the
        lattice's box (ends included) and ``x`` itself outside it, PyGeM's rule.

        points : (n, 3) float  ->  (n, 3) float
        """
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        local = self.frame.to_local(points)
        box = self.box
        inside = np.all((local >= box[0]) & (local <= box[1]), axis=1)
        out = points.copy()
        out[inside] = self.evaluate(local[inside])
        return out

    def _evaluate_chunk(self, points: np.ndarray, spans: np.ndarray, about: np.ndarray | None) -> np.ndarray:
        """Points sorted by knot box; per box, the box's polynomial in local monomial
        form (:meth:`_box_monomials`, about :attr:`centre`) times the points'
        monomials: one matrix product per box present, none per point."""
        _, nv_, nw_ = self.counts
        key = (spans[:, 0] * nv_ + spans[:, 1]) * nw_ + spans[:, 2]
        presorted = bool(np.all(key[1:] >= key[:-1]))
        if presorted:  # e.g. surface samples, grouped by knot box already
            ks, sp, pts = key, spans, points
        else:
            small = np.int16 if key.max() < 2**15 else np.int64
            order = np.argsort(key.astype(small), kind="stable")  # radix sort for small ints
            ks, sp, pts = key[order], spans[order], points[order]
        mono = self._monomials(pts, sp, about)
        starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1], True]).tolist()
        out = np.empty((3, len(points)))
        for lo, hi in zip(starts[:-1], starts[1:]):
            np.matmul(self._box_monomials(tuple(sp[lo].tolist())), mono[:, lo:hi], out=out[:, lo:hi])
        if presorted:
            return out.T.copy()
        res = np.empty((len(points), 3))
        res[order] = out.T
        return res

    def _monomials(self, points: np.ndarray, spans: np.ndarray, about: np.ndarray | None = None) -> np.ndarray:
        """((ku+1)(kv+1)(kw+1), n) products X^a Y^b Z^c of local box coordinates
        X = (x - t_s) / (t_{s+1} - t_s), built from contiguous 1-D products; with
        ``about``, points are offsets from it and so is t_s."""
        powers = []
        for a in range(3):
            t, k = self.knots[a], self.degree[a]
            s = spans[:, a]
            start = t[s] if about is None else t[s] - about[a]
            x = (points[:, a] - start) / (t[s + 1] - t[s])
            p = [np.ones_like(x)]
            for _ in range(k):
                p.append(p[-1] * x)
            powers.append(p)
        pu, pv, pw = powers
        out = np.empty((len(pu) * len(pv) * len(pw), len(points)))
        row = 0
        for xa in pu:
            for yb in pv:
                xy = xa * yb
                for zc in pw:
                    np.multiply(xy, zc, out=out[row])
                    row += 1
        return out

    @cached_property
    def _span_polynomials(self) -> list[dict[int, np.ndarray]]:
        """Per axis and span s: C (k+1, k+1) with N_{s-k+r}(x) = sum_m C[r, m] X^m.

        The Cox-de Boor recursion carried out on polynomial coefficients in the local
        coordinate X (exact up to rounding; a loop over spans and degrees only).
        """
        out = []
        for a in range(3):
            t, k = self.knots[a], self.degree[a]
            polys = {}
            for s in self.span_of_interval(a).tolist():
                h = t[s + 1] - t[s]
                # N[r] for r = 0..j holds basis function s-j+r of degree j, as coefficients in X
                basis = [np.array([1.0])]
                for j in range(1, k + 1):
                    nxt = []
                    for r in range(j + 1):
                        i = s - j + r  # basis function index
                        acc = np.zeros(j + 1)
                        if r > 0:  # (x - t_i) / (t_{i+j} - t_i) * N_{i, j-1}
                            left = basis[r - 1]
                            c0, c1 = (t[s] - t[i]) / (t[i + j] - t[i]), h / (t[i + j] - t[i])
                            acc[: len(left)] += c0 * left
                            acc[1 : len(left) + 1] += c1 * left
                        if r < j:  # (t_{i+j+1} - x) / (t_{i+j+1} - t_{i+1}) * N_{i+1, j-1}
                            right = basis[r]
                            d = t[i + j + 1] - t[i + 1]
                            c0, c1 = (t[i + j + 1] - t[s]) / d, -h / d
                            acc[: len(right)] += c0 * right
                            acc[1 : len(right) + 1] += c1 * right
                        nxt.append(acc)
                    basis = nxt
                polys[s] = np.array([np.pad(b, (0, k + 1 - len(b))) for b in basis])
            out.append(polys)
        return out

    def _box_monomials(self, span: tuple[int, int, int]) -> np.ndarray:
        """(3, (ku+1)(kv+1)(kw+1)): the box's polynomial minus :attr:`centre` in local
        monomials, cached."""
        cache = self.__dict__.setdefault("_box_cache", {})
        m = cache.get(span)
        if m is None:
            cu, cv, cw = (self._span_polynomials[a][span[a]] for a in range(3))
            net = placement.shift(self._local_net(span), -self.centre)
            m = np.einsum("ra,sb,tc,rstx->xabc", cu, cv, cw, net, optimize=True).reshape(3, -1)
            cache[span] = m
        return m

    def _local_net(self, span) -> np.ndarray:
        """(ku+1, kv+1, kw+1, 3) float: the control points acting on one knot box."""
        (i, j, k), (ku, kv, kw) = span, self.degree
        return self.control_points[i - ku : i + 1, j - kv : j + 1, k - kw : k + 1]

    def derivative(self, axis: int) -> Lattice:
        """The partial derivative dR/d(axis) as a B-spline volume of one degree less."""
        k = self.degree[axis]
        if k == 0:
            raise LatticeError("cannot differentiate a degree-0 axis")
        q, t = spline.derivative(self.control_points, self.knots[axis], k, axis)
        degree = list(self.degree)
        degree[axis] = k - 1
        knots = list(self.knots)
        knots[axis] = t
        # degree 0 is allowed here, and an interior knot may now repeat more than the degree;
        # its values are vectors (differences of control points), taken about 0
        return Lattice._unchecked(tuple(degree), tuple(knots), q, self.frame, centre=np.zeros(3))

    @cached_property
    def _derivatives(self) -> tuple[Lattice, Lattice, Lattice]:
        return tuple(self.derivative(a) for a in range(3))  # type: ignore[return-value]

    def jacobian(self, points: np.ndarray, spans: np.ndarray | None = None) -> np.ndarray:
        """dR/dx at points, the polynomial of ``spans`` as in :meth:`evaluate`:
        (n, 3) float -> (n, 3, 3) float, ``J[n, :, a] = dR/dx_a``."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if spans is None:
            spans = self.find_spans(points)
        spans = np.broadcast_to(np.asarray(spans, dtype=np.int64), points.shape)
        cols = []
        for a, d in enumerate(self._derivatives):
            s = np.array(spans, dtype=np.int64, copy=True)
            s[..., a] -= 1  # the derivative's knot vector lost its first knot
            cols.append(d.evaluate(points, s))
        return np.stack(cols, axis=-1)

    def jacobian_determinant(self, points: np.ndarray, spans: np.ndarray | None = None) -> np.ndarray:
        """det(dR/dx) at points: (n, 3) float -> (n,) float."""
        return np.linalg.det(self.jacobian(points, spans))


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only, C-contiguous float copy."""
    out = np.array(a, dtype=float, order="C", copy=True)
    out.setflags(write=False)
    return out


def identity_lattice(
    bounds: np.ndarray,
    degree: tuple[int, int, int] = DEFAULTS.degree,
    counts: tuple[int, int, int] = DEFAULTS.points,
    margin: float = DEFAULTS.margin,
    frame: Frame | None = None,
) -> Lattice:
    """The end-interpolating identity lattice over a box (paper Sect. 3.1.3), its
    control points at the Greville abscissae.

    bounds : (2, 3) float
        Box corners [min, max] in the frame's local coordinates. An axis of zero
        extent gets a small one so the knot vector is valid (a flat mesh).
    margin : float
        Enlarge the box by this fraction of each axis' extent on every side.
    frame : Frame, optional
        The lattice's frame (default: the identity). The control points are the
        world images of the Greville grid, so ``deform(x) == x`` for every x.

    Raises :class:`.errors.SizeError` before allocating a lattice that would not fit
    in the memory available (:func:`.sizes.check_lattice`).
    """
    degree = tuple(int(k) for k in degree)
    counts = tuple(int(n) for n in counts)
    for k, n in zip(degree, counts):
        if k < 1:
            raise LatticeError(f"degree must be at least 1, got {k}")
        if n <= k:
            raise LatticeError(f"control-point count {n} must exceed the degree {k}")
    if margin < 0:
        raise LatticeError(f"margin must not be negative, got {margin}")
    from ..sizes import check_lattice

    check_lattice(counts)  # before any array of its size is made
    bounds = np.asarray(bounds, dtype=float).reshape(2, 3)
    if not np.all(np.isfinite(bounds)):
        raise LatticeError("the box has non-finite coordinates")
    lo, hi = bounds[0].copy(), bounds[1].copy()
    extent = hi - lo
    diag = float(np.linalg.norm(extent))
    flat = extent <= 1e-9 * max(diag, 1.0)
    pad = np.where(flat, 0.5e-3 * max(diag, 1.0), margin * extent)
    lo, hi = lo - pad, hi + pad
    knots = tuple(clamped_uniform_knots(lo[a], hi[a], counts[a], degree[a]) for a in range(3))
    g = [greville(knots[a], degree[a]) for a in range(3)]
    frame = IDENTITY if frame is None else frame
    cp = frame.to_world(np.stack(np.meshgrid(*g, indexing="ij"), axis=-1))
    return Lattice(degree, knots, cp, frame=frame)  # type: ignore[arg-type]


def validate(degree, knots, control_points, min_degree: int = 1) -> None:
    """Raise :class:`LatticeError` naming the first fault of a lattice definition.

    User lattices (every :class:`Lattice`) need degree >= 1 and interior knots of
    multiplicity <= degree, so the volume is continuous and faces meet across knot
    planes. ``min_degree=0`` checks the rest only (volumes of degree 0 exist only as
    :meth:`Lattice.derivative`, which does not check).
    """
    if len(degree) != 3 or len(knots) != 3:
        raise LatticeError("a lattice needs three degrees and three knot vectors")
    cp = np.asarray(control_points)
    if cp.ndim != 4 or cp.shape[3] != 3:
        raise LatticeError(f"control points must have shape (nu, nv, nw, 3), got {cp.shape}")
    if not np.all(np.isfinite(cp)):
        raise LatticeError("control points contain NaN or infinite values")
    for a, name in enumerate("uvw"):
        k, t, n = int(degree[a]), np.asarray(knots[a]), cp.shape[a]
        if k < min_degree:
            raise LatticeError(f"degree {name} must be at least {min_degree}, got {k}")
        if n <= k:
            raise LatticeError(f"{name}: {n} control points must exceed the degree {k}")
        if t.ndim != 1 or len(t) != n + k + 1:
            raise LatticeError(f"knots {name}: expected {n + k + 1} values for {n} points of degree {k}, got {t.size}")
        if not np.all(np.isfinite(t)):
            raise LatticeError(f"knots {name} contain NaN or infinite values")
        if np.any(np.diff(t) < 0):
            i = int(np.nonzero(np.diff(t) < 0)[0][0])
            raise LatticeError(f"knots {name} decrease at index {i + 1}: {t[i]} > {t[i + 1]}")
        if np.any(t[: k + 1] != t[0]) or np.any(t[-k - 1 :] != t[-1]):
            raise LatticeError(f"knots {name} are not clamped ({k + 1} equal values at each end)")
        if not t[-1] > t[0]:
            raise LatticeError(f"knots {name} span an empty interval")
        inner = t[k + 1 : -k - 1]
        if inner.size and min_degree > 0:
            _, mult = np.unique(inner, return_counts=True)
            if mult.max() > k:
                raise LatticeError(f"knots {name}: an interior knot repeats more than degree {k} times")
