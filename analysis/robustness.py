"""Robustness of every design: measurement noise, a bounded disturbance
torque, propeller ventilation, stiffness loss, +-30 % CSTR parameter error,
input saturation. Writes ``robustness.csv``: per design and case the worst
error after the transient, the error over the last 20 % of the run, and
whether tracking recovered (that error below the scenario's tolerance);
errors are those of the plant's true state.

Run: ``python analysis/robustness.py [--out DIR]``
"""

import numpy as np
import pandas as pd

import avscctl
import studies
from avscctl.metrics import signal
from avscctl.plants import LoadDrop
from avscctl.plants import Perturbation
from avscctl.scenarios import scenario
from avscctl.studies.noise import with_noise

DESIGNS = {"cstr": ["cstr-decoupled", "cstr-coupled", "cstr-dsc"],
           "third_order": ["third-order-decoupled", "third-order-coupled",
                           "third-order-dsc"],
           "shafting": ["shaft-pi", "shaft-decoupled", "shaft-dsc"]}
# tracking tolerance after the transient: methods.md 7 (0.01) and 2 % of
# w_bar for the shaft speed
TOLERANCE = {"cstr": 0.01, "third_order": 0.01, "shafting": 0.2}


def cases(sc):
    """(case name, plant params change, plant wrapper, loop input) of `sc`."""
    p, plant = sc.plant_params, sc.system.plant
    out = [("nominal", {}, None, None),
           ("measurement noise 0.5 %", {}, "noise", None)]
    if sc.plant == "cstr":
        # the scenario's own Da and B (its plant's parameters), scaled
        Da, B = plant.params["plant_Da"], plant.params["plant_B"]
        out += [("+30 % Da and B", dict(Da=Da * 1.3, B=B * 1.3), None, None),
                ("-30 % Da and B", dict(Da=Da * 0.7, B=B * 0.7), None, None),
                ("input saturation |u| <= 50", {}, ("sat", 50.0), None)]
    elif sc.plant == "third_order":
        out += [("input saturation |u| <= 10", {}, ("sat", 10.0), None)]
    else:
        out += [("disturbance torque 2 sin(3t) on the propeller",
                 dict(disturbances=True), None, "disturbance"),
                ("ventilation: load factor 0.3 for 1 s at t = 4 s",
                 dict(load_factor=LoadDrop(4.0, 0.3, 1.0)), None, None),
                ("stiffness -20 %", dict(stiffness=0.8 * plant.stiffness),
                 None, None),
                ("input saturation |u| <= 40", {}, ("sat", 40.0), None)]
    return [(name, {**p, **change}, wrap, u) for name, change, wrap, u in out]


def run_case(sc, params, wrap, loop_input):
    """The case's scenario (plant parameters and perturbation) and its run."""
    case = sc.replace(plant_params=params, perturbations=())
    if wrap == "noise":
        case = with_noise(case, 0.5)
    elif wrap is not None:
        case = case.replace(perturbations=(
            Perturbation("input_saturation", {"limit": wrap[1]}),))
    loop, T = case.system, case.timepts
    U = 0.0
    if loop_input == "disturbance":
        U = np.zeros((loop.ninputs, T.size))
        U[loop.input_labels.index("d[0]")] = 2.0 * np.sin(3.0 * T)
    return case, avscctl.simulate(loop, T, X0=case.initial_state, U=U, bound=1e4)


def main(argv=None):
    args = studies.parse_args(__doc__.splitlines()[0], argv)
    rows = []
    for plant, names in DESIGNS.items():
        for name in names:
            sc = scenario(name)
            for case, params, wrap, u in cases(sc):
                print(f"  {name}: {case} ...", flush=True)
                row = {"scenario": name, "case": case}
                try:
                    case, resp = run_case(sc, params, wrap, u)
                except avscctl.SimulationError as err:
                    row.update(recovered=False, error=str(err))
                    rows.append(row)
                    continue
                t, e = resp.time, np.abs(case.true_error(resp))
                last = e[t >= 0.8 * t[-1]].max()
                row.update(worst_error=e[t > sc.transient].max(),
                           error_last_20pc=last,
                           recovered=bool(last < TOLERANCE[plant]),
                           max_abs_u_command=np.abs(signal(resp, "u")).max())
                rows.append(row)
    table = pd.DataFrame(rows)
    table.to_csv(args.out / "robustness.csv", index=False)
    with pd.option_context("display.width", 200, "display.precision", 4,
                           "display.max_colwidth", 60):
        print(table.to_string(index=False))
    print(f"  wrote {args.out / 'robustness.csv'}")
    return table


if __name__ == "__main__":
    main()
