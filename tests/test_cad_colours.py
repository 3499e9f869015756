"""A STEP part's colours survive the conversion (docs/design.md, "CAD parts"): every
solid and face of the result has its input's colour, the pieces of a face split along
knot planes its face's. Checked from the input: points inside each input face, mapped
by ``Lattice.deform``, land on a face of the file read back whose colour (read by
Open CASCADE's document reader here, not by the converter's code) is the input face's;
build123d reads a coloured assembly's parts back in their colours; a real part's
styled items are counted in the file's text."""

import re
from collections import Counter

import numpy as np
import pytest
from conftest import ROOT, missing, run

import ffd2step
from ffd2step.settings import Settings

bd = pytest.importorskip("build123d")

from OCP.BRep import BRep_Builder, BRep_Tool  # noqa: E402
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex  # noqa: E402
from OCP.BRepExtrema import BRepExtrema_DistShapeShape  # noqa: E402
from OCP.BRepMesh import BRepMesh_IncrementalMesh  # noqa: E402
from OCP.gp import gp_Pnt  # noqa: E402
from OCP.Quantity import Quantity_Color, Quantity_ColorRGBA, Quantity_TypeOfColor  # noqa: E402
from OCP.STEPCAFControl import STEPCAFControl_Reader, STEPCAFControl_Writer  # noqa: E402
from OCP.STEPControl import STEPControl_AsIs  # noqa: E402
from OCP.TCollection import TCollection_ExtendedString  # noqa: E402
from OCP.TDF import TDF_LabelSequence  # noqa: E402
from OCP.TDocStd import TDocStd_Document  # noqa: E402
from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID  # noqa: E402
from OCP.TopExp import TopExp  # noqa: E402
from OCP.TopLoc import TopLoc_Location  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Compound  # noqa: E402
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape, TopTools_IndexedMapOfShape  # noqa: E402
from OCP.XCAFDoc import XCAFDoc_ColorType, XCAFDoc_DocumentTool, XCAFDoc_ShapeTool  # noqa: E402

SURF = XCAFDoc_ColorType.XCAFDoc_ColorSurf
RED, GREEN, BLUE, GREY = (0.8, 0.1, 0.1), (0.1, 0.7, 0.2), (0.1, 0.2, 0.9), (0.5, 0.5, 0.5)
#: Colours are written as text and read back through sRGB: equal to this.
COLOUR_ABS = 1e-6
#: A mapped point lies on its face within this share of the diagonal.
POINT_REL = 1e-9


def _map(shape, kind):
    out = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, kind, out)
    return [out.FindKey(i) for i in range(1, out.Extent() + 1)]


def _document():
    return TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))


def _rgba(rgb):
    return Quantity_ColorRGBA(Quantity_Color(*rgb, Quantity_TypeOfColor.Quantity_TOC_RGB), 1.0)


def _read(path):
    """(the file's shape, a function giving a face of it its colour: its own, else its
    solid's), by Open CASCADE's document reader."""
    reader = STEPCAFControl_Reader()
    reader.SetColorMode(True)
    assert reader.ReadFile(str(path)) == 1
    doc = _document()
    assert reader.Transfer(doc)
    shapes, colours = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main()), XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    free = TDF_LabelSequence()
    shapes.GetFreeShapes(free)
    assert free.Length() == 1
    shape = XCAFDoc_ShapeTool.GetShape_s(free.Value(1))

    def colour_of(s):
        c = Quantity_ColorRGBA()
        if colours.GetColor(s, SURF, c):
            rgb = c.GetRGB()
            return rgb.Red(), rgb.Green(), rgb.Blue()
        return None

    solids = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_FACE, TopAbs_SOLID, solids)

    def face_colour(face):
        own = colour_of(face)
        return own if own is not None else colour_of(solids.FindFromKey(face).First())

    return shape, face_colour, doc  # the document holds the shapes' colours: kept alive


def _coloured_part(path):
    """A file of one part holding two solids (a box and a cylinder beside it): the box
    blue with a red top, the cylinder grey with a green side."""
    box, peg = bd.Box(20, 16, 10).wrapped, (bd.Pos(22, 0, 0) * bd.Cylinder(4, 10)).wrapped
    both = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(both)
    builder.Add(both, box)
    builder.Add(both, peg)
    doc = _document()
    shapes, colours = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main()), XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    shapes.AddShape(both, False, False)
    top = max(_map(box, TopAbs_FACE), key=lambda f: bd.Face(TopoDS.Face_s(f)).center().Z)
    side = next(f for f in _map(peg, TopAbs_FACE) if bd.Face(TopoDS.Face_s(f)).geom_type == bd.GeomType.CYLINDER)
    for shape, rgb in ((box, BLUE), (peg, GREY), (top, RED), (side, GREEN)):
        assert colours.SetColor(shape, _rgba(rgb), SURF)
    writer = STEPCAFControl_Writer()
    assert writer.Transfer(doc, STEPControl_AsIs)
    assert writer.Write(str(path)) == 1
    return path


def _inner_points(shape, per_face=6):
    """(faces, points (n, 3)): points inside each face of ``shape`` (its triangles'
    centres in the face's (u, v), on its surface), ``per_face`` of each face at most."""
    BRepMesh_IncrementalMesh(shape, 0.5, False, 0.3, True)
    faces, points = [], []
    for f in _map(shape, TopAbs_FACE):
        face = TopoDS.Face_s(f)
        tri = BRep_Tool.Triangulation_s(face, TopLoc_Location())
        surface = BRep_Tool.Surface_s(face)
        picks = np.linspace(1, tri.NbTriangles(), min(per_face, tri.NbTriangles())).astype(int)
        for k in picks:
            corners = tri.Triangle(int(k)).Get()
            uv = np.mean([(tri.UVNode(c).X(), tri.UVNode(c).Y()) for c in corners], axis=0)
            p = surface.Value(*uv)
            faces.append(face)
            points.append((p.X(), p.Y(), p.Z()))
    return faces, np.array(points)


def _nearest_face(faces, point):
    vertex = BRepBuilderAPI_MakeVertex(gp_Pnt(*point)).Vertex()
    best = (np.inf, None)
    for face in faces:
        dist = BRepExtrema_DistShapeShape(vertex, face)
        if dist.IsDone() and dist.Value() < best[0]:
            best = (dist.Value(), face)
    return best


def test_colours_follow_faces_and_their_pieces(tmp_path):
    """Under a 4x4x4 lattice whose knot planes split the faces, twisted and bent,
    every point inside an input face lands on a result face of the input face's
    colour (its own, else its solid's), and no result face is left without one."""
    src = _coloured_part(tmp_path / "coloured.step")
    settings = Settings(points=(4, 4, 4), shaped=("points",), deformations=(("twist", "z:30"), ("bend", "x:20")))
    conversion = ffd2step.convert_part(src, settings=settings)
    assert conversion.result.knot_split is not None and conversion.result.split  # faces were split
    out = tmp_path / "out.step"
    check = conversion.write_step(out)
    assert check.valid and check.file.solids == 2
    assert conversion.statistics()["colours"] == {"solids": 2, "faces": 2}
    inp, in_colour, _in_doc = _read(src)
    res, out_colour, _out_doc = _read(out)
    in_faces, points = _inner_points(inp)
    images = conversion.lattice.deform(points)
    out_faces = [TopoDS.Face_s(f) for f in _map(res, TopAbs_FACE)]
    assert len(out_faces) > len(_map(inp, TopAbs_FACE))  # pieces
    diag = float(np.linalg.norm(np.ptp(images, axis=0)))
    seen = Counter()
    for face, image in zip(in_faces, images, strict=True):
        want = in_colour(face)
        assert want is not None
        dist, hit = _nearest_face(out_faces, image)
        assert dist < POINT_REL * diag
        got = out_colour(hit)
        assert got is not None and np.allclose(got, want, atol=COLOUR_ABS), (got, want)
        seen[tuple(np.round(want, 3))] += 1
    assert len(seen) == 4  # red, green, blue and grey faces were all sampled
    assert all(out_colour(f) is not None for f in out_faces)


def test_a_coloured_assembly_reads_back_in_its_colours(tmp_path):
    """A build123d assembly of three coloured parts, exported by build123d and read
    back by build123d after the conversion: each part in its colour; a second
    conversion writes the same bytes."""
    plate = bd.Box(30, 20, 4)
    plate.label, plate.color = "plate", bd.Color(*RED)
    pegs = []
    for i, (x, rgb) in enumerate(((-8, GREEN), (8, BLUE))):
        peg = bd.Pos(x, 0, 6) * bd.Cylinder(2, 8)
        peg.label, peg.color = f"peg {i + 1}", bd.Color(*rgb)
        pegs.append(peg)
    src = tmp_path / "frame.step"
    bd.export_step(bd.Compound(children=[plate, *pegs], label="frame"), str(src))
    out = tmp_path / "out.step"
    r = run("convert", src, "-o", out, "--twist", "z:20", "--quiet")
    assert r.returncode == 0, r.stderr

    def colours(path):
        top = bd.import_step(str(path))
        return {c.label: tuple(c.color)[:3] for c in top.children}

    again = tmp_path / "again" / "out.step"
    again.parent.mkdir()
    assert run("convert", src, "-o", again, "--twist", "z:20", "--quiet").returncode == 0
    assert again.read_bytes() == out.read_bytes()  # colours written in a fixed order
    want, got = colours(src), colours(out)
    assert set(want) == {"plate", "peg_1", "peg_2"}
    assert set(got) == set(want)
    for label, rgb in want.items():
        assert np.allclose(got[label], rgb, atol=COLOUR_ABS), label


def test_an_uncoloured_part_gets_no_colour(tmp_path):
    """A part without colours is written without styles (none made up)."""
    src = tmp_path / "plain.step"
    bd.export_step(bd.Box(10, 10, 10), str(src))
    assert "COLOUR_RGB" not in src.read_text()
    out = tmp_path / "out.step"
    ffd2step.convert_part(src, settings=Settings(deformations=(("twist", "z:10"),))).write_step(out)
    assert "STYLED_ITEM" not in out.read_text()


ENTITY = re.compile(r"#(\d+)\s*=\s*(.*?);\s*(?=#\d+\s*=|ENDSEC)", re.S)
REF = re.compile(r"#(\d+)")


def styled(path) -> Counter:
    """The styled items of a STEP file's text, as (the styled entity's type, its
    colour's RGB to 6 digits): each STYLED_ITEM's item, and the COLOUR_RGB its styles
    reach."""
    data = path.read_text(errors="replace")
    data = data[data.index("DATA;") + 5 :]
    entities = {int(m.group(1)): m.group(2) for m in ENTITY.finditer(data)}
    out = Counter()
    for body in entities.values():
        if not body.startswith("STYLED_ITEM"):
            continue
        refs = [int(r) for r in REF.findall(body)]
        item, styles = refs[-1], refs[:-1]
        todo, rgb = list(styles), None
        while todo and rgb is None:
            e = entities[todo.pop()]
            if e.startswith("COLOUR_RGB"):
                rgb = tuple(round(float(x), 6) for x in re.findall(r"[-+0-9.E]+", e.split(",", 1)[1]))
            todo += [int(r) for r in REF.findall(e)]
        out[entities[item].split("(")[0].strip(), rgb] += 1
    return out


@pytest.mark.slow
def test_real_part_colours(tmp_path):
    """The Voron SKR 3 DIN mount (an assembly; its four solids coloured in two greys):
    the result's text styles four solids, in the same colours."""
    src = ROOT.parent / "shared" / "parts" / "voron-0" / "step" / "SKR_3_Din_Mount.step"
    if not src.exists():
        missing(f"{src} is absent (the real parts live in ../shared/parts)")
    out = tmp_path / "skr.step"
    r = run("convert", src, "-o", out, "--twist", "z:30", "--quiet")
    assert r.returncode == 0, r.stderr
    want = styled(src)
    assert sum(want.values()) == 4 and {kind for kind, _ in want} == {"MANIFOLD_SOLID_BREP"}
    assert styled(out) == want


def _tail(order: list[int], colours: dict[int, tuple], parts: dict[int, list[int]]) -> str:
    """A STEP file whose colours are written with the chains numbered in ``order`` (a
    permutation of the styled items), as the document writer might: ``parts`` maps a
    context (#N before the tail) to its styled targets, ``colours`` a target to its
    RGB; items of one colour share its COLOUR_RGB."""
    head = "ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n" + "".join(
        f"#{k} = DUMMY('#{k + 1}',#{k});\n" for k in range(1, 100)
    )
    lines, n, rgb_at = [], 100, {}
    by_part = {ctx: [t for t in order if t in targets] for ctx, targets in parts.items()}
    for ctx in sorted(parts, key=lambda c: order.index(by_part[c][0])):
        rep, items = n, []
        n += 1
        chains = []
        for target in by_part[ctx]:
            items.append(n)
            chain = [f"STYLED_ITEM('color',(#{n + 1}),#{target})", f"PRESENTATION_STYLE_ASSIGNMENT((#{n + 2}))"]
            chain.append(f"FILL_AREA_STYLE_COLOUR('',#{rgb_at.get(colours[target], n + 3)})")
            chains += [(n + k, c) for k, c in enumerate(chain)]
            n += 3
            if colours[target] not in rgb_at:
                rgb_at[colours[target]] = n
                chains.append((n, "COLOUR_RGB('',{},{},{})".format(*colours[target])))
                n += 1
        lines.append(f"#{rep} = {REP}('',(\n    {','.join(f'#{i}' for i in items)}),#{ctx});\n")
        lines += [f"#{k} = {c};\n" for k, c in chains]
    return head + "".join(lines) + "ENDSEC;\nEND-ISO-10303-21;\n"


REP = "MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION"


def _meaning(text: str) -> set:
    """What a file's colours say: (context, target, RGB) for each styled item, found
    by following the references."""
    body = {int(m.group(1)): m.group(2) for m in ENTITY.finditer(text[text.index("DATA;") + 5 :])}
    out = set()
    for b in body.values():
        if b.startswith(REP):
            refs = [int(r) for r in REF.findall(b)]
            for item in refs[:-1]:
                style, target = (int(r) for r in REF.findall(body[item]))
                colour = int(REF.findall(body[int(REF.findall(body[style])[0])])[0])
                out.add((refs[-1], target, body[colour]))
    return out


def test_colours_are_written_in_an_order_their_content_fixes():
    """Whatever order the document writer visits the styled items in (seeded random
    permutations), the tail comes out as one text, meaning what it meant."""
    from ffd2step.step.presentation import in_fixed_order

    rng = np.random.default_rng(7)
    targets = list(range(10, 40, 3))
    colours = {t: (round(float(c), 3), 0.5, 0.25) for t, c in zip(targets, rng.choice([0.1, 0.2, 0.3], len(targets)))}
    parts = {5: targets[:4], 9: targets[4:7], 2: targets[7:]}
    texts = set()
    for _ in range(12):
        order = [int(t) for t in rng.permutation(targets)]
        text = _tail(order, colours, parts)
        fixed = in_fixed_order(text)
        assert (
            _meaning(fixed)
            == _meaning(text)
            == {(c, t, f"COLOUR_RGB('',{colours[t][0]},0.5,0.25)") for c in parts for t in parts[c]}
        )
        assert fixed[: fixed.index(REP)] == text[: text.index(REP)]  # the rest untouched
        texts.add(fixed)
    assert len(texts) == 1
    assert in_fixed_order("ISO-10303-21;\nDATA;\n#1 = A();\nENDSEC;\n") == "ISO-10303-21;\nDATA;\n#1 = A();\nENDSEC;\n"
