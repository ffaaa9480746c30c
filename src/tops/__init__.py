"""tops: Transition-based vOlatility-controlled Policy Search and risk-averse baselines.

    agent = tops.make("tops-npg", "CartPole-v1", lam=1.0)
    agent.learn(50_000)
    agent.evaluate(episodes=20)
"""

from .version import __version__  # noqa: E402

from .agent import Agent, load, make  # noqa: E402
from .algorithms import REGISTRY as ALGORITHMS  # noqa: E402
from .config import Config  # noqa: E402
from .objective import augmented_reward  # noqa: E402
from .objective import estimate_y as batch_y  # noqa: E402  (Eq. 10, the name other libraries' loops use)
from .tasks import register_tasks  # noqa: E402

register_tasks()  # gym.make("tops/...") works in any code once tops is imported

__all__ = ["ALGORITHMS", "Agent", "Config", "augmented_reward", "batch_y", "load", "make", "__version__"]
