"""Running the named scenarios of a study, optionally with a shorter horizon."""

import warnings

from ..coverage import GridCoverageWarning
from ..scenarios import scenario
from .figures import draw_scenario
from .outputs import Section, quiet
from .tables import METRIC_COLUMNS, metrics_table, save_table

__all__ = ["shorten", "run_scenario", "run_scenarios", "scenario_chapter"]


def shorten(sc, horizon=None):
    """`sc` with another horizon, its transient capped at half of it.

    Parameters
    ----------
    sc : Scenario
    horizon : float, optional
        Simulated time in seconds; None keeps the scenario's own.

    Returns
    -------
    Scenario
    """
    if horizon is None:
        return sc
    return sc.with_horizon(horizon)


def run_scenario(sc, horizon=None, log=None):
    """Run a scenario (by name or as a `Scenario`).

    Parameters
    ----------
    sc : str or Scenario
        A name of `avscctl.scenario_names` or a scenario.
    horizon : float, optional
        Override the horizon (`shorten`), for quick runs.
    log : callable, optional
        Progress callback taking one string.

    Returns
    -------
    ScenarioResult

    Raises
    ------
    SimulationError
        If the run fails.
    """
    if isinstance(sc, str):
        sc = scenario(sc)
    sc = shorten(sc, horizon)
    if log is not None:
        log(f"  running {sc.name} ...")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GridCoverageWarning)
        result = sc.run()
    for w in caught:
        # the thesis grids leave some signals uncovered: say so in the log
        if issubclass(w.category, GridCoverageWarning) and log is not None:
            log(f"    {sc.name}: {str(w.message).split('; the bound')[0]}")
        else:
            warnings.warn_explicit(w.message, w.category, w.filename,
                                   w.lineno)
    return result


def run_scenarios(section, names, horizon=None):
    """Run each scenario of `names`, recording failures in `section`.

    Parameters
    ----------
    section : Section
        Gets each result in ``section.results`` and each failure in
        ``section.failures``.
    names : iterable of str
        Scenario names.
    horizon : float, optional
        Override every horizon (`shorten`).

    Returns
    -------
    dict
        `ScenarioResult` by name, of the runs that succeeded, in the order
        of `names`.
    """
    done = {}
    for name in names:
        result = section.attempt(f"run {name}", run_scenario, name, horizon,
                                 section.log)
        if result is not None:
            done[name] = section.results[name] = result
    return done


def scenario_chapter(number, title, intro, names, out, horizon=None,
                     progress=None, twins=None):
    """A chapter of scenario runs: each run, drawn, and the metrics table.

    Parameters
    ----------
    number : int
        Chapter number: section ``chapter<number>``, table
        ``chapter<number>_metrics.csv``.
    title, intro : str
        Section title and introduction.
    names : list of str
        Scenario names, in thesis order.
    out : pathlib.Path
    horizon : float, optional
        Override every horizon (`shorten`).
    progress : callable, optional
        Progress callback taking one string.
    twins : dict, optional
        Scenario whose error each scenario's figures compare with, by name
        (`draw_scenario`).

    Returns
    -------
    Section
        With the results, figures and table (failures recorded).
    """
    sec = Section(f"chapter{number}", title, out, progress or quiet,
                  intro=intro)
    results = run_scenarios(sec, names, horizon)
    for name in names:
        draw_scenario(sec, name, twin=(twins or {}).get(name))
    save_table(sec, metrics_table(results.values()),
               f"chapter{number}_metrics.csv", f"Chapter {number} metrics",
               METRIC_COLUMNS)
    return sec
