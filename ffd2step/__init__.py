"""ffd2step: exact B-spline free-form deformation of polygon meshes, written as STEP B-reps.

The public API is re-exported here and imported when first used (PEP 562), so that
``import ffd2step`` (and the command line's ``--help``) loads neither numpy nor Open
CASCADE until a name that needs them is asked for.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

__version__ = "0.1.0"

#: Each public name and the module that defines it.
_WHERE = {
    "CheckReport": ".app.api",
    "Conversion": ".app.api",
    "check_shape": ".app.api",
    "convert": ".app.api",
    "default_lattice": ".app.api",
    "verify_file": ".app.api",
    "write_preview": ".app.preview",
    "PartConversion": ".app.cad_conversion",
    "convert_part": ".app.cad_conversion",
    "DegreeError": ".errors",
    "KnotPlaneError": ".errors",
    "Ffd2stepError": ".errors",
    "GeometryError": ".errors",
    "InputError": ".errors",
    "LatticeError": ".errors",
    "OccError": ".errors",
    "VerificationError": ".errors",
    "Lattice": ".geometry.lattice",
    "identity_lattice": ".geometry.lattice",
    "load": ".mesh.clean",
    "PolygonMesh": ".mesh.polygon_mesh",
    "Settings": ".settings",
}

__all__ = list(_WHERE)


def __getattr__(name: str):
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(where, __name__), name)
    globals()[name] = value  # once: later lookups do not come here
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_WHERE])


if TYPE_CHECKING:  # what the names are, for type checkers and editors (``X as X``: re-exported)
    from .app.api import CheckReport as CheckReport
    from .app.api import Conversion as Conversion
    from .app.api import check_shape as check_shape
    from .app.api import convert as convert
    from .app.api import default_lattice as default_lattice
    from .app.api import verify_file as verify_file
    from .app.cad_conversion import PartConversion as PartConversion
    from .app.cad_conversion import convert_part as convert_part
    from .app.preview import write_preview as write_preview
    from .errors import DegreeError as DegreeError
    from .errors import Ffd2stepError as Ffd2stepError
    from .errors import GeometryError as GeometryError
    from .errors import InputError as InputError
    from .errors import KnotPlaneError as KnotPlaneError
    from .errors import LatticeError as LatticeError
    from .errors import OccError as OccError
    from .errors import VerificationError as VerificationError
    from .geometry.lattice import Lattice as Lattice
    from .geometry.lattice import identity_lattice as identity_lattice
    from .mesh.clean import load as load
    from .mesh.polygon_mesh import PolygonMesh as PolygonMesh
    from .settings import Settings as Settings
