"""``annav-bench train`` writes the validation metric to TensorBoard, once per validation."""

import csv

import pytest

from benchmarks.train import TrainConfig, train


def _scalars(tb_dir):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (run,) = [p for p in tb_dir.iterdir() if p.is_dir()]
    acc = EventAccumulator(str(run))
    acc.Reload()
    return acc


@pytest.mark.slow
def test_validation_metric_is_a_tensorboard_scalar(tmp_path):
    pytest.importorskip("tensorboard")
    hp = {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1}
    config = TrainConfig(
        algo="ppo",
        steps=256,
        seed=3,
        out_dir=tmp_path,
        eval_every=128,
        hyperparams=hp,
        progress=False,
        validation_steps=20,
    )
    train(config)
    acc = _scalars(tmp_path / "tb")
    assert {"validation/rms_pos_err_m", "validation/success"} <= set(acc.Tags()["scalars"])
    with open(tmp_path / f"{config.stem}_curve.csv", newline="") as f:
        curve = list(csv.DictReader(f))
    events = acc.Scalars("validation/rms_pos_err_m")
    assert [e.step for e in events] == [int(float(r["steps"])) for r in curve]
    for e, r in zip(events, curve, strict=True):
        assert e.value == pytest.approx(float(r["val_rms_pos_err_m"]), rel=1e-6)
