"""A 64-run sweep serially, on two local worker processes and on a
two-worker dask.distributed LocalCluster, side by side in one run.

The Monte Carlo over uncertain shaft inertias and stiffness of
examples/sweeps/shaft_monte_carlo.toml (64 runs of the N = 2 DSC loop).
Prints the wall-clock times and ratios, checks the three tables are
identical, and writes benchmarks/sweep.csv.

Run: ``python benchmarks/bench_sweep.py [--workers 2] [--runs 64]``
"""

import argparse
import dataclasses
import os
import pathlib
import tempfile
import time

import pandas as pd

from avscctl.sweep import load_sweep, run_sweep

HERE = pathlib.Path(__file__).parent
SWEEP = HERE.parent / "examples" / "sweeps" / "shaft_monte_carlo.toml"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--runs", type=int, default=64)
    args = parser.parse_args(argv)
    spec = dataclasses.replace(load_sweep(SWEEP), runs=args.runs)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="avscctl-bench-sweep-"))
    timings, tables = {}, {}

    def timed(label, **how):
        start = time.perf_counter()
        tables[label] = run_sweep(spec, tmp / f"{label}.csv", progress=False,
                                  **how)
        timings[label] = time.perf_counter() - start
        print(f"{label:<28} {timings[label]:7.1f} s", flush=True)

    print(f"{args.runs} runs of {spec.scenario} ({os.cpu_count()} cores)")
    timed("serial", workers=1)
    timed(f"process pool, {args.workers} workers", workers=args.workers)
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=args.workers, threads_per_worker=1,
                      dashboard_address=None) as cluster, \
            Client(cluster) as client:
        timed(f"Dask LocalCluster, {args.workers} workers", client=client)
    serial = tables["serial"]
    for frame in tables.values():
        pd.testing.assert_frame_equal(frame, serial)   # identical tables
    rows = [{"backend": label, "runs": args.runs, "seconds": round(t, 2),
             "speedup_vs_serial": round(timings["serial"] / t, 2),
             "identical_table": True} for label, t in timings.items()]
    table = pd.DataFrame(rows)
    print(table.to_string(index=False))
    table.to_csv(HERE / "sweep.csv", index=False)
    print(f"wrote {HERE / 'sweep.csv'}")
    return table


if __name__ == "__main__":
    main()
