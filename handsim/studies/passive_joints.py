"""What the measured joint curves do to stability: the paper's eight equilibria on the paper's
eq-2 joints (hand24-paper), the measured-curve model (hand24) linearised at those same states,
and hand24 at its own re-solved equilibria.

    python -m handsim.studies.passive_joints [--paper DIR] [--eq2 DIR] [--json OUT]

DIR: a paper run's output folder (results.json) of each model (`handsim paper --out DIR` and
`handsim paper --model hand24-paper --out DIR`). The same postures and activations (each
muscle balanced anew, as the two models' tendon slack lengths differ) isolate the passive
elements' effect (which equilibrium the search picks moves with the model too); the re-solved
ones are what the model predicts. At the same postures the joint moments are not balanced: a
linearisation there, not at an equilibrium."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from handsim.atomic_file import write_text


def compare(paper_results: dict, eq2_results: dict, model_name: str = "hand24") -> list[dict]:
    from handsim.linearize import linearize, stability
    from handsim.model import load_model
    model = load_model(model_name)
    rows = []
    for posture, efforts in eq2_results["equilibria"].items():
        for effort, d in efforts.items():
            x, u = np.array(d["x"]), np.array(d["u"])
            # the same posture and activations, each muscle balanced anew: the two models'
            # tendons differ (calibrated slack), so the eq-2 state's contraction states would
            # put other forces in them
            q, _, _, a = model.split(x)
            same = stability(linearize(model, model.rest_state(q, a), u), model)
            new = paper_results["equilibria"][posture][effort]
            rows.append({"posture": posture, "effort": effort,
                         "eq2": {"mre": d["mre"], "n_unstable": d["n_unstable"], "dominant": d["dominant_dofs"][:2]},
                         "curves_same_state": {"mre": same.mre, "n_unstable": same.n_unstable,
                                               "dominant": [[n, float(w)] for n, w in same.dominant_dofs[:2]]},
                         "curves_resolved": {"mre": new["mre"], "n_unstable": new["n_unstable"],
                                             "dominant": new["dominant_dofs"][:2],
                                             "posture_error_max_deg": new["posture_error_max_deg"]}})
    return rows


def table(rows: list[dict]) -> str:
    def cell(c):
        dom = ", ".join(f"{n} {w:.2f}" for n, w in c["dominant"])
        return f"{c['mre']:.2f} ({c['n_unstable']}; {dom})"
    out = ["| equilibrium | paper's joints, muscles and tendons (hand24-paper) | hand24, same posture and activations "
           "| hand24, re-solved |",
           "|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['posture']} {r['effort']} | {cell(r['eq2'])} | {cell(r['curves_same_state'])} | "
                   f"{cell(r['curves_resolved'])} |")
    return "\n".join(out)


def summary(rows: list[dict], strength: tuple[float, float, float] | None = None) -> str:
    """The table's figures in a sentence: the MRE range and the unstable eigenvalues over the
    eight equilibria in each column, and the re-solved equilibria's largest posture error per
    posture; `strength` (calibrated F_max over the source's: min, median, max) says how much
    weaker hand24's muscles are."""
    def span(col):
        mre = [r[col]["mre"] for r in rows]
        return f"MRE {min(mre):.1f}-{max(mre):.1f}/s, {sum(r[col]['n_unstable'] for r in rows)} unstable eigenvalues over the {len(rows)}"
    moved = {}
    for r in rows:
        moved[r["posture"]] = max(moved.get(r["posture"], 0.0), r["curves_resolved"]["posture_error_max_deg"])
    weaker = (f" hand24's F_max is {100 * strength[0]:.0f}-{100 * strength[2]:.0f} % of the source values (median "
              f"{100 * strength[1]:.0f} %)." if strength else "")
    return (f"At the same postures and activations, hand24: {span('curves_same_state')} (the paper's model there: "
            f"{span('eq2')}).{weaker} Re-solved, hand24's equilibria move (the largest posture errors: "
            + ", ".join(f"{p} {e:.1f}" for p, e in moved.items()) + f" deg): {span('curves_resolved')}.")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m handsim.studies.passive_joints", description=__doc__.split("\n\n")[0])
    ap.add_argument("--paper", type=Path, default=Path("results/paper"), help="hand24's paper run (results.json)")
    ap.add_argument("--eq2", type=Path, default=Path("results/paper-eq2"), help="hand24-paper's paper run")
    ap.add_argument("--json", type=Path, help="write the rows as JSON here")
    args = ap.parse_args(argv)
    try:
        paper = json.loads((args.paper / "results.json").read_text())
        eq2 = json.loads((args.eq2 / "results.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        print(f"{ap.prog}: error: {exc} (run handsim paper first)", file=sys.stderr)
        return 2
    rows = compare(paper, eq2)
    print("MRE (1/s), unstable eigenvalues and the fastest mode's two largest DoFs:")
    print(table(rows))
    if args.json:
        write_text(args.json, json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
