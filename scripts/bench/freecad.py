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

#: From this many faces FreeCAD's check(True) runs pinned to one core: on all cores it
#: holds about 1.1 MB per face (rocker-arm's 20,101 faces: 22 GB), pinned 0.6.
ONE_CPU_FACES = 15_000


def plan(cases: FreeCADCases, repeat: int) -> list[str]:
    return [
        f"{name}: {cases.lattice}, Part.read, {runs(cases.repeat)}, then check(True){present(name)}"
        for name in cases.meshes
    ]


def run(cases: FreeCADCases, repeat: int) -> list[FreeCADRow]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, mesh in loaded(cases.meshes):
            path = Path(tmp) / f"{Path(name).name}.step"
            c = ffd2step.convert(mesh, cases.lattice.build(mesh))
            ours, crossings = c.write_step(path), c.input_self_intersections
            del mesh, c  # FreeCAD's check wants the memory

            def one(_: int, name=name, path=path):
                got = freecad_probe(path)
                if got is not None and "error" in got:
                    raise RuntimeError(f"FreeCAD on {name}: {got['error']}")
                return ({} if got is None else {"read_s": got["read_s"]}), got

            m = median_of_runs(one, cases.repeat)
            if m.last is None:  # FreeCAD is absent
                return []
            got = m.last
            checked = freecad_probe(path, check=True, one_cpu=got["faces"] >= ONE_CPU_FACES)
            if "error" in checked:
                raise RuntimeError(f"FreeCAD's check(True) on {name}: {checked['error']}")
            rows.append(
                FreeCADRow(
                    mesh=name,
                    faces=got["faces"],
                    read_s=m["read_s"],
                    ms_per_face=m["read_s"] / got["faces"] * 1e3,
                    valid=got["valid"],
                    solids=got["solids"],
                    check=checked["check"],
                    check_s=checked.get("check_s"),
                    input_crossings=crossings,
                    volume_rel=abs(checked["volume"] - ours.volume) / abs(ours.volume),
                )
            )
            progress(f"freecad {name}: {rows[-1].ms_per_face:.2f} ms/face, check(True) {rows[-1].check}")
    return rows


def _short(check: str | None) -> str:
    """check(True)'s outcome for a table cell: "ok", or the start of FreeCAD's message."""
    if check is None:
        return "-"
    text = " ".join(check.split()).replace("|", "/")
    return text if len(text) <= 80 else text[:77] + "..."


def render(rows: list[FreeCADRow]) -> str:
    out = section(
        "FreeCAD 0.20 reading the files",
        "`Part.read` in `freecadcmd` (FreeCAD's own OCCT 7.6.3), same lattice as above; then, in a FreeCAD of "
        "its own, `check(True)` (a full BOPAlgo analysis, self-intersections included; from "
        f"{ONE_CPU_FACES:,} faces pinned to one core, for its memory) and FreeCAD's volume against ffd2step's "
        "read-back check; input crossings: pairs of the input mesh's triangles that cross (BOPAlgo then finds the "
        "result's SelfIntersect, as in the undeformed mesh). The test suite runs the check on fandisk and cow; "
        "the larger meshes are checked here.",
    )
    out += table(
        "mesh|faces>|Part.read s>|ms/face>|solids>|isValid|check(True)|check s>|input crossings>|volume rel>",
        [
            [
                r.mesh,
                r.faces,
                f"{r.read_s:.1f}",
                f"{r.ms_per_face:.2f}",
                r.solids,
                r.valid,
                _short(r.check),
                "-" if r.check_s is None else f"{r.check_s:.0f}",
                "-" if r.input_crossings is None else r.input_crossings,
                "-" if r.volume_rel is None else f"{r.volume_rel:.1e}",
            ]
            for r in rows
        ],
    )
    return lines(out)
