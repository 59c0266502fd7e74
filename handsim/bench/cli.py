"""The benchmark's command line: run every part, print the table, write the JSON."""
from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import traceback
from pathlib import Path

from handsim.fmu import package as fmu_package
from handsim.paths import BUILD_DIR
from handsim.model import Model, read_model_file
from handsim.bench import core, fmu_overhead, model_exchange, mujoco_peer, scaling, stiff_reference, summary
from handsim.bench import operator as bench_operator
from handsim.bench.timing import pin_one_core

DEFAULT_JSON = BUILD_DIR / "bench.json"
QUICK_REFERENCE_S = 0.5

# repetitions per part: (full, quick)
REPS = {"core": (31, 5), "tip": (41, 9), "scaling": (21, 5), "fmu": (15, 4), "mujoco": (15, 4), "reference": (3, 1), "me": (3, 1)}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _fmu_path(arg: Path | None, spec: dict, model_file: Path, tmp: Path, progress) -> tuple[Path, str]:
    if arg is not None:
        return arg, "given"
    default = fmu_package.default_output(spec)
    if fmu_package.is_current(default, spec):
        return default, "current build"
    progress(f"building a fresh FMU ({default.name} is missing or not built from today's model and sources)")
    out = tmp / "HandSim.fmu"
    fmu_package.build_fmu(model_file, out)
    return out, "built for this run"


def run(quick: bool = False, model_name: str = "hand24", fmu_path: Path | None = None,
        progress=lambda msg: None) -> dict:
    """Every part of the benchmark; a part that fails is recorded under ``errors``."""
    pinned = pin_one_core()
    spec, model_file = read_model_file(model_name)
    reps = {k: v[1] if quick else v[0] for k, v in REPS.items()}
    r: dict = {"model": spec["name"], "model_size": f"{len(spec['dofs'])} DoF, {len(spec['muscles'])} muscles",
               "quick": quick, "core_pinned": pinned, "cpu_model": _cpu_model(),
               "python": platform.python_version(), "timing": "thread CPU time; medians over repetitions",
               "repetitions": reps, "errors": {}}
    model = Model(spec, model_file)

    def part(name, fn):
        try:
            r[name] = fn()
        except Exception as exc:   # a part that cannot run must not hide the others
            r["errors"][name] = f"{type(exc).__name__}: {exc}"
            progress(f"{name} failed:\n{traceback.format_exc()}")

    part("core", lambda: core.run(spec, repetitions=reps["core"], tip_repetitions=reps["tip"], progress=progress))
    with tempfile.TemporaryDirectory(prefix="handsim-bench-") as tmp:
        fmu_built = {}

        def fmu_part():
            path, how = _fmu_path(fmu_path, spec, model_file, Path(tmp), progress)
            fmu_built["path"] = path
            out = fmu_overhead.run(path, model, repetitions=reps["fmu"], progress=progress)
            out["fmu_source"] = how
            return out
        part("fmu", fmu_part)

        def operator_part():
            path = fmu_built.get("path") or _fmu_path(fmu_path, spec, model_file, Path(tmp), progress)[0]
            return bench_operator.run(path, spec["name"] if model_file else model_name, quick=quick, progress=progress)
        if spec["name"] in ("hand24", "hand37"):      # the operator's channel map drives these models' muscles
            part("operator", operator_part)

        def me_part():
            me_path = Path(tmp) / "HandSim-me.fmu"
            progress("building the Model Exchange FMU")
            fmu_package.build_fmu(model_file, me_path, interface="me")
            return model_exchange.run(me_path, Path(tmp) / "me", duration=QUICK_REFERENCE_S if quick else 4.0,
                                      repetitions=reps["me"], progress=progress)
        part("model_exchange", me_part)
    part("mujoco", lambda: mujoco_peer.run(model, repetitions=reps["mujoco"], progress=progress))
    part("reference", lambda: stiff_reference.run(model, duration=QUICK_REFERENCE_S if quick else 4.0,
                                                  repetitions=reps["reference"], progress=progress))
    part("scaling_details", lambda: scaling.run(spec, repetitions=reps["scaling"], progress=progress))
    r.update(summary.headline(r))
    r["targets"] = summary.targets(r)
    return r


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m handsim.bench",
                                description="Benchmark of the handsim core, its FMU, MuJoCo's MyoHand and the "
                                            "stiff reference; prints a table and writes JSON.")
    p.add_argument("--quick", action="store_true", help="few repetitions, 0.5 s of the stiff reference (CI)")
    p.add_argument("--json", type=Path, default=None, help=f"write the figures here (default {DEFAULT_JSON})")
    p.add_argument("--model", default="hand24", help="model name or JSON path (default hand24)")
    p.add_argument("--fmu", type=Path, default=None,
                   help="FMU to time (default: the model's build/ FMU if current, else one built for the run)")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")
    p.add_argument("--with", dest="extras", default="",
                   help="also run, comma-separated: stream (EMG streaming cost and LSL latency, about a minute), "
                        "opensim (OpenSim beside handsim on the paper's test, about 15 minutes; with --quick "
                        "under a minute), sensitivity (model variants per second for the sensitivity study's "
                        "sample on 1 and 2 Dask workers, about a minute)")
    args = p.parse_args(argv)
    extras = [e.strip() for e in args.extras.split(",") if e.strip()]
    unknown = [e for e in extras if e not in EXTRAS]
    if unknown:
        p.error(f"--with: unknown {', '.join(unknown)}; choose from {', '.join(EXTRAS)}")

    def progress(msg):
        if not args.quiet:
            print(f"[bench] {msg}", file=sys.stderr, flush=True)

    r = run(args.quick, args.model, args.fmu, progress)
    print("\n".join(summary.lines(r)))
    out = args.json or DEFAULT_JSON
    summary.write_json(r, out)
    print(f"wrote {out}")
    status = 1 if r["errors"] else 0
    for e in extras:                     # the peers and the streaming path, each its own table and JSON
        print()
        status |= EXTRAS[e](args.quick, args.fmu) != 0
    return status


def _stream(quick: bool, fmu: Path | None) -> int:
    from handsim.bench import stream as bench_stream
    return bench_stream.main((["--quick"] if quick else []) + (["--fmu", str(fmu)] if fmu else []))


def _opensim(quick: bool, fmu: Path | None) -> int:
    from handsim.bench import opensim as bench_opensim
    return bench_opensim.main(["--quick"] if quick else [])


def _sensitivity(quick: bool, fmu: Path | None) -> int:
    from handsim.bench import sensitivity
    return sensitivity.main(["--quick"] if quick else [])


EXTRAS = {"stream": _stream, "opensim": _opensim, "sensitivity": _sensitivity}


if __name__ == "__main__":
    sys.exit(main())
