"""Running a sweep: serially, on a local process pool or on a Dask cluster.

Every run is plain data -- scenario name, overrides, metrics -- built into a
closed loop inside the worker (python-control's interconnected systems do
not pickle), so the same `run_task` runs in this process, in a process pool
or on any ``dask.distributed`` worker, and gives the same row.
"""

from __future__ import annotations

import json
import numbers
import warnings
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import config
from .._atomic import write_atomically
from .._checks import one_line
from ..coverage import GridCoverageWarning
from ..executors import ExecutionError, TaskRunner, progress_bar
from ..simulation import SimulationError
from .spec import SweepSpec, parameter_values
from .table import ResultsTable

if TYPE_CHECKING:
    import pathlib

    import distributed
    import pandas as pd

__all__ = ["run_sweep", "run_task", "tasks", "SweepInterrupted", "SweepError"]


class SweepError(ExecutionError):
    """The machinery of a sweep failed (a worker process or the cluster);
    the finished runs are in the table and a rerun retries the others."""


class SweepInterrupted(KeyboardInterrupt):
    """The sweep was interrupted; the finished runs are in the table.

    Attributes
    ----------
    table : pathlib.Path
    finished, total : int
    """

    def __init__(self, table: pathlib.Path, finished: int,
                 total: int) -> None:
        super().__init__(f"sweep interrupted: {finished} of {total} runs are "
                         f"in {table}; run it again to finish the rest")
        self.table, self.finished, self.total = table, finished, total


def tasks(spec: SweepSpec) -> list[dict[str, Any]]:
    """The runs of a sweep as plain, picklable data.

    Parameters
    ----------
    spec : SweepSpec

    Returns
    -------
    list of dict
        ``{"run", "scenario", "base", "overrides", "metrics"}`` per run.
    """
    return [dict(run=i, scenario=spec.scenario, base=dict(spec.base),
                 overrides=v, metrics=list(spec.metrics))
            for i, v in enumerate(spec.variants())]


def run_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one task of `tasks` and return its table row.

    Never raises for a failing run: the row's ``status`` is ``"diverged"``
    (`SimulationError`) or ``"failed"`` (any other error), and ``error``
    holds the message.

    Parameters
    ----------
    task : dict

    Returns
    -------
    dict
        ``run``, the overrides (vectors as ``key[i]``), the metrics,
        ``status``, ``error``.
    """
    row = {"run": task["run"], **parameter_values(task["overrides"])}
    try:
        metrics = run_metrics(task_scenario(task))
    except Exception as err:                 # recorded, the sweep goes on
        return {**row, **failure(err)}
    row.update({m: metrics.get(m, np.nan) for m in task["metrics"]})
    return {**row, "status": "ok", "error": ""}


def task_scenario(task):
    """The scenario of a plain-data task (a sweep run, a tuning trial).

    Parameters
    ----------
    task : dict
        ``scenario`` (a name or a definition), ``base`` and ``overrides``.

    Returns
    -------
    Scenario
    """
    return config.apply_overrides(config.scenario_from(task["scenario"]),
                                  {**task["base"], **task["overrides"]})


def run_metrics(sc):
    """The metrics of a run in a worker.

    Parameters
    ----------
    sc : Scenario

    Returns
    -------
    dict
    """
    with warnings.catch_warnings():
        # coverage is a metric here (grid_coverage), not a warning repeated
        # by every worker
        warnings.simplefilter("ignore", GridCoverageWarning)
        return sc.run().metrics


def failure(err):
    """``status`` and ``error`` of a run that raised `err`.

    Parameters
    ----------
    err : Exception

    Returns
    -------
    dict
        ``"diverged"`` for a `SimulationError`, else ``"failed"``, with the
        message on one line.
    """
    if isinstance(err, SimulationError):
        return {"status": "diverged", "error": one_line(err)}
    return {"status": "failed",
            "error": one_line(f"{type(err).__name__}: {err}")}


def run_sweep(spec: SweepSpec, table: str | pathlib.Path, *,
              workers: int | None = None,
              client: distributed.Client | None = None,
              scheduler: str | None = None,
              progress: bool = True) -> pd.DataFrame:
    """Run every run of a sweep not yet in its table.

    Parameters
    ----------
    spec : SweepSpec
    table : str or pathlib.Path
        CSV results table; rows already there (same sweep) are kept and
        their runs skipped, so an interrupted sweep resumes. A damaged row
        is dropped with a `TableDamageWarning` and its run made again
        (`avscctl.sweep.table`).
    workers : int, optional
        Local worker processes; default ``os.cpu_count()``. 1 runs in this
        process.
    client : distributed.Client, optional
        Run on this Dask cluster instead of local processes.
    scheduler : str, optional
        Address of a Dask scheduler (``"tcp://host:8786"``) to connect to.
    progress : bool
        Show a progress bar (tqdm) on a terminal.

    Returns
    -------
    pandas.DataFrame
        One row per run, sorted by run: parameters, metrics, ``status``,
        ``error``.

    Raises
    ------
    ConfigError
        If the table is not one of this sweep (another sweep's, other
        settings, no table at all).
    SweepInterrupted
        On Ctrl-C; the finished runs stay in the table.
    SweepError
        If a worker process or the Dask cluster fails; likewise.
    ValueError
        For bad `workers`, or both `client` and `scheduler`.
    TypeError
        If `spec` is not a `SweepSpec`.
    """
    if not isinstance(spec, SweepSpec):
        raise TypeError(f"spec must be a SweepSpec (see load_sweep), got "
                        f"{spec!r}")
    TaskRunner(workers, client, scheduler)         # checks the arguments
    todo = tasks(spec)                   # (the variants are drawn once)
    columns = (["run"] + list(parameter_values(todo[0]["overrides"]))
               + list(spec.metrics) + ["status", "error"])
    results = ResultsTable(table, columns,
                           numbers=list(spec.metrics) + _number_columns(todo))
    _check_same_settings(results, spec)
    _check_same_sweep(results, todo)
    done = results.done()
    todo = [t for t in todo if t["run"] not in done]
    bar = progress_bar(len(todo), spec.name, progress)
    finished = 0
    try:
        with TaskRunner(workers, client, scheduler) as runner:
            for row in runner.map(run_task, todo):
                results.append(row)
                finished += 1
                bar.update(1)
    except KeyboardInterrupt:
        raise SweepInterrupted(results.path, len(done) + finished,
                               len(done) + len(todo)) from None
    except ExecutionError as err:
        raise SweepError(f"{err}; the finished runs are in the table: run "
                         f"again to finish the rest") from None
    finally:
        bar.close()
    return results.finish()


def _number_columns(todo):
    # parameter columns that hold a number in every run (a bool is written
    # True/False, a string as it is)
    values = [parameter_values(t["overrides"]) for t in todo]
    return [k for k in values[0] if all(
        isinstance(v[k], numbers.Real) and not isinstance(v[k], bool)
        for v in values)]


def _check_same_settings(results, spec):
    # The settings every run shares are kept beside the table: resuming
    # with another horizon or metric list would mix two experiments.
    settings = {"scenario": spec.scenario, "base": spec.base,
                "metrics": list(spec.metrics)}
    path = results.path.with_name(results.path.name + ".settings.json")
    text = json.dumps(settings, sort_keys=True, indent=1, default=str)
    if results.done():
        if not path.exists():
            raise config.ConfigError(
                f"{results.path} has runs but not its settings file {path}, "
                f"so it cannot be resumed safely: use another --out or "
                f"remove the table")
        try:
            same = json.loads(path.read_text()) == json.loads(text)
        except ValueError:                   # damaged: cannot tell
            same = False
        if not same:
            raise config.ConfigError(
                f"{results.path} was made with other settings ({path}): use "
                f"another --out or remove the table")
    write_atomically(path, text)


def _check_same_sweep(results, todo):
    # Rows on file must carry this sweep's parameters for their run number.
    frame = results.read()
    if frame.empty:
        return
    twice = frame["run"][frame["run"].duplicated()].tolist()
    if twice:
        raise config.ConfigError(
            f"{results.path}: run(s) {twice} appear more than once (two "
            f"sweeps writing one table?): use another --out or remove it")
    expected = {t["run"]: parameter_values(t["overrides"]) for t in todo}
    for _, row in frame.iterrows():
        want = expected.get(int(row["run"]))
        same = want is not None and all(
            np.isclose(float(row[k]), float(v), rtol=1e-12, atol=0)
            if isinstance(v, (int, float)) else str(row[k]) == str(v)
            for k, v in want.items())
        if not same:
            what = ("is not a run of this sweep" if want is None else
                    "was made with other parameters than this sweep's")
            raise config.ConfigError(
                f"{results.path}: run {int(row['run'])} {what}: use another "
                f"--out or remove the table")
