"""FreeCAD 0.20's ``check(True)`` on deformed CAD parts (docs/design.md, "CAD parts"):
BRepCheck and Open CASCADE's argument analyzer, whose continuity test flags every
edge curve and face surface of ``GeomAbs_C0``. The composed curves and surfaces are
C1 or better (angles in C1 chains of cubic arcs, B-spline breakpoints at the
multiplicity the input's continuity allows), so a result is clean where its input
is: build123d parts with circular holes, fillets, a cylinder, a revolved part, a
ring and a holed ball (the last two split along their arcs), a ball and a capsule
(their spheres cut into halves at their poles), a revolved spline knob, a torus
elbow and knobs split by the knot planes of a 4x4x4 lattice, and the one shared
Voron part whose input file is clean itself, all converted as a
user does (``ffd2step convert IN -o OUT --twist z:30 --bend x:20``)."""

from pathlib import Path

import pytest
from conftest import ROOT, freecad_read, missing, run
from test_cad_integration import _knob  # the same knob as the integration tests
from test_cad_parts import _revolved  # the same revolved part as the exactness tests

bd = pytest.importorskip("build123d")

#: The shared Voron part whose input passes ``check(True)`` (the other five fail it
#: as read: Fusion's loose pcurves, self-intersections).
CLEAN_INPUT = ROOT.parent / "shared" / "parts" / "voron-0" / "step" / "Hotend_Mount_Dragon.step"
#: A shared part whose input fails ``check(True)`` only where Fusion's pcurves lie off
#: their curves (6 edges of two cylinders, up to 1.2e-3) and at one C0 face: its result
#: must fail it exactly there, no more (docs/design.md, "CAD parts").
LOOSE_INPUT = CLEAN_INPUT.with_name("Hotend_Mount_Dragonfly_BMS_7_FINS.step")
OPTIONS = ("--twist", "z:30", "--bend", "x:20")
#: One worker runs these one after another: FreeCAD's check takes both cores.
GROUP = pytest.mark.xdist_group("freecad-cad")


def _plate():
    """A plate with two circular holes, its vertical edges filleted."""
    plate = bd.fillet(bd.Box(40, 24, 6).edges().filter_by(bd.Axis.Z), 4.0)
    for x in (-10.0, 10.0):
        plate -= bd.Pos(x, 0, 0) * bd.Cylinder(4, 6)
    return plate


PARTS = {
    "plate": _plate,
    "cylinder": lambda: bd.Cylinder(5, 12),
    "revolved": _revolved,
    # split along their u-arcs for the default integration (tests/test_cad_integration.py)
    "ring": lambda: bd.Torus(6, 2),
    "holed_ball": lambda: bd.Sphere(5) - bd.Cylinder(2, 12),
    # spheres reaching their poles, cut into halves with u as one span
    "ball": lambda: bd.Sphere(5),
    "capsule": lambda: bd.Cylinder(3, 10) + bd.Pos(0, 0, 5) * bd.Sphere(3) + bd.Pos(0, 0, -5) * bd.Sphere(3),
    # a spline revolved to its axis, cut into halves with u as one span
    "knob": _knob,
}


def _converted(src: Path, out: Path) -> dict:
    r = run("convert", src, "-o", out, *OPTIONS, timeout=1200)
    assert r.returncode == 0, r.stderr
    return freecad_read(out)


@pytest.mark.slow
@pytest.mark.freecad
@GROUP
@pytest.mark.parametrize("name", sorted(PARTS))
def test_check_true_is_clean_on_a_built_part(name, tmp_path):
    src = tmp_path / f"{name}.step"
    bd.export_step(PARTS[name](), str(src))
    assert freecad_read(src)["check"] == "ok"  # the input, as a reference
    got = _converted(src, tmp_path / f"{name}_out.step")
    assert got["valid"] and got["solids"] == 1
    assert got["check"] == "ok", got.get("check_kinds")


#: Split by the knot planes of a 4x4x4 lattice: faces without exact sections.
SPLIT_PARTS = {"elbow": lambda: bd.Torus(10, 2, major_angle=90), "knob": _knob, "half_knob": lambda: _knob(180.0)}


@pytest.mark.slow
@pytest.mark.freecad
@GROUP
@pytest.mark.parametrize("name", sorted(SPLIT_PARTS))
def test_check_true_is_clean_on_split_tori_and_revolutions(name, tmp_path):
    """A torus or a surface of revolution split by knot planes: the splitter's
    sections lay 5.5e-7 off the faces, FreeCAD found 8 (the elbow), 16 (the knob)
    and 20 (its half) InvalidCurveOnSurface edges; the sections made anew on the
    true section (``knot_split._smooth_sections``): clean."""
    src = tmp_path / f"{name}.step"
    bd.export_step(SPLIT_PARTS[name](), str(src))
    out = tmp_path / f"{name}_out.step"
    r = run("convert", src, "-o", out, "--points", "4", "4", "4", *OPTIONS, timeout=1200)
    assert r.returncode == 0, r.stderr
    got = freecad_read(out)
    assert got["valid"] and got["solids"] == 1
    assert got["check"] == "ok", got.get("check_kinds")


@pytest.mark.slow
@pytest.mark.freecad
@GROUP
def test_check_true_is_clean_on_the_clean_voron_part(tmp_path):
    if not CLEAN_INPUT.exists():
        missing(f"{CLEAN_INPUT} is absent (the shared CAD parts live in ../shared/parts)")
    got = _converted(CLEAN_INPUT, tmp_path / "dragon.step")
    assert got["valid"] and got["solids"] == 1 and got["faces"] == 154
    assert got["check"] == "ok", got.get("check_kinds")


@pytest.mark.slow
@pytest.mark.freecad
@GROUP
def test_check_true_finds_only_the_inputs_own_faults_on_a_loose_voron_part(tmp_path):
    """Edges whose pcurves lie off their curves are not cut for the default
    integration: Open CASCADE's reader re-makes a cut part's pcurve from a few samples,
    and FreeCAD found 14 such edges where the input has 6."""
    if not LOOSE_INPUT.exists():
        missing(f"{LOOSE_INPUT} is absent (the shared CAD parts live in ../shared/parts)")
    given = freecad_read(LOOSE_INPUT)
    got = _converted(LOOSE_INPUT, tmp_path / "dragonfly.step")
    assert got["valid"] and got["solids"] == 1 and got["faces"] == given["faces"] == 49

    def curve_on_surface(r):
        return {k: n for k, n in (r.get("check_kinds") or {}).items() if "InvalidCurveOnSurface" in k}

    assert curve_on_surface(given), given.get("check_kinds")  # the input's own faults are there
    assert curve_on_surface(got) == curve_on_surface(given), (got.get("check_kinds"), given.get("check_kinds"))
