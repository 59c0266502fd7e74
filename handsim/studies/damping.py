"""How the joints' damping sets each equilibrium's instability, at the equilibria themselves.

    handsim damping [--model hand24 --model hand24-paper] [--json OUT]

Every DoF's damping is the paper's eq-2 b (0.1 N m s/rad at the wrist, 0.01 elsewhere), with
no measurement behind it (handsim.derive.joint_curves). Damping enters no static equation,
so scaling it leaves every equilibrium where it is: here each of the eight ASL equilibria
(handsim.equilibrium.cached_equilibria) is linearised again, at the same state, with one
group's damping (the wrist's, or one digit's, handsim.paper.analysis.dof_group) scaled by
each of FACTORS, the rest as in the model file. This is the local answer at the postures
themselves; the sensitivity study scales damping too, but re-solves the equilibria under
every other parameter at once, and those mostly move to other postures (its summary's
shifts).

For a mode whose rate is set by damping, MRE ~ |K| / b (a negative static stiffness K
against the damping b), so the elasticity d ln(MRE) / d ln(b), estimated from the two
factors, is near -1; a mode set by the muscles' activation and contraction dynamics barely
moves (near 0).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from handsim.atomic_file import write_text
from handsim.studies.sensitivity.space import RANGE_SOURCES

FACTORS = tuple(RANGE_SOURCES["damping"][:2])     # the sensitivity study's damping range, x0.5 and x2
DAMPING_SET = -0.5       # an elasticity at or below this: the rate follows the damping


def groups(model) -> dict[str, list[int]]:
    """{group: DoF indices}: the wrist and each digit, in handsim.paper.analysis.GROUPS' order."""
    from handsim.paper.analysis import GROUPS, dof_group
    out = {g: [i for i, d in enumerate(model.dof_names) if dof_group(d) == g] for g in GROUPS}
    return {g: idx for g, idx in out.items() if idx}


def elasticity(lo: float, hi: float, f_lo: float = FACTORS[0], f_hi: float = FACTORS[1]) -> float | None:
    """d ln(MRE) / d ln(b) from the MRE at two damping factors; None unless both are unstable."""
    if not (lo > 0 and hi > 0):
        return None
    return math.log(hi / lo) / math.log(f_hi / f_lo)


def scan(model_name: str = "hand24", progress: bool = True) -> dict:
    """The study on a model's cached equilibria (handsim.equilibrium.cached_equilibria)."""
    from handsim.equilibrium import cached_equilibria
    from handsim.model import load_model

    model = load_model(model_name)
    eqs = cached_equilibria(model, progress=(lambda label: print(f"[damping] {model.name}: equilibrium {label}",
                                                                 file=sys.stderr)) if progress else None)
    return measure(model, eqs, progress)


def measure(model, eqs: dict, progress: bool = False) -> dict:
    """Each equilibrium of `eqs` ({posture: {effort: Equilibrium}}) linearised with each
    group's damping scaled by each of FACTORS, at its own state."""
    from handsim.equilibrium import single_threaded_blas
    from handsim.linearize import linearize, stability

    b0 = np.array([float(d["damping"]) for d in model.spec["dofs"]])
    grp = groups(model)
    variants = {(g, f): model.with_parameters(damping=np.where(np.isin(np.arange(b0.size), idx), b0 * f, b0))
                for g, idx in grp.items() for f in FACTORS}
    items = [(p, e, eq) for p, d in eqs.items() for e, eq in d.items()]
    if progress:
        from tqdm import tqdm
        items = tqdm(items, desc=f"damping {model.name}", unit="equilibrium")
    rows = []
    with single_threaded_blas():
        for p, e, eq in items:
            st = stability(linearize(model, eq.x, eq.u), model)
            row = {"posture": p, "effort": e, "mre": st.mre, "n_unstable": st.n_unstable,
                   "dominant": [[n, s] for n, s in st.dominant_dofs[:2]], "groups": {}}
            for g in grp:
                m = {f: stability(linearize(variants[(g, f)], eq.x, eq.u)).mre for f in FACTORS}
                row["groups"][g] = {"mre": {f"{f:g}": m[f] for f in FACTORS},
                                    "elasticity": elasticity(m[FACTORS[0]], m[FACTORS[1]])}
            rows.append(row)
    return {"model": model.name, "guid": model.guid, "factors": list(FACTORS),
            "damping_N_m_s_per_rad": {g: sorted({float(b0[i]) for i in idx}) for g, idx in grp.items()},
            "rows": rows}


def strongest(row: dict) -> tuple[str, float | None]:
    """The group whose damping moves this equilibrium's MRE most (the most negative elasticity)."""
    el = {g: v["elasticity"] for g, v in row["groups"].items() if v["elasticity"] is not None}
    if not el:
        return "", None
    g = min(el, key=lambda k: (el[k], k))
    return g, el[g]


def table(res: dict) -> str:
    lo, hi = (f"{f:g}" for f in res["factors"])
    lines = [f"{res['model']}: each equilibrium's MRE (1/s) at its own state with one group's damping x{lo} and "
             f"x{hi}; the group shown is the one that moves it most (elasticity d ln MRE / d ln b)", "",
             f"| equilibrium | MRE | mode | group | MRE at x{lo} / x{hi} | elasticity |", "|---|---|---|---|---|---|"]
    for r in res["rows"]:
        g, el = strongest(r)
        mode = ", ".join(f"{n} {s:.2f}" for n, s in r["dominant"])
        cells = (f"{g} | {r['groups'][g]['mre'][lo]:.2f} / {r['groups'][g]['mre'][hi]:.2f} | {el:.2f}" if g
                 else "- | - | -")
        lines.append(f"| {r['posture']}/{r['effort']} | {r['mre']:.2f} | {mode} | {cells} |")
    return "\n".join(lines)


def _whose(group: str) -> str:
    return f"the {group} finger's" if group in ("index", "middle", "ring", "little") else f"the {group}'s"


def findings(res: dict) -> str:
    """Which equilibria's rates follow a damping, and the fastest one's."""
    rows = res["rows"]
    lo, hi = (f"{f:g}" for f in res["factors"])
    set_by = [(f"{r['posture']}/{r['effort']}", *strongest(r)) for r in rows]
    damped = [(lb, g, el) for lb, g, el in set_by if el is not None and el <= DAMPING_SET]
    k = int(np.argmax([r["mre"] for r in rows]))
    r = rows[k]
    g, el = strongest(r)
    lb = f"{r['posture']}/{r['effort']}"
    text = (f"{res['model']}: at {len(damped)} of the {len(rows)} equilibria the instability's rate follows one "
            f"group's damping (elasticity {DAMPING_SET:g} or below"
            + (": " + ", ".join(f"{x} {y} {z:.2f}" for x, y, z in damped) if damped else "") + ").")
    if g:
        mode = r["dominant"][0][0] if r["dominant"] else "?"
        text += (f" The fastest, {lb} at {r['mre']:.1f} 1/s (a {mode} mode), goes to "
                 f"{r['groups'][g]['mre'][lo]:.1f} / {r['groups'][g]['mre'][hi]:.1f} 1/s with {_whose(g)} damping "
                 f"x{lo} / x{hi} (elasticity {el:.2f}), the paper's b = "
                 + "/".join(f"{b:g}" for b in res["damping_N_m_s_per_rad"][g]) + " N m s/rad there.")
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m handsim.studies.damping", description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", action="append", help="model name or JSON path (repeatable; default hand24 and "
                                                     "hand24-paper)")
    ap.add_argument("--json", help="also write the figures to this JSON file (a list, one entry per model)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    try:
        res = [scan(m, progress=not args.no_progress) for m in (args.model or ["hand24", "hand24-paper"])]
    except (ValueError, OSError, RuntimeError) as exc:
        print(f"python -m handsim.studies.damping: {exc}", file=sys.stderr)
        return 2
    for r in res:
        print(table(r) + "\n\n" + findings(r) + "\n")
    if args.json:
        write_text(Path(args.json), json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
