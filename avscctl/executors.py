"""Running plain-data tasks: in this process, on a process pool or on Dask.

Sweeps and tuning studies both hand out tasks (picklable dicts) to a
function that never raises for a failing run (it returns a row saying so).
`TaskRunner` keeps its workers for as many batches as the caller sends, so a
tuning study pays the start-up of its workers (imports, loop traces) once.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import warnings
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, Self

from ._text import show_warning

if TYPE_CHECKING:
    import distributed
    import tqdm

__all__ = ["TaskRunner", "ExecutionError", "progress_bar"]


class ExecutionError(RuntimeError):
    """The machinery failed (a worker process died, the cluster went away);
    not a result of the run, so not recorded: a rerun retries it."""


class TaskRunner:
    """Map a function over tasks serially, on local processes or on Dask.

    Parameters
    ----------
    workers : int, optional
        Local worker processes; default ``os.cpu_count()``. 1 runs in this
        process.
    client : distributed.Client, optional
        Run on this Dask cluster instead.
    scheduler : str, optional
        Address of a Dask scheduler to connect to (``"tcp://host:8786"``).

    Notes
    -----
    Use it as a context manager; `map` yields results as they finish (not
    in task order). Pool workers are spawned, so they start clean (no
    inherited threads or open figures).
    """

    def __init__(self, workers: int | None = None,
                 client: distributed.Client | None = None,
                 scheduler: str | None = None) -> None:
        if workers is not None and (isinstance(workers, bool) or not
                                    isinstance(workers, int) or workers < 1):
            raise ValueError(f"workers must be an integer >= 1, got "
                             f"{workers!r}")
        if client is not None and scheduler is not None:
            raise ValueError("give either client or scheduler, not both")
        self.workers = workers or os.cpu_count() or 1
        self._client, self._scheduler = client, scheduler
        self._pool = self._own_client = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the pool, or the Dask client this runner opened."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._own_client is not None:
            self._own_client.close()
            self._own_client = None

    @property
    def on_dask(self) -> bool:
        """True when tasks go to a Dask cluster."""
        return self._client is not None or self._scheduler is not None

    def map(self, function: Callable[[Any], Any],
            tasks: list) -> Iterator[Any]:
        """Yield ``function(task)`` for every task, as each finishes.

        Parameters
        ----------
        function : callable
            A picklable, module-level function that does not raise for a
            failing run.
        tasks : list

        Yields
        ------
        object
            The results, in the order they finish.

        Raises
        ------
        ExecutionError
            If a worker process or the cluster fails.
        """
        if not tasks:
            return
        if self.on_dask:
            yield from self._on_dask(function, tasks)
        elif min(self.workers, len(tasks)) == 1:
            for task in tasks:
                yield function(task)
        else:
            yield from self._on_pool(function, tasks)

    def _on_pool(self, function, tasks):
        if self._pool is None:
            ctx = multiprocessing.get_context("spawn")
            # the workers show warnings as this process does: one line
            # under the command (avscctl._text.show_warning)
            short = warnings.showwarning is show_warning
            self._pool = concurrent.futures.ProcessPoolExecutor(
                self.workers, mp_context=ctx,
                initializer=_warnings_in_worker, initargs=(short,))
        futures = [self._pool.submit(function, t) for t in tasks]
        try:
            for fut in concurrent.futures.as_completed(futures):
                try:
                    yield fut.result()
                except concurrent.futures.BrokenExecutor as err:
                    self._pool = None
                    raise ExecutionError(f"a worker process died ({err})") \
                        from None
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise

    def _client_now(self):
        if self._client is not None:
            return self._client
        if self._own_client is None:
            try:
                import distributed
            except ImportError:
                raise ImportError("running on Dask needs dask.distributed: "
                                  "pip install 'avscctl[dask]'") from None
            self._own_client = distributed.Client(self._scheduler,
                                                  timeout="10s")
        return self._own_client

    def _on_dask(self, function, tasks):
        client = self._client_now()
        import distributed
        futures = client.map(function, tasks, pure=False)
        try:
            for fut in distributed.as_completed(futures):
                try:
                    yield fut.result()
                except Exception as err:
                    # the function never raises: the cluster failed
                    raise ExecutionError(f"the Dask cluster failed: "
                                         f"{type(err).__name__}: {err}") \
                        from None
        finally:
            client.cancel(futures)


def _warnings_in_worker(short):
    # a spawned worker starts with Python's warnings display
    if short:
        warnings.showwarning = show_warning


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def progress_bar(total: int, name: str, enabled: bool,
                 unit: str = "run") -> tqdm.tqdm | _NoBar:
    """A tqdm bar on a terminal (nothing in logs and pipes), or a no-op.

    Parameters
    ----------
    total : int
    name : str
        Its label.
    enabled : bool
    unit : str
        What is counted.

    Returns
    -------
    tqdm.tqdm or a no-op with the same ``update`` and ``close``
    """
    if not enabled:
        return _NoBar()
    from tqdm.auto import tqdm
    # disable=None: a bar on a terminal, nothing in logs and pipes
    return tqdm(total=total, desc=name, unit=unit, disable=None,
                smoothing=0.1, mininterval=0.5)
