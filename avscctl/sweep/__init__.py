"""Parameter sweeps and Monte Carlo runs over the scenarios.

``load_sweep(path)`` reads a sweep file (`avscctl.sweep.spec`);
``run_sweep(spec, table)`` runs it on a local process pool, in this process
or on a ``dask.distributed`` cluster, writing one row per run as it finishes
(`avscctl.sweep.table`); ``plot_sweep`` draws the results.
"""

from .plot import plot_sweep
from .run import SweepError, SweepInterrupted, run_sweep, run_task, tasks
from .spec import METRICS, Distribution, SweepSpec, load_sweep
from .table import STATUS, ResultsTable

__all__ = ["SweepSpec", "Distribution", "load_sweep", "run_sweep",
           "run_task", "tasks", "SweepInterrupted", "SweepError",
           "ResultsTable",
           "plot_sweep", "METRICS", "STATUS"]
