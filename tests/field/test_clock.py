"""The mission's clock: ISO 8601 times with a zone, within the years a sortie's clock can run."""

import re
from datetime import UTC, datetime

import pytest

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.clock import YEARS, parse_time


def test_a_time_with_its_zone_is_read_as_utc():
    assert parse_time("2024-06-01T12:00:00+02:00", "t") == datetime(2024, 6, 1, 10, tzinfo=UTC)


@pytest.mark.parametrize("text", [
    "9999-12-31T23:59:59Z",        # the sortie's clock would run past the calendar's end
    "0001-01-01T00:10:00+14:00",   # UTC is before the year 1: the conversion overflowed
    "9999-12-31T23:59:59-01:00",
    "1899-12-31T23:59:59Z",
])
def test_a_time_near_the_calendars_ends_is_one_line_naming_the_field(text):
    with pytest.raises(HmapsearchError, match=rf"uavs.launch_time must be a time in the years "
                       rf"{YEARS[0]} to {YEARS[1]} \(UTC\), got '{re.escape(text)}'"):
        parse_time(text, "uavs.launch_time")
