"""The ``avscctl`` command: list and run the named thesis scenarios.

    avscctl list
    avscctl run SCENARIO [--horizon T] [--out DIR]

Errors in the arguments print one line and exit with status 2.
"""

import argparse
import pathlib
import sys

from . import SimulationError
from .scenarios import SCENARIOS, scenario

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        # one line, no usage dump: "avscctl: error: ..."
        self.exit(2, f"avscctl: error: {message}\n")


def _overview(result, path):
    """One PNG with the tracked output, the error, the control and the
    adaptation of a run."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .metrics import signal
    resp, sc = result.response, result.scenario
    t = resp.time
    labels = list(resp.output_labels)
    shaft = sc.plant == "shafting"
    fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    axes[0].plot(t, signal(resp, "y"), label="y")
    axes[0].plot(t, signal(resp, "yd[1]" if shaft else "yd[0]"), "--",
                 label="reference")
    axes[1].plot(t, signal(resp, "e"), label="e")
    axes[2].plot(t, signal(resp, "u"), label="u")
    for name in labels:
        if name.startswith(("psi[", "W_norm[")):
            axes[3].plot(t, signal(resp, name), label=name)
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="best")
    axes[0].set_title(f"{sc.name}: {sc.description}", fontsize=9)
    axes[-1].set_xlabel("t")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _run(args):
    try:
        sc = scenario(args.scenario)
        if args.horizon is not None:
            sc = sc.replace(horizon=args.horizon,
                            transient=min(sc.transient, args.horizon / 2))
    except ValueError as err:
        return _fail(err)
    try:
        result = sc.run()
    except SimulationError as err:
        return _fail(err, status=1)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import pandas as pd
    metrics = pd.Series(result.metrics, name=sc.name)
    print(metrics.to_string())
    metrics.to_frame().T.to_csv(out / f"{sc.name}_metrics.csv", index=False)
    result.to_pandas().to_csv(out / f"{sc.name}_trajectory.csv")
    _overview(result, out / f"{sc.name}.png")
    print(f"wrote {out}/{sc.name}_metrics.csv, _trajectory.csv, .png")
    return 0


def _list(args):
    for name, sc in SCENARIOS.items():
        print(f"{name:<26} {sc.description}")
    return 0


def _fail(err, status=2):
    print(f"avscctl: error: {err}", file=sys.stderr)
    return status


def main(argv=None):
    """Entry point of the ``avscctl`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success, 1 if a simulation failed, 2 for bad
        arguments.
    """
    parser = _Parser(prog="avscctl", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True,
                                parser_class=_Parser)
    sub.add_parser("list", help="scenarios with one-line descriptions")
    run = sub.add_parser("run", help="run one scenario")
    run.add_argument("scenario", help="a name from 'avscctl list'")
    run.add_argument("--horizon", type=float, default=None,
                     help="simulated time in seconds (default: the "
                          "scenario's)")
    run.add_argument("--out", default="results",
                     help="output directory (default: results)")
    args = parser.parse_args(argv)
    return {"list": _list, "run": _run}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
