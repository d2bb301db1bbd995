"""The compact set a run must stay in (`Envelope`).

An adaptive NN design is proven only on a compact set: its networks bound
the unknown terms near their grids, and nowhere else. A run whose signals
leave that set by a wide margin has diverged, however finite its numbers
(CVODES integrates a loop to ``|y| = 1e9`` and reports success). An
`Envelope` names the set, signal by signal; `simulate` stops a run that
leaves it and reports ``success=False`` with the signal and the time.

`avscctl.closed_loop` gives each loop the envelope of its design's
networks (`design_envelope`): each network input's grid widened by
``margin`` times the grid's reach on both sides.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping

import numpy as np

__all__ = ["Envelope", "design_envelope", "DEFAULT_MARGIN"]

#: How far beyond its grid a network input may go before the run counts as
#: diverged, in units of the grid's reach, ``max(half span, |centre|)``:
#: grid [-1.5, 1.5] -> [-16.5, 16.5]; grid [5, 6] -> [-50, 61].
DEFAULT_MARGIN = 10.0


class Envelope:
    """Bounds on named signals: the compact set a run must stay in.

    Parameters
    ----------
    bounds : mapping of str to float or (float, float)
        Signal name (an output of the system, else one of its states) to
        its bound: ``b`` for ``|s| <= b``, or ``(low, high)``; ``-inf`` or
        ``inf`` for no bound on that side.
    why : mapping of str to str, optional
        Where each bound comes from, said when it is crossed.

    Examples
    --------
    >>> env = Envelope({"y": 10.0, "u": (-5.0, 50.0)})
    >>> env.bounds["y"]
    (-10.0, 10.0)
    """

    def __init__(self, bounds: Mapping, *, why: Mapping | None = None):
        if not isinstance(bounds, Mapping):
            raise TypeError(f"bounds must be a dict of signal name to a bound"
                            f" b (|s| <= b) or (low, high), got {bounds!r}")
        self.bounds = {}
        for name, value in bounds.items():
            if not isinstance(name, str):
                raise TypeError(f"bounds must be keyed by signal names, got "
                                f"{name!r}")
            self.bounds[name] = _interval(name, value)
        self.why = dict(why or {})
        self.states_only = False

    @classmethod
    def on_states(cls, sys, bound):
        """``|x| <= bound`` for every state of `sys` (`simulate`'s
        ``bound=`` number)."""
        env = cls({label: bound for label in sys.state_labels})
        env.states_only = True
        return env

    def __repr__(self) -> str:
        return f"Envelope({self.bounds})"

    def resolve(self, sys) -> ResolvedEnvelope:
        """The bounds as indices into the outputs and states of `sys`.

        Raises
        ------
        ValueError
            If a name is neither an output nor a state of `sys`.
        """
        outputs = {s: i for i, s in enumerate(sys.output_labels)}
        states = {s: i for i, s in enumerate(sys.state_labels)}
        out, st = [], []
        for name, (lo, hi) in self.bounds.items():
            if name in outputs and not self.states_only:
                out.append((outputs[name], name, lo, hi))
            elif name in states:
                st.append((states[name], name, lo, hi))
            else:
                raise ValueError(
                    f"bound names {name!r}, which is neither an output nor a "
                    f"state of {sys.name!r}; its outputs: "
                    f"{', '.join(sys.output_labels)}")
        return ResolvedEnvelope(out, st, self.why)


class ResolvedEnvelope:
    """An `Envelope` on one system: output and state indices with their
    intervals (built by `Envelope.resolve`)."""

    def __init__(self, outputs, states, why):
        self.outputs = [i for i, *_ in outputs]
        self.states = [i for i, *_ in states]
        rows = outputs + states
        self.kinds = ["output"] * len(outputs) + ["state"] * len(states)
        self.names = [name for _, name, _, _ in rows]
        self.low = np.array([lo for *_, lo, _ in rows], dtype=float)
        self.high = np.array([hi for *_, hi in rows], dtype=float)
        self.why = why

    def __bool__(self):
        return bool(self.names)

    def widened(self, factor):
        """The same bounds, each interval `factor` times as wide about its
        centre (an infinite end stays infinite)."""
        out = ResolvedEnvelope([], [], self.why)
        out.outputs, out.states = self.outputs, self.states
        out.kinds, out.names = self.kinds, self.names
        with np.errstate(invalid="ignore"):
            centre = np.where(np.isfinite(self.low + self.high),
                              (self.low + self.high) / 2, 0.0)
        out.low = centre + factor * (self.low - centre)
        out.high = centre + factor * (self.high - centre)
        return out

    def values(self, X, Y):
        """The bounded signals at the points: ``(n_bounded, N)``."""
        return np.vstack([np.asarray(Y)[self.outputs],
                          np.asarray(X)[self.states]])

    def margins(self, X, Y):
        """How far inside each bounded signal is (< 0: outside):
        ``(n_bounded, N)``."""
        S = self.values(X, Y)
        with np.errstate(invalid="ignore"):
            return np.minimum(S - self.low[:, None], self.high[:, None] - S)

    def first_violation(self, X, Y):
        """The first point outside: ``(index, signal index)``, or None.

        Parameters
        ----------
        X : ndarray, shape (nstates, N)
        Y : ndarray, shape (noutputs, N)
        """
        if not self.names or np.shape(X)[-1] == 0:
            return None
        # (NaN is not outside: it is reported as not finite)
        outside = self.margins(X, Y) < 0
        hit = outside.any(axis=0)
        if not hit.any():
            return None
        k = int(np.argmax(hit))
        return k, int(np.argmax(outside[:, k]))

    def describe(self, j):
        """The bound of signal `j`, and where it comes from."""
        name, lo, hi = self.names[j], self.low[j], self.high[j]
        text = (f"|{name}| <= {hi:g}" if lo == -hi
                else f"{lo:g} <= {name} <= {hi:g}")
        if name in self.why:
            text += f" ({self.why[name]})"
        return text

    def reason(self, j):
        """What a run that crossed the bound of signal `j` is told."""
        text = (f"{self.kinds[j]} {self.names[j]!r} reached the bound "
                f"{self.describe(j)}")
        if self.names[j] in self.why:         # the design's compact set
            text += "; the loop diverged"
        return text


def _interval(name, value):
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        value = float(value)
        if not value > 0:
            raise ValueError(f"bounds[{name!r}] must be > 0, got {value}")
        return -value, value
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise TypeError(f"bounds[{name!r}] must be a number b (|s| <= b) or "
                        f"a pair (low, high), got {value!r}") from None
    if np.isnan(lo) or np.isnan(hi) or not lo < hi:
        raise ValueError(f"bounds[{name!r}] must have low < high, got "
                         f"{value!r}")
    return lo, hi


def design_envelope(boxes, margin=DEFAULT_MARGIN):
    """The envelope of a design's networks: each input's grid widened.

    Parameters
    ----------
    boxes : iterable of (step, signal, lower, upper)
        Each network input's grid box (`avscctl.coverage.network_boxes`).
    margin : float
        Width added on both sides, in units of the grid's reach
        ``max((upper - lower) / 2, |centre|)`` (> 0).

    Returns
    -------
    Envelope or None
        None when the design has no networks. A signal that several
        networks read gets the hull of their intervals.

    Examples
    --------
    >>> design_envelope([(1, "x[0]", -1.5, 1.5)]).bounds
    {'x[0]': (-16.5, 16.5)}
    """
    if not (isinstance(margin, numbers.Real) and margin > 0
            and np.isfinite(margin)):
        raise ValueError(f"margin must be a finite number > 0, got {margin!r}")
    bounds, why = {}, {}
    for step, name, lower, upper in boxes:
        centre, half = (lower + upper) / 2, (upper - lower) / 2
        reach = max(half, abs(centre))
        lo, hi = lower - margin * reach, upper + margin * reach
        if name in bounds:
            lo, hi = min(lo, bounds[name][0]), max(hi, bounds[name][1])
            why[name] = (f"the networks' grids widened {margin:g} times "
                         f"their reach: the design's compact set")
        else:
            why[name] = (f"step {step}'s grid [{lower:g}, {upper:g}] widened"
                         f" {margin:g} times its reach: the design's compact "
                         f"set")
        bounds[name] = (float(lo), float(hi))
    return Envelope(bounds, why=why) if bounds else None
