"""The guarded maze: a short path to the goal through a zone that, rarely, costs a disaster; a
long path around it that is safe. A finite MDP, so ``tops.tabular`` gives its optimum per lam.

Layout (``#`` wall, ``S`` start, ``Z`` guard zone, ``G`` goal)::

    . . . . . . .
    . # # # # # .
    S . . Z . . G

Actions 0-3 move up, right, down, left; a move into a wall or off the grid stays put. The goal is
absorbing and pays ``goal_reward`` on every step spent there (arriving included); every other step
pays 0. Entering ``Z`` gets the agent caught with probability ``catch_prob``: it then spends one
step in the caught state (its own observation, the last index), which pays ``-penalty`` whatever
it does, and is put back on ``Z``. The short path (right x6) reaches the goal in 6 steps, the long
one (up x2, right x6, down x2) in 10.

With the defaults (``catch_prob`` 5%, ``penalty`` 20, ``goal_reward`` 1, gamma 0.95, episodes
restarting from ``S`` at rate ``1 - gamma`` as in ``TabularMDPEnv``) the exact optimum of
``J_lam = E[R] - lam Var(R)`` under ``sigma_pi`` takes the short path for lam below 0.114, the
long path from there to 2.70, and beyond that stays away from the goal altogether (a constant
reward has no variance: reward volatility also penalises good surprises). Short path:
``E[R] = 0.729``, ``Var(R) = 1.098``; long path: 0.630, 0.233; staying away: 0, 0.
"""

from __future__ import annotations

import numpy as np

from ..objective import check_gamma
from ..tabular.mdps import TabularMDPEnv

LAYOUT = (
    ".......",
    ".#####.",
    "S..Z..G",
)
MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))  # up, right, down, left
ACTION_NAMES = ("up", "right", "down", "left")


def _cells(layout: tuple[str, ...]) -> list[tuple[int, int]]:
    return [(i, j) for i, row in enumerate(layout) for j, c in enumerate(row) if c != "#"]


def guarded_maze(
    catch_prob: float = 0.05, penalty: float = 20.0, goal_reward: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The maze as ``(P, R, mu0)``: states are the open cells in row-major order, then the caught
    state (``cell_index`` maps a cell to its state)."""
    if not 0.0 <= float(catch_prob) <= 1.0:
        raise ValueError(f"catch_prob must be a probability in [0, 1], got {catch_prob!r}")
    for name, v in (("penalty", penalty), ("goal_reward", goal_reward)):
        if not np.isfinite(float(v)):
            raise ValueError(f"{name} must be a finite number, got {v!r}")
    cells = _cells(LAYOUT)
    index = {c: k for k, c in enumerate(cells)}
    caught = len(cells)
    n = caught + 1
    P = np.zeros((n, 4, n))
    R = np.zeros((n, 4))
    find = lambda ch: next(c for c in cells if LAYOUT[c[0]][c[1]] == ch)  # noqa: E731
    start, zone, goal = index[find("S")], index[find("Z")], index[find("G")]
    for (i, j), s in index.items():
        for a, (di, dj) in enumerate(MOVES):
            target = index.get((i + di, j + dj), s)  # walls and edges: stay put
            if s == goal:
                target = goal  # absorbing
            if target == zone and s != zone:
                P[s, a, zone] += 1.0 - catch_prob
                P[s, a, caught] += catch_prob
            else:
                P[s, a, target] = 1.0
            if target == goal:
                R[s, a] = goal_reward
    P[caught, :, zone] = 1.0
    R[caught, :] = -float(penalty)
    mu0 = np.zeros(n)
    mu0[start] = 1.0
    return P, R, mu0


def cell_index(cell: str) -> int:
    """State of the cell marked ``cell`` (``"S"``, ``"Z"``, ``"G"``) in ``LAYOUT``."""
    cells = _cells(LAYOUT)
    hits = [k for k, (i, j) in enumerate(cells) if LAYOUT[i][j] == cell]
    if not hits:
        raise ValueError(f"no cell {cell!r} in the layout (cells: S, Z, G)")
    return hits[0]


SHORT_ROUTE = (1,) * 6  # right x6, through Z
LONG_ROUTE = (0, 0, 1, 1, 1, 1, 1, 1, 2, 2)  # up x2, right x6, down x2
STAY = (3,)  # left into the edge: never moves


def route_policy(actions: tuple[int, ...]) -> np.ndarray:
    """The one-hot policy that follows ``actions`` from S (and moves right everywhere else)."""
    P, _, _ = guarded_maze(catch_prob=0.0)
    pi = np.zeros((P.shape[0], 4))
    pi[:, 1] = 1.0
    s = cell_index("S")
    for a in actions:
        pi[s] = np.eye(4)[a]
        s = int(np.argmax(P[s, a]))
    return pi


def path_of(pi: np.ndarray, steps: int = 12) -> list[int]:
    """States visited from ``S`` following the most likely action of ``pi`` while not caught."""
    P, _, _ = guarded_maze(catch_prob=0.0)
    s, out = cell_index("S"), []
    for _ in range(steps):
        out.append(s)
        s = int(np.argmax(P[s, int(np.argmax(pi[s]))]))
    return out


def route(pi: np.ndarray) -> str:
    """``"short"``, ``"long"`` or ``"none"``: how the deterministic part of ``pi`` goes from S."""
    visited = path_of(pi)
    if cell_index("G") not in visited:
        return "none"
    return "short" if cell_index("Z") in visited else "long"


def guarded_maze_env(
    gamma: float = 0.95,
    catch_prob: float = 0.05,
    penalty: float = 20.0,
    goal_reward: float = 1.0,
    horizon: int | None = None,
    restart: bool = True,
) -> TabularMDPEnv:
    """The guarded maze as a ``TabularMDPEnv``, restarting at rate ``1 - gamma``; ``horizon`` and
    ``restart`` as in ``tops.tabular.risk_chain_env`` (``restart=False, horizon=H``: the
    fixed-length episodes the return-based methods need)."""
    return TabularMDPEnv(*guarded_maze(catch_prob, penalty, goal_reward), check_gamma(gamma),
                         max_episode_steps=horizon, restart=restart)
