"""Gain tuning: Pareto fronts of the metrics of a scenario's runs.

``load_tune(path)`` reads a tuning file (`avscctl.tune.spec`);
``run_tune(spec, out)`` runs the study with Optuna (NSGA-II or TPE),
storing it so that a killed study resumes (`avscctl.tune.run`), and writes
the trials, the Pareto front, its figure and one experiment file per front
point (`avscctl.tune.front`).
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .front import (pareto_mask, plot_front, summary_table, trials_table,
                    write_experiment)
from .run import (TuneError, TuneInterrupted, run_study, run_trial,
                  sampler_for, study_lock)
from .spec import SAMPLERS, Limit, Setting, TuneSpec, load_tune

if TYPE_CHECKING:
    import distributed
    import optuna
    import pandas as pd

__all__ = ["run_tune", "TuneResult", "TuneSpec", "Setting", "Limit",
           "load_tune", "run_study", "run_trial", "pareto_mask",
           "TuneInterrupted", "TuneError", "SAMPLERS", "sampler_for",
           "study_lock"]


@dataclass(frozen=True)
class TuneResult:
    """The outcome of `run_tune`.

    Attributes
    ----------
    study : optuna.Study
    trials : pandas.DataFrame
        Every trial (`avscctl.tune.front.trials_table`).
    front : pandas.DataFrame
        The feasible Pareto-optimal trials, sorted by the first objective.
    summary : pandas.DataFrame
        The hand-tuned default beside the front's best per objective.
    files : dict
        Paths written: ``trials``, ``front``, ``summary``, ``figure``,
        ``experiments`` (a list).
    """

    study: optuna.Study
    trials: pd.DataFrame
    front: pd.DataFrame
    summary: pd.DataFrame
    files: dict


def run_tune(spec: TuneSpec, out: str | pathlib.Path, *,
             storage: str | None = None, workers: int | None = None,
             client: distributed.Client | None = None,
             scheduler: str | None = None,
             progress: bool = True) -> TuneResult:
    """Run (or resume) a tuning study and write what it found.

    Parameters
    ----------
    spec : TuneSpec
    out : str or pathlib.Path
        Output directory: ``<name>_trials.csv``, ``<name>_front.csv``,
        ``<name>_summary.csv``, ``<name>.png`` and ``front/<name>_trial<N>
        .toml``; the study's SQLite database too unless `storage` is given.
    storage : str, optional
        Optuna storage URL; default ``sqlite:///<out>/<name>.db``.
    workers : int, optional
        Local worker processes (default all cores; 1 runs here).
    client : distributed.Client, optional
    scheduler : str, optional
        Run trials on a Dask cluster (`avscctl.executors.TaskRunner`).
    progress : bool
        A progress bar on a terminal.

    Returns
    -------
    TuneResult

    Raises
    ------
    ConfigError
        A bad spec, a storage holding a study of this name with other
        settings, or a study another process is writing (`study_lock`,
        held here for the study and its files).
    TuneInterrupted, TuneError
        Ctrl-C or a failure of the workers; a rerun resumes.
    """
    if not isinstance(spec, TuneSpec):
        raise TypeError(f"spec must be a TuneSpec (see load_tune), got "
                        f"{spec!r}")
    spec.check()                            # before anything is written
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if storage is None:
        storage = f"sqlite:///{(out / f'{spec.name}.db').resolve()}"
    # one writer for the study and for the files it gives (study_lock)
    with study_lock(storage, spec.name):
        study = run_study(spec, storage, workers=workers, client=client,
                          scheduler=scheduler, progress=progress)
        return _write_results(study, spec, out)


def _write_results(study, spec, out):
    # every file whole or not at all (avscctl._atomic): a full disk or a
    # kill leaves the last complete one
    from .._atomic import csv_atomically
    frame = trials_table(study, spec)
    front = frame[frame["on_front"]].sort_values(
        list(spec.objectives), kind="stable").reset_index(drop=True)
    default = study.user_attrs.get("avscctl_default", {})
    summary = summary_table(frame, spec, default)
    files: dict[str, Any] = {k: out / f"{spec.name}_{k}.csv"
             for k in ("trials", "front", "summary")}
    csv_atomically(frame, files["trials"], index=False)
    csv_atomically(front, files["front"], index=False)
    csv_atomically(summary, files["summary"], index=False)
    files["figure"] = out / f"{spec.name}.png"
    plot_front(frame, spec, default, files["figure"])
    folder = out / "front"
    folder.mkdir(exist_ok=True)
    for old in folder.glob(f"{spec.name}_trial*.toml"):
        old.unlink()                       # the front of an earlier stop
    nominal = spec.nominal()
    files["experiments"] = []
    for _, row in front.iterrows():
        path = folder / f"{spec.name}_trial{int(row['trial'])}.toml"
        write_experiment(path, spec, row, nominal)
        files["experiments"].append(path)
    return TuneResult(study, frame, front, summary, files)
