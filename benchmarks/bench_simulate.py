"""Benchmark of `avscctl.simulate` on the CSTR DSC loop.

Median of 3 runs (50 s horizon, 2001 time points) of:

* ``simulate``: `avscctl.simulate`, LSODA, rtol 1e-6, atol 1e-8;
* ``iop_lsoda``: `control.input_output_response` with the same solver;
* ``iop_default``: `control.input_output_response` with python-control's
  defaults (RK45, rtol 1e-3, atol 1e-6);
* ``hand_fused``: one right-hand side written here with numpy, the same
  equations as `avscctl.controllers.blocks` (CSTR, steps 1 and 2 with the
  RBF bound, the DSC filter), solved by `solve_ivp` with the same solver.
  It computes the states only; the other three also compute the 14 loop
  outputs at the 2001 points.
* ``hand_fused_ode``: the same right-hand side, LSODA driven as
  `avscctl.simulate` drives it (`scipy.integrate.ode`, point to point):
  what is left of simulate's cost once the driver is the same.

Prints a table of seconds and ratios and writes it to
``benchmarks/results.csv``. Run: ``python benchmarks/bench_simulate.py``.
"""

import csv
import math
import pathlib
import statistics
import time

import control as ct
import numpy as np
from scipy.integrate import ode, solve_ivp

from avscctl.controllers import dsc
from avscctl.loop import closed_loop, initial_state
from avscctl.plants import cstr
from avscctl.rbf import RBFNetwork
from avscctl.reference import sinusoid
from avscctl.simulation import simulate

RUNS = 3
T = np.linspace(0.0, 50.0, 2001)
SOLVER = dict(method="LSODA", rtol=1e-6, atol=1e-8)
OUT = pathlib.Path(__file__).with_name("results.csv")


def build():
    """The CSTR DSC loop of the tests and its initial state."""
    n1 = RBFNetwork.grid([0, 0], [1, 1], 5, 0.5)
    n2 = RBFNetwork.grid([0, 0], [5, 5], 5, 1.5)
    design = dsc([n1, n2], k=2, gamma=0.5, sigma=0.05, delta=0.05, tau=0.02)
    loop = closed_loop(cstr(), design,
                       sinusoid(0.1, 0.5, offset=0.4472, order=1))
    return loop, initial_state(loop, [0.3, 1.5])


def hand_fused(loop):
    """One right-hand side ``f(t, x)`` of the whole loop, written by hand.

    State order of the loop: ``psi1, omega1, psi2, x1, x2``.
    """
    design, p = loop.design, loop.params
    s1, s2 = design.steps
    eps, tau = design.epsilon, design.tau[0]
    c1 = s1.network.centers / s1.network.width
    w1 = s1.network.width
    c2 = s2.network.centers / s2.network.width
    w2 = s2.network.width
    Da, g0, B, b = (p["plant_Da"], p["plant_gamma0"], p["plant_B"],
                    p["plant_beta"])

    def beta(Z, w, c):
        # sum_m sqrt(s_m^2 + eps) + 1, s_m = exp(-|Z/w - mu_m/w|^2)
        d = Z / w - c
        S = np.exp(-(d * d).sum(axis=1))
        return float(np.sqrt(S * S + eps).sum()) + 1.0

    def nu(z, psi, beta_, delta):
        pb = psi * beta_
        return -z * pb * pb / (abs(z) * pb + delta)

    def rhs(t, x):
        psi1, omega, psi2, x1, x2 = x
        yd0 = 0.4472 + 0.1 * math.sin(0.5 * t)
        yd1 = 0.05 * math.cos(0.5 * t)
        # step 1: z1 = x1 - yd, Z1 = [x1, yd']
        z1 = x1 - yd0
        beta1 = beta(np.array([x1, yd1]), w1, c1)
        alpha1 = -s1.k * z1 + nu(z1, psi1, beta1, s1.delta)
        # filter: tau omega' + omega = alpha1
        omega_dot = (alpha1 - omega) / tau
        # step 2: z2 = x2 - omega, Z2 = [x1, x2], plus the filter term
        z2 = x2 - omega
        beta2 = (beta(np.array([x1, x2]), w2, c2)
                 + math.sqrt(omega_dot ** 2 + eps))
        u = -s2.k * z2 + nu(z2, psi2, beta2, s2.delta)
        # CSTR
        rate = Da * (1 - x1) * math.exp(x2 / (1 + x2 / g0))
        return np.array([
            s1.gamma * (abs(z1) * beta1 - s1.sigma * psi1),
            omega_dot,
            s2.gamma * (abs(z2) * beta2 - s2.sigma * psi2),
            -x1 + rate,
            -(1 + b) * x2 + B * rate + b * u])

    return rhs


def lsoda_points(fun, T, X0, rtol, atol):
    """States at `T` from LSODA through `scipy.integrate.ode`, one time
    point after the other, as `avscctl.simulate` solves (without its
    checks): never past ``T[-1]`` (itask 4, tcrit ``T[-1]``)."""
    solver = ode(fun).set_integrator("lsoda", rtol=rtol, atol=atol,
                                     nsteps=2**31 - 1)
    solver.set_initial_value(X0, T[0])
    solver._integrator.call_args[2], solver._integrator.rwork[0] = 4, T[-1]
    X = np.empty((len(X0), T.size))
    X[:, 0] = X0
    for k in range(1, T.size):
        X[:, k] = solver.integrate(T[k])
    return X


def median_time(run):
    times, result = [], None
    for _ in range(RUNS):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def main():
    loop, X0 = build()
    fused = hand_fused(loop)
    # The hand-fused equations are those of the blocks: same derivative
    loop._update_params(None)
    for t, x in [(0.0, X0), (3.7, X0 + [0.1, -0.2, 0.3, 0.05, -0.4])]:
        np.testing.assert_allclose(fused(t, x), loop._rhs(t, x, []),
                                   rtol=1e-12, atol=1e-12)

    iop_kwargs = dict(solve_ivp_method=SOLVER["method"],
                      solve_ivp_kwargs=dict(rtol=SOLVER["rtol"],
                                            atol=SOLVER["atol"]))
    runs = {
        "simulate": lambda: simulate(loop, T, X0=X0, **SOLVER).states,
        "iop_lsoda": lambda: ct.input_output_response(
            loop, T, 0, X0, **iop_kwargs).states,
        "iop_default": lambda: ct.input_output_response(
            loop, T, 0, X0).states,
        "hand_fused": lambda: solve_ivp(fused, (T[0], T[-1]), X0,
                                        t_eval=T, **SOLVER).y,
        "hand_fused_ode": lambda: lsoda_points(fused, T, X0, SOLVER["rtol"],
                                               SOLVER["atol"]),
    }
    seconds, states = {}, {}
    for name, run in runs.items():
        seconds[name], states[name] = median_time(run)
        print(f"{name}: {seconds[name]:.3f} s", flush=True)

    base = seconds["simulate"]
    rows = [dict(variant=name, seconds=f"{sec:.4f}",
                 ratio_to_simulate=f"{sec / base:.2f}",
                 max_state_diff_vs_simulate=
                 f"{np.max(np.abs(states[name] - states['simulate'])):.2e}")
            for name, sec in seconds.items()]
    print()
    print(f"{'variant':<12} {'seconds':>9} {'x simulate':>11} "
          f"{'max |dx| vs simulate':>21}")
    for row in rows:
        print(f"{row['variant']:<12} {row['seconds']:>9} "
              f"{row['ratio_to_simulate']:>11} "
              f"{row['max_state_diff_vs_simulate']:>21}")
    print(f"\nsimulate is {seconds['iop_lsoda'] / base:.1f}x faster than "
          f"input_output_response (same solver), "
          f"{seconds['iop_default'] / base:.1f}x faster than its defaults, "
          f"and {base / seconds['hand_fused']:.2f}x the hand-fused time "
          f"({base / seconds['hand_fused_ode']:.2f}x with simulate's "
          f"driver)")
    with OUT.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
