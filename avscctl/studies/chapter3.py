"""Thesis chapter 3: coupled backstepping, large gains and integral action
(figs. 3.1-3.20)."""

from .outputs import study_doc
from .runs import scenario_chapter

__all__ = ["SCENARIOS", "TWINS", "run"]

#: Scenarios of the chapter, in thesis order.
SCENARIOS = ["third-order-coupled", "cstr-coupled", "cstr-coupled-large-gains",
             "cstr-coupled-integral"]

#: The large-gain figures compare the error with the normal-gain twin.
TWINS = {"cstr-coupled-large-gains": "cstr-coupled"}


def run(out, *, horizon=None, progress=None, earlier=None):
    return scenario_chapter(
        3, "Chapter 3: coupled backstepping",
        "Coupled backstepping of both plants; on the CSTR also with large "
        "gains (compared with normal gains) and with integral action.",
        SCENARIOS, out, horizon, progress, twins=TWINS)


run.__doc__ = study_doc(
    "Run the chapter's studies; write its figures and metrics to `out`.",
    "Figures 3.1-3.20 and ``chapter3_metrics.csv``")
