"""Passive joint parameters of the paper's eq 2 and the relaxed-extension posture q_pep."""

from __future__ import annotations

WRIST = ("deviation", "flexion")
DAMPING_WRIST = 0.1        # N m s/rad (paper, section 2.1.1)
DAMPING_FINGER = 0.01
STIFFNESS_MCP_ABDUCTION = 0.1   # N m/rad: MCP abduction is mostly held by intrinsic muscles
STIFFNESS_OTHER = 0.01
LIMIT_STIFFNESS = 500.0    # N m/rad^2, only outside the range

# Relaxed extension.  The paper starts its test "with the wrist straight and the fingers
# at relaxed extension" (section 2.2).  Wrist straight = myo-sim's 0.  In myo-sim the
# fingers' MCP, PIP and DIP flexion ranges start at 0 = full extension, so a relaxed
# finger sits just off that limit, slightly flexed, distal joints least; MCP abduction
# and the thumb (whose ranges straddle 0) rest at myo-sim's neutral 0.
Q_PEP_FINGER = {"mcp": 0.2, "pm": 0.2, "md": 0.1}   # rad (11.5, 11.5, 5.7 deg)
Q_PEP_SOURCE = ("wrist straight (deviation = flexion = 0) as in the paper's test start; "
                "fingers at relaxed extension: MCP flexion 0.2 rad, PIP 0.2 rad, DIP 0.1 rad, "
                "slightly flexed off the full-extension limit (q = 0) of their myo-sim ranges; "
                "MCP abduction and all thumb DoFs at myo-sim's neutral 0")
PASSIVE_SOURCE = ("paper eq 2 / section 2.1.1: b = 0.1 N m s/rad (wrist), 0.01 (others); "
                  "k1 = 0.1 N m/rad (MCP abduction), 0.01 (others); k2 = 500 N m/rad^2")


def q_pep(dof: str) -> float:
    if dof.endswith("_flexion"):
        for prefix, value in Q_PEP_FINGER.items():
            if dof.startswith(prefix) and dof[len(prefix):len(prefix) + 1].isdigit():
                return value
    return 0.0


def passive_parameters(dof: str, joint_range) -> dict:
    q = q_pep(dof)
    lo, hi = joint_range
    if not lo <= q <= hi:
        raise ValueError(f"q_pep of {dof} outside its range")
    return {
        "q_pep": q,
        "damping": DAMPING_WRIST if dof in WRIST else DAMPING_FINGER,
        "stiffness": STIFFNESS_MCP_ABDUCTION if (dof.startswith("mcp") and dof.endswith("_abduction"))
        else STIFFNESS_OTHER,
        "limit_stiffness": LIMIT_STIFFNESS,
    }
