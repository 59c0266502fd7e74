"""Drive the HandSim FMU with fmpy, as a user would: input tables and the paper's test.

The FMU holds its inputs constant over a communication step, and the change of the
excitations since the previous communication point enters eq 7's du term at the first
internal step. So a doStep from t_n sees u0 = u(t_(n-1)) and u1 = u(t_n), where
:func:`handsim.simulate.simulate` sees u0 = u(t_n) and u1 = u(t_(n+1)): fed a table
sampled on its own step grid, the FMU runs one step behind the core stepper.
:class:`Delayed` is the excitation the core stepper needs to reproduce the FMU exactly.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .excitation import PaperTest
from .fmu_build import TIP_AXES
from .codegen import TIP_ORDER


def input_names(model_description) -> tuple[list[str], list[str]]:
    """(excitation inputs, fingertip-force inputs) of an FMU's model description."""
    inputs = [v.name for v in model_description.modelVariables if v.causality == "input"]
    exc = [n for n in inputs if n.startswith("excitation.")]
    tips = [f"fingertip_force.{t}.{a}" for t in TIP_ORDER for a in TIP_AXES]
    return exc, [n for n in tips if n in inputs]


def input_table(model_description, excitation, times, tip_forces=None) -> np.ndarray:
    """A structured array for fmpy.simulate_fmu(input=...): 'time', one column per
    excitation (excitation(t) -> one value per muscle, in model order) and one per
    fingertip-force component (tip_forces(t) -> 15 values, or zero)."""
    exc, tips = input_names(model_description)
    times = np.asarray(times, dtype=float)
    dtype = [("time", np.float64)] + [(n, np.float64) for n in exc + tips]
    table = np.zeros(len(times), dtype=dtype)
    table["time"] = times
    u = np.array([np.asarray(excitation(t), dtype=float) for t in times])
    if u.shape != (len(times), len(exc)):
        raise ValueError(f"excitation(t) must give {len(exc)} values, got shape {u.shape[1:]}")
    for i, n in enumerate(exc):
        table[n] = u[:, i]
    if tip_forces is not None:
        F = np.array([np.asarray(tip_forces(t), dtype=float) for t in times])
        for i, n in enumerate(tips):
            table[n] = F[:, i]
    return table


class Delayed:
    """u(t - h) on the grid t = k h: what the core stepper must see to reproduce an FMU
    driven by a table sampled at the grid (see the module docstring)."""

    def __init__(self, excitation, h: float):
        self.excitation, self.h = excitation, float(h)

    def __call__(self, t: float) -> np.ndarray:
        k = int(round(t / self.h))
        return self.excitation(max(k - 1, 0) * self.h)


def paper_test_grid(h: float, t_end: float = PaperTest.duration) -> np.ndarray:
    """The grid k h, k = 0..n, exactly as handsim.simulate builds it, with n the number
    of whole steps in t_end (4 s at h = 3 ms: 1333 steps, to 3.999 s)."""
    n = int(math.floor(t_end / h + 1e-9))
    if n < 1:
        raise ValueError(f"t_end={t_end} is shorter than one step h={h}")
    return np.arange(n + 1) * h


def simulate_fmu_paper_test(fmu: str | Path, h: float | None = None, t_end: float = PaperTest.duration,
                            start_values: dict | None = None, **kwargs):
    """The paper's test (every excitation ramps 0 -> 1 over 0.2 s, holds to 1 s, then 0)
    through fmpy.simulate_fmu, with one internal step per communication step of h
    (default: the FMU's solver.h), over the whole steps of h in t_end (see
    paper_test_grid). Returns fmpy's result (a structured array)."""
    import fmpy

    md = fmpy.read_model_description(str(fmu))
    if h is None:
        h = next(float(v.start) for v in md.modelVariables if v.name == "solver.h")
    exc, _ = input_names(md)
    t = paper_test_grid(h, t_end)
    table = input_table(md, PaperTest(len(exc)), t)
    values = {"solver.h": h, **(start_values or {})}
    return fmpy.simulate_fmu(str(fmu), start_values=values, input=table, stop_time=float(t[-1]),
                             output_interval=h, **kwargs)


def result_columns(result, prefix: str, names) -> np.ndarray:
    """Columns prefix.<name> of an fmpy result as an (n, len(names)) array."""
    return np.column_stack([result[f"{prefix}.{n}"] for n in names])
