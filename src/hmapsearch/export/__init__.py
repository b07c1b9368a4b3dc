"""Mission files for ground stations and GIS: QGroundControl ``.plan`` (JSON) and KML."""
