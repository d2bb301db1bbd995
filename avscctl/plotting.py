"""Plots of closed-loop responses: the overview the command line draws, or
any signals, one axis per group."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import control as ct
import numpy as np

from .metrics import signal

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot"]


def _overview(labels):
    # tracked output with its reference, the error, the control, adaptation
    shaft = any(s.startswith("phi[") for s in labels)
    reference = "yd[1]" if shaft else "yd[0]"
    groups = [[s for s in ("y", reference) if s in labels], ["e"], ["u"],
              [s for s in labels if s.startswith(("psi[", "W_norm["))]]
    return [g for g in groups if g and all(s in labels for s in g)]


def plot(response: ct.TimeResponseData,
         signals: Sequence[str | Sequence[str]] | None = None, *,
         title: str | None = None,
         figsize: tuple[float, float] | None = None) -> Figure:
    """Plot signals of a response against time, one axis per group.

    Parameters
    ----------
    response : control.TimeResponseData
        A run of a closed loop (`avscctl.simulate`, `Scenario.run`).
    signals : sequence of str or of sequences of str, optional
        Output names; a name has an axis of its own, a list of names shares
        one (``[["y", "yd[0]"], "e", "u"]``). Default: the overview of the
        command line: the tracked output and its reference, the tracking
        error ``e``, the control ``u`` and the adapted bounds or weight
        norms.
    title : str, optional
        Figure title (default the system's name).
    figsize : (float, float), optional

    Returns
    -------
    matplotlib.figure.Figure
        Not attached to pyplot: ``fig.savefig(path)``, or display it in a
        notebook.

    Raises
    ------
    ValueError
        Naming a signal the response does not have, and the ones it has.

    Examples
    --------
    >>> import avscctl
    >>> result = avscctl.scenario("cstr-dsc").with_horizon(2.0).run()
    >>> fig = avscctl.plot(result.response, [["y", "yd[0]"], "u"])
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['y, yd[0]', 'u']
    """
    from matplotlib.figure import Figure
    labels = list(response.output_labels)
    if signals is None:
        groups = _overview(labels)
    else:
        if isinstance(signals, str):
            signals = [signals]
        groups = [[g] if isinstance(g, str) else list(g) for g in signals]
        if not groups or not all(groups) or not all(
                isinstance(s, str) for g in groups for s in g):
            raise ValueError("signals must be output names or lists of "
                             f"them, got {signals!r}")
    missing = [s for g in groups for s in g if s not in labels]
    if missing:
        raise ValueError(f"the response has no output(s) {missing}; it has "
                         f"{labels}")
    t = np.asarray(response.time)
    fig = Figure(figsize=figsize or (7, 1.9 * len(groups) + 0.6))
    axes = np.atleast_1d(fig.subplots(len(groups), 1, sharex=True))
    for ax, group in zip(axes, groups):
        for name in group:
            style = "--" if name.startswith("yd[") and len(group) > 1 else "-"
            ax.plot(t, signal(response, name), style, label=name)
        ax.set_ylabel(", ".join(group) if len(group) <= 3 else group[0]
                      + ", ..")
        ax.grid(alpha=0.3)
        if len(group) > 1:
            ax.legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("t")
    name = getattr(response, "sysname", None)
    fig.suptitle(title if title is not None else (name or ""), fontsize=9)
    fig.tight_layout()
    return fig
