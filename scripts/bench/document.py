"""docs/benchmarks.md from the JSON (a heading, then each section's ``render`` in the
document's order) and the README's summary table between its markers."""

from __future__ import annotations

from pathlib import Path

from . import methods
from .cases import FULL
from .common import ROOT
from .registry import DOCUMENT_ORDER, SECTIONS
from .schema import Header

#: How the document names the command that writes it.
COMMAND = "python scripts/bench"
README = ROOT / "README.md"
README_MARKERS = ("<!-- bench:summary -->", "<!-- /bench:summary -->")


def markdown(data: dict) -> str:
    """The whole of docs/benchmarks.md for the JSON ``data``."""
    head = Header.from_json(data)
    measured = ", ".join(f"{k} {v}" for k, v in head.measured.items())
    others = f" (others {head.date} or earlier)" if len(head.measured) < len(SECTIONS) else ""
    out = [
        "# Benchmarks",
        "",
        f"Recorded by `{COMMAND}` on {head.machine}; medians of {head.repeat} runs where repeated. Lattice unless "
        f"said otherwise: {FULL.core.lattice.describe()}; the exact method in its default region mode.",
        "",
        f"Measured: {measured}{others}",
    ]
    for name in DOCUMENT_ORDER:
        if data.get(name):
            section = SECTIONS[name]
            out.append(section.render(section.rows(data[name])))
    return "\n".join(out) + "\n"


def readme_summary(data: dict) -> str:
    """The README's summary table, from the methods rows ("" where there are none)."""
    return methods.readme_summary(SECTIONS["methods"].rows(data.get("methods", [])))


def update_readme(data: dict, path: Path = README) -> None:
    """Replace the README's summary between its markers (unchanged: not written)."""
    text = path.read_text()
    start, end = README_MARKERS
    table = readme_summary(data)
    if start in text and end in text and table:
        head, rest = text.split(start, 1)
        _, tail = rest.split(end, 1)
        new = f"{head}{start}\n{table}\n{end}{tail}"
        if new != text:
            path.write_text(new)
