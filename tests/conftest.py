"""Shared fixtures and helpers: the sample meshes, the public meshes in
../shared/meshes and FreeCAD (skipped with a reason where absent, failed under
CI=true), seeded random lattices, and the command line run as a user runs it."""

from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from ffd2step import load
from ffd2step.app.edits import noise, twist
from ffd2step.geometry.lattice import Lattice, identity_lattice

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"
SHARED_MESHES = ROOT.parent / "shared" / "meshes"


# A suite started in the background of a script inherits an ignored SIGINT, and so
# would the commands the tests interrupt with it (Python keeps an ignored SIGINT
# ignored): give the tests' processes the default, which their children then have.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

#: The xdist group of FreeCAD's checks on the large closed meshes: one after another
#: (each takes a third of the machine's memory or more).
FREECAD_SCALE = "freecad-scale"


def pytest_collection_modifyitems(config, items):
    """Longest first: the FreeCAD group starts at once, the rest fills the other worker."""

    def first(item) -> bool:
        mark = item.get_closest_marker("xdist_group")
        return mark is not None and mark.args[:1] == (FREECAD_SCALE,)

    items.sort(key=lambda item: not first(item))


def missing(reason: str):
    """Skip a test whose resource is absent; under CI=true fail it instead, so that a
    green CI cannot hide a test that did not run."""
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true and {reason}", pytrace=False)
    pytest.skip(reason)


def shared_mesh(name: str) -> Path:
    path = SHARED_MESHES / f"{name}.obj"
    if not path.exists():
        missing(f"{path} is absent (the public test meshes live in ../shared/meshes)")
    return path


def freecad() -> str:
    """The freecadcmd executable (Debian freecad-python3)."""
    exe = shutil.which("freecadcmd")
    if exe is None:
        missing("freecadcmd is not installed (apt-get install freecad-python3)")
    return exe


def _script_module(name: str):
    """A module of scripts/ (not a package), imported by path: sys.path stays as it is."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_freecad_runner = _script_module("freecad_runner")


def freecad_read(path: Path, timeout: float = 1200, check: bool = True, insert: bool = False) -> dict:
    """What FreeCAD 0.20 sees in a STEP file (scripts/freecad_runner.py, the one probe
    the benchmarks use too); skipped or, under CI=true, failed where FreeCAD is absent."""
    return _freecad_runner.freecad_read(path, check=check, insert=insert, timeout=timeout, exe=freecad())


#: The command line as installed (the console script), else through ``python -m``.
EXE = shutil.which("ffd2step")
BASE = [EXE] if EXE else [sys.executable, "-m", "ffd2step"]


def run(*args, cwd=None, timeout=600):
    """``ffd2step ARGS`` in a process of its own: the CompletedProcess, output as text."""
    return subprocess.run([*BASE, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=timeout)


def files(d: Path) -> list[str]:
    """The sorted names in a directory."""
    return sorted(p.name for p in d.iterdir())


def older_style(path: Path, to: Path) -> Path:
    """A copy of a STEP file with its header's record of what it was made from taken
    out (Open CASCADE's one description in its place), as a file written before it."""
    text = path.read_text()
    start = text.index("FILE_DESCRIPTION(")
    end = text.index(";", start)
    to.write_text(text[:start] + "FILE_DESCRIPTION(('Open CASCADE Model'),'2;1')" + text[end:])
    return to


def rectangle_to_circle_step(path: Path) -> Path:
    """A STEP file of a loft from an 8 x 6 rectangle to a circle of radius 2.5, 10
    above it: Open CASCADE makes its side faces B-splines of degree 7 and 8 in u,
    above degree 25 under a degree-2 lattice (the degree refusal's part)."""
    import build123d as bd

    with bd.BuildPart() as p:
        with bd.BuildSketch():
            bd.Rectangle(8, 6)
        with bd.BuildSketch(bd.Plane.XY.offset(10)):
            bd.Circle(2.5)
        bd.loft()
    bd.export_step(p.part, str(path))
    return path


def unit_cube() -> trimesh.Trimesh:
    m = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    m.apply_translation((0.5, 0.5, 0.5))
    return m


def random_lattice(mesh, degree=(2, 2, 2), counts=(4, 4, 4), amplitude=0.03, seed=0, twist_deg=0.0) -> Lattice:
    """The identity lattice over the mesh's box, twisted about z and moved at random."""
    lat = identity_lattice(mesh.bounds, degree, counts)
    cp = lat.control_points
    if twist_deg:
        cp = twist(cp, lat.box, 2, twist_deg)
    if amplitude:
        cp = noise(cp, lat.box, amplitude, seed)
    return Lattice(lat.degree, lat.knots, cp)


@pytest.fixture
def cube_mesh():
    return load(unit_cube())


@pytest.fixture(scope="session")
def samples_dir() -> Path:
    return SAMPLES


def subdivided_volume(vertices: np.ndarray, triangles: np.ndarray, lattice: Lattice, levels: int) -> float:
    """Volume of the vertex-deformed mesh after ``levels`` midpoint subdivisions:
    the uniform-subdivision estimate that converges to the exact volume."""
    v, f = vertices, triangles
    for _ in range(levels):
        v, f = trimesh.remesh.subdivide(v, f)
    w = lattice.evaluate(v)
    return float(np.einsum("ij,ij->i", w[f[:, 0]], np.cross(w[f[:, 1]], w[f[:, 2]])).sum() / 6.0)


def processes_in_group(pgid: int) -> list[int]:
    """The live processes of a process group (a conversion started in a session of its own)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                if os.getpgid(int(entry)) == pgid:
                    out.append(int(entry))
            except ProcessLookupError:
                pass
    return out
