"""Put a closed loop at an operating point and linearise it.

The CSTR under DSC with a setpoint input r: the loop settles near the
open-loop saddle x1 = 0.4472, where the open loop has an eigenvalue +0.49.
With a filter faster than the step it feeds (tau = 0.005) the closed loop
is stable there; the linearisation is an ordinary `control.StateSpace`.

Run: ``python examples/linearize_closed_loop.py``
"""

import dataclasses

import numpy as np

import avscctl
from avscctl.plants import cstr
from avscctl.reference import setpoint


def main(tau=0.005):
    design = dataclasses.replace(avscctl.scenario("cstr-dsc").design,
                                 tau=(tau,))
    loop = avscctl.closed_loop(cstr(), design, setpoint(order=1))
    op = avscctl.analysis.settle(loop, avscctl.initial_state(loop, [0.3, 1.5]),
                                 [0.4472])
    lin = avscctl.linearize(loop, op)
    eigs = np.linalg.eigvals(lin.A)
    print("closed-loop states:", loop.state_labels)
    print("eigenvalues:", np.round(np.sort_complex(eigs), 3))
    print("DC gain r -> y:", float(lin[loop.output_index["y"], 0].dcgain()))
    return eigs


if __name__ == "__main__":
    main()
