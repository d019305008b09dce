"""Policies learned in the gymnasium environments (stable-baselines3), as controllers.

A policy acts on the state as the env observed it in training (:class:`controllers.observation.Observer`,
the env's own observation rule) every control period of its training, and holds its input in
between. Its file (``<name>.zip``, from ``benchmarks/train.py``) has a ``<name>.json`` beside it,
which states what the policy needs to see and to act as in training (the look-ahead, the
observation's columns and factors, the action limit, the control period) and how it was made
(the command, the commit, the training budget). The shipped policies are
``controllers/policies/<algorithm>-<vehicle>.zip``.

Needs ``pip install 'tflsim[rl]'`` (stable-baselines3 and torch).
"""

from __future__ import annotations

import json
import math
from pathlib import Path as FilePath
from typing import Any, ClassVar

import numpy as np

from controllers.base import Controller, ControlOutput
from controllers.observation import Observer, applied_input, observed
from models import Vehicle
from paths import Path

#: Where the shipped policies are.
POLICIES = FilePath(__file__).with_name("policies")

#: What a policy's description (``<name>.json``) must hold for the controller to act as in training.
REQUIRED = ("algorithm", "vehicle", "control_period", "lookahead", "columns", "factors", "action_limit", "transverse")


def shipped_policy(algorithm: str, vehicle: str) -> FilePath:
    """The shipped policy file of ``algorithm`` for ``vehicle`` (it may not exist)."""
    return POLICIES / f"{algorithm}-{vehicle}.zip"


def shipped_vehicles(algorithm: str) -> tuple[str, ...]:
    """The vehicles with a shipped policy of ``algorithm`` (a controller applies to those)."""
    return tuple(sorted(file.stem.split("-", 1)[1] for file in POLICIES.glob(f"{algorithm}-*.zip")))


def read_description(policy: FilePath) -> dict[str, Any]:
    """The description ``<name>.json`` beside the policy file ``policy``.

    Raises:
      FileNotFoundError: no policy file or no description beside it (names the file and how to make one).
      ValueError: a description that is not strict JSON or lacks a key it needs (named).
    """
    description = policy.with_suffix(".json")
    for needed in (policy, description):
        if not needed.is_file():
            raise FileNotFoundError(
                f"{needed} does not exist: a policy is a .zip from benchmarks/train.py with its .json beside it"
            )
    try:
        meta = json.loads(description.read_text(), parse_constant=_refuse_constant)
    except ValueError as error:
        raise ValueError(f"{description} is not strict JSON: {error}") from None
    missing = [key for key in REQUIRED if key not in meta]
    if missing:
        raise ValueError(f"{description} lacks {missing}: write it with benchmarks/train.py")
    return meta


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not JSON")


class LearnedPolicy(Controller):
    """A policy learned in the env (base of ``ppo`` and ``sac``).

    Args:
      vehicle, path: what follows what (any path: the policy sees its curvature ahead).
      policy: a policy file (``.zip`` with its ``.json`` beside it); ``None``: the shipped one of
        this algorithm for the vehicle (:func:`shipped_policy`).
    """

    needs = ("rl", "stable_baselines3")
    #: stable-baselines3's policy class of the algorithm (``stable_baselines3.<module>.<class>``).
    policy_class: ClassVar[tuple[str, str]] = ("", "")

    def __init__(self, vehicle: Vehicle, path: Path, *, policy: str | None = None) -> None:
        file = FilePath(policy) if policy is not None else shipped_policy(self.name, vehicle.name)
        self.description = meta = read_description(file)
        if meta["vehicle"] != vehicle.name:
            raise ValueError(f"{file} is a policy for the {meta['vehicle']}, not the {vehicle.name}")
        if meta["algorithm"] != self.name:
            raise ValueError(f"{file} is a {meta['algorithm']} policy; use the controller {meta['algorithm']!r}")
        self.period = float(meta["control_period"])
        self.action_limit = float(meta["action_limit"])
        self._columns = np.asarray(meta["columns"], dtype=np.int64)
        self._factors = np.asarray(meta["factors"], dtype=float)
        self._observer = Observer(
            vehicle, path, lookahead=meta["lookahead"], period=self.period, transverse=bool(meta["transverse"])
        )
        #: The policy as stable-baselines3 loaded it; :attr:`actor` is its deterministic action.
        self.policy = _load_policy(self.policy_class, file)
        self.actor = Actor.of(self.policy)
        super().__init__(vehicle, path)

    def reset(self) -> None:
        self._hint = None
        self._offered = (None, None)
        self._observer.reset()
        self._next_decision = -math.inf
        self._held = 0.0
        self._speed_factor = 1.0
        self._last_decision: float | None = None
        #: The observation of the last decision (None before the first).
        self.last_observation: np.ndarray | None = None

    def observe_speed(self, factor: float) -> None:
        """The observation's transverse coordinates at the measured speed, as in the env."""
        self._speed_factor = factor

    def observation(self, x: np.ndarray, t: float) -> np.ndarray:
        """What the policy sees at the measured state ``x`` (n,) at ``t`` (s): its env's observation
        (m,) float32 (its speed is the output point's since the last decision over the time since)."""
        projection = self.project_output(self.vehicle.output(x))
        elapsed = None if self._last_decision is None else t - self._last_decision
        self._last_decision = t
        row = self._observer.row(
            np.asarray(x, dtype=float), projection, speed_factor=self._speed_factor, elapsed=elapsed
        )
        return observed(row, self._columns, self._factors)

    def control(self, x: np.ndarray, t: float = 0.0) -> ControlOutput:
        """The policy's input at its decisions, held in between: a decision at the first control
        step at least one training control period after the last (every one where the simulator's
        period divides the training period)."""
        if t >= self._next_decision - 1e-9:
            self.last_observation = self.observation(x, t)
            action = self.actor(self.last_observation)
            self._held = applied_input(action, self.action_limit, self.action_limit)
            self._next_decision = t + self.period
        return self.saturate(self._held, False)


class Actor:
    """A policy's deterministic action as numpy layers: the mean of PPO's Gaussian (clipped to the
    action space), SAC's squashed mean; what stable-baselines3's ``predict(obs, deterministic=True)``
    returns (tested to float32 rounding), at a few microseconds instead of torch's hundreds.

    Attributes:
      layers: (weight (out, in), bias (out,), activation) each; activation ``"tanh"``, ``"relu"`` or
        ``""``. squash: tanh of the output (SAC) instead of clipping to [-1, 1] (PPO).
    """

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray, str]], *, squash: bool) -> None:
        self.layers, self.squash = layers, squash

    @classmethod
    def of(cls, policy: Any) -> Actor:
        """The deterministic actor of a stable-baselines3 ``ActorCriticPolicy`` (PPO) or ``SACPolicy``.

        Raises:
          ValueError: a policy of another structure (a features extractor other than flattening,
            an activation other than tanh or ReLU).
        """
        import torch

        if hasattr(policy, "actor"):  # SAC: latent_pi, then mu, squashed
            body, head, squash, extractor = (
                policy.actor.latent_pi,
                policy.actor.mu,
                True,
                policy.actor.features_extractor,
            )
        else:  # PPO: the policy branch of the MLP extractor, then action_net
            body, head, squash = policy.mlp_extractor.policy_net, policy.action_net, False
            extractor = policy.pi_features_extractor
        if type(extractor).__name__ != "FlattenExtractor":
            raise ValueError(f"a learned policy needs a flat observation; this one has {type(extractor).__name__}")
        layers: list[tuple[np.ndarray, np.ndarray, str]] = []
        names = {torch.nn.Tanh: "tanh", torch.nn.ReLU: "relu"}
        for module in [*body, head]:
            if isinstance(module, torch.nn.Linear):
                weight = module.weight.detach().numpy().astype(np.float64)
                layers.append((weight, module.bias.detach().numpy().astype(np.float64), ""))
            elif type(module) in names and layers and not layers[-1][2]:
                weight, bias, _ = layers[-1]
                layers[-1] = (weight, bias, names[type(module)])
            else:
                raise ValueError(f"a learned policy's layers are Linear, Tanh or ReLU; this one has {module}")
        return cls(layers, squash=squash)

    def __call__(self, observation: np.ndarray) -> float:
        """The action (a float in [-1, 1]) for ``observation`` (m,)."""
        value = np.asarray(observation, dtype=np.float64)
        for weight, bias, activation in self.layers:
            value = weight @ value + bias
            if activation == "tanh":
                value = np.tanh(value)
            elif activation == "relu":
                value = np.maximum(value, 0.0)
        action = float(value[0])
        return math.tanh(action) if self.squash else min(max(action, -1.0), 1.0)


def _load_policy(policy_class: tuple[str, str], file: FilePath) -> Any:
    """The stable-baselines3 policy saved in ``file``, on the CPU (torch's settings are left as they
    are: decisions run in numpy, :class:`Actor`)."""
    import importlib

    module, name = policy_class
    cls = getattr(importlib.import_module(f"stable_baselines3.{module}"), name)
    policy = cls.load(str(file), device="cpu")
    policy.set_training_mode(False)
    return policy


class PPOPolicy(LearnedPolicy):
    """A PPO policy learned in the env (stable-baselines3; benchmarks/train.py)."""

    name = "ppo"
    applies_to = shipped_vehicles("ppo")
    policy_class = ("common.policies", "ActorCriticPolicy")


class SACPolicy(LearnedPolicy):
    """A SAC policy learned in the env (stable-baselines3; benchmarks/train.py)."""

    name = "sac"
    applies_to = shipped_vehicles("sac")
    policy_class = ("sac.policies", "SACPolicy")
