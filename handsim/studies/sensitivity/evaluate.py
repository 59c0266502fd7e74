"""What one sample costs and gives: a model variant's equilibria, their stability and its
run of the paper's test, against the baseline model's.

Per sample (the default, "the same control"): each baseline equilibrium's excitations are
kept and the variant's equilibrium is solved from the baseline state by the core's Newton
iteration (Model.static_equilibrium with a = u held), then linearised (paper eq 10):
MRE, the number of unstable eigenvalues, the posture error against the posture's target.
An equilibrium for which that iteration finds no solution is *lost* (counted; its columns
NaN); one it finds may lie far from the baseline (nothing bounds the iteration): its largest
joint shift is stored, and the summary reports how far the equilibria moved.
With ``reoptimise`` every equilibrium is searched afresh (handsim.equilibrium.equilibrium,
both phases): about a thousand times the cost. The paper's test (excitations 0 -> 1 -> 0
over 4 s, handsim.excitation.PaperTest) runs from the variant's passive start through the
batch simulation API; its outcome is the RMS angle difference to the baseline run.

A sample that raises becomes a failed row in the runner (handsim.studies.sensitivity.runner);
one whose every equilibrium is lost is failed here, with its reason.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from handsim import limits
from handsim.core import codegen
from handsim.equilibrium import EFFORTS, cached_equilibria, equilibrium, posture_target, single_threaded_blas
from handsim.excitation import PaperTest
from handsim.linearize import linearize, stability
from handsim.model import CoreError, Model, load_model
from handsim.studies.sensitivity.space import Space

# the outcomes the analysis works on (each sample has them, NaN where undefined)
HEADLINE = ("mre_change", "mre_max", "n_unstable", "n_lost", "posture_error_deg", "trajectory_rms_deg")
OUTCOME_TEXT = {
    "mre_change": "mean change of MRE from the baseline, over the equilibria found (1/s)",
    "mre_max": "largest MRE over the equilibria found (1/s)",
    "mre_mean": "mean MRE over the equilibria found (1/s)",
    "n_unstable": "unstable eigenvalues, summed over the equilibria found",
    "n_lost": "baseline equilibria with no equilibrium near them under the same excitations",
    "posture_error_deg": "mean RMS posture error over the equilibria found (deg)",
    "shift_max_deg": "largest joint shift from the baseline equilibria (deg)",
    "trajectory_rms_deg": "RMS angle difference to the baseline over the paper's test (deg)",
}
INJECTED = "injected failure (the study's failure hook, --inject-failure)"


@dataclass
class Baseline:
    """The baseline model's equilibria and paper-test run, computed once by the caller
    and shipped to every worker."""
    model_name: str               # what workers load: a name in handsim/data or a JSON path
    guid: str
    labels: list                  # ["A/min", ...]
    x: np.ndarray                 # (n_eq, nx) equilibrium states
    u: np.ndarray                 # (n_eq, nmus) their excitations
    targets: np.ndarray           # (n_eq, nq) posture targets (rad)
    mre: np.ndarray               # (n_eq,) baseline MRE
    q_passive: np.ndarray         # passive start's angles
    h: float                      # paper-test step
    u_table: np.ndarray           # (nsteps+1, nmus)
    q_test: np.ndarray            # (nsteps, nq) baseline test trajectory
    halvings: int = limits.FMU_HALVINGS
    extra: dict = field(default_factory=dict)


def paper_test_table(model: Model, h: float) -> np.ndarray:
    test = PaperTest(model.nmus)
    n = int(round(test.duration / h))
    return np.array([test(k * h) for k in range(n + 1)])


def run_paper_test(model: Model, x0, u_table, h: float, halvings: int):
    """(angles (nsteps, nq), core status) of the paper's test from x0 (batch API, one run)."""
    model.set_max_halvings(halvings)
    _, _, traj, status = model.simulate_batch(x0, u_table, h)
    return traj[0, :, : model.nq], int(status[0])


def make_baseline(model: Model, source: str | None = None, progress=None) -> Baseline:
    """The baseline equilibria (the cached ASL equilibria, both efforts) and test run;
    `source` is how workers load the model (default its name)."""
    eqs = cached_equilibria(model, progress=progress)
    labels, xs, us, ts, mres = [], [], [], [], []
    with single_threaded_blas():
        for p, d in eqs.items():
            for e in EFFORTS:
                eq = d[e]
                labels.append(f"{p}/{e}")
                xs.append(eq.x)
                us.append(eq.u)
                ts.append(posture_target(model, p))
                mres.append(stability(linearize(model, eq.x, eq.u)).mre)
        h = codegen.solver_step(model.spec)
        x0 = model.passive_start()
        u_table = paper_test_table(model, h)
        q_test, status = run_paper_test(model, x0, u_table, h, limits.FMU_HALVINGS)
    if status:
        raise RuntimeError(f"the baseline model's paper test failed ({limits.error_text(status)})")
    return Baseline(str(source or model.name), model.guid, labels, np.array(xs), np.array(us), np.array(ts), np.array(mres),
                    x0[: model.nq].copy(), h, u_table, q_test)


_MODELS: dict = {}      # per worker process: the base model, loaded (compiled) once


def beyond_range(model: Model, q) -> np.ndarray:
    """Which joints lie past an end of their range, where the joint-limit element acts."""
    q = np.asarray(q, float)
    return (q < model.q_range[:, 0]) | (q > model.q_range[:, 1])


def _base_model(name: str, guid: str) -> Model:
    m = _MODELS.get(name)
    if m is None:
        m = _MODELS[name] = load_model(name)
    if m.guid != guid:
        raise RuntimeError(f"model {name} on this worker has GUID {m.guid}, the study's baseline {guid}: "
                           "every worker must have the same model file")
    return m


def _col(label: str) -> str:
    return label.replace("/", "_")


def outcome_values(table, key: str, baseline: Baseline) -> np.ndarray:
    """One outcome per row of a store's table; mre_change is derived from the stored
    per-equilibrium MREs (each minus its baseline MRE, averaged over those found)."""
    if key != "mre_change":
        return table.column(key).to_numpy(zero_copy_only=False).astype(float)
    d = np.vstack([table.column(f"mre_{_col(lb)}").to_numpy(zero_copy_only=False).astype(float) - m
                   for lb, m in zip(baseline.labels, baseline.mre)])
    found = np.isfinite(d)
    total = np.where(found, d, 0.0).sum(axis=0)
    n = found.sum(axis=0)
    return np.where(n > 0, total / np.maximum(n, 1), np.nan)


class HandEvaluator:
    """Evaluates samples of a Space on the hand model (picklable: workers get a copy)."""

    def __init__(self, baseline: Baseline, space: Space, reoptimise: bool = False, inject_failures=()):
        self.baseline, self.space = baseline, space
        self.reoptimise = bool(reoptimise)
        self.inject_failures = frozenset(int(i) for i in inject_failures)

    def settings(self) -> dict:
        """What the results depend on besides the samples (checked on resume)."""
        return {"evaluator": "hand", "model": self.baseline.model_name, "guid": self.baseline.guid,
                "reoptimise": self.reoptimise, "inject_failures": sorted(self.inject_failures)}

    def outcome_columns(self) -> list[str]:
        per = [f"{k}_{_col(lb)}" for lb in self.baseline.labels for k in ("mre", "perr", "shift", "limit")]
        return ["mre_max", "mre_mean", "n_unstable", "n_lost", "posture_error_deg", "shift_max_deg",
                "trajectory_rms_deg"] + per

    def note_columns(self) -> list[str]:
        return ["lost", "trajectory_note"]

    def __call__(self, index: int, values) -> dict:
        if int(index) in self.inject_failures:
            raise RuntimeError(INJECTED)
        b = self.baseline
        base = _base_model(b.model_name, b.guid)
        variant = base.with_parameters(**self.space.changes(base.spec, values))
        with single_threaded_blas():
            out, lost = self._equilibria(variant)
            out.update(self._trajectory(variant))
        out["lost"] = ",".join(lost)
        if len(lost) == len(b.labels):
            out["failure"] = "no equilibrium near any baseline equilibrium under the same excitations"
        return out

    def _equilibria(self, v: Model):
        b = self.baseline
        out, lost = {}, []
        mres, nun, perrs, shifts = [], 0, [], []
        for k, label in enumerate(b.labels):
            c = _col(label)
            try:
                if self.reoptimise:
                    posture, effort = label.split("/")
                    eq = equilibrium(v, posture, effort)
                    if not eq.success:
                        raise CoreError("equilibrium", limits.ERROR_CODE["HS_ERR_NOCONVERGE"])
                    x, u = eq.x, eq.u
                else:
                    x, u = v.static_equilibrium(b.x[k, : v.nq], b.u[k]).x, b.u[k]
                st = stability(linearize(v, x, u))
            except CoreError:
                lost.append(label)
                out.update({f"mre_{c}": np.nan, f"perr_{c}": np.nan, f"shift_{c}": np.nan, f"limit_{c}": np.nan})
                continue
            q = x[: v.nq]
            perr = float(np.degrees(np.sqrt(np.mean((q - b.targets[k]) ** 2))))
            shift = float(np.degrees(np.abs(q - b.x[k, : v.nq]).max()))
            # joints pushed past a range end (onto the limit element) that the baseline's are not past
            new_limits = beyond_range(v, q) & ~beyond_range(v, b.x[k, : v.nq])
            out.update({f"mre_{c}": st.mre, f"perr_{c}": perr, f"shift_{c}": shift,
                        f"limit_{c}": float(new_limits.sum())})
            mres.append(st.mre)
            nun += st.n_unstable
            perrs.append(perr)
            shifts.append(shift)
        found = bool(mres)
        out.update({"mre_max": max(mres) if found else np.nan, "mre_mean": float(np.mean(mres)) if found else np.nan,
                    "n_unstable": float(nun) if found else np.nan, "n_lost": float(len(lost)),
                    "posture_error_deg": float(np.mean(perrs)) if found else np.nan,
                    "shift_max_deg": max(shifts) if found else np.nan})
        return out, lost

    def _trajectory(self, v: Model) -> dict:
        b = self.baseline
        try:
            x0 = v.static_equilibrium(b.q_passive).x
        except CoreError as exc:
            return {"trajectory_rms_deg": np.nan, "trajectory_note": f"no passive start near the baseline's ({exc})"}
        q, status = run_paper_test(v, x0, b.u_table, b.h, b.halvings)
        if status:
            return {"trajectory_rms_deg": np.nan, "trajectory_note": f"diverged: {limits.error_text(status)}"}
        return {"trajectory_rms_deg": float(np.degrees(np.sqrt(np.mean((q - b.q_test) ** 2)))), "trajectory_note": ""}


class IshigamiEvaluator:
    """The Ishigami function y = sin x1 + a sin^2 x2 + b x3^4 sin x1 (a = 7, b = 0.1) on
    [-pi, pi]^3: analytic Sobol indices, the check of the sampling, store and analysis."""

    a, b = 7.0, 0.1

    def __init__(self, inject_failures=()):
        self.inject_failures = frozenset(int(i) for i in inject_failures)

    def settings(self) -> dict:
        return {"evaluator": "ishigami", "a": self.a, "b": self.b, "inject_failures": sorted(self.inject_failures)}

    def outcome_columns(self) -> list[str]:
        return ["y"]

    def note_columns(self) -> list[str]:
        return []

    def __call__(self, index: int, values) -> dict:
        if int(index) in self.inject_failures:
            raise RuntimeError(INJECTED)
        x1, x2, x3 = np.asarray(values, float)
        return {"y": float(np.sin(x1) + self.a * np.sin(x2) ** 2 + self.b * x3 ** 4 * np.sin(x1))}

    @classmethod
    def analytic(cls) -> dict:
        a, b, pi = cls.a, cls.b, np.pi
        v1 = 0.5 * (1 + b * pi ** 4 / 5) ** 2
        v2 = a ** 2 / 8
        v13 = b ** 2 * pi ** 8 * (1 / 18 - 1 / 50)
        var = v1 + v2 + v13
        return {"S1": [v1 / var, v2 / var, 0.0], "ST": [(v1 + v13) / var, v2 / var, v13 / var]}


ISHIGAMI_PROBLEM = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * 3}
