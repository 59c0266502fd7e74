"""The operator study's tables, from its study.json (``handsim operator --study``): the pages
show them through ``handsim readme-figures``, never typed.

A target is one-motion when it scores a single DoF (the digit and wrist targets); the
postures score every DoF.
"""
from __future__ import annotations


def _delay_keys(doc: dict) -> list[str]:
    return [f"{d:.2f}" for d in doc["delays"]]


def _one_motion(doc: dict) -> set[str]:
    return {t["name"] for t in doc["targets"] if len(t["angles_deg"]) == 1}


def _rate(successes: int, trials: int) -> str:
    return f"{100.0 * successes / trials:.0f}% ({successes}/{trials})" if trials else "-"


def calibration_table(doc: dict) -> str:
    rows = {}
    for c in doc["calibration"]:
        rows.setdefault(c["delay"], {})["adapted" if c["adapted"] else "own"] = c
    lines = ["| delay (ms) | lambda_crit, gain adapted (rad/s) | lambda_crit, own gain (rad/s) | gain-only bound 1/delay |",
             "|---|---|---|---|"]
    for delay in sorted(rows):
        r = rows[delay]
        lines.append(f"| {delay * 1e3:.0f} | {r['adapted']['lambda_crit']:.2f} | {r['own']['lambda_crit']:.2f} | "
                     f"{r['own']['gain_only_bound']:#.3g} |")
    return "\n".join(lines)


def completion_table(doc: dict, one_motion: bool = False) -> str:
    keys = _delay_keys(doc)
    chosen = _one_motion(doc)
    lines = ["| variant | " + " | ".join(f"{d * 1e3:.0f} ms" for d in doc["delays"]) + " |",
             "|---|" + "---|" * len(keys)]
    for variant in doc["variants"]:
        cells = []
        for k in keys:
            s = doc["summary"][variant][k]
            if one_motion:
                per = [v for name, v in s["targets"].items() if name in chosen]
                cells.append(_rate(sum(v["successes"] for v in per), sum(v["trials"] for v in per)))
            else:
                cells.append(_rate(s["all"]["successes"], s["all"]["trials"]))
        lines.append(f"| {variant} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def targets_table(doc: dict, delay: float = 0.2) -> str:
    key = f"{delay:.2f}"
    variants = list(doc["variants"])
    lines = ["| target | " + " | ".join(variants) + " |", "|---|" + "---|" * len(variants)]
    for t in doc["targets"]:
        cells = []
        for v in variants:
            r = doc["summary"][v][key]["targets"][t["name"]]
            cell = f"{r['successes']}/{r['trials']}"
            if r["successes"] and r["completion_time"] is not None:
                cell += f", {r['completion_time']:.1f} s"
            cells.append(cell + f", {r['effort']:.3f}")
        lines.append(f"| {t['name']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---- the page's numbers in prose, from the same study.json (and the paper run's MREs) ----

def _pct_range(rates: list[float]) -> str:
    lo, hi = min(rates), max(rates)
    return f"{100 * lo:.0f} %" if round(100 * lo) == round(100 * hi) else f"{100 * lo:.0f}-{100 * hi:.0f} %"


def _rows(doc: dict, **match) -> list[dict]:
    return [r for r in doc["rows"] if all(r[k] == v for k, v in match.items())]


def _default_delay(doc: dict) -> float:
    return float(doc["operator"]["delay"])


def variant_findings(doc: dict) -> str:
    """Per variant: its one-motion completion over the delays above the shortest and at the
    shortest, its time per success and overshoots per trial at the default delay, and its
    whole-hand postures."""
    one = _one_motion(doc)
    delays = sorted(doc["delays"])
    d0 = _default_delay(doc)
    lines = []
    for v in doc["variants"]:
        rate = {}
        for d in delays:
            rows = [r for r in _rows(doc, variant=v) if r["delay"] == d and r["target"] in one]
            rate[d] = (sum(r["success"] for r in rows), len(rows))
        rest = [s / n for d, (s, n) in rate.items() if d != delays[0] and n]
        at_default = [r for r in _rows(doc, variant=v) if r["delay"] == d0 and r["target"] in one]
        times = [r["completion_time"] for r in at_default if r["success"] and r["completion_time"] is not None]
        over = sum(r["overshoot"] for r in at_default) / len(at_default) if at_default else float("nan")
        postures = [r for r in _rows(doc, variant=v) if r["target"] not in one]
        s0, n0 = rate[delays[0]]
        timing = (f"{min(times):.1f}-{max(times):.1f} s per success" if times else "no success")
        lines.append(f"- **{v}**: one-motion targets {_pct_range(rest)} at {delays[1] * 1e3:.0f}-"
                     f"{delays[-1] * 1e3:.0f} ms, {_rate(s0, n0)} at {delays[0] * 1e3:.0f} ms; at "
                     f"{d0 * 1e3:.0f} ms {timing}, {over:.1f} overshoots per trial; whole-hand postures "
                     f"{sum(r['success'] for r in postures)} of {len(postures)} trials.")
    return "\n".join(lines)


def _mre_rows(paper: dict) -> list[tuple[str, float]]:
    return [(f"{p}/{e}", float(v)) for p, d in paper["mre"].items() for e, v in d.items()]


def calibration_notes(doc: dict, paper: dict) -> str:
    """The check against the model: the largest instability the operator holds at its default
    delay beside the MREs of the paper run's equilibria (docs/results/paper.json)."""
    d0 = _default_delay(doc)
    lam = next(c["lambda_crit"] for c in doc["calibration"] if c["adapted"] and c["delay"] == d0)
    mres = _mre_rows(paper)
    faster = [m for _, m in mres if m > lam]
    slower = [f"{name} {m:.2f}" for name, m in mres if m <= lam]
    held = (f"; {', '.join(slower)} 1/s {'is' if len(slower) == 1 else 'are'} not" if slower else "")
    return (f"At the default {d0 * 1e3:.0f} ms the operator holds an instability of at most {lam:.2f} rad/s "
            f"(time constant {1 / lam:.2f} s); {len(faster)} of {paper['model']}'s {len(mres)} equilibria of "
            f"the paper's test are more unstable than that (MRE {min(faster):.2f}-{max(faster):.2f} 1/s{held}).")


def study_notes(doc: dict) -> str:
    """What the study cost and how much each completion rate rests on."""
    c = doc["cost"]
    one = _one_motion(doc)
    cells = [(v, k) for v in doc["variants"] for k in _delay_keys(doc)]
    per_one = {sum(doc["summary"][v][k]["targets"][t]["trials"] for t in one) for v, k in cells}
    per_all = {doc["summary"][v][k]["all"]["trials"] for v, k in cells}

    def span(values):
        return f"{min(values)}" if len(values) == 1 else f"{min(values)}-{max(values)}"

    pairs = {}
    for r in doc["rows"]:
        pairs.setdefault((r["variant"], r["delay"], r["target"]), {})[r["seed"]] = r["success"]
    both = [p for p in pairs.values() if len(p) == 2]
    agree = sum(len(set(p.values())) == 1 for p in both)
    return (f"- The study: {len(doc['rows'])} trials, {c['simulated_s']:.0f} simulated s in {c['cpu_s']:.0f} CPU s "
            f"({c['cpu_per_simulated_s']:.3f} CPU s per simulated second, the operator's Python included), "
            f"{c['wall_s'] / 60:.1f} min on {c['workers']} workers.\n"
            f"- Each completion rate rests on {span(per_one)} trials (one-motion targets) or {span(per_all)} (all "
            f"targets); the two seeds agree on success in {agree} of {len(both)} paired trials.")


def postures_note(doc: dict) -> str:
    """Whether any operator completed a whole-hand posture, with the trial counts."""
    one = _one_motion(doc)
    postures = [t["name"] for t in doc["targets"] if t["name"] not in one]
    counts = {p: [r["success"] for r in doc["rows"] if r["target"] == p] for p in postures}
    done = {p: sum(c) for p, c in counts.items()}
    trials = sorted({len(c) for c in counts.values()})
    names = ", ".join(postures[:-1]) + f" or {postures[-1]}" if len(postures) > 1 else postures[0]
    if not any(done.values()):
        return (f"No variant's {names} was completed by any operator at any delay (0 of "
                f"{'-'.join(str(n) for n in trials)} trials each).")
    return "Whole-hand postures completed: " + ", ".join(f"{p} {done[p]} of {len(counts[p])}" for p in postures) + "."


def success_summary(doc: dict, delay: float | None = None, strength_ratio: tuple[float, float] | None = None) -> str:
    """At the default delay, per variant: the successes' mean completion time, path efficiency
    and overshoots, and the mean effort over all its trials; `strength_ratio` (the source F_max
    over the calibrated one, min and max) explains hand24-paper's small effort."""
    d0 = _default_delay(doc) if delay is None else delay
    parts, efforts = [], {}
    for v in doc["variants"]:
        rows = [r for r in _rows(doc, variant=v) if abs(r["delay"] - d0) < 1e-9]
        ok = [r for r in rows if r["success"]]
        efforts[v] = sum(r["effort"] for r in rows) / len(rows) if rows else float("nan")
        if not ok:
            parts.append(f"{v}: no success")
            continue
        t = sum(r["completion_time"] for r in ok) / len(ok)
        eff = sum(r["path_efficiency"] for r in ok) / len(ok)
        over = sum(r["overshoot"] for r in ok) / len(ok)
        parts.append(f"{v} completes in {t:.1f} s on average (path efficiency {eff:.2f}, {over:.1f} overshoots "
                     f"per success; {len(ok)} successes)")
    others = [e for v, e in efforts.items() if v != "hand24-paper"]
    text = (f"At {d0 * 1e3:.0f} ms, over the successful trials: " + "; ".join(parts) + ". The effort is "
            f"{min(others):.2f}-{max(others):.2f} mean excitation over all trials")
    if "hand24-paper" in efforts:
        text += f" (hand24-paper {efforts['hand24-paper']:.3f}"
        if strength_ratio:
            text += f": its muscles are {strength_ratio[0]:.1f}-{strength_ratio[1]:.1f} times stronger, the source F_max"
        text += ")"
    return text + "."


def cocontraction_note(sweep: dict | None) -> str:
    """`handsim operator --cocontraction-sweep`'s result in a sentence: how many targets each
    co-contraction level completed, and what the default (none) misses that a level completes."""
    if not sweep:
        return "(no co-contraction sweep committed)"
    levels = sweep["levels"]
    base = next((lv for lv in levels if lv["cocontraction"] == 0.0), None)
    best = max(levels, key=lambda lv: (lv["successes"], -lv["cocontraction"]))
    per = ", ".join(f"{lv['cocontraction']:g}: {lv['successes']}" for lv in levels)
    text = (f"On the {len(sweep['targets'])}-target sequence at {sweep['delay'] * 1e3:.0f} ms (seed {sweep['seed']}), "
            f"targets completed at each co-contraction c0: {per}")
    if base is not None:
        gained = sorted({t for lv in levels for t in lv["completed"]} - set(base["completed"]))
        for t in gained:
            at = [f"{lv['cocontraction']:g}" for lv in levels if t in lv["completed"]]
            text += (f"; {t}, missed without co-contraction, is completed at c0 "
                     + (", ".join(at[:-1]) + f" and {at[-1]}" if len(at) > 1 else at[0]))
        text += ("; no level completes more targets than c0 = 0" if best["successes"] <= base["successes"]
                 else f"; c0 = {best['cocontraction']:g} completes the most")
    return text + "."
