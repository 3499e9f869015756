"""Reading a STEP file in FreeCAD 0.20 headless: the Python side of the probe.

The one place that runs ``freecadcmd`` on ``scripts/freecad_probe.py`` (the side that
runs inside FreeCAD, with FreeCAD's own Open CASCADE) and reads back what it saw.
The tests (``tests/conftest.py``) and ``scripts/bench/`` both call
:func:`freecad_read`. It imports nothing from ffd2step, the tests or the other
scripts, so both can import it.

The protocol: the probe takes its arguments from the environment (``FFD2STEP_PROBE``
the file, ``FFD2STEP_PROBE_CHECK`` and ``FFD2STEP_PROBE_INSERT`` "1" or "0") and
prints one line ``FFD2STEP-PROBE {json}`` among FreeCAD's own output.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

PROBE = Path(__file__).resolve().with_name("freecad_probe.py")
#: The prefix of the probe's one result line on stdout.
MARKER = "FFD2STEP-PROBE "


class FreeCADError(RuntimeError):
    """FreeCAD printed no result (it crashed, or the probe failed)."""


def freecadcmd() -> str | None:
    """The ``freecadcmd`` executable (Debian ``freecad-python3``), None where absent."""
    return shutil.which("freecadcmd")


def freecad_read(
    path: str | os.PathLike,
    *,
    check: bool = True,
    insert: bool = False,
    timeout: float | None = None,
    one_cpu: bool = False,
    exe: str | None = None,
) -> dict:
    """Open a STEP file in FreeCAD in its own process (it can crash) and return what it
    saw: ``read_s`` (``Part.read``), ``solids``, ``shells``, ``faces``, ``valid``
    (``isValid``), ``volume`` and ``area``; with ``check`` also ``check`` ("ok" or
    FreeCAD's message, cut at 500 characters), ``check_kinds`` (where it failed: each
    fault line, "Error in Edge: BOPAlgo GeomAbs_C0", with its count) and ``check_s``
    from ``check(True)``; with ``insert`` also
    ``objects``, the labels ``Import.insert`` gives in a new document.

    ``one_cpu`` pins FreeCAD to one core: its OCCT (TBB) then runs the BOP check in one
    thread, which holds about 0.6 instead of 1.1 MB per face (measured: 1797 faces,
    1.2 against 2.1 GB peak; rocker-arm 12.6 against 22) at 1.4-1.7x the time. The check
    itself is the same.

    Raises FileNotFoundError where ``freecadcmd`` is absent (and ``exe`` not given),
    :class:`FreeCADError` where FreeCAD printed no result, and
    ``subprocess.TimeoutExpired`` past ``timeout`` seconds.
    """
    exe = exe or freecadcmd()
    if exe is None:
        raise FileNotFoundError("freecadcmd is not installed (apt-get install freecad-python3)")
    env = {
        **os.environ,
        "FFD2STEP_PROBE": str(path),
        "FFD2STEP_PROBE_CHECK": "1" if check else "0",
        "FFD2STEP_PROBE_INSERT": "1" if insert else "0",
    }
    cpu = min(os.sched_getaffinity(0))
    pin = (lambda: os.sched_setaffinity(0, {cpu})) if one_cpu else None
    proc = subprocess.run([exe, str(PROBE)], env=env, capture_output=True, text=True, timeout=timeout, preexec_fn=pin)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(MARKER)]
    if not lines:
        raise FreeCADError(f"FreeCAD printed no result (exit {proc.returncode}): {proc.stderr[-500:]}")
    return json.loads(lines[-1][len(MARKER) :])
