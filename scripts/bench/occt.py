"""Open CASCADE alone, the conversion section's yardstick (moved here from the library:
only the benchmarks use it)."""

from __future__ import annotations

import os
import time

from OCP.IFSelect import IFSelect_RetDone
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer
from OCP.TopoDS import TopoDS_Shape

from ffd2step.errors import OccError
from ffd2step.occ_impl.step import set_static
from ffd2step.settings import Schema, Unit


def plain_round_trip(shape: TopoDS_Shape, path: str | os.PathLike, unit: Unit | str = Unit.MM) -> tuple[float, float]:
    """Write ``shape`` with the library's STEP settings and read it back, no naming,
    header edits or checks. Returns (write seconds, read seconds); the benchmark's
    yardstick for the cost of a conversion. Each includes releasing the writer or
    reader (their STEP models), as a conversion's write and reload do."""
    unit = Unit(unit)
    set_static("write.step.schema", Schema.AP214.occ_name)
    set_static("write.step.unit", unit.occ_name)
    set_static("xstep.cascade.unit", unit.occ_name)
    set_static("write.surfacecurve.mode", 1)
    t0 = time.perf_counter()
    writer = STEPControl_Writer()
    if writer.Transfer(shape, STEPControl_AsIs) != IFSelect_RetDone or writer.Write(str(path)) != IFSelect_RetDone:
        raise OccError("plain STEP write failed")
    del writer
    t1 = time.perf_counter()
    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone:
        raise OccError("plain STEP read failed")
    reader.TransferRoots()
    read = reader.OneShape()
    del reader, read
    return t1 - t0, time.perf_counter() - t1
