"""The lattice preview (``--preview PNG``): a PNG of the mesh and the control net,
before and after, written whole, byte-stable, and refused cleanly without matplotlib."""

import builtins
import struct

import numpy as np
import pytest
import trimesh
from conftest import SAMPLES, files, run

from ffd2step import InputError, Lattice, identity_lattice, load, write_preview
from ffd2step.app import preview as pv
from ffd2step.app.edits import twist
from ffd2step.cli.commands import main
from ffd2step.geometry.box_frame import rotation_frame
from ffd2step.io.lattice_json import read_lattice

pytest.importorskip("matplotlib", reason="the preview needs matplotlib (pip install 'ffd2step[preview]')")
import matplotlib.image  # noqa: E402

BRACKET = SAMPLES / "bracket.obj"
CUBE = SAMPLES / "cube.stl"
WIDTH, HEIGHT = (round(s * pv.DPI) for s in pv.FIGSIZE)
MOVED_RGB = np.array([int(pv.MOVED_COLOUR[i : i + 2], 16) for i in (1, 3, 5)])


def png_size(path) -> tuple[int, int]:
    """(width, height) from a PNG's signature and IHDR chunk."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def panels(path) -> tuple[np.ndarray, np.ndarray]:
    """The before and after panels' pixels (RGB, 0-255): the left and right half
    below the title band."""
    img = np.round(matplotlib.image.imread(path)[..., :3] * 255).astype(int)
    top = int(np.ceil((1 - pv.PANEL_HEIGHT) * img.shape[0]))
    half = img.shape[1] // 2
    return img[top:, :half], img[top:, half:]


def red_pixels(pixels: np.ndarray) -> int:
    """Pixels of the moved control points' colour."""
    return int((np.abs(pixels - MOVED_RGB).max(axis=-1) <= 12).sum())


def twisted(mesh, counts=(5, 5, 5), degrees=40.0) -> Lattice:
    lat = identity_lattice(mesh.bounds, (2, 2, 2), counts)
    return Lattice(lat.degree, lat.knots, twist(lat.control_points, lat.box, 2, degrees))


@pytest.fixture(scope="module")
def bracket():
    return load(BRACKET)


def test_writes_a_png_of_the_figure_size(tmp_path, bracket):
    out = write_preview(bracket, twisted(bracket), tmp_path / "p.png")
    assert out == tmp_path / "p.png"
    assert png_size(out) == (WIDTH, HEIGHT) == (1200, 600)
    assert matplotlib.image.imread(out).shape[:2] == (HEIGHT, WIDTH)
    assert files(tmp_path) == ["p.png"]  # no temporary left beside it


def test_same_input_same_bytes(tmp_path, bracket):
    lat = twisted(bracket)
    a = write_preview(bracket, lat, tmp_path / "a.png").read_bytes()
    b = write_preview(BRACKET, lat, tmp_path / "b.png").read_bytes()  # a path is loaded the same
    assert a == b
    assert b"Software" not in a and b"Matplotlib" not in a  # no version stamp


@pytest.mark.parametrize("frame", [None, rotation_frame((1.0, -2.0, 0.5), (10.0, 20.0, 30.0))], ids=["axes", "rotated"])
def test_an_identity_lattice_draws_both_panels_alike(tmp_path, bracket, frame):
    local = bracket.vertices if frame is None else frame.to_local(bracket.vertices)
    lat = identity_lattice(np.array([local.min(axis=0), local.max(axis=0)]), frame=frame)
    assert not pv.moved_control_points(lat).any()
    before, after = panels(write_preview(bracket, lat, tmp_path / "id.png"))
    assert np.array_equal(before, after)
    assert (before < 250).any(axis=-1).mean() > 0.05  # something is drawn
    assert red_pixels(before) == 0


def test_a_moved_control_point_shows(tmp_path, bracket):
    lat = identity_lattice(bracket.bounds, (2, 2, 2), (4, 4, 4))
    cp = np.array(lat.control_points)
    cp[3, 3, 3] += 0.3 * (bracket.bounds[1] - bracket.bounds[0])
    moved = Lattice(lat.degree, lat.knots, cp)
    assert pv.moved_control_points(moved).sum() == 1
    same = panels(write_preview(bracket, lat, tmp_path / "id.png"))
    before, after = panels(write_preview(bracket, moved, tmp_path / "moved.png"))
    assert (tmp_path / "id.png").read_bytes() != (tmp_path / "moved.png").read_bytes()
    assert not np.array_equal(before, after)
    assert not np.array_equal(after, same[1])
    assert red_pixels(before) > 0 and red_pixels(after) > 0  # highlighted where it was and where it went
    assert red_pixels(same[0]) == red_pixels(same[1]) == 0


def test_a_moved_control_point_below_the_tolerance_is_not(bracket):
    lat = identity_lattice(bracket.bounds)
    cp = np.array(lat.control_points)
    cp[1, 2, 3, 0] += 0.1 * pv.tol.BOX_FACE_IDENTITY_REL * bracket.diagonal
    assert not pv.moved_control_points(Lattice(lat.degree, lat.knots, cp)).any()
    cp[1, 2, 3, 0] += 10 * pv.tol.BOX_FACE_IDENTITY_REL * bracket.diagonal
    assert pv.moved_control_points(Lattice(lat.degree, lat.knots, cp)).sum() == 1


def test_a_large_mesh_is_drawn_simplified(tmp_path):
    sphere = load(trimesh.creation.uv_sphere(radius=10.0, count=[120, 120]))
    total = len(sphere.triangles())
    drawn = pv.drawn_mesh(sphere, max_faces=3000)
    assert total > 3000 and 0 < len(drawn.triangles) <= 3000 and drawn.total == total
    assert "simplified" in drawn.note
    lo, hi = sphere.bounds
    assert np.all(drawn.vertices >= lo - 1e-9) and np.all(drawn.vertices <= hi + 1e-9)
    radius = np.linalg.norm(drawn.vertices, axis=1)
    assert radius.min() > 9.0  # cluster means stay near the surface
    # the surface stays covered: the simplified area is close to the sphere's
    t = drawn.vertices[drawn.triangles]
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()
    assert area == pytest.approx(4 * np.pi * 100, rel=0.1)
    out = write_preview(sphere, twisted(sphere, (4, 4, 4), 60), tmp_path / "s.png", max_faces=3000)
    assert png_size(out) == (WIDTH, HEIGHT)


def test_a_small_mesh_is_drawn_subdivided(bracket):
    drawn = pv.drawn_mesh(bracket)
    assert drawn.total == len(bracket.triangles())
    assert drawn.total < len(drawn.triangles) <= pv.SUBDIVIDED_FACES and "subdivided" in drawn.note


def test_the_control_net_alone(tmp_path):
    lat = identity_lattice(np.array([[0, 0, 0], [10, 20, 5]]))
    moved = Lattice(lat.degree, lat.knots, twist(lat.control_points, lat.box, 2, 30))
    before, after = panels(write_preview(None, moved, tmp_path / "net.png"))
    assert red_pixels(after) > 0 and not np.array_equal(before, after)


def test_missing_matplotlib_is_a_clear_input_error(tmp_path, bracket, monkeypatch, capsys):
    real = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name.split(".")[0] in ("matplotlib", "mpl_toolkits"):
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_matplotlib)
    with pytest.raises(InputError) as err:
        write_preview(bracket, twisted(bracket), tmp_path / "p.png")
    assert str(err.value) == pv.INSTALL_HINT and 'pip install "ffd2step[preview]"' in str(err.value)
    assert "\n" not in str(err.value)
    # the command line says so on one line, exit 2, and writes nothing (not even the lattice)
    code = main(["lattice", str(BRACKET), "-o", str(tmp_path / "l.json"), "--preview", str(tmp_path / "p.png")])
    assert code == 2
    assert capsys.readouterr().err.strip() == f"ffd2step: error: {pv.INSTALL_HINT}"
    assert files(tmp_path) == []


def test_cli_lattice_preview(tmp_path, bracket):
    lat, png = tmp_path / "l.json", tmp_path / "l.png"
    r = run("lattice", BRACKET, "-o", lat, "--points", "5", "5", "5", "--twist", "z:40", "--preview", png)
    assert r.returncode == 0, r.stderr
    assert f"wrote {png}" in r.stderr and r.stdout == ""
    assert png_size(png) == (WIDTH, HEIGHT)
    # another process draws the same bytes as the library does here
    assert write_preview(bracket, read_lattice(lat), tmp_path / "again.png").read_bytes() == png.read_bytes()
    assert files(tmp_path) == ["again.png", "l.json", "l.png"]


def test_cli_preview_follows_the_output_rules(tmp_path):
    """As -o: an existing unrelated file is replaced whole; a file the command reads
    or another of its outputs is refused before anything is written."""
    mesh = tmp_path / "cube.stl"
    mesh.write_bytes(CUBE.read_bytes())
    old = tmp_path / "old.png"
    old.write_bytes(b"not yet a preview")
    r = run("lattice", mesh, "-o", tmp_path / "l.json", "--twist", "z:30", "--preview", old)
    assert r.returncode == 0, r.stderr
    assert png_size(old) == (WIDTH, HEIGHT)
    assert files(tmp_path) == ["cube.stl", "l.json", "old.png"]
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    for args, word in (
        (["lattice", mesh, "-o", tmp_path / "m.json", "--preview", mesh], "mesh"),
        (["lattice", mesh, "-o", tmp_path / "m.json", "--preview", tmp_path / "m.json"], "same file"),
        (
            ["lattice", "--from", tmp_path / "l.json", "-o", tmp_path / "m.json", "--preview", tmp_path / "l.json"],
            "--from",
        ),
        (["convert", mesh, "-o", tmp_path / "c.step", "--preview", mesh], "mesh"),
        (["convert", mesh, "-o", tmp_path / "c.step", "--preview", tmp_path / "c.step"], "same file"),
        (["lattice", mesh, "-o", tmp_path / "m.json", "--preview", tmp_path / "no" / "p.png"], "does not exist"),
    ):
        r = run(*args)
        assert r.returncode == 2 and word in r.stderr and r.stderr.startswith("ffd2step: error: "), (args, r.stderr)
        assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before, args


def test_cli_convert_writes_the_preview_first(tmp_path):
    """--preview is written before the conversion: a lattice the conversion refuses
    (a taper to 0 collapses faces) still leaves the picture, and no STEP file."""
    png, step = tmp_path / "c.png", tmp_path / "c.step"
    r = run("convert", CUBE, "-o", step, "--taper", "z:0", "--preview", png)
    assert r.returncode == 2 and "collapses" in r.stderr, r.stderr
    assert png_size(png) == (WIDTH, HEIGHT) and files(tmp_path) == ["c.png"]
    assert r.stderr.index(f"wrote {png}") < r.stderr.index("collapses")
    r = run("convert", CUBE, "-o", step, "--twist", "z:30", "--no-verify", "--preview", png, "--quiet")
    assert r.returncode == 0, r.stderr
    assert files(tmp_path) == ["c.png", "c.step"]


def test_cli_convert_refuses_preview_with_several_meshes(tmp_path):
    (tmp_path / "out").mkdir()
    r = run("convert", CUBE, BRACKET, "-o", tmp_path / "out", "--preview", tmp_path / "p.png")
    assert r.returncode == 2 and "--preview draws one mesh" in r.stderr, r.stderr
    assert files(tmp_path) == ["out"] and files(tmp_path / "out") == []
