"""A design derived from the plant's equations, for a plant nobody tuned.

The single-link flexible-joint robot (Spong 1987): its step 2 has the
hidden gain k / I = 40, the others 1, and the README's gains leave it
unstable at rest. `avscctl.suggest` reads the hidden gains from the plant,
ladders the loop speeds, chooses every gain, checks the loop (stable at
rest, a short run inside the design's compact set) and says why; the run
below uses the design untouched.

Run: ``python examples/design_from_plant.py [horizon]``
"""

import sys

import numpy as np

import avscctl
from avscctl.metrics import tracking_metrics
from avscctl.plants.literature import flexible_joint
from avscctl.reference import sinusoid


def main(horizon=20.0):
    plant, reference = flexible_joint(), sinusoid(0.5, 1.0, order=1)
    suggested = avscctl.suggest(plant, reference, "dsc")
    for line in suggested.reasons:
        print(line)
    print(f"checks: {suggested.checks} ({suggested.seconds:.2g} s)")
    # the design with the reference it suggests: the user's, started at the
    # plant's rest (its first derivatives at zero: no kick at t = 0)
    loop = suggested.closed_loop(plant)
    resp = avscctl.simulate(loop, np.linspace(0, horizon, 2001),
                            X0=avscctl.initial_state(loop, [0.0] * 4))
    metrics = tracking_metrics(resp, transient=min(5.0, horizon / 2))
    print(f"max |e| after the transient {metrics['max_abs_error']:.4f} "
          f"(amplitude 0.5), peak |u| {metrics['max_abs_u']:.3g}")
    return metrics


if __name__ == "__main__":
    main(*(float(a) for a in sys.argv[1:]))
