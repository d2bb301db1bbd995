"""Control a plant of your own with dynamic surface control.

The controller knows only that each g_i = df_i/dx_{i+1} is positive; the
functions below are used by the simulation, never by the controller.

Run: ``python examples/dsc_user_plant.py [horizon]``
"""

import sys

import numpy as np

import avscctl
from avscctl.controllers import dsc
from avscctl.metrics import tracking_metrics
from avscctl.plants import pure_feedback
from avscctl.rbf import RBFNetwork
from avscctl.reference import sinusoid


def main(horizon=20.0):
    # x1' = x1 + x2 + x2^3/5,  x2' = x1 x2 + u + u^3/7  (non-affine in x2, u)
    plant = pure_feedback([lambda xb, x2: xb[0] + x2 + x2**3 / 5,
                           lambda xb, u: xb[0] * xb[1] + u + u**3 / 7])
    design = dsc([RBFNetwork.grid([-1.5, -1.5], [1.5, 1.5], 5, 1.0),  # [x1, yd']
                  RBFNetwork.grid([-2, -2], [2, 2], 5, 1.5)],           # [x1, x2]
                 k=3.0, gamma=0.5, sigma=0.05, delta=0.05, tau=0.01)
    loop = avscctl.closed_loop(plant, design, sinusoid(0.5, 1.0, order=1))
    resp = avscctl.simulate(loop, np.linspace(0, horizon, 1001),
                            X0=avscctl.initial_state(loop, [0.2, 0.0]))
    metrics = tracking_metrics(resp, transient=horizon / 2)
    print(f"max |y - y_d| after t = {horizon / 2:g} s: "
          f"{metrics['max_abs_error']:.4f}, max |u| {metrics['max_abs_u']:.2f}")
    return metrics


if __name__ == "__main__":
    main(*map(float, sys.argv[1:]))
