"""Shared machinery of the chapter scripts: run scenarios, draw the thesis
figures under their numbers, write metric tables."""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from avscctl.metrics import signal  # noqa: E402
from avscctl.scenarios import scenario  # noqa: E402

# Figures of one study, in the order the thesis numbers them (methods.md 8).
PANELS = {"third_order": ["states", "control", "psi", "error", "filters"],
          "cstr": ["tracking", "x2", "error", "control", "psi", "extra"]}


def parse_args(description, argv=None):
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path(
        "results"), help="output directory (default: results)")
    parser.add_argument("--horizon", type=float, default=None,
                        help="override every scenario's horizon (quick runs)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    return args


def run(name, horizon=None):
    """Run the scenario `name` (optionally with a shorter horizon)."""
    sc = scenario(name)
    if horizon is not None:
        sc = sc.replace(horizon=horizon,
                        transient=min(sc.transient, horizon / 2))
    print(f"  running {name} ...", flush=True)
    return sc.run()


def figure_numbers(figures):
    """``"2.5-2.9"`` -> ``["2.5", "2.6", .., "2.9"]``."""
    first, _, last = figures.partition("-")
    chapter, a = first.split(".")
    b = last.split(".")[1] if last else a
    return [f"{chapter}.{i}" for i in range(int(a), int(b) + 1)]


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


def draw(result, out, twin=None):
    """Save the thesis figures of one study as ``fig_<number>.png``."""
    sc = result.scenario
    numbers = figure_numbers(sc.figures)
    kinds = list(PANELS[sc.plant])
    if kinds[-1] == "extra":
        kinds[-1] = "filters" if sc.design.kind == "dsc" else "compare"
    paths = []
    for number, kind in zip(numbers, kinds):
        fig, ax = plt.subplots(figsize=(6.4, 3.4))
        _panel(ax, result, kind, twin)
        ax.set_title(f"Fig. {number}: {sc.description} - {kind}", fontsize=9)
        fig.tight_layout()
        path = out / f"fig_{number.replace('.', '_')}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def metrics_table(results):
    """One row per scenario: its metrics and figure numbers."""
    rows = []
    for r in results:
        row = {"scenario": r.scenario.name, "design": r.scenario.design.kind,
               "figures": r.scenario.figures}
        row.update(r.metrics)
        rows.append(row)
    return pd.DataFrame(rows)


def report(table, path, columns=("max_abs_error", "rms_error", "max_abs_u",
                                 "control_energy", "n_networks", "n_nodes",
                                 "n_nn_inputs", "cpu_seconds")):
    table.to_csv(path, index=False)
    with pd.option_context("display.width", 160, "display.precision", 4):
        print(table[["scenario", *columns]].to_string(index=False))
    print(f"  wrote {path}")
