"""A CAD part's product names and assembly structure survive the conversion
(docs/design.md, "CAD parts"): every product of the input named as before, the
same assembly usages under their names, ``--name`` renaming the top product only. Checked on the
file's text (its PRODUCT and NEXT_ASSEMBLY_USAGE_OCCURRENCE entities), sharing no
code with the reader or the writer."""

import re

import pytest
from conftest import ROOT, missing, run

import ffd2step
from ffd2step.settings import Settings

bd = pytest.importorskip("build123d")

PRODUCT = re.compile(r"PRODUCT\('((?:[^']|'')*)','((?:[^']|'')*)'")


def products(path) -> list[str]:
    """The names (second field) of a STEP file's PRODUCT entities, in file order."""
    return [m.group(2) for m in PRODUCT.finditer(path.read_text(errors="replace"))]


USAGE = re.compile(r"NEXT_ASSEMBLY_USAGE_OCCURRENCE\('((?:[^']|'')*)','((?:[^']|'')*)'")


def instances(path) -> list[str]:
    """The names (second field) of a STEP file's assembly usages, in file order."""
    return [m.group(2) for m in USAGE.finditer(path.read_text(errors="replace"))]


def usages(path) -> int:
    """How many assembly usages (component instances) a STEP file holds."""
    return path.read_text(errors="replace").count("NEXT_ASSEMBLY_USAGE_OCCURRENCE(")


@pytest.fixture(scope="module")
def assembly_step(tmp_path_factory):
    """An assembly "frame" of a plate and two pegs (the pegs one part placed twice
    would share geometry; here each is its own part, as a CAD export often has)."""
    plate = bd.Box(30, 20, 4)
    plate.label = "base plate"
    pegs = []
    for i, x in enumerate((-8, 8)):
        peg = bd.Pos(x, 0, 6) * bd.Cylinder(2, 8)
        peg.label = f"peg {i + 1}"
        pegs.append(peg)
    frame = bd.Compound(children=[plate, *pegs], label="frame")
    path = tmp_path_factory.mktemp("names") / "frame.step"
    bd.export_step(frame, str(path))
    return path


def test_assembly_names_kept(assembly_step, tmp_path):
    """Every product of the assembly is in the result with its name, the assembly
    usages are as many, and the file is written byte for byte the same twice."""
    want = products(assembly_step)
    assert {"frame", "base plate", "peg 1", "peg 2"} <= set(want)
    settings = Settings(deformations=(("twist", "z:20"),))
    out = tmp_path / "out.step"
    check = ffd2step.convert_part(assembly_step, settings=settings).write_step(out)
    assert check.valid and check.file.solids == check.input.solids == 3
    assert sorted(products(out)) == sorted(want)
    assert usages(out) == usages(assembly_step) == 3
    assert instances(out) == instances(assembly_step) == ["base plate", "peg 1", "peg 2"]
    again = tmp_path / "again" / "out.step"
    again.parent.mkdir()
    ffd2step.convert_part(assembly_step, settings=settings).write_step(again)
    assert again.read_bytes() == out.read_bytes()


def test_name_renames_the_top_product(assembly_step, tmp_path):
    """``--name`` names the assembly; its parts keep theirs."""
    out = tmp_path / "named.step"
    r = run("convert", assembly_step, "-o", out, "--name", "bent frame", "--twist", "z:20", "--no-verify")
    assert r.returncode == 0, r.stderr
    names = products(out)
    assert "bent frame" in names and "frame" not in names
    assert {"base plate", "peg 1", "peg 2"} <= set(names)


def test_single_part_keeps_its_name(tmp_path):
    """A one-product part keeps its product's name (not the file's)."""
    box = bd.Box(10, 10, 10)
    box.label = "my block"
    src = tmp_path / "b.step"
    bd.export_step(box, str(src))
    out = tmp_path / "out.step"
    ffd2step.convert_part(src, settings=Settings(deformations=(("twist", "z:10"),))).write_step(out)
    assert products(out) == products(src) == ["my block"]


@pytest.mark.slow
def test_real_assembly_names(tmp_path):
    """The Voron SKR 3 DIN mount, an assembly of two products (four solids): its
    three products and two usages are in the result, named as in the input."""
    src = ROOT.parent / "shared" / "parts" / "voron-0" / "step" / "SKR_3_Din_Mount.step"
    if not src.exists():
        missing(f"{src} is absent (the real parts live in ../shared/parts)")
    out = tmp_path / "skr.step"
    r = run("convert", src, "-o", out, "--twist", "z:30", "--bend", "x:20")
    assert r.returncode == 0, r.stderr
    assert sorted(products(out)) == sorted(products(src)) == ["DIN Clips (3)", "SKR Bracket", "SKR Bracket (1)"]
    assert usages(out) == usages(src) == 2
    assert sorted(instances(out)) == sorted(instances(src)) == ["DIN Clips (3):1", "SKR Bracket:1"]


def test_several_free_parts_keep_their_names(tmp_path):
    """A file of two free parts (no assembly over them), as a document writer makes
    one: both come out as free parts with their names."""
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_AsIs
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    doc = TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    for name, part in (("left", bd.Box(5, 5, 5)), ("right", bd.Pos(10, 0, 0) * bd.Cylinder(2, 5))):
        TDataStd_Name.Set_s(tool.AddShape(part.wrapped, False, False), TCollection_ExtendedString(name))
    writer = STEPCAFControl_Writer()
    writer.SetNameMode(True)
    assert writer.Transfer(doc, STEPControl_AsIs)
    src = tmp_path / "two.step"
    writer.Write(str(src))
    out = tmp_path / "out.step"
    check = ffd2step.convert_part(src, settings=Settings(deformations=(("twist", "z:20"),))).write_step(out)
    assert check.valid and check.file.solids == 2
    assert sorted(products(out)) == sorted(products(src)) and {"left", "right"} <= set(products(out))
    assert usages(out) == usages(src)
