"""The pilot's arms steady the walker and never propel it; derated drives walk slower.

The arms (``exoped_env.sim.arms``): a brake above the planned pelvis speed and a hold against
moving backward, both dampers inside MuJoCo whose power is never positive, and a push along
the planned acceleration paid from the energy the arms absorbed, never while a drive is
derated.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import exoped_env  # noqa: F401  (registers the ids)
from exoped_env.core.actuators import derated_torque_limit
from exoped_env.core.drive_data import DriveParams
from exoped_env.core.gait_params import GaitParams
from exoped_env.envs.vector import ExopedVectorEnv
from exoped_env.model.spec import build_spec
from exoped_env.sim.arms import ArmColumns

LIMIT, DAMPING = 120.0, 1500.0  # N, N s/m
TICK = 0.02  # s


def test_brake_and_hold_are_dampers_that_never_push():
    model = build_spec(arm_support_limit=LIMIT, arm_damping=DAMPING).compile()
    data = mujoco.MjData(model)
    columns = ArmColumns.from_model(model)
    actuator = {n: model.actuator(n).id for n in ("arm_brake", "arm_hold", "arm_steady")}
    root_x = model.joint("root_x").dofadr[0]
    rng = np.random.default_rng(0)
    for _ in range(200):
        speed, reference = rng.uniform(-1.0, 1.0), rng.uniform(0.0, 1.0)  # m/s
        data.qvel[:] = 0.0
        data.qvel[root_x] = speed
        data.ctrl[:] = 0.0
        data.ctrl[columns.brake_ctrl] = DAMPING * reference
        mujoco.mj_forward(model, data)
        brake = data.actuator_force[actuator["arm_brake"]]
        hold = data.actuator_force[actuator["arm_hold"]]
        # the same clipped damper laws as the model's, on the same numbers
        assert brake == pytest.approx(min(max(DAMPING * (reference - speed), -LIMIT), 0.0))
        assert hold == pytest.approx(min(max(-DAMPING * speed, 0.0), LIMIT))
        assert brake * speed <= 0.0 and hold * speed <= 0.0
        assert data.sensordata[columns.speed_sensor] == speed
    assert model.actuator_forcerange[actuator["arm_steady"]].tolist() == [0.0, LIMIT]


def _cumulative_arm_work(env_id: str, act, n: int, ticks: int, **kwargs):
    """The arms' work summed from the start (J, (ticks, n)) and the force limits (N, (n,))."""
    venv = ExopedVectorEnv(n, max_episode_steps=None, **kwargs) if env_id == "Exoped-v2" else None
    if venv is None:
        from exoped_env.envs.vector import ExopedObstaclesVectorEnv

        venv = ExopedObstaclesVectorEnv(n, max_episode_steps=None, **kwargs)
    obs, _ = venv.reset(seed=3)
    work = np.zeros((ticks, n))
    alive = np.ones(n, dtype=bool)
    for k in range(ticks):
        obs, _, terminated, _, info = venv.step(act(venv, obs, k))
        work[k] = np.where(alive, info["arm_work"], 0.0)
        alive &= ~terminated
    limit = venv.core.patients.arm_limit.copy()
    venv.close()
    return np.cumsum(work, axis=0), limit


@pytest.mark.parametrize("env_id", ["Exoped-v2", "ExopedObstacles-v2"])
def test_the_arms_never_add_energy_to_the_walk(env_id):
    rng = np.random.default_rng(1)

    def random_actions(venv, obs, k):
        return rng.uniform(-1.0, 1.0, (venv.num_envs, 3))

    def fastest(venv, obs, k):  # the action ranges' fastest gaits: overload, heat, derating
        return np.tile([1.0, 0.0, -1.0], (venv.num_envs, 1))

    for act in (random_actions, fastest):
        work, limit = _cumulative_arm_work(env_id, act, 6, 1500)
        # A push is paid at the planned speed; done at a faster one it overshoots its credit
        # by at most limit x (speed above plan) x tick: bounded here with 1 m/s.
        assert (work <= limit * 1.0 * TICK).all(), work.max(0)
        assert work[-1].max() < 0.0  # over 30 s the arms took energy out, every walker


def _held_winding_walk(gaits, held: float | None, ticks: int):
    """Constant ``gaits`` side by side for the 1.75 m pilot, every winding held at ``held``
    deg C (its current limit derated) or free (None); the pelvis x at each stride's end."""
    venv = ExopedVectorEnv(
        len(gaits),
        pilot_height=1.75,
        speed_command_range=None,
        reset_noise_scale=0.0,
        max_episode_steps=None,
    )
    core = venv.core
    actions = core.action_map.to_action(np.array(gaits), core.step_length_scale)
    venv.reset(seed=0)
    at_stride = np.zeros((len(gaits), ticks))  # the latest x of each stride
    alive = np.ones(len(gaits), dtype=bool)
    for _ in range(ticks):
        if held is not None:
            core.physics.act[:, core.drives.temperature_act] = held - core.ambient
            winding = np.full((len(gaits), 4), held)
            core.drives.torque_limit[:] = derated_torque_limit(winding, core.drive)
            core.drives.write_torque_limit()
        _, _, terminated, _, info = venv.step(actions)
        rows = np.flatnonzero(alive)
        at_stride[rows, info["stride"][rows]] = info["x_position"][rows]
        for i in np.flatnonzero(alive & terminated):  # a fall: that x from then on
            at_stride[i, info["stride"][i] :] = info["x_position"][i]
        alive &= ~terminated
    venv.close()
    return at_stride, alive


GAITS = [(0.3, 0.1, 2.0), (0.6, 0.1, 1.2), (0.7, 0.1, 1.2), (0.8, 0.1, 1.0), (0.9, 0.1, 0.8)]


def test_a_drive_held_at_its_maximum_winding_walks_a_gait_slower():
    # at 125 deg C the driver gives no current: the legs cannot carry the gait
    maximum = DriveParams().motor.max_winding_temperature
    cool, _ = _held_winding_walk(GAITS, None, 500)
    hot, _ = _held_winding_walk(GAITS, maximum, 500)
    # compared at the end of a stride (stride 4 ends by 10 s), where the plan is at rest
    assert (hot[:, 4] < 0.5 * cool[:, 4]).all(), (hot[:, 4], cool[:, 4])


def test_a_constant_gait_walks_no_faster_than_its_plan():
    # the swing foot lands Ls / 2 ahead each stride of ts: the plan walks Ls / (2 ts)
    env = gym.make("Exoped-v2", pilot_height=1.75, speed_command_range=None, reset_noise_scale=0)
    u = env.unwrapped
    params = GaitParams(0.7, 0.1, 1.2)
    action = u.action_map.to_action(params, u.step_length_scale)
    env.reset(seed=0)
    for _ in range(1000):
        _, _, terminated, _, info = env.step(action)
        assert not terminated
    speed = info["x_position"] / (1000 * TICK)
    assert speed <= 1.1 * params.step_length / (2.0 * params.step_time)


@pytest.mark.slow
def test_three_minutes_of_overloaded_gaits_never_outrun_their_plan():
    # the fastest gaits heat the windings past the derating point within the first minute:
    # the drives weaken and the joints lag, and no walker may then go faster than its gait
    gaits = [(0.8, 0.1, 1.0), (0.9, 0.1, 0.8), (0.7, 0.1, 1.2)]
    ticks, window = 9000, 1500  # 3 min, 30 s
    venv = ExopedVectorEnv(
        len(gaits),
        pilot_height=1.75,
        speed_command_range=None,
        reset_noise_scale=0.0,
        max_episode_steps=None,
    )
    actions = venv.core.action_map.to_action(np.array(gaits), venv.core.step_length_scale)
    venv.reset(seed=0)
    x, alive, peak = np.zeros((ticks, len(gaits))), np.ones(len(gaits), dtype=bool), 0.0
    for k in range(ticks):
        _, _, terminated, _, info = venv.step(actions)
        x[k] = np.where(alive, info["x_position"], x[k - 1])
        peak = max(peak, float(info["winding_temperature"].max()))
        alive &= ~terminated
    starts = np.arange(0, ticks - window, 50)
    fastest = ((x[starts + window] - x[starts]) / (window * TICK)).max(axis=0)
    plan = np.array([ls / (2.0 * ts) for ls, _, ts in gaits])
    assert peak > 100.0  # the drives did derate
    assert (fastest <= 1.1 * plan).all(), (fastest, plan)
