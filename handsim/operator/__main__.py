"""`handsim operator` / `python -m handsim.operator`: the simulated operator runs a TAC sequence
on the FMU (as fast as it steps) and writes results.csv, results.json and the trials'
trajectories; `--study` runs every model variant against the visual delay; `--calibrate`
prints the one-DoF lambda_crit check."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from handsim.operator import calibration, targets
from handsim.operator.person import OperatorParams


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="handsim operator", description=__doc__)
    p.add_argument("--model", default="hand24", help="model or variant name (default hand24)")
    p.add_argument("--fmu", default=None, help="the FMU to drive (default: the model's, built when missing)")
    p.add_argument("--delay", type=float, default=OperatorParams.delay, help="visual feedback delay, s (default 0.2)")
    p.add_argument("--noise", type=float, default=OperatorParams.noise_cv,
                   help="signal-dependent noise coefficient of variation (default 0.1)")
    p.add_argument("--targets", default="tac",
                   help=f"a sequence ({', '.join(targets.SEQUENCES)}) or a .json / .csv target file (default tac)")
    p.add_argument("--seed", type=int, default=0, help="the operator's noise seed (default 0)")
    p.add_argument("--out", default="operator-results", help="output directory (default operator-results)")
    p.add_argument("--quick", action="store_true",
                   help="run: the digits sequence only; study: 2 variants, 3 delays, 1 seed")
    p.add_argument("--study", action="store_true", help="every variant against the visual delay (handsim.operator.study)")
    p.add_argument("--calibrate", action="store_true", help="only the one-DoF lambda_crit check at --delay")
    p.add_argument("--workers", type=int, default=2, help="study: worker processes (default 2)")
    p.add_argument("--cocontraction", type=float, default=OperatorParams.cocontraction,
                   help="mean channel activity of a balanced co-contraction (default 0)")
    p.add_argument("--cocontraction-sweep", action="store_true",
                   help=f"run the sequence at each co-contraction of {', '.join(f'{c:g}' for c in COCONTRACTION_SWEEP)} "
                        "and write OUT/cocontraction.json")
    return p


# the levels the default (no co-contraction) was chosen from (docs/operator.md)
COCONTRACTION_SWEEP = (0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.25)


def sweep_cocontraction(s, seq, base: OperatorParams, seed: int, levels=COCONTRACTION_SWEEP) -> dict:
    """The same sequence, seed and delay at each co-contraction level: successes per level and
    which targets each completed."""
    import dataclasses

    from tqdm import tqdm

    from handsim.operator import run
    out = []
    with tqdm(total=len(levels) * len(seq), desc="co-contraction sweep") as bar:
        for c in levels:
            params = dataclasses.replace(base, cocontraction=float(c))
            trials = run.run_sequence(s, seq, params, seed=seed, progress=bar)
            rows = [t.result.row() for t in trials]
            out.append({"cocontraction": float(c), "trials": len(rows),
                        "successes": sum(bool(r["success"]) for r in rows),
                        "completed": [r["target"] for r in rows if r["success"]]})
    return {"levels": out, "delay": base.delay, "seed": seed, "targets": [t.name for t in seq]}


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    params = OperatorParams(delay=args.delay, noise_cv=args.noise, cocontraction=args.cocontraction)
    if args.calibrate:
        for adapted in (True, False):
            c = calibration.lambda_crit(params, seed=args.seed, adapted=adapted)
            print(f"lambda_crit ({'gain adapted' if adapted else 'own gain omega_c'}) at delay {c.delay * 1000:.0f} ms: "
                  f"{c.lambda_crit:.2f} rad/s (gain {c.gain:.2f}; bisection {c.bisection_steps} steps; "
                  f"gain-only bound 1/delay {c.gain_only_bound:.2f})")
        return 0
    if args.study:
        from handsim.operator.study import run_study
        t0 = time.perf_counter()
        doc = run_study(args.out, quick=args.quick, workers=args.workers, params=params)
        for v, cells in doc["summary"].items():
            rates = "  ".join(f"{float(d) * 1000:.0f} ms {100 * c['all']['completion_rate']:.0f}%" for d, c in cells.items())
            print(f"{v:32s} {rates}")
        print(f"wrote {Path(args.out) / 'study.json'} in {time.perf_counter() - t0:.0f} s")
        return 0
    from tqdm import tqdm

    from handsim.model.file import ModelFileError
    from handsim.operator import run
    try:
        s = run.setup(args.model, fmu=args.fmu)
    except (ModelFileError, FileNotFoundError) as e:
        print(f"handsim operator: {e}", file=sys.stderr)
        return 2
    try:
        try:
            if args.targets in targets.SEQUENCES:
                seq = targets.sequence("digits" if args.quick else args.targets, s.spec)
            else:
                seq = targets.load_targets(args.targets, s.spec)
        except targets.TargetFileError as e:
            print(f"handsim operator: {e}", file=sys.stderr)
            return 2
        if args.cocontraction_sweep:
            from handsim.atomic_file import write_text
            doc = {"model": args.model, **sweep_cocontraction(s, seq, params, args.seed),
                   "operator": params.to_dict()}
            path = Path(args.out) / "cocontraction.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            write_text(path, json.dumps(doc, indent=1) + "\n")
            for lv in doc["levels"]:
                print(f"co-contraction {lv['cocontraction']:g}: {lv['successes']}/{lv['trials']} "
                      f"({', '.join(lv['completed']) or 'none'})")
            print(f"wrote {path}")
            return 0
        with tqdm(total=len(seq), desc="TAC trials") as bar:
            trials = run.run_sequence(s, seq, params, seed=args.seed, progress=bar)
        meta = {"model": args.model, "targets": args.targets if args.targets in targets.SEQUENCES else Path(args.targets).name,
                "seed": args.seed, "operator": params.to_dict(), "channel_map": run.DEFAULT_MAP.name,
                "target_definitions": [t.to_dict() for t in seq]}
        doc = run.write_run(args.out, trials, s, meta)
    finally:
        s.close()
    for r in doc["rows"]:
        ct = f"{r['completion_time']:.2f} s" if r["success"] else "-"
        print(f"{r['target']:28s} {r['outcome']:10s} {ct:>8s}  effort {r['effort']:.3f}")
    sm = doc["summary"]
    print(f"completion rate {100 * sm['completion_rate']:.0f}% ({sm['successes']}/{sm['trials']}); "
          f"wrote {Path(args.out) / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
