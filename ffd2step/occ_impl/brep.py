"""The core's patches and edges as an Open CASCADE B-rep.

One ``Geom_BezierSurface`` per coplanar group, a ``Geom_BSplineSurface`` where the
group has interior knots (region mode, docs/design.md); one face per outer loop, trimmed by
degree-1 ``Geom2d_BezierCurve`` pcurves on [0, 1] (``Geom2d_Line`` would be
arc-length parameterized and break SameParameter); one edge per boundary segment
carrying its exact ``Geom_BezierCurve``, shared by both faces with a pcurve on each;
one vertex per mesh vertex. Nothing is sewn or approximated: the pcurve composed
with the surface *is* the edge curve, so SameParameter holds exactly.

A segment that crosses knot planes (region mode) is several edges, split where it
crosses them and where its line crosses an interior knot line of either face
(:func:`ffd2step.step.topology.edge_pieces`, the STEP text writer's pieces and
vertices): each edge is then one Bézier piece, polynomial on both faces. Open CASCADE's default
integration (``BRepGProp::VolumeProperties``/``SurfaceProperties``, what FreeCAD,
CadQuery and build123d report; ``BRepGProp_Gauss::Compute`` without an epsilon)
integrates each edge of a face with one Gauss rule over the whole edge parameter and,
at each of its points, one rule over u from the face's u-minimum, splitting at no
knot: it is exact only where both integrands are polynomial, so no edge may cross a
knot line, and no face may hold an interior u-knot (the core cuts the regions there).

Each component of the mesh becomes one shell; each outward closed one a solid, with
the inward shells inside it as its voids.

Owns: :func:`build`: the B-rep of a :class:`CoreResult`, and the control net's
wireframe. Layer ``occ_impl``: may import base, ``geometry``, ``io``, ``mesh``, ``core``, ``cad``,
``step`` and OCP (the only layer that may).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OCP.BRep import BRep_Builder
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
from OCP.Geom import Geom_BezierCurve, Geom_BezierSurface, Geom_BSplineSurface
from OCP.Geom2d import Geom2d_BezierCurve
from OCP.gp import gp_Pnt, gp_Pnt2d
from OCP.TColgp import TColgp_Array1OfPnt, TColgp_Array1OfPnt2d, TColgp_Array2OfPnt
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal
from OCP.TopAbs import TopAbs_FORWARD, TopAbs_REVERSED
from OCP.TopoDS import (
    TopoDS_Compound,
    TopoDS_Edge,
    TopoDS_Face,
    TopoDS_Shape,
    TopoDS_Shell,
    TopoDS_Solid,
    TopoDS_Vertex,
    TopoDS_Wire,
)

from ..core.result import CoreResult
from ..errors import InternalError, OccError
from ..step import topology
from ..tolerances import OCC_CONFUSION


@dataclass
class BuiltShape:
    """The B-rep and what went into it.

    shape : the top shape (a solid, a shell, or a compound of those)
    faces : list of TopoDS_Face in the core's face order
    shells, solids, voids : counts (a solid's inner shells are among the shells)
    """

    shape: TopoDS_Shape
    faces: list
    shells: int
    solids: int
    voids: int = 0


def _pole_grid(poles: np.ndarray) -> TColgp_Array2OfPnt:
    n, m = poles.shape[:2]
    arr = TColgp_Array2OfPnt(1, n, 1, m)
    flat = iter(poles.reshape(-1, 3).tolist())
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            arr.SetValue(i, j, gp_Pnt(*next(flat)))
    return arr


def _pole_row(poles: np.ndarray) -> TColgp_Array1OfPnt:
    arr = TColgp_Array1OfPnt(1, len(poles))
    for i, p in enumerate(poles.tolist(), 1):
        arr.SetValue(i, gp_Pnt(*p))
    return arr


def _knot_arrays(values: np.ndarray, mults: np.ndarray, degree: int):
    """OCCT's distinct knots and multiplicities for a clamped vector on [0, 1]."""
    vals = [0.0, *values.tolist(), 1.0]
    mul = [degree + 1, *mults.tolist(), degree + 1]
    k = TColStd_Array1OfReal(1, len(vals))
    m = TColStd_Array1OfInteger(1, len(vals))
    for i, (v, c) in enumerate(zip(vals, mul)):
        k.SetValue(i + 1, v)
        m.SetValue(i + 1, int(c))
    return k, m


def bezier_surface(poles: np.ndarray) -> Geom_BezierSurface:
    """poles : (p+1, q+1, 3) float -> Geom_BezierSurface (u along the first index)."""
    return Geom_BezierSurface(_pole_grid(poles))


def bspline_surface(poles: np.ndarray, u_knots, v_knots, bidegree) -> Geom_BSplineSurface:
    """poles : (nu, nv, 3) float; u_knots, v_knots : (values, mults) interior knots on [0, 1]."""
    p, q = bidegree
    uk, um = _knot_arrays(*u_knots, p)
    vk, vm = _knot_arrays(*v_knots, q)
    return Geom_BSplineSurface(_pole_grid(poles), uk, vk, um, vm, p, q)


def bezier_curve(poles: np.ndarray) -> Geom_BezierCurve:
    """poles : (d+1, 3) float -> Geom_BezierCurve."""
    return Geom_BezierCurve(_pole_row(poles))


def _surface(surfaces, g: int):
    uk, vk = surfaces.u_knots.of(g), surfaces.v_knots.of(g)
    if len(uk[0]) == 0 and len(vk[0]) == 0:
        return bezier_surface(surfaces.poles[g])
    return bspline_surface(surfaces.poles[g], uk, vk, tuple(int(x) for x in surfaces.bidegree[g]))


_SEGMENT = TColgp_Array1OfPnt2d(1, 2)  # Geom2d_BezierCurve copies its poles: reused


def segment_2d(p0, p1) -> Geom2d_BezierCurve:
    """A straight pcurve on [0, 1]: a degree-1 Bézier curve."""
    _SEGMENT.SetValue(1, gp_Pnt2d(*p0))
    _SEGMENT.SetValue(2, gp_Pnt2d(*p1))
    return Geom2d_BezierCurve(_SEGMENT)


#: Faces built between two progress reports.
_PROGRESS_EVERY = 500


def build(result: CoreResult, tolerance: float = OCC_CONFUSION, progress=None) -> BuiltShape:
    """Build the B-rep of a core result: shared vertices, shared exact edges, faces, shells, solids.

    progress : optional callable(share done, 0 to 1), called as edges and faces are made."""
    report = progress or (lambda share: None)
    bb = BRep_Builder()
    face_loops = topology.face_loops(result)
    pieces = topology.edge_pieces(result, face_loops, tolerance)
    occ_edges = _build_edges(bb, result, pieces, tolerance, report)
    occ_faces = _build_faces(bb, result, face_loops, occ_edges, tolerance, report)
    return _assemble(bb, result, occ_faces)


def _build_edges(
    bb: BRep_Builder, result: CoreResult, pieces: topology.Pieces, tolerance: float, report
) -> list[list[tuple]]:
    """Per boundary segment, its pieces (edge, t0, t1) in curve direction: one Bézier
    edge per piece of :func:`.topology.edge_pieces` (the STEP writer's), on its shared
    vertices."""
    vertices = []
    for p in pieces.vertices.tolist():
        v = TopoDS_Vertex()
        bb.MakeVertex(v, gp_Pnt(*p), tolerance)
        vertices.append(v)
    first, pole_first = pieces.first.tolist(), pieces.pole_first.tolist()
    start, end, t = pieces.start.tolist(), pieces.end.tolist(), pieces.t.tolist()
    total = result.edges.count + result.face_count
    occ_edges = []
    for s in range(result.edges.count):
        if s % _PROGRESS_EVERY == 0:
            report(s / total)
        out = []
        for k in range(first[s], first[s + 1]):
            e = TopoDS_Edge()
            bb.MakeEdge(e, bezier_curve(pieces.poles[pole_first[k] : pole_first[k + 1]]), tolerance)
            va, vb = vertices[start[k]], vertices[end[k]]
            bb.Add(e, va.Oriented(TopAbs_FORWARD))
            bb.Add(e, vb.Oriented(TopAbs_REVERSED))
            bb.UpdateVertex(va, 0.0, e, tolerance)
            bb.UpdateVertex(vb, 1.0, e, tolerance)
            bb.Range(e, 0.0, 1.0)
            out.append((e, *t[k]))
        occ_edges.append(out)
    return occ_edges


def _build_faces(
    bb: BRep_Builder,
    result: CoreResult,
    face_loops: list[list[int]],
    occ_edges: list[list[tuple]],
    tolerance: float,
    report,
) -> list:
    """The faces, in face order: each face's surface, and a wire per loop of the
    segments' edges with their pcurves on it (straight lines in (u, v))."""
    edges, faces, surfaces = result.edges, result.faces, result.surfaces
    uv = faces.loop_uv.tolist()
    loop_edge = edges.loop_edge.tolist()
    loop_fwd = edges.loop_forward.tolist()
    offs = faces.loops.offsets.tolist()
    total = edges.count + result.face_count
    occ_surfaces = [_surface(surfaces, g) for g in range(surfaces.count)]
    occ_faces = []
    for f, lids in enumerate(face_loops):
        if f % _PROGRESS_EVERY == 0:
            report((edges.count + f) / total)
        g = int(faces.face_group[f])
        face = TopoDS_Face()
        bb.MakeFace(face, occ_surfaces[g], tolerance)
        for lid in lids:
            wire = TopoDS_Wire()
            bb.MakeWire(wire)
            lo, hi = offs[lid], offs[lid + 1]
            for c in range(lo, hi):
                nxt = c + 1 if c + 1 < hi else lo
                pieces = occ_edges[loop_edge[c]]
                fwd = loop_fwd[c]
                p0, p1 = (uv[c], uv[nxt]) if fwd else (uv[nxt], uv[c])  # curve direction
                if len(pieces) == 1:
                    bb.UpdateEdge(pieces[0][0], segment_2d(p0, p1), face, tolerance)
                else:
                    d = (p1[0] - p0[0], p1[1] - p0[1])
                    at = [p0, *((p0[0] + t * d[0], p0[1] + t * d[1]) for _, _, t in pieces[:-1]), p1]
                    for k, (e, _, _) in enumerate(pieces):
                        bb.UpdateEdge(e, segment_2d(at[k], at[k + 1]), face, tolerance)
                for e, _, _ in pieces if fwd else pieces[::-1]:
                    bb.Add(wire, e.Oriented(TopAbs_FORWARD if fwd else TopAbs_REVERSED))
            wire.Closed(True)
            bb.Add(face, wire)
        occ_faces.append(face)
    return occ_faces


def _assemble(bb: BRep_Builder, result: CoreResult, faces: list) -> BuiltShape:
    """One shell per component; a solid per outward closed shell, holding the inner
    shells (voids) the mesh puts inside it, their faces facing into the void (out of
    the material, as Open CASCADE's solids want them); a compound of several parts.
    The faces come in :meth:`CoreResult.shape_face_order`, which puts each solid's
    outer shell first and its voids right after it."""
    order = result.shape_face_order()
    mesh = result.mesh
    comp_of_face = result.faces.groups.component[result.faces.face_group][order]
    parts = []
    solids = shells = voids = 0
    current: TopoDS_Solid | None = None
    starts = np.flatnonzero(np.r_[True, comp_of_face[1:] != comp_of_face[:-1], True]).tolist()
    for lo, hi in zip(starts[:-1], starts[1:]):
        comp = int(comp_of_face[lo])
        shell = TopoDS_Shell()
        bb.MakeShell(shell)
        for f in order[lo:hi].tolist():
            bb.Add(shell, faces[f])
        shells += 1
        if not mesh.closed[comp]:
            parts.append(shell)
            continue
        shell.Closed(True)
        if mesh.void[comp]:
            if current is None:
                raise InternalError("a void shell comes before the outer shell of its solid")
            bb.Add(current, shell)
            voids += 1
            continue
        current = TopoDS_Solid()
        bb.MakeSolid(current)
        bb.Add(current, shell)
        parts.append(current)
        solids += 1
    if len(parts) == 1:
        top = parts[0]
    else:
        top = TopoDS_Compound()
        bb.MakeCompound(top)
        for p in parts:
            bb.Add(top, p)
    return BuiltShape(top, faces, shells, solids, voids)


def wireframe(segments: np.ndarray, tolerance: float = OCC_CONFUSION) -> TopoDS_Compound:
    """A compound of straight edges, one per segment (s, 2, 3), sharing a vertex
    where segments share an end point exactly."""
    bb = BRep_Builder()
    out = TopoDS_Compound()
    bb.MakeCompound(out)
    points, inverse = np.unique(segments.reshape(-1, 3), axis=0, return_inverse=True)
    vertices = []
    for p in points.tolist():
        v = TopoDS_Vertex()
        bb.MakeVertex(v, gp_Pnt(*p), tolerance)
        vertices.append(v)
    for a, b in inverse.reshape(-1, 2).tolist():
        if a == b:
            continue  # two control points in one place: no segment to draw
        edge = BRepBuilderAPI_MakeEdge(vertices[a], vertices[b])
        if not edge.IsDone():
            raise OccError("Open CASCADE could not make a control-net edge")
        bb.Add(out, edge.Edge())
    return out
