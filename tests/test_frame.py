"""Oriented lattices: frames, deform, the frame in the lattice file, deformations in local axes."""

import json

import numpy as np
import pytest
from conftest import SAMPLES

from ffd2step.app.edits import apply_all, parse
from ffd2step.cli.commands import parse_box, parse_triple
from ffd2step.errors import LatticeError
from ffd2step.geometry.box_frame import (
    IDENTITY,
    Frame,
    rotated_box,
    rotation_angles,
    rotation_frame,
    rotation_matrix,
)
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.io.lattice_json import FORMAT, FORMAT_FRAME, from_dict, read_lattice, to_dict, write_lattice

BOX = np.array([[-1.5, 2.0, 0.25], [3.0, 5.5, 0.75]])


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def random_frame(rng, kind: str) -> Frame:
    """A rotated box, or a random parallelepiped (sheared and scaled, either handedness)."""
    origin = rng.uniform(-10, 10, 3)
    if kind == "rotation":
        return Frame(origin=origin, axes=random_rotation(rng))
    axes = rng.normal(size=(3, 3)) + 2 * np.eye(3)
    return Frame(origin=origin, axes=axes * rng.uniform(0.2, 5.0, (3, 1)))


def points_around(lattice: Lattice, rng, n: int = 2000, beyond: float = 0.3) -> np.ndarray:
    """World points over the lattice's box and ``beyond`` of it on each side, in its frame."""
    lo, hi = lattice.box
    pad = beyond * (hi - lo)
    return lattice.frame.to_world(rng.uniform(lo - pad, hi + pad, size=(n, 3)))


def inside(lattice: Lattice, world: np.ndarray) -> np.ndarray:
    local = lattice.frame.to_local(world)
    return np.all((local >= lattice.box[0]) & (local <= lattice.box[1]), axis=1)


@pytest.mark.parametrize("kind", ["rotation", "parallelepiped"])
@pytest.mark.parametrize("seed", range(6))
def test_to_world_inverts_to_local(kind, seed):
    rng = np.random.default_rng(seed)
    f = random_frame(rng, kind)
    x = rng.uniform(-50, 50, size=(1000, 3))
    assert np.abs(f.to_world(f.to_local(x)) - x).max() <= 1e-12 * 50
    u = rng.uniform(-5, 5, size=(1000, 3))
    assert np.allclose(f.to_world(u), f.origin + u @ f.axes)
    assert np.abs(f.to_local(f.to_world(u)) - u).max() <= 1e-11 * max(1.0, np.linalg.cond(f.axes))
    # any leading shape, one row per point
    assert f.to_local(x.reshape(10, 100, 3)).shape == (10, 100, 3)
    assert f.is_orthonormal == (kind == "rotation")


def test_identity_frame_returns_the_points_bit_for_bit():
    x = np.array([[-0.0, 1e-300, np.pi], [1.0, -2.5, 3.0]])
    for y in (IDENTITY.to_local(x), IDENTITY.to_world(x)):
        assert y.tobytes() == x.tobytes() and y is not x
    assert IDENTITY.is_identity and Frame().is_identity
    assert not Frame(origin=np.array([0.0, 0.0, 1e-300])).is_identity


@pytest.mark.parametrize("kind", ["rotation", "parallelepiped"])
@pytest.mark.parametrize("seed", range(5))
def test_identity_lattice_deforms_nothing_and_leaves_outside_points(kind, seed):
    rng = np.random.default_rng(100 + seed)
    frame = random_frame(rng, kind)
    degree = tuple(int(k) for k in rng.integers(1, 4, 3))
    counts = tuple(int(k + e) for k, e in zip(degree, rng.integers(1, 4, 3)))
    lat = identity_lattice(BOX, degree, counts, frame=frame)
    assert lat.frame is frame
    x = points_around(lat, rng)
    scale = np.abs(x).max()
    assert np.abs(lat.deform(x) - x).max() <= 1e-12 * scale
    # evaluate stays "local coordinates -> world points"
    u = rng.uniform(BOX[0], BOX[1], size=(500, 3))
    assert np.abs(lat.evaluate(u) - frame.to_world(u)).max() <= 1e-12 * scale
    # a deformed lattice moves inside points and leaves outside ones exactly where they are
    moved = Lattice(lat.degree, lat.knots, lat.control_points + rng.normal(size=lat.control_points.shape), frame=frame)
    d = moved.deform(x)
    inner = inside(moved, x)
    assert 0 < inner.sum() < len(x)
    assert np.array_equal(d[~inner], x[~inner])
    assert np.array_equal(d[inner], moved.evaluate(frame.to_local(x[inner])))
    assert np.abs(d[inner] - x[inner]).max() > 1e-3


def test_frameless_lattice_deform_is_evaluate_inside_the_box():
    lat = identity_lattice(BOX, (2, 2, 2), (5, 5, 5))
    rng = np.random.default_rng(7)
    lat = Lattice(lat.degree, lat.knots, lat.control_points + rng.normal(scale=0.1, size=lat.control_points.shape))
    x = rng.uniform(BOX[0] - 1, BOX[1] + 1, size=(3000, 3))
    inner = inside(lat, x)
    d = lat.deform(x)
    assert np.array_equal(d[inner], lat.evaluate(x[inner])) and np.array_equal(d[~inner], x[~inner])
    # points on the box's faces are inside (PyGeM's closed box)
    corners = np.array(np.meshgrid(*BOX.T, indexing="ij")).reshape(3, -1).T
    assert np.array_equal(lat.deform(corners), lat.evaluate(corners))


@pytest.mark.parametrize("seed", range(8))
def test_rotation_angles_invert_pygem_rotation(seed):
    rng = np.random.default_rng(seed)
    for angles in [rng.uniform(-180, 180, 3), np.array([rng.uniform(-90, 90), 90.0, 10.0]), np.zeros(3)]:
        r = rotation_matrix(angles)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-15) and np.linalg.det(r) == pytest.approx(1.0)
        assert np.abs(rotation_matrix(rotation_angles(r)) - r).max() <= 1e-15
    rr = random_rotation(rng)
    assert np.abs(rotation_matrix(rotation_angles(rr)) - rr).max() <= 1e-14


def test_rotation_convention_is_pygem_rx_ry_rz():
    """PyGeM's angles2matrix(rz, ry, rx) = Rx @ Ry @ Rz, counter-clockwise: 90 degrees about
    z takes x to y; about x takes y to z; about y takes z to x."""
    assert np.allclose(rotation_matrix([0, 0, 90]) @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(rotation_matrix([90, 0, 0]) @ [0, 1, 0], [0, 0, 1])
    assert np.allclose(rotation_matrix([0, 90, 0]) @ [0, 0, 1], [1, 0, 0])
    a, b, c = 20.0, 30.0, 40.0
    assert np.allclose(
        rotation_matrix([a, b, c]),
        rotation_matrix([a, 0, 0]) @ rotation_matrix([0, b, 0]) @ rotation_matrix([0, 0, c]),
    )
    f = rotation_frame([1.0, 2.0, 3.0], [0, 0, 90])  # local x along world y
    assert np.allclose(f.to_world([[2.0, 0, 0]]), [[1.0, 4.0, 3.0]])
    assert np.allclose(f.rotation_angles(), [0, 0, 90])


@pytest.mark.parametrize(
    "origin, axes, message",
    [
        (np.zeros(3), np.array([[1, 0, 0], [0, 1, 0], [1, 1, 0.0]]), "singular"),
        (np.zeros(3), np.zeros((3, 3)), "singular"),
        (np.zeros(3), np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1e-14]]), "singular"),
        (np.zeros(3), np.array([[1, 0, 0], [0, np.nan, 0], [0, 0, 1.0]]), "NaN or infinite"),
        (np.array([0, np.inf, 0.0]), np.eye(3), "NaN or infinite"),
        (np.zeros(2), np.eye(3), "origin"),
        (np.zeros(3), np.eye(2), "three vectors"),
    ],
)
def test_bad_frames_are_named(origin, axes, message):
    with pytest.raises(LatticeError, match=message) as info:
        Frame(origin=origin, axes=axes)
    assert "\n" not in str(info.value)


def test_rotation_angles_refuse_shear_and_reflection():
    with pytest.raises(LatticeError, match="not orthonormal"):
        Frame(axes=np.array([[1, 0.1, 0], [0, 1, 0], [0, 0, 1.0]])).rotation_angles()
    with pytest.raises(LatticeError, match="reflection"):
        Frame(axes=np.diag([1.0, 1.0, -1.0])).rotation_angles()


@pytest.mark.parametrize("kind", ["rotation", "parallelepiped"])
def test_lattice_file_round_trips_the_frame(tmp_path, kind):
    rng = np.random.default_rng(3)
    frame = random_frame(rng, kind)
    lat = identity_lattice(BOX, (3, 2, 1), (5, 4, 3), frame=frame)
    lat = apply_all(lat, [parse("twist", "z:30"), parse("noise", "0.05:3")])
    path = tmp_path / "f.json"
    write_lattice(lat, path)
    data = json.loads(path.read_text())
    assert data["format"] == FORMAT_FRAME and set(data["frame"]) == {"origin", "axes"}
    back = read_lattice(path)
    assert back.degree == lat.degree
    assert all(np.array_equal(a, b) for a, b in zip(back.knots, lat.knots))
    assert np.array_equal(back.control_points, lat.control_points)
    assert np.array_equal(back.frame.origin, frame.origin) and np.array_equal(back.frame.axes, frame.axes)
    again = tmp_path / "again.json"
    write_lattice(back, again)
    assert again.read_bytes() == path.read_bytes()


def test_frameless_lattice_file_is_format_1_as_before(tmp_path):
    lat = identity_lattice(BOX, (2, 2, 2), (4, 4, 4))
    data = to_dict(lat)
    assert data["format"] == FORMAT == "ffd2step-lattice/1" and "frame" not in data
    assert list(data) == ["format", "degree", "knots", "control_points"]
    assert from_dict(data).frame.is_identity


def _framed(**frame):
    lat = identity_lattice(BOX, (2, 2, 2), (3, 3, 3), frame=rotation_frame([1, 2, 3], [0, 10, 15]))
    d = to_dict(lat)
    d["frame"].update(frame)
    return d


@pytest.mark.parametrize(
    "data, message",
    [
        ({**_framed(), "format": FORMAT}, "must say"),
        ({**_framed(), "format": "ffd2step-lattice/9"}, "'format' must be"),
        (_framed(axes=[[1, 0, 0], [0, 1, 0], [2, 0, 0]]), "singular"),
        (_framed(axes=[[1, 0, 0], [0, 1, 0], [0, 0, "x"]]), "frame 'axes' must be"),
        (_framed(axes=[[1, 0, 0], [0, 1, 0]]), "frame 'axes' must be"),
        (_framed(origin=[0, 0]), "frame 'origin' must be"),
        (_framed(origin=[0, 0, 1e999]), "NaN or infinite"),
        ({**_framed(), "frame": [1, 2, 3]}, "'frame' must be an object"),
        ({**_framed(), "frame": {"origin": [0, 0, 0]}}, "missing 'axes'"),
        (_framed(scale=2), "unknown key 'scale'"),
    ],
)
def test_bad_frames_in_lattice_files_are_named(data, message):
    with pytest.raises(LatticeError, match=message) as info:
        from_dict(json.loads(json.dumps(data)), "f.json")
    assert str(info.value).startswith("f.json: ") and "\n" not in str(info.value)


@pytest.mark.parametrize("kind", ["twist z:30", "taper x:0.5", "bend y:40", "move 1,2,0:0.1,0.2,-0.3", "noise 0.05:4"])
def test_deformations_act_in_the_lattice_frame(kind):
    """Deforming a rotated lattice is deforming the axis-aligned one in its local
    coordinates, then rotating: "twist z:30" twists about the box's own w axis."""
    name, text = kind.split()
    step = [parse(name, text)]
    frame = rotation_frame([5.0, -2.0, 1.0], [20.0, -35.0, 70.0])
    local = identity_lattice(BOX, (2, 2, 2), (4, 4, 4))
    rotated = identity_lattice(BOX, (2, 2, 2), (4, 4, 4), frame=frame)
    want = frame.to_world(apply_all(local, step).control_points)
    got = apply_all(rotated, step)
    assert got.frame is frame
    assert np.abs(got.control_points - want).max() <= 1e-12 * 10


def test_rotated_box_encloses_the_points_and_starts_at_its_origin():
    rng = np.random.default_rng(5)
    pts = rng.uniform(-3, 7, size=(500, 3))
    frame, bounds = rotated_box([10, 20, 30], points=pts)
    local = frame.to_local(pts)
    assert np.allclose(bounds[0], 0, atol=1e-14) and np.array_equal(local.min(axis=0), bounds[0])
    assert np.array_equal(local.max(axis=0), bounds[1])
    assert np.allclose(frame.axes, rotation_matrix([10, 20, 30]).T)
    frame, bounds = rotated_box([0, 0, 0], box=([1, 2, 3], [4, 5, 6]))
    assert frame is IDENTITY and np.array_equal(bounds, [[1, 2, 3], [5, 7, 9]])
    frame, bounds = rotated_box([0, 0, 30], box=([1, 2, 3], [4, 5, 6]))
    assert np.array_equal(frame.origin, [1, 2, 3]) and np.array_equal(bounds, [[0, 0, 0], [4, 5, 6]])


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: parse_triple("--rotate", "1,2"), "--rotate 1,2: expected"),
        (lambda: parse_triple("--rotate", "1,a,2"), "expected"),
        (lambda: parse_triple("--rotate", "1,nan,2"), "finite"),
        (lambda: parse_box("1,2,3"), "X,Y,Z:LX,LY,LZ"),
        (lambda: parse_box("1,2,3:4,5"), "lengths"),
        (lambda: parse_box("1,2,3:4,-5,6"), "positive"),
    ],
)
def test_bad_rotate_and_box_values_are_named(call, message):
    with pytest.raises(LatticeError, match=message):
        call()


def test_cli_rotate_and_box(tmp_path):
    from ffd2step.cli.commands import main
    from ffd2step.mesh.clean import load

    out = tmp_path / "r.json"
    cube = str(SAMPLES / "cube.stl")
    assert main(["lattice", cube, "-o", str(out), "--rotate", "0,10,15", "--twist", "z:30", "--quiet"]) == 0
    lat = read_lattice(out)
    assert np.allclose(lat.frame.rotation_angles(), [0, 10, 15])
    mesh = load(cube)
    used = mesh.vertices[np.unique(mesh.indices)]
    assert np.all(inside(lat, used))  # the box is the mesh's bounding box in the rotated axes
    want = apply_all(identity_lattice(lat.box, (2, 2, 2), (4, 4, 4), frame=lat.frame), [parse("twist", "z:30")])
    assert np.array_equal(lat.control_points, want.control_points)

    box = tmp_path / "b.json"
    assert main(["lattice", "-o", str(box), "--box=-1,0,0:10,20,5", "--rotate", "0,0,30", "--quiet"]) == 0
    lat = read_lattice(box)
    assert np.array_equal(lat.frame.origin, [-1, 0, 0]) and np.array_equal(lat.box, [[0, 0, 0], [10, 20, 5]])
    x = np.random.default_rng(1).uniform(-20, 20, size=(100, 3))
    assert np.allclose(lat.deform(x), x, atol=1e-12)

    plain = tmp_path / "p.json"  # --box without --rotate: an axis-aligned lattice, format 1
    assert main(["lattice", "-o", str(plain), "--box", "1,2,3:4,5,6", "--quiet"]) == 0
    assert json.loads(plain.read_text())["format"] == FORMAT
    assert np.array_equal(read_lattice(plain).box, [[1, 2, 3], [5, 7, 9]])


@pytest.mark.parametrize(
    "args, message",
    [
        (["--rotate", "1,2"], "--rotate 1,2: expected"),
        (["--box", "0,0,0:1,1,0"], "positive"),
        (["--from", "{lat}", "--rotate", "1,2,3"], "--rotate describes a new lattice"),
        (["--from", "{lat}", "--box", "0,0,0:1,1,1"], "--box describes a new lattice"),
    ],
)
def test_cli_bad_rotate_and_box_one_line_exit_2(tmp_path, capsys, args, message):
    from ffd2step.cli.commands import main

    lat = tmp_path / "l.json"
    write_lattice(identity_lattice(BOX), lat)
    capsys.readouterr()
    argv = ["lattice", "-o", str(tmp_path / "o.json"), *[a.format(lat=lat) for a in args]]
    if "--from" not in args:
        argv.append("--box=0,0,0:1,1,1" if "--box" not in args else "--quiet")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "o.json").exists()


def test_library_errors_name_values_and_the_cli_names_the_options():
    """A bad deformation and a conflict of settings are typed errors that name the
    values; the command line's line for them names the options."""
    from ffd2step.app.lattice_setup import make_lattice
    from ffd2step.cli.output import failure
    from ffd2step.errors import DeformationError, SettingsConflictError
    from ffd2step.settings import Settings

    with pytest.raises(DeformationError) as info:
        parse("twist", "q:3")
    assert str(info.value) == "twist q:3: axis must be x, y or z, not 'q'"
    assert failure(info.value) == (2, "--twist q:3: axis must be x, y or z, not 'q'")
    with pytest.raises(SettingsConflictError) as info:
        make_lattice(None, Settings(source="l.json", shaped=("points",)))
    assert "--" not in str(info.value) and (info.value.given, info.value.other) == (("points",), "source")
    line = "--points describes a new lattice: it cannot be combined with --from, which gives the lattice"
    assert failure(info.value)[1] == line
