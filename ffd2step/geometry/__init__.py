"""The mathematics, pure numpy: ragged polygons, the lattice and its box frame, B-spline
and Bézier bases and images, the knot planes.

Layer ``geometry``: its modules may import the base modules (errors, tolerances,
options, sizes, facts) and ``geometry``.
"""
