"""Real parts: every STL of ``../shared/parts/voron-0`` (CAD exports of a 3D printer's
parts) through ``ffd2step convert``, each in a process of its own, under the identity
lattice and under a twist plus bend.

Each file is held to what the mesh holds, counted with nothing of ffd2step
(:mod:`bench.truth`: outer shells, voids, signed volume), and read back here with Open
CASCADE directly: solids, shells, the void shells inside each solid, and the volume
(about the part's centre). Under the identity the file's volume must be the mesh's
signed volume. FreeCAD's ``check(True)`` runs on the parts :attr:`PartsCases.freecad`
names.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from .cases import PartsCases
from .common import freecad_probe, progress
from .large import CHILD
from .markdown import lines, section, table
from .schema import PartRow
from .truth import mesh_truth

PARTS = Path(__file__).resolve().parents[2].parent / "shared" / "parts" / "voron-0"


def files_named(directory: Path, pattern: str, stems: tuple[str, ...]) -> list[Path]:
    """The files of ``directory`` matching ``pattern`` whose stem is one of ``stems``
    (all of them where ``stems`` is empty), sorted by name."""
    return [p for p in sorted(directory.glob(pattern)) if not stems or p.stem in stems]


def part_files(cases: PartsCases) -> list[Path]:
    """The part files of the cases that are present, sorted by name."""
    return files_named(PARTS, "*.stl", cases.parts)


def plan(cases: PartsCases, repeat: int) -> list[str]:
    out = []
    for path in part_files(cases) or [PARTS / "(absent)"]:
        for label, args in cases.lattices:
            fc = ", then FreeCAD check(True)" if path.stem in cases.freecad and not args else ""
            out.append(f"{path.stem}: {label} ({' '.join(args) or 'no options'}), a process{fc}")
    return out


def read_back(path: Path) -> dict:
    """Solids, shells, voids (shells of a solid past its first) and volume of a STEP
    file, by Open CASCADE directly."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib
    from OCP.BRepGProp import BRepGProp
    from OCP.gp import gp_Pnt
    from OCP.GProp import GProp_GProps
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TopAbs import TopAbs_SHELL, TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone:
        return {"solids": None}
    reader.TransferRoots()
    shape = reader.OneShape()

    def count(of, kind) -> int:
        n, e = 0, TopExp_Explorer(of, kind)
        while e.More():
            n, _ = n + 1, e.Next()
        return n

    solids = voids = 0
    e = TopExp_Explorer(shape, TopAbs_SOLID)
    while e.More():
        solids += 1
        voids += count(e.Current(), TopAbs_SHELL) - 1
        e.Next()
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)
    x0, y0, z0, x1, y1, z1 = box.Get()
    props = GProp_GProps(gp_Pnt(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)))
    BRepGProp.VolumeProperties_s(shape, props)
    return {"solids": solids, "shells": count(shape, TopAbs_SHELL), "voids": voids, "volume": props.Mass()}


def run(cases: PartsCases, repeat: int) -> list[PartRow]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in part_files(cases):
            truth = mesh_truth(path)
            for label, args in cases.lattices:
                out, rep = Path(tmp) / f"{path.stem}.step", Path(tmp) / f"{path.stem}.json"
                cmd = ["convert", str(path), "-o", str(out), *args, "--report", str(rep), "--quiet"]
                proc = subprocess.run([sys.executable, "-c", CHILD, *cmd], capture_output=True, text=True)
                got = json.loads(proc.stdout.strip().splitlines()[-1]) if proc.stdout.strip() else {}
                report = json.loads(rep.read_text()) if rep.exists() else {}
                written = out if out.exists() else out.with_name(out.stem + ".invalid.step")
                back = read_back(written) if written.exists() else {"solids": None}
                fc = None
                if path.stem in cases.freecad and not args and written.exists():
                    seen = freecad_probe(written, check=True)
                    fc = None if seen is None else seen.get("check", seen.get("error"))
                volume_rel = None
                if not args and back.get("volume") is not None:
                    volume_rel = abs(back["volume"] - truth.signed_volume) / abs(truth.signed_volume)
                rows.append(
                    PartRow(
                        part=path.stem,
                        lattice=label,
                        triangles=truth.triangles,
                        rc=got.get("rc", proc.returncode),
                        outer=truth.outer,
                        voids=truth.voids,
                        open_bodies=truth.bodies - truth.closed,
                        solids=back.get("solids"),
                        file_voids=back.get("voids"),
                        shells=back.get("shells"),
                        volume_rel=volume_rel,
                        faces=report.get("faces"),
                        step_mb=(report.get("step_bytes") or 0) / 1e6,
                        seconds=got.get("wall_s"),
                        peak_rss_mb=got.get("peak_rss_mb"),
                        notes=len(report.get("notes", [])),
                        freecad_check=fc,
                        error=None if proc.returncode == 0 else (proc.stderr.strip().splitlines() or [""])[-1][:200],
                    )
                )
                r = rows[-1]
                progress(
                    f"parts {path.stem} {label}: exit {r.rc}, {r.solids} solids ({r.outer} outer shells), "
                    f"{r.file_voids} voids ({r.voids}), {r.seconds or 0:.1f} s"
                )
                for f in (out, rep, written):
                    f.unlink(missing_ok=True)
    return rows


def _right(r: PartRow) -> bool:
    """Exit 0, one solid per outer shell with its voids, and (identity) the mesh's volume."""
    ok = r.rc == 0 and r.solids == r.outer and r.file_voids == r.voids
    return ok and (r.volume_rel is None or r.volume_rel <= 1e-9)


def _one_line(text: str | None) -> str:
    """A table cell: FreeCAD's report, its lines joined (repeated ones once)."""
    if not text:
        return "-"
    seen = list(dict.fromkeys(line.strip() for line in text.splitlines() if line.strip()))
    return "; ".join(seen).replace("|", "/")


def render(rows: list[PartRow]) -> str:
    intro = (
        "Every STL of `../shared/parts/voron-0` (Fusion 360 exports of the Voron 0 printer's parts), "
        "`ffd2step convert PART.stl -o PART.step` in a process of its own, verification included. "
        "*outer shells*, *voids* and *open* are what the mesh holds, counted with nothing of ffd2step "
        "(`scripts/bench/truth.py`: ray parity, not ffd2step's winding numbers); *solids*, *voids in file* "
        "and the volume are read back from the file with Open CASCADE; *volume* is relative to the "
        "mesh's signed volume (identity only); *right*: exit 0, one solid per outer shell, its voids "
        "inside it, and the volume to 1e-9."
    )
    out = section("Real parts", intro)
    out += table(
        "part|lattice|triangles>|exit>|outer shells>|voids>|open>|solids>|voids in file>|volume>|faces>|STEP MB>|"
        "s>|peak MB>|FreeCAD check(True)|right",
        [
            [r.part, r.lattice, r.triangles, r.rc, r.outer, r.voids, r.open_bodies, r.solids, r.file_voids,
             "-" if r.volume_rel is None else f"{r.volume_rel:.1e}", r.faces, f"{r.step_mb:.1f}",
             f"{r.seconds or 0:.1f}", f"{r.peak_rss_mb or 0:.0f}", _one_line(r.freecad_check),
             "yes" if _right(r) else "NO"]
            for r in rows
        ],
    )  # fmt: skip
    wrong = [f"{r.part} ({r.lattice}): {r.error or 'see the row'}" for r in rows if not _right(r)]
    if wrong:
        out += ["", "Not right: " + "; ".join(wrong) + "."]
    return lines(out)
