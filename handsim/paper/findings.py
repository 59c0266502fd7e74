"""The report's findings, generated from the numbers: does the model reproduce the
paper's claims, and where it does not, which part of the model explains it."""
from __future__ import annotations

import re

import numpy as np

from . import published

REPRODUCED, PARTLY, NOT = "reproduced", "partly reproduced", "not reproduced"


def _fmt_ms(h):
    return "n/a" if h is None else f"{h * 1e3:.3g} ms"


def realtime(sweep: dict) -> dict:
    cpu = sweep.get("cpu_per_step_median_s")
    h = sweep.get("max_stable_h")
    rtf = None if (cpu is None or h is None) else h / cpu
    ok = rtf is not None and rtf > 1
    return {"claim": "Real-time simulation is feasible (CPU time per step below the largest stable step)",
            "paper": f"{published.CPU_PER_STEP_S * 1e3:.2f} ms per step, stable to 3.8 ms: real-time factor "
                     f"{published.REALTIME_FACTOR}",
            "ours": (f"{cpu * 1e6:.1f} us per step (median over the sweep), stable to {_fmt_ms(h)}: real-time "
                     f"factor {rtf:.0f}" if rtf else "no stable step size"),
            "verdict": REPRODUCED if ok else NOT,
            "explanation": ("The core eliminates the activation, contraction and velocity unknowns and solves one "
                            "dense 22 x 22 system per step (design notes, 'The stepper'), with analytic Jacobians in "
                            "C; the paper's MATLAB MEX code solved the full 94 x 94 system on 2017 hardware."
                            if ok else "The core is slower than the step it needs.")}


def _phase(t: float) -> str:
    if t <= 0.2:
        return "while the excitations ramp up (0-0.2 s)"
    if t <= 1.0:
        return "during full excitation (0.2-1 s)"
    return "after the excitations drop (1 s)"


def stability_limit(sweep: dict) -> dict:
    h = sweep.get("max_stable_h")
    err = sweep.get("rms_at_max_stable_deg")
    thr = sweep.get("threshold") or {}
    at = sweep.get("at_paper_h") or {}
    err_38 = at.get("rms_deg")
    paper_h = published.MAX_STABLE_H_S
    if h is None:
        verdict = NOT
    elif h < 0.67 * paper_h:
        verdict = NOT
    elif h <= 1.5 * paper_h:
        verdict = REPRODUCED
    else:
        verdict = PARTLY
    ours = (f"stable up to h = {_fmt_ms(h)} with RMS error {err:.2g} deg there" if h is not None and err is not None
            else "no stable step size")
    if thr:
        ours += f" (bisection between the swept steps; {_fmt_ms(thr['first_unstable_h'])} fails)"
    if err_38 is not None:
        ours += f"; at h = {at['h'] * 1e3:.3g} ms the RMS error is {err_38:.2g} deg"
    order = sweep.get("error_order")
    expl = []
    if verdict == PARTLY:
        expl.append(f"The claim holds at the paper's step (stable, error {_f(err_38)} deg), and our stepper stays "
                    f"stable to a step {h / paper_h:.1f} times larger.")
    if order is not None:
        expl.append(f"The error grows smoothly with h, as h^{order:.2f} (a first-order method), and stays small "
                    "until the run fails outright: the limit is a divergence, not an accuracy threshold.")
    fail = thr.get("failure_at_first_unstable") or next((p["failure"] for p in sweep["sweep"] if not p["stable"]), "")
    m = re.search(r"t = ([0-9.eE+-]+) s", fail or "")
    if m:
        t = float(m.group(1))
        expl.append(f"The first failing run breaks at t = {t:.3g} s, {_phase(t)}, when the wrist and fingers move "
                    "fastest; a step there leaves the state's domain (the core's error -4: a contraction state "
                    "s <= 0 or a diverging linearisation).")
    expl.append("Where the limit falls depends on the fastest stiff modes and on how far one linearised step can "
                "reach: the finger inertias (ours from bone meshes scaled to myo-sim's masses), the muscle data "
                "(myo-sim's F_max, L_CEopt and tendon slack lengths, hence tendon stiffness) and the 22-DoF tree "
                "(no CMC 4/5 flexion) all differ from the paper's model, and the paper compared against ode15s at "
                "default tolerances where our reference is Radau at rtol 1e-9.")
    return {"claim": "Numerically stable up to about h = 3.8 ms, with 0.6 deg RMS error there",
            "paper": "3.80 ms, 0.6 deg against ode15s", "ours": ours, "verdict": verdict,
            "explanation": " ".join(expl)}


def _f(v, fmt=".2g"):
    return "n/a" if v is None else format(v, fmt)


def _digit(dof: str) -> str:
    if dof in ("deviation", "flexion"):
        return "wrist"
    if dof in ("cmc_flexion", "cmc_abduction", "mp_flexion", "ip_flexion"):
        return "thumb"
    m = re.match(r"(?:mcp|pm|md)(\d)_", dof)
    return {"2": "index", "3": "middle", "4": "ring", "5": "little"}.get(m.group(1) if m else "", "finger")


def local_instability(eq: dict) -> dict:
    rows = [(p, e, d["mre"], d["n_unstable"]) for p, ds in eq.items() for e, d in ds.items()]
    unstable = [r for r in rows if r[3] > 0]
    ok = len(unstable) == len(rows)
    ours = "; ".join(f"{p}/{e}: MRE {m:.2f}/s, {n} unstable" for p, e, m, n in rows)
    tcs = [1.0 / r[2] for r in rows if r[2] > 0]
    tc = f" Time constants 1/MRE: {min(tcs):.2f}-{max(tcs):.2f} s (paper: 0.1-0.6 s)." if tcs else ""
    first, others = {}, {}
    for p, ds in eq.items():
        for e, d in ds.items():
            modes = d.get("unstable_modes", [])
            if modes:
                first.setdefault(_digit(modes[0]["dof"]), []).append(f"{p}/{e}")
            for mo in modes[1:]:
                g = _digit(mo["dof"])
                others[g] = others.get(g, 0) + 1
    where = ""
    if first:
        where = (" In our model the most unstable mode is carried by the "
                 + "; ".join(f"{g} ({', '.join(v)})" for g, v in sorted(first.items(), key=lambda kv: -len(kv[1])))
                 + ".")
        if others:
            where += (" The further unstable modes are carried by the "
                      + ", ".join(f"{g} ({n})" for g, n in sorted(others.items(), key=lambda kv: -kv[1])) + ".")
    return {"claim": "The model is locally unstable at every posture, min and max effort",
            "paper": "MRE > 0 at A, B, C, L for both efforts (table 4)", "ours": ours,
            "verdict": REPRODUCED if ok else (PARTLY if unstable else NOT),
            "explanation": ("The paper attributes the instability to the extrinsic-only control of the fingers: no "
                            "muscle inserts on the proximal phalanx, so the MCP joints are not independently "
                            "controlled and the PIP cannot be extended independently (paper figure 5)." + where
                            + (" The wrist carries the weight of the whole hand with the forearm upright, and every "
                               "extrinsic finger and thumb muscle crosses it as well." if "wrist" in first else "") + tc)}


def cocontraction(eq: dict, muscles=()) -> dict:
    rows = [(p, ds["min"], ds["max"]) for p, ds in eq.items() if "min" in ds and "max" in ds]
    lower = [r for r in rows if r[2]["mre"] < r[1]["mre"]]
    verdict = REPRODUCED if len(lower) == len(rows) else (PARTLY if lower else NOT)
    ours = "; ".join(f"{p}: {a['mre']:.2f} -> {b['mre']:.2f}/s" for p, a, b in rows)
    higher = [r for r in rows if r[2]["mre"] >= r[1]["mre"]]
    if not higher:
        expl = ("Co-contraction adds muscle stiffness at the wrist; the finger muscles have no redundancy, so their "
                "excitations hardly change.")
    else:
        names = None
        for _, _, b in higher:
            full = {n for n, u in zip(muscles, b["u"]) if u > 0.9}
            names = full if names is None else names & full
        wrist_led = [r for r in higher if r[2].get("dominant_dofs") and r[2]["dominant_dofs"][0][0] in ("flexion", "deviation")]
        ws = [r[2]["wrist_stiffness"] for r in higher if r[2].get("wrist_stiffness")]
        expl = (f"At max effort the search co-contracts the wrist muscles ({', '.join(sorted(names)) or 'none'} at "
                f"u > 0.9 in every posture where the MRE rises), and the most unstable mode is a wrist mode in "
                f"{len(wrist_led)} of those {len(higher)} postures.")
        if ws:
            k_min = min(min(w["K_eig"]) for w in ws)
            g_min = min(min(w["G_eig"]) for w in ws)
            r_min = min(min(w["rest_eig"]) for w in ws)
            worst = {}
            for w in ws:
                for d in w.get("destabilising", []):
                    worst.setdefault(d["muscle"], []).append(min(d["G_deviation"], d["G_flexion"]))
            top = sorted(worst, key=lambda n: min(worst[n]))[:3]
            expl += (f" The wrist's static stiffness K = -dtau/dq (excitations fixed) then has a negative eigenvalue "
                     f"(down to {k_min:.2f} N m/rad, against small positive values at min effort). Its moment-arm "
                     f"part G = -sum F dr/dq, proportional to the muscle forces, reaches {g_min:.2f} N m/rad, while "
                     f"the muscles' own force-length and tendon stiffness (the rest of K, smallest eigenvalue "
                     f"{r_min:.2f} N m/rad) does not make up for it in every direction. A muscle adds negative "
                     f"stiffness when its moment arm grows as the joint turns the way it pulls; in our wrist paths "
                     f"(polynomial fits to myo-sim's MuJoCo tendon lengths) the largest such terms come from "
                     f"{', '.join(top)}. So in this model co-contraction at full force destabilises the wrist: the "
                     f"muscle paths and forces (myo-sim's geometry and F_max) explain the difference. How much "
                     f"co-contraction the paper's max-effort solutions (SNOPT, a local optimum of a maximisation) "
                     f"had, and how its moment arms vary, the paper does not say.")
    return {"claim": "Co-contraction (max effort) lowers the MRE, but does not remove the instability",
            "paper": "; ".join(f"{p}: {v['min']} -> {v['max']}/s" for p, v in published.MRE.items()),
            "ours": ours, "verdict": verdict, "explanation": expl}


def postures_held(eq: dict) -> dict:
    worst = []
    for p, ds in eq.items():
        d = ds["min"]["posture_error_deg"]
        k = max(d, key=lambda n: abs(d[n]))
        worst.append((p, k, d[k], ds["min"]["posture_error_rms_deg"]))
    exact = [w for w in worst if abs(w[2]) < 1.0]
    return {"claim": "The active equilibria hold the ASL postures",
            "paper": "joint angles match the required posture (a constraint of the optimisation)",
            "ours": "; ".join(f"{p}: worst {k} {v:+.1f} deg, RMS {r:.1f} deg" for p, k, v, r in worst),
            "verdict": REPRODUCED if len(exact) == len(worst) else (PARTLY if exact else NOT),
            "explanation": ("With extrinsic muscles only the middle and ring fingers have three muscles (FDS, FDP, "
                            "EDC) for four DoFs and muscles only pull, so the search first minimises the posture "
                            "error. In a fist FDP must out-pull the stretched EDC at the DIP, which over-flexes the "
                            "PIP that EDC cannot extend on its own; the nearest equilibrium opens the DIP and PIP "
                            "instead. The thumb's four muscles also cross the wrist, so a thumb posture costs wrist "
                            "balance. The paper's 23rd DoF (coupled CMC 4/5 flexion) and its muscle data may have let "
                            "its postures be met exactly.")}


def simulation_motion(ts: dict) -> dict:
    s = ts["summary"]
    wf = s["wrist_flexion_deg"]
    ff = s["finger_flexion_mean_deg"]
    drops = wf["0.2s"] > 10 and wf["4s"] > 10
    fist = s["finger_flexion_peak_mean_deg"] > 45
    relax = ff["4s"] < s["finger_flexion_peak_mean_deg"] - 10
    ok = drops and fist and relax
    ours = (f"wrist flexion {wf['0.2s']:.1f} deg at 0.2 s, {wf['1s']:.1f} at 1 s, {wf['4s']:.1f} at 4 s; "
            f"mean finger flexion peaks at {s['finger_flexion_peak_mean_deg']:.1f} deg during full excitation "
            f"and is {ff['2s']:.1f} deg at 2 s, {ff['4s']:.1f} deg at 4 s")
    expl = ["The passive start (wrist straight, forearm upright) is not an equilibrium under gravity: the hand "
            "drops forward while the excitations ramp up, and at full excitation the flexors out-pull the "
            "extensors at the wrist and in the fingers."]
    at1, pep = s.get("at_1s_deg", {}), s.get("q_pep_deg", {})
    ext = [n for n in at1 if n[:2] in ("pm", "md") and at1[n] < pep.get(n, 0.0) - 2.0]
    if ext:
        expl.append(f"Not all finger joints flex: {', '.join(ext)} extend at full excitation "
                    f"({', '.join(f'{at1[n]:.1f}' for n in ext)} deg at 1 s) because of the myo-sim muscle data "
                    "(e.g. EDCL's F_max of 139.4 N against the little finger's FDSL and FDPL).")
    return {"claim": "Test simulation: the wrist flexes quickly (the hand drops forward) and stays down; the fingers "
                     "flex to a fist during full excitation and then slowly relax",
            "paper": "figure 2 and section 3", "ours": ours,
            "verdict": REPRODUCED if ok else (PARTLY if (drops or fist) else NOT), "explanation": " ".join(expl)}


def reference_solver(sweep: dict) -> dict:
    ref = sweep.get("reference", {})
    mean = ref.get("mean_step_s")
    chk = ref.get("check") or {}
    return {"claim": "The stiff reference needs small steps",
            "paper": "ode15s (default tolerances) averaged 0.14 ms steps",
            "ours": (f"Radau at rtol {ref.get('rtol', float('nan')):g}: {ref.get('nsteps')} steps, mean "
                     f"{mean * 1e3:.3f} ms, {ref.get('cpu_s', float('nan')):.0f} s CPU"
                     + (f"; against rtol {chk['rtol']:g}: RMS {chk['rms_deg']:.1e} deg" if chk else "")
                     if mean else "n/a"),
            "verdict": REPRODUCED if mean and mean < 1e-3 else PARTLY,
            "explanation": "Both are stiff solvers; ours runs at a far tighter tolerance than ode15s's default "
                           "(rtol 1e-3), so its steps are of the same order."}


def all_findings(results: dict) -> list[dict]:
    out = []
    if "test_simulation" in results:
        out.append(simulation_motion(results["test_simulation"]))
    sw = results.get("step_size")
    if sw:
        out += [realtime(sw), stability_limit(sw), reference_solver(sw)]
    eq = results.get("equilibria")
    if eq:
        out.append(postures_held(eq))
        out.append(local_instability(eq))
        if all("min" in d and "max" in d for d in eq.values()):
            out.append(cocontraction(eq, results.get("model", {}).get("muscle_names", ())))
    return out
