"""The settings a user chooses, as enums: the command line builds its choices and
defaults from these (and from :mod:`.tolerances`), the library takes them by value.
Pure Python: importing this needs no Open CASCADE."""

from __future__ import annotations

from enum import StrEnum


class Schema(StrEnum):
    """STEP application protocols, by the name users give and the one OCCT takes."""

    AP214 = "AP214"
    AP242 = "AP242"

    @property
    def occ_name(self) -> str:
        return {"AP214": "AP214IS", "AP242": "AP242DIS"}[self.value]


class Unit(StrEnum):
    """Length units: what the mesh's numbers mean, written as the file's unit."""

    MM = "mm"
    M = "m"
    IN = "in"

    @property
    def occ_name(self) -> str:
        return {"mm": "MM", "m": "M", "in": "INCH"}[self.value]

    @property
    def millimetres(self) -> float:
        """The length of one unit in millimetres."""
        return {"mm": 1.0, "m": 1000.0, "in": 25.4}[self.value]


#: Points sampled on the mesh for the read-back check.
CHECK_SAMPLES = 2000
