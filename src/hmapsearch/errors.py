"""Errors raised by hmapsearch.

Every error a user can provoke with bad input is a :class:`HmapsearchError` (a ``ValueError``)
whose message names the field and the bad value, so the command line can print it on one line.
"""

from __future__ import annotations


class HmapsearchError(ValueError):
    """Bad input: the message names the field and the value."""


class StabilityError(HmapsearchError):
    """An explicit time step that would make the FTCS scheme unstable (``strict=True``)."""


class ZeroMassError(HmapsearchError):
    """The density has no mass left on hospitable cells, so it cannot be normalised."""
