"""ffd2step: exact B-spline free-form deformation of polygon meshes, written as STEP B-reps."""

__version__ = "0.1.0"

from .app.api import CheckReport, Conversion, check_shape, convert, default_lattice, verify_file
from .app.preview import write_preview
from .errors import Ffd2stepError, GeometryError, InputError, LatticeError, OccError, VerificationError
from .geometry.lattice import Lattice, identity_lattice
from .mesh.clean import load
from .mesh.polygon_mesh import PolygonMesh
from .settings import Settings

__all__ = [
    "CheckReport",
    "Conversion",
    "check_shape",
    "convert",
    "default_lattice",
    "verify_file",
    "Ffd2stepError",
    "GeometryError",
    "InputError",
    "LatticeError",
    "OccError",
    "VerificationError",
    "Lattice",
    "identity_lattice",
    "PolygonMesh",
    "Settings",
    "load",
    "write_preview",
]
