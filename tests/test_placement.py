"""A part far from the origin converts and verifies like the same part at the origin
(docs/design.md, "Placement").

At an offset T every coordinate carries a rounding of up to half its spacing
``np.spacing(T)`` (1.2e-10 at 1e6), so a relative error of a few ``spacing(T) /
diagonal`` is the floor: the input itself is moved by that much when it is put
there. Every measure is held to a small multiple of the larger of its value at the
origin and that floor; and the part at T against its own exact translate to the
origin (the same numbers, bit for bit, shifted by a float offset: no rounding),
whose results may differ only by the rounding of the final coordinates.

The input area invariant has a floor of its own: the check recovers each face's
plane from three points of the file's surface, each rounded to ``spacing(T)``, so a
face's area carries about ``spacing(T)`` times its perimeter, and a plane's
relative error about ``spacing(T) * perimeter / area`` of its polygons (measured:
0.2 to 1.9 times that, at the origin as at 1e6).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import SAMPLES, random_lattice

import ffd2step
from ffd2step.app.edits import apply_all, parse
from ffd2step.geometry import box_frame as frame
from ffd2step.geometry import placement
from ffd2step.geometry.bspline_basis import clamped_uniform_knots
from ffd2step.geometry.lattice import Lattice, identity_lattice
from ffd2step.io.meshes import read_mesh

#: Translations along no axis, so that every coordinate is far from 0.
DIRECTION = np.array([1.0, 0.6, -0.8])
OFFSETS = (1e3, 1e5, 1e6)
#: How far above the larger of the origin's value and the rounding floor a measure
#: may be: measured at most 6.2 (the icosphere's deviation at 1e6, where Open
#: CASCADE's own evaluation of the control points adds up to 5 spacings); before the
#: placement fixes 10 to 16 (that deviation), 57 to 315 (the bracket's exact volume).
FACTOR = 8.0


def part(name: str):
    """(vertices (n, 3), faces): the unit icosphere or the shipped bracket."""
    if name == "icosphere":
        m = trimesh.creation.icosphere(subdivisions=2)
        return np.asarray(m.vertices, dtype=float), np.asarray(m.faces)
    v, idx, off = read_mesh(SAMPLES / "bracket.obj")
    return v, [idx[off[k] : off[k + 1]].tolist() for k in range(len(off) - 1)]


def lattice_for(kind: str, mesh) -> Lattice:
    """twist: the default lattice twisted 30 degrees about z; random: a seeded one,
    twisted and moved at random; rotated: a box rotated by PyGeM's angles (a frame
    whose origin moves with the part), twisted about its own z and moved at random."""
    if kind == "twist":
        lat = identity_lattice(mesh.bounds, (2, 2, 2), (4, 4, 4))
        return apply_all(lat, [parse("twist", "z:30")])
    if kind == "random":
        return random_lattice(mesh, (2, 2, 2), (4, 5, 4), amplitude=0.03, seed=5, twist_deg=30)
    box_frame, bounds = frame.rotated_box((0.0, 10.0, 15.0), points=mesh.vertices[np.unique(mesh.indices)])
    lat = identity_lattice(bounds, (2, 2, 2), (4, 4, 5), frame=box_frame)
    return apply_all(lat, [parse("twist", "z:30"), parse("noise", "0.03:5")])


@dataclass
class Placed:
    """What one conversion measures; ``floor`` is the rounding floor spacing / diagonal."""

    faces: int
    bidegrees: dict
    deviation: float
    input_area: float
    volume: float
    exact_volume: float
    floor: float
    area_floor: float
    poles: list


def convert(mesh, lattice: Lattice, path: Path) -> Placed:
    c = ffd2step.convert(mesh, lattice)
    report = c.write_step(path)  # verified: raises if the read-back check fails
    st = c.statistics()
    return Placed(
        faces=st["faces"],
        bidegrees=st["bidegrees"],
        deviation=report.max_deviation / report.bbox_diagonal,
        input_area=report.input_area_rel_error,
        volume=report.volume,
        exact_volume=c.exact_area_volume()[1],
        floor=float(np.spacing(np.abs(mesh.vertices).max())) / mesh.diagonal,
        area_floor=float(np.spacing(np.abs(mesh.vertices).max())) * perimeter_over_area(mesh),
        poles=[np.array(p) for p in c.core.surfaces.poles],
    )


def perimeter_over_area(mesh) -> float:
    """The largest perimeter / area of the input polygons as read (about their mean)."""
    raw = mesh.raw
    v = raw.vertices - raw.vertices.mean(axis=0)
    p, q = v[raw.indices], v[np.roll(raw.indices, -1)]
    q[raw.offsets[1:] - 1] = v[raw.indices[raw.offsets[:-1]]]
    poly = np.repeat(np.arange(len(raw.offsets) - 1), np.diff(raw.offsets))
    twice = np.stack([np.bincount(poly, weights=c) for c in np.cross(p, q).T], axis=1)
    perimeter = np.bincount(poly, weights=np.linalg.norm(q - p, axis=1))
    return float((perimeter / (0.5 * np.linalg.norm(twice, axis=1))).max())


CASES = [("icosphere", "twist"), ("bracket", "twist"), ("icosphere", "random"), ("bracket", "rotated")]


@pytest.mark.parametrize("name, kind", CASES)
def test_a_part_far_from_the_origin_converts_like_at_the_origin(name, kind, tmp_path):
    vertices, faces = part(name)
    at = {}
    for t in (0.0, *OFFSETS):
        mesh = ffd2step.load(vertices + t * DIRECTION, faces)
        at[t] = convert(mesh, lattice_for(kind, mesh), tmp_path / f"{t:g}.step")
    home = at[0.0]
    for t in OFFSETS:
        got, floor = at[t], at[t].floor
        assert (got.faces, got.bidegrees) == (home.faces, home.bidegrees), t
        assert got.deviation <= FACTOR * max(home.deviation, floor), (t, got.deviation / floor)
        assert got.input_area <= FACTOR * max(home.input_area, got.area_floor), (t, got.input_area / got.area_floor)
        for what in ("volume", "exact_volume"):
            error = abs(getattr(got, what) - getattr(home, what)) / abs(getattr(home, what))
            assert error <= FACTOR * floor, (t, what, error / floor)


def shifted(lattice: Lattice, by: np.ndarray) -> Lattice:
    """The lattice moved by ``by`` (3,) (an axis-aligned one: its knots move too)."""
    if not lattice.frame.is_identity:
        moved = frame.Frame(origin=lattice.frame.origin - by, axes=lattice.frame.axes)
        return Lattice(lattice.degree, lattice.knots, lattice.control_points - by, frame=moved)
    knots = tuple(t - by[a] for a, t in enumerate(lattice.knots))
    return Lattice(lattice.degree, knots, lattice.control_points - by)


@pytest.mark.parametrize("name, kind", [("icosphere", "random"), ("bracket", "rotated")])
def test_only_the_final_coordinates_are_rounded(name, kind, tmp_path):
    """The part at 1e6 and the same numbers shifted exactly to the origin (x - T is
    exact there): the same faces; control points within a few spacings of their own
    coordinates (the cut points and the planes' points the core makes are rounded
    there, which moves a parallelogram by up to a spacing: measured at most 3, 211
    before the placement fixes); the exact volume to 1e-13 (measured: equal bit for
    bit, or 5e-16), and Open CASCADE's within the floor."""
    vertices, faces = part(name)
    by = 1e6 * DIRECTION
    far_vertices = vertices + by
    home_vertices = far_vertices - by
    assert np.array_equal(home_vertices + by, far_vertices)  # the shift is exact
    far_mesh = ffd2step.load(far_vertices, faces)
    far_lattice = lattice_for(kind, far_mesh)
    far = convert(far_mesh, far_lattice, tmp_path / "far.step")
    home = convert(ffd2step.load(home_vertices, faces), shifted(far_lattice, by), tmp_path / "home.step")
    assert (far.faces, far.bidegrees) == (home.faces, home.bidegrees)
    worst = max(float((np.abs(f - (h + by)) / np.spacing(np.abs(f))).max()) for f, h in zip(far.poles, home.poles))
    assert worst <= FACTOR, worst
    assert abs(far.exact_volume - home.exact_volume) <= 1e-13 * abs(home.exact_volume)
    assert abs(far.volume - home.volume) <= FACTOR * far.floor * abs(home.volume)


def test_a_lattice_over_part_of_a_far_part_is_not_refused_for_rounding():
    """A Bézier lattice over the middle of the icosphere, its control points PyGeM's
    way (``lo + (hi - lo) i / (n - 1)``, not the Greville abscissae the identity net
    is computed from: equal up to rounding), inner ones moved. At 1e6 the two differ
    by a spacing, 1.2e-10, which was more than the 1e-12 of the box diagonal a control
    point may be off its identity place: a tear was reported where there is none."""
    m = trimesh.creation.icosphere(subdivisions=2)
    counts = []
    for t in (0.0, *OFFSETS):
        by = t * DIRECTION
        mesh = ffd2step.load(np.asarray(m.vertices) + by, np.asarray(m.faces))
        lo, hi = by + np.array([-0.5, -0.5, -1.2]), by + np.array([0.5, 0.5, 1.2])  # crossed on u and v
        knots = tuple(clamped_uniform_knots(lo[a], hi[a], 4, 3) for a in range(3))
        cp = np.stack(np.meshgrid(*[lo[a] + (hi[a] - lo[a]) * np.arange(4) / 3 for a in range(3)], indexing="ij"), -1)
        cp[1:3, 1:3, 1:3] += [0.05, 0.0, 0.02]
        counts.append(ffd2step.convert(mesh, Lattice((3, 3, 3), knots, cp)).core.face_count)
    assert counts == counts[:1] * len(counts)


@pytest.mark.parametrize("seed", range(20))
def test_the_centre_is_a_grid_point_of_the_part(seed):
    """Within the part's extent of each of its points, 0 for points around the origin,
    and far away a point from which the subtraction is exact."""
    rng = np.random.default_rng(seed)
    size = 10.0 ** rng.uniform(-3, 3)
    points = rng.uniform(-1, 1, (50, 3)) * size * rng.uniform(0.1, 1, 3)
    extent = float(np.ptp(points, axis=0).max())
    assert np.array_equal(placement.centre(points), np.zeros(3))
    far = points + rng.uniform(-1, 1, 3) * 10.0 ** rng.uniform(3, 7) * size
    c = placement.centre(far)
    assert np.all(np.abs(far - c) <= 1.5 * extent + 1e-12 * np.abs(far))
    step = 2.0 ** np.ceil(np.log2(np.ptp(far, axis=0).max()))
    assert np.all(np.mod(c, step) == 0)
    assert np.array_equal((far - c) + c, far)
