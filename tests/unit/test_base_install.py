"""``import tops`` and a short run on what a base install has: no optional package (MuJoCo, Ray,
envpool, Stable-Baselines3, SciPy, TensorBoard) and no ``fcntl`` (as on Windows)."""

import subprocess
import sys

import pytest

HIDDEN = ("mujoco", "ray", "envpool", "stable_baselines3", "scipy", "tensorboard")


def _python(code: str, hidden=HIDDEN) -> subprocess.CompletedProcess:
    hide = "".join(f"sys.modules[{m!r}] = None\n" for m in hidden)
    return subprocess.run([sys.executable, "-c", f"import sys\n{hide}{code}"], capture_output=True, text=True,
                          timeout=300)


def test_tops_imports_and_trains_without_the_optional_packages(tmp_path):
    done = _python("import tops\n"
                   f"tops.make('tops-npg', 'CartPole-v1', n_steps=32, n_envs=2).learn(64)\nprint('trained')")
    assert done.returncode == 0 and "trained" in done.stdout, done.stderr[-2000:]


@pytest.mark.parametrize("hidden", [("fcntl",), (*HIDDEN, "fcntl")])
def test_tops_imports_where_there_is_no_fcntl(hidden):
    done = _python("import tops, tops.persist\nprint(tops.persist.fcntl is None)", hidden)
    assert done.returncode == 0 and done.stdout.strip() == "True", done.stderr[-2000:]


def test_a_run_directory_lock_refuses_a_second_descriptor(tmp_path):
    import os

    from tops.persist import try_lock

    path = tmp_path / "lock"
    a, b = (os.open(path, os.O_RDWR | os.O_CREAT) for _ in range(2))
    try:
        assert try_lock(a) and not try_lock(b)
    finally:
        os.close(a)
    try:
        assert try_lock(b)  # closing the holder released it
    finally:
        os.close(b)


def test_the_command_line_trains_summarises_plots_and_reloads_without_the_optional_packages(tmp_path):
    run, fig = tmp_path / "run", tmp_path / "fig"
    code = ("from tops.cli import app\n"
            "import sys\n"
            "def call(*args):\n"
            "    try:\n"
            "        app(list(args), standalone_mode=False)\n"
            "    except SystemExit as e:\n"
            "        if e.code: raise\n"
            f"call('train', '--algo', 'tops-ppo', '--env', 'tops/Portfolio-v0', '--lam', '3', '--steps', '256',"
            f" '--eval-interval', '256', '--eval-episodes', '2', '--final-eval-episodes', '2', '--set', 'n_envs=2',"
            f" '--set', 'n_steps=64', '--quiet', '--out', {str(run)!r})\n"
            f"call('plot', {str(run)!r}, '--out', {str(fig)!r})\n"
            f"call('evaluate', {str(run)!r}, '--episodes', '2')\n")
    done = _python(code, (*HIDDEN, "rliable", "pandas"))
    assert done.returncode == 0, done.stderr[-3000:]
    assert "J_lambda" in done.stdout and "files" in done.stdout  # the summary
    assert (fig / "return_mean.png").exists() and (fig / "final_table.md").exists()
    assert "return_mean" in done.stdout.split("figure:")[-1]  # evaluate's table, after the plot
