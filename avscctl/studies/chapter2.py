"""Thesis chapter 2: decoupled adaptive backstepping (figs. 2.2-2.9)."""

from .figures import draw_scenario
from .outputs import Section, quiet, study_doc
from .runs import run_scenarios
from .tables import METRIC_COLUMNS, metrics_table, save_table

__all__ = ["SCENARIOS", "run"]

#: Scenarios of the chapter, in thesis order.
SCENARIOS = ["third-order-decoupled", "cstr-decoupled"]


def run(out, *, horizon=None, progress=None, earlier=None):
    sec = Section("chapter2", "Chapter 2: decoupled backstepping", out,
                  progress or quiet,
                  intro="Adaptive variable structure control by decoupled "
                  "backstepping of the third-order pure-feedback plant and "
                  "the CSTR.")
    results = run_scenarios(sec, SCENARIOS, horizon)
    for name in SCENARIOS:
        draw_scenario(sec, name)
    save_table(sec, metrics_table(results.values()), "chapter2_metrics.csv",
               "Chapter 2 metrics", METRIC_COLUMNS)
    return sec


run.__doc__ = study_doc(
    "Run the chapter's studies; write its figures and metrics to `out`.",
    "Figures 2.2-2.9 and ``chapter2_metrics.csv``")
