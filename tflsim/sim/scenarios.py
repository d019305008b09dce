"""Disturbance scenarios, by name and composable: ``"stall:start=10,duration=5+noise:position=0.05"``.

Each scenario changes one part of a run, through hooks the closed loop calls
(:class:`tflsim.sim.rollout.Rollout`), so the simulator, the environments and the benchmark
see the same disturbance:

=================  ===========================================================================
``stall``          the speed drops to ``speed`` x nominal from ``start`` for ``duration`` s
                   (the tracking-versus-regulation test; ``speed`` > 0: the twins have no v = 0);
                   ``measured=1`` tells the controllers the speed (``Controller.observe_speed``)
``gusts``          sideways pushes of ``size`` m across the path every ``every`` s from ``start``
                   (sign drawn at random: impulses against the no-slip constraints)
``noise``          Gaussian measurement noise: ``position`` m on the position states, ``heading``
                   rad on the heading states; the true state is unchanged
``saturation``     the input is clipped to ``fraction`` x its limit
``lag``            the input reaches the vehicle through a first-order lag of ``tau`` s
``weak-servos``    constraint servos' bandwidth x ``factor`` (more slip; MuJoCo backend only)
=================  ===========================================================================
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from models import PhysicsOptions, Vehicle
from models.parameters import suggest
from paths import PathError
from paths.registry import parse_options


class ScenarioError(ValueError):
    """An unknown scenario, an unknown or bad option."""


@dataclass(frozen=True)
class Scenario:
    """A disturbance; every hook is a no-op here. Options are the dataclass fields."""

    name = ""

    def physics(self, options: PhysicsOptions) -> PhysicsOptions:
        """The MuJoCo options of the run."""
        return options

    def speed_factor(self, t: float) -> float:
        """Speed over nominal at time ``t`` (s)."""
        return 1.0

    def measured_speed_factor(self, t: float) -> float:
        """The speed factor the controllers are told at ``t`` (1: they assume nominal speed)."""
        return 1.0

    def push(self, t: float, dt: float, rng: np.random.Generator) -> float:
        """Sideways displacement (m, left of the path positive) applied during ``[t, t + dt)``."""
        return 0.0

    def measure(self, x: np.ndarray, vehicle: Vehicle, rng: np.random.Generator) -> np.ndarray:
        """What the controller sees of state ``x`` (n,)."""
        return x

    def actuate(self, u: float, limit: float, dt: float, memory: dict[str, float]) -> float:
        """The input reaching the vehicle when ``u`` is commanded for ``dt`` s (``memory``: per-run state)."""
        return u


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ScenarioError(message)


@dataclass(frozen=True)
class Stall(Scenario):
    start: float = 10.0
    duration: float = 5.0
    speed: float = 0.2
    measured: float = 0.0

    name = "stall"

    def __post_init__(self) -> None:
        _check(self.start >= 0 and self.duration > 0, "stall: start must be >= 0 s and duration > 0 s")
        _check(0 < self.speed <= 1, f"stall: speed is a fraction of the nominal speed in (0, 1], got {self.speed}")
        _check(self.measured in (0.0, 1.0), f"stall: measured is 0 or 1, got {self.measured}")

    def speed_factor(self, t: float) -> float:
        return self.speed if self.start <= t < self.start + self.duration else 1.0

    def measured_speed_factor(self, t: float) -> float:
        return self.speed_factor(t) if self.measured else 1.0


@dataclass(frozen=True)
class Gusts(Scenario):
    size: float = 0.5
    every: float = 5.0
    start: float = 5.0

    name = "gusts"

    def __post_init__(self) -> None:
        _check(self.size > 0 and self.every > 0 and self.start >= 0, "gusts: size and every must be > 0, start >= 0")

    def push(self, t: float, dt: float, rng: np.random.Generator) -> float:
        if t + dt <= self.start:
            return 0.0
        # A gust when [t, t + dt) contains start + k * every.
        k = math.ceil((t - self.start) / self.every - 1e-9)
        if self.start + k * self.every < t + dt - 1e-12:
            return self.size * (1.0 if rng.random() < 0.5 else -1.0)
        return 0.0


@dataclass(frozen=True)
class Noise(Scenario):
    position: float = 0.05
    heading: float = 0.005

    name = "noise"

    def __post_init__(self) -> None:
        _check(self.position >= 0 and self.heading >= 0, "noise: standard deviations must be >= 0")

    def measure(self, x: np.ndarray, vehicle: Vehicle, rng: np.random.Generator) -> np.ndarray:
        sigma = np.array(
            [self.position if s.unit == "m" else self.heading if s.unit == "rad" else 0.0 for s in vehicle.spec.states]
        )
        return x + sigma * rng.standard_normal(len(x))


@dataclass(frozen=True)
class Saturation(Scenario):
    fraction: float = 0.5

    name = "saturation"

    def __post_init__(self) -> None:
        _check(0 < self.fraction <= 1, f"saturation: fraction must be in (0, 1], got {self.fraction}")

    def actuate(self, u: float, limit: float, dt: float, memory: dict[str, float]) -> float:
        bound = self.fraction * limit
        return min(max(u, -bound), bound)


@dataclass(frozen=True)
class Lag(Scenario):
    tau: float = 0.1

    name = "lag"

    def __post_init__(self) -> None:
        _check(self.tau > 0, f"lag: tau must be > 0 s, got {self.tau}")

    def actuate(self, u: float, limit: float, dt: float, memory: dict[str, float]) -> float:
        previous = memory.get("lag", 0.0)
        memory["lag"] = previous + (u - previous) * (1.0 - math.exp(-dt / self.tau))
        return memory["lag"]


@dataclass(frozen=True)
class WeakServos(Scenario):
    factor: float = 1e-4  # 1e6 -> 100 /s: slip ~ lateral acceleration / 100

    name = "weak-servos"

    def __post_init__(self) -> None:
        _check(0 < self.factor <= 1, f"weak-servos: factor must be in (0, 1], got {self.factor}")

    def physics(self, options: PhysicsOptions) -> PhysicsOptions:
        return dataclasses.replace(options, servo_rate=options.servo_rate * self.factor)


SCENARIOS: dict[str, type[Scenario]] = {cls.name: cls for cls in (Stall, Gusts, Noise, Saturation, Lag, WeakServos)}


@dataclass(frozen=True)
class Disturbances(Scenario):
    """Scenarios applied together, in order (an empty one disturbs nothing)."""

    parts: tuple[Scenario, ...] = ()

    name = "none"

    @property
    def spec(self) -> str:
        """The spec string that builds this composition."""
        return "+".join(_spec_of(part) for part in self.parts) or "none"

    def physics(self, options: PhysicsOptions) -> PhysicsOptions:
        for part in self.parts:
            options = part.physics(options)
        return options

    def speed_factor(self, t: float) -> float:
        return math.prod(part.speed_factor(t) for part in self.parts)

    def measured_speed_factor(self, t: float) -> float:
        return math.prod(part.measured_speed_factor(t) for part in self.parts)

    def push(self, t: float, dt: float, rng: np.random.Generator) -> float:
        return sum(part.push(t, dt, rng) for part in self.parts)

    def measure(self, x: np.ndarray, vehicle: Vehicle, rng: np.random.Generator) -> np.ndarray:
        for part in self.parts:
            x = part.measure(x, vehicle, rng)
        return x

    def actuate(self, u: float, limit: float, dt: float, memory: dict[str, float]) -> float:
        for part in self.parts:
            u = part.actuate(u, limit, dt, memory)
        return u


def _spec_of(part: Scenario) -> str:
    options = ",".join(f"{f.name}={getattr(part, f.name):g}" for f in dataclasses.fields(part))
    return f"{part.name}:{options}" if options else part.name


def get_scenario(spec: str | Scenario | Sequence[Scenario] | None) -> Disturbances:
    """Scenarios from a spec: ``"none"``, ``"stall"``, ``"stall:speed=0.1+noise:position=0.02"``.

    Raises:
      ScenarioError: unknown name (with suggestions), unknown option, bad value.
    """
    if spec is None:
        return Disturbances()
    if isinstance(spec, Disturbances):
        return spec
    if isinstance(spec, Scenario):
        return Disturbances((spec,))
    if not isinstance(spec, str):
        return Disturbances(tuple(spec))
    parts = []
    for item in filter(None, (p.strip() for p in spec.split("+"))):
        name, _, options = item.partition(":")
        if name == "none":
            continue
        if name not in SCENARIOS:
            raise ScenarioError(f"unknown scenario {name!r}{suggest(name, SCENARIOS)} (known: {', '.join(SCENARIOS)})")
        cls = SCENARIOS[name]
        try:
            values = parse_options(options, owner=f"scenario {name!r}", example=_spec_of(cls()))
        except PathError as error:
            raise ScenarioError(str(error)) from None
        known = {f.name for f in dataclasses.fields(cls)}
        for key in values:
            if key not in known:
                raise ScenarioError(
                    f"scenario {name!r} has no option {key!r}{suggest(key, known)} "
                    f"(options: {', '.join(sorted(known))})"
                )
        parts.append(cls(**values))
    return Disturbances(tuple(parts))
