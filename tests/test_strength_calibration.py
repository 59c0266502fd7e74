"""handsim.studies.strength_calibration: F_max = PCSA x sigma with the tendons and joint
curves derived again, and the grid's interval of sigma where the four all-muscle wrist
moments lie within Delp et al. 1996's observed ranges."""
from __future__ import annotations

import json

import pytest

from handsim.studies import strength_calibration as sc


def _row(sigma, feasible=True, within=(True, True, True, True)):
    return {"sigma": sigma, "feasible": feasible, "within": dict(zip(sc.WRIST_TESTS, within)) if feasible else {}}


def test_the_interval_is_the_longest_run_and_its_middle_point():
    rows = [_row(50, feasible=False), _row(55), _row(60), _row(65, within=(True, True, False, True)),
            _row(70), _row(75), _row(80), _row(85, within=(False,) * 4)]
    assert sc.interval(rows) == {"low": 70, "high": 80, "chosen": 75}
    assert sc.interval(rows[:4]) == {"low": 55, "high": 60, "chosen": 55}       # a tie: the lower
    assert sc.interval([_row(60, within=(True, False, True, True))]) == {"low": None, "high": None, "chosen": None}
    assert sc.interval([_row(62.5)]) == {"low": 62.5, "high": 62.5, "chosen": 62.5}


def test_sigmas_outside_the_published_range_or_not_increasing_are_refused():
    with pytest.raises(ValueError, match="outside the published 25-100"):
        sc.scan("hand24", [20.0, 60.0], progress=False)
    with pytest.raises(ValueError, match="must increase"):
        sc.scan("hand24", [60.0, 50.0], progress=False)


@pytest.mark.slow
def test_a_weak_sigma_is_refused_by_the_tendon_calibration_and_the_committed_choice_holds():
    """Below the threshold the derivation cannot calibrate the weakest extensors (named); at the
    committed chosen sigma every wrist moment lies within Delp et al.'s range, the model file
    (derived at that sigma) gives the same moments, and the table the page shows says so; the
    source F_max give the committed, too strong, moments."""
    from handsim.readme_figures import RESULTS_DIR
    committed = json.loads((RESULTS_DIR / "strength_calibration.json").read_text())
    chosen = committed["interval"]["chosen"]
    assert chosen is not None
    res = sc.scan("hand24", [47.5, chosen], progress=False)
    weak, ok = res["rows"]
    assert not weak["feasible"] and "tendon slack" in weak["refused"] and weak["refused"].startswith(("EDC", "EDM"))
    assert ok["feasible"] and all(ok["within"].values()), ok
    assert ok["wrist"] == pytest.approx(next(r for r in committed["rows"] if r["sigma"] == chosen)["wrist"], abs=1e-6)
    assert all(res["current"]["within"].values())              # the model file: derived at the choice
    assert res["current"]["wrist"] == pytest.approx(ok["wrist"], abs=1e-6)
    assert f"nearest its middle: {chosen:g} N/cm2" in sc.table(committed)
    # the source F_max (tendons derived again for them): the committed figures, too strong
    assert res["source"]["feasible"]
    assert res["source"]["wrist"] == pytest.approx(committed["source"]["wrist"], abs=1e-6)
    assert not all(res["source"]["within"].values())
