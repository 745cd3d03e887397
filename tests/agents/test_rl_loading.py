"""Loading saved policies: nothing from the file executes, digests and env layout are checked,
the shipped policies act as SB3's own load makes them act."""

import base64
import builtins
import io
import json
import pickle
import shutil
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3 as sb3
import torch
from stable_baselines3.common.save_util import json_to_data

import annav_gym  # noqa: F401
from agents.base import AgentContext
from agents.rl import loading
from agents.rl.loading import add_policy_record, load_agent, preview_spacing_s, read_record
from agents.rl.policy import SERIALIZED, SB3Agent, load_model
from agents.rl.residual import ResidualAgent, policy_context
from annav_gym.envs.task import TaskConfig

SHIPPED = {"ppo": sb3.PPO, "sac": sb3.SAC, "ppo_residual": sb3.PPO}


class Payload:
    """Unpickling this creates the file ``path`` (a stand-in for any code)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return builtins.open, (self.path, "w")


def _payload(path) -> str:
    return base64.b64encode(pickle.dumps(Payload(path), protocol=4)).decode()


def _context(**env_kwargs):
    env = gym.make("annav/Tracking-v0", **env_kwargs)
    return env, AgentContext.from_env(env)


def _copy_policy(stem, dst_dir, name=None):
    name = name or stem
    for suffix in (".zip", ".norm.npz", ".json"):
        shutil.copy(loading.SHIPPED / f"{stem}{suffix}", dst_dir / f"{name}{suffix}")
    return dst_dir / name


def _rewrite_zip(path, replace):
    """Rewrite members of the zip ``path``: ``replace`` maps name -> new bytes."""
    members = {}
    with zipfile.ZipFile(path) as z:
        for name in z.namelist():
            members[name] = z.read(name)
    members.update(replace)
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)


def _poison_fields(path, marker_dir):
    """Every ``:serialized:`` field of the zip's data now creates ``marker_dir/<field>``."""
    with zipfile.ZipFile(path) as z:
        data = json.loads(z.read("data"))
    poisoned = [k for k, v in data.items() if isinstance(v, dict) and SERIALIZED in v]
    for key in poisoned:
        data[key][SERIALIZED] = _payload(marker_dir / key)
    text = json.dumps(data)
    _rewrite_zip(path, {"data": text.encode()})
    return poisoned, text


def _observations(normalizer, n=300, seed=0):
    """Raw observations spread like the training ones."""
    rng = np.random.default_rng(seed)
    return normalizer.mean + np.sqrt(normalizer.var) * rng.normal(size=(n, normalizer.mean.size))


@pytest.mark.parametrize("stem", sorted(SHIPPED))
def test_poisoned_serialized_fields_execute_nothing(tmp_path, stem):
    """Every pickled field carries a live payload (SB3's own reader runs each one); our
    loader runs none of them and the policy still acts as the original."""
    env, ctx = _context()
    mine = _copy_policy(stem, tmp_path, "mine")
    markers, control = tmp_path / "markers", tmp_path / "control"
    markers.mkdir(), control.mkdir()
    poisoned, _ = _poison_fields(mine.with_suffix(".zip"), markers)
    _, control_text = _poison_fields(_copy_policy(stem, tmp_path, "ctl").with_suffix(".zip"),
                                     control)  # fmt: skip
    assert len(poisoned) >= 8  # the policy class, the spaces, schedules, buffers, ...
    json_to_data(control_text)  # positive control: SB3's reader unpickles every field
    assert sorted(p.name for p in control.iterdir()) == sorted(poisoned)

    shipped = read_record(mine)  # the shipped record: its digest no longer matches
    with pytest.raises(ValueError, match="does not match its recorded digest"):
        load_agent(mine, ctx)
    add_policy_record(
        mine,
        ctx,
        algo=shipped.algo,
        residual=shipped.residual,
        residual_scale=shipped.residual_scale,
        preview_dt_s=preview_spacing_s(env),
    )  # the user vouches for the file
    agent = load_agent(mine, ctx)
    plain = SB3Agent(ctx if not shipped.residual else policy_context(ctx), mine.with_suffix(".zip"))
    reference = load_agent(loading.SHIPPED / stem, ctx)
    assert list(markers.iterdir()) == []  # 0 executions
    policy = reference.policy if shipped.residual else reference
    obs = _observations(policy.normalizer)[:, : len(ctx.obs_index)]
    u_ref = reference.predict(obs)[0]
    np.testing.assert_array_equal(agent.predict(obs)[0], u_ref)
    x = _observations(policy.normalizer)
    np.testing.assert_array_equal(plain.predict(x)[0], policy.predict(x)[0])
    assert shipped.model_sha256 != read_record(mine).model_sha256


def test_replaced_shipped_zip_in_the_benchmark_executes_nothing(tmp_path, monkeypatch):
    """The benchmark's ``ppo`` with a poisoned ``agents/models/ppo.zip``: no payload runs,
    and the agent is refused (its digest is not the shipped one)."""
    from benchmarks import registry
    from benchmarks.scenarios import get

    markers = tmp_path / "markers"
    markers.mkdir()
    for stem in SHIPPED:
        _copy_policy(stem, tmp_path)
    _poison_fields(tmp_path / "ppo.zip", markers)
    monkeypatch.setattr(registry, "MODELS", tmp_path)
    monkeypatch.setattr(loading, "SHIPPED", tmp_path.resolve())
    _, ctx = _context()
    with pytest.raises(ValueError, match="does not match its recorded digest"):
        registry.make_agent("ppo", ctx, get("nominal-circle"))
    assert list(markers.iterdir()) == []


def test_unknown_pickled_field_and_pickled_weights_are_value_errors(tmp_path):
    markers = tmp_path / "markers"
    markers.mkdir()
    stem = _copy_policy("ppo", tmp_path, "bad")
    zip_path = stem.with_suffix(".zip")
    with zipfile.ZipFile(zip_path) as z:
        data = json.loads(z.read("data"))
    data["surprise"] = {":type:": "x", SERIALIZED: _payload(markers / "surprise")}
    _rewrite_zip(zip_path, {"data": json.dumps(data).encode()})
    with pytest.raises(ValueError, match="'surprise' is pickled"):
        load_model(zip_path)

    stem = _copy_policy("ppo", tmp_path, "weights")
    buf = io.BytesIO()
    torch.save({"x": Payload(markers / "weights")}, buf)
    _rewrite_zip(stem.with_suffix(".zip"), {"pytorch_variables.pth": buf.getvalue()})
    with pytest.raises(ValueError, match="weights.zip: pytorch_variables.pth is not plain weights"):
        load_model(stem.with_suffix(".zip"))
    torch.load(io.BytesIO(buf.getvalue()), weights_only=False)  # the payload is live
    assert [p.name for p in markers.iterdir()] == ["weights"]
    (markers / "weights").unlink()

    norm = tmp_path / "evil.norm.npz"
    np.savez(norm, mean=np.array([Payload(markers / "norm")], dtype=object), var=np.ones(1),
             clip=10.0, epsilon=1e-8)  # fmt: skip
    with pytest.raises(ValueError, match="evil.norm.npz is not an observation normalisation"):
        SB3Agent(_context()[1], load_model(loading.SHIPPED / "ppo.zip"),
                 loading.ObsNormalizer.load(norm))  # fmt: skip
    assert list(markers.iterdir()) == []
    with pytest.raises(ValueError, match="not a Stable-Baselines3 model zip"):
        load_model(norm)
    with pytest.raises(ValueError, match="holds a ppo model, not sac"):
        load_model(loading.SHIPPED / "ppo.zip", "sac")


@pytest.mark.parametrize("stem", sorted(SHIPPED))
def test_shipped_policies_act_bitwise_as_sb3_load(stem):
    """Our loader and SB3's own ``load`` give the same actions on 300 observations."""
    _, ctx = _context()
    agent = load_agent(loading.SHIPPED / stem, ctx)
    policy = agent.policy if isinstance(agent, ResidualAgent) else agent
    assert isinstance(agent, ResidualAgent) == stem.endswith("_residual")
    reference = SHIPPED[stem].load(loading.SHIPPED / f"{stem}.zip", device="cpu")
    x = policy.policy_input(_observations(policy.normalizer))
    ours, _ = policy.model.predict(x, deterministic=True)
    theirs, _ = reference.predict(x, deterministic=True)
    assert np.abs(ours).max() > 0.01  # not a degenerate comparison
    np.testing.assert_array_equal(ours, theirs)


def test_shipped_digest_mismatch_names_the_file_and_both_digests(tmp_path, monkeypatch):
    _, ctx = _context()
    stem = _copy_policy("sac", tmp_path)
    monkeypatch.setattr(loading, "SHIPPED", tmp_path.resolve())
    load_agent(stem, ctx)  # intact copies load
    norm = stem.parent / "sac.norm.npz"
    norm.write_bytes(norm.read_bytes() + b"\0")
    recorded = read_record(stem).norm_sha256
    actual = loading.sha256_hex(norm.read_bytes())
    with pytest.raises(ValueError, match=f"sac.norm.npz .*SHA-256 {actual}, recorded {recorded}"):
        load_agent(stem, ctx)
    summary = json.loads(stem.with_suffix(".json").read_text())
    summary["policy"]["model_sha256"] = summary["policy"]["norm_sha256"] = None
    stem.with_suffix(".json").write_text(json.dumps(summary))
    with pytest.raises(ValueError, match="shipped policy file without a recorded SHA-256"):
        load_agent(stem, ctx)
    monkeypatch.setattr(loading, "SHIPPED", (tmp_path / "elsewhere").resolve())
    assert isinstance(load_agent(stem, ctx), SB3Agent)  # a user's file: digests optional


@pytest.mark.parametrize(
    ("env_kwargs", "message"),
    [
        ({"task": TaskConfig(preview_points=3)}, r"observation layout: trained on 23 columns"),
        ({"control_dt": 0.04}, r"control period: trained at 0.02 s, the env steps 0.04 s"),
        ({"task": TaskConfig(preview_dt_s=0.1)}, r"preview spacing: trained with 0.2 s"),
    ],
)
def test_policy_refuses_an_env_whose_columns_mean_something_else(env_kwargs, message):
    """Same 23 columns with another preview spacing or control period: refused too."""
    env, ctx = _context(**env_kwargs)
    for stem in ("ppo", "ppo_residual"):
        with pytest.raises(ValueError, match=message):
            load_agent(loading.SHIPPED / stem, ctx, preview_dt_s=preview_spacing_s(env))


def test_preview_spacing_is_read_through_wrappers():
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.rl.residual import ResidualVecEnv
    from annav_gym.vector.sb3 import SB3TrackingVecEnv

    task = TaskConfig(preview_dt_s=0.1)
    venv = SB3TrackingVecEnv(2, normalize_actions=False, task=task)
    assert preview_spacing_s(VecNormalize(ResidualVecEnv(venv))) == pytest.approx(0.1)
    assert preview_spacing_s(gym.make("annav/Tracking-v0", control_dt=0.04)) == pytest.approx(0.2)
    with pytest.raises(ValueError, match="not an annav-gym env"):
        preview_spacing_s(object())


def test_loads_from_the_record_not_the_file_name(tmp_path):
    """Names say nothing: a residual policy under a plain name; stem, .zip and .json work;
    a summary without a record is refused."""
    env, ctx = _context()
    stem = _copy_policy("ppo_residual", tmp_path, "sac_model")
    for path in (stem, stem.with_suffix(".zip"), stem.with_suffix(".json")):
        agent = load_agent(path, ctx)
        assert isinstance(agent, ResidualAgent) and agent.scale == 1.0
    summary = json.loads(stem.with_suffix(".json").read_text())
    del summary["policy"]
    stem.with_suffix(".json").write_text(json.dumps(summary))
    with pytest.raises(ValueError, match="has no 'policy' record"):
        load_agent(stem, ctx)
    stem.with_suffix(".json").unlink()
    with pytest.raises(ValueError, match="no training summary"):
        load_agent(stem, ctx)


def test_policy_record_is_validated():
    _, ctx = _context()
    good = read_record(loading.SHIPPED / "ppo_residual").to_json()
    for change, message in (({"algo": "a2c"}, "algo"), ({"residual_scale": None}, "residual"),
                            ({"preview_points": 4}, "preview_points"),
                            ({"model_sha256": "abc"}, "model_sha256"),
                            ({"action": "volts"}, "action"),
                            ({"extra": 1}, "unknown")):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            loading.PolicyRecord.from_json({**good, **change}, "x.json")
    with pytest.raises(ValueError, match="lacks"):
        loading.PolicyRecord.from_json({k: v for k, v in good.items() if k != "observation"}, "x")
