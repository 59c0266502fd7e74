"""Could stretch reflexes with a physiological loop delay stabilise the hand's equilibria?
A linear study on the exact linearisation of the model at the paper's 8 equilibria.

Reflex law (per muscle i, excitation added to the command):
    e_i(t) = g_l (s_i - r_i) + g_v ds_i/dt, delayed by tau,
where s_i is the muscle's contraction state (fibre length along the tendon in optimal
fibre lengths: what a spindle senses), g_l in excitation per optimal fibre length and g_v
in excitation per optimal fibre length per second. The delay is an N-stage lag chain (N
first-order lags of tau/N each: a stable, exactly differentiable stand-in for a pure delay
with the same mean delay, as a model with extra states would carry it).

The reference r must follow voluntary commands, so that the reflex resists perturbations
and not intended motion. Two choices are analysed:
- ``equilibrium``: r is the fibre length of the static equilibrium the current command
  holds; around a held posture it is constant, so the reflex acts at every frequency.
- ``filter``: r follows s through a first-order filter of time constant T_ref (cheap in a
  real-time model); the reflex then fades below 1/T_ref, also for slow drift.

Around an equilibrium (x*, u*) with dx/dt = A dx + B du (A = -f_xdot^-1 f_x,
B = -f_xdot^-1 f_u, from the core's exact Jacobians), the loop adds states z (N per
muscle) and, with the filter, r: an augmented linear system whose eigenvalues are exact
for small perturbations. Caveat: a muscle at zero command cannot be inhibited below zero
excitation; the linear analysis lets its reflex act in both directions, so at min-effort
equilibria (many muscles at u = 0) it overstates what a one-sided reflex can do.

``python -m handsim.paper.reflex [--out DIR]`` writes reflex.json, reflex.md and plots."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ..atomic_file import write_text
from ..equilibrium import EFFORTS, cached_equilibria, single_threaded_blas
from ..model import Model, load_model

N_LAGS = 4
DELAYS_S = (0.0, 0.010, 0.025, 0.040, 0.060)
GAINS = tuple(np.round(np.logspace(-3, 2, 26), 8))   # g_l, excitation per L_CEopt
VELOCITY_RATIO_S = 0.1                                  # g_v = ratio x g_l (s)
T_REF_S = 0.5
DELAY_PHYSIOLOGICAL_S = 0.025


def system(model: Model, x, u):
    fx, fxdot, fu = model.jacobians(x, np.zeros(model.nx), u)
    A = -np.linalg.solve(fxdot, fx)
    B = -np.linalg.solve(fxdot, fu)
    return A, B


def augmented(model: Model, A, B, g_l, g_v, delay, reference="equilibrium", t_ref=T_REF_S, n_lags=N_LAGS):
    """The closed loop's system matrix: states [dx, z (n_lags x nmus, muscle-major by
    stage), r (nmus, filter reference only)]."""
    nx, nm, nq = model.nx, model.nmus, model.nq
    S = np.zeros((nm, nx))
    S[np.arange(nm), 2 * nq + np.arange(nm)] = 1.0          # picks s
    Y = g_l * S + g_v * S @ A                                # sensed signal, equilibrium reference
    nr = nm if reference == "filter" else 0
    if delay == 0.0:
        M = np.zeros((nx + nr, nx + nr))
        M[:nx, :nx] = A + B @ Y
        if nr:
            M[:nx, nx:] = -g_l * B
            M[nx:, :nx] = S / t_ref
            M[nx:, nx:] = -np.eye(nm) / t_ref
        return M
    T = delay / n_lags
    nz = n_lags * nm
    n = nx + nz + nr
    M = np.zeros((n, n))
    M[:nx, :nx] = A
    M[:nx, nx + (n_lags - 1) * nm: nx + nz] = B               # du = last stage
    for k in range(n_lags):
        rows = slice(nx + k * nm, nx + (k + 1) * nm)
        M[rows, rows] = -np.eye(nm) / T
        if k == 0:
            M[rows, :nx] = Y / T
            if nr:
                M[rows, nx + nz:] = -g_l * np.eye(nm) / T
        else:
            M[rows, nx + (k - 1) * nm: nx + k * nm] = np.eye(nm) / T
    if nr:
        M[nx + nz:, :nx] = S / t_ref
        M[nx + nz:, nx + nz:] = -np.eye(nm) / t_ref
    return M


def mre(M) -> float:
    return float(np.linalg.eigvals(M).real.max())


def study(name: str, progress: bool = True) -> dict:
    from tqdm import tqdm
    model = load_model(name)
    eqs = cached_equilibria(model)
    cells = [(p, e) for p in eqs for e in EFFORTS]
    systems = {f"{p}/{e}": system(model, eqs[p][e].x, eqs[p][e].u) for p, e in cells}
    out = {"model": name, "gains": list(GAINS), "delays_s": list(DELAYS_S), "n_lags": N_LAGS,
           "velocity_ratio_s": VELOCITY_RATIO_S, "t_ref_s": T_REF_S, "curves": {}}
    jobs = [(ref, kind, d) for ref in ("equilibrium", "filter") for kind in ("length", "length+velocity")
            for d in DELAYS_S]
    for ref, kind, d in tqdm(jobs, desc=f"reflex {name}", disable=not progress):
        rows = []
        for g in GAINS:
            gv = g * VELOCITY_RATIO_S if kind == "length+velocity" else 0.0
            per = {c: mre(augmented(model, A, B, g, gv, d, ref)) for c, (A, B) in systems.items()}
            rows.append(per)
        out["curves"][f"{ref}|{kind}|{d:g}"] = rows
    out["plain_mre"] = {c: mre(A) for c, (A, _) in systems.items()}
    return out


def smallest_stabilising(res: dict, key: str):
    """(smallest gain with all 8 stable, or None) for a curve; and the gain band where all are."""
    rows = res["curves"][key]
    ok = [g for g, r in zip(res["gains"], rows) if max(r.values()) < 0]
    return (min(ok) if ok else None), ((min(ok), max(ok)) if ok else None)


def report(results: list[dict]) -> str:
    L = ["## Stretch reflexes (linear study)", "",
         "Generated by `python -m handsim.paper.reflex`. Exact linearisation at the 8 equilibria, reflex "
         f"e = g_l (s - r) + g_v ds/dt per muscle, delayed by an {N_LAGS}-stage lag chain; g_v = "
         f"{VELOCITY_RATIO_S} s x g_l where velocity is used; filter reference T_ref = {T_REF_S} s. "
         "Gains in excitation per optimal fibre length (g_l = 1: a 10 % fibre stretch adds 0.1 excitation). "
         "The reflex is analysed in this linear form only; the core does not carry reflex states.", "",
         "| model | reference | signal | delay (ms) | min over gains of max MRE (1/s) | at gain | most equilibria stable (at gain) | smallest gain, all 8 stable |",
         "|---|---|---|---|---|---|---|---|"]
    for res in results:
        for key, rows in res["curves"].items():
            ref, kind, d = key.split("|")
            worst = [max(r.values()) for r in rows]
            k = int(np.argmin(worst))
            g0, _ = smallest_stabilising(res, key)
            nst = [sum(v < 0 for v in r.values()) for r in rows]
            b = int(np.argmax(nst))
            L.append(f"| {res['model']} | {ref} | {kind} | {float(d) * 1e3:g} | {worst[k]:.2f} | {res['gains'][k]:g} | "
                     f"{nst[b]}/{len(rows[b])}" + (f" ({res['gains'][b]:g})" if nst[b] else "") +
                     f" | {'%g' % g0 if g0 else 'none'} |")
    L += [""]
    for res in results:
        key = f"equilibrium|length+velocity|{DELAY_PHYSIOLOGICAL_S:g}"
        g0, band = smallest_stabilising(res, key)
        plain = max(res["plain_mre"].values())
        if g0:
            L.append(f"- {res['model']}: with a {DELAY_PHYSIOLOGICAL_S * 1e3:g} ms loop, length and velocity feedback "
                     f"makes all 8 equilibria stable for g_l in [{band[0]:g}, {band[1]:g}] per L_CEopt "
                     f"(plain max MRE {plain:.2f} 1/s).")
        else:
            worst = [max(r.values()) for r in res["curves"][key]]
            k = int(np.argmin(worst))
            L.append(f"- {res['model']}: with a {DELAY_PHYSIOLOGICAL_S * 1e3:g} ms loop no gain of the sweep makes all 8 "
                     f"stable; the best, g_l = {res['gains'][k]:g}, leaves max MRE {worst[k]:.2f} 1/s "
                     f"(tau {1 / worst[k] if worst[k] > 0 else float('inf'):.2f} s; plain {plain:.2f} 1/s).")
    return "\n".join(L) + "\n"


def plot(results: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(results), 2, figsize=(11, 4 * len(results)), squeeze=False)
    for row, res in zip(axes, results):
        for ax, kind in zip(row, ("length", "length+velocity")):
            for d in DELAYS_S:
                rows = res["curves"][f"equilibrium|{kind}|{d:g}"]
                ax.semilogx(res["gains"], [max(r.values()) for r in rows], label=f"delay {d * 1e3:g} ms")
            ax.axhline(0, color="k", lw=0.8)
            ax.set_ylim(-20, 40)
            ax.set_xlabel("g_l (excitation per L_CEopt)")
            ax.set_ylabel("max MRE over the 8 equilibria (1/s)")
            ax.set_title(f"{res['model']}: {kind} feedback")
            ax.legend(fontsize=7)
    fig.tight_layout()
    from ..atomic_file import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)


def full_run(out: Path, models=("hand24", "hand37"), progress: bool = True) -> list[dict]:
    with single_threaded_blas():
        results = [study(n, progress) for n in models]
    plot(results, Path(out) / "reflex_mre.png")
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/reflex"))
    ap.add_argument("--models", nargs="+", default=["hand24", "hand37"])
    ap.add_argument("--report-only", action="store_true", help="rewrite reflex.md from the existing reflex.json")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.report_only:
        results = json.loads((args.out / "reflex.json").read_text())
    else:
        results = full_run(args.out, args.models)
        write_text(args.out / "reflex.json", json.dumps(results, indent=1))
    write_text(args.out / "reflex.md", report(results))
    print(report(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
