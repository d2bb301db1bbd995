"""Exact linearisation (the compiled trace's Jacobians) against central
differences, side by side: the time of one linearisation and the largest
relative difference of A and B, at the CSTR DSC saddle, the third-order
origin and the N = 4 shaft DSC at t = 0.

Run from the project root: ``python benchmarks/bench_linearize.py``;
writes ``benchmarks/linearize.csv``.
"""

import pathlib
import time

import numpy as np
import pandas as pd

import avscctl
from avscctl.scenarios.linearization import linearize_scenario
from avscctl.simulation import compiled

REPEATS = 5


def _median_time(fn):
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def _points():
    for name in ("cstr-dsc", "third-order-decoupled"):
        lin = linearize_scenario(avscctl.scenario(name))
        yield name, lin.system, lin.states, lin.inputs
    sc = avscctl.scenario("shaft4-dsc")
    yield "shaft4-dsc (t = 0)", sc.system, sc.initial_state, np.zeros(0)


def main():
    rows = []
    for name, sys, x, u in _points():
        compiled.compile_loop(sys)              # traced once, as in a study
        exact = avscctl.linearize(sys, (x, u), method="exact")
        central = avscctl.linearize(sys, (x, u), method="central")
        diff = max(np.max(np.abs(getattr(exact, M) - getattr(central, M)))
                   / np.max(np.abs(getattr(exact, M))) for M in "AB"
                   if getattr(exact, M).size)
        t_exact = _median_time(lambda: avscctl.linearize(
            sys, (x, u), method="exact"))
        t_central = _median_time(lambda: avscctl.linearize(
            sys, (x, u), method="central"))
        rows.append(dict(point=name, states=sys.nstates,
                         exact_s=t_exact, central_s=t_central,
                         speedup=t_central / t_exact,
                         max_rel_diff_AB=diff))
        print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    out = pathlib.Path(__file__).with_name("linearize.csv")
    table.to_csv(out, index=False)
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
