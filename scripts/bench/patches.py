"""Patch modes: the region mode (one B-spline face per planar region and slab, the
default) against the paper's per-box mode, side by side on the same lattice."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from .cases import FULL, PatchCases, x
from .common import convert_case, freecad_probe, load, present, progress, runs
from .markdown import lines, section, table
from .schema import PatchModeRow, PatchRow
from .timing import median_of_runs

#: The two modes, as ``convert(patches=...)`` names them and as the row's fields.
MODES = ("region", "box")


def plan(cases: PatchCases, repeat: int) -> list[str]:
    return [
        f"{name}: {cases.lattice.with_size(counts=counts)}, modes {' and '.join(MODES)}, {runs(cases.repeat)} each"
        f"{', FreeCAD read' if cases.freecad else ''}{present(name)}"
        for name, counts in cases.cases
    ]


def freecad_read_s(path: Path, repeat: int) -> float | None:
    """The median of FreeCAD's ``Part.read`` time; None where it is absent or printed no result."""

    def run(_: int):
        got = freecad_probe(path) or {}
        return {"read_s": got.get("read_s", np.nan)}, "read_s" in got

    m = median_of_runs(run, repeat)
    return m["read_s"] if m.last else None


def run(cases: PatchCases, repeat: int) -> list[PatchRow]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, counts in cases.cases:
            mesh = load(name)
            if mesh is None:
                continue
            lat = cases.lattice.with_size(counts=counts).build(mesh)
            modes = {}
            for mode in MODES:
                path = Path(tmp) / f"{mode}.step"
                r, c = convert_case(
                    mesh, lat, path, check_samples=cases.check_samples, deviation_samples=cases.deviation_samples,
                    repeat=cases.repeat, patches=mode,
                )  # fmt: skip
                modes[mode] = PatchModeRow(
                    **vars(r),
                    planar_regions=int(len(np.unique(c.core.faces.groups.region))),
                    freecad_read_s=freecad_read_s(path, cases.repeat) if cases.freecad else None,
                )
            row = PatchRow(
                mesh=name,
                points=list(counts),
                triangles=mesh.polygon_count,
                **modes,
                face_ratio=modes["box"].faces / modes["region"].faces,
                bytes_ratio=modes["box"].step_bytes / modes["region"].step_bytes,
            )
            rows.append(row)
            progress(f"patches {name} {counts}: faces x{row.face_ratio:.2f}, bytes x{row.bytes_ratio:.2f}")
    return rows


def render(rows: list[PatchRow]) -> str:
    lat = FULL.patches.lattice
    out = section(
        "Patch modes: one face per planar region against one patch per knot box",
        f"The same lattice (degree {x(lat.degree)}, {lat.deformation.label}) through `--patches region` (default) "
        "and `--patches box` (the paper's). `regions` is the number of planar regions of the mesh: no mode "
        "that keeps a face planar-region-wise can have fewer faces. Times in ms per output face; FreeCAD is "
        "`Part.read` in `freecadcmd`.",
    )
    cells = []
    for r in rows:
        for mode in MODES:
            m = getattr(r, mode)
            fc = m.freecad_read_s
            cells.append(
                [r.mesh, x(r.points), m.planar_regions, mode, m.faces, m.control_points, f"{m.step_bytes / 1e6:.2f}",
                 *m.ms_per_face.cells(), f"{m.total_s:.1f}", "-" if fc is None else f"{fc:.1f}",
                 f"{m.deviation_rel:.1e}"]
            )  # fmt: skip
    out += table(
        "mesh|points|regions>|mode|faces>|control points>|STEP MB>|core>|brep>|write>|reload>|checks>"
        "|total ms>|total s>|FreeCAD read s>|max dev / diag>",
        cells,
    )
    out += [""] + table(
        "mesh|points|faces box / region>|STEP bytes box / region>",
        [[r.mesh, x(r.points), f"{r.face_ratio:.2f}", f"{r.bytes_ratio:.2f}"] for r in rows],
    )
    return lines(out)
