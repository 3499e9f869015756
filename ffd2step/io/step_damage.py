"""Signs that a STEP file is damaged, read from its text alone (docs/design.md,
"Open CASCADE facts").

Open CASCADE's STEP reader trusts a file's references: an entity that refers to one
the file does not define (a line deleted, a file cut short) can crash the process
(SIGSEGV) in the middle of the transfer, with no message. The command's supervisor
then looks at the STEP files the command named (:func:`damage`): a reference to an
undefined entity or a missing end of the data section is said in its line, so the
user learns that the file, not ffd2step, is at fault.

Pure Python, run only after such a crash (a read of the whole text: a second or so
on a 20 MB file). Strings are blanked first (a name may hold ``#``).

Owns: the damage scan. Layer ``io``: may import base, ``geometry`` and ``io``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

#: A STEP string, quotes doubled inside.
_STRING = re.compile(r"'(?:[^']|'')*'")
#: An entity's definition (``#12 =``) and a reference (``#12``).
_DEFINED = re.compile(r"#(\d+)\s*=")
_REFERENCE = re.compile(r"#(\d+)")


def damage(path: str | os.PathLike, shown: int = 3) -> str | None:
    """What is wrong with a STEP file's text, in a phrase ("#12 refers to #34, which the
    file does not define", ``shown`` such at most, and how many in all), or None where
    the scan finds nothing (which does not prove the file sound)."""
    text = Path(path).read_bytes().decode("latin-1")
    start = text.find("DATA;")
    if start < 0:
        return "it has no DATA section"
    body = _STRING.sub("''", text[start + 5 :])
    end = body.find("ENDSEC;")
    if end < 0:
        return "its DATA section has no end (ENDSEC): the file may be cut short"
    body = body[:end]
    defined = {int(m.group(1)) for m in _DEFINED.finditer(body)}
    dangling = []
    for statement in body.split(";"):
        head = _DEFINED.search(statement)
        if head is None:
            continue
        for m in _REFERENCE.finditer(statement, head.end()):
            if int(m.group(1)) not in defined:
                dangling.append((int(head.group(1)), int(m.group(1))))
    if not dangling:
        return None
    some = "; ".join(f"#{a} refers to #{b}" for a, b in dangling[:shown])
    more = f" ({len(dangling)} such references in all)" if len(dangling) > shown else ""
    return f"{some}, which the file does not define{more}"
