"""Starting with activations a0 from the default start posture q0: the static equilibrium
with a0, reached if need be by raising the activations from the passive equilibrium (the
core's hs_start_equilibrium), in Python and in the FMI 2.0 and 3.0 FMUs through fmpy as
users call them; refused, naming the level reached, where even that finds none."""
from __future__ import annotations

import json

import fmpy
import numpy as np
import pytest

import handsim
from handsim.model import CoreError

from helpers import REPO, shared_fmu

RESIDUAL_BOUND = 1e-9     # N m: multibody rows of f at a static equilibrium
GOLDEN = json.loads((REPO / "tests" / "golden" / "equilibria-hand24.json").read_text())
NAMED = [(p, k) for p, e in GOLDEN["equilibria"].items() for k in e]


def named_u(posture, kind):
    return np.array(GOLDEN["equilibria"][posture][kind]["u"])


@pytest.fixture(scope="module")
def model():
    return handsim.load_model("hand24")


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def fmu(request, tmp_path_factory):
    return shared_fmu(tmp_path_factory, "hand24", fmi=request.param)


def fmu_start(fmu_path, m, a0):
    """The FMU's first output row (t = 0) with a0 as start activations, simulated by fmpy."""
    names = [f"q.{d}" for d in m.dof_names] + [f"qd.{d}" for d in m.dof_names] \
        + [f"activation.{mu}" for mu in m.muscle_names] + [f"force.{mu}" for mu in m.muscle_names]
    start = {f"a0.{mu}": float(v) for mu, v in zip(m.muscle_names, a0)}
    out = fmpy.simulate_fmu(str(fmu_path), stop_time=0.01, output_interval=0.01, start_values=start,
                            output=names)
    row = {n: float(out[n][0]) for n in names}
    q = np.array([row[f"q.{d}"] for d in m.dof_names])
    qd = np.array([row[f"qd.{d}"] for d in m.dof_names])
    act = np.array([row[f"activation.{mu}"] for mu in m.muscle_names])
    force = np.array([row[f"force.{mu}"] for mu in m.muscle_names])
    return q, qd, act, force


def assert_static_equilibrium(m, x, a):
    f = m.residual(x, np.zeros(m.nx), a)          # u = a: activation rows at rest
    assert np.abs(f[m.nq:2 * m.nq]).max() <= RESIDUAL_BOUND
    assert np.abs(f).max() <= RESIDUAL_BOUND
    q, qd, _, act = m.split(x)
    assert not qd.any() and np.array_equal(act, a)


# activations from which hs_static_equilibrium finds no equilibrium near q_pep on its own,
# while raising them from the passive equilibrium gets there
HOMOTOPY_A0 = {"ECRL": 0.34, "ECU": 0.314, "FCR": 0.184, "FCU": 0.059, "FDSL": 0.417, "FDSR": 0.413,
               "FDSI": 0.138, "FDPL": 0.228, "FDPR": 0.468, "FDPM": 0.184, "EDCL": 0.004, "EDCR": 0.03,
               "EDM": 0.033, "EIP": 0.361, "EPL": 0.102, "EPB": 0.451, "APL": 0.475}
REFUSAL = "no static equilibrium with activations a0 found from the start posture q0"


def homotopy_a0(m):
    return np.array([HOMOTOPY_A0.get(mu, 0.0) for mu in m.muscle_names])


def uniform_a0(m):
    return np.full(m.nmus, 0.02)


# ---- the core, through Python ------------------------------------------------------

def test_where_a_direct_solve_succeeds_the_start_is_its_equilibrium(model):
    a = uniform_a0(model)
    eq = model.start_equilibrium(None, a)
    assert eq.reached == 1.0
    assert np.array_equal(eq.x, model.static_equilibrium(None, a).x)
    assert_static_equilibrium(model, eq.x, a)
    # a = 0: the passive start itself
    assert np.array_equal(model.start_equilibrium().x, model.passive_start())


def test_activations_raised_from_the_passive_equilibrium(model):
    a = homotopy_a0(model)
    with pytest.raises(CoreError, match="hs_static_equilibrium"):
        model.static_equilibrium(None, a)
    eq = model.start_equilibrium(None, a)
    assert eq.reached == 1.0 and eq.iterations > 0
    assert_static_equilibrium(model, eq.x, a)
    lo, hi = model.q_range.T     # the active wrist rests a few degrees into its flexion limit's spring
    assert np.all(eq.q >= lo - 0.1) and np.all(eq.q <= hi + 0.1)


def test_no_passive_equilibrium_to_raise_from_is_reported(model):
    model.set_tip_force("index", [1e9, 0.0, 0.0])
    try:
        with pytest.raises(CoreError, match="hs_start_equilibrium") as err:
            model.start_equilibrium(None, uniform_a0(model))
        assert err.value.reached == -1.0
        assert "no passive equilibrium found from the posture guess to raise the activations from" \
            in str(err.value.__cause__)
    finally:
        model.set_tip_force("index", [0.0, 0.0, 0.0])


def test_named_equilibria_activations_start_from_q_pep(model):
    """Each named equilibrium's activations from q_pep: an equilibrium with them (not always
    the named posture: several equilibria hold the same activations)."""
    for posture, kind in NAMED:
        a = named_u(posture, kind)
        eq = model.start_equilibrium(None, a)
        assert eq.reached == 1.0, (posture, kind)
        assert_static_equilibrium(model, eq.x, a)


# ---- the FMUs, through fmpy ----------------------------------------------------------

def assert_fmu_start(m, fmu_path, a0):
    """The FMU starts where the core's start_equilibrium does, at rest, and what it outputs
    rebuilds a static equilibrium."""
    q, qd, act, force = fmu_start(fmu_path, m, a0)
    x = m.start_equilibrium(None, a0).x
    assert np.allclose(q, x[:m.nq], rtol=0, atol=1e-12)
    assert not qd.any() and np.array_equal(act, a0)
    rebuilt = m.state_from_outputs(q, qd, act, force)
    f = m.residual(rebuilt, np.zeros(m.nx), a0)
    assert np.abs(f[m.nq:2 * m.nq]).max() <= 1e-6     # the forces as output, rounded through s


def test_fmu_starts_with_a_small_uniform_a0(model, fmu):
    assert_fmu_start(model, fmu, uniform_a0(model))


def test_fmu_starts_where_the_activations_must_be_raised(model, fmu):
    assert_fmu_start(model, fmu, homotopy_a0(model))


def test_fmu_starts_with_each_named_equilibrium_activations(model, fmu):
    started = 0
    for posture, kind in NAMED:
        assert_fmu_start(model, fmu, named_u(posture, kind))
        started += 1
    assert started == len(NAMED) == 8


def test_fmu_refuses_with_the_reason(model, fmu, tmp_path):
    """No passive equilibrium to raise a0 from (a fingertip force nothing resists): the
    start is refused, naming why, in both versions."""
    unzipped = fmpy.extract(str(fmu), unzipdir=str(tmp_path / "u"))
    version = fmpy.read_model_description(unzipped).fmiVersion
    if version.startswith("2"):
        from helpers import Slave
        s = Slave(unzipped)
    else:
        from test_fmi3 import Slave3
        s = Slave3(unzipped)
    values = {f"a0.{mu}": 0.02 for mu in model.muscle_names}
    values["fingertip_force.index.x"] = 1e9
    with pytest.raises(Exception):
        s.initialize(**values)
    text = " ".join(msg for _, _, msg in s.messages)
    assert REFUSAL in text and "nor the passive equilibrium to raise them from" in text
    assert "start.equilibrium = false" in text
    s.free()
