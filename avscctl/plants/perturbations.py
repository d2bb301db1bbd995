"""Perturbed copies of a plant for robustness studies: input saturation and
measurement noise on the fed-back signals.

Each returns a new block with the plant's name, signals, parameters and
attributes (``order``, ``n_masses``, ..), so it drops into `closed_loop` in
place of the plant.
"""

from dataclasses import dataclass

import numpy as np

from .. import _checks
from ..law import LawSystem, law_of

__all__ = ["input_saturation", "measurement_noise", "Noise"]

_ATTRIBUTES = ("order", "signs", "n_masses", "inertias", "stiffness",
               "damping")


def _copy(plant, law, what):
    base = getattr(plant, "law_key", None)
    new = LawSystem(law, inputs=plant.input_labels,
                    outputs=plant.output_labels, states=plant.state_labels,
                    params=plant.params, name=plant.name,
                    feedthrough=getattr(plant, "direct_feedthrough", True),
                    key=None if base is None else (what, base))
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
    LawSystem
    """
    limit = _checks.positive("limit", limit)
    base, nu = law_of(plant), plant.ninputs

    def law(t, x, u, p, m):
        if u is None:
            return base(t, x, None, p, m)
        # sat(u) = min(max(u, -limit), limit)
        v = [m.fmin(m.fmax(u[0], -limit), limit)] + [u[j]
                                                     for j in range(1, nu)]
        return base(t, x, v, p, m)

    return _copy(plant, law, ("saturation", limit))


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
        from ..namespaces import NUMPY
        return np.array(self.values(t, NUMPY), dtype=float)

    def values(self, t, m):
        """The noise of each signal at `t`, with the math namespace `m`."""
        # each sinusoid has variance 1/2: n_terms of them scaled to std
        scale = self.std * np.sqrt(2.0 / self.n_terms)
        return [scale * sum(m.sin(w * t + phase) for w, phase in
                            zip(self._w[j].tolist(), self._phase[j].tolist()))
                for j in range(self.n_signals)]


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
    LawSystem
    """
    std = _checks.vector("std", std, length=plant.noutputs, positive=True,
                         allow_zero=True).tolist()
    bandwidth = _checks.positive("bandwidth", bandwidth)
    noise = Noise(1.0, bandwidth, plant.noutputs, _checks.count(
        "seed", seed, minimum=0))
    base = law_of(plant)

    def law(t, x, u, p, m):
        y, dx = base(t, x, u, p, m)
        # y + std n(t), signal by signal
        n = noise.values(t, m)
        return [y[j] + std[j] * n[j] for j in range(len(std))], dx

    return _copy(plant, law, ("noise", tuple(std), bandwidth, seed))
