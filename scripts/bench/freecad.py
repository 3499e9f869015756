"""FreeCAD reading the files: what opening our files costs a FreeCAD user (``Part.read``
in ``freecadcmd``, FreeCAD's own Open CASCADE); nothing where FreeCAD is absent."""

from __future__ import annotations

import tempfile
from pathlib import Path

import ffd2step

from .cases import FreeCADCases
from .common import freecad_probe, loaded, present, progress, runs
from .markdown import lines, section, table
from .schema import FreeCADRow
from .timing import median_of_runs


def plan(cases: FreeCADCases, repeat: int) -> list[str]:
    return [f"{name}: {cases.lattice}, Part.read, {runs(cases.repeat)}{present(name)}" for name in cases.meshes]


def run(cases: FreeCADCases, repeat: int) -> list[FreeCADRow]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, mesh in loaded(cases.meshes):
            path = Path(tmp) / f"{Path(name).name}.step"
            ffd2step.convert(mesh, cases.lattice.build(mesh)).write_step(path)

            def one(_: int, name=name, path=path):
                got = freecad_probe(path)
                if got is not None and "error" in got:
                    raise RuntimeError(f"FreeCAD on {name}: {got['error']}")
                return ({} if got is None else {"read_s": got["read_s"]}), got

            m = median_of_runs(one, cases.repeat)
            if m.last is None:  # FreeCAD is absent
                return []
            got = m.last
            rows.append(
                FreeCADRow(
                    mesh=name,
                    faces=got["faces"],
                    read_s=m["read_s"],
                    ms_per_face=m["read_s"] / got["faces"] * 1e3,
                    valid=got["valid"],
                    solids=got["solids"],
                )
            )
            progress(f"freecad {name}: {rows[-1].ms_per_face:.2f} ms/face")
    return rows


def render(rows: list[FreeCADRow]) -> str:
    out = section(
        "FreeCAD 0.20 reading the files",
        "`Part.read` in `freecadcmd` (FreeCAD's own OCCT 7.6.3), same lattice as above (`check(True)` not timed).",
    )
    out += table(
        "mesh|faces>|Part.read s>|ms/face>|solids>|isValid",
        [[r.mesh, r.faces, f"{r.read_s:.1f}", f"{r.ms_per_face:.2f}", r.solids, r.valid] for r in rows],
    )
    return lines(out)
