"""The patient of each of N envs: who wears the exoskeleton, and the MuJoCo model of that body.

Unless ``pilot_height`` fixes one pilot, every reset draws a patient per env (height uniform in
its range, mass from a uniform body mass index) and compiles that patient's model from the one
spec recipe (``exoped_env.model.spec.build_spec`` with the env's arguments), which the simulation,
the planner's leg lengths and the inverse kinematics then share.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from exoped_env.core.actions import step_length_scale
from exoped_env.core.body import PilotParams
from exoped_env.core.checks import check_number, check_range
from exoped_env.model.index import ModelIndex, standing_qpos
from exoped_env.model.spec import build_spec

_GRAVITY = 9.81  # m/s^2, for the arms' push limit (a share of body weight)
#: m: the pilot heights a model is built for (Winter's fractions of an adult's height)
PILOT_HEIGHT_LIMITS = (1.4, 2.1)
_MASS_RANGE = (40.0, 150.0)  # kg, of any pilot


def check_pilot(height: float, mass: float) -> PilotParams:
    """The pilot of ``height`` (m) and ``mass`` (kg), both checked against what a model takes."""
    low, high = _MASS_RANGE
    return PilotParams(
        height=check_number("pilot_height", height, *PILOT_HEIGHT_LIMITS, "m"),
        mass=check_number("pilot_mass", mass, low, high, "kg"),
    )


def _pilots(
    pilot_height: float | None,
    pilot_mass: float | None,
    height_range: tuple[float, float],
    bmi_range: tuple[float, float],
) -> tuple[PilotParams, tuple[float, float] | None, tuple[float, float] | None]:
    """The model's base pilot, and the ranges a pilot per episode is drawn from (None, None
    when ``pilot_height`` fixes one pilot: mass from the reference's body mass index unless
    given)."""
    if pilot_height is None and pilot_mass is not None:
        raise ValueError(
            f"pilot_mass needs pilot_height (None: a pilot per episode), got {pilot_mass!r}"
        )
    low, high = _MASS_RANGE
    if pilot_height is not None:
        height = check_number("pilot_height", pilot_height, *PILOT_HEIGHT_LIMITS, "m")
        if pilot_mass is None:  # the reference pilot's body mass index
            pilot_mass = PilotParams().mass * (height / PilotParams().height) ** 2
        return check_pilot(height, pilot_mass), None, None
    heights = check_range("pilot_height_range", height_range, *PILOT_HEIGHT_LIMITS, "m")
    bmis = check_range("pilot_bmi_range", bmi_range, 15.0, 35.0, "kg/m^2")
    (h0, h1), (b0, b1) = heights, bmis
    if b0 * h0 * h0 < low or b1 * h1 * h1 > high:
        raise ValueError(
            f"pilot_bmi_range x pilot_height_range^2 must keep the mass in [{low:g}, {high:g}] "
            f"kg, got {b0 * h0 * h0:.1f} - {b1 * h1 * h1:.1f} kg"
        )
    return PilotParams(), heights, bmis


class Patients:
    """The pilots of N envs and their models.

    Args:
        n_envs: number of envs N.
        pilot_height, pilot_mass, height_range, bmi_range: the env's pilot arguments.
        spec_kwargs: ``build_spec``'s arguments but the pilot (checked by the caller).
        arm_support: the arms' force limit, a share of the pilot's weight (0: no arms).
        arm_damping: the arms' brake damping per kg of body mass (1/s).
        add_sensors: adds a task's sensors to each spec before it compiles (or None).

    ``model`` is the base pilot's (whose structure and indices every patient's shares);
    ``height`` (m), ``mass`` (kg), ``step_length_scale``, ``standing_qpos``,
    ``standing_height`` (m, of the hip joint), ``body_mass`` (kg, pilot and exoskeleton),
    ``arm_damping`` (N s/m) and ``arm_limit`` (N) of the arms on that body are per env.
    """

    def __init__(
        self,
        n_envs: int,
        *,
        pilot_height: float | None,
        pilot_mass: float | None,
        height_range: tuple[float, float],
        bmi_range: tuple[float, float],
        spec_kwargs: dict[str, Any],
        arm_support: float,
        arm_damping: float,
        add_sensors: Callable[[mujoco.MjSpec], None] | None = None,
    ) -> None:
        self.base, self.height_range, self.bmi_range = _pilots(
            pilot_height, pilot_mass, height_range, bmi_range
        )
        self._spec_kwargs = {
            **spec_kwargs,
            "arm_support_limit": 1.0 if arm_support > 0.0 else 0.0,  # set per model below
            "arm_damping": 0.0,
        }
        self._arm_support, self._arm_damping = arm_support, arm_damping
        self._add_sensors = add_sensors
        self.model = self.compile(self.base)
        n, root_z = n_envs, ModelIndex.from_model(self.model).root_qpos[1]
        self.standing_qpos = np.tile(standing_qpos(self.model), (n, 1))
        self.standing_height = self.standing_qpos[:, root_z].copy()
        self.height = np.full(n, self.base.height)
        self.mass = np.full(n, self.base.mass)
        #: per env: the pilot's scale of the action map's step-length range
        self.step_length_scale = np.full(n, step_length_scale(self.base.height))
        self.body_mass = np.full(n, float(self.model.body_mass.sum()))
        self.arm_damping = arm_damping * self.body_mass
        self.arm_limit = arm_support * _GRAVITY * self.body_mass

    @property
    def drawn(self) -> bool:
        """Whether each episode draws its patient (no ``pilot_height`` fixes one)."""
        return self.height_range is not None

    def compile(self, pilot: PilotParams) -> mujoco.MjModel:
        """The model of ``pilot`` in the exoskeleton, with the task's sensors and limits."""
        spec = build_spec(pilot=pilot, **self._spec_kwargs)
        if self._add_sensors is not None:
            self._add_sensors(spec)
        model = spec.compile()
        brake = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "arm_brake")
        if brake >= 0:  # the arms act with up to this share of the pilot's weight
            body_mass = float(model.body_mass.sum())
            limit = self._arm_support * _GRAVITY * body_mass
            hold, steady = (
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
                for name in ("arm_hold", "arm_steady")
            )
            model.actuator_forcerange[brake] = (-limit, 0.0)
            model.actuator_forcerange[hold] = (0.0, limit)
            model.actuator_forcerange[steady] = (0.0, limit)
            model.actuator_biasprm[[brake, hold], 2] = -self._arm_damping * body_mass
        return model

    def draw(
        self,
        ids: np.ndarray,
        rngs: list[np.random.Generator],
        use: Callable[[int, mujoco.MjModel, ModelIndex], None],
    ) -> None:
        """A new patient for each of envs ``ids`` from its generator; ``use(i, model, index)``
        puts env i's model into the simulation and the planner."""
        (h0, h1), (b0, b1) = self.height_range, self.bmi_range
        for i in ids.tolist():
            rng = rngs[i]
            height = float(rng.uniform(h0, h1))
            mass = float(rng.uniform(b0, b1)) * height * height
            self.put(i, PilotParams(height=height, mass=mass), use)

    def put(
        self, i: int, pilot: PilotParams, use: Callable[[int, mujoco.MjModel, ModelIndex], None]
    ) -> None:
        """Env ``i``'s patient is ``pilot`` from now on; ``use(i, model, index)`` puts its
        model into the simulation and the planner."""
        model = self.compile(pilot)
        index = ModelIndex.from_model(model)
        use(i, model, index)
        self.height[i], self.mass[i] = pilot.height, pilot.mass
        self.step_length_scale[i] = step_length_scale(pilot.height)
        self.standing_qpos[i] = standing_qpos(model)
        self.standing_height[i] = self.standing_qpos[i, index.root_qpos[1]]
        self.body_mass[i] = float(model.body_mass.sum())
        self.arm_damping[i] = self._arm_damping * self.body_mass[i]
        self.arm_limit[i] = self._arm_support * _GRAVITY * self.body_mass[i]
