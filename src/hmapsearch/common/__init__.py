"""What every layer above uses: checks of values and TOML (``validate``), atomic files
(``outputs``), names and labels (``names``), the user's consent to run a scenario's code
(``consent``), Numba's compile cache (``jitcache``), and resource limits and the checks of
planners' answers (``guards``)."""
