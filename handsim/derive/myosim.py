"""Quiet access to the myo-sim right-arm model (MjSpec builders) and MuJoCo lookups."""

from __future__ import annotations

import contextlib
import os
import warnings
from importlib.metadata import version

import mujoco

SPEC_NAME = "myoarm_r"

# myo-sim attaches its fragments with an empty prefix; MuJoCo warns about it (a C-level
# warning at attach time, a Python warning at compile time).  It is harmless here.
_KNOWN_WARNINGS = ("Attaching a spec with an empty prefix",)


@contextlib.contextmanager
def quiet_mujoco():
    """Swallow MuJoCo's known harmless warnings; re-emit any other as a Python warning.

    Installing a user warning handler also keeps MuJoCo from writing MUJOCO_LOG.TXT
    into the working directory."""
    caught: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(caught.append)
    try:
        with warnings.catch_warnings():
            for text in _KNOWN_WARNINGS:
                warnings.filterwarnings("ignore", message=text)
            yield
    finally:
        mujoco.set_mju_user_warning(previous)
    for msg in caught:
        if not msg.startswith(_KNOWN_WARNINGS):
            warnings.warn(f"MuJoCo: {msg}", stacklevel=3)


def arm_spec() -> mujoco.MjSpec:
    """The whole right arm of myo-sim (torso scaffold, shoulder, elbow, forearm, hand)."""
    from myo_sim.build import compose

    with quiet_mujoco():
        return compose.build_spec(SPEC_NAME)


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    with quiet_mujoco():
        return spec.compile()


def versions() -> dict:
    return {"package": "myo-sim", "version": version("myo-sim"), "mujoco": mujoco.__version__,
            "spec": SPEC_NAME}


def meshes_dir() -> str:
    import myo_sim

    return os.path.join(str(myo_sim.MODELS_DIR), "meshes")


def object_id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, what: str) -> int:
    """MuJoCo's id of a named object, or a KeyError that names what is missing."""
    oid = mujoco.mj_name2id(model, kind, name)
    if oid < 0:
        raise KeyError(f"no {what} {name!r} in the myo-sim model")
    return oid


def joint_id(model: mujoco.MjModel, name: str) -> int:
    return object_id(model, mujoco.mjtObj.mjOBJ_JOINT, name, "joint")


def body_id(model: mujoco.MjModel, name: str) -> int:
    return object_id(model, mujoco.mjtObj.mjOBJ_BODY, name, "body")


def body_name(model: mujoco.MjModel, bid: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, bid)


def joint_name(model: mujoco.MjModel, jid: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, jid)


def qadr(model: mujoco.MjModel, name: str) -> int:
    return int(model.jnt_qposadr[joint_id(model, name)])
