"""Tasks where risk matters by construction, registered with Gymnasium on ``import tops``.

Like any third-party env package, importing ``tops`` registers its ids, so ``gym.make`` finds them
in anyone's Gymnasium code (SB3, CleanRL scripts, a notebook); ``gym.make("tops:tops/...")`` imports
tops itself first. Entry points are strings, so nothing is built (and MuJoCo is not imported)
until an env is made.

==================================  ==========================================================
``tops/RiskChain-v0``               4-state chain: a fair coin or a sure loss (``tops.tabular.risk_chain``)
``tops/RandomMDP-v0``               random finite MDP number ``instance`` (``tops.tabular.random_mdp``),
                                    restarts at rate 1 - gamma: exact optimum for every lam
``tops/GuardedMaze-v0``             grid maze: short path through a rare-disaster zone, long safe path
                                    (``tops.tasks.maze``)
``tops/NoisyInvertedPendulum-v0``   InvertedPendulum-v5; cart right of x = 0.01 pays +1 with N(0, 2^2)
                                    noise (``tops.tasks.noisy_mujoco``)
``tops/NoisyHalfCheetah-v0``        HalfCheetah-v5; forward speed above 0.5 m/s adds N(0, 4^2) noise
``tops/Portfolio-v0``               four asset classes, i.i.d. normal returns: the exact optimum is
                                    the Markowitz portfolio (``tops.tasks.portfolio``)
``tops/RegimePortfolio-v0``         bull / bear / calm Markov regimes, observed: exact optimum
                                    couples the regimes (``tops.tasks.markowitz``)
``tops/CostlyPortfolio-v0``         i.i.d. returns with a cost on turnover; holdings observed
``tops/NoisyGain-v0``               one state, reward a (1 + N(0, 1)): both mean-variance optima in
                                    closed form (``tops.tasks.noisy_gain``)
==================================  ==========================================================
"""

from __future__ import annotations

import gymnasium as gym

from ..tabular.mdps import RANDOM_MDP_ID, RISK_CHAIN_ID

GUARDED_MAZE_ID = "tops/GuardedMaze-v0"
NOISY_PENDULUM_ID = "tops/NoisyInvertedPendulum-v0"
NOISY_CHEETAH_ID = "tops/NoisyHalfCheetah-v0"
PORTFOLIO_ID = "tops/Portfolio-v0"
REGIME_PORTFOLIO_ID = "tops/RegimePortfolio-v0"
COSTLY_PORTFOLIO_ID = "tops/CostlyPortfolio-v0"
NOISY_GAIN_ID = "tops/NoisyGain-v0"

# id -> (entry point, registration keywords)
TASKS: dict[str, tuple[str, dict]] = {
    RISK_CHAIN_ID: ("tops.tabular.mdps:risk_chain_env", {"kwargs": {"gamma": 0.9}}),
    RANDOM_MDP_ID: ("tops.tabular.mdps:random_mdp_env", {}),
    GUARDED_MAZE_ID: ("tops.tasks.maze:guarded_maze_env", {}),
    NOISY_PENDULUM_ID: ("tops.tasks.noisy_mujoco:NoisyInvertedPendulumEnv", {"max_episode_steps": 1000}),
    NOISY_CHEETAH_ID: ("tops.tasks.noisy_mujoco:NoisyHalfCheetahEnv", {"max_episode_steps": 1000}),
    # the portfolio envs cut their own episodes at ``horizon`` (a keyword), so no TimeLimit
    PORTFOLIO_ID: ("tops.tasks.portfolio:PortfolioEnv", {}),
    REGIME_PORTFOLIO_ID: ("tops.tasks.portfolio:RegimePortfolioEnv", {}),
    COSTLY_PORTFOLIO_ID: ("tops.tasks.portfolio:CostlyPortfolioEnv", {}),
    NOISY_GAIN_ID: ("tops.tasks.noisy_gain:NoisyGainEnv", {}),  # it truncates its own episodes
}


def register_tasks() -> None:
    """Register every id of ``TASKS`` with Gymnasium; ids already registered are left alone."""
    for env_id, (entry_point, kw) in TASKS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, **kw)


__all__ = ["COSTLY_PORTFOLIO_ID", "RANDOM_MDP_ID", "GUARDED_MAZE_ID", "NOISY_CHEETAH_ID", "NOISY_GAIN_ID", "NOISY_PENDULUM_ID", "PORTFOLIO_ID",
           "REGIME_PORTFOLIO_ID", "RISK_CHAIN_ID", "TASKS", "register_tasks"]
