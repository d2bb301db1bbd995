"""Running a tuning study with Optuna: batches of trials, resumable.

The study lives in Optuna storage (SQLite by default). Trials are asked in
batches of ``spec.batch``, run as plain-data tasks by a `TaskRunner`
(serially, on a local pool or on Dask: `run_trial` builds the loop inside
the worker) and told in trial order. Each trial's sampler is seeded from
the study's seed and the trial number, so what a trial samples depends only
on the seed and on the trials told before its batch: the same seed gives
the same study serially, on a pool or on a cluster, and a study killed at
any point resumes to the same result. On resume, trials left running by the
killed process are run again with the parameters they were given (they
never finished), and a batch cut short while it was being asked is asked to
its end first.

One process works on a study at a time: `run_study` (and `run_tune`, for
the study and its files) holds an exclusive lock on ``NAME.lock`` beside an
SQLite storage ``NAME.db`` (`study_lock`) from before the storage is opened
to the end, so a second process on the same study is refused at once, with
one line naming the lock and the process that holds it, and touches
nothing: taking the first one's running trials for stale ones, it would
give other trials than the seed's. The lock is the operating system's
(``fcntl.lockf``): it goes with the process, however the process ends, so
a study killed with SIGKILL resumes at once (its ``NAME.lock`` stays,
free; one released is removed). Another database (a server's URL) has no
file beside it to lock: one process at a time is then the caller's to
keep (a second one is noticed only when it asks a trial the first one
asked, `_ask_batch`).

An SQLite storage is switched to WAL mode (faster commits), so the latest
commits live in ``NAME.db-wal`` beside ``NAME.db`` until a checkpoint copies
them over. `run_study` checkpoints at the end of every batch and after a
told trial, at most once a second: ``NAME.db`` alone, copied while the study
runs or after a kill, holds every trial of the finished batches and those
told up to a second before (the others are asked again on resume), unless
the kill cut a checkpoint short. Copy ``NAME.db-wal`` with it, or let the
study end, to have every trial. A file that is not an intact SQLite
database is refused with a one-line `ConfigError` before any trial runs,
and left as it is.
"""

from __future__ import annotations

import contextlib
import math
import os
import pathlib
import sqlite3
import threading
import time
import warnings
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import config
from ..executors import ExecutionError, TaskRunner, progress_bar
from ..sweep.run import failure, run_metrics, task_scenario
from .spec import TuneSpec, overrides_of

if TYPE_CHECKING:
    import distributed
    import optuna

__all__ = ["run_study", "run_trial", "TuneInterrupted", "TuneError",
           "sampler_for", "study_lock"]

# keys of the study's and trials' user attributes
_RECORD, _DEFAULT, _RESULT = "avscctl_spec", "avscctl_default", "avscctl"


class TuneError(ExecutionError):
    """The machinery of a study failed (a worker, the cluster); the told
    trials are in the storage and a rerun resumes."""


class TuneInterrupted(KeyboardInterrupt):
    """The study was interrupted; the told trials are in the storage.

    Attributes
    ----------
    storage : str
    finished, total : int
    """

    def __init__(self, storage: str, finished: int, total: int) -> None:
        super().__init__(f"tune interrupted: {finished} of {total} trials are "
                         f"in {storage}; run it again to resume")
        self.storage, self.finished, self.total = storage, finished, total


def run_trial(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one trial (plain data) and return its result.

    Never raises for a failing run: ``status`` is ``"diverged"``
    (`SimulationError`) or ``"failed"`` (any other error) with ``error``.

    Parameters
    ----------
    task : dict
        ``number``, ``scenario``, ``base``, ``overrides``, ``metrics`` (names,
        ``metric@perturbation`` too) and ``perturbations`` (name to
        `Perturbation`).

    Returns
    -------
    dict
        ``number``, ``metrics`` (name to value), ``status``, ``error``.
    """
    out = {"number": task["number"], "metrics": {}}
    try:
        sc = task_scenario(task)
        runs = {}
        for name in task["metrics"]:
            metric, _, under = name.partition("@")
            if under not in runs:
                variant = sc if not under else sc.replace(
                    perturbations=sc.perturbations
                    + (task["perturbations"][under],))
                runs[under] = run_metrics(variant)
            out["metrics"][name] = float(runs[under].get(metric, math.nan))
    except Exception as err:                 # recorded, the study goes on
        return {**out, **failure(err)}
    return {**out, "status": "ok", "error": ""}


def sampler_for(spec: TuneSpec,
                number: int) -> optuna.samplers.BaseSampler:
    """The Optuna sampler that asks (and is told) trial `number`.

    Seeded from ``(spec.seed, number)``: a trial's draw does not depend on
    the process that asks it.

    Parameters
    ----------
    spec : TuneSpec
    number : int

    Returns
    -------
    optuna.samplers.BaseSampler
    """
    import optuna
    seed = int(np.random.SeedSequence([spec.seed, number]).generate_state(1)[0])
    # constraints reach the samplers through Trial.set_constraint
    if spec.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=spec.population,
                                             seed=seed)
    return optuna.samplers.TPESampler(seed=seed)


def run_study(spec: TuneSpec, storage: str, *, workers: int | None = None,
              client: distributed.Client | None = None,
              scheduler: str | None = None,
              progress: bool = True) -> optuna.Study:
    """Run the trials of a study not yet told, and return the study.

    Parameters
    ----------
    spec : TuneSpec
    storage : str
        Optuna storage URL (``sqlite:///path.db``, any SQLAlchemy URL).
    workers, client, scheduler
        Where trials run (`avscctl.executors.TaskRunner`).
    progress : bool
        Show a progress bar on a terminal.

    Returns
    -------
    optuna.Study

    Raises
    ------
    ConfigError
        If the storage holds a study of this name with other settings, or
        cannot be used (a damaged, foreign or empty file, a bad URL), or
        another process holds the study's lock (`study_lock`).
    TuneInterrupted, TuneError
        On Ctrl-C, or a failure of the workers; the told trials stay.
    """
    import optuna
    if not isinstance(spec, TuneSpec):
        raise TypeError(f"spec must be a TuneSpec (see load_tune), got "
                        f"{spec!r}")
    runner = TaskRunner(workers, client, scheduler)      # checks arguments
    spec.check()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with study_lock(storage, spec.name):
        try:
            return _run_study(spec, storage, runner, progress)
        except Exception as err:
            failed = _io_error(err, storage)
            if failed is None:
                raise
            raise failed from None


# SQLite's words for a write the system refused, as the errno they mean
_SQLITE_IO = (("database or disk is full", "ENOSPC"),
              ("disk I/O error", "EIO"),
              ("readonly database", "EROFS"))


def _io_error(err, storage):
    """An `OSError` for an SQLite write the system refused (a full disk,
    a file-size limit, a read-only file), else None: the command line
    exits with its I/O status, not a traceback."""
    import errno
    reason = err
    while getattr(reason, "orig", None) or reason.__cause__ is not None:
        reason = getattr(reason, "orig", None) or reason.__cause__
    if not isinstance(reason, sqlite3.OperationalError):
        return None
    text = str(reason)
    try:
        import sqlalchemy
        where = _sqlite_path(sqlalchemy.engine.make_url(storage)) or storage
    except Exception:                  # a URL it cannot read: as given
        where = storage
    for words, name in _SQLITE_IO:
        if words in text:
            return OSError(getattr(errno, name),
                           f"{text} (the told trials are kept: free space "
                           f"or raise the limit, and run again to resume)",
                           where)
    return None


def _run_study(spec, storage, runner, progress):
    # run_study's work, the study's lock held
    import optuna
    rdb = _storage(storage)
    study = optuna.create_study(
        study_name=spec.name, storage=rdb, load_if_exists=True,
        directions=["minimize"] * len(spec.objectives))
    _check_same_study(study, spec, storage)
    checkpoint = _Checkpoint(rdb)
    checkpoint(force=True)
    nominal = spec.nominal()
    told = _told(study)
    bar = progress_bar(spec.trials, spec.name, progress, unit="trial")
    bar.update(len(told))
    try:
        with runner:
            if _DEFAULT not in study.user_attrs:
                # the hand-tuned design, for the front's comparison
                default = run_trial(_task(spec, -1, {}))
                study.set_user_attr(_DEFAULT, default)
                checkpoint(force=True)
            while len(told) < spec.trials:
                batch = _ask_batch(study, spec, told)
                _run_batch(study, spec, batch, nominal, runner, bar,
                           checkpoint)
                checkpoint(force=True)
                told = _told(study)
    except KeyboardInterrupt:
        raise TuneInterrupted(storage, len(_told(study)), spec.trials) \
            from None
    except ExecutionError as err:
        raise TuneError(f"{err}; the told trials are in {storage}: run again "
                        f"to resume") from None
    finally:
        bar.close()
    return study


# the study locks this process holds: path -> [fd, depth, thread]
_LOCKS: dict[str, list] = {}
_LOCKS_GUARD = threading.Lock()


@contextlib.contextmanager
def study_lock(storage: str, name: str):
    """Hold the lock of the study in `storage`: one writer per study.

    An exclusive ``fcntl.lockf`` lock on ``NAME.lock`` beside an SQLite
    file ``NAME.db`` (its suffix replaced), taken without waiting: the
    process that holds it writes its PID in it. The operating system
    releases it when the process ends, however it ends (a kill too: the
    file then stays, free), and spawned worker processes do not inherit
    it; released here, the file is removed. Taken again in the same
    thread (`run_tune` around `run_study`), it nests.

    Parameters
    ----------
    storage : str
        The Optuna storage URL.
    name : str
        The study's name, for the message.

    Returns
    -------
    context manager
        Entered, the lock file (pathlib.Path); None for a storage without
        a file beside it (not SQLite, in memory, or a folder that does not
        exist: opening the storage then says why).

    Raises
    ------
    ConfigError
        If another process (or another thread of this one) holds it: one
        line naming the lock file and the PID written in it.
    """
    import fcntl
    path = _lock_path(storage)
    if path is None:
        yield None
        return
    key = str(path)
    with _LOCKS_GUARD:
        held = _LOCKS.get(key)
        if held is not None and held[2] == threading.get_ident():
            held[1] += 1
        elif held is not None:
            raise _locked(path, name, f"thread {held[2]} of this process")
        else:
            fd = _take_lock(path, name, fcntl)
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            held = _LOCKS[key] = [fd, 1, threading.get_ident()]
    try:
        yield path
    finally:
        with _LOCKS_GUARD:
            held[1] -= 1
            if held[1] == 0:
                del _LOCKS[key]
                # removed while held, so no one else locks a file on its
                # way out (_take_lock checks it locked the file at path)
                with contextlib.suppress(OSError):
                    os.unlink(path)
                os.close(held[0])           # the lock goes with the fd


def _take_lock(path, name, fcntl):
    """The descriptor of `path`, locked; a file removed by the holder
    between our open and our lock is opened again."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
            os.close(fd)
            raise _locked(path, name, f"process {holder}" if holder
                          else "another process") from None
        try:
            if os.stat(path).st_ino == os.fstat(fd).st_ino:
                return fd
        except FileNotFoundError:
            pass
        os.close(fd)


def _lock_path(storage):
    """``NAME.lock`` beside an SQLite storage's file, or None."""
    import sqlalchemy
    import sqlalchemy.exc
    try:
        path = _sqlite_path(sqlalchemy.engine.make_url(storage))
    except (sqlalchemy.exc.ArgumentError, AttributeError, TypeError):
        return None                          # _storage says why
    if path is None:
        return None
    path = pathlib.Path(path)
    if not path.parent.is_dir():
        return None
    return path.with_suffix(".lock")


def _locked(path, name, holder):
    return config.ConfigError(
        f"{path}: study {name!r} is being written by {holder}, which holds "
        f"this lock (one writer per study): wait for it to end, or use "
        f"another --out or --storage")


def _storage(url):
    """Optuna's RDB storage of `url`, checked before the study is read.

    An SQLite file is put in WAL mode with ``synchronous = NORMAL`` (a third
    fewer milliseconds per trial; a commit still survives the kill of the
    process, not a power cut). Told trials are then in ``NAME.db-wal`` until
    a checkpoint copies them into ``NAME.db`` (`_Checkpoint`).

    Raises
    ------
    ConfigError
        If the URL cannot be parsed, or the database cannot be opened or is
        not intact (``PRAGMA quick_check``, run before Optuna writes to it).
    """
    import optuna
    import sqlalchemy.exc
    try:
        path = _sqlite_path(sqlalchemy.engine.make_url(url))
        if path is not None and os.path.isfile(path):
            _check_not_empty(path)
            _check_sqlite(path)
        storage = optuna.storages.RDBStorage(url)
        if path is not None:
            with storage.engine.connect() as connection:
                connection.exec_driver_sql("PRAGMA journal_mode=WAL")
    except (sqlite3.Error, sqlalchemy.exc.SQLAlchemyError,
            optuna.exceptions.StorageInternalError, RuntimeError) as err:
        raise (_io_error(err, url) or _storage_error(url, err)) from None
    if path is not None:
        from sqlalchemy import event

        @event.listens_for(storage.engine, "connect")
        def _normal_sync(dbapi_connection, record):
            dbapi_connection.execute("PRAGMA synchronous=NORMAL")

        storage.engine.dispose()       # new connections get the pragma
    return storage


def _sqlite_path(url):
    """The file of an SQLite URL, or None (another database, in memory)."""
    if url.get_backend_name() != "sqlite" or url.database in (
            None, "", ":memory:") or url.query.get("mode") == "memory":
        return None
    return url.database


def _check_not_empty(path):
    """Refuse a study file of 0 bytes: SQLite would take it for a new
    database and a new study would start in it without a word (a file
    emptied by mistake, or cut to nothing)."""
    if os.path.getsize(path) == 0:
        raise config.ConfigError(
            f"{path}: an empty file (0 bytes), not a study: delete it to "
            f"start the study anew, or use another --out or --storage")


def _check_sqlite(path):
    # A damaged page can pass Optuna's reads of the schema and fail a commit
    # trials later, after Optuna wrote to the file: look at every page first
    # (a few milliseconds for a study of 1000 trials). Read-only, so that
    # nothing is written to a damaged file: with the WAL of a killed run if
    # there is one, else the file alone ("immutable": no -wal or -shm made)
    uri = pathlib.Path(path).resolve().as_uri() + (
        "?mode=ro" if os.path.exists(f"{path}-wal") else "?immutable=1")
    connection = sqlite3.connect(uri, uri=True)
    try:
        found = [row[0] for row in connection.execute("PRAGMA quick_check(5)")]
    finally:
        connection.close()
    if found != ["ok"]:
        raise sqlite3.DatabaseError("; ".join(
            f.replace("*** in database main ***", "").strip() for f in found))


def _storage_error(url, err):
    """The one-line `ConfigError` for a storage that cannot be used."""
    import sqlalchemy.exc
    reason = err
    while getattr(reason, "orig", None) or reason.__cause__ is not None:
        reason = getattr(reason, "orig", None) or reason.__cause__
    text = " ".join(str(reason).split("(Background on")[0].split())
    try:
        path = _sqlite_path(sqlalchemy.engine.make_url(url))
    except sqlalchemy.exc.ArgumentError:
        return config.ConfigError(f"storage {url!r} is not a database URL "
                                  f"(sqlite:///path.db, any SQLAlchemy URL): "
                                  f"check --storage")
    if path is None:
        return config.ConfigError(f"storage {url}: cannot be used ({text}): "
                                  f"check --storage")
    if isinstance(reason, sqlite3.DatabaseError) and not isinstance(
            reason, sqlite3.OperationalError) or "malformed" in text:
        return config.ConfigError(
            f"{path}: damaged or not an SQLite database ({text}): use "
            f"another --storage or --out, or remove it (with its -wal and "
            f"-shm files) to start the study afresh")
    return config.ConfigError(
        f"{path}: cannot be used as the study's storage ({text}): use "
        f"another --storage or --out")


class _Checkpoint:
    """Copies of an SQLite storage's WAL into its database file, so that
    ``NAME.db`` alone holds the trials told.

    Each costs an fsync (1 to 10 ms here, depending on the disk's load):
    called after every told trial, it copies at most once in
    `_CHECKPOINT_SECONDS`; with ``force`` (a batch's end), always.
    """

    def __init__(self, storage):
        self.storage = storage if _sqlite_path(storage.engine.url) else None
        self.last = -math.inf

    def __call__(self, force=False):
        if self.storage is None or not force and (
                time.monotonic() - self.last < _CHECKPOINT_SECONDS):
            return
        with self.storage.engine.connect() as connection:
            # PASSIVE: no waiting (one process works on a study), and the
            # WAL is written again from its start by the next commit
            connection.exec_driver_sql("PRAGMA wal_checkpoint(PASSIVE)")
        self.last = time.monotonic()


# most trials take longer: then every told trial is copied at once
_CHECKPOINT_SECONDS = 1.0


def _check_same_study(study, spec, storage):
    record = spec.record()
    found = study.user_attrs.get(_RECORD)
    if found is None:
        if study.trials:
            raise config.ConfigError(
                f"{storage}: study {spec.name!r} has trials but no avscctl "
                f"settings: use another storage or study name")
        study.set_user_attr(_RECORD, record)
    elif found != record:
        changed = sorted(k for k in record if record[k] != found.get(k))
        raise config.ConfigError(
            f"{storage}: study {spec.name!r} was made with other settings "
            f"({', '.join(changed)} differ): use another --out, --storage "
            f"or [tune] name")


def _told(study):
    import optuna
    finished = (optuna.trial.TrialState.COMPLETE,
                optuna.trial.TrialState.FAIL)
    return [t for t in study.get_trials(deepcopy=False) if t.state in
            finished]


def _ask_batch(study, spec, told):
    """The trials of the next batch: those left running (by a killed run),
    after the batch they belong to is asked to its end."""
    import optuna
    trials = study.get_trials(deepcopy=False)
    running = [t.number for t in trials
               if t.state == optuna.trial.TrialState.RUNNING]
    first = min(running) if running else len(trials)
    start = first - first % spec.batch
    end = min(start + spec.batch, spec.trials)
    distributions = {k: s.distribution() for k, s in spec.settings.items()}
    asked = {}
    for number in running:
        # left by a killed run: the same sampler and storage give the values
        # it had drawn, or draw the ones it had not
        study.sampler = sampler_for(spec, number)
        asked[number] = optuna.trial.Trial(study, trials[number]._trial_id)
        for key, dist in distributions.items():
            asked[number]._suggest(key, dist)
    for number in range(len(trials), end):
        study.sampler = sampler_for(spec, number)
        asked[number] = study.ask(distributions)
        if asked[number].number != number:
            raise config.ConfigError(
                f"trial {asked[number].number} was asked where {number} was "
                f"expected: another process is writing study {spec.name!r}")
    return [(trial, dict(trial.params)) for _, trial in sorted(asked.items())]


def _task(spec, number, overrides):
    return dict(number=number, scenario=spec.scenario, base=dict(spec.base),
                overrides=overrides, metrics=spec.metrics(),
                perturbations=dict(spec.perturbations))


def _run_batch(study, spec, batch, nominal, runner, bar, checkpoint):
    """Run a batch, telling results in trial order as they arrive (and
    copying them into the database file, `_Checkpoint`)."""
    import optuna
    tasks = [_task(spec, trial.number, overrides_of(params, nominal))
             for trial, params in batch]
    trials = {trial.number: trial for trial, _ in batch}
    order = sorted(trials)
    results = {}
    for result in runner.map(run_trial, tasks):
        results[result["number"]] = result
        while order and order[0] in results:
            number = order.pop(0)
            _tell(study, spec, trials[number], results.pop(number), optuna)
            checkpoint()
            bar.update(1)


def _tell(study, spec, trial, result, optuna):
    """Record a trial's result (one user attribute: metrics, status, error,
    constraint values) and tell Optuna."""
    study.sampler = sampler_for(spec, trial.number)
    metrics = result["metrics"]
    values = [metrics.get(o, math.nan) for o in spec.objectives]
    record = {"metrics": metrics, "status": result["status"],
              "error": result["error"], "constraints": []}
    if result["status"] == "ok" and not all(map(math.isfinite, values)):
        record.update(status="failed", error="an objective is not finite")
    if record["status"] != "ok":
        trial.set_user_attr(_RESULT, record)
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        return
    violations = {f"{key} {bound}": v
                  for key, limit in spec.constraints.items()
                  for bound, v in limit.violations(metrics.get(key)).items()}
    with warnings.catch_warnings():
        # a trial rerun after a kill between this and tell finds its (same)
        # values set already
        warnings.filterwarnings("ignore", "The constraint value is ignored")
        for name, value in violations.items():
            trial.set_constraint(name, value)    # read by the samplers
    record["constraints"] = list(violations.values())
    trial.set_user_attr(_RESULT, record)
    study.tell(trial, values)
