"""A scenario file to a runnable setup: map kinds by name (``mapkinds``), the configuration
sections (``sections``), TOML scenarios with their variants, sweeps and digest (``scenario``),
the one bridge to the model (``assemble``), and the shipped scenarios by name (``catalog``)."""
