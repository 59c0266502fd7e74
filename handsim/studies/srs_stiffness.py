"""Joint stiffness at the index MCP and the wrist with short-range stiffness (hs_srs.c) off
and on, at increasing co-contraction, against published human values; and where the
element yields.

    python -m handsim.studies.srs_stiffness [--out DIR] [--models hand24 hand37 ...] [--quick]

Protocol (the clamped joint of a perturbation experiment): the hand held at a posture P
(the passive start with the wrist at 0 deg and the index MCP at 20 deg: inside the ranges
the human values were measured over), gravity off (the hand supported), every joint held
by the device; the muscles of the tested joint activated, flexors and extensors together,
and every muscle's contraction state balanced at that posture (Model.rest_state). The
extensor (or flexor) activations are scaled so that the two groups' active moments about
the joint cancel (matched co-contraction, net active moment zero; the level c is the
activation of the weaker group). Each muscle's SRS reference starts at its fibre length,
so the element carries no force at P.

Stiffness K = -d(tau)/dq at the tested joint, the other joints held: the static
stiffness of the linearisation with the muscles' contraction states following
(eliminated from the contraction rows of the core's exact Jacobian, the Schur complement
K = F_vq - F_vs F_cs^-1 F_cq), activations and the SRS references held: the response to a
small stretch fast against the references' filter (t_ref) and slow against the fibres'
damping. Reflexes off. The nonlinear counterpart: the restoring moment after a stretch
dq of the joint, the contraction states re-balanced by Newton with activations and
references held (`hold_moment`); its slope at small dq is K (checked in the tests), and
beyond the critical stretch the element yields (a plateau) and the slope returns to the
Hill model's.

Matching conditions of the human data (handsim/data/sources/human_joint_stiffness.json):
relaxed (c = 0) against relaxed passive stiffness; "grip" (finger flexors at level g,
wrist extensors balancing their wrist moment) against the relative stiffening of the
wrist from no grip to 10 % of maximal grip (Holmes et al. 2015), g = 0.1 taken as 10 %
MVC (an assumption: force proportional to activation).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from handsim.atomic_file import save_figure, write_text
from handsim.equilibrium import single_threaded_blas
from handsim.model import CoreError, Model, load_model

HUMAN_FILE = Path(__file__).resolve().parents[1] / "data" / "sources" / "human_joint_stiffness.json"
MODELS = ("hand24", "hand37", "hand24-paper", "hand37-paper")
JOINTS = {"index MCP": "mcp2_flexion", "wrist": "flexion"}
POSTURE_DEG = {"flexion": 0.0, "mcp2_flexion": 20.0}
LEVELS = (0.0, 0.02, 0.05, 0.1, 0.2, 0.3)
GRIP_LEVELS = (0.0, 0.05, 0.1)
YIELD_LEVEL = 0.1
STRETCH_DEG = (-20.0, -15.0, -10.0, -7.0, -5.0, -3.0, -2.0, -1.0, -0.5, -0.25, -0.1,
               0.1, 0.25, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0)
ARM_MIN = 1e-3           # m: a muscle with a smaller moment arm does not act on the joint
WRIST_DOFS = ("deviation", "flexion")
GRIP_FLEXORS = ("FDS", "FDP", "FPL")            # name prefixes of the finger flexors
WRIST_EXTENSORS = ("ECRL", "ECRB", "ECU")


def posture(model: Model) -> np.ndarray:
    """P: the passive start's angles with the tested joints set (POSTURE_DEG)."""
    q = np.array(model.passive_start()[:model.nq])
    for name, deg in POSTURE_DEG.items():
        q[model.dof_names.index(name)] = np.radians(deg)
    return q


def joint_muscles(model: Model, dof: str, q) -> tuple[list[int], list[int]]:
    """(flexors, extensors) of DoF `dof` at q: the muscles with a moment arm above ARM_MIN
    (positive: flexors); for the wrist only the wrist muscles (those crossing no finger or
    thumb joint)."""
    R = model.moment_arms(q)
    j = model.dof_names.index(dof)
    others = [k for k, n in enumerate(model.dof_names) if n not in WRIST_DOFS]
    flex, ext = [], []
    for i in range(model.nmus):
        if abs(R[i, j]) < ARM_MIN:
            continue
        if dof in WRIST_DOFS and np.abs(R[i, others]).max() >= ARM_MIN:
            continue
        (flex if R[i, j] > 0 else ext).append(i)
    return flex, ext


def active_moment(model: Model, q, a, j: int) -> float:
    """The moment about DoF j of the muscles' forces at rest at q with activations a, less
    the relaxed one (N m, + flexing)."""
    x1, x0 = model.rest_state(q, a), model.rest_state(q, np.zeros(model.nmus))
    R = model.moment_arms(q)[:, j]
    return float(R @ (model.muscle_forces(x1) - model.muscle_forces(x0)))


def balanced(model: Model, q, j: int, group1: list[int], level: float, group2: list[int],
             iterations: int = 8, fix_group1: bool = False) -> tuple[np.ndarray, float]:
    """Activations of two opposing groups about DoF j: the weaker group (the smaller active
    moment at `level`; with fix_group1, group1) at `level`, the other at the common level b
    (at most 1) that cancels it (secant on b). Returns (activations, net active moment N m)."""
    a = np.zeros(model.nmus)
    if level <= 0.0:
        return a, 0.0

    def acts(g1, g2):
        out = np.zeros(model.nmus)
        out[group1], out[group2] = g1, g2
        return out
    m1 = active_moment(model, q, acts(level, 0.0), j)
    m2 = active_moment(model, q, acts(0.0, level), j)
    strong_is_1 = abs(m1) > abs(m2) and not fix_group1
    at = (lambda b: acts(b, level)) if strong_is_1 else (lambda b: acts(level, b))
    b0, r0 = 0.0, (m2 if strong_is_1 else m1)
    b = min(1.0, level * (abs(m2) / abs(m1) if strong_is_1 else abs(m1) / abs(m2)))
    for _ in range(iterations):
        r = active_moment(model, q, at(b), j)
        if abs(r) < 1e-10 or r == r0:
            break
        b, b0, r0 = float(np.clip(b - r * (b - b0) / (r - r0), 0.0, 1.0)), b, r
    a = at(b)
    return a, active_moment(model, q, a, j)


def co_contraction(model: Model, dof: str, q, level: float) -> tuple[np.ndarray, float]:
    """Matched co-contraction of `dof`'s flexors and extensors (joint_muscles) at `level`."""
    flex, ext = joint_muscles(model, dof, q)
    return balanced(model, q, model.dof_names.index(dof), flex, level, ext)


def grip(model: Model, q, level: float) -> tuple[np.ndarray, float]:
    """A grip: every finger and thumb flexor at `level`, the wrist extensors at the common
    level that cancels their wrist flexion moment."""
    flex = [i for i, n in enumerate(model.muscle_names) if n.startswith(GRIP_FLEXORS)]
    ext = [model.muscle_names.index(n) for n in WRIST_EXTENSORS]
    return balanced(model, q, model.dof_names.index("flexion"), flex, level, ext, fix_group1=True)


def clamped_state(model: Model, q, a) -> np.ndarray:
    """The full extended state at rest at q with activations a, every contraction state
    balanced, the SRS references at the fibres' lengths."""
    return model.srs_state(model.rest_state(q, a))


def _blocks(model: Model):
    nq, nm = model.nq, model.nmus
    return (slice(0, nq), slice(nq, 2 * nq), slice(2 * nq, 2 * nq + nm),   # q, v rows/cols, s cols
            slice(2 * nq + nm, 2 * nq + 2 * nm))                              # contraction rows


class _Setting:
    """The model's SRS switch and gravity set for a computation and restored after it."""

    def __init__(self, model: Model, srs: bool):
        self.m, self.srs = model, bool(srs)

    def __enter__(self):
        self.was = (self.m.srs_on, self.m.gravity)
        self.m.set_srs(on=self.srs)
        self.m.set_gravity(False)
        return self.m

    def __exit__(self, *exc):
        self.m.set_srs(on=self.was[0])
        self.m.set_gravity(self.was[1])


def stiffness_matrix(model: Model, X, a, srs: bool) -> np.ndarray:
    """K = -d tau / dq (nq x nq, N m/rad) at the full extended state X with activations a
    held, the contraction states following, the references held; SRS off or on."""
    qc, v, sc, cr = _blocks(model)
    with _Setting(model, srs):
        fx, _, _ = model.srs_jacobians(X, np.zeros(model.nxs), a)
    return fx[v, qc] - fx[v, sc] @ np.linalg.solve(fx[cr, sc], fx[cr, qc])


def _balance_contraction(model: Model, X, a, tol: float) -> np.ndarray:
    """Newton on the contraction rows for the contraction states (the rest of X held), each
    step halved until the states stay positive and the residual falls."""
    _, _, sc, cr = _blocks(model)
    zero = np.zeros(model.nxs)
    g = model.srs_residual(X, zero, a)[cr]
    for _ in range(60):
        if np.abs(g).max() <= tol:
            return X
        fx, _, _ = model.srs_jacobians(X, zero, a)
        step = np.linalg.solve(fx[cr, sc], g)
        t = 1.0
        while True:
            Xn = X.copy()
            Xn[sc] -= t * step
            if (Xn[sc] > 0).all():
                gn = model.srs_residual(Xn, zero, a)[cr]
                if np.abs(gn).max() < np.abs(g).max() or t < 1e-6:
                    break
            t *= 0.5
            if t < 1e-9:
                raise CoreError("hold_moment", -1) from ValueError("contraction states not balanced")
        X, g = Xn, gn
    raise CoreError("hold_moment", -1) from ValueError("contraction states not balanced in 60 iterations")


def hold_state(model: Model, X0, a, j: int, dq: float, srs: bool, tol: float = 1e-12,
               max_substep: float = np.radians(1.0)) -> np.ndarray:
    """The full extended state after DoF j is moved by dq from X0 and held, activations and
    SRS references held, every contraction state re-balanced (Newton on the contraction rows
    of the core's residual, continued from X0 in substeps of at most max_substep)."""
    with _Setting(model, srs):
        X = np.array(X0, float)
        n = max(1, int(np.ceil(abs(dq) / max_substep)))
        for k in range(1, n + 1):
            X[j] = X0[j] + dq * k / n
            X = _balance_contraction(model, X, a, tol)
    return X


def hold_moment(model: Model, X0, a, j: int, dq: float, srs: bool) -> float:
    """The restoring moment (N m, + resisting a positive dq) about DoF j at hold_state: the
    change of the multibody residual's row j (M qdd + bias - tau at rest: -delta tau)."""
    _, v, _, _ = _blocks(model)
    X = hold_state(model, X0, a, j, dq, srs)
    zero = np.zeros(model.nxs)
    with _Setting(model, srs):
        f0, f = model.srs_residual(X0, zero, a), model.srs_residual(X, zero, a)
    return float(f[v][j] - f0[v][j])


CUI_STIFFNESS = 23.4      # Cui et al. 2008's whole muscle-tendon value (limits.py): a lower bound here


def joint_stiffness(model: Model, q, a, j: int) -> dict:
    """K_jj at q with activations a: SRS off, on (the model's parameters), and on with the
    stiffness per unit force at Cui et al.'s whole muscle-tendon value (in series with the
    model's own tendon it counts tendon compliance twice: a lower bound)."""
    X = clamped_state(model, q, a)
    off, on = (float(stiffness_matrix(model, X, a, s)[j, j]) for s in (False, True))
    k0 = model.srs["stiffness"]
    model.set_srs(stiffness=CUI_STIFFNESS)
    try:
        cui = float(stiffness_matrix(model, X, a, True)[j, j])
    finally:
        model.set_srs(stiffness=k0)
    return {"off": off, "on": on, "on_cui": cui, "srs_share": on - off}


def cocontraction_curve(model: Model, q, dof: str, levels=LEVELS) -> list[dict]:
    j = model.dof_names.index(dof)
    flex, ext = joint_muscles(model, dof, q)
    R = model.moment_arms(q)[:, j]
    rows = []
    for c in levels:
        a, net = co_contraction(model, dof, q, c)
        x = model.rest_state(q, a)
        F = model.muscle_forces(x) - model.muscle_forces(model.rest_state(q, np.zeros(model.nmus)))
        k = joint_stiffness(model, q, a, j)
        rows.append({"level": c, "a_flexors": float(a[flex].max()) if flex else 0.0,
                     "a_extensors": float(a[ext].max()) if ext else 0.0,
                     "flexor_moment_nm": float(R[flex] @ F[flex]), "net_active_moment_nm": net, **k})
    return rows


def grip_curve(model: Model, q, levels=GRIP_LEVELS) -> list[dict]:
    j = model.dof_names.index("flexion")
    rows = []
    for g in levels:
        a, net = grip(model, q, g)
        k = joint_stiffness(model, q, a, j)
        rows.append({"grip": g, "a_wrist_extensors": float(a[model.muscle_names.index(WRIST_EXTENSORS[0])]),
                     "net_active_moment_nm": net, **k})
    k0 = rows[0]
    for r in rows:
        for key in ("off", "on", "on_cui"):
            r[f"relative_{key}"] = r[key] / k0[key]
    return rows


def yield_curve(model: Model, q, dof: str, level: float = YIELD_LEVEL, stretches_deg=STRETCH_DEG) -> dict:
    """Restoring moment against a held stretch of DoF `dof` (deg), SRS off and on, at
    matched co-contraction `level`; the SRS's share (on - off); local slopes (N m/rad) near
    0 (+-0.1 deg) and far out (15-20 deg, either side)."""
    j = model.dof_names.index(dof)
    a, _ = co_contraction(model, dof, q, level)
    X = clamped_state(model, q, a)
    out = {"level": level, "stretch_deg": list(stretches_deg)}
    for s in (False, True):
        out["on" if s else "off"] = [hold_moment(model, X, a, j, np.radians(d), s) for d in stretches_deg]
    d = np.radians(np.asarray(stretches_deg))
    for key in ("off", "on"):
        m = np.asarray(out[key])
        i0, i1 = stretches_deg.index(-0.1), stretches_deg.index(0.1)
        out[f"slope_small_{key}"] = float((m[i1] - m[i0]) / (d[i1] - d[i0]))
        out[f"slope_large_{key}"] = [float((m[b] - m[c]) / (d[b] - d[c]))
                                     for b, c in ((stretches_deg.index(-20.0), stretches_deg.index(-15.0)),
                                                  (stretches_deg.index(20.0), stretches_deg.index(15.0)))]
    K = joint_stiffness(model, q, a, j)
    out["k_linear"] = K
    srs_share = np.asarray(out["on"]) - np.asarray(out["off"])
    out["srs_share_nm"] = srs_share.tolist()
    # the element's share against its linearisation (K_on - K_off) dq: linear (within 10 %) up
    # to linear_to_deg; at 90 % of its value at the largest stretch from plateau_from_deg
    lin = (K["on"] - K["off"]) * d
    out["linear_to_deg"], out["plateau_from_deg"] = {}, {}
    for side, sel in (("extension", d < 0), ("flexion", d > 0)):
        idx = np.flatnonzero(sel)
        idx = idx[np.argsort(np.abs(d[idx]))]
        ok = np.abs(srs_share[idx] / lin[idx] - 1.0) <= 0.1
        n_ok = len(ok) if ok.all() else int(np.argmin(ok))
        out["linear_to_deg"][side] = float(np.degrees(abs(d[idx[n_ok - 1]]))) if n_ok else None
        far = srs_share[idx[-1]]
        reached = np.flatnonzero(np.abs(srs_share[idx]) >= 0.9 * abs(far))
        out["plateau_from_deg"][side] = float(np.degrees(abs(d[idx[reached[0]]])))
    return out


def human_values(path: Path = HUMAN_FILE) -> dict:
    return json.loads(Path(path).read_text())


def run(models=MODELS, quick: bool = False) -> dict:
    human = human_values()
    res = {"protocol": {"posture_deg": POSTURE_DEG, "levels": list(LEVELS[:3] if quick else LEVELS),
                        "grip_levels": list(GRIP_LEVELS), "yield_level": YIELD_LEVEL, "gravity": False},
           "human_file": "handsim/data/sources/human_joint_stiffness.json", "models": {}}
    t0 = time.perf_counter()
    with single_threaded_blas():
        for name in models:
            m = load_model(name)
            q = posture(m)
            e = {"srs": dict(m.srs), "muscles": {}, "cocontraction": {}, "yield": {}}
            for label, dof in JOINTS.items():
                flex, ext = joint_muscles(m, dof, q)
                e["muscles"][label] = {"flexors": [m.muscle_names[i] for i in flex],
                                       "extensors": [m.muscle_names[i] for i in ext]}
                e["cocontraction"][label] = cocontraction_curve(m, q, dof, LEVELS[:3] if quick else LEVELS)
                if not quick or name == models[0]:
                    e["yield"][label] = yield_curve(m, q, dof, stretches_deg=STRETCH_DEG)
            e["grip"] = grip_curve(m, q)
            res["models"][name] = e
    res["comparison"] = compare(res, human)
    res["wall_s"] = time.perf_counter() - t0
    return res


def compare(res: dict, human: dict) -> list[dict]:
    """Each human value beside the model's at the matching condition."""
    rows = []
    for h in human["values"]:
        for name, e in res["models"].items():
            if h["condition"] == "relaxed":
                k = e["cocontraction"][h["joint"]][0]
                rows.append({"id": h["id"], "model": name, "joint": h["joint"], "condition": "relaxed",
                             "human": h["value"], "human_range": h.get("range"), "unit": h["unit"],
                             "model_off": k["off"], "model_on": k["on"], "model_on_cui": k["on_cui"]})
            elif h["condition"] == "grip 10% MVC, relative to no grip":
                g = next(r for r in e["grip"] if abs(r["grip"] - 0.1) < 1e-12)
                rows.append({"id": h["id"], "model": name, "joint": h["joint"], "condition": h["condition"],
                             "human": h["value"], "human_range": h.get("range"), "unit": h["unit"],
                             "model_off": g["relative_off"], "model_on": g["relative_on"],
                             "model_on_cui": g["relative_on_cui"]})
    return rows


def _f(v, fmt=".3g"):
    return "-" if v is None else format(v, fmt)


def report(res: dict, human: dict) -> str:
    p = res["protocol"]
    out = ["## Joint stiffness with short-range stiffness, and where it yields", "",
           "Generated by `python -m handsim.studies.srs_stiffness` (`stiffness.json`, `stiffness.png`, `yield.png`). "
           f"The joint clamped at the passive start with the wrist at {p['posture_deg']['flexion']:g} deg and the "
           f"index MCP at {p['posture_deg']['mcp2_flexion']:g} deg, gravity off; the joint's flexors and extensors "
           "activated together with their active moments matched (net zero; the level is the weaker group's "
           "activation, the stronger group's scaled down). K = -dtau/dq of the linearisation with the contraction states following and activations "
           "and SRS references held (a small stretch fast against t_ref); N m/rad.", ""]
    for name, e in res["models"].items():
        out += [f"### {name}", ""]
        for label, rows in e["cocontraction"].items():
            mus = e["muscles"][label]
            out += [f"{label} (flexors {', '.join(mus['flexors'])}; extensors {', '.join(mus['extensors'])}):", "",
                    "| level | a flexors / extensors | flexor moment (N m) | K off | K on | on - off | K on, "
                    f"stiffness {CUI_STIFFNESS:g} |", "|---|---|---|---|---|---|---|"]
            for r in rows:
                out.append(f"| {r['level']:g} | {r['a_flexors']:.3f} / {r['a_extensors']:.3f} | "
                           f"{r['flexor_moment_nm']:.3f} | {r['off']:.3f} | {r['on']:.3f} | {r['srs_share']:.3f} | "
                           f"{r['on_cui']:.3f} |")
            out.append("")
        g = e["grip"]
        out += ["Wrist stiffness in a grip (finger and thumb flexors at g, wrist extensors balancing their wrist "
                "moment), relative to g = 0 in brackets: " +
                "; ".join(f"g = {r['grip']:g} (wrist extensors {r['a_wrist_extensors']:.2f}): off {r['off']:.3f} "
                          f"({r['relative_off']:.2f}x), on {r['on']:.3f} ({r['relative_on']:.2f}x), on with "
                          f"stiffness {CUI_STIFFNESS:g} {r['on_cui']:.3f} ({r['relative_on_cui']:.2f}x)" for r in g) + ".", ""]
        for label, y in e["yield"].items():
            lo, hi = y["slope_large_off"], y["slope_large_on"]
            i20 = y["stretch_deg"].index(20.0)
            out += [f"Yield, {label} at co-contraction {y['level']:g}: slope at +-0.1 deg off {y['slope_small_off']:.3f}, "
                    f"on {y['slope_small_on']:.3f} N m/rad (the linearisation: {y['k_linear']['off']:.3f} / "
                    f"{y['k_linear']['on']:.3f}); between 15 and 20 deg off {lo[0]:.3f} / {lo[1]:.3f}, on "
                    f"{hi[0]:.3f} / {hi[1]:.3f} (extension / flexion side). The element's share of the moment is "
                    f"within 10 % of its linearisation up to {_f(y['linear_to_deg']['extension'], 'g')} / "
                    f"{_f(y['linear_to_deg']['flexion'], 'g')} deg and at 90 % of its value at 20 deg "
                    f"({y['srs_share_nm'][i20]:.3f} N m) from {_f(y['plateau_from_deg']['extension'], 'g')} / "
                    f"{_f(y['plateau_from_deg']['flexion'], 'g')} deg: past there it adds a nearly constant moment "
                    "and the slope is back near the Hill model's (the 15-20 deg slopes above).", ""]
    out += ["### Against published human values", "",
            f"| source | joint | condition | human | model off | model on | model on, stiffness {CUI_STIFFNESS:g} |",
            "|---|---|---|---|---|---|---|"]
    by_id = {h["id"]: h for h in human["values"]}
    for r in res["comparison"]:
        h = by_id[r["id"]]
        hv = f"{r['human']:g}" + (f" ({r['human_range'][0]:g}-{r['human_range'][1]:g})" if r["human_range"] else "")
        out.append(f"| {h['citation']} [{h['provenance']}] ({r['model']}) | {r['joint']} | {r['condition']} | {hv} "
                   f"{r['unit']} | {r['model_off']:.3g} | {r['model_on']:.3g} | {r['model_on_cui']:.3g} |")
    rel = [h for h in human["values"] if h["joint"] == "wrist" and h["condition"] == "relaxed"]
    grip10 = [h for h in human["values"] if h["condition"].startswith("grip 10%")]
    if rel and grip10:
        lo = min(min(h["range"] or [h["value"]]) for h in rel)
        hi = max(max(h["range"] or [h["value"]]) for h in rel)
        f = grip10[0]["value"] - 1.0
        inc = "; ".join(f"{name} off {g['off'] - e['grip'][0]['off']:+.2f}, on {g['on'] - e['grip'][0]['on']:+.2f}, "
                        f"on with stiffness {CUI_STIFFNESS:g} {g['on_cui'] - e['grip'][0]['on_cui']:+.2f}"
                        for name, e in res["models"].items()
                        for g in e["grip"] if abs(g["grip"] - 0.1) < 1e-12)
        out += ["", f"The relative comparison hides that the model's relaxed wrist is far less stiff than a person's. "
                f"As an absolute increment (derived here: the {100 * f:.0f} % of {grip10[0]['citation'].split(',')[0]} "
                f"applied to the relaxed wrist values above, {lo:g}-{hi:g} N m/rad, from other subjects): "
                f"{f * lo:.2f}-{f * hi:.2f} N m/rad from no grip to 10 % grip; the model's increment from g = 0 to "
                f"0.1 (N m/rad): {inc}."]
    out += ["", "Not found: " + " ".join(human["not_found"]), "", f"Run time {res['wall_s']:.0f} s."]
    return "\n".join(out) + "\n"


def plot(res: dict, out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(res["models"])
    human = human_values()["values"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, label in zip(axes, JOINTS):
        for k, name in enumerate(names):
            rows = res["models"][name]["cocontraction"][label]
            c = [r["level"] for r in rows]
            ax.plot(c, [r["off"] for r in rows], color=f"C{k}", ls="--", marker=".", label=f"{name}, SRS off")
            ax.plot(c, [r["on"] for r in rows], color=f"C{k}", ls="-", marker=".", label=f"{name}, SRS on")
        for h in human:
            if h["joint"] == label and h["condition"] == "relaxed":
                lo, hi = h["range"] or (h["value"], h["value"])
                ax.errorbar([0.0], [h["value"]], yerr=[[h["value"] - lo], [hi - h["value"]]], fmt="ks", ms=4,
                            capsize=3, label="human, relaxed" if h is human[0] or label == "wrist" else None)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_yscale("symlog", linthresh=0.01)
        ax.set_xlabel("matched co-contraction (activation of the weaker group)")
        ax.set_ylabel("K = -dtau/dq (N m/rad)")
        ax.set_title(label)
    handles, labels = axes[1].get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    axes[0].legend(uniq.values(), uniq.keys(), fontsize=6, ncol=2)
    fig.tight_layout()
    save_figure(fig, out / "stiffness.png")
    plt.close(fig)
    e = res["models"][names[0]]
    fig, axes = plt.subplots(1, len(e["yield"]), figsize=(9, 3.6))
    for ax, (label, y) in zip(np.atleast_1d(axes), e["yield"].items()):
        ax.plot(y["stretch_deg"], y["off"], "k.-", label="SRS off")
        ax.plot(y["stretch_deg"], y["on"], "C3.-", label="SRS on")
        d = np.asarray(y["stretch_deg"])
        lin = y["k_linear"]["on"] * np.radians(d)
        ax.plot(d, lin, "C3:", lw=0.8, label="linearisation, on")
        ax.set_ylim(1.5 * min(min(y["on"]), min(y["off"])), 1.5 * max(max(y["on"]), max(y["off"])))
        ax.set_xlabel("held stretch (deg, + flexion)")
        ax.set_ylabel("restoring moment (N m)")
        ax.set_title(f"{names[0]} {label}, co-contraction {y['level']:g}")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out / "yield.png")
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m handsim.studies.srs_stiffness", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("build/srs"), help="output folder (default build/srs)")
    ap.add_argument("--models", nargs="+", default=list(MODELS), help=f"default: {' '.join(MODELS)}")
    ap.add_argument("--quick", action="store_true", help="hand24 only, three co-contraction levels")
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    models = ["hand24"] if args.quick else args.models
    try:
        res = run(models, quick=args.quick)
    except (ValueError, CoreError) as exc:
        print(f"handsim srs-stiffness: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / "stiffness.json", json.dumps(res, indent=1) + "\n")
    text = report(res, human_values())
    write_text(args.out / "stiffness.md", text)
    if not args.no_plot:
        plot(res, args.out)
    print(text)
    print(f"wrote {args.out / 'stiffness.json'}, stiffness.md" + ("" if args.no_plot else ", stiffness.png, yield.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())


def findings(res: dict) -> str:
    """The stiffness study's findings as the docs page states them, every number from `res`
    (``handsim srs-stiffness``'s stiffness.json)."""
    models = res["models"]
    first = next(iter(models))
    co = {j: {r["level"]: r for r in rows} for j, rows in models[first]["cocontraction"].items()}
    mcp, wrist = co["index MCP"], co["wrist"]
    top = max(mcp)
    falls = mcp[top]["off"] < mcp[0.0]["off"]
    out = [f"- At the index MCP the Hill model's K {'falls' if falls else 'rises'} with co-contraction ({first}: "
           f"{mcp[0.0]['off']:.3f} relaxed, {mcp[0.1]['off']:.3f} at level 0.1, {mcp[top]['off']:.3f} at {top:g} N m/rad)"
           + (": the pulling muscles' moment-arm change (-F dr/dq) outgrows their own stiffness, so co-contraction "
              "destabilises the joint." if mcp[top]["off"] < 0 else ".")
           + f" With the element K rises with it ({mcp[0.05]['on']:.2f} at 0.05, {mcp[0.1]['on']:.2f} at 0.1, "
             f"{mcp[top]['on']:.2f} at {top:g}"
           + "".join(f"; {n} {next(r['on'] for r in m['cocontraction']['index MCP'] if r['level'] == 0.1):.2f} at 0.1"
                     for n, m in models.items() if n != first and not n.endswith("-paper"))
           + f"). At the wrist K rises in both, {wrist[0.0]['off']:.3f} relaxed to {wrist[0.1]['off']:.3f} off and "
             f"{wrist[0.1]['on']:.2f} on at 0.1, {wrist[top]['on']:.1f} on at {top:g}."]

    def human(id_, model=first):
        return next(c for c in res["comparison"] if c["id"] == id_ and c["model"] == model)

    m_mcp = human("pmc7775510_mcp_relaxed")
    p_mcp = human("pmc7775510_mcp_relaxed", f"{first}-paper")
    lo, hi = m_mcp["human_range"]
    fo = human("formica2012_wrist_relaxed")
    dc = human("drake_charles2014_wrist_relaxed")
    p_w = human("formica2012_wrist_relaxed", f"{first}-paper")
    w = fo["model_off"]
    wlo, whi = fo["human_range"]
    ho = human("holmes2015_wrist_grip")
    grip = {r["grip"]: r for r in models[first]["grip"]}
    g = max(grip)
    rise = ho["human"] - 1.0
    add_lo, add_hi = rise * wlo, rise * whi
    on_add, cui_add = grip[g]["on"] - grip[0.0]["on"], grip[g]["on_cui"] - grip[0.0]["on_cui"]
    out.append(
        f"- Against people: relaxed, the model's index MCP ({m_mcp['model_off']:.3f} N m/rad) is "
        f"{m_mcp['model_off'] / hi:.1f}-{m_mcp['model_off'] / lo:.1f} times the healthy {lo:.3f}-{hi:.3f} of a device "
        f"study (Table 2, primary; the paper variants' {p_mcp['model_off']:.3f} is {p_mcp['model_off'] / m_mcp['human']:.2f} "
        f"of its mean), its wrist ({w:.3f}; paper {p_w['model_off']:.3f}) {wlo / w:.0f}-{max(whi, dc['human']) / w:.0f} "
        f"times below the relaxed {wlo:.3f}-{whi:.3f} (Formica et al. 2012) and {dc['human']:.3f} (Drake & Charles "
        f"2014) N m/rad, both read in other projects' transcriptions. With effort the only checkable number is "
        f"relative: wrist stiffness {100 * rise:+.0f} % from no grip to 10 % of maximal grip (Holmes, Tat & Keir 2015, "
        f"abstract, an EMG-model estimate). The model's grip (finger and thumb flexors at {g:g}, wrist extensors "
        f"balancing them) takes the wrist from {grip[0.0]['off']:.3f} to {grip[g]['off']:.3f} N m/rad with the element "
        f"off and to {grip[g]['on']:.2f} with it on ({grip[g]['on_cui']:.2f} with Cui et al.'s whole-muscle "
        f"{CUI_STIFFNESS:g} per unit force): applied to the relaxed human values the {100 * rise:.0f} % is "
        f"+{add_lo:.2f}-{add_hi:.2f} N m/rad, so "
        + ("without the element the model stiffens the wrist the wrong way" if grip[g]["off"] < grip[0.0]["off"]
           else f"without the element it adds {grip[g]['off'] - grip[0.0]['off']:.2f}")
        + f" and with it {on_add / add_hi:.0f}-{on_add / add_lo:.0f} times too much ({cui_add / add_hi:.0f}-"
          f"{cui_add / add_lo:.0f} with Cui et al.'s value; {first}).")
    y = models[first].get("yield")
    if y:
        lin = [v for e in y.values() for v in e["linear_to_deg"].values() if v is not None]
        plat = [v for e in y.values() for v in e["plateau_from_deg"].values() if v is not None]
        e0 = next(iter(y.values()))
        top = max(e0["stretch_deg"])
        share = {j: e["srs_share_nm"][e["stretch_deg"].index(max(e["stretch_deg"]))] for j, e in y.items()}
        out.append(f"- The element's limits ([yield.png](results/srs/yield.png), {first}): under a held stretch at "
                   f"co-contraction {e0['level']:g} its share of the restoring moment is within 10 % of the "
                   f"linearisation up to {min(lin):.0f}-{max(lin):.0f} deg and reaches 90 % of its value at {top:g} deg ("
                   + ", ".join(f"{v:.2f} N m at the {j}" for j, v in share.items())
                   + f") by {min(plat):.0f}-{max(plat):.0f} deg; past there it adds a nearly constant moment and the "
                     f"slope returns toward the Hill model's (the larger pulses above show the same in the time "
                     f"domain).")
    return "\n".join(out)
