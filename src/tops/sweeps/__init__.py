"""Sweeps of runs: the sweep file and its expansion into runs (``spec``), running them on local
processes or a Ray cluster (``execute``), choosing the best settings and the second sweep at them
(``selection``), what a sweep costs (``budget``), how far it has come (``progress``), and the
named sweeps shipped with the package (``presets/``)."""
