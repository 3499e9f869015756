"""``python scripts/bench [options]`` (or ``python -m bench`` from scripts/): see bench/__init__.py."""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
# Run as a directory, Python puts scripts/bench itself first on sys.path: its modules
# (core, freecad, timing, ...) must not shadow top-level ones. Instead: scripts/ (for
# ``bench`` and freecad_runner) and the checkout (its ffd2step, before any installed one).
if sys.path and Path(sys.path[0] or ".").resolve() == HERE:
    del sys.path[0]
sys.path[:0] = [str(HERE.parent), str(HERE.parent.parent)]

from bench.cli import main  # noqa: E402

main()
