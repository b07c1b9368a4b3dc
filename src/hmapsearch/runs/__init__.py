"""One trial's outputs and the demos: ``run`` (``runner``), ``demo`` and the worked example on
OpenStreetMap roads (``demo``, ``demo_geo``), and the particle-cloud figure (``cloud_figure``)."""
