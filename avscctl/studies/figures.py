"""Thesis figures: their numbers, file names, captions and the panels of
the studies of chapters 2-4.

A scenario's ``figures`` field (``"2.5-2.9"``) names the thesis figures it
reproduces; `draw_scenario` saves them as ``fig_2_5.png`` .. ``fig_2_9.png``,
one panel each, in the order of `PANELS` (methods.md section 8). Figures are
drawn with `matplotlib.figure.Figure`, so no pyplot backend is chosen or
changed.
"""

import numpy as np
from matplotlib.figure import Figure as _MplFigure

from .._atomic import figure_atomically
from ..metrics import signal
from ..scenarios import scenario
from .outputs import Figure

__all__ = ["PANELS", "figure_numbers", "figure_path", "caption", "new_figure",
           "save_figure", "placeholders", "draw_scenario"]

#: Panels of one study, in the order the thesis numbers its figures; the
#: CSTR's ``"extra"`` is the DSC filter errors, or the error beside the
#: normal-gain twin for the large-gain study.
PANELS = {"third_order": ["states", "control", "psi", "error", "filters"],
          "cstr": ["tracking", "x2", "error", "control", "psi", "extra"]}

# what each panel shows, for the captions
_SHOWS = {"tracking": "conversion y = x1 and its reference y_d",
          "states": "plant states x_i and the reference y_d",
          "x2": "reactor temperature x2",
          "error": "tracking error e = y - y_d",
          "control": "control input u",
          "psi": "adaptive bounds psi_i",
          "filters": "DSC filter errors y_i = omega_i - alpha_i",
          "compare": "tracking error beside that of {twin}"}


def figure_numbers(figures):
    """Expand a range of thesis figure numbers.

    Parameters
    ----------
    figures : str
        ``"2.5-2.9"``, a single ``"5.5"`` or ``""``.

    Returns
    -------
    list of str
        ``["2.5", "2.6", "2.7", "2.8", "2.9"]``; empty for ``""``.

    Examples
    --------
    >>> figure_numbers("3.10-3.12")
    ['3.10', '3.11', '3.12']
    """
    if not figures:
        return []
    first, _, last = figures.partition("-")
    chapter, a = first.split(".")
    b = last.split(".")[1] if last else a
    return [f"{chapter}.{i}" for i in range(int(a), int(b) + 1)]


def figure_path(out, number):
    """File of thesis figure `number`: ``<out>/fig_<chapter>_<n>.png``.

    Parameters
    ----------
    out : pathlib.Path
    number : str
        ``"2.2"``.

    Returns
    -------
    pathlib.Path
    """
    return out / f"fig_{number.replace('.', '_')}.png"


def caption(sc, shows):
    """Caption of a figure of scenario `sc`.

    Parameters
    ----------
    sc : Scenario
    shows : str
        What the figure shows.

    Returns
    -------
    str
        ``"<description>: <shows> (<name>)"``.
    """
    return f"{sc.description}: {shows} ({sc.name})"


def new_figure(**kwargs):
    """A matplotlib figure not managed by pyplot.

    Parameters
    ----------
    **kwargs
        Keywords of `matplotlib.figure.Figure` (``figsize``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _MplFigure(**kwargs)


def save_figure(fig, path, dpi=110):
    """Lay out `fig` tightly and save it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : pathlib.Path
    dpi : int

    Returns
    -------
    pathlib.Path
        `path`.
    """
    fig.tight_layout()
    figure_atomically(fig, path, dpi=dpi)         # never a PNG cut short
    return path


def placeholders(sc, reason):
    """Missing-figure records for every thesis figure of `sc`.

    Parameters
    ----------
    sc : Scenario
    reason : str
        Why they are missing.

    Returns
    -------
    list of Figure
        With ``path=None``.
    """
    return [Figure(None, caption(sc, "not produced"), number, reason)
            for number in figure_numbers(sc.figures)]


def _panel(ax, result, kind, twin=None):
    resp, n = result.response, result.scenario.design.order
    t = resp.time

    def plot(name, label=None, **kw):
        ax.plot(t, signal(resp, name), label=label or name, **kw)

    if kind == "tracking":
        plot("y", "y")
        plot("yd[0]", "y_d", ls="--")
        ax.set_ylabel("conversion")
    elif kind == "states":
        plot("yd[0]", "y_d", ls="--", color="k")
        for i in range(n):
            plot(f"x[{i}]", f"x{i + 1}")
    elif kind == "x2":
        plot("x[1]", "x2")
        ax.set_ylabel("temperature")
    elif kind == "error":
        plot("e", "e = y - y_d")
    elif kind == "control":
        plot("u", "u")
    elif kind == "psi":
        for i in range(n):
            plot(f"psi[{i}]", f"psi{i + 1}")
    elif kind == "filters":
        for i in range(n - 1):
            plot(f"y_filt[{i}]", f"y{i + 1} = omega{i + 1} - alpha{i + 1}")
    elif kind == "compare":
        plot("e", f"e, {result.scenario.name}")
        ax.plot(twin.response.time, signal(twin.response, "e"),
                label=f"e, {twin.scenario.name}", alpha=0.7)
        ax.set_ylim(np.array([-1, 1]) * 3 * twin.metrics["max_abs_error"])
    ax.set_xlabel("t")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)


def _draw(result, out, twin=None):
    sc = result.scenario
    numbers = figure_numbers(sc.figures)
    kinds = list(PANELS[sc.plant])
    if kinds[-1] == "extra":
        kinds[-1] = ("filters" if sc.design.filtered_signals()
                     else "compare")
    if len(numbers) > len(kinds):
        raise ValueError(f"{sc.name} declares figures {sc.figures} but a "
                         f"{sc.plant} study has {len(kinds)} panels")
    figures = []
    for number, kind in zip(numbers, kinds):
        if kind == "compare" and not hasattr(twin, "response"):
            figures.append(Figure(None, caption(sc, "not produced"), number,
                                  f"skipped: needs {twin or 'a twin'}, "
                                  f"which did not run"))
            continue
        fig = new_figure(figsize=(6.4, 3.4))
        _panel(fig.subplots(), result, kind, twin)
        fig.axes[0].set_title(f"Fig. {number}: {sc.description} - {kind}",
                              fontsize=9)
        path = save_figure(fig, figure_path(out, number))
        shows = (_SHOWS[kind].format(twin=twin.scenario.name)
                 if kind == "compare" else _SHOWS[kind])
        figures.append(Figure(path, caption(sc, shows), number))
    return figures


def draw_scenario(section, name, twin=None):
    """Save the thesis figures of scenario `name` and add them to `section`.

    Parameters
    ----------
    section : Section
        Holds the result of `name` in ``section.results``; gets the figures,
        or placeholders (and a failure) if the run or the drawing failed.
    name : str
        A scenario of chapters 2-4.
    twin : str, optional
        Scenario whose error the ``"compare"`` panel shows beside this one.

    Returns
    -------
    list of Figure
    """
    try:
        result, = section.require(name)
    except LookupError as err:
        section.add(*placeholders(scenario(name), str(err)))
        return []
    # a missing twin leaves only the comparison panel out
    other = section.results.get(twin, twin)
    figures = section.attempt(f"draw {name}", _draw, result, section.out,
                              other)
    if figures is None:
        section.add(*placeholders(result.scenario, "drawing failed"))
        return []
    section.add(*figures)
    return figures
