"""Thesis chapter 4: dynamic surface control (figs. 4.1-4.16), and the
comparison of the three designs on both plants.

Run: ``python analysis/chapter4.py [--out DIR] [--horizon T]``
"""

import dataclasses

import numpy as np
import pandas as pd

import avscctl
import studies
from avscctl.loop import closed_loop, initial_state
from avscctl.plants import cstr
from avscctl.reference import setpoint
from avscctl.scenarios import scenario

SCENARIOS = ["third-order-dsc", "cstr-dsc", "cstr-dsc-integral"]
COMPARISON = [f"{plant}-{kind}" for plant in ("third-order", "cstr")
              for kind in ("decoupled", "coupled", "dsc")]


def saddle_linearisation(out):
    """The DSC loop holding the CSTR at the open-loop saddle x1 = 0.4472:
    closed-loop eigenvalues and a step of the setpoint, for the default
    filter (tau = 0.02) and a faster one (tau = 0.005)."""
    rows = []
    for tau in (0.02, 0.005):
        design = dataclasses.replace(scenario("cstr-dsc").design, tau=(tau,))
        loop = closed_loop(cstr(), design, setpoint(order=1))
        op = avscctl.analysis.settle(loop, initial_state(loop, [0.3, 1.5]),
                                     [0.4472])
        eigs = np.linalg.eigvals(avscctl.linearize(loop, op).A)
        row = {"tau": tau, "x1": op.states[loop.state_index["plant_x[0]"]],
               "max_real_eig": eigs.real.max(),
               "unstable_pair_rad_s": np.abs(eigs[eigs.real > 0].imag).max()
               if np.any(eigs.real > 0) else 0.0}
        if row["max_real_eig"] < 0:
            step = avscctl.step_about(loop, op, du=0.005, T=20.0, input="r",
                                      output="y")
            row.update({k: step.metrics[k] for k in
                        ("RiseTime", "SettlingTime", "Overshoot", "gain")})
        rows.append(row)
    table = pd.DataFrame(rows)
    table.to_csv(out / "cstr_dsc_saddle_linearisation.csv", index=False)
    print("\nDSC loop at the open-loop saddle (setpoint 0.4472)")
    with pd.option_context("display.width", 160, "display.precision", 4):
        print(table.to_string(index=False))
    return table


def main(argv=None, earlier=()):
    args = studies.parse_args(__doc__.splitlines()[0], argv)
    results = {name: studies.run(name, args.horizon) for name in SCENARIOS}
    for r in results.values():
        studies.draw(r, args.out)
    studies.report(studies.metrics_table(results.values()),
                   args.out / "chapter4_metrics.csv")
    # the three designs side by side: same error, different effort and cost
    done = {r.scenario.name: r for r in earlier} | results
    rows = [done.get(name) or studies.run(name, args.horizon)
            for name in COMPARISON]
    table = studies.metrics_table(rows)
    table.insert(1, "plant", [r.scenario.plant for r in rows])
    print("\nDesign comparison")
    studies.report(table, args.out / "design_comparison.csv")
    saddle_linearisation(args.out)
    return list(results.values())


if __name__ == "__main__":
    main()
