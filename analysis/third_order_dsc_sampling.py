"""Why `third-order-dsc` cannot be sampled: the continuous loop's own
fastest mode in its first 0.2 s (the evidence behind the README's
sample-period paragraph).

The continuous loop is run for 10 s at 1e-4 s points and linearised
(exactly) about its state every 0.01 s; the fastest mode, its time and the
filter derivative of step 3's bound are printed. The sampled loop is then
run at two periods, to show that it fails at the same moment whatever the
period.

Run: ``python analysis/third_order_dsc_sampling.py`` (about 30 s).
"""

import warnings

import numpy as np

import avscctl


def fastest_modes(sc, horizon=10.0, spacing=0.01):
    """``(times, fastest |eigenvalue|, response)`` of the continuous loop
    linearised along its run."""
    loop = sc.closed_loop()
    T = np.arange(0.0, horizon, 1e-4)
    resp = avscctl.simulate(loop, T, X0=avscctl.initial_state(loop, sc.x0))
    every = int(round(spacing / 1e-4))
    times, fastest = T[::every], []
    for k in range(0, T.size, every):
        lin = avscctl.linearize(loop, (resp.states[:, k],
                                       np.zeros(loop.ninputs)), t=float(T[k]))
        fastest.append(float(np.abs(np.linalg.eigvals(lin.A)).max()))
    return times, np.array(fastest), resp, loop


def main():
    sc = avscctl.scenario("third-order-dsc")
    times, fastest, resp, loop = fastest_modes(sc)
    peak = int(np.argmax(fastest))
    od = np.abs(resp.outputs[loop.output_index["omega_dot[1]"]])
    print(f"fastest mode: {fastest[peak]:.3g} 1/s at t = {times[peak]:.3g} "
          f"s; median {np.median(fastest):.4g}; above 1e4 for "
          f"{100 * np.mean(fastest > 1e4):.2g} % of the run (last at t = "
          f"{times[fastest > 1e4].max():.3g} s); at most "
          f"{fastest[times > 1].max():.4g} after 1 s")
    print(f"max |omega_dot[1]| = {od.max():.4g} at t = "
          f"{resp.time[np.argmax(od)]:.4g} s; a zero-order hold needs dt < "
          f"{2 / fastest[peak]:.2g} s there")
    for dt in (1e-4, 3e-5):
        sampled = sc.closed_loop(dt=dt)
        T = np.arange(0.0, 1.0 + dt / 2, 100 * dt)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run = avscctl.simulate(sampled, T, X0=avscctl.initial_state(
                sampled, sc.x0), ignore_errors=True)
        print(f"sampled at dt = {dt:g}: "
              + ("holds for 1 s" if run.success else run.message))


if __name__ == "__main__":
    main()
