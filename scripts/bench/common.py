"""What several sections' ``run`` share: meshes by name, connected subsets, one
verified conversion measured, FreeCAD's view of a file, progress lines."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from freecad_runner import FreeCADError, freecad_read, freecadcmd

import ffd2step
from ffd2step.geometry import polygons
from ffd2step.geometry.lattice import Lattice
from ffd2step.mesh.clean import clean, edge_pairs
from ffd2step.mesh.polygon_mesh import PolygonMesh

from .schema import STAGES, ConvertRow, StageTimes
from .timing import median_of_runs, stopwatch

ROOT = Path(__file__).resolve().parents[2]
MESHES = ROOT.parent / "shared" / "meshes"


def mesh_path(name: str) -> Path:
    """``samples/NAME`` in this checkout, any other name ``../shared/meshes/NAME.obj``."""
    return ROOT / name if name.startswith("samples/") else MESHES / f"{name}.obj"


def load(name: str) -> PolygonMesh | None:
    """The mesh of that name, None where its file is absent."""
    path = mesh_path(name)
    return ffd2step.load(path) if path.exists() else None


def loaded(names) -> Iterator[tuple[str, PolygonMesh]]:
    """(name, mesh) for each named mesh whose file exists, in order; absent ones are skipped."""
    for name in names:
        mesh = load(name)
        if mesh is not None:
            yield name, mesh


def present(name: str) -> str:
    """Nothing where the mesh's file exists, else a note for case listings."""
    return "" if mesh_path(name).exists() else f"  (absent: {mesh_path(name)}, skipped)"


def runs(n: int) -> str:
    """ "1 run", "3 runs": for case listings."""
    return f"{n} run{'s' if n != 1 else ''}"


def progress(text: str) -> None:
    """One line of progress on stderr."""
    print(text, file=sys.stderr)


def subset(mesh: PolygonMesh, count: int) -> PolygonMesh:
    """A connected open patch of ``count`` polygons of a mesh, for size scaling on one
    geometry: rings of edge neighbours grown from polygon 0 (the first ``count`` in
    file order would be hundreds of scattered pieces, each its own shell and STEP product)."""
    pairs = edge_pairs(len(mesh.vertices), mesh.indices, mesh.offsets)[0]
    pairs = np.concatenate([pairs, pairs[:, ::-1]])
    taken = np.zeros(mesh.polygon_count, dtype=bool)
    taken[0] = True
    rings = [np.array([0])]
    while taken.sum() < count:
        ring = np.unique(pairs[taken[pairs[:, 0]] & ~taken[pairs[:, 1]], 1])
        if not len(ring):
            raise ValueError(f"the component of polygon 0 has fewer than {count} polygons")
        taken[ring] = True
        rings.append(ring)
    keep = np.zeros(mesh.polygon_count, dtype=bool)
    keep[np.concatenate(rings)[:count]] = True
    indices, offsets = polygons.select(mesh.indices, mesh.offsets, keep)
    return clean(mesh.vertices, indices, offsets, where="subset")


def convert_case(
    mesh: PolygonMesh, lat: Lattice, path: Path, *, check_samples: int, deviation_samples: int, repeat: int = 1, **kw
) -> tuple[ConvertRow, ffd2step.Conversion]:
    """One verified conversion (convert + write_step, timed by the one procedure):
    counts, STEP bytes, ms per face by stage, and the deviation from the exact
    deformation by the one sampling procedure (:meth:`Conversion.deviation`: the
    method's image of sampled mesh points against the lattice evaluated there directly)."""

    def run(_: int):
        def convert():
            c = ffd2step.convert(mesh, lat, **kw)
            return c, c.write_step(path, samples=check_samples)

        total, (c, rep) = stopwatch(convert)
        assert rep.passed, rep.failures
        return {"total": total, **{k: c.timings[k] for k in STAGES}}, c

    m = median_of_runs(run, repeat)
    c = m.last
    st = c.statistics()
    faces = st["faces"]
    row = ConvertRow(
        faces=faces,
        sub_polygons=st["sub_polygons"],
        patches=st["patches"],
        control_points=st["control_points"],
        edges=st["edges"],
        step_bytes=path.stat().st_size,
        ms_per_face=StageTimes(**{k: m[k] / faces * 1e3 for k in (*STAGES, "total")}),
        total_s=m["total"],
        deviation_rel=c.deviation(deviation_samples) / mesh.diagonal,
    )
    return row, c


def freecad_probe(path: Path, check: bool = False, one_cpu: bool = False) -> dict | None:
    """Open a STEP file in ``freecadcmd`` as a FreeCAD user would (scripts/freecad_runner.py):
    None where FreeCAD is absent, ``{"error": ...}`` where it printed no result."""
    if freecadcmd() is None:
        return None
    try:
        return freecad_read(path, check=check, one_cpu=one_cpu)
    except FreeCADError as exc:
        return {"error": str(exc)}
