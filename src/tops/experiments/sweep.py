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

import contextlib
import dataclasses
import hashlib
import itertools
import json
import math
import os
import re
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from . import rundir
from .rundir import run_path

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

    def in_sweep(self, sweep_dir: str | os.PathLike) -> rundir.SweepRun:
        """The run as ``rundir.sweep_runs`` states it, in ``sweep_dir``."""
        return rundir.SweepRun(Path(sweep_dir), self.name, self.algo, self.label, self.env, self.seed, self.steps,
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
        pass

    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        _re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"), list("-+0123456789"))
    return Loader


MAX_SWEEP_VALUES = 100_000  # nodes of a sweep file, aliases expanded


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


def fingerprint(algo: str, env: str, seed: int, steps: int, settings: dict, run_args: dict) -> str:
    """A short hash of everything that shapes a run: two runs share it only if they are the same."""
    blob = json.dumps([algo, env, seed, steps, settings, run_args], sort_keys=True, default=repr)
    return hashlib.sha256(blob.encode()).hexdigest()[:10]


def run_name(algo: str, env: str, point: dict, seed: int, digest: str) -> str:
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
    (``tops.experiments.run.train``'s evaluation and checkpoint options)."""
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
    per_point = len(spec.algos) * len(spec.envs) * len(spec.seed_list)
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


def run_group(runs: list[dict], sweep_dir: str) -> list[dict]:
    """Run (or resume) runs in their own directories in one process, those of one grid point
    that stand at the same step in lockstep (``tops.lockstep``: each as it would go alone); never
    raises: failures are recorded per run (``error.txt``), and a run that another process holds
    is skipped (status "busy")."""
    from ..persist import RunBusy, run_lock
    from ..threads import one_thread
    from .run import LiveRun, loop_many

    one_thread()
    t0 = time.perf_counter()
    specs = [RunSpec(**r) for r in runs]
    status = {s.name: "failed" for s in specs}
    with contextlib.ExitStack() as stack:
        live: list[LiveRun] = []
        for spec in specs:
            try:
                run_dir = run_path(sweep_dir, spec.name)
                stack.enter_context(run_lock(run_dir))
            except RunBusy:
                status[spec.name] = "busy"
                continue
            except Exception:  # noqa: BLE001 - e.g. a run directory that cannot be made
                continue
            try:
                rundir.clear_error(run_dir)
                prepared = _prepare(spec, run_dir)
            except Exception:  # noqa: BLE001 - a failing run must not stop its sweep
                rundir.write_error(run_dir, traceback.format_exc())
                continue
            if isinstance(prepared, LiveRun):
                stack.callback(prepared.close)
                live.append(prepared)
            else:
                status[spec.name] = "done"
        try:
            done = loop_many(live)
        except Exception:  # noqa: BLE001 - not one run's failure: every run of the group records it
            text = traceback.format_exc()
            done = {r.run_dir: RuntimeError(text) for r in live}
        for r in live:
            error = done.get(r.run_dir)
            if error is None:
                status[r.run_dir.name] = "done"
            else:
                rundir.write_error(r.run_dir, "".join(traceback.format_exception(error)))
    seconds = (time.perf_counter() - t0) / max(len(specs), 1)
    return [{"name": s.name, "status": status[s.name], "seconds": seconds, "steps": s.steps} for s in specs]


def _prepare(spec: RunSpec, run_dir: Path):
    """A new run made ready, or this sweep's own run made ready to resume (or its directory when
    finished); a directory holding a run of other settings (same name, other fingerprint) is
    refused, never mixed into the sweep."""
    from ..agent import make
    from .run import RUN_DEFAULTS, check_run_options, prepare_new, prepare_resume

    if (run_dir / rundir.CONFIG).exists():
        have = rundir.read_config(run_dir).get("fingerprint")
        if have != spec.fingerprint:
            raise ValueError(f"{run_dir} holds a run of other settings (fingerprint {have}, this sweep's run "
                             f"is {spec.fingerprint}); move it away or use another sweep directory")
        return prepare_resume(run_dir, None)
    check_run_options(steps=spec.steps, **spec.run_args)
    lam, settings = _lam_and_settings(spec)
    agent = make(spec.algo, spec.env, lam=lam, seed=spec.seed, **settings)
    try:
        args = {**RUN_DEFAULTS, **spec.run_args, "steps": spec.steps}
        return prepare_new(agent, spec.env, run_dir, args, ["tops", "sweep"], fingerprint=spec.fingerprint)
    except BaseException:
        agent.close()
        raise


def pack(runs: list[RunSpec], size: int) -> list[list[RunSpec]]:
    """The runs in groups of at most ``size`` seeds of one grid point (one contender, env and set
    of settings), each group one process of seeds in lockstep; groups in the order of their first
    run."""
    if not isinstance(size, int) or isinstance(size, bool) or size < 1:
        raise ValueError(f"pack must be a positive integer (seeds per process), got {size!r}")
    points: dict[str, list[RunSpec]] = {}
    for r in runs:
        key = json.dumps([r.algo, r.label, r.env, r.steps, r.settings, r.run_args], sort_keys=True, default=str)
        points.setdefault(key, []).append(r)
    return [group[i : i + size] for group in points.values() for i in range(0, len(group), size)]


def study_cost(sweep_dir: str | os.PathLike, seeds_per_process: int = 1, workers: int = 1,
               labels: list[str] | None = None) -> dict:
    """What a finished sweep's runs cost (those of the contenders ``labels``, or all): the runs in
    the processes ``pack`` makes of them at ``seeds_per_process``, a process's seconds the longest
    of its runs' (runs in lockstep share the process's clock); ``process_hours`` in all, and
    ``seeds_per_hour`` on ``workers`` cores, those hours spread evenly over them."""
    sweep_dir = Path(sweep_dir)
    runs = [RunSpec(**r) for r in rundir.read_sweep(sweep_dir)["runs"]]
    known = sorted({r.label for r in runs})
    unknown = sorted(set(labels or ()) - set(known))
    if unknown:
        raise ValueError(f"{sweep_dir} has no runs of {unknown}: its contenders are {known}")
    runs = [r for r in runs if labels is None or r.label in labels]
    if not runs:
        raise ValueError(f"{sweep_dir}: no runs to cost (labels {labels!r}; its contenders are {known})")
    seconds = []
    for group in pack(runs, seeds_per_process):
        times = [rundir.read_seconds(run_path(sweep_dir, r.name)) for r in group]
        missing = [r.name for r, t in zip(group, times) if t is None]
        if missing:
            raise ValueError(f"{sweep_dir}: runs not finished, so their cost is unknown: {', '.join(missing)} "
                             "(name only finished contenders with labels)")
        seconds.append(max(times))
    hours = sum(seconds) / 3600
    return {"runs": len(runs), "processes": len(seconds), "process_hours": hours,
            "seeds_per_process_hour": len(runs) / hours, "seeds_per_hour": workers * len(runs) / hours}


def _lam_and_settings(spec: RunSpec) -> tuple[float | None, dict[str, Any]]:
    settings = dict(spec.settings)
    return settings.pop("lam", None), settings


STARTED = ("done", "unfinished")  # runs whose config.json fixes their settings (an unfinished one resumes with it)


def drifted_defaults(runs: list[RunSpec], sweep_dir: Path) -> list[str]:
    """Where this code would configure a started run (finished, or unfinished: it resumes with
    its config.json) differently from how it was made: a default changed since (a fingerprint
    hashes only the sweep's explicit settings). One line per contender, env and setting, checked
    on the first started run of each group of seeds."""
    from ..agent import configure
    from ..algorithms import REGISTRY
    from ..config import with_predated
    from .run import same_value

    lines, seen = {}, set()  # a dict keeps the first of identical lines, in order
    for r in runs:
        group = (r.algo, r.env, json.dumps(r.settings, sort_keys=True, default=repr))
        run_dir = run_path(sweep_dir, r.name)
        if group in seen or rundir.status(run_dir) not in STARTED:
            continue
        seen.add(group)
        lam, settings = _lam_and_settings(r)
        try:
            cfg, _, act_spec = configure(r.algo, r.env, lam=lam, seed=r.seed, **settings)
            now = REGISTRY[r.algo].record(cfg, act_spec.discrete)  # a setting that would not apply cannot drift
        except Exception:  # noqa: BLE001 - such a run fails on its own, with its own error
            continue
        meta = rundir.read_config(run_dir)
        was = meta["config"]
        # a field the run predates is left out (a new setting's default keeps the old behaviour)
        # unless PREDATED says how such runs behaved; so is one the algorithm does not read
        known = with_predated(was)
        for key in sorted(set(known) & set(now) & REGISTRY[r.algo].accepts):
            if not same_value(known[key], now[key]):
                lines[f"{r.label} on {r.env}: {key} was {known[key]!r} "
                      f"(commit {str(meta.get('git_commit'))[:7]}), now {now[key]!r}"] = None
    return list(lines)


def software_changes(runs: list[RunSpec], sweep_dir: Path) -> list[str]:
    """The packages (and machine) whose versions differ between this process and the finished
    runs of the sweep that recorded them."""
    from .run import software

    now, seen = software(), {}
    for r in runs:
        run_dir = run_path(sweep_dir, r.name)
        if rundir.status(run_dir) == "done":
            for name, was in rundir.read_config(run_dir).get("software", {}).items():
                if now.get(name) != was:
                    seen.setdefault(f"{name} {was} there, {now.get(name, 'not installed')} here", None)
    return list(seen)


def run_sweep(
    spec: dict | SweepSpec,
    sweep_dir: str | os.PathLike,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    report: Callable[[str], None] = print,
    allow_drift: bool = False,
    max_runs: int = MAX_RUNS,
    seeds_per_process: int = 1,
    start_within: float | None = None,
) -> list[dict]:
    """Run every unfinished run of ``spec`` under ``sweep_dir`` with the chosen backend.

    ``start_within`` (seconds, local backend): start no work item later than this after the
    call; the ones running then finish, the rest stay for the next call (a wall-clock limit: a
    batch job or a machine lent for hours leaves no run half-trained).

    ``seeds_per_process`` packs up to that many seeds of a grid point into one worker process,
    trained in lockstep (``tops.lockstep``; each run's files are those it writes alone): fewer,
    longer work items, and the per-step work of a process shared by its seeds.

    Before running any, the finished runs are compared with how this code configures their
    settings: where a default has changed since they ran, the missing runs would silently train
    under other settings than the finished ones, so the sweep refuses (``allow_drift=True`` runs
    them anyway, and says which settings differ).
    """
    if backend not in ("local", "ray"):
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if start_within is not None:
        if isinstance(start_within, bool) or not isinstance(start_within, (int, float)) or not start_within > 0:
            raise ValueError(f"start_within must be a positive number of seconds, got {start_within!r}")
        if backend == "ray":
            raise ValueError("start_within applies to the local backend (Ray schedules every run at once)")
    deadline = None if start_within is None else time.monotonic() + start_within
    pack([], seeds_per_process)  # a bad size is refused before anything is written
    spec = SweepSpec.parse(spec)
    runs = expand(spec, max_runs)
    sweep_dir = Path(sweep_dir)
    (sweep_dir / "runs").mkdir(parents=True, exist_ok=True)
    record = {"spec": spec.to_dict(), "runs": [asdict(r) for r in runs]}
    with _sweep_lock(sweep_dir, record):
        rundir.write_sweep(sweep_dir, record)
        return _run_all(spec, runs, sweep_dir, workers, backend, address, report, allow_drift, seeds_per_process,
                        deadline)


@contextlib.contextmanager
def _sweep_lock(sweep_dir: Path, record: dict):
    """Hold ``SWEEP_DIR/.sweep.lock`` while the sweep runs. A second process of the same sweep
    joins in (each run has its own lock); one of another definition is refused, since it would
    replace the sweep.json the first one reads."""
    from ..persist import try_lock

    fd = os.open(sweep_dir / ".sweep.lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        if not try_lock(fd):
            try:
                running = rundir.read_sweep(sweep_dir)
            except rundir.RunFileError:
                running = None
            if running is None or json.loads(json.dumps(running.get("spec"))) != json.loads(json.dumps(record["spec"])):
                raise ValueError(f"another tops sweep of another definition is running in {sweep_dir} (it holds "
                                 f"{sweep_dir / '.sweep.lock'}); wait for it to end, or give this sweep another --out") from None
        yield
    finally:
        os.close(fd)


def _run_all(spec: SweepSpec, runs: list[RunSpec], sweep_dir: Path, workers: int, backend: str,
             address: str | None, report: Callable[[str], None], allow_drift: bool,
             seeds_per_process: int = 1, deadline: float | None = None) -> list[dict]:
    """``run_sweep`` once the sweep's record is written."""
    # seed by seed: an interrupted sweep holds the first seeds of every contender, not all of a few
    statuses = [rundir.status(run_path(sweep_dir, r.name)) for r in runs]
    todo = sorted((r for r, st in zip(runs, statuses) if st != "done"),
                  key=lambda r: r.seed)  # a stable sort keeps each seed's runs in order
    # runs trained afresh would take today's defaults beside started runs made under others
    if "new" in statuses and any(st in STARTED for st in statuses):
        drift = drifted_defaults(runs, sweep_dir)
        if drift:
            listing = "\n  ".join(drift)
            if not allow_drift:
                raise ValueError(
                    f"the started runs under {sweep_dir / 'runs'} were made with other defaults than this "
                    f"code resolves, so the {statuses.count('new')} runs to train afresh would not match them:\n"
                    f"  {listing}\nrun the sweep from the commit named (each run's config.json records it), or "
                    f"name these settings in the sweep (new fingerprints: every run is trained afresh), or pass "
                    f"--allow-drift to mix them knowingly")
            report(f"warning: started runs were made with other defaults (--allow-drift):\n  {listing}")
    if todo and len(todo) < len(runs):
        changed = software_changes(runs, sweep_dir)
        if changed:  # not refused: the settings match, only the floating-point results may differ
            report(f"note: finished runs of this sweep ran under other software ({'; '.join(changed)}); "
                   f"the missing runs cannot reproduce them bit for bit")
    report(f"{len(runs)} runs: {len(runs) - len(todo)} already done, {len(todo)} to run ({backend}, {workers} workers)")
    others = sorted({p.name for p in (sweep_dir / "runs").iterdir() if p.is_dir()} - {r.name for r in runs})
    if others:  # runs of earlier settings keep their directories; the sweep neither uses nor mixes them
        report(f"note: {len(others)} run director{'y' if len(others) == 1 else 'ies'} under {sweep_dir / 'runs'} "
               f"belong to other settings and are not part of this sweep")
    results: list[dict] = []
    t0, steps_done = time.perf_counter(), 0

    def progress(res: dict) -> None:
        nonlocal steps_done
        results.append(res)
        steps_done += res["steps"] if res["status"] == "done" else 0
        failed = sum(r["status"] == "failed" for r in results)
        busy = sum(r["status"] == "busy" for r in results)
        running = min(workers, len(todo) - len(results))
        status = "skipped: another process is running it" if res["status"] == "busy" else res["status"]
        report(f"[{len(results)}/{len(todo)}] {res['name']}: {status} ({res['seconds']:.0f} s) | "
               f"done {len(results) - failed - busy}, running {running}, failed {failed}, skipped {busy}, "
               f"{steps_done / max(time.perf_counter() - t0, 1e-9):.0f} steps/s")

    payloads = [[asdict(r) for r in group] for group in pack(todo, seeds_per_process)]
    may_start = (lambda: True) if deadline is None else (lambda: time.monotonic() < deadline)
    if backend == "ray":
        _run_ray(payloads, str(sweep_dir), address, progress)
        left = []
    elif workers == 1:
        left = list(payloads)
        while left and may_start():
            for res in run_group(left.pop(0), str(sweep_dir)):
                progress(res)
    else:
        left = _run_processes(payloads, str(sweep_dir), workers, progress, may_start)
    if left:
        n = sum(len(p) for p in left)
        report(f"{n} run(s) not started: the time to start runs (start_within) is over; run the sweep again "
               f"to train them")
    return results


def _run_processes(payloads: list[dict], sweep_dir: str, workers: int, progress,
                   may_start: Callable[[], bool] = lambda: True) -> list:
    """Each group of runs (``pack``) in a worker process of its own, ``workers`` at a time, while
    ``may_start()``; returns the groups not started. A worker that dies (an out-of-memory kill, a
    crash in native code) fails its runs alone, with an error.txt; the others go on. Workers die
    with the sweep's process (``PR_SET_PDEATHSIG`` on Linux)."""
    import multiprocessing
    from multiprocessing.connection import wait as wait_any

    ctx = multiprocessing.get_context()
    queue, running = list(payloads), {}
    while (queue and may_start()) or running:
        while queue and len(running) < workers and may_start():
            payload = queue.pop(0)
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_worker, args=(payload, sweep_dir, send, os.getpid()), daemon=True)
            proc.start()
            send.close()
            running[proc.sentinel] = (proc, payload, recv)
        for sentinel in wait_any(list(running)):
            proc, payload, recv = running.pop(sentinel)
            proc.join()
            try:
                result = recv.recv() if recv.poll() else None
            except EOFError:  # the worker died before it sent a result
                result = None
            recv.close()
            for res in result if result is not None else [_worker_died(p, sweep_dir, proc.exitcode) for p in payload]:
                progress(res)
    return queue


def _worker(payload: list[dict], sweep_dir: str, conn, parent: int) -> None:
    _die_with_parent(parent)
    conn.send(run_group(payload, sweep_dir))
    conn.close()


def _die_with_parent(parent: int) -> None:
    """Have the kernel kill this process when its parent dies (Linux), so a killed sweep leaves
    no workers behind training on; elsewhere a no-op."""
    import ctypes
    import signal
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def _worker_died(payload: dict, sweep_dir: str, exitcode: int | None) -> dict:
    how = (f"was killed by signal {-exitcode}" + (" (SIGKILL, as an out-of-memory kill does)" if exitcode == -9 else "")
           if exitcode is not None and exitcode < 0 else f"exited with code {exitcode} without a result")
    text = (f"the worker process training this run {how}. The other runs of the sweep went on; rerunning the "
            f"sweep resumes this run from its last checkpoint.\n")
    try:
        rundir.write_error(run_path(sweep_dir, payload["name"]), text)
    except OSError:
        pass
    return {"name": payload["name"], "status": "failed", "seconds": 0.0, "steps": payload["steps"]}


def _run_ray(payloads: list[dict], sweep_dir: str, address: str | None, progress) -> None:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the extra
        raise ValueError("the ray backend needs Ray: pip install 'tops[ray]'") from exc
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    try:
        # one task per group; a task whose worker dies is retried, and run_group resumes from checkpoints
        remote = ray.remote(num_cpus=1, max_retries=3)(run_group)
        pending = {remote.remote(p, sweep_dir): p for p in payloads}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                for res in _ray_result(ray, ref, pending.pop(ref), sweep_dir):
                    progress(res)
    finally:
        if started:
            ray.shutdown()


def _ray_result(ray, ref, payload: list[dict], sweep_dir: str) -> list[dict]:
    """A task's results; a task that failed past its retries fails its runs alone, as a run that
    raises does on the local backend."""
    try:
        return ray.get(ref)
    except Exception:  # noqa: BLE001 - e.g. ray.exceptions.WorkerCrashedError
        text = "the Ray task of this run failed past its retries:\n" + traceback.format_exc()
        for p in payload:
            rundir.write_error(run_path(sweep_dir, p["name"]), text)
        return [{"name": p["name"], "status": "failed", "seconds": 0.0, "steps": p["steps"]} for p in payload]


def select_best(sweep_dir: str | os.PathLike, metric: str, minimize: bool = False,
                runs: list[RunSpec] | None = None, window: int = 1, window_rule: str = "steps") -> dict:
    """``best_points``, saved to ``SWEEP_DIR/selection.json`` and returned."""
    selection = best_points(sweep_dir, metric, minimize, runs, window, window_rule)
    rundir.write_selection(Path(sweep_dir), metric, selection)
    return selection


def point_scores(sweep_dir: str | os.PathLike, metric: str, runs: list[RunSpec] | None = None,
                 window: int = 1, window_rule: str = "steps") -> dict[tuple[str, str, str], list[float]]:
    """Every grid point's scores: ``{(label, env, settings as sorted JSON): [score per seed]}``, a
    score each complete run's mean ``metric`` over its last ``window`` evaluations (the final one
    included), read by ``window_rule`` (``window_rows``); runs that failed, are unfinished or were
    extended past the sweep's budget, and NaN scores, do not count. ``runs``: the sweep's runs
    (default: those its sweep.json lists)."""
    rundir.column(metric)  # an unknown metric is refused by name
    window_rows([], window, window_rule)  # so are a bad window and rule, before any run is read
    sweep_dir = Path(sweep_dir)
    stated = rundir.sweep_runs(sweep_dir) if runs is None else [r.in_sweep(sweep_dir) for r in runs]
    scores: dict[tuple[str, str, str], list[float]] = {}
    for r in stated:
        res = r.result()
        value = (float(np.mean([row.value(metric) for row in window_rows(res.rows, window, window_rule)]))
                 if res.excluded is None else math.nan)
        if math.isfinite(value):  # NaN never wins
            scores.setdefault((r.label, r.env, json.dumps(r.grid_point, sort_keys=True)), []).append(value)
    return scores


def best_points(sweep_dir: str | os.PathLike, metric: str, minimize: bool = False,
                runs: list[RunSpec] | None = None, window: int = 1, window_rule: str = "steps") -> dict:
    """Per contender (algorithm or variant) and env, the grid point with the best mean ``metric``
    over seeds (``point_scores``); a tie keeps the grid point whose settings come first as sorted
    JSON text (string order: 0.0003 before 0.003 before 3e-05): ``{label: {env: {"settings",
    "score", "seeds"}}}``. ``runs``: the sweep's runs (default: those its sweep.json lists)."""
    selection: dict[str, dict[str, dict]] = {}
    for (algo, env, point), vals in sorted(point_scores(sweep_dir, metric, runs, window, window_rule).items()):
        mean = float(np.mean(vals))
        best = selection.setdefault(algo, {}).get(env)
        if best is None or (mean < best["score"] if minimize else mean > best["score"]):
            selection[algo][env] = {"settings": json.loads(point), "score": mean, "seeds": len(vals)}
    return selection


def selected_spec(spec: dict | SweepSpec, selection: dict, seeds: int | None = None) -> SweepSpec:
    """The sweep of the chosen settings on fresh seeds (after the grid's own); ``seeds``, the
    budget and the evaluation keys come from the spec's ``select`` block where it gives them."""
    spec = SweepSpec.parse(spec)
    chosen = spec.select
    seeds = seeds or (chosen.seeds if chosen is not None else None)
    if not seeds:
        raise ValueError("how many fresh seeds? give final_seeds (--final-seeds) or select.seeds in the sweep")
    missing = [f"{label} on {env}" for label in spec.algos for env in spec.envs
               if env not in selection.get(label, {})]
    if missing:
        raise ValueError(f"no grid point of {', '.join(missing)} has a complete run to select from (every one "
                         f"failed or is unfinished: see their error.txt); nothing of these is trained with "
                         f"untuned defaults. Fix the failures and rerun the sweep, or drop these contenders")
    used = spec.seeds
    first = used if isinstance(used, int) else max(used) + 1
    pairs: dict[str, dict[str, dict]] = {}
    for label, by_env in selection.items():
        for env, choice in by_env.items():
            pairs.setdefault(label, {})[env] = {**spec.pair_settings.get(label, {}).get(env, {}), **choice["settings"]}
    run = {k: getattr(chosen, k) for k in ("steps", *RUN_KEYS) if chosen is not None and getattr(chosen, k) is not None}
    return spec.replace(drop=("grid", "scale_grid", "actor_grid", "select"), **run, seeds=list(range(first, first + seeds)),
                        pair_settings=pairs, name=f"{spec.name if spec.name is not None else 'sweep'}-selected")


def waiting_runs(sweep_dir: str | os.PathLike, names: list[str]) -> list[str]:
    """Those of the runs ``names`` of ``sweep_dir`` that are not started or not finished (another
    process may be training them): a selection waits for them."""
    return [n for n in names if rundir.status(run_path(sweep_dir, n)) in ("new", "unfinished")]


def selected_runs(sweep_dir: str | os.PathLike, window_rule: str | None = None) -> list[rundir.SweepRun]:
    """The final runs (under ``SWEEP_DIR/selected``) of the selection a sweep's finished grid makes
    by its recorded select block, read with ``window_rule`` in place of the block's own where given:
    the runs ``tops sweep`` trains for that selection, named as it names them, whether or not
    ``selected/sweep.json`` lists them now (a selection by another rule lists others, and the
    directories of both stay side by side). Refused while a grid run is not finished."""
    sweep_dir = Path(sweep_dir)
    record = rundir.read_sweep(sweep_dir)
    spec = SweepSpec.parse(record["spec"])
    if spec.select is None:
        raise ValueError(f"{sweep_dir / rundir.SWEEP} records no select block: its sweep selects nothing")
    waiting = waiting_runs(sweep_dir, [r["name"] for r in record["runs"]])
    if waiting:
        raise ValueError(f"{len(waiting)} grid run(s) of {sweep_dir} are not finished (e.g. {waiting[0]}): its "
                         f"selection waits for every one")
    chosen = spec.select
    rule = chosen.window_rule if window_rule is None else window_rule
    selection = best_points(sweep_dir, chosen.metric, chosen.minimize, window=chosen.window, window_rule=rule)
    return [r.in_sweep(sweep_dir / "selected") for r in expand(selected_spec(spec, selection))]
