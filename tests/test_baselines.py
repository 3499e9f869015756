"""Baselines: vertex-only FFD and uniform subdivision, written as valid,
watertight STEP like the exact method, and measured by the same sampling."""

import numpy as np
import pytest
from conftest import random_lattice, shared_mesh, unit_cube

import ffd2step
from ffd2step.checks import sampling
from ffd2step.core.baselines import subdivide, vertex_deform
from ffd2step.geometry.lattice import identity_lattice


@pytest.mark.parametrize("method, levels, faces", [("vertex", 0, 12), ("uniform", 1, 48), ("uniform", 2, 192)])
def test_baselines_write_watertight_solids(tmp_path, method, levels, faces):
    cube = ffd2step.load(unit_cube())
    lat = random_lattice(cube, amplitude=0.05, seed=3, twist_deg=30)
    c = ffd2step.convert(cube, lat, method=method, levels=levels)
    rep = c.write_step(tmp_path / "b.step")
    assert rep.passed, rep.failures
    assert (rep.faces, rep.solids, rep.shells, rep.free_edges, rep.valid) == (faces, 1, 1, 0, True)
    assert c.statistics()["method"] == method
    # its vertices are the lattice's images of the (subdivided) mesh vertices, exactly
    assert np.array_equal(c.core.vertex_images, lat.evaluate(c.core.cut.vertices))
    assert rep.max_deviation > 1e-4 * rep.bbox_diagonal  # not exact: that is the point


def test_identity_lattice_leaves_every_method_on_the_mesh():
    cube = ffd2step.load(unit_cube())
    lat = identity_lattice(cube.bounds, (2, 2, 2), (5, 5, 5))
    for kw in ({}, {"method": "vertex"}, {"method": "uniform", "levels": 2}):
        assert ffd2step.convert(cube, lat, **kw).deviation(500) < 1e-14


def test_uniform_error_falls_four_times_per_level():
    mesh = ffd2step.load(shared_mesh("fandisk"))
    lat = random_lattice(mesh, (2, 2, 2), (6, 6, 6), amplitude=0.02, seed=1, twist_deg=30)
    dev = []
    for level in range(4):
        r = vertex_deform(mesh, lat, level)
        dev.append(sampling.patch_deviation(r, sampling.sample_mesh(r, 20000, seed=2)).max())
    rate = (dev[0] / dev[3]) ** (1 / 3)  # a sampled maximum is noisy level by level
    assert 3.3 < rate < 4.7 and all(dev[i + 1] < dev[i] for i in range(3)), dev
    exact = ffd2step.convert(mesh, lat).deviation(4000, seed=2)
    assert exact < 1e-12 * mesh.diagonal < dev[-1]


def test_subdivision_shares_midpoints():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    f = np.array([[0, 1, 2], [1, 3, 2]])
    v2, f2 = subdivide(v, f, 2)
    assert len(f2) == 32 and len(v2) == 4 + 5 + 16  # each edge split once, shared
    area = 0.5 * np.linalg.norm(np.cross(v2[f2[:, 1]] - v2[f2[:, 0]], v2[f2[:, 2]] - v2[f2[:, 0]]), axis=1)
    assert area.sum() == pytest.approx(1.0) and np.allclose(area, area[0])


def test_open_mesh_and_cli(tmp_path, samples_dir):
    import subprocess
    import sys

    out = tmp_path / "v.step"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "ffd2step",
            "convert",
            str(samples_dir / "bracket.obj"),
            "-o",
            str(out),
            "--twist",
            "z:30",
            "--method",
            "uniform",
            "--levels",
            "1",
            "--quiet",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert out.exists()
