"""Noise study: the tracking error against the measurement noise level.

Every design on the CSTR and the third-order plant, the full-state ones and
those that read y alone through an observer (``*-output``), is run under the
robustness study's band-limited measurement noise (`measurement_noise`, 50
rad/s, seed 0) at 0, 0.1, 0.25, 0.5 and 1 % of each measured signal's
range (`noise_std`). The error is the plant's true output against the
reference (`Scenario.true_error`), its max after the transient: the noise
floor of each design. A full-state design measures every state, and each
state carries its noise; an output-feedback one measures y alone.
"""

import warnings

import numpy as np
import pandas as pd

from ..executors import TaskRunner
from ..plants.perturbations import Perturbation
from ..scenarios import scenario, scenario_names
from ..simulation import SimulationError
from .figures import new_figure, save_figure
from .outputs import Figure, Section, quiet, study_doc
from .runs import shorten
from .tables import save_table

__all__ = ["run", "LEVELS", "DESIGNS", "SIGNAL_RANGES", "TOLERANCE",
           "noise_std", "with_noise", "noise_error", "noise_table"]

#: Noise levels in % of each measured signal's range.
LEVELS = (0.0, 0.1, 0.25, 0.5, 1.0)

#: The designs studied: full-state, then from y alone (those that exist).
DESIGNS = ("cstr-decoupled", "cstr-coupled", "cstr-dsc",
           "cstr-decoupled-output", "cstr-coupled-output", "cstr-dsc-output",
           "cstr-dsc-integral-output", "third-order-decoupled",
           "third-order-coupled", "third-order-dsc",
           "third-order-decoupled-output", "third-order-coupled-output",
           "third-order-dsc-output")

#: A typical range of each plant output (y first, then the states), the
#: base of the noise's standard deviation: the CSTR's conversion y = x_1 and
#: temperature x_2; the third-order plant's y and states; a shaft's speeds
#: (10 rad/s) and, at x[0], x[2], .., its angles (0.2 rad: 1 mrad at 0.5 %,
#: an encoder's resolution).
SIGNAL_RANGES = {"cstr": (0.5, 0.5, 3.0), "third_order": (1.0,) * 4,
                 "shafting": (10.0, 0.2)}

#: The tracking tolerance after the transient (methods.md 7).
TOLERANCE = 0.01


def noise_std(plant, n_outputs, percent=0.5):
    """The noise's standard deviation on each output of a bundled plant.

    Parameters
    ----------
    plant : {"cstr", "third_order", "shafting"}
        The plant's name (`Scenario.plant`).
    n_outputs : int
        Its number of outputs.
    percent : float
        Noise level in % of each signal's range (`SIGNAL_RANGES`).

    Returns
    -------
    ndarray, shape (n_outputs,)
    """
    if plant not in SIGNAL_RANGES:
        raise ValueError(f"plant must be one of {sorted(SIGNAL_RANGES)}, "
                         f"got {plant!r}")
    ranges = np.asarray(SIGNAL_RANGES[plant], dtype=float)
    if plant == "shafting":
        # y (a speed), then angle and speed of each mass in turn
        ranges = np.resize(ranges, n_outputs)
    if n_outputs > ranges.size:
        raise ValueError(f"n_outputs must be at most {ranges.size} for "
                         f"{plant!r} (its outputs' ranges), got {n_outputs}")
    return percent / 100.0 * ranges[:n_outputs]


def with_noise(sc, percent):
    """A scenario under measurement noise of `percent` % of each output's
    range (`noise_std`; band-limited to 50 rad/s, seed 0), in place of its
    perturbations; itself at 0.

    Parameters
    ----------
    sc : Scenario
        Of a bundled plant.
    percent : float

    Returns
    -------
    Scenario
    """
    if percent == 0:
        return sc
    std = noise_std(sc.plant, sc.system.plant.noutputs, percent)
    return sc.replace(perturbations=(
        Perturbation("measurement_noise", {"std": std.tolist()}),))


def noise_error(task):
    """One run of the study, in a worker: ``(name, percent, horizon)`` ->
    ``(name, percent, max |e|, max |u|)``, NaN where the loop diverges.

    Parameters
    ----------
    task : tuple
        Plain data, so it goes to pool and Dask workers.

    Returns
    -------
    tuple
    """
    name, percent, horizon = task
    sc = with_noise(shorten(scenario(name), horizon), percent)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            metrics = sc.run().metrics
    except SimulationError:                 # (diverged: any other error is
        return name, percent, np.nan, np.nan      # the study's and raises)
    # (the scenario's max_abs_error is its true output's, `true_error`)
    return name, percent, metrics["max_abs_error"], metrics["max_abs_u"]


def noise_table(names=None, levels=LEVELS, horizon=None, log=quiet,
                workers=None):
    """Max ``|e|`` after the transient against the noise level, per design.

    Parameters
    ----------
    names : sequence of str, optional
        Scenario names; default those of `DESIGNS` that exist.
    levels : sequence of float
        Noise levels in % (`noise_std`).
    horizon : float, optional
        Simulated time of each run; default the scenario's own.
    log : callable
        Progress callback.
    workers : int, optional
        Processes running the runs (`avscctl.executors.TaskRunner`).

    Returns
    -------
    pandas.DataFrame
        One row per design: ``scenario``, ``plant``, ``measured`` (``"y"``
        or ``"state"``), one column of max ``|e|`` per level (``"0.5%"``),
        ``max_abs_u`` at the largest level, and ``max_level_within_tol``:
        the largest level at and below which every error is within
        `TOLERANCE` (NaN if none).
    """
    if names is None:
        names = [n for n in DESIGNS if n in set(scenario_names())]
    tasks = [(name, float(p), horizon) for name in names for p in levels]
    log(f"  {len(tasks)} runs: {len(names)} designs at {len(levels)} "
        f"noise levels ...")
    errors, peaks = {}, {}
    with TaskRunner(workers) as runner:
        for name, p, err, peak in runner.map(noise_error, tasks):
            errors[name, p], peaks[name, p] = err, peak
    rows = []
    for name in names:
        sc = scenario(name)
        row = {"scenario": name, "plant": sc.plant,
               "measured": "state" if sc.observer is None else "y"}
        within = np.nan
        for p in sorted(levels):
            err = errors[name, float(p)]
            if not (np.isfinite(err) and err <= TOLERANCE):
                break
            within = p
        for p in levels:
            row[f"{p:g}%"] = errors[name, float(p)]
        row["max_abs_u"] = peaks[name, float(levels[-1])]
        row["max_level_within_tol"] = within
        rows.append(row)
    return pd.DataFrame(rows)


def _figure(table, levels, path):
    plants = list(dict.fromkeys(table["plant"]))
    fig = new_figure(figsize=(4.2 * len(plants), 4.0))
    axes = np.atleast_1d(fig.subplots(1, len(plants), sharey=True))
    for ax, plant in zip(axes, plants):
        for _, row in table[table["plant"] == plant].iterrows():
            errs = [row[f"{p:g}%"] for p in levels]
            ax.semilogy(levels, errs, "o-" if row["measured"] == "state"
                        else "s--", ms=4, label=row["scenario"])
        ax.axhline(TOLERANCE, color="k", ls=":", lw=0.8,
                   label=f"tolerance {TOLERANCE:g}")
        ax.set_title(plant)
        ax.set_xlabel("noise std [% of the signal's range]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("max |e| after the transient (true output)")
    save_figure(fig, path)


def run(out, *, horizon=None, progress=None, earlier=None):
    sec = Section("noise", "Measurement noise: the error floor of each "
                  "design", out, progress or quiet,
                  "Every design of the CSTR and the third-order plant under "
                  "band-limited measurement noise (50 rad/s, seed 0) of 0 to "
                  "1 % of each measured signal's range: the max error of the "
                  "true output after the transient. Full-state designs "
                  "measure every state (solid), the output-feedback ones y "
                  "alone through a high-gain observer (dashed); a missing "
                  "point diverged.")
    table = sec.attempt("noise study", noise_table, None, LEVELS, horizon,
                        sec.log)
    if table is not None:
        save_table(sec, table, "noise_floor.csv",
                   "Max |e| of the true output after the transient against "
                   "the noise level (max_level_within_tol: the largest "
                   f"level up to which every error is within {TOLERANCE:g})")
        path = out / "noise_floor.png"
        ok = sec.attempt("noise figure", _figure, table, LEVELS, path)
        sec.add(Figure(path if ok is None and path.exists() else None,
                       "Tracking error against the measurement noise level, "
                       "full-state designs and from y alone"))
    return sec


run.__doc__ = study_doc(
    "Run the noise study; write its table and figure to `out`.",
    "``noise_floor.csv`` and ``noise_floor.png``")
