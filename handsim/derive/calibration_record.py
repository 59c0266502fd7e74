"""The residuals of the derivation's two whole-hand calibrations, measured on the derived
hand and recorded in the model file's ``calibration`` block: the four all-muscle wrist
moments against Delp et al. 1996 (the specific tension's target) and each finger's tenodesis
against its 30 deg floor (the flexors' resting tension's target). The derivation stops when a
target is missed: the choices in calibration_choices.json no longer fit the hand."""
from __future__ import annotations

from handsim.derive import calibration_choices

WRIST_TESTS = ("wrist_flexion_all", "wrist_extension_all", "radial_deviation_all", "ulnar_deviation_all")


class CalibrationMissedError(ValueError):
    """A calibrated value whose whole-hand target the derived hand misses."""


def record(spec: dict) -> dict:
    """The spec with its ``calibration`` block; CalibrationMissedError naming what missed."""
    from handsim.model import Model
    from handsim.studies import strength
    from handsim.studies import tendon_slack as slack_study

    choices = calibration_choices.load()
    rows = {r["test"]: r for r in strength.strength_report(Model(spec))["rows"]}
    wrist = {}
    for t in WRIST_TESTS:
        r = rows[t]
        wrist[t] = {"value_Nm": r["value"], "delp_range_Nm": list(r["range"]), "delp_mean_Nm": r["male"][0],
                    "residual_vs_mean_Nm": r["value"] - r["male"][0],
                    "within": bool(r["range"][0] <= r["value"] <= r["range"][1])}
    missed = [f"{t} {w['value_Nm']:.2f} N m outside {w['delp_range_Nm'][0]:g}-{w['delp_range_Nm'][1]:g}"
              for t, w in wrist.items() if not w["within"]]
    teno = slack_study.measure(spec, "")
    floor = slack_study.TENODESIS_FLOOR_DEG
    short = [f"finger {f} {v:.1f} deg" for f, v in teno["tenodesis_deg"].items() if v < floor]
    if missed or short:
        raise CalibrationMissedError(
            "the derived hand misses its calibration targets: " + "; ".join(
                ([f"wrist moments (specific tension {choices['specific_tension_N_per_cm2']['value']:g} N/cm2): "
                  + ", ".join(missed)] if missed else []) +
                ([f"tenodesis below {floor:g} deg (flexor tension "
                  f"{choices['flexor_resting_tension_N']['value']:g} N): " + ", ".join(short)] if short else [])))
    new = dict(spec)
    new["calibration"] = {
        "source": "handsim.derive.calibration_record; the choices: handsim/data/sources/calibration_choices.json",
        "specific_tension_N_per_cm2": {
            "value": choices["specific_tension_N_per_cm2"]["value"],
            "target": choices["specific_tension_N_per_cm2"]["target"],
            "bound": choices["specific_tension_N_per_cm2"]["bound"],
            "residual": wrist,
            "protocol": rows[WRIST_TESTS[0]]["how"] + " (handsim strength, the all-muscle rows)",
        },
        "flexor_resting_tension_N": {
            "value": choices["flexor_resting_tension_N"]["value"],
            "target": choices["flexor_resting_tension_N"]["target"],
            "bound": choices["flexor_resting_tension_N"]["bound"],
            "residual": {"tenodesis_deg": teno["tenodesis_deg"], "floor_deg": floor,
                         "min_minus_floor_deg": teno["tenodesis_min_deg"] - floor},
        },
    }
    return new
