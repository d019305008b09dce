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
terminal cost          ``terminal_weight ((e_c / E)^2 + (e_l / E)^2 + (tau N . dh/dx f / E)^2)``
                       (``tau``: the horizon): the error and its rate at the horizon's end.
                       ``N . dh/dx f`` is ``e_c``'s rate where ``e_l = 0`` and ``L_g h = 0`` (true
                       of the four vehicles: the input never moves the output point directly)
constraints            ``|u| <= u_max`` and the vehicle's linear state bounds
                       (:meth:`models.Vehicle.linear_bounds`: the car's steering angle, the
                       1-trailer's hitch angle), hard; ``|e_c| <=`` the path's tube radius, soft
                       (an exact l1 penalty: kept wherever it can be, so a start near the
                       tube's edge is no infeasible problem); ``0 <= w <= 2 V`` (``V`` nominal);
                       ``0 <= s <=`` the path's end (a closed path: two laps)
=====================  ==========================================================================

Direct multiple shooting over ``intervals`` intervals of ``horizon / intervals`` s, the input held
on each, RK4 with ``integration_steps`` steps an interval. Solver: IPOPT through CasADi (bundled
with CasADi's wheel, with MUMPS), exact Hessians by CasADi's automatic differentiation. Chosen
over an SQP real-time iteration because a full solve's status says whether the plan is optimal,
which a benchmark must report, and its cost is measured and reported per solve (``solve_ms_*``)
rather than assumed. A solve converges only to IPOPT's ``tol`` (its "acceptable level" is turned
off). It is warm started from the last converged plan shifted by the whole intervals elapsed
(primal and dual). No wall-clock limit is set on a solve: the iterations, hence a run's numbers, do
not depend on how fast the machine is (``max_iterations`` bounds them); they are repeatable on one
machine and build, and may differ in the last digits between floating-point libraries.

The controller solves every ``solve_period`` s (default: one interval) and applies its plan in
between (the input of the interval the time falls in). A solve that fails or does not converge is
flagged on that decision (:attr:`controllers.base.ControlOutput.solve_failed`) and counted; the
last converged plan's input for the time is applied (zero without one, or past its end: no turn
rather than a turn held on; the next solve then starts cold), and the run goes on.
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
        each interval: the vehicle's input and the path parameter's rate, m/s. tube_slack:
        (intervals,) how far each interval's end is planned outside the tube, m (0 where inside).
      cost: the plan's cost (the objective of the module docstring, without the tube's penalty).
    """

    start: float
    states: np.ndarray
    path_s: np.ndarray
    inputs: np.ndarray
    tube_slack: np.ndarray
    cost: float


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
        """The NLP and its IPOPT solver, built once.

        Decision vector: ``vec(Z)`` (the augmented state ``(x, s)`` at the N + 1 interval boundaries,
        one node after the other), then ``vec(U)`` (``(u, w, slack)`` of each interval, the slack
        softening the tube at the interval's end). Constraint rows: the initial state (nz), then one
        block an interval: its nz dynamics rows, two tube rows and one row a linear state bound.
        """
        ca = casadi_module()
        n, N, dt = vehicle.n, self.intervals, self.interval
        o = self.options
        nz = n + 1  # the state and the path parameter
        Z = ca.SX.sym("Z", nz, N + 1)
        U = ca.SX.sym("U", 3, N)  # (u, w, slack)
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

        E, limit, R = o["max_error"], vehicle.input_limit, path.tube_radius
        # The exact penalty of a tube violation (per metre): ten times the largest slope the error
        # terms of the cost can have at the tube's edge, so the slack is zero wherever the tube can be kept.
        tube_penalty = 10 * 2 * R * (1 + o["terminal_weight"]) / E**2
        C, lower, upper = vehicle.linear_bounds()
        cost, constraints, lbg, ubg = 0, [Z[:, 0] - P[:nz]], [0.0] * nz, [0.0] * nz
        for k in range(N):
            u, w, slack = U[0, k], U[1, k], U[2, k]
            effort = o["input_weight"] * (u / limit) ** 2 + o["progress_weight"] * ((w - V) / V) ** 2
            cost += dt / self.horizon * effort + tube_penalty * slack
            constraints.append(Z[:, k + 1] - advance(Z[:, k], U[:2, k], v))
            lbg += [0.0] * nz
            ubg += [0.0] * nz
            e_c, e_l, normal = errors(Z[:, k + 1])
            if k < N - 1:
                cost += dt / self.horizon * ((e_c / E) ** 2 + (e_l / E) ** 2)
            else:
                e_rate = ca.dot(normal, self.model.output_rate(Z[:n, k + 1], v))
                cost += o["terminal_weight"] * ((e_c / E) ** 2 + (e_l / E) ** 2 + (self.horizon * e_rate / E) ** 2)
            constraints += [e_c - slack, e_c + slack]
            lbg += [-math.inf, -R]
            ubg += [R, math.inf]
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
            "acceptable_iter": 0,  # no "solved to acceptable level": a plan is optimal to tol or failed
            # Bounds kept exactly: relaxed, the tube slack (whose penalty is large) could go below 0.
            "bound_relax_factor": 0.0,
            "warm_start_init_point": "yes",
            "warm_start_bound_push": 1e-8,
            "warm_start_mult_bound_push": 1e-8,
            "mu_strategy": "adaptive",
        }
        self._solver = ca.nlpsol("mpc", "ipopt", nlp, {"ipopt": ipopt, "print_time": False})
        self._lbg, self._ubg = np.array(lbg), np.array(ubg)
        inf = math.inf
        # s >= 0 (w >= 0 keeps it above s0 at a solution; the bound keeps IPOPT's iterates on the path too).
        lbz = np.tile(np.r_[np.full(n, -inf), 0.0], N + 1)
        ubz = np.tile(np.r_[np.full(n, inf), self.geometry.s_max], N + 1)
        lbu = np.tile([-limit, 0.0, 0.0], N)
        ubu = np.tile([limit, 2 * self.output_speed, inf], N)
        self._lbx, self._ubx = np.r_[lbz, lbu], np.r_[ubz, ubu]
        self._nz, self._block, self._tube_penalty = nz, nz + 2 + len(C), tube_penalty

    def reset(self) -> None:
        self._hint = None
        self._offered = (None, None)
        self._speed = self.nominal_speed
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

    def control(self, x: np.ndarray, t: float = 0.0) -> ControlOutput:
        """The input for state ``x`` (n,) at time ``t`` (s): a new plan when a solve is due (this
        replaces the base's ``_law``: a decision also reports its solve)."""
        solve_time, failed = math.nan, False
        if t >= self._next_solve - 1e-9:  # only a solve needs the output point's projection
            self.project_output(self.vehicle.output(x))
            solve_time, failed = self._solve(np.asarray(x, dtype=float), t)
            self._next_solve = t + self.solve_period
        out = self.saturate(self._planned(t), False, (), solve_time=solve_time, solve_failed=failed)
        # The plan keeps the limit (to IPOPT's bound tolerance): saturated means the limit is active.
        return out._replace(saturated=abs(out.u) >= self.limit * (1 - 1e-6))

    def _planned(self, t: float) -> float:
        """The plan's input for time ``t``: that of the interval ``t`` falls in (0 past the plan's end,
        or without a plan: no turn, rather than a turn held on)."""
        if self._plan is None:
            return 0.0
        k = math.floor((t - self._plan_start) / self.interval + 1e-9)
        return float(self._plan[k]) if 0 <= k < self.intervals else 0.0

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
        status = str(self._solver.stats()["return_status"])
        w = np.asarray(solution["x"]).reshape(-1)
        ok = status == "Solve_Succeeded" and bool(np.all(np.isfinite(w)))
        self.solves.append((t, wall, ok, status))
        if ok:
            N, nZ = self.intervals, self._nz * (self.intervals + 1)
            Z, U = w[:nZ].reshape(N + 1, self._nz), w[nZ:].reshape(N, 3)
            self.prediction = Prediction(
                start=t,
                states=Z[:, :-1].copy(),
                path_s=Z[:, -1].copy(),
                inputs=U[:, :2].copy(),
                tube_slack=U[:, 2].copy(),
                cost=float(solution["f"]) - self._tube_penalty * float(np.sum(U[:, 2])),
            )
            self._plan = self.prediction.inputs[:, 0]
            self._plan_start = t
            lam_x, lam_g = (np.asarray(solution[key]).reshape(-1) for key in ("lam_x", "lam_g"))
            self._guess = (w, lam_x, lam_g)
        return wall, not ok

    def _initial_guess(self, x: np.ndarray, s0: float, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The last converged solution shifted by the whole intervals since it (primal and dual), or,
        without one or once that plan has run out, a cold start on Gamma*."""
        nz, N = self._nz, self.intervals
        shift = round((t - self._plan_start) / self.interval)
        if self._guess is None or shift >= N:
            return self._cold_guess(x, s0), np.zeros(len(self._lbx)), np.zeros(len(self._lbg))
        w, lam_x, lam_g = self._guess
        nZ = nz * (N + 1)
        nodes = np.minimum(np.arange(N + 1) + shift, N)
        intervals = np.minimum(np.arange(N) + shift, N - 1)
        Z, U = w[:nZ].reshape(N + 1, nz)[nodes], w[nZ:].reshape(N, 3)[intervals]
        # The path parameter of the guess on the same lap as s0 (a closed path's s0 wraps to [0, L)).
        if self.path.closed:
            Z[:, nz - 1] -= self.path.length * round((Z[0, nz - 1] - s0) / self.path.length)
        Z[0, : nz - 1], Z[0, nz - 1] = x, s0
        Z[:, nz - 1] = np.clip(Z[:, nz - 1], 0.0, self.geometry.s_max)
        lam_z, lam_u = lam_x[:nZ].reshape(N + 1, nz)[nodes], lam_x[nZ:].reshape(N, 3)[intervals]
        lam_blocks = lam_g[nz:].reshape(N, self._block)[intervals]
        return (
            np.r_[Z.reshape(-1), U.reshape(-1)],
            np.r_[lam_z.reshape(-1), lam_u.reshape(-1)],
            np.r_[lam_g[:nz], lam_blocks.reshape(-1)],
        )

    def _cold_guess(self, x: np.ndarray, s0: float) -> np.ndarray:
        """States on Gamma* along the path ahead at the output's speed, the input zero."""
        nz, N, vehicle = self._nz, self.intervals, self.vehicle
        Z = np.zeros((N + 1, nz))
        for k in range(N + 1):
            s = min(s0 + self.output_speed * k * self.interval, self.geometry.s_max)
            frame = self.path.frenet(np.array(np.mod(s, self.path.length) if self.path.closed else s))
            tangent = np.asarray(frame["T"]).reshape(-1)
            state = vehicle.state_on_path(
                np.asarray(frame["point"]).reshape(-1), math.atan2(tangent[1], tangent[0]), float(frame["kappa"])
            )
            for i in vehicle.spec.heading_states:  # on the current state's turn of the unwrapped heading
                state[i] += 2 * math.pi * round((x[i] - state[i]) / (2 * math.pi))
            Z[k, : nz - 1], Z[k, nz - 1] = state, s
        Z[0, : nz - 1] = x
        U = np.column_stack([np.zeros(N), np.full(N, self.output_speed), np.zeros(N)])
        return np.r_[Z.reshape(-1), U.reshape(-1)]


def _output_speed(vehicle: Vehicle, path: Path) -> float:
    """The speed of the output point moving along ``path`` on Gamma* (m/s): the virtual speed's reference."""
    frame = path.frenet(np.array(0.0))
    tangent = np.asarray(frame["T"]).reshape(-1)
    state = vehicle.state_on_path(np.asarray(frame["point"]).reshape(-1), math.atan2(tangent[1], tangent[0]), 0.0)
    return float(np.hypot(*vehicle.output_velocity(state)))
