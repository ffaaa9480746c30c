"""tops.threads: one thread inside learn/evaluate unless the user chose a count."""

import pytest
import torch
from threadpoolctl import threadpool_info, threadpool_limits

from tops.threads import ENV_VAR, USER_VARS, limit_threads, thread_limit


def _blas_threads() -> list[int]:
    return [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]


@pytest.fixture
def pools(monkeypatch):
    """Pools at 2 threads before each test (as on a 2-core machine), whatever the host has, and
    none of the user's thread variables set."""
    for var in (ENV_VAR, *USER_VARS):
        monkeypatch.delenv(var, raising=False)
    before = torch.get_num_threads()
    with threadpool_limits(2):
        torch.set_num_threads(2)
        yield
    torch.set_num_threads(before)


def test_pools_are_limited_to_one_inside_and_restored_after(pools):
    assert _blas_threads() and set(_blas_threads()) == {2}
    with limit_threads():
        assert set(_blas_threads()) == {1}
        assert torch.get_num_threads() == 1
    assert set(_blas_threads()) == {2}
    assert torch.get_num_threads() == 2


def test_restored_after_an_exception(pools):
    with pytest.raises(RuntimeError), limit_threads():
        raise RuntimeError("boom")
    assert set(_blas_threads()) == {2} and torch.get_num_threads() == 2


def test_tops_num_threads_chooses_the_count(pools, monkeypatch):
    monkeypatch.setenv(ENV_VAR, "3")
    with limit_threads():
        assert set(_blas_threads()) == {3} and torch.get_num_threads() == 3
    monkeypatch.setenv(ENV_VAR, "0")  # leave the pools alone
    torch.set_num_threads(2)
    with limit_threads():
        assert set(_blas_threads()) == {2} and torch.get_num_threads() == 2


@pytest.mark.parametrize("var", USER_VARS)
def test_the_users_thread_variables_win(pools, monkeypatch, var):
    monkeypatch.setenv(var, "2")
    assert thread_limit() is None
    with limit_threads():
        assert set(_blas_threads()) == {2}
    monkeypatch.setenv(ENV_VAR, "1")  # TOPS_NUM_THREADS is the more specific choice
    assert thread_limit() == 1


@pytest.mark.parametrize("raw", ["-1", "two", "1.5"])
def test_bad_tops_num_threads_is_refused(monkeypatch, raw):
    monkeypatch.setenv(ENV_VAR, raw)
    with pytest.raises(ValueError, match="TOPS_NUM_THREADS must be an integer >= 0"):
        thread_limit()


def test_learn_and_evaluate_run_on_one_thread(pools):
    import tops

    seen = []
    agent = tops.make("tops-npg", "tops/RiskChain-v0", gamma=0.9, n_envs=1, n_steps=64)
    agent.learn(128, callback=lambda a: seen.append((torch.get_num_threads(), _blas_threads())))
    assert seen == [(1, [1] * len(_blas_threads()))] * 2
    cls = type(agent.policy)
    build_actor = cls.stacked_actor  # run_episodes builds its actor inside the block

    def spy(*args, **kwargs):
        seen.append(("eval", torch.get_num_threads(), _blas_threads()))
        return build_actor(*args, **kwargs)

    cls.stacked_actor = staticmethod(spy)
    try:
        agent.evaluate(1)
    finally:
        cls.stacked_actor = staticmethod(build_actor)
    assert seen[2:] == [("eval", 1, [1] * len(_blas_threads()))]
    assert torch.get_num_threads() == 2 and set(_blas_threads()) == {2}
    agent.close()
