"""The design rule `avscctl.rules.suggest_design` on plants nobody tuned.

For each plant (the literature plants of `avscctl.plants.literature` and
the README's second-order example), each kind and with and without
integral action: the rule derives the design from the plant's equations,
then the loop runs untouched on the rule's suggested reference (the
user's, started at the plant's rest: `SuggestedDesign.reference`). The
table gives max |e| against the user's reference after the transient
(absolute and over the reference's amplitude: the target is 4 %), the peak
|u| over the run and after the first second, what the reference needs
(the peak |u| of the last half of the run), the final psi_1, and the
seconds from plant to result (rule, checks and run).

Run from the project root: ``python analysis/suggest_design.py [--quick]``;
prints a markdown table and writes ``results/suggest_design.csv``.
"""

import pathlib
import sys
import time
import warnings

import numpy as np
import pandas as pd

import avscctl
from avscctl.metrics import tracking_metrics
from avscctl.plants import pure_feedback
from avscctl.plants.literature import (dc_motor_link, fifth_order_chain,
                                       flexible_joint, magnetic_levitation,
                                       three_tank)
from avscctl.reference import sinusoid
from avscctl.rules import suggest

KINDS = ("dsc", "decoupled", "coupled")


def readme_plant():
    """The README's example plant (``g_i >= 1``)."""
    return pure_feedback([lambda xb, x2: xb[0] + x2 + x2 ** 3 / 5,
                          lambda xb, u: xb[0] * xb[1] + u + u ** 3 / 7])


def cases():
    """``(name, plant, reference, x0, horizon, transient)``: the reference
    in the plant's units (levitation: m; tanks: cm)."""
    sin = sinusoid(0.5, 1.0, order=1)
    return [
        ("README example", readme_plant(), sin, [0.0, 0.0], 20.0, 5.0),
        ("flexible joint", flexible_joint(), sin, [0.0] * 4, 20.0, 5.0),
        ("DC-motor link", dc_motor_link(), sin, [0.0] * 3, 20.0, 5.0),
        ("magnetic levitation", magnetic_levitation(),
         sinusoid(0.01, 1.0, offset=0.05, order=1),
         [0.05, 0.0, 6.2642], 20.0, 5.0),
        # 10 + sin(0.02 t) cm: the tanks' own time constant is about 56 s
        # (g = 0.0178 1/s at 10 cm), so sin(0.1 t) would need tank 3 to
        # swing by 44 cm about 10 and the pump to run backwards; at 0.02
        # rad/s tank 3 swings 10 +- 4.5 cm and u stays in [1.5, 4.4] V
        ("three tanks", three_tank(),
         sinusoid(1.0, 0.02, offset=10.0, order=1),
         [10.0, 10.0, 10.0], 600.0, 300.0),
        ("fifth-order chain", fifth_order_chain(), sin, [0.0] * 5, 20.0,
         5.0),
    ]


def run(name, plant, reference, x0, horizon, transient, kind, integral):
    """One row of the table (the rule's error as the outcome if it
    raised)."""
    row = {"plant": name, "kind": kind, "integral": integral}
    start = time.perf_counter()
    try:
        s = suggest(plant, reference, kind, integral=integral, x0=x0,
                    horizon=horizon)
    except Exception as err:                      # noqa: BLE001
        row.update(outcome=f"rule: {err}"[:160],
                   seconds=time.perf_counter() - start)
        return row
    # the suggested reference: the user's, started at the plant's rest
    # (SuggestedDesign.reference); the error is taken against the user's
    loop = s.closed_loop(plant)
    T = np.linspace(0.0, horizon, int(min(100 * horizon, 20000)) + 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = avscctl.simulate(loop, T, X0=avscctl.initial_state(loop, x0),
                                ignore_errors=True)
    row["seconds"] = time.perf_counter() - start
    if not resp.success:
        row.update(outcome=f"run: {resp.message}"[:160])
        return row
    m = tracking_metrics(resp, transient=transient)
    u = np.abs(resp.outputs[loop.output_index["u"]])
    t = resp.time
    # the user's reference and its amplitude (half its range)
    yd = np.array([reference.output(tk, [], [])[0] for tk in t])
    amplitude = (yd.max() - yd.min()) / 2
    y = resp.outputs[loop.output_index["x[0]"]]
    max_e = float(np.max(np.abs(y - yd)[t >= transient]))
    row.update(outcome="bounded", max_e=max_e,
               e_over_amplitude=max_e / amplitude,
               peak_u=float(u.max()), peak_u_after_1s=float(u[t > 1].max()),
               u_needed=float(u[t > horizon / 2].max()),
               psi1=m["final_psi[0]"],
               psi_moved=bool(np.ptp(resp.outputs[loop.output_index[
                   "psi[0]"]]) > 1e-6), lambda_1=s.speeds[0],
               lambda_n=s.speeds[-1])
    return row


def main(quick=False):
    rows = []
    for case in cases():
        for kind in (("dsc",) if quick else KINDS):
            for integral in (False, True):
                rows.append(run(*case, kind, integral))
                print({k: (round(v, 4) if isinstance(v, float) else v)
                       for k, v in rows[-1].items()}, flush=True)
    table = pd.DataFrame(rows)
    out = pathlib.Path(__file__).resolve().parents[1] / "results"
    out.mkdir(exist_ok=True)
    table.to_csv(out / "suggest_design.csv", index=False)
    try:
        print(table.to_markdown(index=False, floatfmt=".3g"))
    except ImportError:
        print(table.to_string(index=False))
    print(f"wrote {out / 'suggest_design.csv'}")
    return table


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
