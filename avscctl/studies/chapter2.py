"""Thesis chapter 2: decoupled adaptive backstepping (figs. 2.2-2.9)."""

from .outputs import study_doc
from .runs import scenario_chapter

__all__ = ["SCENARIOS", "run"]

#: Scenarios of the chapter, in thesis order.
SCENARIOS = ["third-order-decoupled", "cstr-decoupled"]


def run(out, *, horizon=None, progress=None, earlier=None):
    return scenario_chapter(
        2, "Chapter 2: decoupled backstepping",
        "Adaptive variable structure control by decoupled backstepping of "
        "the third-order pure-feedback plant and the CSTR.", SCENARIOS, out,
        horizon, progress)


run.__doc__ = study_doc(
    "Run the chapter's studies; write its figures and metrics to `out`.",
    "Figures 2.2-2.9 and ``chapter2_metrics.csv``")
