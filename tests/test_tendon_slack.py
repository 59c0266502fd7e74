"""Tendon slack calibration (handsim.derive.tendon_slack): the target reached in a compiled
model, the bound kept, the same digits every run, and corrupted sources refused by name."""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from handsim.derive import tendon_slack
from handsim.model.file import read_model_file
from handsim.studies.tendon_slack import kamper_rest_angles, without_joint_curves


@pytest.fixture(scope="module")
def base_spec():
    spec, _ = read_model_file("hand24")
    return without_joint_curves(spec)


def _corrupt(tmp_path, monkeypatch, data_id, edit):
    with open(tendon_slack.PUBLISHED) as f:
        data = json.load(f)
    for s in data["datasets"]:
        if s["id"] == data_id:
            edit(s)
    path = tmp_path / "passive_joint_data.json"
    path.write_text(json.dumps(data))
    monkeypatch.setattr(tendon_slack, "PUBLISHED", str(path))


def test_sources_read_as_published():
    target, why = tendon_slack.resting_tension()
    assert target == pytest.approx(0.1 * 9.80665, rel=1e-12)     # Schuind et al.: 0.1 kgf
    assert "Schuind" in why
    su = tendon_slack.su_neutral()                                # midway between 60 flexion and 60 extension
    assert su == pytest.approx({"mcp": 45.0, "pm": 44.5, "md": 21.5})


def test_corrupted_resting_tension_refused(tmp_path, monkeypatch):
    def edit(s):
        s["data_points"][0]["force_kgf"] = [0.1, 60.0]
    _corrupt(tmp_path, monkeypatch, tendon_slack.SCHUIND_ID, edit)
    with pytest.raises(tendon_slack.SlackCalibrationError, match="schuind1992.*not a relaxed tendon"):
        tendon_slack.resting_tension()


def test_corrupted_su_angles_refused(tmp_path, monkeypatch):
    def edit(s):
        s["data_points"][1]["pip_deg"] = 170.0
    _corrupt(tmp_path, monkeypatch, tendon_slack.SU_ID, edit)
    with pytest.raises(tendon_slack.SlackCalibrationError, match="su2005.*pip_deg"):
        tendon_slack.su_neutral()


def test_target_outside_a_relaxed_tendon_refused(base_spec):
    for bad in (0.0, -1.0, 25.0, float("nan")):
        with pytest.raises(tendon_slack.SlackCalibrationError, match="target tension"):
            tendon_slack.calibrate(base_spec, bad)


def test_reference_posture_inside_ranges(base_spec):
    q = tendon_slack.reference_posture(base_spec)
    names = [d["name"] for d in base_spec["dofs"]]
    assert q[names.index("flexion")] == 0.0 and q[names.index("deviation")] == 0.0
    assert np.degrees(q[names.index("pm3_flexion")]) == pytest.approx(44.5)
    for d, v in zip(base_spec["dofs"], q):
        assert d["range"][0] <= v <= d["range"][1]


def test_kamper_rest_angles_from_the_cubic():
    rest = kamper_rest_angles()
    assert rest["MCP"] == pytest.approx(13.4036, abs=1e-3)         # the cubic's root in its span
    assert rest["PIP"] == pytest.approx(6.6421, abs=1e-3)
    assert rest["DIP"] is None                                     # its root, -13.4 deg, lies outside


@pytest.mark.slow
def test_calibration_reaches_its_target_in_a_freshly_compiled_model(base_spec):
    from handsim.model import Model
    new = tendon_slack.calibrate(base_spec)
    again = tendon_slack.calibrate(base_spec)
    assert [m["l_slack"] for m in new["muscles"]] == [m["l_slack"] for m in again["muscles"]]   # same digits
    targets = tendon_slack.targets()           # per group: the flexors' calibrated tension, else Schuind's
    model = Model(copy.deepcopy(new))          # compiled from the new tables, not the run-time copy
    model.set_gravity(False)
    calibrated = 0
    for i, (mu, old) in enumerate(zip(new["muscles"], base_spec["muscles"])):
        c = mu.get("calibrated", {}).get("l_slack")
        group = tendon_slack.group(mu["name"])
        assert (c is not None) == (group is not None), mu["name"]
        if c is None:
            assert mu["l_slack"] == old["l_slack"]
            continue
        calibrated += 1
        assert abs(mu["l_slack"] - old["l_slack"]) <= tendon_slack.BOUND_FIBRES * mu["l_ceopt"] + 1e-15
        assert c["source_value"] == old["l_slack"] and "calibrated" in mu["provenance"]["l_slack"]
        force = model.muscle_forces(model.rest_state(np.array(c["posture_rad"])))[i]
        assert force == pytest.approx(targets[group][0], abs=1e-6), mu["name"]
        assert abs(c["residual_N"]) < 1e-6
    assert calibrated == 24
    filed = read_model_file("hand24")[0]["muscles"]          # what the model file holds (12 digits)
    assert [m["l_slack"] for m in new["muscles"]] == pytest.approx([m["l_slack"] for m in filed], rel=1e-11)


@pytest.mark.slow
def test_bound_stops_the_calibration_naming_the_muscle(base_spec, monkeypatch):
    monkeypatch.setattr(tendon_slack, "BOUND_FIBRES", 0.01)
    with pytest.raises(tendon_slack.SlackCalibrationError, match=r"^[A-Z]+: even a tendon slack 0.01 L_CEopt"):
        tendon_slack.calibrate(base_spec)


@pytest.fixture(scope="module")
def relaxed_hand24():
    from handsim.studies.tendon_slack import measure
    spec, _ = read_model_file("hand24")
    return measure(spec, "hand24")


@pytest.mark.slow
def test_tenodesis_in_every_finger(relaxed_hand24):
    """Wrist held at 45 deg extension against 45 deg flexion, gravity on: every finger's MCP +
    PIP flexes with wrist extension by at least the 30 deg floor the flexors' resting tension
    is calibrated to (30-41 deg in hand24; 6 deg in the middle finger with the source slack
    lengths)."""
    from handsim.studies.tendon_slack import TENODESIS_FLOOR_DEG
    assert min(relaxed_hand24["tenodesis_deg"].values()) >= TENODESIS_FLOOR_DEG
    assert max(relaxed_hand24["tenodesis_deg"].values()) <= 90.0        # Su et al.'s slope gives 65


@pytest.mark.slow
def test_rest_posture_where_the_measured_joint_moments_vanish(relaxed_hand24):
    """Wrist neutral, gravity on: every finger's MCP and PIP rest within 10 deg of where Kamper
    et al.'s whole-joint torque is zero (13.4 and 6.6 deg); the flexors carry no more than
    Schuind et al.'s highest passive value."""
    assert relaxed_hand24["rest_max_error_vs_kamper_deg"] <= 10.0
    assert all(0.0 <= f <= 5.88 for f in relaxed_hand24["flexor_rest_tension_N"].values())


def test_the_floor_tension_is_bracketed_by_bisection():
    """handsim.studies.tendon_slack.floor_tension on a known monotone tenodesis: the bracket's
    upper end meets the floor, its lower end does not, within the tolerance."""
    from handsim.studies.tendon_slack import TENODESIS_FLOOR_DEG, floor_tension

    def teno(t):                                   # 30 deg at exactly 1.234 N
        return TENODESIS_FLOOR_DEG + 20.0 * (t - 1.234)

    found = floor_tension(teno, 0.98, 1.96, tol=1e-3)
    a, b = found["bracket_N"]
    assert b - a <= 1e-3 and teno(a) < TENODESIS_FLOOR_DEG <= teno(b) and found["tension_N"] == b
    assert abs(b - 1.234) <= 1e-3 and found["tenodesis_min_deg"] == teno(b)
    assert floor_tension(lambda t: 45.0, 0.98, 1.96)["tension_N"] == 0.98           # met at once
    none = floor_tension(lambda t: 10.0, 0.98, 1.96)
    assert none["tension_N"] is None and none["bracket_N"] == [0.98, 1.96]
    with pytest.raises(ValueError, match="needs 0 < lo < hi"):
        floor_tension(teno, 1.96, 0.98)


@pytest.mark.slow
def test_the_committed_floor_tension_meets_the_floor_and_just_below_does_not():
    """The tendon-slack study's committed floor (docs/results/tendon_slack.json): made taut at
    its tension, every finger's tenodesis reaches the floor; at the bracket's lower end, not."""
    from handsim.model.file import read_model_file
    from handsim.readme_figures import RESULTS_DIR
    from handsim.studies.tendon_slack import TENODESIS_FLOOR_DEG, calibrated_model_spec, measure

    floor = json.loads((RESULTS_DIR / "tendon_slack.json").read_text())["floor"]
    assert floor["tension_N"] is not None
    spec, _ = read_model_file("hand24")
    saved = dict(tendon_slack.POSTURES)
    try:
        tendon_slack.POSTURES["flexor"] = "straight"
        lo, hi = floor["bracket_N"]
        assert measure(calibrated_model_spec(spec, hi), "")["tenodesis_min_deg"] >= TENODESIS_FLOOR_DEG
        assert measure(calibrated_model_spec(spec, lo), "")["tenodesis_min_deg"] < TENODESIS_FLOOR_DEG
    finally:
        tendon_slack.POSTURES.clear()
        tendon_slack.POSTURES.update(saved)
