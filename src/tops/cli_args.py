"""The command line's text options read into values: settings and grid axes, durations, seed and
lambda lists, contender pairs and groups. Each refuses malformed text with a message that says
what the option takes."""

from __future__ import annotations

import json

MAX_LOCKSTEP_SEEDS = 256  # seeds one `tops train --seeds` process trains side by side


def parse_value(v: str):
    """A command-line value: JSON when it parses (numbers, true/false, lists, mappings), else the
    string itself (the config's type check then names what the setting accepts)."""
    try:
        return json.loads(v)
    except json.JSONDecodeError:
        return v
    except RecursionError:
        raise ValueError(f"the value {v[:12]}... nests deeper than JSON can be read here; no setting takes "
                         f"more than a few levels") from None


def parse_settings(pairs: list[str], option: str = "--set") -> dict:
    """``["width=512", "critic=v"]`` -> ``{"width": 512, "critic": "v"}``."""
    out = {}
    for p in pairs:
        k, eq, v = p.partition("=")
        if not eq or not k:
            raise ValueError(f"{option} takes KEY=VALUE, got {p!r}")
        out[k] = parse_value(v)
    return out


def parse_grid(pairs: list[str]) -> dict:
    """``["critic_lr=1e-3,1e-4"]`` -> ``{"critic_lr": [0.001, 0.0001]}`` (an empty axis stays empty:
    the sweep refuses it)."""
    axes = {}
    for p in pairs:
        k, eq, vals = p.partition("=")
        if not eq or not k:
            raise ValueError(f"--grid takes KEY=V1,V2,..., got {p!r}")
        axes[k] = [parse_value(v) for v in vals.split(",")] if vals else []
    return axes


def parse_duration(text: str, option: str) -> float:
    """``"2h"``, ``"90m"``, ``"1h30m"``, ``"45s"`` or a number of seconds -> seconds (positive)."""
    import re

    t = text.strip().lower()
    parts = re.fullmatch(r"(?:(\d+(?:\.\d+)?)h)?(?:(\d+(?:\.\d+)?)m)?(?:(\d+(?:\.\d+)?)s?)?", t)
    if not t or parts is None or not any(parts.groups()):
        raise ValueError(f"{option} takes a duration such as 2h, 90m, 1h30m or 3600s, got {text!r}")
    h, m, sec = (float(x) if x else 0.0 for x in parts.groups())
    seconds = 3600 * h + 60 * m + sec
    if seconds <= 0:
        raise ValueError(f"{option} must be a positive duration, got {text!r}")
    return seconds


def parse_seeds(text: str) -> list[int]:
    """``"0-9"``, ``"0,3,7"`` or ``"0-4,10"`` -> the seeds, in order (each at most once); at most
    ``MAX_LOCKSTEP_SEEDS`` of them, counted before any list is made."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        try:
            first, last = int(lo), int(hi) if dash else int(lo)
        except ValueError:
            raise ValueError(f"--seeds takes integers and ranges such as 0-9 or 0,3,7 or 0-4,10; got {text!r}") from None
        if len(seeds) + max(last - first + 1, 0) > MAX_LOCKSTEP_SEEDS:
            raise ValueError(f"--seeds {text} names more than {MAX_LOCKSTEP_SEEDS} seeds, the most one process trains "
                             f"in lockstep; for more, run a sweep (tops sweep --seeds N --workers W)")
        seeds += list(range(first, last + 1))
    if not seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds must name distinct seeds >= 0 (such as 0-9), got {text!r}")
    return seeds


def parse_lams(text: str) -> list[float]:
    """``"0,1,3"`` -> ``[0.0, 1.0, 3.0]``: distinct lambdas >= 0, in the order given."""
    from .objective import check_lam

    try:
        values = [check_lam(float(part)) for part in text.split(",") if part.strip()]
    except ValueError:
        values = []
    if not values or len(set(values)) != len(values):
        raise ValueError(f"--lam must list distinct numbers >= 0, comma-separated (such as 0,1,3,10), got {text!r}")
    return values


def parse_pairs(texts: list[str]) -> list[tuple[str, str]]:
    """``["a/b,c"]`` -> ``[("a", "c"), ("b", "c")]``: every X against every Y of each ``X,Y``."""
    pairs = []
    for text in texts:
        sides = text.split(",")
        if len(sides) != 2 or not all(sides):
            raise ValueError(f"--pair takes X,Y (contender labels, several joined by /), got {text!r}")
        pairs += [(x, y) for x in sides[0].split("/") for y in sides[1].split("/") if x != y]
    return pairs


def parse_group(text: str) -> tuple[str, list[str]]:
    """``"npg=tops-npg-q,npg"`` -> ``("npg", ["tops-npg-q", "npg"])``."""
    name, sep, labels = text.partition("=")
    if not sep or not name or not labels:
        raise ValueError(f"--group takes NAME=LABEL1,LABEL2,..., got {text!r}")
    return name, [x.strip() for x in labels.split(",") if x.strip()]
