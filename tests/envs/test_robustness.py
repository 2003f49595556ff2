"""Both envs under abuse: adversarial action sequences, resets after anything, 10,000 resets.

The property test drives each env with sequences hypothesis builds from extremes of every
range (and far beyond), parameters switching every tick, cuts of ts that end a stride at
once, long stretches of Ls = 0 and non-finite actions, and checks after every tick:
observations and rewards finite and in range, joint references inside the model's joint
limits, the planned trajectories C2, and no exception but the documented ValueError.

C2 is checked against a reference run: the same ticks replanned with physics steps
``FINE`` times shorter. The env's plan must be the reference's, sampled every ``FINE``-th
step, and over every two consecutive ticks the largest acceleration change per step must
shrink in proportion to the step (between ``0.45 * FINE`` and ``1.1 * FINE`` times smaller):
what a bounded jerk gives. An acceleration that jumps (a C1 planner) jumps by the same
amount at any step size; ``test_c2_check_catches_a_planner_that_drops_its_acceleration``
shows that the check fails then.
"""

import functools
import gc
import math
import tracemalloc
from typing import NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
import psutil
import pytest
from conftest import FIXED_TASK
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

import exoped_env  # noqa: F401  (registers the ids)
from exoped_env.core.actuators import torque_limits
from exoped_env.core.drive_data import JOINT_NAMES
from exoped_env.core.gait import GaitGenerator
from exoped_env.core.gait_batch import BatchGaitGenerator
from exoped_env.core.gait_params import GaitParams
from exoped_env.core.gait_sample import COORDINATES
from exoped_env.model.index import ModelIndex
from policies import make_baseline

IDS = ("Exoped-v2", "ExopedObstacles-v2")
NOISE = 0.02  # rad, rad/s: reset noise, so that the seed matters
FINE = 8  # the C2 reference plans every physics step in FINE steps
MOVING = 1e-9  # m/s^2: smaller acceleration changes per fine step count as standing still
STILL = 1e-2  # and so do those below this fraction of the coordinate's largest in the run
WINDOW = 20  # physics steps (at least) over which the C2 check compares the largest jumps
LATE = 0.0  # s: ticks starting this close to the stride end are left out of the C2 check
MAX_TICKS = 150  # longest sequence per example (3 s)
FLOAT32_MAX = float(np.finfo(np.float32).max)


@functools.cache
def _env(env_id: str) -> gym.Env:
    """One env per id for the whole module (hypothesis calls the test many times)."""
    return gym.make(env_id, reset_noise_scale=NOISE)


def _model_joint_limits(env: gym.Env) -> np.ndarray:
    """(4, 2) limits of the actuated joints, read from the MuJoCo model by name."""
    model = env.unwrapped.model
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in JOINT_NAMES]
    assert min(ids) >= 0, ids
    assert model.jnt_limited[ids].all()
    return model.jnt_range[ids].copy()


# ---------------------------------------------------------------- adversarial sequences

BEYOND = [-1e300, -FLOAT32_MAX, -1e6, -1.5, 1.5, 1e6, FLOAT32_MAX, 1e300]  # finite: clipped
EDGES = [-1.0, math.nextafter(-1.0, 0.0), -0.0, 0.0, 5e-324, math.nextafter(1.0, 0.0), 1.0]
component = st.sampled_from(EDGES + BEYOND) | st.floats(-1.2, 1.2)
action = st.tuples(component, component, component)

segment = st.one_of(
    # extremes held
    st.tuples(st.just("hold"), action, st.integers(1, 40)),
    # switching between two actions every tick
    st.tuples(st.just("switch"), st.tuples(action, action), st.integers(2, 40)),
    # ts held at its longest, then at its shortest: the cut ends the stride at once
    st.tuples(st.just("cut"), st.tuples(component, component), st.integers(2, 60)),
    # long stretches of Ls = 0 (feet together), Hs and ts anything
    st.tuples(st.just("still"), st.tuples(component, component), st.integers(20, 100)),
    # a non-finite action: ValueError, and the env carries on as if it had not been sent
    st.tuples(
        st.just("nonfinite"),
        st.tuples(st.integers(0, 2), st.sampled_from([math.nan, math.inf, -math.inf])),
        st.just(1),
    ),
)


def _expand(segments, dtype) -> list[np.ndarray]:
    """The segments as one action per tick (at most MAX_TICKS)."""
    ticks = []
    for kind, value, length in segments:
        for i in range(length):
            if kind == "hold":
                a = value
            elif kind == "switch":
                a = value[i % 2]
            elif kind == "cut":
                a = (*value, 1.0 if i < length // 2 else -1.0)
            elif kind == "still":
                a = (-1.0, *value)
            else:
                index, bad = value
                a = [0.0, 0.0, 0.0]
                a[index] = bad
            a = np.asarray(a, dtype=np.float64)
            if dtype == np.float32:  # what a float32 policy can send
                a = np.clip(a, -FLOAT32_MAX, FLOAT32_MAX)
            ticks.append(a.astype(dtype))
    return ticks[:MAX_TICKS]


# ------------------------------------------------------------------------- driving, checks


class Tick(NamedTuple):
    """What the C2 check needs of one env tick (a ``Legs`` in a schedule marks a reset)."""

    params: GaitParams
    planned_position: np.ndarray  # (n, 6) m
    planned_jerk: np.ndarray  # (n, 6) m/s^3
    remaining: float  # s from the tick's start to the stride end then in force (inf: none)


class Legs(NamedTuple):
    """A reset in a schedule: the leg lengths (m) of the episode's patient."""

    thigh: float
    shank: float


def _check_observation(env: gym.Env, obs: np.ndarray) -> None:
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float64
    assert np.isfinite(obs).all(), obs
    assert env.observation_space.contains(obs), obs


def _no_event(_: str) -> None:
    pass


def _drive(env: gym.Env, actions, seed: int, on_event=_no_event) -> list[Tick | Legs]:
    """Step ``env`` through ``actions`` with every per-tick check; reset on episode ends.

    ``on_event`` hears what happened (hypothesis' ``event`` inside a property test).
    """
    u = env.unwrapped
    limits = _model_joint_limits(env)
    obs, _ = env.reset(seed=seed)
    _check_observation(env, obs)
    schedule: list[Tick | Legs] = [Legs(u.gait.thigh, u.gait.shank)]
    for a in actions:
        if not np.isfinite(a).all():
            clock = (u.data.time, u.gait.time)
            qpos = u.data.qpos.copy()
            with pytest.raises(ValueError, match="finite"):
                env.step(a)
            assert (u.data.time, u.gait.time) == clock, "a rejected action moved the clock"
            np.testing.assert_array_equal(u.data.qpos, qpos)
            continue
        end = u.gait.stride_end
        remaining = math.inf if end is None else end - u.gait.time
        obs, reward, terminated, truncated, info = env.step(a)
        _check_observation(env, obs)
        assert isinstance(reward, float) and math.isfinite(reward), reward
        for key, value in info.items():
            if isinstance(value, float):
                assert math.isfinite(value), (key, value)
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert all(math.isfinite(v) for v in terms.values()), terms
        assert math.isclose(sum(terms.values()), reward, rel_tol=1e-12, abs_tol=1e-9), terms
        tick = u.last_tick
        lower, upper = torque_limits(tick.joint_velocity, u.drive)
        assert (tick.torque <= upper + 1e-6).all() and (tick.torque >= lower - 1e-6).all(), (
            "a drive left its speed-torque line"
        )
        reference = tick.joint_reference
        assert np.isfinite(reference).all()
        assert (reference >= limits[:, 0]).all() and (reference <= limits[:, 1]).all(), (
            f"joint reference outside the joint limits: {reference.min(0)}, {reference.max(0)}"
        )
        assert np.isfinite(tick.planned_position).all() and np.isfinite(tick.planned_jerk).all()
        params = GaitParams(info["step_length"], info["clearance"], info["step_time"])
        schedule.append(
            Tick(params, tick.planned_position.copy(), tick.planned_jerk.copy(), remaining)
        )
        if info["step_time_clamped"]:
            on_event("a cut of ts ended the stride at once")
        if terminated or truncated:
            on_event("physics error" if "physics_error" in info else "fell")
            obs, _ = env.reset()
            _check_observation(env, obs)
            schedule.append(Legs(u.gait.thigh, u.gait.shank))  # a new patient
    return schedule


def _assert_c2(env: gym.Env, schedule: list[Tick | Legs], late: float = 0.0) -> None:
    """Replan the env's ticks ``FINE`` times finer; the acceleration jumps must shrink.

    The largest jumps are compared over sliding windows of two blocks of at least
    ``WINDOW`` physics steps each (a block is one tick by default): a stride may end just
    after a sample, and the coordinate that lands then moves for the same sliver of time
    in a coarse and in a fine step, so a window needs the steps before it too: each window
    also holds the last physics step before it (a block can start with such a sliver, as
    when a stride ends 17.5 us into a tick). Fine jumps
    that are negligible (``MOVING``, or below ``STILL`` of that coordinate's largest) are
    not compared: where the jerk passes through zero inside a step, a tiny acceleration
    change can shrink by less than the step. Windows with a tick that started less than
    ``late`` s before the stride end in force are left out (a known bug, see
    ``test_a_step_length_change_just_before_the_stride_ends_stays_c2``).
    """
    u = env.unwrapped
    gait = u.gait
    dt, n = u.physics_dt, u.n_substeps
    # per episode, blocks of [first tick, coarse jumps, fine jumps (m/s^2 per step), late]
    episodes: list[list[list]] = []
    for k, tick in enumerate(schedule):
        if isinstance(tick, Legs):  # a new episode: the planner of its patient, like the env's
            planner = type(u.core.gait)(  # (a broken one too, for the test that it is caught)
                tick.thigh,
                tick.shank,
                1,
                peak_mode=gait.peak_mode,
                min_remaining=gait.min_remaining,
            )
            reference = GaitGenerator.over(planner)
            episodes.append([])
            continue
        fine = reference.plan(dt / FINE, n * FINE, tick.params)
        np.testing.assert_allclose(
            fine.position[FINE - 1 :: FINE],
            tick.planned_position,
            rtol=0,
            atol=1e-9,
            err_msg=f"tick {k}: the env did not plan what the gait generator plans",
        )
        blocks = episodes[-1]
        if not blocks or sum(len(c) for c in blocks[-1][1]) >= WINDOW:
            blocks.append([k, [], [], False])
        blocks[-1][1].append(np.abs(tick.planned_jerk) * dt)
        blocks[-1][2].append(np.abs(fine.jerk) * dt / FINE)
        blocks[-1][3] |= tick.remaining < late
    windows = []
    for blocks in episodes:
        if not blocks:
            continue
        maxima = [
            (k, np.concatenate(c).max(0), np.concatenate(f).max(0), is_late)
            for k, c, f, is_late in blocks
        ]
        # the last physics step before each block (coarse, and its FINE fine steps): a
        # window that starts with a landing sliver compares it with the step before it
        before = [(np.zeros(6), np.zeros(6))] + [
            (c[-1][-1], f[-1][-FINE:].max(0)) for _, c, f, _ in blocks[:-1]
        ]
        if len(maxima) > 1:
            pairs = list(zip(maxima[:-1], maxima[1:], before[:-1], strict=True))
        else:
            pairs = [(*maxima, *maxima, *before)]
        for (k, c0, f0, late0), (_, c1, f1, late1), (cb, fb) in pairs:
            if not (late0 or late1):
                coarse = np.maximum(cb, np.maximum(c0, c1))
                windows.append((k, coarse, np.maximum(fb, np.maximum(f0, f1))))
    if not windows:
        return
    largest = np.max([fine_jump for _, _, fine_jump in windows], axis=0)
    for k, coarse_jump, fine_jump in windows:
        for c in np.flatnonzero(fine_jump > np.maximum(MOVING, STILL * largest)):
            ratio = coarse_jump[c] / fine_jump[c]
            # a stride that ends inside a physics step halves that step's ratio: >= 0.45 FINE
            assert 0.45 * FINE <= ratio <= 1.1 * FINE, (
                f"ticks from {k}, {COORDINATES[c]}: the acceleration changes by up to "
                f"{coarse_jump[c]:.3g} m/s^2 per {dt * 1e3:g} ms step but by "
                f"{fine_jump[c]:.3g} m/s^2 per {dt / FINE * 1e3:g} ms step (ratio {ratio:.2f}, "
                f"a bounded jerk gives {FINE}): not C2"
            )


@pytest.mark.filterwarnings("error::RuntimeWarning")
@pytest.mark.parametrize("env_id", IDS)
@settings(
    max_examples=50,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    # The same 50 examples on every run, so that CI does not turn on luck (random runs are
    # for hunting: see the example below, which one found).
    derandomize=True,
)
# The stride lands 17.5 us into the last tick: the last window of _assert_c2 then holds only
# that sliver unless windows take the step before them; the plan itself is C2 there.
@example(segments=[("hold", (-1.0, -1.0, -0.99999), 27)], dtype=np.float64, seed=0)
@given(
    segments=st.lists(segment, min_size=1, max_size=6),
    dtype=st.sampled_from([np.float32, np.float64]),
    seed=st.integers(0, 2**31 - 1),
)
def test_adversarial_actions_keep_everything_finite_limited_and_c2(env_id, segments, dtype, seed):
    env = _env(env_id)
    schedule = _drive(env, _expand(segments, dtype), seed, on_event=event)
    _assert_c2(env, schedule, late=LATE)


class _DropsAcceleration(BatchGaitGenerator):
    """A broken generator: forgets the planned acceleration at every call (C1, not C2)."""

    def _plan(self, dt, n, step_length, clearance, step_time):
        previous = self._state[2].copy()  # (N, 6) accelerations
        self._state[2] = 0.0
        self._plan_key[:] = np.nan  # re-plan from that state (plans are otherwise kept)
        fields = list(super()._plan(dt, n, step_length, clearance, step_time))
        acceleration, jerk = fields[3], fields[4].copy()  # (n, N, 6), sample-major
        jerk[0] = (acceleration[0] - previous) / dt  # the jump it really makes
        fields[4] = jerk
        return tuple(fields)


def test_c2_check_catches_a_planner_that_drops_its_acceleration():
    env = gym.make("Exoped-v2")
    u = env.unwrapped
    gait = u.gait
    u.core.gait = _DropsAcceleration(
        gait.thigh, gait.shank, 1, peak_mode=gait.peak_mode, min_remaining=gait.min_remaining
    )
    rng = np.random.default_rng(0)
    schedule = _drive(env, rng.uniform(-1, 1, (60, 3)), seed=0)
    with pytest.raises(AssertionError, match="not C2"):
        _assert_c2(env, schedule)


def _drive_for_xfail(env: gym.Env, actions, seed: int) -> list[Tick | Legs]:
    """``_drive`` for the strict xfails below: only the C2 check may fail them."""
    try:
        return _drive(env, actions, seed)
    except AssertionError as error:  # an AssertionError would count as the expected failure
        raise RuntimeError(f"driving the env failed before the C2 check: {error}") from error


def test_a_step_length_change_just_before_the_stride_ends_stays_c2():
    env = gym.make("Exoped-v2")
    to_action = env.unwrapped.action_map.to_action
    step_time = 1.2005  # s: the first stride ends 0.5 ms after the tick starting at 1.2 s
    walk = np.clip(to_action(GaitParams(0.6, 0.1, step_time)), -1, 1)
    together = np.clip(to_action(GaitParams(0.0, 0.1, step_time)), -1, 1)  # same ts
    schedule = _drive_for_xfail(env, [walk] * 60 + [together] * 10, seed=0)
    if not math.isclose(schedule[61].remaining, 0.5e-3, abs_tol=1e-9):
        raise RuntimeError(f"the stride should end 0.5 ms into tick 61: {schedule[61]}")
    _assert_c2(env, schedule)


def test_a_cut_with_the_shortest_accepted_min_remaining_stays_c2():
    env = gym.make("Exoped-v2", min_remaining=0.05)  # the shortest accepted
    slow = np.array([0.5, 0.0, 1.0])  # Ls 0.6 m, Hs 0.11 m, ts 4 s
    cut = np.array([0.5, 0.0, -1.0])  # ts 0.5 s, after 1 s of the stride: end it now
    schedule = _drive_for_xfail(env, [slow] * 50 + [cut] * 20, seed=0)
    _assert_c2(env, schedule)


# ------------------------------------------------------------------------------- resets

FIXED_TICKS = 40


def _trace(env: gym.Env, seed: int) -> dict[str, np.ndarray]:
    """reset(seed) and FIXED_TICKS fixed actions: everything observable, for comparison."""
    u = env.unwrapped
    obs, info = env.reset(seed=seed)
    out = {
        "reset_obs": obs,
        "reset_x": np.array(info["x_position"]),
        "qpos": u.data.qpos.copy(),
        "qvel": u.data.qvel.copy(),
        "time": np.array([u.data.time, u.gait.time, u.gait.stride, u.gait.swing]),
        "gait_state": u.gait.state,
    }
    rng = np.random.default_rng(11)
    observations, rewards, torques = [], [], []
    for a in rng.uniform(-0.5, 0.5, (FIXED_TICKS, 3)):
        obs, reward, terminated, truncated, info = env.step(a)
        assert not (terminated or truncated), info
        assert "physics_error" not in info
        observations.append(obs)
        rewards.append(reward)
        torques.append(u.last_tick.torque)
    out.update(obs=np.array(observations), reward=np.array(rewards), torque=np.array(torques))
    return out


def _assert_fresh(env: gym.Env, env_id: str, seed: int) -> None:
    """After whatever happened to ``env``, reset(seed) behaves exactly as a new env's."""
    expected = _trace(gym.make(env_id, reset_noise_scale=NOISE), seed)
    actual = _trace(env, seed)
    for key, value in expected.items():
        np.testing.assert_array_equal(actual[key], value, err_msg=key)


def _abuse_physics_nan(env):
    env.unwrapped.data.qvel[:] = np.nan
    _, _, terminated, _, info = env.step(np.zeros(3))
    assert terminated and "physics_error" in info


def _abuse_physics_blow_up(env):
    env.unwrapped.data.qpos[:] = 1e10  # MuJoCo's instability warning, it resets the data
    _, _, terminated, _, info = env.step(np.zeros(3))
    assert terminated and "physics_error" in info


def _abuse_fall(env):
    u = env.unwrapped
    u.data.qpos[u.index.root_qpos[2]] += 1.0  # rad: pitched beyond max_pitch
    _, _, terminated, _, info = env.step(np.zeros(3))
    assert terminated and info["fallen"] and "physics_error" not in info


def _abuse_time_limit(env):
    # walk to the time limit: the constant gait (Ls 0.6 m, Hs 0.1 m, ts 1.2 s, scaled to the
    # pilot) on level ground; on the obstacle course, stepping in place (Ls 0), which never
    # reaches the first box
    obstacles = "obstacle_0_distance" in env.unwrapped.observation_structure
    in_place = "constant:step_length=0.0,clearance=0.1,step_time=1.2"
    policy = make_baseline(in_place if obstacles else "constant", env)
    obs, _, _, _, _ = env.step(np.zeros(3))
    for k in range(env.spec.max_episode_steps):
        action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
        obs, _, terminated, truncated, _ = env.step(action)
        assert not terminated
        if truncated:
            return
    raise AssertionError("not truncated at the time limit")


def _abuse_mid_episode(env):
    rng = np.random.default_rng(3)
    for a in rng.choice([-1.0, 1.0], (37, 3)):
        env.step(a)


def _abuse_rejected_action(env):
    env.step(np.array([0.5, 0.5, 0.5]))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, np.nan, 0.0]))


ABUSES = {
    "physics_nan": _abuse_physics_nan,
    "physics_blow_up": _abuse_physics_blow_up,
    "fall": _abuse_fall,
    "time_limit": _abuse_time_limit,
    "mid_episode": _abuse_mid_episode,
    "rejected_action": _abuse_rejected_action,
}


@pytest.mark.parametrize("abuse", list(ABUSES))
@pytest.mark.parametrize("env_id", IDS)
def test_reset_after_anything_is_a_fresh_standing_start(env_id, abuse):
    env = gym.make(env_id, reset_noise_scale=NOISE)
    env.reset(seed=5)
    for _ in range(3):
        env.step(np.array([0.2, 0.0, -0.2]))
    ABUSES[abuse](env)
    _assert_fresh(env, env_id, seed=123)


@pytest.mark.parametrize("env_id", IDS)
def test_reset_is_a_standing_start(env_id):
    env = gym.make(env_id, reset_noise_scale=0.0)  # a pilot and a command, no start noise
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(u.data.qvel, 0.0)
    assert u.data.time == 0.0 and u.gait.time == 0.0 and u.gait.stride == 0
    np.testing.assert_array_equal(obs[[4, 5, 6, 7, 9, 11]], 0.0)  # joints and pelvis at rest
    assert obs[10] == pytest.approx(0.0, abs=1e-12)  # pelvis at its standing height
    assert obs[12] == 1.0 and obs[13] == 0.0  # right leg swings first, at the stride's start
    # legs straight and feet together: both ankles at the same place below the hip
    np.testing.assert_allclose(obs[[0, 1, 2, 3]], 0.0, atol=1e-9)
    np.testing.assert_allclose(obs[17:19], obs[19:21], atol=1e-9)
    # right ankle at x = 0 (the origin of the planner frame), soles on the floor
    np.testing.assert_allclose(u.data.site_xpos[u.index.ankle_sites, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(u.data.site_xpos[u.index.heel_sites, 2], 0.0, atol=1e-9)
    _, _, terminated, _, info = env.step(np.zeros(3))
    assert not terminated and "physics_error" not in info


@pytest.mark.parametrize("env_id", IDS)
def test_the_default_reset_noise_moves_the_joints_by_at_most_its_scale(env_id):
    """The default start is the standing start of the same seed's pilot, with the actuated
    joint angles and all joint velocities off by at most ``reset_noise_scale``."""
    env = gym.make(env_id)
    u = env.unwrapped
    s = u.core.reset_noise_scale
    assert s == 0.01
    still = gym.make(env_id, reset_noise_scale=0.0)
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        standing, _ = still.reset(seed=seed)
        assert u.pilot_height == still.unwrapped.pilot_height  # drawn before the noise
        assert u.pilot_mass == still.unwrapped.pilot_mass
        qpos, standing_qpos = u.data.qpos, still.unwrapped.data.qpos
        joints = u.index.joint_qpos
        assert np.abs(qpos[joints] - standing_qpos[joints]).max() <= s
        others = np.setdiff1d(np.arange(u.model.nq), joints)
        np.testing.assert_array_equal(qpos[others], standing_qpos[others])
        assert 0.0 < np.abs(u.data.qvel).max() <= s
        assert u.data.time == 0.0 and u.gait.time == 0.0 and u.gait.stride == 0
        structure = u.observation_structure
        for name in ("joint_angles", "joint_velocities", "torso_pitch_rate", "pelvis_velocity"):
            f = structure[name]
            moved = np.abs(obs[f.index] - standing[f.index]) * np.asarray(f.scale)
            assert (moved <= s + 1e-12).all(), (name, moved)
        # the ankles move with the joints: by at most (thigh + 2 shank) s (first order)
        index = ModelIndex.from_model(u.core.physics.get_model(0))
        reach = (index.thigh_length + 2.0 * index.shank_length) * s * 1.01
        f = structure["ankles"]
        moved = np.abs(obs[f.index] - standing[f.index]) * np.asarray(f.scale)
        assert (moved <= reach).all(), (moved, reach)
        for name in ("torso_pitch", "pelvis_height", "swing_leg", "stride_phase"):
            f = structure[name]
            np.testing.assert_array_equal(obs[f.index], standing[f.index], err_msg=name)
        for name in ("gait_parameters", "winding_temperature", "pilot_height", "pilot_mass"):
            f = structure[name]
            np.testing.assert_array_equal(obs[f.index], standing[f.index], err_msg=name)
        _, _, terminated, _, info = env.step(np.zeros(3))
        assert not terminated and "physics_error" not in info


def _rss() -> int:
    return psutil.Process().memory_info().rss


@pytest.mark.parametrize("env_id", IDS)
def test_ten_thousand_resets_neither_leak_nor_drift(env_id):
    # The fixed task (one pilot, no command, no noise): Exoped-v2 starts identically
    # unseeded; the obstacle course is random, so that env is reseeded, the same seed every
    # time.
    env = gym.make(env_id, **FIXED_TASK)
    u = env.unwrapped
    seed = None if env_id == "Exoped-v2" else 7
    first_obs, first_info = env.reset(seed=0 if seed is None else seed)
    first_qpos = u.data.qpos.copy()
    first_mocap = u.data.mocap_pos.copy()
    for _ in range(1000):  # warm-up: caches and allocator pools settle
        env.reset(seed=seed)
    gc.collect()
    rss_start = _rss()
    for i in range(10_000):
        obs, info = env.reset(seed=seed)
        if not (np.array_equal(obs, first_obs) and np.array_equal(u.data.qpos, first_qpos)):
            raise AssertionError(f"reset {i} drifted: obs {obs - first_obs}")
        assert info == first_info
    np.testing.assert_array_equal(u.data.mocap_pos, first_mocap)
    np.testing.assert_array_equal(u.data.qvel, 0.0)
    gc.collect()
    growth = (_rss() - rss_start) / 2**20
    assert growth < 4.0, f"RSS grew by {growth:.1f} MB over 10,000 resets"
    # Python-level leaks, finer than RSS shows: nothing may survive a reset.
    tracemalloc.start()
    try:
        for _ in range(200):
            env.reset(seed=seed)
        gc.collect()
        traced_start = tracemalloc.get_traced_memory()[0]
        for _ in range(2000):
            env.reset(seed=seed)
        gc.collect()
        traced_growth = tracemalloc.get_traced_memory()[0] - traced_start
    finally:
        tracemalloc.stop()
    assert traced_growth < 20_000, f"{traced_growth} bytes of Python objects kept by 2000 resets"
