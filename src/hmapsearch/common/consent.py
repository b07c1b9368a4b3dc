"""The user's consent to run the code a scenario names (``planner.module``): given by
``--allow-code``, by ``HMAPSEARCH_ALLOW_CODE=1`` or by :func:`allow_code`, per process.

A module of its own, importing nothing, so that the command line can hold the consent without
importing the planners (:mod:`hmapsearch.planners.registry` re-exports it).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

#: Set to ``1`` to let scenarios run the planner modules they name (as ``--allow-code`` does).
ALLOW_CODE_ENV = "HMAPSEARCH_ALLOW_CODE"
_ALLOW_CODE = [False]


def allow_code(allowed: bool = True) -> None:
    """Let (or stop letting) scenarios import the planner modules they name, in this process.

    Code named in a scenario runs only with this consent, given by ``--allow-code`` on the
    command line, by ``HMAPSEARCH_ALLOW_CODE=1``, or by calling this function.
    """
    _ALLOW_CODE[0] = bool(allowed)


@contextlib.contextmanager
def consent(allowed: bool) -> Iterator[None]:
    """Within the block, the consent of :func:`allow_code` is given when ``allowed`` (as a task
    carries it to a worker process); afterwards it is what it was."""
    before = _ALLOW_CODE[0]
    _ALLOW_CODE[0] = before or bool(allowed)
    try:
        yield
    finally:
        _ALLOW_CODE[0] = before


def code_allowed() -> bool:
    """Whether scenarios may import the planner modules they name (see :func:`allow_code`)."""
    env = os.environ.get(ALLOW_CODE_ENV, "").strip().lower()
    return _ALLOW_CODE[0] or env in ("1", "true", "yes")
