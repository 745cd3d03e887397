"""``SB3Agent``: a trained Stable-Baselines3 policy behind the :class:`~agents.base.Agent` API.

A saved policy is two files next to each other: ``<name>.zip`` (the SB3 model) and
``<name>.norm.npz`` (the observation normalisation of training: running mean and
variance, clip, epsilon: what SB3's ``VecNormalize`` applied). The policy acts in
``[-1, 1]``; the agent scales to volts. A *residual* policy also sees the paper agent's
voltages and adds to them (:mod:`agents.rl.residual`).

Loading executes no code from the files. SB3's own ``load`` unpickles (cloudpickle) every
``data`` field it could not write as JSON (``":serialized:"``: the policy class, the
spaces, the schedules, buffers, ...), and unpickling runs whatever the file says.
:func:`load_model` reads the ``data`` JSON itself and hands SB3 a replacement for every
such field through ``custom_objects`` (SB3 then never unpickles them): the policy class
from the algorithm, the observation space from the shape the file records, the action
space from the convention (``[-1, 1]^2``), schedules as constants; an unknown pickled
field is a ``ValueError``. The weights (``*.pth``) are first read with
``torch.load(weights_only=True)`` (torch's restricted unpickler: tensors and plain
containers only; :func:`check_weights`), then by SB3 (which does the same). The
normalisation is read with ``np.load(allow_pickle=False)``.
"""

from __future__ import annotations

import io
import json
import pickle
import re
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import AgentContext, BaseAgent

ALGOS = ("ppo", "sac", "td3")
SERIALIZED = ":serialized:"
"""SB3's marker of a cloudpickled ``data`` field."""
_POLICY_CLASS = {"ppo": ("stable_baselines3.common.policies", "ActorCriticPolicy"),
                 "sac": ("stable_baselines3.sac.policies", "SACPolicy"),
                 "td3": ("stable_baselines3.td3.policies", "TD3Policy")}  # fmt: skip
"""Module and class of each algorithm's ``MlpPolicy`` (the only policy loaded)."""
_SCHEDULES = ("learning_rate", "lr_schedule", "clip_range", "clip_range_vf")
_DROPPED = ("_last_obs", "_last_episode_starts", "_last_original_obs", "ep_info_buffer",
            "ep_success_buffer", "rollout_buffer_class", "replay_buffer_class", "action_noise",
            "env", "_vec_normalize_env", "_logger")  # fmt: skip
"""Pickled fields that prediction does not need: replaced by ``None`` (SB3's defaults)."""


@dataclass(frozen=True)
class ObsNormalizer:
    """Observation normalisation ``clip((obs - mean) / sqrt(var + eps), -clip, clip)``.

    Attributes:
        mean: Running mean of the training observations.
        var: Running variance (finite, >= 0, the shape of ``mean``).
        clip: Clip bound (> 0).
        epsilon: Variance floor (> 0).
    """

    mean: np.ndarray
    var: np.ndarray
    clip: float = 10.0
    epsilon: float = 1e-8

    def __post_init__(self) -> None:
        mean, var = np.asarray(self.mean), np.asarray(self.var)
        if mean.ndim != 1 or var.shape != mean.shape:
            raise ValueError(
                f"ObsNormalizer: mean and var must be 1-D of one shape, got {mean.shape} and "
                f"{var.shape}"
            )
        if not (np.isfinite(mean).all() and np.isfinite(var).all() and (var >= 0).all()):
            raise ValueError("ObsNormalizer: mean must be finite and var finite and >= 0")
        for name in ("clip", "epsilon"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"ObsNormalizer.{name} must be finite and > 0, got {value!r}")

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Normalise a batch (float32, as the policy was trained)."""
        out = np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip, self.clip)
        return out.astype(np.float32)

    def save(self, path: Path) -> None:
        """Write ``path`` (.npz)."""
        np.savez(path, mean=self.mean, var=self.var, clip=self.clip, epsilon=self.epsilon)

    @classmethod
    def load(cls, path: Path | bytes, name: str | None = None) -> ObsNormalizer:
        """Read a file written by :meth:`save` (a path or its bytes), never unpickling.

        Args:
            path: The ``.npz`` file or its content.
            name: What to call it in errors (default: the path).

        Raises:
            ValueError: Not such a file (object arrays, missing or malformed entries).
        """
        name = name or str(path)
        source: Any = io.BytesIO(path) if isinstance(path, bytes) else path
        try:
            with np.load(source, allow_pickle=False) as d:
                return cls(d["mean"], d["var"], float(d["clip"]), float(d["epsilon"]))
        except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile) as exc:
            raise ValueError(f"{name} is not an observation normalisation file: {exc}") from exc

    @classmethod
    def from_vec_normalize(cls, venv: Any) -> ObsNormalizer:
        """Freeze the statistics of an SB3 ``VecNormalize``."""
        rms = venv.obs_rms
        return cls(rms.mean.copy(), rms.var.copy(), float(venv.clip_obs), float(venv.epsilon))


def read_sb3_fields(raw: bytes, name: str) -> dict[str, Any]:
    """The ``data`` member of an SB3 model zip, parsed as JSON (nothing unpickled).

    Args:
        raw: The zip's bytes.
        name: What to call it in errors.

    Raises:
        ValueError: Not an SB3 model zip.
    """
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as archive:
            fields = json.loads(archive.read("data").decode())
    except (zipfile.BadZipFile, KeyError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{name} is not a Stable-Baselines3 model zip: {exc}") from exc
    if not isinstance(fields, dict):
        raise ValueError(f"{name}: its 'data' member is not a JSON object")
    return fields


def sb3_algo(fields: dict[str, Any], name: str) -> str:
    """Which of :data:`ALGOS` saved ``fields`` (from the policy class the zip names).

    Raises:
        ValueError: Another algorithm or policy (only each algorithm's ``MlpPolicy``).
    """
    policy = fields.get("policy_class")
    policy = policy if isinstance(policy, dict) else {}
    module, init = policy.get("__module__"), str(policy.get("__init__", ""))
    for algo, (mod, cls_name) in _POLICY_CLASS.items():
        if module == mod and init.startswith(f"<function {cls_name}.__init__"):
            if algo == "ppo" and "clip_range" not in fields:
                break  # A2C shares PPO's policy class
            return algo
    raise ValueError(
        f"{name}: its policy class ({module}, {init[:60]!r}) is not the MlpPolicy of one of {ALGOS}"
    )


def _box_shape(fields: dict[str, Any], key: str, name: str) -> tuple[int, ...]:
    """Shape of the float32 Box that ``fields[key]`` records in its readable attributes."""
    space = fields.get(key)
    space = space if isinstance(space, dict) else {}
    if (
        space.get(":type:") != "<class 'gymnasium.spaces.box.Box'>"
        or space.get("dtype") != "float32"
    ):
        raise ValueError(
            f"{name}: {key} must be a float32 gymnasium Box, the file records "
            f"{space.get(':type:')!r} of dtype {space.get('dtype')!r}"
        )
    try:
        shape = json.loads(str(space.get("_shape")))
    except json.JSONDecodeError:
        shape = None
    if not (isinstance(shape, list) and shape and all(type(n) is int and n > 0 for n in shape)):
        raise ValueError(f"{name}: {key} records no valid shape ({space.get('_shape')!r})")
    return tuple(shape)


def _bounds(text: Any) -> list[float]:
    try:
        return [float(v) for v in str(text).strip("[]").split()]
    except ValueError:
        return []


def _constant(value: Any) -> float:
    """A schedule as a constant: a plain number, or the value of a recorded ConstantSchedule.

    Other schedules become 0 (they only matter to continued training).
    """
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    match = re.search(r"ConstantSchedule\(val=([-+0-9.eE]+)\)", str(value))
    return float(match.group(1)) if match else 0.0


def _replacements(
    cls: Any, fields: dict[str, Any], name: str, policy_kwargs: dict[str, Any] | None
) -> dict[str, Any]:
    """``custom_objects`` for every field SB3 would unpickle (and the spaces and policy)."""
    from gymnasium import spaces
    from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit
    from stable_baselines3.common.utils import FloatSchedule

    obs_shape = _box_shape(fields, "observation_space", name)
    action = fields.get("action_space")
    action = action if isinstance(action, dict) else {}
    if (_box_shape(fields, "action_space", name) != (2,)
            or _bounds(action.get("low")) != [-1.0, -1.0]
            or _bounds(action.get("high")) != [1.0, 1.0]):  # fmt: skip
        raise ValueError(
            f"{name}: the action space must be Box(-1, 1, (2,)) (voltages / V_max), the file "
            f"records low {action.get('low')!r}, high {action.get('high')!r}"
        )
    custom: dict[str, Any] = {
        "policy_class": cls.policy_aliases["MlpPolicy"],
        "observation_space": spaces.Box(-np.inf, np.inf, obs_shape, np.float32),
        "action_space": spaces.Box(-1.0, 1.0, (2,), np.float32),
    }
    for key, value in fields.items():
        pickled = isinstance(value, dict) and SERIALIZED in value
        if key in custom:
            continue
        if key in _SCHEDULES and (pickled or key == "lr_schedule"):
            recorded = value.get("value_schedule") if pickled else value
            custom[key] = FloatSchedule(_constant(recorded))
        elif not pickled:
            continue
        elif key in _DROPPED:
            custom[key] = None
        elif key == "train_freq":
            custom[key] = TrainFreq(1, TrainFrequencyUnit.STEP)
        elif key == "policy_kwargs":
            if policy_kwargs is None:
                raise ValueError(
                    f"{name} pickles its policy_kwargs; pass them (the training summary's "
                    "'policy_kwargs', rl-zoo3 syntax) to load it without unpickling"
                )
            custom[key] = dict(policy_kwargs)
        else:
            raise ValueError(
                f"{name}: field {key!r} is pickled and this loader does not unpickle; it knows "
                f"how to rebuild only {sorted({*_SCHEDULES, *_DROPPED, 'train_freq'})}"
            )
    return custom


def check_weights(raw: bytes, name: str) -> None:
    """Read every ``*.pth`` member of an SB3 zip with torch's restricted unpickler.

    Content that ``torch.load(weights_only=True)`` accepts holds only tensors and plain
    containers, so whatever SB3 then does with it builds nothing else (whichever SB3
    version). torch before 2.6 could be made to run code even so (CVE-2025-32434).

    Raises:
        ValueError: torch older than 2.6, or a member that is not plain weights.
    """
    import torch

    major, minor = (int(v) for v in torch.__version__.split(".")[:2])
    if (major, minor) < (2, 6):
        raise ValueError(
            f"refusing to read {name} with torch {torch.__version__}: its weights-only "
            "loader can run code (CVE-2025-32434); install torch >= 2.6"
        )
    with zipfile.ZipFile(io.BytesIO(raw)) as archive:
        for member in archive.namelist():
            if not member.endswith(".pth"):
                continue
            try:
                torch.load(io.BytesIO(archive.read(member)), map_location="cpu", weights_only=True)
            except Exception as exc:  # the restricted unpickler's refusals, corrupt data
                raise ValueError(
                    f"{name}: {member} is not plain weights (torch.load(weights_only=True) "
                    f"refused it): {type(exc).__name__}: {exc}"
                ) from exc


def load_model(
    path: Path | str,
    algo: str | None = None,
    *,
    data: bytes | None = None,
    policy_kwargs: dict[str, Any] | None = None,
) -> Any:
    """Load an SB3 model zip for prediction without executing anything from it.

    See the module docstring for how. The model predicts exactly as SB3's own ``load``
    would (same weights, same policy class, same action bounds); schedules are
    constants and the replay/rollout buffers are new and empty.

    Args:
        path: The ``.zip`` (also used to name it in errors).
        algo: Expected algorithm (default: the one the zip's policy class belongs to);
            a zip of another algorithm is a ``ValueError``.
        data: The zip's bytes, if already read (e.g. to check their digest first).
        policy_kwargs: Only for a zip that pickled its ``policy_kwargs``.

    Raises:
        ValueError: Not a loadable SB3 zip of ``algo`` (the message says why).
    """
    import stable_baselines3 as sb3

    name = str(path)
    raw = Path(path).read_bytes() if data is None else data
    fields = read_sb3_fields(raw, name)
    file_algo = sb3_algo(fields, name)
    if algo is not None and algo != file_algo:
        raise ValueError(f"{name} holds a {file_algo} model, not {algo}")
    cls: Any = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[file_algo]
    custom = _replacements(cls, fields, name, policy_kwargs)
    check_weights(raw, name)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return cls.load(io.BytesIO(raw), device="cpu", custom_objects=custom)
    except (RuntimeError, KeyError, TypeError, ValueError, AssertionError, AttributeError,
            pickle.UnpicklingError, zipfile.BadZipFile, EOFError) as exc:  # fmt: skip
        raise ValueError(f"{name}: not a loadable {file_algo} MlpPolicy model: {exc}") from exc


def _single_thread_inference() -> None:
    """Use one torch thread: fastest for tiny MLPs, never oversubscribes shared cores."""
    import torch

    if torch.get_num_threads() != 1:
        torch.set_num_threads(1)


class SB3Agent(BaseAgent):
    """An SB3 policy as an :class:`~agents.base.Agent` (volts out, raw observations in).

    Creating one sets torch to one intra-op thread in this process (see
    ``_single_thread_inference``).

    Args:
        context: Env metadata.
        model: The SB3 model (or a path to its zip).
        normalizer: Observation normalisation of training (default: read
            ``<zip stem>.norm.npz`` next to the model file).
        algo: Algorithm name when ``model`` is a path whose name does not tell it.
    """

    def __init__(
        self,
        context: AgentContext,
        model: Any,
        normalizer: ObsNormalizer | None = None,
        algo: str | None = None,
    ) -> None:
        if isinstance(model, (str, Path)):
            path = Path(model)
            if not path.exists():
                raise ValueError(f"no model file {path}")
            model = load_model(path, algo)
            if normalizer is None:
                norm_path = path.with_suffix("").with_suffix(".norm.npz")
                if norm_path.exists():
                    normalizer = ObsNormalizer.load(norm_path)
        super().__init__(context)
        self.model, self.normalizer = model, normalizer
        expected = getattr(getattr(model, "observation_space", None), "shape", None)
        if expected is not None and tuple(expected) != (self.obs_dim,):
            raise ValueError(
                f"the policy expects observations of shape {tuple(expected)}, the env gives "
                f"({self.obs_dim},): build the env with the observation layout it was trained "
                "on (default TaskConfig)"
            )
        if normalizer is not None and normalizer.mean.shape != (self.obs_dim,):
            raise ValueError(
                f"the observation normalisation has {normalizer.mean.shape} entries, the env "
                f"gives ({self.obs_dim},)"
            )
        _single_thread_inference()

    def policy_input(self, obs: np.ndarray) -> np.ndarray:
        """What the network sees for a batch of env observations."""
        return self.normalizer(obs) if self.normalizer is not None else obs.astype(np.float32)

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        """The policy's action in [-1, 1], in volts (stateless: nothing per episode)."""
        action, _ = self.model.predict(self.policy_input(obs), deterministic=deterministic)
        return np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) * self.ctx.v_max
