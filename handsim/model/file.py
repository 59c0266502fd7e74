"""Reading a model file: the JSON in handsim/data (or a path, or a name with passive
structures added), checked before anything is compiled from it."""
from __future__ import annotations

import copy
import json
from pathlib import Path

from handsim.core import codegen
from handsim.paths import DATA_DIR

REQUIRED_KEYS = ("name", "dofs", "muscles", "muscle_constants", "gravity")


class ModelFileError(ValueError):
    """A model file is missing, unreadable, or does not describe a model."""


def model_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".json" or p.parent != Path("."):
        return p
    return DATA_DIR / f"{name_or_path}.json"


PAPER_SUFFIX = "-paper"


CALIBRATED_KEYS = ("f_max", "l_slack")


def uncalibrated(spec: dict, keys: tuple[str, ...] = CALIBRATED_KEYS) -> dict:
    """The spec with each calibrated muscle value of ``keys`` back at its source value (the
    ``calibrated`` blocks of handsim.derive.specific_tension and handsim.derive.tendon_slack
    removed), and without the model's ``calibration`` record once nothing calibrated is left."""
    new = copy.deepcopy(spec)
    for mu in new["muscles"]:
        blocks = mu.get("calibrated", {})
        for key in keys:
            cal = blocks.pop(key, None)
            if cal is not None:
                mu[key] = float(cal["source_value"])
                mu["provenance"][key] = cal["source_provenance"] + " (uncalibrated)"
        if "calibrated" in mu and not blocks:
            del mu["calibrated"]
    if set(keys) >= set(CALIBRATED_KEYS):
        new.pop("calibration", None)
    return new


def paper_variant(spec: dict) -> dict:
    """The paper's passive mechanics on the model `spec`, named <name>-paper: the model the
    paper's table 4 is compared with. Its joints are eq 2 only (the weak springs and damping in
    each DoF's ``paper`` block, no measured joint curves) and its tendons keep their source
    slack lengths and F_max (each calibrated muscle's ``source_value``, handsim.derive.tendon_slack
    and handsim.derive.specific_tension)."""
    from handsim import limits
    new = uncalibrated(spec)
    new["name"] = spec["name"] + PAPER_SUFFIX
    # the default step measured for the calibrated model does not carry over: the variant's own,
    # where it was measured, else the FMU's general default
    new.pop("solver", None)
    if new["name"] in limits.MEASURED_SOLVER_H:
        h, why = limits.MEASURED_SOLVER_H[new["name"]]
        new["solver"] = {"h_default": h, "h_default_source": why}
    for d in new["dofs"]:
        paper = d.get("paper")
        if paper is None:
            raise ModelFileError(f"model {spec['name']}: DoF {d['name']} has no 'paper' block (re-derive the "
                                 "model file: python -m handsim.derive)")
        d["stiffness"], d["damping"] = float(paper["stiffness"]), float(paper["damping"])
        for k in codegen.CURVE_KEYS:
            d.pop(k, None)
        d.pop("joint_curve_fit", None)
        d["joint_curve_source"] = "the paper's eq 2 only (variant " + new["name"] + ")"
    return new


def read_model_file(name_or_path: str | Path) -> tuple[dict, Path]:
    """A model file's spec and path; a name ``base+structure+...`` (handsim.structures) is the
    base model's file with those structures added (its path the base's file); ``base-paper``
    is the base model with the paper's eq-2 joints (paper_variant)."""
    if (isinstance(name_or_path, str) and name_or_path.endswith(PAPER_SUFFIX) and "/" not in name_or_path
            and not name_or_path.endswith(".json")):
        spec, path = read_model_file(name_or_path[: -len(PAPER_SUFFIX)])
        return paper_variant(spec), path
    if isinstance(name_or_path, str) and "+" in name_or_path and not name_or_path.endswith(".json"):
        from handsim import structures
        try:
            base, parts = structures.split_name(name_or_path)
        except ValueError as exc:
            raise ModelFileError(str(exc)) from None
        spec, path = read_model_file(base)
        try:
            spec = structures.variant_spec(spec, parts)
            codegen.passive_elements(spec)
        except ValueError as exc:
            raise ModelFileError(f"model {name_or_path}: {exc}") from None
        return spec, path
    path = model_path(name_or_path)
    if not path.is_file():
        available = sorted(f.stem for f in DATA_DIR.glob("*.json"))
        raise ModelFileError(f"model file {path} does not exist (models available: {', '.join(available) or 'none'})")
    try:
        spec = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"model file {path} is not valid JSON: {exc}") from None
    if not isinstance(spec, dict):
        raise ModelFileError(f"model file {path} does not hold a JSON object")
    missing = [k for k in REQUIRED_KEYS if k not in spec]
    if missing:
        raise ModelFileError(f"model file {path} lacks {', '.join(missing)}")
    try:
        codegen.check_limits(spec)
        for i, d in enumerate(spec["dofs"]):
            if not -1 <= int(d["parent"]) < i:
                raise ModelFileError(f"model file {path}: DoF {d.get('name', i)} has parent {d['parent']} not before it")
    except (KeyError, TypeError) as exc:
        raise ModelFileError(f"model file {path} is malformed: missing or wrong field {exc}") from None
    return spec, path
