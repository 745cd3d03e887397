"""The navigation training script keeps checkpoints, and a killed run resumes from them."""

import pytest

from benchmarks import checkpoint, train_nav


def test_a_killed_navigation_training_resumes_from_its_checkpoint(tmp_path, monkeypatch):
    monkeypatch.setattr(train_nav, "HYPERPARAMS", {**train_nav.HYPERPARAMS, "n_steps": 64,
                                                   "batch_size": 64, "n_epochs": 1})  # fmt: skip
    monkeypatch.setattr(train_nav, "validate", lambda stem: {})  # (whole episodes: slow)
    real, calls = checkpoint.Checkpoint.save, []

    def save_then_die(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        real(self, *args, **kwargs)

    monkeypatch.setattr(checkpoint.Checkpoint, "save", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train_nav.train(512, 0, tmp_path, n_envs=2, checkpoint_every=128)
    state = checkpoint.Checkpoint(tmp_path, "nav_ppo", {}).dir / checkpoint.STATE_FILE
    assert state.exists()
    monkeypatch.setattr(checkpoint.Checkpoint, "save", real)
    summary = train_nav.train(512, 0, tmp_path, n_envs=2, checkpoint_every=128)
    assert summary["steps"] >= 512 and (tmp_path / "nav_ppo.zip").exists()
    assert not (tmp_path / "nav_ppo.resume").exists()
    with pytest.raises(ValueError, match="another training run"):  # other arguments
        (tmp_path / "nav_ppo.resume").mkdir()
        state.write_text('{"definition": {"seed": 9}, "steps": 128, "folder": "step128"}')
        train_nav.train(512, 0, tmp_path, n_envs=2, checkpoint_every=128)


def test_a_kill_in_the_validation_resumes_to_the_learnt_weights(tmp_path, monkeypatch):
    """The checkpoint after ``learn`` holds the model with its last update: a run killed
    while validating validates again on a rerun, without training a step more."""
    import torch
    from stable_baselines3 import PPO

    monkeypatch.setattr(train_nav, "HYPERPARAMS", {**train_nav.HYPERPARAMS, "n_steps": 64,
                                                   "batch_size": 64, "n_epochs": 1})  # fmt: skip

    def killed(stem):
        raise KeyboardInterrupt

    monkeypatch.setattr(train_nav, "validate", killed)
    with pytest.raises(KeyboardInterrupt):
        train_nav.train(256, 0, tmp_path, n_envs=2, checkpoint_every=192)
    first = PPO.load(tmp_path / "nav_ppo.zip", device="cpu").policy.state_dict()
    monkeypatch.setattr(train_nav, "validate", lambda stem: {"validated": 1.0})
    learnt = []
    real_learn = PPO.learn
    monkeypatch.setattr(
        PPO, "learn", lambda self, *a, **k: learnt.append(1) or real_learn(self, *a, **k)
    )
    summary = train_nav.train(256, 0, tmp_path, n_envs=2, checkpoint_every=192)
    assert not learnt and summary["steps"] == 256 and summary["validated"] == 1.0
    again = PPO.load(tmp_path / "nav_ppo.zip", device="cpu").policy.state_dict()
    assert first.keys() == again.keys()
    assert all(torch.equal(first[k], again[k]) for k in first)
    assert not (tmp_path / "nav_ppo.resume").exists()
