"""Metric tables of the studies: one row per scenario, written as CSV."""

import pandas as pd

from .._atomic import csv_atomically
from .outputs import Table

__all__ = ["METRIC_COLUMNS", "metrics_table", "save_table"]

#: Metrics shown for the studies of chapters 2-4 (the CSV has them all).
METRIC_COLUMNS = ["max_abs_error", "rms_error", "max_abs_u", "control_energy",
                  "grid_coverage", "n_networks", "n_nodes", "n_nn_inputs",
                  "cpu_seconds"]


def metrics_table(results):
    """One row per scenario: its name, design, figure numbers and metrics.

    Parameters
    ----------
    results : iterable of ScenarioResult

    Returns
    -------
    pandas.DataFrame
    """
    rows = []
    for r in results:
        row = {"scenario": r.scenario.name, "design": r.scenario.design.kind,
               "figures": r.scenario.figures}
        row.update(r.metrics)
        rows.append(row)
    # no rows (every run failed) still gives a CSV with a header
    return pd.DataFrame(rows, columns=None if rows else
                        ["scenario", "design", "figures"])


def save_table(section, frame, name, title, columns=None):
    """Write `frame` to ``<section.out>/<name>``, log it and add it.

    Parameters
    ----------
    section : Section
        Gets the `Table`; its ``log`` gets the table as text.
    frame : pandas.DataFrame
    name : str
        CSV file name.
    title : str
        Heading of the table in the report and the log.
    columns : list of str, optional
        Columns shown in the log and the report, after those of
        ``scenario``, ``plant``, ``design`` and ``figures`` the frame has;
        the CSV has every column. Default: all.

    Returns
    -------
    Table
    """
    path = section.out / name
    csv_atomically(frame, path, index=False)      # never a table cut short
    shown = frame
    if columns is not None:
        lead = [c for c in ("scenario", "plant", "design", "figures")
                if c in frame.columns and c not in columns]
        shown = frame[lead + [c for c in columns if c in frame.columns]]
    with pd.option_context("display.width", 160, "display.precision", 4,
                           "display.max_colwidth", 60):
        text = shown.to_string(index=False)
    section.log(f"\n{title}\n{text}\n  wrote {path}")
    return section.add(Table(title, shown, path))
