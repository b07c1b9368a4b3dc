"""The mission's ``[segments]`` table: the named areas a search manager keeps numbers for.

.. code-block:: toml

    [segments]
    file = "segments.geojson"   # polygons (GeoJSON, or GeoPackage with the geo extra)
    name_field = "name"         # the field holding each segment's name
    # or, without a file, an automatic split of the map:
    split = "grid"              # "grid": squares of size_m; "roads": areas bounded by roads
    size_m = 500                # grid: the side of a square (default: the map in 4 x 4)

Without a ``[segments]`` table the map is split into a 4 x 4 grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hmapsearch.common.validate import choice, number
from hmapsearch.errors import HmapsearchError

SPLITS = ("grid", "roads")
#: The largest grid segment (m), 1000 km: a map of a search is smaller (a larger square is
#: the whole map).
MAX_SIZE_M = 1_000_000.0


@dataclass(frozen=True, kw_only=True, slots=True)
class SegmentsSpec:
    """Segments of the search area (``segments.csv``, the map's outlines).

    Attributes:
        file: A polygon file (GeoJSON, GeoPackage), relative to the mission; one segment per
            polygon, named by ``name_field``.
        name_field: The field of ``file`` that names each segment.
        split: Without ``file``: ``grid`` (squares of ``size_m``) or ``roads`` (the areas
            the roads bound, each road cell joined to its largest neighbour).
        size_m: Side of a grid segment; default a quarter of the map's longer side (rounded up
            to whole cells).
    """

    file: str | None = field(default=None, metadata={"unit": "", "eq": ""})
    name_field: str = field(default="name", metadata={"unit": "", "eq": ""})
    split: str = field(default="grid", metadata={"unit": "", "eq": ""})
    size_m: float | None = field(default=None, metadata={"unit": "m", "eq": ""})

    def __post_init__(self) -> None:
        _text(self.file, "segments.file", optional=True)
        _text(self.name_field, "segments.name_field")
        choice(self.split, "segments.split", SPLITS)
        if self.size_m is not None:
            number(self.size_m, "segments.size_m", lo=0, lo_open=True, hi=MAX_SIZE_M)
            if self.split != "grid":
                raise HmapsearchError(f"segments.size_m applies to split = 'grid', got split "
                                      f"= {self.split!r}")
        if self.file is not None and self.size_m is not None:
            raise HmapsearchError("segments: give file or size_m, not both (size_m = "
                                  f"{self.size_m!r} with file = {self.file!r})")


def _text(value: Any, name: str, optional: bool = False) -> None:
    if (value is None and optional) or (isinstance(value, str) and value.strip()):
        return
    raise HmapsearchError(f"{name} must be a non-empty string, got {value!r}")
