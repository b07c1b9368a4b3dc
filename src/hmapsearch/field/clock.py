"""Times of a field mission: ISO 8601 with a zone in, ISO 8601 UTC with a ``Z`` out."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from hmapsearch.errors import HmapsearchError

#: The years a mission's times may lie in (UTC): far from the calendar's ends, so that the
#: sortie's clock (launch + endurance, a re-plan's times) never runs past them.
YEARS = (1900, 2999)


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
    try:
        utc = t.astimezone(UTC)
    except OverflowError:  # the zone moves it past the calendar's ends
        utc = None
    if utc is None or not YEARS[0] <= utc.year <= YEARS[1]:
        raise HmapsearchError(f"{name} must be a time in the years {YEARS[0]} to {YEARS[1]} "
                              f"(UTC), got {text!r}")
    return utc


def iso(t: datetime) -> str:
    """``t`` as ISO 8601 UTC with a ``Z``."""
    return t.astimezone(UTC).isoformat().replace("+00:00", "Z")
