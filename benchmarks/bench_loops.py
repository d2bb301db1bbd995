"""Benchmark of `avscctl.simulate` across the thesis loops, and its scaling.

Part 1 -- loops. On the scenarios' own closed loops, time points and
initial states (``cstr-dsc``, ``third-order-dsc``, ``shaft-dsc`` and
``shaft4-dsc``), the median wall-clock time of:

* ``simulate``: `avscctl.simulate`, LSODA, rtol 1e-6, atol 1e-8;
* ``iop_lsoda``: `control.input_output_response` with the same solver;
* ``iop_default``: `control.input_output_response` with python-control's
  defaults (RK45, rtol 1e-3, atol 1e-6);
* ``hand_fused`` (CSTR only): the hand-written numpy right-hand side of
  ``bench_simulate.py``, solved by `solve_ivp` with the same solver;
* ``hand_fused_ode`` (CSTR only): the same, LSODA driven as `simulate`
  drives it (`scipy.integrate.ode`, point to point).

The two ``iop`` variants evaluate the same block functions as ``simulate``
(the blocks' output and update functions call their ``fast_law``), so a
faster block speeds them up as well: their ratios measure python-control's
diagram iteration and wrappers, not the block laws. ``hand_fused`` computes
the states only; the other variants also the loop outputs at every point.

Each variant gets a wall-clock budget of `BUDGET` seconds per run: a run
that exceeds it is stopped and the variant reported as skipped. A variant
whose first run takes more than `SLOW` seconds is run once only (stated in
the ``runs`` column). A pilot run of python-control's defaults over the
first 5 % of each horizon predicts the full run; where it predicts more than
`BUDGET` seconds the horizon is shortened (the scenario's own time points
up to a shorter time) for all variants of that loop, and the output says
so.

Part 2 -- scaling. Time per simulated second of `avscctl.simulate` (same
solver) for

* the shafting chain with N = 2, 4, 8 masses: open loop (`ConstantTorque`)
  and PI governor (`PIGovernor`, gains from `tune_pi`) -- the plant's cost;
  DSC for N = 2 and 4 (the scenarios' designs) and for N = 8 with two
  designs built by `shaft_dsc_milder` (see there);
* the CSTR DSC loop with its step-2 grid ``RBFNetwork.grid([0,0], [5,5], m,
  1.5)`` for m = 3, 5, 9, 17 (m = 5 is the scenario's).

A first, untimed run per case counts the derivative calls (``rhs_calls``),
so ``us_per_call`` (run time / calls, so it includes the outputs at the
reported points: large for the cheap open loops) separates the cost of one
call from the number of calls the solver needs.

Writes ``benchmarks/loops.csv`` and ``benchmarks/scaling.csv`` and prints
both as Markdown tables. Run: ``python benchmarks/bench_loops.py``
(``--part loops`` or ``--part scaling`` for one part only).
"""

import argparse
import csv
import dataclasses
import importlib
import pathlib
import signal
import statistics
import sys
import time

import control as ct
import numpy as np
from scipy.integrate import solve_ivp

from avscctl.controllers.baselines import ConstantTorque, PIGovernor, tune_pi
from avscctl.controllers.shafting import shaft_dsc
from avscctl.plants import shafting
from avscctl.rbf import RBFNetwork
from avscctl.scenarios import scenario
from avscctl.scenarios.shafting import _dsc_networks
from avscctl.simulation import SimulationError, simulate

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from bench_simulate import hand_fused, lsoda_points  # noqa: E402

_simulate_module = importlib.import_module("avscctl.simulation.plan")

RUNS = 5            # timed runs per variant (median)
SLOW = 20.0         # s: a variant whose first run is slower is run once
BUDGET = 60.0       # s: wall-clock budget of one run
SLOW_SCALING = 10.0  # s: scaling cases slower than this get one timed run
SOLVER = dict(method="LSODA", rtol=1e-6, atol=1e-8)
IOP_SAME = dict(solve_ivp_method=SOLVER["method"],
                solve_ivp_kwargs=dict(rtol=SOLVER["rtol"],
                                      atol=SOLVER["atol"]))
LOOPS = ("cstr-dsc", "third-order-dsc", "shaft-dsc", "shaft4-dsc")
PILOT = 0.05        # fraction of the horizon of the pilot run
PILOT_BUDGET = 15.0  # s: budget of the pilot run
TARGET = 30.0       # s: iop_default time aimed at on a shortened horizon
HERE = pathlib.Path(__file__).parent


class OverBudget(Exception):
    pass


def _alarm(signum, frame):
    raise OverBudget


def timed(run, runs=RUNS, budget=BUDGET, slow=SLOW):
    """Median wall time of `run` over up to `runs` runs, and its result.

    Returns ``(seconds, result, n_runs, note)``; seconds and result are None
    when the first run exceeded `budget` (it is stopped by SIGALRM).
    """
    times, result = [], None
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for k in range(runs):
            signal.setitimer(signal.ITIMER_REAL, budget)
            start = time.perf_counter()
            try:
                result = run()
            except OverBudget:
                return None, None, 0, f"skipped: one run > {budget:g} s"
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            times.append(time.perf_counter() - start)
            if k == 0 and times[0] > slow:
                break
    finally:
        signal.signal(signal.SIGALRM, old)
    note = "" if len(times) == runs else f"1 run (first run > {slow:g} s)"
    return statistics.median(times), result, len(times), note


def count_calls(run):
    """Run once, untimed, counting the derivative calls of `simulate`."""
    plan = _simulate_module.Plan
    original, calls = plan.rhs, [0]

    def counting(self, t, x, u):
        calls[0] += 1
        return original(self, t, x, u)

    plan.rhs = counting
    try:
        result = run()
    finally:
        plan.rhs = original
    return calls[0], result


def md_table(rows, columns):
    lines = ["| " + " | ".join(columns) + " |",
             "|" + "|".join("---" for _ in columns) + "|"]
    lines += ["| " + " | ".join(str(r.get(c, "")) for c in columns) + " |"
              for r in rows]
    return "\n".join(lines)


def write_csv(path, rows, columns):
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        writer.writerows({c: r.get(c, "") for c in columns} for r in rows)
    print(f"wrote {path}")


# ---------------------------------------------------------------- part 1

def loop_case(name):
    """The scenario's loop, time points and initial state.

    The horizon is shortened when a pilot run of python-control's defaults
    over the first `PILOT` of it predicts more than `BUDGET` seconds for
    the whole: to the scenario's time points up to the time predicted to
    take `TARGET` seconds (a stalled pilot, over `PILOT_BUDGET` s, keeps the
    pilot's horizon).
    """
    sc = scenario(name)
    loop, T, X0 = sc.system, sc.timepts, sc.initial_state
    n_pilot = max(int(PILOT * T.size), 20)
    Tp = T[:n_pilot]
    sec, _, _, _ = timed(lambda: ct.input_output_response(loop, Tp, 0, X0),
                         runs=1, budget=PILOT_BUDGET)
    if sec is None:
        keep = n_pilot
        how = f"pilot over {Tp[-1]:g} s took > {PILOT_BUDGET:g} s"
    else:
        estimate = sec * (T[-1] - T[0]) / (Tp[-1] - Tp[0])
        how = (f"pilot: iop_default ~{estimate:.0f} s predicted for the "
               f"full {sc.horizon:g} s")
        keep = T.size if estimate <= BUDGET else max(
            n_pilot, int(T.size * TARGET / estimate))
    note = ""
    if keep < T.size:
        T = T[:keep]
        note = (f"horizon shortened {sc.horizon:g} -> {T[-1]:g} s "
                f"({T.size} points; {how})")
    print(f"{name}: {how}", flush=True)
    return sc, loop, T, X0, note


def bench_loops():
    rows = []
    for name in LOOPS:
        sc, loop, T, X0, hnote = loop_case(name)
        if hnote:
            print(f"{name}: {hnote}")
        # default arguments bind this iteration's loop (ruff B023)
        runs = {
            "simulate": lambda loop=loop, T=T, X0=X0: simulate(
                loop, T, X0, **SOLVER).states,
            "iop_lsoda": lambda loop=loop, T=T, X0=X0: ct.input_output_response(
                loop, T, 0, X0, **IOP_SAME).states,
            "iop_default": lambda loop=loop, T=T, X0=X0:
                ct.input_output_response(loop, T, 0, X0).states,
        }
        if name == "cstr-dsc":
            fused = hand_fused(loop)
            loop._update_params(None)
            np.testing.assert_allclose(fused(0.0, X0), loop._rhs(0.0, X0, []),
                                       rtol=1e-12, atol=1e-12)
            runs["hand_fused"] = lambda fused=fused, T=T, X0=X0: solve_ivp(
                fused, (T[0], T[-1]), X0, t_eval=T, **SOLVER).y
            runs["hand_fused_ode"] = lambda fused=fused, T=T, X0=X0: \
                lsoda_points(fused, T, X0, SOLVER["rtol"], SOLVER["atol"])
        base = ref = None
        for variant, run in runs.items():
            sec, states, n, note = timed(run)
            row = dict(loop=name, n_states=loop.nstates,
                       horizon_s=f"{T[-1]:g}", n_points=T.size,
                       variant=variant, runs=n,
                       note="; ".join(s for s in (hnote, note) if s))
            if sec is not None:
                if variant == "simulate":
                    base, ref = sec, states
                row.update(seconds=f"{sec:.3f}",
                           ratio_to_simulate=f"{sec / base:.2f}")
                if states.shape == ref.shape:
                    row["max_state_diff"] = \
                        f"{np.max(np.abs(states - ref)):.1e}"
            rows.append(row)
            print(f"  {name:<16} {variant:<12} "
                  f"{row.get('seconds', '-'):>8} s  x{row.get('ratio_to_simulate', '-'):>6}"
                  f"  runs {n}  {note}", flush=True)
    cols = ["loop", "n_states", "horizon_s", "n_points", "variant", "runs",
            "seconds", "ratio_to_simulate", "max_state_diff", "note"]
    write_csv(HERE / "loops.csv", rows, cols)
    print()
    print(md_table(rows, cols))
    print()
    for name in LOOPS:
        sel = {r["variant"]: r for r in rows if r["loop"] == name}
        parts = [f"{v} {sel[v]['ratio_to_simulate']}x" for v in
                 ("iop_lsoda", "iop_default", "hand_fused", "hand_fused_ode")
                 if v in sel and "ratio_to_simulate" in sel[v]]
        print(f"{name}: simulate {sel['simulate'].get('seconds')} s; "
              + ", ".join(parts))
    return rows


# ---------------------------------------------------------------- part 2

def _gains(n):
    """Hidden gains g_i of the 2N DSC steps of the default N-mass chain.

    g = k_j / J_j in step 2j (j < N), 1 / J_N in step 2N, 1 in odd steps.
    """
    plant = shafting(n)
    J, k = plant.inertias, plant.stiffness
    g = np.ones(2 * n)
    g[1:2 * n - 1:2] = k / J[:-1]
    g[2 * n - 1] = 1.0 / J[-1]
    return g


def shaft_dsc_milder(n, ratio, filter_factor=5.0, adaptation=0.1):
    """N-mass DSC by the N = 4 rule with a milder ratio between loop speeds.

    Loop speeds lambda_1 = 2, lambda_2 = 7, then ``lambda_{i+1} = ratio *
    lambda_i`` (the N = 4 design has ratio 2: speeds up to 448 1/s; for
    N = 8, ratio 2 would need 7 * 2^14 = 114688 1/s); ``c_i = lambda_i /
    g_i``; each filter `filter_factor` times faster than the step it feeds;
    ``Gamma_j = min(50, adaptation lambda^2 / g)`` in the dynamic steps (the
    N = 4 values follow this with 0.1 within a factor of about 3); the
    N = 4 networks and sigma. For N = 8 (docs/shaft_n8_dsc.md): ratio 1.5,
    factor 5 peaks out of |x| <= 1e6 in 4 ms; ratio 1.4, factor 2,
    adaptation 0.01 stays stable for 10 s but tracks poorly.
    """
    g = _gains(n)
    lam = np.array([2.0] + [7.0 * ratio ** i for i in range(2 * n - 1)])
    c = lam / g
    tau = 1.0 / (filter_factor * lam[1:])
    gamma = np.minimum(50.0, adaptation * lam[1::2] ** 2 / g[1::2])
    return shaft_dsc(n, c=c, tau=tau, networks=_dsc_networks(n),
                     gain=gamma, sigma=0.01), lam


def shaft_case(n, design):
    """The shafting scenario (smooth ramp to 10 rad/s, 10 s) with N masses."""
    base = scenario("shaft-dsc" if n == 2 else "shaft4-dsc")
    plant = {} if n == 2 else dict(n_masses=n)
    if n == 4:
        plant = dict(base.plant_params)
    return base.replace(name=f"shaft{n}-{design.kind}", design=design,
                        x0=(0.0,) * (2 * n), plant_params=plant)


def scaling_cases():
    cases = []
    for n in (2, 4, 8):
        kp, ki = tune_pi(shafting(n))
        cases.append(("shafting open loop", n, shaft_case(
            n, ConstantTorque(30.0, n)), "", {}))
        cases.append(("shafting PI", n, shaft_case(
            n, PIGovernor(kp, ki, n)), f"kp={kp:.3g}, ki={ki:.3g}", {}))
    cases.append(("shafting DSC", 2, scenario("shaft-dsc"),
                  "scenario shaft-dsc", {}))
    cases.append(("shafting DSC", 4, scenario("shaft4-dsc"),
                  "scenario shaft4-dsc (ratio 2, speeds 2..448 1/s)", {}))
    for ratio, factor, adaptation, options in N8_DESIGNS:
        design, lam = shaft_dsc_milder(8, ratio, factor, adaptation)
        cases.append(("shafting DSC", 8, shaft_case(8, design),
                      f"ratio {ratio:g}, filter factor {factor:g}, "
                      f"adaptation {adaptation:g}, speeds 2..{lam[-1]:.0f}"
                      f" 1/s, fastest filter tau "
                      f"{1 / (factor * lam[-1]):.2g} s", options))
    cstr = scenario("cstr-dsc")
    for m in (3, 5, 9, 17):
        s1, s2 = cstr.design.steps
        s2 = dataclasses.replace(
            s2, network=RBFNetwork.grid([0, 0], [5, 5], m, 1.5))
        design = dataclasses.replace(cstr.design, steps=(s1, s2))
        cases.append(("CSTR DSC step-2 grid", f"{m}x{m}",
                      cstr.replace(design=design),
                      "scenario's grid" if m == 5 else "", {}))
    return cases


#: N = 8 DSC designs (ratio, filter factor, adaptation) of
#: `shaft_dsc_milder`: the first peaks out of the bound, the second is the
#: one stable design found (docs/shaft_n8_dsc.md)
N8_DESIGNS = (
    # stopped once a state leaves |x| <= 1e6 (the bound costs the solve_ivp
    # driver, see avscctl.simulate)
    (1.5, 5.0, 0.1, dict(bound=1e6)),
    (1.4, 2.0, 0.01, {}))


def bench_scaling():
    rows = []
    for family, size, sc, note, options in scaling_cases():
        loop, T, X0 = sc.system, sc.timepts, sc.initial_state

        def run():
            return simulate(loop, T, X0, **options, **SOLVER)

        row = dict(family=family, size=size, n_states=loop.nstates,
                   n_nodes=getattr(sc.design, "n_nodes", 0),
                   horizon_s=f"{sc.horizon:g}", n_points=T.size)
        try:
            signal.signal(signal.SIGALRM, _alarm)
            signal.setitimer(signal.ITIMER_REAL, BUDGET)
            start = time.perf_counter()
            try:
                calls, resp = count_calls(run)
                first = time.perf_counter() - start
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
        except OverBudget:
            row.update(note="; ".join(filter(None, (
                note, f"skipped: one run > {BUDGET:g} s"))))
            rows.append(row)
            print(f"  {family} {size}: {row['note']}", flush=True)
            continue
        except SimulationError as err:
            row.update(note="; ".join(filter(None, (
                note, f"UNSTABLE: {err}"))))
            rows.append(row)
            print(f"  {family} {size}: {row['note']}", flush=True)
            continue
        e = np.asarray(resp.outputs[list(resp.output_labels).index("e")])
        after = resp.time > sc.transient
        sec, _, n, tnote = timed(run, runs=1 if first > SLOW_SCALING
                                 else RUNS)
        if first > SLOW_SCALING:
            tnote = f"1 run (counted run > {SLOW_SCALING:g} s)"
        if sec is None:
            row.update(note="; ".join(filter(None, (note, tnote))))
            rows.append(row)
            continue
        row.update(runs=n, seconds=f"{sec:.3f}",
                   s_per_sim_s=f"{sec / sc.horizon:.4f}", rhs_calls=calls,
                   us_per_call=f"{1e6 * sec / calls:.0f}",
                   max_abs_e_after_transient=f"{np.max(np.abs(e[after])):.2e}",
                   note="; ".join(filter(None, (note, tnote))))
        rows.append(row)
        print(f"  {family:<22} {size!s:<6} {row['seconds']:>8} s  "
              f"{row['s_per_sim_s']} s/sim-s  {calls} calls  "
              f"{row['us_per_call']} us/call  {note} {tnote}", flush=True)
    cols = ["family", "size", "n_states", "n_nodes", "horizon_s", "n_points",
            "runs", "seconds", "s_per_sim_s", "rhs_calls", "us_per_call",
            "max_abs_e_after_transient", "note"]
    write_csv(HERE / "scaling.csv", rows, cols)
    print()
    print(md_table(rows, cols))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("loops", "scaling", "all"),
                        default="all")
    args = parser.parse_args()
    print(f"solver {SOLVER}; median of up to {RUNS} runs, wall clock; "
          f"budget {BUDGET:g} s per run, one run only above {SLOW:g} s")
    start = time.perf_counter()
    if args.part in ("loops", "all"):
        print("\n== Part 1: loops")
        bench_loops()
    if args.part in ("scaling", "all"):
        print("\n== Part 2: scaling of avscctl.simulate")
        bench_scaling()
    print(f"\ntotal {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
