"""The private part of mujoco.batch that BatchPhysics.tick calls on every tick.

``exoped_env.sim.physics`` steps the whole batch with ``Batch._b.rollout`` (the C extension's
call, with record buffers built once) and ``Batch._check`` (its error report) instead of the
public ``Batch.rollout``, whose Python wrapper rebuilds and checks the records at each call.
Private attributes may change in any MuJoCo release: these tests fail, naming them and the
version, if the attributes, their signatures, the record format or the results change.
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
import sim_cases as cases
from mujoco import batch as mjbatch
from sim_cases import N_SUBSTEPS

from exoped_env.core.body import PilotParams
from exoped_env.model.spec import build_spec
from exoped_env.sim.physics import _CTRL, _RECORD, BatchPhysics

CONSTRAINTS = Path(__file__).resolve().parents[2] / "constraints.txt"
PRIVATE = (
    "mujoco.batch.Batch._b.rollout(ids, nstep, control, control_spec, records) "
    "and Batch._check(ids, nfail)"
)


def _pinned() -> str | None:
    for line in CONSTRAINTS.read_text().splitlines():
        match = re.fullmatch(r"\s*mujoco\s*==\s*([^\s#;]+)\s*(#.*)?", line)
        if match:
            return match.group(1)
    return None


def _broken(what: str) -> str:
    return (
        f"{what}. exoped_env/sim/physics.py (BatchPhysics.tick) calls the private {PRIVATE}, "
        f"tested with mujoco {_pinned()} (constraints.txt); installed: mujoco "
        f"{mujoco.__version__}. Adapt the call to this version, or call the public "
        f"Batch.rollout(nstep, control, control_spec, record, out=...) there."
    )


def _started(m: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray) -> BatchPhysics:
    p = BatchPhysics(m, len(qpos), N_SUBSTEPS, nthread=2)
    p.reset(np.arange(len(qpos)), qpos, qvel)
    p.batch.forward()
    return p


def test_constraints_pin_the_mujoco_the_private_call_is_tested_with():
    pinned = _pinned()
    assert pinned is not None, _broken("constraints.txt has no exact pin 'mujoco==X'")
    assert mujoco.__version__ == pinned, _broken(
        f"mujoco {mujoco.__version__} is installed, constraints.txt pins {pinned}: run these "
        "tests with the new version, then move the pin to it"
    )


def test_the_private_attributes_are_there_with_their_signatures():
    b = mjbatch.Batch(cases.model(), 1, 1, persistent=True)
    assert callable(getattr(getattr(b, "_b", None), "rollout", None)), _broken(
        "Batch has no _b.rollout"
    )
    doc = (type(b._b).rollout.__doc__ or "").strip().splitlines()
    names = re.findall(r"(\w+): ", doc[0]) if doc else []
    assert names == ["self", "ids", "nstep", "control", "control_spec", "records"], _broken(
        f"Batch._b.rollout's signature changed: {doc[0] if doc else 'no docstring'!r}"
    )
    assert doc[0].endswith("-> int"), _broken(
        f"Batch._b.rollout no longer returns an int: {doc[0]!r}"
    )
    check = getattr(mjbatch.Batch, "_check", None)
    assert callable(check), _broken("Batch has no _check")
    assert list(inspect.signature(check).parameters) == ["self", "ids", "nfail"], _broken(
        f"Batch._check's signature changed: {inspect.signature(check)}"
    )


class _Spy:
    """Stands in for Batch._b: records the arguments of rollout, passes every call on."""

    def __init__(self, real: object) -> None:
        self.real, self.calls = real, []

    def rollout(self, *args):
        self.calls.append(args)
        return self.real.rollout(*args)

    def __getattr__(self, name: str):
        return getattr(self.real, name)


def test_the_records_built_once_are_those_the_public_rollout_passes_to_c():
    m = cases.model()
    qpos, qvel = cases.states(m, 2)
    p = _started(m, qpos, qvel)
    spy = _Spy(p.batch._b)
    p.batch._b = spy
    try:
        ctrl = cases.setpoints(m, qpos, 0)
        p.batch.rollout(N_SUBSTEPS, control=ctrl, control_spec=_CTRL, record=_RECORD, out=p._out)
        p.tick(ctrl)
    finally:
        p.batch._b = spy.real
    public, private = spy.calls
    assert len(public) == len(private) == 5, _broken("rollout takes other arguments")
    assert public[0] is None and private[0] is None, _broken("ids of a whole-batch call changed")
    assert public[1:2] == private[1:2] and int(public[3]) == int(private[3]), _broken(
        f"nstep or control_spec passed differently: {public[1]}, {public[3]}"
    )
    np.testing.assert_array_equal(public[2], private[2], err_msg=_broken("controls differ"))
    theirs, ours = list(public[4]), list(private[4])
    assert [(r[0], int(r[1])) for r in theirs] == [(r[0], int(r[1])) for r in ours], _broken(
        f"record items are passed as {[(r[0], r[1]) for r in theirs]}, "
        f"physics.py builds {[(r[0], r[1]) for r in ours]}"
    )
    assert all(a[2] is b[2] for a, b in zip(theirs, ours, strict=True)), _broken(
        "the public rollout no longer passes the out= buffers themselves"
    )


def test_the_private_tick_equals_public_stepping_bit_for_bit():
    m = cases.model()
    qpos, qvel = cases.states(m, 3)
    p = _started(m, qpos, qvel)
    public = mjbatch.Batch(m, 3, 2, persistent=True)
    public.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    public.qpos[...], public.qvel[...] = qpos, qvel
    public.forward()
    datas = [cases.mjdata_at(m, qpos[i], qvel[i]) for i in range(3)]
    for tick in range(10):
        ctrl = cases.setpoints(m, qpos, tick)
        record = p.tick(ctrl)
        assert (record.error == "").all(), _broken(f"errors {record.error.tolist()}")
        out = public.rollout(N_SUBSTEPS, control=ctrl, control_spec=_CTRL, record=_RECORD)
        steps = [cases.mj_step_tick(m, data, ctrl[i]) for i, data in enumerate(datas)]
        for name, key in (
            ("time", _RECORD[0]),
            ("qpos", "qpos"),
            ("act", "act"),
            ("sensordata", "sensordata"),
        ):
            ours = getattr(record, name)
            theirs = out[key][..., 0] if name == "time" else out[key]
            assert np.array_equal(ours, theirs), _broken(
                f"tick {tick}: {name} differs from the public Batch.rollout's"
            )
            for i, step in enumerate(steps):
                assert np.array_equal(ours[i], getattr(step, name)), _broken(
                    f"tick {tick}, env {i}: {name} differs from mujoco.mj_step's"
                )
    assert np.array_equal(p.batch.state, public.state), _broken("the states differ")


def test_the_private_call_counts_failures_and_check_names_them():
    # as in test_sim_physics: an arena too small for the standing pilot's contacts
    spec = build_spec(pilot=PilotParams())
    spec.memory = 17000  # bytes
    m = spec.compile()
    qpos, qvel = np.tile(m.qpos0, (2, 1)), np.zeros((2, m.nv))
    qpos[1, cases.index(m).root_qpos[1]] += 0.2  # m, airborne: no contact
    p = _started(m, qpos, qvel)
    ctrl = cases.setpoints(m, qpos, 0)
    failed = p.batch._b.rollout(None, N_SUBSTEPS, ctrl, _CTRL, p._records)
    assert isinstance(failed, int) and failed == 1, _broken(
        f"Batch._b.rollout returned {failed!r} for one failed simulation of two"
    )
    assert p.batch.status.tolist()[0] != 0 and p.batch.status.tolist()[1] == 0, _broken(
        f"Batch.status is {p.batch.status.tolist()}"
    )
    with pytest.raises(mjbatch.SimulationError) as raised:
        p.batch._check(None, failed)
    assert np.asarray(raised.value.ids).tolist() == [0], _broken(
        f"SimulationError.ids is {raised.value.ids!r}"
    )
    assert p.batch.error(0), _broken("Batch.error(0) is empty after a failure")
