"""The study: the baseline, Morris screening over every parameter group, Sobol indices
over the most influential groups, figures and the summary (summary.json, summary.md).

OUT/morris/ and OUT/sobol/ are the two designs' Parquet stores (handsim.studies.sensitivity.store);
a rerun with the same seed and settings resumes each; the Sobol subset is chosen from the
Morris results, so it is the same on a rerun."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from handsim.atomic_file import write_text
from handsim.model import load_model
from handsim.studies.sensitivity import plots
from handsim.studies.sensitivity.designs import analyse, run_design
from handsim.studies.sensitivity.ranking import ranking
from handsim.studies.sensitivity.evaluate import HEADLINE, OUTCOME_TEXT, HandEvaluator, make_baseline, outcome_values
from handsim.studies.sensitivity.space import RANGE_SOURCES, parameter_space

DEFAULTS = {"morris_trajectories": 30, "sobol_n": 256, "top": 16, "block": 8}
QUICK = {"morris_trajectories": 2, "sobol_n": 4, "top": 4, "block": 4}


def select_top(morris: dict, names: list[str], top: int) -> list[str]:
    """The `top` groups by their largest normalised mu* over the outcomes (mu* / the
    outcome's largest mu*), those with any effect only."""
    score = np.zeros(len(names))
    for r in morris.values():
        if r:
            mu = np.array(r["mu_star"])
            if mu.max() > 0:
                score = np.maximum(score, mu / mu.max())
    order = [i for i in np.argsort(-score, kind="stable") if score[i] > 0]
    return [names[i] for i in order[:top]]


def _outcomes(table, X, design, problem, seed, baseline) -> dict:
    return {k: analyse(design, problem, X, outcome_values(table, k, baseline), seed) for k in HEADLINE}


def _failures(table, labels) -> dict:
    """Failed samples by reason; per baseline equilibrium the share of samples in which an
    equilibrium was found near it (of those that ran), and the share with a passive start."""
    fail = [f for f in table.column("failure").to_pylist() if f]
    kinds: dict = {}
    for f in fail:
        kinds[f] = kinds.get(f, 0) + 1
    lost = table.column("n_lost").to_numpy(zero_copy_only=False)
    ran = np.isfinite(lost)
    lost_lists = [str(x).split(",") for x, ok in zip(table.column("lost").to_pylist(), ran) if ok]
    found = {lb: 1.0 - sum(lb in x for x in lost_lists) / len(lost_lists) for lb in labels} if lost_lists else {}
    notes = [n for n, ok in zip(table.column("trajectory_note").to_pylist(), ran) if ok]
    return {"failed_samples": len(fail), "reasons": kinds, "samples": table.num_rows,
            "mean_lost_equilibria": float(np.nanmean(lost)) if ran.any() else None,
            "found_share": found,
            "passive_start_share": (sum(1 for n in notes if not n) / len(notes)) if notes else None}


# a re-solved equilibrium within this of the baseline one at every joint is the same posture
# (the 10 deg per joint within which a posture counts as reached elsewhere in the project)
NEAR_DEG = 10.0


def _spread(table, labels) -> dict:
    """Per baseline equilibrium, over the samples in which an equilibrium was found from it
    (under its baseline excitations): how far it moved (median and 95th percentile of the
    largest joint shift, the share within NEAR_DEG at every joint, the same posture, and how
    many have a joint pushed past a range end that the baseline's is not past), and
    its MRE (median, 5th and 95th percentiles, the share stable: MRE < 0), over all of those
    samples and over the near ones alone."""
    out = {}
    for lb in labels:
        c = lb.replace("/", "_")
        m = table.column(f"mre_{c}").to_numpy(zero_copy_only=False).astype(float)
        sh = table.column(f"shift_{c}").to_numpy(zero_copy_only=False).astype(float)
        lim = table.column(f"limit_{c}").to_numpy(zero_copy_only=False).astype(float)
        ok = np.isfinite(m) & np.isfinite(sh)
        if not ok.any():
            out[lb] = None
            continue
        m, sh, lim = m[ok], sh[ok], lim[ok]
        near = sh <= NEAR_DEG
        d = {"found": int(m.size), "shift_median_deg": float(np.median(sh)), "shift_p95_deg": float(np.percentile(sh, 95)),
             "near": int(near.sum()), "at_new_limit": int(np.sum(lim > 0)),
             "median": float(np.median(m)), "p5": float(np.percentile(m, 5)),
             "p95": float(np.percentile(m, 95)), "stable_share": float(np.mean(m < 0.0))}
        if near.any():
            d.update({"near_median": float(np.median(m[near])), "near_stable_share": float(np.mean(m[near] < 0.0))})
        out[lb] = d
    return out


def run_study(out, client, seed: int = 2017, morris_trajectories: int | None = None, sobol_n: int | None = None,
              top: int | None = None, quick: bool = False, reoptimise: bool = False, inject_failures=(),
              model_name: str = "hand24", progress: bool = True, stop_after: int | None = None) -> dict:
    """The whole study into OUT (see the module notes); returns the summary dict."""
    cfg = dict(QUICK if quick else DEFAULTS)
    for k, v in (("morris_trajectories", morris_trajectories), ("sobol_n", sobol_n), ("top", top)):
        if v is not None:
            cfg[k] = v
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    model = load_model(model_name)
    baseline = make_baseline(model, model_name)
    space = parameter_space(model.spec, "digit" if quick else "muscle")
    ev = HandEvaluator(baseline, space, reoptimise=reoptimise, inject_failures=inject_failures)
    problem = space.salib_problem()
    X, table, counts = run_design(client, ev, problem, "morris", cfg["morris_trajectories"], seed, out / "morris",
                                  block=cfg["block"], progress=progress,
                                  extra_settings={"space": space.fingerprint()}, stop_after=stop_after)
    summary = {"model": model.name, "guid": model.guid, "seed": seed, "quick": quick, "reoptimise": reoptimise,
               "config": cfg, "baseline": {"labels": baseline.labels, "mre": baseline.mre.tolist()},
               "ranges": {k: {"lower": lo, "upper": hi, "source": src} for k, (lo, hi, src) in RANGE_SOURCES.items()},
               "outcomes": {k: OUTCOME_TEXT[k] for k in HEADLINE}, "groups": len(space.groups),
               "resolution": space.resolution, "runs": {"morris": counts}}
    if table.num_rows < len(X):
        summary["incomplete"] = f"morris: {table.num_rows} of {len(X)} samples"
        return summary
    summary["morris"] = _outcomes(table, X, "morris", problem, seed, baseline)
    summary["morris_failures"] = _failures(table, baseline.labels)
    summary["morris_mre_spread"] = _spread(table, baseline.labels)
    secs = table.column("seconds").to_numpy(zero_copy_only=False)
    chosen = select_top(summary["morris"], space.names, cfg["top"])
    summary["sobol_groups"] = chosen
    figs = {"morris": "morris.png"}
    plots.morris_figure(summary["morris"], OUTCOME_TEXT, out / figs["morris"])
    if cfg["sobol_n"] and chosen:
        sub = space.subset(chosen)
        sp = sub.salib_problem()
        ev_sub = HandEvaluator(baseline, sub, reoptimise=reoptimise, inject_failures=inject_failures)
        Xs, ts, cs = run_design(client, ev_sub, sp, "sobol", cfg["sobol_n"], seed, out / "sobol", block=cfg["block"],
                                progress=progress, extra_settings={"space": sub.fingerprint()})
        summary["runs"]["sobol"] = cs
        summary["sobol"] = _outcomes(ts, Xs, "sobol", sp, seed, baseline)
        summary["sobol_failures"] = _failures(ts, baseline.labels)
        secs = np.concatenate([secs, ts.column("seconds").to_numpy(zero_copy_only=False)])
        figs["sobol"] = "sobol.png"
        plots.sobol_figure(summary["sobol"], OUTCOME_TEXT, out / figs["sobol"])
    summary["figures"] = figs
    summary["seconds_per_sample"] = float(np.nanmean(secs))
    summary["cost_model"] = cost_model(summary["seconds_per_sample"], len(space.groups))
    summary["wall_s"] = time.perf_counter() - t0
    write_text(out / "summary.json", json.dumps(_plain(summary), indent=1) + "\n")
    write_text(out / "summary.md", summary_markdown(summary))
    return summary


def cost_model(s_per_sample: float, k_all: int) -> dict:
    """Worker seconds of a study: Morris r (k + 1) + Sobol N (k_top + 2) samples times the
    measured seconds per sample, divided by the workers."""
    def cost(r, n, top, workers):
        samples = r * (k_all + 1) + n * (top + 2)
        return {"trajectories": r, "sobol_n": n, "top": top, "workers": workers, "samples": samples,
                "hours": samples * s_per_sample / workers / 3600}
    return {"seconds_per_sample": s_per_sample, "formula": "(r (k + 1) + N (k_top + 2)) x s/sample / workers",
            "examples": [cost(10, 64, 16, 2), cost(50, 1024, 20, 64), cost(100, 4096, 20, 256)]}


def _plain(o):
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if isinstance(o, (np.floating, float)):
        return float(o) if np.isfinite(o) else None
    if isinstance(o, np.integer):
        return int(o)
    return o


def summary_markdown(s: dict) -> str:
    lines = [f"# Sensitivity of the equilibria's stability to the model parameters ({s['model']})", "",
             f"Seed {s['seed']}; {s['groups']} parameter groups ({s['resolution']} resolution); Morris "
             f"{s['config']['morris_trajectories']} trajectories, Sobol N = {s['config']['sobol_n']} over "
             f"{len(s.get('sobol_groups', []))} groups; {s['seconds_per_sample']:.3f} s per sample (worker time); "
             f"{s['wall_s']:.0f} s wall.", "", "Ranges: " + "; ".join(
                 f"{k} {v['lower']:g}..{v['upper']:g} ({v['source']})" for k, v in s["ranges"].items()) + ".", ""]
    for key in HEADLINE:
        rows = ranking(s, key, 8)
        if not rows:
            lines += [f"## {OUTCOME_TEXT[key]}", "", "constant or undefined over the samples", ""]
            continue
        lines += [f"## {OUTCOME_TEXT[key]}", ""]
        if "ST" in rows[0]:
            lines += ["| group | ST | S1 |", "|---|---|---|"]
            lines += [f"| {r['group']} | {r['ST']:.3f} +- {r['ST_conf']:.3f} | {r['S1']:.3f} +- {r['S1_conf']:.3f} |"
                      for r in rows]
        else:
            lines += ["| group | mu* | sigma |", "|---|---|---|"]
            lines += [f"| {r['group']} | {r['mu_star']:.3g} | {r['sigma']:.3g} |" for r in rows]
        lines.append("")
    f = s.get("morris_failures", {})
    share = ", ".join(f"{k} {v:.0%}" for k, v in f.get("found_share", {}).items())
    lines += [f"Failed samples (Morris): {f.get('failed_samples')} of {f.get('samples')}; mean equilibria lost per "
              f"sample: {f.get('mean_lost_equilibria')}; an equilibrium found from the baseline one (however far it moved, "
              f"below) in: {share}; a "
              f"passive start near the baseline's in {f.get('passive_start_share') or 0:.0%} of the samples "
              "(the paper's test runs only from there). Undefined outcomes are replaced by the mean of the defined "
              "ones before the analysis (biasing the indices towards zero).", ""]
    spread = s.get("morris_mre_spread")
    if spread:
        lines += ["## each equilibrium over the Morris samples that found one from it, under its excitations", "",
                  f"Shift: the largest joint angle change from the baseline equilibrium (deg); near: within "
                  f"{NEAR_DEG:g} deg at every joint, the same posture; at a limit: a joint pushed past a range end, "
                  "onto the joint-limit element, that the baseline's is not past. MRE in 1/s.", "",
                  "| equilibrium | baseline MRE | found | shift median (95 %) | near | at a limit | MRE median (5-95 %) | "
                  "stable | near: MRE median, stable |", "|---|---|---|---|---|---|---|---|---|"]
        for lb, m0 in zip(s["baseline"]["labels"], s["baseline"]["mre"]):
            d = spread.get(lb)
            if not d:
                lines.append(f"| {lb} | {m0:.2f} | 0 | | | | | | |")
                continue
            nearcell = (f"{d['near_median']:.2f}, {d['near_stable_share']:.0%}" if "near_median" in d else "-")
            lines.append(f"| {lb} | {m0:.2f} | {d['found']} | {d['shift_median_deg']:.1f} ({d['shift_p95_deg']:.1f}) | "
                         f"{d['near']} | {d['at_new_limit']} | {d['median']:.2f} ({d['p5']:.2f} to {d['p95']:.2f}) | "
                         f"{d['stable_share']:.0%} | "
                         f"{nearcell} |")
        lines.append("")
    fs = s.get("sobol_failures")
    if fs:
        lines += [f"Failed samples (Sobol): {fs['failed_samples']} of {fs['samples']}; mean equilibria lost per sample: "
                  f"{fs.get('mean_lost_equilibria')}.", ""]
    return "\n".join(lines) + "\n"
