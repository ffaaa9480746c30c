"""The tests of tops: unit/ (pieces, against exact answers and references), learning/ (what the
algorithms learn), experiments/ (run directories, sweeps, figures, the CLI, faults)."""
