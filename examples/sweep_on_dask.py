"""A sweep on a local Dask cluster, and the same sweep on a process pool.

Loads the CSTR gain-sensitivity grid (examples/sweeps/), keeps the runs
short, runs it on a two-worker `dask.distributed.LocalCluster` and on the
local process pool, and checks the two tables are identical. To use a real
cluster, pass its scheduler instead: ``avscctl sweep FILE --scheduler
tcp://host:8786`` or ``run_sweep(spec, table, client=Client(address))``.

Needs the optional extra: ``pip install 'avscctl[dask]'``.

Run: ``python examples/sweep_on_dask.py``
"""

import dataclasses
import pathlib
import tempfile

import pandas as pd
from distributed import Client, LocalCluster

from avscctl.sweep import load_sweep, run_sweep

SWEEP = pathlib.Path(__file__).parent / "sweeps" / "cstr_gain_sensitivity.toml"


def main(horizon=5.0, out=None):
    spec = load_sweep(SWEEP)
    spec = dataclasses.replace(spec, base={**spec.base, "horizon": horizon,
                                           "transient": horizon / 2})
    out = pathlib.Path(out or tempfile.mkdtemp(prefix="avscctl-dask-"))
    with LocalCluster(n_workers=2, threads_per_worker=1,
                      dashboard_address=None) as cluster, \
            Client(cluster) as client:
        on_dask = run_sweep(spec, out / "dask.csv", client=client)
    on_pool = run_sweep(spec, out / "pool.csv", workers=2)
    pd.testing.assert_frame_equal(on_dask, on_pool)
    print(f"{len(on_dask)} runs on Dask and on the pool: identical tables "
          f"({out})")
    best = on_dask.sort_values("max_abs_error").iloc[0]
    print("smallest tracking error:",
          best[["design.k", "design.delta", "design.tau",
                "max_abs_error"]].to_dict())
    return on_dask


if __name__ == "__main__":
    main()
