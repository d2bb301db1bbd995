"""Thesis chapter 3: coupled backstepping, large gains and integral action
(figs. 3.1-3.20)."""

from .figures import draw_scenario
from .outputs import Section, quiet, study_doc
from .runs import run_scenarios
from .tables import METRIC_COLUMNS, metrics_table, save_table

__all__ = ["SCENARIOS", "TWINS", "run"]

#: Scenarios of the chapter, in thesis order.
SCENARIOS = ["third-order-coupled", "cstr-coupled", "cstr-coupled-large-gains",
             "cstr-coupled-integral"]

#: The large-gain figures compare the error with the normal-gain twin.
TWINS = {"cstr-coupled-large-gains": "cstr-coupled"}


def run(out, *, horizon=None, progress=None, earlier=None):
    sec = Section("chapter3", "Chapter 3: coupled backstepping", out,
                  progress or quiet,
                  intro="Coupled backstepping of both plants; on the CSTR "
                  "also with large gains (compared with normal gains) and "
                  "with integral action.")
    results = run_scenarios(sec, SCENARIOS, horizon)
    for name in SCENARIOS:
        draw_scenario(sec, name, twin=TWINS.get(name))
    save_table(sec, metrics_table(results.values()), "chapter3_metrics.csv",
               "Chapter 3 metrics", METRIC_COLUMNS)
    return sec


run.__doc__ = study_doc(
    "Run the chapter's studies; write its figures and metrics to `out`.",
    "Figures 3.1-3.20 and ``chapter3_metrics.csv``")
