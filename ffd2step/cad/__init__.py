"""Exact free-form deformation of CAD parts, the mathematics (docs/design.md, "CAD parts").

Pure numpy: Bernstein polynomials and their products (:mod:`.bernstein`), Bézier
extraction of B-splines (:mod:`.extraction`), a knot box's polynomial composed with a
rational Bézier curve or surface (:mod:`.compose`). Open CASCADE's side (reading the
part, building the deformed B-rep) is ``ffd2step.occ_impl.cad``.

Layer ``cad``: may import base, ``geometry``, ``io``, ``mesh``, ``core`` and ``cad``
(numpy only, no Open CASCADE).
"""
