"""Large meshes end to end through the command line, each in its own process so that
its peak memory is its own."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from .cases import FULL, LargeCases
from .common import mesh_path, present, progress, runs
from .markdown import lines, section, table
from .schema import LargeRow
from .timing import median_of_runs

# Peak memory is VmHWM of the child's own address space: ru_maxrss would carry the
# parent's peak over through fork and exec.
CHILD = """
import json, sys, time
from ffd2step.cli.commands import main
t = time.perf_counter()
rc = main(sys.argv[1:])
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:"))
print(json.dumps({"rc": rc, "wall_s": time.perf_counter() - t, "peak_rss_mb": hwm / 1024}))
"""


def command(cases: LargeCases) -> str:
    """The command line measured, as the section's intro writes it."""
    return " ".join(["ffd2step convert MESH", *cases.cli_args()])


def plan(cases: LargeCases, repeat: int) -> list[str]:
    return [f"{name}: {command(cases)}, {runs(cases.repeat)}, a process each{present(name)}" for name in cases.meshes]


def run(cases: LargeCases, repeat: int) -> list[LargeRow]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in cases.meshes:
            path = mesh_path(name)
            if not path.exists():
                continue
            report_path = Path(tmp) / "r.json"
            args = ["convert", str(path), "-o", str(Path(tmp) / "o.step"), *cases.cli_args()]
            args += ["--report", str(report_path), "--quiet"]

            def one(_: int, args=args, report_path=report_path):
                proc = subprocess.run([sys.executable, "-c", CHILD, *args], capture_output=True, text=True)
                got = json.loads(proc.stdout.strip().splitlines()[-1])
                report = json.loads(report_path.read_text())
                return {"wall_s": got["wall_s"], "peak_rss_mb": got["peak_rss_mb"]}, (got["rc"], report)

            m = median_of_runs(one, cases.repeat)
            rc, report = m.last
            rows.append(
                LargeRow(
                    mesh=name,
                    triangles=report["input"]["polygons"],
                    faces=report["faces"],
                    rc=rc,
                    wall_s=m["wall_s"],
                    ms_per_face=m["wall_s"] / report["faces"] * 1e3,
                    peak_rss_mb=m["peak_rss_mb"],
                    step_mb=report["step_bytes"] / 1e6,
                    verified=report["verified"],
                )
            )
            progress(f"large {name}: {rows[-1].ms_per_face:.2f} ms/face, {rows[-1].peak_rss_mb:.0f} MB peak")
    return rows


def render(rows: list[LargeRow]) -> str:
    out = section("Large meshes end to end", f"`{command(FULL.large)}`, verification included, one process each.")
    out += table(
        "mesh|triangles>|faces>|exit>|wall s>|ms/face>|peak RSS MB>|STEP MB>|verified",
        [
            [r.mesh, r.triangles, r.faces, r.rc, f"{r.wall_s:.1f}", f"{r.ms_per_face:.2f}", f"{r.peak_rss_mb:.0f}",
             f"{r.step_mb:.0f}", r.verified]
            for r in rows
        ],
    )  # fmt: skip
    return lines(out)
