"""Tuning: reproducible from command and seed, equal budgets, the failure penalty, records."""

import json

import pytest

from agents.paper import PaperAgentConfig
from agents.tuned import TunedRecord, load_tuned, paper_from_params
from benchmarks import cli, registry
from benchmarks.scenarios import get
from benchmarks.tune import (
    FAILURE_PENALTY_M,
    SEARCH_SPACES,
    TuneConfig,
    episode_cost,
    tune,
    write_record,
)


def _tiny(agent="pure-pursuit", seed=0, trials=3):
    return TuneConfig(agent, (get("nominal-circle"),), (0,), trials=trials, steps=30,
                      sampler_seed=seed)  # fmt: skip


def test_two_runs_with_the_same_seed_give_the_same_best_parameters():
    a, b = tune(_tiny()), tune(_tiny())
    assert a.params == b.params
    assert a.best_value == b.best_value


def test_another_seed_samples_other_parameters():
    assert tune(_tiny(seed=1)).params != tune(_tiny(seed=0)).params


def test_params_stay_in_the_search_space_and_budget_is_recorded():
    record = tune(_tiny(trials=2))
    space = SEARCH_SPACES["pure-pursuit"]
    assert set(record.params) == set(space)
    for name, value in record.params.items():
        assert space[name].low <= value <= space[name].high
    assert record.budget["episodes_total"] == 2
    assert record.budget["scenarios"] == ["nominal-circle"]


def test_failed_episodes_pay_the_penalty():
    assert episode_cost({"rms_pos_err_m": 0.02, "success": 1.0}) == 0.02
    assert episode_cost({"rms_pos_err_m": 0.02, "success": 0.0}) == 0.02 + FAILURE_PENALTY_M
    assert episode_cost({"rms_pos_err_m": float("nan"), "success": 1.0}) == FAILURE_PENALTY_M


def test_bad_tune_configs_are_refused():
    with pytest.raises(ValueError, match="cannot be tuned"):
        TuneConfig("sac", (get("nominal-circle"),), (0,), trials=1)
    with pytest.raises(ValueError, match="trials"):
        TuneConfig("mpc", (get("nominal-circle"),), (0,), trials=0)


def test_records_round_trip_and_missing_ones_are_named(tmp_path):
    record = TunedRecord("paper", {"k1": 1.5}, 0.1, "annav-bench tune ...", {"trials": 1}, 3)
    path = write_record(record, tmp_path / "paper.json")
    assert load_tuned("paper", path) == record
    with pytest.raises(ValueError, match="tunes 'paper', not 'mpc'"):
        load_tuned("mpc", path)
    with pytest.raises(ValueError, match="no tuned configuration"):
        load_tuned("paper", tmp_path / "none.json")


def test_paper_params_reach_the_config_and_typos_are_refused():
    cfg = paper_from_params(PaperAgentConfig(), {"k2": 4.0, "learning_rate": 0.05})
    assert (cfg.paper_gains.k1, cfg.paper_gains.k2) == (2.3, 4.0)
    assert cfg.neural.learning_rate == 0.05
    with pytest.raises(ValueError, match="not tunable parameters"):
        paper_from_params(PaperAgentConfig(), {"k4": 1.0})


@pytest.mark.parametrize("name", ["paper-tuned", "pure-pursuit-tuned", "mpc-tuned"])
def test_shipped_tuned_records_carry_their_command(name):
    agent = name.removesuffix("-tuned")
    record = load_tuned(agent)
    assert record.command.startswith(f"annav-bench tune --agent {agent}")
    assert set(record.params) <= set(SEARCH_SPACES[agent])
    assert registry.get_spec(name).default is True  # the headline table compares them


def test_cli_tune_writes_the_record_with_its_command(tmp_path, capsys):
    out = tmp_path / "pp.json"
    argv = ["tune", "--agent", "pure-pursuit", "--trials", "2", "--suite", "v1", "--scenarios",
            "nominal-line", "--steps", "20", "--out", str(out), "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    data = json.loads(out.read_text())
    assert data["command"] == "annav-bench " + " ".join(argv)
    assert data["budget"]["trials"] == 2
