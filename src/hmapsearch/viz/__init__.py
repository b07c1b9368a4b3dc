"""Figures: maps, densities and search maps (``plot``), particle clouds (``plot_cloud``), and
the search animation drawn by updating artists (``animation``)."""
