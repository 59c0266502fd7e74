"""handsim.studies.damping: each equilibrium linearised again at its own state with one group's
damping scaled; damping moves no equilibrium, and the committed figures are what it gives."""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from handsim.readme_figures import RESULTS_DIR
from handsim.studies import damping
from helpers import shared_equilibria


def test_elasticity_is_the_log_slope_of_two_unstable_rates():
    assert damping.elasticity(4.0, 1.0) == pytest.approx(-1.0)        # MRE ~ 1/b
    assert damping.elasticity(2.0, 2.0) == 0.0
    assert damping.elasticity(-1.0, 2.0) is None and damping.elasticity(3.0, 0.0) is None


@pytest.mark.slow
def test_damping_moves_no_equilibrium_and_the_committed_rates_hold(tmp_path_factory):
    model, eqs = shared_equilibria(tmp_path_factory, "hand24")
    res = damping.measure(model, eqs)
    committed = next(r for r in json.loads((RESULTS_DIR / "damping.json").read_text()) if r["model"] == "hand24")
    assert committed["guid"] == model.guid
    # every group's variant still balances every equilibrium: damping enters no static equation
    b0 = np.array([d["damping"] for d in model.spec["dofs"]])
    for g, idx in damping.groups(model).items():
        b = b0.copy()
        b[idx] *= damping.FACTORS[1]
        v = model.with_parameters(damping=b)
        for d in eqs.values():
            for eq in d.values():
                r0 = model.residual(eq.x, np.zeros_like(eq.x), eq.u)
                assert np.array_equal(v.residual(eq.x, np.zeros_like(eq.x), eq.u), r0), g
    for got, want in zip(res["rows"], committed["rows"]):
        assert (got["posture"], got["effort"]) == (want["posture"], want["effort"])
        assert got["mre"] == pytest.approx(want["mre"], rel=1e-6)
        for g, v in want["groups"].items():
            assert got["groups"][g]["mre"] == pytest.approx(v["mre"], rel=1e-6), (got["posture"], got["effort"], g)
    # the fastest instability follows one group's damping
    fastest = max(res["rows"], key=lambda r: r["mre"])
    g, el = damping.strongest(fastest)
    assert el is not None and el <= damping.DAMPING_SET


def test_findings_follow_the_rows():
    res = json.loads((RESULTS_DIR / "damping.json").read_text())[0]
    text = damping.findings(res)
    n = sum(1 for r in res["rows"] if (damping.strongest(r)[1] or 0) <= damping.DAMPING_SET
            and damping.strongest(r)[1] is not None)
    assert text.startswith(f"{res['model']}: at {n} of the 8 equilibria")
    changed = copy.deepcopy(res)
    for r in changed["rows"]:
        for v in r["groups"].values():
            v["elasticity"] = -0.1
    assert f"{res['model']}: at 0 of the 8 equilibria" in damping.findings(changed)
    assert damping.table(res).count("\n") == 3 + len(res["rows"])
