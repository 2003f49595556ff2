"""A batch of one as a ``gymnasium.Env``: the face every single Exoped env shares.

The tick itself (planner, drives, physics, rewards, observation) runs in
``exoped_env.sim.tick.ExopedBatch`` with one env; this face checks the action, keeps the
simulation's ``MjData`` in step with the batch both ways, renders this episode's patient and
pickles without its renderer. ``make_core`` builds the tick from an env class's keyword
arguments, for the single env and the vector envs alike. The tasks' classes, with their
specifications and keyword arguments, are in ``exoped_env.envs.exoped``.
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from exoped_env import MAX_EPISODE_STEPS
from exoped_env.core.checks import check_integer, check_number
from exoped_env.core.gait import GaitGenerator
from exoped_env.envs.arguments import FACE_KEYS, tick_arguments
from exoped_env.sim.observations import OBS_LIMIT
from exoped_env.sim.strides import DECISIONS, run_strides
from exoped_env.sim.task import Task
from exoped_env.sim.tick import ExopedBatch

# what a user may write into env.data between ticks (state, pushes, forces); it reaches the
# simulation at the next step or reset
_USER_FIELDS = ("qpos", "qvel", "act", "xfrc_applied", "qfrc_applied")


def check_decision(decision: Any) -> str:
    """``decision`` if it is one of ``DECISIONS``, else ValueError naming it."""
    if decision not in DECISIONS:
        raise ValueError(f"decision must be one of {DECISIONS}, got {decision!r}")
    return decision


def episode_tick_limit(kwargs: dict[str, Any], core: ExopedBatch) -> int | None:
    """The ticks after which the env itself truncates an episode (None: never).

    ``max_episode_ticks`` if given; a timed test's ticks (``ExopedWalkTest-v1``) bound it
    in both interfaces and are the default; in the stride interface of an untimed task
    otherwise the registered time limit's ticks (its env steps are strides, so Gymnasium's
    TimeLimit does not count ticks).
    """
    limit = kwargs.get("max_episode_ticks")
    if limit is not None:
        limit = check_integer("max_episode_ticks", limit, 1)
    elif kwargs.get("decision", "tick") == "stride" and core.task_ticks is None:
        limit = MAX_EPISODE_STEPS  # the registered time limit's ticks
    if core.task_ticks is not None:
        limit = core.task_ticks if limit is None else min(limit, core.task_ticks)
    return limit


class ExopedFace(gym.Env):
    """One Exoped env over a batched tick of one; subclasses define the task's keyword
    arguments in their ``__init__`` and pass them to ``_set_up``."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    #: the tasks the env is made of, in the order the tick calls them (``exoped_env.tasks``)
    tasks: ClassVar[tuple[type[Task] | str, ...]] = ()  # classes or "module:Class"

    def _set_up(self, kwargs: dict[str, Any]) -> None:
        """Check the face's own arguments, then build the tick of one env."""
        render_mode = kwargs["render_mode"]
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.width = int(check_number("width", kwargs["width"], 16, 4096, "px"))
        self.height = int(check_number("height", kwargs["height"], 16, 4096, "px"))
        self.decision = check_decision(kwargs.get("decision", "tick"))
        self.core = core = make_core(type(self), kwargs, n_envs=1, nthread=1)
        self.max_episode_ticks = episode_tick_limit(kwargs, core)
        self.dt = core.dt  # control period (s), as in Gymnasium's envs
        self.physics_dt = core.physics_dt
        self.n_substeps = core.n_substeps
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.action_map = core.action_map
        self.model = core.model
        self.index = core.index
        self.drive = core.drive
        self.pilot = core.pilot
        self.observation_structure = core.observation_structure
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.observation_space = spaces.Box(
            -OBS_LIMIT, OBS_LIMIT, shape=(core.n_obs,), dtype=np.float64
        )
        self._data: mujoco.MjData | None = None
        self._renderer = None
        self._ids = np.zeros(1, dtype=np.intp)

    # ------------------------------------------------------------------ MuJoCo state
    @property
    def data(self) -> mujoco.MjData:
        """The simulation's live MjData, as in Gymnasium's MuJoCo envs.

        It follows the simulation after every step and reset; what a user writes into its
        state or inputs (``qpos``, ``qvel``, ``act``, ``xfrc_applied``, ``qfrc_applied``)
        acts from the next step on.
        """
        if self._data is None:
            self._pull()
        return self._data

    def _pull(self) -> None:
        """Copy the simulation into ``self._data`` and remember what it held."""
        self._data = self.core.physics.get_data(0, self._data)
        self._synced = {name: getattr(self._data, name).copy() for name in _USER_FIELDS}

    def _push(self) -> None:
        """Write into the simulation what a user changed in ``self._data`` since the pull."""
        if self._data is None:
            return
        # no forward pass here: the next tick's first mj_step computes from the new state
        # (and reports a bad one as that tick's physics error)
        batch = self.core.physics.batch
        for name in _USER_FIELDS:
            value = getattr(self._data, name)
            if not np.array_equal(value, self._synced[name], equal_nan=True):
                batch.bind(name)[0] = value

    @property
    def patient_model(self) -> mujoco.MjModel:
        """This episode's MjModel: the patient's body in the exoskeleton (``model`` is the
        reference pilot's, whose structure and indices every patient's model shares)."""
        if self.core.pilot_height_range is None:
            return self.model
        key = (float(self.core.pilot_height[0]), float(self.core.pilot_mass[0]))
        cached = getattr(self, "_patient_model", None)
        if cached is None or cached[0] != key:
            self._patient_model = (key, self.core.physics.get_model(0))
        return self._patient_model[1]

    @property
    def gait(self) -> GaitGenerator:
        """The gait generator of this env (a face over the tick's batch of one)."""
        face = getattr(self, "_gait_face", None)
        if face is None or face.batch is not self.core.gait:
            face = self._gait_face = GaitGenerator.over(self.core.gait)
        else:
            face.refresh()  # this episode's patient's leg lengths
        return face

    @property
    def step_length_scale(self) -> float:
        """This episode's pilot height over the reference pilot's (``core.body.REFERENCE_HEIGHT``):
        the factor on the action map's step-length range
        (``action_map.to_action(params, env.step_length_scale)``)."""
        return float(self.core.step_length_scale[0])

    @property
    def pilot_height(self) -> float:
        """This episode's pilot height (m)."""
        return float(self.core.pilot_height[0])

    @property
    def pilot_mass(self) -> float:
        """This episode's pilot mass (kg)."""
        return float(self.core.pilot_mass[0])

    @property
    def last_tick(self) -> Any:
        """What happened in the substeps of the last tick (``sim.tick.TickRecord``), or None."""
        tick = self.core.last_tick
        return None if tick is None else type(tick)(*(field[0] for field in tick))

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self.core.reset(self._ids, [seed])
        if self._data is not None:
            self._pull()
        x = float(self.core.physics.qpos[0, self.index.root_qpos[0]])
        return obs[0].copy(), {"x_position": x}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (3,):
            raise ValueError(f"action must have 3 entries (Ls, Hs, ts), got shape {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        self._push()
        limit = self.max_episode_ticks
        if self.decision == "stride":
            result = run_strides(self.core, a[None], np.ones(1, dtype=bool), limit)
            truncated = bool(result.truncated[0])
        else:
            result = self.core.step(a[None])
            truncated = limit is not None and bool(self.core.episode_ticks[0] >= limit)
        if self._data is not None:
            self._pull()
        # one env's values: (1,) arrays as Python numbers, (1, ...) arrays as (...) arrays
        info = {k: v.item() if v.ndim == 1 else v[0].copy() for k, v in result.info.items()}
        if not info["physics_error"]:
            del info["physics_error"]
        if self.render_mode == "human":
            self.render()
        return (
            result.observation[0].copy(),
            float(result.reward[0]),
            bool(result.terminated[0]),
            truncated,
            info,
        )

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make().")
            return None
        data = self.data
        model = self.patient_model
        if self._renderer is not None and self._renderer.model is not model:
            self._renderer.close()  # another patient this episode
            self._renderer = None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            self._renderer = MujocoRenderer(
                model, data, width=self.width, height=self.height, camera_name="track"
            )
        self._renderer.data = data
        mujoco.mj_forward(self._renderer.model, data)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # recreated lazily in the process that renders
        state["_data"] = None  # pulled again from the simulation on first use
        state.pop("_synced", None)
        state.pop("_patient_model", None)  # taken from the simulation again
        return state


def keyword_defaults(cls: type[ExopedFace]) -> dict[str, Any]:
    """Every keyword argument of an exoped env class (its bases' included) with its default."""
    out: dict[str, Any] = {}
    for klass in reversed(cls.__mro__):
        if isinstance(klass, type) and issubclass(klass, ExopedFace) and "__init__" in vars(klass):
            for name, p in inspect.signature(klass.__init__).parameters.items():
                if p.kind is inspect.Parameter.KEYWORD_ONLY:
                    out[name] = p.default
    return out


def make_core(
    env_cls: type[ExopedFace], kwargs: dict[str, Any], n_envs: int, nthread: int | None
) -> ExopedBatch:
    """The batched tick of ``n_envs`` envs of ``env_cls`` with the env keyword arguments.

    ``kwargs`` are the keyword arguments of ``env_cls`` (unknown names raise TypeError,
    missing ones take their defaults); the single env and the vector envs build their tick
    here, so both check and mean every argument alike.
    """
    defaults = keyword_defaults(env_cls)
    unknown = sorted(set(kwargs) - set(defaults))
    if unknown:
        raise TypeError(f"{env_cls.__name__} got unexpected keyword arguments {unknown}")
    k = {name: v for name, v in {**defaults, **kwargs}.items() if name not in FACE_KEYS}
    return ExopedBatch(n_envs=n_envs, nthread=nthread, **tick_arguments(k, env_cls.tasks))
