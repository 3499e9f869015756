"""Benchmarks: core throughput, the cost of a conversion per face, patch modes, the
baselines against the paper's Table 2 lattices, large meshes, FreeCAD, area and volume,
real parts, CAD parts.

Writes docs/benchmarks.md and docs/benchmarks.json. Figures are medians over --repeat
runs, measured here and now (bench/timing.py); ratios are taken side by side in one run.

  python scripts/bench                       # everything (about an hour on 2 cores)
  python scripts/bench --quick               # smaller meshes, fewer repeats
  python scripts/bench --sections patches    # redo some sections of an existing JSON
  python scripts/bench --render              # only rewrite the Markdown and README from the JSON
  python scripts/bench --list                # the cases, without running them

The package: ``cases`` (every mesh, lattice and repeat count), ``timing`` (the one
timing procedure), ``schema`` (the JSON rows), one module per section with its
``plan``, ``run`` and ``render`` (``core``, ``conversion``, ``patches``, ``methods``,
``large``, ``freecad``, ``measures``, ``parts``, ``cad``), ``truth`` (what a mesh holds,
counted apart from ffd2step), ``registry`` (the sections by name),
``document`` (the Markdown and the README summary), ``cli``; ``common``, ``markdown``
and ``occt`` are what the sections share.
"""
