"""Stretch reflexes through the FMU (reflex.* parameters): in the model description from
the one table, validated, equal to the core's reflex step, tunable while running (on, off,
on again), serialized with the FMU state, checked; and a fingertip perturbation that
returns to the posture where the linearisation says the loop is stable and does not where
it says it is not."""
from __future__ import annotations

import ctypes
import math

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

import handsim
from handsim import limits

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
OFF = dict(gain_length=0.0, gain_velocity=0.0, gain_force=0.0)


def reflex_names():
    return [f"reflex.{p[0]}" for p in limits.REFLEX_PARAMETERS]


def test_reflex_parameters_are_in_the_model_description(hand_fmu):
    md = fmpy.read_model_description(str(hand_fmu))
    by_name = {v.name: v for v in md.modelVariables}
    for name, start, lo, hi, unit, _ in limits.REFLEX_PARAMETERS:
        v = by_name[f"reflex.{name}"]
        assert (v.causality, v.variability, v.type) == ("parameter", "tunable", "Real")
        assert float(v.start) == start and float(v.min) == lo and float(v.max) == hi
        assert v.unit == unit and v.description
    assert validate_fmu(str(hand_fmu)) == []


def test_an_fmu_with_reflex_set_validates_and_runs_in_fmpy(hand_fmu):
    """fmpy's simulate_fmu (which validates the model description first) with the reflex
    on, as a user sets it: start values."""
    res = fmpy.simulate_fmu(str(hand_fmu), validate=True, stop_time=0.3, output_interval=0.003,
                            start_values={"reflex.gain_length": 1.0, "reflex.gain_velocity": 0.1,
                                          "reflex.delay": 0.03},
                            output=["q.md2_flexion"])
    assert len(res) >= 100 and np.all(np.isfinite(res["q.md2_flexion"]))


def _core(m, **reflex):
    core = handsim.Model(m.spec, m.path)
    core.set_max_halvings(limits.FMU_HALVINGS)
    core.set_reflex(**reflex)
    return core


def test_the_fmus_reflex_is_the_cores_and_switches_live(slave_factory, hand_model):
    """The same reflex steps as the core (to 1e-12 rad), switched off and on again while
    running: off steps the plain model; on again starts the reflex states from that moment."""
    m = hand_model
    gains = dict(gain_length=1.0, gain_velocity=0.1, gain_force=0.3, delay=0.03, t_ref=0.4)
    h, n = 0.003, 60
    s = slave_factory()
    s.initialize(**{"solver.h": h, "start.equilibrium": False, **{f"reflex.{k}": v for k, v in gains.items()}})
    exc = [f"excitation.{name}" for name in m.muscle_names]
    qn = [f"q.{d}" for d in m.dof_names]
    core, plain = _core(m, **gains), _core(m, **OFF)
    X, Xd = core.reflex_state(core.rest_state()), np.zeros(core.nxr)
    xp, xpd = plain.rest_state(), np.zeros(m.nx)     # the same run without reflexes
    u_prev = np.zeros(m.nmus)
    rng = np.random.default_rng(5)
    t = 0.0
    for phase in ("on", "off", "on again"):
        if phase == "off":
            s.set(["reflex.gain_length", "reflex.gain_velocity", "reflex.gain_force"], [0.0, 0.0, 0.0])
            core.set_reflex(**OFF)
        elif phase == "on again":
            s.set(["reflex.gain_length"], [0.5])
            core.set_reflex(gain_length=0.5)
            X = core.reflex_state(X[:m.nx])                 # bumpless: from the state now
        for k in range(n):
            u = rng.uniform(0.0, 0.4, m.nmus) if k % 20 == 0 else u_prev
            s.set(exc, u)
            s.fmu.doStep(t, h)
            xp, xpd = plain.step(xp, xpd, u_prev, u, h)
            if core.reflex_active:
                X, Xd = core.reflex_step(X, Xd, u_prev, u, h)
            else:
                x, xd = core.step(X[:m.nx], Xd[:m.nx], u_prev, u, h)
                X, Xd = np.concatenate([x, X[m.nx:]]), np.concatenate([xd, Xd[m.nx:]])
            u_prev = u
            t += h
        got = np.array(s.get(qn))
        assert np.abs(got - X[:m.nq]).max() < 1e-12, phase
        # what the muscles receive: the core's sat(u + z) with the reflex on, the command off
        ueff = np.array(s.get([f"excitation_effective.{n}" for n in m.muscle_names]))
        want = core.reflex_excitation(X, u) if core.reflex_active else u
        assert np.abs(ueff - want).max() < 1e-12, phase
        assert (np.abs(ueff - u).max() > 1e-4) == core.reflex_active, phase
        assert np.array(s.get(reflex_names()))[:3].tolist() == [core.reflex[k] for k in limits.REFLEX_NAMES[:3]]
        if phase == "on":      # the reflex did something: without it the hand is elsewhere
            assert np.degrees(np.abs(xp[:m.nq] - X[:m.nq]).max()) > 0.5


def _vr_args(vrs, values):
    return (ctypes.c_uint * len(vrs))(*vrs), len(vrs), (ctypes.c_double * len(vrs))(*values)


def test_reflex_values_are_checked(slave_factory):
    s = slave_factory()
    s.initialize()
    c = s.fmu.component
    for name, bad in (("reflex.delay", 0.0), ("reflex.delay", 0.5), ("reflex.gain_length", -0.1),
                      ("reflex.gain_force", 20.0), ("reflex.t_ref", math.nan)):
        before = s.get([name])[0]
        assert s.call("fmi2SetReal", c, *_vr_args([s.vr[name]], [bad])) == ERROR
        assert name in s.last() and ("out of range" in s.last() or "not a finite" in s.last()), s.last()
        assert s.get([name])[0] == before
    # a call with one bad value changes none of them
    assert s.call("fmi2SetReal", c, *_vr_args([s.vr["reflex.gain_length"], s.vr["reflex.delay"]], [1.0, 9.0])) == ERROR
    assert s.get(["reflex.gain_length"])[0] == 0.0


def test_reflex_states_are_in_the_fmu_state(slave_factory, hand_model):
    """With the reflex on, a serialized FMU state restored in a fresh instance continues bit
    for bit (the lag states and references are in it; a state without them would not)."""
    m = hand_model
    h = 0.003
    exc = [f"excitation.{name}" for name in m.muscle_names]
    a = slave_factory()
    a.initialize(**{"solver.h": h, "reflex.gain_length": 2.0, "reflex.gain_velocity": 0.2})
    a.set(exc, np.full(m.nmus, 0.3))
    for k in range(30):
        a.fmu.doStep(k * h, h)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    for k in range(30, 60):
        a.fmu.doStep(k * h, h)
    want = a.get_outputs()
    b = slave_factory(name="restored")
    b.initialize(**{"solver.h": h})
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    assert b.get(["reflex.gain_length"])[0] == 2.0
    for k in range(30, 60):
        b.fmu.doStep(k * h, h)
    assert b.get_outputs() == want


def _pulse_run(slave, m, T=6.0, H=0.003, F=0.5):
    """Index-tip force pulse F (N, x) over 0.1-0.15 s; returns the max joint deviation (deg)
    from the start over time."""
    qn = [f"q.{d}" for d in m.dof_names]
    q0 = np.array(slave.get(qn))
    tip = [slave.vr["fingertip_force.index.x"]]
    dev = []
    for k in range(int(round(T / H))):
        t = k * H
        slave.fmu.setReal(tip, [F if 0.1 <= t < 0.15 - 1e-9 else 0.0])
        slave.fmu.doStep(t, H)
        dev.append(np.degrees(np.abs(np.array(slave.get(qn)) - q0).max()))
    return np.array(dev)


@pytest.mark.parametrize("setting, stable", [
    (dict(gain_length=0.003), True),
    (dict(gain_length=1.0, gain_velocity=0.1), False)])
def test_a_perturbation_returns_exactly_when_the_linearisation_says_so(slave_factory, hand_model, setting, stable):
    """Gravity off, the passive equilibrium (stable without reflexes): the core's exact
    linearisation of the loop with a 25 ms delay says whether it stays stable; the FMU,
    stepped by fmpy as a master does, returns within 1 deg after a 0.5 N 50 ms pulse on
    the index tip when it says so and does not when it says not."""
    m = hand_model
    core = _core(m, delay=0.025, t_ref=0.5, **setting)
    core.set_gravity(False)
    x = core.passive_start(core.q_pep)
    s = slave_factory()
    s.initialize(**{"gravity": False, **{f"q0.{d}": q for d, q in zip(m.dof_names, core.q_pep)},
                    **{f"reflex.{k}": v for k, v in setting.items()}})
    np.testing.assert_allclose(s.get([f"q.{d}" for d in m.dof_names]), x[:m.nq], atol=1e-9)
    fx, fxd, _ = core.reflex_jacobians(core.reflex_state(x), np.zeros(core.nxr), np.zeros(m.nmus))
    mre = np.linalg.eigvals(-np.linalg.solve(fxd, fx)).real.max()
    assert (mre < 0) == stable, mre
    dev = _pulse_run(s, m)
    assert dev.max() > 2.0                          # the pulse moved the hand
    if stable:
        assert dev[-int(2.0 / 0.003):].max() < 1.0      # back within 1 deg, and stays
    else:
        assert dev[-int(2.0 / 0.003):].max() > 1.0      # drifts or oscillates away
