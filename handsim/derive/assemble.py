"""Assemble the model JSON (docs/model_json.md) from myo-sim."""

from __future__ import annotations

import json
import time

import numpy as np

from handsim import limits
from handsim.derive import calibration_record, joint_curves, specific_tension, tendon_slack
from handsim.derive import (arm_posture, data_checks, exact_linalg as xl, inertia, muscle_sources, muscles, myosim,
               passive, path_fit, postures, sampling, segment_sources, tree)

FORMAT_VERSION = 1
N_TRAIN, SEED_TRAIN = 3000, 2017
N_TEST, SEED_TEST = 2000, 1702          # held-out postures: a different seed
SIGNIFICANT_DIGITS = 12                 # written precision: far below any physical meaning.
                                        # Rounding alone would not make the file the same on
                                        # every machine (a value near a boundary flips): the
                                        # derivation's products and solves are exact_linalg's,
                                        # not BLAS's, so every digit is

FINGERTIPS = {"thumb": "ip_flexion", "index": "md2_flexion", "middle": "md3_flexion",
              "ring": "md4_flexion", "little": "md5_flexion"}
FINGERTIP_SOURCE = ("vertex of the distal phalanx bone mesh farthest from the joint along the "
                    "bone axis (joint centre -> mesh centroid), in the distal link frame")

MUSCLE_CONSTANTS = {"W": 0.56, "v_max": 10.0, "A": 0.25, "g_max": 1.5, "u_max": 0.04,
                    "k_rel": 1.0, "PEE_slack": 1.0, "k_lin": 10.0, "floor_width": 0.001, "damping": 0.001,
                    "T_act": 0.015, "T_deact": 0.05}
MUSCLE_CONSTANTS_UNITS = {
    "W": "1 (width of the force-length curve, in L_CEopt)", "v_max": "L_CEopt/s",
    "A": "1", "g_max": "1", "u_max": "1 (SEE strain at F_max)", "k_rel": "1",
    "PEE_slack": "L_CEopt", "k_lin": "N/m (stiffness floor, numerical only: linear in the PEE, which acts inside "
    "the fibre; one-sided and smooth in the SEE, k_lin w ln(1 + exp(e / w)), so a slack tendon never pushes)",
    "floor_width": "m (w of the SEE floor: k_lin e for e >> w, decays to 0 from above for e << -w)",
    "damping": "CE damping in the force balance, per (L_CEopt/s)", "T_act": "s", "T_deact": "s"}


DOF_COUNT_NOTE = ("22 DoF: the paper's model has 23, adding a coupled CMC 4 & 5 flexion that "
                  "myo-sim does not have")


def _log_default(msg: str) -> None:
    print(msg, flush=True)


def derive(model_name: str = "hand24", log=_log_default) -> dict:
    """The whole model as a JSON-ready dict (floats rounded, fixed key order)."""
    if model_name not in muscles.MODELS:
        raise ValueError(f"unknown model {model_name!r}; known: {', '.join(muscles.MODELS)}")
    t0 = time.perf_counter()
    spec = myosim.arm_spec()
    model = myosim.compile_spec(spec)
    posture = arm_posture.solve_posture(model)
    tr = tree.build_tree(model, posture)
    log(f"posed the arm and extracted the link tree ({time.perf_counter() - t0:.1f} s)")

    segs = segment_sources.segment_inertials(
        {b["name"]: inertia.bone_meshes(spec, b["name"]) for b in tr["bodies"] if b["link"] >= 0})
    inertials = {b["name"]: inertia.body_inertial(model, spec, b["id"], fixed=b["link"] < 0,
                                                  source=segs.get(b["name"]))
                 for b in tr["bodies"]}
    links = inertia.link_inertias(tr["bodies"], inertials, len(tr["dofs"]))

    dofs = []
    for i, d in enumerate(tr["dofs"]):
        mass, com, I = links[i]
        dofs.append({
            "name": d["name"], "mujoco_joint": d["mujoco_joint"], "parent": d["parent"],
            "pos": d["pos"], "rot": d["rot"].reshape(9), "axis": d["axis"], "range": d["range"],
            **passive.passive_parameters(d["name"], d["range"]),
            "mass": mass, "com": com, "inertia": inertia.tensor6(I),
            "bodies": [b["name"] for b in tr["bodies"] if b["link"] == i],
        })

    bodies = []
    for b in tr["bodies"]:
        ib = inertials[b["name"]]
        bodies.append({
            "name": b["name"], "link": b["link"], "pos": b["pos"], "rot": b["rot"].reshape(9),
            "mass": ib["mass"], "com": ib["com"], "inertia": inertia.tensor6(ib["inertia"]),
            "inertia_source": ib["inertia_source"],
            "myosim_mass": float(model.body_mass[b["id"]]),
            "meshes": [{"file": m["file"], "pos": m["pos"], "rot": m["rot"].reshape(9),
                        "scale": m["scale"]} for m in ib["meshes"]],
        })

    t1 = time.perf_counter()
    mus = fit_muscles(model, posture, tr, model_name, log, q_rest=np.array([d["q_pep"] for d in dofs]))
    log(f"fitted {len(mus)} path polynomials ({time.perf_counter() - t1:.1f} s)")
    crossed = {m["name"]: [dofs[j]["name"] for j in m["dofs"]] for m in mus}

    body_index = {b["name"]: b for b in tr["bodies"]}
    tips = {}
    for digit, dof_name in FINGERTIPS.items():
        i = tree.DOF_NAMES.index(dof_name)
        bname = myosim.body_name(model, tr["dofs"][i]["body"])
        b = body_index[bname]
        assert b["link"] == i and np.allclose(b["pos"], 0) and np.allclose(b["rot"], np.eye(3))
        tips[digit] = {"dof": i, "pos": inertia.fingertip(inertials[bname]["meshes"][0])}

    out = {
        "name": model_name,
        "format_version": FORMAT_VERSION,
        "source": source_block(posture),
        "dof_count_note": DOF_COUNT_NOTE,
        # the body was turned by `tilt` in a fixed gravity field: in the un-turned model's
        # world gravity is tilt^T g, and in the base frame world_from_base^T of that
        "gravity": xl.matvec(posture.world_from_base.T, xl.matvec(posture.tilt.T, model.opt.gravity)),
        "dofs": dofs,
        "bodies": bodies,
        "muscles": mus,
        "muscle_constants": dict(MUSCLE_CONSTANTS),
        "muscle_constants_units": dict(MUSCLE_CONSTANTS_UNITS),
        "q_pep_source": passive.Q_PEP_SOURCE,
        "passive_source": passive.PASSIVE_SOURCE,
        "armature": 0.0,
        "table2_differences": muscles.table2_differences(crossed),
        "postures": postures.derive_postures(dofs, tips, posture.palm_normal_base),
        "postures_source": postures.POSTURES_SOURCE,
        "fingertips": tips,
        "fingertips_source": FINGERTIP_SOURCE,
    }
    if model_name in limits.MEASURED_SOLVER_H:
        h, why = limits.MEASURED_SOLVER_H[model_name]
        out["solver"] = {"h_default": h, "h_default_source": why}
    # the tendons made taut at stated postures, then the joints' own measured elastic curves,
    # fitted against these relaxed muscles (the joint element is the measurement minus them)
    log("F_max from PCSA x the calibrated specific tension (handsim.derive.specific_tension)")
    out = specific_tension.apply(jsonable(out))
    out["f_max_source"] = specific_tension.SUMMARY
    log("calibrating the tendon slack lengths to a resting tension (handsim.derive.tendon_slack)")
    out = tendon_slack.calibrate(jsonable(out))
    out["tendon_slack_source"] = tendon_slack.SUMMARY
    log("fitting the joint curves to the published passive moments (handsim.derive.joint_curves)")
    out = joint_curves.apply(jsonable(out))
    out["joint_curves_source"] = joint_curves.SUMMARY
    log("measuring the calibrations' residuals on the derived hand (handsim.derive.calibration_record)")
    out = calibration_record.record(jsonable(out))
    return jsonable(out)


def source_block(p: arm_posture.Posture) -> dict:
    return {
        **myosim.versions(),
        "arm_posture": dict(p.arm),
        "arm_posture_deg": {k: float(np.degrees(v)) for k, v in p.arm.items()},
        "arm_posture_notes": (
            "shoulder_elv_r = 50 deg and elbow_flexion_r = 130 deg (paper); elv_angle_r solved "
            "so the humerus (shoulder centre -> elbow centre) lies in the sagittal plane; "
            "shoulder_rot_r solved so the elbow flexion axis is as close as it gets to the "
            "left-right axis; pro_sup_r chosen so the palm faces forward (ASL finger-spelling, "
            "and the paper's 'the hand drops forward' on wrist flexion), which myo-sim reaches "
            "at the end of its pronation range; shoulder couplings (joint equalities) applied"),
        "humerus_from_vertical_deg": p.notes["humerus_from_down_deg"],
        "humerus_off_sagittal_deg": p.notes["humerus_off_sagittal_deg"],
        "elbow_axis_off_left_right_deg": p.notes["elbow_axis_off_lateral_deg"],
        "world_axes": p.notes["world_axes"],
        "forearm_from_vertical_deg": {"before": p.forearm_before_deg, "after": p.forearm_after_deg,
                                      "rotation_threshold": arm_posture.TILT_LIMIT_DEG},
        "tilt_rotation": p.tilt.reshape(9),
        "base_rotation": p.world_from_base.reshape(9),
        "base_rotation_meaning": ("row-major 3x3 whose columns are the base axes (x anterior, "
                                  "y left, z up) in MuJoCo world coordinates of the posed "
                                  "myoarm_r model: v_world = R v_base"),
        "base_origin_world": p.base_origin_world,
        "forearm_axis_base": xl.matvec(p.world_from_base.T, np.array(p.notes["forearm_axis_world"])),
        "palm_faces": p.palm_faces,
        "palm_normal_base": p.palm_normal_base,
    }


def fit_muscles(model, posture, tr, model_name, log, q_rest=None) -> list[dict]:
    ranges = np.array([d["range"] for d in tr["dofs"]])
    qadr, dadr = tree.hand_qpos_adr(model), tree.hand_dof_adr(model)
    table = muscles.MODELS[model_name]
    tendons = muscles.muscle_tendons(model, model_name)
    Qtr = sampling.sample_postures(ranges, N_TRAIN, SEED_TRAIN)
    Qte = sampling.sample_postures(ranges, N_TEST, SEED_TEST)
    Ltr, dLtr = sampling.tendon_kinematics(model, posture.qpos, qadr, dadr, tendons, Qtr)
    Lte, dLte = sampling.tendon_kinematics(model, posture.qpos, qadr, dadr, tendons, Qte)
    out = []
    for k, (name, mj) in enumerate(table):
        cr = path_fit.crossed_dofs(dLtr[:, k, :])
        fit = path_fit.fit_polynomial(Qtr[:, cr], Ltr[:, k], dLtr[:, k][:, cr])
        etr = path_fit.errors(fit, Qtr[:, cr], Ltr[:, k], dLtr[:, k][:, cr])
        ete = path_fit.errors(fit, Qte[:, cr], Lte[:, k], dLte[:, k][:, cr])
        dropped = [j for j in range(len(tr["dofs"])) if j not in cr]
        mj_params = muscles.muscle_parameters(model, mj)
        dof_names = [d["name"] for d in tr["dofs"]]
        p = muscle_sources.muscle_parameters(
            name, mj_params["f_max"],
            {"dofs": cr, "exponents": fit.exponents.tolist(), "coefficients": fit.coefficients},
            dof_names, {d["name"]: tuple(d["range"]) for d in tr["dofs"]}, Ltr[:, k])
        data_checks.check_muscle(name, p["l_ceopt"], p["l_slack"], p["pennation_opt"], Ltr[:, k])
        out.append({
            "name": name, "mujoco_name": mj,
            **{key: p[key] for key in ("f_max", "l_ceopt", "l_slack", "pennation_opt",
                                       "pennation_source", "pee_slack", "v_max", "t_act", "t_deact",
                                       "provenance")},
            **({"path_source": mj_params["path_source"]} if "path_source" in mj_params else {}),
            **({"rebase": p["rebase"]} if "rebase" in p else {}),
            "operating_range": {**p["operating_range"], **_rest_fibre(fit, cr, q_rest, p)},
            "myosim_parameters": {"f_max": mj_params["f_max"], "l_ceopt": mj_params["l_ceopt"],
                                  "l_slack": mj_params["l_slack"],
                                  "operating_range": muscle_sources.operating_range(
                                      Ltr[:, k], {**mj_params, "pennation_opt": 0.0}),
                                  "note": "MuJoCo's length-range normalisation, not used"},
            "dofs": cr,
            "exponents": fit.exponents.tolist(),
            "coefficients": fit.coefficients,
            "fit": {
                "n_terms": len(fit.coefficients),
                "length_rms_mm": ete["length_rms"] * 1e3, "length_max_mm": ete["length_max"] * 1e3,
                "moment_arm_rms_mm": ete["moment_arm_rms"] * 1e3,
                "moment_arm_max_mm": ete["moment_arm_max"] * 1e3,
                "n_train": N_TRAIN, "n_test": N_TEST,
                "seed_train": SEED_TRAIN, "seed_test": SEED_TEST,
                "max_total_degree": fit.degree,
                "train_length_rms_mm": etr["length_rms"] * 1e3,
                "train_moment_arm_rms_mm": etr["moment_arm_rms"] * 1e3,
                "crossing_threshold_mm": path_fit.CROSSING_THRESHOLD * 1e3,
                "uncrossed_max_moment_arm_mm": (float(np.abs(dLtr[:, k][:, dropped]).max()) * 1e3
                                                if dropped else 0.0),
            },
        })
        miss = (ete["length_rms"] > path_fit.TEST_LENGTH_RMS
                or ete["moment_arm_rms"] > path_fit.TEST_MOMENT_RMS)
        log(f"  {name:7s} {len(cr)} DoFs, {len(fit.coefficients):3d} terms, held-out length RMS "
            f"{ete['length_rms'] * 1e3:.3f} mm, moment arm RMS {ete['moment_arm_rms'] * 1e3:.3f} mm"
            + ("   ** misses the held-out targets (0.2 mm, 2 mm) **" if miss else ""))
    return out


def _rest_fibre(fit, cr, q_rest, p) -> dict:
    """Fibre length (L_CEopt, tendon at its slack length) at the passive posture q_pep."""
    if q_rest is None:
        return {}
    L, _ = path_fit.evaluate(fit.exponents, fit.coefficients, np.asarray(q_rest)[cr][None, :])
    s = (float(L[0]) - p["l_slack"]) / p["l_ceopt"]
    return {"at_q_pep": float(np.sqrt(max(s, 0.0) ** 2 + np.sin(p["pennation_opt"]) ** 2))}


def _round(x: float) -> float:
    r = float(f"{x:.{SIGNIFICANT_DIGITS}g}")
    return 0.0 if r == 0 else r


def jsonable(obj):
    """numpy -> plain Python, floats rounded; dict order kept."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        if not np.isfinite(obj):
            raise ValueError("non-finite number in the model")
        return _round(float(obj))
    return obj


def dumps(model_dict: dict) -> str:
    return json.dumps(model_dict, indent=1) + "\n"
