"""A new user's install, files and time are safe: the command line refuses outputs
that would overwrite its inputs or cannot be written, reads units from the file,
counts only real free edges, behaves in pipes, says what a wrong file is, notes
open input, and starts without Open CASCADE where it does not need it.

Every test runs the installed entry point (``run`` from ``test_cli``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import BASE, SAMPLES, files, run

CUBE = SAMPLES / "cube.stl"
BRACKET = SAMPLES / "bracket.obj"

#: A unit cube without its bottom face: one open component, 4 boundary edges.
OPEN_BOX = """\
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
f 5 6 7 8
"""
#: A closed unit cube with a fin on one edge: that edge has three polygons.
FINNED_BOX = OPEN_BOX + "f 1 4 3 2\nv 0.5 2 0.5\nf 3 7 9\n"


def one_line(r: subprocess.CompletedProcess) -> str:
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr
    return lines[0]


def snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in d.iterdir() if p.is_file()}


# --- 1. path safety ---------------------------------------------------------------


def _inputs(d: Path) -> dict[str, Path]:
    mesh = d / "cube.stl"
    mesh.write_bytes(CUBE.read_bytes())
    lat = d / "lat.json"
    assert run("lattice", mesh, "-o", lat, "--quiet").returncode == 0
    step = d / "cube.step"
    assert run("convert", mesh, "-o", step, "--lattice", lat, "--quiet", "--no-verify").returncode == 0
    os.link(mesh, d / "hard.stl")
    (d / "soft.json").symlink_to(lat)
    return {"mesh": mesh, "lat": lat, "step": step}


CLASHES = {
    "-o is the mesh": (lambda f: ["convert", f["mesh"], "-o", f["mesh"]], "mesh"),
    "-o is the mesh, by a hard link": (lambda f: ["convert", f["mesh"], "-o", f["mesh"].parent / "hard.stl"], "mesh"),
    "-o is the lattice file": (lambda f: ["convert", f["mesh"], "-o", f["lat"], "--lattice", f["lat"]], "lattice"),
    "-o is the lattice, by a symlink": (
        lambda f: ["convert", f["mesh"], "-o", f["lat"].parent / "soft.json", "--lattice", f["lat"]],
        "lattice",
    ),
    "--report is the mesh": (lambda f: ["convert", f["mesh"], "-o", f["step"], "--report", f["mesh"]], "mesh"),
    "-o is --report": (lambda f: ["convert", f["mesh"], "-o", f["step"], "--report", f["step"]], "same file"),
    "-o is --report, not yet existing": (
        lambda f: ["convert", f["mesh"], "-o", f["mesh"].parent / "n.step", "--report", "n.step"],
        "same file",
    ),
    "lattice -o is the mesh": (lambda f: ["lattice", f["mesh"], "-o", f["mesh"]], "mesh"),
    "lattice -o is the --from file": (lambda f: ["lattice", "--from", f["lat"], "-o", f["lat"]], "--from"),
    "verify --report is the STEP file": (
        lambda f: ["verify", f["step"], "--mesh", f["mesh"], "--lattice", f["lat"], "--report", f["step"]],
        "STEP",
    ),
    "verify --report is the lattice": (
        lambda f: ["verify", f["step"], "--mesh", f["mesh"], "--lattice", f["lat"], "--report", f["lat"]],
        "lattice",
    ),
}


@pytest.mark.parametrize("case", list(CLASHES))
def test_an_output_that_is_an_input_or_another_output_is_refused(tmp_path, case):
    f = _inputs(tmp_path)
    make, word = CLASHES[case]
    before = snapshot(tmp_path)
    r = run(*make(f), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    line = one_line(r)
    assert word in line and line.startswith("ffd2step: error: ")
    assert snapshot(tmp_path) == before  # nothing written, nothing overwritten


UNWRITABLE = {
    "-o a directory": (["-o", "adir"], "adir: is a directory"),
    "-o in /proc": (["-o", "/proc/x.step"], "/proc"),
    "--report a directory": (["-o", "x.step", "--report", "adir"], "adir: is a directory"),
    "--report in /proc": (["-o", "x.step", "--report", "/proc/r.json"], "/proc"),
    "-o in a missing directory": (["-o", "no/x.step"], "does not exist"),
    "-o under a file": (["-o", "cube.stl/x.step"], "not a directory"),
}


@pytest.mark.parametrize("case", list(UNWRITABLE))
def test_an_unwritable_output_is_refused_before_any_work(tmp_path, case):
    """The output is checked first: with a mesh that does not exist, the output's
    fault is the one named; and with a real mesh, nothing is written."""
    (tmp_path / "adir").mkdir()
    (tmp_path / "cube.stl").write_bytes(CUBE.read_bytes())
    options, message = UNWRITABLE[case]
    before = snapshot(tmp_path)
    r = run("convert", "missing.stl", *options, cwd=tmp_path)
    assert r.returncode == 2 and message in one_line(r), r.stderr
    r = run("convert", "cube.stl", *options, cwd=tmp_path)
    assert r.returncode == 2 and message in one_line(r), r.stderr
    assert snapshot(tmp_path) == before and files(tmp_path) == ["adir", "cube.stl"]
    assert files(tmp_path / "adir") == []


def test_lattice_and_verify_check_their_outputs_first(tmp_path):
    (tmp_path / "adir").mkdir()
    r = run("lattice", "missing.stl", "-o", "adir", cwd=tmp_path)
    assert r.returncode == 2 and "adir: is a directory" in one_line(r)
    r = run("verify", "missing.step", "--mesh", CUBE, "--lattice", "l.json", "--report", "/proc/v.json")
    assert r.returncode == 2 and "/proc" in one_line(r)
    assert files(tmp_path) == ["adir"]


#: Run the command line with every write of a report's temporary failing (a full disk).
FULL_DISK = """\
import errno, pathlib, sys
from ffd2step import cli
real = pathlib.Path.write_text
def write_text(self, *a, **k):
    if self.name.startswith(".r.json."):
        raise OSError(errno.ENOSPC, "No space left on device", str(self))
    return real(self, *a, **k)
pathlib.Path.write_text = write_text
sys.exit(cli.main(sys.argv[1:]))
"""


def test_report_and_step_are_written_together_or_not_at_all(tmp_path):
    (tmp_path / "old.step").write_text("an older file\n")
    r = subprocess.run(
        [sys.executable, "-c", FULL_DISK, "convert", str(BRACKET), "-o", "old.step", "--report", "r.json"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 2 and "No space left on device" in one_line(r)
    assert files(tmp_path) == ["old.step"]  # no new STEP without its report, no temporaries
    assert (tmp_path / "old.step").read_text() == "an older file\n"
    r = run("convert", BRACKET, "-o", "old.step", "--report", "r.json", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert files(tmp_path) == ["old.step", "r.json"]
    assert json.loads((tmp_path / "r.json").read_text())["step_bytes"] == (tmp_path / "old.step").stat().st_size


# --- 2. units from the file --------------------------------------------------------


def test_verify_reads_the_unit_the_file_declares(tmp_path):
    lat, out = tmp_path / "l.json", tmp_path / "c.step"
    assert run("lattice", CUBE, "-o", lat, "--twist", "z:20").returncode == 0
    assert run("convert", CUBE, "-o", out, "--lattice", lat, "--unit", "m", "--quiet").returncode == 0
    r = run("verify", out, "--mesh", CUBE, "--lattice", lat, "--report", tmp_path / "v.json")
    assert r.returncode == 0, r.stderr
    assert " m (" in r.stderr  # the deviation, in the file's unit
    assert json.loads((tmp_path / "v.json").read_text())["unit"] == "m"
    r = run("verify", out, "--mesh", CUBE, "--lattice", lat, "--unit", "m")
    assert r.returncode == 0, r.stderr
    # a mesh in millimetres is a thousand times smaller than the file's part: not a blind match
    r = run("verify", out, "--mesh", CUBE, "--lattice", lat, "--unit", "mm")
    assert r.returncode == 1 and "off the faces" in r.stderr


def test_info_reports_lengths_in_the_file_unit(tmp_path):
    out = tmp_path / "c.step"
    assert run("convert", CUBE, "-o", out, "--unit", "in", "--quiet").returncode == 0
    r = run("info", out)
    assert r.returncode == 0, r.stderr
    assert "unit in (as the file declares)" in r.stdout and "in^3" in r.stdout
    data = json.loads(run("info", out, "--json").stdout)
    assert data["unit"] == "in" and data["volume"] == pytest.approx(1.0)
    data = json.loads(run("info", out, "--json", "--unit", "mm").stdout)
    assert data["unit"] == "mm" and data["volume"] == pytest.approx(25.4**3, rel=1e-9)  # converted, not relabelled


# --- 3. free edges that are free edges ---------------------------------------------


def _occ_solids() -> dict:
    from OCP.BRepFilletAPI import BRepFilletAPI_MakeFillet
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder, BRepPrimAPI_MakeSphere
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    box = BRepPrimAPI_MakeBox(10.0, 10.0, 10.0).Shape()
    fillet = BRepFilletAPI_MakeFillet(box)
    exp = TopExp_Explorer(box, TopAbs_EDGE)
    while exp.More():
        fillet.Add(1.5, TopoDS.Edge_s(exp.Current()))
        exp.Next()
    return {
        "sphere": BRepPrimAPI_MakeSphere(5.0).Shape(),
        "filleted box": fillet.Shape(),
        "cylinder": BRepPrimAPI_MakeCylinder(2.0, 7.0).Shape(),
    }


@pytest.mark.parametrize("name", ["sphere", "filleted box", "cylinder"])
def test_seams_and_degenerate_edges_are_not_free(tmp_path, name):
    from OCP.BRep import BRep_Tool
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.TopAbs import TopAbs_SHELL
    from OCP.TopoDS import TopoDS

    from ffd2step.occ_impl import write_step
    from ffd2step.occ_impl.checks import subshapes

    shape = _occ_solids()[name]
    path = tmp_path / "part.step"
    write_step(shape, path, name, "AP214", "mm")
    r = run("info", path)
    assert r.returncode == 0, r.stderr
    assert "free edges 0" in r.stdout and "valid yes" in r.stdout and "solids 1" in r.stdout
    # ... which is what Open CASCADE's own checks say of the same file
    from ffd2step.occ_impl import read_step

    back = read_step(path)
    assert BRepCheck_Analyzer(back).IsValid()
    shells = subshapes(back, TopAbs_SHELL)
    assert len(shells) == 1 and BRep_Tool.IsClosed_s(TopoDS.Shell_s(shells[0]))


def test_an_open_shell_still_has_free_edges(tmp_path):
    mesh = tmp_path / "open.obj"
    mesh.write_text(OPEN_BOX)
    # 3 control points of degree 2: no interior knot cuts the 4 boundary edges
    assert run("convert", mesh, "-o", tmp_path / "o.step", "--points", "3", "3", "3", "--quiet").returncode == 0
    data = json.loads(run("info", tmp_path / "o.step", "--json").stdout)
    assert data["free_edges"] == 4 and data["solids"] == 0 and data["shells"] == 1


# --- 4. Unix manners ---------------------------------------------------------------


def test_a_closed_stdout_ends_quietly(tmp_path):
    out = tmp_path / "c.step"
    assert run("convert", CUBE, "-o", out, "--quiet").returncode == 0
    # the reader goes away before the command writes anything
    proc = subprocess.Popen([*BASE, "info", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.close()
    err = proc.stderr.read()
    proc.wait(timeout=300)
    assert err == "" and proc.returncode in (0, 141)
    # and through a shell, as users write it
    cmd = " ".join(map(str, BASE)) + f" info --json {out} | head -1"
    r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout == "{\n" and r.stderr == ""


def test_open_cascade_messages_are_summarized_not_printed(tmp_path):
    bad = tmp_path / "bad.step"
    bad.write_text("ISO-10303-21;\nHEADER;\nnot step at all\n")
    r = run("info", bad)
    assert r.returncode == 2 and r.stdout == ""
    line = one_line(r)
    assert "\x1b" not in r.stderr and "****" not in line
    assert "bad.step: not a readable STEP file" in line and "Incorrect syntax" in line
    r = run("verify", bad, "--mesh", CUBE, "--lattice", _lattice(tmp_path))
    assert r.returncode == 2 and r.stdout == "" and "\x1b" not in r.stderr and "Incorrect syntax" in one_line(r)


def _lattice(d: Path) -> Path:
    lat = d / "lat.json"
    assert run("lattice", CUBE, "-o", lat, "--quiet").returncode == 0
    return lat


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_on_either_side_only_adds_a_traceback(tmp_path, where):
    cases = [
        (["convert", tmp_path / "missing.stl", "-o", tmp_path / "x.step"], 2),
        (["info", tmp_path / "missing.step"], 2),
        (["lattice", CUBE, "-o", tmp_path / "l.json", "--twist", "q:3"], 2),
    ]
    for args, code in cases:
        plain = run(*args)
        debug = run("--debug", *args) if where == "before" else run(*args, "--debug")
        assert plain.returncode == debug.returncode == code, (args, debug.stderr)
        assert "Traceback" not in plain.stderr and "Traceback" in debug.stderr
        assert debug.stderr.strip().splitlines()[-1] == plain.stderr.strip()  # the same one line, last
    assert run("info", tmp_path / "missing.step", "--debug", "--json").returncode == 2


SUBCOMMANDS = ["convert", "lattice", "verify", "info"]


def test_every_option_has_help_and_every_command_its_examples():
    from ffd2step.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert sorted(sub.choices) == sorted(SUBCOMMANDS)
    for name, p in [("ffd2step", parser), *sub.choices.items()]:
        for action in p._actions:
            if action.dest == "command":
                continue
            assert action.help and action.help != "==SUPPRESS==", (name, action.option_strings or action.dest)
    epilogs = set()
    for name in SUBCOMMANDS:
        r = run(name, "--help")
        assert r.returncode == 0 and r.stderr == ""
        text = r.stdout
        examples = text[text.index("examples:") :]
        lines = [ln.strip() for ln in examples.splitlines()[1:] if ln.strip()]
        assert lines and all(ln.startswith("ffd2step ") for ln in lines)
        assert any(ln.startswith(f"ffd2step {name} ") for ln in lines)
        assert "--debug" in text
        for action in sub.choices[name]._actions:
            for opt in action.option_strings:
                assert opt in text, (name, opt)
        epilogs.add(examples)
    assert len(epilogs) == len(SUBCOMMANDS)  # each its own


# --- 5. lattice --from -------------------------------------------------------------


def test_lattice_from_a_file_round_trips_and_deforms_that_lattice(tmp_path):
    from ffd2step.deform import apply_all, parse
    from ffd2step.lattice_file import read_lattice

    a = tmp_path / "a.json"
    assert (
        run(
            "lattice", CUBE, "-o", a, "--degree", "3", "2", "2", "--points", "5", "4", "6", "--margin", "0.1"
        ).returncode
        == 0
    )
    same = tmp_path / "same.json"
    r = run("lattice", "--from", a, "-o", same)
    assert r.returncode == 0, r.stderr
    assert same.read_bytes() == a.read_bytes()
    b = tmp_path / "b.json"
    r = run("lattice", "--from", a, "-o", b, "--twist", "z:30", "--move", "1,1,1:0,0,0.25")
    assert r.returncode == 0 and "degree 3 2 2, 5x4x6" in r.stderr, r.stderr
    want = apply_all(read_lattice(a), [parse("twist", "z:30"), parse("move", "1,1,1:0,0,0.25")])
    got = read_lattice(b)
    assert got.degree == (3, 2, 2) and all(np.array_equal(s, t) for s, t in zip(got.knots, want.knots))
    assert np.array_equal(got.control_points, want.control_points)
    assert not np.allclose(got.control_points, read_lattice(a).control_points)
    # chained: deforming the file twice is deforming it by both
    c = tmp_path / "c.json"
    assert run("lattice", "--from", b, "-o", c, "--twist", "z:-30").returncode == 0
    again = apply_all(want, [parse("twist", "z:-30")])
    assert np.array_equal(read_lattice(c).control_points, again.control_points)
    # and the result converts
    assert run("convert", CUBE, "-o", tmp_path / "c.step", "--lattice", b, "--quiet").returncode == 0


def test_lattice_needs_a_mesh_or_from_and_names_from_in_hints(tmp_path):
    lat = _lattice(tmp_path)
    r = run("lattice", "-o", tmp_path / "x.json")
    assert r.returncode == 2 and "--from" in one_line(r)
    r = run("lattice", CUBE, "--from", lat, "-o", tmp_path / "x.json")
    assert r.returncode == 2 and "not both" in one_line(r)
    r = run("lattice", "--from", lat, "-o", tmp_path / "x.json", "--points", "5", "5", "5")
    assert r.returncode == 2 and "--points" in one_line(r)
    r = run("convert", CUBE, "-o", tmp_path / "x.step", "--lattice", lat, "--twist", "z:30")
    assert r.returncode == 2 and "ffd2step lattice --from" in one_line(r)
    assert files(tmp_path) == ["lat.json"]


# --- 6. messages ----------------------------------------------------------------------

MESSAGES = {
    "OBJ text named .stl": (
        lambda d: ["convert", _copy(BRACKET, d / "part.stl"), "-o", d / "o.step"],
        "part.stl: not an STL file (looks like OBJ text)",
    ),
    "garbage named .stl": (
        lambda d: ["convert", _bytes(d / "g.stl", bytes(range(256)) * 3), "-o", d / "o.step"],
        "g.stl: not an STL file (binary data that is not an STL)",
    ),
    "a lattice file that is empty": (
        lambda d: ["convert", CUBE, "-o", d / "o.step", "--lattice", os.devnull],
        "not a lattice file (empty)",
    ),
    "--samples 0": (lambda d: ["convert", CUBE, "-o", d / "o.step", "--samples", "0"], "--samples must be at least 1"),
    "verify --samples 0": (
        lambda d: ["verify", "x.step", "--mesh", CUBE, "--lattice", "l.json", "--samples", "0"],
        "--samples must be at least 1",
    ),
    "--levels without uniform": (
        lambda d: ["convert", CUBE, "-o", d / "o.step", "--levels", "3"],
        "--levels only applies to --method uniform",
    ),
    "--levels with vertex": (
        lambda d: ["convert", CUBE, "-o", d / "o.step", "--levels", "1", "--method", "vertex"],
        "--levels only applies to --method uniform",
    ),
}


def _copy(src: Path, dst: Path) -> Path:
    dst.write_bytes(src.read_bytes())
    return dst


def _bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("case", list(MESSAGES))
def test_messages_say_what_is_wrong(tmp_path, case):
    make, message = MESSAGES[case]
    args = make(tmp_path)
    before = files(tmp_path)
    r = run(*args)
    assert r.returncode == 2, r.stderr
    assert message in one_line(r)
    assert files(tmp_path) == before


def test_levels_with_uniform_is_accepted(tmp_path):
    r = run("convert", CUBE, "-o", tmp_path / "u.step", "--method", "uniform", "--levels", "1", "--quiet")
    assert r.returncode == 0, r.stderr


# --- 7. notes on open and non-manifold input -----------------------------------------


def test_open_component_note_on_stderr_and_in_the_report(tmp_path):
    mesh = tmp_path / "open.obj"
    mesh.write_text(OPEN_BOX)
    note = "component 0 is open: 4 boundary edges, it becomes a shell, not a solid"
    r = run("convert", mesh, "-o", tmp_path / "o.step", "--report", tmp_path / "o.json")
    assert r.returncode == 0, r.stderr
    assert f"ffd2step: note: {note}" in r.stderr.splitlines()
    assert note in json.loads((tmp_path / "o.json").read_text())["notes"]
    r = run("convert", mesh, "-o", tmp_path / "q.step", "--report", tmp_path / "q.json", "--quiet")
    assert r.returncode == 0 and r.stderr == ""
    report = json.loads((tmp_path / "q.json").read_text())
    assert note in report["notes"] and report["solid_per_component"] is False


def test_non_manifold_edge_note(tmp_path):
    mesh = tmp_path / "fin.obj"
    mesh.write_text(FINNED_BOX)
    r = run("convert", mesh, "-o", tmp_path / "f.step", "--report", tmp_path / "f.json")
    assert r.returncode == 0, r.stderr
    notes = [ln.removeprefix("ffd2step: note: ") for ln in r.stderr.splitlines() if ln.startswith("ffd2step: note:")]
    assert (
        "1 edge is shared by more than two polygons (non-manifold): the components meeting there stay separate" in notes
    )
    assert "component 1 is open: 2 boundary edges, it becomes a shell, not a solid" in notes
    assert json.loads((tmp_path / "f.json").read_text())["notes"] == notes


def test_require_solid(tmp_path):
    """Chosen: the conversion runs and the file is kept as NAME.invalid.step with its
    report, exit 1, as a failed verification does."""
    mesh = tmp_path / "open.obj"
    mesh.write_text(OPEN_BOX)
    r = run("convert", mesh, "-o", tmp_path / "o.step", "--require-solid", "--report", tmp_path / "o.json")
    assert r.returncode == 1
    last = r.stderr.strip().splitlines()[-1]
    assert "--require-solid" in last and "not one closed solid per component" in last and "o.invalid.step" in last
    assert files(tmp_path) == ["o.invalid.step", "o.json", "open.obj"]
    assert json.loads((tmp_path / "o.json").read_text())["verified"] is False
    r = run("convert", CUBE, "-o", tmp_path / "c.step", "--require-solid", "--quiet")
    assert r.returncode == 0 and (tmp_path / "c.step").exists()


# --- 8. Open CASCADE only where needed -----------------------------------------------

NO_OCP = """\
import sys
from ffd2step import cli
for argv in {argvs!r}:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # --help
        code = exc.code
    assert code == 0, (argv, code)
loaded = sorted(m for m in sys.modules if m.startswith("OCP"))
assert not loaded, loaded
"""


def test_help_and_lattice_do_not_import_open_cascade(tmp_path):
    lat = tmp_path / "l.json"
    argvs = [
        ["--help"],
        *[[name, "--help"] for name in SUBCOMMANDS],
        ["lattice", str(BRACKET), "-o", str(lat), "--twist", "z:30", "--quiet"],
        ["lattice", "--from", str(lat), "-o", str(tmp_path / "m.json"), "--bend", "x:10", "--quiet"],
    ]
    r = subprocess.run([sys.executable, "-c", NO_OCP.format(argvs=argvs)], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "ffd2step", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "OCP" not in r.stderr
