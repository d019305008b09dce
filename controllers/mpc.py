"""Model predictive path following (MPFC): the path parameter as a virtual state, solved by CasADi's IPOPT.

Formulation (Faulwasser and Findeisen 2016, at the thesis's constant speed). The prediction is the
vehicle's sympy twin ``x' = f(x) + g(x) u`` (:class:`controllers.prediction_model.PredictionModel`)
augmented by a path parameter ``s`` (m) with ``s' = w``, a virtual input: the reference point
``sigma(s)`` is chosen by the optimiser, not by a clock, which is maneuver regulation's idea
("regulate the path, not a time law"). With ``y = h(x)`` the output point and ``T, N`` the path's
unit tangent and left normal at ``s``:

=====================  ==========================================================================
contouring error       ``e_c = N . (y - sigma(s))`` (the transverse error, left positive)
lag error              ``e_l = T . (y - sigma(s))`` (ties ``s`` to the output's own projection)
stage cost             ``(e_c / E)^2 + (e_l / E)^2 + r (u / u_max)^2 + q ((w - V) / V)^2``,
                       averaged over the horizon (``E``: ``max_error``; ``V``: the output's speed)
terminal cost          ``terminal_weight ((e_c / E)^2 + (e_l / E)^2 + (tau N . dh/dx f / E)^2)``:
                       the error and its rate at the horizon's end (``tau``: the horizon)
constraints            ``|u| <= u_max``; the vehicle's linear state bounds
                       (:meth:`models.Vehicle.linear_bounds`: the car's steering angle, the
                       1-trailer's hitch angle); ``|e_c| <`` the path's tube radius;
                       ``0 <= w <= 2 V`` (``V`` nominal); ``s`` within the path (an open path's end)
=====================  ==========================================================================

Direct multiple shooting over ``intervals`` intervals of ``horizon / intervals`` s, the input held
on each, RK4 with ``integration_steps`` steps an interval. Solver: IPOPT through CasADi (bundled
with CasADi's wheel, with MUMPS), exact Hessians by CasADi's automatic differentiation. Chosen
over an SQP real-time iteration because a full solve's status says whether the plan is optimal,
which a benchmark must report, and its cost is measured and reported per solve (``solve_ms_*``)
rather than assumed. It is warm started from the previous plan shifted by the time elapsed (primal
and dual). No wall-clock limit is set on a solve: IPOPT then does the same iterations on every
machine, so a run's numbers do not depend on the machine's speed (``max_iterations`` bounds it).

The controller solves every ``solve_period`` s (default: one interval) and applies its plan in
between (the input of the interval the time falls in). A solve that fails or does not converge is
flagged on that decision (:attr:`controllers.base.ControlOutput.solve_failed`) and counted; the
previous plan's input for the time is applied (zero if there is none yet), and the run goes on.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.base import Controller, ControlOutput, require_positive
from controllers.prediction_model import EXTRA, PathGeometry, PredictionModel, casadi_module
from models import Vehicle
from paths import Path


@dataclass(frozen=True)
class Prediction:
    """A converged solve's plan.

    Attributes:
      start: when it was solved, s. states: (intervals + 1, n) the predicted states at the interval
        boundaries (the first is the measured state). path_s: (intervals + 1,) the path parameter, m
        (unwrapped: a closed path's may pass its length). inputs: (intervals, 2) ``(u, w)`` held on
        each interval: the vehicle's input and the path parameter's rate, m/s.
    """

    start: float
    states: np.ndarray
    path_s: np.ndarray
    inputs: np.ndarray


class ModelPredictive(Controller):
    """Model predictive path following (CasADi, IPOPT) with the twin as its model.

    Args:
      horizon: prediction horizon, s.
      intervals: shooting intervals in the horizon (each ``horizon / intervals`` s, the input held).
      solve_period: s between solves; ``None``: one interval.
      max_error: contouring and lag error weighted as 1, m.
      input_weight: weight ``r`` of ``(u / u_max)^2``.
      progress_weight: weight ``q`` of the virtual speed's deviation ``((w - V) / V)^2``.
      terminal_weight: weight of the terminal cost.
      integration_steps: RK4 steps an interval in the prediction.
      max_iterations: IPOPT's iteration limit a solve (reaching it is a failed solve).
      tolerance: IPOPT's convergence tolerance.
    """

    name = "mpc"
    needs = (EXTRA, "casadi")

    def __init__(
        self,
        vehicle: Vehicle,
        path: Path,
        *,
        horizon: float = 1.0,
        intervals: int = 20,
        solve_period: float | None = None,
        max_error: float = 0.2,
        input_weight: float = 0.1,
        progress_weight: float = 0.01,
        terminal_weight: float = 1.0,
        integration_steps: int = 2,
        max_iterations: int = 100,
        tolerance: float = 1e-6,
    ) -> None:
        require_positive(horizon=horizon, max_error=max_error, tolerance=tolerance)
        require_positive(input_weight=input_weight, progress_weight=progress_weight, terminal_weight=terminal_weight)
        for option, value in (
            ("intervals", intervals),
            ("integration_steps", integration_steps),
            ("max_iterations", max_iterations),
        ):
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"option {option!r} must be a whole number >= 1, got {value!r}")
        self.horizon, self.intervals = float(horizon), intervals
        self.interval = self.horizon / intervals
        self.solve_period = self.interval if solve_period is None else float(solve_period)
        require_positive(solve_period=self.solve_period)
        self.options = {
            "max_error": max_error,
            "input_weight": input_weight,
            "progress_weight": progress_weight,
            "terminal_weight": terminal_weight,
            "integration_steps": integration_steps,
            "max_iterations": max_iterations,
            "tolerance": tolerance,
        }
        self.model = PredictionModel.of(vehicle)
        self.geometry = PathGeometry.of(path)
        self.nominal_speed = vehicle.v
        self._speed = vehicle.v
        self.output_speed = _output_speed(vehicle, path)
        self._build(vehicle, path)
        super().__init__(vehicle, path)

    def _build(self, vehicle: Vehicle, path: Path) -> None:
        """The NLP and its IPOPT solver, built once."""
        ca = casadi_module()
        n, N, dt = vehicle.n, self.intervals, self.interval
        o = self.options
        nz = n + 1  # the state and the path parameter
        Z = ca.SX.sym("Z", nz, N + 1)
        U = ca.SX.sym("U", 2, N)  # (u, w)
        P = ca.SX.sym("P", nz + 2)  # (x0, s0, v, V): the measured speed and the output's at it
        v, V = P[nz], P[nz + 1]
        z, inputs = ca.SX.sym("z", nz), ca.SX.sym("inputs", 2)
        rate = ca.Function("rate", [z, inputs, v], [ca.vertcat(self.model.xdot(z[:n], inputs[0], v), inputs[1])])
        h = dt / o["integration_steps"]
        step = z
        for _ in range(o["integration_steps"]):
            k1 = rate(step, inputs, v)
            k2 = rate(step + h / 2 * k1, inputs, v)
            k3 = rate(step + h / 2 * k2, inputs, v)
            k4 = rate(step + h * k3, inputs, v)
            step = step + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        advance = ca.Function("advance", [z, inputs, v], [step])

        def errors(zk: Any) -> tuple[Any, Any, Any]:
            point, tangent = self.geometry.frame(zk[n])
            normal = ca.vertcat(-tangent[1], tangent[0])
            offset = self.model.output(zk[:n], v) - point
            return ca.dot(normal, offset), ca.dot(tangent, offset), normal

        E, limit = o["max_error"], vehicle.input_limit
        C, lower, upper = vehicle.linear_bounds()
        cost, constraints, lbg, ubg = 0, [Z[:, 0] - P[:nz]], [0.0] * nz, [0.0] * nz
        for k in range(N):
            u, w = U[0, k], U[1, k]
            effort = o["input_weight"] * (u / limit) ** 2 + o["progress_weight"] * ((w - V) / V) ** 2
            cost += dt / self.horizon * effort
            constraints.append(Z[:, k + 1] - advance(Z[:, k], U[:, k], v))
            lbg += [0.0] * nz
            ubg += [0.0] * nz
            e_c, e_l, normal = errors(Z[:, k + 1])
            if k < N - 1:
                cost += dt / self.horizon * ((e_c / E) ** 2 + (e_l / E) ** 2)
            else:
                e_rate = ca.dot(normal, self.model.output_rate(Z[:n, k + 1], v))
                cost += o["terminal_weight"] * ((e_c / E) ** 2 + (e_l / E) ** 2 + (self.horizon * e_rate / E) ** 2)
            constraints.append(e_c)
            lbg.append(-path.tube_radius)
            ubg.append(path.tube_radius)
            if len(C):
                constraints.append(ca.mtimes(ca.DM(C), Z[:n, k + 1]))
                lbg += lower.tolist()
                ubg += upper.tolist()
        variables = ca.vertcat(ca.vec(Z), ca.vec(U))
        nlp = {"x": variables, "f": cost, "g": ca.vertcat(*constraints), "p": P}
        ipopt = {
            "print_level": 0,
            "sb": "yes",
            "max_iter": o["max_iterations"],
            "tol": o["tolerance"],
            "warm_start_init_point": "yes",
            "warm_start_bound_push": 1e-8,
            "warm_start_mult_bound_push": 1e-8,
            "mu_strategy": "adaptive",
        }
        self._solver = ca.nlpsol("mpc", "ipopt", nlp, {"ipopt": ipopt, "print_time": False})
        self._lbg, self._ubg = np.array(lbg), np.array(ubg)
        s_high = self.geometry.s_max
        inf = math.inf
        lbz = np.tile(np.r_[np.full(n, -inf), -inf], N + 1)
        ubz = np.tile(np.r_[np.full(n, inf), s_high], N + 1)
        lbu = np.tile([-limit, 0.0], N)
        ubu = np.tile([limit, 2 * self.output_speed], N)
        self._lbx, self._ubx = np.r_[lbz, lbu], np.r_[ubz, ubu]
        self._nz, self._sizes = nz, (nz * (N + 1), 2 * N)

    def reset(self) -> None:
        self._hint = None
        self._plan: np.ndarray | None = None  # (intervals,) inputs of the last good solve
        self._plan_start = 0.0  # when that plan started, s
        self._next_solve = -math.inf
        self._guess: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (x, lam_x, lam_g) of that solve
        #: Every solve of the run: (time s, wall time s, converged, IPOPT's return status).
        self.solves: list[tuple[float, float, bool, str]] = []
        #: The plan of the last solve that converged.
        self.prediction: Prediction | None = None

    def observe_speed(self, factor: float) -> None:
        """Predict with the measured speed: ``v`` is a parameter of each solve."""
        self._speed = self.nominal_speed * factor

    def _law(self, x: np.ndarray, t: float) -> tuple[float, bool, tuple[float, ...]]:
        raise NotImplementedError  # control() is overridden: a decision also reports its solve

    def control(self, x: np.ndarray, t: float = 0.0) -> ControlOutput:
        """The input for state ``x`` (n,) at time ``t`` (s): a new plan when a solve is due."""
        y = self.vehicle.output(x)
        offered, point = getattr(self, "_offered", (None, None))
        if offered is not None and point is not None and np.array_equal(point, y):
            self._hint = offered
        else:
            self._hint = self.path.project(y, hint=self._hint)
        singular = bool(self._hint.at_end)
        solve_time, failed = math.nan, False
        if t >= self._next_solve - 1e-9:
            solve_time, failed = self._solve(np.asarray(x, dtype=float), t)
            self._next_solve = t + self.solve_period
        out = self.saturate(self._planned(t), singular, (), solve_time=solve_time, solve_failed=failed)
        # The plan keeps the limit (to IPOPT's bound tolerance): saturated means the limit is active.
        return out._replace(saturated=abs(out.u) >= self.limit * (1 - 1e-6))

    def _planned(self, t: float) -> float:
        """The plan's input for time ``t`` (its last beyond its end; 0 without a plan)."""
        if self._plan is None:
            return 0.0
        k = math.floor((t - self._plan_start) / self.interval + 1e-9)
        return float(self._plan[min(max(k, 0), self.intervals - 1)])

    def _solve(self, x: np.ndarray, t: float) -> tuple[float, bool]:
        """Solve from ``x`` at ``t``; keep the plan if it converged. Returns (wall time s, failed)."""
        s0 = float(self._hint.s)
        w0, lam_x, lam_g = self._initial_guess(x, s0, t)
        factor = self._speed / self.nominal_speed
        parameters = np.r_[x, s0, self._speed, self.output_speed * factor]
        start = time.perf_counter()
        solution = self._solver(
            x0=w0, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg, p=parameters, lam_x0=lam_x, lam_g0=lam_g
        )
        wall = time.perf_counter() - start
        stats = self._solver.stats()
        ok = bool(stats["success"])
        w = np.asarray(solution["x"]).reshape(-1)
        ok = ok and bool(np.all(np.isfinite(w)))
        self.solves.append((t, wall, ok, str(stats["return_status"])))
        if ok:
            nZ = self._sizes[0]
            Z = w[:nZ].reshape(self.intervals + 1, self._nz)
            self.prediction = Prediction(
                start=t, states=Z[:, :-1].copy(), path_s=Z[:, -1].copy(), inputs=w[nZ:].reshape(self.intervals, 2)
            )
            self._plan = self.prediction.inputs[:, 0]
            self._plan_start = t
            self._guess = (
                w,
                np.asarray(solution["lam_x"]).reshape(-1),
                np.asarray(solution["lam_g"]).reshape(-1),
            )
        return wall, not ok

    def _initial_guess(self, x: np.ndarray, s0: float, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The previous solution shifted by the time since it (primal and dual), or a cold start on Gamma*."""
        nz, N = self._nz, self.intervals
        if self._guess is None:
            return self._cold_guess(x, s0), np.zeros(len(self._lbx)), np.zeros(len(self._lbg))
        w, lam_x, lam_g = self._guess
        shift = round((t - self._plan_start) / self.interval)
        nZ = self._sizes[0]
        Z = w[:nZ].reshape(N + 1, nz)
        U = w[nZ:].reshape(N, 2)
        keep = np.minimum(np.arange(N + 1) + shift, N)
        Z = Z[keep].copy()
        U = U[np.minimum(np.arange(N) + shift, N - 1)].copy()
        # The path parameter of the guess on the same lap as s0 (a closed path's s0 wraps to [0, L)).
        if self.path.closed:
            Z[:, nz - 1] -= self.path.length * round((Z[0, nz - 1] - s0) / self.path.length)
        Z[0, : nz - 1], Z[0, nz - 1] = x, s0
        Z[:, nz - 1] = np.minimum(Z[:, nz - 1], self.geometry.s_max)
        lz = lam_x[:nZ].reshape(N + 1, nz)[keep]
        lu = lam_x[nZ:].reshape(N, 2)[np.minimum(np.arange(N) + shift, N - 1)]
        return np.r_[Z.reshape(-1), U.reshape(-1)], np.r_[lz.reshape(-1), lu.reshape(-1)], lam_g

    def _cold_guess(self, x: np.ndarray, s0: float) -> np.ndarray:
        """States on Gamma* along the path ahead at the output's speed, the input zero."""
        nz, N, vehicle = self._nz, self.intervals, self.vehicle
        headings = [i for i, s in enumerate(vehicle.spec.states) if s.unit == "rad" and "heading" in s.description]
        Z = np.zeros((N + 1, nz))
        for k in range(N + 1):
            s = min(s0 + self.output_speed * k * self.interval, self.geometry.s_max)
            frame = self.path.frenet(np.array(np.mod(s, self.path.length) if self.path.closed else s))
            tangent = np.asarray(frame["T"]).reshape(-1)
            state = vehicle.state_on_path(
                np.asarray(frame["point"]).reshape(-1), math.atan2(tangent[1], tangent[0]), float(frame["kappa"])
            )
            for i in headings:  # on the current state's turn of the unwrapped heading
                state[i] += 2 * math.pi * round((x[i] - state[i]) / (2 * math.pi))
            Z[k, : nz - 1], Z[k, nz - 1] = state, s
        Z[0, : nz - 1] = x
        U = np.column_stack([np.zeros(N), np.full(N, self.output_speed)])
        return np.r_[Z.reshape(-1), U.reshape(-1)]


def _output_speed(vehicle: Vehicle, path: Path) -> float:
    """The speed of the output point moving along ``path`` on Gamma* (m/s): the virtual speed's reference."""
    frame = path.frenet(np.array(0.0))
    tangent = np.asarray(frame["T"]).reshape(-1)
    state = vehicle.state_on_path(np.asarray(frame["point"]).reshape(-1), math.atan2(tangent[1], tangent[0]), 0.0)
    return float(np.hypot(*vehicle.output_velocity(state)))
