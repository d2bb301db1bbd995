"""avscctl: adaptive neural-network control of uncertain nonlinear systems.

Adaptive variable structure control (AVSC) with RBF networks for
pure-feedback systems -- decoupled backstepping, coupled backstepping and
dynamic surface control -- built from python-control blocks.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

# Each public name and the module that defines it. They are imported on
# first use (PEP 562), so ``import avscctl`` and the command's ``--help``
# do not wait for python-control, scipy and matplotlib.
_NAMES = {
    "linearize": "analysis", "natural_frequencies": "analysis",
    "operating_point": "analysis", "step_about": "analysis",
    "grid_coverage": "coverage", "suggest_networks": "coverage",
    "ClosedLoop": "loop", "closed_loop": "loop", "initial_state": "loop",
    "plot": "plotting",
    "RBFNetwork": "rbf",
    "DesignCheckError": "rules", "SuggestedDesign": "rules",
    "suggest": "rules", "suggest_design": "rules",
    "scenario": "scenarios", "scenario_names": "scenarios",
    "SimulationError": "simulation", "drop_in": "simulation",
    "simulate": "simulation",
    "derivative": "simulation.evaluation", "outputs": "simulation.evaluation",
}
_SUBMODULES = ("analysis", "plants", "rbf", "reference", "smooth")

__all__ = ["RBFNetwork", "operating_point", "linearize", "step_about",
           "natural_frequencies", "analysis", "plants", "rbf", "reference",
           "smooth", "simulate", "SimulationError", "drop_in", "closed_loop",
           "ClosedLoop",
           "initial_state", "scenario", "scenario_names", "grid_coverage",
           "suggest_networks", "suggest_design", "suggest", "SuggestedDesign",
           "DesignCheckError", "plot", "derivative", "outputs",
           "__version__"]

if TYPE_CHECKING:                       # what the names are, for mypy
    from . import analysis, plants, rbf, reference, smooth
    from .analysis import (linearize, natural_frequencies, operating_point,
                           step_about)
    from .coverage import grid_coverage, suggest_networks
    from .loop import ClosedLoop, closed_loop, initial_state
    from .plotting import plot
    from .rbf import RBFNetwork
    from .rules import (DesignCheckError, SuggestedDesign, suggest,
                        suggest_design)
    from .scenarios import scenario, scenario_names
    from .simulation import SimulationError, drop_in, simulate
    from .simulation.evaluation import derivative, outputs


def __getattr__(name):
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    if name in _NAMES:
        module = importlib.import_module(f".{_NAMES[name]}", __name__)
        value = getattr(module, name)
        globals()[name] = value         # once: later reads are plain
        return value
    raise AttributeError(f"module 'avscctl' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
