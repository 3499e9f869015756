"""The sections by name: what ``--sections`` chooses from, the JSON's keys, the
document's order. Each section module holds its ``plan``, ``run`` and ``render``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

from . import cad, conversion, core, freecad, large, measures, methods, parts, patches, schema
from .cases import Plan
from .schema import Row


@dataclass(frozen=True)
class Section:
    """One section: its row type, and its module's functions. ``run(cases, repeat)``
    measures the cases (``repeat``: ``--repeat``, for the sections that follow it);
    ``render(rows)`` is its Markdown; ``plan(cases, repeat)`` lists the cases, one
    line each, without running them."""

    name: str
    row: type[Row]
    run: Callable[[Any, int], list[Row]]
    render: Callable[[list], str]
    plan: Callable[[Any, int], list[str]]

    def cases(self, plan: Plan) -> Any:
        """This section's cases in ``plan`` (a full run's or ``--quick``'s)."""
        return getattr(plan, self.name)

    def rows(self, data: list[dict]) -> list[Row]:
        """The rows of this section's JSON list (older JSON: defaults filled in)."""
        return [self.row.from_json(r) for r in data]


def _section(name: str, row: type[Row], module) -> Section:
    return Section(name, row, module.run, module.render, module.plan)


#: In the order a full run measures them (and the default of ``--sections``).
SECTIONS: dict[str, Section] = {
    s.name: s
    for s in (
        _section("core", schema.CoreRow, core),
        _section("conversion", schema.ConversionRow, conversion),
        _section("patches", schema.PatchRow, patches),
        _section("methods", schema.MethodRow, methods),
        _section("large", schema.LargeRow, large),
        _section("freecad", schema.FreeCADRow, freecad),
        _section("measures", schema.MeasureRow, measures),
        _section("parts", schema.PartRow, parts),
        _section("cad", schema.CadRow, cad),
    )
}

#: The order of the sections in docs/benchmarks.md.
DOCUMENT_ORDER = ("cad", "parts", "core", "conversion", "large", "freecad", "measures", "patches", "methods")

assert set(DOCUMENT_ORDER) == set(SECTIONS) <= {f.name for f in fields(Plan)}
