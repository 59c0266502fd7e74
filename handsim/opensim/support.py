"""The optional OpenSim dependency: one place that imports it and says how to get it."""
from __future__ import annotations

INSTALL_HINT = "install it with: pip install 'handsim[opensim]' (the opensim package, 4.5 or newer)"


class OpenSimMissing(ImportError):
    """The `opensim` Python package is not installed (or does not import)."""


def require_opensim():
    """The imported `opensim` module, or OpenSimMissing with an installation hint."""
    try:
        import opensim
    except ImportError as exc:
        raise OpenSimMissing(f"the OpenSim Python bindings are not available ({exc}); {INSTALL_HINT}") from None
    for name in ("FunctionBasedPath", "MultivariatePolynomialFunction", "DeGrooteFregly2016Muscle",
                 "Millard2012EquilibriumMuscle"):
        if not hasattr(opensim, name):
            raise OpenSimMissing(f"the installed opensim package lacks {name} (it needs OpenSim 4.5 or newer); "
                                 f"{INSTALL_HINT}")
    global _quietened
    if not _quietened:
        # OpenSim logs to opensim.log in the working directory by default: not ours to litter
        opensim.Logger.removeFileSink()
        _quietened = True
    return opensim


_quietened = False
