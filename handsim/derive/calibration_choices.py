"""The two values the derivation calibrates against whole-hand targets (the specific tension
that sets F_max, the flexors' resting tension that sets their slack), read from
handsim/data/sources/calibration_choices.json and refused outside their stated bounds.

Why a file and not a search inside the derivation: each value was chosen by a study that
re-derives the hand many times (handsim strength-calibration, handsim tendon-slack); the
derivation takes the chosen value, and the tests check it against that study's committed
result, so the choice and its evidence cannot drift apart."""
from __future__ import annotations

import json
import math
import os

PATH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "sources",
                    "calibration_choices.json")
KEYS = ("specific_tension_N_per_cm2", "flexor_resting_tension_N")


class CalibrationChoiceError(ValueError):
    """A calibration choice that is missing, malformed or outside its bound."""


def load(path: str = PATH) -> dict:
    """{key: its block}; every value finite and inside its bound, or CalibrationChoiceError
    naming the key."""
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, json.JSONDecodeError) as exc:
        raise CalibrationChoiceError(f"{path}: cannot read the calibration choices ({exc})") from None
    out = {}
    for key in KEYS:
        block = data.get(key)
        if not isinstance(block, dict):
            raise CalibrationChoiceError(f"{path}: no '{key}' block")
        v, bound = block.get("value"), block.get("bound")
        if not (isinstance(bound, list) and len(bound) == 2
                and all(isinstance(b, (int, float)) and math.isfinite(b) for b in bound) and 0 < bound[0] < bound[1]):
            raise CalibrationChoiceError(f"{path}: {key}.bound = {bound!r}: needs two finite values 0 < low < high")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or not bound[0] <= v <= bound[1]:
            raise CalibrationChoiceError(f"{path}: {key}.value = {v!r}: outside its bound {bound[0]:g}-{bound[1]:g} "
                                         f"({block.get('bound_source', 'no source')})")
        for field in ("target", "bound_source", "chosen_by"):
            if not isinstance(block.get(field), str) or not block[field]:
                raise CalibrationChoiceError(f"{path}: {key}.{field} missing")
        out[key] = {**block, "value": float(v)}
    return out


def value(key: str) -> float:
    return load()[key]["value"]
