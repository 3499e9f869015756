"""A CAD part's faces split along the knot planes of a lattice that cross them, by
Open CASCADE's splitter (docs/design.md, "CAD parts"): after it every face lies in
one knot box, where the lattice is one polynomial, and is composed as any other.

The knot planes are world planes (the lattice's frame is affine). The part's shells
(not its solids: a solid would be split into several) and its loose faces are the
splitter's arguments, bounded planar faces on the knot planes its tools; every solid
is rebuilt from its shells' images, inner shells and orientations kept, one solid
per input solid. Plane-plane and plane-quadric sections are exact lines and conics;
a plane across a B-spline face gets Open CASCADE's approximation, its tolerance
recorded (:class:`Split`); across a torus or a surface of revolution the
approximation is made anew on the true section, C2 (:func:`_smooth_sections`).

A torus or sphere face with arcs both ways (a whole ring, a ball with holes at its
poles: knots inside it in u and v) is split along its own u-arcs too, by edges on
its u-iso lines (:func:`arc_cuts`): Open CASCADE's default integration converges
slowly on a face with u-knots inside it that cannot be transposed (docs/design.md,
"CAD parts").

Owns: :func:`crossing_planes`, :func:`arc_cuts`, :func:`split_part`,
:func:`piece_intervals`, :class:`Split`. Layer ``occ_impl``: may import base,
``geometry``, ``cad`` and OCP.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from OCP.BOPAlgo import BOPAlgo_GlueOff, BOPAlgo_Splitter
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace
from OCP.BRepClass import BRepClass_FaceClassifier
from OCP.BRepLib import BRepLib
from OCP.BRepTools import BRepTools
from OCP.BSplCLib import BSplCLib
from OCP.Geom import (
    Geom_BezierCurve,
    Geom_BSplineCurve,
    Geom_Hyperbola,
    Geom_Parabola,
    Geom_RectangularTrimmedSurface,
    Geom_SphericalSurface,
    Geom_SurfaceOfRevolution,
    Geom_ToroidalSurface,
    Geom_TrimmedCurve,
)
from OCP.Geom2dAPI import Geom2dAPI_PointsToBSpline
from OCP.GeomAbs import GeomAbs_C2
from OCP.GeomAPI import GeomAPI_PointsToBSpline, GeomAPI_ProjectPointOnSurf
from OCP.GeomConvert import GeomConvert, GeomConvert_ApproxCurve
from OCP.GeomLProp import GeomLProp_SLProps
from OCP.gp import gp_Ax3, gp_Dir, gp_Pln, gp_Pnt, gp_Pnt2d, gp_Vec
from OCP.Message import Message_Gravity
from OCP.ShapeFix import ShapeFix_ShapeTolerance
from OCP.TColgp import TColgp_Array1OfPnt, TColgp_Array1OfPnt2d
from OCP.TColStd import TColStd_Array1OfReal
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
)
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape, TopTools_IndexedMapOfShape, TopTools_ListOfShape

from ..cad.conics import MAX_PIECE_ANGLE
from ..errors import KnotPlaneError
from ..geometry.lattice import Lattice
from ..tolerances import OCC_CONFUSION, TOLERANCE_MARGIN
from .inspection import shape_map, surface_kind

if TYPE_CHECKING:
    from .cad import KnotBoxes

#: The tool planes reach this many part diagonals from the part's centre.
PLANE_REACH = 1.0
#: The splitter's warnings this module settles itself: the orientation of a face's
#: pieces, taken from their normals (:func:`_oriented_piece`).
SETTLED_WARNINGS = ("BOPAlgo_AlertUnableToOrientTheShape",)
#: A piece's boundary may reach past its knot plane by this many of its edges'
#: tolerances (the section's own tolerance, Open CASCADE's).
PIECE_TOLERANCES = 2.0
#: The largest degree of a section edge's B-spline: the composition multiplies it by
#: up to the lattice's total degree (degree 3 under a degree-2 lattice: 18).
SECTION_DEGREE = 3
#: At most this many spans when a section B-spline is approximated again.
SECTION_SEGMENTS = 200
#: (u, v) grid per axis searched for a point inside a piece.
_INSIDE_GRID = 17
#: A section B-spline made anew (:func:`_smooth_sections`): points on the true
#: section at this many equal steps of the splitter's parameter, fitted in 3-D to
#: this share of the part's diagonal, in (u, v) to :data:`SECTION_FIT_UV`.
SECTION_SAMPLES = 200
SECTION_FIT_REL = 1e-9
SECTION_FIT_UV = 1e-12
#: The faces whose B-spline sections are made anew (tori, surfaces of revolution).
#: Not a B-spline face's: its sections, approximated again (:func:`_rational_sections`)
#: and cut at their knots in the rebuild, integrated better as they were (the Dragon
#: under a 4x4x4 lattice: 5.0e-11 of the volume, made anew 1.1e-10; FreeCAD's
#: ``check(True)`` clean either way).
SMOOTHED_SECTION_KINDS = frozenset({"ToroidalSurface", "SurfaceOfRevolution"})
#: Newton steps onto the section from the splitter's (u, v) (it is within its
#: tolerance already: two or three steps settle it to rounding), and the largest
#: residual off the plane they may leave, of the diagonal.
SECTION_NEWTON = 6
SECTION_NEWTON_REL = 1e-12


@dataclass(kw_only=True)
class Split:
    """What :func:`split_part` made.

    shape : the part with its faces split (its solids, shells and loose faces as the
        input's, in the same order)
    planes : the knot planes used, (axis, local value) each
    split : per surface kind, [input faces split, pieces they became]
    section_edges : per curve kind of the new edges on the knot planes, [count,
        largest tolerance]; a ``BSplineCurve`` there is Open CASCADE's approximation
    section_kinds : (e,) the curve kind of each section edge
    arc_split : input faces split along their own u-arcs (:func:`arc_cuts`)
    lowered : section B-splines re-approximated at a lower degree
        (:func:`_rational_sections`)
    smoothed : the section B-splines made anew on the true section
        (:func:`_smooth_sections`), 1-based in ``shape``'s ``TopExp::MapShapes`` order
    origins : per face of ``shape`` (``TopExp::MapShapes`` order), the input face it
        is a piece of (1-based, the input's order)
    seconds : time to split
    """

    shape: TopoDS_Shape
    planes: list = field(default_factory=list)
    split: dict = field(default_factory=dict)
    section_edges: dict = field(default_factory=dict)
    section_kinds: list = field(default_factory=list)
    arc_split: int = 0
    lowered: int = 0
    smoothed: frozenset = frozenset()
    origins: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def pieces(self) -> frozenset:
        """The faces of ``shape`` (1-based) that are pieces of an input face split in two
        or more."""
        made = np.bincount(self.origins)
        return frozenset(i for i, o in enumerate(self.origins, 1) if made[o] > 1)


def frame_bounds(shape: TopoDS_Shape, lattice: Lattice) -> np.ndarray:
    """(2, 3): the bounds of a face or edge in the lattice's local coordinates, tight
    for any affine frame: local coordinate a is ``d_a . (p - origin)``, ``d_a`` the
    frame's inverse's column a, so its range is the shape's own bounding box
    (``BRepBndLib::AddOptimal``, no tolerances) along ``d_a``, the shape moved by a
    rotation taking ``d_a`` to x. The identity frame: :func:`.cad._local_bounds`."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib
    from OCP.gp import gp_Trsf
    from OCP.TopLoc import TopLoc_Location

    from .cad import _local_bounds

    frame = lattice.frame
    if frame.is_identity:
        return _local_bounds(shape, lattice)
    inverse = frame.inverse
    out = np.empty((2, 3))
    for a in range(3):
        d = inverse[:, a]
        length = float(np.linalg.norm(d))
        e1 = d / length
        e2 = np.cross(e1, np.eye(3)[int(np.argmin(np.abs(e1)))])
        e2 /= np.linalg.norm(e2)
        rot = np.array([e1, e2, np.cross(e1, e2)])
        trsf = gp_Trsf()
        trsf.SetValues(*rot[0].tolist(), 0.0, *rot[1].tolist(), 0.0, *rot[2].tolist(), 0.0)
        box = Bnd_Box()
        BRepBndLib.AddOptimal_s(shape.Moved(TopLoc_Location(trsf)), box, False, False)
        x0, _, _, x1, _, _ = box.Get()
        shift = float(np.dot(d, frame.origin))
        out[:, a] = (length * x0 - shift, length * x1 - shift)
    return out


def crossing_planes(shape: TopoDS_Shape, lattice: Lattice, boxes: KnotBoxes) -> list[tuple[int, float]]:
    """The knot planes (axis, local value) that cross the interior of some face's
    bounding box (``boxes``: the part's :class:`.cad.KnotBoxes`), sorted; empty for a
    Bézier lattice."""
    inner = [b[1:-1] for b in boxes.breaks]
    if not any(len(b) for b in inner):
        return []
    found: set[tuple[int, float]] = set()
    fmap = shape_map(shape, TopAbs_FACE)
    for i in range(1, fmap.Extent() + 1):
        bounds = frame_bounds(fmap.FindKey(i), lattice)
        for a in range(3):
            hit = inner[a][(inner[a] > bounds[0, a] + boxes.eps[a]) & (inner[a] < bounds[1, a] - boxes.eps[a])]
            found.update((a, float(c)) for c in hit)
    return sorted(found)


#: The surfaces split along their u-arcs where they have arcs both ways: their
#: u-iso lines are circles, exact edges (a sphere's meridians, a torus's tube).
ARC_SPLIT_KINDS = (Geom_SphericalSurface, Geom_ToroidalSurface)
#: The largest u-range of a piece of a sphere face reaching a pole, or of a surface
#: of revolution with knots in v or reaching its axis: a half turn, its u one span
#: (:func:`.cad.face_surface`). Two halves meet at a pole; four quarters meeting
#: there made FreeCAD 0.20's ``check(True)`` find a self-intersection on a deformed
#: whole sphere (two halves: clean).
POLE_PIECE_ANGLE = np.pi


def _spline_profile(surface: Geom_SurfaceOfRevolution) -> bool:
    """Whether a surface of revolution turns a B-spline or Bézier profile (the ones its
    cut into halves was measured on; a circle profile's u-iso edges, on a v-range
    shifted by a period, were not used by the splitter)."""
    c = surface.BasisCurve()
    while isinstance(c, Geom_TrimmedCurve):
        c = c.BasisCurve()
    return isinstance(c, (Geom_BSplineCurve, Geom_BezierCurve))


def _degenerate_edge(face: TopoDS_Face) -> bool:
    """Whether the face has a degenerate edge (a pole, an apex)."""
    edges = shape_map(face, TopAbs_EDGE)
    return any(BRep_Tool.Degenerated_s(TopoDS.Edge_s(edges.FindKey(k))) for k in range(1, edges.Extent() + 1))


def arc_cuts(shape: TopoDS_Shape) -> tuple[list[TopoDS_Edge], int]:
    """Edges on u-iso lines cutting each sphere or torus face of ``shape`` that has
    knots of its rational form (:func:`.cad.face_surface`) inside it both in u and
    in v into equal pieces of at most a quarter turn in u: each piece then has one
    arc in u (its range padded stays within :data:`.conics.ARC_SLACK`) and its knots
    in v only, the case Open CASCADE's default integration converges on, and keeps
    its (u, v). A sphere face reaching a pole, or a surface of revolution of a spline
    profile knotted both ways or reaching its axis, with knots in u is cut into
    pieces of at most :data:`POLE_PIECE_ANGLE` instead, each with its u as one span.
    Returns (the edges, how many faces they cut)."""
    from ..cad.transpose import knotted
    from .cad import face_bounds, face_surface, reaches_pole

    edges: list[TopoDS_Edge] = []
    faces = 0
    fmap = shape_map(shape, TopAbs_FACE)
    for i in range(1, fmap.Extent() + 1):
        f = TopoDS.Face_s(fmap.FindKey(i))
        s = BRep_Tool.Surface_s(f)
        basis = s.BasisSurface() if isinstance(s, Geom_RectangularTrimmedSurface) else s
        revolved = isinstance(basis, Geom_SurfaceOfRevolution) and _spline_profile(basis)
        if not (revolved or isinstance(basis, ARC_SPLIT_KINDS)):
            continue
        u0, u1, v0, v1 = BRepTools.UVBounds_s(f)
        surface, _ = face_surface(f)
        bounds = face_bounds(f, surface)
        in_u, in_v = knotted(surface, bounds)
        both = in_u and in_v
        at_pole = isinstance(basis, Geom_SphericalSurface) and reaches_pole(v0, v1)
        if at_pole or (revolved and (both or _degenerate_edge(f))):
            if not in_u:
                continue  # its u one span already, or one arc
            piece = POLE_PIECE_ANGLE
        elif both and not revolved:
            piece = MAX_PIECE_ANGLE
        else:
            continue
        m = int(np.ceil((u1 - u0) / piece - 1e-9))
        for k in range(1, m):
            iso = s.UIso(u0 + (u1 - u0) * k / m)
            # a face's v-range may pass its profile's domain by rounding (a B-spline's)
            lo, hi = (v0, v1) if iso.IsPeriodic() else (max(v0, iso.FirstParameter()), min(v1, iso.LastParameter()))
            edges.append(BRepBuilderAPI_MakeEdge(Geom_TrimmedCurve(iso, lo, hi)).Edge())
        faces += 1
    return edges, faces


def plane_face(lattice: Lattice, axis: int, value: float, centre: np.ndarray, reach: float) -> TopoDS_Face:
    """A square face on the world plane of local coordinate ``axis`` = ``value``,
    centred at the foot of ``centre`` (3,) on it, ``reach`` from it each way."""
    frame = lattice.frame
    local = frame.to_local(centre[None])[0]
    local[axis] = value
    b, c = (axis + 1) % 3, (axis + 2) % 3
    corners = np.array([local, local, local])
    corners[1, b] += 1.0
    corners[2, c] += 1.0
    w = frame.to_world(corners)
    normal = np.cross(w[1] - w[0], w[2] - w[0])
    origin = centre - normal * np.dot(centre - w[0], normal) / np.dot(normal, normal)
    ax = gp_Ax3(gp_Pnt(*origin.tolist()), gp_Dir(*normal.tolist()))
    maker = BRepBuilderAPI_MakeFace(gp_Pln(ax), -reach, reach, -reach, reach)
    return maker.Face()


def _alerts(splitter: BOPAlgo_Splitter, gravity) -> list[str]:
    report = splitter.GetReport()
    out = []
    for alert in report.GetAlerts(gravity):
        out.append(alert.GetMessageKey())
    return out


def _crossing_faces(shape: TopoDS_Shape, boxes: KnotBoxes, planes: list, arc_split: int = 0) -> str:
    """The faces a knot plane crosses, named (the first four), and how many faces are
    cut along their arcs (:func:`arc_cuts`), for an error."""
    fmap = shape_map(shape, TopAbs_FACE)
    names = []
    for i in range(1, fmap.Extent() + 1):
        f = TopoDS.Face_s(fmap.FindKey(i))
        if boxes.interval(f) is None:
            names.append(f"face {i} ({surface_kind(f)})")
    shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
    arcs = f"; {arc_split} sphere, torus or revolution faces cut along their arcs" if arc_split else ""
    return f"{len(names)} of {fmap.Extent()} faces across {len(planes)} knot planes: {shown}{arcs}"


def split_part(shape: TopoDS_Shape, lattice: Lattice, boxes: KnotBoxes) -> Split | None:
    """The part with its faces split along the knot planes that cross them
    (:func:`crossing_planes`) and along the arcs of :func:`arc_cuts`, None where
    neither cuts any. A :class:`KnotPlaneError`
    where Open CASCADE's splitter reports an error or a warning (but those of
    :data:`SETTLED_WARNINGS`), deletes a face or leaves a piece it cannot orient."""
    start = time.perf_counter()
    planes = crossing_planes(shape, lattice, boxes)
    arcs, arc_split = arc_cuts(shape)
    if not planes and not arcs:
        return None
    from .cad import part_bounds

    bounds = part_bounds(shape)
    centre = bounds.mean(axis=0)
    reach = PLANE_REACH * float(np.linalg.norm(bounds[1] - bounds[0])) + 1.0
    arguments, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    shells = shape_map(shape, TopAbs_SHELL)
    for i in range(1, shells.Extent() + 1):
        arguments.Append(shells.FindKey(i))
    for face in _loose_faces(shape):
        arguments.Append(face)
    for axis, value in planes:
        tools.Append(plane_face(lattice, axis, value, centre, reach))
    for edge in arcs:
        tools.Append(edge)
    splitter = BOPAlgo_Splitter()
    splitter.SetArguments(arguments)
    splitter.SetTools(tools)
    splitter.SetRunParallel(False)
    splitter.SetGlue(BOPAlgo_GlueOff)
    splitter.SetNonDestructive(True)
    splitter.Perform()
    if splitter.HasErrors():
        where = _crossing_faces(shape, boxes, planes, arc_split)
        raise KnotPlaneError(
            f"Open CASCADE's splitter failed on the part's knot planes ({where}):"
            f" {', '.join(_alerts(splitter, Message_Gravity.Message_Fail)) or 'no result'}"
        )
    warned = [w for w in _alerts(splitter, Message_Gravity.Message_Warning) if w not in SETTLED_WARNINGS]
    if warned:
        where = _crossing_faces(shape, boxes, planes, arc_split)
        raise KnotPlaneError(f"Open CASCADE's splitter warned on the part's knot planes ({where}): {', '.join(warned)}")
    out = Split(shape=_image(shape, splitter), planes=planes, arc_split=arc_split)
    out.origins = _origins(shape, splitter, out.shape)
    section = _section_edges(shape, splitter, out.shape)
    _statistics(shape, splitter, section, out)
    smoothed = _smooth_sections(out.shape, section, out.planes, lattice, float(np.linalg.norm(bounds[1] - bounds[0])))
    edges = shape_map(out.shape, TopAbs_EDGE)
    out.smoothed = frozenset(edges.FindIndex(e) for e in smoothed)
    out.lowered = _rational_sections(section)  # the rest (the sections made anew are cubics)
    _tolerances(section, out)
    out.seconds = time.perf_counter() - start
    return out


def _origins(shape: TopoDS_Shape, splitter: BOPAlgo_Splitter, split: TopoDS_Shape) -> list[int]:
    """Per face of ``split``, the face of ``shape`` it is a piece of (1-based)."""
    before, after = shape_map(shape, TopAbs_FACE), shape_map(split, TopAbs_FACE)
    out = [0] * after.Extent()
    for i in range(1, before.Extent() + 1):
        for piece in _images(before.FindKey(i), splitter):
            j = after.FindIndex(piece)
            if j:
                out[j - 1] = i
    if 0 in out:
        raise KnotPlaneError(f"{out.count(0)} faces of the split part come from no face of the input")
    return out


def _loose_faces(shape: TopoDS_Shape) -> list[TopoDS_Face]:
    """The faces in no shell."""
    in_shells = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_FACE, TopAbs_SHELL, in_shells)
    return [
        TopoDS.Face_s(in_shells.FindKey(i))
        for i in range(1, in_shells.Extent() + 1)
        if in_shells.FindFromIndex(i).Size() == 0
    ]


def _images(s: TopoDS_Shape, splitter: BOPAlgo_Splitter) -> list[TopoDS_Shape]:
    if splitter.IsDeleted(s):
        raise KnotPlaneError(f"Open CASCADE's splitter deleted a {s.ShapeType().name.removeprefix('TopAbs_')}")
    got = list(splitter.Modified(s))
    return got or [s]


def _normal(face: TopoDS_Face, p: np.ndarray) -> np.ndarray | None:
    """(3,) the face's outward normal (its orientation taken into account) at the foot
    of ``p`` (3,) on its surface, None where the surface has none there."""
    s = BRep_Tool.Surface_s(face)
    proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*p.tolist()), s)
    if proj.NbPoints() == 0:
        return None
    u, v = proj.LowerDistanceParameters()
    props = GeomLProp_SLProps(s, u, v, 1, 1e-12)
    if not props.IsNormalDefined():
        return None
    n = props.Normal()
    out = np.array([n.X(), n.Y(), n.Z()])
    return -out if face.Orientation() == TopAbs_REVERSED else out


def _oriented_piece(piece: TopoDS_Face, face: TopoDS_Face) -> TopoDS_Face:
    """A piece of ``face`` oriented as ``face`` (as it is in its shell): by their normals
    at a point inside the piece (the splitter's own orientation of the pieces is not
    always settled: its warning ``UnableToOrientTheShape`` on a sphere's pieces)."""
    p = inside_point(piece)
    n0 = None if p is None else _normal(TopoDS.Face_s(piece.Oriented(TopAbs_FORWARD)), p)
    n1 = None if p is None else _normal(face, p)
    if n0 is None or n1 is None or abs(float(np.dot(n0, n1))) < 0.5:
        raise KnotPlaneError(f"a piece of a {surface_kind(face)} face split along a knot plane could not be oriented")
    return TopoDS.Face_s(piece.Oriented(TopAbs_FORWARD if np.dot(n0, n1) > 0 else TopAbs_REVERSED))


def _shell(shell: TopoDS_Shape, splitter: BOPAlgo_Splitter) -> TopoDS_Shell:
    """A shell of the split faces: each face's pieces, in the face's place and orientation."""
    builder = BRep_Builder()
    out = TopoDS_Shell()
    builder.MakeShell(out)
    it = TopoDS_Iterator(shell, False, True)
    while it.More():
        face = it.Value()
        pieces = _images(face, splitter)
        if len(pieces) == 1 and pieces[0].IsSame(face):
            builder.Add(out, face)
        else:
            for piece in pieces:
                builder.Add(out, _oriented_piece(TopoDS.Face_s(piece), TopoDS.Face_s(face)))
        it.Next()
    out.Closed(shell.Closed())
    return TopoDS.Shell_s(out.Oriented(shell.Orientation()))


def _image(s: TopoDS_Shape, splitter: BOPAlgo_Splitter) -> TopoDS_Shape:
    """A container rebuilt from its children's images (:func:`_shell`; a loose face's
    pieces oriented as the face), in the input's order and orientations."""
    kind = s.ShapeType()
    if kind == TopAbs_SHELL:
        return _shell(s, splitter)
    if kind not in (TopAbs_COMPOUND, TopAbs_COMPSOLID, TopAbs_SOLID):
        return s
    builder = BRep_Builder()
    out = {TopAbs_COMPOUND: TopoDS_Compound, TopAbs_COMPSOLID: TopoDS_CompSolid, TopAbs_SOLID: TopoDS_Solid}[kind]()
    {TopAbs_COMPOUND: builder.MakeCompound, TopAbs_COMPSOLID: builder.MakeCompSolid, TopAbs_SOLID: builder.MakeSolid}[
        kind
    ](out)
    it = TopoDS_Iterator(s, False, True)
    while it.More():
        child = it.Value()
        if child.ShapeType() == TopAbs_FACE:
            for piece in _images(child, splitter):
                builder.Add(out, _oriented_piece(TopoDS.Face_s(piece), TopoDS.Face_s(child)))
        else:
            builder.Add(out, _image(child, splitter))
        it.Next()
    out.Closed(s.Closed())
    return out.Oriented(s.Orientation())


def _section_edges(shape: TopoDS_Shape, splitter: BOPAlgo_Splitter, split: TopoDS_Shape):
    """The new edges on the knot planes: those the input's faces generated (their
    sections with the tool planes) that are in the split part."""
    fmap = shape_map(shape, TopAbs_FACE)
    edges = shape_map(split, TopAbs_EDGE)
    out = TopTools_IndexedMapOfShape()
    for i in range(1, fmap.Extent() + 1):
        for e in splitter.Generated(fmap.FindKey(i)):
            if e.ShapeType() == TopAbs_EDGE and edges.Contains(e):
                out.Add(e)
    return out


def _statistics(shape: TopoDS_Shape, splitter: BOPAlgo_Splitter, section, out: Split) -> None:
    """Faces split per kind, and the section edges per curve kind (as the splitter
    made them) with their largest tolerance."""
    fmap = shape_map(shape, TopAbs_FACE)
    for i in range(1, fmap.Extent() + 1):
        f = TopoDS.Face_s(fmap.FindKey(i))
        n = len(_images(f, splitter))
        if n > 1:
            row = out.split.setdefault(surface_kind(f), [0, 0])
            row[0] += 1
            row[1] += n
    for k in range(1, section.Extent() + 1):
        e = TopoDS.Edge_s(section.FindKey(k))
        kind = BRepAdaptor_Curve(e).GetType().name.removeprefix("GeomAbs_")
        row = out.section_edges.setdefault(kind, [0, 0.0])
        row[0] += 1
        out.section_kinds.append(kind)


def _tolerances(section, out: Split) -> None:
    """The largest tolerance per curve kind of :func:`_statistics`, once the
    sections are final (:func:`_rational_sections`)."""
    for k in range(1, section.Extent() + 1):
        e = TopoDS.Edge_s(section.FindKey(k))
        kind = out.section_kinds[k - 1]
        row = out.section_edges[kind]
        row[1] = max(row[1], BRep_Tool.Tolerance_s(e))


def _rational_sections(section: TopTools_IndexedMapOfShape) -> int:
    """Section edges whose curves the composition cannot take as they are, given new
    ones: a hyperbola or parabola (a plane along a cone's axis) the same curve as an
    exact rational B-spline (``GeomConvert``: a hyperbola in its own parameter is not
    rational), its pcurves re-made to the new parameter by ``BRepLib::SameParameter``;
    a B-spline (Open CASCADE's approximation of a plane across a B-spline face) above
    degree :data:`SECTION_DEGREE` approximated again at that degree on the same
    parameter (``GeomConvert_ApproxCurve``), its tolerance raised by the new error (the
    composition multiplies a curve's degree by up to the lattice's total degree).
    Returns how many B-splines were lowered."""
    builder = BRep_Builder()
    lowered = 0
    for k in range(1, section.Extent() + 1):
        e = TopoDS.Edge_s(section.FindKey(k))
        curve = None if BRep_Tool.Degenerated_s(e) else BRep_Tool.Curve_s(e, 0.0, 0.0)
        while isinstance(curve, Geom_TrimmedCurve):
            curve = curve.BasisCurve()
        t0, t1 = BRep_Tool.Range_s(e)
        tol = BRep_Tool.Tolerance_s(e)
        if isinstance(curve, (Geom_Hyperbola, Geom_Parabola)):
            bs = GeomConvert.CurveToBSplineCurve_s(Geom_TrimmedCurve(curve, t0, t1))
            builder.UpdateEdge(e, bs, tol)
            builder.Range(e, bs.FirstParameter(), bs.LastParameter(), True)
            builder.SameRange(e, False)
        elif isinstance(curve, Geom_BSplineCurve) and curve.Degree() > SECTION_DEGREE:
            approx = GeomConvert_ApproxCurve(
                Geom_TrimmedCurve(curve, t0, t1), tol, GeomAbs_C2, SECTION_SEGMENTS, SECTION_DEGREE
            )
            if not approx.HasResult():
                raise KnotPlaneError("a section edge across a B-spline face could not be approximated again")
            tol = tol + approx.MaxError()
            builder.UpdateEdge(e, approx.Curve(), tol)
            lowered += 1
        else:
            continue
        builder.SameParameter(e, False)
        BRepLib.SameParameter_s(e, tol)
        if not BRep_Tool.SameParameter_s(e):
            raise KnotPlaneError("a section edge could not be given a curve the composition reads")
    return lowered


def _section_plane(points: np.ndarray, tol: float, lattice: Lattice, planes: list) -> tuple[int, float] | None:
    """The knot plane (axis, local value) of ``planes`` that ``points`` (n, 3) lie on
    within ``tol`` (a length); None for none (a section with an arc cut's edge)."""
    local = lattice.frame.to_local(points)
    gradient = lattice.frame.inverse  # column a: the world gradient of local coordinate a
    for axis, value in planes:
        if np.abs(local[:, axis] - value).max() <= tol * np.linalg.norm(gradient[:, axis]):
            return axis, value
    return None


def _onto_section(
    surface: BRepAdaptor_Surface, uv: np.ndarray, lattice: Lattice, planes: list
) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) float (u, v) near the section of ``surface`` by one knot plane, or the
    point where two meet it -> (n, 2) on it, and (n,) the planes' largest residual
    there (a length): Newton's steps on the planes' local coordinates, each the
    shortest in 3-D (the surface's metric), so a point moves across the section, not
    along it."""
    frame = lattice.frame
    gradient = lattice.frame.inverse  # column a: the world gradient of local coordinate a
    axes = [axis for axis, _ in planes]
    values = np.array([value for _, value in planes])
    rows = gradient[:, axes].T  # (k, 3)
    scale = np.linalg.norm(rows, axis=1)  # local units per length
    out = np.array(uv, dtype=float)
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()

    def derivatives(uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # (n, 3) points, (n, 3, 2) S_u, S_v
        pts, jac = np.empty((len(uv), 3)), np.empty((len(uv), 3, 2))
        for i, (u, v) in enumerate(uv.tolist()):
            surface.D1(u, v, p, du, dv)
            pts[i], jac[i, :, 0], jac[i, :, 1] = p.Coord(), du.Coord(), dv.Coord()
        return pts, jac

    for _ in range(SECTION_NEWTON):
        pts, jac = derivatives(out)
        g = frame.to_local(pts)[:, axes] - values  # (n, k)
        a = rows @ jac  # (n, k, 2)
        metric = np.linalg.pinv(np.swapaxes(jac, 1, 2) @ jac)  # at a pole S_u = 0: the residual says if it settles
        at = metric @ np.swapaxes(a, 1, 2)  # (n, 2, k)
        out -= (at @ np.linalg.pinv(a @ at) @ g[..., None])[..., 0]
    pts = np.array([surface.Value(u, v).Coord() for u, v in out.tolist()])
    residual = np.max(np.abs(frame.to_local(pts)[:, axes] - values) / scale, axis=1)
    return out, residual


def _smooth_sections(shape: TopoDS_Shape, section, planes: list, lattice: Lattice, diag: float) -> list[TopoDS_Edge]:
    """Make the B-spline section edges on tori and surfaces of revolution
    (:data:`SMOOTHED_SECTION_KINDS`) anew (:func:`_remade_section`), in place, their
    vertices' tolerances raised where the new ends need it. The splitter's are
    degree-5 B-splines, C1 at their knots, 5.5e-7 off a torus, and their pcurves take
    that parameter, which Open CASCADE's default integration converges on slowly
    (docs/design.md, "CAD parts"). Returns the edges made anew."""
    faces_of_edge = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, faces_of_edge)
    builder = BRep_Builder()
    made = []
    for k in range(1, section.Extent() + 1):
        e = TopoDS.Edge_s(section.FindKey(k))
        curve = None if BRep_Tool.Degenerated_s(e) else BRep_Tool.Curve_s(e, 0.0, 0.0)
        if not isinstance(curve, Geom_BSplineCurve) or not faces_of_edge.Contains(e):
            continue
        faces = [TopoDS.Face_s(f) for f in faces_of_edge.FindFromKey(e)]
        if any(BRep_Tool.IsClosed_s(e, f) for f in faces):
            continue  # a seam: two pcurves on one face
        if surface_kind(faces[0]) not in SMOOTHED_SECTION_KINDS:
            continue
        remade = _remade_section(e, curve, faces, planes, lattice, diag)
        if remade is None:
            continue
        new_pcurve, new_curve, tol = remade
        t0, t1 = BRep_Tool.Range_s(e)
        builder.UpdateEdge(e, new_curve, tol)
        for f in faces:
            builder.UpdateEdge(e, new_pcurve, f, tol)
        builder.Range(e, t0, t1)
        ShapeFix_ShapeTolerance().SetTolerance(e, tol, TopAbs_EDGE)  # UpdateEdge only raises it
        it = TopoDS_Iterator(e)
        while it.More():
            v = TopoDS.Vertex_s(it.Value())
            end = new_curve.Value(t0 if v.Orientation() == TopAbs_FORWARD else t1)
            builder.UpdateVertex(v, TOLERANCE_MARGIN * BRep_Tool.Pnt_s(v).Distance(end))  # only raises it
            it.Next()
        made.append(e)
    return made


def _remade_section(e: TopoDS_Edge, curve, faces: list, planes: list, lattice: Lattice, diag: float):
    """(pcurve, 3-D curve, tolerance) of a section edge on the true section, or None
    (kept as it is): its (u, v) on its first face at :data:`SECTION_SAMPLES` equal
    steps of its parameter moved onto the section by its knot plane
    (:func:`_onto_section`; an end where a second knot plane meets it onto both), a C2
    pcurve and a C2 3-D curve of degree :data:`SECTION_DEGREE` at most fitted through
    them on one chord-length parameter over the edge's range (:func:`_fitted_section`;
    :data:`SECTION_FIT_REL` of the part's diagonal ``diag``),
    holding on every face of the edge (pieces of one face: one surface). None where the
    section is on no knot plane, Newton's steps do not settle or stray from the
    splitter's curve, a fit misses its tolerance, or the curves lie farther apart than
    the edge's tolerance."""
    t0, t1 = BRep_Tool.Range_s(e)
    tol = BRep_Tool.Tolerance_s(e)
    reach = PIECE_TOLERANCES * tol
    ts = np.linspace(t0, t1, SECTION_SAMPLES + 1)
    old = np.array([curve.Value(float(t)).Coord() for t in ts])
    plane = _section_plane(old, reach, lattice, planes)
    if plane is None:
        return None
    surface = BRepAdaptor_Surface(faces[0])
    pcurve = BRep_Tool.CurveOnSurface_s(e, faces[0], 0.0, 0.0)
    uv, residual = _onto_section(surface, np.array([pcurve.Value(float(t)).Coord() for t in ts]), lattice, [plane])
    for end in (0, -1):
        other = _section_plane(old[end][None], reach, lattice, [q for q in planes if q != plane])
        if other is not None:
            uv[end], residual[end] = (x[0] for x in _onto_section(surface, uv[end][None], lattice, [plane, other]))
    if residual.max() > SECTION_NEWTON_REL * diag:
        return None
    pts = np.array([surface.Value(float(u), float(v)).Coord() for u, v in uv])
    if np.linalg.norm(pts - old, axis=1).max() > reach:
        return None  # Newton's steps went astray (near a pole, where (u, v) degenerates)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if not np.all(steps > 0.0):
        return None
    chord = np.r_[0.0, np.cumsum(steps)]
    fitted = _fitted_section(uv, pts, t0 + (t1 - t0) * chord / chord[-1], SECTION_FIT_REL * diag)
    if fitted is None:
        return None
    new_pcurve, new_curve = fitted
    probe = [float(t) for t in np.linspace(t0, t1, 4 * SECTION_SAMPLES + 1)]
    gap = 0.0
    for f in faces:
        on = BRepAdaptor_Surface(f)
        gap = max(gap, max(new_curve.Value(t).Distance(on.Value(*new_pcurve.Value(t).Coord())) for t in probe))
    if gap > tol:
        return None
    return new_pcurve, new_curve, max(OCC_CONFUSION, TOLERANCE_MARGIN * gap)


def _fitted_section(uv: np.ndarray, pts: np.ndarray, params: np.ndarray, tol: float):
    """(pcurve, 3-D curve): C2 B-splines through (u, v) (n, 2) and points (n, 3) at
    ``params`` (n,), the pcurve of degree 8 at most, the curve of
    :data:`SECTION_DEGREE`; None where Open CASCADE's fit fails or misses ``tol``
    (the curve, a length) or :data:`SECTION_FIT_UV` (the pcurve) at a point."""
    n = len(params)
    a2, a3, ap = TColgp_Array1OfPnt2d(1, n), TColgp_Array1OfPnt(1, n), TColStd_Array1OfReal(1, n)
    for i in range(n):
        a2.SetValue(i + 1, gp_Pnt2d(*uv[i].tolist()))
        a3.SetValue(i + 1, gp_Pnt(*pts[i].tolist()))
        ap.SetValue(i + 1, float(params[i]))
    try:
        pcurve = Geom2dAPI_PointsToBSpline(a2, ap, 3, 8, GeomAbs_C2, SECTION_FIT_UV).Curve()
        curve = GeomAPI_PointsToBSpline(a3, ap, 3, SECTION_DEGREE, GeomAbs_C2, tol).Curve()
    except Exception:  # an Open CASCADE failure: the section stays as the splitter made it
        return None
    # the 2-D fit puts its parameters on [0, 1] (linearly): its knots back on the range
    knots = TColStd_Array1OfReal(1, pcurve.NbKnots())
    pcurve.Knots(knots)
    BSplCLib.Reparametrize_s(float(params[0]), float(params[-1]), knots)
    pcurve.SetKnots(knots)
    at = [float(t) for t in params]
    if max(np.linalg.norm(np.array(pcurve.Value(t).Coord()) - q) for t, q in zip(at, uv)) > SECTION_FIT_UV:
        return None
    if max(np.linalg.norm(np.array(curve.Value(t).Coord()) - q) for t, q in zip(at, pts)) > tol:
        return None
    return pcurve, curve


def inside_point(face: TopoDS_Face) -> np.ndarray | None:
    """(3,) a point inside a face (the face classifier's IN on a (u, v) grid over its
    bounds), None where the grid finds none."""
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    s = BRep_Tool.Surface_s(face)
    t = (np.arange(_INSIDE_GRID) + 0.5) / _INSIDE_GRID
    order = np.argsort(np.abs(t - 0.5))
    for i in order.tolist():
        for j in order.tolist():
            u, v = u0 + t[i] * (u1 - u0), v0 + t[j] * (v1 - v0)
            if BRepClass_FaceClassifier(face, gp_Pnt2d(u, v), 1e-9).State() == TopAbs_IN:
                p = s.Value(u, v)
                return np.array([p.X(), p.Y(), p.Z()])
    return None


def piece_intervals(shape: TopoDS_Shape, lattice: Lattice, boxes: KnotBoxes) -> list[tuple[int, int, int] | None]:
    """(f,) the knot interval of every face of a split part (``TopExp::MapShapes``
    order): by its bounding box as :func:`.cad.face_boxes` places a face; where that
    box meets a knot plane (a curved piece: its surface over its (u, v) bounds reaches
    past its trim), by the box of its edges and one point inside it (a piece lies in
    one slab between knot planes, its boundary and interior with it). None where
    that too meets a knot plane."""
    from .cad import _interval

    fmap = shape_map(shape, TopAbs_FACE)
    out = []
    for i in range(1, fmap.Extent() + 1):
        f = TopoDS.Face_s(fmap.FindKey(i))
        box = _interval(frame_bounds(f, lattice), boxes.breaks, boxes.eps)
        if box is None:
            edges = shape_map(f, TopAbs_EDGE)
            parts = [frame_bounds(edges.FindKey(k), lattice) for k in range(1, edges.Extent() + 1)]
            p = inside_point(f)
            if p is not None:
                q = lattice.frame.to_local(p[None])
                parts.append(np.concatenate([q, q]))
            if parts and p is not None:
                stacked = np.concatenate(parts)
                tol = max(BRep_Tool.Tolerance_s(TopoDS.Edge_s(edges.FindKey(k))) for k in range(1, edges.Extent() + 1))
                eps = boxes.eps + PIECE_TOLERANCES * tol / lattice.frame.min_scale
                box = _interval(np.array([stacked.min(axis=0), stacked.max(axis=0)]), boxes.breaks, eps)
        out.append(box)
    return out


__all__ = [
    "ARC_SPLIT_KINDS",
    "Split",
    "arc_cuts",
    "crossing_planes",
    "inside_point",
    "piece_intervals",
    "plane_face",
    "split_part",
]
