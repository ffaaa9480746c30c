"""Pieces against exact answers and references: the objective, the tabular oracle, the kernels,
critics, sampler, threads, the envpool backend and the public agent API."""
