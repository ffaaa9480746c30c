"""The probe's cases, by the class of failure each one probes: the classes of the hostile report
of 2026-12-24 and their neighbours, written afresh (none is one of that report's own cases)."""

from __future__ import annotations

import json
import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

TINY = ["--steps", "1024", "--eval-interval", "256", "--eval-episodes", "2", "--final-eval-episodes", "2",
        "--set", "n_envs=2", "--set", "n_steps=64", "--quiet"]


@dataclass
class Case:
    """One command (``{name}`` fills in a prepared run; ``{dir}`` is the case's own directory), the
    class of failure it probes, its expected exit status and the words its message must hold;
    ``setup`` prepares the case's directory, ``check`` says whether what it left is right."""

    name: str
    probes: str
    argv: list[str]
    expect_rc: int = 2
    words: tuple[str, ...] = ()
    setup: Callable[[Path, dict], None] | None = None
    check: Callable[[Path, dict], bool] | None = None
    check_class: str = "silently wrong"


def tops_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "tops.cli", *args]


def _copy(src_key: str, name: str = "run"):
    def setup(d: Path, fx: dict) -> None:
        shutil.copytree(fx[src_key], d / name)
    return setup


def _then(*steps):
    def setup(d: Path, fx: dict) -> None:
        for s in steps:
            s(d, fx)
    return setup


def _unfinished(d: Path, fx: dict) -> None:
    """The copied run as killed after its first checkpoint."""
    run = d / "run"
    (run / "final.json").unlink()
    (run / "model.pt").unlink()
    for f in sorted((run / "checkpoints").iterdir())[1:]:
        f.unlink()


def _foreign_newest_checkpoint(d: Path, fx: dict) -> None:
    newest = sorted((Path(fx["fin_ppo"]) / "checkpoints").iterdir())[-1]
    shutil.copy(newest, d / "run" / "checkpoints" / newest.name)


def _fingerprint(run: Path) -> str:
    return json.loads((run / "config.json").read_text())["fingerprint"]


def _resumed_own(d: Path, fx: dict) -> bool:
    run = d / "run"
    final = json.loads((run / "final.json").read_text())
    foreign = [f for f in (run / "checkpoints").iterdir() if _fingerprint(Path(fx["fin_ppo"])) in f.name]
    return final.get("fingerprint") == _fingerprint(run) and len(foreign) == 1 and \
        (run / "evaluations.csv").read_bytes() == (Path(fx["fin"]) / "evaluations.csv").read_bytes()


def _snapshot(d: Path, fx: dict) -> None:
    run = d / "run"
    (d / "before.json").write_text(json.dumps({str(p): p.stat().st_size for p in sorted(run.rglob("*")) if p.is_file()}))


def _unchanged(d: Path, fx: dict) -> bool:
    run = d / "run"
    now = {str(p): p.stat().st_size for p in sorted(run.rglob("*")) if p.is_file()}
    return now == json.loads((d / "before.json").read_text())


def _cut_checkpoints(d: Path, fx: dict) -> None:
    for f in (d / "run" / "checkpoints").iterdir():
        f.write_bytes(f.read_bytes()[:300])


def _foreign_model(d: Path, fx: dict) -> None:
    shutil.copy(Path(fx["fin_ppo"]) / "model.pt", d / "run" / "model.pt")


def _file(name: str, text: str):
    def setup(d: Path, fx: dict) -> None:
        (d / name).write_text(text)
    return setup


def _shared_model(d: Path, fx: dict) -> None:
    import torch

    from tops.persist import read_model

    payload = read_model(Path(fx["fin"]) / "model.pt")
    x = [0.0] * 10
    for _ in range(7):
        x = [x] * 10
    torch.save({**payload, "extra": {**payload["extra"], "x": x}}, d / "run" / "model.pt")


def _symlink_loop(d: Path, fx: dict) -> None:
    os.symlink(d / "loop", d / "loop")


def _nothing_outside(d: Path, fx: dict) -> bool:
    return not (d.parent / "escape.png").exists() and not (d.parent.parent / "escape.png").exists()


NAN_ENV = ("import sys, gymnasium as gym, numpy as np\n"
           "from tops.cli import app\n"
           "from tops.config import Config\n"
           "from tops.seeding import stream_seed\n"
           "POISON = {stream_seed(0, 'eval-rounds', Config().seeding, 1) + i for i in range(2)}  # seed 0's 2nd\n"
           "class E(gym.Env):\n"
           "    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32); action_space = gym.spaces.Discrete(2)\n"
           "    def reset(self, *, seed=None, options=None):\n"
           "        super().reset(seed=seed); self.t = 0\n"
           "        if seed is not None: self.bad = seed in POISON\n"
           "        return np.zeros(1, np.float32), {}\n"
           "    def step(self, a):\n"
           "        self.t += 1; r = float('nan') if getattr(self, 'bad', False) and self.t == 2 else 1.0\n"
           "        return np.zeros(1, np.float32), r, False, self.t >= 5, {}\n"
           "gym.register('probe/Nan-v0', entry_point=E)\n"
           "sys.argv = ['tops'] + sys.argv[1:]\n"
           "app()\n")


def _nan_script(d: Path, fx: dict) -> None:
    (d / "nan_env.py").write_text(NAN_ENV)


CASES = [
    # a run directory is claimed whole
    Case("new run beside another run's final.json", "silently wrong",
         tops_cmd("train", "--algo", "tops-ppo", "--env", "CartPole-v1", *TINY, "--out", "{dir}/run"),
         words=("is not empty (it holds final.json)",), setup=lambda d, fx: (d / "run").mkdir() or shutil.copy(
             Path(fx["fin"]) / "final.json", d / "run" / "final.json")),
    Case("resume beside another run's newer checkpoint", "silently wrong",
         tops_cmd("train", "--resume", "{dir}/run", "--quiet"), expect_rc=0,
         setup=_then(_copy("fin"), _unfinished, _foreign_newest_checkpoint), check=_resumed_own),
    Case("longer resume, every checkpoint cut", "data loss",
         tops_cmd("train", "--resume", "{dir}/run", "--steps", "4096", "--quiet"),
         words=("cannot continue to 4096 steps", "left as it is"),
         setup=_then(_copy("fin"), _cut_checkpoints, _snapshot), check=_unchanged, check_class="data loss"),
    Case("rerun into a finished copy of the run", "silently wrong",
         tops_cmd("rerun", "{fin}", "--out", "{dir}/run"), expect_rc=2, words=("not an interrupted rerun",),
         setup=_copy("fin")),
    Case("evaluate a run whose model.pt is another run's", "silently wrong",
         tops_cmd("evaluate", "{dir}/run", "--episodes", "2"), words=("belongs to another run",),
         setup=_then(_copy("fin"), _foreign_model)),
    # bounded work from small input
    Case("train --seeds 0-99999999", "memory exhaustion", tops_cmd("train", "--seeds", "0-99999999"),
         words=("more than 256 seeds",)),
    Case("sweep of 10^9 seeds", "memory exhaustion",
         tops_cmd("sweep", "--algo", "tops-npg", "--env", "CartPole-v1", "--seeds", "1000000000", "--out", "{dir}/s"),
         words=("expands to 1000000000 runs",)),
    Case("verify 10^7 instances", "memory exhaustion", tops_cmd("verify", "--instances", "10000000"),
         words=("more than 100,000",)),
    Case("hidden layers of 40,000 units", "memory exhaustion",
         tops_cmd("train", "--set", "net=mlp", "--set", "hidden=[40000,40000]", "--out", "{dir}/r"),
         words=("weights between two layers",)),
    Case("sweep file nested 300 deep", "traceback", tops_cmd("sweep", "{dir}/deep.yaml", "--out", "{dir}/s"),
         words=("nests deeper than 50 levels",), setup=_file("deep.yaml", "algos: " + "[" * 300 + "]" * 300 + "\n")),
    Case("--set value nested 50,000 deep", "traceback",
         tops_cmd("train", "--set", "width=" + "[" * 50000 + "]" * 50000, "--out", "{dir}/r"),
         words=("nests deeper than JSON",)),
    Case("model file of shared references", "hang", tops_cmd("evaluate", "{dir}/run", "--episodes", "2"),
         words=("shared references",), setup=_then(_copy("fin"), _shared_model)),
    Case("portfolio of 40 assets trains and is scored", "hang",
         tops_cmd("train", "--algo", "tops-ppo", "--env", "tops/Portfolio-v0", "--steps", "256", "--set",
                  "env_kwargs=" + json.dumps({"mu": [0.05] * 40, "vol": [0.1] * 40,
                                              "corr": [[float(i == j) for j in range(40)] for i in range(40)]}),
                  "--set", "n_steps=64", "--set", "n_envs=2", "--quiet", "--out", "{dir}/r"), expect_rc=0),
    # paths stay inside their root; inputs given twice
    Case("plot --metric with parent references", "writes outside its directory",
         tops_cmd("plot", "{sweep}", "--metric", "train/../../../escape", "--out", "{dir}/p"),
         words=("logs train/../../../escape",), check=_nothing_outside),
    Case("plot --group with parent references", "writes outside its directory",
         tops_cmd("plot", "{sweep}", "--group", "../../escape=tops-npg (lam=0)", "--out", "{dir}/p"), expect_rc=0,
         check=_nothing_outside),
    Case("plot --out in a symlink loop", "traceback", tops_cmd("plot", "{sweep}", "--out", "{dir}/loop/p"),
         words=("symbolic links",), setup=_symlink_loop),
    Case("frontier with the sweep given twice", "silently wrong",
         tops_cmd("frontier", "{sweep}", "--with", "{sweep}", "--out", "{dir}/f"), words=("is reached twice",)),
    # one run's failure is its own
    Case("seed 0 of two gets a NaN evaluation reward", "silently wrong",
         [os.sys.executable, "nan_env.py", "train", "--algo", "tops-npg", "--env", "probe/Nan-v0", "--seeds", "0,1",
          *TINY, "--out", "{dir}/runs"], expect_rc=2, words=("1 of 2 runs failed", "non-finite reward nan"),
         setup=_nan_script, check=lambda d, fx: (d / "runs" / "seed-1" / "final.json").exists() and not (
             d / "runs" / "seed-0" / "final.json").exists()),
    # one clear line
    Case("--set hidden=128", "traceback", tops_cmd("train", "--set", "hidden=128", "--out", "{dir}/r"),
         words=("hidden must be a list of layer widths",)),
    Case("env keyword CartPole does not take", "traceback",
         tops_cmd("train", "--set", 'env_kwargs={"gravity": 3}', "--out", "{dir}/r"), words=("takes no keyword 'gravity'",)),
    Case("portfolio mean of inf", "silently wrong",
         tops_cmd("train", "--env", "tops/Portfolio-v0", "--set", 'env_kwargs={"mu": [1e999, 0, 0, 0]}', "--out", "{dir}/r"),
         words=("finite numbers",)),
    Case("portfolio correlation above 1", "silently wrong",
         tops_cmd("train", "--env", "tops/Portfolio-v0", "--set",
                  'env_kwargs={"corr": [[1,2,0,0],[2,1,0,0],[0,0,1,0],[0,0,0,1]]}', "--out", "{dir}/r"),
         words=("correlation matrix",)),
    Case("bench --table with a negative rate", "traceback", tops_cmd("bench", "--table", "{dir}/m.json"),
         words=("must be a positive number",),
         setup=_then(_file("r.json", json.dumps({"env": "X", "median_sps": {"env-random": 10, "protocol-tops": -3},
                                                 "peak_rss_mb": {"protocol-tops": 5}})),
                     _file("m.json", json.dumps({"files": [{"file": "r.json", "commit": "a", "date": "d"}]})))),
    Case("verify --seeds 0", "traceback", tops_cmd("verify", "--seeds", "0"), words=("seeds must be a positive integer",)),
    Case("resume the same run three times over", "unclear message",
         tops_cmd("train", "--resume", "{fin}", "--resume", "{fin}", "--resume", "{fin}"), words=("is given twice",)),
    Case("lam of -0.5", "unclear message", tops_cmd("train", "--lam", "-0.5", "--out", "{dir}/r"), words=("lam",)),
    Case("steps of 0", "unclear message", tops_cmd("train", "--steps", "0", "--out", "{dir}/r"),
         words=("steps must be an integer >= 1",)),
    Case("status of a run directory", "unclear message", tops_cmd("status", "{fin}"), expect_rc=0,
         words=("run (", "1 runs: 1 done"), check=lambda d, fx: True),
    Case("frontier of an empty directory", "unclear message", tops_cmd("frontier", "{dir}"),
         words=("neither a sweep directory",)),
    Case("plot of a run that does not exist", "unclear message", tops_cmd("plot", "{dir}/nothing"),
         words=("nothing",)),
    Case("sb3 wrap with lam '2'", "silently wrong",
         [os.sys.executable, "-c", "import sys\nfrom tops.integrations import sb3\ntry:\n    sb3.wrap('CartPole-v1', "
          "lam='2')\nexcept ValueError as e:\n    print('error:', e)\n    sys.exit(2)"], words=("lam must be a real number",)),
]
