"""The one timing procedure of every section: the median over repeated runs.

The rule, for every section that times anything:

- a case is run ``repeat`` times one after another in this process (the large meshes:
  in a child process each; FreeCAD: in ``freecadcmd``) and **every run counts**: no
  run is discarded as a warm-up, so a cold first run is one of the ``repeat`` and the
  median passes it over once ``repeat`` is 3 or more;
- a run returns its named measures (seconds, or ratios of seconds) and what it
  produced; the result is the median of each measure over the runs, and the product
  of the last run (counts, sizes: the same every run);
- where two procedures are timed side by side (a conversion and Open CASCADE's own
  round trip of the same shape), a run gets its index and alternates which goes
  first, so that the cold first STEP read of the process falls on each in turn;
- clocks are ``time.perf_counter``; the library's own stage timings
  (``Conversion.timings``, ``CoreResult.timings``) are taken as measures beside them.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class Medians(Generic[T]):
    """The medians of each named measure over ``runs`` runs, and the last run's product."""

    values: dict[str, float]
    last: T
    runs: int

    def __getitem__(self, name: str) -> float:
        return self.values[name]


def median_of_runs(run: Callable[[int], tuple[Mapping[str, float], T]], repeat: int) -> Medians[T]:
    """Call ``run(i)`` for i = 0 .. repeat-1 (see the module's rule) and take the
    median of each measure it returns; every run must name the same measures."""
    if repeat < 1:
        raise ValueError(f"repeat must be at least 1, got {repeat}")
    measures: list[Mapping[str, float]] = []
    last = None
    for i in range(repeat):
        m, last = run(i)
        measures.append(m)
    names = list(measures[0])
    return Medians({k: statistics.median(m[k] for m in measures) for k in names}, last, repeat)  # type: ignore[arg-type]


def stopwatch(fn: Callable[[], T]) -> tuple[float, T]:
    """(seconds, result) of one call of ``fn``."""
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out
