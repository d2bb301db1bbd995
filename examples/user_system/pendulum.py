"""A user's own plant and design, outside the package, for experiment files.

The pendulum of issue 15 with a non-affine actuator:

    x1' = x2
    x2' = -g sin x1 - b x2 + (1 + 0.1 cos x1) u + 0.05 u^3

``pendulum_dsc.toml`` runs it (``avscctl run``), ``pendulum_sweep.toml``
sweeps its gains on a pool or a Dask cluster (``avscctl sweep``): the files
name these factories as ``"pendulum.py:pendulum"`` and
``"pendulum.py:design"``, a path relative to the file.
"""

import numpy as np

from avscctl.controllers import dsc
from avscctl.plants import pure_feedback
from avscctl.rbf import RBFNetwork


def pendulum(g=9.8, b=0.5, name="plant"):
    """The pendulum as a pure-feedback plant; `g` and `b` its parameters."""
    def f2(xb, u, p):
        return (-p["g"] * np.sin(xb[0]) - p["b"] * xb[1]
                + (1 + 0.1 * np.cos(xb[0])) * u + 0.05 * u ** 3)

    return pure_feedback([lambda xb, x2: x2, f2], params={"g": g, "b": b},
                         name=name, key="user-pendulum")


def design():
    """DSC for the pendulum: Z_1 = [x1, yd'], Z_2 = [x1, x2]."""
    return dsc([RBFNetwork.grid([-1.5, -1.5], [1.5, 1.5], 5, 1.0),
                RBFNetwork.grid([-2, -3], [2, 3], 5, 1.5)],
               k=3.0, gamma=0.5, sigma=0.05, delta=0.05, tau=0.01)
