"""Which specific tension would give the hand a human wrist: F_max = PCSA x sigma for every
muscle with a PCSA, the derivation's later steps re-run on it, the strength measured.

    handsim strength-calibration [--model hand24] [--sigmas 45,47.5,...] [--json OUT]

Why: the model's F_max (myo-sim's, which equal the MoBL-ARMS model file's) imply 88-248 N/cm2
against PCSAs of Holzbaur et al. 2005's Table 1, and its all-muscle wrist moments are 2-3 times
Delp et al. 1996's (``handsim strength``). Scaling the F_max alone (handsim.studies.
specific_tension) leaves the tendons as they are; the derivation would calibrate them again
for the new forces (handsim.derive.tendon_slack: the same resting tension in N, so a weaker
muscle's tendon is made shorter) and fit the joint curves again to the new relaxed muscles
(handsim.derive.joint_curves). This study does both for each sigma of a grid and reports:

- whether the tendon-slack calibration can be done at all (a weak muscle may not reach the
  resting tension within its bound: the derivation would stop, naming it);
- the four all-muscle wrist moments (flexion, extension, radial and ulnar deviation) against
  Delp et al.'s observed ranges, and the grid's interval of sigma where all four lie in them;
- the grip, and tenodesis (the smallest finger's MCP + PIP over wrist +-45 deg, against the
  30 deg floor of the tendon-slack study).

The chosen sigma is the grid point nearest the interval's midpoint: a calibration with its
target (all four wrist moments within Delp's ranges), its bound (45-100 N/cm2: Holzbaur et
al.'s own 45 for these PCSAs to the top of the published 25-100 N/cm2) and its residuals (each moment against Delp's mean) measured at that
point, not interpolated. The derivation takes the chosen sigma from
handsim/data/sources/calibration_choices.json (tests/test_calibration_choices.py checks the two
agree); the study's "model file" row is the hand as derived.
Muscles without a PCSA (hand37's intrinsic muscles) keep their F_max, which the report names.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from handsim.atomic_file import write_text

from handsim.derive.calibration_record import WRIST_TESTS      # the four all-muscle wrist moments
SIGMA_GRID = tuple(45.0 + 2.5 * k for k in range(23))      # N/cm2: Holzbaur's 45 to the published 100


def recalibrated_spec(spec: dict, sigma: float) -> dict:
    """The model spec with F_max = PCSA x sigma (N/cm2) for each muscle with a PCSA
    (handsim.derive.specific_tension, from the source F_max), its tendon
    slack lengths calibrated again and its joint curves fitted again, as the derivation does;
    raises handsim.derive.tendon_slack.SlackCalibrationError where a muscle cannot be calibrated."""
    from handsim.derive import specific_tension
    from handsim.model.file import uncalibrated
    from handsim.studies.tendon_slack import calibrated_model_spec

    if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma > 0):
        raise ValueError(f"specific tension {sigma!r}: must be a finite tension > 0 N/cm2")
    s = uncalibrated(spec, ("f_max",))
    s = specific_tension.apply(s, float(sigma))
    return calibrated_model_spec(s, None)         # the calibrated resting tensions, as the derivation


def measure(spec: dict) -> dict:
    """The strength rows and tenodesis of a spec."""
    from handsim.model import Model
    from handsim.studies import strength
    from handsim.studies import tendon_slack as slack_study

    rows = {r["test"]: r for r in strength.strength_report(Model(spec))["rows"]}
    teno = slack_study.measure(spec, "")
    return {"wrist": {t: rows[t]["value"] for t in WRIST_TESTS},
            "within": {t: bool(rows[t]["range"][0] <= rows[t]["value"] <= rows[t]["range"][1]) for t in WRIST_TESTS},
            "delp": {t: {"mean": rows[t]["male"][0], "sd": rows[t]["male"][1], "range": list(rows[t]["range"])}
                     for t in WRIST_TESTS},
            "grip_N": rows["grip"]["value"], "grip_men_mean_N": rows["grip"]["male"][0],
            "tenodesis_deg": teno["tenodesis_deg"], "tenodesis_min_deg": teno["tenodesis_min_deg"]}


def interval(rows: list[dict]) -> dict:
    """The grid's sigmas where the calibration is feasible and all four wrist moments lie in
    Delp's ranges: the first and last of the longest run of consecutive such grid points, and
    the grid point nearest its midpoint (None where there is none)."""
    ok = [bool(r["feasible"] and all(r["within"].values())) for r in rows]
    best, run = (None, None), []
    for k, good in enumerate(ok + [False]):
        if good:
            run.append(k)
            continue
        if run and (best[0] is None or len(run) > best[1] - best[0] + 1):
            best = (run[0], run[-1])
        run = []
    if best[0] is None:
        return {"low": None, "high": None, "chosen": None}
    lo, hi = rows[best[0]]["sigma"], rows[best[1]]["sigma"]
    mid = 0.5 * (lo + hi)
    chosen = min((rows[k]["sigma"] for k in range(best[0], best[1] + 1)), key=lambda s: (abs(s - mid), s))
    return {"low": lo, "high": hi, "chosen": chosen}


def source_row(spec: dict) -> dict:
    """The strength with the source F_max (those the calibration replaced, kept in each muscle's
    `calibrated` block) and the tendons and joint curves derived again for them: how strong the
    hand would be without the specific-tension calibration."""
    from handsim.derive.tendon_slack import SlackCalibrationError
    from handsim.model.file import uncalibrated
    from handsim.studies.tendon_slack import calibrated_model_spec

    try:
        src = calibrated_model_spec(uncalibrated(spec, ("f_max",)), None)
    except SlackCalibrationError as exc:
        return {"feasible": False, "refused": str(exc), "within": {}}
    return {"feasible": True, "refused": None, **measure(src)}


def scan(model_name: str = "hand24", sigmas=SIGMA_GRID, progress: bool = True) -> dict:
    """The strength for each sigma of the grid, of the model file and of the source F_max."""
    from handsim.derive.tendon_slack import SlackCalibrationError
    from handsim.model import Model
    from handsim.model.file import read_model_file
    from handsim.studies import specific_tension

    sigmas = [float(s) for s in sigmas]
    if not sigmas or sorted(sigmas) != sigmas or len(set(sigmas)) != len(sigmas):
        raise ValueError(f"specific tensions {sigmas}: must increase")
    data = specific_tension.load_pcsa()
    pcsa = data["pcsa_cm2"]
    spec, _ = read_model_file(model_name)
    model = Model(spec)
    lo_pub, hi_pub = data["specific_tension_N_per_cm2"]["published_range"]
    outside = [s for s in sigmas if not lo_pub <= s <= hi_pub]
    if outside:
        raise ValueError(f"specific tensions {outside} lie outside the published {lo_pub:g}-{hi_pub:g} N/cm2")
    rows = []
    it = sigmas
    if progress:
        from tqdm import tqdm
        it = tqdm(sigmas, desc="strength calibration", unit="sigma")
    for s in it:
        try:
            new = recalibrated_spec(spec, s)
        except SlackCalibrationError as exc:
            rows.append({"sigma": s, "feasible": False, "refused": str(exc), "within": {}})
            continue
        rows.append({"sigma": s, "feasible": True, "refused": None, **measure(new)})
    return {"model": model.name, "sigmas_N_per_cm2": sigmas, "published_range_N_per_cm2": [lo_pub, hi_pub],
            "pcsa_source": data["pcsa_source"]["short"],
            "without_pcsa": [m for m in model.muscle_names if m not in pcsa],
            "current": measure(spec), "source": source_row(spec), "rows": rows, "interval": interval(rows)}


def findings(res: dict, source_sigma: tuple[float, float] | None = None) -> str:
    """The study's findings in sentences, every number from `res`; `source_sigma` (min, max of
    the source F_max over PCSA) says how far the source values lie from the published range."""
    rows = res["rows"]
    ok = [r for r in rows if r["feasible"]]
    refused = [r for r in rows if not r["feasible"]]
    out = []
    if source_sigma:
        lo, hi = res["published_range_N_per_cm2"]
        out.append(f"The source F_max imply {source_sigma[0]:.0f}-{source_sigma[1]:.0f} N/cm2 of PCSA, against the "
                   f"published {lo:g}-{hi:g} N/cm2.")
    src = res.get("source")
    if src and src["feasible"]:
        w, delp = src["wrist"], src["delp"]
        ratio = max(w[t] / delp[t]["mean"] for t in WRIST_TESTS)
        out.append("With the source F_max and the tendons and joint curves derived again for them, the all-muscle "
                   "wrist moments (flexion, extension, radial and ulnar deviation) would be "
                   + ", ".join(f"{w[t]:.1f}" for t in WRIST_TESTS) + " N m against Delp et al.'s means of "
                   + ", ".join(f"{delp[t]['mean']:.1f}" for t in WRIST_TESTS)
                   + f": up to {ratio:.1f} times too strong.")
    elif src:
        out.append(f"With the source F_max the tendon-slack calibration refuses ({src['refused']}).")
    if refused and ok:
        out.append(f"Below {ok[0]['sigma']:g} N/cm2 the tendon-slack calibration is impossible ({refused[-1]['refused']}).")
    iv = res.get("interval") or {}
    if iv.get("low") is not None:
        band = f"{iv['low']:g}" if iv["low"] == iv["high"] else f"{iv['low']:g}-{iv['high']:g}"
        out.append(f"All four all-muscle wrist moments lie within Delp et al.'s observed ranges at {band} N/cm2 of the "
                   f"grid; the derivation uses {iv['chosen']:g}.")
    cur = res["current"]
    w, delp = cur["wrist"], cur["delp"]
    r, u = "radial_deviation_all", "ulnar_deviation_all"
    out.append(f"There the radial moment is {w[r] - delp[r]['mean']:+.1f} N m from Delp's mean and the ulnar "
               f"{w[u] - delp[u]['mean']:+.1f}.")
    if len(ok) > 1:
        out.append(f"Tenodesis (min finger) goes from {ok[0]['tenodesis_min_deg']:.1f} deg at {ok[0]['sigma']:g} to "
                   f"{ok[-1]['tenodesis_min_deg']:.1f} deg at {ok[-1]['sigma']:g} N/cm2.")
    return " ".join(out)


def table(res: dict) -> str:
    """The scan as markdown: one row per sigma, then the interval and the chosen sigma."""
    delp = res["current"]["delp"]
    head = ["flexion", "extension", "radial dev.", "ulnar dev."]
    lines = [f"{res['model']}: F_max = PCSA x sigma (PCSA: {res['pcsa_source']}), tendons and joint curves "
             "derived again; all-muscle wrist moments (N m) against Delp et al. 1996 (men's mean, observed range)", "",
             "| sigma (N/cm2) | " + " | ".join(head) + " | all four within | grip (N) | tenodesis, min finger (deg) |",
             "|---|" + "---|" * (len(head) + 3),
             "| Delp et al. 1996 | " + " | ".join(f"{delp[t]['mean']:.1f} ({delp[t]['range'][0]:.1f}-{delp[t]['range'][1]:.1f})"
                                           for t in WRIST_TESTS) + f" | | {res['current']['grip_men_mean_N']:.0f} | 30 (floor) |"]

    def cells(r):
        return " | ".join(f"{r['wrist'][t]:.1f}" + ("" if r["within"][t] else " *") for t in WRIST_TESTS)

    cur = res["current"]
    lines.append(f"| the model file's F_max | {cells(cur)} | {'yes' if all(cur['within'].values()) else 'no'} | "
                 f"{cur['grip_N']:.1f} | {cur['tenodesis_min_deg']:.1f} |")
    src = res.get("source")
    if src and src["feasible"]:
        lines.append(f"| the source F_max | {cells(src)} | {'yes' if all(src['within'].values()) else 'no'} | "
                     f"{src['grip_N']:.1f} | {src['tenodesis_min_deg']:.1f} |")
    elif src:
        lines.append(f"| the source F_max | the tendon-slack calibration refuses: {src['refused']} |" + " |" * 6)
    for r in res["rows"]:
        if not r["feasible"]:
            lines.append(f"| {r['sigma']:g} | the tendon-slack calibration refuses: {r['refused']} |" + " |" * 6)
            continue
        lines.append(f"| {r['sigma']:g} | {cells(r)} | {'yes' if all(r['within'].values()) else 'no'} | "
                     f"{r['grip_N']:.1f} | {r['tenodesis_min_deg']:.1f} |")
    iv = res["interval"]
    lines.append("")
    lines.append("\\* outside Delp et al.'s observed range.")
    if iv["chosen"] is None:
        lines.append("No sigma of the grid puts all four wrist moments within Delp et al.'s ranges with the "
                     "tendons calibrated.")
    else:
        r = next(x for x in res["rows"] if x["sigma"] == iv["chosen"])
        resid = ", ".join(f"{h} {r['wrist'][t] - delp[t]['mean']:+.1f} N m" for h, t in zip(head, WRIST_TESTS))
        where = f"{iv['low']:g} N/cm2 alone" if iv["low"] == iv["high"] else f"{iv['low']:g}-{iv['high']:g} N/cm2"
        lines.append(f"All four within Delp et al.'s ranges for sigma {where} on this grid "
                     f"(published {res['published_range_N_per_cm2'][0]:g}-{res['published_range_N_per_cm2'][1]:g}); "
                     f"nearest its middle: {iv['chosen']:g} N/cm2, residuals against the men's means: {resid}.")
    if res["without_pcsa"]:
        lines.append(f"Without a PCSA, and so kept at their F_max: {', '.join(res['without_pcsa'])}.")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m handsim.studies.strength_calibration",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default="hand24", help="model name in handsim/data or a JSON path")
    ap.add_argument("--sigmas", default=None, help="comma-separated specific tensions, N/cm2 (default: 45 to 100 "
                                                   "in steps of 2.5)")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    try:
        sigmas = SIGMA_GRID if args.sigmas is None else [float(v) for v in args.sigmas.split(",")]
        res = scan(args.model, sigmas)
    except (ValueError, OSError) as exc:
        print(f"python -m handsim.studies.strength_calibration: {exc}", file=sys.stderr)
        return 2
    print(table(res))
    if args.json:
        write_text(Path(args.json), json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
