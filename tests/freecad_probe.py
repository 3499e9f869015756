"""Run by ``freecadcmd`` (FreeCAD's own OCCT): open a STEP file as a FreeCAD user would
and print one JSON line. Usage: freecadcmd freecad_probe.py (paths via FFD2STEP_PROBE)."""

import json
import os

import Part

path = os.environ["FFD2STEP_PROBE"]
shape = Part.read(path)
out = {
    "solids": len(shape.Solids),
    "shells": len(shape.Shells),
    "faces": len(shape.Faces),
    "valid": shape.isValid(),
    "volume": shape.Volume,
}
try:
    shape.check(True)
    out["check"] = "ok"
except Exception as exc:  # FreeCAD raises a generic error listing the faults
    out["check"] = str(exc)[:500]
print("FFD2STEP-PROBE " + json.dumps(out), flush=True)
