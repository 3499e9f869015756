"""The STEP file of a core result, written as text from its arrays (docs/design.md,
"The STEP writer").

The same B-rep as :func:`ffd2step.occ_impl.brep.build` makes, in the entities Open
CASCADE's STEP writer gives it (:func:`ffd2step.occ_impl.step.write_step`): one
``VERTEX_POINT`` per B-rep vertex (a mesh vertex per component, and the points where a
segment is split: :mod:`.topology`), one ``EDGE_CURVE`` per edge on its Bézier curve (a
``B_SPLINE_CURVE_WITH_KNOTS`` with ``.PIECEWISE_BEZIER_KNOTS.``), in a
``SURFACE_CURVE`` with a degree-1 pcurve on [0, 1] on each face it bounds; one
``ADVANCED_FACE`` per face on its group's ``B_SPLINE_SURFACE_WITH_KNOTS`` (a Bézier
patch: ``.PIECEWISE_BEZIER_KNOTS.``), a ``FACE_BOUND`` per loop; one shell per
component, closed ones in a ``MANIFOLD_SOLID_BREP`` (``BREP_WITH_VOIDS`` with the
voids, each an ``ORIENTED_CLOSED_SHELL`` reversed, as Open CASCADE writes them), open
ones in a ``SHELL_BASED_SURFACE_MODEL``; several parts as an assembly of one product
each, as Open CASCADE writes a compound. The header is :mod:`.occ_impl.step`'s: the
file name, the fixed :data:`TIMESTAMP`, ffd2step as originating system, the
provenance strings; the schema's protocol and the unit's entities are Open CASCADE's.

Entities are numbered kind by kind (points, curves, surfaces, pcurves, edges, loops,
faces, shells), each kind formatted in one ``%`` over a joined template, not one
entity at a time: the text of fandisk's 8,500 faces in a fraction of Open CASCADE's
time (``python scripts/step_writer_cost.py``). Reals are written with 17
significant digits (:data:`REAL_FORMAT`), so every one reads back bit for bit; the
same core result gives the same bytes.

Owns: :func:`write_step`, :func:`step_text`, the real formats and the timestamp of
every STEP file. Layer ``step``: may import base, ``geometry``, ``io``, ``mesh``,
``core`` and ``cad`` (numpy only, no Open CASCADE).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..core.result import CoreResult
from ..geometry import polygons as pg
from ..settings import Schema, Unit
from ..tolerances import OCC_CONFUSION
from . import topology

#: How a real is written: 17 significant digits, what a binary64 needs to be read
#: back exactly (IEEE 754-2008, 5.12.2), with no zero suppression, where its
#: magnitude is in :data:`REAL_FORMAT_RANGE`. Open CASCADE formats each real into a
#: buffer of 24 characters, and a negative one with a three-digit exponent takes 24
#: and its terminating zero in this format: those (no geometry's numbers, which are
#: of the model's size or exactly 0) and 0 itself get :data:`REAL_FORMAT_OUTSIDE`,
#: 16 digits, 23 characters at most. Both writers use them.
REAL_FORMAT = "%.16E"
REAL_FORMAT_OUTSIDE = "%.15E"
REAL_FORMAT_RANGE = (1e-99, 1e100)

#: The header timestamp of every file: fixed, so output is reproducible.
TIMESTAMP = "2000-01-01T00:00:00"

#: Per schema: the FILE_SCHEMA name, and the application protocol's name, year and
#: context, as Open CASCADE writes them.
SCHEMAS = {
    Schema.AP214: (
        "AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }",
        "automotive_design",
        2000,
        "core data for automotive mechanical design processes",
    ),
    Schema.AP242: (
        "AP242_MANAGED_MODEL_BASED_3D_ENGINEERING_MIM_LF {1 0 10303 442 1 1 4 }",
        "ap242_managed_model_based_3d_engineering",
        2013,
        "Managed model based 3d engineering",
    ),
}

#: The share of writing a file done once its points, curves and surfaces are formatted
#: (their reals are most of the text: fandisk's profile).
GEOMETRY_SHARE = 0.5

#: The uncertainty Open CASCADE's writer declares (its confusion, as it writes it).
UNCERTAINTY = "1.0000000000000002E-07"

_ZERO_LONG = REAL_FORMAT % 0.0  # what REAL_FORMAT makes of 0 ...
_ZERO = REAL_FORMAT_OUTSIDE % 0.0  # ... and what it is written as
_BEZIER_KNOTS = ".PIECEWISE_BEZIER_KNOTS."


class _Ids:
    """Entity numbers handed out in blocks."""

    def __init__(self) -> None:
        self.next = 1

    def block(self, n: int) -> np.ndarray:
        """(n,) int: the next n numbers."""
        out = np.arange(self.next, self.next + n, dtype=np.int64)
        self.next += n
        return out

    def one(self) -> int:
        self.next += 1
        return self.next - 1


def _reals_ok(values: np.ndarray) -> bool:
    """Whether every real is 0 or has a magnitude in :data:`REAL_FORMAT_RANGE`."""
    mag = np.abs(values)
    return bool(np.all((mag == 0) | ((mag >= REAL_FORMAT_RANGE[0]) & (mag < REAL_FORMAT_RANGE[1]))))


def real(x: float) -> str:
    """One real as Open CASCADE's writer is told to write it (:data:`REAL_FORMAT`)."""
    lo, hi = REAL_FORMAT_RANGE
    return (REAL_FORMAT if lo <= abs(x) < hi else REAL_FORMAT_OUTSIDE) % x


def _rows(template: str, ids: np.ndarray, values: np.ndarray) -> str:
    """``template`` (one entity's line, ``%d`` for its number then REAL_FORMAT for
    each of the ``values`` row's reals) for every row: ids (n,) int, values (n, m)
    float. Formatted in one ``%``; zeros written as :data:`REAL_FORMAT_OUTSIDE`
    does, and a batch with a real out of range one real at a time."""
    n = len(ids)
    if n == 0:
        return ""
    if not _reals_ok(values):
        return "".join(
            template.replace(REAL_FORMAT, "%s") % (i, *map(real, row)) for i, row in zip(ids.tolist(), values.tolist())
        )
    table = np.empty((n, 1 + values.shape[1]))
    table[:, 0], table[:, 1:] = ids, values
    text = (template * n) % tuple(table.ravel().tolist())
    return text.replace(_ZERO_LONG, _ZERO)  # no other real's text holds it: one digit before the point


def _refs(template: str, ids: np.ndarray, refs: np.ndarray) -> str:
    """``template`` (``%d`` for the entity's number, then one per column of ``refs``)
    for every row: ids (n,) int, refs (n, m) int; in one ``%``."""
    if len(ids) == 0:
        return ""
    table = np.column_stack([ids, refs]).astype(np.int64)
    return (template * len(ids)) % tuple(table.ravel().tolist())


def _lists(ids: np.ndarray, items: np.ndarray, offsets: np.ndarray) -> list[str]:
    """The reference list ``#a,#b,...`` of each of ``ids`` (n,): ``items[offsets[i]:
    offsets[i+1]]``."""
    refs = ("#" + items.astype(str).astype(object)).tolist() if len(items) else []
    bounds = offsets.tolist()
    return [",".join(refs[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]


def _string(s: str) -> str:
    """A STEP string literal: apostrophes and backslashes doubled (ISO 10303-21, 6.4.3)."""
    return "'" + s.replace("\\", "\\\\").replace("'", "''") + "'"


def _knot_text(values: np.ndarray, mults: np.ndarray, degree: int) -> tuple[str, str]:
    """(multiplicities, knots) of a clamped vector on [0, 1] with interior ``values``."""
    mul = ",".join(str(int(m)) for m in [degree + 1, *mults.tolist(), degree + 1])
    kts = ",".join(real(float(v)) for v in [0.0, *values.tolist(), 1.0])
    return mul, kts


def step_text(
    result: CoreResult,
    product_name: str,
    schema: Schema | str = Schema.AP214,
    unit: Unit | str = Unit.MM,
    file_name: str = "",
    descriptions: list[str] | None = None,
    tolerance: float = OCC_CONFUSION,
    progress: Callable[[float], None] | None = None,
) -> str:
    """The STEP file of ``result``'s B-rep, as text (see the module's docstring);
    ``descriptions``: the header's FILE_DESCRIPTION strings (default: one empty);
    ``progress`` hears :data:`GEOMETRY_SHARE` once the points, curves and surfaces are
    written."""
    schema, unit = Schema(schema), Unit(unit)
    ids = _Ids()
    name, protocol, year, context = SCHEMAS[schema]
    head = _header(file_name, descriptions, name)
    out: list[str] = []
    apd, app = ids.one(), ids.one()
    out.append(f"#{apd} = APPLICATION_PROTOCOL_DEFINITION('international standard','{protocol}',{year},#{app});\n")
    out.append(f"#{app} = APPLICATION_CONTEXT('{context}');\n")
    body = _Body(result, ids, tolerance)
    geometry = body.text(progress or (lambda share: None))
    parts = body.parts  # (kind, item id) per part
    placement = ids.one()
    out.append(_axis(placement, ids))
    out += _products(parts, product_name, placement, app, unit, ids)
    return head + "".join(out) + geometry + "ENDSEC;\nEND-ISO-10303-21;\n"


def _header(file_name: str, descriptions: list[str] | None, schema: str) -> str:
    strings = ",".join(_string(s) for s in (descriptions or [""]))
    system = _string(f"ffd2step {__version__}")
    return (
        "ISO-10303-21;\nHEADER;\n"
        f"FILE_DESCRIPTION(({strings}),'2;1');\n"
        f"FILE_NAME({_string(file_name)},'{TIMESTAMP}',(''),(''),{system},{system},'Unknown');\n"
        f"FILE_SCHEMA(('{schema}'));\nENDSEC;\nDATA;\n"
    )


def _axis(n: int, ids: _Ids) -> str:
    """The identity placement ``#n``, as Open CASCADE writes it."""
    o, z, x = ids.one(), ids.one(), ids.one()
    zero, one = _ZERO, REAL_FORMAT % 1.0
    return (
        f"#{n} = AXIS2_PLACEMENT_3D('',#{o},#{z},#{x});\n"
        f"#{o} = CARTESIAN_POINT('',({zero},{zero},{zero}));\n"
        f"#{z} = DIRECTION('',({zero},{zero},{one}));\n"
        f"#{x} = DIRECTION('',({one},{zero},-{zero}));\n"
    )


def _context(n: int, unit: Unit, ids: _Ids) -> str:
    """The 3D representation context ``#n`` with its units and uncertainty."""
    length = ids.one()
    lines = []
    if unit is Unit.IN:
        dims, measure, mm = ids.one(), ids.one(), ids.one()
        z, one = _ZERO, REAL_FORMAT % 1.0
        lines += [
            f"#{length} = ( CONVERSION_BASED_UNIT('INCH',#{measure}) LENGTH_UNIT() NAMED_UNIT(#{dims}) );\n",
            f"#{dims} = DIMENSIONAL_EXPONENTS({one},{z},{z},{z},{z},{z},{z});\n",
            f"#{measure} = LENGTH_MEASURE_WITH_UNIT({REAL_FORMAT % 25.4},#{mm});\n",
            f"#{mm} = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );\n",
        ]
    else:
        prefix = ".MILLI." if unit is Unit.MM else "$"
        lines.append(f"#{length} = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT({prefix},.METRE.) );\n")
    angle, solid, unc = ids.one(), ids.one(), ids.one()
    lines += [
        f"#{angle} = ( NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.) );\n",
        f"#{solid} = ( NAMED_UNIT(*) SI_UNIT($,.STERADIAN.) SOLID_ANGLE_UNIT() );\n",
        f"#{unc} = UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE({UNCERTAINTY}),#{length},"
        "'distance_accuracy_value','confusion accuracy');\n",
    ]
    return (
        f"#{n} = ( GEOMETRIC_REPRESENTATION_CONTEXT(3) GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#{unc})) "
        f"GLOBAL_UNIT_ASSIGNED_CONTEXT((#{length},#{angle},#{solid})) "
        "REPRESENTATION_CONTEXT('Context #1','3D Context with UNIT and UNCERTAINTY') );\n" + "".join(lines)
    )


def _product(name: str, app: int, ids: _Ids) -> tuple[int, int, int, list[str]]:
    """A product and its definition: (its shape definition, its definition, the
    product, the lines)."""
    pds, pd, pdf, prod, pc, pdc = (ids.one() for _ in range(6))
    s = _string(name)
    return (
        pds,
        pd,
        prod,
        [
            f"#{pds} = PRODUCT_DEFINITION_SHAPE('','',#{pd});\n",
            f"#{pd} = PRODUCT_DEFINITION('design','',#{pdf},#{pdc});\n",
            f"#{pdf} = PRODUCT_DEFINITION_FORMATION('','',#{prod});\n",
            f"#{prod} = PRODUCT({s},{s},'',(#{pc}));\n",
            f"#{pc} = PRODUCT_CONTEXT('',#{app},'mechanical');\n",
            f"#{pdc} = PRODUCT_DEFINITION_CONTEXT('part definition',#{app},'design');\n",
        ],
    )


#: The representation of a part of each kind.
_REPRESENTATION = {"solid": "ADVANCED_BREP_SHAPE_REPRESENTATION", "shell": "MANIFOLD_SURFACE_SHAPE_REPRESENTATION"}


def _products(parts: list[tuple[str, int]], name: str, placement: int, app: int, unit: Unit, ids: _Ids) -> list[str]:
    """The product of one part, or an assembly of one product per part (as Open
    CASCADE writes a compound), each part's representation holding its item."""
    out: list[str] = []

    def part(kind: str, item: int) -> tuple[int, int]:
        sdr, (pds, pd, prod, lines) = ids.one(), _product(name, app, ids)
        rep, ctx = ids.one(), ids.one()
        out.append(f"#{sdr} = SHAPE_DEFINITION_REPRESENTATION(#{pds},#{rep});\n")
        out.extend(lines)
        out.append(f"#{rep} = {_REPRESENTATION[kind]}('',(#{placement},#{item}),#{ctx});\n")
        out.append(_context(ctx, unit, ids))
        out.append(f"#{ids.one()} = PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#{prod}));\n")
        return pd, rep

    if len(parts) == 1:
        part(*parts[0])
        return out
    sdr, (pds, top_pd, prod, lines) = ids.one(), _product(name, app, ids)
    rep, ctx = ids.one(), ids.one()
    places = [ids.one() for _ in parts]
    out.append(f"#{sdr} = SHAPE_DEFINITION_REPRESENTATION(#{pds},#{rep});\n")
    out.extend(lines)
    out.append(f"#{rep} = SHAPE_REPRESENTATION('',({','.join(f'#{p}' for p in [placement, *places])}),#{ctx});\n")
    out.extend(_axis(p, ids) for p in places)
    out.append(_context(ctx, unit, ids))
    out.append(f"#{ids.one()} = PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#{prod}));\n")
    for k, ((kind, item), place) in enumerate(zip(parts, places), 1):
        pd, part_rep = part(kind, item)
        cdsr, rel, idt, pds_k, nauo = (ids.one() for _ in range(5))
        out += [
            f"#{cdsr} = CONTEXT_DEPENDENT_SHAPE_REPRESENTATION(#{rel},#{pds_k});\n",
            f"#{rel} = ( REPRESENTATION_RELATIONSHIP('','',#{part_rep},#{rep}) "
            f"REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION(#{idt}) SHAPE_REPRESENTATION_RELATIONSHIP() );\n",
            f"#{idt} = ITEM_DEFINED_TRANSFORMATION('','',#{placement},#{place});\n",
            f"#{pds_k} = PRODUCT_DEFINITION_SHAPE('Placement','Placement of an item',#{nauo});\n",
            f"#{nauo} = NEXT_ASSEMBLY_USAGE_OCCURRENCE('{k}','','',#{top_pd},#{pd},$);\n",
        ]
    return out


class _Body:
    """The geometry and topology entities of a core result, numbered from ``ids``."""

    def __init__(self, result: CoreResult, ids: _Ids, tolerance: float) -> None:
        self.result, self.ids = result, ids
        self.loops_of_face = topology.face_loops(result)
        self.pieces = topology.edge_pieces(result, self.loops_of_face, tolerance)
        self.parts: list[tuple[str, int]] = []

    def text(self, progress: Callable[[float], None]) -> str:
        out: list[str] = []
        vertex = self._vertices(out)
        curve = self._curves(out)
        surface = self._surfaces(out)
        progress(GEOMETRY_SHARE)
        uses = _uses(self.result, self.loops_of_face, self.pieces)
        pcurve = self._pcurves(out, uses, surface)
        edge = self._edges(out, vertex, curve, pcurve)
        face = self._faces(out, uses, edge, surface)
        self._shells(out, face)
        return "".join(out)

    def _vertices(self, out: list[str]) -> np.ndarray:
        """VERTEX_POINTs: their numbers (v,)."""
        v = self.pieces.vertices
        pts, ids = self.ids.block(len(v)), self.ids.block(len(v))
        out.append(_rows(f"#%d = CARTESIAN_POINT('',({REAL_FORMAT},{REAL_FORMAT},{REAL_FORMAT}));\n", pts, v))
        out.append(_refs("#%d = VERTEX_POINT('',#%d);\n", ids, pts[:, None]))
        return ids

    def _curves(self, out: list[str]) -> np.ndarray:
        """The pieces' curves: their numbers (k,)."""
        pc = self.pieces
        poles = self.ids.block(len(pc.poles))
        out.append(_rows(f"#%d = CARTESIAN_POINT('',({REAL_FORMAT},{REAL_FORMAT},{REAL_FORMAT}));\n", poles, pc.poles))
        curves = self.ids.block(len(pc.degree))
        for d in np.unique(pc.degree).tolist():
            sel = np.nonzero(pc.degree == d)[0]
            refs = poles[pc.pole_first[sel][:, None] + np.arange(d + 1)]
            knots = f"({d + 1},{d + 1}),({_ZERO},{REAL_FORMAT % 1.0})"
            template = (
                f"#%d = B_SPLINE_CURVE_WITH_KNOTS('',{d},({','.join(['#%d'] * (d + 1))}),"
                f".UNSPECIFIED.,.F.,.F.,{knots},{_BEZIER_KNOTS});\n"
            )
            out.append(_refs(template, curves[sel], refs))
        return curves

    def _surfaces(self, out: list[str]) -> np.ndarray:
        """The groups' surfaces: their numbers (g,), 0 for a group no face is on."""
        s = self.result.surfaces
        used = np.zeros(s.count, dtype=bool)
        used[self.result.faces.face_group] = True
        number = np.zeros(s.count, dtype=np.int64)
        for items in _classes(s, np.nonzero(used)[0]):
            stacked = np.stack([s.poles[g] for g in items.tolist()])  # (k, nu, nv, 3)
            k, nu, nv = stacked.shape[:3]
            poles = self.ids.block(k * nu * nv)
            out.append(
                _rows(
                    f"#%d = CARTESIAN_POINT('',({REAL_FORMAT},{REAL_FORMAT},{REAL_FORMAT}));\n",
                    poles,
                    stacked.reshape(-1, 3),
                )
            )
            number[items] = self.ids.block(k)
            grid = "(" + ",".join(["(" + ",".join(["#%d"] * nv) + ")"] * nu) + ")"
            p, q = (int(x) for x in s.bidegree[items[0]])
            uv, vv = s.u_knots.of(int(items[0]))[0], s.v_knots.of(int(items[0]))[0]
            if len(uv) == 0 and len(vv) == 0:  # Bézier patches: one template for all
                unit_range = f"({_ZERO},{REAL_FORMAT % 1.0})"
                knots = f"({p + 1},{p + 1}),({q + 1},{q + 1}),{unit_range},{unit_range}"
                template = (
                    f"#%d = B_SPLINE_SURFACE_WITH_KNOTS('',{p},{q},{grid},.UNSPECIFIED.,.F.,.F.,.F.,"
                    f"{knots},{_BEZIER_KNOTS});\n"
                )
                out.append(_refs(template, number[items], poles.reshape(k, -1)))
                continue
            for row, g in enumerate(items.tolist()):
                um, uk = _knot_text(*s.u_knots.of(g), p)
                vm, vk = _knot_text(*s.v_knots.of(g), q)
                refs = grid % tuple(poles[row * nu * nv : (row + 1) * nu * nv].tolist())
                out.append(
                    f"#{number[g]} = B_SPLINE_SURFACE_WITH_KNOTS('',{p},{q},{refs},.UNSPECIFIED.,.F.,.F.,.F.,"
                    f"({um}),({vm}),({uk}),({vk}),.UNSPECIFIED.);\n"
                )
        return number

    def _pcurves(self, out: list[str], uses: _Uses, surface: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One pcurve per (piece, face) (a piece used twice by a face, the last use's,
        as Open CASCADE keeps it): (their numbers, their pieces), by piece."""
        key = uses.piece * self.result.face_count + uses.face
        last = len(key) - 1 - np.unique(key[::-1], return_index=True)[1]  # sorted by key: by piece
        n = len(last)
        pts, curves, defs, pcs = (self.ids.block(2 * n), self.ids.block(n), self.ids.block(n), self.ids.block(n))
        ctx = self.ids.one()
        uv = np.stack([uses.uv0[last], uses.uv1[last]], axis=1).reshape(-1, 2)
        out.append(_rows(f"#%d = CARTESIAN_POINT('',({REAL_FORMAT},{REAL_FORMAT}));\n", pts, uv))
        out.append(
            _refs(
                "#%d = B_SPLINE_CURVE_WITH_KNOTS('',1,(#%d,#%d),.UNSPECIFIED.,.F.,.F.,(2,2),"
                f"({_ZERO},{REAL_FORMAT % 1.0}),{_BEZIER_KNOTS});\n",
                curves,
                pts.reshape(n, 2),
            )
        )
        out.append(_refs(f"#%d = DEFINITIONAL_REPRESENTATION('',(#%d),#{ctx});\n", defs, curves[:, None]))
        out.append(
            f"#{ctx} = ( GEOMETRIC_REPRESENTATION_CONTEXT(2) PARAMETRIC_REPRESENTATION_CONTEXT() "
            "REPRESENTATION_CONTEXT('2D SPACE','') );\n"
        )
        on = surface[self.result.faces.face_group[uses.face[last]]]
        out.append(_refs("#%d = PCURVE('',#%d,#%d);\n", pcs, np.stack([on, defs], axis=1)))
        return pcs, uses.piece[last]

    def _edges(self, out: list[str], vertex: np.ndarray, curve: np.ndarray, pcurve) -> np.ndarray:
        """SURFACE_CURVEs and EDGE_CURVEs, one per piece: the edges' numbers (k,)."""
        pcs, of_piece = pcurve
        k = len(curve)
        sc, ec = self.ids.block(k), self.ids.block(k)
        first = np.searchsorted(of_piece, np.arange(k + 1))
        lists = _lists(sc, pcs, first)
        curves = curve.tolist()
        out.append(
            "".join(
                f"#{i} = SURFACE_CURVE('',#{c},({p}),.PCURVE_S1.);\n" for i, c, p in zip(sc.tolist(), curves, lists)
            )
        )
        pc = self.pieces
        out.append(
            _refs("#%d = EDGE_CURVE('',#%d,#%d,#%d,.T.);\n", ec, np.stack([vertex[pc.start], vertex[pc.end], sc], 1))
        )
        return ec

    def _faces(self, out: list[str], uses: _Uses, edge: np.ndarray, surface: np.ndarray) -> np.ndarray:
        """ORIENTED_EDGEs, EDGE_LOOPs, FACE_BOUNDs, ADVANCED_FACEs: the faces' numbers (f,)."""
        result = self.result
        n = len(uses.piece)
        oe = self.ids.block(n)
        sense = np.array([".F.", ".T."], dtype=object)[uses.forward.astype(np.int64)].tolist()
        out.append(
            "".join(
                f"#{i} = ORIENTED_EDGE('',*,*,#{e},{s});\n"
                for i, e, s in zip(oe.tolist(), edge[uses.piece].tolist(), sense)
            )
        )
        nloops = len(uses.loop_first) - 1
        el, fb = self.ids.block(nloops), self.ids.block(nloops)
        lists = _lists(el, oe[uses.order], uses.loop_first)
        out.append("".join(f"#{i} = EDGE_LOOP('',({x}));\n" for i, x in zip(el.tolist(), lists)))
        void = self._void_faces()
        loop_face = uses.loop_face
        same = np.where(void[loop_face], ".F.", ".T.").tolist()
        out.append("".join(f"#{b} = FACE_BOUND('',#{e},{s});\n" for b, e, s in zip(fb.tolist(), el.tolist(), same)))
        faces = self.ids.block(result.face_count)
        bounds = _lists(faces, fb, uses.face_first)
        surf = surface[result.faces.face_group].tolist()
        sense = np.where(void, ".F.", ".T.").tolist()
        out.append(
            "".join(
                f"#{i} = ADVANCED_FACE('',({b}),#{g},{s});\n" for i, b, g, s in zip(faces.tolist(), bounds, surf, sense)
            )
        )
        return faces

    def _void_faces(self) -> np.ndarray:
        """(f,) bool: the faces of a void's shell (written reversed, in a reversed shell)."""
        mesh = self.result.mesh
        comp = self.result.faces.groups.component[self.result.faces.face_group]
        return (mesh.closed & mesh.void)[comp]

    def _shells(self, out: list[str], face: np.ndarray) -> None:
        """One shell per component in :meth:`CoreResult.shape_face_order`; a solid per
        outward closed one with its voids; the parts, into :attr:`parts`."""
        result, mesh = self.result, self.result.mesh
        order = result.shape_face_order()
        comp = result.faces.groups.component[result.faces.face_group][order]
        starts = np.flatnonzero(np.r_[True, comp[1:] != comp[:-1], True]).tolist()
        solid: list | None = None  # [solid's number, its shell, its voids]
        solids: list[list] = []
        for lo, hi in zip(starts[:-1], starts[1:]):
            c = int(comp[lo])
            shell = self.ids.one()
            kind = "CLOSED_SHELL" if mesh.closed[c] else "OPEN_SHELL"
            out.append(f"#{shell} = {kind}('',({','.join(f'#{x}' for x in face[order[lo:hi]].tolist())}));\n")
            if not mesh.closed[c]:
                model = self.ids.one()
                out.append(f"#{model} = SHELL_BASED_SURFACE_MODEL('',(#{shell}));\n")
                self.parts.append(("shell", model))
            elif mesh.void[c]:
                oriented = self.ids.one()
                out.append(f"#{oriented} = ORIENTED_CLOSED_SHELL('',*,#{shell},.F.);\n")
                solid[2].append(oriented)
            else:
                solid = [self.ids.one(), shell, []]
                solids.append(solid)
                self.parts.append(("solid", solid[0]))
        for number, shell, voids in solids:
            if voids:
                out.append(f"#{number} = BREP_WITH_VOIDS('',#{shell},({','.join(f'#{v}' for v in voids)}));\n")
            else:
                out.append(f"#{number} = MANIFOLD_SOLID_BREP('',#{shell});\n")


def _classes(surfaces, items: np.ndarray):
    """``items`` (n,) by (pole grid shape, bidegree, knotted): yields each class's items."""
    nu = surfaces.bidegree[items, 0] + 1 + surfaces.u_knots.extra()[items]
    nv = surfaces.bidegree[items, 1] + 1 + surfaces.v_knots.extra()[items]
    knotted = (surfaces.u_knots.extra() + surfaces.v_knots.extra())[items] > 0
    key = np.stack([nu, nv, surfaces.bidegree[items, 0], surfaces.bidegree[items, 1], knotted], axis=1)
    classes, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    for c in range(len(classes)):
        yield items[inverse == c]


@dataclass(frozen=True)
class _Uses:
    """Every use of a piece by a face's loop, in loop order.

    piece, face : (u,) int; forward : (u,) bool, along the piece's curve;
    uv0, uv1 : (u, 2) float, the pcurve's ends on the face (in curve direction);
    order : (u,) int, the uses in loop order; loop_first : (l + 1,) int, loop l's
    uses are ``order[loop_first[l]:loop_first[l+1]]``; loop_face : (l,) int;
    face_first : (f + 1,) int, face f's loops are ``loop_first`` rows
    ``face_first[f]:face_first[f+1]`` (outer first)
    """

    piece: np.ndarray
    face: np.ndarray
    forward: np.ndarray
    uv0: np.ndarray
    uv1: np.ndarray
    order: np.ndarray
    loop_first: np.ndarray
    loop_face: np.ndarray
    face_first: np.ndarray


def _uses(result: CoreResult, loops_of_face: list[list[int]], pieces: topology.Pieces) -> _Uses:
    """The loops' corners expanded to their segments' pieces (a reversed corner runs
    its pieces last to first), with each piece's pcurve on the face: the corner's
    (u, v) segment between the piece's parameters, its own ends exactly."""
    faces, edges = result.faces, result.edges
    offs = faces.loops.offsets
    corner_loop = pg.polygon_of_corner(offs)
    nxt = pg.next_corner(offs)
    seg, fwd = edges.loop_edge, edges.loop_forward.astype(bool)
    a = np.where(fwd[:, None], faces.loop_uv, faces.loop_uv[nxt])  # curve direction
    b = np.where(fwd[:, None], faces.loop_uv[nxt], faces.loop_uv)
    count = np.diff(pieces.first)[seg]
    corner = np.repeat(np.arange(len(seg)), count)
    rank = pg.rank_in_runs(count)
    n = count[corner]
    k = np.where(fwd[corner], rank, n - 1 - rank)  # the piece's place on its segment
    piece = pieces.first[seg[corner]] + k
    t0, t1 = pieces.t[piece, 0][:, None], pieces.t[piece, 1][:, None]
    p0, p1 = a[corner], b[corner]
    d = p1 - p0
    uv0 = np.where(k[:, None] == 0, p0, p0 + t0 * d)
    uv1 = np.where(k[:, None] == n[:, None] - 1, p1, p0 + t1 * d)
    # the loops in face order, the outer one first
    loop_order = np.array([lid for lids in loops_of_face for lid in lids], dtype=np.int64)
    use_first = pg.offsets_from_sizes(np.bincount(corner_loop[corner], minlength=len(offs) - 1))
    size = np.diff(use_first)[loop_order]
    order = np.repeat(use_first[loop_order], size) + pg.rank_in_runs(size)
    loops_per_face = np.array([len(lids) for lids in loops_of_face], dtype=np.int64)
    return _Uses(
        piece=piece,
        face=faces.loops.face[corner_loop[corner]],
        forward=fwd[corner],
        uv0=uv0,
        uv1=uv1,
        order=order,
        loop_first=pg.offsets_from_sizes(size),
        loop_face=faces.loops.face[loop_order],
        face_first=pg.offsets_from_sizes(loops_per_face),
    )


def write_step(
    result: CoreResult,
    path: str | os.PathLike,
    product_name: str,
    schema: Schema | str = Schema.AP214,
    unit: Unit | str = Unit.MM,
    file_name: str | None = None,
    descriptions: list[str] | None = None,
    tolerance: float = OCC_CONFUSION,
    progress: Callable[[float], None] | None = None,
) -> None:
    """Write ``result``'s STEP file to ``path`` (the caller handles temporary names);
    ``file_name``: the name in the header (default: ``path``'s); ``progress`` hears
    the share done (0 to 1) as parts of the text are made and once it is written."""
    name = file_name or Path(path).name
    text = step_text(result, product_name, schema, unit, name, descriptions, tolerance, progress)
    with open(path, "wb") as out:
        out.write(text.encode())
    if progress is not None:
        progress(1.0)
