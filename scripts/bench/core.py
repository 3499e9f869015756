"""Core throughput: cutting + grouping + interpolation in the paper's per-box mode, in
sub-polygons per second (the paper's implementation: about 2,100 per second, Table 2,
Fig. 13 row, 2002), and the region mode's core on the same lattice beside it."""

from __future__ import annotations

from ffd2step.core import pipeline
from ffd2step.core.result import CoreResult
from ffd2step.geometry.lattice import Lattice
from ffd2step.mesh.polygon_mesh import PolygonMesh

from .cases import CoreCases
from .common import loaded, present, progress, runs
from .markdown import lines, section, table
from .schema import CoreRow
from .timing import Medians, median_of_runs, stopwatch

#: The core's own stage timings, as measured with its wall time.
CORE_STAGES = ("cutting", "grouping", "interpolation")


def plan(cases: CoreCases, repeat: int) -> list[str]:
    n = runs(cases.repeat or repeat)
    return [f"{name}: per-box and region core, {cases.lattice}, {n} each{present(name)}" for name in cases.meshes]


def core_times(mesh: PolygonMesh, lat: Lattice, mode: str, repeat: int) -> Medians[CoreResult]:
    """The medians of the core's wall time ("core") and stage times in one patch mode."""

    def run(_: int):
        wall, r = stopwatch(lambda: pipeline.run(mesh, lat, patches=mode))
        return {"core": wall, **{k: r.timings[k] for k in CORE_STAGES}}, r

    return median_of_runs(run, repeat)


def run(cases: CoreCases, repeat: int) -> list[CoreRow]:
    rows = []
    for name, mesh in loaded(cases.meshes):
        lat = cases.lattice.build(mesh)
        box = core_times(mesh, lat, "box", cases.repeat or repeat)
        region = core_times(mesh, lat, "region", cases.repeat or repeat)
        r = box.last
        rows.append(
            CoreRow(
                mesh=name,
                polygons=mesh.polygon_count,
                sub_polygons=r.cut.count,
                patches=r.surfaces.count,
                core_s=box["core"],
                cutting_s=box["cutting"],
                grouping_s=box["grouping"],
                interpolation_s=box["interpolation"],
                sub_polygons_per_s=r.cut.count / box["core"],
                region_core_s=region["core"],
                region_faces=region.last.face_count,
            )
        )
        progress(f"core {name}: {rows[-1].sub_polygons_per_s:.0f} sub-polygons/s")
    return rows


TITLE = "Core throughput"
INTRO = (
    "Cutting + grouping + interpolation in the paper's per-box mode, in sub-polygons per second (goal: "
    "100,000; the paper: ~2,100 in 2002); the region mode's core on the same lattice next to it."
)


def render(rows: list[CoreRow]) -> str:
    out = section(TITLE, INTRO)
    out += table(
        "mesh|polygons>|sub-polygons>|patches>|cutting s>|grouping s>|interpolation s>|core s>|sub-polygons/s>"
        "|region core s>|region faces>",
        [
            [r.mesh, r.polygons, r.sub_polygons, r.patches, f"{r.cutting_s:.3f}", f"{r.grouping_s:.3f}",
             f"{r.interpolation_s:.3f}", f"{r.core_s:.3f}", f"{r.sub_polygons_per_s:,.0f}",
             f"{r.region_core_s:.3f}", "-" if r.region_faces is None else r.region_faces]
            for r in rows
        ],
    )  # fmt: skip
    return lines(out)
