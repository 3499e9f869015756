"""Real consumers of the output (issue 3): FreeCAD 0.20 reading the file, build123d
and cadquery using the result in a boolean."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import random_lattice, shared_mesh, unit_cube

import ffd2step

FREECAD = shutil.which("freecadcmd")
PROBE = Path(__file__).with_name("freecad_probe.py")


def freecad_read(path: Path, timeout: float = 1200) -> dict:
    """Open a STEP file in FreeCAD in its own process (it can crash) and return what it saw."""
    env = {**os.environ, "FFD2STEP_PROBE": str(path)}
    proc = subprocess.run([FREECAD, str(PROBE)], env=env, capture_output=True, text=True, timeout=timeout)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("FFD2STEP-PROBE ")]
    assert lines, f"FreeCAD printed no result (exit {proc.returncode}): {proc.stderr[-500:]}"
    return json.loads(lines[-1].split(" ", 1)[1])


@pytest.mark.freecad
@pytest.mark.skipif(FREECAD is None, reason="freecadcmd not installed (apt-get install freecad-python3)")
def test_freecad_opens_fandisk(tmp_path):
    mesh = ffd2step.load(shared_mesh("fandisk"))
    c = ffd2step.convert(mesh, random_lattice(mesh, amplitude=0.01, seed=1, twist_deg=20))
    path = tmp_path / "fandisk.step"
    rep = c.write_step(path)
    got = freecad_read(path)
    assert got["solids"] == 1 and got["shells"] == 1
    assert got["faces"] == c.core.face_count
    assert got["valid"] is True
    assert got["check"] == "ok"
    assert got["volume"] == pytest.approx(rep.volume, rel=1e-9)


@pytest.mark.freecad
@pytest.mark.skipif(FREECAD is None, reason="freecadcmd not installed (apt-get install freecad-python3)")
def test_freecad_opens_the_cube(tmp_path):
    c = ffd2step.convert(ffd2step.load(unit_cube()))
    path = tmp_path / "cube.step"
    c.write_step(path)
    got = freecad_read(path)
    assert (got["solids"], got["faces"], got["valid"], got["check"]) == (1, 24, True, "ok")
    assert got["volume"] == pytest.approx(1.0, rel=1e-9)


def deformed_bracket(samples_dir):
    mesh = ffd2step.load(samples_dir / "bracket.obj")
    return ffd2step.convert(mesh, random_lattice(mesh, amplitude=0.01, seed=4, twist_deg=15))


def test_build123d_boolean(samples_dir):
    import build123d as bd

    c = deformed_bracket(samples_dir)
    solid = c.to_build123d()
    assert isinstance(solid, bd.Solid) and solid.is_valid
    vol = solid.volume
    assert vol == pytest.approx(c.area_volume()[1], rel=1e-12)
    box = bd.Box(10, 10, 10).translate(bd.Vector(*c.core.vertex_images.mean(axis=0)))
    cut = solid - box
    assert cut.is_valid and 0 < cut.volume < vol


def test_cadquery_boolean(samples_dir):
    import cadquery as cq

    c = deformed_bracket(samples_dir)
    solid = c.to_cadquery()
    assert isinstance(solid, cq.Solid) and solid.isValid()
    centre = cq.Vector(*c.core.vertex_images.mean(axis=0).tolist())
    box = cq.Solid.makeBox(10, 10, 10, pnt=centre)
    fused = solid.fuse(box)
    assert fused.isValid() and fused.Volume() > solid.Volume()
