r"""Hospitability maps (paper eqs. 7, 11 and 13).

A hospitability map ``H`` gives each cell a weight ``>= 0`` for the target to move there. The
synthetic maps of the paper's Fig. 1 are binary road maps (eq. 11): ``c`` on the roads, ``0``
elsewhere. :class:`HospitabilityMap` validates itself and may carry the road network it was built
from (junction and road directions), which the simulated target uses to drive along the roads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hmapsearch.errors import HmapsearchError
from hmapsearch.grid import Grid

#: The largest hospitability a map may hold: the density's sums over the cells stay finite.
MAX_H = 1e100


@dataclass(frozen=True, kw_only=True, slots=True)
class RoadNetwork:
    """The roads a synthetic map was drawn from.

    Args:
        junction: World ``(x, y)`` of the point where the roads meet.
        angles: Directions of the road arms leaving the junction, in degrees (counter-clockwise
            from ``+x1``). A straight road through the junction gives two arms.
        width: Road width in cells.
    """

    junction: tuple[float, float]
    angles: tuple[float, ...]
    width: float


def validate_hmap_array(values: object, shape: tuple[int, int] | None = None,
                        name: str = "hmap") -> np.ndarray:
    """Check that ``values`` is a usable hospitability map and return it as float64.

    Raises:
        HmapsearchError: not 2-D, wrong shape, NaN or infinite, negative, above
            :data:`MAX_H`, or no positive cell.
    """
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 2:
        raise HmapsearchError(f"{name} must be a 2-D array, got shape {arr.shape}")
    if shape is not None and arr.shape != tuple(shape):
        raise HmapsearchError(f"{name} has shape {arr.shape}, expected {tuple(shape)}")
    finite = np.isfinite(arr)
    if not finite.all():
        r, c = np.argwhere(~finite)[0]
        raise HmapsearchError(
            f"{name} must be finite: {np.count_nonzero(~finite)} cell(s) are NaN or infinite, "
            f"first at (row {r}, col {c}) = {arr[r, c]!r}"
        )
    if (arr < 0).any():
        r, c = np.argwhere(arr < 0)[0]
        raise HmapsearchError(
            f"{name} must be >= 0: {np.count_nonzero(arr < 0)} cell(s) are negative, "
            f"first at (row {r}, col {c}) = {arr[r, c]!r}"
        )
    if (arr > MAX_H).any():
        r, c = np.argwhere(arr > MAX_H)[0]
        raise HmapsearchError(
            f"{name} must be <= {MAX_H:g}: {np.count_nonzero(arr > MAX_H)} cell(s) are larger, "
            f"first at (row {r}, col {c}) = {arr[r, c]!r} (larger values overflow the density's "
            "sums over the cells)"
        )
    if not (arr > 0).any():
        raise HmapsearchError(f"{name} has no positive cell: the target could be nowhere")
    return arr


@dataclass(frozen=True, kw_only=True, slots=True)
class HospitabilityMap:
    """A validated hospitability map on a grid.

    Args:
        values: ``(ny, nx)`` array of weights, finite and ``>= 0`` with some positive cell. Stored
            as a read-only float64 copy.
        grid: The grid; by default unit cells of the array's shape.
        roads: The road network the map was drawn from, if any.
    """

    values: np.ndarray
    grid: Grid = None  # type: ignore[assignment]
    roads: RoadNetwork | None = None
    _c: float = field(init=False, repr=False, default=0.0)

    def __post_init__(self) -> None:
        grid = self.grid
        shape = grid.shape if grid is not None else None
        arr = validate_hmap_array(self.values, shape).copy()
        arr.setflags(write=False)
        object.__setattr__(self, "values", arr)
        if grid is None:
            object.__setattr__(self, "grid", Grid(nx=arr.shape[1], ny=arr.shape[0]))
        object.__setattr__(self, "_c", float(arr.max()))

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape  # type: ignore[return-value]

    @property
    def c(self) -> float:
        """The magnitude of hospitability: the largest value of the map (eq. 11's ``c``)."""
        return self._c



def as_array(hmap: HospitabilityMap | np.ndarray, shape: tuple[int, int] | None = None
             ) -> np.ndarray:
    """The values of a map given as :class:`HospitabilityMap` or as a plain array, validated."""
    if isinstance(hmap, HospitabilityMap):
        if shape is not None and hmap.shape != tuple(shape):
            raise HmapsearchError(f"hmap has shape {hmap.shape}, expected {tuple(shape)}")
        return hmap.values
    return validate_hmap_array(hmap, shape)


def _road_mask(grid: Grid, centre: tuple[float, float], angles_deg: tuple[float, ...],
               width: float, spacing: float | None = None) -> np.ndarray:
    """Cells on straight roads of ``width`` cells through ``centre`` at the given angles.

    A cell is on a road when its centre lies in the band ``-w·t/2 <= d < w·t/2`` around the
    road's axis, ``d`` the signed distance in cells and ``t = |cos a| + |sin a|`` for a road at
    angle ``a``. ``t`` is 1 for an axis-aligned road (exactly ``w`` cells wide) and makes oblique
    roads 4-connected (a digital "standard" line), so that the 4-neighbour diffusion stencil can
    carry mass along them.
    """
    x, y = grid.centres()
    x = (x - centre[0]) / grid.dx
    y = (y - centre[1]) / grid.dy
    mask = np.zeros(grid.shape, dtype=bool)
    for a in angles_deg:
        t = math.radians(a)
        nx_, ny_ = -math.sin(t), math.cos(t)
        if nx_ < -1e-12 or (abs(nx_) <= 1e-12 and ny_ < 0):  # one orientation for every road
            nx_, ny_ = -nx_, -ny_
        thick = width * (abs(nx_) + abs(ny_))
        d = x * nx_ + y * ny_
        if spacing is not None:
            d = d - np.floor(d / spacing + 0.5) * spacing
        d = np.round(d, 12)  # keep cells exactly on a band edge on a fixed side
        mask |= (d >= -thick / 2) & (d < thick / 2)
    return mask


def _check_synthetic(n: int, width: float, c: float) -> None:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 3:
        raise HmapsearchError(f"n must be an integer >= 3, got {n!r}")
    if not isinstance(width, (int, float)) or not math.isfinite(width) or not 0 < width <= n:
        raise HmapsearchError(f"width must be a number in (0, n={n}], got {width!r}")
    if (isinstance(c, bool) or not isinstance(c, (int, float, np.integer, np.floating))
            or not 0 < c <= MAX_H):
        raise HmapsearchError(f"map.c must be a number in (0, {MAX_H:g}], got {c!r} (larger "
                              "values overflow the density's sums over the cells)")


def _on_roads(mask: np.ndarray, width: float, c: float) -> np.ndarray:
    """``c`` on the road cells, 0 elsewhere; roads too narrow to cover a cell are refused."""
    if not mask.any():
        raise HmapsearchError(f"map.width = {width!r} is too narrow: the roads cover no cell of "
                              "the map (a road covers the cells whose centre lies within half "
                              "its width of its axis; width 1 covers a row of cells)")
    return np.where(mask, float(c), 0.0)


def _centre(n: int, width: float) -> tuple[float, float]:
    """The junction point: the map's centre, moved half a cell when needed so that a road of
    whole cells lies symmetrically about its axis (a cell centre for odd ``n - width``)."""
    c = n / 2
    if float(width).is_integer() and (n - int(width)) % 2 == 1:
        c += 0.5
    return (c, c)


def cross(n: int, width: float = 1, *, c: float = 1.0) -> HospitabilityMap:
    """Fig. 1a: two roads crossing at the centre of an ``n x n`` map, ``width`` cells wide.

    Args:
        n: Map size in cells.
        width: Road width in cells.
        c: Hospitability on the roads (eq. 11); ``0`` elsewhere.
    """
    _check_synthetic(n, width, c)
    grid = Grid.square(n)
    centre = _centre(n, width)
    angles = (0.0, 90.0)
    mask = _road_mask(grid, centre, angles, width)
    roads = RoadNetwork(junction=centre, angles=(0.0, 90.0, 180.0, 270.0), width=float(width))
    return HospitabilityMap(values=_on_roads(mask, width, c), grid=grid, roads=roads)


def _check_angles(angles) -> None:
    """Road directions must be finite numbers of degrees (a NaN road covers no cell)."""
    for i, a in enumerate(angles):
        if isinstance(a, bool) or not isinstance(a, (int, float, np.integer, np.floating)) \
                or not math.isfinite(a):
            raise HmapsearchError(f"angles[{i}] must be a finite number of degrees, got {a!r}")


def three_roads(n: int, width: float = 1, *,
                angles: tuple[float, float, float] = (0.0, 60.0, 120.0),
                c: float = 1.0) -> HospitabilityMap:
    """Fig. 1b: three straight roads through one junction at the centre of an ``n x n`` map.

    Args:
        n: Map size in cells.
        width: Road width in cells.
        angles: Directions of the three roads in degrees.
        c: Hospitability on the roads (eq. 11); ``0`` elsewhere.
    """
    _check_synthetic(n, width, c)
    if len(angles) != 3:
        raise HmapsearchError(f"three_roads takes three angles, got {angles!r}")
    _check_angles(angles)
    grid = Grid.square(n)
    centre = _centre(n, width)
    mask = _road_mask(grid, centre, tuple(angles), width)
    arms = tuple(sorted({(a % 360.0) for a in angles} | {((a + 180.0) % 360.0) for a in angles}))
    roads = RoadNetwork(junction=centre, angles=arms, width=float(width))
    return HospitabilityMap(values=_on_roads(mask, width, c), grid=grid, roads=roads)


#: Cells between parallel roads of :func:`road_network` (the paper maps' size, so that a
#: 56-cell network is Fig. 1b).
ROAD_SPACING = 56


def road_network(n: int, width: float = 1, *,
                 angles: tuple[float, ...] = (0.0, 60.0, 120.0),
                 c: float = 1.0) -> HospitabilityMap:
    """A road network that grows with the map: the roads of :func:`three_roads` repeated every
    :data:`ROAD_SPACING` cells across each of them, over an ``n x n`` map. With the angles 0°,
    60° and 120° every three roads meet at the junctions of a triangular lattice (the roads of
    one hexagon of junctions around the centre); the map's central junction is the one the
    target starts at, and at ``n <= 56`` the map is :func:`three_roads`' to the cell.

    Args:
        n: Map size in cells.
        width: Road width in cells.
        angles: Directions of the road families in degrees.
        c: Hospitability on the roads (eq. 11); ``0`` elsewhere.
    """
    _check_synthetic(n, width, c)
    if not angles:
        raise HmapsearchError("road_network takes at least one angle, got none")
    _check_angles(angles)
    grid = Grid.square(n)
    centre = _centre(n, width)
    mask = _road_mask(grid, centre, tuple(angles), width, spacing=float(ROAD_SPACING))
    arms = tuple(sorted({(a % 360.0) for a in angles} | {((a + 180.0) % 360.0) for a in angles}))
    roads = RoadNetwork(junction=centre, angles=arms, width=float(width))
    return HospitabilityMap(values=_on_roads(mask, width, c), grid=grid, roads=roads)


def time_varying(hmap: HospitabilityMap | np.ndarray, sensed: np.ndarray,
                 eps: float | None = None) -> np.ndarray:
    r"""The time-varying map ``Mv(k)`` of eq. 13.

    .. math:: M_v(k) = \begin{cases} \min(\varepsilon, H) & \text{sensed, no target} \\
              H & \text{elsewhere} \end{cases}

    The paper sets the sensed cells to ``ε``; taking ``min(ε, H)`` is the same on every road cell
    and keeps cells with ``H = 0`` at zero, so a look never puts mass off the roads.

    Args:
        hmap: The static map ``H``.
        sensed: Boolean mask of the cells sensed at step ``k`` that showed no target.
        eps: The reduced value ``ε``; default ``1e-3 · max(H)``.
    """
    h = as_array(hmap)
    sensed = np.asarray(sensed, dtype=bool)
    if sensed.shape != h.shape:
        raise HmapsearchError(f"sensed mask has shape {sensed.shape}, expected {h.shape}")
    if eps is None:
        eps = 1e-3 * float(h.max())
    if not math.isfinite(eps) or eps <= 0:
        raise HmapsearchError(f"eps must be a finite number > 0, got {eps!r}")
    return np.where(sensed, np.minimum(h, eps), h)
