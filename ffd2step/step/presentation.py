"""A STEP file's colours written in a fixed order (docs/design.md, "CAD parts").

Open CASCADE's document writer puts a part's colours at the end of the DATA section:
one ``MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION`` per part, listing its
``STYLED_ITEM``\\ s, each followed by its chain of styles down to a ``COLOUR_RGB``
(shared by the items of one colour). It visits the parts and their styled shapes in
the order of hash maps keyed by memory addresses, so two runs of one conversion
number these entities differently and the file is not byte-identical.
:func:`in_fixed_order` renumbers that tail from its content alone: each tail
entity gets a signature (its text with every reference into the tail replaced by
the signature it points to, references before the tail kept as numbers, which are
the same from run to run); each representation's items are sorted by their
signatures, the representations too, and the tail is written depth first from
them, each entity at its first visit. The same model gives the same text whatever
order the writer visited it in.

Pure text: the writer's own lines are kept, only the tail's numbers change.

Owns: :func:`in_fixed_order`. Layer ``step``: may import base, ``geometry``, ``io``,
``mesh``, ``core`` and ``cad`` (numpy only, no Open CASCADE).
"""

from __future__ import annotations

import re

from ..errors import InternalError

#: The entity the tail starts with.
REPRESENTATION = "MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION"
_HEAD = re.compile(r"#(\d+)\s*=\s*")
_STRING = re.compile(r"'(?:[^']|'')*'")
_ITEMS = re.compile(REPRESENTATION + r"\((?P<name>'(?:[^']|'')*'),\s*\((?P<items>[#\d,\s]*)\),\s*(?P<context>#\d+)\)$")


def _entities(tail: str) -> list[tuple[int, str]]:
    """(number, text after ``#N =`` up to its ``;``) of each entity in ``tail``."""
    out, pos = [], 0
    while True:
        head = _HEAD.search(tail, pos)
        if head is None:
            return out
        end, at = None, head.end()
        while end is None:
            quote, semi = tail.find("'", at), tail.find(";", at)
            if semi < 0:
                raise InternalError("a STEP entity of the colours has no end")
            if 0 <= quote < semi:
                string = _STRING.match(tail, quote)
                if string is None:
                    raise InternalError("a STEP string of the colours has no end")
                at = string.end()
            else:
                end = semi
        out.append((int(head.group(1)), tail[head.end() : end]))
        pos = end + 1


#: A string or a reference: references are replaced outside strings only.
_STRING_OR_REF = re.compile(r"'(?:[^']|'')*'|#(\d+)")


def _references(body: str) -> list[int]:
    return [int(m.group(1)) for m in _STRING_OR_REF.finditer(body) if m.group(1)]


def _replaced(body: str, how) -> str:
    """``body`` with each reference ``#N`` outside strings replaced by ``how(N)``."""
    return _STRING_OR_REF.sub(lambda m: m.group(0) if m.group(1) is None else how(int(m.group(1))), body)


def in_fixed_order(text: str) -> str:
    """``text`` (a whole STEP file) with the entities from its first
    :data:`REPRESENTATION` to the end of DATA renumbered in the order their content
    fixes (see the module docstring); unchanged where it has none, or where that tail
    is not laid out as Open CASCADE's writer lays it out (one run of numbers that
    nothing before it refers to): the file is then as good, only not byte-identical
    from run to run."""
    first = re.search(r"#(\d+)\s*=\s*" + REPRESENTATION + r"\(", text)
    if first is None:
        return text
    start = first.start()
    blank = _STRING.sub(lambda m: "'" + " " * (len(m.group(0)) - 2) + "'", text[start:])  # offsets kept
    close = re.search(r"\bENDSEC\s*;", blank)
    if close is None:
        return text
    end = start + close.start()
    try:
        entities = _entities(text[start:end])
    except InternalError:
        return text
    numbers = [n for n, _ in entities]
    base = numbers[0]
    if numbers != list(range(base, base + len(numbers))) or any(r >= base for r in _references(text[:start])):
        return text
    body = dict(entities)
    refs = {n: _references(b) for n, b in entities}
    signature: dict[int, str] = {}

    def sign(n: int) -> str:
        if n not in signature:
            signature[n] = _replaced(body[n], lambda r: f"<{sign(r)}>" if r in body else f"#{r}")
        return signature[n]

    for n, b in entities:  # a representation's items in the order of their content
        m = _ITEMS.match(b.strip())
        if m is not None:
            items = sorted(_references(m.group("items")), key=sign)
            # lines of the writer's width, as it wraps them
            listed = ",\n    ".join(",".join(f"#{i}" for i in items[k : k + 8]) for k in range(0, len(items), 8))
            body[n] = f"{REPRESENTATION}({m.group('name')},(\n    {listed}),{m.group('context')})"
            refs[n] = [*items, int(m.group("context")[1:])]
    signature.clear()
    order: list[int] = []
    seen: set[int] = set()
    for root in sorted((n for n, b in body.items() if b.startswith(REPRESENTATION)), key=sign):
        stack = [root]
        while stack:
            n = stack.pop()
            if n in seen or n not in body:
                continue
            seen.add(n)
            order.append(n)
            stack.extend(reversed(refs[n]))
    order += sorted((n for n in body if n not in seen), key=sign)
    new = {old: base + k for k, old in enumerate(order)}
    tail = "".join(f"#{new[n]} = {_replaced(body[n], lambda r: f'#{new.get(r, r)}')};\n" for n in order)
    return text[:start] + tail + text[end:]
