"""Run by ``freecadcmd`` (FreeCAD's own OCCT): open a STEP file as a FreeCAD user would
and print one JSON line. Environment: FFD2STEP_PROBE (the file), FFD2STEP_PROBE_CHECK
("0" skips check(True)), FFD2STEP_PROBE_INSERT ("1" also runs Import.insert into a document).

The FreeCAD side only: run it through ``freecad_runner.freecad_read`` (next to this
file), which owns the protocol and is what the tests and the benchmarks call. It runs
in FreeCAD's interpreter, so it imports nothing but FreeCAD and the standard library."""

import json
import os
import time

import Part

path = os.environ["FFD2STEP_PROBE"]
t0 = time.perf_counter()
shape = Part.read(path)
read_s = time.perf_counter() - t0
out = {
    "read_s": read_s,
    "solids": len(shape.Solids),
    "shells": len(shape.Shells),
    "faces": len(shape.Faces),
    "valid": shape.isValid(),
    "volume": shape.Volume,
    "area": shape.Area,
}
if os.environ.get("FFD2STEP_PROBE_CHECK", "1") == "1":
    t0 = time.perf_counter()
    try:
        shape.check(True)
        out["check"] = "ok"
    except Exception as exc:  # FreeCAD raises a generic error listing the faults
        out["check"] = str(exc)[:500]
        # every fault line counted, "Error in Edge: BOPAlgo GeomAbs_C0" -> its count
        kinds = {}
        for line in str(exc).splitlines():
            if line.strip().startswith("Error in "):
                kinds[line.strip()] = kinds.get(line.strip(), 0) + 1
        out["check_kinds"] = kinds
    out["check_s"] = time.perf_counter() - t0
if os.environ.get("FFD2STEP_PROBE_INSERT") == "1":
    import FreeCAD
    import Import

    doc = FreeCAD.newDocument("probe")
    Import.insert(path, doc.Name)
    out["objects"] = [o.Label for o in doc.Objects]
print("FFD2STEP-PROBE " + json.dumps(out), flush=True)
