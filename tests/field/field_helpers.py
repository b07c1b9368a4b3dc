"""Missions for the field tests: one straight road (geo path), the paper's map on the globe."""

import json
from pathlib import Path

ROAD_W, ROAD_E, ROAD_LAT = 25.000, 25.012, 61.000  # about 650 m of road, west to east
LAUNCH_TIME = "2024-06-01T10:00:00Z"


def write_road(folder: Path) -> Path:
    """A layers file with a single straight road (GeoJSON) and nothing else: H > 0 only on it."""
    road = {"type": "FeatureCollection", "features": [{
        "type": "Feature", "properties": {"highway": "residential"},
        "geometry": {"type": "LineString",
                     "coordinates": [[ROAD_W, ROAD_LAT], [ROAD_E, ROAD_LAT]]}}]}
    (folder / "road.geojson").write_text(json.dumps(road), encoding="utf-8")
    layers = folder / "layers.toml"
    layers.write_text('[grid]\ncrs = "auto"\ncell = 10.0\nmargin = 200.0\n'
                      '[roads]\nfile = "road.geojson"\n[combine]\noffroad = false\n',
                      encoding="utf-8")
    return layers


def road_mission(folder: Path, *, extra: str = "", uavs: str = "", target: str = "",
                 sighting: str = "") -> Path:
    """A mission on the straight road: the walker cannot have left the segment."""
    write_road(folder)
    text = f"""
name = "road"
[sighting]
lonlat = [{(ROAD_W + ROAD_E) / 2}, {ROAD_LAT}]
{sighting or 'minutes_ago = 5'}
sigma_m = 40
[target]
{target or 'speed_kmh = [0, 3]'}
motion = "road"
[map]
layers = "layers.toml"
[uavs]
{uavs or f'launch = [[{ROAD_W - 0.001}, {ROAD_LAT}]]'}
speed_ms = 10
altitude_m = 30
footprint_m = 25
endurance_min = 4
launch_time = "{LAUNCH_TIME}"
{extra}
"""
    path = folder / "mission.toml"
    path.write_text(text, encoding="utf-8")
    return path


SYNTH = """
name = "synth"
[sighting]
lonlat = [25.6900, 61.0010]
time = "2024-06-01T09:50:00Z"
sigma_m = 50
[target]
speed_kmh = [3, 5]
motion = "road"
[map]
scenario = "paper/table1"
origin_lonlat = [25.64, 60.976]
[uavs]
launch = [[25.642, 60.977], [25.740, 61.025]]
speed_ms = 20
altitude_m = 120
footprint_m = 100
endurance_min = 14
launch_time = "2024-06-01T10:00:00Z"
"""
