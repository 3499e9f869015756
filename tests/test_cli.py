"""The command line end to end through its real entry point."""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import BASE, SAMPLES, files, run, shared_mesh

CUBE = str(SAMPLES / "cube.stl")


def test_help_has_examples():
    r = run("--help")
    assert r.returncode == 0 and "examples:" in r.stdout and "convert" in r.stdout
    r = run("convert", "--help")
    assert r.returncode == 0 and "--twist" in r.stdout and "examples:" in r.stdout


@pytest.mark.parametrize(
    "deformation",
    [
        ["--twist", "z:30"],
        ["--taper", "x:0.5"],
        ["--bend", "x:40"],
        ["--move", "1,2,3:0.1,-0.2,0.3"],
        ["--noise", "0.02:5"],
        ["--twist", "y:20", "--taper", "z:1.5", "--twist", "y:-10"],
    ],
)
def test_convert_each_deformation(tmp_path, deformation):
    out, rep = tmp_path / "cube.step", tmp_path / "cube.json"
    r = run("convert", CUBE, "-o", out, *deformation, "--report", rep)
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    report = json.loads(rep.read_text())
    for key in (
        "input",
        "sub_polygons",
        "patches",
        "faces",
        "control_points",
        "max_bidegree",
        "shells",
        "solids",
        "valid",
        "max_deviation",
        "bbox_diagonal",
        "step_bytes",
        "timings_s",
    ):
        assert key in report, key
    assert report["input"] == {"vertices": 8, "polygons": 12}
    # each cube face (2 triangles) is cut by the one knot plane of its σ axis (docs/design.md, "Region mode"),
    # but for a face where the lattice stays the identity: --move shifts one control point of the top layer
    # (z index 3), which leaves the bottom face (z = 0, control points z 0..2) one planar face
    if deformation[0] == "--move":
        assert report["sub_polygons"] == 22 and report["patches"] == 11 and report["bidegrees"] == {"1x1": 1, "2x2": 10}
    else:
        assert report["sub_polygons"] == 24 and report["patches"] == 12 and report["bidegrees"] == {"2x2": 12}
    assert report["solids"] == 1
    assert report["patch_mode"] == "region" and report["method"] == "exact"
    assert report["valid"] is True and report["max_deviation"] <= 1e-7 * report["bbox_diagonal"]
    assert report["step_bytes"] == out.stat().st_size
    assert files(tmp_path) == ["cube.json", "cube.step"]


def test_deformations_apply_in_order(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert run("lattice", CUBE, "-o", a, "--twist", "z:30", "--taper", "x:0.5").returncode == 0
    assert run("lattice", CUBE, "-o", b, "--taper", "x:0.5", "--twist", "z:30").returncode == 0
    pa = np.array(json.loads(a.read_text())["control_points"])
    pb = np.array(json.loads(b.read_text())["control_points"])
    assert pa.shape == (4, 4, 4, 3) and not np.allclose(pa, pb)


def test_lattice_file_round_trip(tmp_path):
    from ffd2step.io.lattice_json import read_lattice, write_lattice

    lat = tmp_path / "lat.json"
    r = run(
        "lattice",
        CUBE,
        "-o",
        lat,
        "--degree",
        "3",
        "2",
        "2",
        "--points",
        "5",
        "4",
        "6",
        "--noise",
        "0.03:1",
        "--margin",
        "0.1",
    )
    assert r.returncode == 0, r.stderr
    again = tmp_path / "again.json"
    write_lattice(read_lattice(lat), again)
    assert lat.read_bytes() == again.read_bytes()
    data = json.loads(lat.read_text())
    assert data["format"] == "ffd2step-lattice/1" and data["degree"] == [3, 2, 2]
    assert [len(k) for k in data["knots"]] == [9, 7, 9]


@pytest.mark.slow
def test_verify_passes_and_fails(tmp_path):
    lat, other = tmp_path / "lat.json", tmp_path / "other.json"
    assert run("lattice", CUBE, "-o", lat, "--twist", "z:25").returncode == 0
    assert run("lattice", CUBE, "-o", other, "--twist", "z:-25").returncode == 0
    out = tmp_path / "cube.step"
    assert run("convert", CUBE, "-o", out, "--lattice", lat).returncode == 0
    r = run("verify", out, "--mesh", CUBE, "--lattice", lat, "--report", tmp_path / "v.json")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "v.json").read_text())["passed"] is True
    r = run("verify", out, "--mesh", CUBE, "--lattice", other)
    assert r.returncode == 1 and r.stderr.startswith("the lattice does not match the one cube.step was made from")
    # a file that does not say what it was made from is checked by its geometry alone
    text = out.read_text()
    start, end = text.index("FILE_DESCRIPTION("), text.index("FILE_NAME(")
    old = tmp_path / "old.step"
    old.write_text(text[:start] + "FILE_DESCRIPTION(('Open CASCADE Model'),'2;1');\n" + text[end:])
    assert run("verify", old, "--mesh", CUBE, "--lattice", lat).returncode == 0
    r = run("verify", old, "--mesh", CUBE, "--lattice", other)
    assert r.returncode == 1 and "off the faces" in r.stderr


def test_info(tmp_path):
    out = tmp_path / "c.step"
    assert run("convert", CUBE, "-o", out, "--quiet").returncode == 0
    r = run("info", out)
    # no deformation: the identity lattice gives the cube's 6 planar faces back (1x1)
    assert r.returncode == 0 and "faces 6" in r.stdout and "valid yes" in r.stdout
    data = json.loads(run("info", out, "--json").stdout)
    assert data["faces"] == 6 and data["solids"] == 1 and data["volume"] == pytest.approx(1.0)
    assert data["degrees"] == {"1x1": 6}


def test_schema_unit_name(tmp_path):
    out = tmp_path / "c.step"
    r = run("convert", CUBE, "-o", out, "--schema", "AP242", "--unit", "m", "--name", "Part 7", "--quiet")
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "AP242" in text and "'Part 7'" in text
    data = json.loads(run("info", out, "--json", "--unit", "m").stdout)
    assert data["volume"] == pytest.approx(1.0)


def lattice_json(**change):
    from ffd2step.geometry.lattice import identity_lattice
    from ffd2step.io.lattice_json import to_dict

    d = to_dict(identity_lattice(np.array([[0, 0, 0], [1, 1, 1.0]]), (2, 2, 2), (4, 4, 4)))
    d.update(change)
    return json.dumps(d)


def torn_lattice_json():
    """The identity lattice over the unit cube with control point [3][1][1], on its
    x = 1 face, moved."""
    cp = np.array(json.loads(lattice_json())["control_points"])
    cp[3, 1, 1] += [0.1, 0.0, 0.0]
    return lattice_json(control_points=cp.tolist())


BAD = {
    "missing file": (lambda d: ["convert", d / "nope.stl", "-o", d / "o.step"], "no such file"),
    "empty mesh": (lambda d: ["convert", _write(d / "e.obj", "# nothing\n"), "-o", d / "o.step"], "no faces"),
    "unreadable file": (lambda d: ["convert", _write(d / "u.stl", "\x00\x01garbage" * 3), "-o", d / "o.step"], "u.stl"),
    "NaN coordinates": (
        lambda d: ["convert", _write(d / "n.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "-o", d / "o.step"],
        "NaN",
    ),
    "malformed JSON": (lambda d: _with_lattice(d, "{oops"), "malformed JSON"),
    "control points shape": (lambda d: _with_lattice(d, lattice_json(control_points=[[[[0, 0, 0]]]])), "control"),
    "decreasing knots": (lambda d: _with_lattice(d, lattice_json(knots=[[0, 0, 0.6, 0.5, 1, 1, 1]] * 3)), "decrease"),
    "points <= degree": (
        lambda d: ["convert", CUBE, "-o", d / "o.step", "--degree", "3", "3", "3", "--points", "3", "4", "4"],
        "exceed",
    ),
    "output directory missing": (lambda d: ["convert", CUBE, "-o", d / "no" / "o.step"], "does not exist"),
    "mesh across a moved box face": (  # a mesh may reach outside the box, but not tear there
        lambda d: _with_lattice(
            d, torn_lattice_json(), mesh=_write(d / "big.obj", "v 0 0 0\nv 3 0 0\nv 0 3 0\nf 1 2 3\n")
        ),
        "would tear",
    ),
    "bad deformation": (lambda d: ["convert", CUBE, "-o", d / "o.step", "--twist", "q:30"], "axis"),
    # -o names what is written there: STEP text in a file named .stl would be read as a mesh
    "-o not a STEP name": (
        lambda d: ["convert", CUBE, "-o", d / "part.stl"],
        ("part.stl: -o names the STEP file to write", "end its name in .step or .stp"),
    ),
    "lattice -o not a lattice name": (
        lambda d: ["lattice", CUBE, "-o", d / "l.txt"],
        ("l.txt: -o names the lattice file", "end its name in .json or .prm"),
    ),
    "lattice --control-net not a STEP name": (
        lambda d: ["lattice", CUBE, "-o", d / "l.json", "--control-net", d / "net.png"],
        ("net.png: --control-net names a STEP file", ".step or .stp"),
    ),
    # a box beside the mesh: nothing would move (it converted the part unchanged, or said it would tear)
    "box beside the mesh": (
        lambda d: ["convert", CUBE, "-o", d / "o.step", "--box", "5,5,5:1,1,1"],
        ("the lattice's box x 5..6, y 5..6, z 5..6 does not touch the mesh", "spans x 0..1, y 0..1, z 0..1"),
    ),
    "box beside the mesh, twisted": (
        lambda d: ["convert", CUBE, "-o", d / "o.step", "--box=-3,0,0:1,1,1", "--twist", "z:30"],
        ("box x -3..-2, y 0..1, z 0..1 does not touch the mesh", "put the box over the part"),
    ),
    "rotated box beside the mesh": (
        lambda d: ["convert", CUBE, "-o", d / "o.step", "--box", "0,0,4:1,1,1", "--rotate", "0,0,45"],
        ("from corner (0, 0, 4) to corner (", "(rotated) does not touch the mesh"),
    ),
    # sizes checked first: these ran the machine out of memory (killed, no message)
    "lattice too large": (
        lambda d: ["convert", CUBE, "-o", d / "o.step", "--points", "1000", "1000", "1000"],
        ("a lattice of 1000 x 1000 x 1000 = 1,000,000,000 control points would need about", "--points"),
    ),
    "lattice file too large": (
        lambda d: ["lattice", CUBE, "-o", d / "l.json", "--points", "1000", "1000", "1000"],
        ("1,000,000,000 control points would need about", "GiB are available"),
    ),
    "subdivision too large": (
        lambda d: ["convert", CUBE, "-o", d / "o.step", "--method", "uniform", "--levels", "12"],
        ("12 subdivisions of 12 triangles (12 x 4^12 = 201,326,592 faces) would need about", "fewer --levels"),
    ),
}


def _with_lattice(d: Path, text: str, mesh=CUBE) -> list:
    """``convert`` arguments using a lattice file with the given text."""
    return ["convert", mesh, "-o", d / "o.step", "--lattice", _write(d / "l.json", text)]


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_exit_2_and_no_file(tmp_path, case):
    make, message = BAD[case]
    work = tmp_path / "w"
    work.mkdir()
    args = make(work)
    before = files(work)
    r = run(*args)
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ffd2step: error: "), r.stderr
    for part in (message,) if isinstance(message, str) else message:
        assert part in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert files(work) == before  # nothing written, no temporary left


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_writing_leaves_nothing(tmp_path, signum):
    mesh = shared_mesh("fandisk")
    out = tmp_path / "fd.step"
    proc = subprocess.Popen(
        [*BASE, "convert", str(mesh), "-o", str(out), "--points", "6", "6", "6"], stderr=subprocess.PIPE, text=True
    )
    # wait until the temporary STEP file exists (writing has begun), then interrupt
    deadline = time.time() + 120
    while time.time() < deadline and not any(p.name.endswith(".tmp.step") for p in tmp_path.iterdir()):
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 128 + signum, err  # 130, 143: as a shell reports a process the signal ended
    said = "interrupted" if signum == signal.SIGINT else "interrupted by SIGTERM"
    assert err.strip().splitlines()[-1] == f"ffd2step: {said}; no output written", err
    assert files(tmp_path) == []


def test_progress_only_on_a_terminal(tmp_path):
    """A progress line on stderr when it is a terminal; none when piped or --quiet."""
    import pty

    out = tmp_path / "b.step"
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [*BASE, "convert", str(SAMPLES / "bracket.obj"), "-o", str(out)], stderr=slave, stdout=subprocess.PIPE
    )
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    proc.wait(timeout=300)
    os.close(master)
    tty_err = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 0
    assert "writing STEP" in tty_err and "reading back" in tty_err and "\r[" in tty_err
    assert "wrote" in tty_err and "valid" in tty_err  # the closing summary
    piped = run("convert", SAMPLES / "bracket.obj", "-o", tmp_path / "c.step")
    assert "\r[" not in piped.stderr and "wrote" in piped.stderr
    quiet = run("convert", SAMPLES / "bracket.obj", "-o", tmp_path / "d.step", "--quiet")
    assert quiet.stderr == ""
