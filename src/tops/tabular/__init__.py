"""Exact tools for small finite MDPs (``exact``: occupancy, values, moments; ``optimize``: the global
optimum, the exact TOPS, global TOPS and MVPI iterations), and the finite MDPs and their Gymnasium env (``mdps``). Nothing
here trains an agent: the checks that do live in ``tops.verify``.
"""

from .exact import (  # noqa: F401
    validate_mdp,
    occupancy,
    reward_moments,
    j_lambda,
    q_values,
    augmented_q,
    second_moment_q,
    return_moments,
    episode_return_moments,
)
from .optimize import (  # noqa: F401
    ENUMERATE_LIMIT,
    exact_frontier,
    deterministic_policies,
    j_y,
    augmented_optimum,
    optimum,
    exact_tops,
    exact_global_tops,
    exact_mvpi,
    normalized_gap,
)
from .mdps import (  # noqa: F401
    RISK_CHAIN_ID,
    random_mdp,
    risk_chain,
    TabularMDPEnv,
    make_env_fn,
    risk_chain_env,
)

__all__ = [
    "ENUMERATE_LIMIT",
    "validate_mdp",
    "occupancy",
    "reward_moments",
    "j_lambda",
    "q_values",
    "augmented_q",
    "second_moment_q",
    "return_moments",
    "episode_return_moments",
    "exact_frontier",
    "deterministic_policies",
    "j_y",
    "augmented_optimum",
    "optimum",
    "exact_tops",
    "exact_global_tops",
    "exact_mvpi",
    "normalized_gap",
    "RISK_CHAIN_ID",
    "random_mdp",
    "risk_chain",
    "TabularMDPEnv",
    "make_env_fn",
    "risk_chain_env",
]
