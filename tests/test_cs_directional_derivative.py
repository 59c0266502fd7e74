"""The co-simulation FMUs' directional derivatives (fmi2GetDirectionalDerivative,
fmi3GetDirectionalDerivative) through fmpy as a user calls them: in Initialization Mode the
initial unknowns w.r.t. the start's parameters and inputs (both starts: at rest at q0, and
the static equilibrium), at a communication point the outputs w.r.t. the inputs (FMI 3.0:
and the tunable parameters its Outputs list), each against central differences of the same
outputs (the known perturbed, initialization re-entered or the state restored); the nonzero
pattern against the model structure's dependencies; the refusals; fmpy's validator."""
from __future__ import annotations

from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from helpers import CoSimInstance, shared_fmu

MODEL = "hand24"
REFLEX_ON = {"reflex.gain_length": 2.0, "reflex.gain_velocity": 0.05, "reflex.gain_force": 0.5}
# the two starts: exactly at q0 with activations (issue 25's case: a0.FDPI = 0.5), and the
# static equilibrium with activations and a fingertip force (its columns are then nonzero)
STARTS = {
    "at q0": {"start.equilibrium": False, "a0.FDPI": 0.5, "a0.EDCI": 0.2, "a0.FPL": 0.1, "a0.APL": 0.1,
              "strength": 1.3, "strength.FDPI": 0.9, "excitation.FDPI": 0.3},
    "equilibrium": {"a0.FDPI": 0.05, "a0.EDCI": 0.03, "a0.FPL": 0.02, "a0.APL": 0.02,
                    "fingertip_force.index.x": 0.3, "fingertip_force.thumb.z": -0.2, "excitation.FDPI": 0.3},
}


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory):
    out = tmp_path_factory.mktemp("csdd")
    dirs = {}
    for fmi in (2, 3):
        path = shared_fmu(tmp_path_factory, MODEL, fmi=fmi)
        dirs[fmi] = (path, Path(fmpy.extract(str(path), unzipdir=str(out / f"u{fmi}"))))
    return dirs


class Instance(CoSimInstance):
    """helpers.CoSimInstance with the excitations by muscle (an FMI 3.0 excitation element is
    ("excitation", k) underneath) and directional derivatives by name."""

    def __init__(self, unzipdir: Path, fmi: int):
        super().__init__(unzipdir, fmi, "csdd")
        self.muscles = [v.name.split(".", 1)[1] for v in self.md.modelVariables if v.name.startswith("a0.")]
        self.u = np.zeros(len(self.muscles))

    def set(self, values: dict):
        rest = {}
        for name, value in values.items():
            if not name.startswith("excitation"):
                rest[name] = value
                continue
            if "." in name:
                self.u[self.muscles.index(name.split(".", 1)[1])] = value
            else:
                self.u = np.array(value, float)
            if self.fmi == 3:
                self.fmu.setFloat64([self.vr("excitation")], list(self.u))
            else:
                self.fmu.setReal([self.vr(f"excitation.{m}") for m in self.muscles], list(self.u))
        super().set(rest)

    def outputs_now(self) -> np.ndarray:
        return self.output_values()

    def enter_initialization(self, values: dict):
        self.u = np.zeros(len(self.muscles))
        super().enter_initialization(values)

    def known_ref(self, name: str) -> tuple[int, int]:
        """(value reference, seed index within it) of a known; an FMI 2.0 excitation is a scalar."""
        if self.fmi == 3 and name.startswith("excitation."):
            return self.vr("excitation"), self.muscles.index(name.split(".", 1)[1])
        return self.vr(name), 0

    def directional(self, unknowns: list[str], known: str) -> np.ndarray:
        """d(unknowns)/d(known): the seed 1 on the known alone."""
        vr, k = self.known_ref(known)
        seed = [0.0] * (len(self.muscles) if self.fmi == 3 and known.startswith("excitation.") else 1)
        seed[k] = 1.0
        vrs = [self.vr(n) for n in unknowns]
        return np.array(self.fmu.getDirectionalDerivative(vrs, [vr], seed))


def value_of(inst: Instance, base: dict, name: str) -> float:
    if name in base:
        return float(base[name])
    return 0.0 if name.startswith("excitation.") else float(inst.var[name].start)


def step_of(name: str, x: float) -> float:
    return 1e-5 * max(1.0, abs(x))


def compare(dd: np.ndarray, fd: np.ndarray, label: str):
    """The exact column against the central difference: within the difference's error (its
    O(h^2) and the start equilibrium's Newton tolerance over h), relative to the column."""
    scale = max(1.0, float(np.abs(fd).max()))
    err = np.abs(dd - fd)
    assert err.max() <= 2e-6 * scale, f"{label}: |dd - fd| = {err.max():.3g} (scale {scale:.3g})"


def initial_knowns(inst: Instance, start: str) -> list[str]:
    """Real parameters and inputs the initial unknowns depend on, a selection covering every
    kind and both sides of the hand (each one costs two initializations); the start
    activations and the excitation are the bases' (inside their ranges, so central). At the
    equilibrium q0 only selects the root (its partials are 0): two of them suffice there."""
    q0 = [v.name for v in inst.md.modelVariables if v.name.startswith("q0.")]
    m = inst.muscles
    return ((q0[::5] if start == "at q0" else [q0[1], q0[-1]]) + [f"a0.{x}" for x in ("FDPI", "EDCI", "FPL", "APL")] +
            ["fingertip_force.index.x", "fingertip_force.thumb.z", "fingertip_force.little.y",
             "strength", "strength.FDPI", f"strength.{m[-1]}", "excitation.FDPI"])


@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("start", tuple(STARTS))
def test_initialization_mode_equals_central_differences(unzipped, fmi, start):
    inst = Instance(unzipped[fmi][1], fmi)
    base = STARTS[start]
    try:
        declared = {u.variable.name: {d.name for d in u.dependencies} for u in inst.md.initialUnknowns}
        assert set(declared) == set(inst.outputs)
        moved = set()
        for known in initial_knowns(inst, start):
            inst.enter_initialization(base)
            dd = inst.directional(inst.outputs, known)
            x, h = value_of(inst, base, known), step_of(known, value_of(inst, base, known))
            inst.enter_initialization({**base, known: x + h})
            yp = inst.outputs_now()
            inst.enter_initialization({**base, known: x - h})
            ym = inst.outputs_now()
            compare(dd, (yp - ym) / (2 * h), f"{start}: d(outputs)/d({known})")
            ref = "excitation" if fmi == 3 and known.startswith("excitation.") else known
            for name, value in zip(inst.outputs, dd):
                if value != 0.0:
                    moved.add(name)
                    assert ref in declared[name], f"{name} has a nonzero derivative in {known}, not declared"
        assert "force.FDPI" in moved and any(n.startswith("q.") for n in moved)
    finally:
        inst.free()


def test_the_tension_at_q0_scales_with_strength_as_its_derivative_says(unzipped):
    """Issue 25: at q0 with a0.FDPI = 0.5, force.FDPI doubles from strength 1 to 2; its
    derivative in strength is the tension's part that scales with F_max (all but the series
    element's floor) plus the fibre's shift, and integrates to the difference."""
    from handsim.model.file import read_model_file
    f_max = next(m["f_max"] for m in read_model_file("hand24")[0]["muscles"] if m["name"] == "FDPI")
    inst = Instance(unzipped[2][1], 2)
    try:   # (the tension at strength 1 is about 0.49 F_max: the active force, not the passive floor)
        values, slopes = [], []
        for k in np.linspace(1.0, 2.0, 9):
            inst.enter_initialization({"start.equilibrium": False, "a0.FDPI": 0.5, "strength": k})
            values.append(inst.outputs_now()[inst.outputs.index("force.FDPI")])
            slopes.append(inst.directional(["force.FDPI"], "strength")[0])
        assert values[0] > 0.4 * f_max and values[-1] == pytest.approx(2.0 * values[0], rel=1e-3)
        # Simpson's rule over the exact slopes against the values' difference
        w = np.array([1, 4, 2, 4, 2, 4, 2, 4, 1]) / 24.0
        assert float(w @ np.array(slopes)) == pytest.approx(values[-1] - values[0], rel=1e-5)
    finally:
        inst.free()


def communication_knowns(inst: Instance) -> list[str]:
    inputs = [f"excitation.{m}" for m in inst.muscles] + \
        [v.name for v in inst.md.modelVariables if v.name.startswith("fingertip_force.")]
    if inst.fmi == 2:
        return inputs
    return inputs + ["strength", "strength.FDPI", "strength.EDCI"] + list(REFLEX_ON)


@pytest.mark.parametrize("fmi", (2, 3))
def test_communication_point_equals_central_differences(unzipped, fmi):
    """The reflex on with signals in transit, some muscles near saturation: each known moved
    alone from a saved state, the outputs read before any step."""
    inst = Instance(unzipped[fmi][1], fmi)
    try:
        declared = {u.variable.name: {d.name for d in u.dependencies} for u in inst.md.outputs}
        inst.enter_initialization(REFLEX_ON)
        inst.fmu.exitInitializationMode()
        u = np.array([0.1 + 0.02 * (k % 3) for k in range(len(inst.muscles))])
        inst.set({"excitation": u})
        for _ in range(10):
            inst.step(0.01)
        get = inst.fmu.getFMUState if fmi == 3 else inst.fmu.getFMUstate
        restore = inst.fmu.setFMUState if fmi == 3 else inst.fmu.setFMUstate
        state = get()
        # the reflex signal z arriving now (u_eff = sat(u + z), the identity on [0, 1]): the
        # muscle with the largest |z| gets a command that puts u + z inside a saturation's knee
        effective = [f"excitation_effective.{m}" for m in inst.muscles]
        inst.set({"excitation": np.full(len(u), 0.5)})
        y = inst.outputs_now()
        z = np.array([y[inst.outputs.index(n)] for n in effective]) - 0.5
        knee = int(np.argmax(np.abs(z)))
        assert abs(z[knee]) > 0.011
        u[knee] = 1.01 - z[knee] if z[knee] > 0 else -0.01 - z[knee]
        restore(state)
        inst.u = u.copy()
        inst.set({"excitation": u})
        state = get()
        base = {**REFLEX_ON, **{f"excitation.{m}": x for m, x in zip(inst.muscles, u)}}
        nonzero = {}
        for known in communication_knowns(inst):
            restore(state)
            inst.u = u.copy()
            dd = inst.directional(inst.outputs, known)
            x = value_of(inst, base, known)
            h = 1e-6 * max(1.0, abs(x))
            restore(state)
            inst.u = u.copy()
            inst.set({known: x + h})
            yp = inst.outputs_now()
            restore(state)
            inst.u = u.copy()
            inst.set({known: x - h})
            ym = inst.outputs_now()
            compare(dd, (yp - ym) / (2 * h), f"d(outputs)/d({known})")
            ref = "excitation" if fmi == 3 and known.startswith("excitation.") else known
            for name, value in zip(inst.outputs, dd):
                if value != 0.0:
                    nonzero.setdefault(name, set()).add(ref)
        # computed from the outputs' functions: the effective excitations follow their own
        # command (slope 1 inside [0, 1], less where the reflex signal saturates it) ...
        restore(state)
        slope = inst.directional(effective, f"excitation.{inst.muscles[knee]}")
        assert slope[knee] == pytest.approx(0.5, abs=1e-9) and np.count_nonzero(slope) == 1
        other = (knee + 1) % len(u)
        assert inst.directional([effective[other]], f"excitation.{inst.muscles[other]}")[0] == 1.0
        # ... and every nonzero derivative is declared in the Outputs' dependencies
        for name, refs in nonzero.items():
            assert refs <= declared[name], f"{name}: nonzero in {sorted(refs - declared[name])}, not declared"
        if fmi == 3:   # the tensions scale with the strengths at once
            assert {"strength", "strength.FDPI"} <= nonzero["force.FDPI"]
        # the angles, velocities, activations and fingertips are of the state alone
        assert all(n.split(".")[0] in ("excitation_effective", "force") for n in nonzero)
        (inst.fmu.freeFMUState if fmi == 3 else inst.fmu.freeFMUstate)(state)
    finally:
        inst.free()


def refused(inst: Instance, unknowns: list[str], known: str, seed=None) -> str:
    vr, k = inst.known_ref(known)
    n = len(inst.muscles) if inst.fmi == 3 and known.startswith("excitation") and known != "excitation.FDPI" else 1
    seed = seed if seed is not None else [1.0] * n
    before = len(inst.messages)
    with pytest.raises(FMICallException):
        inst.fmu.getDirectionalDerivative([inst.vr(u) for u in unknowns], [vr], seed)
    return " ".join(inst.messages[before:])


@pytest.mark.parametrize("fmi", (2, 3))
def test_refusals_name_the_reference(unzipped, fmi):
    inst = Instance(unzipped[fmi][1], fmi)
    fn = f"fmi{fmi}GetDirectionalDerivative"
    try:
        # before initialization: no unknowns yet
        assert "allowed only" in refused(inst, ["q.flexion"], "strength")
        inst.enter_initialization({})
        assert "seed[0] = nan is not finite" in refused(inst, ["q.flexion"], "a0.FDPI", seed=[float("nan")])
        msg = refused(inst, ["a0.FDPI"], "strength")   # a parameter is no unknown
        assert fn in msg and "a0.FDPI" in msg and "not an unknown" in msg
        msg = refused(inst, ["q.flexion"], "reflex.delay")   # no initial unknown depends on it
        assert "reflex.delay" in msg and "Initialization Mode" in msg
        assert "Real" in refused(inst, ["q.flexion"], "start.equilibrium")   # a Boolean is v_rest
        msg = refused(inst, ["q.flexion"], "q.deviation")   # an output is no known
        assert "q.deviation" in msg
        inst.fmu.exitInitializationMode()
        msg = refused(inst, ["q.flexion"], "a0.FDPI")   # fixed: no known at a communication point
        assert "a0.FDPI" in msg and "communication point" in msg
        msg = refused(inst, ["excitation_effective.FDPI"], "fingertip_force.index.x", seed=[float("nan")])
        assert "not finite" in msg
        if fmi == 2:   # FMI 2.0's Outputs list the inputs only
            assert "strength" in refused(inst, ["force.FDPI"], "strength")
        else:
            assert np.isfinite(inst.directional(["force.FDPI"], "strength")[0])
        # a refused call changes nothing: the instance goes on
        inst.step(0.01)
    finally:
        inst.free()


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_fmus_declare_it_and_pass_fmpys_validator(unzipped, fmi):
    from xml.etree import ElementTree as ET
    path, unzipdir = unzipped[fmi]
    cs = ET.parse(unzipdir / "modelDescription.xml").getroot().find("CoSimulation")
    assert cs.get("providesDirectionalDerivative" if fmi == 2 else "providesDirectionalDerivatives") == "true"
    assert validate_fmu(str(path)) == []
    page = (unzipdir / "documentation" / "index.html").read_text()
    assert f"<h2>Directional derivatives</h2>\n<p>fmi{fmi}GetDirectionalDerivative gives exact" in page


@pytest.mark.parametrize("fmi", (2, 3))
def test_a_directional_derivative_changes_nothing(unzipped, fmi):
    """The same run with directional derivatives asked in Initialization Mode and at every
    communication point gives the same outputs, bit for bit."""
    runs = []
    for asked in (False, True):
        inst = Instance(unzipped[fmi][1], fmi)
        try:
            inst.enter_initialization({"reflex.gain_length": 2.0, "a0.FDPI": 0.05})
            if asked:
                inst.directional(inst.outputs, "a0.FDPI")
            inst.fmu.exitInitializationMode()
            ys = []
            for k in range(20):
                inst.set({"excitation": np.full(len(inst.muscles), 0.1 + 0.01 * (k % 5))})
                if asked:
                    inst.directional(inst.outputs, "excitation.FDPI")
                inst.step(0.01)
                ys.append(inst.outputs_now())
            runs.append(np.array(ys))
        finally:
            inst.free()
    assert np.array_equal(runs[0], runs[1])
