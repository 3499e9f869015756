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
    """(the file's faces, placed, and the colour a viewer gives each: its own, else its
    solid's, else its part's or instance's), by Open CASCADE's document reader and its
    presentation's style resolution (``XCAFPrs``), not the converter's code."""
    from OCP.XCAFPrs import (
        XCAFPrs,
        XCAFPrs_DocumentExplorer,
        XCAFPrs_DocumentExplorerFlags_OnlyLeafNodes,
        XCAFPrs_IndexedDataMapOfShapeStyle,
    )

    reader = STEPCAFControl_Reader()
    reader.SetColorMode(True)
    assert reader.ReadFile(str(path)) == 1
    doc = _document()
    assert reader.Transfer(doc)
    faces, colours = [], []
    leaves = XCAFPrs_DocumentExplorer(doc, XCAFPrs_DocumentExplorerFlags_OnlyLeafNodes)
    while leaves.More():
        node = leaves.Current()
        shape = XCAFDoc_ShapeTool.GetShape_s(node.RefLabel).Moved(node.Location)
        styles = XCAFPrs_IndexedDataMapOfShapeStyle()
        XCAFPrs.CollectStyleSettings_s(node.Label, node.Location, styles)  # an instance's colours too
        # its shapes are placed twice over (the component's placement and the node's):
        # looked up unplaced, each sub-shape is once in a node's shape
        plain, rgbs = TopTools_IndexedMapOfShape(), {}
        for i in range(1, styles.Extent() + 1):
            if styles.FindFromIndex(i).IsSetColorSurf():
                rgb = styles.FindFromIndex(i).GetColorSurfRGBA().GetRGB()
                rgbs[plain.Add(styles.FindKey(i).Located(TopLoc_Location()))] = (rgb.Red(), rgb.Green(), rgb.Blue())

        def style(s, plain=plain, rgbs=rgbs):
            return rgbs.get(plain.FindIndex(s.Located(TopLoc_Location())))

        solids = TopTools_IndexedDataMapOfShapeListOfShape()
        TopExp.MapShapesAndAncestors_s(shape, TopAbs_FACE, TopAbs_SOLID, solids)
        for f in _map(shape, TopAbs_FACE):
            colour = style(f)
            if colour is None and solids.Contains(f) and solids.FindFromKey(f).Size():
                colour = style(solids.FindFromKey(f).First())
            if colour is None and node.Style.IsSetColorSurf():
                rgb = node.Style.GetColorSurfRGBA().GetRGB()
                colour = rgb.Red(), rgb.Green(), rgb.Blue()
            faces.append(TopoDS.Face_s(f))
            colours.append(colour)
        leaves.Next()
    return faces, colours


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


def _inner_points(face, count=6):
    """(n, 3): points inside a face (its triangles' centres in its (u, v), on its
    surface), ``count`` at most."""
    BRepMesh_IncrementalMesh(face, 0.5, False, 0.3, True)
    tri = BRep_Tool.Triangulation_s(face, TopLoc_Location())
    surface = BRep_Tool.Surface_s(face)
    out = []
    for k in np.linspace(1, tri.NbTriangles(), min(count, tri.NbTriangles())).astype(int):
        corners = tri.Triangle(int(k)).Get()
        uv = np.mean([(tri.UVNode(c).X(), tri.UVNode(c).Y()) for c in corners], axis=0)
        p = surface.Value(*uv)  # the face's surface, placed
        out.append((p.X(), p.Y(), p.Z()))
    return np.array(out)


def _nearest_face(faces, point):
    """(distance, index) of the face of ``faces`` nearest to ``point``."""
    vertex = BRepBuilderAPI_MakeVertex(gp_Pnt(*point)).Vertex()
    best = (np.inf, None)
    for k, face in enumerate(faces):
        dist = BRepExtrema_DistShapeShape(vertex, face)
        if dist.IsDone() and dist.Value() < best[0]:
            best = (dist.Value(), k)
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
    in_faces, in_colours = _read(src)
    out_faces, out_colours = _read(out)
    assert len(out_faces) > len(in_faces)  # pieces
    seen = Counter()
    for face, want in zip(in_faces, in_colours, strict=True):
        assert want is not None
        points = _inner_points(face)
        images = conversion.lattice.deform(points)
        for image in images:
            dist, hit = _nearest_face(out_faces, image)
            assert dist < POINT_REL * check.diagonal
            got = out_colours[hit]
            assert got is not None and np.allclose(got, want, atol=COLOUR_ABS), (got, want)
        seen[tuple(np.round(want, 3))] += 1
    assert len(seen) == 4  # red, green, blue and grey faces were all sampled
    assert all(c is not None for c in out_colours)


def _placed(x: float):
    from OCP.gp import gp_Trsf, gp_Vec

    if x == 0:  # (the document writer drops the colour of an instance placed by a zero translation)
        return TopLoc_Location()
    move = gp_Trsf()
    move.SetTranslation(gp_Vec(x, 0.0, 0.0))
    return TopLoc_Location(move)


def _instanced_part(path):
    """An assembly of one box placed twice (at x = 0 and x = 30): the part grey with a
    blue top face, its first instance red."""
    box = bd.Box(20, 16, 10).wrapped
    doc = _document()
    shapes, colours = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main()), XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    part = shapes.AddShape(box, False, False)
    colours.SetColor(part, _rgba(GREY), SURF)
    top = max(_map(box, TopAbs_FACE), key=lambda f: bd.Face(TopoDS.Face_s(f)).center().Z)
    assert colours.SetColor(top, _rgba(BLUE), SURF)
    assembly = shapes.NewShape()
    placed = [shapes.AddComponent(assembly, part, _placed(x)) for x in (0.0, 30.0)]
    colours.SetColor(placed[0], _rgba(RED), SURF)
    shapes.UpdateAssemblies()
    writer = STEPCAFControl_Writer()
    assert writer.Transfer(doc, STEPControl_AsIs)
    assert writer.Write(str(path)) == 1
    return path


def test_an_instance_colour_is_over_its_part_s_and_under_its_faces(tmp_path):
    """One part placed twice, the first instance red: that instance comes out red,
    the other in the part's grey, the top face blue on both (a face's colour is more
    specific than an instance's), as a viewer shows the input."""
    src = _instanced_part(tmp_path / "two.step")
    out = tmp_path / "out.step"
    conversion = ffd2step.convert_part(src, settings=Settings(deformations=(("twist", "z:20"),)))
    check = conversion.write_step(out)
    assert check.file.solids == 2
    in_faces, in_colours = _read(src)
    out_faces, out_colours = _read(out)
    seen = Counter()
    for face, want in zip(in_faces, in_colours, strict=True):
        x, _, z = _inner_points(face, 1)[0]
        made = BLUE if z > 5 - 1e-6 else RED if x < 15 else GREY
        assert np.allclose(want, made, atol=COLOUR_ABS), (x, z, want, made)  # as the input was made
        for image in conversion.lattice.deform(_inner_points(face)):
            dist, hit = _nearest_face(out_faces, image)
            assert dist < POINT_REL * check.diagonal
            assert np.allclose(out_colours[hit], made, atol=COLOUR_ABS), (out_colours[hit], made)
        seen[made] += 1
    assert seen == {BLUE: 2, RED: 5, GREY: 5}


def _colours_in_memory(build):
    """:func:`.styles.read_colours` of a document ``build(shapes, colours)`` fills (its
    free shapes as a reader hands them over), as {(x of the shape's centre, its kind):
    RGB} rounded."""
    from ffd2step.occ_impl.styles import read_colours

    doc = _document()
    shapes, colours = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main()), XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    build(shapes, colours)
    shapes.UpdateAssemblies()
    free = TDF_LabelSequence()
    shapes.GetFreeShapes(free)
    (label,) = [free.Value(i) for i in range(1, free.Length() + 1)]
    whole = XCAFDoc_ShapeTool.GetShape_s(label)
    got = read_colours([label], whole)
    out = {}
    for kind, table in (("solid", got.solids), ("face", got.faces)):
        listed = _map(whole, TopAbs_SOLID if kind == "solid" else TopAbs_FACE)
        for index, colour in table.items():
            centre = bd.Shape.cast(listed[index - 1]).center()
            out[round(centre.X), round(centre.Z), kind] = tuple(round(c, 3) for c in colour.rgb)
    return out


def test_the_more_specific_colour_wins_in_an_assembly():
    """Read from documents made in memory (Open CASCADE's writer drops an instance's
    colour over a part of several solids, so no file of ours holds one): an
    instance's colour is over its part's own but under the part's sub-shapes' (a
    solid of two), and an inner instance's is over an outer one's."""
    r, g, grey = (tuple(round(c, 3) for c in rgb) for rgb in (RED, GREEN, GREY))

    def two_solids(shapes, colours):
        box, peg = bd.Box(20, 16, 10).wrapped, (bd.Pos(22, 0, 0) * bd.Cylinder(4, 10)).wrapped
        both = TopoDS_Compound()
        BRep_Builder().MakeCompound(both)
        BRep_Builder().Add(both, box)
        BRep_Builder().Add(both, peg)
        part = shapes.AddShape(both, False, False)
        colours.SetColor(part, _rgba(GREY), SURF)
        assert colours.SetColor(peg, _rgba(GREEN), SURF)
        assembly = shapes.NewShape()
        first = shapes.AddComponent(assembly, part, _placed(0.0))
        shapes.AddComponent(assembly, part, _placed(40.0))
        colours.SetColor(first, _rgba(RED), SURF)

    assert _colours_in_memory(two_solids) == {
        (0, 0, "solid"): r,
        (22, 0, "solid"): g,
        (40, 0, "solid"): grey,
        (62, 0, "solid"): g,
    }

    def nested(shapes, colours):
        part = shapes.AddShape(bd.Box(20, 16, 10).wrapped, False, False)
        inner = shapes.NewShape()
        colours.SetColor(shapes.AddComponent(inner, part, _placed(0.0)), _rgba(GREEN), SURF)
        shapes.AddComponent(inner, part, _placed(30.0))
        outer = shapes.NewShape()
        colours.SetColor(shapes.AddComponent(outer, inner, _placed(0.0)), _rgba(RED), SURF)

    assert _colours_in_memory(nested) == {(0, 0, "solid"): g, (30, 0, "solid"): r}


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
    # a name holding ';', '#' and ENDSEC; is read as a string
    orders = [[int(t) for t in rng.permutation(targets)] for _ in range(8)]
    named = {_tail(order, colours, parts).replace("'color'", "'a;ENDSEC;#5'") for order in orders}
    assert len({in_fixed_order(t) for t in named}) == 1 < len(named)
    # a layout it does not know (an entity before the tail refers into it): left as written
    odd = _tail(targets, colours, parts).replace("#1 = DUMMY('#2',#1);", "#1 = DUMMY('#2',#100);")
    assert in_fixed_order(odd) == odd
