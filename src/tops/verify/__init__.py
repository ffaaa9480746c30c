"""Agents and critics checked against exact answers on small finite MDPs (``tops.tabular``
computes the answers; this package trains what is checked): the global-optimality check of
``tops verify`` (``optimality``), critics against exact values and advantages (``critics``), and
exact global search and the sampled baselines against the exact optimum (``checks``)."""
