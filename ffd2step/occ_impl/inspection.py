"""Shape inspection for the read-back checks (docs/design.md, Verification) and ``ffd2step info``.

Counts, validity (``BRepCheck_Analyzer`` plus ``BRepCheck_Shell`` orientation,
which the analyzer misses inside a free shell), free edges, area and volume, the
distance from points to a shape's faces and to its edges, and the degrees of its
surfaces.

Owns: counts, validity, areas and volumes, face and edge lookup of a shape
(:class:`FaceLocator`, :class:`EdgeLocator`; :class:`ShapeFacts` filled).
Layer ``occ_impl``: may import base, ``geometry``, ``io``, ``mesh``, ``core``, ``cad``
and OCP (the only layer that may).
"""

from __future__ import annotations

import math

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve2d
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepCheck import BRepCheck_Analyzer, BRepCheck_NoError, BRepCheck_Shell
from OCP.BRepClass import BRepClass_FaceClassifier
from OCP.BRepGProp import BRepGProp
from OCP.BRepTools import BRepTools
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.Geom2d import Geom2d_BezierCurve, Geom2d_BSplineCurve, Geom2d_Line
from OCP.GeomAbs import GeomAbs_BSplineCurve
from OCP.GeomAPI import GeomAPI_ProjectPointOnCurve, GeomAPI_ProjectPointOnSurf
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Vec, gp_Vec2d
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_IN, TopAbs_ON, TopAbs_REVERSED, TopAbs_SHELL, TopAbs_SOLID
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Iterator, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape, TopTools_IndexedMapOfShape

from ..facts import ShapeFacts
from ..tolerances import CHECK_PROJECTIONS_PER_POINT


def subshapes(shape: TopoDS_Shape, kind) -> list:
    """All sub-shapes of a kind, in explorer order (faces in file order)."""
    out = []
    exp = TopExp_Explorer(shape, kind)
    while exp.More():
        out.append(exp.Current())
        exp.Next()
    return out


def faces_of(shape: TopoDS_Shape) -> list:
    return [TopoDS.Face_s(f) for f in subshapes(shape, TopAbs_FACE)]


def shape_map(shape: TopoDS_Shape, kind) -> TopTools_IndexedMapOfShape:
    """The distinct sub-shapes of a kind, indexed from 1 (``TopExp::MapShapes`` order)."""
    out = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, out)
    return out


def surface_kind(face) -> str:
    """The name of a face's surface class without ``Geom_`` ("Plane", "BSplineSurface")."""
    return type(BRep_Tool.Surface_s(face)).__name__.removeprefix("Geom_")


def surface_kinds(faces: list) -> dict:
    """Per :func:`surface_kind`, how many of ``faces``."""
    out: dict = {}
    for f in faces:
        kind = surface_kind(f)
        out[kind] = out.get(kind, 0) + 1
    return out


def is_valid(shape: TopoDS_Shape) -> bool:
    """BRepCheck validity, including the orientation of every shell."""
    if not BRepCheck_Analyzer(shape, True, True).IsValid():  # geometric controls, in parallel
        return False
    for sh in subshapes(shape, TopAbs_SHELL):
        if BRepCheck_Shell(TopoDS.Shell_s(sh)).Orientation() != BRepCheck_NoError:
            return False
    return True


def free_edge_count(shape: TopoDS_Shape) -> int:
    """Edges bounding exactly one face (none for a closed shell). A seam (an edge
    the one face uses twice, as a sphere's or cylinder's) and a degenerate edge (a
    sphere's pole, a point with a pcurve) are not free."""
    amap = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, amap)
    free = 0
    for i in range(1, amap.Extent() + 1):
        edge = TopoDS.Edge_s(amap.FindKey(i))
        if BRep_Tool.Degenerated_s(edge):
            continue
        uses = amap.FindFromIndex(i)  # a list's Size and First only: OCP's iteration costs 0.2 ms an edge
        if uses.Size() == 1 and not BRep_Tool.IsClosed_s(edge, TopoDS.Face_s(uses.First())):
            free += 1  # two uses: two faces, or one face's seam twice; none: not a face's edge
    return free


def free_boundary_count(shape: TopoDS_Shape, tolerance: float) -> int:
    """The free boundaries of a shape: the wires its free edges make, joined to
    ``tolerance`` (``ShapeAnalysis_FreeBounds``): none for a closed shell, one for a
    face or an open shell, however many edges a boundary is split into."""
    from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds

    bounds = ShapeAnalysis_FreeBounds(shape, tolerance, False, False)
    count = 0
    for wires in (bounds.GetClosedWires(), bounds.GetOpenWires()):
        it = TopoDS_Iterator(wires)
        while it.More():
            count += 1
            it.Next()
    return count


def area_volume(shape: TopoDS_Shape, eps: float | None = None) -> tuple[float, float]:
    """(area, volume) by Open CASCADE's default integration, or with ``eps`` its
    adaptive one to that relative error (slow: tens of ms per face); the volume is 0
    for a shape without solids (an open shell encloses nothing), and not integrated.

    Far from the origin no location is needed: ``BRepGProp`` replaces the
    ``GProp_GProps`` it is given by one at the shape's own location and integrates
    about the mean of the shape's vertices (docs/design.md, "Placement": a location
    passed in changes no bit of the result)."""
    props = GProp_GProps()
    if eps is None:
        BRepGProp.SurfaceProperties_s(shape, props)
    else:
        BRepGProp.SurfaceProperties_s(shape, props, eps)
    area = props.Mass()
    if not TopExp_Explorer(shape, TopAbs_SOLID).More():
        return area, 0.0
    props = GProp_GProps()
    if eps is None:
        BRepGProp.VolumeProperties_s(shape, props)
    else:
        BRepGProp.VolumeProperties_s(shape, props, eps)
    return area, props.Mass()


#: Gauss-Legendre nodes and weights on [0, 1] for pcurves that are not straight.
_GAUSS = (
    tuple(0.5 * (x + 1.0) for x in np.polynomial.legendre.leggauss(8)[0]),
    tuple(0.5 * w for w in np.polynomial.legendre.leggauss(8)[1]),
)


def face_uv_areas(faces: list) -> np.ndarray:
    """(f,) float: the signed area each face's wires enclose in its surface's (u, v)
    plane (:func:`face_uv_outlines`)."""
    return face_uv_outlines(faces)[0]


def face_uv_outlines(faces: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What each face's wires say in its surface's (u, v) plane, read from the pcurves
    alone: (area (f,) float, points (m, 2) float, offsets (f + 1,) int).

    area : the signed area the wires enclose, 1/2 of the loop integral of u dv - v du
    (Green), counter-clockwise outer wires positive, holes negative, negated for a
    reversed face. A straight pcurve (a line, or a degree-1 Bézier or B-spline of two
    poles) contributes its end points' cross product exactly; any other is
    integrated by an 8-point Gauss rule.
    points : both ends of every pcurve of face f (and the middle of one that is not
    straight), in ``points[offsets[f]:offsets[f + 1]]``: points of the face's boundary.
    """
    out = np.zeros(len(faces))
    pts: list[tuple[float, float]] = []
    offsets = np.zeros(len(faces) + 1, dtype=np.int64)
    p, q = gp_Pnt2d(), gp_Pnt2d()
    for i, face in enumerate(faces):
        total = 0.0
        exp = TopExp_Explorer(face, TopAbs_EDGE)
        while exp.More():
            edge = TopoDS.Edge_s(exp.Current())
            if _straight(BRep_Tool.CurveOnSurface_s(edge, face, 0.0, 0.0)):
                BRep_Tool.UVPoints_s(edge, face, p, q)  # the pcurve at the edge's range ends
                (px, py), (qx, qy) = (p.X(), p.Y()), (q.X(), q.Y())
                pts += [(px, py), (qx, qy)]
                part = px * qy - py * qx
            else:
                part = _curved_part(BRepAdaptor_Curve2d(edge, face), pts)
            total += -part if edge.Orientation() == TopAbs_REVERSED else part
            exp.Next()
        out[i] = 0.5 * (-total if face.Orientation() == TopAbs_REVERSED else total)
        offsets[i + 1] = len(pts)
    return out, np.array(pts, dtype=float).reshape(-1, 2), offsets


def _straight(curve) -> bool:
    """Whether a pcurve is a straight segment: a line, or a degree-1 Bézier or
    B-spline of two poles (what the core writes and the STEP reader makes of it)."""
    if isinstance(curve, Geom2d_Line):
        return True
    return isinstance(curve, (Geom2d_BezierCurve, Geom2d_BSplineCurve)) and curve.Degree() == 1 and curve.NbPoles() == 2


def _curved_part(c: BRepAdaptor_Curve2d, pts: list) -> float:
    """A pcurve that is not straight: its ends and middle into ``pts``, and its
    integral of u dv - v du: exact over the corners of a polyline (degree 1), by the
    8-point Gauss rule over its range otherwise."""
    nodes, weights = _GAUSS
    t0, t1 = c.FirstParameter(), c.LastParameter()
    for t in (t0, t1, 0.5 * (t0 + t1)):
        m = c.Value(t)
        pts.append((m.X(), m.Y()))
    if c.GetType() == GeomAbs_BSplineCurve and c.Degree() == 1:
        knots = c.BSpline().Knots()
        ts = [t0, *(k for k in (knots.Value(i) for i in range(knots.Lower(), knots.Upper() + 1)) if t0 < k < t1), t1]
        corners = [c.Value(t) for t in ts]
        return sum(a.X() * b.Y() - a.Y() * b.X() for a, b in zip(corners[:-1], corners[1:]))
    part = 0.0
    for x, w in zip(nodes, weights):
        pnt, vec = gp_Pnt2d(), gp_Vec2d()
        c.D1(t0 + x * (t1 - t0), pnt, vec)
        part += w * (pnt.X() * vec.Y() - pnt.Y() * vec.X()) * (t1 - t0)
    return part


def surface_values(faces: list, uv: np.ndarray) -> np.ndarray:
    """(f, k, 3) float: each face's surface (with the face's location) at its k
    points ``uv`` (f, k, 2)."""
    out = np.empty((*uv.shape[:2], 3))
    for i, (face, row) in enumerate(zip(faces, uv.tolist())):
        s = BRep_Tool.Surface_s(face)
        for j, (u, v) in enumerate(row):
            q = s.Value(u, v)
            out[i, j] = q.X(), q.Y(), q.Z()
    return out


def bounding_box(shape: TopoDS_Shape) -> list:
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)
    x0, y0, z0, x1, y1, z1 = box.Get()
    return [[x0, y0, z0], [x1, y1, z1]]


def surface_degrees(shape: TopoDS_Shape, faces: list | None = None) -> dict:
    """Histogram of 'UxV' surface degrees (larger first) over the faces, in the order
    of the degrees as numbers (2x2, 4x2, 12x2; other surfaces by name after them)."""
    hist: dict[str, int] = {}
    for f in faces_of(shape) if faces is None else faces:
        s = BRep_Tool.Surface_s(f)
        try:
            du, dv = s.UDegree(), s.VDegree()
        except AttributeError:
            key = type(s).__name__
        else:
            key = f"{max(du, dv)}x{min(du, dv)}"
        hist[key] = hist.get(key, 0) + 1

    def order(key: str) -> tuple:
        u, _, v = key.partition("x")
        return (0, int(u), int(v), "") if u.isdigit() and v.isdigit() else (1, 0, 0, key)

    return dict(sorted(hist.items(), key=lambda item: order(item[0])))


def facts(
    shape: TopoDS_Shape,
    faces: list | None = None,
    measures: tuple[float, float] | None = None,
    valid: bool | None = None,
) -> ShapeFacts:
    """The shape's facts; ``faces`` (its :func:`faces_of`), ``measures`` (its
    :func:`area_volume`) and ``valid`` (its :func:`is_valid`) when already at hand."""
    faces = faces_of(shape) if faces is None else faces
    area, volume = area_volume(shape) if measures is None else measures
    return ShapeFacts(
        faces=len(faces),
        shells=len(subshapes(shape, TopAbs_SHELL)),
        solids=len(subshapes(shape, TopAbs_SOLID)),
        valid=is_valid(shape) if valid is None else valid,
        free_edges=free_edge_count(shape),
        area=area,
        volume=volume,
        bbox=bounding_box(shape),
        degrees=surface_degrees(shape, faces),
    )


#: Points at most that the point search looks for again, more finely, where the
#: projection found them off every face (:meth:`FaceLocator.distances`): a grid of
#: _GRID x _GRID per candidate face, Gauss-Newton from its _STARTS nearest points.
REFINED_POINTS = 200
_GRID = 16
_STARTS = 3
_DESCENT_STEPS = 30


class FaceLocator:
    """Distances from points to the faces of a shape: projection onto each
    candidate face's surface (candidates by bounding box), kept if the foot lies
    inside the face's trim."""

    def __init__(self, shape: TopoDS_Shape, faces: list | None = None):
        self.faces = faces_of(shape) if faces is None else faces
        self.surfaces = [BRep_Tool.Surface_s(f) for f in self.faces]
        self._boxes: np.ndarray | None = None
        self._classifiers: dict = {}

    @property
    def boxes(self) -> np.ndarray:
        """(f, 2, 3) float bounding boxes of the faces, made when a search first needs them."""
        if self._boxes is None:
            self._boxes = np.array([bounding_box(f) for f in self.faces], dtype=float).reshape(-1, 2, 3)
        return self._boxes

    def distances(
        self,
        points: np.ndarray,
        pad: float,
        hint_face: np.ndarray | None = None,
        hint_uv: np.ndarray | None = None,
        hints: list[tuple[np.ndarray, np.ndarray]] | None = None,
    ) -> np.ndarray:
        """(n, 3) float -> (n,) float distance to the nearest face (inf if none near).

        With hints (the face index (n,) int, -1 for none, and (u, v) (n, 2) each
        point should have: ``hint_face`` and ``hint_uv``, then each pair of
        ``hints`` in turn), a point is first tried there: the surface evaluated at
        (u, v) within ``pad`` and (u, v) inside the face settle it; any other point
        gets the full search.
        """
        out = np.full(len(points), np.inf)
        todo = np.arange(len(points))
        rounds = list(hints or [])
        if hint_face is not None and hint_uv is not None:
            rounds.insert(0, (hint_face, hint_uv))
        for face, uv in rounds:
            if len(todo):
                todo = todo[self._try_hints(points[todo], pad, face[todo], uv[todo], out, todo)]
        if not len(todo):
            return out
        lo, hi = self.boxes[:, 0] - pad, self.boxes[:, 1] + pad
        budget = CHECK_PROJECTIONS_PER_POINT * len(points)  # bounded work, whatever the shape
        for k in todo.tolist():  # one OCCT projection per point and candidate
            p = points[k].tolist()
            cand = np.nonzero(np.all((lo <= p) & (p <= hi), axis=1))[0]
            pnt = gp_Pnt(*p)
            if len(cand) > budget:
                break  # the rest stay at inf: off the faces
            budget -= len(cand)
            for c in cand.tolist():
                proj = GeomAPI_ProjectPointOnSurf(pnt, self.surfaces[c])
                if proj.NbPoints() == 0:
                    continue
                d = proj.LowerDistance()
                if d >= out[k]:
                    continue
                u, v = proj.LowerDistanceParameters()
                state = self._state(c, u, v, pad)
                if state in (TopAbs_IN, TopAbs_ON):
                    out[k] = d
        # a surface that folds over can hide the foot from the projection's own
        # sampling: the points still off get a finer search, a bounded number of them
        off = todo[~(out[todo] <= pad)][:REFINED_POINTS]
        for k in off.tolist():
            p = points[k]
            for c in np.nonzero(np.all((lo <= p) & (p <= hi), axis=1))[0].tolist():
                d, u, v = self._descend(c, p)
                if d < out[k] and self._state(c, u, v, pad) in (TopAbs_IN, TopAbs_ON):
                    out[k] = d
        return out

    def _descend(self, c: int, p: np.ndarray) -> tuple[float, float, float]:
        """(distance, u, v): the nearest point to ``p`` of face ``c``'s surface found
        by Gauss-Newton in (u, v) from the nearest points of a grid over the face's
        (u, v) bounds, kept in them."""
        u0, u1, v0, v1 = BRepTools.UVBounds_s(self.faces[c])
        s = self.surfaces[c]
        us, vs = np.linspace(u0, u1, _GRID), np.linspace(v0, v1, _GRID)
        grid = np.array([[s.Value(u, v).Coord() for v in vs.tolist()] for u in us.tolist()]).reshape(-1, 3)
        best = (np.inf, u0, v0)
        for g in np.argsort(np.linalg.norm(grid - p, axis=1))[:_STARTS].tolist():
            u, v = float(us[g // _GRID]), float(vs[g % _GRID])
            for _ in range(_DESCENT_STEPS):
                q, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
                s.D1(u, v, q, du, dv)
                r = np.array(q.Coord()) - p
                jac = np.array([du.Coord(), dv.Coord()]).T
                step = np.linalg.lstsq(jac, -r, rcond=None)[0]
                u, v = min(max(u + step[0], u0), u1), min(max(v + step[1], v0), v1)
                if abs(step[0]) + abs(step[1]) < 1e-15 * (1.0 + abs(u) + abs(v)):
                    break
            d = float(np.linalg.norm(np.array(s.Value(u, v).Coord()) - p))
            if d < best[0]:
                best = (d, u, v)
        return best

    def _state(self, f: int, u: float, v: float, pad: float):
        """Where (u, v) lies in face ``f`` (TopAbs_IN, ON or OUT) within ``pad``. A
        face's first question goes to a ``BRepClass_FaceClassifier`` of its own; from
        its second on, a ``BRepTopAdaptor_FClass2d`` built once for the face answers
        (building one costs more than one classification, less than a few): a small
        part's faces hold many samples each, a large mesh's mostly one."""
        key = (f, pad)
        cls = self._classifiers.get(key)
        if cls is None:
            self._classifiers[key] = False
            return BRepClass_FaceClassifier(self.faces[f], gp_Pnt2d(u, v), pad).State()
        if cls is False:
            cls = self._classifiers[key] = BRepTopAdaptor_FClass2d(self.faces[f], pad)
        return cls.Perform(gp_Pnt2d(u, v))

    def distances_at(self, points: np.ndarray, uv: np.ndarray, pad: float) -> np.ndarray:
        """(n, 3) float points, (n, 2) float (u, v) each should have on some face ->
        (n,) float: the smallest distance from a point to a face near it (by bounding
        box, ``pad`` around it) evaluated at that (u, v), where (u, v) is inside the
        face; inf where no face near it holds it. No face index is assumed: every
        face near the point is tried (a face split into pieces keeps its surface)."""
        out = np.full(len(points), np.inf)
        lo, hi = self.boxes[:, 0] - pad, self.boxes[:, 1] + pad
        for k, (p, (u, v)) in enumerate(zip(points.tolist(), uv.tolist())):
            for c in np.nonzero(np.all((lo <= p) & (p <= hi), axis=1))[0].tolist():
                q = self.surfaces[c].Value(u, v)
                d = math.dist((q.X(), q.Y(), q.Z()), p)
                if d < out[k] and d <= pad and self._state(c, u, v, pad) in (TopAbs_IN, TopAbs_ON):
                    out[k] = d
        return out

    def _try_hints(self, points, pad, hint_face, hint_uv, out, where) -> np.ndarray:
        """Fill ``out[where[k]]`` where point k's hinted face and (u, v) hold; return
        the positions k of the others."""
        rest = []
        nfaces = len(self.faces)
        for k, (f, (u, v), p) in enumerate(zip(hint_face.tolist(), hint_uv.tolist(), points.tolist())):
            if not 0 <= f < nfaces:
                rest.append(k)
                continue
            q = self.surfaces[f].Value(u, v)
            d = math.dist((q.X(), q.Y(), q.Z()), p)  # per point: numpy's norm would cost ten times more
            state = self._state(f, u, v, pad) if d <= pad else None
            if state in (TopAbs_IN, TopAbs_ON):
                out[where[k]] = d
            else:
                rest.append(k)
        return np.array(rest, dtype=np.int64)


def curved_edges(shape: TopoDS_Shape) -> list:
    """The shape's distinct edges that have a 3-D curve (``TopExp::MapShapes`` order,
    degenerate edges left out)."""
    edges = shape_map(shape, TopAbs_EDGE)
    out = []
    for i in range(1, edges.Extent() + 1):
        e = TopoDS.Edge_s(edges.FindKey(i))
        if not BRep_Tool.Degenerated_s(e) and BRep_Tool.Curve_s(e, 0.0, 0.0) is not None:
            out.append(e)
    return out


class EdgeLocator:
    """Distances from points to the edges of a shape: each point's hinted parameter
    evaluated on the edges near it (by bounding box), else its projection onto each
    such edge's curve within the edge's range, or the nearer end.

    edges : the shape's :func:`curved_edges`; curves, ranges, ends : per edge its 3-D
    curve placed where the edge is, its (first, last) parameter and the points there;
    boxes : (e, 2, 3) float, each edge's bounding box (min, max)."""

    def __init__(self, shape: TopoDS_Shape):
        self.edges = curved_edges(shape)
        self.curves, self.ranges, self.ends = [], [], []
        for e in self.edges:
            t0, t1 = BRep_Tool.Range_s(e)
            curve = BRep_Tool.Curve_s(e, t0, t1)  # placed where the edge is
            self.curves.append(curve)
            self.ranges.append((t0, t1))
            self.ends.append((curve.Value(t0).Coord(), curve.Value(t1).Coord()))
        self.boxes = np.array([bounding_box(e) for e in self.edges], dtype=float).reshape(-1, 2, 3)

    def distances(
        self, points: np.ndarray, pad: float, hint_t: np.ndarray | None = None, settle: float = 0.0
    ) -> np.ndarray:
        """(n, 3) float points -> (n,) float distance to the nearest edge near each
        (inf where no edge's box, ``pad`` around it, holds the point). With
        ``hint_t`` (n,) float, the parameter each point should have on its edge, a
        point that lies within ``settle`` of an edge at that parameter is settled
        there; the others are projected (``GeomAPI_ProjectPointOnCurve``)."""
        out = np.full(len(points), np.inf)
        if not len(self.edges):
            return out
        lo, hi = self.boxes[:, 0] - pad, self.boxes[:, 1] + pad
        hints = np.full(len(points), np.nan) if hint_t is None else np.asarray(hint_t, dtype=float)
        for k, (p, t) in enumerate(zip(points.tolist(), hints.tolist())):
            cand = np.nonzero(np.all((lo <= p) & (p <= hi), axis=1))[0].tolist()
            for c in cand:  # the parameter the point should have: one evaluation
                t0, t1 = self.ranges[c]
                if t0 <= t <= t1:
                    q = self.curves[c].Value(t)
                    out[k] = min(out[k], math.dist((q.X(), q.Y(), q.Z()), p))
            if out[k] <= settle:
                continue
            pnt = gp_Pnt(*p)
            for c in cand:
                t0, t1 = self.ranges[c]
                proj = GeomAPI_ProjectPointOnCurve(pnt, self.curves[c], t0, t1)
                if proj.NbPoints():
                    out[k] = min(out[k], proj.LowerDistance())
                out[k] = min(out[k], *(math.dist(end, p) for end in self.ends[c]))
        return out
