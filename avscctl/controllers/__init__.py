"""AVSC designs for pure-feedback systems: data that builds blocks."""

from .blocks import filter_block, filter_name, step_block, step_name
from .design import KINDS, AVSCDesign, Step
from .factories import coupled, decoupled, default_nn_inputs, dsc

__all__ = ["AVSCDesign", "Step", "KINDS", "decoupled", "coupled", "dsc",
           "default_nn_inputs", "step_block", "filter_block", "step_name",
           "filter_name"]
