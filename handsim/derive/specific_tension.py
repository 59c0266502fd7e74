"""F_max from each muscle's PCSA times one calibrated specific tension.

Why: the source F_max (the authors' and myo-sim's, equal to the MoBL-ARMS model file's) imply
88-248 N/cm2 against Holzbaur et al. 2005's PCSAs, and give all-muscle wrist moments 2-3 times
Delp et al. 1996's (handsim strength-calibration shows the scan). F_max = PCSA x sigma, with
sigma the calibrated choice (handsim/data/sources/calibration_choices.json: its target, bound
and the study that chose it). A muscle without a PCSA (hand37's intrinsics: no PCSA table was
found for them) keeps its source F_max, which its provenance says."""
from __future__ import annotations

import copy

from handsim.derive import calibration_choices

KEY = "specific_tension_N_per_cm2"
SUMMARY = __doc__.split("\n\n")[0].replace("\n", " ")


def apply(spec: dict, sigma: float | None = None) -> dict:
    """The spec with F_max = PCSA x sigma for each muscle with a PCSA, recorded in its
    ``calibrated`` block (value, source value and provenance, target, bound). ``sigma``
    (N/cm2) replaces the calibrated choice, for studies of the choice."""
    from handsim.studies.specific_tension import load_pcsa

    choice = calibration_choices.load()[KEY]
    if sigma is None:
        sigma, why = choice["value"], f"the calibrated choice ({choice['chosen_by']})"
    else:
        sigma = float(sigma)
        lo, hi = choice["bound"]
        if not lo <= sigma <= hi:
            raise calibration_choices.CalibrationChoiceError(
                f"specific tension {sigma!r} N/cm2: outside its bound {lo:g}-{hi:g} ({choice['bound_source']})")
        why = f"a study value (the calibrated choice: {choice['value']:g} N/cm2)"
    data = load_pcsa()
    pcsa, src = data["pcsa_cm2"], data["pcsa_source"]["short"]
    new = copy.deepcopy(spec)
    for mu in new["muscles"]:
        if mu["name"] not in pcsa:
            mu["provenance"]["f_max"] += " (kept: no PCSA source for this muscle)"
            continue
        f = float(pcsa[mu["name"]]) * sigma
        mu.setdefault("calibrated", {})["f_max"] = {
            "value": f,
            "source_value": float(mu["f_max"]),
            "source_provenance": mu["provenance"]["f_max"],
            "pcsa_cm2": float(pcsa[mu["name"]]),
            "specific_tension_N_per_cm2": sigma,
            "target": choice["target"],
            "target_source": why,
            "bound": f"specific tension {choice['bound'][0]:g}-{choice['bound'][1]:g} N/cm2 ({choice['bound_source']})",
            "residual": "the model's 'calibration' block: each wrist moment against Delp et al.'s range and mean",
        }
        mu["f_max"] = f
        mu["provenance"]["f_max"] = (f"calibrated (handsim.derive.specific_tension; target and bound in 'calibrated', the "
                                     f"residual in the model's 'calibration'): PCSA {pcsa[mu['name']]:g} cm2 "
                                     f"({src}) x {sigma:g} N/cm2; source value {mu['calibrated']['f_max']['source_value']:g} N "
                                     f"({mu['calibrated']['f_max']['source_provenance']})")
    return new
