"""A 64-run sweep serially, on two local worker processes and on a
two-worker dask.distributed LocalCluster, side by side in one run.

The Monte Carlo over uncertain shaft inertias and stiffness of
examples/sweeps/shaft_monte_carlo.toml (64 runs of the N = 2 DSC loop),
through `avscctl.sweep.run_sweep`. Each of the three runs in a fresh Python
process, so the end-to-end time counts everything a user waits for:
interpreter start, imports (in the workers too), the Dask cluster's start
and stop, the trace of the loop on the compiled path (once per process)
and the 64 simulations. Reported per sweep:

* ``end_to_end_s``: wall time of that fresh process, measured from here;
* ``per_run_s``: the same per run of the sweep;
* ``run_sweep_s``: the `run_sweep` call alone, after the imports (and, for
  Dask, after the cluster has started), as this benchmark timed before;
* ``import_s`` and ``cluster_start_s``: what the process spent before it.

Which path the runs take is not a choice of the runner: `run_task` calls
``scenario.run()``, which calls `avscctl.simulate` with its default
``backend="auto"``, so the Python path cannot be forced without editing
avscctl. ``simulate_path`` records the path a probe run of the sweep's
first variant takes (`resp.backend`), and the serial process reports the
traces made and any `CompiledPathWarning` (a run that left the compiled
path). For the Python-path figures of before the compiled path, see
`PREVIOUS`.

``rtol`` is the scenario's tolerance of the runs (None: the run's own
default; the previous figures were taken at rtol 1e-6, LSODA). Checks the
three tables are identical, prints the times and ratios, and
writes benchmarks/sweep.csv.

Run: ``python benchmarks/bench_sweep.py [--workers 2] [--runs 64]
[--out FILE]``
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).parent
SWEEP = HERE.parent / "examples" / "sweeps" / "shaft_monte_carlo.toml"

#: benchmarks/sweep.csv of the README before the compiled path (commit
#: 4a41aa7, the Python path, `run_sweep` call alone), for comparison
PREVIOUS = {"serial": 13.64, "process pool": 10.95, "Dask LocalCluster": 8.38}

EXECUTORS = ("serial", "pool", "dask")


def _label(executor, workers):
    return {"serial": "serial",
            "pool": f"process pool, {workers} workers",
            "dask": f"Dask LocalCluster, {workers} workers"}[executor]


def child(executor, table, runs, workers):
    """One sweep in this (fresh) process; prints its timings as JSON."""
    start = time.perf_counter()
    import dataclasses
    import warnings

    from avscctl.simulation import CompiledPathWarning, compiled
    from avscctl.sweep import load_sweep, run_sweep
    out = dict(import_s=time.perf_counter() - start)
    spec = dataclasses.replace(load_sweep(SWEEP), runs=runs)
    traced = len(compiled._cache)        # (avscctl's import traces too)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CompiledPathWarning)
        if executor == "dask":
            from distributed import Client, LocalCluster
            t0 = time.perf_counter()
            with LocalCluster(n_workers=workers, threads_per_worker=1,
                              dashboard_address=None) as cluster, \
                    Client(cluster) as client:
                out["cluster_start_s"] = time.perf_counter() - t0
                t0 = time.perf_counter()
                run_sweep(spec, table, client=client, progress=False)
                out["run_sweep_s"] = time.perf_counter() - t0
        else:
            t0 = time.perf_counter()
            run_sweep(spec, table, workers=1 if executor == "serial"
                      else workers, progress=False)
            out["run_sweep_s"] = time.perf_counter() - t0
    out["traces_by_the_sweep"] = len(compiled._cache) - traced
    out["compiled_path_warnings"] = [
        str(w.message) for w in caught
        if issubclass(w.category, CompiledPathWarning)]
    print("RESULT " + json.dumps(out), flush=True)


def probe(runs):
    """The path, tolerance and time of one run of the sweep's first
    variant, as `run_task` runs it."""
    import dataclasses

    from avscctl import config
    from avscctl.scenarios import scenario
    from avscctl.sweep import load_sweep
    from avscctl.sweep.run import tasks
    spec = dataclasses.replace(load_sweep(SWEEP), runs=runs)
    task = tasks(spec)[0]
    sc = config.apply_overrides(scenario(task["scenario"]),
                                {**task["base"], **task["overrides"]})
    resp = sc.run().response
    return dict(path=resp.backend, rtol=getattr(sc, "rtol", None),
                scenario=spec.scenario)


def run_child(executor, table, runs, workers):
    """Run `child` in a fresh interpreter; its results and wall time."""
    cmd = [sys.executable, str(pathlib.Path(__file__).resolve()),
           "--child", executor, "--table", str(table), "--runs", str(runs),
           "--workers", str(workers)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True,
                          cwd=HERE.parent)
    wall = time.perf_counter() - start
    lines = [s for s in proc.stdout.splitlines() if s.startswith("RESULT ")]
    if proc.returncode or not lines:
        raise RuntimeError(f"{' '.join(cmd)} failed (exit "
                           f"{proc.returncode}):\n{proc.stdout}\n"
                           f"{proc.stderr}")
    return dict(json.loads(lines[-1][len("RESULT "):]), end_to_end_s=wall)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--runs", type=int, default=64)
    parser.add_argument("--out", type=pathlib.Path, default=HERE / "sweep.csv",
                        help="CSV written (default benchmarks/sweep.csv)")
    parser.add_argument("--child", choices=EXECUTORS, help=argparse.SUPPRESS)
    parser.add_argument("--table", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        child(args.child, args.table, args.runs, args.workers)
        return None

    import pandas as pd
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="avscctl-bench-sweep-"))
    print(f"{args.runs} runs of {SWEEP.name} ({os.cpu_count()} cores); "
          f"each sweep in a fresh process", flush=True)
    results = {}
    for executor in EXECUTORS:
        label = _label(executor, args.workers)
        results[label] = r = run_child(executor, tmp / f"{executor}.csv",
                                       args.runs, args.workers)
        r["table"] = pd.read_csv(tmp / f"{executor}.csv")
        print(f"{label:<30} end to end {r['end_to_end_s']:6.1f} s  "
              f"(imports {r['import_s']:.1f} s"
              + (f", cluster start {r['cluster_start_s']:.1f} s"
                 if "cluster_start_s" in r else "")
              + f", run_sweep {r['run_sweep_s']:.1f} s)", flush=True)
    info = probe(args.runs)
    print(f"simulate path of the sweep's runs (probe of run 0): "
          f"{info['path']}; scenario rtol {info['rtol']}")
    serial = results["serial"]
    if serial["compiled_path_warnings"]:
        print("CompiledPathWarning in the serial sweep:")
        for w in serial["compiled_path_warnings"]:
            print(f"  {w}")
    print(f"loop traces made by the serial sweep: "
          f"{serial['traces_by_the_sweep']}")

    problems = []
    rows = []
    for label, r in results.items():
        try:
            pd.testing.assert_frame_equal(r["table"], serial["table"])
            same = True
        except AssertionError as err:
            same = False
            problems.append(f"{label}: table differs from the serial one: "
                            f"{err}")
        failed = int((r["table"]["status"] != "ok").sum())
        if failed:
            problems.append(f"{label}: {failed} run(s) not ok: "
                            + "; ".join(r["table"].loc[
                                r["table"]["status"] != "ok",
                                "error"].astype(str).unique()[:3]))
        rows.append({
            "executor": label, "simulate_path": info["path"],
            "rtol": info["rtol"], "runs": args.runs,
            "end_to_end_s": round(r["end_to_end_s"], 2),
            "per_run_s": round(r["end_to_end_s"] / args.runs, 4),
            "speedup_vs_serial": round(serial["end_to_end_s"]
                                       / r["end_to_end_s"], 2),
            "run_sweep_s": round(r["run_sweep_s"], 2),
            "run_sweep_per_run_s": round(r["run_sweep_s"] / args.runs, 4),
            "import_s": round(r["import_s"], 2),
            "cluster_start_s": round(r.get("cluster_start_s", 0.0), 2),
            "identical_table": same, "runs_not_ok": failed})
    table = pd.DataFrame(rows)
    print()
    print(table.to_string(index=False))
    print("\nbefore the compiled path (Python path, 64 runs, run_sweep call "
          "alone, benchmarks/sweep.csv of commit 4a41aa7): "
          + ", ".join(f"{k} {v:.1f} s" for k, v in PREVIOUS.items()))
    for label, r in results.items():
        old = next(v for k, v in PREVIOUS.items() if label.startswith(k))
        now = r["run_sweep_s"] / args.runs
        print(f"  {label}: run_sweep {1e3 * now:.1f} ms per run now, "
              f"{1e3 * old / 64:.1f} ms then: {old / 64 / now:.2f}x")
    table.to_csv(args.out, index=False)
    print(f"wrote {args.out}")
    for problem in problems:
        print(f"PROBLEM: {problem}")
    return table


if __name__ == "__main__":
    main()
