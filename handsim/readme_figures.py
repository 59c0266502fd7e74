"""The result tables of the README and the docs pages, generated from result files, never
typed by hand.

    handsim readme-figures --paper results/paper/results.json --bench build/bench.json
                           [--stream build/bench_stream.json] [--opensim build/opensim_peer/bench_opensim.json]
                           [--sensitivity-bench build/bench_sensitivity.json]
                           [--study results/sensitivity/summary.json]
        take the headline figures of a `make paper` and a `make bench` run (and of
        `handsim bench-stream`, `handsim bench-opensim`, `python -m handsim.bench.sensitivity`
        and `handsim sensitivity`) into docs/results/*.json and
        rewrite the generated sections of README.md and the docs pages (PAGES)
    handsim readme-figures --pages
        rewrite the generated sections from the committed docs/results/*.json alone (after a
        page was added or edited)
    handsim readme-figures --check
        every generated section equals what docs/results/*.json give (make test checks it)

A generated section sits between `<!-- BEGIN <name> -->` and `<!-- END <name> -->` lines; PAGES
says which page carries which section, and a page with a section it does not list is refused.
The committed docs/results/*.json keep the figures the pages show, with the machine and
the command that measured them, so the check re-times nothing."""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from handsim.paths import REPO_DIR
from handsim.paper import published
from handsim.atomic_file import write_text

README = REPO_DIR / "README.md"
RESULTS_DIR = REPO_DIR / "docs" / "results"
SECTIONS = ("paper-table", "paper-findings", "intrinsic-answer", "performance-table", "performance-notes",
            "stream-table", "opensim-table", "sensitivity-bench-table", "study-table", "joint-curves-table",
            "passive-joints-table", "passive-joints-summary", "stability-moved", "tendon-slack-table",
            "tendon-slack-findings", "srs-findings", "srs-stiffness-findings", "sensitivity-findings", "embedded-table",
            "float32-passive-start", "float32-paper-table", "float32-steps", "float32-jacobian-table",
            "float32-processors-table", "specific-tension-table",
            "operator-calibration-table", "operator-completion-table", "operator-one-motion-table",
            "operator-targets-table", "operator-findings", "operator-check", "operator-study-notes",
            "operator-postures-note", "operator-success-summary", "operator-cocontraction",
            "strength-calibration-table", "strength-calibration-findings", "damping-table", "damping-findings")
# each page (relative to the repository) and the generated sections it carries; every section is on
# at least one page, and a section may be on several (the front page and its topic's page)
PAGES = {"README.md": ("paper-table", "paper-findings", "performance-table", "embedded-table"),
         "docs/embedded.md": ("embedded-table", "float32-passive-start", "float32-paper-table", "float32-steps",
                              "float32-jacobian-table", "float32-processors-table"),
         "docs/performance.md": ("performance-table", "performance-notes"),
         "docs/studies.md": ("stability-moved", "srs-findings", "srs-stiffness-findings", "sensitivity-findings",
                             "intrinsic-answer", "sensitivity-bench-table", "study-table",
                             "passive-joints-table", "passive-joints-summary", "tendon-slack-table",
                             "tendon-slack-findings", "damping-table", "damping-findings"),
         "docs/streaming.md": ("stream-table",),
         "docs/opensim.md": ("opensim-table",),
         "docs/model.md": ("joint-curves-table", "specific-tension-table", "strength-calibration-findings",
                           "strength-calibration-table"),
         "docs/operator.md": ("operator-calibration-table", "operator-check", "operator-completion-table",
                              "operator-one-motion-table", "operator-targets-table", "operator-findings",
                              "operator-study-notes", "operator-postures-note", "operator-success-summary",
                              "operator-cocontraction")}
class FiguresError(Exception):
    """A result file is missing or malformed, or a page lacks a generated section (or has a stray one)."""


# ---- the figures kept from each run --------------------------------------------------

def paper_figures(res: dict) -> dict:
    """The headline of a paper run's results.json."""
    sw = res.get("step_size") or {}
    at = sw.get("at_paper_h") or {}
    eq = res.get("equilibria") or {}
    out = {"model": res["model"]["name"], "quick": res.get("quick", False),
           "cpu_per_step_s": sw.get("cpu_per_step_median_s"), "max_stable_h_s": sw.get("max_stable_h"),
           "rms_at_max_stable_deg": sw.get("rms_at_max_stable_deg"),
           "realtime_factor_at_max_stable": sw.get("realtime_factor_at_max_stable"),
           "paper_h_s": at.get("h"), "rms_at_paper_h_deg": at.get("rms_deg"),
           "mre": {p: {e: d["mre"] for e, d in ds.items()} for p, ds in eq.items()},
           "posture_error_max_deg": {p: max(d["posture_error_max_deg"] for d in ds.values()) for p, ds in eq.items()},
           "findings": [{"claim": f["claim"], "verdict": f["verdict"]} for f in res.get("findings", [])]}
    study = res.get("intrinsic_study")
    if study:
        out["intrinsic_conclusion"] = list(study["conclusion"])
    return out


BENCH_KEYS = ("step_us_h1ms", "rtf_h1ms", "step_us_h3ms", "rtf_h3ms", "step_us_h3_8ms", "rtf_h3_8ms",
              "residual_jacobians_us_h3ms", "linear_solve_us_h3ms", "rest_us_h3ms", "tip_force_overhead_pct", "reflex_step_ratio",
              "fmu_step_ratio", "fmpy_rtf_solver_h3ms", "mujoco_step_us", "mujoco_rtf", "mujoco_extrinsic_step_us",
              "mujoco_extrinsic_rtf", "speedup_vs_mujoco", "reference_rtf_rtol_1e-6", "reference_rtf_rtol_1e-9",
              "scaling_us_per_muscle", "rtf_150_muscles", "me_cvode_rtf_difference_quotients",
              "me_cvode_rtf_exact_jacobian", "cpu_model", "quick")


def bench_figures(res: dict) -> dict:
    """The headline of a benchmark run's JSON (build/bench.json)."""
    out = {k: res[k] for k in BENCH_KEYS if k in res}
    out["scaling"] = [{k: p[k] for k in ("muscles", "model", "step_us", "real_time_factor")}
                      for p in res.get("scaling", [])]
    return out


# ---- the sections ----------------------------------------------------------------------

def _num(v, fmt: str) -> str:
    return "n/a" if v is None else format(v, fmt)


def _table(header, rows) -> list[str]:
    return (["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
            + ["| " + " | ".join(map(str, r)) + " |" for r in rows])


def paper_table(p: dict, b: dict, eq2: dict | None = None) -> list[str]:
    """The paper against handsim's default model and (eq2) the same model with the paper's
    eq-2 joints (hand24-paper)."""
    rows = [["CPU time per step", f"{published.CPU_PER_STEP_S * 1e3:.2f} ms",
             f"{_num(b.get('step_us_h3ms'), '.1f')} us (`make bench`)"],
            ["largest numerically stable step (plain method)",
             f"{published.MAX_STABLE_H_S * 1e3:.1f} ms, {published.RMS_AT_MAX_STABLE_DEG:g} deg RMS",
             f"{_num(p['max_stable_h_s'] and p['max_stable_h_s'] * 1e3, '.3g')} ms, "
             f"{_num(p['rms_at_max_stable_deg'], '.2g')} deg RMS ({_num(p['rms_at_paper_h_deg'], '.2g')} deg at "
             f"{_num(p['paper_h_s'] and p['paper_h_s'] * 1e3, '.2g')} ms)"],
            ["real-time factor at that step", f"{published.REALTIME_FACTOR:g}",
             f"about {_num(p['realtime_factor_at_max_stable'], '.0f')}"]]
    if eq2:
        for r in rows:
            r.append("")
        rows[1][-1] = (f"{_num(eq2['max_stable_h_s'] and eq2['max_stable_h_s'] * 1e3, '.3g')} ms, "
                       f"{_num(eq2['rms_at_max_stable_deg'], '.2g')} deg RMS")
    for name, efforts in published.MRE.items():
        ours = p["mre"].get(name, {})
        row = [f"MRE {name}, min / max effort (1/s)", f"{efforts['min']:.2f} / {efforts['max']:.2f}",
               " / ".join(_num(ours.get(e), ".2f") for e in ("min", "max"))]
        if eq2:
            row.append(" / ".join(_num(eq2["mre"].get(name, {}).get(e), ".2f") for e in ("min", "max")))
        rows.append(row)
    header = ["", "paper",
              f"handsim ({p['model']}, measured joints, calibrated strength and tendons)" if eq2 else f"handsim ({p['model']})"]
    if eq2:
        header.append(f"handsim ({eq2['model']}: the paper's eq-2 joints, F_max and tendon slack)")
    return _table(header, rows)


def joint_curves_table(model: str = "hand24") -> list[str]:
    """Each DoF's joint element in the committed model file: the measured curve and its fit,
    or why it keeps the paper's spring (handsim.derive.joint_curves)."""
    from handsim.model import read_model_file
    spec, _ = read_model_file(model)
    rows = []
    for d in spec["dofs"]:
        fit = d.get("joint_curve_fit")
        src = d.get("joint_curve_source", "")
        if d.get("curve_lo_moment") or d.get("curve_hi_moment"):
            element = (f"curve: {d['curve_lo_moment']:g} N m, {d['curve_lo_rate']:g}/rad at "
                       f"{math.degrees(d['curve_lo_angle']):.0f} deg; {d['curve_hi_moment']:g} N m, "
                       f"{d['curve_hi_rate']:g}/rad at {math.degrees(d['curve_hi_angle']):.0f} deg")
        else:
            element = f"the paper's spring, {d['stiffness']:g} N m/rad"
        data = src.split(" (")[0].split(";")[0] if src else ""
        resid = (f"{fit['rms_residual_Nm']:.2g} / {fit['max_residual_Nm']:.2g}" if fit else "")
        rows.append([d["name"], element, data, resid])
    return _table(["DoF", "joint element", "data", "fit residual RMS / max (N m)"], rows)


def stability_moved(rows) -> str:
    """Where the fastest instability was on the paper's joints and where it is now, and what
    the committed structures and reflex studies (docs/results/stabilisers/) leave of it."""
    if not rows:
        return "(no passive-joints study committed)"
    base = RESULTS_DIR / "stabilisers"
    try:
        stab = json.loads((base / "stabilisers.json").read_text())
        refl = json.loads((base / "reflex.json").read_text())
    except (OSError, json.JSONDecodeError):
        return "(no stabilisers study committed)"

    def worst(col):
        r = max(rows, key=lambda r: r[col]["mre"])
        return r, r[col]

    (r0, c0), (r1, c1) = worst("eq2"), worst("curves_resolved")
    dof, weight = c1["dominant"][0]

    def max_mre(variant):
        return max(v["mre"] for v in stab["variants"][variant]["rows"].values())

    allthree = "hand24+orl+ligaments+extensor"
    scaled = [f"x{k:g}" for k in stab["stiffness_scales"]]
    scaled_mre = [max_mre(f"{allthree}@k{k:g}") for k in stab["stiffness_scales"]]
    lin = refl["linear"]["hand24"]["combined"]
    best = (lin.get("0.025") or next(iter(lin.values())))["best"]["max_mre"]
    stable = sum(v["n_unstable"] == 0 for name, var in stab["variants"].items() for v in var["rows"].values())
    return (f"Against the runs on the paper's eq-2 joints, the fastest instability has moved: it was "
            f"{c0['dominant'][0][0]} (hand24-paper {c0['mre']:.1f} 1/s at {r0['posture']}/{r0['effort']}); it is now "
            f"{r1['posture']}/{r1['effort']}, {c1['mre']:.1f} 1/s, {dof} ({weight:.2f} of the mode). Neither the "
            f"structures (all three: {max_mre(allthree):.1f} 1/s; stiffness scaled "
            + ", ".join(f"{k} {m:.1f}" for k, m in zip(scaled, scaled_mre))
            + f") nor any reflex gain or delay (best at 25 ms: {best:.1f} 1/s) makes an equilibrium stable "
              f"({stable} stable equilibria over every structure variant).")


def passive_joints_summary(rows) -> str:
    from handsim.studies.passive_joints import summary
    if not rows:
        return "(no passive-joints study committed)"
    import statistics
    ratio = sorted(1.0 / r for r in _source_strength_ratios())
    return summary(rows, (ratio[0], statistics.median(ratio), ratio[-1]))


def passive_joints_table(rows) -> str:
    from handsim.studies.passive_joints import table
    return table(rows) if rows else "(no passive-joints study committed)"


def srs_findings() -> str:
    """handsim srs's findings from its committed srs.json (docs/results/srs/)."""
    from handsim.core import codegen
    from handsim.model import read_model_file
    from handsim.studies.srs import findings
    try:
        res = json.loads((RESULTS_DIR / "srs" / "srs.json").read_text())
    except (OSError, json.JSONDecodeError):
        return "(no short-range-stiffness study committed)"
    return findings(res, 1e3 * codegen.solver_step(read_model_file("hand24")[0]))


def sensitivity_findings() -> str:
    """The committed sensitivity study's run and findings (docs/results/sensitivity/summary.json)."""
    from handsim.studies.sensitivity.findings import findings, paper_comparison, run_line, spread_finding
    try:
        res = json.loads((RESULTS_DIR / "sensitivity" / "summary.json").read_text())
    except (OSError, json.JSONDecodeError):
        return "(no sensitivity study committed)"
    text = findings(res)
    out = f"- The run: {run_line(res)}.\n- {text[:1].upper()}{text[1:]}"
    spread = spread_finding(res)
    if spread:
        out += f"\n- {spread}"
    try:        # the same study on the paper's eq-2 joints, where it was committed
        paper = json.loads((RESULTS_DIR / "sensitivity_paper" / "summary.json").read_text())
    except (OSError, json.JSONDecodeError):
        return out
    spread = spread_finding(paper)
    return out + f"\n- {paper_comparison(paper)} Its run: {run_line(paper)}." + (f" {spread}" if spread else "")


def _damping(part: str, result) -> str:
    """handsim damping's table or findings, one block per model of its committed damping.json."""
    from handsim.studies import damping
    if not result:
        return "(no damping study committed)"
    return "\n\n".join(getattr(damping, part)(r) for r in result)


def srs_stiffness_findings() -> str:
    """handsim srs-stiffness's findings from its committed stiffness.json (docs/results/srs/)."""
    from handsim.studies.srs_stiffness import findings
    try:
        res = json.loads((RESULTS_DIR / "srs" / "stiffness.json").read_text())
    except (OSError, json.JSONDecodeError):
        return "(no stiffness study committed)"
    return findings(res)


def tendon_slack_findings(result) -> str:
    from handsim.studies.tendon_slack import findings
    return findings(result) if result else "(no tendon-slack study committed)"


def tendon_slack_table(result) -> str:
    from handsim.studies.tendon_slack import table
    return table(result) if result else "(no tendon-slack study committed)"


def paper_findings(p: dict) -> list[str]:
    return [f"- {f['claim']}: **{f['verdict']}**." for f in p["findings"]]


def intrinsic_answer(p: dict) -> list[str]:
    return [" ".join(p.get("intrinsic_conclusion", ["(no intrinsic study in this run)"]))]


def performance_table(b: dict) -> list[str]:
    rows = [[f"Rosenbrock step, 24 muscles, h = {h}", f"{_num(b.get(f'step_us_{k}'), '.1f')} us",
             _num(b.get(f"rtf_{k}"), ".0f")] for h, k in (("1 ms", "h1ms"), ("3 ms", "h3ms"),
                                                    (f"{published.MAX_STABLE_H_S * 1e3:g} ms", "h3_8ms"))]
    rows.append(["the paper (MATLAB MEX, 3.2 GHz Xeon E3)", f"{published.CPU_PER_STEP_S * 1e6:.0f} us",
                 f"{published.REALTIME_FACTOR:g}"])
    rows.append(["MuJoCo MyoHand, 39 muscles, its 2 ms step, same run", f"{_num(b.get('mujoco_step_us'), '.1f')} us",
                 _num(b.get("mujoco_rtf"), ".0f")])
    rows.append(["MuJoCo MyoHand, 24 extrinsic muscles, same run",
                 f"{_num(b.get('mujoco_extrinsic_step_us'), '.1f')} us", _num(b.get("mujoco_extrinsic_rtf"), ".0f")])
    for s in b.get("scaling", []):
        if s["muscles"] != 24:
            rows.append([f"{s['model']} ({s['muscles']} muscle elements), h = 3 ms", f"{s['step_us']:.1f} us",
                         f"{s['real_time_factor']:.0f}"])
    if b.get("me_cvode_rtf_exact_jacobian") is not None:
        rows.append(["Model Exchange FMU, SUNDIALS CVode rtol 1e-6: its own / the exact Jacobian, same run", "",
                     f"{_num(b.get('me_cvode_rtf_difference_quotients'), '.2g')} / "
                     f"{_num(b.get('me_cvode_rtf_exact_jacobian'), '.2g')}"])
    rows.append(["stiff reference (Radau), rtol 1e-6 / 1e-9", "",
                 f"{_num(b.get('reference_rtf_rtol_1e-6'), '.2g')} / {_num(b.get('reference_rtf_rtol_1e-9'), '.2g')}"])
    return _table(["", "per step", "real-time factor"], rows)


def performance_notes(b: dict) -> list[str]:
    step = b.get("step_us_h3ms") or float("nan")
    rj, ls = b.get("residual_jacobians_us_h3ms"), b.get("linear_solve_us_h3ms")
    return [f"- One step at h = 3 ms: the residual with all its exact Jacobians {_num(rj, '.1f')} us "
            f"({_num(rj and 100 * rj / step, '.0f')} %), the linear solve left after eliminating activations, "
            f"contraction states and velocities {_num(ls, '.1f')} us ({_num(ls and 100 * ls / step, '.0f')} %), "
            f"the rest {_num(b.get('rest_us_h3ms'), '.1f')} us.",
            f"- The FMI layer: one 2 s `doStep` costs {_num(b.get('fmu_step_ratio'), '.2f')} times the same core "
            f"steps; through fmpy with a `doStep` per 10 ms (24 inputs set, 92 outputs read) the real-time factor is "
            f"{_num(b.get('fmpy_rtf_solver_h3ms'), '.0f')} at solver.h = 3 ms.",
            f"- Cost grows by {_num(b.get('scaling_us_per_muscle'), '.2f')} us per added muscle element; 150 elements "
            f"run {_num(b.get('rtf_150_muscles'), '.0f')} times faster than real time.",
            f"- Fingertip forces with their exact Jacobian: {_num(b.get('tip_force_overhead_pct'), '+.1f')} % per step.",
            f"- Stretch reflexes on (six more states per muscle, eliminated per muscle in the step): "
            f"{_num(b.get('reflex_step_ratio'), '.2f')} times the plain step.",
            f"- Speed-up over MuJoCo MyoHand at its own step, same run: {_num(b.get('speedup_vs_mujoco'), '.1f')}.",
            f"- Machine: {b.get('cpu_model', 'unrecorded')}" + (" (`--quick` run)" if b.get("quick") else "") + "."]


def stream_figures(res: dict) -> dict:
    """The headline of handsim bench-stream's JSON."""
    return {"compute": res["compute"], "lsl": res["lsl"], "delay": res["delay"]}


def stream_table(s: dict) -> list[str]:
    lsl = {r["channels"]: r for r in s["lsl"]}
    rows = []
    for c in s["compute"]:
        n = c["channels"]
        r = lsl.get(n, {})
        rows.append([f"{n} channels, 2 kHz, 10 ms chunks", f"{c['chunk_ms_p50']:.2f} / {c['chunk_ms_p99']:.2f} ms",
                     f"{_num(r.get('lsl_ms_p50'), '.1f')} / {_num(r.get('lsl_ms_p99'), '.1f')} ms",
                     f"{r.get('frames', 'n/a')} / {r.get('expected_frames', 'n/a')}"])
    d = s["delay"]
    return _table(["", "filters + map + FMU step per chunk, CPU p50 / p99", "LSL in to LSL out, p50 / p99",
                   "frames received / sent"], rows) + [
        "", f"The envelope filter itself lags {d['envelope_ms']:.1f} ms (the band-pass {d['bandpass_at_100Hz_ms']:.1f} ms "
            "at 100 Hz): users must add it to the latency above."]


def opensim_figures(res: dict) -> dict:
    """The headline of handsim bench-opensim's JSON."""
    keep = ("integrator", "accuracy", "completed", "stopped_by", "reached_s", "cpu_per_sim_s", "real_time_factor",
            "rms_vs_handsim_deg")
    return {"model": res["model"], "duration_s": res["duration_s"], "cap_s": res["cap_s"], "quick": res["quick"],
            "handsim": {k: res["handsim"][k] for k in ("h", "cpu_per_sim_s", "real_time_factor")},
            "opensim": {label: {k: r.get(k) for k in keep} for label, r in res["opensim"].items()},
            "opensim_muscle": res["opensim_muscle"], "relaxed_forces": res["relaxed_forces"],
            "isometric_ratio": res["isometric_full_activation"]["force_ratio_opensim_over_handsim"]}


def opensim_table(o: dict) -> list[str]:
    hs = o["handsim"]
    rows = [[f"handsim, h = {hs['h'] * 1e3:g} ms", "yes", f"{o['duration_s']:g} s", f"{hs['cpu_per_sim_s']:.4f}",
             f"{hs['real_time_factor']:.0f}", ""]]
    for label, r in o["opensim"].items():
        why = "" if r["completed"] else (" (" + ("cap" if "cap" in (r["stopped_by"] or "") else "failed") + ")")
        rows.append([f"OpenSim {label}", "yes" if r["completed"] else "no" + why, f"{r['reached_s']:.3g} s",
                     _num(r["cpu_per_sim_s"], ".3g"), _num(r["real_time_factor"], ".3g"),
                     _num(r["rms_vs_handsim_deg"], ".1f") if r["reached_s"] else ""])
    return _table(["run", "completes", "reached", "CPU s per simulated s", "real-time factor",
                   "RMS vs handsim (deg)"], rows) + ["", f"Model {o['model']}, the paper's test over "
                                                         f"{o['duration_s']:g} s, each OpenSim run capped at "
                                                         f"{o['cap_s']:g} s of wall time"
                                                         + (" (`--quick`)" if o["quick"] else "") + "."] + opensim_muscles(o)


def opensim_muscles(o: dict) -> list[str]:
    """How the exported muscles' forces compare with handsim's, relaxed and fully active."""
    rx, iso = o["relaxed_forces"], o["isometric_ratio"]
    rd = rx["taut"]["relative_difference"]
    return ["", f"Muscles {o['opensim_muscle']}. Relaxed (activation {rx['activation_opensim']:g}, fibres balanced) "
                f"over {rx['postures']}: the largest force difference is {rx['max_abs_difference_N']:.3f} N (handsim's "
                f"forces up to {rx['handsim_max_N']:.3g} N); above {rx['taut']['above_N']:g} N ({rx['taut']['count']} "
                f"muscle-postures) OpenSim's force differs from handsim's by {rd['median']:+.1%} (median; 5-95 % "
                f"{rd['p5']:+.1%} to {rd['p95']:+.1%}, range {rd['min']:+.1%} to {rd['max']:+.1%}); where handsim's "
                f"muscles are slack OpenSim's carry at most {rx['slack']['opensim_max_N']:.3f} N. Fully active at the "
                f"passive start, OpenSim / handsim force ratio {iso['min']:.3f} to {iso['max']:.3f} "
                f"(median {iso['median']:.3f})."]


def sensitivity_bench_figures(res: dict) -> dict:
    """The headline of python -m handsim.bench.sensitivity's JSON."""
    keep = ("model", "samples", "groups", "in_process_per_s", "cpu_count", "load_average", "load_average_after",
            "scaling_1_to_2")
    return {**{k: res[k] for k in keep}, "workers": {n: {"variants_per_s": w["variants_per_s"]}
                                                     for n, w in res["workers"].items()}}


def sensitivity_bench_table(b: dict) -> list[str]:
    rows = [["in one process", f"{b['in_process_per_s']:.2f}"]]
    rows += [[f"LocalCluster, {n} worker" + ("s" if n != "1" else ""), f"{w['variants_per_s']:.2f}"]
             for n, w in sorted(b["workers"].items(), key=lambda kv: int(kv[0]))]
    return _table(["sensitivity sample (8 equilibria + eigenvalues + the paper's test)", "model variants per s"],
                  rows) + ["", f"Scaling from 1 to 2 workers: {b['scaling_1_to_2']:.2f}x ({b['samples']} variants of "
                               f"{b['model']}, {b['groups']} parameter groups; {b['cpu_count']} CPUs, load average "
                               f"{b['load_average']:.1f} before, {b['load_average_after']:.1f} after)."]


def study_figures(res: dict) -> dict:
    """The headline of a sensitivity study's summary.json: size, cost, persistence and the
    three groups driving each outcome."""
    from handsim.studies.sensitivity.ranking import ranking
    top = {}
    for key, text in res["outcomes"].items():
        rows = ranking(res, key, 3)
        if rows:
            how = "ST" if "ST" in rows[0] else "mu_star"
            top[key] = {"text": text, "by": how, "groups": [[r["group"], r[how]] for r in rows]}
    f = res.get("morris_failures", {})
    return {"model": res["model"], "seed": res["seed"], "groups": res["groups"], "config": res["config"],
            "samples": {d: r["resumed_from"] + r["evaluated"] for d, r in res["runs"].items()},
            "seconds_per_sample": res["seconds_per_sample"], "wall_s": res["wall_s"],
            "mean_lost_equilibria": f.get("mean_lost_equilibria"), "n_equilibria": len(res["baseline"]["labels"]),
            "failed_samples": f.get("failed_samples"), "morris_samples": f.get("samples"), "top": top}


def study_table(s: dict) -> list[str]:
    rows = [[v["text"], ", ".join(f"{g} ({x:.2f})" for g, x in v["groups"]), "Sobol ST" if v["by"] == "ST" else "Morris mu*"]
            for v in s["top"].values()]
    n = " and ".join(f"{k} {v}" for k, v in s["samples"].items())
    return _table(["outcome", "driven most by", "index"], rows) + [
        "", f"{s['model']}, seed {s['seed']}, {s['groups']} parameter groups: {n} samples, "
            f"{s['seconds_per_sample']:.3f} s per sample on a worker, {s['wall_s'] / 60:.1f} min wall. "
            f"Under the same excitations a sample found an equilibrium from "
            f"{s['n_equilibria'] - s['mean_lost_equilibria']:.1f} of the {s['n_equilibria']} baseline ones on average "
            f"(however far it moved); {s['failed_samples']} of {s['morris_samples']} Morris samples found none."]


def _float32(table: str, figures: dict) -> str:
    from handsim.embedded import float32_tables
    res = figures.get("embedded_float32")
    return getattr(float32_tables, table)(res) if res else "(no single-precision study committed)"


def embedded_table(result) -> str:
    from handsim.embedded.__main__ import table
    return table(result) if result else "(no embedded study committed)"


def specific_tension_table(result) -> str:
    from handsim.studies.specific_tension import markdown
    return markdown(result) if result else "(no specific-tension study committed)"


def strength_calibration_findings(result) -> str:
    from handsim.studies.strength_calibration import findings
    return findings(result, _source_sigma()) if result else "(no strength-calibration study committed)"


def strength_calibration_table(result) -> str:
    from handsim.studies.strength_calibration import table
    return table(result) if result else "(no strength-calibration study committed)"


# ---- the result files and the sections built from them: one registry each -----------------

def _as_is(result):
    return result


@dataclass(frozen=True)
class ResultFile:
    """docs/results/<name>.json: the figures kept from one kind of run, the option that takes
    a new run's file, and how the figures are taken from that file."""

    name: str
    option: str
    help: str
    extract: Callable[[object], object] = _as_is
    file: str = ""                  # under docs/results/; default <name>.json

    @property
    def path(self) -> Path:
        return RESULTS_DIR / (self.file or f"{self.name}.json")


RESULTS = (
    ResultFile("paper", "--paper", "a paper run's results.json (make paper: results/paper/results.json)", paper_figures),
    ResultFile("bench", "--bench", "a benchmark's JSON (make bench: build/bench.json)", bench_figures),
    ResultFile("stream", "--stream", "handsim bench-stream's JSON (build/bench_stream.json)", stream_figures),
    ResultFile("opensim", "--opensim", "handsim bench-opensim's JSON (build/opensim_peer/bench_opensim.json)",
               opensim_figures),
    ResultFile("sensitivity_bench", "--sensitivity-bench",
               "python -m handsim.bench.sensitivity --json's file (build/bench_sensitivity.json)",
               sensitivity_bench_figures),
    ResultFile("study", "--study", "a sensitivity study's summary (results/sensitivity/summary.json)", study_figures),
    ResultFile("paper_eq2", "--paper-eq2",
               "a paper run's results.json on the paper's eq-2 joints (handsim paper --model hand24-paper)",
               paper_figures),
    ResultFile("passive_joints", "--passive-joints",
               "python -m handsim.studies.passive_joints --json's file (build/passive_joints.json)"),
    ResultFile("tendon_slack", "--tendon-slack",
               "python -m handsim.studies.tendon_slack --json's file (build/tendon_slack.json)"),
    ResultFile("embedded", "--embedded", "python -m handsim.embedded --study's file (build/embedded/embedded.json)"),
    ResultFile("embedded_float32", "--embedded-float32",
               "python -m handsim.embedded --float32's file (build/embedded/embedded_float32.json)"),
    ResultFile("specific_tension", "--specific-tension",
               "handsim strength's specific_tension.json (build/strength/hand24/specific_tension.json)"),
    ResultFile("strength_calibration", "--strength-calibration",
               "python -m handsim.studies.strength_calibration --json's file (build/strength_calibration.json)"),
    ResultFile("damping", "--damping", "python -m handsim.studies.damping --json's file (build/damping.json)"),
    ResultFile("operator", "--operator", "handsim operator --study's study.json (docs/results/operator/study.json)",
               file="operator/study.json"),
)
RESULT_FILES = tuple(r.name for r in RESULTS)
OPTION = {r.name: r.option for r in RESULTS}

# each generated section from the figures (a dict over RESULT_FILES)
BUILDERS = {
    "paper-table": lambda f: "\n".join(paper_table(f["paper"], f["bench"], f.get("paper_eq2"))),
    "paper-findings": lambda f: "\n".join(paper_findings(f["paper"])),
    "intrinsic-answer": lambda f: "\n".join(intrinsic_answer(f["paper"])),
    "performance-table": lambda f: "\n".join(performance_table(f["bench"])),
    "performance-notes": lambda f: "\n".join(performance_notes(f["bench"])),
    "stream-table": lambda f: "\n".join(stream_table(f["stream"])),
    "opensim-table": lambda f: "\n".join(opensim_table(f["opensim"])),
    "sensitivity-bench-table": lambda f: "\n".join(sensitivity_bench_table(f["sensitivity_bench"])),
    "study-table": lambda f: "\n".join(study_table(f["study"])),
    "joint-curves-table": lambda f: "\n".join(joint_curves_table()),
    "passive-joints-table": lambda f: passive_joints_table(f.get("passive_joints") or []),
    "passive-joints-summary": lambda f: passive_joints_summary(f.get("passive_joints") or []),
    "stability-moved": lambda f: stability_moved(f.get("passive_joints") or []),
    "tendon-slack-table": lambda f: tendon_slack_table(f.get("tendon_slack")),
    "tendon-slack-findings": lambda f: tendon_slack_findings(f.get("tendon_slack")),
    "srs-findings": lambda f: srs_findings(),
    "srs-stiffness-findings": lambda f: srs_stiffness_findings(),
    "damping-table": lambda f: _damping("table", f.get("damping")),
    "damping-findings": lambda f: _damping("findings", f.get("damping")),
    "sensitivity-findings": lambda f: sensitivity_findings(),
    "embedded-table": lambda f: embedded_table(f.get("embedded")),
    "float32-passive-start": lambda f: _float32("passive_start", f),
    "float32-paper-table": lambda f: _float32("paper_table", f),
    "float32-steps": lambda f: _float32("steps", f),
    "float32-jacobian-table": lambda f: _float32("jacobian_table", f),
    "float32-processors-table": lambda f: _float32("processors_table", f),
    "specific-tension-table": lambda f: specific_tension_table(f.get("specific_tension")),
    "strength-calibration-table": lambda f: strength_calibration_table(f.get("strength_calibration")),
    "strength-calibration-findings": lambda f: strength_calibration_findings(f.get("strength_calibration")),
    "operator-calibration-table": lambda f: _operator("calibration_table", f),
    "operator-completion-table": lambda f: _operator("completion_table", f),
    "operator-one-motion-table": lambda f: _operator("completion_table", f, one_motion=True),
    "operator-targets-table": lambda f: _operator("targets_table", f),
    "operator-findings": lambda f: _operator("variant_findings", f),
    "operator-check": lambda f: _operator("calibration_notes", f, paper=f["paper"]),
    "operator-study-notes": lambda f: _operator("study_notes", f),
    "operator-postures-note": lambda f: _operator("postures_note", f),
    "operator-cocontraction": lambda f: _operator_cocontraction(),
    "operator-success-summary": lambda f: _operator("success_summary", f, strength_ratio=_source_strength_ratio()),
}


def _source_f_max() -> list[dict]:
    """hand24's calibrated F_max blocks (handsim.derive.specific_tension: the source value, its
    PCSA), each with the model's F_max as "value"."""
    from handsim.model import read_model_file
    spec, _ = read_model_file("hand24")
    return [m["calibrated"]["f_max"] for m in spec["muscles"] if "f_max" in m.get("calibrated", {})]


def _source_strength_ratios() -> list[float]:
    """hand24's source F_max over its calibrated F_max, per calibrated muscle."""
    return [c["source_value"] / c["value"] for c in _source_f_max()]


def _source_strength_ratio() -> tuple[float, float]:
    r = _source_strength_ratios()
    return min(r), max(r)


def _source_sigma() -> tuple[float, float]:
    """hand24's source F_max over its PCSA (N/cm2), min and max."""
    r = [c["source_value"] / c["pcsa_cm2"] for c in _source_f_max()]
    return min(r), max(r)


def _operator_cocontraction() -> str:
    from handsim.operator.report import cocontraction_note
    try:
        sweep = json.loads((RESULTS_DIR / "operator" / "cocontraction.json").read_text())
    except (OSError, json.JSONDecodeError):
        sweep = None
    return cocontraction_note(sweep)


def _operator(table: str, figures: dict, **kw) -> str:
    from handsim.operator import report
    doc = figures.get("operator")
    return getattr(report, table)(doc, **kw) if doc else "(no operator study committed)"
assert set(BUILDERS) == set(SECTIONS), "every section has one builder"


def sections(figures: dict) -> dict[str, str]:
    """Every generated section's text from the figures ({result file name: figures})."""
    return {name: BUILDERS[name](figures) for name in SECTIONS}


# ---- the pages --------------------------------------------------------------------------

MARKER = re.compile(r"<!-- BEGIN ([A-Za-z0-9_-]+)")


def _pattern(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- BEGIN {re.escape(name)}[^\n]*-->\n)(.*?)(<!-- END {re.escape(name)} -->)", re.S)


def page_sections(text: str, names=SECTIONS, page: str = "README.md") -> dict[str, str]:
    """The bodies of a page's generated sections `names`; a missing one, or a section the page
    carries beyond `names`, is an error naming the page."""
    extra = sorted(set(MARKER.findall(text)) - set(names))
    if extra:
        raise FiguresError(f"{page} has generated sections readme-figures does not write there: "
                           f"{', '.join(extra)} (PAGES in handsim/readme_figures.py lists each page's sections)")
    out = {}
    for name in names:
        m = _pattern(name).search(text)
        if not m:
            raise FiguresError(f"{page} has no generated section {name!r} (<!-- BEGIN {name} ... --> ... "
                               f"<!-- END {name} -->)")
        out[name] = m.group(2).removesuffix("\n")
    return out


def readme_sections(text: str) -> dict[str, str]:
    """The README's generated sections."""
    return page_sections(text, PAGES["README.md"], "README.md")


def rewrite(text: str, new: dict[str, str], names=SECTIONS, page: str = "README.md") -> str:
    """The page with its sections `names` replaced by their new bodies."""
    page_sections(text, names, page)          # every section must be there, and no other
    for name in names:
        text = _pattern(name).sub(lambda m: m.group(1) + new[name] + "\n" + m.group(3), text)
    return text


def pages(root: Path = REPO_DIR) -> dict[str, tuple[str, ...]]:
    """PAGES, and every other docs page with no generated section (one that has one is refused
    by page_sections)."""
    out = dict(PAGES)
    for path in sorted((Path(root) / "docs").glob("*.md")):
        out.setdefault(path.relative_to(root).as_posix(), ())
    return out


def _read(path: Path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise FiguresError(f"{path} does not exist") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise FiguresError(f"{path} is not readable JSON: {exc}") from None


def committed() -> dict:
    """The committed figures: {result file name: figures}."""
    return {r.name: _read(r.path) for r in RESULTS}


def check(root: Path = REPO_DIR) -> list[str]:
    """The generated sections that differ from what the committed figures give, as
    `page: section`."""
    want = sections(committed())
    stale = []
    for page, names in pages(root).items():
        path = Path(root) / page
        if not path.is_file():
            raise FiguresError(f"{page} does not exist (it carries {', '.join(names)})")
        have = page_sections(path.read_text(), names, page)
        stale += [f"{page}: {name}" for name in names if have[name] != want[name]]
    return stale


def update(given: dict | None = None, root: Path = REPO_DIR) -> None:
    """Take the given runs' figures ({result file name: path of the run's file}; the others
    stay as committed), then rewrite every page's generated sections (each page is checked
    before any file is written)."""
    given = {k: v for k, v in (given or {}).items() if v}
    unknown = sorted(set(given) - set(RESULT_FILES))
    if unknown:
        raise FiguresError(f"no result file named {', '.join(unknown)} (known: {', '.join(RESULT_FILES)})")
    figures = {}
    for r in RESULTS:
        if r.name in given:
            figures[r.name] = r.extract(_read(given[r.name]))
        else:
            try:
                figures[r.name] = _read(r.path)
            except FiguresError:
                raise FiguresError(f"no committed {r.name} figures yet: give {r.option}") from None
    new = sections(figures)
    texts = {}
    for page, names in pages(root).items():
        path = Path(root) / page
        if not path.is_file():
            raise FiguresError(f"{page} does not exist (it carries {', '.join(names)})")
        texts[path] = rewrite(path.read_text(), new, names, page)
    for r in RESULTS:
        if r.name in given:
            write_text(r.path, json.dumps(figures[r.name], indent=1) + "\n")
    for path, text in texts.items():
        if text != path.read_text():
            write_text(path, text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="handsim readme-figures", description=__doc__.split("\n\n")[0])
    for r in RESULTS:
        ap.add_argument(r.option, dest=r.name, type=Path, help=r.help)
    ap.add_argument("--check", action="store_true",
                    help="only check that the README's and the docs pages' sections match docs/results/")
    ap.add_argument("--pages", action="store_true",
                    help="rewrite the pages' sections from the committed docs/results/*.json alone")
    args = ap.parse_args(argv)
    given = {name: getattr(args, name) for name in RESULT_FILES if getattr(args, name)}
    try:
        if args.check:
            stale = check()
            if stale:
                print(f"generated sections out of date: {'; '.join(stale)} (run handsim readme-figures)",
                      file=sys.stderr)
                return 1
            print(f"README.md and docs/*.md ({len(PAGES)} pages with generated sections) match docs/results/")
            return 0
        if not (given or args.pages):
            ap.error("give one or more of " + ", ".join(OPTION.values()) + ", or --pages or --check")
        update(given)
    except FiguresError as exc:
        print(f"handsim readme-figures: error: {exc}", file=sys.stderr)
        return 2
    taken = [OPTION[n] for n in given]
    print(("wrote docs/results/ from " + ", ".join(taken) + " and " if taken else "wrote ")
          + f"the generated sections of {', '.join(PAGES)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
