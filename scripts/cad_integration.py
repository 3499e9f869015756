"""Open CASCADE's default area and volume integration (``BRepGProp`` without an
epsilon, what FreeCAD's ``Volume``, CadQuery's ``Volume()`` and build123d's
``volume`` use) against its adaptive one, on each shared STEP part and on its
deformed result read back (docs/design.md, "CAD parts"):

    python scripts/cad_integration.py [PART.step ...]

Each part under the CAD default lattice twisted 30° about z and bent 20° about x
(the bench's ``cad`` section); prints the relative differences, input and result.
Without parts: every STEP file of ../shared/parts/voron-0/step.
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
#: The adaptive integration's relative error.
FINE = 1e-9


def differences(shape) -> tuple[float, float]:
    """(area, volume): the default integration's relative difference from the adaptive one."""
    (a0, v0), (a1, v1) = area_volume(shape), area_volume(shape, FINE)
    return abs(a0 - a1) / abs(a1), abs(v0 - v1) / abs(v1)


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
            f"{path.stem:36s} input: area {before[0]:.1e} volume {before[1]:.1e} | result: area {after[0]:.1e} "
            f"volume {after[1]:.1e}  ({time.perf_counter() - start:.0f} s)",
            flush=True,
        )


if __name__ == "__main__":
    main([Path(p) for p in sys.argv[1:]] or sorted(SHARED.glob("*.step")))
