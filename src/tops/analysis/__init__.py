"""Reading finished runs into figures and tables: learning curves and final tables (``plot``,
``curves``), normalised scores across tasks (``aggregate``), mean-variance frontiers
(``frontier``), paired comparisons at one step (``paired``) and the statistics under them
(``stats``: Welch's t, permutation tests, Holm, Hedges' g with BCa intervals, power)."""
