"""The Markdown pieces every section's ``render`` builds with."""

from __future__ import annotations


def section(title: str, intro: str) -> list[str]:
    """A second-level heading and its introductory paragraph."""
    return ["", f"## {title}", "", intro, ""]


def table(columns: str, rows: list[list]) -> list[str]:
    """A Markdown table: ``columns`` is "name|name|..." with a trailing ">" on the
    names of right-aligned (numeric) columns; rows are lists of cells."""
    names = columns.split("|")
    head = "| " + " | ".join(n.rstrip(">") for n in names) + " |"
    rule = "|" + "|".join("---:" if n.endswith(">") else "---" for n in names) + "|"
    return [head, rule] + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]


def lines(out: list[str]) -> str:
    """A section's lines as the text its ``render`` returns."""
    return "\n".join(out)
