"""What muscle short-range stiffness (hs_srs.c, `Model.set_srs`) does to holding a posture.

    python -m handsim.studies.srs [--out DIR] [--models hand24 hand37 ...] [--quick]

For each model and each of its 8 equilibria (postures A, B, C, L at min and max effort,
`cached_equilibria`) the linearised system with the element off and on: A = -f_Xdot^-1 f_X
from the core's exact Jacobians at the equilibrium (off: the plain state; on: the full
extended state with every reference at its fibre's length, `srs_state`, which is an
equilibrium of the extended model since the element carries no force there). From its
eigenvalues: the MRE, the number of unstable eigenvalues and the time constants of the
fastest and the slowest instability; the co-contraction trend (max against min effort at
each posture) with the element on; the element together with a stretch reflex of
physiological delay (length feedback, gain 1 per optimal fibre length, 25 ms); and, in the
time domain, the 0.5 N, 50 ms index-tip pulse at each equilibrium with the element off and
on, each without and with that reflex (returned within 1 deg by the end or not), and (the
first model) larger pulses of 2 and 5 N, off and on, past the element's critical stretch. The step's cost with the element on is
measured paired with the plain step on the paper's test (median of alternating runs), and
the paper's test is run with the element on at steps of 3 to 10 ms.

The element's limits: it is the stiffness of a small, fast stretch. Beyond the critical
stretch it yields (a plateau), and its reference follows the fibre within t_ref, so a large
or slow motion finds the Hill model's behaviour (tests/test_srs.py checks both; the joint
stiffness and the held-stretch yield curves: handsim.studies.srs_stiffness).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from handsim.atomic_file import write_text
from handsim.equilibrium import EFFORTS, cached_equilibria, single_threaded_blas
from handsim.excitation import PaperTest
from handsim.model import CoreError, Model, load_model
from handsim.studies import reflex_linear as lin
from handsim.studies.reflex_time import CHUNK_S, H_FINE, PULSE_N, PULSE_S, SETTLE_S, classify_return
from handsim.studies.stabilisers import pulse_direction

MODELS = ("hand24", "hand37", "hand24-paper", "hand37-paper")
REFLEX = {"gain_length": 1.0, "delay": 0.025}          # the reflex study's physiological setting
STEPS_MS = (3, 4, 5, 6, 7, 8, 9, 10)


def points(model: Model) -> dict:
    """{"A/min": (x, u), ...}: the model's eight equilibria."""
    eqs = cached_equilibria(model)
    return {f"{p}/{e}": (eqs[p][e].x, eqs[p][e].u) for p in eqs for e in EFFORTS}


def system(model: Model, x, u, srs: bool, reflex: dict | None = None) -> np.ndarray:
    """The system matrix at the equilibrium (x, u): the plain model (srs False, no reflex)
    or the full extended state with the element on and/or the reflex setting."""
    model.set_reflex(**lin.setting(**(reflex or {})))
    model.set_srs(on=bool(srs))
    try:
        if not srs and not reflex:
            return lin.plain_system(model, x, u)[0]
        X = model.srs_state(x)
        fx, fxd, _ = model.srs_jacobians(X, np.zeros(model.nxs), u)
        return -np.linalg.solve(fxd, fx)
    finally:
        model.set_srs(on=False)
        model.set_reflex(**lin.setting())


def stability(A, model: Model) -> dict:
    """MRE, unstable count and the fastest and slowest instability's time constants (s)
    over all modes, and the MRE over the hand's modes (lin.eig_summary)."""
    s = lin.eig_summary(A, model)
    w = np.linalg.eigvals(A).real
    up = w[w > lin.UNSTABLE_TOL]
    return {"mre": s["mre"], "mre_joint": s["mre_joint"], "n_unstable": s["n_unstable"],
            "tau_fastest_s": float(1.0 / up.max()) if len(up) else None,
            "tau_slowest_s": float(1.0 / up.min()) if len(up) else None}


def linear(model: Model, pts: dict) -> dict:
    out = {}
    for cell, (x, u) in pts.items():
        out[cell] = {"off": stability(system(model, x, u, False), model),
                     "on": stability(system(model, x, u, True), model),
                     "reflex": stability(system(model, x, u, False, REFLEX), model),
                     "reflex_on": stability(system(model, x, u, True, REFLEX), model)}
    return out


def _run(model: Model, X, u, n: int, h: float):
    """n steps of the full extended state with u held, in chunks; (X, trajectory, failure)."""
    per = max(1, int(round(CHUNK_S / h)))
    Xd, out, done = np.zeros(model.nxs), [], 0
    while done < n:
        k = min(per, n - done)
        try:
            X, Xd, tr = model.srs_simulate_steps(X, Xd, np.broadcast_to(u, (k + 1, model.nmus)), h)
        except CoreError as exc:
            return X, np.concatenate(out) if out else np.empty((0, model.nxs)), str(exc)
        out.append(tr)
        done += k
    return X, np.concatenate(out), None


def pulse(model: Model, x0, u, srs: bool, h: float = H_FINE, reflex: dict | None = None,
          force_n: float = PULSE_N) -> dict:
    """force_n on the index tip for PULSE_S (into extension, as the structures and reflex
    studies push it), then SETTLE_S free, excitations held, the element off or on, with the
    reflex setting `reflex` (None: no reflex)."""
    nq = model.nq
    q0 = np.asarray(x0[:nq])
    n_pulse, n_settle = int(round(PULSE_S / h)), int(round(SETTLE_S / h))
    model.set_srs(on=bool(srs))
    model.set_reflex(**lin.setting(**(reflex or {})))
    try:
        X = model.srs_state(x0)
        try:
            model.set_tip_force("index", force_n * pulse_direction(model, q0))
            X, tr1, failed = _run(model, X, u, n_pulse, h)
        finally:
            model.set_tip_force("index", np.zeros(3))
        tr2 = np.empty((0, model.nxs))
        if failed is None:
            X, tr2, failed = _run(model, X, u, n_settle, h)
    finally:
        model.set_srs(on=False)
        model.set_reflex(**lin.setting())
    tr = np.concatenate([tr1, tr2])
    dev = np.degrees(np.abs(tr[:, :nq] - q0).max(axis=1)) if len(tr) else np.empty(0)
    return classify_return(dev, n_pulse, h, failed)


PULSE_CASES = {"off": (False, None), "on": (True, None), "reflex": (False, REFLEX), "reflex_on": (True, REFLEX)}
LARGE_PULSES_N = (2.0, 5.0)      # past the element's critical stretch: its yield in the time domain
QUICK_LARGE = ("A/min", "L/min")  # --quick: the larger pulse at these two only


def pulses(model: Model, pts: dict) -> dict:
    """The PULSE_N pulse at each equilibrium with the element off and on, each without and
    with the reflex (PULSE_CASES)."""
    return {c: {k: pulse(model, x, u, s, reflex=r) for k, (s, r) in PULSE_CASES.items()} for c, (x, u) in pts.items()}


def large_pulses(model: Model, pts: dict, forces=LARGE_PULSES_N) -> dict:
    """Larger pulses (no reflex) at each equilibrium, the element off and on."""
    return {c: {f"{f:g} N": {"off": pulse(model, x, u, False, force_n=f), "on": pulse(model, x, u, True, force_n=f)}
                for f in forces} for c, (x, u) in pts.items()}


def paper_test_runs(model: Model, h: float, srs: bool) -> tuple[bool, str | None]:
    """The paper's test from the passive start at step h, the element off or on: (ran, why not)."""
    exc = PaperTest(model.nmus)
    n = int(round(exc.duration / h))
    U = np.array([exc(k * h) for k in range(n + 1)])
    model.set_srs(on=bool(srs))
    try:
        X = model.srs_state(model.passive_start())
        model.srs_simulate_steps(X, np.zeros(model.nxs), U, h, trajectory=False)
        return True, None
    except CoreError as exc_:
        return False, str(exc_)
    finally:
        model.set_srs(on=False)


def step_cost(model: Model, repeats: int = 7, h: float = 0.003) -> dict:
    """Median CPU time per step (this thread's: the core runs in it) of the paper's test,
    plain and with the element on, the two alternating (paired) so that a load change hits
    both; their ratio. A figure of this machine, printed, never asserted."""
    exc = PaperTest(model.nmus)
    n = int(round(exc.duration / h))
    U = np.array([exc(k * h) for k in range(n + 1)])
    x0 = model.passive_start()
    times = {False: [], True: []}
    for _ in range(repeats):
        for srs in (False, True):
            model.set_srs(on=srs)
            X = model.srs_state(x0)
            t0 = time.thread_time()
            model.srs_simulate_steps(X, np.zeros(model.nxs), U, h, trajectory=False)
            times[srs].append((time.thread_time() - t0) / n)
    model.set_srs(on=False)
    off, on = float(np.median(times[False])), float(np.median(times[True]))
    return {"h": h, "steps": n, "repeats": repeats, "off_us": 1e6 * off, "on_us": 1e6 * on, "ratio": on / off}


def run(models=MODELS, quick: bool = False, progress: bool = True) -> dict:
    res = {"models": {}, "reflex": REFLEX, "pulse": {"force_n": PULSE_N, "pulse_s": PULSE_S, "settle_s": SETTLE_S,
                                                     "h": H_FINE}}
    t0 = time.perf_counter()
    with single_threaded_blas():
        for name in tqdm(models, desc="srs", disable=not progress):
            m = load_model(name)
            entry = {"srs": dict(m.srs)}
            pts = points(m)
            entry["linear"] = linear(m, pts)
            entry["pulse"] = pulses(m, pts)
            if name == models[0]:
                big = {c: pts[c] for c in QUICK_LARGE} if quick else pts
                entry["pulse_large"] = large_pulses(m, big, LARGE_PULSES_N[-1:] if quick else LARGE_PULSES_N)
                entry["step_cost"] = step_cost(m, repeats=3 if quick else 7)
                entry["largest_step"] = {f"{ms} ms": {"off": paper_test_runs(m, ms / 1000, False)[0],
                                                      "on": paper_test_runs(m, ms / 1000, True)[0]}
                                         for ms in (STEPS_MS[:2] if quick else STEPS_MS)}
            res["models"][name] = entry
    res["wall_s"] = time.perf_counter() - t0
    return res


def _f(v, fmt=".2f"):
    return "-" if v is None else format(v, fmt)


def report(res: dict) -> str:
    out = ["## Muscle short-range stiffness and stability", "",
           "Generated by `python -m handsim.studies.srs` from its results (`srs.json`). The element "
           "(`handsim/core/c/hs_srs.c`, De Groote et al. 2017's stretch-limited short-range stiffness; "
           "parameters and sources in `handsim/limits.py`) off and on at each model's 8 equilibria: MRE (1/s) "
           "and, in brackets, the number of unstable eigenvalues; with it, a stretch reflex (length feedback, "
           f"gain {res['reflex']['gain_length']:g} per optimal fibre length, {1e3 * res['reflex']['delay']:g} ms).", ""]
    for name, e in res["models"].items():
        out += [f"### {name}", "", "| equilibrium | off | on | fastest / slowest instability tau, on (s) | reflex: all "
                "modes, the hand's | reflex and on: all modes, the hand's |", "|---|---|---|---|---|---|"]
        for cell, r in e["linear"].items():
            rf, ro = r["reflex"], r["reflex_on"]
            out.append(f"| {cell} | {_f(r['off']['mre'])} ({r['off']['n_unstable']}) | {_f(r['on']['mre'])} "
                       f"({r['on']['n_unstable']}) | {_f(r['on']['tau_fastest_s'], '.3g')} / "
                       f"{_f(r['on']['tau_slowest_s'], '.3g')} | {_f(rf['mre'])}, {_f(rf['mre_joint'])} "
                       f"({rf['n_unstable']}) | {_f(ro['mre'])}, {_f(ro['mre_joint'])} ({ro['n_unstable']}) |")
        trend = []
        for p in sorted({c.split('/')[0] for c in e["linear"]}):
            lo, hi = e["linear"].get(f"{p}/min"), e["linear"].get(f"{p}/max")
            if lo and hi:
                trend.append(f"{p} {lo['on']['mre']:.2f} -> {hi['on']['mre']:.2f}")
        out += ["", "Co-contraction with the element on (MRE min -> max effort): " + "; ".join(trend) + ".", ""]
        if "pulse" in e:
            n = {k: sum(v[k]["returned"] for v in e["pulse"].values()) for k in PULSE_CASES}
            out += [f"The {res['pulse']['force_n']:g} N, {1e3 * res['pulse']['pulse_s']:g} ms index-tip pulse, returned "
                    f"within 1 deg at {n['off']} of 8 equilibria off, {n['on']} on; with the reflex {n['reflex']} off, "
                    f"{n['reflex_on']} on. Peak deviation (deg), off / on / reflex / reflex and on:", "",
                    "| equilibrium | off | on | reflex | reflex and on |", "|---|---|---|---|---|"]
            for c, v in e["pulse"].items():
                out.append(f"| {c} | " + " | ".join(
                    f"{_f(v[k]['peak_deg'], '.1f')}{'' if v[k]['returned'] else ' (not returned)'}" for k in PULSE_CASES)
                    + " |")
            out.append("")
        if "pulse_large" in e:
            forces = list(next(iter(e["pulse_large"].values())))
            out += ["Larger pulses (no reflex): peak deviation off / on (deg), and returned (r) or not:", "",
                    "| equilibrium | " + " | ".join(forces) + " |", "|---|" + "---|" * len(forces)]
            for c, v in e["pulse_large"].items():
                out.append(f"| {c} | " + " | ".join(
                    f"{_f(v[f]['off']['peak_deg'], '.1f')}{' r' if v[f]['off']['returned'] else ''} / "
                    f"{_f(v[f]['on']['peak_deg'], '.1f')}{' r' if v[f]['on']['returned'] else ''}" for f in forces) + " |")
            out.append("")
        if "step_cost" in e:
            c = e["step_cost"]
            steps = ", ".join(f"{k} {'ok' if v['on'] else 'refused'}" for k, v in e["largest_step"].items())
            out += [f"Step cost on the paper's test at h = {1e3 * c['h']:g} ms (CPU time, median of {c['repeats']} paired "
                    f"runs): "
                    f"{c['off_us']:.1f} us off, {c['on_us']:.1f} us on ({c['ratio']:.2f}x). The paper's test with the "
                    f"element on: {steps}.", ""]
    out.append(f"Run time {res['wall_s']:.0f} s.")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m handsim.studies.srs", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("build/srs"), help="output folder (default build/srs)")
    ap.add_argument("--models", nargs="+", default=list(MODELS), help=f"default: {' '.join(MODELS)}")
    ap.add_argument("--quick", action="store_true", help="hand24 only, fewer step sizes and repeats")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    models = ["hand24"] if args.quick else args.models
    try:
        res = run(models, quick=args.quick, progress=not args.no_progress)
    except (ValueError, CoreError) as exc:
        print(f"handsim srs: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / "srs.json", json.dumps(res, indent=1) + "\n")
    text = report(res)
    write_text(args.out / "srs.md", text)
    print(text)
    print(f"wrote {args.out / 'srs.json'} and srs.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())


HELD_MRE = 0.5      # 1/s: with the element on, slower than this (time constant over 2 s) counts as held


def _cells(cells: list[str]) -> str:
    """'A and L' when both efforts of a posture are in the list, else the cells themselves."""
    postures = []
    for c in cells:
        p = c.split("/")[0]
        if p not in postures:
            postures.append(p)
    parts = [p if all(f"{p}/{e}" in cells for e in ("min", "max")) else "/".join(c for c in cells if c.startswith(p + "/"))
             for p in postures]
    return ", ".join(parts[:-1]) + f" and {parts[-1]}" if len(parts) > 1 else (parts[0] if parts else "none")


def findings(res: dict, default_h_ms: float | None = None) -> str:
    """The study's findings as the docs page states them, every number from `res`."""
    models = res["models"]
    out = []
    lines = []
    for name, e in models.items():
        lin = e["linear"]
        held = [c for c, r in lin.items() if r["on"]["mre"] < HELD_MRE]
        rest = [c for c in lin if c not in held]
        lowered = sum(r["on"]["mre"] < r["off"]["mre"] for r in lin.values())
        if name == next(iter(models)):
            taus = [lin[c]["on"]["tau_fastest_s"] for c in held]
            s = (f"- The element removes the instability (MRE under {HELD_MRE:g} 1/s with it on) at {_cells(held)} "
                 f"of {name}, and only there: the MRE falls from "
                 + ", ".join(f"{lin[c]['off']['mre']:.2f}" for c in held) + " to "
                 + ", ".join(f"{lin[c]['on']['mre']:.2f}" for c in held)
                 + f" 1/s ({', '.join(held)}), the fastest remaining time constant {min(taus):.0f} to {max(taus):.0f} s."
                 if held else f"- The element holds no equilibrium of {name}.")
            if rest:
                d = [abs(lin[c]["off"]["mre"] - lin[c]["on"]["mre"]) for c in rest]
                s += (f" At {_cells(rest)} it changes the MRE by {max(d):.2f} 1/s at most (on: "
                      + ", ".join(f"{lin[c]['on']['mre']:.2f} at {c}" for c in rest) + ").")
            lines.append(s)
        else:
            s = f"On {name} it holds {_cells(held)}"
            if rest:
                on = [lin[c]["on"]["mre"] for c in rest]
                s += f" but not {_cells(rest)} ({min(on):.1f}-{max(on):.1f} 1/s on)"
            s += f"; it lowers the MRE at {lowered} of {len(lin)}."
            lines.append(s)
    out.append(" ".join(lines))

    first = next(iter(models))
    lin = models[first]["linear"]
    down, up = [], []
    for p in sorted({c.split("/")[0] for c in lin}):
        lo, hi = lin.get(f"{p}/min"), lin.get(f"{p}/max")
        if lo and hi:
            (down if hi["on"]["mre"] < lo["on"]["mre"] else up).append(f"{p} {lo['on']['mre']:.2f} -> {hi['on']['mre']:.2f}")
    out.append(f"- Co-contraction with the element on ({first}, MRE from min to max effort) lowers the MRE at "
               + ("; ".join(down) or "no posture") + " and raises it at " + ("; ".join(up) or "no posture")
               + ": the paper's claim that co-contraction stabilises holds where the element has the unstable "
                 "mode's muscles to work on.")

    counts = {n: {k: [c for c, v in e["pulse"].items() if v[k]["returned"]] for k in PULSE_CASES}
              for n, e in models.items() if "pulse" in e}
    total = sum(len(e["pulse"]) for e in models.values() if "pulse" in e)
    peaks = [models[first]["pulse"][c]["on"]["peak_deg"] for c in counts[first]["on"]]
    differ = [f"{n}: {len(c['reflex_on'])} against {len(c['on'])}" for n, c in counts.items() if c["reflex_on"] != c["on"]]
    joint = max(abs(r["reflex_on"]["mre_joint"] - r["on"]["mre"]) for r in lin.values())
    loops = [r["reflex"]["mre"] for r in lin.values()]
    s = (f"- The {res['pulse']['force_n']:g} N pulse returns within 1 deg with the element on at "
         f"{len(counts[first]['on'])} of {len(lin)} equilibria on {first}"
         + (f" ({_cells(counts[first]['on'])}, peak {min(peaks):.1f}-{max(peaks):.1f} deg)" if peaks else "")
         + ", " + ", ".join(f"{len(c['on'])} on {n}" for n, c in counts.items() if n != first)
         + f"; without it at {sum(len(c['off']) for c in counts.values())} of the {total}. The reflex alone returns "
         f"{sum(len(c['reflex']) for c in counts.values()) or 'none'}; the reflex with the element returns the same "
         f"ones as the element alone" + (f" (except {'; '.join(differ)})" if differ else "")
         + f". Linearised with the reflex as well, the hand's modes stay where the element puts them ({first}: every "
           f"equilibrium's hand MRE with both equals the element's alone within {joint:.2f} 1/s) while the reflex's own "
           f"muscle loops run at {min(loops):.0f}-{max(loops):.0f} 1/s at this gain.")
    out.append(s)

    big = models[first].get("pulse_large")
    if big:
        forces = list(next(iter(big.values())))
        parts = []
        for f in forces:
            back = [c for c, v in big.items() if v[f]["on"]["returned"]]
            pk = [big[c][f]["on"]["peak_deg"] for c in back]
            parts.append(f"a {f} pulse is returned at {_cells(back)}" + (f" (peaks {min(pk):.1f}-{max(pk):.1f} deg)" if pk else ""))
        off_back = sum(v[f]["off"]["returned"] for v in big.values() for f in forces)
        out.append(f"- Larger pulses with the element on ({first}): " + "; ".join(parts)
                   + (", where off nothing returns at any force." if not off_back else f"; off {off_back} return."))
    c = models[first].get("step_cost")
    if c:
        steps = models[first]["largest_step"]
        ok = [k for k, v in steps.items() if v["on"]]
        refused = [k for k, v in steps.items() if not v["on"]]
        below = []
        for k, v in steps.items():          # the largest step below which every step ran
            if not v["on"]:
                break
            below.append(k)
        out.append(f"- Cost and step size: {c['on_us']:.1f} us per step on, {c['off_us']:.1f} off ({c['ratio']:.2f}x, "
                   f"CPU time, {first}, h = {1e3 * c['h']:g} ms). The paper's test with the element on runs at "
                   + ", ".join(k.replace(' ms', '') for k in ok) + " ms and is refused (a diverged step) at "
                   + ", ".join(k.replace(' ms', '') for k in refused) + " ms: with `muscle.srs` on set `solver.h` to "
                   + (f"{below[-1]} or less" if below else "below the smallest step tried")
                   + (f" (the plain model's default is {default_h_ms:g} ms)." if default_h_ms else "."))
    return "\n".join(out)
