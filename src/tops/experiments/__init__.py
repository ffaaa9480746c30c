"""Experiments around the library: one run as a run directory (``run``), sweeps of runs and their
presets (``sweep``), figures and tables (``plot``, ``aggregate``) and the benchmark (``bench``)."""
