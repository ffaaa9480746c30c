"""The typed configuration of one agent.

Every field has a docstring (the string literal below it). Fields left at ``None`` get a default
that depends on the kind of action space (as SB3's do), never on the env's identity; ``resolve``
fills them in and ``validate`` refuses inconsistent settings with a message naming what is accepted.
Types are checked from each field's annotation (floats must be finite, booleans real booleans),
ranges and choices from its declaration (``setting(default, above=0)``, ``setting("q", choices=...)``),
and the declaration's ``applies`` says which algorithms accept it (``settings_for``, used by the
registry), so a new field is checked and routed by adding it.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import Any, Callable

from .seeding import SCHEMES


GROUPS = {
    "common": "every algorithm",
    "critic": "the Q~ or V~ critic of TOPS, MVPI and the risk-neutral NPG and PPO",
    "moments": "VARAC's moment critics",
    "risk": "the risk-averse algorithms with an estimate of y (at lam = 0, y multiplies nothing)",
    "npg": "NPG actors",
    "ppo": "PPO actors",
    "pg": "MVP's episodic policy gradient",
    "mvpi": "MVPI's inner loop",
    "global": "the search over y of tops-global-npg and tops-global-ppo",
    "conditioned": "TOPS with lam as an input (tops-npg, tops-ppo): one agent for a range of lam",
}
"""Who a setting applies to (``setting(..., applies=...)``); ``settings_for`` collects them."""


def setting(default: Any = dataclasses.MISSING, *, factory: Callable[[], Any] | None = None,
            above: float | None = None, at_least: float | None = None, below: float | None = None,
            at_most: float | None = None, choices: tuple[str, ...] | None = None,
            applies: str | tuple[str, ...] = ()):
    """A ``Config`` field: its range and its choices, checked by ``validate`` (an unset bound:
    unbounded), and the ``GROUPS`` it ``applies`` to, from which the registry knows which
    settings each algorithm accepts. ``factory`` builds a mutable default."""
    applies = (applies,) if isinstance(applies, str) else tuple(applies)
    unknown = [g for g in applies if g not in GROUPS]
    if unknown:
        raise ValueError(f"unknown setting group(s) {', '.join(unknown)}; groups: {', '.join(GROUPS)}")
    meta: dict[str, Any] = {"applies": frozenset(applies)}
    if any(b is not None for b in (above, at_least, below, at_most)):
        meta["range"] = (above, at_least, below, at_most)
    if choices is not None:
        meta["choices"] = tuple(choices)
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


MAX_SEED = 2**32 - 1
MAX_ENVS = 1024  # envs side by side in one process
MAX_BATCH = 10_000_000  # transitions per batch, n_envs * n_steps: beyond it the buffers alone take GBs
MAX_WIDTH = 65_536  # units per layer
MAX_LAYER_WEIGHTS = 50_000_000  # weights between two hidden layers: 200 MB of float32, 800 MB with Adam's moments
ENV_KWARGS_REFUSED = {"render_mode": "tops trains and evaluates headless; record videos from a saved model instead"}
MVPI_DISCRETE_MAX_KL = 0.3
"""MVPI's trust region with Discrete actions. The energy policies' every-action advantages need no
ratio, but the Q critic learns an action's value only from the batch: inner rounds that drove the
policy far from the sampling policy optimised values it never saw and, on a random 6-state MDP,
fixed the policy before ``y`` had settled. Measured there (docs/guide/algorithms.md): 0.01-0.03 leave
MVPI little more than TOPS's one step per batch; 0.3 keeps its inner loop and ends the stall."""
PREDATED = {"mvpi_max_kl": None, "seeding": "offset", "td_hold": "minibatch"}
"""For a setting added with a behaviour change: the value that stands for how runs made before it
existed behaved (sweeps compare it with today's default, ``drifted_defaults``). A setting not
listed kept the old behaviour at its default."""


def with_predated(settings: dict[str, Any]) -> dict[str, Any]:
    """Saved settings with every ``PREDATED`` setting they lack added at its predated value."""
    return {**{k: v for k, v in PREDATED.items() if k not in settings}, **settings}


DEFAULT_NPG_STEP = 5.0  # also the exact iteration's default (tops.tabular.exact_tops)


@dataclass
class Config:
    algo: str = "tops-npg"
    """Registered algorithm name (``tops.ALGORITHMS``)."""
    lam: float = setting(1.0, at_least=0)
    """Risk aversion lambda >= 0 of ``J_lambda = E[R] - lambda Var(R)``; 0 is risk-neutral. For a
    run with ``lam_range``: the lambda its periodic evaluations act and score at (default 1, or the
    end of the range nearer to 1)."""
    gamma: float = setting(0.99, above=0, below=1)
    """Discount factor in (0, 1)."""
    seed: int = setting(0, at_least=0, at_most=MAX_SEED)
    """Seed of networks, action sampling, minibatch order and env resets, in [0, 2**32 - 1]
    (the range NumPy and Gymnasium seeds share)."""
    seeding: str = setting("independent", choices=SCHEMES, applies="common")
    """How the run's random streams start from ``seed`` (``tops.seeding``). "independent": each
    stream (weights and training actions, training envs, evaluation envs, evaluation actions) from
    its own ``numpy.random.SeedSequence`` of the seed, so runs of neighbouring seeds share none.
    "offset": the seed plus fixed offsets, as tops did until 2026-12-23, where neighbouring seeds'
    env streams overlap; kept to re-train runs made then."""

    # --- sampling -------------------------------------------------------------------------
    n_envs: int | None = setting(None, above=0, at_most=MAX_ENVS, applies="common")
    """Parallel training envs, stepped side by side in one process. Default: 8 (Discrete
    actions), 1 (Box)."""
    n_steps: int | None = setting(None, above=0, at_most=MAX_BATCH, applies="common")
    """Steps per env per iteration; batch size T = n_envs * n_steps. Default: 256 / 2048."""
    segment_length: int | None = setting(None, above=0, applies="common")
    """Cut every env's stream into segments of this many steps (forced restart, bootstrapped):
    transitions then come from short segments only, the paper's point. None: no cuts."""
    segment_cut: str = setting("fixed", choices=("fixed", "geometric"), applies="common")
    """How ``segment_length`` cuts: "fixed" after exactly that many steps; "geometric" after each
    step with probability ``1 / segment_length`` (segments of that mean length; the sampled
    transitions are then distributed as the discounted occupancy of discount
    ``1 - 1 / segment_length``, as in the paper's restart view, instead of uniformly over the
    first ``segment_length`` steps of each episode)."""
    action_noise: float = setting(0.0, at_least=0, applies="common")
    """Std of Gaussian noise added to every Box action in training and evaluation envs (MVPI's
    protocol uses 0.1 on MuJoCo to make the task stochastic). Box actions only."""
    normalize_obs: bool | None = setting(None, applies="common")
    """Running mean/std normalisation of Box observations (stats saved with the model, frozen in
    evaluation). Default: on for Box observations, off for Discrete (one-hot) ones."""
    obs_clip: float = setting(10.0, above=0, applies="common")
    """Clip normalised observations to [-obs_clip, obs_clip]."""
    env_kwargs: dict[str, Any] = setting(factory=dict, applies="common")
    """Keyword arguments passed to ``gymnasium.make`` (or ``envpool.make``) when ``env`` is an id."""
    env_backend: str = setting("gymnasium", choices=("gymnasium", "envpool"), applies="common")
    """"gymnasium": ``gymnasium.make`` envs (or the user's callable); "envpool": the same task
    ids from envpool's C++ implementations (the ``envpool`` extra; ids only), faster on MuJoCo."""

    # --- networks -------------------------------------------------------------------------
    net: str = setting("overparam", choices=("overparam", "mlp"), applies="common")
    """"overparam": the two-layer ReLU network of Eq. 4-5 (fixed output signs, projection);
    "mlp": a tanh MLP as in the released code."""
    width: int = setting(256, above=0, at_most=MAX_WIDTH, applies="common")
    """Width m of the two-layer network (actor and critic)."""
    hidden: tuple[int, ...] = setting((64, 64), applies="common")
    """Hidden sizes of the MLP variant."""
    radius: float | None = setting(100.0, above=0, applies="common")
    """Radius Upsilon of the projection ball around the initial weights (two-layer network);
    None disables the projection."""
    log_std_init: float = setting(0.0, applies="common")
    """Initial log standard deviation of the Gaussian policy (Box actions)."""

    # --- critic ---------------------------------------------------------------------------
    critic: str | None = setting(None, choices=("q", "v"), applies=("critic", "moments"))
    """"q": Q~(s,a) by semi-gradient TD on transitions (Eq. 13, the paper); "v": V~(s) fit to
    GAE returns of r~ along rollout segments (the released code). VARAC: the kind of both of its
    moment critics (of r and r^2), "q" by default whatever the actions (Algorithm 4); its return
    form needs "q". Otherwise the default is "q" (Discrete actions), "v" (Box: on MuJoCo the Q~
    critic's advantage, Q~(s,a) - E_pi Q~(s,.), is too noisy for the actor and learns at about half
    SB3 PPO's return; critic="q" is the paper's critic)."""
    critic_lr: float | None = setting(None, above=0, applies=("critic", "moments"))
    """Adam learning rate of the critic. Default: 1e-3."""
    critic_epochs: int = setting(10, above=0, applies=("critic", "moments"))
    """Passes over the batch per critic update."""
    critic_minibatch: int = setting(256, above=0, applies=("critic", "moments"))
    """Critic minibatch size."""
    td_target: str = setting("expected", choices=("sample", "expected", "lambda"), applies=("critic", "moments"))
    """Target of the Q~ critics. "sample": the one-step TD target of Eq. 13 with Q(s', a'),
    a' ~ pi(s') (Algorithm 1); "expected": the same with E_{a'~pi} Q(s', a') (exact for Discrete,
    ``critic_action_samples`` draws for Box), the same fixed point with less variance. "lambda":
    not the paper's: the lambda-return (``gae_lambda``) of the reward along each env's sequence,
    bootstrapping E_pi Q at every cut and at the batch's end, fixed for the update as the V~
    critic's GAE returns are. It needs the batch's sequences (not single transitions) and
    on-policy data; on MuJoCo the one-step targets leave the advantage of Box actions mostly
    noise, the lambda-return does not (docs/studies/reproduction.md)."""
    td_hold: str = setting("epoch", choices=("minibatch", "epoch"), applies=("critic", "moments"))
    """How long the bootstrapped one-step target (``td_target`` "sample" or "expected") is held
    fixed while a critic update fits it. "minibatch": re-evaluated with the current weights
    before every minibatch step (so Adam chases a target that its own steps move);
    "epoch": evaluated once at the start of each of the ``critic_epochs`` passes over the batch
    and fixed during it. Eq. 13 is small-step TD, where the target moves by little between steps;
    at the step sizes of MuJoCo training, holding it fixed keeps each pass a regression. The
    lambda-return target is computed once per update and does not read this. "minibatch" was the
    default until 2026-12-25 and is tops' behaviour before this setting existed; the matched-critic
    study chose "epoch" (docs/guide/algorithms.md compares the two)."""
    critic_action_samples: int = setting(4, above=0, applies=("critic", "moments"))
    """Actions drawn per state to estimate E_pi Q(s, .) for Box actions."""
    gae_lambda: float = setting(0.95, at_least=0, at_most=1, applies=("critic", "moments"))
    """GAE lambda of the "v" critic, and the lambda of ``td_target="lambda"``."""

    y_estimate: str = setting("batch", choices=("batch", "discounted"), applies=("moments", "risk"))
    """Estimate of the dual variable y = E_sigma[R]. "batch": the batch's mean reward (Eq. 10),
    unbiased when transitions are draws from sigma_pi (geometric restarts); on tasks that
    terminate it is the mean over living steps. "discounted": steps weighted by gamma^t since
    their episode's start, with the absorbing reward-0 mass after terminations: the convention of
    the critics' targets and of ``j_lambda_sigma``, for episodic tasks."""

    # --- actor ----------------------------------------------------------------------------
    npg_step: float = setting(DEFAULT_NPG_STEP, above=0, applies="npg")
    """Eq. 11 step eta of the energy-based NPG (Discrete actions): logits move by eta * A~ and the
    inverse temperature grows by eta per iteration."""
    npg_max_kl: float | None = setting(None, above=0, applies="npg")
    """KL size delta of each Gaussian NPG step (Box actions). Default 1e-2."""
    cg_iters: int | None = setting(None, above=0, applies="npg")
    """Conjugate-gradient iterations of the NPG solve. Default: 20 (Discrete), 10 (Box)."""
    cg_damping: float | None = setting(None, above=0, applies="npg")
    """Damping added to the Fisher in the NPG solve. Default: 1e-3 (Discrete), 0.1 (Box)."""
    ppo_loss: str | None = setting(None, choices=("regression", "clip", "kl"), applies="ppo")
    """"regression": Eq. 12 (energy policy, Discrete actions; the default there); "clip": clipped
    surrogate (default for Box actions); "kl": the KL-penalised surrogate of Eq. 3."""
    ppo_beta: float = setting(0.2, above=0, applies="ppo")
    """KL penalty beta of Eq. 3 / Eq. 12 (for "regression" the logits move by A~ / beta)."""
    actor_lr: float | None = setting(None, above=0, applies=("ppo", "pg"))
    """Adam learning rate of the PPO actor. Default: 1e-2 (Discrete; Eq. 12 divides it by the
    inverse temperature), 3e-4 (Box), 7e-4 (RMSprop, MVP)."""
    actor_epochs: int = setting(10, above=0, applies="ppo")
    """PPO epochs over the batch per iteration."""
    actor_minibatch: int = setting(64, above=0, applies="ppo")
    """PPO minibatch size."""
    clip_range: float = setting(0.2, above=0, applies="ppo")
    """PPO clipping range."""
    target_kl: float | None = setting(0.03, above=0, applies="ppo")
    """Stop PPO epochs early when approx-KL exceeds 1.5 x this (None: never). 0.01 held PPO on
    InvertedDoublePendulum-v5 to half of SB3 PPO's return at equal budget (docs/studies/ppo-defaults.md)."""
    normalize_advantage: bool = setting(True, applies="ppo")
    """Standardise advantages per minibatch in the PPO surrogate (the policy signal only; rewards
    are never rescaled)."""
    ent_coef: float = setting(0.0, at_least=0, applies=("ppo", "pg"))
    """Entropy bonus of the PPO surrogate."""
    max_grad_norm: float = setting(0.5, above=0, applies=("critic", "moments", "ppo", "pg"))
    """Gradient-norm clip of the PPO surrogate and the V critic."""

    # --- MVPI inner loop (Algorithm 3) ---------------------------------------------------
    mvpi_inner: str | None = setting(None, choices=("batch", "fresh"), applies="mvpi")
    """How MVPI maximises ``J^y`` for a fixed ``y``. "batch": critic + actor rounds on the batch
    that set ``y`` (Algorithm 3 as written); the Q critic evaluates each inner policy off-policy
    (its TD target draws from the current policy) and every actor is held in a trust region
    around the sampling policy (``mvpi_max_kl``; Box actors also take their importance ratios
    from it). "fresh": ``y`` is held for ``mvpi_inner_iters`` consecutive batches, each collected
    by the current policy (every step counted), with one critic + actor step per batch, or until
    the policy has moved ``mvpi_max_kl`` from where ``y`` was set. Default: "batch" with the Q
    critic, "fresh" with the V critic (which can only evaluate the policy that collected its data)."""
    mvpi_inner_iters: int = setting(10, above=0, applies="mvpi")
    """Cap on the inner rounds per fixed y of MVPI (rounds on one batch, or batches)."""
    mvpi_max_kl: float | None = setting(None, above=0, applies="mvpi")
    """Trust region of MVPI's inner loop for a fixed ``y``. "batch": the largest mean
    ``KL(sampling policy || pi)`` over the batch's states. "fresh": ``y`` is re-estimated once
    the policy has moved this far (mean KL over the states of the batch that set ``y``). Default:
    0.3 with Discrete actions; with Box actions (None) "batch" keeps the actor's own region
    (``npg_max_kl``, 1.5 ``target_kl`` for PPO) and "fresh" has no limit. Without it the energy
    policies' rounds turned deterministic on values of actions the batch barely held, and MVPI
    stalled on small exact MDPs where the exact MVPI iteration does not (docs/guide/algorithms.md)."""
    mvpi_tol: float | None = setting(None, at_least=0, applies="mvpi")
    """Inner rounds on one batch stop when the critic's estimate of the last policy step's gain
    in ``J^y`` falls below this. Default 1e-5 for ``mvpi_inner="batch"``; "fresh" runs all
    ``mvpi_inner_iters`` batches and refuses a tolerance."""

    # --- the global search over y (tops-global-*) ----------------------------------------
    global_grid: int = setting(9, above=0, applies="global")
    """Candidates of the search: values of ``y`` spread evenly over the range of rewards seen in
    the first batch (the optimum's ``y* = E_sigma[R]`` lies in the range of the rewards)."""
    global_candidate_batches: int | None = setting(None, above=0, applies="global")
    """Batches (critic + actor steps at the candidate's frozen ``y``) per candidate; each candidate
    starts from the initial weights, and the search costs ``global_grid *
    global_candidate_batches`` batches of real environment steps before TOPS continues from the
    best candidate. Default: 20 (Discrete actions, at the gentler ``global_search_step``), 10
    (Box)."""
    global_search_step: float = setting(1.0, above=0, applies="global")
    """Step of the energy policy (Discrete actions) while the candidates train: ``npg_step`` of
    Eq. 11, or ``1 / ppo_beta`` of Eq. 12; TOPS afterwards takes the actor's own step. A candidate
    learns from a few sampled batches: at TOPS's step of 5 it can commit to an action before its
    Q~ critic has estimated the others, and no later batch corrects it. Box actors keep their own
    steps throughout."""

    # --- VARAC (Algorithm 4) -------------------------------------------------------------
    varac_critics: str = setting("reward", choices=("reward", "return"), applies="moments")
    """"reward": critics of the reward r and of r^2 and y the batch's mean reward (Algorithm 4 as
    the TOPS paper writes it; algebraically TOPS with its critic split in two). "return": critics
    of the return's mean E[G|s,a] and variance Var[G|s,a], y = E[G] from the episode starts (the
    mean-variance of the return; needs whole trajectories)."""

    # --- lam as an input (tops.conditioning) ---------------------------------------------
    lam_range: tuple[float, float] | None = setting(None, applies="conditioned")
    """Train one agent for every lambda in ``[low, high]`` (``--lam-range 0:10``): the policy and
    critic read lambda as an input, each batch holds ``lam_groups`` lambdas drawn over the range,
    each with its own y (Eq. 10) and augmented reward (Eq. 9). None: one lambda, ``lam``."""
    lam_groups: int | None = setting(None, above=0, at_most=MAX_ENVS, applies="conditioned")
    """Lambdas per batch of a ``lam_range`` run, each held by ``n_envs / lam_groups`` of the envs
    for the whole batch, stratified over the encoded range. Default: one per env (``n_envs``)."""
    lam_features: int = setting(1, above=0, at_most=64, applies="conditioned")
    """How many inputs encode lambda: 1, its position in the range as one input in [-1, 1]; k > 1,
    k hat functions on evenly spaced knots of the range (a lambda between two knots blends them),
    which let the networks' answers change faster along lambda."""
    lam_encoding: str = setting("log", choices=("log", "linear"), applies="conditioned")
    """How lambda enters the networks: its position in ``lam_range`` on the scale of
    ``log(1 + lambda)`` ("log") or of lambda ("linear"), as one input in [-1, 1]; also the scale
    ``lam_groups`` stratifies."""

    # --- evaluation -----------------------------------------------------------------------
    eval_episodes: int = setting(20, above=0, applies="common")
    """Episodes of ``Agent.evaluate()`` by default."""
    eval_deterministic: bool = setting(False, applies="common")
    """Evaluate with the policy's mode instead of sampled actions."""
    eval_lam: float | None = setting(None, at_least=0, applies="common")
    """lambda of the evaluation's risk metrics (``j_lambda_*``, ``mean_variance``). None: ``lam``.
    Set it to score a risk-neutral run (``npg``, ``ppo``: lam fixed at 0) on the risk-averse
    objective it is compared on; sweeps do so with their ``lam``."""

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain values (``hidden`` a list), as config.json and model files store them;
        ``from_dict`` reads it back."""
        d = dataclasses.asdict(self)
        d["hidden"] = list(self.hidden)
        if self.lam_range is not None:
            d["lam_range"] = list(self.lam_range)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Config":
        """The config saved as ``d``; a setting added since it was saved takes the value that
        stands for how such runs behaved (``PREDATED``), so a loaded run goes on as it ran."""
        d = with_predated(d)
        if "hidden" in d:
            d["hidden"] = tuple(d["hidden"])
        if d.get("lam_range") is not None:
            d["lam_range"] = tuple(d["lam_range"])
        return cls(**d)


def unused_settings(cfg: Config, discrete_actions: bool, actor: str) -> set[str]:
    """The settings a completed ``cfg`` leaves unread, beyond those its algorithm does not accept
    (``settings_for``): a run's record (``AlgoSpec.record``) leaves them out, so that it says only
    what ran. ``actor``: the algorithm's actor family ("npg", "ppo" or "pg")."""
    out: set[str] = set()
    if cfg.critic == "v":
        out |= {"td_target", "td_hold", "critic_action_samples"}
    else:  # Q critics (or no critic: MVP accepts none of these)
        out.add("td_hold" if cfg.td_target == "lambda" else "gae_lambda")
        if discrete_actions:  # E_pi Q(s, .) is an exact sum over the actions
            out.add("critic_action_samples")
    surrogate = actor == "ppo" and cfg.ppo_loss in ("clip", "kl")
    if not (cfg.critic == "v" or surrogate or actor == "pg"):
        out.add("max_grad_norm")
    if actor == "ppo":
        out |= {"regression": {"clip_range", "target_kl", "normalize_advantage", "ent_coef"},
                "clip": {"ppo_beta"}, "kl": {"clip_range"}}.get(cfg.ppo_loss, set())
    out |= {"npg_max_kl", "log_std_init", "action_noise"} if discrete_actions else {"npg_step"}
    out |= {"width", "radius"} if cfg.net == "mlp" else {"hidden"}
    if cfg.segment_length is None:
        out.add("segment_cut")
    if not cfg.normalize_obs:
        out.add("obs_clip")
    if cfg.varac_critics == "return":
        out.add("y_estimate")
    if cfg.mvpi_inner == "fresh":
        out.add("mvpi_tol")
    if cfg.lam_range is None:
        out |= {"lam_groups", "lam_encoding", "lam_features"}
    return out


FIELD_NAMES = tuple(f.name for f in dataclasses.fields(Config))

CHOICES = {f.name: f.metadata["choices"] for f in dataclasses.fields(Config) if "choices" in f.metadata}


def settings_for(*groups: str) -> frozenset[str]:
    """The names of the settings that apply to any of ``groups`` (``GROUPS``)."""
    unknown = [g for g in groups if g not in GROUPS]
    if unknown:
        raise ValueError(f"unknown setting group(s) {', '.join(unknown)}; groups: {', '.join(GROUPS)}")
    return frozenset(f.name for f in dataclasses.fields(Config) if f.metadata.get("applies", frozenset()) & set(groups))


def check_names(settings: dict[str, Any]) -> None:
    """Refuse unknown setting names, suggesting close matches."""
    unknown = [k for k in settings if k not in FIELD_NAMES]
    if unknown:
        hints = []
        for k in unknown:
            close = difflib.get_close_matches(k, FIELD_NAMES, n=3)
            hints.append(f"{k!r}" + (f" (did you mean {', '.join(close)}?)" if close else ""))
        raise ValueError(
            f"unknown setting {', '.join(hints)}; accepted settings: {', '.join(FIELD_NAMES)}"
        )


def _plain(v: Any) -> Any:
    """A NumPy scalar as the Python number it holds (``np.float32(1)`` is the setting ``1.0``), in a
    list or tuple too; anything else as it is."""
    if hasattr(v, "dtype") and hasattr(v, "item") and getattr(v, "shape", None) == ():
        return v.item()
    if isinstance(v, (list, tuple)):
        return type(v)(_plain(x) for x in v)
    return v


def config_from_settings(**settings: Any) -> Config:
    """Build a ``Config`` from keywords, refusing unknown names with close matches (NumPy scalars
    taken as the numbers they hold)."""
    check_names(settings)
    settings = {k: _plain(v) for k, v in settings.items()}
    if "hidden" in settings:
        if not isinstance(settings["hidden"], (list, tuple)):
            raise ValueError(f"hidden must be a list of layer widths such as [64, 64] (--set 'hidden=[64,64]'), "
                             f"got {settings['hidden']!r}")
        settings["hidden"] = tuple(settings["hidden"])
    if settings.get("lam_range") is not None:
        from .conditioning import parse_range

        settings["lam_range"] = parse_range(settings["lam_range"])
    return Config(**settings)


def resolve(cfg: Config, discrete_actions: bool) -> Config:
    """Fill the space-dependent defaults (returns a new Config)."""
    defaults = (
        dict(n_envs=8, n_steps=256, critic="q", critic_lr=1e-3, cg_iters=20, cg_damping=1e-3,
             ppo_loss="regression", actor_lr=1e-2, npg_max_kl=1e-2, global_candidate_batches=20)
        if discrete_actions
        else dict(n_envs=1, n_steps=2048, critic="v", critic_lr=1e-3, cg_iters=10, cg_damping=0.1,
                  ppo_loss="clip", actor_lr=3e-4, npg_max_kl=1e-2, global_candidate_batches=10)
    )
    if discrete_actions and cfg.algo.startswith("mvpi"):
        defaults["mvpi_max_kl"] = MVPI_DISCRETE_MAX_KL
    filled = {k: v for k, v in defaults.items() if getattr(cfg, k) is None}
    cfg = dataclasses.replace(cfg, **filled)
    if cfg.lam_range is not None and cfg.lam_groups is None:  # one lam per env
        cfg = dataclasses.replace(cfg, lam_groups=cfg.n_envs)
    return cfg


_DESCRIBE = {"bool": "true or false", "int": "an integer", "float": "a finite number", "str": "a string",
             "dict": "a mapping", "tuple[int, ...]": "a list of integers",
             "tuple[float, float]": "a pair of finite numbers"}


def _kind(annotation: str) -> tuple[str, bool]:
    """``"float | None"`` -> ``("float", True)``: the checks follow the field's declared type."""
    parts = [p.strip() for p in annotation.split("|")]
    return next(p for p in parts if p != "None"), "None" in parts


def _type_ok(kind: str, v: Any) -> bool:
    if kind == "tuple[float, float]":
        return isinstance(v, (tuple, list)) and len(v) == 2 and all(_type_ok("float", x) for x in v)
    kind = kind.split("[")[0]
    if kind == "bool":  # a string such as "no" is truthy: only a real bool says what was meant
        return isinstance(v, bool)
    if kind == "int":
        return isinstance(v, int) and not isinstance(v, bool)
    if kind == "float":  # NaN or inf in a setting would reach the weights silently
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    return isinstance(v, {"str": str, "dict": dict, "tuple": (tuple, list)}[kind])


def check_types(cfg: Config) -> None:
    """Refuse any field whose value is not of its declared type (floats must be finite), and
    ``env_kwargs`` that no training env may have."""
    for f in dataclasses.fields(cfg):
        kind, optional = _kind(f.type)
        v = getattr(cfg, f.name)
        if not (v is None and optional) and not _type_ok(kind, v):
            what = _DESCRIBE.get(kind) or _DESCRIBE[kind.split("[")[0]]
            raise ValueError(f"{f.name} must be {what}{' or null' if optional else ''}, got {v!r}")
    check_env_kwargs(cfg.env_kwargs)
    check_ranges(cfg)


def check_env_kwargs(kwargs: dict) -> None:
    """Refuse the ``gymnasium.make`` keywords that would break training (a window, a fractional
    time limit), before any env is built from them."""
    for key, why in ENV_KWARGS_REFUSED.items():
        if kwargs.get(key) is not None:
            raise ValueError(f"env_kwargs {key}={kwargs[key]!r} is refused: {why}")
    steps = kwargs.get("max_episode_steps")
    if steps is not None and (not isinstance(steps, int) or isinstance(steps, bool) or steps < 1):
        raise ValueError(f"env_kwargs max_episode_steps must be a positive integer, got {steps!r}")


def _describe_range(kind: str, above, at_least, below, at_most) -> str:
    number = "an integer" if kind == "int" else "a finite number"
    if above == 0 and below is None:
        positive = "a positive integer" if kind == "int" else "a positive finite number"
        return positive if at_most is None else f"{positive} <= {at_most}"
    if below is None and at_most is None:
        return f"{number} > {above}" if above is not None else f"{number} >= {at_least}"
    lo = f"({above}" if above is not None else f"[{at_least}"
    hi = f"{below})" if below is not None else f"{at_most}]"
    return f"in the {'open ' if above is not None and below is not None else ''}interval {lo}, {hi}"


def check_ranges(cfg: Config) -> None:
    """Refuse any field outside the range its declaration gives (``setting(..., above=0)``)."""
    for f in dataclasses.fields(cfg):
        bounds, v = f.metadata.get("range"), getattr(cfg, f.name)
        if bounds is None or v is None:
            continue
        above, at_least, below, at_most = bounds
        if ((above is not None and not v > above) or (at_least is not None and not v >= at_least)
                or (below is not None and not v < below) or (at_most is not None and not v <= at_most)):
            raise ValueError(f"{f.name} must be {_describe_range(_kind(f.type)[0].split('[')[0], *bounds)}, got {v!r}")


def validate(cfg: Config, discrete_actions: bool) -> None:
    """Raise ``ValueError`` on any out-of-range or inconsistent setting."""
    check_types(cfg)
    check_ranges(cfg)
    for name, choices in CHOICES.items():  # None: a default still to be chosen (mvpi_inner's, by MVPI)
        if getattr(cfg, name) is not None and getattr(cfg, name) not in choices:
            raise ValueError(f"{name} must be one of {', '.join(choices)}; got {getattr(cfg, name)!r}")
    if cfg.segment_cut != "fixed" and cfg.segment_length is None:
        raise ValueError(f"segment_cut={cfg.segment_cut!r} needs segment_length (the mean segment length); "
                         f"without it episodes are not cut")
    if cfg.action_noise and discrete_actions:
        raise ValueError("action_noise applies to Box action spaces only; this env's actions are Discrete")
    if cfg.ppo_loss == "regression" and not discrete_actions:
        raise ValueError(
            "ppo_loss='regression' (Eq. 12) needs the energy-based policy of Discrete actions; "
            "for Box actions use 'clip' or 'kl'"
        )
    if cfg.width % 2:
        raise ValueError(f"width must be even (symmetric initialisation), got {cfg.width}")
    if not cfg.hidden or any(not isinstance(h, int) or isinstance(h, bool) or not 0 < h <= MAX_WIDTH for h in cfg.hidden):
        raise ValueError(f"hidden must be a non-empty tuple of integers in [1, {MAX_WIDTH}], got {cfg.hidden!r}")
    widest = max((a * b for a, b in zip(cfg.hidden, cfg.hidden[1:])), default=0)
    if widest > MAX_LAYER_WEIGHTS:
        raise ValueError(f"hidden={list(cfg.hidden)} puts {widest:,} weights between two layers (more than "
                         f"{MAX_LAYER_WEIGHTS:,}, about {4 * MAX_LAYER_WEIGHTS // 2**20} MiB each); use narrower layers")
    if cfg.lam_range is not None:
        lo, hi = cfg.lam_range
        if not lo <= cfg.lam <= hi:
            raise ValueError(f"lam={cfg.lam:g} (the lam a lam_range run is evaluated at) must lie in its "
                             f"lam_range [{lo:g}, {hi:g}]")
        if cfg.eval_lam is not None:
            raise ValueError("eval_lam does not apply to a lam_range run: it acts and is scored at one lam (lam, or "
                             "the lam given to evaluate)")
        if cfg.lam_groups is not None and cfg.n_envs is not None and cfg.lam_groups > cfg.n_envs:
            raise ValueError(f"lam_groups={cfg.lam_groups} needs at least as many envs (each env holds one lam "
                             f"per batch); n_envs is {cfg.n_envs}")
    if cfg.n_envs is not None and cfg.n_steps is not None and cfg.n_envs * cfg.n_steps > MAX_BATCH:
        raise ValueError(f"a batch of n_envs * n_steps = {cfg.n_envs * cfg.n_steps} transitions is more than "
                         f"{MAX_BATCH} (its buffers alone would not fit in memory); lower n_envs or n_steps")
