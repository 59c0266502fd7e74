"""handsim: real-time musculoskeletal simulation of the human hand.

The implicit hand model of Blana et al. (2017) compiled from C, stepped by a linearised
backward-Euler (Rosenbrock) method with exact Jacobians, and analysed from Python.
"""
from .model import CoreError, Model, ModelFileError, load_model
from .simulate import rms_angle_error_deg, simulate
from .sweep import DenseReference, step_size_sweep, step_sizes
from .equilibrium import Equilibrium, all_equilibria, cached_equilibria, equilibrium, posture_target
from .linearize import Stability, linearize, stability

__all__ = ["CoreError", "Model", "ModelFileError", "load_model"]
__all__ += ["simulate", "rms_angle_error_deg", "step_size_sweep", "step_sizes", "DenseReference",
            "equilibrium", "all_equilibria", "cached_equilibria", "posture_target", "Equilibrium",
            "linearize", "stability", "Stability"]
