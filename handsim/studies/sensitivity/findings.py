"""The committed sensitivity study's findings in sentences (the docs page shows them through
``handsim readme-figures``), every number from its summary.json."""
from __future__ import annotations

import numpy as np

ORDINAL = {1: "first", 2: "second", 3: "third"}


def _ordinal(n: int) -> str:
    if n in ORDINAL:
        return ORDINAL[n]
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def morris_rank(summary: dict, outcome: str, group: str) -> int:
    """1 for the group with the largest Morris mu* for the outcome."""
    m = summary["morris"][outcome]
    order = np.argsort(-np.asarray(m["mu_star"]), kind="stable")
    return int(np.where(order == m["names"].index(group))[0][0]) + 1


def sobol_total(summary: dict, outcome: str, group: str) -> tuple[float, float] | None:
    s = summary["sobol"][outcome]
    if group not in s["names"]:
        return None
    i = s["names"].index(group)
    return float(s["ST"][i]), float(s["ST_conf"][i])


def run_line(summary: dict) -> str:
    """Samples, wall time and how wide the Sobol intervals are."""
    n = sum(r["evaluated"] + r["resumed_from"] for r in summary["runs"].values())
    widths = []
    for o, s in summary["sobol"].items():
        top = np.argsort(-np.asarray(s["ST"]))[:3]
        widths += [float(s["ST_conf"][i]) for i in top]
    return (f"{n} samples, {summary['wall_s'] / 60:.1f} min; with N = {summary['config']['sobol_n']} the Sobol "
            f"indices' 95 % intervals are wide (+-{min(widths):.2f} to +-{max(widths):.2f} for each outcome's three "
            f"largest, `summary.md`)")


def findings(summary: dict) -> str:
    """Where the damping groups and the joints' measured curves rank, and how many equilibria a
    sample keeps."""
    groups = summary["groups"]
    names = summary["morris"]["mre_max"]["names"]
    damping = [g for g in names if g.startswith("damping:")]
    n_unstable = summary["morris"]["n_unstable"]
    damping_mu = max(n_unstable["mu_star"][names.index(g)] for g in damping) if damping else 0.0
    curves = [g for g in names if g.startswith("curve:")]
    best_curve = min(curves, key=lambda g: morris_rank(summary, "mre_max", g)) if curves else None
    kept, n_eq = kept_equilibria(summary)
    parts = []
    if "damping:thumb" in names:
        parts.append(f"the thumb's damping ranks {_ordinal(morris_rank(summary, 'mre_max', 'damping:thumb'))} of "
                     f"{groups} by Morris mu* for the largest MRE")
    parts.append("no damping group moves the number of unstable eigenvalues at all (mu* 0)" if damping_mu == 0
                 else f"the damping groups move the number of unstable eigenvalues by mu* {damping_mu:.2g} at most")
    text = (", ".join(parts) + f", and a sample finds an equilibrium from {kept:.1f} of the {n_eq} baseline ones.")
    if best_curve:
        st = sobol_total(summary, "mre_max", best_curve)
        who = best_curve.split(":")[1]
        who = f"the {who} finger's" if who in ("index", "middle", "ring", "little") else f"the {who}'s"
        text += (f" Of the joints' measured curves, {who} ranks "
                 f"{_ordinal(morris_rank(summary, 'mre_max', best_curve))} of {groups} by Morris mu* for the largest "
                 f"MRE" + (f", Sobol ST {st[0]:.2f} +- {st[1]:.2f}" if st else "") + ".")
    if "damping:wrist" in names:
        st = sobol_total(summary, "mre_max", "damping:wrist")
        text += (f" The wrist's damping ranks {_ordinal(morris_rank(summary, 'mre_max', 'damping:wrist'))} by Morris "
                 f"mu* for the largest MRE" + (f", Sobol ST {st[0]:.2f} +- {st[1]:.2f}" if st else "") + ".")
    return text


def kept_equilibria(summary: dict) -> tuple[float, int]:
    """From how many of the baseline's equilibria a Morris sample finds one on average, of how many."""
    n_eq = len(summary["baseline"]["labels"])
    return n_eq - summary["morris_failures"]["mean_lost_equilibria"], n_eq


def paper_comparison(paper: dict) -> str:
    """The same study on the paper's model (its eq-2 joints): where the thumb's damping ranks
    there, its Sobol total index, and from how many baseline equilibria a sample finds one."""
    groups = paper["groups"]
    kept, n_eq = kept_equilibria(paper)
    c = paper["config"]
    text = (f"The same study on the paper's model ({paper['model']}: eq-2 joints, source tendon slack and F_max; "
            f"{groups} groups, r = {c['morris_trajectories']}, N = {c['sobol_n']}): ")
    names = paper["morris"]["mre_max"]["names"]
    if "damping:thumb" in names:
        st = sobol_total(paper, "mre_max", "damping:thumb")
        text += (f"the thumb's damping ranks {_ordinal(morris_rank(paper, 'mre_max', 'damping:thumb'))} of {groups} "
                 f"by Morris mu* for the largest MRE" + (f", Sobol ST {st[0]:.2f} +- {st[1]:.2f}" if st else "")
                 + ", ")
    m = paper["morris"]["mre_max"]
    top = m["names"][int(np.argmax(m["mu_star"]))]
    return text + (f"the group that moves it most is {top.replace(':', ' of ')}, and a sample finds an equilibrium "
                   f"from {kept:.1f} of the {n_eq} baseline ones.")


def spread_finding(summary: dict) -> str:
    """How far the equilibria move over the Morris samples (each re-solved from the baseline
    under its baseline excitations), and the baseline's fastest instability there."""
    spread = summary.get("morris_mre_spread")
    if not spread:
        return ""
    from handsim.studies.sensitivity.study import NEAR_DEG
    labels, mres = summary["baseline"]["labels"], summary["baseline"]["mre"]
    found = [spread[lb] for lb in labels if spread.get(lb)]
    if not found:
        return "No sample found an equilibrium from any baseline one."
    n_found = sum(d["found"] for d in found)
    n_near = sum(d["near"] for d in found)
    n_near_stable = round(sum(d["near"] * d.get("near_stable_share", 0.0) for d in found))
    n_limit = sum(d.get("at_new_limit", 0) for d in found)
    share = n_near / n_found
    shifts = [d["shift_median_deg"] for d in found]
    text = (f"Under the same excitations the re-solved equilibria move: the median largest joint shift is "
            f"{min(shifts):.0f}-{max(shifts):.0f} deg over the {len(labels)}, and {n_near} of the {n_found} "
            f"equilibria found ({share:.1%}) stay within {NEAR_DEG:g} deg at every joint (the same posture), "
            f"{n_near_stable} of those stable, and {n_limit} ({n_limit / n_found:.0%}) have a joint pushed past a "
            f"range end, onto its limit element" + (": the stability outcomes above are mostly those of other postures."
                                                    if share < 0.5 else "."))
    k = int(np.argmax(mres))
    d = spread.get(labels[k])
    if d:
        text += (f" The baseline's fastest instability, {labels[k]} ({mres[k]:.1f} 1/s), stays near in {d['near']} "
                 f"of {d['found']} samples" + (f", with a median MRE of {d['near_median']:.1f} 1/s there"
                                               if "near_median" in d else "") + ".")
    return text
