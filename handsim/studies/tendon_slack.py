"""What calibrating the tendon slack lengths to a resting tension does to the relaxed hand.

    python -m handsim.studies.tendon_slack [--model hand24] [--tension N ...] [--json OUT]

Rows: the source slack lengths (uncalibrated, joint curves re-fitted to them); the model file
(handsim.derive.tendon_slack: the flexors taut at their calibrated resting tension with the
fingers straight, the extensors and wrist muscles at 0.98 N, Schuind et al. 1992's lowest
measured value); and the alternatives, each changing the flexors' tension only: taut at the
flexed reference posture (at 0.98 N and lower study tensions), or straight at a lower tension
(0.3 N) or a higher one (1.96 N, 0.2 kgf, the next 0.1-kgf step of Schuind's measured range);
and the floor: the smallest flexor tension (fingers straight) that gives every finger the
30 deg of tenodesis, which the model file's calibrated value is (rounded up to 0.01 N). Each
alternative is calibrated, its joint curves re-fitted against its relaxed muscles
(handsim.derive.joint_curves: the joint element is the measured whole-joint moment minus the
muscles'), and the hand is measured:

- how far the relaxed muscles alone miss Kamper et al. 2002's whole-joint finger moments (the
  joint-curve fit's RMS residual; a DoF whose muscles alone exceed the measurement keeps the
  paper's spring and counts as missed);
- the rest posture with the wrist held neutral, gravity on, against Su et al. 2005's relaxed
  fingers at wrist 0 (MCP 45, PIP 44.5, DIP 21.5 deg, interpolated);
- tenodesis: per finger, MCP + PIP flexion with the wrist held at 45 deg extension minus at
  45 deg flexion (static equilibria, gravity on), against Su et al.'s linear slope (65 deg over
  90 deg of wrist motion) and a floor of 30 deg (TENODESIS_FLOOR_DEG);
- the finger flexors' tension at the rest posture, against Schuind et al.'s 0.98-5.88 N.

The model file is not changed: the study reports what each choice gives.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from handsim.atomic_file import write_text

WRIST_DEG = 45.0
FINGERS = ("2", "3", "4", "5")
STUDY_TENSIONS = (0.1, 0.3)         # N: below the measured lowest, to show the trade-off
STRAIGHT_HIGHER_KGF = 0.2           # the next 0.1-kgf step of Schuind et al.'s measured 0.1-0.6 kgf
TENODESIS_FLOOR_DEG = 30.0          # MCP + PIP over wrist +-45 deg: what a relaxed hand clearly shows
FLOOR_TOL_N = 0.01                  # N: how finely the floor's tension is bracketed (bisection)


def kamper_rest_angles() -> dict[str, float]:
    """{'MCP'|'PIP'|'DIP': deg} where Kamper et al. 2002's whole-joint static torque crosses
    zero inside the span it was fitted over (bisection on its sampled sign change; None if it
    does not cross): the rest angle of any model that matches the measurement there."""
    from handsim.derive import joint_curves
    sets = {s["id"]: s for s in joint_curves._load(joint_curves.PUBLISHED)["datasets"]}
    fit = sets[joint_curves.KAMPER_ID]["fitted_curve"]
    lo, hi = (math.radians(float(v)) for v in fit["valid_range_deg"])
    out = {}
    for joint, c in fit["coefficients"].items():
        def tau(a, c=c):
            return ((c["c3"] * a + c["c2"]) * a + c["c1"]) * a + c["c0"]
        grid = [lo + (hi - lo) * k / 700 for k in range(701)]
        cross = next(((a, b) for a, b in zip(grid, grid[1:]) if tau(a) * tau(b) <= 0.0), None)
        if cross is None:
            out[joint] = None
            continue
        a, b = cross
        for _ in range(60):
            m = 0.5 * (a + b)
            a, b = (m, b) if tau(a) * tau(m) > 0.0 else (a, m)
        out[joint] = math.degrees(0.5 * (a + b))
    return out


def without_joint_curves(spec: dict) -> dict:
    """The spec as the derivation had it before the calibration and the joint curves: the
    source slack lengths and each DoF's paper spring back."""
    from handsim.model.file import uncalibrated
    s = uncalibrated(spec, ("l_slack",))        # F_max stays calibrated: the study is of the slack
    s.pop("calibration", None)
    for d in s["dofs"]:
        paper = d.pop("paper", None)
        if paper is not None:
            d["stiffness"], d["damping"] = paper["stiffness"], paper["damping"]
        for k in [k for k in d if k.startswith("curve_") or k.startswith("joint_curve")]:
            del d[k]
    return s


def calibrated_model_spec(spec: dict, tension: float | None) -> dict:
    from handsim.derive import joint_curves, tendon_slack
    return joint_curves.apply(tendon_slack.calibrate(without_joint_curves(spec), tension))


def _held_equilibrium(model, q_start, wrist_deg: float, gravity: bool = True):
    from handsim.studies.hand_function import _holder
    held = _holder(model, wrist_deg, gravity)
    q0 = np.array(q_start, dtype=float)
    q0[model.dof_names.index("flexion")] = math.radians(wrist_deg)
    q0[model.dof_names.index("deviation")] = 0.0
    eq = held.static_equilibrium(q0)
    return eq.x, held.muscle_forces(eq.x)


def su_tenodesis_deg() -> float:
    """MCP + PIP flexion gained from the wrist at +WRIST_DEG (flexed) to -WRIST_DEG (extended)
    along Su et al.'s lines."""
    from handsim.derive import tendon_slack
    lines = tendon_slack.su_lines()
    return -2.0 * WRIST_DEG * (lines["mcp"][1] + lines["pm"][1])


def measure(spec: dict, label: str) -> dict:
    from handsim.derive import tendon_slack
    from handsim.model import Model
    model = Model(spec)
    names = model.dof_names
    su = tendon_slack.su_neutral()
    q_ref = tendon_slack.reference_posture(spec)
    x0, f0 = _held_equilibrium(model, q_ref, 0.0)
    x_ext, _ = _held_equilibrium(model, q_ref, -WRIST_DEG)
    x_flx, _ = _held_equilibrium(model, q_ref, +WRIST_DEG)
    rest = {}
    for f in FINGERS:
        for prefix in ("mcp", "pm", "md"):
            dof = f"{prefix}{f}_flexion"
            got = math.degrees(x0[names.index(dof)])
            rest[dof] = {"deg": got, "su_deg": su[prefix], "error_deg": got - su[prefix]}
    kamper = kamper_rest_angles()
    kamper_err = [math.degrees(x0[names.index(f"{p}{f}_flexion")]) - kamper[j]
                  for f in FINGERS for p, j in (("mcp", "MCP"), ("pm", "PIP")) if kamper[j] is not None]
    teno = {}
    for f in FINGERS:
        i, j = names.index(f"mcp{f}_flexion"), names.index(f"pm{f}_flexion")
        teno[f] = math.degrees((x_ext[i] + x_ext[j]) - (x_flx[i] + x_flx[j]))
    fits = {}
    for d in spec["dofs"]:
        fit = d.get("joint_curve_fit")
        if fit and d["name"].endswith("_flexion") and d["name"].startswith(("mcp", "pm", "md")):
            fits[d["name"]] = {"rms_residual_Nm": fit["rms_residual_Nm"],
                               "curve": not d.get("joint_curve_source", "").startswith("no curve")}
    flexors = [k for k, n in enumerate(model.muscle_names) if n.startswith(("FDS", "FDP"))]
    return {
        "label": label,
        "rest_posture": rest,
        "rest_max_error_deg": max(abs(r["error_deg"]) for r in rest.values()),
        "rest_max_error_vs_kamper_deg": max(abs(e) for e in kamper_err),
        "tenodesis_deg": teno,
        "tenodesis_min_deg": min(teno.values()),
        "su_tenodesis_deg": su_tenodesis_deg(),
        "kamper_fits": fits,
        "kamper_missed": sorted(k for k, v in fits.items() if not v["curve"]),
        "kamper_max_rms_Nm": max(v["rms_residual_Nm"] for v in fits.values()),
        "flexor_rest_tension_N": {model.muscle_names[k]: float(f0[k]) for k in flexors},
        "slack_change_mm": {mu["name"]: mu["calibrated"]["l_slack"]["change_mm"]
                            for mu in spec["muscles"] if "l_slack" in mu.get("calibrated", {})},
    }


def floor_tension(tenodesis_min, lo: float, hi: float, tol: float = FLOOR_TOL_N) -> dict:
    """The smallest resting tension in [lo, hi] (N) at which every finger's tenodesis reaches
    TENODESIS_FLOOR_DEG, bracketed to `tol` by bisection: `tenodesis_min(t)` is the smallest
    finger's tenodesis (deg) with the flexors made taut at t. Tenodesis grows with the tension
    (a tauter flexor pulls the fingers further as the wrist extends); the bisection keeps the
    bracket's upper end, where the floor was met. {"tension_N": None} if hi does not reach it."""
    if not (0.0 < lo < hi and tol > 0.0):
        raise ValueError(f"floor tension bracket [{lo!r}, {hi!r}] with tolerance {tol!r}: needs 0 < lo < hi, tol > 0")
    at = {}

    def f(t):
        at[t] = float(tenodesis_min(t))
        return at[t]

    if f(lo) >= TENODESIS_FLOOR_DEG:
        return {"tension_N": lo, "bracket_N": [lo, lo], "tenodesis_min_deg": at[lo], "evaluations": at}
    if f(hi) < TENODESIS_FLOOR_DEG:
        return {"tension_N": None, "bracket_N": [lo, hi], "tenodesis_min_deg": at[hi], "evaluations": at}
    a, b = lo, hi
    while b - a > tol:
        mid = 0.5 * (a + b)
        if f(mid) >= TENODESIS_FLOOR_DEG:
            b = mid
        else:
            a = mid
    return {"tension_N": b, "bracket_N": [a, b], "tenodesis_min_deg": at[b], "evaluations": at}


def study(model_name: str = "hand24", tensions=None, progress: bool = True, floor: bool = True) -> dict:
    from handsim.derive import tendon_slack
    from handsim.model.file import read_model_file
    spec, _ = read_model_file(model_name)
    measured, _ = tendon_slack.resting_tension()
    from handsim.derive import joint_curves
    source = joint_curves.apply(without_joint_curves(spec))
    # (label, tension, flexors' posture): the model file's rule first, then the alternatives
    choices = [("model file: flexors taut with the fingers straight", None, "straight")]
    for t in (tensions if tensions is not None else (measured,) + STUDY_TENSIONS):
        choices.append((f"flexors taut at the reference posture, {t:.3g} N", t, "reference"))
    for t in (tensions if tensions is not None else STUDY_TENSIONS[1:] + (STRAIGHT_HIGHER_KGF * tendon_slack.KGF,)):
        choices.append((f"flexors taut with the fingers straight, {t:.3g} N", t, "straight"))
    rows = [{"tension_N": None, **measure(source, "source slack lengths (uncalibrated)")}]
    it = choices
    if progress:
        from tqdm import tqdm
        it = tqdm(choices, desc="tendon-slack study", unit="choice")
    saved = dict(tendon_slack.POSTURES)
    try:
        for label, t, flexors in it:
            tendon_slack.POSTURES["flexor"] = flexors
            s = spec if t is None else calibrated_model_spec(spec, t)
            rows.append({"tension_N": t, "flexor_posture": flexors, **measure(s, label)})
        found = None
        if floor:       # the model file's rule (fingers straight) at the tension that meets the floor
            tendon_slack.POSTURES["flexor"] = "straight"
            hi = STRAIGHT_HIGHER_KGF * tendon_slack.KGF
            measured_at = {}            # each tension's whole measurement, kept for the floor's row

            def tenodesis_min(t):
                measured_at[t] = measure(calibrated_model_spec(spec, t), "")
                return measured_at[t]["tenodesis_min_deg"]

            found = floor_tension(tenodesis_min, measured, hi)
            found["evaluations"] = {f"{t:.6g}": v for t, v in sorted(found["evaluations"].items())}
            if found["tension_N"] is not None:
                found["row"] = {**measured_at[found["tension_N"]], "label":
                                f"flexors taut with the fingers straight, {found['tension_N']:.3g} N (the floor)"}
    finally:
        tendon_slack.POSTURES.clear()
        tendon_slack.POSTURES.update(saved)
    return {"model": model_name, "rows": rows, "schuind_range_N": [measured, 0.6 * tendon_slack.KGF],
            "su_neutral_deg": tendon_slack.su_neutral(), "kamper_rest_deg": kamper_rest_angles(),
            "floor": found}


def table(result: dict) -> str:
    lines = [f"{result['model']}: tendon slack calibrated to a resting tension (handsim.derive.tendon_slack)", "",
             "| slack lengths | max rest error vs Su (deg) | MCP, PIP rest vs Kamper's zero (deg) | tenodesis MCP+PIP, min finger (deg) | per finger 2/3/4/5 "
             "| Kamper fit max RMS (N m) | DoFs missed | flexor tension at rest (N) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        ten = r["flexor_rest_tension_N"].values()
        lines.append(f"| {r['label']} | {r['rest_max_error_deg']:.1f} | {r['rest_max_error_vs_kamper_deg']:.1f} | "
                     f"{r['tenodesis_min_deg']:.1f} | "
                     + "/".join(f"{v:.0f}" for v in r["tenodesis_deg"].values())
                     + f" | {r['kamper_max_rms_Nm']:.3f} | {', '.join(r['kamper_missed']) or '-'} | "
                       f"{min(ten):.2f}-{max(ten):.2f} |")
    fl = result.get("floor")
    if fl is not None:
        from handsim.derive.tendon_slack import KGF
        a, b = fl["bracket_N"]
        if fl["tension_N"] is None:
            lines += ["", f"No resting tension up to {b:.3g} N (fingers straight) gives every finger "
                      f"{TENODESIS_FLOOR_DEG:g} deg of tenodesis (smallest finger {fl['tenodesis_min_deg']:.1f} deg there)."]
        else:
            r = fl["row"]
            lines += ["", f"The smallest resting tension (fingers straight) at which every finger reaches the "
                      f"{TENODESIS_FLOOR_DEG:g} deg floor: {fl['tension_N']:.3f} N ({fl['tension_N'] / KGF:.3f} kgf; "
                      f"bracketed to {b - a:.3f} N by {len(fl['evaluations'])} evaluations), tenodesis "
                      + "/".join(f"{v:.0f}" for v in r["tenodesis_deg"].values())
                      + f" deg, max rest error vs Su {r['rest_max_error_deg']:.1f} deg, Kamper fit max RMS "
                        f"{r['kamper_max_rms_Nm']:.3f} N m, flexor tension at rest "
                        f"{min(r['flexor_rest_tension_N'].values()):.2f}-{max(r['flexor_rest_tension_N'].values()):.2f} N."]
    su = result["rows"][0]["su_tenodesis_deg"]
    lo, hi = result["schuind_range_N"]
    lines += ["", f"Su et al. 2005 (linear): {su:.0f} deg MCP+PIP over wrist +-{WRIST_DEG:g} deg; floor {TENODESIS_FLOOR_DEG:g} deg. "
              f"Schuind et al. 1992: {lo:.2f}-{hi:.2f} N during passive wrist motion."]
    su, ka = result.get("su_neutral_deg"), result.get("kamper_rest_deg")
    if su and ka:
        def deg(v):
            return "nowhere in its span" if v is None else f"{v:.1f} deg"
        lines.append(f"Su et al.'s relaxed fingers at wrist 0: MCP {su['mcp']:.1f}, PIP {su['pm']:.1f}, DIP {su['md']:.1f} deg; "
                     f"Kamper et al.'s whole-joint torque is zero at MCP {deg(ka['MCP'])}, PIP {deg(ka['PIP'])}, "
                     f"DIP {deg(ka['DIP'])}.")
    return "\n".join(lines)


FINGER_NAMES = {"2": "index", "3": "middle", "4": "ring", "5": "little"}


def findings(result: dict) -> str:
    """What the rows show, in sentences whose numbers all come from the study's result."""
    rows = {r["label"]: r for r in result["rows"]}
    model = rows["model file: flexors taut with the fingers straight"]
    source = rows["source slack lengths (uncalibrated)"]
    reference = [r for r in result["rows"] if r.get("flexor_posture") == "reference"]
    straight = [r for r in result["rows"] if r.get("flexor_posture") == "straight" and r["tension_N"] is not None]
    lo, hi = result["schuind_range_N"]

    def span(values, f=".0f"):
        values = list(values)
        return f"{min(values):{f}}-{max(values):{f}}"

    ten = model["tenodesis_deg"]
    weakest = min(ten, key=ten.get)
    fl = result.get("floor") or {}
    at_lowest = fl.get("evaluations", {}).get(f"{lo:.6g}")
    out = ["- **Tendons taut with the fingers straight give tenodesis"
           + (" and keep the measured joint moments.**" if not model["kamper_missed"] else ".**")
           + f" MCP + PIP of every finger moves {span(ten.values())} deg between the wrist at {WRIST_DEG:g} deg "
           f"extension and {WRIST_DEG:g} deg flexion ({span(source['tenodesis_deg'].values())} with the source slack "
           f"lengths; Su et al.'s slope gives {source['su_tenodesis_deg']:.0f}), and the total passive finger moments "
           f"follow Kamper et al. 2002 (fit RMS {model['kamper_max_rms_Nm']:.3f} N m"
           + (", every finger DoF with its curve)." if not model["kamper_missed"]
              else f"; missed: {', '.join(model['kamper_missed'])}).")
           + f" The {FINGER_NAMES.get(weakest, weakest)} finger sets the floor ({ten[weakest]:.0f} deg at the "
           f"calibrated tension)"
           + (f"; at Schuind et al.'s lowest {lo:.2f} N the least finger reaches {at_lowest:.1f} deg." if at_lowest
              is not None else ".")]
    if reference:
        missed = sorted({d for r in reference for d in r["kamper_missed"]})
        out.append(f"- **Taut at a flexed posture, the muscles are stiffer than the measured joints.** Made taut at "
                   f"Su et al.'s relaxed angles, at {span((r['tension_N'] for r in reference), '.2g')} N, the relaxed "
                   f"muscles alone exceed Kamper's moments at {', '.join(missed) or 'no DoF'} (RMS misfit "
                   f"{span((r['kamper_max_rms_Nm'] for r in reference), '.2f')} N m), those DoFs keep the paper's "
                   f"spring, and tenodesis overshoots ({span(v for r in reference for v in r['tenodesis_deg'].values())}"
                   f" deg).")
    su, ka = result.get("su_neutral_deg"), result.get("kamper_rest_deg")
    if su and ka:
        dip = "nowhere in the DIP's measured span" if ka["DIP"] is None else f"at DIP {ka['DIP']:.1f} deg"
        out.append(f"- **The two published rest postures disagree, and the model follows the joint data.** Su et "
                   f"al.'s relaxed fingers at wrist 0 are flexed {su['mcp']:.1f} / {su['pm']:.1f} / {su['md']:.1f} deg "
                   f"(MCP / PIP / DIP); Kamper et al.'s whole-joint torque is zero at MCP {ka['MCP']:.1f} and PIP "
                   f"{ka['PIP']:.1f} deg and {dip}. The calibrated hand rests within "
                   f"{model['rest_max_error_vs_kamper_deg']:.0f} deg of Kamper's zeros, "
                   f"{model['rest_max_error_deg']:.0f} deg from Su's angles.")
    rest = model["flexor_rest_tension_N"].values()
    out.append(f"- **Resting tension is lower than measured at rest.** With the fingers resting near extension, "
               f"the finger flexors carry {min(rest):.2f}-{max(rest):.2f} N at the rest posture, "
               + ("below" if max(rest) < lo else "against") + f" Schuind et al.'s {lo:.2f}-{hi:.2f} N.")
    if straight:
        top = max(straight, key=lambda r: r["tension_N"])
        out.append(f"- **More tension gives more tenodesis, towards Su et al.'s slope.** The flexors made taut with "
                   f"the fingers straight at {top['tension_N']:.2f} N give "
                   + " / ".join(f"{v:.0f}" for v in top["tenodesis_deg"].values()) + " deg"
                   + (" and still keep every finger DoF on Kamper et al.'s curves." if not top["kamper_missed"]
                      else f" and miss Kamper et al.'s curves at {', '.join(top['kamper_missed'])}."))
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m handsim.studies.tendon_slack", description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default="hand24")
    ap.add_argument("--tension", type=float, nargs="+", help="resting tensions (N) to calibrate to")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    from handsim.derive.tendon_slack import SlackCalibrationError
    try:
        result = study(args.model, args.tension)
    except (SlackCalibrationError, ValueError, OSError, RuntimeError) as exc:
        print(f"python -m handsim.studies.tendon_slack: {exc}", file=sys.stderr)
        return 2
    print(table(result))
    if args.json:
        write_text(Path(args.json), json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
