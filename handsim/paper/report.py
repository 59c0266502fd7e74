"""report.md from the results dict: tables with the paper's values beside ours, the
figures embedded, the findings."""
from __future__ import annotations

import numpy as np

from handsim.derive.postures import POSTURES_SOURCE
from handsim.studies.sensitivity.ranking import ranking
from handsim.paper import published


def _f(v, fmt=".3g", none="n/a"):
    if v is None:
        return none
    if isinstance(v, float) and not np.isfinite(v):
        return none
    return format(v, fmt)


def _table(header, rows) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def _figure(figs: dict, key: str, caption: str) -> str:
    return f"![{caption}]({figs[key]})\n\n*{caption}*\n" if key in figs else ""


def header(res: dict) -> str:
    m = res["model"]
    mode = ("quick (`--quick`: 5 step sizes, the reference checked against rtol 1e-8)" if res["quick"]
            else "full (17 step sizes, the reference checked against rtol 1e-10)")
    names = {"simulation": "test simulation", "sweep": "step-size sweep", "equilibria": "equilibria and stability"}
    parts = res.get("parts", list(names))
    if set(parts) != set(names):
        mode += "; only the " + " and the ".join(names[p] for p in parts)
    d = res.get("durations_s", {})
    lines = [
        "# Reproduction of Blana et al. 2017, \"Real-time simulation of hand motion for prosthesis control\"",
        "",
        f"Model `{m['name']}` ({m['nq']} DoF, {m['nmus']} muscles, {m['nx']} states; GUID `{m['guid']}`). "
        f"{m.get('dof_count_note', '')}. Run: {mode}; written by `python -m handsim.paper`.",
        "",
        "Durations (wall clock, s): " + ", ".join(f"{k.replace('_', ' ')} {v:.1f}" for k, v in d.items())
        + (f"; the equilibria were {res['equilibria_source']}" if res.get("equilibria_source") else "") + ".",
        "",
    ]
    return "\n".join(lines)


def summary(res: dict) -> str:
    sw = res.get("step_size", {})
    rows = [
        ["DoF / states", f"{published.DOF_COUNT} / {published.STATE_COUNT}",
         f"{res['model']['nq']} / {res['model']['nx']}"],
        ["CPU time per step", f"{published.CPU_PER_STEP_S * 1e3:.2f} ms",
         f"{_f((sw.get('cpu_per_step_median_s') or float('nan')) * 1e6, '.1f')} us"],
        ["largest stable h", f"{published.MAX_STABLE_H_S * 1e3:.2f} ms",
         f"{_f((sw.get('max_stable_h') or float('nan')) * 1e3)} ms"],
        ["RMS error there", f"{published.RMS_AT_MAX_STABLE_DEG:g} deg", f"{_f(sw.get('rms_at_max_stable_deg'))} deg"],
        ["real-time factor at that h", f"{published.REALTIME_FACTOR}", _f(sw.get("realtime_factor_at_max_stable"), ".0f")],
        ["reference mean step", f"{published.ODE15S_MEAN_STEP_S * 1e3:.2f} ms (ode15s)",
         f"{_f((sw.get('reference', {}).get('mean_step_s') or float('nan')) * 1e3)} ms (Radau rtol "
         f"{sw.get('reference', {}).get('rtol', float('nan')):g})"],
    ]
    eq = res.get("equilibria", {})
    for p in eq:
        pm = published.MRE.get(p, {})
        rows.append([f"MRE {p} min / max (1/s)", f"{pm.get('min', 'n/a')} / {pm.get('max', 'n/a')}",
                     " / ".join(f"{eq[p][e]['mre']:.2f}" if e in eq[p] else "n/a" for e in ("min", "max"))])
    st = res.get("intrinsic_study")
    if st:
        c = st["counts"]
        rows.append(["unstable equilibria with the intrinsic muscles (section 6)", "not tested",
                     f"hand37: {c['unstable']['hand37']} of {c['equilibria']} (hand24: {c['unstable']['hand24']})"])
    return "## Summary\n\n" + _table(["quantity", "paper", "ours"], rows) + "\n"


def simulation_section(res: dict, figs: dict) -> str:
    ts = res.get("test_simulation")
    if not ts:
        return ""
    s = ts["summary"]
    src = ("the FMU through fmpy (" + ts["fmu"] + ")" if ts["source"] == "fmu"
           else "the core stepper (no FMU: " + ts["fmu"] + ")")
    rows = [[f"{k}", _f(s["wrist_flexion_deg"][k], ".1f"), _f(s["wrist_deviation_deg"][k], ".1f")]
            for k in s["wrist_flexion_deg"]]
    text = [
        "## 1. Test simulation (figure 2)",
        "",
        f"Every excitation ramps from 0 to 1 over 0-0.2 s, holds 1 until 1.0 s, then 0 until 4 s; passive "
        f"start (wrist straight, fingers at relaxed extension, forearm upright). Run through {src}, "
        f"h = {ts['h'] * 1e3:g} ms ({ts['n_steps']} steps, {ts['wall_s']:.2f} s wall). The core stepper fed "
        f"the same inputs agrees to {ts['max_diff_to_core_deg']:.2g} deg.",
        "",
        _table(["time", "wrist flexion (deg)", "wrist deviation (deg)"], rows),
        "",
        f"Mean flexion of the finger joints (MCP, PIP, DIP of digits 2-5): peak "
        f"{s['finger_flexion_peak_mean_deg']:.1f} deg during full excitation; "
        + ", ".join(f"{k}: {v:.1f}" for k, v in s["finger_flexion_mean_deg"].items()) + " deg.",
        "",
        _figure(figs, "test_simulation", "Figure 2: all angles against time (positive wrist flexion: palmar; "
                "thumb flexion is negative)"),
    ]
    return "\n".join(text)


def sweep_section(res: dict, figs: dict) -> str:
    sw = res.get("step_size")
    if not sw:
        return ""
    ref = sw["reference"]
    chk = ref.get("check")
    rows = []
    for p in sw["sweep"]:
        rows.append([f"{p['h'] * 1e3:.4g}", p["n_steps"], _f(p["rms_deg"]), _f(p["cpu_per_step_s"] and p["cpu_per_step_s"] * 1e6, ".1f"),
                     _f(p["realtime_factor"], ".0f"), "yes" if p["stable"] else "no", p["failure"] or ""])
    thr = sw.get("threshold") or {}
    text = [
        "## 2. Step size (figure 3)",
        "",
        "For each h the test runs on the grid t_k = k h up to the last whole step in 4 s, with the "
        "excitation sampled at the grid points (as the FMU does); an h that does not divide 0.2 s and 1.0 s "
        "sees the breakpoints at the next grid point, which is part of its error. The reference is scipy's "
        f"Radau (exact Jacobian, restarted at the breakpoints) at rtol {ref['rtol']:g}, atol {ref['atol']:g}, "
        "kept as dense output and compared at every grid point; the RMS is over all angles and all points. "
        "Stable: every step completed (a step raising CoreError is unstable) and RMS < 5 deg. CPU time per step: "
        "`Model.simulate_steps` (all steps in one call to the core, no Python timed), process CPU time, median "
        "over repetitions, on this machine.",
        "",
        f"Reference: {ref['nsteps']} steps (mean {ref['mean_step_s'] * 1e3:.3f} ms; the paper's ode15s averaged "
        f"{published.ODE15S_MEAN_STEP_S * 1e3:.2f} ms), {ref['nfev']} evaluations of g, {ref['cpu_s']:.0f} s CPU."
        + (f" Its own error, against Radau at rtol {chk['rtol']:g} on a 1 ms grid: RMS {chk['rms_deg']:.2e} deg, "
           f"max {chk['max_deg']:.2e} deg" + (" (an upper bound: the check run is the looser one)"
                                              if chk["rtol"] > ref["rtol"] else "") + "." if chk else ""),
        "",
        _table(["h (ms)", "steps", "RMS error (deg)", "CPU/step (us)", "real-time factor", "stable", "failure"], rows),
        "",
        f"**Largest stable h**: {_f((sw['max_stable_h'] or float('nan')) * 1e3)} ms, RMS error "
        f"{_f(sw['rms_at_max_stable_deg'])} deg there (paper: {published.MAX_STABLE_H_S * 1e3:.2f} ms, "
        f"{published.RMS_AT_MAX_STABLE_DEG:g} deg). Largest swept h with it and every "
        f"smaller swept h stable: {_f((sw.get('max_stable_h_swept') or float('nan')) * 1e3)} ms "
        f"(RMS {_f(sw.get('rms_at_max_stable_swept_deg'))} deg); from there a bisection towards the next, unstable, "
        f"swept h refines the limit. Observed order of the error (slope up to 2 ms): {_f(sw.get('error_order'))}.",
    ]
    if thr:
        text.append(f"Bisection ({thr['bisection_steps']} steps): stable at {thr['last_stable_h'] * 1e3:.4g} ms "
                    f"(RMS {_f(thr['rms_at_last_stable_deg'])} deg), unstable at {thr['first_unstable_h'] * 1e3:.4g} ms "
                    f"({thr['failure_at_first_unstable']}).")
    at = sw.get("at_paper_h")
    if at:
        text.append(f"At h = {at['h'] * 1e3:.4g} ms (nearest to the paper's {published.MAX_STABLE_H_S * 1e3:.2g} ms): "
                    f"RMS {_f(at['rms_deg'])} deg.")
    text += ["", _figure(figs, "step_size", "Figure 3: error against the reference and CPU time per step against h")]
    return "\n".join(text)


def posture_section(res: dict, figs: dict) -> str:
    eq = res.get("equilibria")
    if not eq:
        return ""
    targets = res["postures"]["targets_deg"]
    dofs = res["model"]["dof_names"]
    misses = res["postures"].get("thumb_target_miss_mm", {})
    text = [
        "## 3. Postures A, B, C, L and their active equilibria (table 3, figure 4)",
        "",
        "Targets (stored in the model file's `postures`, derived by `handsim/derive/postures.py`): "
        + POSTURES_SOURCE + ".",
        "",
    ]
    if misses:
        text.append("Thumb-tip distance from its target after the fit: "
                    + ", ".join(f"{k} {v:.1f} mm" for k, v in misses.items())
                    + " (the model's thumb does not reach further within its ranges).")
        text.append("")
    rows = [[p, published.POSTURES.get(p, "")] + [f"{targets[p][d]:.1f}" for d in dofs] for p in targets]
    text += [_table(["posture", "paper's description"] + dofs, rows), "",
             _figure(figs, "postures", "Target postures from the model's forward kinematics (anterior and lateral "
                     "views, as the paper's figure 1)"), ""]
    text += [
        "Active equilibrium (eq 8): f(x, 0, u) = 0 with 0 <= u <= 1, lexicographic: first the smallest posture "
        "error (sum of squared angle errors) an equilibrium allows (digit by digit from fixed starts, then the "
        "wrist, then the whole hand's KKT conditions by Newton), then the least or the most sum of u^2 with the "
        "angles pulled to the first stage's; every answer is a strict KKT point, so it is the same on every "
        "machine to round-off; a Newton polish on q makes the residual exact. "
        "`handsim.equilibrium.equilibrium(model, posture, effort)`.",
        "",
    ]
    rows = []
    for p, ds in eq.items():
        for e, d in ds.items():
            rows.append([p, e, f"{d['residual']:.1e}", f"{d['effort_value']:.3f}", f"{d['posture_error_max_deg']:.2f}",
                         f"{d['posture_error_rms_deg']:.2f}", "yes" if d["success"] else "no", d["status"]])
    text += [_table(["posture", "effort", "max abs f(x,0,u)", "sum u^2", "max posture error (deg)",
                     "RMS posture error (deg)", "residual <= 1e-8", "solver status"], rows), ""]
    rows = []
    for p, ds in eq.items():
        for e, d in ds.items():
            rows.append([f"{p} {e}"] + [f"{d['posture_error_deg'][n]:+.1f}" for n in dofs])
    text += ["Remaining posture error per DoF (reached minus target, deg):", "",
             _table(["equilibrium"] + dofs, rows), "",
             _figure(figs, "reached", "The equilibria's angles (min effort, solid) over the targets (dashed)"),
             _figure(figs, "excitations", "Figure 4: the excitations of each equilibrium, min and max effort")]
    return "\n".join(text)


def stability_section(res: dict, figs: dict) -> str:
    eq = res.get("equilibria")
    if not eq:
        return ""
    rows = []
    for p, ds in eq.items():
        pm = published.MRE.get(p, {})
        for e, d in ds.items():
            dom = ", ".join(f"{n} {w:.2f}" for n, w in d["dominant_dofs"])
            rows.append([p, e, pm.get(e, "n/a"), f"{d['mre']:.2f}", _f(d["time_constant"], ".3f"), d["n_unstable"],
                         dom, _f(d.get("eig_check_rel_err"), ".1e")])
    text = [
        "## 4. Stability (table 4)",
        "",
        "At each equilibrium A = -(df/dxdot)^-1 df/dx (eq 10, the core's analytic Jacobians); MRE is the largest "
        "real part of its eigenvalues, 1/MRE its time constant. Dominant DoFs: the angle components of the most "
        "unstable eigenvector, as shares of their squared norm. Check: the eigenvalues of a finite-difference "
        "linearisation of g(x, u) (`Model.state_derivative`, central differences with one Richardson step), "
        "paired one to one; largest |difference| / max(|lambda|, 1/s).",
        "",
        _table(["posture", "effort", "paper MRE (1/s)", "our MRE (1/s)", "1/MRE (s)", "unstable eigenvalues",
                "dominant DoFs of the most unstable mode", "eigenvalue check"], rows),
        "",
    ]
    rows = []
    for p, ds in eq.items():
        for e, d in ds.items():
            w = d.get("wrist_stiffness")
            if w:
                rows.append([p, e, ", ".join(f"{v:.2f}" for v in w["K_eig"]), ", ".join(f"{v:.2f}" for v in w["G_eig"]),
                             ", ".join(f"{v:.2f}" for v in w["rest_eig"]), f"{w['muscle_force_N']:.0f}"])
    text += [
        "Wrist stiffness at each equilibrium (eigenvalues of the symmetric part, N m/rad): K = -dtau/dq with the "
        "excitations fixed and the muscles in force balance; G = -sum F dr/dq, the part from the moment arms "
        "changing with the angle at fixed muscle forces; K - G the rest (muscle force-length and tendon, passive, "
        "gravity). A negative eigenvalue is a direction in which the wrist is statically unstable. Total muscle force "
        "in N.",
        "",
        _table(["posture", "effort", "K", "G (moment arms)", "K - G", "sum of muscle forces (N)"], rows),
        "",
        _figure(figs, "mre", "Table 4 as bars: our MRE beside the paper's"),
        _figure(figs, "eigenvalues", "Eigenvalues of A in the complex plane (symmetric-log axes)"),
    ]
    return "\n".join(text)


def _mods(d: dict, names=("hand24", "hand37"), fmt=".2f", key="mre") -> list:
    return [_f(d[n][key], fmt) for n in names]


def _mode_dofs(m: dict) -> str:
    return ", ".join(f"{n} {w:.2f}" for n, w in m["dominant_dofs"])


def intrinsic_section(res: dict, figs: dict) -> str:
    st = res.get("intrinsic_study")
    if not st:
        return ""
    ext, intr = "hand24", "hand37"
    models = st["models"]
    added = models[intr].get("added_muscles", [])
    cells = [(p, e) for p in st["postures"] for e in st["efforts"]]
    text = [
        "## 6. Do intrinsic muscles stabilise the hand?",
        "",
        "The paper's Discussion attributes the instability of its extrinsic-only model to the missing intrinsic "
        "muscles (no extrinsic muscle inserts on the proximal phalanx, so the MCP joint is uncontrolled and the PIP "
        "cannot be extended on its own) and suggests that adding them would leave no DoF uncontrolled. "
        f"`{intr}` is `{ext}` ({models[ext]['nmus']} muscles, {models[ext]['nx']} states) plus myo-sim's "
        f"{len(added)} intrinsic muscles ({', '.join(added)}; {models[intr]['nx']} states), with the same skeleton, "
        "passive joints and posture targets. Both models' equilibria come from the same search (section 3) and "
        "their stability from the same linearisation (section 4); "
        f"{ext}'s equilibria: {models[ext]['equilibria_source']}; {intr}'s: {models[intr]['equilibria_source']}.",
        "",
    ]
    rows = []
    for p, e in cells:
        d = st[p][e]
        rows.append([p, e] + _mods(d) + _mods(d, fmt="d", key="n_unstable")
                    + _mods(d, key="posture_error_max_deg", fmt=".1f") + _mods(d, key="posture_error_rms_deg", fmt=".1f")
                    + [" / ".join(f"{d[n]['residual']:.0e}" for n in (ext, intr))])
    text += [_table(["posture", "effort", f"MRE {ext} (1/s)", f"MRE {intr} (1/s)", f"unstable {ext}",
                     f"unstable {intr}", f"max posture error {ext} (deg)", f"max posture error {intr} (deg)",
                     f"RMS posture error {ext} (deg)", f"RMS posture error {intr} (deg)",
                     "max abs f(x,0,u)"], rows), ""]
    checks = {n: [st[p][e][n]["eig_check_rel_err"] for p, e in cells if st[p][e][n].get("eig_check_rel_err") is not None]
              for n in (ext, intr)}
    if all(checks.values()):
        text += ["Eigenvalue check (as in section 4, against a finite-difference linearisation): largest relative "
                 f"difference {max(checks[ext]):.1e} for {ext}, {max(checks[intr]):.1e} for {intr}.", ""]
    text += ["**Conclusion** (generated from the numbers of this section):", ""]
    text += [f"- {s}" for s in st["conclusion"]]
    text += ["", _figure(figs, "intrinsic_mre", f"MRE of {ext} and {intr} per posture and effort (log scale; the "
                         "number of unstable eigenvalues above each bar)"), ""]
    # where the unstable modes are
    text += [f"Unstable eigenvalues of {intr} (a complex pair counts twice, as in the tables). Wrist or digit: "
             "the group of DoFs with the largest share of the eigenvector's angle part (squared components); "
             "dominant DoFs: the three largest shares.", ""]
    rows = []
    for p, e in cells:
        for m in st[p][e][intr]["unstable_modes"]:
            lam = f"{m['re']:.2f}" + (f" {'+' if m['im'] >= 0 else '-'} {abs(m['im']):.2f}i" if m["im"] else "")
            rows.append([p, e, lam, f"{m['group']} {m['group_share']:.2f}", _mode_dofs(m)])
    text += [_table(["posture", "effort", "eigenvalue (1/s)", "wrist or digit (share)", "dominant DoFs (shares)"], rows)
             if rows else f"{intr} has no unstable eigenvalue at these equilibria.", ""]
    c = st["counts"]
    groups = list(next(iter(c["unstable_by_group"].values())))
    joints = sorted({k for m in (ext, intr) for k in c["unstable_by_joint"][m]})
    rows = [[m] + [c["unstable_by_group"][m].get(g, 0) for g in groups] + [c["n_unstable_total"][m]]
            + [c["unstable_by_joint"][m].get(j, 0) for j in joints] for m in (ext, intr)]
    text += [f"Unstable eigenvalues per wrist or digit, and by the joint of the eigenvector's largest angle component, "
             f"over the {c['equilibria']} equilibria:", "",
             _table(["model"] + groups + ["total"] + [f"largest: {j}" for j in joints], rows), ""]
    rows = []
    for p, e in cells:
        for n in (ext, intr):
            ms = st[p][e][n].get("most_unstable_stiffness")
            if not ms:
                continue
            worst = "; ".join(f"{d['muscle']} {d['stiffness']:.3f} ({d['force_N']:.0f} N, u {d['u']:.2f})"
                              for d in ms["destabilising"])
            rows.append([p, e, n, f"{ms['stiffness']:.3f}", f"{ms['muscles']:.3f}", f"{ms['moment_arm_part']:.3f}",
                         f"{ms['passive_and_gravity']:.3f}", worst])
    text += ["Static stiffness along the most unstable mode (v^T K v for the unit angle part v of its eigenvector, "
             "K = -dtau/dq with the excitations fixed and every muscle in force balance; N m/rad; negative: the "
             "joints diverge along v): the muscles' part, of which the part from the moment arms changing with the "
             "angle at fixed forces, the passive joints and gravity, and the muscles with the most negative parts "
             "(their force and excitation).", "",
             _table(["posture", "effort", "model", "stiffness", "muscles", "of which moment arms",
                     "passive and gravity", "most destabilising muscles"], rows), ""]
    rows = []
    for p, e in cells:
        d = st[p][e]
        passive = ", ".join(f"{x['muscle']} {x['force_N']:.1f} N" for x in d[intr]["muscle_force_N"]["intrinsic_without_excitation"])
        rows.append([p, e, f"{d[ext]['muscle_force_N']['extrinsic']:.0f}", f"{d[intr]['muscle_force_N']['extrinsic']:.0f}",
                     f"{d[intr]['muscle_force_N']['intrinsic']:.0f}", f"{d[ext]['effort_value']:.3f}",
                     f"{d[intr]['effort_value']:.3f}", passive or "none"])
    text += ["Muscle forces at the equilibria (sums, N) and effort (sum of u^2):", "",
             _table(["posture", "effort", f"extrinsic {ext}", f"extrinsic {intr}", f"intrinsic {intr}",
                     f"sum u^2 {ext}", f"sum u^2 {intr}", "intrinsic muscles pulling without excitation"], rows), ""]
    partner = st.get("partner", {}).get("model")
    dofs = res["model"]["dof_names"]
    if partner:
        rows = [[f"{p} {e}"] + [f"{st[p][e][partner]['posture_error_deg'][n]:+.1f}" for n in dofs] for p, e in cells]
        text += [f"Remaining posture error of {partner} per DoF (reached minus target, deg; {res['model']['name']}'s "
                 "is in section 3):", "", _table(["equilibrium"] + dofs, rows), ""]
    text += [_figure(figs, "intrinsic_eigenvalues", f"Real parts of the eigenvalues of A near the origin, {ext} "
                         f"and {intr} (symmetric-log axis; filled: unstable)")]
    return "\n".join(text)


def findings_section(findings: list) -> str:
    text = ["## 5. Findings", ""]
    for k, f in enumerate(findings, 1):
        text += [f"**{k}. {f['claim']}: {f['verdict']}.** Paper: {f['paper']}. Ours: {f['ours']}.", "",
                 f"{f['explanation']}", ""]
    return "\n".join(text)


def differences(res: dict) -> str:
    """The known differences from the paper's model, from the model's own records."""
    m = res["model"]
    src = m.get("data_sources", {})
    ref = res.get("step_size", {}).get("reference", {})
    lines = ["## Known model differences", "",
             f"- {m['nq']} DoF and {m['nx']} states, not {published.DOF_COUNT} and {published.STATE_COUNT}"
             + (f": {m['dof_count_note']}" if m.get("dof_count_note") else "") + ".",
             f"- Muscle data: {'; '.join(src.get('muscles', ['unrecorded']))} (the model file records each value's "
             "source).",
             f"- Segment inertias: {'; '.join(src.get('inertia', ['unrecorded']))}; no armature.",
             f"- Reference solver: scipy's Radau at rtol {ref.get('rtol', float('nan')):g} where the paper used "
             "MATLAB's ode15s at its defaults; optimiser: scipy (bounded least squares, SLSQP) where the paper used "
             "SNOPT.",
             "- Posture targets: the paper gives no joint angles; ours are chosen from its descriptions (section 3).",
             ""]
    return "\n".join(lines)


def opensim_section(res: dict) -> str:
    """Section 7: the same test in OpenSim, on the model exported from the same file."""
    r = res.get("opensim_peer")
    if not r:
        return ""
    rows = [["handsim", f"h = {r['handsim']['h'] * 1e3:g} ms", "yes", f"{r['duration_s']:g}",
             _f(r["handsim"]["cpu_per_sim_s"], ".3g"), _f(r["handsim"]["real_time_factor"], ".3g"), ""]]
    for label, o in r["opensim"].items():
        rows.append([f"OpenSim {label}", o["integrator"], "yes" if o["completed"] else "no", _f(o["reached_s"], ".3g"),
                     _f(o["cpu_per_sim_s"], ".3g"), _f(o["real_time_factor"], ".3g"),
                     _f(o["rms_vs_handsim_deg"], ".2f") if o["reached_s"] else ""])
    fav = r.get("most_favourable")
    text = ["## 7. The same test in OpenSim", "",
            f"The model exported to OpenSim {r['opensim_version']} (`handsim export-osim`: the same bodies, joints, "
            f"paths and passive moments, checked against handsim to 1e-9), muscles {r.get('opensim_muscle', r['muscle_model'])}; the paper's "
            f"test over {r['duration_s']:g} s" + (" (quick)" if r["quick"] else "") + f", each run capped at "
            f"{r['cap_s']:g} s of wall time. CPU time per simulated second ({r['timing']}); RMS joint-angle "
            "difference to handsim on the same excitations.", "",
            _table(["run", "integrator", "completes", "reached (s)", "CPU s per simulated s", "real-time factor",
                    "RMS vs handsim (deg)"], rows), ""]
    if fav:
        best = r["opensim"][fav]
        text.append(f"The most favourable OpenSim setting, {fav}, runs at {best['real_time_factor']:.3g} times real time, "
                    f"handsim at {r['handsim']['real_time_factor']:.3g}.")
    else:
        text.append("No OpenSim setting completed the test.")
    spread = r.get("integrator_spread", {})
    if spread:
        worst = max(v["rms_deg"] for v in spread.values())
        text.append(f"The OpenSim integrators agree with each other to {worst:.3g} deg RMS where they ran, so the "
                    "difference to handsim is the muscle model's.")
    return "\n".join(text) + "\n"


def _ranked(s: dict, key: str, n: int) -> tuple[list, str]:
    """(table rows, "sobol" or "morris") of the groups driving outcome `key`."""
    rows = ranking(s, key, n)
    if not rows:
        return [], ""
    if "ST" in rows[0]:
        return [[r["group"], f"{r['ST']:.2f} +- {r['ST_conf']:.2f}", f"{r['S1']:.2f} +- {r['S1_conf']:.2f}"]
                for r in rows], "sobol"
    return [[r["group"], f"{r['mu_star']:.3g}", f"{r['sigma']:.3g}"] for r in rows], "morris"


def sensitivity_section(res: dict, figs: dict) -> str:
    """Section 8: which parameters drive the instability, from a sensitivity study's
    summary (python -m handsim.studies.sensitivity; the paper run's --sensitivity DIR)."""
    s = res.get("sensitivity")
    if not s:
        return ""
    cfg, runs = s["config"], s.get("runs", {})
    n_samples = sum(r.get("resumed_from", 0) + r.get("evaluated", 0) for r in runs.values())
    base = ", ".join(f"{lb} {m:.2f}" for lb, m in zip(s["baseline"]["labels"], s["baseline"]["mre"]))
    ranges = "; ".join(f"{k} x{v['lower']:g}..{v['upper']:g} ({v['source']})" for k, v in s["ranges"].items())
    text = ["## 8. Which parameters drive the instability", "",
            f"A global sensitivity study (`python -m handsim.studies.sensitivity`, seed {s['seed']}) on `{s['model']}` "
            f"(GUID `{s['guid']}`): {s['groups']} parameter groups ({s['resolution']} resolution), each a factor on "
            f"the model file's values: {ranges}. Per sample every baseline equilibrium's excitations are kept and "
            "the variant's equilibrium is solved from the baseline state (the core's Newton iteration), then "
            "linearised" + (" (--reoptimise: every equilibrium searched afresh)" if s.get("reoptimise") else "")
            + f"; the paper's test runs from the variant's passive start. Morris screening, "
            f"{cfg['morris_trajectories']} trajectories, over all groups; then Sobol (Saltelli) indices, N = "
            f"{cfg['sobol_n']}, over the {len(s.get('sobol_groups', []))} groups with the largest normalised "
            f"Morris mu*. {n_samples} samples, {s['seconds_per_sample']:.3f} s each on a worker. Baseline MRE "
            f"(1/s): {base}.", ""]
    f = s.get("morris_failures", {})
    if f:
        share = ", ".join(f"{k} {v:.0%}" for k, v in f.get("found_share", {}).items())
        text += [f"Of the Morris samples, {f['failed_samples']} of {f['samples']} failed (no equilibrium near any "
                 "baseline one, or an error); on average "
                 f"{_f(f.get('mean_lost_equilibria'), '.2f')} of the {len(s['baseline']['labels'])} equilibria "
                 "had no equilibrium near them under the same excitations"
                 + (f" (the share of samples in which one was found: {share})" if share else "")
                 + (f"; the passive start the paper's test runs from was found near the baseline's in "
                    f"{f['passive_start_share']:.0%} of them" if f.get("passive_start_share") is not None else "")
                 + (". Under the same control most equilibria do not persist through parameter changes of this size: "
                    "the stability outcomes below are over those that do"
                    if (f.get("mean_lost_equilibria") or 0) > len(s["baseline"]["labels"]) / 2 else "")
                 + ". Undefined outcomes are replaced by "
                 "the mean of the defined ones before the analysis (which biases the indices towards zero).", ""]
    from handsim.studies.sensitivity.findings import spread_finding
    spread = spread_finding(s)
    if spread:
        text += [spread + " (Newton's iteration starts from the baseline state, and nothing bounds how far "
                 "it may go.)", ""]
    for key in s["outcomes"]:
        rows, how = _ranked(s, key, 8)
        if not rows:
            continue
        head = ["group", "ST (total)", "S1 (first order)"] if how == "sobol" else ["group", "Morris mu*", "sigma"]
        text += [f"**{s['outcomes'][key]}** ({'Sobol, 95 % intervals' if how == 'sobol' else 'Morris'}): "
                 f"driven most by {rows[0][0]}" + (f", then {rows[1][0]} and {rows[2][0]}" if len(rows) > 2 else "")
                 + ".", "", _table(head, rows), ""]
    text += [_figure(figs, "sensitivity_morris", "Morris screening: mu* against sigma per outcome"),
             _figure(figs, "sensitivity_sobol", "Sobol indices S1 and ST with 95 % confidence intervals")]
    return "\n".join(text) + "\n"


def stabilisers_section(res: dict) -> str:
    """Sections 9 and 10: passive finger structures and stretch reflexes (run with --stabilisers)."""
    if "stabilisers" not in res:
        return ""
    from handsim.studies import reflex
    from handsim.studies import stabilisers
    text = stabilisers.report(res["stabilisers"]).replace("## Passive", "## 9. Passive", 1)
    text += "\n![MRE per equilibrium and variant](stabilisers_mre.png)\n\n"
    if "reflex" in res:     # its figures are linked by the section itself
        text += reflex.report(res["reflex"]).replace("## Stretch", "## 10. Stretch", 1)
    return text


def write_report(res: dict, figs: dict, findings: list) -> str:
    parts = [header(res), summary(res), simulation_section(res, figs), sweep_section(res, figs), posture_section(res, figs),
             stability_section(res, figs), findings_section(findings), intrinsic_section(res, figs), opensim_section(res),
             sensitivity_section(res, figs), stabilisers_section(res), differences(res)]
    return "\n".join(p for p in parts if p) + "\n"
