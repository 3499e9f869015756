"""Area and volume of default ``convert`` files as their users measure them: Open
CASCADE's default integration of the file read back (what CadQuery's ``Volume()`` and
build123d's ``volume`` use), FreeCAD 0.20's ``Area`` and ``Volume`` (its own OCCT
7.6.3), against the exact values integrated from the lattice directly. Nothing is
timed here."""

from __future__ import annotations

import tempfile
from pathlib import Path

import ffd2step

from .cases import FULL, MeasureCases, x
from .common import freecad_probe, loaded, present, progress
from .markdown import lines, section, table
from .schema import MeasureRow


def plan(cases: MeasureCases, repeat: int) -> list[str]:
    return [
        f"{name}: {lat}, {cases.patches} mode, exact / OCCT / FreeCAD, untimed{present(name)}"
        for name in cases.meshes
        for lat in cases.lattices()
    ]


def run(cases: MeasureCases, repeat: int) -> list[MeasureRow]:
    from ffd2step.occ_impl import area_volume, read_step

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, mesh in loaded(cases.meshes):
            for spec in cases.lattices():
                path = Path(tmp) / f"{Path(name).stem}.step"
                c = ffd2step.convert(mesh, spec.build(mesh), patches=cases.patches)
                c.write_step(path, allow_folded=True)
                occ = area_volume(read_step(path))
                exact = c.exact_area_volume()
                fc = freecad_probe(path) or {}
                freecad = [fc.get("area"), fc.get("volume")]
                errs = [abs(g - e) / abs(e) for g, e in zip((*occ, *freecad), exact * 2) if g]
                rows.append(
                    MeasureRow(
                        mesh=name,
                        deformation=spec.deformation.label,
                        faces=c.core.face_count,
                        folded=c.folded,
                        exact=list(exact),
                        occt=list(occ),
                        freecad=freecad,
                        worst_rel=max(errs),
                    )
                )
                progress(f"measures {name} {spec.deformation.label}: worst {rows[-1].worst_rel:.1e}")
    return rows


def rel(got: float | None, want: float) -> str:
    """A relative error's cell; "-" where the consumer gave nothing."""
    return "-" if got is None else f"{abs(got - want) / abs(want):.1e}"


def render(rows: list[MeasureRow]) -> str:
    cases = FULL.measures
    out = section(
        "Area and volume as consumers measure them",
        f"Default `convert` files ({cases.patches} mode) under strong deformations of a degree {x(cases.degree)}, "
        f"{x(cases.counts)} lattice. OCCT: its default `BRepGProp` integration of the file read back (CadQuery's "
        "`Volume()`, build123d's `volume`); FreeCAD: `Shape.Area` and `Shape.Volume` in FreeCAD 0.20 (OCCT 7.6.3); "
        "exact: integrated from the lattice directly (`Conversion.exact_area_volume`). Relative errors.",
    )
    cells = []
    for r in rows:
        (ea, ev), (oa, ov), (fa, fv) = r.exact, r.occt, r.freecad
        cells.append(
            [Path(r.mesh).stem, r.deformation, r.faces, f"{ev:.9g}", rel(ov, ev), rel(fv, ev), f"{ea:.9g}",
             rel(oa, ea), rel(fa, ea)]
        )  # fmt: skip
    out += table("mesh|deformation|faces>|exact volume>|OCCT>|FreeCAD>|exact area>|OCCT>|FreeCAD>", cells)
    worst = max(r.worst_rel for r in rows)
    out += ["", f"Worst relative error over every row and consumer: **{worst:.1e}** (goal: 1e-9)."]
    return lines(out)
