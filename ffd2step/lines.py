"""Lines the library says (notes, warnings, failures) that name a setting. The library
never names a command-line option: its text names a setting as :mod:`.settings` does
(``unit m``, ``require_solid``), and a :class:`Line` keeps where, so that the command
line says its option there instead (``cli.output.spoken``; docs/design.md, "Layout").

A :class:`Line` is a ``str`` (its text, as reports and JSON hold it) with its pieces,
text or :class:`Setting`; joining or adding to it keeps them, and it pickles whole (a
batch's workers send their outcomes).

Owns: :class:`Line`, :class:`Setting`. Layer base: imports nothing of the package.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import NamedTuple


class Setting(NamedTuple):
    """A setting a line names: ``name``, a field of :class:`.settings.Settings`, and
    ``value``, the value the line gives it, or None where it names the setting itself."""

    name: str
    value: str | None = None

    def __str__(self) -> str:
        return self.name if self.value is None else f"{self.name} {self.value}"


class Line(str):
    """A line of text that names settings: ``parts``, its pieces, each a ``str`` or a
    :class:`Setting` (written as ``name`` or ``name value``)."""

    parts: tuple[str | Setting, ...]

    def __new__(cls, *pieces: str | Setting) -> Line:
        parts: list[str | Setting] = []
        for piece in pieces:
            if isinstance(piece, Line):
                parts.extend(piece.parts)
            elif isinstance(piece, Setting):
                parts.append(piece)
            else:
                parts.append(str(piece))
        line = super().__new__(cls, "".join(str(p) for p in parts))
        line.parts = tuple(parts)
        return line

    def __reduce__(self):
        return (Line, self.parts)

    def __add__(self, other: str) -> Line:
        return Line(self, other)

    def __radd__(self, other: str) -> Line:
        return Line(other, self)

    @classmethod
    def joined(cls, separator: str, items: Iterable[str]) -> Line:
        """``separator.join(items)``, keeping the settings the items name."""
        pieces: list[str] = []
        for i, item in enumerate(items):
            pieces += [separator, item] if i else [item]
        return cls(*pieces)

    def said(self, setting: Callable[[Setting], str]) -> str:
        """The text with each setting written as ``setting`` says it."""
        return "".join(setting(p) if isinstance(p, Setting) else p for p in self.parts)
