"""The map between MuJoCo's ``qpos, qvel`` and the thesis state ``x``.

Each vehicle declares its joint positions as linear expressions in the state
(``"hitch": "x4 - x3"``) and which states are joint velocities (the hovercraft's
yaw rate). Both directions follow from that one table. Hinge positions in MuJoCo
are unbounded reals, so headings stay unwrapped on both sides.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from models.linear import linear_form
from models.spec import VehicleSpec


@functools.lru_cache(maxsize=64)
def _joint_matrix(
    name: str, state_names: tuple[str, ...], expressions: tuple[str, ...]
) -> tuple[tuple[float, ...], ...]:
    """Rows of P (joint positions = P @ x) from the joint expressions, cached: every model build
    (a run, a recording, an env) asks for the same table."""
    rows = []
    for expr in expressions:
        try:
            coefficients, offset = linear_form(expr, state_names)
        except ValueError as error:
            raise ValueError(f"{name}: joint expression {expr!r}: {error}") from None
        if offset:
            raise ValueError(f"{name}: joint expression {expr!r} must be linear without offset")
        rows.append(tuple(coefficients[s] for s in state_names))
    return tuple(rows)


@dataclass(frozen=True)
class StateMap:
    """Linear map between joint coordinates and the state, resolved by joint name.

    Attributes:
      qpos_adr: (k,) qpos addresses of the vehicle's joints.
      dof_adr: (k,) qvel addresses of the same joints.
      joint_of_state: (k, n) matrix P with joint positions = P @ x and
        joint velocities = P @ x'.
      position_states: indices of states recovered from positions.
      state_of_joints: (len(position_states), k) inverse of P on those states.
      rate_states: indices of states that are joint velocities.
      rate_dofs: qvel addresses of those joint velocities.
    """

    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    joint_of_state: np.ndarray
    position_states: np.ndarray
    state_of_joints: np.ndarray
    rate_states: np.ndarray
    rate_dofs: np.ndarray

    @classmethod
    def build(cls, spec: VehicleSpec, model: mujoco.MjModel) -> StateMap:
        """Resolve ``spec``'s joint table against a compiled model."""
        if model.njnt != len(spec.joint_positions):
            names = [model.joint(i).name for i in range(model.njnt)]
            raise ValueError(
                f"{spec.name}: MJCF joints {names} do not match the declared joint table {list(spec.joint_positions)}"
            )
        P = np.array(_joint_matrix(spec.name, spec.state_names, tuple(spec.joint_positions.values())))
        names = list(spec.joint_positions)
        rate_states = np.array([spec.state_names.index(s) for s in spec.rate_states], dtype=int)
        position_states = np.array([i for i in range(len(spec.state_names)) if i not in set(rate_states)], dtype=int)
        return cls(
            qpos_adr=np.array([model.joint(j).qposadr[0] for j in names]),
            dof_adr=np.array([model.joint(j).dofadr[0] for j in names]),
            joint_of_state=P,
            position_states=position_states,
            state_of_joints=np.linalg.inv(P[:, position_states]),
            rate_states=rate_states,
            rate_dofs=np.array([model.joint(j).dofadr[0] for j in spec.rate_states.values()], dtype=int),
        )

    def to_state(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Thesis state from MuJoCo coordinates.

        Args:
          qpos: (..., nq) joint positions.
          qvel: (..., nv) joint velocities.

        Returns:
          (..., n) state.
        """
        n = self.joint_of_state.shape[1]
        x = np.empty((*qpos.shape[:-1], n))
        x[..., self.position_states] = qpos[..., self.qpos_adr] @ self.state_of_joints.T
        x[..., self.rate_states] = qvel[..., self.rate_dofs]
        return x

    def write(self, data: mujoco.MjData, x: np.ndarray, xdot: np.ndarray) -> None:
        """Set ``data.qpos, data.qvel`` from a state (n,) and its derivative (n,)."""
        data.qpos[self.qpos_adr] = self.joint_of_state @ x
        data.qvel[self.dof_adr] = self.joint_of_state @ xdot
