"""CAD parts (STEP, IGES, BREP) deformed exactly by a lattice: Open CASCADE's side
(docs/design.md, "CAD parts"; the mathematics is :mod:`ffd2step.cad`).

Each face's surface and each edge's 3-D curve is read as rational Bézier pieces
(B-splines by Bézier extraction, planes and the elementary surfaces and conics
from their definitions, :mod:`ffd2step.cad.conics`), composed with the knot box's
polynomial (:mod:`ffd2step.cad.compose`) and written back as a B-spline of the
pieces' breakpoints; each pcurve is kept, mapped exactly or fitted
(:mod:`ffd2step.cad.pcurves`); each vertex is mapped by the same polynomial. The
B-rep is rebuilt with ``BRep_Builder`` in the input's topology: the same vertices,
edges (tolerances, ranges and flags as the input's), wires, faces, shells and
solids, in the same order and orientations; nothing is sewn.

The checks (:func:`check_part`) start from the input: points sampled inside the
input's faces through its own surfaces, and on its edges through their own curves,
mapped by :meth:`Lattice.deform`, against the faces and the edges of the file read
back; validity, free edges and solids of the file.

Owns: :func:`read_part`, :func:`deform_part`, :func:`check_part`, :func:`write_part`,
:class:`CadResult`, :class:`CadCheck`. Layer ``occ_impl``: may import base, ``geometry``,
``io``, ``mesh``, ``core``, ``cad`` and OCP (the only layer that may).
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from OCP.Adaptor3d import Adaptor3d_CurveOnSurface
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepClass import BRepClass_FaceClassifier
from OCP.BRepLib import BRepLib_ValidateEdge
from OCP.BRepTools import BRepTools
from OCP.Geom import (
    Geom_BezierCurve,
    Geom_BezierSurface,
    Geom_BSplineCurve,
    Geom_BSplineSurface,
    Geom_Circle,
    Geom_ConicalSurface,
    Geom_CylindricalSurface,
    Geom_Ellipse,
    Geom_Line,
    Geom_OffsetSurface,
    Geom_Plane,
    Geom_RectangularTrimmedSurface,
    Geom_SphericalSurface,
    Geom_SurfaceOfLinearExtrusion,
    Geom_SurfaceOfRevolution,
    Geom_ToroidalSurface,
    Geom_TrimmedCurve,
)
from OCP.Geom2d import (
    Geom2d_BezierCurve,
    Geom2d_BSplineCurve,
    Geom2d_Circle,
    Geom2d_Ellipse,
    Geom2d_Line,
    Geom2d_TrimmedCurve,
)
from OCP.Geom2dAdaptor import Geom2dAdaptor_Curve
from OCP.GeomAdaptor import GeomAdaptor_Curve, GeomAdaptor_Surface
from OCP.gp import gp_Dir2d, gp_Pnt, gp_Pnt2d, gp_Vec
from OCP.IFSelect import IFSelect_RetDone
from OCP.IGESControl import IGESControl_Reader
from OCP.TColgp import TColgp_Array1OfPnt, TColgp_Array1OfPnt2d, TColgp_Array2OfPnt
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal, TColStd_Array2OfReal
from OCP.TopAbs import (
    TopAbs_COMPOUND,
    TopAbs_COMPSOLID,
    TopAbs_EDGE,
    TopAbs_FACE,
    TopAbs_FORWARD,
    TopAbs_IN,
    TopAbs_REVERSED,
    TopAbs_SHELL,
    TopAbs_SOLID,
    TopAbs_VERTEX,
    TopAbs_WIRE,
)
from OCP.TopExp import TopExp
from OCP.TopoDS import (
    TopoDS,
    TopoDS_Compound,
    TopoDS_CompSolid,
    TopoDS_Edge,
    TopoDS_Face,
    TopoDS_Iterator,
    TopoDS_Shape,
    TopoDS_Shell,
    TopoDS_Solid,
    TopoDS_Vertex,
    TopoDS_Wire,
)
from OCP.TopTools import TopTools_IndexedMapOfShape

from ..cad import conics
from ..cad.approximate import APPROX_FIT_SHARE, fit_curve, fit_surface
from ..cad.compose import (
    OCC_MAX_DEGREE,
    BoxMap,
    box_map,
    box_nets,
    compose_curves,
    compose_surfaces,
    curve_degree,
    forms_degrees,
    lipschitz_bound,
    patch_forms,
    surface_degrees,
)
from ..cad.conics import RationalCurve, RationalSurface
from ..cad.extraction import closed_ends, smooth_bspline
from ..cad.pcurves import fit, mobius_line
from ..cad.transpose import inner_breaks, transposed, transposed_uv, transposes
from ..errors import DegreeError, GeometryError, InputError, InternalError, KnotPlaneError
from ..geometry.lattice import Lattice
from ..io.step_damage import damage
from ..lines import Line, Setting
from ..settings import Unit
from ..tolerances import (
    CAD_POINT_REL,
    FIT_REL,
    GAP_FLOOR_REL,
    GAP_MARGIN,
    KNOT_BOX_REL,
    KNOT_REMOVAL_REL,
    PAD_REL,
    TOLERANCE_MARGIN,
    TOLERANCE_SAMPLES,
)
from .edge_cuts import EDGE_CUT_REL, UNCUT_GAP, cut_edges, knot_crossings
from .inspection import (
    EdgeLocator,
    FaceLocator,
    area_volume,
    bounding_box,
    curved_edges,
    faces_of,
    free_boundary_count,
    free_edge_count,
    is_valid,
    shape_map,
    subshapes,
    surface_kind,
    surface_kinds,
)
from .knot_split import Split
from .names import PartNames, named_step_reader, read_named_step
from .step import (
    FIRST_STEP_SHARE,
    StepProgress,
    _parsed,
    occ_messages,
    read_step_as,
    set_read_unit,
    set_static,
    write_step,
)
from .styles import Colours

#: Open CASCADE's surface classes (without ``Geom_``) in words, for messages.
KIND_WORDS = {
    "Plane": "plane",
    "CylindricalSurface": "cylinder",
    "ConicalSurface": "cone",
    "SphericalSurface": "sphere",
    "ToroidalSurface": "torus",
    "BSplineSurface": "B-spline surface",
    "BezierSurface": "Bézier surface",
    "SurfaceOfRevolution": "surface of revolution",
    "SurfaceOfLinearExtrusion": "extrusion",
    "OffsetSurface": "offset surface",
}

#: File suffixes read as each format.
FORMATS = {".step": "step", ".stp": "step", ".iges": "iges", ".igs": "iges", ".brep": "brep", ".brp": "brep"}


def read_part(path: str | os.PathLike, unit: Unit | str | None = None) -> TopoDS_Shape:
    """A STEP, IGES or BREP file's shape (by suffix): in ``unit`` (STEP and IGES
    scaled into it on transfer), or None for the unit a STEP file declares (IGES:
    millimetres); a BREP file has no unit, its numbers are taken as they are."""
    return read_named_part(path, unit)[0]


def read_named_part(
    path: str | os.PathLike, unit: Unit | str | None = None
) -> tuple[TopoDS_Shape, PartNames | None, Colours | None]:
    """:func:`read_part`'s shape, and a STEP file's product names and assemblies
    (:mod:`.names`) and colours (:mod:`.styles`); None for IGES and BREP, which name
    no products (their colours are not read)."""
    path = Path(path)
    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise InputError(f"{path}: not a CAD file by its suffix ({', '.join(sorted(FORMATS))})")
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, not a CAD file")
    if kind == "step":
        if path.is_file() and (why := damage(path)) is not None:  # Open CASCADE's reader may crash on it
            raise InputError(f"{path}: the STEP file is damaged: {why}; export it again")
        return read_named_step_file(path, unit)[:3]
    if kind == "iges":
        reader = IGESControl_Reader()
        with occ_messages() as log:
            status = reader.ReadFile(str(path))
        if status != IFSelect_RetDone:
            raise InputError(f"{path}: not a readable IGES file ({log.summary(status.name)})")
        set_static("xstep.cascade.unit", Unit(unit or Unit.MM).occ_name)
        with occ_messages():
            reader.TransferRoots()
        shape = reader.OneShape()
        if shape.IsNull():
            raise InputError(f"{path}: the IGES file holds no shape")
        return shape, None, None
    shape = TopoDS_Shape()
    with occ_messages() as log:
        ok = BRepTools.Read_s(shape, str(path), BRep_Builder())
    if not ok or shape.IsNull():
        raise InputError(f"{path}: not a readable BREP file ({log.summary('no shape')})")
    return shape, None, None


def read_named_step_file(
    path: str | os.PathLike, unit: Unit | str | None = None, progress: StepProgress | None = None
) -> tuple[TopoDS_Shape, PartNames, Colours, Unit]:
    """A STEP file's shape, product names and colours, and the unit it was read in
    (``unit``, or the one the file declares), not scanned for damage first;
    ``progress`` hears after the file is parsed and after its shapes are transferred."""
    reader = _parsed(path, named_step_reader())
    if progress is not None:
        progress(FIRST_STEP_SHARE)
    read_unit = set_read_unit(reader.ChangeReader(), path, unit)
    shape, names, colours = read_named_step(reader, path)
    if progress is not None:
        progress(1.0)
    return shape, names, colours, read_unit


# --- geometry as numpy -------------------------------------------------------------


def _xyz(p) -> np.ndarray:
    return np.array([p.X(), p.Y(), p.Z()])


def _xy(p) -> np.ndarray:
    return np.array([p.X(), p.Y()])


def _padded(lo: float, hi: float) -> tuple[float, float]:
    pad = PAD_REL * max(hi - lo, 1.0)
    return lo - pad, hi + pad


def _angles(lo: float, hi: float, limit: tuple[float, float] | None = None) -> tuple[float, float]:
    """An angle range for a face's rational parameter: a whole turn as it is, a part
    of one padded (within a turn, and within ``limit``: a sphere's latitudes)."""
    if hi - lo >= 2 * np.pi - 1e-9:
        return lo, hi
    pad = min(PAD_REL * (hi - lo), 0.5 * (2 * np.pi - (hi - lo)))
    lo, hi = lo - pad, hi + pad
    if limit is not None:
        lo, hi = max(lo, limit[0]), min(hi, limit[1])
    return lo, hi


def _ax3(position) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return (
        _xyz(position.Location()),
        _xyz(position.XDirection()),
        _xyz(position.YDirection()),
        _xyz(position.Direction()),
    )


def _bspline_surface_data(s: Geom_BSplineSurface, u=None, v=None) -> RationalSurface:
    s = s.Copy()
    if s.IsUPeriodic():
        s.SetUNotPeriodic()
    if s.IsVPeriodic():
        s.SetVNotPeriodic()
    nu, nv = s.NbUPoles(), s.NbVPoles()
    poles = np.array([[_xyz(s.Pole(i, j)) for j in range(1, nv + 1)] for i in range(1, nu + 1)])
    weights = np.array([[s.Weight(i, j) for j in range(1, nv + 1)] for i in range(1, nu + 1)])
    uk = np.array([s.UKnotSequence().Value(i) for i in range(1, nu + s.UDegree() + 2)])
    vk = np.array([s.VKnotSequence().Value(i) for i in range(1, nv + s.VDegree() + 2)])
    return conics.bspline_surface(uk, vk, s.UDegree(), s.VDegree(), poles, weights, u, v)


def _curve_pieces(c, t0: float, t1: float, dim: int, one_span: bool = False) -> RationalCurve:
    """A 2-D or 3-D Open CASCADE curve on [t0, t1] as rational pieces (conics in their
    rational parameter, ``angular``: a chain of arcs, or with ``one_span`` one span
    where :func:`.conics.ellipse` allows it); a :class:`GeometryError` for other kinds."""
    pt = _xyz if dim == 3 else _xy
    while isinstance(c, (Geom_TrimmedCurve, Geom2d_TrimmedCurve)):
        c = c.BasisCurve()
    if isinstance(c, (Geom_Line, Geom2d_Line)):
        return conics.line(pt(c.Location()) if dim == 2 else pt(c.Position().Location()), _dir(c, dim), t0, t1)
    if isinstance(c, (Geom_Circle, Geom2d_Circle)):
        o, x, y = _conic_frame(c, dim)
        return conics.ellipse(o, x, y, c.Radius(), c.Radius(), t0, t1, one_span)
    if isinstance(c, (Geom_Ellipse, Geom2d_Ellipse)):
        o, x, y = _conic_frame(c, dim)
        return conics.ellipse(o, x, y, c.MajorRadius(), c.MinorRadius(), t0, t1, one_span)
    if isinstance(c, (Geom_BSplineCurve, Geom2d_BSplineCurve)):
        c = c.Copy()
        if c.IsPeriodic():
            c.SetNotPeriodic()
        n = c.NbPoles()
        poles = np.array([pt(c.Pole(i)) for i in range(1, n + 1)])
        weights = np.array([c.Weight(i) for i in range(1, n + 1)])
        knots = np.array([c.KnotSequence().Value(i) for i in range(1, n + c.Degree() + 2)])
        return conics.bspline_curve(knots, c.Degree(), poles, weights, t0, t1)
    if isinstance(c, (Geom_BezierCurve, Geom2d_BezierCurve)):
        n = c.NbPoles()
        poles = np.array([pt(c.Pole(i)) for i in range(1, n + 1)])
        weights = np.array([c.Weight(i) for i in range(1, n + 1)])
        d = n - 1
        knots = np.r_[np.zeros(d + 1), np.ones(d + 1)]
        return conics.bspline_curve(knots, d, poles, weights, t0, t1)
    raise GeometryError(f"a {type(c).__name__} has no exact rational form here")


def _dir(c, dim: int) -> np.ndarray:
    if dim == 2:
        return _xy(c.Direction())
    return _xyz(c.Position().Direction())


def _conic_frame(c, dim: int):
    pos = c.Position()
    if dim == 2:
        return _xy(pos.Location()), _xy(pos.XDirection()), _xy(pos.YDirection())
    return _xyz(pos.Location()), _xyz(pos.XDirection()), _xyz(pos.YDirection())


#: A sphere face within this angle (radians) of a pole reaches it.
POLE_ANGLE = 1e-9


def reaches_pole(v0: float, v1: float) -> bool:
    """Whether a sphere face over the latitudes [v0, v1] reaches a pole (:data:`POLE_ANGLE`)."""
    return max(-v0, v1) >= 0.5 * np.pi - POLE_ANGLE


def face_surface(face: TopoDS_Face, one_span: bool = True) -> tuple[RationalSurface, str]:
    """The face's surface (located) as rational patches over (a little more than) its
    parameter range, and the surface's kind; a :class:`GeometryError` for kinds without
    an exact rational form here. A sphere face reaching a pole, and a surface of
    revolution, have their u as one span where it can (:func:`.conics.torus`,
    :func:`.conics.revolution`; not with ``one_span`` False): no knot is left in u for
    the default integration to cross, so their knots in v (a profile's) need no
    transposition, and their pole edges, along u, no cut (docs/design.md,
    "Consumers' integration")."""
    s = BRep_Tool.Surface_s(face)
    while isinstance(s, Geom_RectangularTrimmedSurface):
        s = s.BasisSurface()
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    kind = type(s).__name__.removeprefix("Geom_")
    if isinstance(s, Geom_Plane):
        o, x, y, _ = _ax3(s.Position())
        return conics.plane(o, x, y, _padded(u0, u1), _padded(v0, v1)), kind
    if isinstance(s, Geom_CylindricalSurface):
        o, x, y, z = _ax3(s.Position())
        return conics.cylinder(o, x, y, z, s.Radius(), _angles(u0, u1), _padded(v0, v1)), kind
    if isinstance(s, Geom_ConicalSurface):
        o, x, y, z = _ax3(s.Position())
        r, a = s.RefRadius(), s.SemiAngle()
        lo, hi = _padded(v0, v1)
        apex = -r / np.sin(a)  # the apex's v: no padding across it
        if v0 >= apex - 1e-12 * max(1.0, abs(apex)):
            lo = max(lo, apex)
        if v1 <= apex + 1e-12 * max(1.0, abs(apex)):
            hi = min(hi, apex)
        return conics.cone(o, x, y, z, r, a, _angles(u0, u1), (lo, hi)), kind
    if isinstance(s, Geom_SphericalSurface):
        o, x, y, z = _ax3(s.Position())
        v = _angles(v0, v1, (-0.5 * np.pi, 0.5 * np.pi))
        span = one_span and reaches_pole(v0, v1)
        return conics.sphere(o, x, y, z, s.Radius(), _angles(u0, u1), v, one_span_u=span), kind
    if isinstance(s, Geom_ToroidalSurface):
        o, x, y, z = _ax3(s.Position())
        return conics.torus(o, x, y, z, s.MajorRadius(), s.MinorRadius(), _angles(u0, u1), _angles(v0, v1)), kind
    if isinstance(s, Geom_BSplineSurface):
        return _bspline_surface_data(s), kind
    if isinstance(s, Geom_BezierSurface):
        nu, nv = s.NbUPoles(), s.NbVPoles()
        poles = np.array([[_xyz(s.Pole(i, j)) for j in range(1, nv + 1)] for i in range(1, nu + 1)])
        weights = np.array([[s.Weight(i, j) for j in range(1, nv + 1)] for i in range(1, nu + 1)])
        p, q = nu - 1, nv - 1
        return (
            conics.bspline_surface(
                np.r_[[0.0] * (p + 1), [1.0] * (p + 1)], np.r_[[0.0] * (q + 1), [1.0] * (q + 1)], p, q, poles, weights
            ),
            kind,
        )
    if isinstance(s, Geom_SurfaceOfLinearExtrusion):
        curve = _curve_pieces(s.BasisCurve(), *_curve_range(s.BasisCurve(), u0, u1), 3)
        return conics.extrusion(curve, _xyz(s.Direction()), _padded(v0, v1)), kind
    if isinstance(s, Geom_SurfaceOfRevolution):
        curve = _curve_pieces(s.BasisCurve(), *_curve_range(s.BasisCurve(), v0, v1), 3)
        axis = s.Axis()
        where = (_xyz(axis.Location()), _xyz(axis.Direction()), _angles(u0, u1))
        return conics.revolution(curve, *where, one_span_u=one_span), kind
    if isinstance(s, Geom_OffsetSurface):
        raise GeometryError("an offset surface has no exact rational form here")
    raise GeometryError(f"a {kind} surface has no exact rational form here")


def _curve_range(c, lo: float, hi: float) -> tuple[float, float]:
    """A basis curve's parameter range for a face's range [lo, hi], padded where the
    curve allows."""
    lo, hi = _padded(lo, hi)
    if not c.IsPeriodic():
        lo, hi = max(lo, c.FirstParameter()), min(hi, c.LastParameter())
    return lo, hi


# --- Open CASCADE objects from pieces ---------------------------------------------


def _knots(breaks: np.ndarray, mults: np.ndarray):
    k = TColStd_Array1OfReal(1, len(breaks))
    m = TColStd_Array1OfInteger(1, len(breaks))
    for i, (b, r) in enumerate(zip(breaks.tolist(), np.asarray(mults).tolist())):
        k.SetValue(i + 1, b)
        m.SetValue(i + 1, int(r))
    return k, m


def surface_poles(surface: RationalSurface) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The patches as one B-spline, each interior knot at the multiplicity its
    continuity allows (``smooth_bspline``): (homogeneous poles (nu, nv, 4), the u and
    the v multiplicities (mu + 1,), (mv + 1,))."""
    c = surface.coefficients  # (mu, mv, p+1, q+1, 4)
    ucont, vcont = surface.smoothness
    _, along_v, vm = smooth_bspline(surface.vbreaks, c.transpose(1, 3, 0, 2, 4), vcont, KNOT_REMOVAL_REL)
    # along_v: (nv, mu, p + 1, 4)
    _, poles, um = smooth_bspline(surface.ubreaks, along_v.transpose(1, 2, 0, 3), ucont, KNOT_REMOVAL_REL)
    return closed_ends(closed_ends(poles, 0, KNOT_REMOVAL_REL), 1, KNOT_REMOVAL_REL), um, vm


def make_surface(surface: RationalSurface) -> Geom_BSplineSurface:
    """A rational (or polynomial) B-spline surface with the patches' breaks as knots,
    of the multiplicity their continuity allows (:func:`surface_poles`)."""
    p, q = surface.degrees
    hom, um, vm = surface_poles(surface)
    w = hom[..., 3]
    pts = hom[..., :3] / w[..., None]
    nu, nv = w.shape
    poles = TColgp_Array2OfPnt(1, nu, 1, nv)
    weights = TColStd_Array2OfReal(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            poles.SetValue(i + 1, j + 1, gp_Pnt(*pts[i, j].tolist()))
            weights.SetValue(i + 1, j + 1, float(w[i, j]))
    uk, um = _knots(surface.ubreaks, um)
    vk, vm = _knots(surface.vbreaks, vm)
    return Geom_BSplineSurface(poles, weights, uk, vk, um, vm, p, q)


def make_curve(curve: RationalCurve):
    """A Geom_BSplineCurve (3-D) or Geom2d_BSplineCurve (2-D) of the pieces, its knots
    of the multiplicity their continuity allows."""
    d = curve.degree
    _, hom, mults = smooth_bspline(curve.breaks, curve.coefficients, curve.smoothness, KNOT_REMOVAL_REL)
    w = hom[:, -1]
    pts = hom[:, :-1] / w[:, None]
    n = len(w)
    weights = TColStd_Array1OfReal(1, n)
    for i in range(n):
        weights.SetValue(i + 1, float(w[i]))
    k, m = _knots(curve.breaks, mults)
    if pts.shape[1] == 3:
        poles = TColgp_Array1OfPnt(1, n)
        for i in range(n):
            poles.SetValue(i + 1, gp_Pnt(*pts[i].tolist()))
        return Geom_BSplineCurve(poles, weights, k, m, d)
    poles2 = TColgp_Array1OfPnt2d(1, n)
    for i in range(n):
        poles2.SetValue(i + 1, gp_Pnt2d(*pts[i].tolist()))
    return Geom2d_BSplineCurve(poles2, weights, k, m, d)


# --- the deformed B-rep ---------------------------------------------------------


@dataclass(kw_only=True)
class RaisedTolerances:
    """How many edges and vertices got a larger tolerance than the input's
    (``_Rebuild._tolerances``), and the largest factor an edge's grew by."""

    edges: int = 0
    vertices: int = 0
    ratio: float = 1.0


@dataclass(kw_only=True)
class CadResult:
    """A deformed part and what went into it.

    shape : the deformed B-rep
    faces : per surface kind, the number of faces
    degrees : per surface kind, the largest (u, v) degree made
    pcurves : per way (``kept``, ``mapped``, ``mobius``, ``conic``, ``degenerate``,
        ``fitted``), the number of pcurves
    fit_error : the largest error of a fitted pcurve found by the fit, in model units
    curve_degree : the largest degree of an edge curve made
    seconds : time to build
    raised : the edges and vertices given a larger tolerance than the input's
        (:class:`RaisedTolerances`)
    quadratic_arcs : the arcs are quadratics joined C0 (the C1 cubic chain would have
        been above Open CASCADE's degree; :func:`deform_part`)
    fitted : the faces and edges fitted to the approximation tolerance (their exact
        images above Open CASCADE's degree), as ``face 3 (BSplineSurface 7x8): degree
        42 x 48``; fitted_faces : their number per surface kind; fitted_edges : the
        number of edges fitted (their indices are the split shape's, where faces are
        split, so the check holds every edge to the tolerance where any was);
        approximation_error : the largest error of a fit found, in model units
    input_faces : per surface kind, the input's faces (``faces`` counts the pieces)
    knot_split : what splitting the faces along knot planes made
        (:class:`.knot_split.Split`: counts, section edges, seconds), None where no
        knot plane crosses a face
    transposed : the faces written with (u, v) swapped, their knots in v
        (:mod:`ffd2step.cad.transpose`); cut_edges, edge_pieces : the edges cut where
        their pcurves cross a knot line of a face or at their own pieces' junctions, and
        the edges they became (:mod:`.edge_cuts`); one_span_edges : the loose conic
        edges (a pcurve off the curve in the input, so left whole) written as one
        span, not a chain of arcs (:func:`.conics.one_span_circle`)
    face_origins, solid_origins : per face and per solid of ``shape``
        (``TopExp::MapShapes`` order), the input's face or solid it is the image of
        (1-based; a piece of a split face names the face)
    """

    shape: TopoDS_Shape
    faces: dict = field(default_factory=dict)
    degrees: dict = field(default_factory=dict)
    pcurves: dict = field(default_factory=dict)
    fit_error: float = 0.0
    curve_degree: int = 0
    seconds: float = 0.0
    raised: RaisedTolerances = field(default_factory=RaisedTolerances)
    fitted: list = field(default_factory=list)
    fitted_faces: dict = field(default_factory=dict)
    fitted_face_indices: set = field(default_factory=set)
    fitted_edges: int = 0
    approximation_error: float = 0.0
    quadratic_arcs: bool = False
    input_faces: dict = field(default_factory=dict)
    knot_split: Split | None = None
    transposed: int = 0
    cut_edges: int = 0
    edge_pieces: int = 0
    one_span_edges: int = 0
    face_origins: list[int] = field(default_factory=list)
    solid_origins: list[int] = field(default_factory=list)

    @property
    def split(self) -> dict:
        """Per surface kind, [input faces split along knot planes, pieces they became];
        empty where no knot plane crosses a face."""
        return {} if self.knot_split is None else self.knot_split.split


def part_bounds(shape: TopoDS_Shape) -> np.ndarray:
    """(2, 3): a box around the part's geometry, corners [min, max] (world), from its
    own curves and surfaces (``BRepBndLib::AddOptimal``, no triangulation, no
    tolerances): the box a new lattice over the part is made over, the same estimate
    :func:`face_boxes` places each face by."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.AddOptimal_s(shape, box, False, False)
    x0, y0, z0, x1, y1, z1 = box.Get()
    return np.array([[x0, y0, z0], [x1, y1, z1]])


def part_vertices(shape: TopoDS_Shape) -> np.ndarray:
    """(v, 3) float: the part's distinct vertices (world)."""
    vmap = shape_map(shape, TopAbs_VERTEX)
    return np.array(
        [_xyz(BRep_Tool.Pnt_s(TopoDS.Vertex_s(vmap.FindKey(i)))) for i in range(1, vmap.Extent() + 1)]
    ).reshape(-1, 3)


def _local_bounds(shape: TopoDS_Shape, lattice: Lattice) -> np.ndarray:
    """(2, 3): the bounds of a face or edge in the lattice's local coordinates, from
    its geometry's own bounding box (``BRepBndLib::AddOptimal``, no tolerances); for a
    rotated or sheared frame the bounds of the box's corners."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.AddOptimal_s(shape, box, False, False)
    x0, y0, z0, x1, y1, z1 = box.Get()
    corners = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
    local = lattice.frame.to_local(corners)
    return np.array([local.min(axis=0), local.max(axis=0)])


def _interval(bounds: np.ndarray, breaks: list[np.ndarray], eps: np.ndarray) -> tuple[int, int, int] | None:
    """The knot interval per axis that holds ``bounds`` (2, 3) to ``eps`` (3,) (a face
    on a knot plane is in the intervals on either side: the first), ``None`` where a
    knot plane crosses it; -1 along an axis where it reaches outside the lattice."""
    out = []
    for a in range(3):
        b = breaks[a]
        if bounds[0, a] < b[0] - eps[a] or bounds[1, a] > b[-1] + eps[a]:
            out.append(-1)
            continue
        inner = b[1:-1]
        if np.any((inner > bounds[0, a] + eps[a]) & (inner < bounds[1, a] - eps[a])):
            return None
        i = int(np.searchsorted(b, bounds[0, a] + eps[a], side="right")) - 1
        out.append(min(max(i, 0), len(b) - 2))
    return tuple(out)  # type: ignore[return-value]


class KnotBoxes:
    """Which knot box of ``lattice`` holds each face, edge or vertex of ``shape``: its
    bounding box (:func:`_local_bounds`) inside one to :data:`KNOT_BOX_REL` of the
    part's diagonal; and each box's polynomial (:class:`BoxMap`), made once."""

    def __init__(self, shape: TopoDS_Shape, lattice: Lattice):
        self.lattice = lattice
        diag = float(np.linalg.norm(np.diff(np.array(bounding_box(shape)), axis=0)))
        self.eps = np.full(3, KNOT_BOX_REL * diag / lattice.frame.min_scale)
        self.breaks = [lattice.breakpoints(a) for a in range(3)]
        self.nets = None
        self.maps: dict[tuple[int, int, int], BoxMap] = {}

    def interval(self, shape: TopoDS_Shape) -> tuple[int, int, int] | None:
        """The knot interval per axis (:func:`_interval`) holding a face, edge or vertex."""
        return _interval(_local_bounds(shape, self.lattice), self.breaks, self.eps)

    def box(self, interval: tuple[int, int, int]) -> BoxMap:
        """The polynomial of the knot box of ``interval`` (3,)."""
        if interval not in self.maps:
            if self.nets is None:
                self.nets = box_nets(self.lattice)
            span = [int(self.lattice.span_of_interval(a)[interval[a]]) for a in range(3)]
            self.maps[interval] = box_map(self.lattice, span, self.nets)
        return self.maps[interval]

    def of_loose(self, shape: TopoDS_Shape) -> BoxMap:
        """The box of an edge or vertex on no face."""
        interval = self.interval(shape)
        if interval is None:
            raise KnotPlaneError(
                "an edge on no face crosses a knot plane of the lattice: loose edges are not split along knot "
                "planes; use a Bézier lattice, one knot span per axis"
            )
        if -1 in interval:
            raise InputError("an edge or vertex on no face reaches outside the lattice's box")
        return self.box(interval)


def face_boxes(shape: TopoDS_Shape, lattice: Lattice, boxes: KnotBoxes | None = None) -> list[tuple[int, int, int]]:
    """The knot interval (one index per axis, between the lattice's breakpoints) of
    every face (``TopExp::MapShapes`` order), each face inside one knot box: a
    :class:`KnotPlaneError` naming the faces a knot plane crosses (:func:`deform_part`
    splits those first, :mod:`.knot_split`), an :class:`InputError` where the part
    reaches outside the lattice's box."""
    boxes = KnotBoxes(shape, lattice) if boxes is None else boxes
    fmap = shape_map(shape, TopAbs_FACE)
    if all(len(b) == 2 for b in boxes.breaks):  # one knot box (a Bézier lattice): the part's box alone decides
        whole = boxes.interval(shape)
        if whole is not None and -1 not in whole:
            return [whole] * fmap.Extent()
    out, crossing, outside = [], [], 0
    for i in range(1, fmap.Extent() + 1):
        f = TopoDS.Face_s(fmap.FindKey(i))
        box = boxes.interval(f)
        if box is None:
            crossing.append(f"face {i} ({surface_kind(f)})")
            continue
        outside += -1 in box
        out.append(box)
    if crossing:
        shown = ", ".join(crossing[:4]) + (", ..." if len(crossing) > 4 else "")
        degree = " x ".join(map(str, lattice.degree))
        counts = " x ".join(str(k + 1) for k in lattice.degree)
        raise KnotPlaneError(
            f"{len(crossing)} of {fmap.Extent()} faces cross a knot plane of the lattice ({shown}): split them "
            "along the knot planes first (deform_part does), or use a Bézier lattice, one knot span per axis "
            f"({counts} control points for degree {degree})"
        )
    if outside:
        raise InputError(f"{outside} of {fmap.Extent()} faces reach outside the lattice's box")
    return out


def _edge_uses(face: TopoDS_Face, emap: TopTools_IndexedMapOfShape) -> list[set]:
    """(k,) per edge of ``emap`` (the face's), the orientations it bounds the face with."""
    from OCP.TopExp import TopExp_Explorer

    out: list[set] = [set() for _ in range(emap.Extent())]
    ex = TopExp_Explorer(face, TopAbs_EDGE)
    while ex.More():
        e = ex.Current()
        out[emap.FindIndex(e) - 1].add(e.Orientation())
        ex.Next()
    return out


def face_bounds(face: TopoDS_Face, surface: RationalSurface) -> np.ndarray:
    """(u0, u1, v0, v1): the face's parameter bounds (``BRepTools::UVBounds``) in its
    deformed surface's parameters (angles mapped, :meth:`.conics.RationalSurface.params`)."""
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    lo, hi = surface.params(np.array([[u0, v0], [u1, v1]]))
    return np.array([lo[0], hi[0], lo[1], hi[1]])


def _knot_lines(surface: RationalSurface, bounds: np.ndarray) -> np.ndarray:
    """The v-breaks inside the face where it has no u-break inside it (Open CASCADE's
    inner rule over u is then smooth, and only the edges crossing these lines need
    cutting); None where it has (no cut helps such a face)."""
    if len(inner_breaks(surface.ubreaks, bounds[0], bounds[1])):
        return None
    return inner_breaks(surface.vbreaks, bounds[2], bounds[3])


#: The surfaces whose sections by a knot plane the splitter makes exactly (lines,
#: circles, ellipses): their pieces are transposed as whole faces are. A piece of
#: another (a torus, a B-spline) keeps its (u, v): its wires have gaps in (u, v) up to
#: the approximated sections' tolerance, and the adaptive integration of those gaps
#: depends on the direction of its inner rule (a torus split by the identity lattice
#: moved 2e-9 off the input's volume with its pieces transposed).
EXACT_SECTION_KINDS = frozenset({"Plane", "CylindricalSurface", "ConicalSurface", "SphericalSurface"})

#: The points of the default integration's rules on a face without u-knots, at least:
#: a twisted and bent plate's planes at their 8 points are 1.6e-8 off in area, at 24
#: 7e-16, at 61 the same with more bytes (the Dragon part's file under the bench's
#: lattice: 2.6 MB before, 3.2 MB with these knots and the cut edges, 5.0 MB at 61).
AREA_POINTS = 24


def _integration_order(degree: int, spans: int) -> int:
    """The points of Open CASCADE's default rule in one parameter of a B-spline surface
    (``BRepGProp_Face::UIntegrationOrder``, ``VIntegrationOrder``), before its cap."""
    return max(8, 2 * max(4, (degree + 1) * spans))


def _gauss_knots(s: Geom_BSplineSurface) -> None:
    """Knots inserted in u, evenly (the surface unchanged), where the surface has none
    inside and neither parameter gives Open CASCADE's default integration
    :data:`AREA_POINTS`: its inner rule over u and its edges' rules take the larger of
    the two, and the area's integrand (not a polynomial) converges."""
    spans_u, spans_v = s.NbUKnots() - 1, s.NbVKnots() - 1
    if spans_u > 1:
        return
    if max(_integration_order(s.UDegree(), 1), _integration_order(s.VDegree(), spans_v)) >= AREA_POINTS:
        return
    need = int(np.ceil(AREA_POINTS / (2 * (s.UDegree() + 1))))
    u0, u1 = s.UKnot(1), s.UKnot(2)
    for k in range(1, need):
        s.InsertUKnot(u0 + (u1 - u0) * k / need, 1, 0.0, True)


def _swapped_pcurve(c):
    """The pcurve under (x, y) -> (y, -x) (:func:`.transpose.transposed_uv`),
    exactly: its poles moved, or its line's point and direction; None for other kinds."""
    if isinstance(c, Geom2d_TrimmedCurve):
        basis = _swapped_pcurve(c.BasisCurve())
        return None if basis is None else Geom2d_TrimmedCurve(basis, c.FirstParameter(), c.LastParameter())
    if isinstance(c, (Geom2d_BSplineCurve, Geom2d_BezierCurve)):
        out = c.Copy()
        for i in range(1, out.NbPoles() + 1):
            p = out.Pole(i)
            out.SetPole(i, gp_Pnt2d(p.Y(), -p.X()))
        return out
    if isinstance(c, Geom2d_Line):
        p, d = c.Location(), c.Direction()
        return Geom2d_Line(gp_Pnt2d(p.Y(), -p.X()), gp_Dir2d(d.Y(), -d.X()))
    return None


class _Rebuild:
    """The input's topology with the deformed geometry (see the module docstring)."""

    def __init__(
        self,
        shape: TopoDS_Shape,
        boxes: KnotBoxes,
        intervals: list,
        fit_tol: float,
        lipschitz: float,
        diag: float,
        approximate: float | None = None,
        split: Split | None = None,
    ):
        self.input = shape
        # faces that are pieces of a face split along knot planes (1-based): transposed
        # only where the splitter's sections are exact (:data:`EXACT_SECTION_KINDS`)
        self.pieces = frozenset() if split is None else split.pieces
        # per face, the input face it is a piece of (None where nothing was split)
        self.origins = None if split is None else split.origins
        # the section edges made anew, C2 fits (1-based): not cut at their own knots
        self.smooth_sections = frozenset() if split is None else split.smoothed
        self.approximate = approximate
        self.knot_boxes = boxes
        self.face_box = [boxes.box(i) for i in intervals]
        self.fit_tol = fit_tol
        self.lipschitz = lipschitz
        # what the composition's rounding and the fit may add to a gap
        self.gap_floor = 2.0 * fit_tol + GAP_FLOOR_REL * diag
        self.builder = BRep_Builder()
        self.vmap, self.emap, self.fmap = (shape_map(shape, k) for k in (TopAbs_VERTEX, TopAbs_EDGE, TopAbs_FACE))
        self.result = CadResult(shape=TopoDS_Shape())
        # the input's own gaps between curves and pcurves (:meth:`_tolerances`)
        self.input_gaps = pcurve_deviations(shape, TOLERANCE_SAMPLES, self.emap, validate_above=0.5)
        self._boxes()
        self._inputs()
        self._compose()
        if self.fit_faces or self.fit_edges:  # a fitted face lies up to its tolerance off its edges
            self.gap_floor += 2.0 * float(approximate)
        self.vertices = [self._vertex(TopoDS.Vertex_s(self.vmap.FindKey(i))) for i in range(1, self.vmap.Extent() + 1)]
        self.edge_data = [self._edge(TopoDS.Edge_s(self.emap.FindKey(i))) for i in range(1, self.emap.Extent() + 1)]
        # where each edge is cut for the default integration (:mod:`.edge_cuts`)
        self.cuts: list[list[float]] = [[] for _ in self.edge_data]
        self.smooth = [False] * len(self.edge_data)  # on a face without u-knots inside
        self.faces = [self._face(TopoDS.Face_s(self.fmap.FindKey(i)), i) for i in range(1, self.fmap.Extent() + 1)]
        for data in self.edge_data:
            e, (t0, t1) = data[0], data[2]
            self.builder.Range(e, t0, t1)
        self.result.shape = self._container(shape).Oriented(shape.Orientation())
        self._tolerances()
        # an edge on a face without u-knots is cut at its own pieces' junctions too (a
        # conic's arcs, a B-spline's knots; not a section made anew, smooth across its
        # many knots): each part one polynomial piece
        for k, (_, pieces, (t0, t1), _) in enumerate(self.edge_data):
            if pieces is not None and self.smooth[k] and k + 1 not in self.smooth_sections:
                self.cuts[k].extend(float(b) for b in pieces.breaks[1:-1] if t0 < b < t1)
        # an edge whose pcurve lies off its curve is left whole (:data:`UNCUT_GAP`), and
        # so is a degenerate one (no curve to cut; the STEP reader makes it anew, whole)
        cuts = [
            (data[0], c)
            for data, c, gap in zip(self.edge_data, self.cuts, self.gaps)
            if c and gap <= UNCUT_GAP and data[1] is not None
        ]
        self.result.shape, self.result.cut_edges, self.result.edge_pieces = cut_edges(
            self.result.shape, cuts, EDGE_CUT_REL * diag
        )

    def _tolerances(self) -> None:
        """Raise an edge's tolerance where its curve and a pcurve are farther apart than
        the input's tolerance, to :data:`TOLERANCE_MARGIN` times the gap (sampled and,
        where the samples come within half the tolerance, ``BRepLib_ValidateEdge``'s
        estimate); a vertex's where its edges end farther from it. A gap is allowed
        only as far as the lattice can stretch the input's own gap there (its
        Lipschitz bound times the input's gap, measured the same way, plus the fit's
        tolerance): beyond that a pcurve is wrong, an :class:`InternalError`."""
        dev = pcurve_deviations(self.result.shape, TOLERANCE_SAMPLES, self.emap_new(), validate_above=0.5)
        allowed = {}
        for f, e, g in self.input_gaps.tolist():
            key = (int(f), int(e))
            allowed[key] = max(allowed.get(key, 0.0), g)
        worst = np.zeros(len(self.edge_data))
        for f, e, g in dev.tolist():
            limit = GAP_MARGIN * self.lipschitz * allowed.get((int(f), int(e)), 0.0) + self.gap_floor
            if g > limit:
                raise InternalError(
                    f"edge {int(e) + 1}: its curve and its pcurve on face {int(f) + 1} are {g:.3g} apart, more than"
                    f" the lattice can make of the input's {allowed.get((int(f), int(e)), 0.0):.3g} ({limit:.3g})"
                )
            worst[int(e)] = max(worst[int(e)], g)
        self.gaps = worst
        raised = 0
        ratio = 1.0
        for k, (e, _, _, tol) in enumerate(self.edge_data):
            if worst[k] > tol:
                new = TOLERANCE_MARGIN * worst[k]
                self.builder.UpdateEdge(e, new)
                raised += 1
                ratio = max(ratio, new / tol)
                it = TopoDS_Iterator(e)
                while it.More():
                    v = TopoDS.Vertex_s(it.Value())
                    if BRep_Tool.Tolerance_s(v) < new:
                        self.builder.UpdateVertex(v, new)
                    it.Next()
        for e, pieces, (t0, t1), _ in self.edge_data:
            if pieces is None:
                continue
            c = BRep_Tool.Curve_s(e, 0.0, 0.0)
            it = TopoDS_Iterator(e)
            while it.More():
                v = TopoDS.Vertex_s(it.Value())
                t = t0 if v.Orientation() == TopAbs_FORWARD else t1
                gap = BRep_Tool.Pnt_s(v).Distance(c.Value(t))
                if gap > BRep_Tool.Tolerance_s(v):
                    self.builder.UpdateVertex(v, TOLERANCE_MARGIN * gap)
                    self.result.raised.vertices += 1
                it.Next()
        self.result.raised.edges = raised
        self.result.raised.ratio = ratio

    def emap_new(self) -> TopTools_IndexedMapOfShape:
        """The new edges, indexed as the input's."""
        out = TopTools_IndexedMapOfShape()
        for e, *_ in self.edge_data:
            out.Add(e)
        return out

    def _inputs(self) -> None:
        """Every face's surface and edge's curve as rational pieces, and the degrees
        of their images, before anything is composed: a :class:`DegreeError` naming
        every face and edge above :data:`OCC_MAX_DEGREE`."""
        self.surfaces = []
        for i in range(1, self.fmap.Extent() + 1):
            face = TopoDS.Face_s(self.fmap.FindKey(i).Oriented(TopAbs_FORWARD))
            try:
                surface, kind = face_surface(face)
                # one span is a degree more per lattice degree than the arcs: where that
                # is above Open CASCADE's, the arcs (as for a loose conic edge below)
                if any(surface.one_span) and max(surface_degrees(surface, self.face_box[i - 1])) > OCC_MAX_DEGREE:
                    surface, kind = face_surface(face, one_span=False)
            except GeometryError as exc:
                raise GeometryError(f"face {i}: {exc}") from None
            self.surfaces.append((surface, kind))
        self.curves = []
        # a loose edge (a pcurve off its curve in the input) is left whole (UNCUT_GAP):
        # a conic one is one span, no arc junction inside a Gauss rule over its pcurves
        loose = np.zeros(self.emap.Extent(), dtype=bool)
        loose[self.input_gaps[self.input_gaps[:, 2] > UNCUT_GAP, 1].astype(int)] = True
        for i in range(1, self.emap.Extent() + 1):
            e = TopoDS.Edge_s(self.emap.FindKey(i))
            if BRep_Tool.Degenerated_s(e):
                self.curves.append(None)
                continue
            curve = BRep_Tool.Curve_s(e, 0.0, 0.0)
            if curve is None:
                raise GeometryError(f"edge {i}: no 3-D curve")
            try:
                pieces = _curve_pieces(curve, *BRep_Tool.Range_s(e), 3, one_span=bool(loose[i - 1]))
                if pieces.one_span and curve_degree(pieces, self.edge_box[i - 1]) > OCC_MAX_DEGREE:
                    pieces = _curve_pieces(curve, *BRep_Tool.Range_s(e), 3)
            except GeometryError as exc:
                raise GeometryError(f"edge {i}: {exc}") from None
            self.result.one_span_edges += pieces.one_span
            self.curves.append(pieces)
        self._degrees()

    def _compose(self) -> None:
        """Every face's and edge's image, composed together (:func:`compose_surfaces`,
        :func:`compose_curves`: the patches of a kind in one product), before the
        B-rep is built from them; those to fit composed beyond the degree limit."""
        n = len(self.surfaces)
        self.face_images = compose_surfaces(
            [surface for surface, _ in self.surfaces],
            self.face_box,
            [f"face {i}" for i in range(1, n + 1)],
            [i not in self.fit_faces for i in range(1, n + 1)],
            self.face_forms,
        )
        curved = [i for i, c in enumerate(self.curves, 1) if c is not None]
        images = compose_curves(
            [self.curves[i - 1] for i in curved],
            [self.edge_box[i - 1] for i in curved],
            [f"edge {i}" for i in curved],
            [i not in self.fit_edges for i in curved],
            [self.edge_forms[i - 1] for i in curved],
        )
        self.edge_images: list = [None] * len(self.curves)
        for i, image in zip(curved, images, strict=True):
            self.edge_images[i - 1] = image

    def _degrees(self) -> None:
        """The faces and edges whose images would be above :data:`OCC_MAX_DEGREE`: a
        :class:`DegreeError` naming them, or, with an approximation tolerance, the
        ones to fit (``fit_faces``, ``fit_edges``: 1-based indices)."""
        faces, edges = {}, {}  # index -> (kind, its degrees, its image's)
        # the patches' forms, found once: for the degrees here and the composition
        self.face_forms = [
            patch_forms(surface, box) for (surface, _), box in zip(self.surfaces, self.face_box, strict=True)
        ]
        self.edge_forms = [
            None if c is None else patch_forms(c, box) for c, box in zip(self.curves, self.edge_box, strict=True)
        ]
        for i, ((surface, kind), forms) in enumerate(zip(self.surfaces, self.face_forms), 1):
            if max(d := forms_degrees(forms)) > OCC_MAX_DEGREE:
                faces[i] = (kind, surface.degrees, d)
        for i, (curve, forms) in enumerate(zip(self.curves, self.edge_forms), 1):
            if forms is not None and (d := forms_degrees(forms))[0] > OCC_MAX_DEGREE:
                edges[i] = (None, (curve.degree,), d)
        if (faces or edges) and self.approximate is None:
            raise DegreeError(self._degree_refusal(faces, edges))
        self.fit_faces, self.fit_edges = set(faces), set(edges)
        self.result.fitted_face_indices = set(faces)
        self.result.fitted_edges = len(edges)
        self.result.fitted = [
            f"face {i} ({kind} {p}x{q}): degree {d[0]} x {d[1]}" for i, (kind, (p, q), d) in faces.items()
        ] + [f"edge {i} (degree {own[0]}): degree {d[0]}" for i, (_, own, d) in edges.items()]

    def _degree_refusal(self, faces: dict, edges: dict) -> Line:
        """The line of a :class:`DegreeError`: how many faces and edges, the first four
        in words and where they are (the mean of their vertices), and the two ways
        out. An image's degree is the sum over the axes of the lattice's degree times
        the input's in that coordinate, so a lattice of degree ``k`` on every axis,
        with ``k`` at most ``OCC_MAX_DEGREE * min(degree) / top`` (``top`` the highest
        image degree), keeps every image within the limit."""
        shown = []
        for i, (kind, own, image) in [*faces.items(), *edges.items()][:4]:
            what = self.fmap.FindKey(i) if kind is not None else self.emap.FindKey(i)
            corners = part_vertices(what)
            centre = corners.mean(axis=0) if len(corners) else np.mean(bounding_box(what), axis=0)
            place = ", ".join(f"{c:.4g}" for c in centre)
            if kind is None:
                shown.append(f"edge {i} (a curve of degree {own[0]}): degree {image[0]}, near ({place})")
                continue
            piece = "" if self.origins is None else f", a piece of input face {self.origins[i - 1]}"
            words = KIND_WORDS.get(kind, kind)
            degrees = f"degree {image[0]} x {image[1]}"
            shown.append(f"face {i} ({words} of degree {own[0]}x{own[1]}{piece}): {degrees}, near ({place})")
        listed = "; ".join(shown) + ("; ..." if len(faces) + len(edges) > 4 else "")
        top = max(max(image) for _, _, image in [*faces.values(), *edges.values()])
        least = min(self.knot_boxes.lattice.degree)
        lower = OCC_MAX_DEGREE * least // top
        way = (
            (
                f"a lattice of degree {lower} or lower on each axis (",
                Setting("degree", f"{lower} {lower} {lower}"),
                ") keeps them within it, or ",
            )
            if 1 <= lower < least
            else ("a lattice of lower degree keeps them within it, or ",)
        )
        return Line(
            f"{len(faces)} of {len(self.surfaces)} faces and {len(edges)} of {len(self.curves)} edges would "
            f"have images above Open CASCADE's degree {OCC_MAX_DEGREE} under this lattice ({listed}); ",
            *way,
            Setting("approximate", "TOL"),
            " fits those to a tolerance TOL (a length) and names them in the report",
        )

    def _boxes(self) -> None:
        """The knot box of every edge and vertex: that of the first face they bound
        (a face's closure is inside its box, and the polynomials of two boxes agree
        on the knot plane between them); for one on no face, the box of its first
        point."""
        nf, ne, nv = self.fmap.Extent(), self.emap.Extent(), self.vmap.Extent()
        self.edge_box: list[BoxMap | None] = [None] * ne
        self.vertex_box: list[BoxMap | None] = [None] * nv
        for i in range(1, nf + 1):
            f = self.fmap.FindKey(i)
            for kind, table, index in (
                (TopAbs_EDGE, self.edge_box, self.emap),
                (TopAbs_VERTEX, self.vertex_box, self.vmap),
            ):
                sub = shape_map(f, kind)
                for k in range(1, sub.Extent() + 1):
                    j = index.FindIndex(sub.FindKey(k)) - 1
                    if table[j] is None:
                        table[j] = self.face_box[i - 1]
        for table, index in ((self.edge_box, self.emap), (self.vertex_box, self.vmap)):
            for j, box in enumerate(table):
                if box is None:
                    table[j] = self.knot_boxes.of_loose(index.FindKey(j + 1))

    def _count(self, table: dict, key: str) -> None:
        table[key] = table.get(key, 0) + 1

    def _vertex(self, v: TopoDS_Vertex) -> TopoDS_Vertex:
        p = self.vertex_box[self.vmap.FindIndex(v) - 1].evaluate(_xyz(BRep_Tool.Pnt_s(v))[None])[0]
        out = TopoDS_Vertex()
        self.builder.MakeVertex(out, gp_Pnt(*p.tolist()), BRep_Tool.Tolerance_s(v))
        return out

    def _edge(self, e: TopoDS_Edge):
        """(new edge, the input curve's rational pieces or None, (t0, t1), tolerance)."""
        e = TopoDS.Edge_s(e.Oriented(TopAbs_FORWARD))
        t0, t1 = BRep_Tool.Range_s(e)
        tol = BRep_Tool.Tolerance_s(e)
        out = TopoDS_Edge()
        pieces = self.curves[self.emap.FindIndex(e) - 1]
        if pieces is None:
            self.builder.MakeEdge(out)
            self.builder.Degenerated(out, True)
        else:
            fitted = self.emap.FindIndex(e) in self.fit_edges
            image = self.edge_images[self.emap.FindIndex(e) - 1]
            if fitted:
                image, err = fit_curve(image, APPROX_FIT_SHARE * float(self.approximate))
                self.result.approximation_error = max(self.result.approximation_error, err)
            self.result.curve_degree = max(self.result.curve_degree, image.degree)
            self.builder.MakeEdge(out, make_curve(image), tol)
        it = TopoDS_Iterator(e, False, True)
        while it.More():
            v = it.Value()
            nv = self.vertices[self.vmap.FindIndex(v) - 1]
            self.builder.Add(out, nv.Oriented(v.Orientation()))
            it.Next()
        self.builder.SameRange(out, BRep_Tool.SameRange_s(e))
        self.builder.SameParameter(out, BRep_Tool.SameParameter_s(e))
        return out, pieces, (t0, t1), tol

    def _face(self, f: TopoDS_Face, index: int) -> TopoDS_Face:
        f = TopoDS.Face_s(f.Oriented(TopAbs_FORWARD))
        surface, kind = self.surfaces[index - 1]
        image = self.face_images[index - 1]
        if index in self.fit_faces:
            image, err = fit_surface(image, APPROX_FIT_SHARE * float(self.approximate))
            self.result.approximation_error = max(self.result.approximation_error, err)
            self._count(self.result.fitted_faces, kind)
        self._count(self.result.faces, kind)
        old = self.result.degrees.get(kind, (0, 0))
        self.result.degrees[kind] = (max(old[0], image.degrees[0]), max(old[1], image.degrees[1]))
        emap = shape_map(f, TopAbs_EDGE)
        uses = _edge_uses(f, emap)
        attach = []  # (new edge, its pcurve or the seam's two, tolerance, range)
        edges = []  # their indices
        for k in range(1, emap.Extent() + 1):
            e = TopoDS.Edge_s(emap.FindKey(k))
            ne, pieces, (t0, t1), tol = self.edge_data[self.emap.FindIndex(e) - 1]
            if BRep_Tool.IsClosed_s(e, f) and len(uses[k - 1]) == 1:
                # a seam of the surface bounding this face once (a piece split off a
                # closed face): the one pcurve of its side
                c = (self._pcurve(TopoDS.Edge_s(e.Oriented(uses[k - 1].pop())), f, surface, pieces, t0, t1, image),)
            elif BRep_Tool.IsClosed_s(e, f):
                c = tuple(
                    self._pcurve(TopoDS.Edge_s(e.Oriented(o)), f, surface, pieces, t0, t1, image)
                    for o in (TopAbs_FORWARD, TopAbs_REVERSED)
                )
            else:
                c = (self._pcurve(TopoDS.Edge_s(e.Oriented(TopAbs_FORWARD)), f, surface, pieces, t0, t1, image),)
            attach.append((ne, c, tol, t0, t1))
            edges.append(self.emap.FindIndex(e) - 1)
        written = image
        if (index not in self.pieces or kind in EXACT_SECTION_KINDS) and transposes(surface, face_bounds(f, surface)):
            swapped = [tuple(_swapped_pcurve(x) for x in c) for _, c, _, _, _ in attach]
            if all(x is not None for c in swapped for x in c):
                written = transposed(image)
                attach = [(ne, c, tol, t0, t1) for (ne, _, tol, t0, t1), c in zip(attach, swapped)]
                self.result.transposed += 1
        geom = make_surface(written)
        bounds = face_bounds(f, surface)
        if written is not image:
            bounds = np.array([bounds[2], bounds[3], -bounds[1], -bounds[0]])
        vbreaks = _knot_lines(written, bounds)
        if vbreaks is not None:
            _gauss_knots(geom)
        out = TopoDS_Face()
        self.builder.MakeFace(out, geom, BRep_Tool.Tolerance_s(f))
        it = TopoDS_Iterator(f, False, True)
        while it.More():
            w = it.Value()
            if w.ShapeType() != TopAbs_WIRE:
                raise GeometryError(f"face {index}: holds a {w.ShapeType().name} outside its wires")
            nw = TopoDS_Wire()
            self.builder.MakeWire(nw)
            jt = TopoDS_Iterator(w, False, True)
            while jt.More():
                e = jt.Value()
                ne = self.edge_data[self.emap.FindIndex(e) - 1][0]
                self.builder.Add(nw, ne.Oriented(e.Orientation()))
                jt.Next()
            nw.Closed(w.Closed())
            self.builder.Add(out, nw.Oriented(w.Orientation()))
            it.Next()
        for j, (ne, c, tol, t0, t1) in zip(edges, attach):
            if len(c) == 2:
                self.builder.UpdateEdge(ne, c[0], c[1], out, tol)
            else:
                self.builder.UpdateEdge(ne, c[0], out, tol)
            self.builder.Range(ne, out, t0, t1)
            if vbreaks is not None:
                self.smooth[j] = True
                for x in c:
                    self.cuts[j].extend(knot_crossings(x, t0, t1, vbreaks))
        return out

    def _pcurve(self, e, f, surface: RationalSurface, pieces, t0, t1, image: RationalSurface):
        """The edge's pcurve on the deformed face (see :mod:`ffd2step.cad.pcurves`)."""
        pc = BRep_Tool.CurveOnSurface_s(e, f, 0.0, 0.0)
        if pc is None:
            raise GeometryError("an edge without a pcurve on its face")
        f0, f1 = BRep_Tool.Range_s(e, f)
        if (f0, f1) != (t0, t1):
            raise GeometryError("an edge whose pcurve has a range of its own (not SameRange)")
        base = pc
        while isinstance(base, Geom2d_TrimmedCurve):
            base = base.BasisCurve()
        angular = surface.angular
        breaks = (surface.ubreaks, surface.vbreaks)
        edge_angular = pieces is not None and pieces.angular
        table = self.result.pcurves
        if not any(angular) and not edge_angular:
            self._count(table, "kept")
            return pc
        if pieces is None:  # degenerate: a straight segment between the mapped ends
            ends = surface.params(np.array([_xy(pc.Value(t0)), _xy(pc.Value(t1))]))
            self._count(table, "degenerate")
            hom = np.concatenate([ends, np.ones((2, 1))], -1)[None]
            return make_curve(RationalCurve(breaks=np.array([t0, t1]), coefficients=hom))
        if isinstance(base, Geom2d_Line):
            o, d = _xy(base.Location()), _xy(base.Direction())
            still = np.abs(d) <= 1e-15
            if not edge_angular and all(still[k] for k in range(2) if angular[k]):
                mapped = surface.params(o[None])[0]
                self._count(table, "mapped")
                seg = conics.line(mapped, d, t0, t1)
                return make_curve(seg)
            if edge_angular and not pieces.one_span:
                moving = [k for k in range(2) if not still[k]]
                k = moving[0] if len(moving) == 1 else -1
                # a Möbius function of the edge's arcs and the face's (not of one span)
                if k >= 0 and angular[k] and not surface.one_span[k] and abs(abs(d[k]) - 1.0) <= 1e-12:
                    other = surface.params(o[None])[0][1 - k]
                    self._count(table, "mobius")
                    return make_curve(mobius_line(pieces.breaks, breaks[k], float(o[k]), float(d[k]), other, k))
        if isinstance(base, (Geom2d_Circle, Geom2d_Ellipse)) and edge_angular and not any(angular):
            self._count(table, "conic")
            return make_curve(_curve_pieces(base, t0, t1, 2, pieces.one_span))
        if isinstance(base, (Geom2d_BSplineCurve, Geom2d_BezierCurve)) and not edge_angular:
            pcp = _curve_pieces(base, t0, t1, 2)
            hom = pcp.coefficients
            if all(np.ptp(hom[..., k] / hom[..., 2]) == 0.0 for k in range(2) if angular[k]):
                aff = hom[..., :2] / hom[..., 2:]
                mapped = surface.params(aff.reshape(-1, 2)).reshape(aff.shape)
                self._count(table, "mapped")
                coeff = np.concatenate([mapped * hom[..., 2:], hom[..., 2:]], -1)
                return make_curve(RationalCurve(breaks=pcp.breaks, coefficients=coeff))
        return self._fitted(pc, t0, t1, pieces, surface, image)

    def _fitted(self, pc, t0, t1, pieces: RationalCurve, surface: RationalSurface, image: RationalSurface):
        """A pcurve fitted to the exact map (``pcurves.fit``), its tolerance per
        coordinate the 3-D tolerance over the deformed surface's speed there."""

        def exact(sig: np.ndarray) -> np.ndarray:
            s = pieces.angles(sig) if pieces.angular else sig
            uv = np.array([_xy(pc.Value(float(x))) for x in s])
            return surface.params(uv)

        probe = exact(np.linspace(t0, t1, 33))
        h = 1e-6 * np.array([np.ptp(image.ubreaks), np.ptp(image.vbreaks)])
        speed = np.zeros(2)
        for k in range(2):
            step = np.zeros(2)
            step[k] = h[k]
            diff = image.evaluate(probe + step) - image.evaluate(probe - step)
            speed[k] = np.linalg.norm(diff, axis=1).max() / (2 * h[k])
        tol = self.fit_tol / np.maximum(speed, 1e-300) / 2.0
        cuts = pieces.breaks if pieces.angular else None
        curve, worst = fit(exact, t0, t1, tol, cuts)
        self._count(self.result.pcurves, "fitted")
        self.result.fit_error = max(self.result.fit_error, worst * self.fit_tol)
        return make_curve(curve)

    def _container(self, s: TopoDS_Shape) -> TopoDS_Shape:
        kind = s.ShapeType()
        if kind == TopAbs_FACE:
            return self.faces[self.fmap.FindIndex(s) - 1]
        if kind == TopAbs_EDGE:
            return self.edge_data[self.emap.FindIndex(s) - 1][0]
        if kind == TopAbs_VERTEX:
            return self.vertices[self.vmap.FindIndex(s) - 1]
        make = {
            TopAbs_COMPOUND: (TopoDS_Compound, self.builder.MakeCompound),
            TopAbs_COMPSOLID: (TopoDS_CompSolid, self.builder.MakeCompSolid),
            TopAbs_SOLID: (TopoDS_Solid, self.builder.MakeSolid),
            TopAbs_SHELL: (TopoDS_Shell, self.builder.MakeShell),
            TopAbs_WIRE: (TopoDS_Wire, self.builder.MakeWire),
        }
        cls, maker = make[kind]
        out = cls()
        maker(out)
        it = TopoDS_Iterator(s, False, True)
        while it.More():
            child = it.Value()
            self.builder.Add(out, self._container(child).Oriented(child.Orientation()))
            it.Next()
        out.Closed(s.Closed())
        return out


def deform_part(shape: TopoDS_Shape, lattice: Lattice, approximate: float | None = None) -> CadResult:
    """The exact image of a CAD part under a lattice: each face composed with the
    polynomial of the knot box that holds it (:func:`face_boxes`); where knot planes
    cross faces, the faces are split along them first (:mod:`.knot_split`) and each
    piece composed in its box. Refused before any work where a face is outside the
    lattice's box or its degree would be too high, unless ``approximate`` (a length)
    is given: such faces and edges are then fitted to it
    (:mod:`ffd2step.cad.approximate`) and named in the result's ``fitted``.

    Arcs are the C1 cubic chain (:mod:`ffd2step.cad.conics`); where that takes a face
    or edge above the degree and the quadratic arcs do not, the part is built with
    quadratic arcs (``quadratic_arcs`` in the result: C0 joins), before anything is
    fitted."""
    from .knot_split import split_part

    start = time.perf_counter()
    boxes = KnotBoxes(shape, lattice)
    diag = float(np.linalg.norm(np.diff(np.array(bounding_box(shape)), axis=0)))
    split = split_part(shape, lattice, boxes)
    if split is None:
        intervals = face_boxes(shape, lattice, boxes)
        rebuilt = shape
    else:
        rebuilt = split.shape
        intervals = _piece_boxes(rebuilt, lattice, boxes)
    rebuild = _rebuilt(rebuilt, boxes, intervals, FIT_REL * diag, lipschitz_bound(lattice), diag, approximate, split)
    if split is not None:
        # the input faces the fitted pieces come from, for the check
        rebuild.result.fitted_face_indices = {split.origins[i - 1] for i in rebuild.result.fitted_face_indices}
        rebuild.result.knot_split = split
    fmap = shape_map(shape, TopAbs_FACE)
    rebuild.result.input_faces = surface_kinds([TopoDS.Face_s(fmap.FindKey(i)) for i in range(1, fmap.Extent() + 1)])
    _origins(shape, rebuild.result, None if split is None else split.origins)
    rebuild.result.seconds = time.perf_counter() - start
    return rebuild.result


def _origins(shape: TopoDS_Shape, result: CadResult, pieces: list[int] | None) -> None:
    """Set ``result``'s face and solid origins: its faces are the input's in order, or
    the pieces of a split whose origins are ``pieces``; a solid is the image of the
    input solid that holds its first face's origin."""
    out_faces = shape_map(result.shape, TopAbs_FACE)
    result.face_origins = list(range(1, out_faces.Extent() + 1)) if pieces is None else list(pieces)
    if len(result.face_origins) != out_faces.Extent():
        raise InternalError(f"the deformed part has {out_faces.Extent()} faces for {len(result.face_origins)} made")
    in_faces = shape_map(shape, TopAbs_FACE)
    solid_of = np.zeros(in_faces.Extent() + 1, dtype=int)
    in_solids, out_solids = shape_map(shape, TopAbs_SOLID), shape_map(result.shape, TopAbs_SOLID)
    for i in range(1, in_solids.Extent() + 1):
        held = shape_map(in_solids.FindKey(i), TopAbs_FACE)
        solid_of[[in_faces.FindIndex(held.FindKey(k)) for k in range(1, held.Extent() + 1)]] = i
    result.solid_origins = []
    for i in range(1, out_solids.Extent() + 1):
        first = shape_map(out_solids.FindKey(i), TopAbs_FACE).FindKey(1)
        result.solid_origins.append(int(solid_of[result.face_origins[out_faces.FindIndex(first) - 1]]))


def _rebuilt(shape: TopoDS_Shape, boxes: KnotBoxes, intervals: list, fit_tol, lipschitz, diag, approximate, split):
    """The :class:`_Rebuild` of the part with the C1 arcs; else, where those are above
    the degree, with the quadratic arcs; else (still above) with the C1 arcs and the
    faces and edges above fitted to ``approximate`` (or the refusal with the quadratic
    arcs, the lowest degrees: the lattice degree it names is enough)."""
    common = (shape, boxes, intervals, fit_tol, lipschitz, diag)
    try:
        return _Rebuild(*common, split=split)
    except DegreeError as smooth_refusal:
        try:
            with conics.quadratic_arcs():
                rebuild = _Rebuild(*common, split=split)
            rebuild.result.quadratic_arcs = True
            return rebuild
        except DegreeError as lowest_refusal:
            if approximate is None:  # the faces above the degree in their lowest form
                raise lowest_refusal from smooth_refusal
        return _Rebuild(*common, approximate, split)


def _piece_boxes(shape: TopoDS_Shape, lattice: Lattice, boxes: KnotBoxes) -> list[tuple[int, int, int]]:
    """The knot interval of every face of a part split along the knot planes
    (:func:`.knot_split.piece_intervals`): a :class:`KnotPlaneError` naming the pieces
    still across a plane, an :class:`InputError` where one reaches outside the box."""
    from .knot_split import piece_intervals

    intervals = piece_intervals(shape, lattice, boxes)
    crossing = [f"face {i}" for i, box in enumerate(intervals, 1) if box is None]
    if crossing:
        shown = ", ".join(crossing[:4]) + (", ..." if len(crossing) > 4 else "")
        raise KnotPlaneError(
            f"{len(crossing)} of {len(intervals)} faces still cross a knot plane of the lattice after splitting"
            f" ({shown}): use a Bézier lattice, one knot span per axis"
        )
    outside = sum(-1 in box for box in intervals)
    if outside:
        raise InputError(f"{outside} of {len(intervals)} faces reach outside the lattice's box")
    return intervals  # type: ignore[return-value]


# --- checks -----------------------------------------------------------------------


def sample_faces(shape: TopoDS_Shape, per_face: int, seed: int = 0):
    """Points inside each face (random (u, v) in its bounds the face classifier
    puts IN), through the face's own surface: (points (n, 3), face index (n,),
    (u, v) (n, 2))."""
    rng = np.random.default_rng(seed)
    pts, idx, uvs = [], [], []
    for i, f in enumerate(faces_of(shape)):
        s = BRep_Tool.Surface_s(f)
        u0, u1, v0, v1 = BRepTools.UVBounds_s(f)
        got = 0
        for _ in range(40 * per_face):
            if got == per_face:
                break
            u, v = rng.uniform(u0, u1), rng.uniform(v0, v1)
            if BRepClass_FaceClassifier(f, gp_Pnt2d(u, v), 1e-9).State() != TopAbs_IN:
                continue
            pts.append(_xyz(s.Value(u, v)))
            idx.append(i)
            uvs.append((u, v))
            got += 1
    return np.array(pts).reshape(-1, 3), np.array(idx, dtype=np.int64), np.array(uvs).reshape(-1, 2)


#: The points sampled on an edge near its ends lie this share of its range inside
#: them: near enough that a curve's end moved off its vertex moves them, far enough
#: that the edges meeting at the vertex lie farther off than it moved.
EDGE_END_SHARE = 0.01
#: A mapped edge point lying this share of the bound from a file's edge at the
#: parameter it had on the input's is settled there (:class:`.inspection.EdgeLocator`);
#: the others are projected, so every figure is a distance to within this share.
EDGE_HINT_SHARE = 1e-3


def sample_edges(shape: TopoDS_Shape, per_edge: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points on each edge with a 3-D curve (:func:`.inspection.curved_edges`
    order) through the edge's own curve: two near its ends
    (:data:`EDGE_END_SHARE`), ``per_edge`` at random parameters between them:
    (points (n, 3), edge index (n,), parameter (n,))."""
    rng = np.random.default_rng(seed)
    pts, idx, ts = [], [], []
    near = np.array([EDGE_END_SHARE, 1.0 - EDGE_END_SHARE])
    for i, e in enumerate(curved_edges(shape)):
        t0, t1 = BRep_Tool.Range_s(e)
        curve = BRep_Tool.Curve_s(e, t0, t1)  # placed where the edge is
        shares = np.concatenate([near, rng.uniform(near[0], near[1], per_edge)])
        for t in (t0 + np.sort(shares) * (t1 - t0)).tolist():
            pts.append(_xyz(curve.Value(t)))
            idx.append(i)
            ts.append(t)
    return np.array(pts).reshape(-1, 3), np.array(idx, dtype=np.int64), np.array(ts, dtype=float)


def _edges_of_faces(shape: TopoDS_Shape, faces: set[int]) -> np.ndarray:
    """(e,) bool per edge (:func:`.inspection.curved_edges` order): whether it bounds
    one of ``faces`` (1-based, :func:`faces_of` order)."""
    held = TopTools_IndexedMapOfShape()
    for i, f in enumerate(faces_of(shape), start=1):
        if i in faces:
            TopExp.MapShapes_s(f, TopAbs_EDGE, held)
    return np.array([held.Contains(e) for e in curved_edges(shape)], dtype=bool)


def faces_in_solids(shape: TopoDS_Shape) -> np.ndarray:
    """(f,) bool per face (:func:`faces_of` order): whether a solid of the part holds it."""
    held = TopTools_IndexedMapOfShape()
    for solid in solids_of(shape):
        TopExp.MapShapes_s(solid, TopAbs_FACE, held)
    return np.array([held.Contains(f) for f in faces_of(shape)], dtype=bool)


def face_tangents(shape: TopoDS_Shape, index: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(n, 2, 3): the surface's (S_u, S_v) of face ``index`` (n,) (:func:`faces_of`
    order) at ``uv`` (n, 2), as :func:`sample_faces` gives them; zero where Open
    CASCADE cannot differentiate it."""
    faces = faces_of(shape)
    out = np.empty((len(index), 2, 3))
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    surfaces = {}
    for k, (i, (u, v)) in enumerate(zip(index.tolist(), uv.tolist())):
        if i not in surfaces:
            surfaces[i] = BRep_Tool.Surface_s(faces[i])
        try:
            surfaces[i].D1(u, v, p, du, dv)
        except Exception:  # a singular point (an offset surface's): no area element, left out
            out[k] = 0.0
            continue
        out[k, 0], out[k, 1] = du.Coord(), dv.Coord()
    return out


@dataclass(frozen=True, kw_only=True)
class PartFacts:
    """What a part is, measured the same way on the input and on the file read back
    (:func:`part_facts`).

    solids, faces : how many; free_edges : edges on one face only; free_boundaries :
    the wires they make (a face split along a knot plane splits its free edges, never
    its free boundaries); area, volume : ``BRepGProp``'s default integration
    """

    solids: int
    faces: int
    free_edges: int
    free_boundaries: int
    area: float
    volume: float


def part_facts(shape: TopoDS_Shape, diagonal: float) -> PartFacts:
    """:class:`PartFacts` of ``shape`` (free boundaries joined within 1e-6 of ``diagonal``)."""
    area, volume = area_volume(shape)
    return PartFacts(
        solids=len(subshapes(shape, TopAbs_SOLID)),
        faces=len(faces_of(shape)),
        free_edges=free_edge_count(shape),
        free_boundaries=free_boundary_count(shape, 1e-6 * diagonal),
        area=area,
        volume=volume,
    )


@dataclass(kw_only=True)
class CadCheck:
    """What the file read back is, against the input: ``file`` and ``input``, their
    :class:`PartFacts`; ``valid`` BRepCheck on the file; ``max_deviation`` the largest
    distance of the ``points`` sampled on the input's faces (mapped by the lattice)
    from the file's faces (the face search's, or for up to :data:`FAR_POINTS` points
    it found near no face the exact distance to the file; inf where more were:
    ``far_bound`` then the largest of those measured, a lower bound of how far off
    they are), ``fitted_deviation`` that of the ``fitted_points`` on faces
    whose images were fitted and on their edges (held to the approximation tolerance
    instead); ``edge_deviation`` the largest distance of the ``edge_points`` sampled on
    the input's other edges through their own curves (mapped by the lattice) from the
    file's edges (inf where one lies near none); ``faces`` the file's faces per
    surface kind; ``area_fine``, ``volume_fine`` the file's by adaptive integration,
    where asked for."""

    valid: bool
    file: PartFacts
    input: PartFacts
    max_deviation: float
    points: int
    diagonal: float
    far_bound: float = 0.0
    fitted_deviation: float = 0.0
    fitted_points: int = 0
    edge_deviation: float = 0.0
    edge_points: int = 0
    faces: dict = field(default_factory=dict)
    megabytes: float = 0.0
    area_fine: float | None = None
    volume_fine: float | None = None


def check_part(
    shape_in: TopoDS_Shape,
    path: str | os.PathLike,
    lattice: Lattice,
    per_face: int = 12,
    seed: int = 0,
    fine: float | None = None,
    back: TopoDS_Shape | None = None,
    fitted: tuple[set[int], float] | None = None,
    quadratic_arcs: bool = False,
    fitted_edges: bool = False,
    per_edge: int = 2,
) -> tuple[CadCheck, TopoDS_Shape]:
    """Read the written file back and hold it to the input (see the module docstring).
    ``fine``: also integrate area and volume adaptively to this relative error;
    ``back``: the file as already read (in the input's unit); ``fitted``: (the input
    faces, 1-based, whose images were fitted, the tolerance they were fitted to):
    their points are measured apart (``fitted_deviation``); ``quadratic_arcs``: the
    part was built with them (:func:`deform_part`), for the points' first (u, v);
    ``fitted_edges``: edges were fitted too (or may have been: a file that does not
    say), so every edge is held to the tolerance, not only those of fitted faces;
    ``per_edge``: the points sampled at random on each input edge, besides the two
    near its ends (:func:`sample_edges`)."""
    back = read_step_as(path)[0] if back is None else back
    diag = float(np.linalg.norm(np.diff(np.array(bounding_box(shape_in)), axis=0)))
    pts, fidx, uv = sample_faces(shape_in, per_face, seed)
    mapped = lattice.deform(pts)
    in_faces = faces_of(shape_in)
    locator = FaceLocator(back)
    hint_uv = np.empty_like(uv)
    swap = np.zeros(len(uv), dtype=bool)
    with conics.quadratic_arcs() if quadratic_arcs else contextlib.nullcontext():  # the parameters the file has
        for i, f in enumerate(in_faces):
            sel = fidx == i
            if sel.any():
                surface, _ = face_surface(f)
                hint_uv[sel] = surface.params(uv[sel])
                swap[sel] = transposes(surface, face_bounds(f, surface))  # as the face was written
    # (u, v) on the face as written, and as it would be the other way round
    hint_uv, other_uv = (
        np.where(swap[:, None], transposed_uv(hint_uv), hint_uv),
        np.where(swap[:, None], hint_uv, transposed_uv(hint_uv)),
    )
    pad = max(1e-6 * diag, 4.0 * fitted[1] if fitted else 0.0)
    loose = np.isin(fidx + 1, list(fitted[0])) if fitted else np.zeros(len(fidx), dtype=bool)
    if len(locator.faces) == len(in_faces):  # the same faces: each point first tried on its own
        dist = locator.distances(mapped, pad, fidx, hint_uv)
    else:  # faces split along knot planes: no face index holds; every face near a point tried
        dist = locator.distances_at(mapped, hint_uv, pad)
        far = dist > np.where(loose, fitted[1] if fitted else 0.0, CAD_POINT_REL * diag)
        if far.any():  # a piece is transposed or not by its own knots, not its face's
            dist[far] = np.minimum(dist[far], locator.distances_at(mapped[far], other_uv[far], pad))
            far = dist > np.where(loose, fitted[1] if fitted else 0.0, CAD_POINT_REL * diag)
        if far.any():  # and searched, where its (u, v) settles nothing
            dist[far] = np.minimum(dist[far], locator.distances(mapped[far], pad))
    # points the search found near no face (or gave up on): the exact distance to the
    # file of a few, which settles them where they are all
    unlocated = np.nonzero(~loose & ~np.isfinite(dist))[0][:FAR_POINTS]
    dist[unlocated] = _nearest_distances(back, mapped[unlocated])
    measured = dist[unlocated][np.isfinite(dist[unlocated])]
    settled = np.isfinite(dist[~loose]).all()  # then no bound to give
    # the edges: the input's own curves, mapped, on the file's edges (a face's
    # check cannot see an edge curve moved within the tolerance the reader gives it)
    epts, eidx, ets = sample_edges(shape_in, per_edge, seed)
    edist = EdgeLocator(back).distances(lattice.deform(epts), pad, ets, EDGE_HINT_SHARE * CAD_POINT_REL * diag)
    if not fitted:
        eloose = np.zeros(len(eidx), dtype=bool)
    elif fitted_edges:
        eloose = np.ones(len(eidx), dtype=bool)
    else:
        eloose = _edges_of_faces(shape_in, fitted[0])[eidx]
    fitted_all = np.concatenate([dist[loose], edist[eloose]])
    out = CadCheck(
        valid=is_valid(back),
        file=part_facts(back, diag),
        input=part_facts(shape_in, diag),
        max_deviation=float(dist[~loose].max()) if (~loose).any() else 0.0,
        far_bound=float(measured.max()) if len(measured) and not settled else 0.0,
        points=int((~loose).sum()),
        fitted_deviation=float(fitted_all.max()) if len(fitted_all) else 0.0,
        fitted_points=len(fitted_all),
        edge_deviation=float(edist[~eloose].max()) if (~eloose).any() else 0.0,
        edge_points=int((~eloose).sum()),
        diagonal=diag,
        faces=surface_kinds(faces_of(back)),
        megabytes=Path(path).stat().st_size / 1e6,
    )
    if fine is not None:
        out.area_fine, out.volume_fine = area_volume(back, fine)
    return out, back


#: The points the face search finds near no face whose distance to the whole file
#: is measured instead, at most (:func:`_nearest_distances`).
FAR_POINTS = 8


def _nearest_distances(shape: TopoDS_Shape, points: np.ndarray) -> np.ndarray:
    """(n,): each of ``points`` (n, 3)'s distance to ``shape``
    (``BRepExtrema_DistShapeShape`` from a vertex at it; inf where it fails)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape

    out = np.full(len(points), np.inf)
    for k, p in enumerate(np.asarray(points, dtype=float).reshape(-1, 3).tolist()):
        dist = BRepExtrema_DistShapeShape(BRepBuilderAPI_MakeVertex(gp_Pnt(*p)).Vertex(), shape)
        if dist.IsDone():
            out[k] = dist.Value()
    return out


def solids_of(shape: TopoDS_Shape) -> list:
    """The part's solids, in explorer order."""
    return [TopoDS.Solid_s(s) for s in subshapes(shape, TopAbs_SOLID)]


def solids_and_shells(shape: TopoDS_Shape) -> tuple[int, int]:
    """How many solids and shells a shape holds."""
    return len(subshapes(shape, TopAbs_SOLID)), len(subshapes(shape, TopAbs_SHELL))


def write_part(
    result: CadResult,
    path: str | os.PathLike,
    name: str | None = "deformed",
    schema: str = "AP214",
    unit: Unit | str = Unit.MM,
    file_name: str | None = None,
    names: PartNames | None = None,
    colours: Colours | None = None,
    descriptions: list[str] | None = None,
) -> None:
    """The deformed part as STEP (``write_step``: 17 significant digits), its numbers
    in ``unit``; ``file_name`` the name recorded in the header; ``names`` the input's
    product names and assemblies (``name`` then renames the top product; None keeps
    the input's); ``colours`` the input's (in its numbering), given to the images of
    its solids and faces (written with ``names`` only: the document writer's);
    ``descriptions`` the header's FILE_DESCRIPTION strings (what it was made from:
    :mod:`ffd2step.io.provenance`)."""
    if name is None:
        name = names.name if names is not None and names.name else "deformed"
    if colours is not None:
        colours = colours.moved(result.solid_origins, result.face_origins)
    write_step(
        result.shape,
        path,
        name,
        schema=schema,
        unit=unit,
        file_name=file_name,
        names=names,
        colours=colours,
        descriptions=descriptions,
    )


__all__ = [
    "CadCheck",
    "PartFacts",
    "CadResult",
    "KnotBoxes",
    "check_part",
    "deform_part",
    "face_boxes",
    "face_surface",
    "make_curve",
    "make_surface",
    "part_bounds",
    "read_part",
    "sample_faces",
    "solids_and_shells",
    "write_part",
]


def pcurve_deviations(
    shape: TopoDS_Shape,
    samples: int = 23,
    emap: TopTools_IndexedMapOfShape | None = None,
    validate_above: float | None = None,
) -> np.ndarray:
    """(k, 3): for every edge of every face (seams twice), the face index, the edge's
    index (in ``emap``, by default ``TopExp::MapShapes`` order) and the largest distance
    between the edge's 3-D curve and its pcurve on the face's surface at ``samples``
    parameters; with ``validate_above``, where that is above this share of the edge's
    tolerance, the larger of it and ``BRepLib_ValidateEdge``'s estimate."""
    if emap is None:
        emap = shape_map(shape, TopAbs_EDGE)
    rows = []
    for i, f in enumerate(faces_of(shape)):
        f = TopoDS.Face_s(f.Oriented(TopAbs_FORWARD))
        s = BRep_Tool.Surface_s(f)
        fe = shape_map(f, TopAbs_EDGE)
        for k in range(1, fe.Extent() + 1):
            e = TopoDS.Edge_s(fe.FindKey(k))
            if BRep_Tool.Degenerated_s(e):
                continue
            c = BRep_Tool.Curve_s(e, 0.0, 0.0)
            t0, t1 = BRep_Tool.Range_s(e)
            ts = np.linspace(t0, t1, samples)
            for o in (TopAbs_FORWARD, TopAbs_REVERSED) if BRep_Tool.IsClosed_s(e, f) else (TopAbs_FORWARD,):
                pc = BRep_Tool.CurveOnSurface_s(TopoDS.Edge_s(e.Oriented(o)), f, 0.0, 0.0)
                dev = 0.0
                for t in ts.tolist():
                    q = pc.Value(t)
                    dev = max(dev, s.Value(q.X(), q.Y()).Distance(c.Value(t)))
                if validate_above is not None and dev > validate_above * BRep_Tool.Tolerance_s(e):
                    on = Adaptor3d_CurveOnSurface(Geom2dAdaptor_Curve(pc, t0, t1), GeomAdaptor_Surface(s))
                    check = BRepLib_ValidateEdge(GeomAdaptor_Curve(c, t0, t1), on, True)
                    check.Process()
                    dev = max(dev, check.GetMaxDistance())
                rows.append((i, emap.FindIndex(e) - 1, dev))
    return np.array(rows).reshape(-1, 3)


def faces_in_one_box(shape: TopoDS_Shape, lattice: Lattice) -> dict:
    """Per surface kind, [faces inside one knot box of the lattice, faces]
    (:meth:`KnotBoxes.interval`: a face's bounding box meets no knot plane in its
    interior, to :data:`KNOT_BOX_REL` of the part's diagonal)."""
    boxes = KnotBoxes(shape, lattice)
    out: dict = {}
    for f in faces_of(shape):
        row = out.setdefault(surface_kind(f), [0, 0])
        row[0] += int(boxes.interval(f) is not None)
        row[1] += 1
    return out
