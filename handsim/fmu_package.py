"""Build the FMI 2.0 Co-Simulation FMU of a model: ``build/HandSim.fmu`` (with ``--fmi 3``
the FMI 3.0 one, ``build/HandSim-fmi3.fmu``, from the same table: handsim.fmi3_description).

    handsim fmu [--model hand37] [--output PATH] [--fmi 3]   (also python -m handsim.fmu_package,
                                                              and python build_fmu.py)

From the model JSON this generates the C parameter tables (``hs_tables.c``, by
:mod:`handsim.codegen`), a small configuration header for the FMI glue
(``hs_fmu_config.h``: sizes, names and the value-reference layout) and
``modelDescription.xml``; it compiles the core with the glue (``fmu_src/fmi2_hand.c``)
into ``binaries/<platform>/HandSim.so`` and zips all of it, with every C file needed to
rebuild the binary elsewhere under ``sources/``.

The variable list (:func:`variables`) is the single source of the value references: the
XML and the C header are both written from it.

Choices:
- Each model has its own modelIdentifier (:func:`model_identifier`): ``HandSim`` for
  hand24, ``HandSim<N>`` for any other spec, N being its muscle count (``HandSim37`` for
  hand37). It names the binary (``HandSim37.so``) and the default output
  (``build/HandSim37.fmu``), so two models' FMUs can be loaded into one process by a master
  that keeps one library per modelIdentifier. Besides, the binary exports only the fmi2*
  functions (the core is hidden: see hs_core.h).
- ``platforms``: None compiles for this machine with its C compiler; a list of
  :mod:`handsim.platforms` entries cross-compiles one binary per platform with zig.
- The FMI headers are those of the installed fmpy (``fmpy/c-code``); they are copied
  into ``sources/`` so that the sources build on their own.
"""
from __future__ import annotations

import argparse
import importlib.metadata
import importlib.resources
import math
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from xml.etree import ElementTree as ET

from . import codegen, limits
from . import compile as c_compile
from .limits import c_string
from .layout import BUILD_DIR, FMU_SRC, REPO_DIR
from .model import ModelFileError, read_model_file

MODEL_IDENTIFIER = "HandSim"
AUTHOR = "the handsim developers"
LICENSE = "Apache-2.0"
COPYRIGHT = "handsim; model data from myo-sim (Apache-2.0) and the cited sources in the model file"
CITATION = ("D. Blana, E. K. Chadwick, A. J. van den Bogert, W. M. Murray: Real-time simulation of hand motion "
            "for prosthesis control. Computer Methods in Biomechanics and Biomedical Engineering, 2017")
DEFAULT_MODEL = "hand24"
GLUE_SOURCE = "fmi2_hand.c"
GLUE_HEADERS = ("hs_fmu_instance.h",)   # the instance, its states and state fields (any FMI version)
CONFIG_HEADER = "hs_fmu_config.h"
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
MAX_SOLVER_H = 0.05          # s: the largest internal step the FMU accepts
STRENGTH_RANGE = (0.01, 10.0)  # strength factors: from all but paralysed to beyond any training
Q0_MARGIN = 0.1             # rad: a start angle may lie this far outside its joint's range, where the
                            # range's limit spring acts (500 N m/rad^2 x 0.1^2 = 5 N m: no equilibrium lies further)
MIN_SOLVER_H = 1e-5          # s: the smallest (100 000 steps per simulated second, still ~1x real time)
TIME_TOLERANCE = 1e-9        # relative: doStep's time must match the FMU's within this
MAX_INTERNAL_STEPS = 100_000    # per doStep (about 1.5 s of CPU): a longer doStep is refused, it would hang the master
DEG_PER_RAD = 180.0 / math.pi
# log categories, in the order of their bits in the glue; logAll switches all of them
LOG_CATEGORIES = (
    ("logEvents", "life cycle: instantiation, initialization, reset, termination, FMU states"),
    ("logStatusWarning", "calls that returned fmi2Warning (e.g. an excitation clamped to [0, 1])"),
    ("logStatusDiscard", "doSteps that returned fmi2Discard (a diverged step, rolled back to the last good point)"),
    ("logStatusError", "calls that returned fmi2Error; always reported when a logger is given"),
    ("logDebug", "per-call details (doStep sizes, values set); off unless enabled by fmi2SetDebugLogging"),
)
LOG_ALL = ("logAll", "all of the above")
QUATERNION = ("w", "x", "y", "z")


class FMUBuildError(RuntimeError):
    """The FMU cannot be built (missing FMI headers, bad spec, ...)."""


@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable; ``vr`` is its value reference, unique over all types."""

    name: str
    vr: int
    type: str                    # "Real" or "Boolean"
    causality: str
    variability: str
    description: str
    initial: str | None = None
    start: float | bool | None = None
    unit: str | None = None
    display_unit: str | None = None
    min: float | None = None
    max: float | None = None
    group: str = ""              # block name in the value-reference layout
    index: int = 0               # index within its block (DoF, muscle, or tip*3+axis)


def fmi_headers_dir(headers=FMI_HEADERS) -> Path:
    """fmpy's copy of the FMI headers (``fmpy/c-code``; FMI 2.0's and 3.0's)."""
    try:
        path = Path(str(importlib.resources.files("fmpy") / "c-code"))
    except ModuleNotFoundError:
        raise FMUBuildError("fmpy is not installed: it provides the FMI headers (pip install fmpy)") from None
    missing = [h for h in headers if not (path / h).is_file()]
    if missing:
        raise FMUBuildError(f"the installed fmpy lacks the FMI headers {', '.join(missing)} in {path}")
    return path


def model_identifier(spec: dict) -> str:
    """HandSim for hand24, HandSim<number of muscles> otherwise; a variant with passive
    structures (handsim.structures) appends them: HandSim_orl_ligaments, HandSim37_orl."""
    parts = [k for k in spec.get("structures", {}) if k not in ("base", "data")]
    base = spec.get("structures", {}).get("base", spec["name"])
    ident = MODEL_IDENTIFIER if base == DEFAULT_MODEL else f"{MODEL_IDENTIFIER}{len(spec['muscles'])}"
    return "_".join([ident, *parts])


def default_output(spec: dict, fmi: int = 2) -> Path:
    """build/<modelIdentifier>.fmu: build/HandSim.fmu for hand24, build/HandSim37.fmu for hand37;
    the FMI 3.0 FMUs build/HandSim-fmi3.fmu, build/HandSim37-fmi3.fmu."""
    return BUILD_DIR / f"{model_identifier(spec)}{'-fmi3' if fmi == 3 else ''}.fmu"


def _real(v) -> str:
    return repr(float(v))


def variables(spec: dict) -> list[Variable]:
    """All variables of the FMU in value-reference order (vr = position in the list).

    Blocks: solver.h, gravity, solver.subdivide, start.equilibrium, q0.<dof>, a0.<muscle>, excitation.<muscle>, fingertip_force.<tip>.<axis>,
    q.<dof>, qd.<dof>, activation.<muscle>, force.<muscle>."""
    dofs = [d["name"] for d in spec["dofs"]]
    muscles = [m["name"] for m in spec["muscles"]]
    q_start = codegen.start_posture(spec)
    out: list[Variable] = []

    def add(**kw):
        out.append(Variable(vr=len(out), **kw))

    add(name="solver.h", type="Real", causality="parameter", variability="fixed", initial="exact",
        start=codegen.solver_step(spec), unit="s", min=MIN_SOLVER_H, max=MAX_SOLVER_H, group="solver_h",
        description="internal step of the linearised backward-Euler (Rosenbrock) stepper; "
                    f"each doStep takes ceil(H / solver.h) equal steps ({MIN_SOLVER_H:g} s <= solver.h <= "
                    f"{MAX_SOLVER_H} s)")
    add(name="gravity", type="Boolean", causality="parameter", variability="fixed", initial="exact",
        start=True, group="gravity", description="gravity acts on the hand")
    add(name="solver.subdivide", type="Boolean", causality="parameter", variability="fixed", initial="exact",
        start=True, group="subdivide",
        description=f"redo an internal step as two half steps (up to {limits.FMU_HALVINGS} levels) when it would "
                    f"move a joint by more than {limits.SPLIT_DQ:g} rad; false: the paper's plain fixed step")
    add(name="start.equilibrium", type="Boolean", causality="parameter", variability="fixed", initial="exact",
        start=True, group="start_eq",
        description="true: start at the static equilibrium (zero velocities, muscles and joint moments "
                    "balanced, activations a0) found by Newton's method from the guess q0: with a0 = 0 the "
                    "passive equilibrium, unstable as the forearm points up; q0 itself when it already is an "
                    "equilibrium with a0 (an active equilibrium); false: start exactly at q0 (muscles balanced, "
                    "joint moments not)")
    for j, d in enumerate(spec["dofs"]):
        name = d["name"]
        add(name=f"q0.{name}", type="Real", causality="parameter", variability="fixed", initial="exact",
            start=q_start[j], unit="rad", display_unit="deg", min=d["range"][0] - Q0_MARGIN,
            max=d["range"][1] + Q0_MARGIN, group="q0", index=j,
            description=f"start angle of {name}, within its range (widened by {Q0_MARGIN:g} rad, where the "
                        "range's limit spring acts): the guess from which the start equilibrium is found, or "
                        "the start angle itself with start.equilibrium = false")
    for i, name in enumerate(muscles):
        add(name=f"a0.{name}", type="Real", causality="parameter", variability="fixed", initial="exact",
            start=0.0, unit="1", min=0.0, max=1.0, group="a0", index=i,
            description=f"start activation of {name}: the FMU starts at rest with these activations, "
                        "every muscle balanced (with the excitations set to the same values and q0 an active "
                        "equilibrium, exactly there)")
    for i, name in enumerate(muscles):
        add(name=f"excitation.{name}", type="Real", causality="input", variability="continuous",
            start=0.0, unit="1", min=0.0, max=1.0, group="excitation", index=i,
            description=f"neural excitation of {name} (0..1; values outside are clamped, with one warning "
                        "until the value changes)")
    for t, tip in enumerate(limits.FINGERTIPS):
        for a, axis in enumerate(limits.AXES):
            add(name=f"fingertip_force.{tip}.{axis}", type="Real", causality="input", variability="continuous",
                start=0.0, unit="N", group="tip_force", index=3 * t + a,
                description=f"external force on the {tip} tip, {axis} component, base (forearm) frame")
    for j, name in enumerate(dofs):
        add(name=f"q.{name}", type="Real", causality="output", variability="continuous", initial="calculated",
            unit="rad", display_unit="deg", group="q", index=j, description=f"angle of {name}")
    for j, name in enumerate(dofs):
        add(name=f"qd.{name}", type="Real", causality="output", variability="continuous", initial="calculated",
            unit="rad/s", display_unit="deg/s", group="qd", index=j, description=f"angular velocity of {name}")
    for i, name in enumerate(muscles):
        add(name=f"activation.{name}", type="Real", causality="output", variability="continuous",
            initial="calculated", unit="1", group="activation", index=i,
            description=f"activation of {name} (eq 3); nominally 0..1, the linearised step can pass a bound "
                        "briefly after a sudden change of the excitation")
    for i, name in enumerate(muscles):
        add(name=f"force.{name}", type="Real", causality="output", variability="continuous",
            initial="calculated", unit="N", group="force", index=i,
            description=f"tendon tension of {name}, N, always > 0 (a slack tendon's tends to 0 from above: "
                        "it never pushes): F_max times the series-element force")
    # the fingertips, for a contact or environment model to compute fingertip_force from
    where = ("the point where fingertip_force.{tip} acts (the far end of the distal phalanx), base (forearm) "
             "frame: x anterior, y to the subject's left, z up the forearm")
    for t, tip in enumerate(limits.FINGERTIPS):
        for a, axis in enumerate(limits.AXES):
            add(name=f"fingertip.{tip}.{axis}", type="Real", causality="output", variability="continuous",
                initial="calculated", unit="m", group="tip_pos", index=3 * t + a,
                description=f"{axis} of " + where.format(tip=tip))
    for t, tip in enumerate(limits.FINGERTIPS):
        for a, axis in enumerate(limits.AXES):
            add(name=f"fingertip_velocity.{tip}.{axis}", type="Real", causality="output", variability="continuous",
                initial="calculated", unit="m/s", group="tip_vel", index=3 * t + a,
                description=f"{axis} velocity of " + where.format(tip=tip))
    for t, tip in enumerate(limits.FINGERTIPS):
        for c, comp in enumerate(QUATERNION):
            add(name=f"fingertip_orientation.{tip}.{comp}", type="Real", causality="output",
                variability="continuous", initial="calculated", unit="1", group="tip_quat", index=4 * t + c,
                description=f"{comp} of the unit quaternion (w, x, y, z; w >= 0) turning the base frame into the "
                            f"{tip}'s distal link frame (its fingertip point is fixed in that frame)")
    # subject-specific strength, the commonest change in EMG-driven models; tunable: a master may
    # change it between steps (fatigue, a training effect)
    lo, hi = STRENGTH_RANGE
    add(name="strength", type="Real", causality="parameter", variability="tunable", start=1.0, unit="1",
        min=lo, max=hi, group="strength_all",
        description="factor on every muscle's F_max (times its own strength.<MUSCLE>); 1: the model's F_max")
    for i, name in enumerate(muscles):
        add(name=f"strength.{name}", type="Real", causality="parameter", variability="tunable", start=1.0,
            unit="1", min=lo, max=hi, group="strength", index=i,
            description=f"factor on {name}'s F_max (times the global strength); 1: the model's F_max")
    # stretch reflexes (hs_reflex.c), off with every gain 0; tunable: a master may switch them on,
    # off or retune them between steps (the reflex states start from the state of that moment)
    for k, (name, start, lo, hi, unit, text) in enumerate(limits.REFLEX_PARAMETERS):
        add(name=f"reflex.{name}", type="Real", causality="parameter", variability="tunable", start=start,
            unit=unit, min=lo, max=hi, group="reflex", index=k,
            description=f"stretch reflex of every muscle: {text}" +
                        ("; all gains 0 (the default): no reflex, the plain model" if name.startswith("gain") else ""))
    for i, name in enumerate(muscles):
        add(name=f"excitation_effective.{name}", type="Real", causality="output", variability="continuous",
            initial="calculated", unit="1", group="ueff", index=i,
            description=f"the excitation {name} receives: excitation.{name} plus its stretch reflex's signal "
                        "arriving now, saturated smoothly outside [0, 1] (reflex.*); excitation.{name} itself "
                        "with the reflex off".replace("{name}", name))
    return out


def block_starts(spec: dict) -> dict[str, int]:
    """First value reference of each block, and 'end' (one past the last)."""
    starts: dict[str, int] = {}
    vs = variables(spec)
    for v in vs:
        starts.setdefault(v.group, v.vr)
    starts["end"] = len(vs)
    return starts


def _initial_dependencies(spec: dict, v: Variable, index_of: dict[str, int]) -> str:
    """Which knowns an output depends on at initialization.  The start state is the static
    equilibrium found from q0 (start.equilibrium) with activations a0, under gravity and the
    fingertip forces: every angle and force depends on all of them."""
    dofs = [d["name"] for d in spec["dofs"]]
    muscles = [m["name"] for m in spec["muscles"]]
    if v.group in ("q", "force", "tip_pos", "tip_quat"):
        names = (["gravity", "start.equilibrium"] + [f"q0.{d}" for d in dofs] + [f"a0.{m}" for m in muscles]
                 + [f"fingertip_force.{t}.{a}" for t in limits.FINGERTIPS for a in limits.AXES])
        return " ".join(str(index_of[n]) for n in sorted(names, key=index_of.get))
    if v.group == "activation":
        return str(index_of[f"a0.{muscles[v.index]}"])
    if v.group == "ueff":      # its own excitation (nothing of the reflex in transit at the start)
        return str(index_of[f"excitation.{muscles[v.index]}"])
    return ""   # velocities start at zero


def _description(spec: dict) -> str:
    nq, nm = len(spec["dofs"]), len(spec["muscles"])
    dof_note = (" (the paper's model has 23: it adds a coupled CMC 4/5 flexion that MyoHand lacks)"
                if nq == 22 else "")
    return (f"Musculoskeletal hand model {spec['name']} (after Blana et al. 2017): {nq} DoF{dof_note}, "
            f"{nm} Hill-type muscles driven by excitations, stepped by a linearised backward-Euler "
            "(Rosenbrock) method with exact Jacobians")


def package_version() -> str:
    try:
        return importlib.metadata.version("handsim")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def generation_time() -> str:
    """When the FMU's sources were made, reproducibly: SOURCE_DATE_EPOCH if set, else the
    time of the repository's last commit, else now (UTC, ISO 8601)."""
    stamp = os.environ.get("SOURCE_DATE_EPOCH")
    if not stamp:
        try:
            stamp = subprocess.run(["git", "-C", str(REPO_DIR), "log", "-1", "--format=%ct"], capture_output=True,
                                   text=True, timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            stamp = ""
    t = datetime.fromtimestamp(int(stamp), timezone.utc) if stamp.isdigit() else datetime.now(timezone.utc)
    return t.strftime("%Y-%m-%dT%H:%M:%SZ")


def model_description(spec: dict) -> str:
    """The modelDescription.xml of the model's FMU."""
    guid = codegen.model_guid(spec)
    vs = variables(spec)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": spec["name"],
        "guid": guid,
        "description": _description(spec),
        "author": AUTHOR,
        "version": package_version(),
        "copyright": COPYRIGHT,
        "license": LICENSE,
        "generationTool": "handsim",
        "generationDateAndTime": generation_time(),
        "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0",
    })
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier(spec),
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false",
    })
    files = ET.SubElement(cs, "SourceFiles")
    for name in c_sources():
        ET.SubElement(files, "File", {"name": name})

    units = ET.SubElement(root, "UnitDefinitions")
    rad = ET.SubElement(units, "Unit", {"name": "rad"})
    ET.SubElement(rad, "BaseUnit", {"rad": "1"})
    ET.SubElement(rad, "DisplayUnit", {"name": "deg", "factor": _real(DEG_PER_RAD)})
    rads = ET.SubElement(units, "Unit", {"name": "rad/s"})
    ET.SubElement(rads, "BaseUnit", {"s": "-1", "rad": "1"})
    ET.SubElement(rads, "DisplayUnit", {"name": "deg/s", "factor": _real(DEG_PER_RAD)})
    newton = ET.SubElement(units, "Unit", {"name": "N"})
    ET.SubElement(newton, "BaseUnit", {"kg": "1", "m": "1", "s": "-2"})
    sec = ET.SubElement(units, "Unit", {"name": "s"})
    ET.SubElement(sec, "BaseUnit", {"s": "1"})
    metre = ET.SubElement(units, "Unit", {"name": "m"})
    ET.SubElement(metre, "BaseUnit", {"m": "1"})
    mps = ET.SubElement(units, "Unit", {"name": "m/s"})
    ET.SubElement(mps, "BaseUnit", {"m": "1", "s": "-1"})
    one = ET.SubElement(units, "Unit", {"name": "1"})     # dimensionless: excitations, activations
    ET.SubElement(one, "BaseUnit")

    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES + (LOG_ALL,):
        ET.SubElement(cats, "Category", {"name": name, "description": text})

    ET.SubElement(root, "DefaultExperiment", {
        "startTime": "0.0", "stopTime": "4.0", "stepSize": _real(codegen.solver_step(spec)),
    })

    mv = ET.SubElement(root, "ModelVariables")
    for v in vs:
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.initial:
            attrs["initial"] = v.initial
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        tattrs: dict[str, str] = {}
        if v.type == "Real":
            if v.unit:
                tattrs["unit"] = v.unit
            if v.display_unit:
                tattrs["displayUnit"] = v.display_unit
            if v.min is not None:
                tattrs["min"] = _real(v.min)
            if v.max is not None:
                tattrs["max"] = _real(v.max)
            if v.start is not None:
                tattrs["start"] = _real(v.start)
        elif v.start is not None:
            tattrs["start"] = "true" if v.start else "false"
        ET.SubElement(sv, v.type, tattrs)

    index_of = {v.name: v.vr + 1 for v in vs}   # ScalarVariable index is 1-based
    ms = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(ms, "Outputs")
    initial = ET.SubElement(ms, "InitialUnknowns")
    for v in vs:
        if v.causality != "output":
            continue
        # outputs are functions of the state: no direct dependency on any input, except the
        # effective excitation on its own excitation (direct feedthrough)
        direct = str(index_of[f"excitation.{v.name.split('.', 1)[1]}"]) if v.group == "ueff" else ""
        ET.SubElement(outputs, "Unknown", {"index": str(index_of[v.name]), "dependencies": direct})
        ET.SubElement(initial, "Unknown", {"index": str(index_of[v.name]),
                                           "dependencies": _initial_dependencies(spec, v, index_of)})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


FRAMES_TEXT = ("All vectors are in the base (forearm) frame: origin at the wrist joint centre, x anterior "
               "(palm side), y to the subject's left, z up along the forearm, which is held upright (50 deg "
               "humeral elevation, 130 deg elbow flexion). Angles follow each joint's axis, right-handed; "
               "positive flexion flexes.")


def documentation_html(spec: dict, fmi: int = 2) -> str:
    """documentation/index.html: what the FMU is, its variables with units and ranges, the
    frames, the solver parameters and the citation (from the same variable list as the XML;
    for FMI 3.0 that list's FMI 3.0 form, handsim.fmi3_description)."""
    from html import escape as e

    def cell(v):
        if isinstance(v, tuple):   # an FMI 3.0 array's start: one value when all are equal
            v = v[0] if len(set(v)) == 1 else " ".join(map(str, v))
        return "" if v is None else e(str(v))

    if fmi == 3:
        from . import fmi3_description
        table = fmi3_description.variables(spec)
        kind = lambda v: v.type + ("" if v.size is None else f"[{v.size}]")  # noqa: E731
        version = f"FMI 3.0 co-simulation; instantiation token <code>{e(codegen.model_guid(spec))}</code>"
        discard = "fmi3Discard with the state back at the last good communication point (lastSuccessfulTime)"
    else:
        table = variables(spec)
        kind = lambda v: v.type  # noqa: E731
        version = f"FMI 2.0 co-simulation; GUID <code>{e(codegen.model_guid(spec))}</code>"
        discard = "fmi2Discard with the state back at the last good communication point (fmi2LastSuccessfulTime)"
    rows = "\n".join(
        f"<tr><td><code>{e(v.name)}</code></td><td>{v.causality}</td><td>{kind(v)}</td><td>{cell(v.unit)}</td>"
        f"<td>{cell(v.min)}</td><td>{cell(v.max)}</td><td>{cell(v.start)}</td>"
        f"<td>{e(v.description.replace('fmi2', 'fmi3') if fmi == 3 else v.description)}</td></tr>"
        for v in table)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(spec['name'])}: the HandSim FMU</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}td,th{{border:1px solid #ccc;padding:2px 6px;
vertical-align:top}}table{{border-collapse:collapse}}</style></head><body>
<h1>HandSim: {e(spec['name'])}</h1>
<p>{e(_description(spec))}.</p>
<p>{version}; version {e(package_version())};
licence {LICENSE}.</p>
<h2>Stepping</h2>
<p>A doStep of length H takes ceil(H / solver.h) equal internal steps of the linearised backward-Euler
(Rosenbrock) method (the paper's eq. 7); inputs are held over the step. A step that diverges returns
{discard}: restore a
saved FMU state and retry with a smaller communication step. With solver.subdivide a step that would move
a joint by more than {limits.SPLIT_DQ:g} rad is redone as halves, up to {limits.FMU_HALVINGS} levels.</p>
<h2>Frames</h2>
<p>{e(FRAMES_TEXT)}</p>
<h2>Variables</h2>
<table><tr><th>name</th><th>causality</th><th>type</th><th>unit</th><th>min</th><th>max</th><th>start</th>
<th>description</th></tr>
{rows}
</table>
<h2>Citation</h2>
<p>{e(CITATION)}.</p>
</body></html>
"""


def config_header(spec: dict, starts: dict[str, int] | None = None) -> str:
    """hs_fmu_config.h: the facts the FMI glue needs about this spec, from the same
    variable list as the XML. `starts`: another value-reference layout (FMI 3.0's, with
    its time variable: handsim.fmi3_description), default this table's."""
    starts = block_starts(spec) if starts is None else starts
    nq, nm = len(spec["dofs"]), len(spec["muscles"])
    lines = [
        "/* Generated from the model JSON by handsim.fmu_package: do not edit.",
        " * Sizes, names and the value-reference layout of this FMU's variables, written from",
        " * the same list as modelDescription.xml. */",
        "#ifndef HS_FMU_CONFIG_H",
        "#define HS_FMU_CONFIG_H",
        "",
        f"#define HS_FMU_MODEL_NAME {c_string(spec['name'])}",
        f"#define HS_FMU_GUID {c_string(codegen.model_guid(spec))}",
        f"#define HS_FMU_NQ {nq}",
        f"#define HS_FMU_NMUS {nm}",
        f"#define HS_FMU_NX {2 * nq + 2 * nm}",
        f"#define HS_FMU_NXR (HS_FMU_NX + (HS_REFLEX_STAGES + 2) * HS_FMU_NMUS)  /* with the reflex states */",
        f"#define HS_FMU_MAX_SOLVER_H {_real(MAX_SOLVER_H)}",
        f"#define HS_FMU_MIN_SOLVER_H {_real(MIN_SOLVER_H)}",
        f"#define HS_FMU_Q0_MARGIN {_real(Q0_MARGIN)}",
        f"#define HS_FMU_MIN_STRENGTH {_real(STRENGTH_RANGE[0])}",
        f"#define HS_FMU_MAX_STRENGTH {_real(STRENGTH_RANGE[1])}",
        f"#define HS_FMU_TIME_TOLERANCE {_real(TIME_TOLERANCE)}",
        f"#define HS_FMU_MAX_INTERNAL_STEPS {_real(MAX_INTERNAL_STEPS)}",
        "",
        "/* value references: one block per variable group */",
    ]
    for group in (("time",) if "time" in starts else ()) + ("solver_h", "gravity", "subdivide", "start_eq", "q0", "a0", "excitation", "tip_force", "q", "qd",
                  "activation", "force", "tip_pos", "tip_vel", "tip_quat", "strength_all", "strength", "reflex", "ueff", "end"):
        lines.append(f"#define HS_FMU_VR_{group.upper()} {starts[group]}")
    lines += ["", "static const char *const hs_fmu_dof_names[HS_FMU_NQ] = {"]
    lines += [f"    {c_string(d['name'])}," for d in spec["dofs"]]
    lines += ["};", "static const char *const hs_fmu_muscle_names[HS_FMU_NMUS] = {"]
    lines += [f"    {c_string(m['name'])}," for m in spec["muscles"]]
    lines += ["};", f"static const char *const hs_fmu_tip_names[{len(limits.FINGERTIPS)}] = {{"]
    lines += [f"    {c_string(t)}," for t in limits.FINGERTIPS]
    lines += ["};", f"static const char hs_fmu_axis_names[] = {c_string(''.join(limits.AXES))};", ""]
    lines += [f"#define HS_FMU_NLOG {len(LOG_CATEGORIES)}",
              "static const char *const hs_fmu_log_names[HS_FMU_NLOG] = {"]
    lines += [f"    {c_string(name)}," for name, _ in LOG_CATEGORIES]
    lines += ["};", f"#define HS_FMU_LOG_ALL {c_string(LOG_ALL[0])}", "", "#endif", ""]
    return "\n".join(lines)


def c_sources() -> list[str]:
    """The C files compiled into the FMU, as listed in <SourceFiles>."""
    return [GLUE_SOURCE, *c_compile.CORE_SOURCES, c_compile.TABLES_FILE]


def write_sources(spec: dict, directory: Path, source_dir: Path = FMU_SRC, fmi: int = 2) -> list[Path]:
    """Write every file needed to compile the FMU (FMI 2.0 or 3.0) into `directory`;
    returns the C files."""
    from . import fmi3_description as fmi3
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    source_dir = Path(source_dir)
    glue, fmi_headers = (fmi3.GLUE_SOURCE, fmi3.FMI_HEADERS) if fmi == 3 else (GLUE_SOURCE, FMI_HEADERS)
    for name in (glue, *GLUE_HEADERS, *c_compile.CORE_SOURCES, *c_compile.CORE_HEADERS):
        src = source_dir / name
        if not src.is_file():
            raise FMUBuildError(f"source file {src} is missing")
        shutil.copyfile(src, directory / name)
    headers = fmi_headers_dir(fmi_headers)
    for name in fmi_headers:
        shutil.copyfile(headers / name, directory / name)
    c_compile.write_tables(spec, directory)
    if fmi == 3:
        (directory / CONFIG_HEADER).write_text(fmi3.config_header(spec))
        (directory / "buildDescription.xml").write_text(fmi3.build_description(spec), encoding="utf-8")
        return [directory / name for name in fmi3.c_sources()]
    (directory / CONFIG_HEADER).write_text(config_header(spec))
    return [directory / name for name in c_sources()]


def binary_dir(fmi: int = 2) -> str:
    """The platform folder of this machine: FMI 2.0's (linux64, darwin64, win64) or FMI 3.0's
    platform tuple (x86_64-linux, aarch64-darwin, ...)."""
    import fmpy
    return fmpy.platform_tuple if fmi == 3 else fmpy.platform


def binary_name(identifier: str = MODEL_IDENTIFIER) -> str:
    import fmpy
    return identifier + fmpy.sharedLibraryExtension


@dataclass(frozen=True)
class BuildResult:
    path: Path
    model_name: str
    model_file: Path | None
    guid: str
    nq: int
    nmus: int
    n_variables: int
    binary: str           # path inside the FMU (the first, when there are several)
    sources: tuple[str, ...]
    model_identifier: str = MODEL_IDENTIFIER
    binaries: tuple[str, ...] = ()
    fmi: int = 2

    def summary(self) -> str:
        return (f"wrote {self.path}\n"
                f"  model {self.model_name} ({self.model_file}): {self.nq} DoF, {self.nmus} muscles, "
                f"{self.n_variables} variables\n"
                f"  FMI {self.fmi}.0 co-simulation, modelIdentifier {self.model_identifier}, "
                f"{'instantiation token' if self.fmi == 3 else 'GUID'} {self.guid}\n"
                f"  {', '.join(self.binaries or (self.binary,))}, modelDescription.xml, "
                f"sources/ ({', '.join(self.sources)} and headers)")


def build_fmu(name: str | Path = DEFAULT_MODEL, output: str | Path | None = None,
              source_dir: str | Path = FMU_SRC, platforms=None, fmi: int = 2) -> BuildResult:
    """Generate, compile and zip the FMU of the model `name` (a name in handsim/data or a
    JSON path); see package_fmu."""
    spec, model_file = read_model_file(name)
    return package_fmu(spec, output, source_dir, platforms, model_file, fmi=fmi)


FMI_VERSIONS = (2, 3)


def package_fmu(spec: dict, output: str | Path | None = None, source_dir: str | Path = FMU_SRC, platforms=None,
                model_file: Path | None = None, fmi: int = 2) -> BuildResult:
    """Generate, compile and zip the FMU of a model spec (the model file's dict). The FMU
    is written atomically: if anything fails (the compiler's error is raised as
    c_compile.CompileError), nothing is written and an existing file at `output` is left as
    it was. `platforms`: None for this machine's binary, built with its C compiler; else a
    list of handsim.platforms.Platform, each cross-compiled with zig. `fmi`: 2 for FMI 2.0,
    3 for FMI 3.0 (the glue fmi3_hand.c, the description of handsim.fmi3_description)."""
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"fmi = {fmi!r}: this FMU is built for FMI 2 or 3")
    codegen.check_limits(spec)
    output = Path(output) if output is not None else default_output(spec, fmi)
    guid = codegen.model_guid(spec)
    ident = model_identifier(spec)
    if platforms is not None:
        from . import platforms as cross
        cross.check_distinct(platforms)
        cross.check_fmi_version(platforms, fmi)
    with tempfile.TemporaryDirectory(prefix="handsim-fmu-") as tmp:
        root = Path(tmp)
        sources = write_sources(spec, root / "sources", Path(source_dir), fmi)
        if platforms is None:
            binaries = [f"binaries/{binary_dir(fmi)}/{binary_name(ident)}"]
            c_compile.compile_shared(sources, root / binaries[0], [root / "sources"])
        else:
            binaries = [p.binary_path(ident) for p in platforms]
            for p, binary in zip(platforms, binaries):
                cross.compile_shared(p, sources, root / binary, [root / "sources"])
        binary = binaries[0]
        if fmi == 3:
            from . import fmi3_description
            description = fmi3_description.model_description(spec)
        else:
            description = model_description(spec)
        (root / "modelDescription.xml").write_text(description, encoding="utf-8")
        (root / "documentation").mkdir()
        (root / "documentation" / "index.html").write_text(documentation_html(spec, fmi), encoding="utf-8")
        _zip_atomic(root, output)
    n_variables = len(fmi3_description.variables(spec)) if fmi == 3 else len(variables(spec))
    return BuildResult(path=output, model_name=spec["name"], model_file=model_file, guid=guid,
                       nq=len(spec["dofs"]), nmus=len(spec["muscles"]), n_variables=n_variables,
                       binary=binary, sources=tuple(s.name for s in sources), model_identifier=ident,
                       binaries=tuple(binaries), fmi=fmi)


def _zip_atomic(root: Path, output: Path) -> None:
    output.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".fmu.tmp", dir=output.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            files = sorted(p for p in root.rglob("*") if p.is_file())
            for p in files:
                arc = p.relative_to(root).as_posix()
                info = zipfile.ZipInfo(arc, date_time=(1980, 1, 1, 0, 0, 0))   # reproducible bytes
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o755 if p.suffix in (".so", ".dylib", ".dll") else 0o644) << 16
                zf.writestr(info, p.read_bytes())
        os.replace(tmp, output)
    except BaseException:
        os.unlink(tmp)
        raise


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="handsim fmu", description="Build the FMI 2.0 (or 3.0) co-simulation FMU of a "
                                     "model: C tables and modelDescription.xml generated from the model JSON, the "
                                     "core and the FMI layer compiled, the FMU written atomically.")
    parser.add_argument("--model", default=DEFAULT_MODEL,
                        help="model name (a JSON file in handsim/data/) or path to a model JSON "
                             f"(default: {DEFAULT_MODEL})")
    parser.add_argument("--output", default=None,
                        help="FMU to write (default: build/HandSim.fmu for hand24, build/HandSim<N>.fmu "
                             "for a model with N muscles; with --fmi 3 build/HandSim-fmi3.fmu, "
                             "build/HandSim<N>-fmi3.fmu)")
    parser.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=2,
                        help="FMI version: 2 (default) or 3 (FMI 3.0 co-simulation: a time variable, "
                             "excitation as one array, platform-tuple binary folders)")
    parser.add_argument("--platforms", default=None,
                        help="cross-compile with zig for 'all' or a comma-separated list of platforms "
                             "(python -m handsim.platforms lists them; default: this machine only, with its C compiler)")
    args = parser.parse_args(argv)
    from . import platforms
    try:
        targets = platforms.parse_platforms(args.platforms, args.fmi) if args.platforms is not None else None
    except ValueError as exc:
        parser.error(f"--platforms: {exc}")
    try:
        result = build_fmu(args.model, args.output, platforms=targets, fmi=args.fmi)
    except ModelFileError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except (c_compile.CompileError, FMUBuildError, ValueError) as exc:
        print(f"{parser.prog}: error: {exc}\nno FMU written", file=sys.stderr)
        return 1
    print(result.summary())
    return 0


if __name__ == "__main__":
    sys.exit(main())
