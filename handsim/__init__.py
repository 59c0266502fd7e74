"""handsim: real-time musculoskeletal simulation of the human hand.

The implicit hand model of Blana et al. (2017) compiled from C, stepped by a linearised
backward-Euler (Rosenbrock) method with exact Jacobians, and analysed from Python.
"""
from .model import CoreError, Model, ModelFileError, load_model

__all__ = ["CoreError", "Model", "ModelFileError", "load_model"]
