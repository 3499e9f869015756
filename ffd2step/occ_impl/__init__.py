"""Everything that talks to Open CASCADE (through OCP) lives in this subpackage;
the rest of ffd2step speaks Python and numpy.

Layer ``occ_impl``: may import base, ``geometry``, ``io``, ``mesh``, ``core``, ``cad`` and OCP (the
only layer that may).
"""

from .brep import BuiltShape, build, wireframe
from .inspection import FaceLocator, ShapeFacts, area_volume, face_uv_areas, faces_of, facts, is_valid
from .step import Schema, Unit, product_names, read_step, write_step


def to_build123d(shape):
    """Wrap a TopoDS shape as the matching build123d object (Solid, Shell or Compound)."""
    import build123d

    return build123d.Shape.cast(shape) if hasattr(build123d.Shape, "cast") else build123d.Compound(shape)


def to_cadquery(shape):
    """Wrap a TopoDS shape as the matching cadquery object (Solid, Shell or Compound)."""
    import cadquery

    return cadquery.Shape.cast(shape)


__all__ = [
    "BuiltShape",
    "build",
    "wireframe",
    "FaceLocator",
    "ShapeFacts",
    "area_volume",
    "face_uv_areas",
    "faces_of",
    "facts",
    "is_valid",
    "Schema",
    "Unit",
    "product_names",
    "read_step",
    "write_step",
    "to_build123d",
    "to_cadquery",
]
