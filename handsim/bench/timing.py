"""Timing helpers shared by the benchmark's parts: one core, robust summaries.

Every figure is taken on one core (the least busy one when the benchmark starts) and
summarised by its median over repetitions, with the spread beside it. Times are thread
CPU time unless named ``wall``: on a core shared with other programs the CPU time still
measures the computation alone, where the wall clock also counts the others' turns. On
an idle core the two agree (the JSON holds both where both are measured)."""
from __future__ import annotations

import gc
import math
import os
import time
from contextlib import contextmanager

import numpy as np


def _cpu_busy() -> dict[int, tuple[int, int]]:
    """(busy, total) jiffies per CPU from /proc/stat."""
    out = {}
    with open("/proc/stat") as f:
        for line in f:
            name, *fields = line.split()
            if name.startswith("cpu") and name != "cpu":
                v = [int(x) for x in fields]
                idle = v[3] + (v[4] if len(v) > 4 else 0)
                out[int(name[3:])] = (sum(v) - idle, sum(v))
    return out


def least_busy_core(cores, sample_s: float = 0.3) -> int:
    """The core of `cores` with the least use over a short sample (the first on failure)."""
    cores = sorted(cores)
    try:
        a = _cpu_busy()
        time.sleep(sample_s)
        b = _cpu_busy()
        load = {c: (b[c][0] - a[c][0]) / max(b[c][1] - a[c][1], 1) for c in cores}
        return min(cores, key=lambda c: (load[c], c))
    except (OSError, KeyError, ValueError):
        return cores[0]


def pin_one_core() -> int | None:
    """Pin every thread of this process to one core; programs it starts inherit it.
    Returns the core, or None where affinity cannot be set."""
    try:
        core = least_busy_core(os.sched_getaffinity(0))
        try:
            tids = [int(t) for t in os.listdir("/proc/self/task")]
        except OSError:
            tids = [0]
        for tid in tids:
            try:
                os.sched_setaffinity(tid, {core})
            except OSError:
                pass
        os.sched_setaffinity(0, {core})
        return core
    except (AttributeError, OSError):
        return None


def summary(values) -> dict:
    """Median with its spread: min, max, quartiles, relative half-IQR (%) and count."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        nan = float("nan")
        return {"median": nan, "min": nan, "max": nan, "p25": nan, "p75": nan, "spread_pct": nan, "n": 0}
    med = float(np.median(v))
    p25, p75 = (float(x) for x in np.percentile(v, [25, 75]))
    spread = 50.0 * (p75 - p25) / abs(med) if med else math.nan
    return {"median": med, "min": float(v.min()), "max": float(v.max()), "p25": p25, "p75": p75,
            "spread_pct": spread, "n": int(v.size)}


class Clock:
    """Wall and thread CPU time of a block: ``with Clock() as c: ...; c.wall, c.cpu``.
    The garbage collector is off inside the block."""

    def __enter__(self):
        self._gc = gc.isenabled()
        gc.disable()
        self._w, self._c = time.perf_counter(), time.thread_time()
        return self

    def __exit__(self, *exc):
        self.cpu = time.thread_time() - self._c
        self.wall = time.perf_counter() - self._w
        if self._gc:
            gc.enable()
        return False


@contextmanager
def quiet_fd(fd: int = 2):
    """Send the C-level output on file descriptor `fd` to nowhere inside the block."""
    saved = os.dup(fd)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
