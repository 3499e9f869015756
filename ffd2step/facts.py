"""What a shape is, as plain data: filled in by :mod:`ffd2step.occ_impl.inspection`, extended
by the read-back check report, printed by ``ffd2step info``."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass
class ShapeFacts:
    """Counts, validity, measures, bounding box and surface degrees of a shape."""

    faces: int
    shells: int
    solids: int
    valid: bool
    free_edges: int
    area: float
    volume: float
    bbox: list
    degrees: dict

    def as_dict(self) -> dict:
        return asdict(self)
