"""Exceptions. Every failure a user can cause is an :class:`Ffd2stepError` with a
one-line message that says what is wrong and where."""

from __future__ import annotations


class Ffd2stepError(Exception):
    """Base class: bad input or a failed stage, with a one-line message."""


class InputError(Ffd2stepError):
    """The mesh or its file cannot be used."""


class LatticeError(Ffd2stepError):
    """The lattice (or its file) is malformed."""


class GeometryError(Ffd2stepError):
    """The core met a configuration it cannot turn into exact geometry."""


class InternalError(Ffd2stepError):
    """An inconsistency inside ffd2step (a bug, never the user's input): exit 3."""


class OccError(Ffd2stepError):
    """Open CASCADE refused an operation (status codes become this)."""


class VerificationError(Ffd2stepError):
    """A round-trip check failed; ``failures`` lists what."""

    def __init__(self, message: str, failures: list[str] | None = None):
        super().__init__(message)
        self.failures = failures or []
