"""B-rep and STEP: solids, shells, read-back checks, determinism, names, units."""

import os

import numpy as np
import pytest
from conftest import random_lattice, shared_mesh, subdivided_volume, unit_cube

import ffd2step
from ffd2step.geometry.lattice import identity_lattice
from ffd2step.occ_impl import facts, product_names, read_step


def test_identity_cube_is_one_unit_solid(tmp_path):
    mesh = ffd2step.load(unit_cube())
    c = ffd2step.convert(mesh, identity_lattice(mesh.bounds, (2, 2, 2), (4, 4, 4)), patches="box")
    rep = c.write_step(tmp_path / "cube.step")
    assert rep.passed, rep.failures
    assert (rep.faces, rep.shells, rep.solids) == (24, 1, 1)
    assert rep.volume == pytest.approx(1.0, abs=1e-12)
    assert c.area_volume()[1] == pytest.approx(1.0, abs=1e-12)
    assert rep.free_edges == 0


#: fandisk in both deformations and both patch modes; the rocker arm (20,088 triangles,
#: 3 to 4 minutes a case) in two of the four, which between them hold both of each
CLOSED = [
    pytest.param(name, kind, patches, marks=pytest.mark.xdist_group(f"closed-{name}-{kind}-{patches}"))
    for name, kind, patches in [
        *(("fandisk", kind, patches) for kind in ("twist", "noise") for patches in ("region", "box")),
        ("rocker-arm", "twist", "region"),
        ("rocker-arm", "noise", "box"),
    ]
]


@pytest.fixture(scope="module")
def closed_results(tmp_path_factory):
    out = {}
    cache = {}

    def get(name, kind, patches):
        if (name, kind, patches) not in cache:
            mesh = ffd2step.load(shared_mesh(name))
            lat = random_lattice(
                mesh, amplitude=0.02 if kind == "noise" else 0.0, twist_deg=45 if kind == "twist" else 0.0, seed=5
            )
            c = ffd2step.convert(mesh, lat, name=name, patches=patches)
            path = tmp_path_factory.mktemp(name) / f"{name}-{kind}-{patches}.step"
            rep = c.write_step(path, samples=3000)
            cache[(name, kind, patches)] = (mesh, lat, c, rep, path)
        return cache[(name, kind, patches)]

    out["get"] = get
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name, kind, patches", CLOSED)
def test_closed_meshes_round_trip(closed_results, name, kind, patches):
    mesh, lat, c, rep, path = closed_results["get"](name, kind, patches)
    assert rep.passed, rep.failures
    assert rep.valid and rep.solids == 1 and rep.shells == 1 and rep.free_edges == 0
    assert rep.faces == c.core.face_count
    assert rep.input_volume_rel_error <= 1e-9  # the file's solids against the exact volume of the input's image
    assert rep.max_deviation <= 1e-7 * rep.bbox_diagonal
    # independent: a fresh reload, and its own distance check over every face
    shape = read_step(path)
    f = facts(shape)
    assert (f.faces, f.solids, f.valid) == (c.core.face_count, 1, True)
    assert f.volume == pytest.approx(rep.volume, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("name, kind, patches", CLOSED)
def test_volume_matches_subdivision_limit(closed_results, name, kind, patches):
    """Uniform subdivision's volume converges to ours at 4x per level (second order);
    Richardson extrapolation of levels 2 and 3 lands on our value. Ours: the exact
    integral from the lattice; Open CASCADE's integration of the per-box B-rep (all
    Bézier faces, which its Gauss rule integrates exactly) agrees with it to 1e-12."""
    mesh, lat, c, rep, path = closed_results["get"](name, kind, patches)
    exact = c.exact_area_volume()[1]
    if patches == "box":
        assert rep.volume == pytest.approx(exact, rel=1e-12)
    vols = [subdivided_volume(mesh.vertices, mesh.triangles(), lat, level) for level in range(4)]
    err = [abs(v - exact) / exact for v in vols]
    ratios = [err[i] / err[i + 1] for i in range(3)]
    assert all(3.5 < r < 4.5 for r in ratios), (err, ratios)
    richardson = (4 * vols[3] - vols[2]) / 3
    assert abs(richardson - exact) / exact < 2e-2 * err[3]


@pytest.mark.slow
def test_open_mesh_is_a_shell(tmp_path):
    mesh = ffd2step.load(shared_mesh("teapot"))
    c = ffd2step.convert(mesh, random_lattice(mesh, amplitude=0.02, seed=1))
    rep = c.write_step(tmp_path / "teapot.step", samples=1000)
    assert rep.passed, rep.failures
    assert rep.solids == 0 and rep.shells == len(mesh.closed) and rep.valid


def test_suzanne_quads_convert(tmp_path):
    mesh = ffd2step.load(shared_mesh("suzanne"))
    c = ffd2step.convert(mesh, random_lattice(mesh, counts=(5, 5, 5), amplitude=0.02, seed=2, twist_deg=30))
    rep = c.write_step(tmp_path / "suzanne.step", samples=1000)
    assert rep.passed, rep.failures


def test_two_components_make_a_compound_of_solids(tmp_path):
    import trimesh

    a, b = unit_cube(), unit_cube()
    b.apply_translation((2.0, 0.3, 0.1))
    both = trimesh.util.concatenate([a, b])
    c = ffd2step.convert(both, points=(5, 4, 4))
    rep = c.write_step(tmp_path / "two.step", name="pair")
    assert rep.passed and rep.solids == 2 and rep.shells == 2
    assert rep.volume == pytest.approx(2.0, rel=1e-12)
    assert product_names(tmp_path / "two.step") == ["pair"] * 3  # each part and the assembly


@pytest.mark.parametrize("schema", ["AP214", "AP242"])
def test_deterministic_named_output(tmp_path, schema, samples_dir):
    mesh = ffd2step.load(samples_dir / "bracket.obj")
    lat = random_lattice(mesh, amplitude=0.02, seed=3)
    paths = []
    for i in range(2):
        c = ffd2step.convert(mesh, lat, name="my bracket")
        (tmp_path / str(i)).mkdir()
        p = tmp_path / str(i) / "bracket.step"
        c.write_step(p, schema=schema)
        paths.append(p)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    text = paths[0].read_text()
    assert ("AP242" in text) == (schema == "AP242") and ("AUTOMOTIVE_DESIGN" in text) == (schema == "AP214")
    assert product_names(paths[0]) == ["my bracket"]
    assert "PCURVE" in text  # pcurves written


@pytest.mark.parametrize("unit, scale", [("mm", 1.0), ("m", 1000.0), ("in", 25.4)])
def test_units(tmp_path, unit, scale):
    mesh = ffd2step.load(unit_cube())
    c = ffd2step.convert(mesh)
    p = tmp_path / f"cube-{unit}.step"
    rep = c.write_step(p, unit=unit)
    assert rep.passed
    # read in millimetres, a cube of side 1 <unit> has volume scale^3
    assert facts(read_step(p, "mm")).volume == pytest.approx(scale**3, rel=1e-9)


def test_failed_check_keeps_invalid_file(tmp_path, monkeypatch):
    from ffd2step.app import api

    original = api.check_shape
    monkeypatch.setattr(api, "check_shape", lambda *a, **k: original(*a, **{**k, "tolerance": -1.0}))
    c = ffd2step.convert(ffd2step.load(unit_cube()))
    target = tmp_path / "cube.step"
    with pytest.raises(ffd2step.VerificationError, match="sampled points"):
        c.write_step(target)
    assert not target.exists()
    assert sorted(os.listdir(tmp_path)) == ["cube.invalid.step"]


def test_existing_output_replaced_only_when_verified(tmp_path, monkeypatch):
    from ffd2step.app import api

    target = tmp_path / "cube.step"
    target.write_text("old")
    original = api.check_shape
    monkeypatch.setattr(api, "check_shape", lambda *a, **k: original(*a, **{**k, "tolerance": -1.0}))
    with pytest.raises(ffd2step.VerificationError):
        ffd2step.convert(ffd2step.load(unit_cube())).write_step(target)
    assert target.read_text() == "old"


def test_nothing_printed_to_stdout(tmp_path, capfd):
    ffd2step.convert(ffd2step.load(unit_cube())).write_step(tmp_path / "q.step")
    out, _ = capfd.readouterr()
    assert out == ""


def test_statistics_and_timings():
    cube = ffd2step.load(unit_cube())
    st = ffd2step.convert(cube, points=(4, 4, 4), patches="box").statistics()
    assert st["sub_polygons"] == 36 and st["patches"] == 24 and st["faces"] == 24  # the paper's Table 2
    assert st["control_points"] == 24 * 9 and st["max_bidegree"] == [2, 2]
    assert set(st["timings_s"]) >= {"cutting", "grouping", "interpolation", "brep"}
    # region mode: each cube face cut by its σ axis's plane, the τ axis's plane a v-knot of each half
    st = ffd2step.convert(cube, random_lattice(cube, amplitude=0.05, seed=1)).statistics()
    assert (st["patch_mode"], st["sub_polygons"], st["patches"], st["faces"]) == ("region", 24, 12, 12)
    assert st["control_points"] == 12 * 3 * 4 and st["interior_knots"] == 12
    # ... but where the lattice is the identity a region stays whole and planar: the input back
    st = ffd2step.convert(cube, points=(4, 4, 4)).statistics()
    assert (st["sub_polygons"], st["patches"], st["faces"]) == (12, 6, 6)
    assert st["bidegrees"] == {"1x1": 6} and st["control_points"] == 6 * 4 and st["interior_knots"] == 0


@pytest.mark.parametrize("offset, touching", [((1.0, 0.0, 1.0), "edge"), ((1.0, 1.0, 1.0), "vertex")])
def test_parts_touching_at_an_edge_or_vertex(tmp_path, offset, touching):
    """Two closed cubes sharing only an edge (or a vertex): two valid solids."""
    import trimesh

    a, b = unit_cube(), unit_cube()
    b.apply_translation(offset)
    mesh = ffd2step.load(trimesh.util.concatenate([a, b]))
    assert mesh.closed.tolist() == [True, True]
    c = ffd2step.convert(mesh, points=(5, 5, 5))
    rep = c.write_step(tmp_path / f"{touching}.step")
    assert rep.passed, rep.failures
    assert rep.solids == 2 and rep.shells == 2
    assert rep.volume == pytest.approx(2.0, rel=1e-12)


def test_region_touching_itself_at_a_vertex(tmp_path):
    """A planar region that touches itself at one vertex (a pinch in its boundary):
    the loops still close and the face is valid and exact."""
    from ffd2step.geometry.lattice import Lattice

    cells = [(i, j) for i in range(3) for j in range(3) if (i, j) not in [(1, 1), (2, 2)]]
    ids: dict = {}
    faces = [[ids.setdefault(p, len(ids)) for p in [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]] for i, j in cells]
    v = np.array([[x, y, 0.0] for x, y in ids], float)
    mesh = ffd2step.load(v, faces)
    lat = identity_lattice(np.array([[0, 0, -1], [3, 3, 1.0]]), (1, 1, 1), (2, 2, 2))
    rng = np.random.default_rng(0)
    lat = Lattice(lat.degree, lat.knots, lat.control_points + rng.normal(scale=0.1, size=lat.control_points.shape))
    c = ffd2step.convert(mesh, lat)
    assert c.core.surfaces.count == 1
    rep = c.write_step(tmp_path / "pinch.step")
    assert rep.passed and rep.valid and rep.faces == c.core.face_count


def test_progress_reports_each_stage_in_order(tmp_path):
    from ffd2step.app.api import STAGES

    calls = []
    c = ffd2step.convert(ffd2step.load(unit_cube()), progress=lambda s, f: calls.append((s, f)))
    c.write_step(tmp_path / "c.step", progress=lambda s, f: calls.append((s, f)))
    stages = [s for k, (s, _) in enumerate(calls) if k == 0 or calls[k - 1][0] != s]  # reports within a stage repeat it
    assert stages == list(STAGES)
    fractions = [f for _, f in calls]
    assert fractions[0] == 0.0 and all(b >= a for a, b in zip(fractions, fractions[1:])) and fractions[-1] < 1.0
    starts = [f for k, (s, f) in enumerate(calls) if k == 0 or calls[k - 1][0] != s]
    assert all(b > a for a, b in zip(starts, starts[1:]))


def test_progress_within_building_the_brep(samples_dir):
    """Edges and faces built are reported as they go, between 0 and 1. (``convert``
    builds no B-rep, and no stage of its progress is one: its file is written from
    the core's arrays, and the B-rep is built when first asked for, docs/design.md,
    "The STEP writer".)"""
    from ffd2step.occ_impl import build

    c = ffd2step.convert(samples_dir / "sphere.stl")
    assert c._built is None and c.timings["brep"] == 0.0
    seen = []
    build(c.core, progress=seen.append)
    assert any(0 < f < 1 for f in seen) and seen == sorted(seen)
    assert c.shape is c.built.shape and c.timings["brep"] > 0


def _geometry_numbers(shape) -> list[float]:
    """Every number of the shape's face surfaces (poles, weights, knots) and vertices, in
    explorer order."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_VERTEX
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    from ffd2step.occ_impl import faces_of

    out: list[float] = []
    for face in faces_of(shape):
        s = BRep_Tool.Surface_s(face)
        assert type(s).__name__ == "Geom_BSplineSurface"
        for i in range(1, s.NbUPoles() + 1):
            for j in range(1, s.NbVPoles() + 1):
                p = s.Pole(i, j)
                out += [p.X(), p.Y(), p.Z(), s.Weight(i, j)]
        out += [s.UKnot(i) for i in range(1, s.NbUKnots() + 1)]
        out += [s.VKnot(i) for i in range(1, s.NbVKnots() + 1)]
    ex = TopExp_Explorer(shape, TopAbs_VERTEX)
    while ex.More():
        p = BRep_Tool.Pnt_s(TopoDS.Vertex_s(ex.Current()))
        out += [p.X(), p.Y(), p.Z()]
        ex.Next()
    return out


def test_the_file_holds_every_double_exactly(tmp_path):
    """Reals are written with 17 significant digits: the surfaces and vertices read
    back are the written ones bit for bit, even 1e5 from the origin. With Open
    CASCADE's own 12 or 13 digits this cube's round trip moved its area by 1.5e-8 and its
    volume by 1.2e-8 (relative), and verification refused a right result."""
    m = unit_cube().subdivide()
    m.apply_translation((1e5, 1e5, 0.0))
    mesh = ffd2step.load(m)
    c = ffd2step.convert(mesh, random_lattice(mesh, amplitude=0.05, seed=1, twist_deg=60))
    rep = c.write_step(tmp_path / "far.step", samples=200)
    assert rep.passed, rep.failures
    written, read = _geometry_numbers(c.shape), _geometry_numbers(read_step(tmp_path / "far.step"))
    assert len(written) == len(read) > 1000
    assert np.array_equal(np.array(written), np.array(read))


def test_every_real_fits_open_cascade_s_buffer():
    """Open CASCADE formats a real into 24 characters: every double, the extremes of
    each exponent included, takes at most 23 and its terminating zero in the format
    the writer picks for it (17 digits from 1e-99 to 1e100 in magnitude, 16 outside),
    and reads back exactly inside the range, to 16 digits outside it."""
    from ffd2step.occ_impl import step

    lo, hi = step.REAL_FORMAT_RANGE
    rng = np.random.default_rng(7)
    values = np.concatenate(
        [
            [0.0, -0.0, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, lo, hi, np.nextafter(lo, 0)],
            [np.nextafter(hi, 0), -1.2345678901234567e-200, -9.999999999999999e-100, -1.2345678901234567e200],
            rng.uniform(-1, 1, 300) * 10.0 ** rng.integers(-320, 308, 300),
        ]
    )
    values = np.concatenate([values, -values])
    for x in values:
        inside = lo <= abs(x) < hi
        text = (step.REAL_FORMAT if inside else step.REAL_FORMAT_OUTSIDE) % x
        assert len(text) <= 23, text
        if inside:
            assert float(text) == x, text
        elif abs(x) < 1e300:  # the largest doubles round up past the largest at 16 digits
            assert abs(float(text) - x) <= 1e-15 * abs(x), text


def _last_line_of_child(code: str) -> str:
    """The last line a Python child running ``code`` prints; it must exit 0 (an abort
    in Open CASCADE takes only the child)."""
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    return (run.stdout.strip().splitlines() or [""])[-1]


def test_the_text_written_line_by_line_is_the_printed_text(tmp_path, monkeypatch):
    """A large model's text is taken line by line (no three copies of it at once):
    byte for byte what ``Print`` gives, also where Open CASCADE splits a long name's
    line inside a UTF-8 character, across chunk boundaries of every phase."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox

    from ffd2step.occ_impl import step

    cube = ffd2step.load(unit_cube())
    c = ffd2step.convert(cube, random_lattice(cube, amplitude=0.05, seed=3, twist_deg=30))
    names = ["cube", "Bgl-" + "\u00fc" * 150 + "\u20ac", "B\u00fcgel-" + "\u00e9" * 90 + "\U0001f600"]
    for shape in (BRepPrimAPI_MakeBox(1.0, 2.0, 3.0).Shape(), c.shape):
        for name in names:
            files = []
            for whole, per_write in ((10**9, 4096), (0, 4096), (0, 7), (0, 1)):
                monkeypatch.setattr(step, "LINES_PRINTED_WHOLE", whole)
                monkeypatch.setattr(step, "LINES_PER_WRITE", per_write)
                path = tmp_path / f"{len(files)}.step"
                step.write_step(shape, path, name, file_name=name[::-1] + ".step")
                files.append(path.read_bytes())
            assert files.count(files[0]) == len(files)
            assert (b"\xc3" in files[0]) == (name != "cube")  # names stay UTF-8


@pytest.mark.parametrize("whole", [True, False])
def test_a_full_disk_is_an_os_error_not_a_crash(whole):
    """An exception raised while Open CASCADE streams the text into the file would end
    the process (std::terminate); the writer writes the file after the stream, so the
    file's OSError is raised as any other. Run in a child, so that a regression
    cannot take the tests with it. Both ways of writing the text."""
    code = (
        "import errno\n"
        "from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox\n"
        "from ffd2step.occ_impl import step\n"
        f"step.LINES_PRINTED_WHOLE = {10**9 if whole else 0}\n"
        "try:\n"
        "    step.write_step(BRepPrimAPI_MakeBox(1.0, 2.0, 3.0).Shape(), '/dev/full', 'box')\n"
        "except OSError as exc:\n"
        "    print('OSError', exc.errno == errno.ENOSPC)\n"
    )
    assert _last_line_of_child(code) == "OSError True"


#: A child's code: ``sw``, a STEP writer with the model of 1,000 boxes sent (its text
#: some 1.3 MB), and ``step``, ffd2step's STEP module.
_THOUSAND_BOXES_SENT = (
    "from OCP.BRep import BRep_Builder\n"
    "from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox\n"
    "from OCP.gp import gp_Pnt\n"
    "from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer\n"
    "from OCP.StepData import StepData_StepWriter\n"
    "from OCP.TopoDS import TopoDS_Compound\n"
    "from ffd2step.occ_impl import step\n"
    "c, bb = TopoDS_Compound(), BRep_Builder()\n"
    "bb.MakeCompound(c)\n"
    "for i in range(1000):\n"
    "    bb.Add(c, BRepPrimAPI_MakeBox(gp_Pnt(i, 0, 0), 1.0, 2.0, 3.0).Shape())\n"
    "w = STEPControl_Writer()\n"
    "w.Transfer(c, STEPControl_AsIs)\n"
    "sw = StepData_StepWriter(w.Model())\n"
    "sw.SendModel(w.WS().Protocol())\n"
)


def test_an_interrupt_while_the_text_is_printed_arrives_after_it():
    """SIGTERM and Ctrl-C raise KeyboardInterrupt from a signal handler, which runs at
    the next Python code: inside Open CASCADE's ``Print`` that would be a Python
    ``write``, and the exception raised into the C++ stream would end the process
    (std::terminate, temporaries left). The writer's text sink runs no Python code,
    so the interrupt comes after ``Print``, with the whole text printed. In a child,
    a timer 5 ms into a ``Print`` of 1,000 boxes (about 0.1 s)."""
    code = (
        "import signal\n" + _THOUSAND_BOXES_SENT + "def interrupt(*_):\n"
        "    raise KeyboardInterrupt\n"
        "signal.signal(signal.SIGALRM, interrupt)\n"
        "text = step._Text()\n"
        "try:\n"
        "    signal.setitimer(signal.ITIMER_REAL, 0.005)\n"
        "    sw.Print(text)\n"
        "    signal.pause()\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', sum(map(len, text)) > 1_000_000)\n"
    )
    assert _last_line_of_child(code) == "interrupted True"


def test_an_interrupt_while_the_text_is_written_by_lines_unwinds():
    """The line-by-line writer runs Python code between lines, where a signal
    handler's KeyboardInterrupt unwinds as any other, the file part written: a timer
    every millisecond from 5 ms on, over the text of 1,000 boxes (about 0.1 s)."""
    code = (
        "import os, signal, tempfile\n" + _THOUSAND_BOXES_SENT + "step.LINES_PER_WRITE = 64\n"
        "path = tempfile.mktemp(suffix='.step')\n"
        "def interrupt(*_):\n"
        "    signal.setitimer(signal.ITIMER_REAL, 0)\n"
        "    raise KeyboardInterrupt\n"
        "signal.signal(signal.SIGALRM, interrupt)\n"
        "try:\n"
        "    signal.setitimer(signal.ITIMER_REAL, 0.005, 0.001)\n"
        "    step._print_by_lines(sw, path)\n"
        "    print('not interrupted')\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', 0 < os.path.getsize(path) < 1_000_000)\n"
    )
    assert _last_line_of_child(code) == "interrupted True"
