"""rl-zoo3 trains on every registered id from the shipped hyperparameter files, on [-1, 1]."""

import subprocess
import sys
from pathlib import Path

import pytest

import annav_gym

pytest.importorskip("rl_zoo3")
HYPERPARAMS = Path(__file__).resolve().parents[2] / "agents" / "rl" / "hyperparams"
TINY = {"ppo": ["n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"],
        "sac": ["n_envs:1", "learning_starts:32", "buffer_size:1000", "batch_size:32"],
        "td3": ["n_envs:1", "learning_starts:32", "buffer_size:1000", "batch_size:32"]}  # fmt: skip
TRACKING_IDS = sorted(i for i in annav_gym._IDS if i.startswith("annav/Tracking"))  # ppo.yml's ids
CASES = [("ppo", env_id) for env_id in TRACKING_IDS] + [
    ("sac", "annav/TrackingRandom-v0"), ("td3", "annav/TrackingRandom-v0")]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(("algo", "env_id"), CASES)
def test_rl_zoo3_trains_with_the_shipped_files_on_rescaled_actions(tmp_path, algo, env_id):
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", env_id,
           "--gym-packages", "annav_gym", "-conf", str(HYPERPARAMS / f"{algo}.yml"),
           "-n", "256", "--eval-freq", "-1", "-f", str(tmp_path), "--seed", "0",
           "--hyperparams", *TINY[algo]]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    stem = env_id.replace("/", "-")
    (model,) = (tmp_path / algo).glob(f"{stem}_*/{stem}.zip")
    import stable_baselines3 as sb3

    loaded = getattr(sb3, algo.upper()).load(model, device="cpu")  # our own file: trusted
    assert loaded.action_space.low.tolist() == [-1.0, -1.0]  # the same problem as `train`
    assert loaded.action_space.high.tolist() == [1.0, 1.0]
