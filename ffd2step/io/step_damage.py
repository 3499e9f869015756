"""Signs that a STEP file is damaged, read from its text alone (docs/design.md,
"Open CASCADE facts").

Open CASCADE's STEP reader trusts a file's references: an entity that refers to one
the file does not define (a line deleted, a file cut short) can crash the process
(SIGSEGV) in the middle of the transfer, with no message. So a CAD part's STEP file
is scanned before it is read (:func:`damage`, a refusal naming the first references
that point nowhere), and where a crash still happens (another file, such as a large
result given to ``verify`` or ``info``, is not scanned first) the command's supervisor
scans the STEP files the command named and says what it found, so the user learns
that the file, not ffd2step, is at fault.

Pure Python, a read of the whole text: 0.15 s on SKR's 1.1 MB, 1.7 s on a 20 MB
file (so results are not scanned before they are read). Strings and comments are
blanked first (a name may hold ``#``); every DATA section is read (edition 3 allows
several, named).

Owns: the damage scan. Layer ``io``: may import base, ``geometry`` and ``io``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

#: A STEP string (quotes doubled inside) or a comment: blanked before the scan.
_STRING_OR_COMMENT = re.compile(r"'(?:[^']|'')*'|/\*.*?\*/", re.S)
#: A DATA section's start (edition 3 gives it a name and schemas) and end.
_DATA = re.compile(r"\bDATA\b\s*(?:\([^;]*\))?\s*;")
_ENDSEC = re.compile(r"\bENDSEC\s*;")
#: An entity's definition (``#12 =``) and a reference (``#12``).
_DEFINED = re.compile(r"#(\d+)\s*=")
_REFERENCE = re.compile(r"#(\d+)")
#: Files larger than this are not scanned (the scan holds the text a few times over).
MAX_BYTES = 1 << 30


def damage(path: str | os.PathLike, shown: int = 3) -> str | None:
    """What is wrong with a STEP file's text, in a phrase ("#12 refers to #34, which the
    file does not define", ``shown`` such at most, and how many in all), or None where
    the scan finds nothing (which does not prove the file sound) or the file is above
    :data:`MAX_BYTES`."""
    path = Path(path)
    if path.stat().st_size > MAX_BYTES:
        return None
    text = _STRING_OR_COMMENT.sub(lambda m: "''" if m.group(0)[0] == "'" else " ", path.read_bytes().decode("latin-1"))
    sections, pos = [], 0
    while (start := _DATA.search(text, pos)) is not None:
        end = _ENDSEC.search(text, start.end())
        if end is None:
            return "its DATA section has no end (ENDSEC): the file may be cut short"
        sections.append(text[start.end() : end.start()])
        pos = end.end()
    if not sections:
        return "it has no DATA section"
    defined = {int(m.group(1)) for body in sections for m in _DEFINED.finditer(body)}
    dangling = []
    for body in sections:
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
