"""Grid coverage: does the trajectory stay where the networks have nodes?

An RBF network bounds the unknown terms only near its centres: a network
input that leaves the grid box meets a bound ``beta(Z)`` of its tails, the
adaptive term ``psi beta`` must grow to make up, and the error grows (a
grid on [5, 6]^2, away from the pendulum's trajectory, raised its error
from 0.0080 to 0.0394). `grid_coverage` measures, per step and network
input, the fraction of the run inside the box; `check_coverage` warns when
an input spends too long outside; `suggest_networks` proposes grids from a
trial run.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import control as ct
import numpy as np

from .metrics import signal
from .rbf import RBFNetwork

if TYPE_CHECKING:
    import pandas as pd             # on first use: a command starts sooner

__all__ = ["grid_coverage", "check_coverage", "suggest_networks",
           "network_boxes", "design_boxes", "GridCoverageWarning",
           "COVERAGE_LIMIT"]

#: Largest fraction of a run a network input may spend outside its grid box
#: before `check_coverage` warns.
COVERAGE_LIMIT = 0.2


class GridCoverageWarning(UserWarning):
    """A network input spent a large part of the run outside its grid."""


def _networks(loop):
    # (step index, network, loop signal of each input) of the loop's design
    try:
        design = loop.design
    except AttributeError:
        raise TypeError("loop must be a closed loop from avscctl.closed_loop,"
                        f" got {loop!r}") from None
    names = getattr(loop, "measured_names", {})
    return [(i, s.network, [names.get(z, z) for z in s.nn_inputs])
            for i, s in enumerate(getattr(design, "steps", ()))
            if getattr(s, "network", None) is not None]


def network_boxes(loop: ct.InterconnectedSystem) -> list[tuple]:
    """Each network input of the loop's design with its grid box.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From `avscctl.closed_loop`.

    Returns
    -------
    list of (int, str, float, float)
        ``(step, signal, lower, upper)``: the step (1-based), the loop
        signal the network reads, and the hull of the grid's centres on
        that axis (centre +- width on an axis with one centre).
    """
    _networks(loop)                        # (a loop from closed_loop)
    return design_boxes(loop.design, getattr(loop, "measured_names", {}))


def design_boxes(design, names=None) -> list[tuple]:
    """`network_boxes` of a design: each network input under the design's
    signal name (or `names`' renaming of it) with its grid box.

    Parameters
    ----------
    design : LoopDesign
    names : dict, optional
        Design signal to loop signal (`closed_loop`'s ``measured``).

    Returns
    -------
    list of (int, str, float, float)
    """
    names = names or {}
    rows = []
    for i, step in enumerate(getattr(design, "steps", ())):
        net = getattr(step, "network", None)
        if net is None:
            continue
        lower, upper = _box(net)
        rows += [(i + 1, names.get(z, z), float(lower[d]), float(upper[d]))
                 for d, z in enumerate(step.nn_inputs)]
    return rows


def grid_coverage(response: ct.TimeResponseData,
                  loop: ct.InterconnectedSystem) -> pd.DataFrame:
    """Where each network input spent the run, against its grid box.

    Parameters
    ----------
    response : control.TimeResponseData
        A run of `loop` (`avscctl.simulate`).
    loop : control.InterconnectedSystem
        From `avscctl.closed_loop`.

    Returns
    -------
    pandas.DataFrame
        One row per step and network input: ``step`` (1-based, as in the
        thesis), ``signal``, the grid's ``lower`` and ``upper`` (the hull of
        its centres; centre +- width on an axis with one centre), the
        signal's ``min`` and ``max`` over the run, and ``inside``: the
        fraction of time points within ``[lower, upper]``.
    """
    rows = []
    for step, name, lower, upper in network_boxes(loop):
        v = signal(response, name)
        inside = (v >= lower) & (v <= upper)
        rows.append({"step": step, "signal": name, "lower": lower,
                     "upper": upper, "min": float(np.min(v)),
                     "max": float(np.max(v)),
                     "inside": float(np.mean(inside))})
    import pandas as pd
    return pd.DataFrame(rows, columns=["step", "signal", "lower", "upper",
                                       "min", "max", "inside"])


def check_coverage(response: ct.TimeResponseData,
                   loop: ct.InterconnectedSystem, *,
                   limit: float = COVERAGE_LIMIT) -> pd.DataFrame:
    """Warn for each network input outside its grid for more than `limit`
    of the run, and return the coverage table.

    Parameters
    ----------
    response : control.TimeResponseData
    loop : control.InterconnectedSystem
    limit : float
        Fraction of the run in ``[0, 1)``.

    Returns
    -------
    pandas.DataFrame
        `grid_coverage`.

    Warns
    -----
    GridCoverageWarning
        Naming the step, the signal, the grid and the range the signal
        covered, with what to do about it.
    """
    if not 0 <= limit < 1:
        raise ValueError(f"limit must be a fraction in [0, 1), got {limit!r}")
    table = grid_coverage(response, loop)
    for row in table.itertuples():
        if 1 - row.inside > limit:
            warnings.warn(
                f"step {row.step}: network input {row.signal} was outside "
                f"its grid [{row.lower:g}, {row.upper:g}] for "
                f"{100 * (1 - row.inside):.0f} % of the run (it covered "
                f"[{row.min:.4g}, {row.max:.4g}]); the bound beta is small "
                f"there: widen the grid (avscctl.suggest_networks proposes "
                f"one from this run)", GridCoverageWarning, stacklevel=2)
    return table


def suggest_networks(response: ct.TimeResponseData,
                     loop: ct.InterconnectedSystem, *,
                     margin: float = 0.2) -> list[RBFNetwork]:
    """Grids that cover a trial run, for each network of the loop's design.

    Each axis spans the signal's range over the run, widened by `margin`
    of that range on both sides (an axis the run did not move along keeps
    its current span, centred on the signal); the node counts stay; widths
    keep the current width-to-spacing ratio of each axis, so the overlap of
    neighbouring nodes is unchanged.

    Parameters
    ----------
    response : control.TimeResponseData
    loop : control.InterconnectedSystem
    margin : float
        Fraction of each signal's range added on both sides (>= 0).

    Returns
    -------
    list of RBFNetwork
        In the order of the design's networks (steps with a network); give
        them to the design factory (``dsc(networks, ...)``) or to
        ``design.with_networks``.
    """
    if not margin >= 0:
        raise ValueError(f"margin must be >= 0, got {margin!r}")
    out = []
    for _, net, inputs in _networks(loop):
        lower, upper = _box(net)
        nodes = _nodes(net)
        span_now = upper - lower
        width = np.broadcast_to(net.width, (net.n_inputs,)).astype(float)
        ratio = np.where(nodes > 1, width / np.where(
            nodes > 1, span_now / np.maximum(nodes - 1, 1), 1.0), 1.0)
        lows, highs = [], []
        for d, name in enumerate(inputs):
            v = signal(response, name)
            vmin, vmax = float(np.min(v)), float(np.max(v))
            span = vmax - vmin
            if span <= 1e-9 * max(1.0, abs(vmax)):
                half = max(span_now[d], 1e-6) / 2
                centre = (vmin + vmax) / 2
                lows.append(centre - half)
                highs.append(centre + half)
            else:
                lows.append(vmin - margin * span)
                highs.append(vmax + margin * span)
        lo, hi = np.array(lows), np.array(highs)
        spacing = np.where(nodes > 1, (hi - lo) / np.maximum(nodes - 1, 1),
                           hi - lo)
        new_width = np.where(nodes > 1, ratio * spacing, width)
        out.append(RBFNetwork.grid(lo.tolist(), hi.tolist(), nodes.tolist(),
                                   new_width.tolist()))
    return out


def _box(net):
    # the hull of the centres; an axis with one centre: centre +- width
    axes = net.axes()
    lower = np.array([a[0] for a in axes])
    upper = np.array([a[-1] for a in axes])
    width = np.broadcast_to(np.asarray(net.width, dtype=float),
                            (net.n_inputs,))
    single = lower == upper
    return (np.where(single, lower - width, lower),
            np.where(single, upper + width, upper))


def _nodes(net):
    return np.array([len(a) for a in net.axes()])
