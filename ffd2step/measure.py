"""Exact area and volume of the deformed mesh, from the lattice directly (no B-rep).

Inside one knot box the lattice R is a polynomial of degree K = Σ k, so on a flat
triangle ``x(s, t) = A + s (B - A) + t (C - A)`` the volume integrand of the
divergence theorem, ``R · (R_s × R_t) / 3``, is a polynomial of degree 3K - 2 in
(s, t): a collapsed (Duffy) Gauss-Legendre rule of ``n >= (3K - 2 + 2) / 2`` points
per direction integrates it exactly. The triangles are the fan triangles of the
sub-polygons cut by every knot plane (the paper's Sect. 3.2), each inside one box.
The area integrand ``|R_s × R_t|`` is smooth inside a box, and the same rule with a
few more points gets it to rounding.

Why not Open CASCADE: it measures the B-rep, which this must check; and its default
integration (``BRepGProp.VolumeProperties``, which FreeCAD's ``Volume`` and CadQuery's
and build123d's ``volume`` use) splits at no knot, so it is exact only on faces and
edges built to be polynomial pieces for it (``docs/design.md``, "Open CASCADE facts");
the adaptive variant is exact on any face but some 20 ms per face.
"""

from __future__ import annotations

import numpy as np

from . import polygons as pg
from .box import clamp_to_box, local_snap
from .cutting import cut
from .lattice import Lattice
from .mesh import PolygonMesh

#: Points evaluated per chunk.
_CHUNK = 200_000


def triangle_rule(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Collapsed Gauss-Legendre rule on the unit triangle {s, t >= 0, s + t <= 1}:
    exact for polynomials of total degree <= 2n - 2. Returns (st (n*n, 2), weights (n*n,))."""
    x, w = np.polynomial.legendre.leggauss(n)
    x, w = 0.5 * (x + 1.0), 0.5 * w
    a, b = np.meshgrid(x, x, indexing="ij")
    wa, wb = np.meshgrid(w, w, indexing="ij")
    s = a.ravel()
    t = (b * (1.0 - a)).ravel()
    return np.stack([s, t], axis=1), (wa * wb * (1.0 - a)).ravel()


def area_volume(mesh: PolygonMesh, lattice: Lattice, extra_points: int = 4) -> tuple[float, float]:
    """Exact (area, volume) of the image of a cleaned mesh under the lattice.

    The volume is meaningful for closed meshes (outward normals give it positive).
    ``extra_points`` per direction beyond what the volume needs refine the area.
    """
    snap = local_snap(mesh, lattice)
    vertices = clamp_to_box(mesh, lattice)
    cm = cut(vertices, mesh.indices, mesh.offsets, lattice, snap)
    tri, poly = pg.fan_triangles(cm.indices, cm.offsets)
    box = cm.box[poly]
    k = int(sum(lattice.degree))
    st, w = triangle_rule((3 * k - 2 + 2 + 1) // 2 + extra_points)
    a = cm.vertices[tri[:, 0]]
    e1 = cm.vertices[tri[:, 1]] - a
    e2 = cm.vertices[tri[:, 2]] - a
    area = volume = 0.0
    per = max(1, _CHUNK // len(w))
    for lo in range(0, len(tri), per):
        sl = slice(lo, lo + per)
        pts = a[sl, None, :] + st[None, :, :1] * e1[sl, None, :] + st[None, :, 1:] * e2[sl, None, :]
        spans = np.broadcast_to(box[sl, None, :], pts.shape).reshape(-1, 3)
        flat = pts.reshape(-1, 3)
        r = lattice.evaluate(flat, spans)
        jac = lattice.jacobian(flat, spans)
        rs = np.einsum("nij,nj->ni", jac, np.repeat(e1[sl], len(w), axis=0))
        rt = np.einsum("nij,nj->ni", jac, np.repeat(e2[sl], len(w), axis=0))
        cr = np.cross(rs, rt)
        ww = np.tile(w, len(tri[sl]))
        volume += float(np.dot(ww, np.einsum("ni,ni->n", r, cr))) / 3.0
        area += float(np.dot(ww, np.linalg.norm(cr, axis=1)))
    return area, volume
