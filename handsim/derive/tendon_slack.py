"""Tendon slack lengths calibrated to the relaxed hand: each forearm muscle's tendon made taut
at a stated posture with a stated resting tension, within a stated bound.

Why: the source slack lengths (MoBL-ARMS, Holzbaur et al. 2005, on these same paths) leave the
relaxed hand with almost no resting tension (at the reference posture below, EDCL, EDCR and
EDCM are 20-26 mm slack and no finger flexor carries any force), so wrist motion cannot move the fingers (no tenodesis) and
10 muscles can never carry passive force in the sampled joint space. A relaxed human hand's
flexor tendons carry tension: Schuind et al. 1992 measured 0.1-0.6 kgf (0.98-5.88 N) in the
index FDS, FDP and FPL tendons during passive mobilisation of the wrist.

The rule, one closed-form solve per muscle (no optimiser; bisection of the core's own balanced
passive force to a relative 1e-13 in slack length, so every machine gets the same digits):

- Extrinsic finger and thumb flexors (FDS, FDP, FPL): the calibrated resting tension
  (handsim/data/sources/calibration_choices.json: the smallest tension that gives every finger
  30 deg of tenodesis, inside Schuind et al.'s measured 0.98-5.88 N; handsim tendon-slack finds
  it) with the wrist neutral and the fingers straight
  (MCP, PIP, DIP 0; the thumb at q_pep). Why straight: Kamper et al. 2002's whole-joint torques
  (wrist neutral) are small flexion moments at full extension (MCP 0.029, PIP 0.015 N m) and
  cross zero at MCP 13 and PIP 7 deg, so the relaxed flexors are just taut when the finger is
  straight; made taut at a flexed posture instead (Su et al.'s, below), the model's relaxed
  muscles alone exceed Kamper's moments at the MCP and PIP by 0.14-0.23 N m RMS
  (``handsim tendon-slack`` shows both).
- Extrinsic finger and thumb extensors and APL (EDC, EIP, EDM, EPL, EPB, APL): 0.98 N (0.1 kgf,
  the lowest value Schuind et al. measured in the flexors during passive wrist motion) at the
  reference posture, where the fingers are flexed. No in-vivo measurement of extensor
  resting tension was found: assumed, so that flexing the wrist or the fingers stretches them as
  the textbook's "the extensor tendons are passively tightened" says
  (handsim/data/sources/passive_joint_data.json); made taut with the fingers straight, EDC
  would need more than the bound allows.
- Wrist muscles (ECRL, ECRB, ECU, FCR, FCU, PL): 0.98 N too, at the corner of the wrist's
  (flexion, deviation) range where the muscle is longest, the digits at the reference posture:
  taut somewhere in the range, but slack over its middle, where Delp et al. 1996 measured the
  passive wrist moment "near zero in the central 150 deg of motion".
- Every other muscle (hand37's intrinsics): unchanged (no data).

Reference posture: wrist neutral (flexion and deviation 0), each finger's MCP, PIP and DIP at
Su et al. 2005's relaxed angles interpolated linearly to wrist 0 (their averages at 60 deg
flexion and 60 deg extension: MCP 27 and 63, PIP 19 and 70, DIP 12 and 31 deg, "approximately
linear"), MCP abduction 0, the thumb at q_pep.

Bound (chosen, not sourced): the slack length may move by at most BOUND_FIBRES optimal fibre
lengths from its source value. A slack change of d moves the fibre's whole operating range by
d / L_CEopt, so the bound keeps each fibre within less than the force-length curve's width
(W = 0.56 L_CEopt) of where its architecture puts it; and the calibrated fibre at its calibration
posture must lie inside data_checks.FIBRE_BAND. A calibration that needed more would mean
the path model, not the slack length, is wrong, and the derivation stops, naming the muscle.
"""
from __future__ import annotations

import copy
import json
import math
import os

import numpy as np

SOURCES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "sources")
PUBLISHED = os.path.join(SOURCES, "passive_joint_data.json")
SCHUIND_ID = "schuind1992_flexor_tendon_forces"
SU_ID = "su2005_tenodesis"
KGF = 9.80665                       # N per kgf (standard gravity, by definition)
BOUND_FIBRES = 0.5                  # L_CEopt, chosen: see the module text
RELATIVE_TOL = 1e-13                # bisection stops when the bracket is this narrow (relative)

FLEXORS = ("FDS", "FDP", "FPL")
EXTENSORS = ("EDC", "EIP", "EDM", "EPL", "EPB", "APL")
WRIST = ("ECRL", "ECRB", "ECU", "FCR", "FCU", "PL")


class SlackCalibrationError(ValueError):
    """A tendon slack length that cannot be calibrated inside its bound."""


def _sets() -> dict:
    with open(PUBLISHED) as f:
        data = json.load(f)
    return {s["id"]: s for s in data.get("datasets", [])}


def resting_tension() -> tuple[float, str]:
    """The target tension (N) and where it comes from: Schuind et al.'s lowest passive value."""
    s = _sets().get(SCHUIND_ID)
    if s is None:
        raise SlackCalibrationError(f"{PUBLISHED}: no data set {SCHUIND_ID}")
    point = next((p for p in s["data_points"] if p["condition"] == "passive mobilization of the wrist"), None)
    if point is None:
        raise SlackCalibrationError(f"{SCHUIND_ID}: no 'passive mobilization of the wrist' data point")
    lo, hi = (float(v) for v in point["force_kgf"])
    if not 0.0 < lo < hi < 2.0:         # a relaxed tendon carries well under 2 kgf (20 N)
        raise SlackCalibrationError(f"{SCHUIND_ID} force_kgf {point['force_kgf']}: not a relaxed tendon's tension")
    return lo * KGF, (f"Schuind, Garcia-Elias, Cooney, An 1992, J Hand Surg 17A:291-298: {lo:g}-{hi:g} kgf "
                      f"in the index FDS, FDP and FPL tendons during passive mobilization of the wrist; the lowest "
                      f"value, {lo:g} kgf = {lo * KGF:.4g} N")


def su_lines() -> dict[str, tuple[float, float]]:
    """{'mcp'|'pm'|'md': (deg at wrist 0, deg per deg of model wrist flexion)}: Su et al. 2005's
    relaxed finger angles, the line through their flexed and extended wrist averages ("approximately
    linear")."""
    s = _sets().get(SU_ID)
    if s is None:
        raise SlackCalibrationError(f"{PUBLISHED}: no data set {SU_ID}")
    pts = sorted(s["data_points"], key=lambda p: p["wrist_model_deg"])
    if len(pts) != 2 or not pts[0]["wrist_model_deg"] < 0.0 < pts[1]["wrist_model_deg"]:
        raise SlackCalibrationError(f"{SU_ID}: expected one flexed and one extended wrist point")
    w0, w1 = pts[0]["wrist_model_deg"], pts[1]["wrist_model_deg"]
    t = (0.0 - w0) / (w1 - w0)
    out = {}
    for key, prefix in (("mcp_deg", "mcp"), ("pip_deg", "pm"), ("dip_deg", "md")):
        a, b = float(pts[0][key]), float(pts[1][key])
        if not (0.0 <= a <= 110.0 and 0.0 <= b <= 110.0):
            raise SlackCalibrationError(f"{SU_ID} {key} {a}, {b}: outside a finger joint's flexion range")
        out[prefix] = (a + t * (b - a), (b - a) / (w1 - w0))
    return out


def su_neutral() -> dict[str, float]:
    """{'mcp'|'pm'|'md': deg} of Su et al. 2005's relaxed fingers, interpolated to wrist 0."""
    return {prefix: at0 for prefix, (at0, _) in su_lines().items()}


def reference_posture(spec: dict) -> np.ndarray:
    """The calibration's posture (rad): wrist neutral, fingers at Su et al.'s wrist-0 angles,
    MCP abduction 0, the thumb at q_pep."""
    su = su_neutral()
    q = []
    for d in spec["dofs"]:
        name = d["name"]
        if name in ("flexion", "deviation"):
            q.append(0.0)
            continue
        for prefix, deg in su.items():
            if name.startswith(prefix) and name.endswith("_flexion") and name[len(prefix):-len("_flexion")].isdigit():
                q.append(math.radians(deg))
                break
        else:
            q.append(0.0 if name.endswith("_abduction") and name.startswith("mcp") else float(d["q_pep"]))
    lo = np.array([d["range"][0] for d in spec["dofs"]])
    hi = np.array([d["range"][1] for d in spec["dofs"]])
    return np.clip(np.array(q), lo, hi)


def group(name: str) -> str | None:
    if name in WRIST:
        return "wrist"
    if name.startswith(FLEXORS):
        return "flexor"
    if name.startswith(EXTENSORS):
        return "extensor"
    return None


def straight_fingers(spec: dict, q_ref: np.ndarray) -> np.ndarray:
    """q_ref with every finger flexion DoF (MCP, PIP, DIP of digits 2-5) at 0: the fingers straight."""
    q = q_ref.copy()
    for j, d in enumerate(spec["dofs"]):
        n = d["name"]
        if n.endswith("_flexion") and n.startswith(("mcp", "pm", "md")):
            q[j] = 0.0
    return q


# the posture each group is calibrated at (a study can change it): "reference" or "straight"
POSTURES = {"flexor": "straight", "extensor": "reference"}


def _wrist_corner(model, q_ref: np.ndarray, i: int) -> np.ndarray:
    """The (flexion, deviation) range corner where muscle i is longest, the rest at q_ref."""
    jf, jd = model.dof_names.index("flexion"), model.dof_names.index("deviation")
    best, best_len = None, -math.inf
    for f in model.q_range[jf]:
        for dv in model.q_range[jd]:
            q = q_ref.copy()
            q[jf], q[jd] = f, dv
            length = float(model.muscle_lengths(q)[i])
            if length > best_len:
                best, best_len = q, length
    return best


def _passive_forces(model, slack: np.ndarray, postures: list[np.ndarray]) -> np.ndarray:
    """Each muscle's balanced passive force (N, a = 0) at its own posture, with these slacks."""
    m = model.with_parameters(l_slack=slack)
    out = np.empty(len(slack))
    cache: dict[bytes, np.ndarray] = {}
    for i, q in enumerate(postures):
        key = q.tobytes()
        if key not in cache:
            cache[key] = m.muscle_forces(m.rest_state(q))
        out[i] = cache[key][i]
    return out


def targets(flexor_target: float | None = None) -> dict:
    """{group: (tension N, where it comes from)}: the flexors at the calibrated choice (or
    ``flexor_target``, a study value), the extensors and wrist muscles at Schuind et al.'s
    lowest measured value."""
    from handsim.derive import calibration_choices
    measured, measured_source = resting_tension()
    choice = calibration_choices.load()["flexor_resting_tension_N"]
    if flexor_target is None:
        flexor = (choice["value"], f"calibrated: {choice['value']:.4g} N, {choice['target']}; bound "
                  f"{choice['bound'][0]:.4g}-{choice['bound'][1]:.4g} N ({choice['bound_source']}); "
                  f"chosen by {choice['chosen_by']}")
    else:
        t = float(flexor_target)
        if not (math.isfinite(t) and 0.0 < t < 20.0):
            raise SlackCalibrationError(f"target tension must lie in (0, 20) N (a relaxed tendon), got {flexor_target!r}")
        flexor = (t, f"{t:g} N, a study value (the calibrated choice: {choice['value']:g} N)")
    return {"flexor": flexor,
            "extensor": (measured, measured_source + "; extensors: assumed equal to the lowest measured flexor "
                         "value (no in-vivo extensor measurement found)"),
            "wrist": (measured, measured_source + "; wrist muscles: assumed, placed at the range end to keep the "
                      "central range slack (Delp et al. 1996)")}


def calibrate(spec: dict, target: float | None = None) -> dict:
    """The spec with each grouped muscle's l_slack calibrated, recorded in its ``calibrated``
    block (target, posture, bound, residual, source value). ``target`` (N) replaces the
    flexors' calibrated resting tension, for studies of the choice."""
    from handsim.model import Model

    by_group = targets(target)
    model = Model(copy.deepcopy(spec))
    model.set_gravity(False)
    q_ref = reference_posture(spec)
    names = model.muscle_names
    source = np.array([mu["l_slack"] for mu in spec["muscles"]], dtype=float)
    groups = [group(n) for n in names]
    q_straight = straight_fingers(spec, q_ref)
    postures = [(_wrist_corner(model, q_ref, i) if g == "wrist" else
                 q_straight if g and POSTURES[g] == "straight" else q_ref) for i, g in enumerate(groups)]
    todo = np.array([g is not None for g in groups])
    l_ceopt = np.array([mu["l_ceopt"] for mu in spec["muscles"]], dtype=float)
    lo = source - BOUND_FIBRES * l_ceopt        # shortest allowed: the most tension
    hi = source + BOUND_FIBRES * l_ceopt
    want = np.array([by_group[g][0] if g else 0.0 for g in groups])
    f_lo = _passive_forces(model, np.where(todo, lo, source), postures)
    f_hi = _passive_forces(model, np.where(todo, hi, source), postures)
    for i in np.flatnonzero(todo):
        if not f_lo[i] >= want[i]:
            raise SlackCalibrationError(
                f"{names[i]}: even a tendon slack {BOUND_FIBRES:g} L_CEopt shorter ({lo[i] * 1e3:.1f} mm against "
                f"{source[i] * 1e3:.1f} mm) carries only {f_lo[i]:.3g} N at the calibration posture, "
                f"target {want[i]:.3g} N")
        if not f_hi[i] <= want[i]:
            raise SlackCalibrationError(
                f"{names[i]}: even a tendon slack {BOUND_FIBRES:g} L_CEopt longer ({hi[i] * 1e3:.1f} mm) carries "
                f"{f_hi[i]:.3g} N at the calibration posture, above the target {want[i]:.3g} N")
    a, b = lo.copy(), hi.copy()                # force(a) >= target >= force(b), force decreasing in slack
    while np.any(todo & (b - a > RELATIVE_TOL * source)):
        mid = np.where(todo, 0.5 * (a + b), source)
        f = _passive_forces(model, mid, postures)
        up = todo & (f >= want)
        a = np.where(up, mid, a)
        b = np.where(todo & ~up, mid, b)
    slack = np.where(todo, 0.5 * (a + b), source)
    achieved = _passive_forces(model, slack, postures)
    from handsim.derive.data_checks import FIBRE_BAND
    checked = model.with_parameters(l_slack=slack)
    for i in np.flatnonzero(todo):
        s_i = checked.split(checked.rest_state(postures[i]))[2][i]
        fibre = math.hypot(s_i, math.sin(spec["muscles"][i]["pennation_opt"]))
        if not FIBRE_BAND[0] <= fibre <= FIBRE_BAND[1]:
            raise SlackCalibrationError(f"{names[i]}: calibrated fibre {fibre:.2f} L_CEopt at its calibration posture, "
                                        f"outside {FIBRE_BAND[0]}-{FIBRE_BAND[1]}")
    new = copy.deepcopy(spec)
    dof_names = model.dof_names
    for i, mu in enumerate(new["muscles"]):
        if not todo[i]:
            continue
        q = postures[i]
        where = ("the reference posture" if groups[i] != "wrist" and POSTURES[groups[i]] == "reference" else
                 "the reference posture with the fingers straight" if groups[i] != "wrist" else
                 f"the wrist-range corner where it is longest (flexion {math.degrees(q[dof_names.index('flexion')]):+.1f}, "
                 f"deviation {math.degrees(q[dof_names.index('deviation')]):+.1f} deg), the digits at the reference posture")
        mu.setdefault("calibrated", {})["l_slack"] = {
            "value": float(slack[i]),
            "source_value": float(source[i]),
            "source_provenance": mu["provenance"]["l_slack"],
            "change_mm": float(1e3 * (slack[i] - source[i])),
            "target": f"balanced passive force {want[i]:.6g} N (activation 0, gravity off) at {where}",
            "target_source": by_group[groups[i]][1],
            "posture_rad": [float(v) for v in q],
            "bound": f"source value +- {BOUND_FIBRES:g} L_CEopt: {lo[i] * 1e3:.2f}-{hi[i] * 1e3:.2f} mm (chosen: "
                     "less than the force-length width W = 0.56 L_CEopt)",
            "residual_N": float(achieved[i] - want[i]),
            "fibre_at_posture": float(math.hypot(checked.split(checked.rest_state(q))[2][i],
                                                 math.sin(mu["pennation_opt"]))),
        }
        mu["l_slack"] = float(slack[i])
        mu["provenance"]["l_slack"] = (f"calibrated (handsim.derive.tendon_slack; target, bound and residual in "
                                       f"'calibrated'): {want[i]:.4g} N resting tension at "
                                       f"{where}; source value {source[i] * 1e3:.2f} mm ({mu['provenance']['l_slack']})")
    return new


SUMMARY = __doc__.split("\n\n")[0].replace("\n", " ")
