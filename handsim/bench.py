"""Benchmark: ``python -m handsim.bench [--quick] [--json PATH]``.

Prints a table of figures and writes them as JSON. Every figure is a median over
repetitions (the spread is printed beside it), on one core. The core's own timings come
from a small C program compiled with the same flags as the library (no Python in the
timed loop)."""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from . import build
from ._paths import BUILD_DIR, FMU_SRC
from .model import read_model_file

BENCH_MAIN = FMU_SRC / "tools" / "hs_bench.c"


def _one_core():
    """Pin this process (and the benchmark programs it starts) to one core."""
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    except (AttributeError, OSError):
        pass


def core_bench_program(model: dict) -> Path:
    """Compile the C benchmark for `model` (cached like the core library)."""
    lib = build.core_library(model)
    exe = lib.with_name(lib.stem + "-bench")
    if exe.exists() and exe.stat().st_mtime >= BENCH_MAIN.stat().st_mtime:
        return exe
    with tempfile.TemporaryDirectory() as tmp:
        tables = build.write_tables(model, Path(tmp))
        fd, tmp_exe = tempfile.mkstemp(dir=exe.parent)
        os.close(fd)
        cmd = [build.compiler(), *[f for f in build.CFLAGS if f not in ("-fPIC", "-fvisibility=hidden")],
               f"-I{FMU_SRC}", "-o", tmp_exe, str(BENCH_MAIN), *[str(FMU_SRC / s) for s in build.CORE_SOURCES],
               str(tables), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode:
            os.unlink(tmp_exe)
            raise build.CompileError(proc.stderr)
        os.replace(tmp_exe, exe)
    return exe


def core_step_timing(model: dict, h: float, repetitions: int) -> dict:
    exe = core_bench_program(model)
    proc = subprocess.run([str(exe), repr(h), str(repetitions)], capture_output=True, text=True)
    out = json.loads(proc.stdout)
    if "error" in out:
        raise RuntimeError(f"benchmark of {model['name']} at h={h}: {out['error']}")
    return out


def run(quick: bool, model_name: str = "hand24") -> dict:
    _one_core()
    model, _ = read_model_file(model_name)
    reps = 3 if quick else 15
    results: dict = {"model": model_name, "quick": quick, "core": {}}
    for h in (1e-3, 3e-3, 3.8e-3):
        t = core_step_timing(model, h, reps)
        key = f"h{h * 1e3:g}ms".replace(".", "_")
        t["real_time_factor"] = h / (t["step_us"] * 1e-6)
        results["core"][key] = t
    t3 = results["core"]["h3ms"]
    results["step_us_h3ms"] = t3["step_us"]
    results["rtf_h3ms"] = t3["real_time_factor"]
    results["linearize_us_h3ms"] = t3["linearize_us"]
    results["step_over_linearize"] = t3["step_us"] / t3["linearize_us"]
    return results


def print_table(r: dict) -> None:
    print(f"handsim benchmark, model {r['model']}{' (quick)' if r['quick'] else ''}, one core")
    print(f"{'':28s}{'median':>10s}{'min':>10s}{'max':>10s}  real-time factor")
    for key, t in r["core"].items():
        print(f"  Rosenbrock step h={t['h'] * 1e3:g} ms".ljust(28)
              + f"{t['step_us']:9.2f}us{t['step_us_min']:9.2f}us{t['step_us_max']:9.2f}us  {t['real_time_factor']:.0f}")
    t3 = r["core"]["h3ms"]
    rest = t3["step_us"] - t3["linearize_us"] - t3["linear_solve_us"]
    print(f"  split of one step (h=3 ms): residual+Jacobians {t3['linearize_us']:.2f} us, "
          f"linear solve {t3['linear_solve_us']:.2f} us, rest {rest:.2f} us")
    print(f"  step / (residual+Jacobians) = {r['step_over_linearize']:.2f}")
    print(f"real-time factor (24 muscles, h=3 ms): {r['rtf_h3ms']:.0f}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m handsim.bench", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="few repetitions (CI)")
    p.add_argument("--json", type=Path, default=None, help="write the figures here")
    p.add_argument("--model", default="hand24")
    args = p.parse_args(argv)
    r = run(args.quick, args.model)
    print_table(r)
    out = args.json or (BUILD_DIR / "bench.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(r, indent=1))
    os.replace(tmp, out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
