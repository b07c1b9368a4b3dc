"""Times of a field mission: ISO 8601 with a zone in, ISO 8601 UTC with a ``Z`` out."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from hmapsearch.errors import HmapsearchError


def parse_time(text: Any, name: str) -> datetime:
    """An ISO 8601 time with a zone (``Z`` or ``+hh:mm``), or ``now``, as an aware datetime."""
    if text == "now":
        return datetime.now(UTC).replace(microsecond=0)
    if not isinstance(text, str):
        raise HmapsearchError(f"{name} must be an ISO 8601 time such as "
                              f"'2024-06-01T10:00:00Z', got {text!r}")
    try:
        t = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise HmapsearchError(f"{name} must be an ISO 8601 time such as "
                              f"'2024-06-01T10:00:00Z', got {text!r}") from None
    if t.tzinfo is None:
        raise HmapsearchError(f"{name} {text!r} has no time zone: add 'Z' for UTC or '+hh:mm'")
    return t.astimezone(UTC)


def iso(t: datetime) -> str:
    """``t`` as ISO 8601 UTC with a ``Z``."""
    return t.astimezone(UTC).isoformat().replace("+00:00", "Z")
