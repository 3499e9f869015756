"""Conversion cost per face: time per face of each stage, and Open CASCADE's own write +
read of the very same shape (:func:`bench.occt.plain_round_trip`), measured beside it
in the same process; the bunny rows are connected patches of it, for size scaling."""

from __future__ import annotations

import tempfile
from pathlib import Path

import ffd2step
from ffd2step.geometry.lattice import Lattice
from ffd2step.mesh.polygon_mesh import PolygonMesh

from .cases import FULL, ConversionCases
from .common import load, present, progress, runs, subset
from .markdown import lines, section, table
from .occt import plain_round_trip
from .schema import STAGES, ConversionRow, StageTimes
from .timing import Medians, median_of_runs, stopwatch


def meshes(cases: ConversionCases) -> list[tuple[str, PolygonMesh]]:
    """(label, mesh) of every case whose mesh is present: the whole meshes, then the subsets."""
    out = [(name, load(name)) for name in cases.meshes]
    whole = load(cases.subsets_of)
    if whole is not None:
        for n in cases.subset_sizes:
            n = whole.polygon_count if n is None else n
            out.append((f"{cases.subset_label}[:{n}]", subset(whole, n) if n < whole.polygon_count else whole))
    return [(label, m) for label, m in out if m is not None]


def plan(cases: ConversionCases, repeat: int) -> list[str]:
    sizes = ", ".join("all" if n is None else str(n) for n in cases.subset_sizes)
    return [f"{name}: {cases.lattice}, {runs(cases.repeat)}{present(name)}" for name in cases.meshes] + [
        f"{cases.subset_label}[:N] for N in {sizes}: connected patches of {cases.subsets_of}, {cases.lattice}, "
        f"{runs(cases.repeat)} (once above {cases.once_above} polygons){present(cases.subsets_of)}"
    ]


def measure(mesh: PolygonMesh, lat: Lattice, cases: ConversionCases, tmp: Path) -> Medians:
    """The medians of a verified conversion's stages and total, OCCT's write + read of
    its shape, and their ratio per run; our conversion and OCCT's alternate going first."""
    out, plain = tmp / "out.step", tmp / "plain.step"

    def run(i: int):
        if i % 2:
            occ = plain_round_trip(ffd2step.convert(mesh, lat).shape, plain)

        def convert():
            c = ffd2step.convert(mesh, lat)
            return c, c.write_step(out, samples=cases.check_samples)

        total, (c, rep) = stopwatch(convert)
        assert rep.passed, rep.failures
        if not i % 2:
            occ = plain_round_trip(c.shape, plain)
        occ_s = sum(occ)
        measures = {"total": total, **{k: c.timings[k] for k in STAGES}, "occ": occ_s, "ratio": total / occ_s}
        return measures, (c, rep, out.stat().st_size)

    return median_of_runs(run, cases.repeat if mesh.polygon_count <= cases.once_above else 1)


def run(cases: ConversionCases, repeat: int) -> list[ConversionRow]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, mesh in meshes(cases):
            m = measure(mesh, cases.lattice.build(mesh), cases, Path(tmp))
            c, rep, size = m.last
            faces = c.core.face_count
            rows.append(
                ConversionRow(
                    mesh=label,
                    triangles=mesh.polygon_count,
                    faces=faces,
                    ms_per_face=StageTimes(**{k: m[k] / faces * 1e3 for k in (*STAGES, "total")}),
                    occ_write_read_ms_per_face=m["occ"] / faces * 1e3,
                    ratio_total_to_occ=m["ratio"],
                    step_bytes=size,
                    max_deviation_rel=rep.max_deviation / rep.bbox_diagonal,
                )
            )
            r = rows[-1]
            progress(f"convert {label}: {r.ms_per_face.total:.2f} ms/face, x{r.ratio_total_to_occ:.2f} of OCCT")
    return rows


def render(rows: list[ConversionRow]) -> str:
    out = section(
        "Conversion cost per face",
        "Milliseconds per output face by stage; `OCCT w+r` is Open CASCADE's own STEP write + read of the same "
        "shape in the same run (each until its writer or reader is released, as in the conversion; its file keeps "
        "12 or 13 digits, ffd2step's 17); `ratio` is "
        "the whole conversion (reload and checks included) over that, the median of the runs' ratios. The "
        f"{FULL.conversion.subset_label} rows are connected patches grown from its first triangle.",
    )
    out += table(
        "mesh|triangles>|faces>|core>|brep>|STEP write>|reload>|checks>|total>|OCCT w+r>|ratio>|STEP MB>"
        "|max dev / diag>",
        [
            [r.mesh, r.triangles, r.faces, *r.ms_per_face.cells(), f"{r.occ_write_read_ms_per_face:.3f}",
             f"{r.ratio_total_to_occ:.2f}", f"{r.step_bytes / 1e6:.1f}", f"{r.max_deviation_rel:.1e}"]
            for r in rows
        ],
    )  # fmt: skip
    out += scaling(rows, FULL.conversion)
    return lines(out)


def scaling(rows: list[ConversionRow], cases: ConversionCases) -> list[str]:
    """The sentence on time per face over the subsets' sizes (goal: within 1.5x)."""
    by_mesh = {r.mesh: r for r in rows}  # a label measured twice: its last row
    subsets = sorted(
        (r for k, r in by_mesh.items() if k.startswith(f"{cases.subset_label}[:")), key=lambda r: r.triangles
    )
    if len(subsets) < 2:
        return []
    per_face = [r.ms_per_face.total for r in subsets]
    return [
        "",
        f"Time per face on {cases.subsets_of} from {subsets[0].triangles:,} to {subsets[-1].triangles:,} "
        f"triangles: the largest over the smallest **{max(per_face) / min(per_face):.2f}x** (goal: within 1.5x).",
    ]
