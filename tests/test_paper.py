"""The paper reproduction (handsim.paper) on reduced versions of its experiments: a few
step sizes over a short test, one posture; the whole run with a reduced sweep; errors."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import handsim
from handsim.equilibrium import cached_equilibria, equilibrium, posture_target, single_threaded_blas
from handsim.linearize import linearize, stability
from handsim.paper import runner
from handsim.paper.analysis import eigenvalue_agreement, fd_system_matrix
from handsim.studies.sweep import step_size_sweep

from helpers import shared_equilibria

REPO = Path(__file__).resolve().parent.parent
POSTURE = "C"
REDUCED_SWEEP = {"h_values": [5e-4, 1e-3, 2e-3], "t_end": 0.4, "rtol": 1e-8, "atol": 1e-8, "check_rtol": None,
                 "refine": 1}


@pytest.fixture(scope="module")
def eq_pair(hand_model):
    return {e: equilibrium(hand_model, POSTURE, e) for e in ("min", "max")}


def test_model_has_the_four_postures(hand_model):
    assert list(hand_model.spec["postures"]) == ["A", "B", "C", "L"]
    for name in "ABCL":
        q = posture_target(hand_model, name)
        assert np.all(q >= hand_model.q_range[:, 0] - 1e-12) and np.all(q <= hand_model.q_range[:, 1] + 1e-12)
        assert q[hand_model.dof_names.index("flexion")] == 0.0 and q[hand_model.dof_names.index("deviation")] == 0.0
    with pytest.raises(ValueError, match="unknown posture"):
        posture_target(hand_model, "Z")


def test_error_falls_as_h_falls(hand_model):
    with single_threaded_blas():
        res = step_size_sweep(hand_model, **{k: v for k, v in REDUCED_SWEEP.items()})
    pts = sorted(res.points, key=lambda p: p.h)
    assert all(p.stable for p in pts)
    errs = [p.rms_deg for p in pts]
    assert all(0 < a < b for a, b in zip(errs, errs[1:])), errs
    assert all(p.cpu_per_step_s > 0 and p.realtime_factor > 0 for p in pts)
    assert res.max_stable_h >= pts[-1].h


def test_equilibria_are_exact_and_report_the_posture_error(hand_model, eq_pair):
    for effort, e in eq_pair.items():
        assert e.success and e.residual <= 1e-8, (effort, e.residual, e.status)
        f = hand_model.residual(e.x, np.zeros(hand_model.nx), e.u)
        assert np.abs(f).max() <= 1e-8
        assert set(e.posture_error_deg) == set(hand_model.dof_names)
        assert all(np.isfinite(v) for v in e.posture_error_deg.values())
        assert np.all((e.u >= 0) & (e.u <= 1))
    # lexicographic: the same posture error at both efforts, and more effort at max
    a, b = eq_pair["min"], eq_pair["max"]
    # (to 0.5 deg: the effort phase holds the angles to the posture phase's by a penalty, not a
    # constraint; on hand24 at C the two efforts' angles differ by 0.30 deg at most, mcp5_abduction,
    # against posture errors of up to 31 deg)
    assert max(abs(a.posture_error_deg[n] - b.posture_error_deg[n]) for n in hand_model.dof_names) < 0.5
    assert b.effort_value > a.effort_value


def test_eigenvalues_agree_with_a_finite_difference_linearisation(hand_model, eq_pair):
    e = eq_pair["min"]
    with single_threaded_blas():
        st = stability(linearize(hand_model, e.x, e.u), hand_model)
        w_fd = np.linalg.eigvals(fd_system_matrix(hand_model, e.x, e.u))
    assert eigenvalue_agreement(st.eigenvalues, w_fd) <= 1e-4
    assert st.mre == pytest.approx(float(np.max(w_fd.real)), rel=1e-4)
    assert st.n_unstable >= 1 and st.dominant_dofs


@pytest.mark.slow
def test_cached_equilibria_are_written_once_and_reloaded(hand_model, tmp_path, tmp_path_factory, monkeypatch):
    """The cache computes once (the search itself is the session's: helpers.shared_equilibria,
    checked against the golden copies), writes atomically, and reloads bit for bit."""
    eqm = sys.modules["handsim.equilibrium"]        # the module (the package exports a function of that name)
    _, computed = shared_equilibria(tmp_path_factory, hand_model.path)
    calls = []
    monkeypatch.setattr(eqm, "all_equilibria", lambda model, progress=None: calls.append(model.name) or computed)
    path = tmp_path / "eq.json"
    first = cached_equilibria(hand_model, path)
    assert calls == [hand_model.name]
    assert set(first) == {"A", "B", "C", "L"} and all(set(d) == {"min", "max"} for d in first.values())
    data = json.loads(path.read_text())
    assert data["guid"] == hand_model.guid
    assert not list(tmp_path.glob(".*"))            # no temporary file left beside it
    again = cached_equilibria(hand_model, path)
    for p in first:
        for e in first[p]:
            assert np.array_equal(first[p][e].x, again[p][e].x) and first[p][e].residual <= 1e-8
    assert calls == [hand_model.name], "the cache computed again"


@pytest.mark.slow
def test_whole_run_writes_report_json_and_figures(hand_model, hand_fmu, tmp_path):
    out = tmp_path / "paper"
    res = runner.run(out, postures=[POSTURE], fmu=hand_fmu, progress=False, sweep_options=REDUCED_SWEEP)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]        # no temporary left beside it
    report = (out / "report.md").read_text()
    assert "(table 4)" in report and "## 5. Findings" in report
    assert "| C | min | 3.71 |" in report                                  # the paper's MRE beside ours
    data = json.loads((out / "results.json").read_text())
    assert data["sweep"] and all({"h", "rms_deg", "cpu_per_step_s", "stable"} <= set(p) for p in data["sweep"])
    assert data["max_stable_h"] is not None and data["max_stable_h"] > 0
    e = data["equilibria"][POSTURE]
    assert set(e) == {"min", "max"}
    for d in e.values():
        assert {"x", "u", "residual", "posture_error_deg", "mre", "n_unstable"} <= set(d)
        assert len(d["x"]) == hand_model.nx and len(d["u"]) == hand_model.nmus and d["residual"] <= 1e-8
        assert set(d["posture_error_deg"]) == set(hand_model.dof_names)
    assert data["test_simulation"]["source"] == "fmu"
    assert data["test_simulation"]["max_diff_to_core_deg"] < 1e-6
    for name in res["figures"].values():
        png = out / name
        assert png.stat().st_size > 1000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({name})" in report


def test_bad_out_unknown_posture_or_model_write_nothing(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(runner.PaperError, match="not a directory"):
        runner.run(blocker, progress=False)
    with pytest.raises(runner.PaperError, match="not writable|cannot create"):
        runner.run(blocker / "sub" / "out", progress=False)
    with pytest.raises(runner.PaperError, match="unknown posture 'Z'"):
        runner.run(tmp_path / "out", postures=["Z"], progress=False)
    with pytest.raises(runner.PaperError, match="does not exist"):
        runner.run(tmp_path / "deep" / "out", model_name="no_such_model", progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    assert blocker.read_text() == "x"


def test_cli_reports_a_clear_error(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "handsim.paper", "--out", str(out), "--postures", "Q"],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 2
    assert "error: unknown posture 'Q'" in proc.stderr and "A, B, C, L" in proc.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def test_sweep_restores_the_callers_step_splitting(hand_model):
    """The sweep runs the paper's plain method and leaves the model's subdivision setting
    as the caller had it (the core's as well as the attribute)."""
    sweep = {k: v for k, v in REDUCED_SWEEP.items()} | {"h_values": [2e-3], "t_end": 0.1}
    try:
        hand_model.set_max_halvings(3)
        with single_threaded_blas():
            step_size_sweep(hand_model, **sweep)
        assert hand_model.max_halvings == 3
        # the core splits again: a sudden full excitation at 4 ms runs with splitting and
        # diverges without it
        x, xdot = hand_model.passive_start(), np.zeros(hand_model.nx)
        u0, u1 = np.zeros(hand_model.nmus), np.ones(hand_model.nmus)

        def sudden_fist():
            x1, xd1 = hand_model.step(x, xdot, u0, u1, 4e-3)
            for _ in range(50):
                x1, xd1 = hand_model.step(x1, xd1, u1, u1, 4e-3)

        sudden_fist()
        hand_model.set_max_halvings(0)
        with pytest.raises(handsim.CoreError, match="diverged"):
            sudden_fist()
    finally:
        hand_model.set_max_halvings(0)
