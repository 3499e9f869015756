"""Verification rooted in the input: a wrong triangulation, a lost piece, a fold or a
collapse never passes as valid; no conversion leaves a process behind."""

import json
import os
import pty
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import SAMPLES, processes_in_group, shared_mesh

import ffd2step
from ffd2step.app.edits import apply_all, parse
from ffd2step.cli import commands
from ffd2step.geometry import polygons as pg
from ffd2step.io.lattice_json import write_lattice
from ffd2step.mesh import clean as mesh_mod


def fan(points, normal):
    """The triangulation a careless implementation gives: a fan, wrong for non-convex polygons."""
    return np.array([[0, k, k + 1] for k in range(1, len(points) - 1)])


EARCUT = mesh_mod.triangulate


def fan_missing_one(points, normal):
    """A triangulation that loses a piece."""
    return EARCUT(points, normal)[1:]


def bracket_lattice(tmp_path):
    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    lat = apply_all(ffd2step.default_lattice(mesh), [parse("twist", "z:30")])
    write_lattice(lat, tmp_path / "lat.json")
    return mesh, lat


def test_bracket_area_is_its_polygons_newell_area():
    """The sample that once came out with its L-shaped caps covering their convex hull."""
    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    lat = ffd2step.default_lattice(mesh, (1, 1, 1), (2, 2, 2))
    area, volume = ffd2step.convert(mesh, lat).area_volume()
    assert area == pytest.approx(5120.0, rel=1e-12) and volume == pytest.approx(11040.0, rel=1e-12)


@pytest.mark.parametrize("wrong", [fan, fan_missing_one])
def test_a_wrong_triangulation_fails_convert_and_verify(tmp_path, monkeypatch, wrong):
    mesh_good, lat = bracket_lattice(tmp_path)
    good = tmp_path / "good.step"
    ffd2step.convert(mesh_good, lat).write_step(good)

    monkeypatch.setattr(mesh_mod, "triangulate", wrong)
    mesh = ffd2step.load(SAMPLES / "bracket.obj")  # triangulated wrongly
    out = tmp_path / "out.step"
    with pytest.raises(ffd2step.VerificationError) as err:
        ffd2step.convert(mesh, lat).write_step(out)
    assert any("not covered once" in f for f in err.value.failures), err.value.failures
    assert not out.exists() and (tmp_path / "out.invalid.step").exists()

    # the CLI: convert exits 1; verify of the wrong file fails with the wrong code too
    assert commands.main(
        ["convert", str(SAMPLES / "bracket.obj"), "-o", str(out), "--lattice", str(tmp_path / "lat.json")]
    )
    bad = tmp_path / "bad.step"
    args = ["convert", str(SAMPLES / "bracket.obj"), "-o", str(bad), "--lattice", str(tmp_path / "lat.json")]
    assert commands.main([*args, "--no-verify", "--quiet"]) == 0
    verify = ["verify", str(bad), "--mesh", str(SAMPLES / "bracket.obj"), "--lattice", str(tmp_path / "lat.json")]
    assert commands.main(verify) == 1
    monkeypatch.setattr(mesh_mod, "triangulate", EARCUT)
    assert commands.main(verify) == 1  # and with the right code
    assert commands.main(["verify", str(good), *verify[2:]]) == 0


def test_input_invariant_holds_and_checks_every_planar_region(tmp_path):
    mesh, lat = bracket_lattice(tmp_path)
    rep = ffd2step.convert(mesh, lat).write_step(tmp_path / "b.step")
    assert rep.input_planes_checked == 12 and rep.input_planes_unchecked == 0  # the bracket has 12 planar faces
    assert rep.input_area_rel_error < 1e-12


def test_non_planar_input_polygons_are_counted_not_checked(tmp_path):
    mesh = ffd2step.load(shared_mesh("suzanne"))
    rep = ffd2step.convert(mesh).write_step(tmp_path / "s.step", samples=300)
    assert rep.passed and rep.input_planes_unchecked > 0 and rep.input_planes_checked > 0


def run(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "ffd2step", *map(str, args)], capture_output=True, text=True, timeout=timeout
    )


def test_collapse_answers_in_seconds_with_exit_2(tmp_path):
    t0 = time.perf_counter()
    r = run("convert", SAMPLES / "cube.stl", "-o", tmp_path / "t.step", "--taper", "z:0")
    assert r.returncode == 2 and "collapses input polygon" in r.stderr, r.stderr
    assert time.perf_counter() - t0 < 60 and os.listdir(tmp_path) == []
    # coincident control points: a whole layer moved onto one point
    mesh = ffd2step.load(SAMPLES / "cube.stl")
    lat = ffd2step.default_lattice(mesh, (1, 1, 1), (2, 2, 2))
    cp = lat.control_points.copy()
    cp[:, :, 1] = cp[0, 0, 1]
    write_lattice(ffd2step.Lattice(lat.degree, lat.knots, cp), tmp_path / "c.json")
    r = run("convert", SAMPLES / "cube.stl", "-o", tmp_path / "c.step", "--lattice", tmp_path / "c.json")
    assert r.returncode == 2 and "collapses" in r.stderr, r.stderr


@pytest.mark.slow
def test_folds_fail_unless_allowed(tmp_path):
    lat = tmp_path / "fold.json"
    assert run("lattice", SAMPLES / "cube.stl", "-o", lat, "--noise", "1").returncode == 0
    out = tmp_path / "q.step"
    r = run("convert", SAMPLES / "cube.stl", "-o", out, "--lattice", lat, "--report", tmp_path / "r.json")
    assert r.returncode == 1 and "folds the mesh over" in r.stderr, r.stderr
    assert not out.exists() and (tmp_path / "q.invalid.step").exists()
    assert json.loads((tmp_path / "r.json").read_text())["lattice"]["folded"] is True
    r = run("convert", SAMPLES / "cube.stl", "-o", out, "--lattice", lat, "--allow-folded")
    assert r.returncode == 0 and "folds the mesh over" in r.stderr, r.stderr
    verify = ["verify", out, "--mesh", SAMPLES / "cube.stl", "--lattice", lat]
    r = run(*verify)
    assert r.returncode == 1 and "folds the mesh over" in r.stderr
    assert run(*verify, "--allow-folded").returncode == 0


def test_a_fold_away_from_the_mesh_is_no_fold(tmp_path):
    """The lattice's box is larger than the mesh; it folds only where the mesh is not."""
    mesh = ffd2step.load(SAMPLES / "cube.stl")
    lat = ffd2step.default_lattice(mesh, (2, 2, 2), (6, 6, 6), margin=0.5)
    cp = lat.control_points.copy()
    cp[0, 0, 0] = cp[2, 2, 2] + 0.5 * (cp[2, 2, 2] - cp[0, 0, 0])  # a corner pulled inward past its neighbours
    lat = ffd2step.Lattice(lat.degree, lat.knots, cp)
    from invariants import fold_check

    assert fold_check(lat) < 0  # the box folds somewhere ...
    c = ffd2step.convert(mesh, lat)
    assert not c.folded  # ... but not on the mesh
    assert c.write_step(tmp_path / "ok.step").passed


def test_sigkill_mid_check_leaves_no_process(tmp_path):
    """A CI timeout kills with SIGKILL: nothing of the conversion may keep running."""
    source = shared_mesh("fandisk")
    master, slave = pty.openpty()  # progress is shown on a terminal: it says when checking starts
    proc = subprocess.Popen(
        [sys.executable, "-m", "ffd2step", "convert", str(source), "-o", str(tmp_path / "f.step")],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=slave,
        start_new_session=True,
    )
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + 300
    try:
        while b"checking" not in seen and time.monotonic() < deadline:
            seen += os.read(master, 4096)
    finally:
        os.close(master)
    assert b"checking" in seen, seen[-300:]
    time.sleep(0.5)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    # the command's supervisor is gone; the conversion it forked dies with it (a zombie
    # until init reaps it, which takes seconds in some containers)
    deadline = time.monotonic() + 30
    while processes_in_group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert processes_in_group(proc.pid) == []


def test_areas_of_the_input_polygons_are_taken_before_triangulation():
    """An L-shaped hexagon facing each axis direction: its Newell area, whatever the triangulator does."""
    square = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    for normal in np.concatenate([np.eye(3), -np.eye(3)]):
        frame = pg.plane_frames(normal)[0]
        v = square @ frame
        m = mesh_mod.load(v, [list(range(6))])
        assert m.input.area[0] == pytest.approx(3.0, rel=1e-15)
        tri, w = pg.fan_triangles(m.indices, m.offsets)[0], m.vertices
        area = np.cross(w[tri[:, 1]] - w[tri[:, 0]], w[tri[:, 2]] - w[tri[:, 0]]) @ normal / 2
        assert np.all(area > 0) and area.sum() == pytest.approx(3.0, rel=1e-12)
