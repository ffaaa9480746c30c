"""Sweeps: algorithms x envs x seeds x settings grids, run as ordinary resumable run directories.

A sweep file (YAML) or the equivalent dict, parsed into a ``SweepSpec`` (``SweepSpec.parse``)::

    name: small
    algos: [tops-npg, tops-ppo]
    envs: [InvertedPendulum-v5]
    seeds: 2                      # or a list of seeds
    steps: 20000
    eval_interval: 10000
    eval_episodes: 20
    final_eval_episodes: 100
    settings: {lam: 1.0, action_noise: 0.1}   # for every run
    grid: {critic_lr: [1.0e-3, 1.0e-4]}       # every combination becomes runs
    env_settings: {InvertedPendulum-v5: {npg_max_kl: 0.3}}
    algo_settings: {tops-ppo: {actor_lr: 3.0e-4}}
    actor_env_settings: {npg: {Hopper-v5: {critic_lr: 1.0e-2}}}   # every algorithm with an NPG actor
    pair_settings: {tops-npg: {Hopper-v5: {npg_max_kl: 0.05}}}    # one algorithm on one env

    variants: {tops-npg-v: {algo: tops-npg, settings: {critic: v}}}  # a labelled contender
    scale_grid: {npg: {npg_max_kl: [0.3, 1.0, 3.0]}}   # multiples of each run's own value
    actor_grid: {ppo: {actor_lr: [3.0e-3, 3.0e-4]}}     # values, for one actor family only
    select: {metric: j_lambda_sigma, window: 3, seeds: 5, steps: 300000}   # then rerun the best, fresh seeds

An ``algos`` entry is a registered algorithm or a ``variants`` name: a labelled contender built
on a registered algorithm with settings of its own (``tops-npg`` with the V critic beside
``tops-npg`` with the Q critic); blocks keyed by algorithm accept either name, figures and
selections keep them apart. ``scale_grid`` gives, per actor family, factors of a setting's
value for each run (from the blocks below), so a tuning grid is centred on per-task values
(factor 1 is the given value itself); ``actor_grid`` gives, per actor family, values of a
setting (a grid axis for that family's contenders only). ``select`` makes ``tops sweep`` pick each contender's and
env's best grid point by ``metric`` and run it on ``seeds`` fresh seeds under ``SWEEP_DIR/
selected`` (``steps`` and the evaluation keys may differ from the grid's); a run's score is its mean
``metric`` over its last ``window`` evaluation steps, the final evaluation standing in for a
periodic one at its step (``window_rule: steps``, the default; ``rows``, its last ``window`` rows,
reproduces the selections of tops before 2026-12-24: ``WINDOW_RULES``).

Later blocks override earlier ones: settings < env_settings < actor_env_settings < algo_settings
(by algorithm) < variant settings < algo_settings (by variant) < pair_settings < grid point.
A risk-neutral algorithm (``npg``, ``ppo``: lam fixed at 0) takes the sweep's ``lam`` as its
``eval_lam``, so every contender is scored on the same objective; a ``lam`` axis of ``grid`` does
not multiply its runs (they would train alike): it runs once per seed and remaining grid point.

Layout: ``SWEEP_DIR/sweep.json`` (the expanded sweep) and ``SWEEP_DIR/runs/<run name>/`` per run.
A run name is a file-name-safe slug plus a hash of the run's full settings (``fingerprint``, also
stored in its config.json), so names never collide or leave ``runs/``, and a run directory of
other settings is never resumed as this sweep's. A run is finished once its ``final.json`` is
written (the small files config.json, evaluations.csv and final.json are the run's result, fit
to commit; checkpoints and model.pt need not be kept). Re-running a sweep skips finished runs, resumes
unfinished ones and retries failed ones; a run that raises leaves ``error.txt`` with its
traceback and never stops the others; a run another process holds (its lock) is skipped.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..runs import sweepdir
from ..runs.provenance import fingerprint

@dataclass
class RunSpec:
    """One run of a sweep."""

    name: str
    algo: str
    env: str
    seed: int
    steps: int
    settings: dict[str, Any] = field(default_factory=dict)
    run_args: dict[str, Any] = field(default_factory=dict)
    grid_point: dict[str, Any] = field(default_factory=dict)
    fingerprint: str = ""
    label: str = ""
    """The contender: ``algo`` or the ``variants`` name the run belongs to."""

    def __post_init__(self) -> None:
        self.label = self.label or self.algo

    def in_sweep(self, sweep_dir: str | os.PathLike) -> sweepdir.SweepRun:
        """The run as ``sweepdir.sweep_runs`` states it, in ``sweep_dir``."""
        return sweepdir.SweepRun(Path(sweep_dir), self.name, self.algo, self.label, self.env, self.seed, self.steps,
                               self.grid_point)


PRESETS = Path(__file__).parent / "presets"


def read_sweep_file(path: str | os.PathLike) -> dict:
    """The mapping a sweep file (or a preset, by name: ``paper``, ``paper-small``, ...) holds, as
    written; ``ValueError`` naming the file where it is missing or not YAML."""
    import yaml

    if not Path(path).exists() and (PRESETS / f"{path}.yaml").exists():
        path = PRESETS / f"{path}.yaml"
    if not Path(path).exists():
        names = ", ".join(sorted(p.stem for p in PRESETS.glob("*.yaml")))
        raise ValueError(f"no sweep file {path} (presets: {names})")
    try:
        with open(path) as f:
            spec = yaml.load(f, Loader=_loader())
    except ValueError as exc:  # the loader's depth bound
        raise ValueError(f"{path} {exc}") from None
    except yaml.YAMLError as exc:  # one line: where the file stops being YAML
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ValueError(f"{path} is not valid YAML{where}: {getattr(exc, 'problem', None) or exc}") from None
    if not isinstance(spec, dict):
        raise ValueError(f"{path}: a sweep file is a YAML mapping with keys {', '.join(sorted(SWEEP_KEYS))}")
    _bounded(spec, str(path))
    return spec


def _loader():
    """YAML's safe loader, reading ``1e-3`` as the number it is (YAML 1.1 wants ``1.0e-3``
    and would give the string "1e-3")."""
    import re as _re

    import yaml

    class Loader(yaml.SafeLoader):
        depth = 0

        def compose_node(self, parent, index):  # YAML's composer recurses once per level
            self.depth += 1
            try:
                if self.depth > MAX_SWEEP_DEPTH:
                    mark = self.peek_event().start_mark
                    raise ValueError(f"nests deeper than {MAX_SWEEP_DEPTH} levels at line {mark.line + 1}; no "
                                     f"sweep needs that")
                return super().compose_node(parent, index)
            finally:
                self.depth -= 1

    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        _re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789"))
    return Loader


MAX_SWEEP_VALUES = 100_000  # nodes of a sweep file, aliases expanded
MAX_SWEEP_DEPTH = 50  # levels of nesting of a sweep file (a sweep uses about 5)


def _bounded(value: Any, where: str, limit: int = MAX_SWEEP_VALUES) -> None:
    """Refuse a sweep whose values, with YAML aliases expanded, number more than ``limit``: a
    few hundred bytes of nested aliases can stand for gigabytes."""
    count, stack = 0, [value]
    while stack:
        v = stack.pop()
        count += 1
        if count > limit:
            raise ValueError(f"{where} expands to more than {limit} values (nested YAML aliases?); a sweep "
                             f"file is refused beyond that")
        if isinstance(v, dict):
            stack.extend(v.keys())
            stack.extend(v.values())
        elif isinstance(v, (list, tuple)):
            stack.extend(v)


def load_sweep(path: str | os.PathLike) -> SweepSpec:
    """A sweep file, or a preset by name (``paper``, ``paper-small``, ``reproduction``), parsed."""
    return SweepSpec.parse(read_sweep_file(path))


def _slug(text: str, limit: int = 48) -> str:
    """``text`` reduced to characters that are safe in a file name (no separators, no dots at
    the start): a run name is read by people, the hash beside it makes it unique."""
    return re.sub(r"[^A-Za-z0-9_=+-]+", "-", text).strip("-")[:limit]


def run_name(algo: str, env: str, point: dict, seed: int, digest: str) -> str:
    """A run's directory name: algorithm, env, grid point, seed and ``digest`` (``fingerprint``),
    each made safe for a file name."""
    tag = "_".join(f"{k}{json.dumps(v, sort_keys=True)}" for k, v in point.items())
    return "__".join(_slug(x) for x in (algo, env, tag, f"s{seed}", digest) if x and _slug(x))


def _is_int(v: Any, minimum: int) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= minimum


def _mapping(key: str, value: Any, depth: int) -> None:
    """``value`` (the sweep's ``key``) is a mapping nested ``depth`` levels deep (settings: 1,
    env_settings: 2, ...); null stands for an empty one."""
    levels = [("sweep key", value)]
    for level in range(depth):
        nxt = []
        for where, v in levels:
            if v is None and level == 0:
                continue
            if not isinstance(v, dict):
                raise ValueError(f"{key} must be a mapping{' of mappings' * (depth - 1)}; {where} is {v!r}")
            nxt += [(f"{key}.{k}", sub) for k, sub in v.items()]
        levels = nxt


def _names(key: str, v: Any) -> None:
    if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
        raise ValueError(f"{key} must be a non-empty list of names, got {v!r}")


def _seeds(key: str, v: Any) -> None:
    if not (_is_int(v, 1) or (isinstance(v, list) and v and all(_is_int(x, 0) for x in v))):
        raise ValueError(f"seeds must be a count >= 1 or a non-empty list of integers >= 0, got {v!r}")


def _count(least: int) -> Callable[[str, Any], None]:
    def check(key: str, v: Any) -> None:
        if not _is_int(v, least):
            raise ValueError(f"{key} must be an integer >= {least}, got {v!r}")

    return check


def _string(key: str, v: Any) -> None:
    if not isinstance(v, str):
        raise ValueError(f"{key} must be a string, got {v!r}")


def _nested(depth: int) -> Callable[[str, Any], None]:
    return lambda key, v: _mapping(key, v, depth)


def _grid(key: str, v: Any) -> None:
    _mapping(key, v, 1)
    for k, axis in (v or {}).items():
        if not isinstance(axis, list) or not axis:
            raise ValueError(f"grid axis {k} must be a non-empty list of values, got {axis!r}")


def _variants(key: str, v: Any) -> None:
    _mapping(key, v, 1)
    for name, var in (v or {}).items():
        if not isinstance(var, dict) or not isinstance(var.get("algo"), str) or set(var) - {"algo", "settings"} \
                or not isinstance(var.get("settings", {}), dict):
            raise ValueError(f"variant {name} must be a mapping {{algo: <registered algorithm>, settings: {{...}}}}, "
                             f"got {var!r}")


def _family_axes(key: str, v: Any, fits: Callable[[Any], bool], what: str) -> None:
    """A block of grid axes keyed by actor family, each axis a non-empty list of ``what``."""
    _mapping(key, v, 2)
    for actor, axes in (v or {}).items():
        if actor not in ("npg", "ppo", "pg"):
            raise ValueError(f"{key} is keyed by actor family (npg, ppo, pg), got {actor!r}")
        for k, axis in axes.items():
            if not isinstance(axis, list) or not axis or not all(fits(x) for x in axis):
                raise ValueError(f"{key}.{actor}.{k} must be a non-empty list of {what}, got {axis!r}")


def _scale_grid(key: str, v: Any) -> None:
    _family_axes(key, v, lambda f: isinstance(f, (int, float)) and not isinstance(f, bool) and math.isfinite(f)
                 and f > 0, "positive factors")


def _actor_grid(key: str, v: Any) -> None:
    _family_axes(key, v, lambda x: True, "values")


def _select(key: str, v: Any) -> None:
    if v is None:
        return
    if not isinstance(v, dict) or "metric" not in v or set(v) - SELECT_KEYS:
        raise ValueError(f"select must be a mapping with 'metric' and optionally "
                         f"{', '.join(sorted(SELECT_KEYS - {'metric'}))}; got {v!r}")
    for k in set(v) & {"seeds", "steps", "window", *RUN_KEYS}:
        if not _is_int(v[k], 0 if k == "final_eval_episodes" else 1):
            raise ValueError(f"select.{k} must be an integer >= 1, got {v[k]!r}")
    if "window_rule" in v:
        check_window_rule(v["window_rule"], "select.window_rule")


WINDOW_RULES = {
    "steps": "the last `window` distinct evaluation steps, the final evaluation standing in for a periodic "
             "one at its step",
    "rows": "the last `window` rows of evaluations.csv, where a final evaluation at the last periodic one's "
            "step counts that policy twice (tops' rule before 2026-12-24, kept to reproduce its selections)",
}
"""The ways a run's score can read its last ``window`` evaluations (``window_rows``)."""


def check_window_rule(rule: Any, key: str = "window_rule") -> None:
    """Refuse a window rule other than those of ``WINDOW_RULES``, naming them."""
    if not isinstance(rule, str) or rule not in WINDOW_RULES:
        accepted = "; ".join(f"{name!r} ({what})" for name, what in WINDOW_RULES.items())
        raise ValueError(f"{key} must be one of {', '.join(map(repr, WINDOW_RULES))}, got {rule!r}: {accepted}")


def window_rows(rows: list, window: int, rule: str = "steps") -> list:
    """The evaluations (``rundir.Row``, in step order) a run's score averages: under ``rule``
    "steps" those at its last ``window`` distinct steps, the final evaluation taking the place of a
    periodic one at the same step (so no policy counts twice); under "rows" its last ``window``
    rows as written. A run of fewer gives all it has."""
    if not _is_int(window, 1):
        raise ValueError(f"window must be an integer >= 1 (the evaluations a run's score averages), got {window!r}")
    check_window_rule(rule)
    if rule == "rows":
        return rows[-window:]
    at: dict[int, Any] = {}
    for row in rows:  # the last row of each step, unless a final one came before it
        if row.step not in at or at[row.step].kind != "final":
            at[row.step] = row
    return [at[step] for step in sorted(at)][-window:]


def sweep_key(default: Any = dataclasses.MISSING, *, factory: Callable[[], Any] | None = None,
        check: Callable[[str, Any], None], run: bool = False):
    """A sweep key: ``check(key, value)`` refuses a bad value by name; ``run``: passed to each run
    (``tops.runs.train.train``'s evaluation and checkpoint options)."""
    meta = {"check": check, "run": run}
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Selection:
    """The ``select`` block: rerun each contender's and env's best grid point by ``metric``
    (``minimize``: lower is better; a run's score the mean of its last ``window`` evaluations,
    the final one included, read by ``window_rule``: ``WINDOW_RULES``) on ``seeds`` fresh seeds,
    with these run options where given."""

    metric: str
    minimize: bool = False
    window: int = 1
    window_rule: str = "steps"
    seeds: int | None = None
    steps: int | None = None
    eval_interval: int | None = None
    eval_episodes: int | None = None
    final_eval_episodes: int | None = None
    checkpoint_every: int | None = None

    def __post_init__(self) -> None:
        check_window_rule(self.window_rule, "select.window_rule")

    def to_dict(self) -> dict[str, Any]:
        """The block's keys away from their defaults, and ``window_rule`` wherever ``window`` is
        above 1 (a recorded block names the rule it selected by, whatever the default becomes)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name == "metric" or getattr(self, f.name) != f.default
                or (f.name == "window_rule" and self.window > 1)}


@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """A sweep (the module's docstring lists the keys), parsed and checked by ``parse``.

    Mappings left out are empty, run options left out (``None``) take ``train``'s defaults.
    ``to_dict`` gives back the keys as given, in their order (what ``sweep.json`` records)."""

    algos: list[str] = sweep_key(check=_names)
    envs: list[str] = sweep_key(check=_names)
    seeds: int | list[int] = sweep_key(1, check=_seeds)
    steps: int = sweep_key(check=_count(1))
    eval_interval: int | None = sweep_key(None, check=_count(1), run=True)
    eval_episodes: int | None = sweep_key(None, check=_count(1), run=True)
    final_eval_episodes: int | None = sweep_key(None, check=_count(0), run=True)
    checkpoint_every: int | None = sweep_key(None, check=_count(1), run=True)
    name: str | None = sweep_key(None, check=_string)
    settings: dict[str, Any] = sweep_key(factory=dict, check=_nested(1))
    grid: dict[str, list] = sweep_key(factory=dict, check=_grid)
    env_settings: dict[str, dict] = sweep_key(factory=dict, check=_nested(2))
    algo_settings: dict[str, dict] = sweep_key(factory=dict, check=_nested(2))
    actor_env_settings: dict[str, dict] = sweep_key(factory=dict, check=_nested(3))
    pair_settings: dict[str, dict] = sweep_key(factory=dict, check=_nested(3))
    variants: dict[str, dict] = sweep_key(factory=dict, check=_variants)
    scale_grid: dict[str, dict] = sweep_key(factory=dict, check=_scale_grid)
    actor_grid: dict[str, dict] = sweep_key(factory=dict, check=_actor_grid)
    select: Selection | None = sweep_key(None, check=_select)
    order: tuple[str, ...] = field(default=(), repr=False, compare=False)
    """The keys as the sweep gave them, in order (not a sweep key)."""

    @classmethod
    def parse(cls, spec: dict | SweepSpec) -> SweepSpec:
        """A sweep from its mapping (a YAML file's, or a dict): every key's type checked, each
        refused by name with what it accepts."""
        if isinstance(spec, SweepSpec):
            return spec
        if not isinstance(spec, dict):
            raise ValueError(f"a sweep is a mapping with keys {', '.join(sorted(SWEEP_KEYS))}, got {spec!r}")
        _bounded(spec, "the sweep")
        unknown = set(spec) - SWEEP_KEYS
        if unknown:
            raise ValueError(f"unknown sweep key(s) {', '.join(sorted(unknown))}; accepted: {', '.join(sorted(SWEEP_KEYS))}")
        for k in REQUIRED:
            if k not in spec:
                raise ValueError(f"a sweep needs {k!r}")
        for f in _keys():
            if f.name in spec or f.name == "seeds":
                f.metadata["check"](f.name, spec.get(f.name, f.default))
        values = {k: v for k, v in spec.items() if v is not None or k not in MAPPINGS}
        if values.get("select") is not None:
            values["select"] = Selection(**values["select"])
        return cls(**values, order=tuple(spec))

    def to_dict(self) -> dict[str, Any]:
        """The sweep's mapping: the keys given, in their order, then any other set away from its default."""
        keys = [*self.order, *(f.name for f in _keys() if f.name not in self.order and self._is_set(f))]
        out = {k: getattr(self, k) for k in keys}
        if self.select is not None and "select" in out:
            out["select"] = self.select.to_dict()
        return {k: v for k, v in out.items() if k in REQUIRED or v is not None}

    def _is_set(self, f: dataclasses.Field) -> bool:
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        return getattr(self, f.name) != default

    def replace(self, drop: tuple[str, ...] = (), **changes: Any) -> SweepSpec:
        """A copy with ``changes``, and the keys ``drop`` back at their defaults (and out of ``to_dict``)."""
        fields = {f.name: f for f in _keys()}
        for k in drop:
            f = fields[k]
            changes[k] = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        order = tuple(k for k in self.order if k not in drop) + tuple(k for k in changes if k not in self.order
                                                                         and k not in drop)
        return dataclasses.replace(self, **changes, order=order)

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)

    @property
    def run_args(self) -> dict[str, Any]:
        """The run options the sweep gives (``train``'s defaults fill the others)."""
        return {k: getattr(self, k) for k in RUN_KEYS if getattr(self, k) is not None}


def _keys() -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(SweepSpec) if "check" in f.metadata]


SWEEP_KEYS = frozenset(f.name for f in _keys())
REQUIRED = tuple(f.name for f in _keys() if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING)
MAPPINGS = frozenset(f.name for f in _keys() if f.default_factory is dict)
RUN_KEYS = tuple(f.name for f in _keys() if f.metadata["run"])
SELECT_KEYS = frozenset(f.name for f in dataclasses.fields(Selection))


def _contenders(spec: SweepSpec, registry: dict) -> dict[str, tuple[str, dict]]:
    """``label -> (registered algorithm, the variant's settings)`` for every ``algos`` entry."""
    variants = spec.variants
    out = {}
    for name in spec.algos:
        if name in variants:
            algo = variants[name]["algo"]
            if algo not in registry:
                raise ValueError(f"variant {name} is built on unknown algorithm {algo!r}; registered: {', '.join(registry)}")
            if name in registry:
                raise ValueError(f"variant name {name} is a registered algorithm; give the variant a name of its own")
            out[name] = (algo, dict(variants[name].get("settings") or {}))
        elif name in registry:
            out[name] = (name, {})
        else:
            raise ValueError(f"unknown algorithm {name!r} in the sweep; registered: {', '.join(registry)}"
                             + (f"; variants: {', '.join(variants)}" if variants else ""))
    return out


def _refuse_unknown_keys(spec: SweepSpec, contenders: dict, registry: dict) -> None:
    """Blocks keyed by env, algorithm or actor family must name ones the sweep has: a typo
    would leave its settings silently unused."""
    import difflib

    envs, labels = list(spec.envs), list(contenders)
    algos = sorted({*labels, *(algo for algo, _ in contenders.values())})
    actors = sorted({registry[algo].actor for algo, _ in contenders.values()})

    def check(where: str, keys, accepted: list[str], what: str, plural: str | None = None) -> None:
        for k in keys:
            if k not in accepted:
                close = difflib.get_close_matches(str(k), accepted, n=3, cutoff=0.5)
                raise ValueError(f"{where} names {what} {k!r}, which the sweep does not run"
                                 + (f" (did you mean {', '.join(close)}?)" if close else "")
                                 + f"; the sweep's {plural or what + 's'}: {', '.join(accepted)}")

    check("env_settings", spec.env_settings, envs, "env")
    check("algo_settings", spec.algo_settings, algos, "algorithm")
    check("pair_settings", spec.pair_settings, labels, "algorithm")
    check("actor_env_settings", spec.actor_env_settings, actors, "actor family", "actor families")
    for block in ("pair_settings", "actor_env_settings"):
        for outer, by_env in getattr(spec, block).items():
            check(f"{block}.{outer}", by_env, envs, "env")


def _points(spec: SweepSpec, actor: str, base: dict, where: str) -> list[dict]:
    """The grid points of one run's settings: ``grid`` crossed with its actor's ``actor_grid``
    and ``scale_grid``."""
    axes = {k: list(v) for k, v in spec.grid.items()}
    own = spec.actor_grid.get(actor) or {}
    for k, values in own.items():
        if k in axes or k in (spec.scale_grid.get(actor) or {}):
            raise ValueError(f"actor_grid.{actor}.{k} is also an axis of grid or scale_grid.{actor}; give each "
                             f"setting one axis")
        axes[k] = list(values)
    for k, factors in (spec.scale_grid.get(actor) or {}).items():
        if not isinstance(base.get(k), (int, float)) or isinstance(base.get(k), bool):
            raise ValueError(f"scale_grid.{actor}.{k} scales the value {where} gets from the sweep's blocks, "
                             f"and it has none: set {k} in settings, env_settings or actor_env_settings")
        axes[k] = [float(f"{base[k] * f:.6g}") for f in factors]
    keys = sorted(axes)
    return [dict(zip(keys, vals)) for vals in itertools.product(*(axes[k] for k in keys))] or [{}]


MAX_RUNS = 10_000  # runs a sweep may expand to unless its caller raises the bound (--max-runs)


def run_count(spec: SweepSpec) -> int:
    """How many runs a sweep expands to at most (a risk-neutral contender's runs do not multiply
    over a ``lam`` axis), counted without expanding it."""
    seeds = spec.seeds if isinstance(spec.seeds, int) else len(spec.seeds)  # a count is never listed out here
    per_point = len(spec.algos) * len(spec.envs) * seeds
    axes = [len(v) for v in spec.grid.values()]
    families = set(spec.scale_grid) | set(spec.actor_grid)
    scaled = max((math.prod(len(f) for k, f in {**spec.scale_grid.get(a, {}), **spec.actor_grid.get(a, {})}.items()
                            if k not in spec.grid) for a in families), default=1)
    return per_point * math.prod(axes) * scaled


def expand(spec: dict | SweepSpec, max_runs: int = MAX_RUNS) -> list[RunSpec]:
    """All runs of a sweep, validated: unknown keys, algorithms and envs raise ``ValueError``, and
    so does a sweep of more than ``max_runs`` runs."""
    from ..algorithms import REGISTRY
    from ..config import check_names, check_types, config_from_settings
    from ..envs.factory import check_env_id

    spec = SweepSpec.parse(spec)
    count = run_count(spec)
    if count > max_runs:
        raise ValueError(f"the sweep expands to {count} runs, more than the bound of {max_runs}; raise it "
                         f"(--max-runs) if you mean it")
    contenders = _contenders(spec, REGISTRY)
    for e in spec.envs:
        check_env_id(e)
    _refuse_unknown_keys(spec, contenders, REGISTRY)
    nested = [v for by_env in (spec.actor_env_settings | spec.pair_settings).values() for v in by_env.values()]
    for block in [spec.settings, spec.grid, *spec.env_settings.values(), *spec.algo_settings.values(), *nested,
                  *((v.get("settings") or {}) for v in spec.variants.values()), *spec.scale_grid.values(),
                  *spec.actor_grid.values()]:
        check_names(block)
        for key, where in (("seed", "the sweep's seeds key"), ("algo", "algos (or a variant's algo)")):
            if key in block:
                raise ValueError(f"{key} is not a setting of a sweep: it is given by {where}")
    by_algo, by_pair = spec.algo_settings, spec.pair_settings
    runs = []
    for (label, (algo, own)), env in itertools.product(contenders.items(), spec.envs):
        actor = REGISTRY[algo].actor
        base = {**spec.settings, **spec.env_settings.get(env, {}), **spec.actor_env_settings.get(actor, {}).get(env, {}),
                **by_algo.get(algo, {}), **own, **(by_algo.get(label, {}) if label != algo else {}),
                **by_pair.get(label, {}).get(env, {})}
        points = _points(spec, actor, base, f"{label} on {env}")
        if REGISTRY[algo].fixed.get("lam") is not None:  # scored on the sweep's objective all the same
            lam = base.pop("lam", None)
            if lam is not None:
                base.setdefault("eval_lam", lam)
            points = list({json.dumps(q, sort_keys=True): q for q in ({k: v for k, v in p.items() if k != "lam"}
                                                                      for p in points)}.values())
        for point, seed in itertools.product(points, spec.seed_list):
            settings = {**base, **point}
            try:
                check_types(config_from_settings(algo=algo, **settings))
            except (ValueError, TypeError) as exc:
                raise ValueError(f"settings of {label} on {env}{f' at grid point {point}' if point else ''}: {exc}") from None
            run_args = spec.run_args
            digest = fingerprint(algo, env, seed, spec.steps, settings, run_args)
            runs.append(RunSpec(run_name(label, env, point, seed, digest), algo, env, int(seed), int(spec.steps),
                                settings, run_args, point, digest, label))
    _refuse_duplicates(runs)
    return runs


def _refuse_duplicates(runs: list[RunSpec]) -> None:
    """Two identical runs would share one directory (and one result): a sweep lists each once."""
    seen: dict[str, RunSpec] = {}
    dupes = []
    for r in runs:
        if r.fingerprint in seen:
            dupes.append(r.name)
        seen.setdefault(r.fingerprint, r)
    if dupes:
        raise ValueError(f"the sweep lists the same run more than once: {', '.join(sorted(set(dupes)))} "
                         "(repeated seeds or grid values?); every run must differ in algo, env, seed or settings")
