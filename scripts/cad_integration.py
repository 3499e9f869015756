"""Open CASCADE's default area and volume integration (``BRepGProp`` without an
epsilon, what FreeCAD's ``Volume``, CadQuery's ``Volume()`` and build123d's
``volume`` use) against its adaptive one, on each shared STEP part and on its
deformed result read back (docs/design.md, "CAD parts"):

    python scripts/cad_integration.py [PART.step ...]

Each part under the CAD default lattice twisted 30° about z and bent 20° about x
(the bench's ``cad`` section); prints the relative differences, input and result,
against the adaptive integration at a relative error of 1e-14, and how far that
reference moved from the one at 1e-13 (at 1e-9 the adaptive integration of a
deformed part is itself off by up to 4.4e-8: Manta's result read 5.1e-8 against it,
6.5e-9 against 1e-14). Without parts: every STEP file of ../shared/parts/voron-0/step.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from ffd2step.app.cad_conversion import convert_part
from ffd2step.occ_impl.cad import read_part
from ffd2step.occ_impl.inspection import area_volume
from ffd2step.occ_impl.step import read_step_as
from ffd2step.settings import Settings

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "parts" / "voron-0" / "step"
SETTINGS = Settings(deformations=(("twist", "z:30"), ("bend", "x:20")))
#: The adaptive integration's relative error: the reference, and the one before it.
FINE, COARSER = 1e-14, 1e-13


def differences(shape) -> tuple[float, float, float]:
    """(area, volume, reference): the default integration's relative difference from
    the adaptive one, and the larger relative move of the adaptive area and volume
    from :data:`COARSER` to :data:`FINE` (how well the reference has settled)."""
    (a0, v0), (a1, v1), (a2, v2) = area_volume(shape), area_volume(shape, FINE), area_volume(shape, COARSER)
    return abs(a0 - a1) / abs(a1), abs(v0 - v1) / abs(v1), max(abs(a2 - a1) / abs(a1), abs(v2 - v1) / abs(v1))


def main(paths: list[Path]) -> None:
    for path in paths:
        start = time.perf_counter()
        before = differences(read_part(path))
        conversion = convert_part(path, settings=SETTINGS)
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "out.step"
            conversion.write_step(out, verify=False)
            after = differences(read_step_as(out)[0])
        print(
            f"{path.stem:36s} input: area {before[0]:.1e} volume {before[1]:.1e} (reference {before[2]:.0e}) | "
            f"result: area {after[0]:.1e} volume {after[1]:.1e} (reference {after[2]:.0e})  "
            f"({time.perf_counter() - start:.0f} s)",
            flush=True,
        )


if __name__ == "__main__":
    main([Path(p) for p in sys.argv[1:]] or sorted(SHARED.glob("*.step")))
