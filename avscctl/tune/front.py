"""What a tuning study found: its trials, the Pareto front, the figure, and
one experiment file per front point."""

from __future__ import annotations

import json
import math
import pathlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .._atomic import figure_atomically, write_atomically
from ..config import toml_value
from .spec import TuneSpec, overrides_of

if TYPE_CHECKING:
    import optuna
    from matplotlib.figure import Figure

__all__ = ["trials_table", "pareto_mask", "plot_front",
           "write_experiment", "summary_table"]


def trials_table(study: optuna.Study, spec: TuneSpec) -> pd.DataFrame:
    """Every finished trial as a row.

    Parameters
    ----------
    study : optuna.Study
    spec : TuneSpec

    Returns
    -------
    pandas.DataFrame
        ``trial``, the tuned settings, the metrics (objectives and
        constrained metrics), ``status``, ``error``, ``feasible`` and
        ``on_front`` (a feasible trial no other feasible trial dominates).
    """
    rows = []
    for t in study.get_trials(deepcopy=False):
        if not t.state.is_finished():
            continue
        record = t.user_attrs.get("avscctl", {})
        metrics = record.get("metrics", {})
        violations = record.get("constraints", [])
        rows.append({"trial": t.number, **t.params,
                     **{m: metrics.get(m, math.nan) for m in spec.metrics()},
                     "status": record.get("status", "failed"),
                     "error": record.get("error", ""),
                     "feasible": t.state.name == "COMPLETE"
                     and all(v <= 0 for v in violations)})
    columns = (["trial"] + list(spec.settings) + spec.metrics()
               + ["status", "error", "feasible"])
    frame = pd.DataFrame(rows, columns=columns)
    values = frame[list(spec.objectives)].to_numpy(dtype=float)
    frame["feasible"] = frame["feasible"].astype(bool)
    front = np.zeros(len(frame), dtype=bool)
    feasible = frame["feasible"].to_numpy()
    front[feasible] = pareto_mask(values[feasible])
    frame["on_front"] = front
    return frame


def pareto_mask(values: ArrayLike) -> np.ndarray:
    """Which rows of `values` no other row dominates (all minimised).

    Parameters
    ----------
    values : array_like, shape (n, k)

    Returns
    -------
    ndarray of bool, shape (n,)
        Row ``i`` is on the front when no row ``j`` is ``<=`` in every
        objective and ``<`` in one. Equal rows are both on it.

    Examples
    --------
    >>> pareto_mask([[1, 3], [2, 2], [2, 3], [3, 1]]).tolist()
    [True, True, False, True]
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ValueError(f"values must be 2-D (trials, objectives), got "
                         f"shape {v.shape}")
    if not len(v):
        return np.zeros(0, dtype=bool)
    no_worse = np.all(v[:, None, :] <= v[None, :, :], axis=2)   # j vs i
    better = np.any(v[:, None, :] < v[None, :, :], axis=2)
    dominated = np.any(no_worse & better, axis=0)
    return ~dominated


def summary_table(frame: pd.DataFrame, spec: TuneSpec,
                  default: Mapping[str, Any]) -> pd.DataFrame:
    """The hand-tuned default beside the front's best trial per objective.

    Parameters
    ----------
    frame : pandas.DataFrame
        `trials_table`.
    spec : TuneSpec
    default : dict
        The default run (`run_trial` of no overrides).

    Returns
    -------
    pandas.DataFrame
        Rows ``default`` and ``best <objective>``; the metrics, the trial
        number and the tuned settings.
    """
    metrics = spec.metrics()
    rows = [{"row": "default", "trial": None,
             **{m: default.get("metrics", {}).get(m, math.nan)
                for m in metrics}, "status": default.get("status")}]
    front = frame[frame["on_front"]]
    for objective in spec.objectives:
        if front.empty:
            break
        best = front.loc[front[objective].idxmin()]
        rows.append({"row": f"best {objective}", "trial": int(best["trial"]),
                     **{m: best[m] for m in metrics},
                     **{k: best[k] for k in spec.settings},
                     "status": best["status"]})
    return pd.DataFrame(rows, columns=["row", "trial"] + metrics
                        + list(spec.settings) + ["status"])


def plot_front(frame: pd.DataFrame, spec: TuneSpec,
               default: Mapping[str, Any],
               path: str | pathlib.Path) -> Figure:
    """Every pair of objectives: the trials, the front, the default.

    Parameters
    ----------
    frame : pandas.DataFrame
        `trials_table`.
    spec : TuneSpec
    default : dict
        The default run; marked with a star where it ran.
    path : str or pathlib.Path
        The PNG written.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure
    objectives = list(spec.objectives)
    pairs = ([(a, b) for i, a in enumerate(objectives)
              for b in objectives[i + 1:]] if len(objectives) > 1
             else [("trial", objectives[0])])
    fig = Figure(figsize=(5.0 * len(pairs), 4.2))
    axes = np.atleast_1d(fig.subplots(1, len(pairs)))
    ok = frame[frame["status"] == "ok"]
    groups = [(ok[~ok["feasible"]], dict(c="0.75", marker="x", s=14,
                                         label="infeasible")),
              (ok[ok["feasible"] & ~ok["on_front"]],
               dict(c="0.55", s=12, label="feasible")),
              (ok[ok["on_front"]], dict(c="C3", s=26, label="Pareto front"))]
    base = default.get("metrics", {})
    for ax, (x, y) in zip(axes, pairs):
        for rows, style in groups:
            if len(rows):
                ax.scatter(rows[x], rows[y], **style)
        if x != "trial" and all(math.isfinite(base.get(m, math.nan))
                                for m in (x, y)):
            ax.scatter([base[x]], [base[y]], marker="*", s=160, c="C0",
                       edgecolors="k", zorder=5, label="hand-tuned default")
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        for axis, name in (("x", x), ("y", y)):
            values = ok[name] if name in ok else []
            if len(values) and np.all(np.asarray(values, float) > 0) and \
                    np.ptp(np.log10(np.asarray(values, float))) > 1.5:
                getattr(ax, f"set_{axis}scale")("log")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    label = spec.scenario if isinstance(spec.scenario, str) else \
        spec.scenario["name"]
    fig.suptitle(f"{spec.name}: {label}, {len(frame)} trials",
                 fontsize=10)
    fig.tight_layout()
    figure_atomically(fig, path, dpi=110)
    return fig


def write_experiment(path: str | pathlib.Path, spec: TuneSpec,
                     row: pd.Series,
                     nominal: Mapping[str, Any]) -> pathlib.Path:
    """An experiment file of one trial, which ``avscctl run`` accepts.

    Parameters
    ----------
    path : str or pathlib.Path
    spec : TuneSpec
    row : pandas.Series
        A row of `trials_table`.
    nominal : dict
        `TuneSpec.nominal`.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    params = {k: int(row[k]) if s.integer else float(row[k])
              for k, s in spec.settings.items()}
    overrides = {**spec.base, **overrides_of(params, nominal)}
    metrics = ", ".join(f"{m} = {row[m]:.6g}" for m in spec.metrics())
    lines = [f"# avscctl tune {spec.name}: trial {int(row['trial'])} "
             f"({metrics})"]
    if isinstance(spec.scenario, str):
        lines.append(f"scenario = {json.dumps(spec.scenario)}")
    else:                                  # a user's system, defined
        lines += [f"{json.dumps(k)} = {toml_value(v)}"
                  for k, v in spec.scenario.items()]
    lines += [f"{json.dumps(k)} = {toml_value(v)}"
              for k, v in overrides.items()]
    return write_atomically(path, "\n".join(lines) + "\n")

