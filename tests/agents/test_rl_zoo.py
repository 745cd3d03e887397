"""Strict rl-zoo3 hyperparameters: YAML entries, command-line overrides, constructor checks."""

import pytest

from agents.rl.zoo import (
    ZOO_KEYS,
    load_hyperparams,
    parse_overrides,
    parse_policy_kwargs,
    validate_hyperparams,
)


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_shipped_yaml_entries_validate(algo):
    hp = validate_hyperparams(algo, load_hyperparams(algo))
    assert set(ZOO_KEYS) <= set(hp)
    assert type(hp["n_timesteps"]) is int and hp["n_timesteps"] > 0  # !!float 8e6 -> int
    assert isinstance(parse_policy_kwargs(hp["policy_kwargs"]), dict)


def test_overrides_parse_plain_values():
    hp = parse_overrides(["learning_rate:1e-4", "n_epochs:5", "policy_kwargs:dict(a=1)",
                          "normalize:false", "n_timesteps:2e5", "train_freq:[1, episode]",
                          "target_kl:null"])  # fmt: skip
    assert hp == {"learning_rate": 1e-4, "n_epochs": 5, "policy_kwargs": "dict(a=1)",
                  "normalize": False, "n_timesteps": 200000, "train_freq": [1, "episode"],
                  "target_kl": None}  # fmt: skip
    assert type(hp["n_timesteps"]) is int


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("n_steps:!!python/object/apply:os.system [echo]", "tags are not allowed"),
        ("n_steps:!!binary AAAA=", "a bytes is not supported"),
        ("gamma:!!float abc", "tags are not allowed"),
        ("normalize:!!bool x", "tags are not allowed"),
        ("gamma:=", "tags are not allowed"),
        ("n_steps: [1, 2", "not a plain YAML value"),
        ("learning_rate:.inf", "not a finite number"),
        ("learning_rate:2020-01-01", "a date is not supported"),
        ("net:!!set {a}", "tags are not allowed|a set is not supported"),
        ("n_timesteps:-5", "n_timesteps must be a positive integer, got -5"),
        ("n_timesteps:0", "n_timesteps must be a positive integer"),
        ("n_timesteps:1.5", "n_timesteps must be a positive integer"),
        ("n_envs:true", "n_envs must be a positive integer"),
        ("normalize:maybe", "normalize must be true or false, got 'maybe'"),
        ("normalize:1", "normalize must be true or false"),
        ("policy:CnnPolicy", "policy must be one of"),
        ("policy_kwargs:__import__('os')", "policy_kwargs must look like"),
        ("policy_kwargs:dict(act=nn.functional)", "not a torch.nn module class"),
        ("learning_rate=1e-4", "KEY:VALUE"),
        ("gamma:", "no value"),
    ],
)
def test_bad_overrides_are_value_errors_naming_the_item(item, message):
    with pytest.raises(ValueError, match=message) as info:
        parse_overrides([item])
    assert repr(item) in str(info.value) or "KEY:VALUE" in message


def test_repeated_override_is_refused():
    with pytest.raises(ValueError, match="gamma is given twice"):
        parse_overrides(["gamma:0.9", "gamma:0.99"])


def test_validate_checks_keys_types_and_ranges():
    assert validate_hyperparams("ppo", {"n_steps": 64.0, "gamma": 1})["n_steps"] == 64
    assert validate_hyperparams("sac", {"ent_coef": "auto", "train_freq": [1, "episode"]}) == {
        "ent_coef": "auto", "train_freq": (1, "episode")}  # fmt: skip
    with pytest.raises(ValueError, match=r"unknown ppo hyperparameters \['buffer_size'\]"):
        validate_hyperparams("ppo", {"buffer_size": 10})
    with pytest.raises(ValueError, match="unknown algorithm"):
        validate_hyperparams("a2c", {})
    for hp, message in (({"n_steps": 1.5}, "n_steps must be int"),
                        ({"n_steps": True}, "n_steps must be int"),
                        ({"learning_rate": "lin_1e-3"}, "learning_rate must be float"),
                        ({"normalize_advantage": 1}, "normalize_advantage must be bool"),
                        ({"gamma": 1.5}, r"gamma must be in \[0.0, 1.0\]"),
                        ({"learning_rate": 0.0}, r"learning_rate must be in \(0.0"),
                        ({"n_envs": 0}, "n_envs must be a positive integer"),
                        ({"env": "x"}, "unknown ppo hyperparameters"),
                        ({"rollout_buffer_kwargs": [1]}, "kwargs must be dict")):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            validate_hyperparams("ppo", hp)
    with pytest.raises(ValueError, match="train_freq must be int or tuple"):
        validate_hyperparams("td3", {"train_freq": "often"})


def test_policy_kwargs_parse_without_evaluating():
    kwargs = parse_policy_kwargs("dict(net_arch=dict(pi=[8], vf=[8]), activation_fn=nn.Tanh)")
    assert kwargs["net_arch"] == {"pi": [8], "vf": [8]}
    assert kwargs["activation_fn"].__name__ == "Tanh"
    for bad in ("[1, 2]", "dict(**x)", "open('f')", "dict(a=b)"):
        with pytest.raises(ValueError, match="policy_kwargs"):
            parse_policy_kwargs(bad)
