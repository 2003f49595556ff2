"""MuJoCo physics of N exoskeletons, one control tick per call (``mujoco.batch.Batch``).

The one place that steps MuJoCo. Each call runs the tick's physics substeps of every
simulation in C, on the batch's threads, with the drives' setpoints for every substep, and
records what the rewards and the audit read at every substep (sensors, the root's position,
the drives' activations). Simulations are independent: a MuJoCo error or an instability in
one stops that one only (``PhysicsTick.error``), and results are bit-identical to a loop of
single simulations at any thread count.
"""

from __future__ import annotations

import os
from typing import NamedTuple

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from exoped_env.core.checks import check_integer

__all__ = ["BatchPhysics", "PhysicsTick", "default_threads"]

_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)
# Model fields in which models built from one spec for pilots of other sizes differ: lengths,
# masses and inertias, and what the compiler derives from them (set_model copies them all, so
# no mj_setConst is needed). tests/envs/test_batched.py checks that nothing else differs.
PATIENT_FIELDS = (
    "body_pos",
    "body_ipos",
    "body_mass",
    "body_inertia",
    "body_subtreemass",
    "body_invweight0",
    "geom_size",
    "geom_pos",
    "geom_rbound",
    "geom_aabb",
    "site_size",
    "site_pos",
    "qpos0",
    "dof_M0",
    "dof_invweight0",
    "dof_length",
    "actuator_acc0",
    "actuator_forcerange",
    "actuator_biasprm",  # the arms' damping scales with the body mass
    "cam_poscom0",
    "light_poscom0",
    "bvh_aabb",
)
_TIME = mujoco.mjtState.mjSTATE_TIME
_RECORD = (_TIME, "qpos", "act", "sensordata")


def default_threads() -> int:
    """Threads for the batch: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class PhysicsTick(NamedTuple):
    """What one control tick of physics recorded, ``(N, n_substeps, ...)`` per field.

    ``qpos``, ``act`` and ``time`` are the state after each substep; ``sensordata`` is what
    the sensors read in each substep, before it integrated (the state the drives acted on).
    ``error`` is ``''`` where the simulation ran the whole tick, else what stopped it.
    """

    time: np.ndarray
    qpos: np.ndarray
    act: np.ndarray
    sensordata: np.ndarray
    error: np.ndarray  # (N,) object array of str


class BatchPhysics:
    """N simulations of one model, stepped ``n_substeps`` physics steps per control tick.

    Args:
        model: the compiled model (every simulation starts as a copy of it).
        n_envs: number of simulations N.
        n_substeps: physics steps per control tick.
        nthread: threads of the batch (default: the cores this process may use).

    Attributes are live ``(N, ...)`` views of the simulations' state and inputs (``qpos``,
    ``qvel``, ``act``, ``ctrl``, ``xfrc_applied``, ``mocap_pos``, ``qacc_warmstart``): write
    them between ticks and the next tick starts from them. ``forcerange`` is the drives'
    per-simulation force range, ``(N, nu, 2)``, which the caller may lower (derating).
    """

    def __init__(
        self, model: mujoco.MjModel, n_envs: int, n_substeps: int, nthread: int | None = None
    ) -> None:
        self.model = model
        self.n_envs = check_integer("n_envs", n_envs, 1)
        self.n_substeps = check_integer("n_substeps", n_substeps, 1)
        threads = default_threads() if nthread is None else nthread
        self.nthread = min(check_integer("nthread", threads, 1), self.n_envs)
        self._make_batch()

    def _make_batch(self) -> None:
        self.batch = mjbatch.Batch(self.model, self.n_envs, self.nthread, persistent=True)
        b = self.batch
        self.qpos, self.qvel, self.act = b.bind("qpos"), b.bind("qvel"), b.bind("act")
        self.ctrl, self.qacc_warmstart = b.bind("ctrl"), b.bind("qacc_warmstart")
        self.xfrc_applied, self.mocap_pos = b.bind("xfrc_applied"), b.bind("mocap_pos")
        self.time = b.bind("time")
        self.site_xpos = b.bind("site_xpos")
        self.forcerange = b.expand("actuator_forcerange")
        self._expanded = {"actuator_forcerange": self.forcerange}
        n, m = self.n_envs, self.n_substeps
        self._out = {
            _TIME: np.empty((n, m, 1)),
            "qpos": np.empty((n, m, self.model.nq)),
            "act": np.empty((n, m, self.model.na)),
            "sensordata": np.empty((n, m, self.model.nsensordata)),
        }
        self._ctrl = np.empty((n, m, self.model.nu))
        # the whole-batch rollout's records, in the form mujoco.batch passes to C (built once:
        # its Python wrapper would rebuild and check them at every call)
        self._records = [
            (None, int(item), buf) if not isinstance(item, str) else (item, 0, buf)
            for item, buf in self._out.items()
        ]

    # ------------------------------------------------------------------ state
    def reset(self, ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Reset simulations ``ids`` to the model's defaults, then to ``qpos``/``qvel``.

        ``qpos`` and ``qvel`` are ``(len(ids), nq)`` and ``(len(ids), nv)``. Derived
        quantities (site positions, sensors) are not computed: call ``batch.forward(ids)``
        once the rest of the new state (mocap bodies, say) is written.
        """
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self.qpos[ids] = qpos
        self.qvel[ids] = qvel

    def tick(self, ctrl: np.ndarray, ids: np.ndarray | None = None) -> PhysicsTick:
        """Run one control tick with the controls of every substep, ``(N, n_substeps, nu)``.

        ``ids`` steps only those simulations (the others keep their state, and their rows of
        the records are stale). The returned arrays are this object's buffers: the next call
        overwrites them.
        """
        out = self._out
        start = self.time.copy()
        errors = np.full(self.n_envs, "", dtype=object)
        # the rows to step write into the buffers (a subset, rare, into fresh arrays first)
        target = (
            out
            if ids is None
            else {k: np.empty((len(ids), *v.shape[1:]), v.dtype) for k, v in out.items()}
        )
        try:
            # every tick: straight to C, with the buffers checked at build, through
            # mujoco.batch's private _b.rollout and _check (the public rollout costs ~9 us
            # more per call); constraints.txt pins mujoco, and
            # tests/sim/test_sim_batch_private_api.py fails if the private call changes
            if ids is None:
                failed = self.batch._b.rollout(None, self.n_substeps, ctrl, _CTRL, self._records)
                self.batch._check(None, failed)
            else:
                self.batch.rollout(
                    self.n_substeps,
                    control=ctrl[ids],
                    control_spec=_CTRL,
                    record=_RECORD,
                    ids=ids,
                    out=target,
                )
        except mjbatch.SimulationError as e:  # those simulations kept their state
            for i in np.asarray(e.ids).tolist():
                errors[i] = f"MuJoCo error: {self.batch.error(i)}"
                row = i if ids is None else int(np.flatnonzero(np.asarray(ids) == i)[0])
                target[_TIME][row] = start[i]
        stepped = None
        if ids is not None:
            for item, values in target.items():
                out[item][ids] = values
            stepped = np.zeros(self.n_envs, dtype=bool)
            stepped[ids] = True
            start = np.where(stepped, start, np.nan)  # not stepped: no check
        # a simulation whose warning counters rose (bad qpos, qvel or qacc) stops stepping and
        # repeats its last records: its clock falls short of the tick
        expected = start + self.n_substeps * self.model.opt.timestep
        short = out[_TIME][:, -1, 0] < expected - 0.5 * self.model.opt.timestep  # NaN: False
        bad = ~np.isfinite(out["qpos"][:, -1]).all(axis=1)
        if stepped is not None:
            bad &= stepped
        for i in np.flatnonzero((short | bad) & (errors == "")):
            errors[i] = "MuJoCo instability: NaN, Inf or huge value in qpos, qvel or qacc"
        return PhysicsTick(out[_TIME][:, :, 0], out["qpos"], out["act"], out["sensordata"], errors)

    def set_model(self, ids: np.ndarray, model: mujoco.MjModel) -> None:
        """Run simulations ``ids`` on ``model``'s parameters: a model compiled from the same
        spec for another pilot (same sizes; see ``PATIENT_FIELDS``). Reset them after this."""
        for name in PATIENT_FIELDS:
            if name not in self._expanded:
                self._expanded[name] = self.batch.expand(name)
            self._expanded[name][ids] = getattr(model, name)

    def get_model(self, i: int) -> mujoco.MjModel:
        """Simulation i's model, with its own parameters (for rendering and inspection)."""
        return self.batch.get_model(int(i))

    def control_buffer(self) -> np.ndarray:
        """A reusable ``(N, n_substeps, nu)`` buffer for the controls of a tick."""
        return self._ctrl

    def get_data(self, i: int, data: mujoco.MjData | None = None) -> mujoco.MjData:
        """Simulation i's whole MjData (for rendering and inspection)."""
        return self.batch.get_data(i, data)

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict:
        state = {
            "model": self.model,
            "n_envs": self.n_envs,
            "n_substeps": self.n_substeps,
            "nthread": self.nthread,
        }
        state["arrays"] = {
            name: getattr(self, name).copy()
            for name in (
                "qpos",
                "qvel",
                "act",
                "ctrl",
                "qacc_warmstart",
                "xfrc_applied",
                "mocap_pos",
                "time",
                "forcerange",
            )
        }
        state["expanded"] = {
            name: values.copy()
            for name, values in self._expanded.items()
            if name != "actuator_forcerange"
        }
        return state

    def __setstate__(self, state: dict) -> None:
        self.model = state["model"]
        self.n_envs = state["n_envs"]
        self.n_substeps = state["n_substeps"]
        self.nthread = state["nthread"]
        self._make_batch()
        for name, values in state.get("expanded", {}).items():
            self._expanded[name] = self.batch.expand(name)
            self._expanded[name][...] = values
        for name, value in state["arrays"].items():
            getattr(self, name)[...] = value
        self.batch.forward()
