"""Thesis chapter 4: dynamic surface control (figs. 4.1-4.16), the three
designs side by side on both plants, and the DSC loop linearised at the
open-loop saddle of the CSTR."""

import dataclasses

import numpy as np
import pandas as pd

from .. import analysis
from ..scenarios import scenario
from ..scenarios.linearization import linearize_scenario
from .outputs import study_doc
from .runs import run_scenarios, scenario_chapter
from .tables import METRIC_COLUMNS, metrics_table, save_table

__all__ = ["SCENARIOS", "COMPARISON", "SADDLE_X1", "saddle_linearisation",
           "run"]

#: Scenarios of the chapter, in thesis order.
SCENARIOS = ["third-order-dsc", "cstr-dsc", "cstr-dsc-integral"]
#: The design comparison: every design on both plants.
COMPARISON = [f"{plant}-{kind}" for plant in ("third-order", "cstr")
              for kind in ("decoupled", "coupled", "dsc")]
#: Conversion at the open-loop saddle of the CSTR (u = 0).
SADDLE_X1 = 0.4472


def saddle_linearisation(taus=(0.02, 0.005)):
    """The DSC loop holding the CSTR at the open-loop saddle.

    For each filter time constant, settle the loop at the setpoint
    `SADDLE_X1`, linearise it there and, if it is stable, step the setpoint.

    Parameters
    ----------
    taus : iterable of float
        DSC filter time constants (default: the design's 0.02 and a faster
        0.005).

    Returns
    -------
    pandas.DataFrame
        One row per `tau`: the settled ``x1``, ``max_real_eig``,
        ``unstable_pair_rad_s`` and, when stable, the step metrics.
    """
    rows = []
    base = scenario("cstr-dsc")
    # linearize_scenario holds the reference at its offset: the saddle
    base = base.replace(reference_params={**base.reference_params,
                                          "offset": SADDLE_X1})
    for tau in taus:
        lin = linearize_scenario(base.replace(design=dataclasses.replace(
            base.design, tau=(tau,))), settle_time=300.0)
        loop, op = lin.system, (lin.states, lin.inputs)
        eigs = np.linalg.eigvals(lin.linear.A)
        row = {"tau": tau, "x1": lin.point()["plant_x[0]"],
               "max_real_eig": eigs.real.max(),
               "unstable_pair_rad_s": np.abs(eigs[eigs.real > 0].imag).max()
               if np.any(eigs.real > 0) else 0.0}
        if row["max_real_eig"] < 0:
            step = analysis.step_about(loop, op, du=0.005, T=20.0, input="r",
                                       output="y")
            row.update({k: step.metrics[k] for k in
                        ("RiseTime", "SettlingTime", "Overshoot", "gain")})
        rows.append(row)
    return pd.DataFrame(rows)


def run(out, *, horizon=None, progress=None, earlier=None):
    sec = scenario_chapter(
        4, "Chapter 4: dynamic surface control",
        "Dynamic surface control of both plants (on the CSTR also with "
        "integral action); the three designs side by side; the DSC loop "
        "linearised at the open-loop saddle of the CSTR.", SCENARIOS, out,
        horizon, progress)
    # the three designs side by side: same error, different effort and cost
    sec.results.update({k: v for k, v in (earlier or {}).items()
                        if k in COMPARISON and k not in sec.results})
    run_scenarios(sec, [n for n in COMPARISON if n not in sec.results],
                  horizon)
    rows = [sec.results[n] for n in COMPARISON if n in sec.results]
    table = metrics_table(rows)
    table.insert(1, "plant", [r.scenario.plant for r in rows])
    save_table(sec, table, "design_comparison.csv",
               "Design comparison: every design on both plants",
               METRIC_COLUMNS)
    sec.log("  linearising the DSC loop at the CSTR saddle ...")
    saddle = sec.attempt("DSC loop at the CSTR saddle", saddle_linearisation)
    if saddle is not None:
        save_table(sec, saddle, "cstr_dsc_saddle_linearisation.csv",
                   f"DSC loop at the open-loop saddle (setpoint {SADDLE_X1})")
    return sec


run.__doc__ = study_doc(
    "Run the chapter's studies; write its figures and tables to `out`.",
    "Figures 4.1-4.16, ``chapter4_metrics.csv``, ``design_comparison.csv`` "
    "and ``cstr_dsc_saddle_linearisation.csv``",
    earlier="`ScenarioResult` by name from earlier studies (chapters 2 and "
    "3); the design comparison reuses them and runs the others.")
