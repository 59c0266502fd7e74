"""The sensitivity study: the Ishigami function through the same Dask, Parquet and resume
path gives its analytic Sobol indices; a small real study of the hand on a 2-worker
LocalCluster completes, writes its Parquet and figures, records an injected failure, and
resumes after its process is killed with every row matched to its sample."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from handsim.model import read_model_file
from handsim.studies.sensitivity.designs import analyse, run_design, sample
from handsim.studies.sensitivity.evaluate import INJECTED, ISHIGAMI_PROBLEM, IshigamiEvaluator
from handsim.studies.sensitivity.runner import blas_threads, dask_client
from handsim.studies.sensitivity.space import parameter_space
from handsim.studies.sensitivity.store import StudyMismatch

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def client():
    with dask_client(2) as c:
        yield c


def _parameters(table, names):
    return np.column_stack([table.column(f"p:{n}").to_numpy() for n in names])


@pytest.mark.slow
def test_ishigami_through_dask_parquet_and_resume(client, tmp_path):
    ev = IshigamiEvaluator(inject_failures=[3])
    n, seed = 1024, 11
    # the first two blocks only (as if the run stopped), then the rest on a rerun
    X, part, counts = run_design(client, ev, ISHIGAMI_PROBLEM, "sobol", n, seed, tmp_path, block=512,
                                 progress=False, stop_after=2)
    assert part.num_rows == 1024 and counts["evaluated"] == 1024
    X, table, counts = run_design(client, ev, ISHIGAMI_PROBLEM, "sobol", n, seed, tmp_path, block=512, progress=False)
    assert counts["resumed_from"] == 1024 and counts["evaluated"] == len(X) - 1024
    assert table.num_rows == len(X) == n * 5
    idx = table.column("index").to_numpy()
    assert np.array_equal(idx, np.arange(len(X)))
    assert np.array_equal(_parameters(table, ISHIGAMI_PROBLEM["names"]), X)
    fail = table.column("failure").to_pylist()
    assert fail[3] == f"RuntimeError: {INJECTED} at evaluate.py:" + fail[3].rsplit(":", 1)[1]
    assert sum(f is not None for f in fail) == 1
    y = table.column("y").to_numpy()
    assert np.isnan(y[3])
    # the failed sample is imputed (1 of 5120): the indices still within their sampling error
    r = analyse("sobol", ISHIGAMI_PROBLEM, X, y, seed)
    exact = IshigamiEvaluator.analytic()
    for key in ("S1", "ST"):
        err = np.abs(np.array(r[key]) - exact[key])
        assert np.all(err <= np.maximum(1.5 * np.array(r[key + "_conf"]), 0.01)), (key, r[key], exact[key])
    np.testing.assert_allclose(exact["S1"], [0.314, 0.442, 0.0], atol=6e-4)
    np.testing.assert_allclose(exact["ST"], [0.558, 0.442, 0.244], atol=6e-4)
    # another seed is a different study: refused, naming the setting
    with pytest.raises(StudyMismatch, match=r"seed: 11 in the file, 12 now"):
        run_design(client, ev, ISHIGAMI_PROBLEM, "sobol", n, 12, tmp_path, progress=False)
    # every worker's BLAS runs one thread
    for info in client.run(blas_threads).values():
        assert info and all(v == 1 for v in info.values()), info


def test_designs_are_deterministic_and_checked():
    a = sample("morris", ISHIGAMI_PROBLEM, 4, 5)
    assert a.shape == (16, 3) and np.array_equal(a, sample("morris", ISHIGAMI_PROBLEM, 4, 5))
    assert not np.array_equal(a, sample("morris", ISHIGAMI_PROBLEM, 4, 6))
    with pytest.raises(ValueError, match="power of 2"):
        sample("sobol", ISHIGAMI_PROBLEM, 48, 1)


def test_parameter_space_scales_the_model_numbers():
    hand_spec = read_model_file("hand24")[0]
    sp = parameter_space(hand_spec, "digit")
    assert len(sp.groups) == 34 and len(parameter_space(hand_spec, "muscle").groups) == 3 * 24 + 16
    v = np.ones(len(sp.groups))
    k = sp.names.index("f_max:index")
    v[k] = 1.2
    ch = sp.changes(hand_spec, v)
    assert set(ch) == {"f_max"}
    members = sp.groups[k].members
    for i, mu in enumerate(hand_spec["muscles"]):
        assert ch["f_max"][i] == pytest.approx(mu["f_max"] * (1.2 if i in members else 1.0), rel=1e-15)
    names = [hand_spec["muscles"][i]["name"] for i in members]
    assert {"FDSI", "FDPI", "EDCI", "EIP"} == set(names), names       # the index finger's own muscles
    with pytest.raises(ValueError, match="a sample must have 34 factors"):
        sp.changes(hand_spec, v[:5])
    # a joint-curve factor scales both amplitudes of the digit's curves, nothing else
    v = np.ones(len(sp.groups))
    k = sp.names.index("curve:thumb")
    v[k] = 0.5
    ch = sp.changes(hand_spec, v)
    assert set(ch) == {"curve_lo_moment", "curve_hi_moment"}
    thumb = [hand_spec["dofs"][j]["name"] for j in sp.groups[k].members]
    assert thumb == ["cmc_flexion", "cmc_abduction", "mp_flexion", "ip_flexion"], thumb
    for key in ch:
        for j, d in enumerate(hand_spec["dofs"]):
            assert ch[key][j] == pytest.approx(d.get(key, 0.0) * (0.5 if j in sp.groups[k].members else 1.0), rel=1e-15)
    # a kind is grouped only where the model has it: no thumb spring (its DoFs are curves),
    # no wrist curve (the wrist keeps the paper's springs)
    assert "stiffness:thumb" not in sp.names and "curve:wrist" not in sp.names
    assert [hand_spec["dofs"][j]["name"] for j in sp.groups[sp.names.index("stiffness:index")].members] == \
        ["mcp2_abduction"]


def _study(out, *extra):        # the command line of the killed run
    return [sys.executable, "-m", "handsim.studies.sensitivity", "--out", str(out), "--quick", "--sobol-n", "0",
            "--workers", "2", "--no-progress", "--inject-failure", "5", *extra]


@pytest.mark.slow
def test_hand_study_is_killed_and_resumes(client, tmp_path):
    out = tmp_path / "study"
    parts = out / "morris" / "parts"
    proc = subprocess.Popen(_study(out), cwd=REPO, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and not list(parts.glob("*.parquet")):
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)          # the run and its worker processes
        proc.wait()
    written = list(parts.glob("*.parquet"))
    assert written, proc.stdout.read().decode()[-2000:]
    assert not (out / "morris" / "samples.parquet").exists(), "the run finished before it was killed"

    # the same study resumed (in this process, on the test's cluster: the settings are the CLI's)
    from handsim.studies.sensitivity.study import run_study
    run_study(out, client, quick=True, sobol_n=0, inject_failures=[5], progress=False)
    summary = json.loads((out / "summary.json").read_text())
    run = summary["runs"]["morris"]
    assert run["resumed_from"] > 0 and run["resumed_from"] + run["evaluated"] == 2 * 35
    import pyarrow.parquet as pq
    table = pq.read_table(out / "morris" / "samples.parquet")
    sp = parameter_space(read_model_file("hand24")[0], "digit")
    X = sample("morris", sp.salib_problem(), 2, 2017)
    assert table.num_rows == len(X) == 70
    assert np.array_equal(table.column("index").to_numpy(), np.arange(70))
    assert np.array_equal(_parameters(table, sp.names), X)
    fail = table.column("failure").to_pylist()
    assert INJECTED in fail[5]
    assert np.isnan(table.column("mre_max").to_numpy()[5])
    good = [i for i, f in enumerate(fail) if f is None]
    assert len(good) >= 40                     # the study went on past the failure
    for f in ("morris.png", "summary.md"):
        assert (out / f).stat().st_size > 1000
    assert summary["morris"]["mre_max"]["mu_star"] and summary["seconds_per_sample"] > 0
    # each equilibrium's shift and MRE over the samples that found it, from the table itself
    from handsim.studies.sensitivity.study import NEAR_DEG
    for lb in summary["baseline"]["labels"]:
        c = lb.replace("/", "_")
        m = table.column(f"mre_{c}").to_numpy(zero_copy_only=False).astype(float)
        sh = table.column(f"shift_{c}").to_numpy(zero_copy_only=False).astype(float)
        ok = np.isfinite(m)
        d = summary["morris_mre_spread"][lb]
        assert d["found"] == ok.sum() and d["near"] == int(np.sum(sh[ok] <= NEAR_DEG))
        assert d["median"] == pytest.approx(np.median(m[ok])) and d["stable_share"] == pytest.approx(np.mean(m[ok] < 0))
        assert d["shift_median_deg"] == pytest.approx(np.median(sh[ok]))
        lim = table.column(f"limit_{c}").to_numpy(zero_copy_only=False).astype(float)
        assert d["at_new_limit"] == int(np.sum(lim[ok] > 0)) and np.all(np.isnan(lim[~ok]))
    assert "| shift median (95 %) |" in (out / "summary.md").read_text()
    # the paper report's section 8 from this summary names the top group
    from handsim.paper import report
    from handsim.studies.sensitivity.ranking import ranking
    text = report.sensitivity_section({"sensitivity": summary}, {"sensitivity_morris": "sensitivity_morris.png"})
    top = ranking(summary, "mre_max", 3)
    assert "## 8. Which parameters drive the instability" in text
    assert f"driven most by {top[0]['group']}, then {top[1]['group']} and {top[2]['group']}" in text
    assert "![Morris screening" in text and f"{summary['morris_failures']['failed_samples']} of 70 failed" in text
    # a rerun with another seed is refused with a clear message, and nothing is overwritten
    with pytest.raises(StudyMismatch, match="seed: 2017 in the file, 3 now"):
        run_study(out, client, seed=3, quick=True, sobol_n=0, inject_failures=[5], progress=False)
    assert pq.read_table(out / "morris" / "samples.parquet").num_rows == 70


def test_paper_run_refuses_a_missing_study(tmp_path):
    from handsim.paper.runner import PaperError, run
    with pytest.raises(PaperError, match=r"--sensitivity .*no readable summary.json"):
        run(tmp_path / "paper", quick=True, parts=["equilibria"], sensitivity=tmp_path / "nothing", progress=False)
    assert not (tmp_path / "paper").exists()


def test_an_equilibrium_persists_through_a_small_strength_change(hand_model, tmp_path_factory):
    # A at least effort under the same excitations with every F_max 0.3 % larger: the
    # equilibrium moves ~0.23 deg, and the core's Newton iteration must converge there
    # (it used to cycle at a residual of a few 1e-9 N m and refuse, and a study counted
    # the sample lost). B is not used: its fingers rest at the onset of their extension
    # limit (0 deg), where the limit spring's stiffness is zero, so a weaker hand has no
    # equilibrium nearby at all (a fold; docs/sensitivity.md)
    from helpers import shared_equilibria
    eq = shared_equilibria(tmp_path_factory, hand_model.path)[1]["A"]["min"]
    nq = hand_model.nq
    f_max = np.array([m["f_max"] for m in hand_model.spec["muscles"]])
    variant = hand_model.with_parameters(f_max=f_max * 1.003)
    found = variant.static_equilibrium(eq.x[:nq], eq.u)
    shift = np.degrees(np.abs(found.x[:nq] - eq.x[:nq]).max())
    assert 0.05 < shift < 1.0
    assert found.residual <= 1e-8
    # and it is an equilibrium: the full residual at zero velocity vanishes to that level
    r = variant.residual(found.x, np.zeros(variant.nx), eq.u)
    assert np.abs(r).max() < 1e-6
