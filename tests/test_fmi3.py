"""The FMI 3.0 Co-Simulation FMU (build_fmu.py --fmi 3), used through fmpy as a user would:
validated, simulated against the FMI 2.0 FMU of the same model, its step rejection by
fmi3Discard and a master that rolls back, its state machine and its refusals."""
from __future__ import annotations

import ctypes
import math
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3FMUState, fmi3LogMessageCallback
from fmpy.validation import validate_fmu
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handsim.fmu import fmi3_description
from handsim.fmu import binaries as fmu_binaries
from handsim.fmu import package as fmu_package
from handsim.fmu import identity
from handsim.fmu import variables as fmu_variables
from handsim.core import codegen
from handsim.fmu import platforms
from handsim.excitation import PaperTest
from handsim.fmu.driver import paper_test_grid, simulate_fmu_paper_test
from handsim.model import read_model_file

from helpers import REPO, Slave, bad_field_values, set_field, shared_fmu, state_layout

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
MODELS = ("hand24", "hand37")


def model_source(model: str) -> str:
    """The model file of `model`: hand24 is the model under test (HANDSIM_TEST_MODEL, as in conftest.py)."""
    return os.environ.get("HANDSIM_TEST_MODEL", model) if model == "hand24" else model


@pytest.fixture(scope="session")
def fmu3_build(tmp_path_factory):
    """Both models' FMI 3.0 FMUs, built through the command line: {model: (path, stdout)}."""
    out = {}
    for model in MODELS:
        path = tmp_path_factory.mktemp(f"fmi3-{model}") / f"{model}-fmi3.fmu"
        proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--fmi", "3", "--model", model_source(model),
                               "--output", str(path)], capture_output=True, text=True, cwd=REPO)
        assert proc.returncode == 0, proc.stderr
        out[model] = (path, proc.stdout)
    return out


@pytest.fixture(scope="session")
def fmu3(fmu3_build):
    return fmu3_build["hand24"][0]


@pytest.fixture(scope="session")
def fmu3_unzipped(fmu3, tmp_path_factory) -> Path:
    return Path(fmpy.extract(str(fmu3), unzipdir=str(tmp_path_factory.mktemp("fmi3-unzipped"))))


_LIVE_LOGGERS = []   # a C callback freed while an FMU may still call it would crash later tests


class Slave3:
    """An FMI 3.0 instance through fmpy's FMU3Slave, its log recorded as (status, category,
    text), and `call` that returns an FMI call's status instead of raising."""

    def __init__(self, unzipdir: Path, name: str = "hand3", token: str | None = None, **instantiate):
        self.md = fmpy.read_model_description(str(unzipdir))
        self.messages: list[tuple[int, str, str]] = []
        self.fmu = FMU3Slave(guid=token or self.md.guid, unzipDirectory=str(unzipdir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.var = {v.name: v for v in self.md.modelVariables}
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.fmu.instantiate(loggingOn=True, logMessage=self._log, **instantiate)
        _LIVE_LOGGERS.append(self.fmu.logMessage)

    def _log(self, env, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def call(self, method: str, *args):
        try:
            result = getattr(self.fmu, method)(*args)
        except FMICallException as exc:
            return exc.status
        return result if method.startswith("fmi3") else 0

    def last(self) -> str:
        return self.messages[-1][2] if self.messages else ""

    def initialize(self, start_time=0.0, **values):
        self.fmu.enterInitializationMode(startTime=start_time)
        for name, value in values.items():
            if isinstance(value, bool):
                self.fmu.setBoolean([self.vr[name]], [value])
            else:
                self.fmu.setFloat64([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def set(self, names, values):
        self.fmu.setFloat64([self.vr[n] for n in names], list(values))

    def get(self, names):
        return self.fmu.getFloat64([self.vr[n] for n in names])

    def set_excitation(self, u):
        self.fmu.setFloat64([self.vr["excitation"]], list(u))

    def get_outputs(self):
        return self.get(self.outputs)

    def do_step(self, t, H):
        """(status, eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)."""
        flags = [fmi3Boolean(), fmi3Boolean(), fmi3Boolean()]
        last = fmi3Float64()
        status = self.call("fmi3DoStep", self.fmu.component, t, H, fmi3Boolean(False),
                           *(ctypes.byref(x) for x in flags), ctypes.byref(last))
        return (status, *(x.value for x in flags), last.value)

    def free(self):
        self.fmu.freeInstance()


@pytest.fixture
def slave3(fmu3_unzipped):
    made = []

    def make(**kw):
        s = Slave3(fmu3_unzipped, **kw)
        made.append(s)
        return s

    yield make
    for s in made:
        s.free()


# ---------------------------------------------------------------------------------
# the archive and its model description
# ---------------------------------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_fmu_validates_and_holds_every_variable_of_the_fmi2_table(fmu3_build, model):
    path, stdout = fmu3_build[model]
    spec, _ = read_model_file(model_source(model))
    assert "FMI 3.0 co-simulation" in stdout and "instantiation token" in stdout
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path), validate=True)
    assert md.fmiVersion == "3.0" and md.guid == codegen.model_guid(spec)
    assert md.coSimulation.modelIdentifier == identity.model_identifier(spec)
    by_name = {v.name: v for v in md.modelVariables}
    time = by_name["time"]
    assert (time.causality, time.variability, time.type) == ("independent", "continuous", "Float64")
    nm = len(spec["muscles"])
    exc = by_name["excitation"]
    assert exc.type == "Float64" and exc.causality == "input" and [int(d.start) for d in exc.dimensions] == [nm]
    assert exc.description.split("order: ")[1].split(" (")[0].split() == [m["name"] for m in spec["muscles"]]
    # every other variable of the FMI 2.0 table, with its name, kind, unit, range and start
    fmi2 = [v for v in fmu_variables.variables(spec) if v.group != "excitation"]
    assert len(md.modelVariables) == len(fmi2) + 2
    for v in fmi2:
        w = by_name[v.name]
        assert (w.type, w.causality, w.variability) == ({"Real": "Float64"}.get(v.type, v.type), v.causality,
                                                        v.variability), v.name
        assert w.unit == v.unit, v.name
        for got, want in ((w.min, v.min), (w.max, v.max)):
            assert (got is None) == (want is None) and (want is None or float(got) == want), v.name
        if v.start is not None:
            assert (w.start in ("true", "false") and (w.start == "true") == v.start) or float(w.start) == v.start
    for name in ("solver.h", "start.equilibrium", "strength", f"strength.{spec['muscles'][0]['name']}",
                 f"q0.{spec['dofs'][0]['name']}", "fingertip_force.index.x", "fingertip.thumb.z",
                 "fingertip_velocity.little.y", "fingertip_orientation.index.w", "gravity", "solver.subdivide"):
        assert name in by_name, name
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable.name for u in md.outputs] == [v.name for v in outputs]
    assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in outputs}


def test_archive_layout(fmu3):
    spec, _ = read_model_file(model_source("hand24"))
    with zipfile.ZipFile(fmu3) as zf:
        names = set(zf.namelist())
        assert f"binaries/x86_64-linux/HandSim{fmpy.sharedLibraryExtension}" in names
        assert {"sources/fmi3_hand.c", "sources/fmi3Functions.h", "sources/hs_fmu_config.h",
                "sources/buildDescription.xml", "documentation/index.html"} <= names
        assert not any("fmi2" in n for n in names)
        doc = zf.read("documentation/index.html").decode()
        build = ET.fromstring(zf.read("sources/buildDescription.xml"))
        config = zf.read("sources/hs_fmu_config.h").decode()
        header = zf.read("sources/fmi3Functions.h").decode()
    assert "FMI 3.0 co-simulation" in doc and "fmi3Discard" in doc and "lastSuccessfulTime" in doc
    assert "Float64[24]" in doc and "Blana" in doc and "fmi2" not in doc
    assert build.get("fmiVersion") == "3.0"
    files = [f.get("name") for f in build.iter("SourceFile")]
    assert files == fmi3_description.c_sources() and files[0] == "fmi3_hand.c"
    starts = fmi3_description.block_starts(spec)
    assert "#define HS_FMU_VR_TIME 0\n" in config and f"#define HS_FMU_VR_EXCITATION {starts['excitation']}\n" in config
    assert starts["tip_force"] == starts["excitation"] + 1
    assert "BSD-2-Clause" in header      # the headers keep their licence


def test_binary_exports_exactly_the_fmi3_functions(fmu3_build):
    for model in MODELS:
        reports = fmu_binaries.check_fmu(fmu3_build[model][0])
        assert len(reports) == 1 and reports[0].ok, reports[0].line()
        assert not reports[0].missing and not reports[0].extra
    assert len(fmu_binaries.FMI3_FUNCTIONS) == 75   # every FMI3_Export of fmi3Functions.h
    header = (Path(fmu_package.fmi_headers_dir(fmi3_description.FMI_HEADERS)) / "fmi3Functions.h").read_text()
    declared = {line.split()[-1].rstrip(";") for line in header.splitlines() if line.startswith("FMI3_Export")}
    assert declared == fmu_binaries.FMI3_FUNCTIONS


@pytest.mark.parametrize("model", MODELS)
def test_fmu_manipulation_toolbox_checker_passes(fmu3_build, model):
    r = subprocess.run([sys.executable, "-m", "fmu_manipulation_toolbox", "-input", str(fmu3_build[model][0]),
                        "-check"], capture_output=True, text=True, timeout=120)
    log = r.stdout + r.stderr
    assert r.returncode == 0, log
    assert "seems to be compliant with FMI-3.0" in log and "No semantic error" in log, log


def test_fmi3_platform_list():
    keys = [p.key for p in platforms.parse_platforms("all", 3)]
    assert keys == ["x86_64-linux", "x86_64-windows", "x86_64-darwin", "aarch64-darwin", "aarch64-linux",
                    "aarch32-linux"]
    with pytest.raises(ValueError, match="unknown platform 'linux64' for FMI 3.0: choose from all, x86_64-linux"):
        platforms.parse_platforms("linux64", 3)
    with pytest.raises(ValueError, match="not an FMI 3.0 platform"):
        platforms.check_fmi_version(platforms.parse_platforms("linux64"), 3)


# ---------------------------------------------------------------------------------
# the same results as the FMI 2.0 FMU
# ---------------------------------------------------------------------------------

def test_simulate_fmu_gives_the_fmi2_results(fmu3, hand_fmu):
    """fmpy.simulate_fmu on the paper's test: every output equal to the FMI 2.0 FMU's."""
    two = simulate_fmu_paper_test(hand_fmu)
    three = simulate_fmu_paper_test(fmu3, fmi_type="CoSimulation")
    assert three.dtype.names == two.dtype.names and len(three) == len(two)
    for name in two.dtype.names:
        np.testing.assert_allclose(three[name], two[name], rtol=0, atol=1e-12, err_msg=name)
    assert max(np.ptp(two[n]) for n in two.dtype.names if n.startswith("q.")) > 0.1     # the hand moved


def test_reflex_through_simulate_fmu_gives_the_fmi2_results(fmu3, hand_fmu):
    """The reflex.* parameters set as start values: the FMI 3.0 FMU equals the FMI 2.0 one
    (the same glue semantics over the same core), and the reflex changes the motion."""
    reflex = {"reflex.gain_length": 1.0, "reflex.gain_velocity": 0.1, "reflex.gain_force": 0.2,
              "reflex.delay": 0.03, "reflex.t_ref": 0.4}
    two = simulate_fmu_paper_test(hand_fmu, t_end=1.2, start_values=reflex)
    three = simulate_fmu_paper_test(fmu3, t_end=1.2, start_values=reflex, fmi_type="CoSimulation")
    plain = simulate_fmu_paper_test(hand_fmu, t_end=1.2)
    for name in two.dtype.names:
        np.testing.assert_allclose(three[name], two[name], rtol=0, atol=1e-12, err_msg=name)
    assert max(np.abs(two[n] - plain[n]).max() for n in two.dtype.names if n.startswith("q.")) > 0.01


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_user_loop_gives_the_fmi2_results(fmu3_build, model, tmp_path, tmp_path_factory):
    """A user's loop over FMU3Slave (the excitation array set once per step) against the FMI
    2.0 FMU of the same model through fmpy.simulate_fmu, over the paper test's ramp, hold and
    release (to 1.5 s)."""
    fmu2 = shared_fmu(tmp_path_factory, model_source(model))
    s = Slave3(Path(fmpy.extract(str(fmu3_build[model][0]), unzipdir=str(tmp_path / "three"))))
    h = float(s.var["solver.h"].start)
    t_end = 1.5
    two = simulate_fmu_paper_test(fmu2, h=h, t_end=t_end)
    grid = paper_test_grid(h, t_end)
    test = PaperTest(int(s.var["excitation"].dimensions[0].start))
    s.initialize()
    rows = [s.get_outputs()]
    for t0, t1 in zip(grid[:-1], grid[1:]):
        s.set_excitation(test(t0))
        status, event, terminate, early, last = s.do_step(t0, t1 - t0)
        assert (status, event, terminate, early, last) == (OK, False, False, False, t1)
        rows.append(s.get_outputs())
    assert s.get(["time"]) == [grid[-1]]
    s.free()
    got = np.array(rows)
    assert len(two) == len(grid)
    for j, name in enumerate(s.outputs):
        np.testing.assert_allclose(got[:, j], two[name], rtol=0, atol=1e-12, err_msg=name)


def test_state_serialized_by_the_fmi2_fmu_restores_in_the_fmi3_fmu(slave3, hand_unzipped, hand_model):
    """One FMU state layout for both versions: a state saved by the FMI 2.0 FMU continues in
    the FMI 3.0 FMU exactly as in the FMI 2.0 one."""
    two = Slave(hand_unzipped)
    two.initialize()
    u = np.linspace(0.1, 0.6, hand_model.nmus)
    two.set([f"excitation.{m}" for m in hand_model.muscle_names], u)
    two.fmu.doStep(0.0, 0.02)
    blob = two.fmu.serializeFMUstate(two.fmu.getFMUstate())
    three = slave3()
    three.initialize()
    three.fmu.setFMUState(three.fmu.deserializeFMUState(blob))
    assert three.get(["time"]) == [0.02]
    two.fmu.doStep(0.02, 0.03)
    assert three.do_step(0.02, 0.03)[0] == OK
    names = three.outputs
    assert three.get(names) == two.get(names)
    two.free()


def test_every_changed_byte_of_a_serialized_state_is_refused(slave3, hand_model):
    """As in FMI 2.0: each byte of a serialized state changed (xor 0x40, then xor 0x01) is
    refused with fmi3Error naming the checksum or the header field, a field out of its range
    (the checksum recomputed) is refused naming the field, and the intact state restores bit
    for bit."""
    s = slave3()
    s.initialize()
    s.set_excitation(np.linspace(0.1, 0.7, hand_model.nmus))
    assert s.do_step(0.0, 0.02)[0] == OK
    state = s.fmu.getFMUState()
    blob = s.fmu.serializeFMUState(state)
    s.fmu.freeFMUState(state)
    refusal = re.compile(r"fmi3DeserializeFMUState: (corrupt state: the CRC-32 checksum|the bytes do not start with "
                         r"the magic|format version|header size|size = \d+ bytes \(header says)")
    for pattern in (0x40, 0x01):
        for i in range(len(blob)):
            b = bytearray(blob)
            b[i] ^= pattern
            with pytest.raises(FMICallException) as exc:
                s.fmu.deserializeFMUState(bytes(b))
            assert exc.value.status == ERROR and refusal.search(s.last()), (pattern, i, s.last())
    layout = state_layout(len(blob), hand_model.nq, hand_model.nmus)
    for name, k, value in bad_field_values(hand_model):
        with pytest.raises(FMICallException):
            s.fmu.deserializeFMUState(set_field(blob, layout, name, k, value))
        index = f"[{k}]" if layout[name][2] > 1 else ""
        assert f"fmi3DeserializeFMUState: corrupt state: the field {name}{index} = " in s.last(), (name, s.last())
    restored = s.fmu.deserializeFMUState(blob)
    assert s.fmu.serializeFMUState(restored) == blob
    assert s.do_step(0.02, 0.02)[0] == OK
    expected = s.get_outputs()
    s.fmu.setFMUState(restored)
    s.fmu.freeFMUState(restored)
    assert s.do_step(0.02, 0.02)[0] == OK
    assert s.get_outputs() == expected


def test_state_handles_not_of_the_instance_refused(slave3):
    """As in FMI 2.0: a pointer to random bytes, a freed state and another instance's state
    are refused by every FMU-state function with fmi3Error and a message, never read."""
    s, other = slave3(), slave3(name="other")
    s.initialize()
    other.initialize()
    c = s.fmu.component
    theirs = other.fmu.getFMUState()
    mine = s.fmu.getFMUState()
    blob = s.fmu.serializeFMUState(mine)
    freed = s.fmu.getFMUState()
    freed_at = freed.value
    s.fmu.freeFMUState(freed)
    noise = bytes(np.random.default_rng(8).integers(0, 256, 2 * len(blob), dtype=np.uint8))
    junk = ctypes.create_string_buffer(noise, len(noise))
    size, out = ctypes.c_size_t(), (ctypes.c_ubyte * len(blob))()
    data = (ctypes.c_ubyte * len(blob)).from_buffer_copy(blob)
    for name, at in (("random bytes", ctypes.addressof(junk)), ("freed", freed_at), ("other's", theirs.value)):
        for fn, *args in (("fmi3SetFMUState", fmi3FMUState(at)),
                          ("fmi3SerializedFMUStateSize", fmi3FMUState(at), ctypes.byref(size)),
                          ("fmi3SerializeFMUState", fmi3FMUState(at), out, len(blob))):
            assert s.call(fn, c, *args) == ERROR, (name, fn)
            assert f"{fn}: FMUState = " in s.last() and "is not a live FMU state of this instance" in s.last()
        for fn, *args in (("fmi3FreeFMUState",), ("fmi3GetFMUState",), ("fmi3DeserializeFMUState", data, len(blob))):
            handle = fmi3FMUState(at)
            assert s.call(fn, c, *args, ctypes.byref(handle)) == ERROR, (name, fn)
            assert f"{fn}: *FMUState = " in s.last() and handle.value == at
    assert junk.raw == noise
    s.fmu.setFMUState(mine)
    assert s.do_step(0.0, 0.01)[0] == OK
    s.fmu.freeFMUState(mine)
    other.fmu.freeFMUState(theirs)


# ---------------------------------------------------------------------------------
# step rejection: fmi3Discard
# ---------------------------------------------------------------------------------

def test_diverged_step_is_discarded(slave3):
    """A diverged doStep returns fmi3Discard with lastSuccessfulTime at the step's start and
    terminateSimulation false, the FMU "in the same state as before the call" (FMI 3.0.2):
    in Step Mode, where the master may set new inputs and step again at once; a state saved
    there restores into Step Mode; the retry is as if the step never failed."""
    s = slave3()
    s.initialize()
    c = s.fmu.component
    assert s.do_step(0.0, 0.01)[0] == OK
    before = s.get_outputs()
    s.set(["fingertip_force.index.x", "fingertip_force.index.z"], [1e7, -1e7])
    status, event, terminate, early, last = s.do_step(0.01, 0.05)
    assert (status, event, terminate, early, last) == (DISCARD, False, False, False, 0.01)
    st, category, msg = s.messages[-1]
    assert (st, category) == (DISCARD, "logStatusDiscard")
    assert "fmi3DoStep" in msg and "diverged" in msg and "back at t = 0.01" in msg and "lastSuccessfulTime" in msg
    assert "stays in Step Mode" in msg
    assert s.get_outputs() == before and s.get(["time"]) == [0.01]
    after = s.fmu.getFMUState()                               # saved after the discard: a Step Mode state
    blob = s.fmu.serializeFMUState(after)
    assert s.do_step(0.01, 0.05)[0] == DISCARD                # doStep is allowed again (and diverges again)
    s.set(["fingertip_force.index.x", "fingertip_force.index.z"], [0.0, 0.0])   # new inputs are allowed
    assert s.do_step(0.01, 0.05)[0] == OK
    clean = slave3()
    clean.initialize()
    clean.do_step(0.0, 0.01)
    clean.do_step(0.01, 0.05)
    assert s.get_outputs() == clean.get_outputs()
    for state in (after, s.fmu.deserializeFMUState(blob)):    # restored: in Step Mode, not locked
        s.fmu.setFMUState(state)
        s.fmu.freeFMUState(state)
        assert "in step mode" in s.last() and s.get(["time"]) == [0.01]
        s.set(["fingertip_force.index.x", "fingertip_force.index.z"], [0.0, 0.0])
        assert s.do_step(0.01, 0.05)[0] == OK and s.get_outputs() == clean.get_outputs()
    s.set(["fingertip_force.index.x"], [1e7])
    assert s.do_step(0.06, 0.05)[0] == DISCARD
    assert s.call("fmi3Terminate", c) == OK
    assert s.call("fmi3Reset", c) == OK
    assert s.call("getFloat64", [s.vr["time"]]) == ERROR and "instantiated" in s.last()   # as after instantiation
    s.initialize()
    assert s.get(["fingertip_force.index.x"]) == [0.0]


def test_state_of_the_fmi2_fmu_saved_after_a_discard_restores_into_step_mode(slave3, hand_unzipped):
    """FMI 2.0's StepFailed has no FMI 3.0 counterpart: such a state restores into Step Mode."""
    two = Slave(hand_unzipped)
    two.initialize()
    two.fmu.doStep(0.0, 0.01)
    two.set(["fingertip_force.index.x", "fingertip_force.index.z"], [1e7, -1e7])
    assert two.call("fmi2DoStep", two.fmu.component, 0.01, 0.05, 0) == DISCARD
    blob = two.fmu.serializeFMUstate(two.fmu.getFMUstate())
    two.free()
    three = slave3()
    three.initialize()
    state = three.fmu.deserializeFMUState(blob)
    three.fmu.setFMUState(state)
    three.fmu.freeFMUState(state)
    assert "in step mode" in three.last()
    three.set(["fingertip_force.index.x", "fingertip_force.index.z"], [0.0, 0.0])
    assert three.do_step(0.01, 0.05)[0] == OK


def test_step_too_long_for_the_internal_step_limit_is_discarded(slave3):
    """A doStep of more than MAX_INTERNAL_STEPS internal steps returns fmi3Discard with the
    state unchanged (lastSuccessfulTime at its start), not fmi3Error: the instance stays in
    Step Mode and the master retries at once with a shorter step, getting what a master that
    never asked for the long step gets."""
    from handsim import limits
    s = slave3()
    s.initialize()
    assert s.do_step(0.0, 0.02)[0] == OK
    before = s.get_outputs()
    H = 1.01 * limits.MAX_INTERNAL_STEPS * s.get(["solver.h"])[0]
    assert s.do_step(0.02, H) == (DISCARD, False, False, False, 0.02)
    st, category, msg = s.messages[-1]
    assert (st, category) == (DISCARD, "logStatusDiscard")
    assert f"more than {limits.MAX_INTERNAL_STEPS} internal steps" in msg and "stays in Step Mode" in msg
    assert s.get_outputs() == before
    assert s.do_step(0.02, 0.05)[0] == OK
    clean = slave3()
    clean.initialize()
    clean.do_step(0.0, 0.02)
    clean.do_step(0.02, 0.05)
    assert s.get_outputs() == clean.get_outputs()


def test_master_rolls_back_and_retries_with_smaller_steps(slave3):
    """A master that saves the FMU state before each doStep and, on fmi3Discard, restores it
    and retries with a quarter of the step (the paper's plain method, solver.subdivide =
    false, with solver.h = 20 ms diverges on a sudden full excitation at 20 ms steps; at the
    default 9 ms it does not, on this hand); replaying its accepted steps on a fresh instance
    gives exactly its result."""
    h0 = 0.02
    def run(s, plan=None, t_end=0.3):
        s.initialize(**{"solver.subdivide": False, "solver.h": h0})
        n = int(s.var["excitation"].dimensions[0].start)
        t, H, accepted, discards = 0.0, h0, [], 0
        steps = iter(plan) if plan is not None else None
        while t < t_end - 1e-12:
            s.set_excitation([1.0 if t >= 0.05 else 0.0] * n)
            if steps is not None:
                H = next(steps)
                assert s.do_step(t, H)[0] == OK
            else:
                state = s.fmu.getFMUState()
                status, _, terminate, _, last = s.do_step(t, H)
                if status == DISCARD:
                    assert last == t and not terminate
                    discards += 1
                    s.fmu.setFMUState(state)
                    s.fmu.freeFMUState(state)
                    H /= 4
                    assert H > 1e-5, "the master could not get past the divergence"
                    continue
                assert status == OK
                s.fmu.freeFMUState(state)
            accepted.append(H)
            t = round(t + H, 12)
        return s.get_outputs(), accepted, discards

    out, accepted, discards = run(slave3())
    assert discards >= 1 and min(accepted) < h0
    replay, _, _ = run(slave3(), plan=accepted)
    assert replay == out


# ---------------------------------------------------------------------------------
# the state machine and refusals
# ---------------------------------------------------------------------------------

def test_calls_in_the_wrong_state_return_error(slave3):
    s = slave3()
    c = s.fmu.component
    vr = (ctypes.c_uint32 * 1)(s.vr[s.outputs[0]])
    out = (ctypes.c_double * 1)()
    assert s.call("fmi3GetFloat64", c, vr, 1, out, 1) == ERROR
    assert "fmi3GetFloat64: the instance is instantiated; this call is allowed only when it is in initialization " \
           "mode" in s.last()
    assert s.do_step(0.0, 0.01)[0] == ERROR and "fmi3DoStep" in s.last() and "instantiated" in s.last()
    assert s.call("fmi3ExitInitializationMode", c) == ERROR
    assert s.call("fmi3Terminate", c) == ERROR and "fmi3Terminate" in s.last()
    s.fmu.enterInitializationMode()
    assert s.call("fmi3EnterInitializationMode", c, False, 0.0, 0.0, False, 0.0) == ERROR
    assert s.do_step(0.0, 0.01)[0] == ERROR and "in initialization mode" in s.last()
    s.fmu.exitInitializationMode()
    assert s.call("fmi3EnterInitializationMode", c, False, 0.0, 0.0, False, 0.0) == ERROR
    assert "in step mode" in s.last()
    assert s.call("fmi3EnterEventMode", c) == ERROR and "no Event Mode" in s.last()
    assert s.call("fmi3EnterStepMode", c) == ERROR and "no Event Mode" in s.last()
    assert s.call("fmi3SetBoolean", c, (ctypes.c_uint32 * 1)(s.vr["gravity"]), 1, (ctypes.c_bool * 1)(False),
                  1) == ERROR
    assert "gravity is a fixed parameter" in s.last()
    assert s.call("fmi3SetFloat64", c, (ctypes.c_uint32 * 1)(s.vr["solver.h"]), 1, (ctypes.c_double * 1)(0.001),
                  1) == ERROR
    assert "solver.h is a fixed parameter" in s.last()
    assert s.do_step(0.0, 0.01)[0] == OK
    s.fmu.terminate()
    assert s.do_step(0.01, 0.01)[0] == ERROR and "terminated" in s.last()
    assert s.call("fmi3SetFloat64", c, (ctypes.c_uint32 * 1)(s.vr["fingertip_force.thumb.x"]), 1,
                  (ctypes.c_double * 1)(1.0), 1) == ERROR
    assert "terminated" in s.last()
    assert s.call("fmi3GetFloat64", c, vr, 1, out, 1) == OK          # values stay readable
    assert s.call("fmi3Reset", c) == OK
    s.initialize()
    assert s.do_step(0.0, 0.01)[0] == OK


def test_instantiation_refusals(fmu3_unzipped):
    with pytest.raises(Exception, match="Failed to instantiate"):
        Slave3(fmu3_unzipped, token="{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(Exception, match="Failed to instantiate"):
        Slave3(fmu3_unzipped, eventModeUsed=True)
    lib = ctypes.CDLL(str(fmu3_unzipped / "binaries" / fmpy.platform_tuple / f"HandSim{fmpy.sharedLibraryExtension}"))
    messages = []
    log = fmi3LogMessageCallback(lambda env, status, cat, msg: messages.append(msg.decode()))
    _LIVE_LOGGERS.append(log)
    lib.fmi3InstantiateModelExchange.restype = ctypes.c_void_p
    md = fmpy.read_model_description(str(fmu3_unzipped))
    assert lib.fmi3InstantiateModelExchange(b"me", md.guid.encode(), b"", False, True, None, log) is None
    assert "Co-Simulation only" in messages[-1]


def test_nan_and_out_of_range_inputs_refused_naming_the_variable(slave3):
    s = slave3()
    s.initialize()
    md_exc = s.var["excitation"]
    muscles = md_exc.description.split("order: ")[1].split(" (")[0].split()
    n = len(muscles)
    s.set_excitation([0.2] * n)
    bad = [0.3] * n
    bad[3] = math.nan
    assert s.call("setFloat64", [s.vr["excitation"]], bad) == ERROR
    assert f"excitation[3] (muscle {muscles[3]}) = nan is not a finite number" in s.last(), s.last()
    assert s.fmu.getFloat64([s.vr["excitation"]], n) == [0.2] * n          # unchanged
    assert s.call("setFloat64", [s.vr["fingertip_force.index.x"]], [math.inf]) == ERROR
    assert "fingertip_force.index.x = inf is not a finite number" in s.last()
    # a clamped excitation is a warning naming the element, said once per value
    high = [0.2] * n
    high[5] = 1.5
    assert s.call("fmi3SetFloat64", s.fmu.component, (ctypes.c_uint32 * 1)(s.vr["excitation"]), 1,
                  (ctypes.c_double * n)(*high), n) == WARNING
    assert f"excitation[5] (muscle {muscles[5]}) = 1.5 is outside [0, 1]: clamped to 1" in s.last()
    assert s.fmu.getFloat64([s.vr["excitation"]], n)[5] == 1.0
    fresh = slave3()
    fresh.fmu.enterInitializationMode()
    q0 = next(v for v in fresh.var if v.startswith("q0."))
    a0 = next(v for v in fresh.var if v.startswith("a0."))
    strength = next(v for v in fresh.var if v.startswith("strength."))
    for name, value, text in ((q0, 5.0, f"{q0} = 5 rad is outside the joint's range"),
                              (a0, 1.2, f"{a0} = 1.2 is out of range: a start activation must be in [0, 1]"),
                              ("solver.h", 1e-12, "solver.h = 1e-12 s is out of range"),
                              (strength, 20.0, f"{strength} = 20 is out of range"),
                              ("time", 1.0, "time (value reference 0) is the independent variable")):
        assert fresh.call("setFloat64", [fresh.vr[name]], [value]) == ERROR, name
        assert text in fresh.last(), fresh.last()


def test_wrong_value_references_refused(slave3):
    s = slave3()
    s.initialize()
    c = s.fmu.component
    end = len(s.md.modelVariables)
    assert s.call("getFloat64", [end]) == ERROR
    assert f"value reference {end} is unknown (this FMU has 0..{end - 1})" in s.last()
    assert s.call("getFloat64", [s.vr["gravity"]]) == ERROR
    assert "is gravity, a Boolean variable, not Float64" in s.last()
    assert s.call("getBoolean", [s.vr["solver.h"]]) == ERROR
    assert "is solver.h, a Float64 variable, not Boolean" in s.last()
    assert s.call("getInt32", [s.vr["solver.h"]]) == ERROR and "no Int32 variables" in s.last()
    assert s.call("fmi3GetFloat64", c, (ctypes.c_uint32 * 1)(s.vr["excitation"]), 1, (ctypes.c_double * 1)(), 1) \
        == ERROR
    assert "nValues = 1, but the 1 value references take 24 values" in s.last()
    assert s.call("setFloat64", [s.vr[s.outputs[0]]], [0.1]) == ERROR
    assert "is an output and cannot be set" in s.last()
    assert s.call("fmi3GetFloat64", c, None, 2, None, 2) == ERROR and "is NULL" in s.last()


def test_excitation_array_sets_each_muscle_in_order(slave3, hand_model):
    """Element k of the array is muscle k: exciting one element activates that muscle only,
    and a set with other variables in the same call takes the array's 24 values in place."""
    s = slave3()
    s.initialize()
    n = hand_model.nmus
    k = 7
    u = [0.0] * n
    u[k] = 1.0
    vrs = [s.vr["fingertip_force.thumb.x"], s.vr["excitation"], s.vr["strength"]]
    s.fmu.setFloat64(vrs, [0.25] + u + [1.5])
    assert s.fmu.getFloat64(vrs, n + 2) == [0.25] + u + [1.5]
    s.do_step(0.0, 0.05)
    act = s.get([f"activation.{m}" for m in hand_model.muscle_names])
    assert act[k] > 0.3 and max(a for i, a in enumerate(act) if i != k) < 1e-3, act


# ---------------------------------------------------------------------------------
# the state machine against a model of it
# ---------------------------------------------------------------------------------

# which calls each state allows (FMI 3.0.2 co-simulation without Event Mode, which has no state
# for a discarded step: fmi3Discard leaves the FMU "in the same state as before the call", Step
# Mode): the model the FMU's table is checked against
ALLOWED = {
    "enter": {"instantiated"}, "exit": {"init"}, "doStep": {"step"}, "terminate": {"step"},
    "get": {"init", "step", "terminated"}, "force": {"instantiated", "init", "step"},
    "reset": {"instantiated", "init", "step", "terminated"},
    "getState": {"instantiated", "init", "step", "terminated"},
    "setState": {"instantiated", "init", "step", "terminated"},
}
NEXT = {"enter": "init", "exit": "step", "terminate": "terminated", "reset": "instantiated"}
# steps and inputs weighted up: they are what happens between the life-cycle calls
OPS3 = st.tuples(st.sampled_from(sorted(ALLOWED) + ["doStep", "doStep", "force", "get", "getState", "setState"]),
                 st.booleans(), st.integers(0, 3))


@pytest.fixture(scope="module")
def fuzz3(fmu3_unzipped):
    s = Slave3(fmu3_unzipped, name="fuzz3")
    yield s
    s.free()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                 HealthCheck.too_slow])
@given(start=st.sampled_from(["instantiated", "init", "step"]), ops=st.lists(OPS3, min_size=4, max_size=25))
def test_random_call_sequences_follow_the_state_table(fuzz3, start, ops):
    """Random sequences of life-cycle calls, inputs (a diverging fingertip force among them),
    steps and FMU states: every call is refused (fmi3Error, with a message naming the state)
    exactly where the table does not allow it; a diverged step leaves the instance in Step
    Mode, and a restored FMU state brings it to the mode the state was saved in."""
    s = fuzz3
    c = s.fmu.component
    assert s.call("fmi3Reset", c) == OK
    mode, t, big, saved = "instantiated", 0.0, False, []
    for op in ("enter", "exit")[:("instantiated", "init", "step").index(start)]:
        s.fmu.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0) if op == "enter" else \
            s.fmu.fmi3ExitInitializationMode(c)
        mode = NEXT[op]
    force_vr = (ctypes.c_uint32 * 1)(s.vr["fingertip_force.index.x"])
    time_vr = (ctypes.c_uint32 * 1)(s.vr["time"])
    try:
        for op, flag, k in ops:
            n = len(s.messages)
            if op == "enter":
                status = s.call("fmi3EnterInitializationMode", c, False, 0.0, 0.0, False, 0.0)
            elif op == "exit":
                status = s.call("fmi3ExitInitializationMode", c)
            elif op == "terminate":
                status = s.call("fmi3Terminate", c)
            elif op == "reset":
                status = s.call("fmi3Reset", c)
            elif op == "get":
                out = (ctypes.c_double * 1)()
                status = s.call("fmi3GetFloat64", c, time_vr, 1, out, 1)
                assert status != OK or out[0] == t
            elif op == "force":
                # before the start, small forces only (the start equilibrium must exist: with 1.5 N on
                # the index tip Newton's method finds none from the default q0)
                value = 1e7 if flag and mode == "step" else 0.05 * k
                status = s.call("fmi3SetFloat64", c, force_vr, 1, (ctypes.c_double * 1)(value), 1)
            elif op == "doStep":
                status, event, terminate, early, last = s.do_step(t, 0.05)
                assert not (event or terminate or early)
            elif op == "getState":
                state = s.fmu.getFMUState()
                saved.append((state, mode, t, big))
                status = OK
            else:   # setState
                if not saved:
                    continue
                state, mode_s, t_s, big_s = saved[k % len(saved)]
                status = s.call("fmi3SetFMUState", c, state)
            allowed = mode in ALLOWED[op]
            if not allowed:
                assert status == ERROR, (op, mode, status)
                assert len(s.messages) > n and "allowed only when it is" in s.messages[-1][2], (op, mode)
                continue
            if op == "doStep":
                assert status in ((OK, DISCARD) if big else (OK,)), (op, mode, big, status)
                if status == DISCARD:
                    assert last == t and "stays in Step Mode" in s.last()      # mode unchanged: Step Mode
                else:
                    t = t + 0.05       # the FMU's sum: currentCommunicationPoint + communicationStepSize
                    assert last == t
                continue
            assert status == OK, (op, mode, status, s.last())
            if op in NEXT:
                mode = NEXT[op]
            if op == "reset":
                t, big = 0.0, False
            if op == "force":
                big = value == 1e7
            if op == "setState":
                mode, t, big = mode_s, t_s, big_s
    finally:
        for state, *_ in saved:
            s.fmu.freeFMUState(state)
        del s.messages[:]
