"""How much memory a job needs, estimated before it allocates anything, against what
the machine has available: a job that cannot fit is refused at once
(:class:`.errors.SizeError`) instead of being killed by the system when memory runs out.

The estimate is the peak resident memory of a verified conversion (the read-back is
the peak): :data:`BASE_BYTES`, plus :data:`BYTES_PER_CONTROL_POINT` per control point
of the lattice, plus a constant per output face. The faces are counted before the core
runs: for the baselines one per triangle (``4^L`` per input triangle after L
subdivisions), for the exact method an upper bound of the pieces the knot planes cut
the triangles into (:func:`pieces_estimate`). The constants were measured with
``python scripts/memory_per_face.py`` (peak RSS of ``ffd2step convert MESH --points 6
8 6 --twist z:30``, verified, a process of its own per case, minus the unit cube's
peak) and with ``/usr/bin/time`` on ``ffd2step lattice`` and ``convert`` of the unit
cube with 50^3 to 200^3 control points (docs/design.md, "Sizes checked first").
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .errors import SizeError

#: Peak RSS of converting the unit cube (12 triangles): Python, numpy, trimesh and
#: Open CASCADE loaded, a STEP file written and read back: 450 MiB.
BASE_BYTES = 450 * 2**20
#: Peak RSS above :data:`BASE_BYTES` per estimated piece of the exact method. Per
#: output face it is 108.4 (cow), 107.4 (fandisk), 107.0 KiB (rocker-arm) in region
#: mode and 104.4 (fandisk) in box mode; per piece of :func:`pieces_estimate`, which
#: counts 1.2 to 1.8 times as many, 86, 59, 90 and 67 KiB: the largest is used.
BYTES_PER_PIECE = 90 * 2**10
#: The same per flat face of the baselines: 92.6 (fandisk), 93.2 (rocker-arm; vertex),
#: 93.1 (bracket, 5 levels), 94.0 KiB (cube, 6 levels; uniform).
BYTES_PER_FLAT_FACE = 95 * 2**10
#: Peak RSS per control point: writing a new lattice as JSON (``ffd2step lattice``:
#: 700 and 655 bytes at 100^3 and 200^3 control points, the JSON text most of it);
#: converting with it, the mesh in one knot box (the extended and identity nets and
#: the derivatives: 125 bytes at 100^3). The larger is used for both.
BYTES_PER_CONTROL_POINT = 700


def available_bytes() -> float:
    """Memory this process could still use: the kernel's MemAvailable (or free pages),
    lowered to what a cgroup limit leaves, plus what the process holds already (the
    estimates count the whole peak)."""
    available = _meminfo_available()
    limit = _cgroup_room()
    if limit is not None:
        available = min(available, limit)
    return available + _resident()


def _meminfo_available() -> float:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def _cgroup_room() -> float | None:
    """The room a cgroup's memory limit leaves (v2, then v1), None without a limit."""
    for limit, usage in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes"),
    ):
        try:
            text = Path(limit).read_text().strip()
            if text == "max" or int(text) >= 2**60:
                return None
            return float(int(text) - int(Path(usage).read_text()))
        except (OSError, ValueError):
            continue
    return None


def _resident() -> float:
    try:
        return float(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError, AttributeError):
        return 0.0


def check(what: str, needed: float, kind: str) -> None:
    """Raise :class:`SizeError` if ``needed`` bytes exceed :func:`available_bytes`."""
    available = available_bytes()
    if needed > available:
        raise SizeError(what, needed, available, kind)


def check_lattice(counts) -> None:
    """Before a lattice of ``counts`` (nu, nv, nw) control points is made."""
    n = int(np.prod([int(c) for c in counts], dtype=object))
    shape = " x ".join(str(int(c)) for c in counts)
    check(f"a lattice of {shape} = {n:,} control points", BASE_BYTES + n * BYTES_PER_CONTROL_POINT, "lattice")


def pieces_estimate(local_triangles: np.ndarray, normals: np.ndarray, breakpoints, region: bool) -> float:
    """An upper bound of the pieces the knot planes cut the triangles into, from the
    planes that cross each one's extent. In a triangle the planes of an axis are
    parallel chords, and c_a chords of axis a cut it into at most 1 + sum c_a +
    sum_{a<b} c_a c_b pieces (each chord adds one piece and one more per chord it
    crosses). In region mode with skew frames the planes of one of the two axes the
    frame reads off a single parameter do not cut (docs/design.md, "Region mode"), so
    at most (1 + c_l)(1 + max(c_i, c_j)), l the axis of the largest normal component.

    local_triangles : (t, 3, 3) float in the lattice's local coordinates;
    normals : (t, 3) float; breakpoints : three (m,) float, sorted
    """
    lo, hi = local_triangles.min(axis=1), local_triangles.max(axis=1)
    counts = [
        np.searchsorted(b, hi[:, a], "left") - np.searchsorted(b, lo[:, a], "right") for a, b in enumerate(breakpoints)
    ]
    c = np.maximum(np.stack(counts, axis=1), 0).astype(float)
    if not region:
        pairs = c[:, 0] * c[:, 1] + c[:, 1] * c[:, 2] + c[:, 0] * c[:, 2]
        return float(np.sum(1.0 + c.sum(axis=1) + pairs))
    oblique = np.argmax(np.abs(normals), axis=1)
    rows = np.arange(len(c))
    other = np.maximum(c[rows, (oblique + 1) % 3], c[rows, (oblique + 2) % 3])
    return float(np.sum((1.0 + c[rows, oblique]) * (1.0 + other)))


def check_conversion(mesh, lattice, *, method: str, levels: int, region: bool) -> float:
    """Before the core runs: refuse a conversion whose estimate exceeds the memory
    available. Returns the faces it counts (the baselines' faces; for the exact
    method the upper bound of :func:`pieces_estimate`)."""
    triangles = mesh.triangles()
    lattice_part = int(np.prod(lattice.counts)) * BYTES_PER_CONTROL_POINT
    if method != "exact":
        faces = len(triangles) * 4.0**levels
        needed = BASE_BYTES + lattice_part + faces * BYTES_PER_FLAT_FACE
        if levels:
            t = len(triangles)
            what = f"{levels} subdivisions of {t} triangles ({t} x 4^{levels} = {t * 4**levels:,} faces)"
            check(what, needed, "subdivision")
        else:
            check(f"{len(triangles)} flat faces", needed, "faces")
        return faces
    local = lattice.frame.to_local(mesh.vertices)[triangles]
    normals = np.cross(local[:, 1] - local[:, 0], local[:, 2] - local[:, 0])
    faces = pieces_estimate(local, normals, [lattice.breakpoints(a) for a in range(3)], region)
    shape = " x ".join(map(str, lattice.counts))
    what = f"{len(triangles)} triangles cut by the knot planes of {shape} control points (up to {faces:,.0f} faces)"
    check(what, BASE_BYTES + lattice_part + faces * BYTES_PER_PIECE, "faces")
    return faces
