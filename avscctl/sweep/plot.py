"""Figures of sweep results: metric curves over a grid, histograms of a
Monte Carlo sweep beside each metric against the setting it follows most.

Figures are drawn on `matplotlib.figure.Figure` directly, so the caller's
pyplot backend is never changed."""

import itertools

import numpy as np

from .._atomic import figure_atomically

__all__ = ["plot_sweep"]


def plot_sweep(frame, spec, path):
    """Draw a sweep's table into one PNG.

    A grid sweep gets one panel per metric against the first varied
    setting, one line per combination of the others; a Monte Carlo sweep one
    histogram per metric with its median and 95th percentile, beside the
    metric against the varied setting (column) it correlates with most,
    with the correlation coefficient. Runs that did not finish (``status !=
    "ok"``) are counted in the title.

    Parameters
    ----------
    frame : pandas.DataFrame
        The table `run_sweep` returns.
    spec : SweepSpec
    path : str or pathlib.Path
        The PNG to write.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    ok = frame[frame["status"] == "ok"]
    metrics = list(spec.metrics)
    columns = 1 if spec.grid is not None else 2
    fig = Figure(figsize=(6.5 * columns, 2.4 * len(metrics) + 0.6))
    axes = fig.subplots(len(metrics), columns, squeeze=False)
    if spec.grid is not None:
        _grid_panels(axes[:, 0], ok, spec, metrics)
    else:
        _histograms(axes[:, 0], ok, metrics)
        _strongest(axes[:, 1], ok, spec.parameter_columns(), metrics)
    failed = len(frame) - len(ok)
    label = spec.scenario if isinstance(spec.scenario, str) else \
        spec.scenario["name"]
    fig.suptitle(f"{spec.name}: {label}, {len(frame)} runs"
                 + (f", {failed} not finished" if failed else ""),
                 fontsize=10)
    fig.tight_layout()
    figure_atomically(fig, path, dpi=110)   # never a PNG cut short
    return fig


def _grid_panels(axes, ok, spec, metrics):
    keys = list(spec.grid)
    x_key, others = keys[0], keys[1:]
    scalar = not isinstance(spec.grid[x_key][0], list)
    combos = list(itertools.product(*(spec.grid[k] for k in others)))
    for n, (ax, metric) in enumerate(zip(axes, metrics)):
        for combo in combos:
            rows = ok
            for k, v in zip(others, combo):
                rows = rows[_matches(rows, k, v)]
            x = rows[x_key] if scalar else rows["run"]
            label = ", ".join(f"{k}={v}" for k, v in zip(others, combo))
            ax.plot(x, rows[metric], "o-", ms=3, label=label or None)
        ax.set_ylabel(metric, fontsize=8)
        ax.set_xlabel(x_key if scalar else "run", fontsize=8)
        ax.grid(alpha=0.3)
        if n == 0 and others and len(combos) <= 12:     # one legend
            ax.legend(fontsize=6, ncol=2 if len(combos) > 4 else 1)


def _matches(rows, key, value):
    """Rows whose setting `key` is `value` (a number, a string or a list,
    whose elements are the columns ``key[i]``)."""
    if isinstance(value, list):
        mask = np.ones(len(rows), dtype=bool)
        for i, v in enumerate(value):
            mask &= np.asarray(_matches(rows, f"{key}[{i}]", v))
        return mask
    column = rows[key]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return np.isclose(column.astype(float), value, rtol=1e-12, atol=0)
    return column.astype(str) == str(value)


def _histograms(axes, ok, metrics):
    for ax, metric in zip(axes, metrics):
        values = ok[metric].astype(float).dropna()
        if values.empty:
            ax.set_title(f"{metric}: no finished runs", fontsize=8)
            continue
        ax.hist(values, bins=min(30, max(5, len(values) // 3)),
                color="tab:blue", alpha=0.75)
        median, p95 = np.percentile(values, [50, 95])
        ax.axvline(median, color="k", lw=1, label=f"median {median:.4g}")
        ax.axvline(p95, color="tab:red", lw=1, ls="--",
                   label=f"95th pct {p95:.4g}")
        ax.set_xlabel(metric, fontsize=8)
        ax.set_ylabel("runs", fontsize=8)
        ax.ticklabel_format(axis="x", useOffset=False)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)


def _strongest(axes, ok, parameters, metrics):
    for ax, metric in zip(axes, metrics):
        y = ok[metric].astype(float)
        best, r_best = None, 0.0
        for col in parameters:
            x = ok[col].astype(float)
            if len(ok) > 2 and x.std() > 0 and y.std() > 0:
                r = float(np.corrcoef(x, y)[0, 1])
                if abs(r) > abs(r_best):
                    best, r_best = col, r
        if best is None:
            ax.set_title(f"{metric}: no varying setting to show", fontsize=8)
            continue
        ax.plot(ok[best], y, "o", ms=3, alpha=0.7)
        ax.set_xlabel(best, fontsize=8)
        ax.set_ylabel(metric, fontsize=8)
        ax.set_title(f"correlation r = {r_best:.2f}", fontsize=8)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.grid(alpha=0.3)
