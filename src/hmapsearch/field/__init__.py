"""Field operations: a mission in physical units -> a plan a UAV ground station can load.

:mod:`.mission` reads the mission file, :mod:`.geomap` makes its map (one cell a footprint),
:mod:`.plan` plans the sortie against the density alone and rates it (probability of success
over time), :mod:`.replan` updates the density with the tracks actually flown, :mod:`.outputs`
writes GeoJSON, KML, QGroundControl ``.plan`` files, GeoTIFF, NetCDF, CSV and figures. The GIS
parts need the ``geo`` extra, KML the ``field`` extra.
"""
