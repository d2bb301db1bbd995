"""Perturbed copies of a plant for robustness studies: input saturation and
measurement noise on the fed-back signals.

Each returns a new block with the plant's name, signals, parameters and
attributes (``order``, ``n_masses``, ..), so it drops into `closed_loop` in
place of the plant.
"""

from dataclasses import dataclass

import control as ct
import numpy as np

from .. import _checks

__all__ = ["input_saturation", "measurement_noise", "Noise"]

_ATTRIBUTES = ("order", "signs", "n_masses", "inertias", "stiffness",
               "damping")


def _copy(plant, updfcn, outfcn):
    new = ct.nlsys(updfcn, outfcn, inputs=plant.input_labels,
                   outputs=plant.output_labels, states=plant.state_labels,
                   params=plant.params, name=plant.name)
    for attr in _ATTRIBUTES:
        if hasattr(plant, attr):
            setattr(new, attr, getattr(plant, attr))
    return new


def input_saturation(plant, limit):
    """The plant behind an actuator that saturates at ``|u| <= limit``.

    Parameters
    ----------
    plant : control.NonlinearIOSystem
        With input ``u`` first.
    limit : float
        Saturation level > 0.

    Returns
    -------
    control.NonlinearIOSystem
    """
    limit = _checks.positive("limit", limit)
    f = plant.updfcn

    def updfcn(t, x, u, p):
        v = np.array(u, dtype=float)
        v[0] = min(max(v[0], -limit), limit)       # sat(u)
        return f(t, x, v, p)

    return _copy(plant, updfcn, plant.outfcn)


@dataclass(frozen=True)
class Noise:
    """Smooth, reproducible band-limited noise: a sum of sinusoids with
    random frequencies below `bandwidth` and random phases, scaled to the
    standard deviation `std` (a pure function of time, so the block stays a
    function of ``(t, x, u)``)."""

    std: float
    bandwidth: float
    n_signals: int
    seed: int = 0
    n_terms: int = 40

    def __post_init__(self):
        rng = np.random.default_rng(self.seed)
        shape = (self.n_signals, self.n_terms)
        object.__setattr__(self, "_w", rng.uniform(0.1, 1.0, shape)
                           * self.bandwidth)
        object.__setattr__(self, "_phase", rng.uniform(0, 2 * np.pi, shape))

    def __call__(self, t):
        # each sinusoid has variance 1/2: n_terms of them scaled to std
        return (self.std * np.sqrt(2.0 / self.n_terms)
                * np.sin(self._w * t + self._phase).sum(axis=1))


def measurement_noise(plant, std, *, bandwidth=50.0, seed=0):
    """The plant with noise added to its measured outputs.

    Parameters
    ----------
    plant : control.NonlinearIOSystem
    std : float or array_like, shape (noutputs,)
        Standard deviation of the noise on each output (>= 0).
    bandwidth : float
        Highest noise frequency in rad/s.
    seed : int
        Seed of the noise: the same seed, the same noise.

    Returns
    -------
    control.NonlinearIOSystem
    """
    std = _checks.vector("std", std, length=plant.noutputs, positive=True,
                         allow_zero=True)
    bandwidth = _checks.positive("bandwidth", bandwidth)
    noise = Noise(1.0, bandwidth, plant.noutputs, _checks.count(
        "seed", seed, minimum=0))
    g = plant.outfcn

    def outfcn(t, x, u, p):
        return np.asarray(g(t, x, u, p), dtype=float) + std * noise(t)

    return _copy(plant, plant.updfcn, outfcn)
