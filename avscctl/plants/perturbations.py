"""Perturbed copies of a plant for robustness studies: input saturation and
measurement noise on the fed-back signals.

Each returns a new block with the plant's name, signals, parameters and
attributes (``order``, ``n_masses``, ..), so it drops into `closed_loop` in
place of the plant.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np
from numpy.typing import ArrayLike

from .. import _checks
from ..law import LawSystem, law_of

__all__ = ["input_saturation", "measurement_noise", "Noise", "Perturbation",
           "PERTURBATIONS"]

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


def input_saturation(plant: ct.NonlinearIOSystem,
                     limit: float) -> LawSystem:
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
    # the random frequencies and phases, drawn from the seed
    _w: np.ndarray = field(init=False, repr=False, compare=False)
    _phase: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        rng = np.random.default_rng(self.seed)
        shape = (self.n_signals, self.n_terms)
        object.__setattr__(self, "_w", rng.uniform(0.1, 1.0, shape)
                           * self.bandwidth)
        object.__setattr__(self, "_phase", rng.uniform(0, 2 * np.pi, shape))

    def __call__(self, t: float) -> np.ndarray:
        from ..namespaces import NUMPY
        return np.array(self.values(t, NUMPY), dtype=float)

    def values(self, t: Any, m: Any) -> list:
        """The noise of each signal at `t`, with the math namespace `m`."""
        # each sinusoid has variance 1/2: n_terms of them scaled to std
        scale = self.std * np.sqrt(2.0 / self.n_terms)
        return [scale * sum(m.sin(w * t + phase) for w, phase in
                            zip(self._w[j].tolist(), self._phase[j].tolist()))
                for j in range(self.n_signals)]


def measurement_noise(plant: ct.NonlinearIOSystem, std: ArrayLike, *,
                      bandwidth: float = 50.0,
                      seed: int = 0) -> LawSystem:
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
    std = [float(s) for s in _checks.vector(
        "std", std, length=plant.noutputs, positive=True, allow_zero=True)]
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


#: Perturbations a `Perturbation` may name, by the name of their factory.
PERTURBATIONS: dict[str, Callable[..., LawSystem]] = {
    "measurement_noise": measurement_noise,
    "input_saturation": input_saturation}


@dataclass(frozen=True)
class Perturbation:
    """A perturbation of a scenario's plant, as plain (picklable) data.

    Parameters
    ----------
    kind : {"measurement_noise", "input_saturation"}
        The factory of `PERTURBATIONS` that wraps the plant.
    options : dict
        Its keyword arguments after the plant: ``std`` (and ``bandwidth``,
        ``seed``) for measurement noise, ``limit`` for saturation.
    name : str
        Its name in experiment files (``perturbations.<name>.<option>``
        keys); "" for one given in Python.

    Examples
    --------
    >>> Perturbation("input_saturation", {"limit": 50.0})
    Perturbation(kind='input_saturation', options={'limit': 50.0}, name='')
    """

    kind: str
    options: dict
    name: str = ""

    def __post_init__(self):
        _checks.choice("kind", self.kind, sorted(PERTURBATIONS))
        if not isinstance(self.options, dict):
            raise TypeError(f"options must be a dict of keyword arguments of "
                            f"{self.kind}, got {self.options!r}")
        factory = PERTURBATIONS[self.kind]
        signature = inspect.signature(factory)
        allowed = self.options_of(self.kind)
        unknown = sorted(set(self.options) - set(allowed))
        if unknown:
            raise ValueError(f"unknown option(s) {unknown} of {self.kind}; "
                             f"it takes {', '.join(allowed)}")
        missing = [name for name, p in list(signature.parameters.items())[1:]
                   if p.default is p.empty and name not in self.options]
        if missing:
            raise ValueError(f"{self.kind} needs {', '.join(missing)}")
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a string, got {self.name!r}")

    @staticmethod
    def options_of(kind: str) -> list[str]:
        """The options a perturbation of `kind` takes.

        Parameters
        ----------
        kind : str
            A name of `PERTURBATIONS`.

        Returns
        -------
        list of str
        """
        _checks.choice("kind", kind, sorted(PERTURBATIONS))
        return list(inspect.signature(PERTURBATIONS[kind]).parameters)[1:]

    def apply(self, plant: ct.NonlinearIOSystem) -> LawSystem:
        """The perturbed copy of `plant`.

        Parameters
        ----------
        plant : control.NonlinearIOSystem

        Returns
        -------
        LawSystem
        """
        return PERTURBATIONS[self.kind](plant, **self.options)
