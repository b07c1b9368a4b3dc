"""Map kinds by name (``map.kind``): each kind owns the keys only it reads, its checks, how its
map is built, the size of its map before it is built (the memory estimate), the input files the
store's digest covers, and the georeference of its GIS outputs.

This is the one module that dispatches on ``map.kind``: elsewhere ``map_kind(m.kind)`` gives the
kind's object and its methods answer. A new kind is a subclass registered by name::

    class Ring(MapKind, name="ring"):
        keys = ("map.n", "map.width", "map.c")
        def build(self, m, base_dir):
            ...

The methods take the map section (:class:`hmapsearch.config.sections.MapConfig`) and the folder that
relative paths in it are read from (the scenario's ``base_dir``).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar

from hmapsearch.errors import HmapsearchError
from hmapsearch.hmap import HospitabilityMap

_KINDS: dict[str, MapKind] = {}


class MapKind:
    """Base class of the map kinds; ``name=`` registers a subclass.

    Attributes:
        name: The ``map.kind`` value.
        keys: The dotted keys this kind reads that not every kind reads (a scenario that gives
            one for a kind that does not list it is refused).
    """

    name: ClassVar[str] = ""
    keys: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, name: str | None = None, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if name is not None:
            if name in _KINDS:
                raise ValueError(f"a map kind named {name!r} is registered already")
            cls.name = name
            _KINDS[name] = cls()

    def check(self, m: Any) -> None:
        """Refuse values of ``m`` this kind cannot build a map from (the section's own checks
        have run)."""

    def shape(self, m: Any, base_dir: str) -> tuple[int, int] | None:
        """``(ny, nx)`` of the map without building it (``None``: known only once built)."""
        return None

    def size_field(self, m: Any) -> str:
        """The key and value that set the map's size, for a memory refusal."""
        return f"map.n = {m.n}"

    def build(self, m: Any, base_dir: str) -> HospitabilityMap:
        """The hospitability map."""
        raise NotImplementedError

    def input_files(self, m: Any, base_dir: str) -> Iterator[tuple[str, Path]]:
        """``(label, path)`` of every file the map is read from (for the store's digest); the
        label is the value as written, independent of where the scenario folder lies."""
        return iter(())

    def layers(self, m: Any, base_dir: str) -> Path | None:
        """The GIS layers file the map is built from (``None``: not built from layers)."""
        return None

    def georeference(self, m: Any, base_dir: str) -> Any:
        """The :class:`hmapsearch.terrain.build.TerrainMap` that places the map on the Earth,
        for the GIS outputs (``None``: the map has no place, and no GIS outputs)."""
        return None

    def last_known(self, m: Any, base_dir: str, grid: Any) -> tuple[float, float] | None:
        """The last sighting given in the map section, in world units (``None``: not given
        there)."""
        return None


class _Synthetic(MapKind):
    """The paper's synthetic maps: ``n x n`` cells, roads ``width`` cells wide."""

    keys = ("map.n", "map.width", "map.c")

    def shape(self, m: Any, base_dir: str) -> tuple[int, int]:
        return (m.n, m.n)


class Cross(_Synthetic, name="cross"):
    """Two roads crossing (Fig. 1a)."""

    def build(self, m: Any, base_dir: str) -> HospitabilityMap:
        from hmapsearch.hmap import cross

        return cross(m.n, m.width, c=m.c)


class ThreeRoads(_Synthetic, name="three_roads"):
    """Three roads through one junction at ``map.angles`` (Fig. 1b)."""

    keys = (*_Synthetic.keys, "map.angles")

    def check(self, m: Any) -> None:
        if len(m.angles) != 3:
            raise HmapsearchError(f"map.angles must hold 3 angles, got {list(m.angles)!r}")

    def build(self, m: Any, base_dir: str) -> HospitabilityMap:
        from hmapsearch.hmap import three_roads

        return three_roads(m.n, m.width, angles=tuple(m.angles), c=m.c)


class RoadNetworkKind(_Synthetic, name="road_network"):
    """A road network that grows with the map: Fig. 1b's roads at ``map.angles`` repeated every
    56 cells (:func:`hmapsearch.hmap.road_network`); 56 cells or fewer: Fig. 1b itself."""

    keys = (*_Synthetic.keys, "map.angles")

    def check(self, m: Any) -> None:
        if not m.angles:
            raise HmapsearchError("map.angles must hold at least one angle when map.kind = "
                                  "'road_network', got []")

    def build(self, m: Any, base_dir: str) -> HospitabilityMap:
        from hmapsearch.hmap import road_network

        return road_network(m.n, m.width, angles=tuple(m.angles), c=m.c)


class Array(MapKind, name="array"):
    """A ``.npy`` array of ``H`` (``map.file``, relative to the scenario)."""

    keys = ("map.file", "target.start_radius")

    def check(self, m: Any) -> None:
        if not m.file:
            raise HmapsearchError("map.file must name a .npy file when map.kind = 'array'")

    def shape(self, m: Any, base_dir: str) -> tuple[int, int]:
        from hmapsearch.common.guards import npy_shape

        path = Path(base_dir) / str(m.file)
        shape, _ = npy_shape(path, "map.file")
        if len(shape) != 2:
            raise HmapsearchError(f"map.file {path.name!r} must be a 2-D array, got shape "
                                  f"{shape}")
        return (int(shape[0]), int(shape[1]))

    def size_field(self, m: Any) -> str:
        return f"map.file {m.file!r}"

    def build(self, m: Any, base_dir: str) -> HospitabilityMap:
        import numpy as np

        from hmapsearch.hmap import validate_hmap_array

        path = Path(base_dir) / str(m.file)
        try:
            arr = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise HmapsearchError(f"map.file {str(path)!r}: cannot read a .npy array: "
                                  f"{exc}") from None
        return HospitabilityMap(values=validate_hmap_array(arr, name=f"map.file {path.name!r}"))

    def input_files(self, m: Any, base_dir: str) -> Iterator[tuple[str, Path]]:
        if m.file:
            yield f"map.file={m.file}", Path(base_dir) / m.file


class Terrain(MapKind, name="terrain"):
    """A map built from GIS layers (``map.layers``; needs the geo extra)."""

    keys = ("map.layers", "map.last_known_lonlat", "map.last_known_xy", "map.start_time",
            "map.step_seconds", "target.start_radius")

    def check(self, m: Any) -> None:
        if not m.layers:
            raise HmapsearchError("map.layers must name a layers file when map.kind = 'terrain'")

    def size_field(self, m: Any) -> str:
        return f"map.layers {m.layers!r}"

    def build(self, m: Any, base_dir: str) -> HospitabilityMap:
        return self.georeference(m, base_dir).hmap

    def input_files(self, m: Any, base_dir: str) -> Iterator[tuple[str, Path]]:
        if not m.layers:
            return
        layers = Path(base_dir) / m.layers
        yield f"map.layers={m.layers}", layers
        if layers.is_file():
            from hmapsearch.terrain.config import load_layers

            cfg = load_layers(layers)
            for what in ("roads", "landcover", "dem", "water"):
                spec = getattr(cfg, what)
                if spec is not None:
                    yield f"{what}.file={spec.file}", cfg.path(spec.file)

    def layers(self, m: Any, base_dir: str) -> Path:
        return Path(base_dir) / str(m.layers)

    def georeference(self, m: Any, base_dir: str) -> Any:
        """The terrain map of the layers file (cached by path and modification time)."""
        from hmapsearch.terrain import require_geo

        require_geo("map.kind = 'terrain'")
        from hmapsearch.terrain.build import build_terrain_file

        return build_terrain_file(self.layers(m, base_dir))

    def last_known(self, m: Any, base_dir: str, grid: Any) -> tuple[float, float] | None:
        if m.last_known_lonlat is None and m.last_known_xy is None:
            return None
        tm = self.georeference(m, base_dir)
        if m.last_known_lonlat is not None:
            col, row = tm.lonlat_to_cell(*m.last_known_lonlat)
            given = f"map.last_known_lonlat {list(m.last_known_lonlat)!r}"
        else:
            col, row = tm.xy_to_cell(*m.last_known_xy)
            given = f"map.last_known_xy {list(m.last_known_xy)!r}"
        if not grid.contains(col, row):
            e = [round(v, 1) for v in tm.extent]
            raise HmapsearchError(f"{given} lies outside the map's extent {e} (grid CRS)")
        return (col, row)


# ---------------------------------------------------------------------------- the registry
def map_kind_names() -> tuple[str, ...]:
    """The registered kinds, in the order they were registered."""
    return tuple(_KINDS)


def map_kind(name: str) -> MapKind:
    """The kind registered as ``name``.

    Raises:
        HmapsearchError: an unknown kind (the message lists the known ones).
    """
    kind = _KINDS.get(name) if isinstance(name, str) else None
    if kind is None:
        raise HmapsearchError(f"map.kind must be one of {', '.join(_KINDS)}; got {name!r}")
    return kind


def kind_only() -> dict[str, tuple[str, ...]]:
    """Keys that only some kinds read, and the kinds that read each (registration order)."""
    out: dict[str, list[str]] = {}
    for name, kind in _KINDS.items():
        for key in kind.keys:
            out.setdefault(key, []).append(name)
    return {k: tuple(v) for k, v in out.items()}


def check_map_memory(m: Any, base_dir: str, vehicles: int, beliefs: int = 0) -> None:
    """Refuse a map that one trial could not hold in memory, before it is built (``beliefs``:
    bytes per cell of the vehicles' own beliefs, with ``[comms]``)."""
    from hmapsearch.common.guards import check_memory, trial_bytes

    shape = map_kind(m.kind).shape(m, base_dir)
    if shape is None:
        return
    ny, nx = shape
    check_memory(trial_bytes(ny, nx, vehicles) + ny * nx * beliefs,
                 f"{map_kind(m.kind).size_field(m)}: one trial on a {nx} x {ny} map",
                 "use a smaller map")
