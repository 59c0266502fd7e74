"""The model structure's dependency lists against what both FMUs do, through fmpy as a user
calls them: each input and each parameter is perturbed alone, and every initial unknown
(read in Initialization Mode) and every output (read at a communication point, the state
held) that moves must be declared as depending on it; every declared known moves some
unknown it is declared for, and every unknown with declared knowns moves."""
from __future__ import annotations

from pathlib import Path

import fmpy
import pytest
from fmpy.fmi1 import FMICallException

from handsim.fmu import variables as vtable
from handsim.model import read_model_file

from helpers import CoSimInstance, shared_fmu

MODEL = "hand24"
# a second start: exactly at q0 with some activation, where q0 and the F_max show directly
AT_Q0 = {"start.equilibrium": False}
AT_Q0_ACTIVATION = 0.2
# a communication point with the stretch reflex on and signals in transit
REFLEX_ON = {"reflex.gain_length": 2.0, "reflex.gain_velocity": 0.05, "reflex.gain_force": 0.5}


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory):
    """{fmi: unzipped FMU directory} of hand24's FMI 2.0 and FMI 3.0 FMUs."""
    spec, _ = read_model_file(MODEL)
    out = tmp_path_factory.mktemp("dependencies")
    dirs = {}
    for fmi in (2, 3):
        path = shared_fmu(tmp_path_factory, MODEL, fmi=fmi)
        dirs[fmi] = Path(fmpy.extract(str(path), unzipdir=str(out / f"u{fmi}")))
    return spec, dirs


class Instance(CoSimInstance):
    """helpers.CoSimInstance with the outputs by name."""

    def get_outputs(self) -> dict:
        return dict(zip(self.outputs, self.output_values()))


def declared(md, fmi: int, initial: bool) -> dict[str, set[str]]:
    """{unknown: names of the knowns it is declared to depend on} of InitialUnknowns or Outputs."""
    unknowns = md.initialUnknowns if initial else md.outputs
    return {u.variable.name: {d.name for d in u.dependencies} for u in unknowns}


def perturbed(v, at_communication_point: bool) -> list:
    """The values a known is moved to from its start (each tried alone)."""
    name, start = v.name, v.start
    if v.type == "Boolean":
        return [start != "true"]
    if name == "excitation":                       # FMI 3.0's array
        n = int(v.dimensions[0].start)
        return [[0.4] * n]
    x = float(start)
    # small moves: the start equilibrium is found by Newton's method from q0, and a small
    # change keeps it near the passive one (any change at all must move what depends on it)
    if name.startswith("q0."):                     # inside the widened range
        return [x + 0.02 if x + 0.02 <= float(v.max) else x - 0.02]
    if name.startswith("a0."):
        return [x + 0.05]
    if name.startswith("excitation."):
        return [0.35]
    if name.startswith("fingertip_force."):
        return [0.05]
    if name.startswith("strength"):
        return [1.2]
    if name.startswith("reflex.gain"):             # on, and (at a communication point) off again
        return [REFLEX_ON[name] * 1.5] + ([0.0] if at_communication_point else [])
    if name.startswith("reflex."):
        return [x * 2.0]
    if name.startswith("muscle.srs_"):             # within range; with muscle.srs off no effect at all
        return [x * 2.0]
    if name == "solver.h":
        return [x / 2.0]
    raise AssertionError(f"no perturbation for {name}")


def knowns(inst: Instance, at_communication_point: bool) -> list:
    """Inputs and parameters (at a communication point: the tunable ones, the fixed being frozen)."""
    return [v for v in inst.md.modelVariables
            if v.causality == "input" or (v.causality == "parameter" and
                                          (not at_communication_point or v.variability == "tunable"))]


def changed(before: dict, after: dict) -> set[str]:
    return {n for n in before if after[n] != before[n]}


@pytest.mark.parametrize("fmi", (2, 3))
def test_initial_unknowns_move_only_with_their_declared_knowns(unzipped, fmi):
    spec, dirs = unzipped
    inst = Instance(dirs[fmi], fmi)
    try:
        deps = declared(inst.md, fmi, initial=True)
        muscles = [m["name"] for m in spec["muscles"]]
        a0 = {f"a0.{m}": AT_Q0_ACTIVATION for m in muscles}
        starts = {"equilibrium": {}, "at q0": {**AT_Q0, **a0}}
        moved_pairs: set[tuple[str, str]] = set()
        wrong, unsolved, solved = [], [], set()
        for label, base in starts.items():
            inst.enter_initialization(base)
            y0 = inst.get_outputs()
            for v in knowns(inst, False):
                for value in perturbed(v, False):
                    inst.enter_initialization({**base, v.name: value})
                    try:
                        y = inst.get_outputs()
                    except FMICallException:   # no start equilibrium from there: tried at the other start
                        unsolved.append(v.name)
                        continue
                    solved.add(v.name)
                    for u in changed(y0, y):
                        moved_pairs.add((u, v.name))
                        if v.name not in deps[u]:
                            wrong.append(f"{label}: {u} moved with {v.name} = {value}, not declared")
        assert not wrong, "\n".join(wrong[:20])
        # a known whose perturbed start has no equilibrium near the passive one is checked at
        # the other start, exactly at q0, which always has one
        assert set(unsolved) <= solved, sorted(set(unsolved) - solved)
        # the converse: every declared known moves something it is declared for, and every
        # unknown declared to depend on something moves
        pairs = {(u, k) for u, ks in deps.items() for k in ks}
        idle_knowns = {k for _, k in pairs} - {k for _, k in moved_pairs}
        no_start = sorted(idle_knowns & set(unsolved))
        assert not idle_knowns, (f"declared knowns that moved nothing: {sorted(idle_knowns)}"
                                 + (f" (of these, no start equilibrium was found with {no_start})" if no_start else ""))
        idle = {u for u, ks in deps.items() if ks} - {u for u, _ in moved_pairs}
        assert not idle, f"unknowns declared dependent that never moved: {sorted(idle)}"
        # the case: F_max doubled, the tension at q0 doubles (active force at a0 = 0.5
        # scales with F_max; only the parallel element's physical stiffness floor does not)
        tension = {}
        for strength in (1.0, 2.0):
            inst.enter_initialization({**AT_Q0, "a0.FDPI": 0.5, "strength": strength})
            tension[strength] = inst.get_outputs()["force.FDPI"]
        f_max = next(m["f_max"] for m in spec["muscles"] if m["name"] == "FDPI")
        assert tension[1.0] > 0.4 * f_max and tension[2.0] == pytest.approx(2.0 * tension[1.0], rel=1e-3)
        assert {"strength", "strength.FDPI"} <= deps[f"q.{spec['dofs'][0]['name']}"]
        assert {"strength", "strength.FDPI", "gravity"} <= deps["force.FDPI"]
    finally:
        inst.free()


@pytest.mark.parametrize("fmi", (2, 3))
def test_outputs_move_only_with_their_declared_knowns(unzipped, fmi):
    """At a communication point (the reflex on, signals in transit): an input or a tunable
    parameter set, the outputs read before any step. FMI 2.0's Outputs list inputs only (its
    knowns there); what the parameters move is checked against the table's FMI 3.0 rule."""
    spec, dirs = unzipped
    inst = Instance(dirs[fmi], fmi)
    table = vtable.variables(spec)
    by_name = {w.name: w for w in table}
    try:
        deps = declared(inst.md, fmi, initial=False)
        if fmi == 2:   # the parameters' dependencies, which FMI 2.0 does not list
            for u in deps:
                deps[u] = deps[u] | {w.name for w in vtable.output_dependency_variables(spec, by_name[u], True, table)
                                     if w.causality == "parameter"}
        muscles = [m["name"] for m in spec["muscles"]]
        u = [0.1 + 0.02 * (k % 3) for k in range(len(muscles))]
        moved_pairs, wrong = set(), []
        # one reflex gain on at a time: switching the last one off takes the signal in transit out
        for gain, g in REFLEX_ON.items():
            inst.enter_initialization({gain: g})
            inst.fmu.exitInitializationMode()
            inst.set({"excitation": u} if fmi == 3 else {f"excitation.{m}": x for m, x in zip(muscles, u)})
            for _ in range(10):
                inst.step(0.01)
            state = inst.fmu.getFMUState() if fmi == 3 else inst.fmu.getFMUstate()
            restore = inst.fmu.setFMUState if fmi == 3 else inst.fmu.setFMUstate
            y0 = inst.get_outputs()
            for v in knowns(inst, True):
                for value in perturbed(v, True):
                    restore(state)
                    inst.set({v.name: value})
                    for out in changed(y0, inst.get_outputs()):
                        moved_pairs.add((out, v.name))
                        if v.name not in deps[out]:
                            wrong.append(f"{gain} on: {out} moved with {v.name} = {value}, not declared")
            restore(state)
            assert inst.get_outputs() == y0
            (inst.fmu.freeFMUState if fmi == 3 else inst.fmu.freeFMUstate)(state)
        assert not wrong, "\n".join(wrong[:20])
        pairs = {(o, k) for o, ks in deps.items() for k in ks}
        assert moved_pairs <= pairs
        idle_knowns = {k for _, k in pairs} - {k for _, k in moved_pairs}
        assert not idle_knowns, f"declared knowns that moved nothing: {sorted(idle_knowns)}"
        idle = {o for o, ks in deps.items() if ks} - {o for o, _ in moved_pairs}
        assert not idle, f"outputs declared dependent that never moved: {sorted(idle)}"
    finally:
        inst.free()
