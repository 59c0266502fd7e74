"""The derivation's two whole-hand calibrations (handsim.derive.calibration_choices): the
specific tension that sets F_max and the flexors' resting tension. Each value lies in its
bound, meets its target on the committed hand (measured here, not read from the record), and
is the value its study's committed result chose; a corrupted choice stops the derivation,
naming it."""
from __future__ import annotations

import copy
import json
import math

import pytest

from handsim.derive import calibration_choices, calibration_record, specific_tension
from handsim.model.file import read_model_file, uncalibrated
from handsim.paths import REPO_DIR

RESULTS = REPO_DIR / "docs" / "results"


@pytest.fixture(scope="module")
def choices():
    return calibration_choices.load()


def _write(tmp_path, edit):
    data = json.loads(open(calibration_choices.PATH).read())
    edit(data)
    p = tmp_path / "choices.json"
    p.write_text(json.dumps(data))
    return str(p)


@pytest.mark.parametrize("key", calibration_choices.KEYS)
def test_each_value_lies_in_its_bound_with_target_and_study(choices, key):
    c = choices[key]
    assert c["bound"][0] <= c["value"] <= c["bound"][1]
    assert c["target"] and c["bound_source"] and c["chosen_by"]


@pytest.mark.parametrize("key", calibration_choices.KEYS)
@pytest.mark.parametrize("bad", [float("nan"), -1.0, 1e6, "62.5", True])
def test_a_corrupted_choice_is_refused_by_name(tmp_path, key, bad):
    def edit(d):
        d[key]["value"] = bad
    with pytest.raises(calibration_choices.CalibrationChoiceError, match=key):
        calibration_choices.load(_write(tmp_path, edit))


def test_a_missing_choice_or_bound_is_refused_by_name(tmp_path):
    with pytest.raises(calibration_choices.CalibrationChoiceError, match="flexor_resting_tension_N"):
        calibration_choices.load(_write(tmp_path, lambda d: d.pop("flexor_resting_tension_N")))
    with pytest.raises(calibration_choices.CalibrationChoiceError, match=r"specific_tension_N_per_cm2\.bound"):
        calibration_choices.load(_write(tmp_path, lambda d: d["specific_tension_N_per_cm2"].__setitem__("bound", [100, 45])))


def test_the_specific_tension_is_the_one_its_study_chose(choices):
    res = json.loads((RESULTS / "strength_calibration.json").read_text())
    assert res["interval"]["chosen"] == choices["specific_tension_N_per_cm2"]["value"]
    row = next(r for r in res["rows"] if r["sigma"] == res["interval"]["chosen"])
    assert row["feasible"] and all(row["within"].values())
    assert all(res["current"]["within"].values())        # the model file, measured by the study


def test_the_flexor_tension_is_its_studys_floor_rounded_up(choices):
    floor = json.loads((RESULTS / "tendon_slack.json").read_text())["floor"]
    assert floor["tenodesis_min_deg"] >= 30.0
    assert choices["flexor_resting_tension_N"]["value"] == math.ceil(floor["tension_N"] * 100.0 - 1e-9) / 100.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hand24", "hand37"])
def test_the_committed_hand_meets_both_targets(name):
    """Measured afresh on the model file: the four all-muscle wrist moments within Delp et
    al.'s ranges, every finger's tenodesis at least 30 deg; and the file's record says the same."""
    spec, _ = read_model_file(name)
    from handsim.derive.assemble import jsonable
    again = calibration_record.record(spec)["calibration"]          # raises if a target is missed
    assert jsonable(again) == spec["calibration"]
    for w in spec["calibration"]["specific_tension_N_per_cm2"]["residual"].values():
        assert w["delp_range_Nm"][0] <= w["value_Nm"] <= w["delp_range_Nm"][1]
    teno = spec["calibration"]["flexor_resting_tension_N"]["residual"]
    assert min(teno["tenodesis_deg"].values()) >= teno["floor_deg"] == 30.0


def test_f_max_is_pcsa_times_sigma_and_uncalibrated_restores_the_source():
    spec, _ = read_model_file("hand24")
    sigma = spec["calibration"]["specific_tension_N_per_cm2"]["value"]
    for mu in spec["muscles"]:
        cal = mu["calibrated"]["f_max"]
        assert mu["f_max"] == pytest.approx(cal["pcsa_cm2"] * sigma, rel=1e-9)
    src = uncalibrated(spec)
    assert "calibration" not in src
    for a, b in zip(spec["muscles"], src["muscles"]):
        assert b["f_max"] == a["calibrated"]["f_max"]["source_value"] and "calibrated" not in b


@pytest.mark.slow
def test_a_hand_that_misses_its_target_stops_the_derivation():
    """At 100 N/cm2 the wrist is too strong: the record refuses it, naming the moments."""
    spec, _ = read_model_file("hand24")
    strong = specific_tension.apply(uncalibrated(spec, ("f_max",)), 100.0)
    with pytest.raises(calibration_record.CalibrationMissedError, match="wrist_flexion_all"):
        calibration_record.record(strong)
    with pytest.raises(calibration_choices.CalibrationChoiceError, match="outside its bound"):
        specific_tension.apply(copy.deepcopy(spec), 30.0)
