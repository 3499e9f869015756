"""The exact method against vertex-only FFD and uniform subdivision, on the paper's
Table 2 lattices; deviations by one procedure for every method. Also the README's
summary table, which is drawn from these rows.

The uniform baseline is converted at level 1 where the mesh is small (its STEP bytes
per face measured; elsewhere those of the vertex method, the same kind of face); its
deviation at every level comes from the same sampling without a B-rep, and the size it
needs to match the exact method is extrapolated at its measured rate of error decrease
per level, with faces x4 per level."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from ffd2step.checks import sampling
from ffd2step.core import pipeline
from ffd2step.geometry.lattice import Lattice
from ffd2step.mesh.polygon_mesh import PolygonMesh

from .cases import FULL, README_MESHES, SUMMARY_CONFIG, LatticeCase, MethodCases, x
from .common import convert_case, loaded, present, progress, runs
from .markdown import lines, section, table
from .schema import ConvertRow, MethodRow, UniformRow

#: The read-back check's tolerance, relative to the diagonal: the second target of the
#: uniform extrapolation (the JSON keys ``..._1e-7`` name it).
READBACK_TOLERANCE = 1e-7
#: The degree at which skew frames are compared with the paper's on curved meshes.
SKEW_DEGREE = [2, 2, 2]
METHODS = ("exact", "vertex", "uniform")


def general_plane_share(mesh: PolygonMesh) -> float:
    """The share of a mesh's planar regions whose normal has no zero component: the
    planes where skew frames can lower the degree (axis-parallel ones are Table 1's
    special rows, the same in both frames). A mesh is "curved" when most are general."""
    from ffd2step.core import regions as regions_mod
    from ffd2step.core.surface_frames import clean_normals

    regions = regions_mod.coplanar_regions(mesh.vertices, mesh.indices, mesh.offsets, mesh.component, mesh.diagonal)
    return float(np.mean(np.all(clean_normals(regions.normal) != 0, axis=1)))


def plan(cases: MethodCases, repeat: int) -> list[str]:
    return [
        f"{name}: {lat}, methods {', '.join(METHODS)} (uniform STEP up to {cases.uniform_step_max} polygons), {runs(cases.repeat)} each"
        f"{present(name)}"
        for name in cases.meshes
        for lat in cases.lattices()
    ]


def uniform(
    mesh: PolygonMesh, lat: Lattice, exact: ConvertRow, vertex: ConvertRow, cases: MethodCases, path: Path
) -> UniformRow:
    """The uniform baseline: converted at level 1 (small meshes), its deviation at each
    level, and the levels and bytes it would need, extrapolated."""
    from ffd2step.core.baselines import vertex_deform

    kw = {"check_samples": cases.check_samples, "deviation_samples": cases.deviation_samples, "repeat": cases.repeat}
    if mesh.polygon_count <= cases.uniform_step_max:
        converted = vars(convert_case(mesh, lat, path, method="uniform", levels=1, **kw)[0])
        per_face = converted["step_bytes"] / converted["faces"]
    else:  # the same faces as vertex FFD's, four times as many: its bytes per face
        converted = {"faces": 4 * vertex.faces, "step_bytes": None}
        per_face = vertex.step_bytes / vertex.faces
    levels = cases.levels
    dev = {}
    for lv in levels:
        r = vertex_deform(mesh, lat, lv)
        smp = sampling.sample_mesh(r, cases.deviation_samples, seed=0)
        dev[lv] = float(sampling.patch_deviation(r, smp).max()) / mesh.diagonal
    rate = (dev[levels[0]] / dev[levels[-1]]) ** (1 / (levels[-1] - levels[0]))

    def level_for(target: float) -> float:
        return levels[-1] + max(0.0, np.log(dev[levels[-1]] / target) / np.log(rate))

    need = level_for(max(exact.deviation_rel, 1e-16))
    need_tol = level_for(READBACK_TOLERANCE)
    faces = converted["faces"]
    return UniformRow(
        **{**converted, "deviation_rel": dev[1]},  # at the level it is converted at
        deviation_by_level={str(k): v for k, v in dev.items()},
        rate_per_level=rate,
        levels_to_match_exact=need,
        bytes_to_match_exact=per_face * faces / 4 * 4.0**need,
        levels_to_1e7=need_tol,
        bytes_to_1e7=per_face * faces / 4 * 4.0**need_tol,
    )


def measure(mesh: PolygonMesh, name: str, spec: LatticeCase, cases: MethodCases, tmp: Path) -> MethodRow:
    """One mesh on one lattice, every method."""
    lat = spec.build(mesh)
    kw = {"check_samples": cases.check_samples, "deviation_samples": cases.deviation_samples, "repeat": cases.repeat}
    exact, _ = convert_case(mesh, lat, tmp / "e.step", **kw)
    box_skew = pipeline.run(mesh, lat, "skew", "box")
    box_paper = pipeline.run(mesh, lat, "paper", "box")
    vertex, _ = convert_case(mesh, lat, tmp / "v.step", method="vertex", **kw)
    uni = uniform(mesh, lat, exact, vertex, cases, tmp / "u.step")
    return MethodRow(
        mesh=name,
        degree=list(spec.degree),
        points=list(spec.counts),
        triangles=mesh.polygon_count,
        general_plane_share=general_plane_share(mesh),
        exact=exact,
        box_sub_polygons=box_skew.cut.count,
        box_patches=box_skew.surfaces.count,
        cp_skew=box_skew.surfaces.control_point_count(),
        cp_paper=box_paper.surfaces.control_point_count(),
        vertex=vertex,
        uniform=uni,
        uniform_size_ratio=uni.bytes_to_match_exact / exact.step_bytes,
        uniform_size_ratio_1e7=uni.bytes_to_1e7 / exact.step_bytes,
    )


def run(cases: MethodCases, repeat: int) -> list[MethodRow]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, mesh in loaded(cases.meshes):
            for spec in cases.lattices():
                r = measure(mesh, name, spec, cases, Path(tmp))
                rows.append(r)
                progress(
                    f"methods {name} {spec.degree} {spec.counts}: exact dev {r.exact.deviation_rel:.1e}, "
                    f"vertex {r.vertex.deviation_rel:.1e}, cp skew/paper {r.cp_skew / r.cp_paper:.2f}"
                )
    return rows


def render(rows: list[MethodRow]) -> str:
    cases = FULL.methods
    out = section(
        "Exact against the baselines, on the paper's Table 2 lattices",
        f"Each lattice is the identity over the mesh's box, {cases.deformation.describe()}. "
        "`sub-polygons` and `patches` are the paper's (per knot box); `faces` is the default region "
        "mode's output. Control points per knot box with skew and with the paper's frames. Deviation: the "
        f"largest distance, over {cases.deviation_samples} points sampled on the mesh, between a method's image "
        "of the point and the lattice evaluated there directly, relative to the diagonal (one procedure for all). "
        f"Uniform: converted and verified at level 1 up to {cases.uniform_step_max} polygons (`-` above: its bytes "
        "per face are then the vertex method's, the same kind of face); `L*` is the level its measured error rate "
        "needs to match the exact method's deviation and `STEP at L*` the size that would take (faces x4 per "
        f"level at its measured bytes per face); the same for 1e-7 of the diagonal, the "
        "read-back check's tolerance.",
    )
    out += comparison(rows)
    out += stage_times(rows)
    out += goals(rows)
    return lines(out)


def comparison(rows: list[MethodRow]) -> list[str]:
    """The main table: one line per mesh and lattice."""
    cells = []
    for r in rows:
        e, v, u = r.exact, r.vertex, r.uniform
        d = u.deviation_by_level
        cells.append(
            [r.mesh, x(r.degree), x(r.points), r.triangles, r.box_sub_polygons, r.box_patches, e.faces, r.cp_skew,
             r.cp_paper, f"{r.cp_skew / r.cp_paper:.3f}", f"{e.step_bytes / 1e6:.2f}",
             f"{e.ms_per_face.total:.2f}", f"{e.deviation_rel:.1e}", f"{v.step_bytes / 1e6:.2f}",
             f"{v.deviation_rel:.1e}", "-" if u.step_bytes is None else f"{u.step_bytes / 1e6:.2f}",
             f"{d['1']:.1e} / {d['2']:.1e} / {d['3']:.1e}", f"{u.levels_to_match_exact:.1f}",
             f"{r.uniform_size_ratio:.1e}", f"{u.levels_to_1e7:.1f}", f"{r.uniform_size_ratio_1e7:.1e}"]
        )  # fmt: skip
    return table(
        "mesh|degree|points|triangles>|sub-polygons>|patches>|faces>|cp skew>|cp paper>|skew/paper>"
        "|exact STEP MB>|exact ms/face>|exact dev>|vertex STEP MB>|vertex dev>|uniform L1 STEP MB>"
        "|uniform dev L1/L2/L3|L*>|STEP at L* / exact>|L at 1e-7>|STEP at 1e-7 / exact>",
        cells,
    )


def stage_times(rows: list[MethodRow]) -> list[str]:
    """Time per stage by method on the summary's lattice size (uniform where converted)."""
    degree, counts = SUMMARY_CONFIG
    cells = [
        [r.mesh, method, getattr(r, method).faces, *getattr(r, method).ms_per_face.cells()]
        for r in rows
        if r.points == list(counts)
        for method in METHODS
        if getattr(r, method).ms_per_face is not None
    ]
    return [
        "",
        f"Time per stage, ms per output face, degree {x(degree)} with {x(counts)} points (`uniform` where converted):",
        "",
    ] + table("mesh|method|faces>|core>|brep>|STEP write>|reload>|checks>|total>", cells)


def goals(rows: list[MethodRow]) -> list[str]:
    """The closing sentence: each goal and the worst case against it."""
    worst = max(r.exact.deviation_rel for r in rows)
    curved = [r for r in rows if r.degree == SKEW_DEGREE and (r.general_plane_share or 0.0) > 0.5]
    skew = max((r.cp_skew / r.cp_paper for r in curved), default=float("nan"))
    size = min(r.uniform_size_ratio for r in rows)
    size7 = min(r.uniform_size_ratio_1e7 for r in rows)
    names = ", ".join(sorted({r.mesh for r in curved})) or "none recorded"
    return [
        "",
        f"Goals: exact deviation at most 1e-9 of the diagonal on every case: worst **{worst:.1e}**. "
        f"Skew frames against the paper's, degree {x(SKEW_DEGREE)} on curved meshes (most planes general, not "
        f"axis-parallel: {names}): at most **{skew:.3f}** of the "
        f"control points (goal: 0.75 or less). Uniform subdivision at the exact method's deviation: at least "
        f"**{size:.1e}x** the exact STEP (goal: 100x); even at 1e-7 of the diagonal at least "
        f"**{size7:.1e}x**.",
    ]


def readme_summary(rows: list[MethodRow]) -> str:
    """The README's summary table: exact against the baselines on the summary's lattice."""
    degree, counts = SUMMARY_CONFIG
    rows = [r for r in rows if r.points == list(counts) and r.mesh in README_MESHES]
    if not rows:
        return ""
    out = [
        "| mesh (triangles) | method | faces | STEP MB | max deviation / diagonal |",
        "|---|---|---:|---:|---:|",
    ]
    for r in sorted(rows, key=lambda r: README_MESHES.index(r.mesh)):
        e, v, u = r.exact, r.vertex, r.uniform
        name = f"{Path(r.mesh).stem} ({r.triangles})"
        out.append(f"| {name} | **exact** | {e.faces} | {e.step_bytes / 1e6:.2f} | {e.deviation_rel:.0e} |")
        out.append(f"| | vertex FFD | {v.faces} | {v.step_bytes / 1e6:.2f} | {v.deviation_rel:.0e} |")
        mb = "-" if u.step_bytes is None else f"{u.step_bytes / 1e6:.2f}"
        out.append(f"| | uniform, 1 level | {u.faces} | {mb} | {u.deviation_rel:.0e} |")
        faces7 = u.faces / 4 * 4.0**u.levels_to_1e7
        out.append(
            f"| | uniform, {u.levels_to_1e7:.1f} levels (extrapolated) | {faces7:.1e} | "
            f"{u.bytes_to_1e7 / 1e6:.1e} | {READBACK_TOLERANCE:.0e} |"
        )
    deformation = FULL.methods.deformation
    out.append("")
    out.append(
        f"Lattice: degree {'×'.join(map(str, degree))}, {'×'.join(map(str, counts))} control points (a configuration "
        f"of the paper's Table 2), twisted {deformation.twist:g}° plus noise."
    )
    return "\n".join(out)
