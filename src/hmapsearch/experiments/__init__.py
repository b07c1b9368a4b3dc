"""Monte Carlo experiments: process pools and Dask (``backends``), the SQLite store
(``store``), per-trial records (``records``), paired statistics and the paper's conclusions
(``stats``, ``trends``, ``checks``), the runner (``experiment``), the named studies and
``reproduce`` (``studies``, ``reproduce``, ``particle_results``, ``comms_results``), the
results check (``results``) and the particle-count study (``particle_count``)."""
