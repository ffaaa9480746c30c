"""The few lines ``tops train`` prints when a run ends: what the final evaluation measured, what
it cost, and where the run's files are."""

from __future__ import annotations

import os
from pathlib import Path

from ..runs import rundir


def run_summary(run_dir: str | os.PathLike) -> str:
    """A finished run's final evaluation (return with its spread, the per-step reward's mean and
    variance under ``sigma_pi`` and the ``J_lambda`` they trade, failures, episodes), its steps and
    seconds, and its files, as plain text; refused (``ValueError``) for a run that is not finished."""
    run_dir = Path(run_dir)
    final = rundir.read_final(run_dir)
    if final is None:
        raise ValueError(f"{run_dir} is not a finished run (no {rundir.FINAL}): there is nothing to summarise")
    meta = rundir.read_config(run_dir)
    m, cfg = final["metrics"], meta["config"]
    lam = cfg.get("eval_lam") if cfg.get("eval_lam") is not None else cfg["lam"]
    seconds = rundir.read_seconds(run_dir)
    at = f"lam {lam:g}"
    if cfg.get("lam_range") is not None:
        at = f"lam in [{cfg['lam_range'][0]:g}, {cfg['lam_range'][1]:g}] (shown at {lam:g})"
    lines = [
        f"{cfg['algo']} on {meta['env']}, seed {cfg['seed']}, {at}: {final['steps']:,} steps"
        + (f" in {seconds:.0f} s" if seconds is not None else ""),
        f"  return      {m['return_mean']:.4g} +- {m['return_std']:.3g} (std over {m['episodes']:g} episodes, "
        f"failure rate {m['failure_rate']:.2f})",
        f"  reward      mean {m['reward_mean_sigma']:.4g}, variance {m['reward_var_sigma']:.4g} under sigma_pi",
        f"  J_lambda    {m['j_lambda_sigma']:.4g} = mean - {lam:g} x variance",
        f"  files       {run_dir}/ ({rundir.ROWS}: every evaluation; {rundir.FINAL}: the final one; "
        f"`tops plot {run_dir}` draws it)",
    ]
    scored = [p for p in final.get("frontier") or [] if "metrics" in p]
    if scored:
        lines.insert(-1, "  frontier    J_lambda " + ", ".join(f"{p['metrics']['j_lambda_sigma']:.4g} at {p['lam']:g}"
                                                       for p in scored) + f" (`tops frontier {run_dir}` draws it)")
    return "\n".join(lines)


def seeds_summary(run_dirs: list[str | os.PathLike]) -> str:
    """Finished runs of one configuration on several seeds: a line per seed (final return and
    ``J_lambda``) and their medians."""
    import statistics

    lines, returns, js = [f"{'seed':>6} {'return':>10} {'J_lambda':>10}  run directory"], [], []
    for d in map(Path, run_dirs):
        final = rundir.read_final(d)
        if final is None:
            raise ValueError(f"{d} is not a finished run (no {rundir.FINAL}): there is nothing to summarise")
        m, seed = final["metrics"], rundir.read_config(d)["config"]["seed"]
        returns.append(m["return_mean"])
        js.append(m["j_lambda_sigma"])
        lines.append(f"{seed:>6} {m['return_mean']:>10.4g} {m['j_lambda_sigma']:>10.4g}  {d}")
    lines.append(f"{'median':>6} {statistics.median(returns):>10.4g} {statistics.median(js):>10.4g}")
    return "\n".join(lines)
