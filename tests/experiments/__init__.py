"""Run directories, sweeps, figures and tables, the command line, and faults on the way."""
