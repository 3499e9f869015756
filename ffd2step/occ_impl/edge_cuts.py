"""Edges cut for Open CASCADE's default integration (docs/design.md, "CAD parts",
"Open CASCADE facts").

``BRepGProp``'s default integration takes one Gauss rule over each edge's whole
parameter: where the edge's pcurve crosses a v-knot line of its face, or has a
junction of its own (a circle's arcs, a B-spline's knots), the integrand is only C1
or C2 there and the rule converges slowly. Each such edge is cut there into edges on the same curve and
pcurves over the parts of its range, with a vertex at each cut: more edges and
vertices, the same faces and geometry.

Owns: where an edge's pcurve crosses a knot line, and the shape rebuilt with the cut
edges. Layer ``occ_impl``.
"""

from __future__ import annotations

import numpy as np
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.Geom import Geom_BSplineCurve
from OCP.Geom2d import Geom2d_BSplineCurve
from OCP.TopAbs import (
    TopAbs_COMPOUND,
    TopAbs_COMPSOLID,
    TopAbs_EDGE,
    TopAbs_FACE,
    TopAbs_FORWARD,
    TopAbs_REVERSED,
    TopAbs_SHELL,
    TopAbs_SOLID,
    TopAbs_VERTEX,
    TopAbs_WIRE,
)
from OCP.TopExp import TopExp
from OCP.TopLoc import TopLoc_Location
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
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape, TopTools_IndexedMapOfShape

#: No cut closer than this fraction of the part's diagonal to an edge's end or to
#: another cut (the STEP reader collapses edges below about 1e-7 model units).
EDGE_CUT_REL = 1e-6
#: An edge whose 3-D curve and a pcurve are farther apart than this (model units,
#: ``Precision::Confusion()``, the tolerance Open CASCADE's STEP reader gives an edge
#: before it checks it) is not cut: the reader re-makes each part's pcurve to the
#: curve's parameter (``BRepLib::SameParameter``) from a few samples and sets the
#: part's tolerance from them, and a re-made part lies off between its samples (on
#: Fusion 360's loose pcurves: 4e-5 against a tolerance of 1.8e-7, which FreeCAD's
#: ``check(True)`` counts); left whole, its tolerance covers its gap as in the input.
UNCUT_GAP = 1e-7
#: ``math::GaussPointsMax()``: the most points of one Gauss rule in Open CASCADE.
GAUSS_POINTS_MAX = 61
#: Samples per edge where a crossing is looked for, before bisection.
CROSSING_SAMPLES = 64


def knot_crossings(pcurve, t0: float, t1: float, lines: np.ndarray) -> list[float]:
    """The parameters in (t0, t1) where the pcurve's v crosses one of ``lines`` (the
    v-knots of its face): sign changes on :data:`CROSSING_SAMPLES` samples, bisected
    to the parameter's rounding. A pcurve along a line (v constant there) crosses
    nothing."""
    if len(lines) == 0:
        return []
    ts = np.linspace(t0, t1, CROSSING_SAMPLES + 1)
    vs = np.array([pcurve.Value(float(t)).Y() for t in ts])
    out = []
    for k in np.asarray(lines, dtype=float).tolist():
        d = vs - k
        for i in np.flatnonzero(d[:-1] * d[1:] < 0).tolist():
            a, b, da = float(ts[i]), float(ts[i + 1]), float(d[i])
            for _ in range(80):
                m = 0.5 * (a + b)
                if m in (a, b):
                    break
                dm = pcurve.Value(m).Y() - k
                if (dm < 0) == (da < 0):
                    a, da = m, dm
                else:
                    b = m
            out.append(0.5 * (a + b))
    return out


def _segment(c, a: float, b: float):
    """A B-spline curve's part over [a, b], the same parameter (its poles there, so
    that a cut edge's parts are written no larger than the edge); other curves as
    they are. A pcurve's part keeps the default integration's points on it (twice its
    degree plus one times its spans, ``BRepGProp_Face::IntegrationOrder``, up to
    :data:`GAUSS_POINTS_MAX`): knots are inserted evenly where it has fewer spans."""
    if not isinstance(c, (Geom_BSplineCurve, Geom2d_BSplineCurve)):
        return c
    out = c.Copy()
    order = min(GAUSS_POINTS_MAX, 2 * (c.Degree() + 1) * (c.NbKnots() - 1))
    out.Segment(a, b)
    if isinstance(out, Geom2d_BSplineCurve):
        spans = int(np.ceil(order / (2 * (c.Degree() + 1))))
        if out.NbKnots() - 1 < spans:
            knots = [out.Knot(i) for i in range(1, out.NbKnots() + 1)]
            for k in range(1, spans):
                t = a + (b - a) * k / spans
                if min(abs(t - x) for x in knots) > 1e-9 * (b - a):
                    out.InsertKnot(t, 1, 0.0)
    return out


class _Cutter:
    def __init__(self, shape: TopoDS_Shape, cuts: dict, min_gap: float):
        self.builder = BRep_Builder()
        self.faces_of = TopTools_IndexedDataMapOfShapeListOfShape()
        TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, self.faces_of)
        self.min_gap = min_gap
        self.cut_map = TopTools_IndexedMapOfShape()  # the cut edges, in the order of
        self.chains: list[list[TopoDS_Edge]] = []  # their chains
        self.cut = 0
        self.pieces = 0
        for e, params in cuts:
            chain = self._chain(TopoDS.Edge_s(e.Oriented(TopAbs_FORWARD)), params)
            if chain is not None:
                self.cut_map.Add(e)
                self.chains.append(chain)
        self.done = TopTools_IndexedMapOfShape()  # the shapes made again, in the order of
        self.made: list[TopoDS_Shape] = []

    def _params(self, e: TopoDS_Edge, params: list[float]) -> list[float]:
        t0, t1 = BRep_Tool.Range_s(e)
        c = BRep_Tool.Curve_s(e, 0.0, 0.0)
        kept = [t0]
        for t in sorted(params):
            if not t0 < t < t1:
                continue
            if c.Value(t).Distance(c.Value(kept[-1])) < self.min_gap or c.Value(t).Distance(c.Value(t1)) < self.min_gap:
                continue
            kept.append(t)
        return kept + [t1]

    def _chain(self, e: TopoDS_Edge, params: list[float]) -> list[TopoDS_Edge] | None:
        ts = self._params(e, params)
        if len(ts) == 2:
            return None
        c = BRep_Tool.Curve_s(e, 0.0, 0.0)
        tol = BRep_Tool.Tolerance_s(e)
        first, last = TopoDS_Vertex(), TopoDS_Vertex()
        it = TopoDS_Iterator(e, False, True)
        while it.More():
            v = TopoDS.Vertex_s(it.Value())
            if v.Orientation() == TopAbs_FORWARD:
                first = v
            elif v.Orientation() == TopAbs_REVERSED:
                last = v
            it.Next()
        vertices = [first]
        for t in ts[1:-1]:
            v = TopoDS_Vertex()
            self.builder.MakeVertex(v, c.Value(t), tol)
            vertices.append(v)
        vertices.append(last)
        faces = []
        lst = self.faces_of.FindFromKey(e)
        for f in lst:
            f = TopoDS.Face_s(f)
            if any(f.IsSame(g) for g in faces):
                continue
            faces.append(f)
        curves = []
        for f in faces:
            if BRep_Tool.IsClosed_s(e, f):
                curves.append(
                    (
                        f,
                        BRep_Tool.CurveOnSurface_s(TopoDS.Edge_s(e.Oriented(TopAbs_FORWARD)), f, 0.0, 0.0),
                        BRep_Tool.CurveOnSurface_s(TopoDS.Edge_s(e.Oriented(TopAbs_REVERSED)), f, 0.0, 0.0),
                    )
                )
            else:
                curves.append((f, BRep_Tool.CurveOnSurface_s(e, f, 0.0, 0.0), None))
        chain = []
        for a, b, va, vb in zip(ts[:-1], ts[1:], vertices[:-1], vertices[1:]):
            sub = TopoDS_Edge()
            self.builder.MakeEdge(sub, _segment(c, a, b), tol)
            self.builder.Add(sub, va.Oriented(TopAbs_FORWARD))
            self.builder.Add(sub, vb.Oriented(TopAbs_REVERSED))
            for f, c1, c2 in curves:
                if c2 is None:
                    self.builder.UpdateEdge(sub, _segment(c1, a, b), f, tol)
                else:
                    self.builder.UpdateEdge(sub, _segment(c1, a, b), _segment(c2, a, b), f, tol)
                self.builder.Range(sub, f, a, b)
            self.builder.Range(sub, a, b)
            self.builder.SameRange(sub, BRep_Tool.SameRange_s(e))
            self.builder.SameParameter(sub, BRep_Tool.SameParameter_s(e))
            chain.append(sub)
        self.cut += 1
        self.pieces += len(chain)
        return chain

    def rebuilt(self, s: TopoDS_Shape) -> TopoDS_Shape:
        """``s`` made again with the cut edges' chains in place of them."""
        kind = s.ShapeType()
        if kind in (TopAbs_EDGE, TopAbs_VERTEX):
            return s
        key = s.Located(TopLoc_Location()).Oriented(TopAbs_FORWARD)
        k = self.done.FindIndex(key)
        if k:
            return self.made[k - 1].Located(s.Location()).Oriented(s.Orientation())
        if kind == TopAbs_FACE:
            f = TopoDS.Face_s(key)
            loc = TopLoc_Location()
            surface = BRep_Tool.Surface_s(f, loc)
            out = TopoDS_Face()
            self.builder.MakeFace(out, surface, loc, BRep_Tool.Tolerance_s(f))
            self.builder.NaturalRestriction(out, BRep_Tool.NaturalRestriction_s(f))
        else:
            cls, make = {
                TopAbs_WIRE: (TopoDS_Wire, self.builder.MakeWire),
                TopAbs_SHELL: (TopoDS_Shell, self.builder.MakeShell),
                TopAbs_SOLID: (TopoDS_Solid, self.builder.MakeSolid),
                TopAbs_COMPSOLID: (TopoDS_CompSolid, self.builder.MakeCompSolid),
                TopAbs_COMPOUND: (TopoDS_Compound, self.builder.MakeCompound),
            }[kind]
            out = cls()
            make(out)
        it = TopoDS_Iterator(key, False, False)
        while it.More():
            child = it.Value()
            j = self.cut_map.FindIndex(child) if child.ShapeType() == TopAbs_EDGE else 0
            if j:
                chain = self.chains[j - 1]
                for sub in chain if child.Orientation() != TopAbs_REVERSED else chain[::-1]:
                    self.builder.Add(out, sub.Located(child.Location()).Oriented(child.Orientation()))
            else:
                self.builder.Add(out, self.rebuilt(child))
            it.Next()
        out.Closed(key.Closed())
        self.done.Add(key)
        self.made.append(out)
        return out.Located(s.Location()).Oriented(s.Orientation())


def cut_edges(shape: TopoDS_Shape, cuts: list, min_gap: float) -> tuple[TopoDS_Shape, int, int]:
    """The shape with each edge of ``cuts`` ((edge, parameters) pairs) cut at those
    parameters (none closer than ``min_gap`` in space to an end or another cut):
    (the shape, the edges cut, the edges they became). Faces, shells and solids are
    made again around the cut edges (the same surfaces, orientations and order)."""
    cutter = _Cutter(shape, cuts, min_gap)
    if not cutter.chains:
        return shape, 0, 0
    return cutter.rebuilt(shape), cutter.cut, cutter.pieces
