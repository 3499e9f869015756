"""From the polygons as read to a clean :class:`.polygon_mesh.PolygonMesh`: cleaning,
T-junctions, shells and solids.

Layer ``mesh``: its modules may import base, ``geometry``, ``io`` and ``mesh``.
"""
