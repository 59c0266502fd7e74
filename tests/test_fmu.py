"""The FMI 2.0 Co-Simulation FMU, used through fmpy exactly as a user would."""
from __future__ import annotations

import ctypes
import math
import re
import shutil
import subprocess
import sys
import threading
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Boolean, fmi2False, fmi2FMUstate, fmi2LastSuccessfulTime, fmi2Terminated
from fmpy.validation import validate_fmu
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import handsim
from handsim import limits
from handsim.core import codegen
from handsim.fmu import package as fmu_package
from handsim.fmu import fmi2_description, identity
from handsim.fmu import driver as fmu_driver
from handsim.core.build import CompileError
from handsim.excitation import PaperTest
from handsim.stiff_reference import reference_simulate
from handsim.simulate import rms_angle_error_deg, simulate
from handsim.paths import C_SOURCES

from helpers import (REPO, Slave, bad_field_values, make_callbacks, set_field, sharp_excitations,
                     state_layout, with_crc)

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3


# ---------------------------------------------------------------------------------
# the archive and its model description
# ---------------------------------------------------------------------------------

def test_fmu_validates(hand_fmu):
    assert validate_fmu(str(hand_fmu)) == []


def test_archive_layout(hand_fmu, hand_spec):
    spec, _ = hand_spec
    md = fmpy.read_model_description(str(hand_fmu))
    assert md.fmiVersion == "2.0"
    assert md.guid == codegen.model_guid(spec)
    assert md.modelExchange is None
    cs = md.coSimulation
    assert cs.modelIdentifier == "HandSim"
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    with zipfile.ZipFile(hand_fmu) as zf:
        names = set(zf.namelist())
    assert "modelDescription.xml" in names
    assert "binaries/linux64/HandSim.so" in names
    listed = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert set(listed) == {"fmi2_hand.c", "hs_multibody.c", "hs_muscle.c", "hs_residual.c", "hs_step.c",
                           "hs_ode.c", "hs_solve.c", "hs_params.c", "hs_batch.c", "hs_equilibrium.c",
                           "hs_reflex.c", "hs_srs.c", "hs_explicit.c", "hs_tables.c"}
    for f in listed + ["hs_core.h", "hs_model.h", "hs_internal.h", "hs_fmu_config.h", "hs_fmu_instance.h",
                       "hs_limits.h", "fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"]:
        assert f"sources/{f}" in names
    # the FMU documents itself: every variable, the frames, the solver, the citation
    with zipfile.ZipFile(hand_fmu) as zf:
        doc = zf.read("documentation/index.html").decode()
    assert all(f"<code>{v.name}</code>" in doc for v in md.modelVariables)
    assert "base (forearm) frame" in doc and "solver.h" in doc and "Blana" in doc and "fmi2Discard" in doc


def test_variables(hand_fmu, hand_spec):
    spec, _ = hand_spec
    md = fmpy.read_model_description(str(hand_fmu))
    by_name = {v.name: v for v in md.modelVariables}
    vrs = [v.valueReference for v in md.modelVariables]
    assert len(set(vrs)) == len(vrs)          # unique over all types
    dofs = [d["name"] for d in spec["dofs"]]
    muscles = [m["name"] for m in spec["muscles"]]
    q_start = codegen.start_posture(spec)
    for m in muscles:
        e = by_name[f"excitation.{m}"]
        assert (e.causality, e.variability, e.type) == ("input", "continuous", "Real")
        assert (float(e.min), float(e.max), float(e.start), e.unit) == (0.0, 1.0, 0.0, "1")
        assert (by_name[f"activation.{m}"].causality, by_name[f"activation.{m}"].unit) == ("output", "1")
        a0 = by_name[f"a0.{m}"]
        assert (float(a0.min), float(a0.max), a0.unit) == (0.0, 1.0, "1")
        f = by_name[f"force.{m}"]
        assert (f.causality, f.unit) == ("output", "N")
    for j, d in enumerate(dofs):
        q = by_name[f"q.{d}"]
        assert (q.causality, q.unit, q.displayUnit) == ("output", "rad", "deg")
        assert (by_name[f"qd.{d}"].causality, by_name[f"qd.{d}"].unit) == ("output", "rad/s")
        q0 = by_name[f"q0.{d}"]
        assert (q0.causality, q0.variability, q0.unit) == ("parameter", "fixed", "rad")
        assert float(q0.start) == q_start[j]
        lo, hi = spec["dofs"][j]["range"]
        assert [float(q0.min), float(q0.max)] == [lo - limits.Q0_MARGIN, hi + limits.Q0_MARGIN]
    tips = [v for v in md.modelVariables if v.name.startswith("fingertip_force.")]
    assert [v.name for v in tips] == [f"fingertip_force.{t}.{a}" for t in
                                      ("thumb", "index", "middle", "ring", "little") for a in "xyz"]
    assert all((v.causality, v.unit, float(v.start)) == ("input", "N", 0.0) for v in tips)
    h = by_name["solver.h"]
    assert (h.causality, h.variability, h.unit) == ("parameter", "fixed", "s")
    assert float(h.start) == codegen.solver_step(spec)
    assert (float(h.min), float(h.max)) == (limits.MIN_SOLVER_H, limits.MAX_SOLVER_H)
    for name in ("gravity", "start.equilibrium"):
        g = by_name[name]
        assert (g.type, g.causality, g.variability, g.start) == ("Boolean", "parameter", "fixed", "true")
    units = {u.name: u for u in md.unitDefinitions}
    assert set(units) == {"rad", "rad/s", "N", "s", "1", "m", "m/s"}
    assert (md.author, md.license, md.version) == (identity.AUTHOR, identity.LICENSE, identity.package_version())
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", md.generationDateAndTime)
    deg = {d.name: d for d in units["rad"].displayUnits}["deg"]
    assert deg.factor == pytest.approx(180 / math.pi, rel=1e-15)


def test_model_structure(hand_fmu, hand_spec):
    spec, _ = hand_spec
    md = fmpy.read_model_description(str(hand_fmu))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    # states only, no direct feedthrough, except each effective excitation on its own excitation
    for u in md.outputs:
        name = u.variable.name
        want = [f"excitation.{name.split('.', 1)[1]}"] if name.startswith("excitation_effective.") else []
        assert [d.name for d in u.dependencies] == want, name
    init = {u.variable.name: [d.name for d in u.dependencies] for u in md.initialUnknowns}
    assert set(init) == {v.name for v in outputs}
    dofs = [d["name"] for d in spec["dofs"]]
    # the start equilibrium couples every angle and force to every start value and F_max
    # (tests/test_fmu_dependencies.py checks each list against the FMU)
    start = (["gravity", "start.equilibrium"] + [f"q0.{d}" for d in dofs] + [f"a0.{m['name']}" for m in spec["muscles"]]
             + [f"fingertip_force.{t}.{a}" for t in ("thumb", "index", "middle", "ring", "little") for a in "xyz"]
             + ["strength"] + [f"strength.{m['name']}" for m in spec["muscles"]])
    for j, d in enumerate(dofs):
        assert init[f"q.{d}"] == start
        assert init[f"qd.{d}"] == []
    for mu in spec["muscles"]:
        assert init[f"force.{mu['name']}"] == start
        assert init[f"activation.{mu['name']}"] == [f"a0.{mu['name']}"]
        assert init[f"excitation_effective.{mu['name']}"] == [f"excitation.{mu['name']}"]
    for t in ("thumb", "index", "middle", "ring", "little"):
        assert init[f"fingertip.{t}.x"] == start and init[f"fingertip_orientation.{t}.w"] == start
        assert init[f"fingertip_velocity.{t}.x"] == []


def test_fmpy_info_lists_variables(hand_fmu, hand_spec, capsys):
    spec, _ = hand_spec
    fmpy.dump(str(hand_fmu))
    out = capsys.readouterr().out
    assert "Co-Simulation" in out
    assert f"excitation.{spec['muscles'][0]['name']}" in out
    assert "input" in out and "output" in out


def test_guid_follows_model_content(hand_spec):
    spec, _ = hand_spec
    changed = {**spec, "muscles": [dict(spec["muscles"][0], f_max=spec["muscles"][0]["f_max"] * 1.01)]
               + spec["muscles"][1:]}
    assert codegen.model_guid(changed) != codegen.model_guid(spec)
    assert codegen.model_guid(spec) == codegen.model_guid(dict(spec))
    assert f'guid="{codegen.model_guid(changed)}"' in fmi2_description.model_description(changed)


# ---------------------------------------------------------------------------------
# building: command line, defaults, failures
# ---------------------------------------------------------------------------------

def test_command_line_build(other_fmu_build, other_model_file):
    path, stdout = other_fmu_build
    assert f"wrote {path}" in stdout
    assert "4 muscles" in stdout and "HandSim" in stdout
    assert validate_fmu(str(path)) == []


def test_command_line_bad_model(tmp_path):
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--model", str(tmp_path / "none.json"),
                           "--output", str(tmp_path / "x.fmu")], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2
    assert "none.json does not exist" in proc.stderr
    assert not (tmp_path / "x.fmu").exists()


def test_default_output_names(hand_spec):
    spec, _ = hand_spec
    assert fmu_package.default_output({"name": "hand24", "muscles": [{}] * 24}).name == "HandSim.fmu"
    assert fmu_package.default_output({"name": "hand37", "muscles": [{}] * 37}).name == "HandSim37.fmu"
    assert fmu_package.default_output({"name": "hand24", "muscles": [{}] * 24}).parent.name == "build"


def test_failed_compile_writes_nothing(tmp_path, other_model_file):
    src = tmp_path / "src"
    shutil.copytree(C_SOURCES, src)
    glue = src / "fmi2_hand.c"
    glue.write_text(glue.read_text() + "\nthis is not C;\n")
    out = tmp_path / "HandSim.fmu"
    out.write_bytes(b"previous")
    with pytest.raises(CompileError, match="fmi2_hand.c"):
        fmu_package.build_fmu(other_model_file, out, source_dir=src)
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["HandSim.fmu", "src"]


# ---------------------------------------------------------------------------------
# trajectories
# ---------------------------------------------------------------------------------

@pytest.fixture(scope="session")
def paper_run(hand_fmu, hand_model):
    """The paper's test through fmpy.simulate_fmu at the FMU's default solver.h, one
    internal step per communication step."""
    h = codegen.solver_step(hand_model.spec)
    return h, fmu_driver.simulate_fmu_paper_test(hand_fmu, h=h)


def _states(result, model):
    q = fmu_driver.result_columns(result, "q", model.dof_names)
    qd = fmu_driver.result_columns(result, "qd", model.dof_names)
    a = fmu_driver.result_columns(result, "activation", model.muscle_names)
    f = fmu_driver.result_columns(result, "force", model.muscle_names)
    return q, qd, a, f


def test_paper_test_matches_core_stepper(paper_run, hand_model):
    h, res = paper_run
    m = hand_model
    grid = fmu_driver.paper_test_grid(h)
    m.set_max_halvings(6)   # what the FMU does with solver.subdivide = true (its default)
    try:
        t, xs = simulate(m, fmu_driver.Delayed(PaperTest(m.nmus), h), float(grid[-1]), h)
    finally:
        m.set_max_halvings(0)
    assert np.allclose(res["time"], t, rtol=0, atol=1e-12)
    q, qd, a, f = _states(res, m)
    nq, nm = m.nq, m.nmus
    assert np.max(np.abs(q - xs[:, :nq])) < 1e-11
    assert np.max(np.abs(qd - xs[:, nq:2 * nq])) < 1e-9 * max(1.0, np.max(np.abs(xs[:, nq:2 * nq])))
    assert np.max(np.abs(a - xs[:, 2 * nq + nm:])) < 1e-12
    forces = np.array([m.muscle_outputs(x)[1] for x in xs[::50]])
    assert np.allclose(f[::50], forces, rtol=1e-9, atol=1e-9)


@pytest.fixture(scope="session")
def paper_reference(hand_model, paper_run):
    h, _ = paper_run
    ref, _ = reference_simulate(hand_model, PaperTest(hand_model.nmus), fmu_driver.paper_test_grid(h), rtol=1e-8)
    return ref


def test_paper_test_close_to_stiff_reference(paper_run, paper_reference, hand_model):
    _, res = paper_run
    q = fmu_driver.result_columns(res, "q", hand_model.dof_names)
    assert rms_angle_error_deg(hand_model, q, paper_reference) < 1.0


def test_fmu_built_from_its_sources_is_identical(hand_fmu, tmp_path):
    from fmpy.build import build_platform_binary
    unzipped = Path(fmpy.extract(str(hand_fmu), unzipdir=str(tmp_path / "rebuilt")))
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "cmake")
    assert (unzipped / "binaries" / "linux64" / "HandSim.so").is_file()
    a = fmu_driver.simulate_fmu_paper_test(hand_fmu, t_end=1.2)
    b = fmu_driver.simulate_fmu_paper_test(unzipped, t_end=1.2)
    assert a.dtype == b.dtype
    for name in a.dtype.names:
        assert np.array_equal(a[name], b[name]), name


# ---------------------------------------------------------------------------------
# step semantics
# ---------------------------------------------------------------------------------

def _core_do_step(model, x, xdot, u_prev, u, H, h):
    r = H / h
    n = round(r) if abs(r - round(r)) <= 1e-9 and round(r) >= 1 else math.ceil(r)
    for k in range(n):
        x, xdot = model.step(x, xdot, u_prev if k == 0 else u, u, H / n)
    return x, xdot, n


def test_internal_steps_and_input_semantics(slave_factory, hand_model):
    m = hand_model
    s = slave_factory()
    s.fmu.setDebugLogging(True, ["logDebug"])
    h = 0.002
    s.initialize(**{"solver.h": h})
    exc = [f"excitation.{n}" for n in m.muscle_names]
    rng = np.random.default_rng(1)
    x, xdot = m.passive_start(), np.zeros(m.nx)
    u_prev = np.zeros(m.nmus)
    t = 0.0
    plan = [(0.001, 0.3), (0.005, 0.3), (3 * h * (1 + 1e-12), None), (2.5 * h, None), (0.02, 0.0), (h, None)]
    for H, level in plan:
        u = np.full(m.nmus, level) if level is not None else rng.random(m.nmus)
        s.set(exc, u)
        del s.messages[:]
        s.fmu.doStep(t, H)
        x, xdot, n = _core_do_step(m, x, xdot, u_prev, u, H, h)
        assert re.search(rf"{n} internal steps of", s.last()), s.last()
        t += H
        u_prev = u
        nq, nm = m.nq, m.nmus
        q = s.get([f"q.{d}" for d in m.dof_names])
        a = s.get([f"activation.{n}" for n in m.muscle_names])
        assert np.array_equal(q, x[:nq]) and np.array_equal(a, x[2 * nq + nm:])
        assert s.fmu.getRealStatus(fmi2LastSuccessfulTime) == t


def test_start_posture_and_gravity(slave_factory, hand_model):
    m = hand_model
    q0 = m.q_pep + 0.05 * np.cos(np.arange(m.nq))
    s = slave_factory()
    s.initialize(**{f"q0.{d}": v for d, v in zip(m.dof_names, q0)})
    x = m.passive_start(q0)
    assert np.array_equal(s.get([f"q.{d}" for d in m.dof_names]), x[:m.nq])
    assert np.array_equal(s.get([f"force.{n}" for n in m.muscle_names]), m.muscle_outputs(x)[1])
    assert s.get([f"qd.{d}" for d in m.dof_names]) == [0.0] * m.nq
    g = slave_factory()
    g.initialize(gravity=False)
    assert g.fmu.getBoolean([g.vr["gravity"]]) == [0]
    ref = slave_factory()
    ref.initialize()
    for slave in (g, ref):
        slave.fmu.doStep(0.0, 0.1)
    assert ref.get_outputs() != g.get_outputs()


def _run(slave, inputs, H, t0=0.0):
    """Step slave with a list of {name: value} input dicts, one per doStep of H; returns
    all outputs after each step."""
    out = []
    t = t0
    for values in inputs:
        if values:
            slave.set(list(values), list(values.values()))
        slave.fmu.doStep(t, H)
        t += H
        out.append(slave.get_outputs())
    return out


H_SAFE = 0.002   # s: solver.h for random inputs (larger steps can diverge on abrupt excitation changes)


def _inputs(model, seed, n):
    """Random excitations (0..0.6) and an index fingertip force, one dict per doStep."""
    rng = np.random.default_rng(seed)
    steps = []
    for k in range(n):
        values = {f"excitation.{mu}": float(v) for mu, v in zip(model.muscle_names, 0.6 * rng.random(model.nmus))}
        values["fingertip_force.index.z"] = float(rng.normal(0, 0.5))
        steps.append(values)
    return steps


def test_two_instances_interleaved(slave_factory, hand_model):
    ins_a, ins_b = _inputs(hand_model, 1, 12), _inputs(hand_model, 2, 12)
    alone_a, alone_b = slave_factory(name="a"), slave_factory(name="b")
    alone_a.initialize(**{"solver.h": H_SAFE})
    alone_b.initialize(**{"solver.h": 0.001})
    ref_a, ref_b = _run(alone_a, ins_a, 0.01), _run(alone_b, ins_b, 0.01)
    a, b = slave_factory(name="a2"), slave_factory(name="b2")
    a.initialize(**{"solver.h": H_SAFE})
    b.initialize(**{"solver.h": 0.001})
    out_a, out_b = [], []
    for k in range(12):
        out_a += _run(a, ins_a[k:k + 1], 0.01, t0=0.01 * k)
        out_b += _run(b, ins_b[k:k + 1], 0.01, t0=0.01 * k)
    assert out_a == ref_a and out_b == ref_b
    assert ref_a != ref_b


def test_instances_in_threads(slave_factory, hand_model):
    inputs = [_inputs(hand_model, seed, 6) for seed in range(3)]
    alone = []
    for ins in inputs:
        s = slave_factory()
        s.initialize(**{"solver.h": H_SAFE})
        alone.append(_run(s, ins, 0.1))
    slaves = [slave_factory(name=f"thread{k}") for k in range(3)]
    for s in slaves:
        s.initialize(**{"solver.h": H_SAFE})
    results = [None] * 3

    def work(k):
        results[k] = _run(slaves[k], inputs[k], 0.1)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert results == alone


# ---------------------------------------------------------------------------------
# FMU states
# ---------------------------------------------------------------------------------

def test_save_restore_reproduces_bit_for_bit(slave_factory, hand_model):
    ins = _inputs(hand_model, 5, 16)
    s = slave_factory()
    s.initialize(**{"solver.h": H_SAFE})
    _run(s, ins[:6], 0.01)
    state = s.fmu.getFMUstate()
    first = _run(s, ins[6:], 0.01, t0=0.06)
    s.fmu.setFMUstate(state)
    assert s.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.06, abs=1e-15)
    second = _run(s, ins[6:], 0.01, t0=0.06)
    assert first == second
    # a state belongs to its instance: another instance of the FMU refuses the handle, and
    # takes the state serialized
    other = slave_factory(name="other")
    assert other.call("fmi2SetFMUstate", other.fmu.component, state) == ERROR
    assert "not a live FMU state of this instance" in other.last()
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(s.fmu.serializeFMUstate(state)))
    assert _run(other, ins[6:], 0.01, t0=0.06) == first
    s.fmu.freeFMUstate(state)


def test_state_handles_not_of_the_instance_refused(slave_factory):
    """An FMU state handle is checked against the instance's live states, never read: a
    pointer to random bytes, a freed state and another instance's state are refused with
    fmi2Error and a message by every function that takes one, the memory behind them
    untouched, and the instance carries on."""
    other, s = slave_factory(name="other"), slave_factory()   # the last made gets fmpy's log
    s.initialize()
    other.initialize()
    c = s.fmu.component
    theirs = other.fmu.getFMUstate()
    mine = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(mine)
    freed = s.fmu.getFMUstate()
    freed_at = freed.value
    s.fmu.freeFMUstate(freed)
    assert freed.value is None
    noise = bytes(np.random.default_rng(7).integers(0, 256, 2 * len(blob), dtype=np.uint8))
    junk = ctypes.create_string_buffer(noise, len(noise))
    size, out = ctypes.c_size_t(), ctypes.create_string_buffer(len(blob))
    for name, at in (("random bytes", ctypes.addressof(junk)), ("freed", freed_at), ("other's", theirs.value),
                     ("odd address", ctypes.addressof(junk) + 3)):
        calls = [("fmi2SetFMUstate", fmi2FMUstate(at)),
                 ("fmi2SerializedFMUstateSize", fmi2FMUstate(at), ctypes.byref(size)),
                 ("fmi2SerializeFMUstate", fmi2FMUstate(at), out, len(blob))]
        for fn, *args in calls:
            assert s.call(fn, c, *args) == ERROR, (name, fn)
            assert f"{fn}: FMUstate = " in s.last() and "is not a live FMU state of this instance" in s.last()
        for fn, *args in (("fmi2FreeFMUstate",), ("fmi2GetFMUstate",), ("fmi2DeSerializeFMUstate", blob, len(blob))):
            handle = fmi2FMUstate(at)
            assert s.call(fn, c, *args, ctypes.byref(handle)) == ERROR, (name, fn)
            assert f"{fn}: *FMUstate = " in s.last() and "not a live FMU state" in s.last()
            assert handle.value == at
    assert junk.raw == noise
    s.fmu.setFMUstate(mine)
    s.fmu.doStep(0.0, 0.01)
    s.fmu.freeFMUstate(mine)
    other.fmu.freeFMUstate(theirs)


def test_serialized_state_restores_in_fresh_instance(slave_factory, hand_model):
    ins = _inputs(hand_model, 6, 10)
    s = slave_factory()
    s.initialize(**{"solver.h": 0.0015})
    _run(s, ins[:4], 0.02)
    state = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(state)
    s.fmu.freeFMUstate(state)
    expected = _run(s, ins[4:], 0.02, t0=0.08)
    fresh = slave_factory(name="fresh")
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    fresh.fmu.freeFMUstate(restored)
    assert fresh.get(["solver.h"]) == [0.0015]
    assert _run(fresh, ins[4:], 0.02, t0=0.08) == expected
    # parameters stay fixed after the restored initialization
    assert fresh.call("fmi2SetReal", fresh.fmu.component, *_vr_args([fresh.vr["solver.h"]], [0.001])) == ERROR


def test_serialized_state_refused_by_other_model(slave_factory, other_fmu, tmp_path):
    s = slave_factory()
    s.initialize()
    s.fmu.doStep(0.0, 0.01)
    state = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(state)
    s.fmu.freeFMUstate(state)
    other = Slave(Path(fmpy.extract(str(other_fmu), unzipdir=str(tmp_path / "other"))), name="other")
    try:
        with pytest.raises(FMICallException) as exc:
            other.fmu.deSerializeFMUstate(blob)
        assert exc.value.status == ERROR
        assert "GUID" in other.last() and s.md.guid in other.last() and other.md.guid in other.last()
        assert "fmi2DeSerializeFMUstate" in other.last()
    finally:
        other.free()


def test_corrupt_serialized_state_refused(slave_factory):
    s = slave_factory()
    s.initialize()
    state = s.fmu.getFMUstate()
    blob = bytearray(s.fmu.serializeFMUstate(state))
    s.fmu.freeFMUstate(state)
    cases = {
        "magic": (lambda b: b.__setitem__(0, ord("X")), "magic"),
        "version": (lambda b: b.__setitem__(8, 7 ^ 0x10), "format version 23"),
        "truncated": (lambda b: b.__delitem__(slice(-8, None)), "bytes"),
        "nonfinite": (lambda b: b.__setitem__(slice(-12, -4), np.array([np.nan]).tobytes()), "checksum"),
    }
    for name, (corrupt, text) in cases.items():
        b = bytearray(blob)
        corrupt(b)
        with pytest.raises(FMICallException):
            s.fmu.deSerializeFMUstate(bytes(b))
        assert text in s.last(), (name, s.last())
    assert s.call("fmi2DeSerializeFMUstate", s.fmu.component, b"\0" * 3, 3, ctypes.byref(fmi2FMUstate())) == ERROR


# what a refusal of a changed byte names: the checksum, or a header field read before it
CHANGED_BYTE_REFUSAL = re.compile(r"DeSerializeFMUstate: (corrupt state: the CRC-32 checksum|the bytes do not start "
                                  r"with the magic|format version|header size|size = \d+ bytes \(header says)", re.I)


def test_every_changed_byte_of_a_serialized_state_is_refused(slave_factory, hand_model):
    """Each byte of a serialized state changed (xor 0x40, then xor 0xff) is refused with
    fmi2Error and a message naming the checksum or the header field; the intact state
    restores bit for bit (serialized again it is the same bytes, and it steps the same)."""
    s = slave_factory()
    s.initialize()
    s.set([f"excitation.{m}" for m in hand_model.muscle_names], np.linspace(0.1, 0.7, hand_model.nmus))
    s.fmu.doStep(0.0, 0.02)
    state = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(state)
    s.fmu.freeFMUstate(state)
    counts = {}
    for pattern in (0x40, 0xFF):
        for i in range(len(blob)):
            b = bytearray(blob)
            b[i] ^= pattern
            with pytest.raises(FMICallException) as exc:
                s.fmu.deSerializeFMUstate(bytes(b))
            assert exc.value.status == ERROR
            match = CHANGED_BYTE_REFUSAL.search(s.last())
            assert match, (pattern, i, s.last())
            counts[match.group(1).split()[0]] = counts.get(match.group(1).split()[0], 0) + 1
    assert counts["corrupt"] > 0.95 * 2 * len(blob), counts
    restored = s.fmu.deSerializeFMUstate(blob)
    assert s.fmu.serializeFMUstate(restored) == blob
    s.fmu.doStep(0.02, 0.02)
    expected = s.get_outputs()
    s.fmu.setFMUstate(restored)
    assert s.fmu.serializeFMUstate(s.fmu.getFMUstate()) == blob
    s.fmu.doStep(0.02, 0.02)
    assert s.get_outputs() == expected


def test_serialized_state_fields_out_of_range_refused(slave_factory, hand_model):
    """With the checksum recomputed, a field outside its range is refused, the message naming
    the field, the element, the value and the range (q[0] = 9.57e307 rad among them)."""
    s = slave_factory()
    s.initialize()
    s.fmu.doStep(0.0, 0.01)
    state = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(state)
    s.fmu.freeFMUstate(state)
    layout = state_layout(len(blob), hand_model.nq, hand_model.nmus)
    s.fmu.freeFMUstate(s.fmu.deSerializeFMUstate(with_crc(blob)))      # the recomputed checksum is the FMU's
    for name, k, value in bad_field_values(hand_model):
        with pytest.raises(FMICallException):
            s.fmu.deSerializeFMUstate(set_field(blob, layout, name, k, value))
        index = f"[{k}]" if layout[name][2] > 1 else ""
        assert f"corrupt state: the field {name}{index} = " in s.last() and "is outside [" in s.last(), \
            (name, k, value, s.last())


def test_reset_restores_defaults(slave_factory, hand_model):
    m = hand_model
    fresh = slave_factory()
    fresh.initialize(**{"solver.h": H_SAFE})
    expected = _run(fresh, _inputs(m, 9, 3), 0.01)
    s = slave_factory()
    s.initialize(**{"solver.h": 0.0015, f"q0.{m.dof_names[0]}": 0.3, "gravity": False})
    _run(s, _inputs(m, 8, 3), 0.01)
    s.fmu.reset()
    s.fmu.enterInitializationMode()            # values can be read from initialization mode on
    md_start = {v.name: v.start for v in s.md.modelVariables if v.start is not None}
    booleans = ("gravity", "solver.subdivide", "start.equilibrium", "muscle.srs")
    real_names = [n for n in md_start if n not in booleans]
    assert s.get(real_names) == [float(md_start[n]) for n in real_names]
    assert s.fmu.getBoolean([s.vr[n] for n in booleans]) == [1, 1, 1, 0]
    s.fmu.reset()
    s.initialize(**{"solver.h": H_SAFE})
    assert _run(s, _inputs(m, 9, 3), 0.01) == expected


# ---------------------------------------------------------------------------------
# bad input: a clear error, nothing lost
# ---------------------------------------------------------------------------------

def _vr_args(vrs, values, ctype=ctypes.c_double):
    return (ctypes.c_uint * len(vrs))(*vrs), len(vrs), (ctype * len(vrs))(*values)


def test_nonfinite_values_refused(slave_factory, hand_model):
    s = slave_factory()
    s.fmu.enterInitializationMode()
    c = s.fmu.component
    mus = hand_model.muscle_names[2]
    dof = hand_model.dof_names[1]
    for name, old in ((f"excitation.{mus}", 0.0), ("solver.h", None), (f"q0.{dof}", None),
                      ("fingertip_force.index.y", 0.0)):
        old = s.get([name])[0]
        for bad in (math.nan, math.inf, -math.inf):
            assert s.call("fmi2SetReal", c, *_vr_args([s.vr[name]], [bad])) == ERROR
            msg = s.last()
            assert "fmi2SetReal" in msg and name in msg and str(bad).lower() in msg.lower(), msg
            assert s.get([name]) == [old]
    # a call with one bad value changes nothing at all
    good = s.vr[f"excitation.{hand_model.muscle_names[0]}"]
    assert s.call("fmi2SetReal", c, *_vr_args([good, s.vr[f"excitation.{mus}"]], [0.5, math.nan])) == ERROR
    assert s.get([f"excitation.{hand_model.muscle_names[0]}"]) == [0.0]


def test_excitation_clamped_with_warning(slave_factory, hand_model):
    """Clamped with a warning, said once per value: setting the same value again on every
    step logs nothing more, a new out-of-range value warns again."""
    s = slave_factory()
    s.initialize()
    c = s.fmu.component
    mus = hand_model.muscle_names[-1]
    vr = s.vr[f"excitation.{mus}"]
    for value, clamped in ((1.5, 1.0), (-0.25, 0.0), (1.5, 1.0)):
        assert s.call("fmi2SetReal", c, *_vr_args([vr], [value])) == WARNING
        status, category, msg = s.messages[-1]
        assert status == WARNING and category == "logStatusWarning"
        assert "fmi2SetReal" in msg and f"excitation.{mus}" in msg and f"{value:g}" in msg, msg
        assert s.get([f"excitation.{mus}"]) == [clamped]
        n = len(s.messages)
        for k in range(100):
            assert s.call("fmi2SetReal", c, *_vr_args([vr], [value])) == OK
            s.fmu.doStep(s.fmu.getRealStatus(fmi2LastSuccessfulTime), 0.01)
        assert len(s.messages) == n
        assert s.get([f"excitation.{mus}"]) == [clamped]
    assert s.call("fmi2SetReal", c, *_vr_args([vr], [0.5])) == OK      # in range: forgets the warned value
    assert s.call("fmi2SetReal", c, *_vr_args([vr], [1.5])) == WARNING


def test_wrong_reference_or_type_refused(slave_factory, hand_model):
    s = slave_factory()
    s.initialize()
    c = s.fmu.component
    q = s.vr[f"q.{hand_model.dof_names[0]}"]
    exc = s.vr[f"excitation.{hand_model.muscle_names[0]}"]
    n = len(s.md.modelVariables)
    cases = [
        ("fmi2SetReal", _vr_args([n + 7], [0.0]), [f"value reference {n + 7}", "unknown"]),
        ("fmi2GetReal", _vr_args([10**6], [0.0]), ["fmi2GetReal", "1000000", "unknown"]),
        ("fmi2SetInteger", _vr_args([exc], [1], ctypes.c_int), ["fmi2SetInteger", f"excitation.{hand_model.muscle_names[0]}", "Real"]),
        ("fmi2GetBoolean", _vr_args([q], [0], ctypes.c_int), ["fmi2GetBoolean", f"q.{hand_model.dof_names[0]}", "Real"]),
        ("fmi2SetReal", _vr_args([q], [0.1]), ["fmi2SetReal", f"q.{hand_model.dof_names[0]}", "output", "0.1"]),
        ("fmi2GetReal", _vr_args([s.vr["gravity"]], [0.0]), ["fmi2GetReal", "gravity", "Boolean"]),
        ("fmi2GetInteger", _vr_args([0], [0], ctypes.c_int), ["fmi2GetInteger", "solver.h"]),
        ("fmi2GetString", _vr_args([1], [None], ctypes.c_char_p), ["fmi2GetString", "gravity"]),
    ]
    for fn, args, words in cases:
        assert s.call(fn, c, *args) == ERROR, fn
        for w in words:
            assert w in s.last(), (fn, w, s.last())


def test_parameters_fixed_after_initialization(slave_factory, hand_model):
    s = slave_factory()
    s.initialize()
    c = s.fmu.component
    dof = hand_model.dof_names[3]
    for name, value in (("solver.h", 0.002), (f"q0.{dof}", 0.2)):
        before = s.get([name])
        assert s.call("fmi2SetReal", c, *_vr_args([s.vr[name]], [value])) == ERROR
        assert name in s.last() and "fixed parameter" in s.last() and f"{value:g}" in s.last()
        assert s.get([name]) == before
    assert s.call("fmi2SetBoolean", c, *_vr_args([s.vr["gravity"]], [0], ctypes.c_int)) == ERROR
    assert "gravity" in s.last() and "fixed parameter" in s.last()
    assert s.fmu.getBoolean([s.vr["gravity"]]) == [1]
    # inputs stay settable
    assert s.call("fmi2SetReal", c, *_vr_args([s.vr[f"excitation.{hand_model.muscle_names[0]}"]], [0.4])) == OK


def test_solver_step_range(slave_factory):
    s = slave_factory()
    s.fmu.enterInitializationMode()
    c = s.fmu.component
    default = s.get(["solver.h"])
    for bad in (0.0, -0.001, 1e-12, 9.9e-6, 0.0501, 1e300):
        assert s.call("fmi2SetReal", c, *_vr_args([s.vr["solver.h"]], [bad])) == ERROR
        assert "solver.h" in s.last() and f"{bad:g}" in s.last(), s.last()
        assert s.get(["solver.h"]) == default
    assert s.call("fmi2SetReal", c, *_vr_args([s.vr["solver.h"]], [0.05])) == OK
    assert s.call("fmi2SetReal", c, *_vr_args([s.vr["solver.h"]], [1e-5])) == OK


def test_do_step_refusals(slave_factory):
    s = slave_factory()
    c = s.fmu.component
    assert s.call("fmi2DoStep", c, 0.0, 0.01, 1) == ERROR
    assert "fmi2DoStep" in s.last() and "instantiated" in s.last()
    s.initialize()
    for H in (0.0, -0.01, math.nan, math.inf):
        assert s.call("fmi2DoStep", c, 0.0, H, 1) == ERROR
        assert "communicationStepSize" in s.last() and f"= {H:g} " in s.last(), s.last()
    state = s.fmu.getFMUstate()
    assert s.call("fmi2DoStep", c, 0.0, 1e300, 1) == DISCARD     # too long: discarded, the state unchanged
    assert "internal steps" in s.last() and "discarded" in s.last()
    s.fmu.setFMUstate(state)
    s.fmu.freeFMUstate(state)
    assert s.call("fmi2DoStep", c, 0.0, 0.01, 1) == OK
    for t in (0.0, 0.0100001, math.nan):
        assert s.call("fmi2DoStep", c, t, 0.01, 1) == ERROR
        assert "currentCommunicationPoint" in s.last() and "0.01" in s.last(), s.last()
    assert s.call("fmi2DoStep", c, 0.01 * (1 + 1e-12), 0.01, 1) == OK     # rounding is fine
    s.fmu.terminate()
    assert s.call("fmi2DoStep", c, 0.02, 0.01, 1) == ERROR
    assert "terminated" in s.last()
    assert s.call("fmi2SetReal", c, *_vr_args([s.vr["fingertip_force.thumb.x"]], [1.0])) == ERROR
    assert "terminated" in s.last()


def test_diverged_step_is_discarded_into_step_failed(slave_factory, hand_model):
    """A diverged doStep returns fmi2Discard (the step is rejected, not the instance): the
    state is back at the last good communication point, StepFailed allows reading values,
    fmi2LastSuccessfulTime, fmi2Terminated = false, rolling back, terminating and resetting,
    and refuses another doStep and new inputs."""
    s = slave_factory()
    s.initialize()
    c = s.fmu.component
    s.fmu.doStep(0.0, 0.01)
    before = s.get_outputs()
    state = s.fmu.getFMUstate()
    s.set(["fingertip_force.index.x", "fingertip_force.index.z"], [1e7, -1e7])
    assert s.call("fmi2DoStep", c, 0.01, 0.05, 1) == DISCARD
    status, category, msg = s.messages[-1]
    assert (status, category) == (DISCARD, "logStatusDiscard")
    assert "fmi2DoStep" in msg and "diverged" in msg and "back at t = 0.01" in msg, msg
    assert "solver.h" not in msg                   # a master cannot change it mid-run
    assert s.get_outputs() == before
    assert s.fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.01
    terminated = fmi2Boolean()
    assert s.call("fmi2GetBooleanStatus", c, fmi2Terminated, ctypes.byref(terminated)) == OK
    assert terminated.value == fmi2False
    assert s.call("fmi2DoStep", c, 0.01, 0.01, 1) == ERROR
    assert "step failed" in s.last() and "fmi2DoStep" in s.last()
    assert s.call("fmi2SetReal", c, *_vr_args([s.vr["fingertip_force.index.x"]], [0.0])) == ERROR
    # roll back: StepComplete at t = 0.01 again, and a retry with a sane input is as if it never failed
    s.fmu.setFMUstate(state)
    s.fmu.freeFMUstate(state)
    s.set(["fingertip_force.index.x", "fingertip_force.index.z"], [0.0, 0.0])
    s.fmu.doStep(0.01, 0.05)
    clean = slave_factory()
    clean.initialize()
    clean.fmu.doStep(0.0, 0.01)
    clean.fmu.doStep(0.01, 0.05)
    assert s.get_outputs() == clean.get_outputs()
    # from StepFailed, terminate and reset are allowed too
    s.set(["fingertip_force.index.x"], [1e7])
    assert s.call("fmi2DoStep", c, 0.06, 0.05, 1) == DISCARD
    assert s.call("fmi2Terminate", c) == OK
    assert s.call("fmi2Reset", c) == OK


H0 = 0.02       # s: the master's first step, also the FMU's solver.h, so a step is one plain step


def test_master_rolls_back_and_retries_with_smaller_steps(slave_factory, hand_model):
    """A co-simulation master with rollback: it saves the FMU state before each doStep and,
    on fmi2Discard, restores it and retries with a quarter of the step. With the paper's
    plain method (solver.subdivide = false) and solver.h = 20 ms a sudden full excitation
    diverges at 20 ms communication steps (at the default 9 ms it does not, on this hand); the master gets through, and replaying its accepted steps on a fresh
    instance gives exactly its result (the rollback lost nothing and left nothing behind)."""
    def run(s, plan=None, t_end=0.3):
        s.initialize(**{"solver.subdivide": False, "solver.h": H0})
        exc = [s.vr[f"excitation.{n}"] for n in hand_model.muscle_names]
        t, H, accepted, discards = 0.0, H0, [], 0
        steps = iter(plan) if plan is not None else None
        while t < t_end - 1e-12:
            s.fmu.setReal(exc, [1.0 if t >= 0.05 else 0.0] * len(exc))
            if steps is not None:
                H = next(steps)
                assert s.call("fmi2DoStep", s.fmu.component, t, H, 1) == OK
            else:
                state = s.fmu.getFMUstate()
                status = s.call("fmi2DoStep", s.fmu.component, t, H, 1)
                if status == DISCARD:
                    discards += 1
                    s.fmu.setFMUstate(state)
                    s.fmu.freeFMUstate(state)
                    H /= 4
                    assert H > 1e-5, "the master could not get past the divergence"
                    continue
                assert status == OK
                s.fmu.freeFMUstate(state)
            accepted.append(H)
            t = round(t + H, 12)
        return s.get_outputs(), accepted, discards

    out, accepted, discards = run(slave_factory())
    assert discards >= 1 and min(accepted) < H0
    replay, _, _ = run(slave_factory(), plan=accepted)
    assert replay == out


def test_instantiate_refusals(hand_unzipped):
    from fmpy.fmi2 import FMU2Slave
    md = fmpy.read_model_description(str(hand_unzipped))
    messages = []
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(hand_unzipped), modelIdentifier="HandSim")
    cb = make_callbacks(lambda env, name, status, cat, msg: messages.append(msg.decode()))
    try:
        assert fmu.fmi2Instantiate(b"x", 1, b"{wrong}", b"", ctypes.byref(cb), 0, 0) is None
        assert "fmi2Instantiate" in messages[-1]
        assert "fmuGUID = {wrong}" in messages[-1] and md.guid in messages[-1]
        assert fmu.fmi2Instantiate(b"x", 0, md.guid.encode(), b"", ctypes.byref(cb), 0, 0) is None
        assert "fmuType = 0" in messages[-1]
        assert fmu.fmi2Instantiate(b"", 1, md.guid.encode(), b"", ctypes.byref(cb), 0, 0) is None
        assert "instanceName" in messages[-1]
    finally:
        fmu.freeLibrary()


# ---------------------------------------------------------------------------------
# logging
# ---------------------------------------------------------------------------------

def test_logging_categories(slave_factory):
    s = slave_factory(logging_on=True)
    s.initialize()
    assert any(cat == "logEvents" for _, cat, _ in s.messages)
    s.fmu.doStep(0.0, 0.01)
    assert not any(cat == "logDebug" for _, cat, _ in s.messages)       # debug off by default
    s.fmu.setDebugLogging(True, ["logDebug"])
    s.fmu.doStep(0.01, 0.01)
    assert s.messages[-1][1] == "logDebug" and "internal steps" in s.last()
    s.fmu.setDebugLogging(False, ["logDebug"])
    n = len(s.messages)
    s.fmu.doStep(0.02, 0.01)
    assert len(s.messages) == n
    assert s.call("fmi2SetDebugLogging", s.fmu.component, 1, 1, (ctypes.c_char_p * 1)(b"logNonsense")) == ERROR
    assert "logNonsense" in s.last() and "fmi2SetDebugLogging" in s.last()
    s.fmu.setDebugLogging(True, [])                                    # all categories on
    s.fmu.doStep(0.03, 0.01)
    assert s.messages[-1][1] == "logDebug"

    quiet = slave_factory(logging_on=False)
    quiet.initialize()
    exc = quiet.vr[[n for n in quiet.vr if n.startswith("excitation.")][0]]
    assert quiet.call("fmi2SetReal", quiet.fmu.component, *_vr_args([exc], [2.0])) == WARNING
    assert quiet.messages == []                                         # loggingOn=false: silent
    assert quiet.call("fmi2DoStep", quiet.fmu.component, 5.0, 0.01, 1) == ERROR
    assert [st for st, _, _ in quiet.messages] == [ERROR]              # errors are always explained


# ---------------------------------------------------------------------------------
# fuzz: random call sequences never crash, every call returns a status
# ---------------------------------------------------------------------------------

H_VALUES = [math.nan, math.inf, -1.0, 0.0, 1e-300, 1e-3, 0.0037, 0.01, 0.05, 1e300]
SOLVER_H_VALUES = [math.nan, -1.0, 0.0, 1e-4, 1e-3, 0.003, 0.05, 0.0500001, 1e300]
REALS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                  st.sampled_from([0.0, 0.2, 1.0, 1.5, -0.5, 1e7, -1e300]))
VRS = st.one_of(st.integers(0, 220), st.sampled_from([2**32 - 1, 10**6]))
CATEGORIES = ["logEvents", "logStatusWarning", "logStatusError", "logDebug", "logAll", "bogus"]

OPS = st.one_of(
    st.tuples(st.just("setReal"), st.lists(st.tuples(VRS, REALS), max_size=4)),
    st.tuples(st.just("getReal"), st.lists(VRS, max_size=4)),
    st.tuples(st.just("setBoolean"), st.lists(st.tuples(VRS, st.integers(-2, 2)), max_size=3)),
    st.tuples(st.just("getBoolean"), st.lists(VRS, max_size=3)),
    st.tuples(st.just("setInteger"), st.lists(st.tuples(VRS, st.integers(-5, 5)), max_size=2)),
    st.tuples(st.just("getString"), st.lists(VRS, max_size=2)),
    st.tuples(st.just("setupExperiment"), REALS),
    st.tuples(st.sampled_from(["enter", "exit", "terminate", "reset", "null", "nullComponent"])),
    st.tuples(st.just("doStep"), st.booleans(), REALS, st.sampled_from(H_VALUES)),
    st.tuples(st.just("doStep"), st.just(True), st.just(0.0), st.sampled_from([1e-3, 0.01, 0.05])),
    st.tuples(st.sampled_from(["getState", "setState", "freeState"]), st.integers(0, 4)),
    st.tuples(st.just("serialize"), st.integers(0, 4), st.integers(-1, 400), st.integers(0, 255)),
    st.tuples(st.just("debugLogging"), st.booleans(), st.lists(st.sampled_from(CATEGORIES), max_size=3)),
)


@pytest.fixture(scope="module")
def fuzz_fmu(hand_unzipped):
    s = Slave(hand_unzipped, name="fuzz")
    yield s
    s.free()


@pytest.mark.filterwarnings("error::pytest.PytestUnraisableExceptionWarning")   # e.g. a message not UTF-8
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                 HealthCheck.too_slow])
@given(initialized=st.booleans(), ops=st.lists(OPS, max_size=30))
def test_fuzz_call_sequences(fuzz_fmu, initialized, ops):
    s = fuzz_fmu
    fmu = s.fmu
    h_vr = s.vr["solver.h"]
    c = fmu.fmi2Instantiate(b"fuzz", 1, s.md.guid.encode(), b"", ctypes.byref(s.callbacks), 0, 1)
    assert c
    states = []
    if initialized:
        for fn in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode"):
            assert getattr(fmu, fn)(c) == OK

    def check(fn, *args, logs=True):
        n = len(s.messages)
        try:
            status = getattr(fmu, fn)(*args)
        except FMICallException as exc:
            status = exc.status
        assert status in (OK, WARNING, DISCARD, ERROR), (fn, status)
        if status == DISCARD:
            assert fn == "fmi2DoStep" and s.messages[-1][0] == DISCARD, fn
        if status == ERROR and logs:
            assert len(s.messages) > n and s.messages[-1][0] == ERROR, fn
        return status

    try:
        for op in ops:
            kind = op[0]
            if kind == "setReal":
                pairs = [(vr, SOLVER_H_VALUES[int(abs(v) * 7) % len(SOLVER_H_VALUES)]
                          if vr == h_vr and math.isfinite(v) else v) for vr, v in op[1]]
                check("fmi2SetReal", c, *_vr_args([p[0] for p in pairs], [p[1] for p in pairs]))
            elif kind == "getReal":
                check("fmi2GetReal", c, *_vr_args(op[1], [0.0] * len(op[1])))
            elif kind == "setBoolean":
                check("fmi2SetBoolean", c, *_vr_args([p[0] for p in op[1]], [p[1] for p in op[1]], ctypes.c_int))
            elif kind == "getBoolean":
                check("fmi2GetBoolean", c, *_vr_args(op[1], [0] * len(op[1]), ctypes.c_int))
            elif kind == "setInteger":
                check("fmi2SetInteger", c, *_vr_args([p[0] for p in op[1]], [p[1] for p in op[1]], ctypes.c_int))
            elif kind == "getString":
                check("fmi2GetString", c, *_vr_args(op[1], [None] * len(op[1]), ctypes.c_char_p))
            elif kind == "setupExperiment":
                check("fmi2SetupExperiment", c, 0, 0.0, op[1], 0, 0.0)
            elif kind == "enter":
                check("fmi2EnterInitializationMode", c)
            elif kind == "exit":
                check("fmi2ExitInitializationMode", c)
            elif kind == "terminate":
                check("fmi2Terminate", c)
            elif kind == "reset":
                check("fmi2Reset", c)
            elif kind == "null":
                check("fmi2GetReal", c, None, 3, None)
                check("fmi2GetFMUstate", c, None)
            elif kind == "nullComponent":
                check("fmi2DoStep", None, 0.0, 0.01, 1, logs=False)
                check("fmi2SetReal", None, *_vr_args([0], [0.001]), logs=False)
            elif kind == "doStep":
                _, own_time, t, H = op
                if own_time:
                    now = ctypes.c_double()
                    check("fmi2GetRealStatus", c, fmi2LastSuccessfulTime, ctypes.byref(now))
                    t = now.value
                check("fmi2DoStep", c, t, H, 1)
            elif kind == "getState":
                st_ = fmi2FMUstate()
                if check("fmi2GetFMUstate", c, ctypes.byref(st_)) == OK:
                    states.append(st_)
            elif kind == "setState" and states:
                check("fmi2SetFMUstate", c, states[op[1] % len(states)])
            elif kind == "freeState" and states:
                st_ = states.pop(op[1] % len(states))
                check("fmi2FreeFMUstate", c, ctypes.byref(st_))
            elif kind == "serialize" and states:
                _, i, pos, byte = op
                size = ctypes.c_size_t()
                check("fmi2SerializedFMUstateSize", c, states[i % len(states)], ctypes.byref(size))
                buf = ctypes.create_string_buffer(size.value)
                check("fmi2SerializeFMUstate", c, states[i % len(states)], buf, size.value)
                raw = bytearray(buf.raw)
                if 0 <= pos < len(raw):
                    raw[pos] = byte
                elif pos >= len(raw):
                    raw = raw[: pos % (len(raw) + 1)]
                st_ = fmi2FMUstate()
                data = ctypes.create_string_buffer(bytes(raw), size=max(len(raw), 1))
                if check("fmi2DeSerializeFMUstate", c, data, len(raw), ctypes.byref(st_)) == OK:
                    states.append(st_)
            elif kind == "debugLogging":
                cats = (ctypes.c_char_p * max(len(op[2]), 1))(*[x.encode() for x in op[2]])
                check("fmi2SetDebugLogging", c, int(op[1]), len(op[2]), cats)
        # whatever happened, the instance still answers
        check("fmi2GetReal", c, *_vr_args([0], [0.0]))
    finally:
        for st_ in states:
            fmu.fmi2FreeFMUstate(c, ctypes.byref(st_))
        fmu.fmi2FreeInstance(c)
        del s.messages[:]


# ---------------------------------------------------------------------------------
# the FMI layer adds little to the core's own steps
# ---------------------------------------------------------------------------------

def test_do_step_overhead(hand_fmu):
    """doStep(2 s) at solver.h = 3 ms costs at most 1.1 times the same 667 core steps
    (median of interleaved repetitions; measured up to three times, as other processes
    on the machine make single measurements noisy)."""
    runs = []
    for attempt in range(3):
        r = fmu_driver.do_step_overhead(hand_fmu, h=0.003, H=2.0, repetitions=15)
        assert r["internal_steps"] == 667
        assert r["same_result"]
        runs.append(r["ratio"])
        if r["ratio"] < 1.1:
            break
    assert min(runs) < 1.1, runs


def test_subdivision_parameter_keeps_sharp_inputs_stable(slave_factory, hand_model):
    """Sudden excitation steps at solver.h = 4 ms: with solver.subdivide = false (the
    paper's plain method) a doStep diverges and is refused; by default (true) the same
    inputs run through."""

    H = 0.004
    table = sharp_excitations(hand_model, 0, H, 0.4)
    inputs = [{f"excitation.{mu}": float(v) for mu, v in zip(hand_model.muscle_names, row)} for row in table[1:]]
    plain = slave_factory()
    plain.initialize(**{"solver.h": H, "solver.subdivide": False})
    with pytest.raises(FMICallException):
        _run(plain, inputs, H)
    assert "diverged" in plain.last()
    split = slave_factory()
    split.initialize(**{"solver.h": H})
    assert split.fmu.getBoolean([split.vr["solver.subdivide"]]) == [1]
    out = _run(split, inputs, H)
    assert len(out) == len(inputs) and all(np.all(np.isfinite(o)) for o in out)


def test_start_at_an_active_equilibrium(slave_factory, hand_model):
    """q0 and a0 of an equilibrium, with the excitations at its u: the FMU starts exactly in
    that state and, the equilibrium being a fixed point of the step, stays there."""
    from handsim.equilibrium import equilibrium

    m = hand_model
    eq = equilibrium(m, "B", "min")
    q, _, _, a = m.split(eq.x)
    params = {f"q0.{d}": float(v) for d, v in zip(m.dof_names, q)}
    params.update({f"a0.{mu}": float(v) for mu, v in zip(m.muscle_names, a)})
    s = slave_factory()
    s.set([f"excitation.{mu}" for mu in m.muscle_names], [float(v) for v in eq.u])
    s.initialize(**params)
    names = [f"q.{d}" for d in m.dof_names] + [f"activation.{mu}" for mu in m.muscle_names]
    assert np.allclose(s.get(names), np.concatenate([q, a]), rtol=0, atol=1e-14)
    forces = s.get([f"force.{mu}" for mu in m.muscle_names])
    assert np.allclose(forces, m.muscle_forces(eq.x), rtol=1e-12, atol=1e-9)
    s.fmu.doStep(0.0, 0.1)
    assert np.abs(np.array(s.get([f"q.{d}" for d in m.dof_names])) - q).max() < 1e-9


def test_start_activation_out_of_range_refused(slave_factory, hand_model):
    s = slave_factory()
    s.fmu.enterInitializationMode()
    name = f"a0.{hand_model.muscle_names[0]}"
    with pytest.raises(FMICallException):
        s.set([name], [1.5])
    assert name in s.last() and "[0, 1]" in s.last()
    assert s.get([name]) == [0.0]


def test_experiment_and_start_posture_refusals(slave_factory, hand_model):
    """A stop time before the start time, and a start angle outside its joint's range, are
    refused where they are set, naming what was wrong; a day-long doStep is refused at once
    instead of blocking the master."""
    s = slave_factory()
    c = s.fmu.component
    assert s.call("fmi2SetupExperiment", c, 0, 0.0, 1.0, 1, 0.5) == ERROR
    assert "stopTime = 0.5 is before startTime = 1" in s.last()
    assert s.call("fmi2SetupExperiment", c, 0, 0.0, 0.0, 1, 4.0) == OK
    dof = hand_model.dof_names[4]
    lo, hi = hand_model.q_range[4]
    margin = limits.Q0_MARGIN
    for bad in (lo - margin - 0.01, hi + margin + 0.5, 100.0):
        assert s.call("fmi2SetReal", c, *_vr_args([s.vr[f"q0.{dof}"]], [bad])) == ERROR
        assert f"q0.{dof}" in s.last() and "outside the joint's range" in s.last(), s.last()
    assert s.call("fmi2SetReal", c, *_vr_args([s.vr[f"q0.{dof}"]], [hi + 0.5 * margin])) == OK
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    assert s.call("fmi2DoStep", c, 0.0, 1e5, 1) == DISCARD    # discarded before any step is taken
    assert s.fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.0
    assert "internal steps" in s.last() and f"{limits.MAX_INTERNAL_STEPS}" in s.last().replace(",", "")


def test_step_too_long_for_the_internal_step_limit_is_discarded(slave_factory, hand_model):
    """A doStep that would take more than MAX_INTERNAL_STEPS internal steps returns fmi2Discard
    with the state unchanged (fmi2LastSuccessfulTime at its start, StepFailed, the reason
    logged as a discard): an adaptive master restores its state and retries with a shorter
    step, and gets what a master that never asked for the long step gets."""
    clean, s = slave_factory(name="clean"), slave_factory()   # the last made gets fmpy's log
    for x in (s, clean):
        x.initialize()
        x.set([f"excitation.{m}" for m in hand_model.muscle_names], [0.3] * hand_model.nmus)
        x.fmu.doStep(0.0, 0.02)
    c = s.fmu.component
    before = s.get_outputs()
    state = s.fmu.getFMUstate()
    H = 1.01 * limits.MAX_INTERNAL_STEPS * s.get(["solver.h"])[0]
    assert s.call("fmi2DoStep", c, 0.02, H, 0) == DISCARD
    st, category, msg = s.messages[-1]
    assert (st, category) == (DISCARD, "logStatusDiscard")
    assert "fmi2DoStep" in msg and f"more than {limits.MAX_INTERNAL_STEPS} internal steps" in msg
    assert "back at t = 0.02" in msg and "retry with a smaller communication step" in msg
    assert s.fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.02 and s.get_outputs() == before
    assert s.call("fmi2DoStep", c, 0.02, 0.01, 0) == ERROR and "step failed" in s.last()   # StepFailed
    s.fmu.setFMUstate(state)
    s.fmu.freeFMUstate(state)
    s.fmu.doStep(0.02, 0.05)
    clean.fmu.doStep(0.02, 0.05)
    assert s.get_outputs() == clean.get_outputs()


def test_strength_parameters_scale_f_max(slave_factory, hand_model):
    """strength (global) x strength.<MUSCLE> scales each F_max in the FMU exactly as
    Model.set_strength does in the core; tunable, so a master can change it between steps;
    factors out of range are refused naming the variable."""
    m = hand_model
    weak, k_all = "FDPI", 0.8
    u = np.full(m.nmus, 0.3)
    h, n = 0.003, 40
    s = slave_factory()
    s.initialize(**{"solver.h": h, "start.equilibrium": False, "strength": k_all, f"strength.{weak}": 0.5})
    exc = [f"excitation.{name}" for name in m.muscle_names]
    s.set(exc, u)
    for k in range(n):
        s.fmu.doStep(k * h, h)
    fmu_q = s.get([f"q.{d}" for d in m.dof_names])
    fmu_force = s.get([f"force.{weak}"])[0]
    core = handsim.Model(m.spec, m.path)
    core.set_max_halvings(limits.FMU_HALVINGS)
    core.set_strength({name: k_all * (0.5 if name == weak else 1.0) for name in m.muscle_names})
    x, xdot = core.rest_state(), np.zeros(m.nx)
    u_table = np.vstack([np.zeros(m.nmus), np.tile(u, (n, 1))])    # the FMU sees the jump at the first step
    x, xdot, _ = core.simulate_steps(x, xdot, u_table, h, trajectory=False)
    assert np.abs(np.array(fmu_q) - x[:m.nq]).max() < 1e-12
    assert fmu_force == pytest.approx(core.muscle_forces(x)[m.muscle_names.index(weak)], rel=1e-12)
    # tunable: halving every muscle mid-run changes the forces at once, as in the core at the same state
    s.set(["strength"], [0.5 * k_all])
    core.set_strength({name: 0.5 * k_all * (0.5 if name == weak else 1.0) for name in m.muscle_names})
    assert s.get([f"force.{weak}"])[0] == pytest.approx(core.muscle_forces(x)[m.muscle_names.index(weak)], rel=1e-9)
    assert s.get([f"force.{weak}"])[0] < 0.6 * fmu_force
    for bad in (0.0, -1.0, 11.0, math.nan):
        assert s.call("fmi2SetReal", s.fmu.component, *_vr_args([s.vr[f"strength.{weak}"]], [bad])) == ERROR
        assert f"strength.{weak}" in s.last()
