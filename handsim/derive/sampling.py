"""Muscle-tendon lengths and moment arms from MuJoCo at sampled hand postures."""

from __future__ import annotations

import mujoco
import numpy as np


def sample_postures(ranges: np.ndarray, n: int, seed: int) -> np.ndarray:
    """n postures drawn uniformly inside the joint ranges (rows: postures)."""
    rng = np.random.default_rng(seed)
    lo, hi = ranges[:, 0], ranges[:, 1]
    return lo + (hi - lo) * rng.random((n, len(lo)))


def tendon_kinematics(model: mujoco.MjModel, base_qpos: np.ndarray, qadr, dofadr, tendons,
                      Q: np.ndarray):
    """Lengths (n, ntendon) and dL/dq (n, ntendon, ndof) at the postures Q.

    Only the kinematics, com positions and tendons are computed (mj_tendon needs the
    first two); the arm stays at `base_qpos`.  MuJoCo stores tendon Jacobians sparse."""
    data = mujoco.MjData(model)
    qadr, dofadr, tendons = np.asarray(qadr), np.asarray(dofadr), np.asarray(tendons)
    n = Q.shape[0]
    L = np.empty((n, len(tendons)))
    dL = np.empty((n, len(tendons), len(dofadr)))
    dense = np.zeros((model.ntendon, model.nv))
    sparse = hasattr(model, "ten_J_rownnz")   # MuJoCo >= 3.x keeps ten_J in row-sparse form
    for s in range(n):
        data.qpos[:] = base_qpos
        data.qpos[qadr] = Q[s]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_tendon(model, data)
        L[s] = data.ten_length[tendons]
        if sparse:
            mujoco.mju_sparse2dense(dense, data.ten_J, model.ten_J_rownnz, model.ten_J_rowadr,
                                    model.ten_J_colind)
        else:
            dense[:] = data.ten_J.reshape(model.ntendon, model.nv)
        dL[s] = dense[np.ix_(tendons, dofadr)]
    return L, dL
