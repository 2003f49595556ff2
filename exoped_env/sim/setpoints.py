"""From the agents' actions to the drives' setpoints, for N envs per control tick.

actions (N, 3) -> ActionMap (clipped to [-1, 1]; the step length scaled per pilot)
  -> gait parameters (Ls, Hs, ts) -> gait generator: the planned hip and ankles at every
     physics substep and their inverse kinematics -> joint references clamped to the joint
     limits, and their rates (rad, rad/s)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from exoped_env.core.actions import ActionMap
from exoped_env.core.gait_batch import BatchGaitGenerator


class Plan(NamedTuple):
    """One tick's plan for N envs; ``samples`` are the gait generator's, ``(N, n, ...)``."""

    values: np.ndarray  # (N, 3) gait parameters in force: Ls (m), Hs (m), ts (s)
    action_clipped: np.ndarray  # (N,) bool: the action lay outside [-1, 1]
    samples: dict[str, np.ndarray]
    reference: np.ndarray  # (N, n, 4) rad, joint references after clamping to the limits
    reference_velocity: np.ndarray  # (N, n, 4) rad/s

    def info(self, joint_position: np.ndarray) -> dict[str, np.ndarray]:
        """What the tick planned and how the joints (``joint_position``, (N, n, 4) rad)
        followed, per env (see the env's Info section)."""
        plan, values, reference = self.samples, self.values, self.reference
        tracking = reference - joint_position
        n = reference.shape[1]
        return {
            "step_length": values[:, 0].copy(),
            "clearance": values[:, 1].copy(),
            "step_time": values[:, 2].copy(),
            "action_clipped": self.action_clipped,
            "reference_clipped": (reference != plan["joints"]).any(axis=(1, 2)),
            "ik_clamped": plan["ik_clamped"].any(axis=(1, 2)),
            "ik_excess": np.abs(plan["ik_excess"]).max(axis=(1, 2)),
            "step_time_clamped": plan["step_time_clamped"].any(axis=1),
            "landing_committed": plan["locked"].any(axis=1),
            "clearance_unreachable": plan["clearance_unreachable"].any(axis=1),
            "tracking_error": np.sqrt((tracking * tracking).sum(axis=(1, 2)) / tracking[0].size),
            "jerk_sq": (plan["jerk"] * plan["jerk"]).sum(axis=2).sum(axis=1) / n,
            "stride": plan["stride"][:, -1].copy(),
        }


#: when a new action changes the gait parameters in force
PARAMETER_UPDATES = ("tick", "stride")


class Setpoints:
    """The action side of the tick of N envs: gait parameters in force ``params`` (N, 3) and
    the last joint references (N, 4, rad); ``ROW_STATE`` names the per-env state.

    By default every tick's action is put in force (the paper's planner takes a change at
    any instant, the env's ``parameter_updates="tick"``); ``per_stride`` takes an env's
    action only on the first tick of each of its strides (``plan``'s ``stride_start``, the
    batch's) and holds it to the stride's end (``"stride"``, as exoskeletons that switch
    stored gaits do): no stride is re-timed or re-aimed while it runs.
    The gait generator is passed in at every call: the batch owns it (and a test may swap it).
    """

    ROW_STATE = ("params", "last_reference")

    def __init__(
        self,
        action_map: ActionMap,
        joint_range: np.ndarray,
        physics_dt: float,
        n_substeps: int,
        step_length_scale: np.ndarray,
        per_stride: bool = False,
    ) -> None:
        self.per_stride = per_stride
        self.action_map = action_map
        self.physics_dt, self.n_substeps = physics_dt, n_substeps
        self._low, self._high = joint_range[:, 0].copy(), joint_range[:, 1].copy()
        self.params = self.zero_action_values(step_length_scale)
        self.last_reference = np.zeros((step_length_scale.size, 4))

    def zero_action_values(self, step_length_scale: np.ndarray) -> np.ndarray:
        """Every env's gait parameters of the zero action, ``(N, 3)``."""
        values = np.tile(self.action_map.to_values(np.zeros(3)), (step_length_scale.size, 1))
        values[:, 0] *= step_length_scale
        return values

    def clip_joints(self, angles: np.ndarray) -> np.ndarray:
        """``angles`` (..., 4) rad clamped to the joint limits."""
        return np.clip(angles, self._low, self._high)

    def reset(
        self, ids: np.ndarray, gait: BatchGaitGenerator, step_length_scale: np.ndarray
    ) -> None:
        """Envs ``ids`` stand still: a new gait, the zero action's parameters in force."""
        gait.reset(ids)
        self.last_reference[ids] = self.clip_joints(gait.joint_angles()[ids])
        self.params[ids] = self.zero_action_values(step_length_scale)[ids]

    def gait_action(self, step_length_scale: np.ndarray) -> np.ndarray:
        """The gait parameters in force in action units, ``(N, 3)``."""
        return self.action_map.to_action(self.params, step_length_scale)

    def plan(
        self,
        gait: BatchGaitGenerator,
        actions: np.ndarray,
        step_length_scale: np.ndarray,
        hold: np.ndarray | None = None,
        stride_start: np.ndarray | None = None,
    ) -> Plan:
        """One tick of ``actions`` (N, 3): checked, mapped, planned, clamped.

        ``hold`` (N,) bool keeps those envs' parameters in force whatever their action (envs
        a batch does not step this tick: an unchanged plan is not planned again). With
        ``per_stride`` only the envs of ``stride_start`` (N,) bool, whose tick is a stride's
        first, take their action (None: all)."""
        actions = _checked(actions, step_length_scale.size)
        values, action_clipped = self.action_map.map_batch(actions, step_length_scale)
        if hold is not None:
            values = np.where(hold[:, None], self.params, values)
        if self.per_stride and stride_start is not None:
            values = np.where(stride_start[:, None], values, self.params)
        self.params[:] = values
        # in range by construction: the action map's ranges lie inside gait.PARAM_RANGES
        sample = gait.plan(
            self.physics_dt, self.n_substeps, values[:, 0], values[:, 1], values[:, 2]
        )
        # C order: numpy reduces strided views in an order that depends on their strides,
        # hence on N; on contiguous rows every env's sums are those of a batch of one
        samples = {name: np.ascontiguousarray(value) for name, value in sample._asdict().items()}
        reference = np.minimum(np.maximum(samples["joints"], self._low), self._high)
        velocity = np.empty_like(reference)
        velocity[:, 0] = reference[:, 0] - self.last_reference
        np.subtract(reference[:, 1:], reference[:, :-1], out=velocity[:, 1:])
        velocity *= 1.0 / self.physics_dt
        self.last_reference = reference[:, -1].copy()
        return Plan(values, action_clipped, samples, reference, velocity)


def _checked(actions: np.ndarray, n_envs: int) -> np.ndarray:
    """``actions`` as an (N, 3) float array, or a ValueError naming the first bad row."""
    actions = np.asarray(actions, dtype=np.float64)
    if actions.shape != (n_envs, 3):
        raise ValueError(
            f"actions must have shape ({n_envs}, 3) (Ls, Hs, ts per env), got {actions.shape}"
        )
    finite = np.isfinite(actions).all(axis=1)
    if not finite.all():
        row = int(np.flatnonzero(~finite)[0])
        raise ValueError(
            f"action of env {row} must be finite, got {actions[row].tolist()}; nothing was stepped"
        )
    return actions
