"""BatchPhysics (exoped_env.sim.physics): N simulations per control tick on mujoco.batch.

Every comparison is bit for bit: rows of a batch are independent simulations, so a batch of N
equals N batches of one and a loop of ``mujoco.mj_step``, whatever the other rows do.
"""

from __future__ import annotations

import pickle

import mujoco
import numpy as np
import pytest
import sim_cases as cases
from sim_cases import N_SUBSTEPS

from exoped_env.core.body import PilotParams
from exoped_env.model.spec import build_spec
from exoped_env.sim.physics import BatchPhysics

FIELDS = ("time", "qpos", "act", "sensordata")


def _started(m: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray, nthread: int = 2):
    p = BatchPhysics(m, len(qpos), N_SUBSTEPS, nthread=nthread)
    p.reset(np.arange(len(qpos)), qpos, qvel)
    p.batch.forward()
    return p


def _assert_rows_equal(record, row, reference, what: str) -> None:
    for name in FIELDS:
        np.testing.assert_array_equal(
            getattr(record, name)[row], getattr(reference, name), err_msg=f"{what}: {name}"
        )


def _state_row(p: BatchPhysics, i: int) -> np.ndarray:
    return p.batch.state[i].copy()


def test_a_tick_of_n_envs_is_n_batches_of_one_bit_for_bit():
    m = cases.model()
    qpos, qvel = cases.states(m, 3)
    batch = _started(m, qpos, qvel, nthread=2)
    singles = [_started(m, qpos[i : i + 1], qvel[i : i + 1], nthread=1) for i in range(3)]
    for tick in range(25):
        ctrl = cases.setpoints(m, qpos, tick)
        record = batch.tick(ctrl)
        assert (record.error == "").all()
        for i, single in enumerate(singles):
            alone = single.tick(ctrl[i : i + 1])
            for name in FIELDS:
                np.testing.assert_array_equal(
                    getattr(record, name)[i], getattr(alone, name)[0], err_msg=f"{tick} {i}"
                )
    for i, single in enumerate(singles):
        np.testing.assert_array_equal(batch.batch.state[i], single.batch.state[0])
    # the rows really differ: a batch of copies would pass the comparisons above trivially
    assert not np.array_equal(batch.qpos[0], batch.qpos[2])


def test_the_tick_equals_mj_step_with_the_controls_of_every_substep():
    m = cases.model()
    qpos, qvel = cases.states(m, 2)
    batch = _started(m, qpos, qvel)
    datas = [cases.mjdata_at(m, qpos[i], qvel[i]) for i in range(2)]
    for tick in range(10):
        ctrl = cases.setpoints(m, qpos, tick)
        record = batch.tick(ctrl)
        for i, data in enumerate(datas):
            _assert_rows_equal(record, i, cases.mj_step_tick(m, data, ctrl[i]), f"tick {tick}")
    np.testing.assert_allclose(record.time[:, -1], 10 * N_SUBSTEPS * 0.001, rtol=1e-12)


def test_set_model_runs_one_row_on_another_pilots_model():
    base, small = cases.model(), cases.model(1.55, 50.0)
    q_base, v_base = cases.states(base, 3)
    q_small, v_small = cases.states(small, 3)
    qpos, qvel = q_base.copy(), v_base.copy()
    qpos[1], qvel[1] = q_small[1], v_small[1]
    batch = BatchPhysics(base, 3, N_SUBSTEPS, nthread=2)
    batch.set_model(np.array([1]), small)
    batch.reset(np.arange(3), qpos, qvel)
    batch.batch.forward()
    singles = [
        _started(m, qpos[i : i + 1], qvel[i : i + 1], 1) for i, m in enumerate((base, small, base))
    ]
    for tick in range(15):
        ctrl = cases.setpoints(base, qpos, tick)
        record = batch.tick(ctrl)
        for i, single in enumerate(singles):
            alone = single.tick(ctrl[i : i + 1])
            for name in FIELDS:
                np.testing.assert_array_equal(getattr(record, name)[i], getattr(alone, name)[0])
    np.testing.assert_array_equal(batch.get_model(1).body_mass, small.body_mass)
    np.testing.assert_array_equal(batch.get_model(0).body_mass, base.body_mass)
    np.testing.assert_array_equal(batch.get_model(1).body_pos, small.body_pos)
    # not a trivial agreement: the two pilots' rows really differ
    assert not np.array_equal(batch.qpos[1], singles[0].qpos[0])


def test_reset_restarts_the_rows_given_and_leaves_the_others():
    m = cases.model()
    qpos, qvel = cases.states(m, 3)
    batch = _started(m, qpos, qvel)
    twins = [_started(m, qpos[i : i + 1], qvel[i : i + 1], 1) for i in (0, 2)]
    for tick in range(8):
        ctrl = cases.setpoints(m, qpos, tick)
        batch.tick(ctrl)
        for twin, i in zip(twins, (0, 2), strict=True):
            twin.tick(ctrl[i : i + 1])
    kept = [_state_row(batch, i) for i in (0, 2)]
    batch.xfrc_applied[1, 1, 0] = 5.0  # a push the reset must clear
    new_q, new_v = qpos[2:3].copy(), qvel[2:3].copy()
    batch.reset(np.array([1]), new_q, new_v)
    np.testing.assert_array_equal(_state_row(batch, 0), kept[0])
    np.testing.assert_array_equal(_state_row(batch, 2), kept[1])
    assert batch.time[1] == 0.0
    np.testing.assert_array_equal(batch.qpos[1], new_q[0])
    np.testing.assert_array_equal(batch.qvel[1], new_v[0])
    for name in ("act", "qacc_warmstart", "xfrc_applied", "ctrl"):
        assert not getattr(batch, name)[1].any(), name
    batch.batch.forward(np.array([1]))
    fresh = _started(m, new_q, new_v, 1)
    ctrl = cases.setpoints(m, qpos, 8)
    record = batch.tick(ctrl)
    fresh_record = fresh.tick(ctrl[1:2])
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(record, name)[1], getattr(fresh_record, name)[0])
    for twin, i in zip(twins, (0, 2), strict=True):
        alone = twin.tick(ctrl[i : i + 1])
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(record, name)[i], getattr(alone, name)[0])


def test_the_control_buffer_and_the_records_have_the_tick_shapes():
    m = cases.model()
    qpos, qvel = cases.states(m, 3)
    batch = _started(m, qpos, qvel)
    ctrl = batch.control_buffer()
    assert ctrl.shape == (3, N_SUBSTEPS, m.nu) and ctrl.dtype == np.float64
    assert batch.control_buffer() is ctrl  # reused: the tick writes it in place
    ctrl[...] = cases.setpoints(m, qpos, 0)
    first = batch.tick(ctrl)
    assert first.time.shape == (3, N_SUBSTEPS)
    assert first.qpos.shape == (3, N_SUBSTEPS, m.nq)
    assert first.act.shape == (3, N_SUBSTEPS, m.na)
    assert first.sensordata.shape == (3, N_SUBSTEPS, m.nsensordata)
    assert first.error.shape == (3,) and first.error.dtype == object
    # the last record is the state after the tick
    np.testing.assert_array_equal(first.qpos[:, -1], batch.qpos)
    np.testing.assert_array_equal(first.act[:, -1], batch.act)
    np.testing.assert_array_equal(first.time[:, -1], batch.time)
    np.testing.assert_allclose(first.time[0], 0.001 * np.arange(1, N_SUBSTEPS + 1), rtol=1e-12)
    second = batch.tick(ctrl)
    assert second.qpos is first.qpos  # the buffers: the next tick overwrites them


def test_a_tick_of_some_ids_steps_only_those():
    m = cases.model()
    qpos, qvel = cases.states(m, 3)
    batch, twin = _started(m, qpos, qvel), _started(m, qpos, qvel)
    ctrl = cases.setpoints(m, qpos, 0)
    full = twin.tick(ctrl)
    full = {name: getattr(full, name).copy() for name in FIELDS}
    kept = _state_row(batch, 1)
    ids = np.array([0, 2])
    record = batch.tick(ctrl, ids)
    assert (record.error == "").all()
    for i in ids:
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(record, name)[i], full[name][i])
    np.testing.assert_array_equal(_state_row(batch, 1), kept)
    assert batch.time[1] == 0.0


def _pushed_run(push: bool, ids: np.ndarray | None = None):
    m = cases.model()
    qpos, qvel = cases.states(m, 3)
    batch = _started(m, qpos, qvel)
    index = cases.index(m)
    trace, errors = [], []
    for tick in range(6):
        if push and tick == 3:  # an absurd push on env 1's torso
            batch.xfrc_applied[1, index.torso_body, 0] = 1e12
        record = batch.tick(cases.setpoints(m, qpos, tick), ids)
        trace.append(record.qpos.copy())
        errors.append(record.error.copy())
    return np.array(trace), errors


INSTABILITY = "MuJoCo instability: NaN, Inf or huge value in qpos, qvel or qacc"


def test_a_diverging_simulation_reports_its_instability_and_the_others_run_on():
    clean, clean_errors = _pushed_run(False)
    pushed, errors = _pushed_run(True)
    assert [e.tolist() for e in clean_errors] == [["", "", ""]] * 6
    assert errors[3].tolist() == ["", INSTABILITY, ""]
    assert all(e[0] == "" and e[2] == "" for e in errors)
    np.testing.assert_array_equal(pushed[:, [0, 2]], clean[:, [0, 2]])
    # stepping a subset: the rows not stepped are neither stepped nor checked
    _, some = _pushed_run(True, ids=np.array([1, 2]))
    assert some[3].tolist() == ["", INSTABILITY, ""]


def test_a_mujoco_error_names_the_simulation_and_keeps_its_state():
    # an arena too small for the solver with the standing pilot's foot contacts: MuJoCo
    # raises (stack overflow) in that simulation only; the airborne one (no contact) runs
    spec = build_spec(pilot=PilotParams())
    spec.memory = 17000  # bytes (14000 to 20000 raise with MuJoCo 4.0.1; less: too few contacts)
    m = spec.compile()
    index = cases.index(m)
    qpos, qvel = np.tile(m.qpos0, (2, 1)), np.zeros((2, m.nv))  # standing: 8 contacts
    qpos[1, index.root_qpos[1]] += 0.2  # m, in the air for the whole tick
    for ids in (None, np.array([0, 1])):
        batch = _started(m, qpos, qvel)
        alone = _started(m, qpos[1:2], qvel[1:2], 1)
        before = _state_row(batch, 0)
        ctrl = cases.setpoints(m, qpos, 0)
        record = batch.tick(ctrl, ids)
        message = batch.batch.error(0)
        assert message, "the small arena no longer makes MuJoCo raise: make it smaller"
        assert record.error.tolist() == [f"MuJoCo error: {message}", ""]
        np.testing.assert_array_equal(_state_row(batch, 0), before)  # kept its state
        np.testing.assert_array_equal(record.time[0], 0.0)  # its clock: the tick's start
        reference = alone.tick(ctrl[1:2])
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(record, name)[1], getattr(reference, name)[0])


def test_get_data_gives_the_state_of_a_row_and_continues_as_the_batch():
    m = cases.model()
    qpos, qvel = cases.states(m, 3)
    batch = _started(m, qpos, qvel)
    for tick in range(5):
        batch.tick(cases.setpoints(m, qpos, tick))
    into = mujoco.MjData(m)
    data = batch.get_data(1, into)
    assert data is into
    for name in ("qpos", "qvel", "act", "ctrl", "qacc_warmstart"):
        np.testing.assert_array_equal(getattr(data, name), getattr(batch, name)[1], err_msg=name)
    assert data.time == batch.time[1]
    ctrl = cases.setpoints(m, qpos, 5)
    stepped = cases.mj_step_tick(m, data, ctrl[1])
    record = batch.tick(ctrl)
    _assert_rows_equal(record, 1, stepped, "get_data then mj_step")


def test_a_pickled_batch_continues_bit_for_bit():
    base, small = cases.model(), cases.model(1.55, 50.0)
    qpos, qvel = cases.states(base, 3)
    qpos[1] = cases.states(small, 3)[0][1]
    batch = BatchPhysics(base, 3, N_SUBSTEPS, nthread=2)
    batch.set_model(np.array([1]), small)
    batch.reset(np.arange(3), qpos, qvel)
    batch.forcerange[2, :4] *= 0.5  # a derated row
    batch.batch.forward()
    for tick in range(4):
        batch.tick(cases.setpoints(base, qpos, tick))
    copy = pickle.loads(pickle.dumps(batch))
    np.testing.assert_array_equal(copy.batch.state, batch.batch.state)
    np.testing.assert_array_equal(copy.forcerange, batch.forcerange)
    for tick in range(4, 8):
        ctrl = cases.setpoints(base, qpos, tick)
        record = batch.tick(ctrl)
        a = {name: getattr(record, name).copy() for name in FIELDS}
        b = copy.tick(ctrl)
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(b, name), a[name], err_msg=f"{tick} {name}")
    np.testing.assert_array_equal(copy.get_model(1).body_mass, small.body_mass)


def test_arguments_are_checked_and_threads_capped_at_the_envs():
    m = cases.model()
    with pytest.raises(ValueError, match="n_envs must be an integer >= 1, got 0"):
        BatchPhysics(m, 0, N_SUBSTEPS)
    with pytest.raises(ValueError, match="n_substeps must be an integer >= 1, got 2.5"):
        BatchPhysics(m, 1, 2.5)
    assert BatchPhysics(m, 2, N_SUBSTEPS, nthread=8).nthread == 2
