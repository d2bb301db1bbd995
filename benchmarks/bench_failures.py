"""How long a failing run takes to say so, beside a successful run of the
same horizon.

Each case is a loop that diverges (or is unstable at rest) and a loop on
the same plant and horizon that holds (for the full-chain 8-mass shaft,
whose milder designs leave the compact set too, the registered reduced
design `shaft8-dsc` on `marine_line(8)`); both are run through
`avscctl.simulate` on its defaults (the compiled path, each loop's
envelope) once the trace is made, and timed on the wall clock (the least
of 3 runs). Before the envelope the first case did not return within
590 s, and the diverging full-chain N = 8 shaft took 35 s.

Run from the project root: ``python benchmarks/bench_failures.py``;
writes ``benchmarks/failures.csv``.
"""

import pathlib
import sys
import time
import warnings

import numpy as np
import pandas as pd

import avscctl
from avscctl import analysis
from avscctl.controllers import dsc
from avscctl.plants.literature import flexible_joint
from avscctl.rbf import RBFNetwork
from avscctl.reference import setpoint, sinusoid
from avscctl.scenarios import scenario
from avscctl.simulation import SimulationError

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from bench_loops import shaft_case, shaft_dsc_milder  # noqa: E402

REPEATS = 3


def _joint_networks():
    return [RBFNetwork.grid([-1.5] * 2, [1.5] * 2, 5, 1.0)] + [
        RBFNetwork.grid([-2] * d, [2] * d, 5 if d < 4 else 4, 1.5)
        for d in (2, 3, 4)]


def joint_design(gamma, ladder):
    """DSC of the flexible joint: the README's gains, or gains scaled by
    each step's hidden gain with loop speeds 2, 12, 72, 432 1/s and each
    filter five times faster than the step it feeds."""
    if not ladder:
        return dsc(_joint_networks(), k=3.0, gamma=gamma, sigma=0.05,
                   delta=0.05, tau=0.01)
    g, lam = np.array([1, 40, 1, 1.0]), np.array([2, 12, 72, 432.0])
    return dsc(_joint_networks(), k=(lam / g).tolist(), gamma=gamma,
               sigma=0.05, delta=0.05, tau=(1 / (5 * lam[1:])).tolist())


def joint_run(design, horizon, reference=None):
    loop = avscctl.closed_loop(flexible_joint(), design,
                               reference or sinusoid(0.5, 1.0, order=1))
    T = np.linspace(0, horizon, int(50 * horizon) + 1)
    X0 = avscctl.initial_state(loop, [0.0] * 4)
    return lambda: avscctl.simulate(loop, T, X0=X0, ignore_errors=True)


def scenario_run(sc):
    return lambda: avscctl.simulate(sc.system, sc.timepts,
                                    X0=sc.initial_state, rtol=sc.rtol,
                                    atol=sc.rtol / 100, ignore_errors=True)


def settle_run(design):
    loop = avscctl.closed_loop(flexible_joint(), design, setpoint(order=1))
    X0 = avscctl.initial_state(loop, [0.0] * 4)

    def run():
        try:
            analysis.settle(loop, X0, [0.3], T=100.0)
        except (SimulationError, analysis.OperatingPointError) as err:
            return err
        return None
    return run


def third_order(gains):
    import dataclasses
    base = scenario("third-order-dsc")
    if gains is None:
        return base.replace(x0=(0.5, 0.5, 0.5))
    steps = tuple(dataclasses.replace(s, k=gains, gamma=gains)
                  for s in base.design.steps)
    return base.replace(design=dataclasses.replace(base.design, steps=steps),
                        x0=(0.5, 0.5, 0.5))


def cases():
    """``(case, what fails, fails, holds)``: two callables each."""
    chain8_fails = shaft_case(8, shaft_dsc_milder(8, 1.5, 5.0)[0])
    # (the milder full-chain designs leave the compact set too: the
    # successful run of 8 masses and 10 s is the registered reduced design)
    chain8_holds = scenario("shaft8-dsc").with_horizon(10.0)
    return [
        ("flexible joint, 0.2 s", "README gains: unstable at rest",
         joint_run(joint_design(0.5, False), 0.2),
         joint_run(joint_design(0.001, True), 0.2)),
        ("flexible joint, 20 s", "README gains: unstable at rest",
         joint_run(joint_design(0.5, False), 20.0),
         joint_run(joint_design(0.001, True), 20.0)),
        ("flexible joint, 20 s", "laddered gains, Gamma 0.01: diverges "
         "at 13 s", joint_run(joint_design(0.01, True), 20.0),
         joint_run(joint_design(0.001, True), 20.0)),
        ("flexible joint settle, 100 s", "README gains at a 0.3 setpoint",
         settle_run(joint_design(0.5, False)),
         settle_run(joint_design(0.001, True))),
        ("third-order-dsc, 20 s", "gains 1e-4: the open loop escapes",
         scenario_run(third_order(1e-4)), scenario_run(third_order(None))),
        ("full-chain N = 8 shaft DSC, 10 s", "ratio 1.5, filters 5x: "
         "peaks out", scenario_run(chain8_fails),
         scenario_run(chain8_holds)),
    ]


def wall(run):
    """Least wall time of `REPEATS` runs, after one untimed run (the
    trace), and the last result."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run()
        times = []
        for _ in range(REPEATS):
            start = time.perf_counter()
            result = run()
            times.append(time.perf_counter() - start)
    return min(times), result


def _outcome(result):
    if result is None:
        return "settled"
    if isinstance(result, Exception):
        return str(result).split(": ", 1)[-1][:90]
    if result.success:
        return "success"
    return result.message.split(": ", 1)[-1][:90]


def main():
    rows = []
    for case, what, fails, holds in cases():
        t_fail, failed = wall(fails)
        t_ok, held = wall(holds)
        rows.append({"case": case, "failing design": what,
                     "failed_s": t_fail, "successful_s": t_ok,
                     "ratio": t_fail / t_ok, "failure": _outcome(failed),
                     "successful run": _outcome(held)})
        print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    print(table.to_markdown(index=False, floatfmt=".3g")
          if _has_tabulate() else table.to_string(index=False))
    path = pathlib.Path(__file__).with_name("failures.csv")
    table.to_csv(path, index=False)
    print(f"wrote {path}")


def _has_tabulate():
    try:
        import tabulate  # noqa: F401
    except ImportError:
        return False
    return True


if __name__ == "__main__":
    main()
