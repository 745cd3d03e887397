"""Thread pools are set as asked and given back afterwards."""

import numba
import pytest
import torch
from threadpoolctl import threadpool_info

from benchmarks.threads import SINGLE, ThreadConfig, applied, limit_threads
from benchmarks.train import TrainConfig


def test_limit_threads_sets_every_pool_and_restores_them():
    before = (torch.get_num_threads(), numba.get_num_threads(),
              {d["filepath"]: d["num_threads"] for d in threadpool_info()})  # fmt: skip
    with limit_threads(SINGLE) as seen:
        assert torch.get_num_threads() == 1 and numba.get_num_threads() == 1
        assert all(d["num_threads"] == 1 for d in threadpool_info())
        assert seen == applied()
        assert seen["torch_intra"] == 1 and set(seen["native"].values()) == {1}
    after = (torch.get_num_threads(), numba.get_num_threads(),
             {d["filepath"]: d["num_threads"] for d in threadpool_info()})  # fmt: skip
    assert after == before


def test_thread_counts_are_validated():
    with pytest.raises(ValueError, match="native"):
        ThreadConfig(native=0)
    with pytest.raises(ValueError, match="torch_intra"):
        ThreadConfig(torch_intra=True)
    with pytest.raises(ValueError, match="threads"):
        TrainConfig(threads=0)
    assert TrainConfig().thread_config == SINGLE
    assert TrainConfig(torch_threads=2, threads=3).thread_config == ThreadConfig(2, 3, 3, 3)


@pytest.mark.slow
def test_training_rows_run_the_shipped_hyperparameters_with_the_threads_asked():
    from benchmarks.perf.training import _run_child

    got = _run_child("ppo", ThreadConfig(torch_intra=2), rollouts=1)
    assert got["steps_per_s"] > 0
    assert got["applied"]["torch_intra"] == 2 and got["applied"]["numba"] == 1
    assert got["applied"]["native"]["openblas"] == 1
