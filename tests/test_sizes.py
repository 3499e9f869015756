"""Sizes checked first (``ffd2step/sizes.py``): the piece count the memory estimate
uses bounds what the cutting makes, and a job that cannot fit is refused before any
allocation, naming its values."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SAMPLES, random_lattice

import ffd2step
from ffd2step import sizes
from ffd2step.core.pipeline import run
from ffd2step.errors import SizeError
from ffd2step.geometry.lattice import identity_lattice
from ffd2step.settings import PatchMode


def _estimate(mesh, lattice, region: bool) -> float:
    local = lattice.frame.to_local(mesh.vertices)[mesh.triangles()]
    normals = np.cross(local[:, 1] - local[:, 0], local[:, 2] - local[:, 0])
    return sizes.pieces_estimate(local, normals, [lattice.breakpoints(a) for a in range(3)], region)


@pytest.mark.parametrize("name", ["bracket.obj", "sphere.stl", "cube.stl"])
@pytest.mark.parametrize("mode", [PatchMode.REGION, PatchMode.BOX])
def test_the_piece_estimate_bounds_the_cut(name, mode):
    """On seeded random lattices of random degrees and sizes: the estimate is at least
    the sub-polygons the core makes, and not far above them in box mode."""
    mesh = ffd2step.load(SAMPLES / name)
    rng = np.random.default_rng(7)
    for _ in range(4):
        degree = tuple(int(k) for k in rng.integers(1, 4, 3))
        counts = tuple(int(k + n) for k, n in zip(degree, rng.integers(1, 7, 3)))
        lattice = random_lattice(mesh, degree, counts, amplitude=0.01, seed=int(rng.integers(1000)))
        result = run(mesh, lattice, "skew", mode)
        made = len(result.cut.offsets) - 1
        estimate = _estimate(mesh, lattice, mode is PatchMode.REGION)
        assert estimate >= made, (degree, counts, estimate, made)
        if mode is PatchMode.BOX:
            assert estimate <= 8 * made, (degree, counts, estimate, made)


def test_a_lattice_too_large_is_refused_before_it_is_made():
    before = sizes._resident()
    with pytest.raises(SizeError) as refused:
        identity_lattice(np.array([[0, 0, 0], [1, 1, 1.0]]), (2, 2, 2), (1000, 1000, 1000))
    exc = refused.value
    assert exc.kind == "lattice" and "1000 x 1000 x 1000 = 1,000,000,000 control points" in str(exc)
    assert exc.needed > exc.available and "--" not in str(exc)  # values, not options
    assert sizes._resident() - before < 100 * 2**20  # nothing of its size was allocated


def test_a_subdivision_too_large_is_refused_naming_its_values():
    mesh = ffd2step.load(SAMPLES / "cube.stl")
    with pytest.raises(SizeError) as refused:
        ffd2step.convert(mesh, method="uniform", levels=12)
    assert refused.value.kind == "subdivision"
    assert "12 subdivisions of 12 triangles (12 x 4^12 = 201,326,592 faces)" in str(refused.value)


def test_what_fits_is_not_refused():
    """The estimate of a conversion that runs is below the memory available."""
    mesh = ffd2step.load(SAMPLES / "bracket.obj")
    lattice = identity_lattice(mesh.bounds, (2, 2, 2), (30, 30, 30))
    faces = sizes.check_conversion(mesh, lattice, method="exact", levels=0, region=True)
    assert faces >= len(mesh.triangles())
    assert sizes.available_bytes() > sizes.BASE_BYTES
