"""A new user's install, files and time are safe: the command line refuses outputs
that would overwrite its inputs or cannot be written, reads units from the file,
counts only real free edges, behaves in pipes, says what a wrong file is, notes
open input, and starts without Open CASCADE where it does not need it.

Every test runs the installed entry point (``run`` from ``test_cli``).
"""

from __future__ import annotations

import json
import os
import signal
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


@pytest.mark.slow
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
from ffd2step.cli import commands
real = pathlib.Path.write_text
def write_text(self, *a, **k):
    if self.name.startswith(".r.json."):
        raise OSError(errno.ENOSPC, "No space left on device", str(self))
    return real(self, *a, **k)
pathlib.Path.write_text = write_text
sys.exit(commands.main(sys.argv[1:]))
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
    from ffd2step.occ_impl.inspection import subshapes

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
    from ffd2step.cli.parser import build_parser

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
    from ffd2step.app.edits import apply_all, parse
    from ffd2step.io.lattice_json import read_lattice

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
from ffd2step.cli import commands
for argv in {argvs!r}:
    try:
        code = commands.main(argv)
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


# --- 9. signals at every stage, SIGKILL, temporaries ------------------------------------

#: A signal must take effect within a second; the bound leaves room for a loaded
#: machine (the time a killed process of 1.5 GB takes to end is part of it).
SIGNAL_LATENCY_S = 1.5
#: fandisk under this lattice: some 15 s of Open CASCADE calls in writing and reading
#: STEP, 5 to 12 s each, during which Python runs no signal handler.
LARGE = ["--points", "6", "8", "6", "--twist", "z:30"]


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(c) for c in text.split()]


def _signalled_at_stage(tmp_path: Path, stage: str, signum: int, after: float = 1.0) -> tuple[int, float, str, int]:
    """Convert fandisk with stderr on a terminal; ``after`` seconds into ``stage`` send
    ``signum`` to the command: (exit code, seconds from the signal to its end, the
    last line it said, the pid of the process that converted)."""
    import pty
    import select
    import time

    from conftest import shared_mesh

    mesh = shared_mesh("fandisk")
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [*BASE, "convert", str(mesh), "-o", str(tmp_path / "fd.step"), *LARGE],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=slave,
        # as from a terminal: a suite started under nohup would pass SIGHUP on ignored,
        # and the command keeps a signal it was started with ignored
        preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_DFL),
    )
    os.close(slave)
    seen, sent, child = b"", None, 0
    deadline = time.monotonic() + 600
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            if select.select([master], [], [], 0.05)[0]:
                try:
                    seen += os.read(master, 65536)
                except OSError:
                    break
            if sent is None and stage.encode() in seen:
                time.sleep(after)
                child = (_children(proc.pid) or [proc.pid])[0]
                sent = time.monotonic()
                proc.send_signal(signum)
        code = proc.wait(timeout=60)
        ended = time.monotonic()
        while select.select([master], [], [], 0.1)[0]:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            seen += chunk
    finally:
        os.close(master)
    assert sent is not None, seen.decode(errors="replace")
    text = seen.decode(errors="replace").replace("\x1b[K", "").replace("\r", "\n")
    said = [p.strip() for p in text.splitlines() if p.strip()]
    return code, ended - sent, said[-1], child


def _own_leftovers(directory: str, pid: int) -> list[str]:
    from ffd2step.io.atomic import TEMPORARY_NAME

    return [n for n in os.listdir(directory) if (m := TEMPORARY_NAME.match(n)) and int(m["pid"]) == pid]


@pytest.mark.parametrize(
    "stage, signum",
    [
        ("writing STEP", signal.SIGINT),
        ("reading back", signal.SIGINT),
        ("reading back", signal.SIGTERM),
        ("checking", signal.SIGTERM),
        ("reading back", signal.SIGHUP),  # the terminal went away
    ],
)
@pytest.mark.slow
def test_a_signal_takes_effect_within_a_second_at_every_stage(tmp_path, stage, signum):
    """Inside Open CASCADE's long calls too (before: up to 12.5 s for SIGINT and 19.7 s
    for SIGTERM in the read-back, which then exited 130): the exit code says which
    signal, the one line what was written, and no file or temporary is left."""
    import tempfile

    code, latency, last, child = _signalled_at_stage(tmp_path, stage, signum)
    assert code == 128 + signum, last
    assert latency < SIGNAL_LATENCY_S, (stage, latency)
    said = "interrupted" if signum == signal.SIGINT else f"interrupted by {signal.Signals(signum).name}"
    assert last == f"ffd2step: {said}; no output written"
    assert files(tmp_path) == []
    assert _own_leftovers(tempfile.gettempdir(), child) == []  # Open CASCADE's message log too


def test_sigkill_leaves_nothing_under_the_target_and_the_next_run_cleans_up(tmp_path):
    """SIGKILL to the command and everything it started: no file under the target's
    name, only a temporary named as ffd2step's with its dead owner's pid, which the
    next run that makes a temporary in that directory removes."""
    import time

    from conftest import shared_mesh

    from ffd2step.io.atomic import TEMPORARY_NAME

    proc = subprocess.Popen(
        [*BASE, "convert", str(shared_mesh("fandisk")), "-o", str(tmp_path / "fd.step"), *LARGE],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 300
    while not any(p.name.endswith(".tmp.step") for p in tmp_path.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)  # writing STEP
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    left = files(tmp_path)
    assert left and all(TEMPORARY_NAME.match(n) for n in left), left
    assert not any(n in ("fd.step", "fd.invalid.step") for n in left)
    r = run("convert", CUBE, "-o", tmp_path / "c.step", "--quiet")
    assert r.returncode == 0, r.stderr
    assert files(tmp_path) == ["c.step"]


def test_a_command_killed_from_outside_is_said_and_its_temporaries_removed(tmp_path):
    """As the kernel kills a process when memory runs out: the supervisor says so
    (before, exit 137 and no message) and removes what the process was writing."""
    import time

    from conftest import shared_mesh

    proc = subprocess.Popen(
        [*BASE, "convert", str(shared_mesh("fandisk")), "-o", str(tmp_path / "fd.step"), *LARGE],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 300
    while not any(p.name.endswith(".tmp.step") for p in tmp_path.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)
    (child,) = _children(proc.pid)
    os.kill(child, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 137
    assert err.strip().splitlines()[-1].startswith("ffd2step: the command's process ended before it finished: ")
    assert "killed (SIGKILL" in err and "no output written" in err
    assert files(tmp_path) == []


def test_only_leftovers_of_dead_owners_on_this_machine_are_removed(tmp_path):
    from ffd2step.io.atomic import host_tag

    dead = subprocess.Popen(["true"])
    dead.wait()  # reaped: its pid names no process now
    tag = host_tag()
    names = {
        "dead": f".part.step.ffd2step-{tag}-{dead.pid}-0123abcd.tmp.step",
        "alive": f".part.step.ffd2step-{tag}-{os.getpid()}-0123abcd.tmp.step",
        "another machine": f".part.step.ffd2step-{'0' * 8 if tag != '0' * 8 else '1' * 8}-{dead.pid}-0123abcd.tmp",
        "not ours": f".part.step.{dead.pid}.tmp.step",
    }
    (tmp_path / names["dead"]).mkdir()
    (tmp_path / names["dead"] / "part.step").write_text("half a file")
    for what in ("alive", "another machine", "not ours"):
        (tmp_path / names[what]).write_text(what)
    (tmp_path / "cube.stl").write_bytes(CUBE.read_bytes())
    r = run("convert", "cube.stl", "-o", "c.step", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert files(tmp_path) == sorted(
        ["c.step", "cube.stl", names["alive"], names["another machine"], names["not ours"]]
    )


# --- 10. units -----------------------------------------------------------------------


def test_gltf_is_read_as_metres(tmp_path):
    """glTF lengths are metres (glTF 2.0): a 20 mm cube saved as GLB (0.02 m) becomes
    a 20 mm solid by default and a 0.02 m one with --unit m (before: 0.02 mm, 8e-6 mm^3)."""
    import trimesh

    box = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    box.export(tmp_path / "part.glb")
    r = run("convert", tmp_path / "part.glb", "-o", tmp_path / "mm.step", "--report", tmp_path / "mm.json")
    assert r.returncode == 0, r.stderr
    note = "part.glb: glTF lengths are metres (glTF 2.0), read as metres and converted to mm (x 1000)"
    assert f"ffd2step: note: {note}" in r.stderr.splitlines()
    assert note in json.loads((tmp_path / "mm.json").read_text())["notes"]
    data = json.loads(run("info", tmp_path / "mm.step", "--json").stdout)
    assert data["unit"] == "mm" and data["volume"] == pytest.approx(8000.0, rel=1e-6)  # glTF's float32
    assert run("convert", tmp_path / "part.glb", "-o", tmp_path / "m.step", "--unit", "m", "--quiet").returncode == 0
    data = json.loads(run("info", tmp_path / "m.step", "--json").stdout)
    assert data["unit"] == "m" and data["volume"] == pytest.approx(8e-6, rel=1e-6)


@pytest.mark.parametrize(
    "scale, unit, said",
    [
        (
            0.005,
            "mm",
            "the part is 0.00866 mm across (its bounding box's diagonal), unusually small: "
            "if its numbers are not mm, give --unit m (0.00866 m) or --unit in (0.00866 in)",
        ),
        (
            200,
            "m",
            "the part is 346 m across (its bounding box's diagonal), unusually large: "
            "if its numbers are not m, give --unit mm (346 mm) or --unit in (346 in)",
        ),
        (
            2e5,
            "mm",
            "the part is 3.46e+05 mm across (its bounding box's diagonal), unusually large: check the mesh's scale",
        ),
    ],
)
def test_an_implausible_size_for_its_unit_is_noted(tmp_path, scale, unit, said):
    import trimesh

    box = trimesh.creation.box(extents=(scale, scale, scale))
    box.export(tmp_path / "part.stl")
    r = run(
        "convert", tmp_path / "part.stl", "-o", tmp_path / "p.step", "--unit", unit, "--report", tmp_path / "p.json"
    )
    assert r.returncode == 0, r.stderr
    notes = [ln for ln in r.stderr.splitlines() if ln.startswith("ffd2step: note: ")]
    assert len(notes) == 1 and said in notes[0], r.stderr
    # the report says the setting, the command line its option
    in_report = said.replace("--unit ", "unit ")
    assert any(in_report in n for n in json.loads((tmp_path / "p.json").read_text())["notes"])
    r = run("convert", CUBE, "-o", tmp_path / "c.step")  # 1.7 mm across: no note
    assert r.returncode == 0 and "note" not in r.stderr, r.stderr


# --- 11. reports: strict JSON, --json for one file, notes and warnings --------------------


def _strict(text: str):
    """Parse as a strict JSON parser does: Infinity and NaN are not JSON (RFC 8259)."""

    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def test_strict_json_has_no_infinities():
    from ffd2step.app.conversion import strict_json

    data = {"max_deviation": float("inf"), "rel": [np.float64("nan"), 1.5], "n": np.int64(3), "s": "x"}
    with pytest.raises(ValueError):
        _strict(json.dumps(data, default=float))  # what the reports were
    assert _strict(strict_json(data)) == {"max_deviation": None, "rel": [None, 1.5], "n": 3, "s": "x"}


def test_json_for_one_mesh_carries_notes_and_warnings(tmp_path):
    mesh = tmp_path / "open.obj"
    mesh.write_text(OPEN_BOX)
    r = run("convert", mesh, "-o", tmp_path / "o.step", "--json", "--report", tmp_path / "o.json")
    assert r.returncode == 0, r.stderr
    (line,) = r.stdout.splitlines()
    d = _strict(line)
    assert set(d) == {"mesh", "output", "status", "faces", "solids", "seconds", "error", "notes", "warnings"}
    assert d["status"] == "ok" and d["output"] == str(tmp_path / "o.step") and d["solids"] == 0
    assert d["notes"] == ["component 0 is open: 4 boundary edges, it becomes a shell, not a solid"]
    assert d["warnings"] == [] and r.stderr == ""  # the JSON line says it: not again on stderr
    report = _strict((tmp_path / "o.json").read_text())
    assert report["notes"] == d["notes"] and report["warnings"] == []
    r = run("convert", tmp_path / "missing.obj", "-o", tmp_path / "m.step", "--json")
    assert r.returncode == 2
    d = _strict(r.stdout)
    assert d["status"] == "bad input" and "no such file" in d["error"]
    assert "no such file" in one_line(r)  # and the usual one line on stderr


def test_a_baselines_self_intersections_are_said(tmp_path):
    """The vertex FFD of the bracket twisted 30 degrees: its flat triangles cross (the
    input's do not), which the read-back's checks do not see; said like the input's."""
    out, rep = tmp_path / "v.step", tmp_path / "v.json"
    r = run("convert", BRACKET, "-o", out, "--twist", "z:30", "--method", "vertex", "--report", rep, "--json")
    assert r.returncode == 0, r.stderr
    d = _strict(r.stdout)
    report = _strict(rep.read_text())
    assert report["input_self_intersections"] == 0 and report["output_self_intersections"] > 0
    (warning,) = d["warnings"]
    assert warning.startswith(f"the result intersects itself ({report['output_self_intersections']} pairs of its flat")
    assert "method vertex moves the vertices only" in warning and report["warnings"] == [warning]
    assert "--method" not in warning  # the report says the setting; the command line its option:
    r = run("convert", BRACKET, "-o", tmp_path / "w.step", "--twist", "z:30", "--method", "vertex")
    assert "--method vertex moves the vertices only" in r.stderr and "--method exact follows" in r.stderr
    r = run("convert", BRACKET, "-o", tmp_path / "e.step", "--twist", "z:30", "--report", tmp_path / "e.json")
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr
    assert _strict((tmp_path / "e.json").read_text())["output_self_intersections"] is None


# --- 12. convert's own box ------------------------------------------------------------


def test_convert_takes_rotate_and_box_as_lattice_does(tmp_path):
    lat = tmp_path / "l.json"
    box = ["--box=-10,-15,-5:70,70,45", "--rotate", "0,0,10", "--points", "4", "4", "5"]  # around the bracket
    assert run("lattice", BRACKET, "-o", lat, *box, "--twist", "z:20", "--quiet").returncode == 0
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a, b = tmp_path / "a" / "part.step", tmp_path / "b" / "part.step"  # the header holds the file's name
    assert run("convert", BRACKET, "-o", a, "--lattice", lat, "--quiet").returncode == 0
    r = run("convert", BRACKET, "-o", b, *box, "--twist", "z:20", "--quiet")
    assert r.returncode == 0, r.stderr
    assert a.read_bytes() == b.read_bytes()
    r = run("convert", BRACKET, "-o", b, "--lattice", lat, "--rotate", "0,0,10")
    assert r.returncode == 2 and "--rotate describes a new lattice" in one_line(r)


# --- 13. a damaged STEP file -------------------------------------------------------------

POINT = "#1=CARTESIAN_POINT('#9',(0.,0.,0.));\n"
SOUND = (
    "ISO-10303-21;\nHEADER;\nFILE_NAME('a#1','',(''),(''),'','','');\nENDSEC;\nDATA;\n"
    f"{POINT}#2=VERTEX_POINT('',#1);\nENDSEC;\nEND-ISO-10303-21;\n"
)
DANGLING = "".join(f"#{k}=VERTEX_POINT('',#{k + 90});\n" for k in range(2, 7))


@pytest.mark.parametrize(
    ("text", "said"),
    [
        (SOUND, None),  # a '#' inside a string is no reference
        (SOUND.replace("#2=VERTEX_POINT('',#1);", "#2=VERTEX_POINT('',#1 /* was #7 */);"), None),  # a comment
        (SOUND.replace("DATA;", "DATA('d',('AP242'));").replace("ENDSEC;\nEND", "ENDSEC ;\nEND"), None),  # edition 3
        (SOUND.replace(POINT, "ENDSEC;\nDATA;\n" + POINT), None),  # two DATA sections
        (SOUND.replace("FILE_NAME('a#1'", "FILE_NAME('DATA;'"), None),  # DATA; in a header string
        (SOUND.replace(POINT, ""), "#2 refers to #1, which the file does not define"),
        (
            SOUND.replace("ENDSEC;\nEND-ISO", "END-ISO"),
            "its DATA section has no end (ENDSEC): the file may be cut short",
        ),
        (SOUND[: SOUND.index("DATA;")], "it has no DATA section"),
        (
            SOUND.replace("#2=VERTEX_POINT('',#1);", DANGLING),
            "#2 refers to #92; #3 refers to #93; #4 refers to #94, which the file does not define "
            "(5 such references in all)",
        ),
    ],
)
def test_a_damaged_step_file_is_told_by_its_text(tmp_path, text, said):
    from ffd2step.io.step_damage import damage

    path = tmp_path / "part.step"
    path.write_text(text)
    assert damage(path) == said


def test_a_crash_names_the_damaged_step_file(tmp_path):
    """A STEP file with entities deleted crashes Open CASCADE's reader (SIGSEGV): the
    supervisor's line names the file and what is wrong with it, not a bug to report;
    a crash with only sound files named stays a bug to report; a part to convert is
    refused before it is read."""
    from ffd2step.cli.supervisor import _crash_cause

    bd = pytest.importorskip("build123d")
    sound = tmp_path / "box.step"
    bd.export_step(bd.Box(10, 10, 10) - bd.Cylinder(2, 10), str(sound))
    lines = sound.read_text().split("\n")
    data = lines.index("DATA;")
    damaged = tmp_path / "damaged.step"
    damaged.write_text("\n".join(s for i, s in enumerate(lines) if not (i > data + 30 and i % 5 == 0 and s[:1] == "#")))
    assert _crash_cause(["convert", str(sound), "-o", "out.step"]).endswith("please report it")
    cause = _crash_cause(["verify", "out.step", f"--mesh={damaged}", "--lattice", "l.json"])
    assert cause.startswith(f"{damaged} is damaged: #") and "which the file does not define" in cause
    # info reads a file without scanning it first (a result may be large): Open CASCADE 7.9's reader crashes
    r = run("info", damaged)
    assert r.returncode == 128 + signal.SIGSEGV, r.stderr
    assert f"it crashed (SIGSEGV; {damaged} is damaged: #" in r.stderr and "export it again" in r.stderr
    # a part to convert is scanned before it is read: refused
    r = run("convert", damaged, "-o", tmp_path / "out.step", "--twist", "z:10")
    assert r.returncode == 2 and f"{damaged}: the STEP file is damaged: #" in r.stderr, r.stderr
    assert files(tmp_path) == ["box.step", "damaged.step"]
