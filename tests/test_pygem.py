"""PyGeM's FFD parameter files (.prm): PyGeM's own test files and its output for them
(../shared/pygem, see its SOURCES.md), random files against a port of PyGeM's code,
writing back, bad files, and the command line."""

import configparser
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import SAMPLES, missing

from ffd2step.cli.commands import main
from ffd2step.errors import LatticeError
from ffd2step.geometry.box_frame import Frame, rotation_frame
from ffd2step.geometry.lattice import identity_lattice
from ffd2step.io.lattice_json import read_lattice, write_lattice
from ffd2step.io.pygem_prm import PygemFfd, parse_prm, read_prm, write_prm

SHARED = Path(__file__).resolve().parent.parent.parent / "shared" / "pygem"
FILES = [
    "parameters_default.prm",
    "parameters_test_ffd_iges.prm",
    "parameters_test_ffd_pipe_unv_C0.prm",
    "parameters_test_ffd_sphere.prm",
]
CUBE = str(SAMPLES / "cube.stl")


def shared(name: str) -> Path:
    path = SHARED / name
    if not path.exists():
        missing(f"{path} is absent (PyGeM's parameter files and reference points live in ../shared/pygem)")
    return path


@pytest.fixture(scope="module")
def reference() -> dict:
    return json.loads(shared("reference-points.json").read_text())


def diagonal(ffd: PygemFfd) -> float:
    return float(np.linalg.norm(ffd.lengths))


# --- a port of PyGeM 2.0.0's FFD (pygem/ffd.py FFD.__call__, psi, T; pygem/utils.py) ------


def pygem_rotation(angles) -> np.ndarray:
    """``angles2matrix(radians(z), radians(y), radians(x))``: reduce(np.dot, [Rz, Ry, Rx][::-1])."""
    x, y, z = np.radians(angles)
    rz = np.array([math.cos(z), -math.sin(z), 0, math.sin(z), math.cos(z), 0, 0, 0, 1]).reshape(3, 3)
    ry = np.array([math.cos(y), 0, math.sin(y), 0, 1, 0, -math.sin(y), 0, math.cos(y)]).reshape(3, 3)
    rx = np.array([1, 0, 0, 0, math.cos(x), -math.sin(x), 0, math.sin(x), math.cos(x)]).reshape(3, 3)
    return rx @ ry @ rz


def pygem_ffd(ffd: PygemFfd, points: np.ndarray) -> np.ndarray:
    def fit(start, end):
        pad = np.hstack([start, np.ones((len(start), 1))])
        a = np.linalg.lstsq(pad, np.hstack([end, np.ones((len(end), 1))]), rcond=None)[0]
        return lambda p: (np.hstack([p, np.ones((len(p), 1))]) @ a)[:, :-1]

    reference = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    vertices = ffd.origin + np.vstack([np.zeros((1, 3)), (pygem_rotation(ffd.angles) @ np.diag(ffd.lengths)).T])
    physical = vertices - ffd.origin
    s = fit(physical, reference)(points - ffd.origin)
    inside = np.all((s >= 0) & (s <= 1), axis=1)
    s_in = s[inside]
    bern = []
    for a, n in enumerate(ffd.counts):
        i = np.arange(n)
        comb = np.array([math.comb(n - 1, int(k)) for k in i])
        bern.append(comb * (1 - s_in[:, a : a + 1]) ** (n - 1 - i) * s_in[:, a : a + 1] ** i)
    shift = np.einsum("ni,nj,nk,ijkc->nc", *bern, ffd.displacements)
    out = points.copy()
    out[inside] = fit(reference, physical)(s_in + shift) + ffd.origin
    return out


def random_ffd(rng, rotated=True) -> PygemFfd:
    counts = tuple(int(n) for n in rng.integers(1, 5, 3))
    return PygemFfd(
        counts=counts,
        lengths=rng.uniform(0.5, 20, 3),
        origin=rng.uniform(-10, 10, 3),
        angles=rng.uniform(-180, 180, 3) * (1.0 if rotated else 0.0),
        displacements=rng.normal(scale=0.2, size=(*counts, 3)),
    )


def box_points(ffd: PygemFfd, rng, n=400) -> np.ndarray:
    """Points over the box and 10% beyond each side, in the box's frame."""
    s = rng.uniform(-0.1, 1.1, size=(n, 3))
    return ffd.origin + (s * ffd.lengths) @ pygem_rotation(ffd.angles).T


# --- PyGeM's own files -------------------------------------------------------------------


@pytest.mark.parametrize("name", FILES)
def test_reference_points(name, reference):
    path = shared(name)
    ffd = parse_prm(path.read_text(), name)
    lat = read_prm(path)
    pts, want = (np.array(reference[name][k]) for k in ("points", "pygem"))
    got = lat.deform(pts)
    assert np.abs(got - want).max() <= 1e-12 * diagonal(ffd)
    # both kinds of points are there; those outside are left exactly where they are
    moved = np.any(want != pts, axis=1)
    local = lat.frame.to_local(pts)
    inside = np.all((local >= lat.box[0]) & (local <= lat.box[1]), axis=1)
    assert inside.sum() > 100 and (~inside).sum() > 100
    assert np.array_equal(got[~inside], pts[~inside]) and not moved[~inside].any()
    # and the port of PyGeM in this file agrees with PyGeM itself
    assert np.abs(pygem_ffd(ffd, pts) - want).max() <= 1e-12 * diagonal(ffd)


def test_reference_lattice_shapes():
    sphere = read_prm(shared("parameters_test_ffd_sphere.prm"))
    assert sphere.degree == (2, 1, 1) and sphere.counts == (3, 2, 2)
    assert np.allclose(sphere.frame.rotation_angles(), [0, 10, 15]) and np.array_equal(
        sphere.frame.origin, [-20, -55, -45]
    )
    assert np.array_equal(sphere.box, [[0, 0, 0], [45, 90, 90]])
    iges = read_prm(shared("parameters_test_ffd_iges.prm"))  # no rotation: axis-aligned, world knots
    assert iges.frame.is_identity and np.array_equal(iges.box, [[-1100, -1100, 5000], [1100, 1100, 10100]])
    assert all(len(t) == 2 * (k + 1) for t, k in zip(iges.knots, iges.degree))


@pytest.mark.parametrize("name", FILES)
def test_write_read_round_trip(name, tmp_path, reference):
    lat = read_prm(shared(name))
    diag = diagonal(parse_prm(shared(name).read_text()))
    out = tmp_path / "again.prm"
    write_prm(lat, out)
    back = read_prm(out)
    assert back.degree == lat.degree
    assert all(np.allclose(a, b, rtol=0, atol=1e-13 * diag) for a, b in zip(back.knots, lat.knots))
    assert np.abs(back.control_points - lat.control_points).max() <= 1e-13 * diag
    assert np.abs(back.frame.axes - lat.frame.axes).max() <= 1e-15
    assert np.abs(back.frame.origin - lat.frame.origin).max() <= 1e-13 * diag
    pts, want = (np.array(reference[name][k]) for k in ("points", "pygem"))
    assert np.abs(back.deform(pts) - want).max() <= 1e-12 * diag
    # what PyGeM's read_parameters reads: the same keys, every weight line "I J K VALUE"
    config = configparser.RawConfigParser()
    config.read(out)
    for c in "xyz":
        for key in ("n control points", "box length", "box origin", "rotation angle"):
            float(config.get("Box info", f"{key} {c}"))
        lines = config.get("Parameters weights", f"parameter {c}").split("\n")
        assert len(lines) == np.prod(lat.counts) and all(len(ln.split()) == 4 for ln in lines)
    # writing again changes nothing beyond rounding
    again = tmp_path / "third.prm"
    write_prm(back, again)
    assert np.abs(read_prm(again).control_points - back.control_points).max() <= 1e-13 * diag


def test_undisplaced_box_writes_zero_displacements(tmp_path):
    lat = identity_lattice(
        np.array([[0, 0, 0], [1, 2, 3.0]]), (2, 1, 3), (3, 2, 4), frame=rotation_frame([1, 2, 3], [5, 6, 7])
    )
    write_prm(lat, tmp_path / "z.prm")
    ffd = parse_prm((tmp_path / "z.prm").read_text())
    assert np.all(ffd.displacements == 0) and np.allclose(ffd.angles, [5, 6, 7]) and np.allclose(ffd.origin, [1, 2, 3])


# --- random files against the port of PyGeM --------------------------------------------


@pytest.mark.parametrize("rotated", [True, False])
@pytest.mark.parametrize("seed", range(6))
def test_random_files_match_pygem(seed, rotated, tmp_path):
    rng = np.random.default_rng(seed)
    ffd = random_ffd(rng, rotated)
    path = tmp_path / "r.prm"
    path.write_text(ffd.text())
    lat = read_prm(path)
    assert lat.frame.is_identity == (not rotated)
    assert lat.degree == tuple(max(n - 1, 1) for n in ffd.counts)  # one point: raised to degree 1
    pts = box_points(ffd, rng)
    diag = diagonal(ffd)
    assert np.abs(lat.deform(pts) - pygem_ffd(ffd, pts)).max() <= 1e-12 * diag
    # round trip of the lattice (an axis of one point comes back as two, the same map)
    write_prm(lat, tmp_path / "w.prm")
    back = read_prm(tmp_path / "w.prm")
    assert np.abs(back.deform(pts) - pygem_ffd(ffd, pts)).max() <= 1e-12 * diag


# --- lattices PyGeM cannot hold ------------------------------------------------------------

BOXED = np.array([[0, 0, 0], [1, 2, 3.0]])


@pytest.mark.parametrize(
    "lattice, message",
    [
        (identity_lattice(BOXED, (2, 2, 2), (4, 3, 3)), "axis u has degree 2 on 4 control points"),
        (identity_lattice(BOXED, (1, 1, 1), (2, 2, 3)), "axis w has degree 1 on 3 control points"),
        (
            identity_lattice(
                BOXED, (1, 1, 1), (2, 2, 2), frame=Frame(axes=np.array([[1, 0.2, 0], [0, 1, 0], [0, 0, 1.0]]))
            ),
            "not orthonormal",
        ),
        (identity_lattice(BOXED, (1, 1, 1), (2, 2, 2), frame=Frame(axes=np.diag([2.0, 1, 1]))), "not orthonormal"),
        (identity_lattice(BOXED, (1, 1, 1), (2, 2, 2), frame=Frame(axes=np.diag([1.0, -1, 1]))), "reflection"),
    ],
)
def test_write_refuses_what_pygem_cannot_hold(lattice, message, tmp_path):
    out = tmp_path / "x.prm"
    with pytest.raises(LatticeError, match=message) as info:
        write_prm(lattice, out)
    assert "cannot write this lattice as a PyGeM parameter file" in str(info.value) and "\n" not in str(info.value)
    assert not out.exists()


# --- bad files -------------------------------------------------------------------------------

GOOD = """[Box info]
n control points x: 2
n control points y: 2
n control points z: 2
box length x: 1.0
box length y: 1.0
box length z: 1.0
box origin x: 0.0
box origin y: 0.0
box origin z: 0.0
rotation angle x: 0.0
rotation angle y: 0.0
rotation angle z: 0.0

[Parameters weights]
parameter x: 0 0 0 0.1
             1 1 1 0.2
parameter y: 0 0 0 0.0
parameter z: 0 0 0 0.0
"""

BAD_PRM = {
    "empty": ("", "empty"),
    "binary": (b"\xff\xfe\x00garbage", "binary"),
    "no section": ("n control points x: 2\n", "line 1 comes before any section header"),
    "no weights": (GOOD[: GOOD.index("[Parameters")], "no [Parameters weights] section"),
    "duplicate key": (GOOD.replace("box length y: 1.0", "box length x: 2.0"), "not a PyGeM parameter file"),
    "missing key": (GOOD.replace("box origin y: 0.0\n", ""), "missing 'box origin y'"),
    "count not whole": (GOOD.replace("n control points y: 2", "n control points y: 2.5"), "'n control points y' must"),
    "count zero": (GOOD.replace("n control points z: 2", "n control points z: 0"), "at least 1"),
    "length zero": (GOOD.replace("box length z: 1.0", "box length z: 0"), "'box length z' must be positive"),
    "length negative": (GOOD.replace("box length x: 1.0", "box length x: -2"), "must be positive"),
    "length not a number": (GOOD.replace("box length x: 1.0", "box length x: one"), "'box length x' must be a number"),
    "angle infinite": (GOOD.replace("rotation angle y: 0.0", "rotation angle y: inf"), "must be finite"),
    "missing parameter": (GOOD.replace("parameter z: 0 0 0 0.0\n", ""), "missing 'parameter z'"),
    "short line": (GOOD.replace("1 1 1 0.2", "1 1 0.2"), "line 2 of 'parameter x' must be 'I J K VALUE'"),
    "index out of range": (GOOD.replace("1 1 1 0.2", "1 2 1 0.2"), "(1, 2, 1) does not exist in a 2x2x2 box"),
    "negative index": (GOOD.replace("1 1 1 0.2", "-1 1 1 0.2"), "does not exist"),
    "index not whole": (GOOD.replace("1 1 1 0.2", "1 1.0 1 0.2"), "indices must be whole numbers"),
    "value not a number": (GOOD.replace("1 1 1 0.2", "1 1 1 abc"), "displacement must be a number"),
    "value NaN": (GOOD.replace("1 1 1 0.2", "1 1 1 nan"), "displacement must be finite"),
}


def test_good_file_reads():
    ffd = parse_prm(GOOD)
    assert ffd.displacements[1, 1, 1, 0] == 0.2 and ffd.displacements[0, 0, 0, 0] == 0.1
    assert np.count_nonzero(ffd.displacements) == 2


@pytest.mark.parametrize("case", list(BAD_PRM))
def test_bad_prm_files_are_named_in_one_line(case, tmp_path):
    text, message = BAD_PRM[case]
    path = tmp_path / "bad.prm"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(LatticeError) as info:
        read_prm(path)
    text = str(info.value)
    assert message in text and text.startswith(f"{path}: ") and "\n" not in text, text


def test_missing_and_directory_prm(tmp_path):
    with pytest.raises(LatticeError, match="no such file"):
        read_prm(tmp_path / "none.prm")
    (tmp_path / "d.prm").mkdir()
    with pytest.raises(LatticeError, match="a directory"):
        read_lattice(tmp_path / "d.prm")


# --- the command line ------------------------------------------------------------------------


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize(
    "argv",
    [
        ["lattice", "--from", "{bad}", "-o", "{out}.json"],
        ["convert", CUBE, "-o", "{out}.step", "--lattice", "{bad}"],
        ["verify", "{out}.step", "--mesh", CUBE, "--lattice", "{bad}"],
    ],
    ids=["lattice --from", "convert --lattice", "verify --lattice"],
)
def test_cli_bad_prm_exit_2_one_line(argv, tmp_path, capsys):
    bad = tmp_path / "bad.prm"
    bad.write_text(BAD_PRM["index out of range"][0])
    args = [a.format(bad=bad, out=tmp_path / "o") for a in argv]
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(args) == 2
    line = one_line(capsys)
    assert "bad.prm" in line and "does not exist in a 2x2x2 box" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_cli_from_prm_and_to_prm(tmp_path, capsys):
    sphere = shared("parameters_test_ffd_sphere.prm")
    js = tmp_path / "s.json"
    assert main(["lattice", "--from", str(sphere), "-o", str(js)]) == 0
    assert "degree 2 1 1, 3x2x2" in capsys.readouterr().err
    got, want = read_lattice(js), read_prm(sphere)
    assert np.array_equal(got.control_points, want.control_points)
    assert np.array_equal(got.frame.axes, want.frame.axes) and np.array_equal(got.frame.origin, want.frame.origin)
    assert json.loads(js.read_text())["format"] == "ffd2step-lattice/2"
    # JSON back to .prm, deformed on the way: the twist is about the box's own z axis
    prm = tmp_path / "t.prm"
    assert main(["lattice", "--from", str(js), "-o", str(prm), "--twist", "z:20", "--quiet"]) == 0
    from ffd2step.app.edits import apply_all, parse

    twisted = apply_all(want, [parse("twist", "z:20")])
    assert np.abs(read_prm(prm).control_points - twisted.control_points).max() <= 1e-12 * 150
    # a new lattice written as .prm needs to be a Bezier lattice
    assert main(["lattice", CUBE, "-o", str(tmp_path / "c.prm")]) == 2
    assert "axis u has degree 2 on 4 control points" in one_line(capsys)
    assert not (tmp_path / "c.prm").exists()
    assert main(["lattice", CUBE, "-o", str(tmp_path / "c.prm"), "--points", "3", "3", "3", "--rotate", "0,0,30"]) == 0
    assert np.allclose(read_prm(tmp_path / "c.prm").frame.rotation_angles(), [0, 0, 30])


def test_cli_convert_and_verify_with_a_prm_lattice(tmp_path):
    """An axis-aligned .prm box works wherever a lattice file does."""
    prm = tmp_path / "c.prm"
    assert main(["lattice", CUBE, "-o", str(prm), "--points", "3", "3", "3", "--margin", "0.1", "--twist", "z:20"]) == 0
    js = tmp_path / "c.json"
    write_lattice(read_prm(prm), js)
    step = tmp_path / "c.step"
    assert main(["convert", CUBE, "-o", str(step), "--lattice", str(prm), "--quiet"]) == 0
    assert main(["verify", str(step), "--mesh", CUBE, "--lattice", str(prm), "--quiet"]) == 0
    assert main(["verify", str(step), "--mesh", CUBE, "--lattice", str(js), "--quiet"]) == 0
