"""Small cases the tests of ``exoped_env.sim`` share: a model, standing states, drive setpoints,
and a tick stepped by plain ``mujoco.mj_step`` (the public reference the batch must equal)."""

from __future__ import annotations

import functools
from typing import NamedTuple

import mujoco
import numpy as np

from exoped_env.core.body import PilotParams
from exoped_env.model.index import ModelIndex, standing_qpos
from exoped_env.model.spec import build_model

N_SUBSTEPS = 20  # physics steps of 1 ms per 20 ms control tick (the env's defaults)


@functools.cache
def model(height: float = 1.75, mass: float = 75.0) -> mujoco.MjModel:
    """The default model of a pilot of ``height`` (m) and ``mass`` (kg); cached, do not edit."""
    return build_model(pilot=PilotParams(height=height, mass=mass))


def index(m: mujoco.MjModel) -> ModelIndex:
    return ModelIndex.from_model(m)


def states(m: mujoco.MjModel, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` different starts near standing: qpos (n, nq), qvel (n, nv)."""
    idx = index(m)
    qpos = np.tile(standing_qpos(m), (n, 1))
    qvel = np.zeros((n, m.nv))
    spread = np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)
    qpos[:, idx.joint_qpos[[0, 2]]] += 0.1 * spread[:, None]  # hips
    qvel[:, idx.root_qvel[0]] = 0.05 * spread
    return qpos, qvel


def setpoints(m: mujoco.MjModel, qpos: np.ndarray, tick: int) -> np.ndarray:
    """Drive controls (n, N_SUBSTEPS, nu): each env's joints swing about its start pose."""
    idx = index(m)
    n = qpos.shape[0]
    ctrl = np.zeros((n, N_SUBSTEPS, m.nu))
    t = 0.001 * (tick * N_SUBSTEPS + np.arange(1, N_SUBSTEPS + 1))  # s
    amplitude = 0.05 * (1.0 + np.arange(n))[:, None, None]  # rad, another per env
    reference = qpos[:, None, idx.joint_qpos] + amplitude * np.sin(2.0 * np.pi * t)[None, :, None]
    rate = amplitude * 2.0 * np.pi * np.cos(2.0 * np.pi * t)[None, :, None]
    cols = m.actuator_ctrladr[idx.actuators]
    ctrl[:, :, cols] = reference * idx.gear
    ctrl[:, :, cols + 1] = rate * idx.gear
    return ctrl


class Record(NamedTuple):
    """What BatchPhysics.tick records, for one simulation: (n_substeps, ...)."""

    time: np.ndarray
    qpos: np.ndarray
    act: np.ndarray
    sensordata: np.ndarray


def mj_step_tick(m: mujoco.MjModel, data: mujoco.MjData, ctrl: np.ndarray) -> Record:
    """One tick of one simulation by ``mj_step``: ctrl (n_substeps, nu) set before each step,
    the state recorded after it (sensors as they read in that step, before it integrated)."""
    out = Record(*(np.empty((len(ctrl), k)) for k in (1, m.nq, m.na, m.nsensordata)))
    for k, u in enumerate(ctrl):
        data.ctrl[:] = u
        mujoco.mj_step(m, data)
        out.time[k] = data.time
        out.qpos[k] = data.qpos
        out.act[k] = data.act
        out.sensordata[k] = data.sensordata
    return Record(out.time[:, 0], out.qpos, out.act, out.sensordata)


def mjdata_at(m: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray) -> mujoco.MjData:
    """A fresh MjData at ``qpos``, ``qvel`` (everything else the model's defaults)."""
    data = mujoco.MjData(m)
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    return data
